"""One run at a glance: :func:`plot_run`, the function behind :meth:`RunResult.plot`.

As python-control keeps ``TimeResponseData`` (the result) apart from ``time_response_plot``
(the figure), the result type lives in the plant layer and its plot here, in the viz layer.
The plant may not import upward, so this module registers :func:`plot_run` into the plant's
registry when it is imported (:func:`hoisttwin.plant.result.register_plotter`); the package
facade imports it with ``hoisttwin.simulate``, ``hoisttwin.load_run`` and
``hoisttwin.plot_run``.

matplotlib is imported when a figure is drawn, not when this module is imported, so the
registration costs nothing. The figure is built on the Agg canvas (no ``pyplot``), as every
figure of :mod:`hoisttwin.viz.figures`: it works headless, leaves no global state, and a
notebook shows it as the cell's value.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from hoisttwin.plant.result import ALL_COLUMNS, RunResult, register_plotter

__all__ = ["plot_run", "DEFAULT_PANELS", "reference_column"]

#: The panels drawn by default, top to bottom: one tuple of columns per axes.
DEFAULT_PANELS: tuple[tuple[str, ...], ...] = (
    ("car_position_m",),
    ("car_position_error_m",),
    ("motor_torque_Nm",),
    ("rope_tension_car_N", "rope_tension_cw_N"),
)
#: Size of the default figure, inches (width, height per panel).
_WIDTH_IN, _PANEL_HEIGHT_IN = 9.0, 2.0


def reference_column(result: RunResult, name: str) -> str | None:
    """The reference column of ``name`` (``car_position_m`` -> ``car_position_ref_m``), or
    None if the result has none."""
    for other in result.columns:
        if other != name and "_ref" in other and other.replace("_ref", "", 1) == name:
            return other
    return None


def plot_run(result: RunResult, columns: Sequence[str | Sequence[str]] | None = None, *,
             axes: Sequence[Any] | None = None, title: str | None = None) -> Any:
    """Draw columns of a run against time, one panel per entry of ``columns``.

    Parameters
    ----------
    result : RunResult
        The run (any backend, or one read back with :func:`hoisttwin.load_run`).
    columns : sequence of str or of sequences of str, optional
        Panels, top to bottom: a column name, or several names that share one axes. A column
        with a reference (``car_position_m`` and ``car_position_ref_m``) is drawn with its
        reference dashed. Default :data:`DEFAULT_PANELS`: car position, car-position error,
        motor torque, rope tensions.
    axes : sequence of matplotlib Axes, optional
        Draw into these (one per panel) instead of a new figure.
    title : str, optional
        Figure title; default: the model and the case.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (the new one, or the one ``axes`` belong to).

    Raises
    ------
    KeyError
        A column the result does not have (the message lists the known ones).
    ValueError
        ``axes`` not one per panel.
    """
    panels = [((c,) if isinstance(c, str) else tuple(c))
              for c in (DEFAULT_PANELS if columns is None else columns)]
    for panel in panels:
        for name in panel:
            result[name]  # noqa: B018 - raises the KeyError that names the known columns
    if axes is None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(_WIDTH_IN, _PANEL_HEIGHT_IN * len(panels) + 0.6),
                     layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    elif len(axes) != len(panels):
        raise ValueError(f"axes: {len(axes)} given for {len(panels)} panels: expected one "
                         "per panel")
    else:
        fig = axes[0].figure
    t = result.time_s
    for ax, panel in zip(axes, panels, strict=True):
        for name in panel:
            (line,) = ax.plot(t, result[name], label=name, linewidth=1.0)
            ref = reference_column(result, name)
            if ref is not None:
                ax.plot(t, result[ref], label=ref, linestyle="--", linewidth=1.0,
                        color=line.get_color(), alpha=0.7)
        units = sorted({ALL_COLUMNS[n][0] for n in panel})
        ax.set_ylabel(", ".join(units))
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("time, s")
    sc = result.scenario
    fig.suptitle(title if title is not None else f"{result.model} — {sc.label}")
    return fig


register_plotter(plot_run)
