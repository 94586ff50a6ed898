"""Figures of the modal analysis: modes against car position, and the Campbell diagram.

Input is what :mod:`hoisttwin.analysis.modes` computes (mode sets over the travel, the
excitations, the crossings); nothing here linearises or simulates. Built on the Agg canvas
like :mod:`hoisttwin.viz.figures` and saved with :func:`hoisttwin.viz.figures.save_png`.

* :func:`modes_figure` — damped natural frequency (log scale) and damping ratio of every
  oscillatory mode against the car position.
* :func:`campbell_figure` — the resonance map: the modes below the highest excitation
  frequency against the car position, with each excitation's frequency along each trip and
  the crossings numbered as in ``crossings.csv``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hoisttwin.analysis.modes import (
    FAMILY_LABELS,
    Excitation,
    ModeSet,
    mode_curves,
    trip_samples,
)
from hoisttwin.plant.scenario import Scenario
from hoisttwin.viz.figures import DPI, FIGURE_SIZE_PX

__all__ = ["modes_figure", "campbell_figure", "FAMILY_COLOURS"]

#: One colour per mode family (orders of a family share it, with thinner lines).
FAMILY_COLOURS = {"car_rope": "#1f5fa8", "counterweight_rope": "#d35400", "drive": "#8e44ad",
                  "stator_vertical": "#27ae60", "stator_tilt": "#7f8c8d",
                  "rigid_body": "#222222"}
_EXC_COLOURS = ("#c0392b", "#16a085", "#2c3e50", "#b7950b", "#6c3483", "#a04000")


def _new(rows: int, height_ratios: Sequence[float] | None = None) -> tuple[Figure, list[Axes]]:
    w, h = FIGURE_SIZE_PX
    fig = Figure(figsize=(w / DPI, h / DPI), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False,
                        gridspec_kw={"height_ratios": height_ratios} if height_ratios else None)
    axs = list(axes[:, 0])
    for ax in axs:
        ax.grid(True, alpha=0.35, which="both")
    return fig, axs


def _mode_style(family: str, order: int) -> dict[str, Any]:
    return {"color": FAMILY_COLOURS.get(family, "#555555"),
            "lw": 1.8 if order == 1 else 0.9, "alpha": 1.0 if order == 1 else 0.7}


def modes_figure(mode_sets: Sequence[ModeSet], title: str = "") -> Figure:
    """Frequency (top, log scale) and damping ratio (bottom) of each mode vs car position.

    Parameters
    ----------
    mode_sets : sequence of ModeSet
        From :func:`hoisttwin.analysis.modes.modes_along_travel`.
    title : str
        Goes above the top panel (machine, load, method).

    Returns
    -------
    Figure
        Two panels; x is the car position in m (0 = top landing), one line per mode, the
        legend naming each family once.
    """
    fig, (a, b) = _new(2, (1.4, 1.0))
    seen: set[str] = set()
    for (fam, order), c in mode_curves(mode_sets).items():
        style = _mode_style(fam, order)
        label = FAMILY_LABELS[fam] if fam not in seen else None
        seen.add(fam)
        a.plot(c["car_position_m"], c["frequency_Hz"], label=label, **style)
        b.plot(c["car_position_m"], c["damping_ratio"], **style)
    a.set_yscale("log")
    b.set_yscale("log")
    a.set_ylabel("damped natural frequency (Hz)")
    b.set_ylabel("damping ratio ζ (–)")
    b.set_xlabel("car position q4 (m; 0 = top landing)")
    method = mode_sets[0].method if mode_sets else ""
    a.set_title(f"a) natural frequencies along the travel — {title or method}", loc="left",
                fontsize=9)
    b.set_title("b) damping ratios (real poles — stator tilt, rigid body — not drawn)",
                loc="left", fontsize=9)
    a.legend(loc="best", fontsize=8)
    return fig


def campbell_figure(mode_sets: Sequence[ModeSet], scenario: Scenario,
                    excitation_list: Sequence[Excitation], crossings: Sequence[dict[str, Any]],
                    title: str = "", max_frequency_Hz: float | None = None,
                    misses: Sequence[dict[str, Any]] = ()) -> Figure:
    """Resonance map: modes and excitation frequencies against the car position.

    Parameters
    ----------
    mode_sets : sequence of ModeSet
        Modes along the travel.
    scenario : Scenario
        Its reference gives the trips (speed against position).
    excitation_list : sequence of Excitation
        The orders drawn.
    crossings : sequence of dict
        From :func:`hoisttwin.analysis.modes.resonance_crossings`; marked and numbered from
        1 in their order (that of ``crossings.csv``).
    max_frequency_Hz : float, optional
        Top of the frequency axis (default: 1.1 × the highest excitation frequency).
    misses : sequence of dict
        Near misses (:func:`hoisttwin.analysis.modes.near_misses`), marked with a cross.

    Returns
    -------
    Figure
        One panel: x car position (m), y frequency (Hz). Trip 1 (down) solid, trip 2 (up)
        dashed; modes coloured by family.
    """
    fig, (a,) = _new(1)
    trips = trip_samples(scenario)
    f_top = max((e.order * float(np.max(tr["rotation_Hz"])) for e in excitation_list
                 for tr in trips), default=50.0)
    f_max = max_frequency_Hz or 1.1 * f_top
    seen: set[str] = set()
    for (fam, order), c in mode_curves(mode_sets).items():
        f = c["frequency_Hz"]
        if not np.any(f <= f_max):
            continue
        label = f"mode: {FAMILY_LABELS[fam]}" if fam not in seen else None
        seen.add(fam)
        style = _mode_style(fam, order)
        style["lw"] = 2.6 if order == 1 else 1.4
        a.plot(c["car_position_m"], f, label=label, **style)
    for k, exc in enumerate(excitation_list):
        colour = _EXC_COLOURS[k % len(_EXC_COLOURS)]
        for tr in trips:
            ls = "-" if tr["trip"] == 1 else "--"
            a.plot(tr["car_position_m"], exc.order * tr["rotation_Hz"], color=colour, lw=0.9,
                   ls=ls, label=f"{exc.label}, trip {tr['trip']}")
    for i, c in enumerate(crossings, start=1):
        a.plot(c["car_position_m"], c["frequency_Hz"], "o", ms=5, mfc="none", color="#000000")
        a.annotate(str(i), (c["car_position_m"], c["frequency_Hz"]),
                   textcoords="offset points", xytext=(4, 3 if c["trip"] == 1 else -9),
                   fontsize=7)
    for c in misses:
        a.plot(c["car_position_m"], c["excitation_Hz"], "x", ms=8, mew=1.6, color="#c0392b")
        a.annotate(f"near miss {100 * c['gap_fraction']:.1f} %",
                   (c["car_position_m"], c["excitation_Hz"]), textcoords="offset points",
                   xytext=(5, -12), fontsize=7, color="#c0392b")
    a.set_ylim(0.0, f_max)
    a.set_xlabel("car position q4 (m; 0 = top landing)")
    a.set_ylabel("frequency (Hz)")
    r = scenario.params.machine.sheave_radius_m
    a.set_title(f"Resonance map (Campbell diagram) — {title}\nexcitation = order × |v|/(2π·"
                f"{r:g} m) along the trips (trip 1 down: solid, trip 2 up: dashed; a "
                f"symmetric trip retraces the other)\n{len(crossings)} crossings (o), "
                f"numbered as in crossings.csv; {len(misses)} near misses (x)", loc="left",
                fontsize=8.5)
    a.legend(loc="upper left", fontsize=7, ncol=2)
    return fig
