"""Figures of a sweep: key figures against each varied parameter, and maps over two of them.

Read from the case table (``cases.parquet``, :func:`hoisttwin.io.dataset.read_cases`) of a
sweep folder; nothing here simulates. Built on the Agg canvas like
:mod:`hoisttwin.viz.figures` and saved with :func:`hoisttwin.viz.figures.save_png`.

* ``figures/vs_<key>.png`` — for each varied number (the load, each ``--vary`` key): six
  panels (car-position error extremes, error at each stop, rope tensions, traction margin,
  ride-quality vibration, jerk) against it; one line per combination of the other varied
  inputs when there are at most :data:`MAX_LINES`, else one dot per case.
* ``figures/map_<key1>__<key2>.png`` — for each pair of varied numbers: four maps (peak
  |car-position error|, worst |stop error|, minimum traction margin, worst peak-to-peak
  vibration), a colour mesh for a grid (the worst case over any other varied input) or
  coloured dots for a random sample.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hoisttwin.io.dataset import SweepFolder, read_cases
from hoisttwin.viz.figures import DPI, FIGURE_SIZE_PX, save_png

__all__ = ["PANELS", "MAPS", "MAX_LINES", "vs_parameter_figure", "map_figure", "sweep_figures"]

#: Most lines in one panel of a vs-parameter figure (more groups: dots).
MAX_LINES = 8
#: Panels of a vs-parameter figure: title, [(column, legend)], scale, unit shown.
PANELS: tuple[tuple[str, tuple[tuple[str, str], ...], float, str], ...] = (
    ("car-position error, whole run", (("car_position_error_min_m", "min"),
                                        ("car_position_error_max_m", "max")), 1e3, "mm"),
    ("car-position error at the stop", (("trip1_stop_error_m", "trip 1"),
                                         ("trip2_stop_error_m", "trip 2")), 1e3, "mm"),
    ("rope tension extremes", (("rope_tension_car_max_N", "car side max"),
                               ("rope_tension_cw_max_N", "cw side max"),
                               ("rope_tension_car_min_N", "car side min"),
                               ("rope_tension_cw_min_N", "cw side min")), 1e-3, "kN"),
    ("traction margin (≥ 1: no slip)", (("traction_min_margin", "minimum"),), 1.0, "–"),
    ("ride quality: pk-pk vibration (ISO 18738-1)",
     (("ride_max_pk_pk_vibration_m_s2", "max"), ("ride_a95_pk_pk_vibration_m_s2", "A95")),
     1.0, "m/s²"),
    ("ride quality: jerk and acceleration", (("ride_max_jerk_m_s3", "max jerk (m/s³)"),
                                             ("ride_max_accel_m_s2", "max |accel| (m/s²)")),
     1.0, "m/s³, m/s²"),
)
#: Maps over two varied numbers: column, title, scale, unit, worst is "max" or "min".
MAPS: tuple[tuple[str, str, float, str, str], ...] = (
    ("car_position_error_abs_max_m", "peak |car-position error|", 1e3, "mm", "max"),
    ("stop_error_abs_max_m", "worst |error at the stop|", 1e3, "mm", "max"),
    ("traction_min_margin", "minimum traction margin", 1.0, "–", "min"),
    ("ride_max_pk_pk_vibration_m_s2", "worst pk-pk vibration", 1.0, "m/s²", "max"),
)
_STYLES = ("o-", "s--", "^:", "v-.")
_COLOURS = ("#1f5fa8", "#d35400", "#27ae60", "#8e44ad", "#7f8c8d", "#c0392b", "#16a085",
            "#2c3e50")


def _figure(rows: int, cols: int) -> tuple[Figure, list[Axes]]:
    w, h = FIGURE_SIZE_PX
    fig = Figure(figsize=(w / DPI, h / DPI), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, [a for row in axes for a in row]


def _label(key: str, units: dict[str, str]) -> str:
    unit = units.get(key, "")
    name = "load in the car" if key == "load_kg" else key
    return f"{name} ({unit})" if unit and unit != "-" else name


def _short(key: str) -> str:
    return key.rpartition(".")[2]


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _no_data(ax: Axes, why: str) -> None:
    ax.text(0.5, 0.5, why, transform=ax.transAxes, ha="center", va="center", fontsize=9,
            color="#666666", wrap=True)


def vs_parameter_figure(cases: dict[str, np.ndarray], units: dict[str, str], key: str,
                        others: Sequence[str] = ()) -> Figure:
    """Key figures of every finished case against the varied input ``key``.

    Parameters
    ----------
    cases, units
        The case table and its units (:func:`hoisttwin.io.dataset.read_cases`).
    key : str
        The varied number on the x axis (``load_kg`` or a machine-file key).
    others : sequence of str
        The other varied inputs: each combination of them is one line (one colour, named in
        the legend at the bottom); the series of a panel differ in marker and line style.
        More than :data:`MAX_LINES` combinations: one dot per case instead.
    """
    from matplotlib.lines import Line2D

    done = np.asarray(cases["status"]) == "done"
    x = np.asarray(cases[key], dtype=float)
    members: dict[tuple, list[int]] = {}
    for i in np.flatnonzero(done):
        members.setdefault(tuple(np.asarray(cases[o])[i] for o in others), []).append(int(i))
    groups = sorted(((k, np.asarray(v)) for k, v in members.items()), key=lambda kv: kv[0])
    lines = len(groups) <= MAX_LINES
    by_colour = lines and len(groups) > 1
    fig, axs = _figure(3, 2)
    fig.suptitle(f"Sweep: key figures vs {_label(key, units)} — {int(done.sum())} finished "
                 "case(s)" + ("" if lines else f", {len(groups)} combinations of "
                              f"{', '.join(others)} (dots)"), fontsize=11)
    for ax, (title, series, scale, unit) in zip(axs, PANELS, strict=True):
        ax.grid(True, alpha=0.35)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(_label(key, units), fontsize=9)
        ax.set_ylabel(unit, fontsize=9)
        handles = []
        for s_i, (col, legend) in enumerate(series):
            if col not in cases:
                continue
            y = np.asarray(cases[col], dtype=float) * scale
            style = _STYLES[s_i % len(_STYLES)] if lines else "o"
            drawn = False
            for g_i, (_, rows) in enumerate(groups):
                order = rows[np.argsort(x[rows], kind="stable")]
                if not np.any(np.isfinite(y[order])):
                    continue
                colour = _COLOURS[(g_i if by_colour else s_i) % len(_COLOURS)]
                ax.plot(x[order], y[order], style, ms=3.5 if lines else 2.5, lw=1.1,
                        color=colour, alpha=1.0 if lines else 0.6)
                drawn = True
            if drawn:
                handles.append(Line2D([], [], linestyle=style[1:] or "none",
                                      marker=style[0], ms=4, label=legend,
                                      color="#333333" if by_colour else _COLOURS[s_i]))
        if handles and any(c == "traction_min_margin" for c, _ in series):
            ax.axhline(1.0, color="#c0392b", lw=0.8, ls="--")
        if handles:
            ax.legend(handles=handles, fontsize=7, loc="best")
        else:
            _no_data(ax, "no data: the runs do not cover this\n(e.g. no complete trip)")
    if by_colour:
        handles = [Line2D([], [], color=_COLOURS[g_i % len(_COLOURS)], lw=2.5,
                          label=", ".join(f"{_short(o)} = {_fmt(v)}"
                                          for o, v in zip(others, combo, strict=True)))
                   for g_i, (combo, _) in enumerate(groups)]
        fig.legend(handles=handles, loc="outside lower center", ncol=min(4, len(handles)),
                   fontsize=8, frameon=False)
    return fig


def _worst(v: np.ndarray, how: str) -> float:
    finite = v[np.isfinite(v)]
    if finite.size == 0:
        return math.nan
    return float(finite.max() if how == "max" else finite.min())


def map_figure(cases: dict[str, np.ndarray], units: dict[str, str], kx: str, ky: str, *,
               grid: bool = True, reduced_over: Sequence[str] = ()) -> Figure:
    """Four key figures over two varied numbers ``kx`` and ``ky``.

    A grid is drawn as a colour mesh (cells centred on the grid values; where other inputs
    vary too, each cell shows the worst case over them, ``reduced_over``); a random sample as
    coloured dots.
    """
    status = np.asarray(cases["status"])
    done, failed = status == "done", status == "failed"
    x = np.asarray(cases[kx], dtype=float)[done]
    y = np.asarray(cases[ky], dtype=float)[done]
    allx, ally = np.asarray(cases[kx], dtype=float), np.asarray(cases[ky], dtype=float)
    fx, fy = allx[failed], ally[failed]
    fig, axs = _figure(2, 2)
    how = f"; worst case over {', '.join(reduced_over)}" if reduced_over else ""
    fig.suptitle(f"Sweep map: {_label(kx, units)} × {_label(ky, units)} — "
                 f"{int(done.sum())} finished case(s){how}", fontsize=11)
    for ax, (col, title, scale, unit, worst) in zip(axs, MAPS, strict=True):
        ax.set_title(f"{title} ({unit})", fontsize=10)
        ax.set_xlabel(_label(kx, units), fontsize=9)
        ax.set_ylabel(_label(ky, units), fontsize=9)
        if col not in cases or not np.any(np.isfinite(np.asarray(cases[col], float)[done])):
            _no_data(ax, "no data: the runs do not cover this\n(e.g. no complete trip)")
            continue
        z = np.asarray(cases[col], dtype=float)[done] * scale
        cmap = "viridis" if worst == "min" else "viridis_r"
        xs, ys = np.unique(x), np.unique(y)
        mesh_ok = grid and xs.size > 1 and ys.size > 1
        if mesh_ok:
            zz = np.full((ys.size, xs.size), np.nan)
            ix, iy = np.searchsorted(xs, x), np.searchsorted(ys, y)
            for i, j in itertools.product(range(ys.size), range(xs.size)):
                sel = (iy == i) & (ix == j)
                if sel.any():
                    zz[i, j] = _worst(z[sel], worst)
            mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(zz), shading="nearest",
                                 cmap=cmap)
            if xs.size >= 3 and ys.size >= 3 and np.all(np.isfinite(zz)) \
                    and np.ptp(zz) > 0:
                ax.contour(xs, ys, zz, colors="white", linewidths=0.6, levels=5)
        else:  # a random sample, or a grid with one row or column finished
            mesh = ax.scatter(x, y, c=z, s=22 if not grid else 60, cmap=cmap,
                              edgecolors="none")
        # The swept ranges (every case, finished or not); mesh cells are centred on the grid
        # values, so the outer ones show half.
        for lim, v in ((ax.set_xlim, allx), (ax.set_ylim, ally)):
            lo, hi = float(np.nanmin(v)), float(np.nanmax(v))
            if hi > lo:
                pad = 0.0 if mesh_ok else 0.04 * (hi - lo)
                lim(lo - pad, hi + pad)
        cb = fig.colorbar(mesh, ax=ax)
        cb.set_label(unit, fontsize=9)
        if failed.any():
            ax.plot(fx, fy, "x", color="#c0392b", ms=7, mew=1.5, clip_on=False,
                    label=f"failed ({int(failed.sum())})")
            ax.legend(fontsize=7, loc="best")
    return fig


def _slug(key: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "._-" else "-" for ch in key)


def sweep_figures(out_dir: str | Path) -> dict[str, Path]:
    """Write the figures of a sweep folder into ``out_dir/figures`` (PNG).

    Uses ``cases.parquet`` and ``summary.json`` (which inputs were varied, grid or sample).

    Returns
    -------
    dict
        Figure name -> written file; empty when nothing numeric was varied or no case
        finished.
    """
    out = Path(out_dir)
    cases, units = read_cases(out)
    summary = SweepFolder(out).read_summary()
    varied = list(summary.get("varied", []))
    grid = summary.get("definition", {}).get("sample") is None
    numeric = [k for k in varied if k in cases and np.asarray(cases[k]).dtype.kind == "f"]
    if not numeric or not np.any(np.asarray(cases["status"]) == "done"):
        return {}
    folder = out / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    for key in numeric:
        others = [k for k in varied if k != key]
        fig = vs_parameter_figure(cases, units, key, others)
        files[f"vs_{key}"] = save_png(fig, folder / f"vs_{_slug(key)}.png")
    for kx, ky in itertools.combinations(numeric, 2):
        rest = [k for k in varied if k not in (kx, ky)]
        fig = map_figure(cases, units, kx, ky, grid=grid, reduced_over=rest)
        files[f"map_{kx}__{ky}"] = save_png(fig, folder / f"map_{_slug(kx)}__{_slug(ky)}.png")
    return files
