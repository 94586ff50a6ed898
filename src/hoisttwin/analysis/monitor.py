"""Condition monitoring: detectors on the observer's estimates, with alarms and their times.

``hoisttwin monitor`` (docs/monitor.md). One :class:`~hoisttwin.analysis.observer.Observer`
run per log gives the estimates the detectors watch; every threshold is derived from the
log's own noise — the robust scatter (1.4826 · median absolute deviation) of the detector's
statistic over the log, or the least-squares σ of a fit whose residuals are weighted by the
channels' measured noise — times a stated factor. The detectors:

* **rope slip** on the sheave: the change of the observer's slip estimate ``rope_slip_m``
  over a window W, d(t) = ŝ(t) − ŝ(t − W). The estimate separates car position against
  rotor angle · r from the rope stretch, so a slide of the rope appears in it within the
  filter's response (~0.1 s). Threshold: k_s · σ_d + c · |Δx|, with σ_d the robust scatter
  of d over the log and c · |Δx| an allowance for rope creep (creep per metre c times the
  car's travel over the window).
* **load change during a trip**: the change of the load estimate over a window,
  L̂(t) − L̂(t − W); alarms only while the car travels at constant speed through the whole
  window (the load changes at the landings normally, and while the car accelerates the
  estimate moves with the rope transients). Threshold: k_L · robust scatter of that change
  over the log's whole travel. The observer is run with a load random walk of
  :data:`MONITOR_LOAD_WALK_KG` (the default 0.2 kg/√s assumes one load per log and would
  follow a change over tens of seconds).
* **load change from the accelerometer's residual** (``load_innovation``): the mean of
  the car accelerometer's normalised innovation over 0.2 s while the car travels; a load
  change shows in it at once. Threshold: k_a · its robust scatter over the log's travel.
* **rope stiffness loss**: a one-parameter fit of the rope's Young's modulus to the log by
  :func:`hoisttwin.analysis.identify.identify` (the twin closed-loop on the scenario's
  reference: the log must be of the machine's reference trips). Alarm when the fitted
  modulus is below the machine file's by more than k_E · σ_E (the fit's σ, from the
  channels' measured noise) plus the twin-gap allowance :data:`STIFFNESS_GAP` (the analytic
  twin fits a MuJoCo log of the nominal rope 0.6–0.8 % off, docs/identify.md).
  The fit is also scanned for *when* the modulus changed (:func:`stiffness_change_point`):
  the residuals at the one-modulus optimum are split at every sample time into a modulus
  before and one after, each by the linearised fit on the Jacobian of the modulus (no
  further simulation); the split that explains most of the residuals is the change's time,
  and the moduli before and after it are refitted by least squares on each part.
* **brake drag** while the car travels: the change over a window of the torque offset
  estimated by a second observer whose offset walks fast (:data:`BRAKE_DRAG_OFFSET_WALK_NM`)
  and whose load walks at the observer's default (so that a dragging brake, which changes
  the drive's torque but not the rope tensions, goes to the offset, not the load), signed by
  the direction of travel (a drag opposes the motion). Threshold: k_b · its robust scatter
  over the log's travel.
* **brake torque** from a brake test log (a ``brake_command`` column, ``hoisttwin synth
  --brake-test``): the drive's torque against the closed brake, above the torque that held
  the car before the brake closed, up to the first movement of the sheave (the rotor
  encoder); its σ from the torque channel's measured noise. Alarm when the estimate minus
  k_B σ is below the machine's required holding torque (:func:`required_brake_torque`,
  EN 81-20 5.9.2.2.2 as docs/safety_chain.md §4). Logs without a brake command keep the
  refusal (:data:`BRAKE_REFUSAL`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hoisttwin.analysis.observer import Observer, ObserverNoise, ObserverResult
from hoisttwin.params import HoistParams, ParameterError

__all__ = ["MonitorSettings", "DetectorResult", "MonitorResult", "DETECTORS", "monitor_log",
           "detect_slip", "detect_load_change", "detect_load_innovation", "detect_stiffness",
           "brake_refusal", "detect_brake_drag", "detect_brake_torque", "required_brake_torque",
           "stiffness_change_point", "BRAKE_DRAG_OFFSET_WALK_NM", "is_brake_test",
           "score", "robust_sigma", "lagged_change", "MONITOR_LOAD_WALK_KG", "STIFFNESS_GAP",
           "BRAKE_REFUSAL", "read_injected", "MAX_FIT_CHI_SQUARE", "MONITOR_OFFSET_WALK_NM"]

FloatArray = NDArray[np.float64]

#: Detector names -> (unit of the statistic, one-line description).
DETECTORS: dict[str, tuple[str, str]] = {
    "rope_slip": ("m", "change of the observer's rope slip estimate over the window"),
    "load_change": ("kg", "change of the observer's load estimate over the window, while "
                          "the car travels"),
    "load_innovation": ("-", "mean of the car accelerometer's normalised innovation over "
                             "the window, while the car travels (a load change, or anything "
                             "else that changes the car's dynamics)"),
    "rope_stiffness": ("-", "relative change of the rope's Young's modulus fitted to the "
                            "log (identify) against the machine file's"),
    "brake_drag": ("N·m", "change of the torque offset estimated by an observer whose "
                          "offset walks fast, over the window, signed by the direction of "
                          "travel, while the car travels (a dragging brake)"),
    "brake_torque": ("N·m", "holding torque of the brake from a brake test log (drive "
                            "torque against the closed brake up to the sheave's first "
                            "movement) against the machine's required torque"),
}
#: Random walk of the torque offset in the brake-drag detector's observer, N·m/√s: a 300
#: N·m drag moves its offset by ~230 N·m within 0.5 s, while on clean logs its 1 s change
#: scatters by ~10 N·m (measured, docs/monitor.md). Its load walks at the observer's
#: default 0.2 kg/√s, so that the drag is not taken for a load change.
BRAKE_DRAG_OFFSET_WALK_NM = 20.0
#: Random walk of the load in the monitor's observer, kg/√s: fast enough to follow a load
#: change within ~1 s, while the robust scatter of its 1 s change on clean trips stays at
#: a few kg (measured, docs/monitor.md).
MONITOR_LOAD_WALK_KG = 5.0
#: Random walk of the torque offset in the monitor's observer, N·m/√s: a sensor offset
#: drifts slowly. (Against the observer's default 0.2 N·m/√s it made no measured difference
#: to the load change of a +150 kg log: 33.4 against 33.5 kg over 1 s.)
MONITOR_OFFSET_WALK_NM = 0.01
#: Allowance for the gap between the analytic twin (which the fit runs) and the plant, as a
#: fraction of the modulus: the fit of a MuJoCo log of the nominal rope is 0.6–0.8 % off
#: (docs/identify.md §3); 2 % is the issue's recovery tolerance.
STIFFNESS_GAP = 0.02
#: Largest reduced χ² of the stiffness fit for its σ to mean anything: the fits of logs
#: of the reference give 0.8–0.95 (docs/identify.md §3); a log of other trips fits far worse.
MAX_FIT_CHI_SQUARE = 3.0
#: Why the brake detector does not run, and what log it needs.
BRAKE_REFUSAL = ("brake_torque: not run: needs a brake test log — the car at rest, the "
                 "brake closed and the drive's torque ramped against it, with the brake "
                 "command as a column (brake_command, 0/1; 'hoisttwin synth --brake-test' "
                 "makes one, docs/monitor.md)")


@dataclass(frozen=True)
class MonitorSettings:
    """The detectors' windows and factors (thresholds are these × the measured scatter).

    Parameters
    ----------
    slip_window_s : float
        Window W of the slip change, s.
    slip_k : float
        Threshold factor on the robust scatter of the slip change.
    creep_m_per_m : float
        Rope creep allowed, m of slip per m of car travel (2e-4: the synthetic compare logs'
        creep, docs/measured_data.md §6).
    load_window_s : float
        Window of the load change, s.
    load_k : float
        Threshold factor on the robust scatter of the load change during travel.
    moving_speed_m_s : float
        The car travels where |estimated car speed| exceeds this, m/s.
    cruise_speed_change_m_s : float
        The car travels at constant speed where its estimated speed changed by less than
        this over the load window, m/s.
    innovation_window_s : float
        Window of the accelerometer innovation's mean, s.
    innovation_k : float
        Threshold factor on the robust scatter of that mean during travel.
    settle_s : float
        No alarm within this time of the log's first sample, s (the filter's start).
    merge_s : float
        Exceedances closer than this are one alarm, s.
    stiffness_k : float
        Threshold factor on the fitted modulus' σ.
    stiffness_gap : float
        Model-gap allowance of the stiffness detector, fraction of the modulus.
    drag_window_s : float
        Window of the brake drag's offset change, s.
    drag_k : float
        Threshold factor on the robust scatter of that change during travel.
    brake_k : float
        Factor on the brake test estimate's σ: alarm when estimate − k·σ < required.
    brake_move_counts : float
        The sheave has moved once the rotor angle left its value at the brake's closing by
        more than this many encoder steps (the smallest step of the logged angle).
    brake_average_s : float
        Centred moving average of the torque in the brake test, s.
    """

    slip_window_s: float = 0.5
    slip_k: float = 6.0
    creep_m_per_m: float = 2e-4
    load_window_s: float = 1.0
    load_k: float = 8.0
    moving_speed_m_s: float = 0.1
    cruise_speed_change_m_s: float = 0.05
    innovation_window_s: float = 0.2
    innovation_k: float = 8.0
    settle_s: float = 1.0
    merge_s: float = 2.0
    stiffness_k: float = 5.0
    stiffness_gap: float = STIFFNESS_GAP
    drag_window_s: float = 1.0
    drag_k: float = 8.0
    brake_k: float = 3.0
    brake_move_counts: float = 2.0
    brake_average_s: float = 0.1

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"monitor setting {name} = {value!r}: expected a "
                                     "finite number ≥ 0")
        for name in ("slip_window_s", "load_window_s", "slip_k", "load_k", "stiffness_k",
                     "innovation_window_s", "innovation_k", "drag_window_s", "drag_k",
                     "brake_move_counts", "brake_average_s"):
            if getattr(self, name) <= 0:
                raise ParameterError(f"monitor setting {name} = {getattr(self, name)!r}: "
                                     "expected > 0")


@dataclass
class DetectorResult:
    """One detector on one log.

    Attributes
    ----------
    name : str
        Key of :data:`DETECTORS`.
    unit : str
        Unit of the statistic, its threshold and the alarms' values.
    ran : bool
        Whether it ran (else ``reason`` says why not).
    reason : str or None
        Why it did not run.
    threshold : float or None
        The threshold (its smallest value where it varies with time).
    derivation : str
        How the threshold was derived, with the numbers.
    alarms : list of dict
        ``time_s``, ``value``, ``threshold`` of each alarm (its first exceeding sample).
    time_s, statistic, threshold_series : ndarray or None
        The statistic over the log and its threshold (for the figure).
    extra : dict
        Detector-specific numbers (the fit's estimate, σ, …).
    """

    name: str
    unit: str
    ran: bool
    reason: str | None = None
    threshold: float | None = None
    derivation: str = ""
    alarms: list[dict[str, float]] = field(default_factory=list)
    time_s: FloatArray | None = None
    statistic: FloatArray | None = None
    threshold_series: FloatArray | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary (without the series)."""
        return {"ran": self.ran, "reason": self.reason, "unit": self.unit,
                "description": DETECTORS[self.name][1], "threshold": self.threshold,
                "threshold_derivation": self.derivation, "alarms": self.alarms,
                "alarm_count": len(self.alarms), **self.extra}


@dataclass
class MonitorResult:
    """The detectors on one log, and the observer run they watched."""

    path: str
    detectors: dict[str, DetectorResult]
    observer: ObserverResult | None
    scoring: dict[str, Any] | None = None

    def alarms(self) -> list[dict[str, Any]]:
        """Every alarm, in time order, with its detector and unit."""
        rows = [{"time_s": a["time_s"], "detector": d.name, "value": a["value"],
                 "threshold": a["threshold"], "unit": d.unit}
                for d in self.detectors.values() for a in d.alarms]
        return sorted(rows, key=lambda r: (r["time_s"], r["detector"]))


# -- statistics ----------------------------------------------------------------------------
def robust_sigma(x: FloatArray) -> float:
    """1.4826 · median absolute deviation of the finite values (σ of Gaussian noise; a few
    fault samples do not move it)."""
    v = np.asarray(x, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan")
    return float(1.4826 * np.median(np.abs(v - np.median(v))))


def lagged_change(t: FloatArray, x: FloatArray, window_s: float) -> FloatArray:
    """x(t) − x(t − W) at every sample (x interpolated linearly at t − W; NaN before the
    first sample is W old)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    back = np.interp(t - window_s, t, x)
    out = x - back
    out[t - window_s < t[0]] = np.nan
    return out


def _episodes(t: FloatArray, value: FloatArray, threshold: FloatArray, allowed: FloatArray,
              merge_s: float) -> list[dict[str, float]]:
    """Alarms: the first sample of each run of |value| > threshold (where allowed); runs that
    start within ``merge_s`` of the previous run's end are the same alarm."""
    over = allowed & np.isfinite(value) & (np.abs(value) > threshold)
    idx = np.flatnonzero(over)
    alarms: list[dict[str, float]] = []
    last_t = -math.inf
    for i in idx:
        if t[i] - last_t > merge_s:
            alarms.append({"time_s": float(t[i]), "value": float(value[i]),
                           "threshold": float(threshold[i])})
        last_t = t[i]
    return alarms


# -- detectors -------------------------------------------------------------------------------
def detect_slip(result: ObserverResult, settings: MonitorSettings | None = None
                ) -> DetectorResult:
    """Rope slip on the sheave from the observer's slip estimate (module docstring)."""
    st = settings or MonitorSettings()
    unit = DETECTORS["rope_slip"][0]
    if "car_position_m" not in result.summary.get("channels_used", ()):
        return DetectorResult("rope_slip", unit, False,
                              reason="rope_slip: not run: needs car_position_m beside the "
                                     "rotor encoder (the slip is unobservable without it)")
    t = result.time_s
    d = lagged_change(t, result["rope_slip_m"], st.slip_window_s)
    travel = np.abs(lagged_change(t, result["car_position_m"], st.slip_window_s))
    allowed = t >= t[0] + st.settle_s
    sigma = robust_sigma(d[allowed])
    thr = st.slip_k * sigma + st.creep_m_per_m * np.nan_to_num(travel)
    alarms = _episodes(t, d, thr, allowed, st.merge_s)
    filt = float(np.median(result["rope_slip_m_sigma"][allowed]))
    return DetectorResult(
        "rope_slip", unit, True, threshold=float(st.slip_k * sigma),
        derivation=(f"{st.slip_k:g} × σ_d + {st.creep_m_per_m:g} m/m × car travel over the "
                    f"window; σ_d = {sigma * 1e3:.4f} mm, the robust scatter (1.4826·MAD) of "
                    f"d(t) = ŝ(t) − ŝ(t − {st.slip_window_s:g} s) over this log after the "
                    f"first {st.settle_s:g} s (the observer's own σ of ŝ: {filt * 1e3:.4f} "
                    "mm, from the car position's and encoder's noise)"),
        alarms=alarms, time_s=t, statistic=d, threshold_series=thr,
        extra={"window_s": st.slip_window_s, "sigma_d_m": sigma,
               "observer_slip_sigma_m": filt, "creep_allowance_m_per_m": st.creep_m_per_m})


def detect_load_change(result: ObserverResult, settings: MonitorSettings | None = None
                       ) -> DetectorResult:
    """A load change while the car travels, from the observer's load estimate."""
    st = settings or MonitorSettings()
    unit = DETECTORS["load_change"][0]
    if result.summary.get("load_given"):
        return DetectorResult("load_change", unit, False,
                              reason="load_change: not run: --load fixes the load (the "
                                     "observer then does not estimate it)")
    t = result.time_s
    dL = lagged_change(t, result["load_kg"], st.load_window_s)
    moving = np.abs(result["car_speed_m_s"]) > st.moving_speed_m_s
    # Moving through the whole window: the fraction of moving samples over it is 1.
    dt = float(np.median(np.diff(t)))
    n = max(1, int(round(st.load_window_s / dt)))
    run = np.convolve(moving.astype(float), np.ones(n + 1), "full")[:t.size]
    through = run >= n + 1 - 0.5
    # At constant speed only: while the car accelerates the load estimate moves with the
    # rope transients by tens of kg (short trips: no alarm could be told from them).
    cruising = np.abs(lagged_change(t, result["car_speed_m_s"], st.load_window_s)) \
        < st.cruise_speed_change_m_s
    travel = through & (t >= t[0] + st.settle_s)
    allowed = travel & cruising
    if allowed.sum() < 20:
        return DetectorResult("load_change", unit, False,
                              reason=f"load_change: not run: the car travels at constant "
                                     f"speed through a {st.load_window_s:g} s window on "
                                     "fewer than 20 samples of this log (no trip with a "
                                     "constant-speed phase)")
    # The scatter over the whole travel (accelerations too): the thesis' trips cruise for
    # ~1.2 s each, too few samples to measure it on, and a fault inside them would inflate it.
    sigma = robust_sigma(dL[travel])
    thr = np.full(t.size, st.load_k * sigma)
    alarms = _episodes(t, dL, thr, allowed, st.merge_s)
    return DetectorResult(
        "load_change", unit, True, threshold=float(st.load_k * sigma),
        derivation=(f"{st.load_k:g} × σ_ΔL; σ_ΔL = {sigma:.3f} kg, the robust scatter "
                    f"(1.4826·MAD) of ΔL(t) = L̂(t) − L̂(t − {st.load_window_s:g} s) over "
                    f"this log's travel ({int(travel.sum())} samples with the car faster than "
                    f"{st.moving_speed_m_s:g} m/s through the window); alarms only at "
                    f"constant speed ({int(allowed.sum())} samples with the speed changed by "
                    f"< {st.cruise_speed_change_m_s:g} m/s over the window); the "
                    f"observer's load walks at {MONITOR_LOAD_WALK_KG:g} kg/√s"),
        alarms=alarms, time_s=t, statistic=np.where(allowed, dL, np.nan),
        threshold_series=thr,
        extra={"window_s": st.load_window_s, "sigma_change_kg": sigma,
               "load_walk_kg_per_sqrt_s": MONITOR_LOAD_WALK_KG})


def detect_load_innovation(result: ObserverResult, settings: MonitorSettings | None = None
                           ) -> DetectorResult:
    """A change of the car's dynamics while it travels, from the accelerometer's residual.

    The statistic is the mean of the car accelerometer's normalised innovation over
    ``innovation_window_s``; the threshold ``innovation_k`` × its robust scatter over the
    log's travel. A load change makes the car's acceleration differ from the filter's
    prediction at once, before the load estimate has moved (docs/monitor.md §2).
    """
    st = settings or MonitorSettings()
    name = "load_innovation"
    unit = DETECTORS[name][0]
    inn = result.innovations.get("car_accel_m_s2")
    if inn is None:
        return DetectorResult(name, unit, False,
                              reason=f"{name}: not run: needs car_accel_m_s2 (the car "
                                     "accelerometer)")
    t = result.time_s
    dt = float(np.median(np.diff(t)))
    n = max(1, int(round(st.innovation_window_s / dt)))
    x = np.nan_to_num(inn)  # gated samples count as 0: a spike does not raise an alarm
    mean = np.convolve(x, np.ones(n) / n, "full")[:t.size]  # the n samples ending at t
    mean[:n - 1] = np.nan
    moving = np.abs(result["car_speed_m_s"]) > st.moving_speed_m_s
    through = np.convolve(moving.astype(float), np.ones(n), "full")[:t.size] >= n - 0.5
    travel = through & (t >= t[0] + st.settle_s)
    if travel.sum() < 20:
        return DetectorResult(name, unit, False,
                              reason=f"{name}: not run: the car travels on fewer than 20 "
                                     "samples of this log (no trip)")
    sigma = robust_sigma(mean[travel])
    thr = np.full(t.size, st.innovation_k * sigma)
    alarms = _episodes(t, mean, thr, travel, st.merge_s)
    return DetectorResult(
        name, unit, True, threshold=float(st.innovation_k * sigma),
        derivation=(f"{st.innovation_k:g} × σ_m; σ_m = {sigma:.4f}, the robust scatter "
                    "(1.4826·MAD) of the mean normalised innovation of car_accel_m_s2 over "
                    f"{st.innovation_window_s:g} s, over this log's travel "
                    f"({int(travel.sum())} samples with the car faster than "
                    f"{st.moving_speed_m_s:g} m/s through the window)"),
        alarms=alarms, time_s=t, statistic=np.where(travel, mean, np.nan),
        threshold_series=thr,
        extra={"window_s": st.innovation_window_s, "sigma_mean_innovation": sigma})


def detect_stiffness(path: str, params: HoistParams, load_kg: float,
                     settings: MonitorSettings | None = None, *,
                     column_map: Mapping[str, str] | None = None,
                     scales: Mapping[str, float] | None = None) -> DetectorResult:
    """Rope stiffness loss by a one-parameter fit of the modulus (module docstring)."""
    from hoisttwin.analysis.identify import identify

    st = settings or MonitorSettings()
    unit = DETECTORS["rope_stiffness"][0]
    key = "rope.youngs_modulus_Pa"
    try:
        ident = identify([path], [key], params=params, load_kg=load_kg,
                         column_map=dict(column_map or {}), scales=dict(scales or {}))
    except ParameterError as exc:
        return DetectorResult("rope_stiffness", unit, False,
                              reason=f"rope_stiffness: not run: {exc}")
    chi2 = float(ident.reduced_chi_square)
    if not chi2 <= MAX_FIT_CHI_SQUARE:
        return DetectorResult("rope_stiffness", unit, False,
                              reason=f"rope_stiffness: not run: the twin on the machine's "
                                     f"reference does not fit {path} (χ²/dof = {chi2:.3g} > "
                                     f"{MAX_FIT_CHI_SQUARE:g}): expected a log of the "
                                     "reference trips of the machine file with one load and "
                                     "no slip (a slip or a load change also spoils the fit)")
    e_file = float(params.rope.youngs_modulus_Pa)
    e_fit, e_sig = float(ident.estimates[0]), float(ident.sigmas[0])
    change = e_fit / e_file - 1.0
    rel_sig = e_sig / e_file if math.isfinite(e_sig) else math.inf
    thr = st.stiffness_k * rel_sig + st.stiffness_gap
    t_end = float(ident.logs[0].time_s[-1])
    cp = stiffness_change_point(ident, e_file, st)
    # A change within the log: the modulus after the split, against its own σ.
    split = (cp is not None and cp["chi_square_explained"] >= st.stiffness_k ** 2)
    if split:
        # The linearised moduli of the split are poor far from the whole-log fit (the rope
        # mode's phase is not linear in E): refit each part by least squares on the twin
        # (the twin runs from the start with the part's modulus; offsets eliminated over
        # the part).
        t0_log, t1_log = float(ident.logs[0].time_s[0]), float(ident.logs[0].time_s[-1])
        tau = float(ident.time_offsets_s[0])
        for side, span in (("before", (t0_log, cp["change_time_s"])),
                           ("after", (cp["change_time_s"], t1_log))):
            try:
                part = identify([path], [key], params=params, load_kg=load_kg,
                                column_map=dict(column_map or {}),
                                scales=dict(scales or {}), align=tau, time_window_s=span)
            except ParameterError as exc:
                cp[f"refit_{side}"] = f"not refitted: {exc}"
                continue
            cp[f"relative_change_{side}"] = float(part.estimates[0]) / e_file - 1.0
            cp[f"relative_sigma_{side}"] = float(part.sigmas[0]) / e_file
            cp[f"refit_{side}"] = "least squares on the part (twin from the start)"
    after_low = bool(split and cp["relative_change_after"] < -(
        st.stiffness_k * cp["relative_sigma_after"] + st.stiffness_gap))
    alarms = []
    if change < -thr or after_low:
        t_alarm = cp["change_time_s"] if split else t_end
        value = cp["relative_change_after"] if after_low else change
        alarms = [{"time_s": float(t_alarm), "value": float(value), "threshold": -thr}]
    return DetectorResult(
        "rope_stiffness", unit, True, threshold=-thr,
        derivation=(f"alarm when E_fit/E_file − 1 < −({st.stiffness_k:g} × σ_E/E + "
                    f"{st.stiffness_gap:g}), or when the modulus after the change-point "
                    "split is below the file's by more than its own "
                    f"{st.stiffness_k:g} σ + {st.stiffness_gap:g}; σ_E = {e_sig / 1e9:.3f} "
                    "GPa from the fit's covariance, the residuals weighted by each channel's "
                    f"white-noise σ measured on the log; {st.stiffness_gap:g}: the analytic "
                    "twin's gap to the plant (docs/identify.md §3). The alarm's time is the "
                    "change point (the split that explains ≥ "
                    f"{st.stiffness_k ** 2:g} of χ²), else the log's end; it is known only "
                    "once the whole log is fitted"),
        alarms=alarms,
        extra={"youngs_modulus_fit_Pa": e_fit, "youngs_modulus_sigma_Pa": e_sig,
               "youngs_modulus_file_Pa": e_file, "relative_change": change,
               "load_kg_used": load_kg, "change_point": cp,
               "change_point_significant": bool(split),
               "reduced_chi_square": float(ident.reduced_chi_square)})


def stiffness_change_point(ident: Any, e_file_Pa: float, settings: MonitorSettings | None
                           = None) -> dict[str, Any] | None:
    """When the rope modulus changed, from a one-modulus fit (:func:`identify
    <hoisttwin.analysis.identify.identify>` with the key ``rope.youngs_modulus_Pa`` only).

    The fit's scaled residuals r and the modulus' Jacobian column j (per row, with each
    row's log time and channel) give, for a split at time t_c, the linearised refit of two
    moduli, one before and one after t_c: the columns j·[t < t_c] and j·[t ≥ t_c], each
    with the channel's mean projected out where the fit eliminates a constant offset (the
    encoder zeros and the torque offset: a step of the car's stretch at t_c would otherwise
    shift the part before with the offset), solved by the 2 × 2 normal equations. The split
    that explains most χ² is the change; each part must hold at least 5 % of Σ j² (a sliver
    of the log is not a modulus). Covariance s²·G⁻¹ with s² the fit's reduced χ². Linear in
    the modulus' *effect*, which is taken as local in time: the rope's stretch follows its
    tension within the rope mode's period.

    Returns
    -------
    dict or None
        ``change_time_s`` (log time), the relative changes against ``e_file_Pa`` before and
        after and their σ, ``chi_square_explained``; None when the fit holds no rows.
    """
    rows = getattr(ident, "rows", None) or {}
    if not rows or rows["residual"].size < 10 or len(ident.logs) != 1:
        return None
    t_all = np.asarray(rows["time_s"], dtype=float)
    blocks = np.asarray(rows["block"])
    offset_block = np.asarray(rows["block_offset"], dtype=bool)
    x_hat = float(rows["x"][0])
    key = ident.keys[0]
    # One log: every channel block holds the same sample times, in time order.
    t = t_all[blocks == blocks[0]]
    nt = t.size
    # The channels without an eliminated offset only (the speeds): the modulus' effect on
    # the angle and position channels is cumulative (the speed loop's error integrates, and
    # their offset is projected over the whole log), on the speeds it is local in time.
    keys_b = np.array([b for b in np.unique(blocks) if not offset_block[b]])
    if keys_b.size == 0:
        return None
    r = np.stack([rows["residual"][blocks == b] for b in keys_b])
    j = np.stack([rows["jacobian"][blocks == b, 0] for b in keys_b])
    off = offset_block[keys_b][:, None].astype(float)
    n_c = float(nt)
    A = np.cumsum(r * j, axis=1)          # Σ_{k ≤ i} r j, per channel
    B = np.cumsum(j * j, axis=1)
    S = np.cumsum(j, axis=1)
    At, Bt, St = A[:, -1:], B[:, -1:], S[:, -1:]
    Ab, Aa = A.sum(0), (At - A).sum(0)
    Sb, Sa = S, St - S
    Gbb = (B - off * Sb**2 / n_c).sum(0)
    Gaa = ((Bt - B) - off * Sa**2 / n_c).sum(0)
    Gba = (-off * Sb * Sa / n_c).sum(0)
    Btot = float(Bt.sum())
    ok = (B.sum(0) >= 0.05 * Btot) & (Btot - B.sum(0) >= 0.05 * Btot)
    ok[-1] = False
    det = Gbb * Gaa - Gba**2
    ok &= det > 0
    if not ok.any() or not Btot > 0:
        return None
    with np.errstate(divide="ignore", invalid="ignore"):
        # χ² explained by the two moduli: [Ab Aa] G⁻¹ [Ab Aa]ᵀ (the one-modulus fit left
        # Σ r j ≈ 0, so the single modulus explains nothing more).
        gain = (Gaa * Ab**2 - 2 * Gba * Ab * Aa + Gbb * Aa**2) / det
    gain[~ok] = -np.inf
    i = int(np.argmax(gain))
    s2 = float(ident.reduced_chi_square)
    inv = np.array([[Gaa[i], -Gba[i]], [-Gba[i], Gbb[i]]]) / det[i]
    delta = -inv @ np.array([Ab[i], Aa[i]])
    cov = s2 * inv
    per = abs(key.per_unit())

    def rel(x: float) -> float:
        return float(key.value(x)) / e_file_Pa - 1.0

    return {"change_time_s": float(0.5 * (t[i] + t[i + 1])),
            "relative_change_before": rel(x_hat + delta[0]),
            "relative_change_after": rel(x_hat + delta[1]),
            "relative_sigma_before": float(math.sqrt(cov[0, 0]) * per / e_file_Pa),
            "relative_sigma_after": float(math.sqrt(cov[1, 1]) * per / e_file_Pa),
            "chi_square_explained": float(gain[i] / s2),
            "method": "linearised two-moduli split of the one-modulus fit's residuals on the "
                      "modulus' Jacobian column (channel offsets projected out), the split "
                      "of largest χ² explained (docs/monitor.md)"}


def required_brake_torque(params: HoistParams) -> dict[str, Any]:
    """The static holding torque the machine's brake must have, N·m (brake test criterion).

    From :func:`hoisttwin.plant.safety.brake_set_check` (EN 81-20 5.9.2.2.2 as the project
    reads it, docs/safety_chain.md §4): each set alone must slow the car going down with
    rated load at its worst position, sliding at ``kinetic_ratio`` × its static torque, so a
    set needs a static torque above imbalance / kinetic_ratio; the sets are equal and a
    brake test applies them together (one friction torque): ``sets`` × that. The whole brake
    must also slow 125 % of rated load: imbalance(125 %) / kinetic_ratio. The larger of the
    two is required.

    Raises
    ------
    ParameterError
        Without a ``[brake]`` section.
    """
    from hoisttwin.plant.safety import brake_set_check

    chk = brake_set_check(params)
    if chk is None:
        raise ParameterError("brake_torque: the machine file has no [brake] section: "
                             "expected one (the required torque is the brake's)")
    k = float(chk["kinetic_ratio"])
    sets = int(chk["sets"])
    one = chk["one_set_rated_load"]
    full = chk["all_sets_125_percent"]
    per_set = float(one["imbalance_torque_N_m"]) / k
    one_rule = sets * per_set
    rule_125 = float(full["imbalance_torque_N_m"]) / k
    return {"required_N_m": max(one_rule, rule_125), "sets": sets, "kinetic_ratio": k,
            "one_set_rule_N_m": one_rule, "per_set_N_m": per_set,
            "rated_125_percent_N_m": rule_125,
            "rated_load_imbalance_N_m": float(one["imbalance_torque_N_m"]),
            "imbalance_125_percent_N_m": float(full["imbalance_torque_N_m"]),
            "worst_car_position_m": float(one["car_position_m"]),
            "derivation": (f"max({sets} sets × {one['imbalance_torque_N_m']:.0f} N·m / "
                           f"{k:g} (one set alone slows the car with rated load, EN 81-20 "
                           f"5.9.2.2.2), {full['imbalance_torque_N_m']:.0f} N·m / {k:g} "
                           "(the whole brake, 125 % of rated load)); imbalances at the "
                           f"worst car position {one['car_position_m']:+.1f} m "
                           "(plant.safety.brake_set_check, docs/safety_chain.md §4)")}


def is_brake_test(log: Any) -> bool:
    """Whether the log is a brake test: a ``brake_command`` column that is 1 somewhere."""
    cmd = log.columns.get("brake_command")
    return cmd is not None and bool(np.any(cmd == 1.0))


def detect_brake_torque(log: Any, params: HoistParams, settings: MonitorSettings | None = None
                        ) -> DetectorResult:
    """The brake's holding torque from a brake test log (module docstring).

    The torque T0 that held the car before the brake closed is the mean of the drive's
    torque over the last second before the command; with the brake closed the torque
    beyond it, s·(T − T0) (s the sign of the ramp), is carried by the brake. The sheave
    moves when the rotor angle leaves its value at rest by more than ``brake_move_counts``
    encoder steps. The estimate is the largest centred moving average (over
    ``brake_average_s``) of s·(T − T0) before that movement — where the brake broke away,
    or, without movement, the largest torque it held (then a lower bound). σ² = σ_T²/n_a +
    σ_T²/n_0 with σ_T the torque channel's white-noise level measured on the log
    (:func:`hoisttwin.analysis.compare.noise_level`), n_a, n_0 the samples averaged. Taking
    the largest average of a plateau biases it upwards by ~1–2 σ_T/√n_a (a few N·m).
    """
    from hoisttwin.analysis.compare import noise_level

    st = settings or MonitorSettings()
    name = "brake_torque"
    unit = DETECTORS[name][0]
    if not is_brake_test(log):
        return brake_refusal()
    for c in ("motor_torque_Nm", "rotor_angle_rad"):
        if c not in log.columns:
            return DetectorResult(name, unit, False,
                                  reason=f"{name}: not run: a brake test log needs {c} (the "
                                         "drive torque against the brake and the rotor "
                                         "encoder that shows the sheave's movement)")
    t = log.time_s
    cmd = log.columns["brake_command"]
    T = log.columns["motor_torque_Nm"]
    th = log.columns["rotor_angle_rad"]
    on = int(np.flatnonzero(cmd == 1.0)[0])
    after = np.flatnonzero(cmd[on:] == 0.0)
    off = on + int(after[0]) if after.size else t.size
    rest = np.flatnonzero((t < t[on]) & (t >= t[on] - 1.0))
    dt = float(np.median(np.diff(t)))
    n_a = max(1, int(round(st.brake_average_s / dt)))
    if rest.size < 20 or off - on < 2 * n_a + 2:
        return DetectorResult(name, unit, False,
                              reason=f"{name}: not run: the brake test log needs at least 20 "
                                     "samples of the drive holding the car before the brake "
                                     f"command (has {rest.size}) and the brake applied for "
                                     f"more than {2 * st.brake_average_s:g} s")
    sigma_T = float(noise_level(T[on:off]))
    T0 = float(np.mean(T[rest]))
    steps = np.abs(np.diff(th))
    steps = steps[steps > 0]
    q = float(steps.min()) if steps.size else 0.0
    th0 = float(np.median(th[rest]))
    moved_idx = np.flatnonzero(np.abs(th[on:off] - th0) > st.brake_move_counts * q + 1e-15)
    moved = bool(moved_idx.size)
    end = on + int(moved_idx[0]) if moved else off
    dev = T[on:end] - T0
    if dev.size < n_a + 2:
        return DetectorResult(name, unit, False,
                              reason=f"{name}: not run: the sheave moved within "
                                     f"{(end - on) * dt:.3f} s of the brake command "
                                     "(fewer samples than the torque average): the brake "
                                     "did not hold at all, or the log is not a brake test")
    ma = np.convolve(dev, np.ones(n_a) / n_a, "valid")  # centred at sample k + n_a//2
    sgn = 1.0 if ma.max() >= -ma.min() else -1.0
    k = int(np.argmax(sgn * ma))
    H = float(sgn * ma[k])
    sigma_H = float(sigma_T * math.sqrt(1.0 / n_a + 1.0 / rest.size))
    req = required_brake_torque(params)
    need = float(req["required_N_m"])
    lower = H - st.brake_k * sigma_H
    t_alarm = float(t[end] if moved else t[off - 1])
    alarms = ([{"time_s": t_alarm, "value": H, "threshold": need}] if lower < need else [])
    stat = np.full(t.size, np.nan)
    stat[on + n_a // 2:on + n_a // 2 + ma.size] = sgn * ma
    verdict = (("fails" if alarms else "passes") + f": holding torque {H:.0f} ± "
               f"{sigma_H:.0f} N·m{'' if moved else ' or more (the sheave did not move)'} "
               f"against {need:.0f} N·m required")
    return DetectorResult(
        name, unit, True, threshold=need,
        derivation=(f"alarm when H − {st.brake_k:g} σ_H < the required {need:.0f} N·m "
                    f"({req['derivation']}); H = the largest {st.brake_average_s:g} s "
                    "average of the drive torque beyond T0 (the torque that held the car in "
                    "the last second before the brake command) before the sheave moved "
                    f"(> {st.brake_move_counts:g} encoder steps of {q:.3g} rad); σ_H from "
                    f"the torque channel's noise σ_T = {sigma_T:.2f} N·m measured on the "
                    "log"),
        alarms=alarms, time_s=t, statistic=stat, threshold_series=np.full(t.size, need),
        extra={"holding_torque_N_m": H, "holding_torque_sigma_N_m": sigma_H,
               "lower_bound_only": not moved, "sheave_moved": moved,
               "sheave_moved_at_s": float(t[end]) if moved else None,
               "brake_command_on_s": float(t[on]),
               "brake_command_off_s": float(t[off - 1]),
               "held_torque_before_N_m": T0, "torque_noise_sigma_N_m": sigma_T,
               "encoder_step_rad": q, "required": req, "verdict": verdict})


def detect_brake_drag(log: Any, params: HoistParams, channels: Sequence[str],
                      load_kg: float | None = None,
                      settings: MonitorSettings | None = None) -> DetectorResult:
    """A dragging brake while the car travels (module docstring)."""
    st = settings or MonitorSettings()
    name = "brake_drag"
    unit = DETECTORS[name][0]
    if "motor_torque_Nm" not in log.columns:
        return DetectorResult(name, unit, False,
                              reason=f"{name}: not run: needs motor_torque_Nm")
    obs = Observer(params, load_kg=load_kg, channels=channels,
                   noise=ObserverNoise(offset_walk_Nm=BRAKE_DRAG_OFFSET_WALK_NM))
    res = obs.run(log)
    t = res.time_s
    d = lagged_change(t, res["torque_offset_Nm"], st.drag_window_s)
    v = res["car_speed_m_s"]
    dt = float(np.median(np.diff(t)))
    n = max(1, int(round(st.drag_window_s / dt)))
    moving = np.abs(v) > st.moving_speed_m_s
    through = np.convolve(moving.astype(float), np.ones(n + 1), "full")[:t.size] >= n + 0.5
    travel = through & (t >= t[0] + st.settle_s)
    if travel.sum() < 20:
        return DetectorResult(name, unit, False,
                              reason=f"{name}: not run: the car travels through a "
                                     f"{st.drag_window_s:g} s window on fewer than 20 samples "
                                     "of this log (no trip)")
    # A drag opposes the motion: travelling down (v < 0) the drive's torque, and with it the
    # offset the observer sees, falls (measured: a 300 N·m drag moved it by −230 N·m).
    stat = np.where(travel, np.sign(v) * d, np.nan)
    sigma = robust_sigma(stat[travel])
    thr = np.full(t.size, st.drag_k * sigma)
    alarms = _episodes(t, np.where(stat > 0, stat, 0.0), thr, travel, st.merge_s)
    return DetectorResult(
        name, unit, True, threshold=float(st.drag_k * sigma),
        derivation=(f"{st.drag_k:g} × σ_Δo; σ_Δo = {sigma:.3f} N·m, the robust scatter "
                    "(1.4826·MAD) of sign(v̂)·(ô(t) − ô(t − "
                    f"{st.drag_window_s:g} s)) over this log's travel ({int(travel.sum())} "
                    f"samples with the car faster than {st.moving_speed_m_s:g} m/s through "
                    "the window); ô: the torque offset of an observer whose offset walks at "
                    f"{BRAKE_DRAG_OFFSET_WALK_NM:g} N·m/√s and load at 0.2 kg/√s; one-sided "
                    "(a drag opposes the motion)"),
        alarms=alarms, time_s=t, statistic=stat, threshold_series=thr,
        extra={"window_s": st.drag_window_s, "sigma_change_N_m": sigma,
               "offset_walk_N_m_per_sqrt_s": BRAKE_DRAG_OFFSET_WALK_NM})


def brake_refusal() -> DetectorResult:
    """The brake detector, refused (:data:`BRAKE_REFUSAL`)."""
    return DetectorResult("brake_torque", DETECTORS["brake_torque"][0], False,
                          reason=BRAKE_REFUSAL)


# -- one log ---------------------------------------------------------------------------------
def monitor_log(log: Any, params: HoistParams, *, load_kg: float | None = None,
                detectors: Sequence[str] = tuple(DETECTORS),
                settings: MonitorSettings | None = None,
                column_map: Mapping[str, str] | None = None,
                scales: Mapping[str, float] | None = None) -> MonitorResult:
    """Run the observer and the chosen detectors on one log.

    Parameters
    ----------
    log : MeasuredLog
        The log (:func:`hoisttwin.io.measured.read_logs`).
    params : HoistParams
        The machine.
    load_kg : float, optional
        The load, kg, if known (fixes it: no load-change detector then).
    detectors : sequence of str
        Keys of :data:`DETECTORS`.
    settings : MonitorSettings, optional
        Windows and factors.
    column_map, scales
        As the log was read with (the stiffness fit reads the file again).
    """
    from hoisttwin.analysis.observer import check_log_for_observer

    st = settings or MonitorSettings()
    chans = check_log_for_observer(log.path, log.columns, log.time_s.size)
    out: dict[str, DetectorResult] = {}
    if is_brake_test(log):
        # The car rests against the closed brake: the observer's plant has no brake, and
        # the trips' detectors have no trip to watch.
        for name in detectors:
            if name not in DETECTORS:
                raise ParameterError(f"detector {name!r}: expected one of "
                                     f"{', '.join(DETECTORS)}")
            out[name] = (detect_brake_torque(log, params, st) if name == "brake_torque" else
                         DetectorResult(name, DETECTORS[name][0], False,
                                        reason=f"{name}: not run: a brake test log (the "
                                               "brake_command column is 1): only "
                                               "brake_torque watches it"))
        return MonitorResult(path=str(log.path), detectors=out, observer=None)
    obs = Observer(params, load_kg=load_kg, channels=chans,
                   noise=ObserverNoise(load_walk_kg=MONITOR_LOAD_WALK_KG,
                                       offset_walk_Nm=MONITOR_OFFSET_WALK_NM))
    result = obs.run(log)
    for name in detectors:
        if name == "brake_drag":
            out[name] = detect_brake_drag(log, params, chans, load_kg, st)
        elif name == "rope_slip":
            out[name] = detect_slip(result, st)
        elif name == "load_change":
            out[name] = detect_load_change(result, st)
        elif name == "load_innovation":
            out[name] = detect_load_innovation(result, st)
        elif name == "rope_stiffness":
            # The fit holds one load over the log: the final estimate of the observer with
            # its default noise (load within 20 kg, docs/observer.md). The monitor's
            # observer, whose load walks fast, ended 60–85 kg high on 320 kg logs, which
            # biased the modulus by ~4 points.
            if load_kg is not None:
                load = float(load_kg)
            else:
                load = float(Observer(params, channels=chans).run(log).summary[
                    "load_estimate_kg"])
            load = min(max(load, 0.0), params.car.max_load_kg)
            out[name] = detect_stiffness(log.path, params, load, st, column_map=column_map,
                                         scales=scales)
        elif name == "brake_torque":
            out[name] = detect_brake_torque(log, params, st)
        else:
            raise ParameterError(f"detector {name!r}: expected one of {', '.join(DETECTORS)}")
    return MonitorResult(path=str(log.path), detectors=out, observer=result)


# -- scoring against a synthetic log's truth -----------------------------------------------
def read_injected(log_path: str | Path) -> dict[str, Any] | None:
    """The sidecar ``<stem>.json`` of a ``hoisttwin synth`` log, or None."""
    p = Path(log_path).with_suffix(".json")
    if not p.is_file():
        return None
    try:
        data = json.loads(p.read_text("utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("synthetic") else None


def score(result: MonitorResult, injected: Mapping[str, Any], truth: Mapping[str, Any],
          params: HoistParams, *, settings: MonitorSettings | None = None
          ) -> dict[str, Any]:
    """Detection delay and false alarms of each detector against the injected faults.

    An alarm within [fault start, fault end + ``merge_s`` + window] (log time) detects that
    fault; the delay is from the fault's start. Every other alarm is false. The log time of a
    fault is its model time plus the log's clock offset (``time_s − model_time_s`` of the
    truth file). A stiffness fault is the simulated rope's modulus below the machine file's
    by more than 1 %.
    """
    st = settings or MonitorSettings()
    tt = np.asarray(truth["time_s"], dtype=float)
    offset = float(np.median(tt - np.asarray(truth["model_time_s"], dtype=float)))
    kinds = {"rope_slip": "slip", "load_change": "load", "load_innovation": "load",
             "brake_drag": "brake"}
    windows = {"rope_slip": st.slip_window_s, "load_change": st.load_window_s,
               "load_innovation": st.innovation_window_s, "brake_drag": st.drag_window_s}
    out: dict[str, Any] = {"clock_offset_s": offset}
    for name, det in result.detectors.items():
        if not det.ran:
            continue
        if name in kinds:
            faults = [f for f in injected.get("faults", []) if f.get("kind") == kinds[name]]
            rows, used = [], set()
            for f in faults:
                a0 = f["start_s"] + offset
                a1 = f["end_s"] + offset + st.merge_s + windows[name]
                hit = [a for a in det.alarms if a0 <= a["time_s"] <= a1]
                used.update(id(a) for a in hit)
                rows.append({"fault": f, "start_log_s": a0, "detected": bool(hit),
                             "delay_s": float(hit[0]["time_s"] - a0) if hit else None})
            false = [a for a in det.alarms if id(a) not in used]
            out[name] = {"faults": rows, "false_alarms": len(false),
                         "false_alarm_times_s": [a["time_s"] for a in false]}
        elif name == "rope_stiffness":
            e_log = injected.get("rope_youngs_modulus_end_Pa",
                                 injected.get("rope_youngs_modulus_Pa"))
            if e_log is None:
                continue
            change = float(e_log) / float(params.rope.youngs_modulus_Pa) - 1.0
            fault = change < -0.01
            drops = [f for f in injected.get("faults", []) if f.get("kind") == "stiffness"]
            row = {"true_relative_change": change, "fault": fault,
                   "detected": bool(det.alarms) if fault else None,
                   "false_alarms": 0 if fault else len(det.alarms),
                   "estimate_error": (None if drops
                                      else det.extra["relative_change"] - change)}
            if drops and det.alarms:
                t_true = drops[0]["start_s"] + offset
                row["true_change_log_s"] = t_true
                row["change_time_error_s"] = float(det.alarms[0]["time_s"] - t_true)
            cp = det.extra.get("change_point")
            if drops and cp is not None:
                row["estimate_error_after"] = cp["relative_change_after"] - change
            out[name] = row
        elif name == "brake_torque":
            test = injected.get("brake_test")
            if test is None:
                continue
            true_t = float(test["brake_torque_N_m"])
            need = float(det.extra["required"]["required_N_m"])
            weak = true_t < need
            out[name] = {"true_holding_torque_N_m": true_t, "required_N_m": need,
                         "weak": weak, "alarm": bool(det.alarms),
                         "correct": bool(det.alarms) == weak,
                         "estimate_error_N_m": (det.extra["holding_torque_N_m"] - true_t
                                                if det.extra["sheave_moved"] else None),
                         "lower_bound_only": det.extra["lower_bound_only"]}
    return out
