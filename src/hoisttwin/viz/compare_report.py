"""Write a measured-vs-simulated comparison to a folder: plots, metric tables, summary.

:func:`write_comparison` takes the :class:`~hoisttwin.analysis.compare.Comparison` that
:func:`hoisttwin.analysis.compare.compare_logs` computed and writes one PNG per signal
(:func:`hoisttwin.viz.compare_figures.plot_signal`, rendered by
:func:`hoisttwin.viz.figures.png_bytes`), ``metrics.csv`` and ``metrics.md``, the signals on
the comparison grid (``comparison.csv``) and ``summary.json``. Nothing is computed here.
The files are described in ``docs/measured_data.md``.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from hoisttwin.analysis.compare import Comparison
from hoisttwin.files import jsonable, write_atomic
from hoisttwin.io.measured import GRID_S, LOG_SIGNALS
from hoisttwin.viz.compare_figures import SIGNAL_TITLES, plot_signal
from hoisttwin.viz.figures import png_bytes

__all__ = ["write_comparison"]


def _fmt(x: Any) -> str:
    """A table cell: floats to 6 significant digits, None and non-finite values empty."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    if isinstance(x, float):
        return f"{x:.6g}"
    return str(x)


def _metrics_csv(comp: Comparison) -> str:
    """``metrics.csv``: one row per signal, source and window."""
    cols = ["signal", "unit", "source", "window", "phase", "trip", "start_s", "end_s",
            "samples", "rms", "extreme", "t_extreme_s", "steady_state"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for row in comp.metrics:
        w.writerow([_fmt(row[c]) for c in cols])
    return buf.getvalue()


def _metrics_md(comp: Comparison) -> str:
    """``metrics.md``: settings, offsets, noise and slip, then one error table per signal."""
    s = comp.summary()
    lines = []
    if comp.synthetic:
        lines += ["> **SYNTHETIC DATA — not measured.** The input logs were made by "
                  "`hoisttwin.io.synthetic` from a simulation with injected effects.", ""]
    al = s["alignment"]
    lines += [f"# Measured vs simulated, {comp.scenario.label}", "",
              f"- model: {comp.result.model}; start: {comp.scenario.start}; balance-torque "
              f"error {comp.scenario.balance_torque_error_N_m:g} N·m",
              f"- inputs: {len(comp.logs)} file(s): "
              + ", ".join(f"`{log.path}`" for log in comp.logs),
              f"- grid: {s['grid']['start_s']:g} … {s['grid']['end_s']:g} s at {GRID_S:g} s "
              f"({s['grid']['samples']} samples); speeds median filtered, order "
              f"{comp.options['median_order']} ({comp.options['median_window_s']:g} s)",
              f"- time offset (t_log = t_model + offset, {comp.options['align']}): mean "
              f"{al['mean_time_offset_s']:.4f} s, spread {al['spread_time_offset_s']:.4f} s; "
              "per file " + ", ".join(f"{a['time_offset_s']:.4f}" for a in al["per_file"]) + " s"]
    for sig, z in comp.zero_offsets.items():
        lines.append(f"- zero offset of {sig}: {z['offset']:.4g} {z['unit']} "
                     f"({'removed' if z['removed'] else 'kept'})")
    for sig, nz in comp.noise.items():
        lines.append(f"- noise σ of {sig}: {nz['sigma_mean']:.3g} {nz['unit']} (mean over "
                     f"files); spikes per file {nz['spikes_per_file']}")
    if comp.slip:
        last = comp.slip["stops"][-1]
        lines.append(f"- car − r·rotor at the last stop, relative to the start: measured "
                     f"{1e3 * last['measured_m']:.2f} mm, simulated {1e3 * last['simulated_m']:.2f}"
                     f" mm (rope slip/creep the model lacks: "
                     f"{1e3 * last['measured_minus_simulated_m']:.2f} mm)")
    lines.append("")
    lines.append("Errors are value − reference. RMS and extreme (largest |error|, signed) over "
                 "each window; steady state: median over the last half of each standstill. "
                 "Measured speeds leave out the median filter's edge samples.")
    by = {(r["signal"], r["source"], r["window"]): r for r in comp.metrics}
    for sig in comp.signals:
        unit = LOG_SIGNALS[sig][0]
        lines += ["", f"## {SIGNAL_TITLES[sig]} error [{unit}]", "",
                  "| window | t [s] | meas. RMS | meas. extreme | meas. steady | sim. RMS "
                  "| sim. extreme | sim. steady |",
                  "|---|---|---|---|---|---|---|---|"]
        for w in comp.windows:
            m, q = by.get((sig, "measured", w.label)), by.get((sig, "simulated", w.label))
            if m is None or q is None:
                continue
            lines.append(
                f"| {w.label} | {m['start_s']:.2f}–{m['end_s']:.2f} | {m['rms']:.4g} | "
                f"{m['extreme']:+.4g} | {_fmt(m['steady_state'])} | {q['rms']:.4g} | "
                f"{q['extreme']:+.4g} | {_fmt(q['steady_state'])} |")
    return "\n".join(lines) + "\n"


def _timeseries_csv(comp: Comparison, fh: TextIO) -> None:
    """``comparison.csv``: every compared signal on the grid, measured, simulated, reference."""
    names = ["time_s"]
    cols = [comp.time_s]
    for s in comp.signals:
        names += [f"{s}_measured", f"{s}_simulated", f"{s}_reference"]
        cols += [comp.measured[s], comp.simulated[s], comp.reference[s]]
        if s in comp.measured_unfiltered:
            names.append(f"{s}_measured_unfiltered")
            cols.append(comp.measured_unfiltered[s])
    if comp.synthetic:
        fh.write("# SYNTHETIC input logs (hoisttwin.io.synthetic), not measured data\n")
    fh.write(",".join(names) + "\n")
    np.savetxt(fh, np.column_stack(cols), delimiter=",", fmt="%.10g")


def write_comparison(comp: Comparison, out_dir: str | Path) -> dict[str, Path]:
    """Write plots and tables into ``out_dir`` (each file atomically).

    Files: ``<signal>.png`` per signal
    (:func:`~hoisttwin.viz.compare_figures.plot_signal`), ``metrics.csv``,
    ``metrics.md``, ``comparison.csv`` (the averaged, filtered measured, simulated and
    reference signals on the grid) and ``summary.json``. The figures are rendered before
    the folder is created, so a rendering failure leaves nothing behind.

    Parameters
    ----------
    comp : Comparison
        From :func:`~hoisttwin.analysis.compare.compare_logs`.
    out_dir : str or Path
        Output folder (created if missing, with parents).

    Returns
    -------
    dict[str, Path]
        Written files by role.
    """
    # Rendered up front (not with figures.save_png at write time), so that a rendering
    # failure leaves no half-written folder.
    pngs = {s: png_bytes(plot_signal(comp, s)) for s in comp.signals}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    for s, data in pngs.items():
        files[f"plot_{s}"] = out / f"{s}.png"
        write_atomic(files[f"plot_{s}"], data, binary=True)
    files["metrics_csv"] = out / "metrics.csv"
    write_atomic(files["metrics_csv"], lambda fh: fh.write(_metrics_csv(comp)))
    files["metrics_md"] = out / "metrics.md"
    write_atomic(files["metrics_md"], lambda fh: fh.write(_metrics_md(comp)))
    files["timeseries"] = out / "comparison.csv"
    write_atomic(files["timeseries"], lambda fh: _timeseries_csv(comp, fh))
    files["summary"] = out / "summary.json"
    summary = comp.summary()
    summary["files"] = {k: p.name for k, p in files.items()}
    write_atomic(files["summary"], lambda fh: json.dump(jsonable(summary), fh, indent=2))
    return files


