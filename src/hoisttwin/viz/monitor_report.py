"""Files of ``hoisttwin monitor``: ``alarms.csv`` and the detectors' figure."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hoisttwin.analysis.monitor import MonitorResult
from hoisttwin.files import write_atomic
from hoisttwin.viz.figures import DPI, FIGURE_SIZE_PX, png_bytes

__all__ = ["ALARM_COLUMNS", "alarms_csv_text", "detectors_figure", "write_alarms",
           "write_figure"]

#: Columns of ``alarms.csv``.
ALARM_COLUMNS = ("log", "time_s", "detector", "value", "threshold", "unit")
#: Detectors drawn as series: (name, scale, unit shown, label).
_SERIES = (("rope_slip", 1e3, "mm", "slip change over the window"),
           ("load_change", 1.0, "kg", "load change over the window (car at constant speed)"),
           ("load_innovation", 1.0, "-", "mean accelerometer innovation (car travelling)"),
           ("brake_drag", 1.0, "N·m", "torque offset change, signed by travel (car "
                                      "travelling)"),
           ("brake_torque", 1.0, "N·m", "drive torque against the closed brake (brake test)"))


def alarms_csv_text(results: Sequence[tuple[str, MonitorResult]]) -> str:
    """``alarms.csv``: one row per alarm (log stem, log time, detector, value, threshold,
    unit of value and threshold)."""
    buf = io.StringIO()
    buf.write("# alarms of hoisttwin monitor; time_s is log time; value and threshold in "
              "the row's unit (rope_stiffness: relative change of the modulus)\n")
    buf.write(",".join(ALARM_COLUMNS) + "\n")
    for stem, res in results:
        for a in res.alarms():
            buf.write(f"{stem},{a['time_s']:.6g},{a['detector']},{a['value']:.6g},"
                      f"{a['threshold']:.6g},{a['unit']}\n")
    return buf.getvalue()


def write_alarms(path: str | Path, results: Sequence[tuple[str, MonitorResult]]) -> None:
    """Write ``alarms.csv`` atomically."""
    text = alarms_csv_text(results)
    write_atomic(Path(path), lambda fh: fh.write(text))


def detectors_figure(result: MonitorResult, title: str = "",
                     faults: Sequence[dict[str, Any]] = ()) -> Figure:
    """The time-series detectors' statistic against its ±threshold, alarms marked; the
    injected faults (log time) shaded where a synthetic log's sidecar gives them."""
    w, h = FIGURE_SIZE_PX
    fig = Figure(figsize=(w / DPI, h / DPI), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    # The panels of the detectors asked for (a brake test log: its one panel).
    series = [s for s in _SERIES if s[0] in result.detectors and (
        result.detectors[s[0]].ran or result.observer is not None)] or list(_SERIES[:1])
    axes = fig.subplots(len(series), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (name, scale, unit, label) in zip(axes, series, strict=True):
        ax.grid(True, alpha=0.35)
        ax.set_ylabel(f"{name.replace('_', ' ')}, {unit}")
        det = result.detectors.get(name)
        if det is None or not det.ran or det.time_s is None:
            why = "not run" if det is None else (det.reason or "not run")
            ax.text(0.5, 0.5, why[:110], transform=ax.transAxes, ha="center", va="center",
                    fontsize=8)
            continue
        t = det.time_s
        ax.plot(t, det.statistic * scale, lw=0.8, color="#1f5fa8", label=label)
        thr = det.threshold_series * scale
        if name == "brake_torque":  # one-sided: the required holding torque
            ax.plot(t, thr, lw=0.8, color="#c0392b", ls="--", label="required torque")
        else:
            ax.plot(t, thr, lw=0.8, color="#c0392b", ls="--", label="± threshold")
            ax.plot(t, -thr, lw=0.8, color="#c0392b", ls="--")
        for a in det.alarms:
            ax.axvline(a["time_s"], color="#e67e22", lw=1.2)
        for f in faults:
            if f.get("detector") == name:
                ax.axvspan(f["start_log_s"], max(f["end_log_s"], f["start_log_s"] + 0.05),
                           color="#999999", alpha=0.3, lw=0)
        ax.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("log time, s")
    n = sum(len(d.alarms) for d in result.detectors.values())
    fig.suptitle(f"{title} — {n} alarm(s) (orange lines; grey: injected faults)", fontsize=9)
    return fig


def write_figure(path: str | Path, result: MonitorResult, title: str = "",
                 faults: Sequence[dict[str, Any]] = ()) -> None:
    """Write :func:`detectors_figure` as a PNG atomically."""
    data = png_bytes(detectors_figure(result, title, faults))
    write_atomic(Path(path), lambda fh: fh.write(data), binary=True)
