"""Figures of a measured-vs-simulated comparison, like the thesis' Figs. 9–12.

:func:`plot_signal` draws one signal of a :class:`~hoisttwin.analysis.compare.Comparison`:
measured, simulated and reference against time, and the measured and simulated errors.
Like every figure of :mod:`hoisttwin.viz`, it is built without ``pyplot`` (no global state)
and rendered to PNG by :func:`hoisttwin.viz.figures.png_bytes`.
"""

from __future__ import annotations

from matplotlib.figure import Figure

from hoisttwin.analysis.compare import SPEED_SIGNALS, Comparison
from hoisttwin.io.measured import LOG_SIGNALS

__all__ = ["SIGNAL_TITLES", "plot_signal"]

#: Human name of each log signal, for figure titles and table headings.
SIGNAL_TITLES = {"rotor_angle_rad": "Rotor angle", "rotor_speed_rad_s": "Rotor speed",
                 "car_position_m": "Car position", "car_speed_m_s": "Car speed"}
#: Background of the phases in which the errors are largest; the others stay white.
_PHASE_SHADE = {"accelerating": "#dde8f5", "decelerating": "#f7e3d5"}


def plot_signal(comp: Comparison, signal: str) -> Figure:
    """Figure like the thesis' Figs. 9–12 for one signal.

    Top: measured (averaged; speeds median filtered), simulated and reference against time.
    Middle: measured − reference. Bottom: simulated − reference. Accelerating and
    decelerating phases are shaded.

    Parameters
    ----------
    comp : Comparison
        The comparison to draw.
    signal : str
        One of ``comp.signals``.

    Returns
    -------
    matplotlib.figure.Figure
        Not attached to pyplot (no global state).
    """
    unit = LOG_SIGNALS[signal][0]
    t = comp.time_s
    # Three stacked panels: taller than figures.FIGURE_SIZE_PX. figures.png_bytes renders it
    # at figures.DPI, i.e. 900 × 850 px.
    fig = Figure(figsize=(9.0, 8.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    n = len(comp.logs)
    filt = (f", median filter {comp.options['median_order']}" if signal in SPEED_SIGNALS
            and comp.options["median_order"] > 1 else "")
    meas_label = f"measured (mean of {n} run{'s' if n > 1 else ''}{filt})"
    if comp.synthetic:
        meas_label = "SYNTHETIC " + meas_label
    axes[0].plot(t, comp.reference[signal], color="k", lw=1.0, ls="--", label="reference")
    axes[0].plot(t, comp.measured[signal], color="C0", lw=1.0, label=meas_label)
    axes[0].plot(t, comp.simulated[signal], color="C3", lw=1.0,
                 label=f"simulated ({comp.result.model})")
    axes[0].legend(loc="best", fontsize="small")
    axes[0].set_ylabel(f"{SIGNAL_TITLES[signal].lower()} [{unit}]")
    axes[1].plot(t, comp.error(signal, "measured"), color="C0", lw=0.8)
    axes[1].set_ylabel(f"measured − reference [{unit}]")
    axes[2].plot(t, comp.error(signal, "simulated"), color="C3", lw=0.8)
    axes[2].set_ylabel(f"simulated − reference [{unit}]")
    axes[2].set_xlabel("time [s]")
    for ax, tag in zip(axes, "abc", strict=True):
        for w in comp.windows:
            if w.phase in _PHASE_SHADE:
                ax.axvspan(w.start_s, w.end_s, color=_PHASE_SHADE[w.phase], lw=0, zorder=0)
        ax.axhline(0.0, color="0.6", lw=0.5, zorder=1)
        ax.grid(True, lw=0.3)
        ax.text(0.005, 0.97, f"{tag})", transform=ax.transAxes, va="top", fontsize="small")
    banner = "SYNTHETIC DATA (not measured) — " if comp.synthetic else ""
    fig.suptitle(f"{banner}{SIGNAL_TITLES[signal]}, {comp.scenario.label}: measured and "
                 f"simulated vs reference\n(shaded: accelerating blue, decelerating orange)",
                 fontsize="medium")
    return fig
