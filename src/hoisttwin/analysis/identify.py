"""Parameter identification: machine-file values fitted to measured logs by least squares.

``hoisttwin identify`` (docs/identify.md). The twin is the analytic backend (the compiled
plant core, :func:`hoisttwin.plant.simulate.simulate` with ``"analytic"``), run closed-loop
on the scenario's reference exactly as ``hoisttwin compare`` runs it. For a parameter vector
θ the residual of every log sample k and channel c is

    r = (y_measured,c(t_k) − y_simulated,c(t_k − τ_log; θ) − o_log,c) / σ_log,c

with σ the channel's white-noise level estimated from the log itself
(:func:`hoisttwin.analysis.compare.noise_level`), τ the log's clock offset and o a constant
zero offset of the channel (positions and torque: encoder zero, torque-sensor offset). The
offsets o enter linearly and are eliminated by projection (each channel's mean residual is
removed: variable projection), the clock offsets τ are fitted with θ (their Jacobian columns
are the simulated signals' time derivatives, no re-simulation). θ is fitted in dimensionless
form (value / initial value, or value / a unit scale where the initial value is 0) by
:func:`scipy.optimize.least_squares` (trust-region reflective, bounded by each key's
plausible range), with a central-difference Jacobian over the simulation (relative step
:data:`DIFF_STEP`: the integrator's own error must stay far below the change it measures).

The covariance is ``(JᵀJ)⁻¹ s²`` with J the Jacobian at the optimum and s² the reduced χ²
(Σr² / (m − n)): with honest noise levels s² ≈ 1; a larger s² widens the intervals by the
model's misfit. The 95 % interval is ±1.96 σ. Keys whose correlation exceeds
:data:`SEPARATION_CORRELATION` in magnitude, or a Jacobian whose column-normalised condition
number exceeds :data:`MAX_CONDITION`, are reported as not separable by the log.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hoisttwin.analysis.compare import check_units, estimate_time_offset, noise_level
from hoisttwin.io.measured import AUX_SIGNALS, GRID_S, MIN_ROWS, MeasuredLog, read_logs
from hoisttwin.params import HoistParams, ParameterError, thesis_params
from hoisttwin.plant.scenario import Scenario

__all__ = ["IdentifyKey", "Identification", "identify", "check_free_keys", "machine_file_text",
           "SCENARIO_KEYS", "SEPARATION_CORRELATION", "MAX_CONDITION", "DIFF_STEP",
           "NOISE_FLOOR", "OFFSET_CHANNELS", "JITTER_STEP", "MAX_RELATIVE_SIGMA"]

FloatArray = NDArray[np.float64]

#: Keys that are not in the machine file but of the scenario, fittable as well: name ->
#: (unit, additive scale of the dimensionless unknown, plausible (low, high) or None for
#: the machine file's load range). The balance-torque error is the controller's, not the
#: machine's: it goes to summary.json only, not to identified.toml.
SCENARIO_KEYS: dict[str, tuple[str, float, tuple[float, float] | None]] = {
    "balance_torque_error_N_m": ("N·m", 1000.0, (-2e4, 2e4)),
    "load_kg": ("kg", 500.0, None),
}
#: Relative step of the integrator-jitter measurement (reported in summary.json): no key's
#: own effect over it is visible, only the integrator's changed step sequence. A key whose
#: Jacobian step changes the residuals by not much more than that jitter has a σ that the
#: jitter, not the log, sets (docs/identify.md §4).
JITTER_STEP = 1e-7
#: |correlation| above which two estimates are reported as not separable by the log.
SEPARATION_CORRELATION = 0.95
#: Condition number of the column-normalised Jacobian above which the fit is ill-conditioned
#: (the data then fix only combinations of the keys).
MAX_CONDITION = 1e6
#: Largest relative σ (σ / |estimate|) of an estimate the log determines: beyond it the key
#: is flagged ``reliable: false`` (the 95 % interval then spans more than ±98 % of the value,
#: sign included).
MAX_RELATIVE_SIGMA = 0.5
#: Relative step of the central differences over the simulation (of the dimensionless
#: unknown ≈ 1): the analytic model's integration error (rtol 1e-8, position atol 1e-8 m) is
#: ~1e-7 m while a 1e-3 change of the rope modulus moves the car by ~3e-6 m at the bottom.
DIFF_STEP = 2e-2
#: Smallest noise level per channel, in its unit: a noise-free (or quantisation-free) log
#: would otherwise weigh a channel infinitely.
NOISE_FLOOR: dict[str, float] = {"rotor_angle_rad": 1e-7, "rotor_speed_rad_s": 1e-6,
                                 "car_position_m": 1e-7, "car_speed_m_s": 1e-6,
                                 "car_accel_m_s2": 1e-5, "motor_torque_Nm": 1e-3}
#: Channels whose constant offset is unknown (encoder zeros, torque-sensor offset): it is
#: eliminated, so that it neither biases nor is mistaken for a parameter.
OFFSET_CHANNELS = ("rotor_angle_rad", "car_position_m", "motor_torque_Nm")
#: z of the two-sided 95 % interval of a normal estimate.
Z95 = 1.959963984540054


@dataclass(frozen=True)
class IdentifyKey:
    """One fitted key: where it lives, its unit and how it is made dimensionless.

    ``value = initial · x`` (``multiplicative``) or ``value = initial + scale · (x − 1)``,
    so that the unknown x starts at 1 either way.
    """

    key: str
    unit: str
    initial: float
    scale: float
    multiplicative: bool
    low: float
    high: float
    machine_file: bool

    def value(self, x: float) -> float:
        """The key's value for the dimensionless unknown ``x``."""
        return self.initial * x if self.multiplicative else self.initial + self.scale * (x - 1)

    def per_unit(self) -> float:
        """d value / d x."""
        return self.initial if self.multiplicative else self.scale

    def x_bounds(self) -> tuple[float, float]:
        """Bounds of x from the key's plausible range (a little inside, so that x = 1 fits)."""
        if self.multiplicative:
            lo, hi = self.low / self.initial, self.high / self.initial
        else:
            lo = 1.0 + (self.low - self.initial) / self.scale
            hi = 1.0 + (self.high - self.initial) / self.scale
        lo, hi = min(lo, hi), max(lo, hi)
        return min(lo, 1.0 - 1e-9), max(hi, 1.0 + 1e-9)


def _field_of(params: HoistParams, key: str) -> tuple[Any, dataclasses.Field] | None:
    sec, _, name = key.partition(".")
    obj = getattr(params, sec, None)
    if obj is None or not dataclasses.is_dataclass(obj) or not name:
        return None
    for f in dataclasses.fields(obj):
        if f.name == name:
            return obj, f
    return None


def check_free_keys(keys: Sequence[str], params: HoistParams, *, load_kg: float | None,
                    balance_torque_error_N_m: float = 0.0) -> list[IdentifyKey]:
    """Validate ``--free`` keys and describe each as an :class:`IdentifyKey`.

    Parameters
    ----------
    keys : sequence of str
        Machine-file keys ``section.name`` (e.g. ``rope.youngs_modulus_Pa``) or one of
        :data:`SCENARIO_KEYS`.
    params : HoistParams
        The machine the fit starts from (its values are the initial guesses).
    load_kg : float or None
        The known load; ``None`` makes ``load_kg`` a free key (added if not given).
    balance_torque_error_N_m : float
        Initial balance-torque error, N·m.

    Raises
    ------
    ParameterError
        A key given twice, unknown, not a real number (text, list, whole-number count), or
        ``load_kg`` free while ``--load`` is given.
    """
    out: list[IdentifyKey] = []
    keys = [k.strip() for k in keys]
    if load_kg is None and "load_kg" not in keys:
        keys.append("load_kg")
    if not keys or any(not k for k in keys):
        raise ParameterError("--free: expected one or more keys section.name separated by "
                             "commas, e.g. rope.youngs_modulus_Pa")
    for key in keys:
        if any(o.key == key for o in out):
            raise ParameterError(f"--free {key}: given twice: expected each key once")
        if key in SCENARIO_KEYS:
            unit, scale, plausible = SCENARIO_KEYS[key]
            if key == "load_kg":
                if load_kg is not None:
                    raise ParameterError("--free load_kg: the load is given (--load "
                                         f"{load_kg:g}): expected one or the other")
                initial = 0.5 * params.car.max_load_kg
                plausible = (0.0, params.car.max_load_kg)
            else:
                initial = float(balance_torque_error_N_m)
            assert plausible is not None
            out.append(IdentifyKey(key, unit, initial, scale, False, plausible[0], plausible[1],
                                   machine_file=False))
            continue
        found = _field_of(params, key)
        if found is None:
            raise ParameterError(f"--free {key}: unknown parameter: expected a machine-file key "
                                 "section.name as in 'hoisttwin params' (e.g. "
                                 "rope.youngs_modulus_Pa) or one of "
                                 f"{', '.join(SCENARIO_KEYS)}")
        obj, f = found
        value = getattr(obj, f.name)
        md = f.metadata
        if md.get("choices") or md.get("sequence") or isinstance(value, (bool, str, tuple)) \
                or not isinstance(value, float):
            raise ParameterError(f"--free {key} = {value!r}: not a real-valued parameter: "
                                 "expected a key with a number in a unit (not text, a list or "
                                 "a whole-number count)")
        low, high = md["low"], md["high"]
        if md.get("plausible") is not None:
            low, high = max(low, md["plausible"][0]), min(high, md["plausible"][1])
        unit = md["unit"] or "-"
        if value != 0.0:
            lo = max(low, 1e-6 * abs(value)) if low >= 0 and value > 0 else low
            out.append(IdentifyKey(key, unit, float(value), abs(value), True, lo, high,
                                   machine_file=True))
        else:  # a zero start: additive, on a scale of the plausible range
            span = high - low if math.isfinite(high - low) else 1.0
            out.append(IdentifyKey(key, unit, 0.0, max(1e-3 * span, 1e-12), False, low, high,
                                   machine_file=True))
    return out


@dataclass
class Identification:
    """The result of :func:`identify` (summary via :meth:`summary`)."""

    keys: list[IdentifyKey]
    estimates: FloatArray
    sigmas: FloatArray
    correlation: FloatArray
    condition_number: float
    reduced_chi_square: float
    time_offsets_s: list[float]
    time_offset_sigmas_s: list[float]
    channel_stats: dict[str, dict[str, Any]]
    params: HoistParams
    scenario: Scenario
    logs: list[MeasuredLog]
    fit: dict[str, Any]
    residual_series: dict[str, dict[str, FloatArray]] = field(default_factory=dict)
    #: The scaled residuals at the optimum, their log times (s) and the Jacobian columns of
    #: the keys (d r / d x, x the dimensionless unknown: value = initial · x, or initial +
    #: scale · x for a zero start), row by row — for a linearised refit on a part of the
    #: log (the monitor's change-point scan of the rope modulus).
    rows: dict[str, FloatArray] = field(default_factory=dict)

    @property
    def synthetic(self) -> bool:
        """Whether any log is marked SYNTHETIC."""
        return any(log.synthetic for log in self.logs)

    def not_separable(self) -> list[dict[str, Any]]:
        """Pairs of keys whose |correlation| exceeds :data:`SEPARATION_CORRELATION`."""
        out = []
        n = len(self.keys)
        for i in range(n):
            for j in range(i + 1, n):
                c = self.correlation[i, j]
                if np.isfinite(c) and abs(c) > SEPARATION_CORRELATION:
                    out.append({"keys": [self.keys[i].key, self.keys[j].key],
                                "correlation": float(c)})
        return out

    def undetermined(self) -> list[str]:
        """Keys without a finite σ (no effect on the residuals at all), or with σ larger
        than the value itself (the log does not fix them)."""
        return [k.key for k, v, s in zip(self.keys, self.estimates, self.sigmas, strict=True)
                if not np.isfinite(s) or (v != 0 and s > abs(v))]

    def reliability(self) -> dict[str, tuple[bool, str | None]]:
        """Per key: (reliable, reason when not).

        Not reliable: no finite σ (the log does not see the key); a relative σ above
        :data:`MAX_RELATIVE_SIGMA` (for a key whose unknown is additive, from a zero
        start, the σ against its plausible range's scale is used where the estimate is 0);
        or a fit whose column-normalised condition number exceeds :data:`MAX_CONDITION`,
        for the keys in a pair whose |correlation| exceeds :data:`SEPARATION_CORRELATION`
        (the log fixes only their combination), or every key when no pair explains it.
        """
        out: dict[str, tuple[bool, str | None]] = {}
        pairs = self.not_separable()
        ill = bool(self.condition_number > MAX_CONDITION)
        in_pair = {k for p in pairs for k in p["keys"]}
        for k, v, s in zip(self.keys, self.estimates, self.sigmas, strict=True):
            if not np.isfinite(s):
                out[k.key] = (False, "no finite σ: the logs do not move the residuals with "
                                     "this key")
                continue
            rel = s / abs(v) if v != 0 else math.inf
            if rel > MAX_RELATIVE_SIGMA:
                out[k.key] = (False, f"relative σ {rel:.3g} > {MAX_RELATIVE_SIGMA:g}: the "
                                     "logs do not determine it")
                continue
            if ill and (k.key in in_pair or not pairs):
                partners = sorted({q for p in pairs if k.key in p["keys"] for q in p["keys"]}
                                  - {k.key})
                with_ = f" (with {', '.join(partners)})" if partners else ""
                out[k.key] = (False, f"ill-conditioned fit: condition number "
                                     f"{self.condition_number:.3g} > {MAX_CONDITION:g}; the "
                                     f"logs fix only a combination{with_}")
                continue
            out[k.key] = (True, None)
        return out

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: each estimate under its key (value, sigma, ci95, unit,
        reliable and, when not, why)."""
        est: dict[str, Any] = {}
        reliable = self.reliability()
        for k, v, s in zip(self.keys, self.estimates, self.sigmas, strict=True):
            fin = bool(np.isfinite(s))
            est[k.key] = {
                "value": float(v), "sigma": float(s) if fin else None,
                "ci95": [float(v - Z95 * s), float(v + Z95 * s)] if fin else None,
                "unit": k.unit, "initial": k.initial,
                "relative_sigma": float(s / abs(v)) if fin and v != 0 else None,
                "change_from_initial": (float(v / k.initial - 1.0) if k.initial != 0
                                        else float(v - k.initial)),
                "in_machine_file": k.machine_file,
                "written_to_machine_file": bool(k.machine_file and fin
                                                and reliable[k.key][0]),
                "reliable": reliable[k.key][0],
                "unreliable_reason": reliable[k.key][1]}
        separable = self.not_separable()
        return {
            "command": "identify", "synthetic": self.synthetic,
            "estimates": est,
            "correlation": {"keys": [k.key for k in self.keys],
                            "matrix": [[float(c) for c in row] for row in self.correlation]},
            "not_separable": separable,
            "undetermined": self.undetermined(),
            "condition_number": float(self.condition_number),
            "ill_conditioned": bool(self.condition_number > MAX_CONDITION),
            "separation_rule": (f"|correlation| > {SEPARATION_CORRELATION} between two keys, "
                                f"or column-normalised condition number > {MAX_CONDITION:g}"),
            "unreliable": [k for k, (ok, _) in reliable.items() if not ok],
            "reliability_rule": (f"reliable: false where σ is not finite, σ/|value| > "
                                 f"{MAX_RELATIVE_SIGMA:g}, or the condition number exceeds "
                                 f"{MAX_CONDITION:g} (the keys of a pair with |correlation| "
                                 f"> {SEPARATION_CORRELATION}, or all keys if no pair)"),
            "reduced_chi_square": float(self.reduced_chi_square),
            "covariance": "(J^T J)^-1 · reduced chi-square, J at the optimum; ci95 = ±1.96 σ",
            "time_offsets_s": {log.path: {"value": float(t), "sigma": float(s)}
                               for log, t, s in zip(self.logs, self.time_offsets_s,
                                                    self.time_offset_sigmas_s, strict=True)},
            "time_convention": "t_log = t_model + offset",
            "channels": self.channel_stats,
            "fit": self.fit,
            "model": "analytic (plant core, compiled), closed loop on the scenario reference",
            "inputs": [log.describe() for log in self.logs],
            "scenario": self.scenario.describe(),
        }


def _noise_sigma(x: FloatArray, floor: float) -> float:
    """White-noise σ of a channel: :func:`~hoisttwin.analysis.compare.noise_level`, but at
    least the quantisation noise q/√12 of a quantised channel (q: the smallest step between
    samples; a rotor encoder of 2^16 counts/rev has q = 9.6e-5 rad, and the second
    differences of its counts are mostly 0, so their MAD says σ ≈ 0) and ``floor``."""
    steps = np.abs(np.diff(x))
    steps = steps[steps > 0]
    q = float(steps.min()) if steps.size else 0.0
    return max(noise_level(x), q / math.sqrt(12.0), floor)


def _set_values(params: HoistParams, keys: list[IdentifyKey], values: Sequence[float]
                ) -> tuple[HoistParams, dict[str, float]]:
    machine = {k.key: float(v) for k, v in zip(keys, values, strict=True) if k.machine_file}
    other = {k.key: float(v) for k, v in zip(keys, values, strict=True) if not k.machine_file}
    return (params.replace(machine) if machine else params), other


def identify(paths: Sequence[str | Path], free: Sequence[str], *,
             params: HoistParams | None = None, load_kg: float | None = None,
             balance_torque_error_N_m: float = 0.0, column_map: dict[str, str] | None = None,
             scales: dict[str, float] | None = None, align: str | float = "auto",
             duration_s: float | None = None, case_options: dict[str, Any] | None = None,
             channels: Sequence[str] | None = None,
             max_nfev: int = 60, progress: Any = None,
             time_window_s: tuple[float, float] | None = None) -> Identification:
    """Fit the ``free`` keys to the logs (module docstring).

    Parameters
    ----------
    paths : sequence of path
        Logs of the scenario's reference (docs/measured_data.md).
    free : sequence of str
        Keys to fit (:func:`check_free_keys`).
    params : HoistParams, optional
        The machine the fit starts from (default: the thesis machine).
    load_kg : float, optional
        The load, kg; without it the load is fitted too.
    balance_torque_error_N_m : float
        The controller's balance-torque error, N·m (initial value if it is free).
    column_map, scales
        As for ``hoisttwin compare`` (``--map``, ``--scale``).
    align : "auto", "none" or float
        Initial clock offsets: estimated against the reference, 0, or this value (s); they
        are refined in the fit either way.
    duration_s : float, optional
        Simulated time, s (default: the longest log's span, at most 3600 s).
    case_options : dict, optional
        More :func:`hoisttwin.build_case` keywords (``start``, ``controller``, ``coupling``).
    channels : sequence of str, optional
        Channels whose residuals are fitted (default: the logs' encoder channels,
        :data:`~hoisttwin.io.measured.LOG_SIGNALS`; ``car_accel_m_s2`` and
        ``motor_torque_Nm`` on request).
    max_nfev : int
        Most evaluations of the residual by the optimiser.
    progress : callable, optional
        Called with one line per evaluation.
    time_window_s : (float, float), optional
        Fit only the samples of this span of log time, s (the twin still runs from the
        start; the offsets are eliminated over the span). The monitor's stiffness detector
        fits the modulus per half trip with it.

    Raises
    ------
    ParameterError
        Bad keys, logs, or a log too short to identify anything (before any simulation).
    """
    from scipy.interpolate import CubicSpline
    from scipy.optimize import least_squares

    from hoisttwin.plant.scenario import build_case
    from hoisttwin.plant.simulate import simulate

    base = params if params is not None else thesis_params()
    keys = check_free_keys(free, base, load_kg=load_kg,
                           balance_torque_error_N_m=balance_torque_error_N_m)
    logs = read_logs(paths, column_map, scales)
    opts = dict(case_options or {})
    span = max(float(log.time_s[-1] - log.time_s[0]) for log in logs)
    duration = float(duration_s) if duration_s is not None else min(3600.0, max(span, 1.0))
    load0 = load_kg if load_kg is not None else next(k.initial for k in keys
                                                     if k.key == "load_kg")

    def scenario_for(values: Sequence[float]) -> Scenario:
        p, other = _set_values(base, keys, values)
        return build_case(load_kg=other.get("load_kg", load0), params=p,
                          balance_torque_error_N_m=other.get("balance_torque_error_N_m",
                                                             balance_torque_error_N_m),
                          duration_s=duration, sample_interval_s=GRID_S, **opts)

    initial = [k.initial for k in keys]
    scenario0 = scenario_for(initial)
    for log in logs:
        check_units(log, scenario0)
    if align == "auto":
        taus = [estimate_time_offset(log, scenario0).offset_s for log in logs]
    else:
        taus = [0.0 if align == "none" else float(align)] * len(logs)
    # By default the encoder channels only: the analytic twin and the MuJoCo twin (and so,
    # presumably, a real machine) differ in the accelerometer and the drive torque by more
    # than their sensor noise (docs/identify.md §3), and weighted by that noise the misfit
    # would decide the estimate.
    present = (*logs[0].signals, *(a for a in AUX_SIGNALS if a in logs[0].columns))
    if channels is None:
        signals = logs[0].signals
    else:
        signals = tuple(channels)
        for c in signals:
            if c not in present:
                raise ParameterError(f"--channels {c}: not in {logs[0].path} (it has "
                                     f"{', '.join(present)})")
        if len(set(signals)) != len(signals) or not signals:
            raise ParameterError(f"--channels {','.join(signals)}: expected distinct channels")
    ref = scenario0.reference
    masks, sigma = [], []
    for log, tau in zip(logs, taus, strict=True):
        tm = log.time_s - tau
        m = (tm >= 0.0) & (tm <= duration)
        if time_window_s is not None:
            m &= (log.time_s >= time_window_s[0]) & (log.time_s <= time_window_s[1])
        moving = np.abs(ref.speed_m_s(tm[m])) > 0.1 * base.profile.speed_max_m_s \
            if m.any() else np.zeros(0, bool)
        if m.sum() < MIN_ROWS or not moving.any():
            raise ParameterError(
                f"{log.path}: {int(m.sum())} samples within the simulated 0 … {duration:g} s "
                f"after alignment (offset {tau:+.3f} s), {int(moving.sum())} of them during a "
                f"trip: expected at least {MIN_ROWS} samples covering at least one trip of the "
                "reference (a log too short to identify anything)")
        masks.append(m)
        sigma.append({s: _noise_sigma(log.columns[s][m], NOISE_FLOOR.get(s, 1e-9))
                      for s in signals})
    n_obs = sum(int(m.sum()) for m in masks) * len(signals)
    n_par = len(keys) + len(logs)
    if n_obs <= n_par:
        raise ParameterError(f"{n_obs} residuals for {n_par} unknowns: expected more samples")

    cache: dict[tuple[float, ...], dict[str, Any]] = {}
    count = {"sims": 0}

    def simulated(xp: FloatArray, sim_options: dict[str, Any] | None = None
                  ) -> dict[str, Any]:
        tag = (*(float(v) for v in xp), bool(sim_options))
        if tag not in cache:
            if len(cache) > 16:
                cache.clear()
            values = [k.value(v) for k, v in zip(keys, xp, strict=True)]
            res = simulate(scenario_for(values), "analytic", **(sim_options or {}))
            count["sims"] += 1
            # Cubic splines, not linear interpolation: the residual must be smooth in the
            # clock offset τ (a log sampled on the simulation's grid would otherwise put
            # every sample on a kink at once).
            cache[tag] = {s: CubicSpline(res.time_s, res[s]) for s in signals}
            if progress is not None:
                shown = ", ".join(f"{k.key}={v:.6g}" for k, v in zip(keys, values, strict=True))
                progress(f"[identify] simulation {count['sims']}: {shown}")
        return cache[tag]

    def parts(x: FloatArray, with_jac: bool, sim_options: dict[str, Any] | None = None
              ) -> tuple[FloatArray, FloatArray | None]:
        xp, xt = x[:len(keys)], x[len(keys):]
        sim = simulated(xp, sim_options)
        rows, jt_rows = [], []
        for li, (log, m) in enumerate(zip(logs, masks, strict=True)):
            tm = log.time_s[m] - xt[li]
            for s in signals:
                r = (log.columns[s][m] - sim[s](tm)) / sigma[li][s]
                if with_jac:
                    # d r / d τ = + dy_sim/dt / σ (the simulation is read at t_log − τ).
                    dy = sim[s](tm, 1) / sigma[li][s]
                if s in OFFSET_CHANNELS:
                    r = r - r.mean()
                    if with_jac:
                        dy = dy - dy.mean()
                rows.append(r)
                if with_jac:
                    col = np.zeros((r.size, len(logs)))
                    col[:, li] = dy
                    jt_rows.append(col)
        r_all = np.concatenate(rows)
        return r_all, (np.vstack(jt_rows) if with_jac else None)

    def fun(x: FloatArray) -> FloatArray:
        return parts(x, False)[0]

    step_change = np.zeros(len(keys))

    def jac(x: FloatArray) -> FloatArray:
        r0, jt = parts(x, True)
        J = np.empty((r0.size, x.size))
        for i in range(len(keys)):
            h = DIFF_STEP * max(abs(x[i]), 1.0)
            xa, xb = x.copy(), x.copy()
            xa[i] += h
            xb[i] -= h
            ra, rb = fun(xa), fun(xb)
            J[:, i] = (ra - rb) / (2.0 * h)
            step_change[i] = float(np.linalg.norm(ra - rb))
        J[:, len(keys):] = jt
        return J

    bounds_p = [k.x_bounds() for k in keys]
    lo = np.array([b[0] for b in bounds_p] + [-np.inf] * len(logs))
    hi = np.array([b[1] for b in bounds_p] + [np.inf] * len(logs))
    x0 = np.concatenate([np.ones(len(keys)), np.asarray(taus, float)])
    x_scale = np.concatenate([np.ones(len(keys)), np.full(len(logs), 1e-3)])
    sol = least_squares(fun, x0, jac=jac, bounds=(lo, hi), x_scale=x_scale, method="trf",
                        max_nfev=max_nfev, xtol=1e-10, ftol=1e-10, gtol=1e-10)

    J = jac(sol.x)
    r = sol.fun
    dof = max(r.size - sol.x.size, 1)
    s2 = float(r @ r / dof)
    norms = np.linalg.norm(J, axis=0)
    norms[norms == 0] = 1.0
    Jn = J / norms
    sv = np.linalg.svd(Jn, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    cov_n = np.linalg.pinv(Jn.T @ Jn, rcond=1e-15, hermitian=True)
    cov_x = cov_n / np.outer(norms, norms) * s2
    zero_cols = np.linalg.norm(J, axis=0) == 0
    d = np.sqrt(np.clip(np.diag(cov_x), 0, None))
    d[zero_cols] = np.inf
    # The integrator's jitter on the residuals: a key moved by a step far too small to have
    # an effect of its own (JITTER_STEP) still changes the integrator's step sequence, and
    # with it the residuals; a difference over the Jacobian's step must stand far above it.
    jitter = np.zeros(len(keys))
    for i in range(len(keys)):
        xa, xb = sol.x.copy(), sol.x.copy()
        xa[i] += JITTER_STEP * max(abs(sol.x[i]), 1.0)
        xb[i] -= JITTER_STEP * max(abs(sol.x[i]), 1.0)
        jitter[i] = float(np.linalg.norm(fun(xa) - fun(xb)))
    integ_noise = float(np.max(jitter)) if jitter.size else 0.0
    step_to_noise = step_change / np.maximum(jitter, 1e-300)

    with np.errstate(invalid="ignore", divide="ignore"):
        corr_x = cov_x / np.outer(d, d)
    n_k = len(keys)
    per = np.array([k.per_unit() for k in keys])
    estimates = np.array([k.value(v) for k, v in zip(keys, sol.x[:n_k], strict=True)])
    sig = d[:n_k] * np.abs(per)
    corr = corr_x[:n_k, :n_k].copy()
    corr[~np.isfinite(corr)] = np.nan
    corr[~np.isfinite(sig), :] = np.nan  # no correlation of a key the log does not see
    corr[:, ~np.isfinite(sig)] = np.nan
    np.fill_diagonal(corr, 1.0)

    row_times = np.concatenate([log.time_s[m] for log, m in zip(logs, masks, strict=True)
                                for _ in signals])
    # Each row's (log, channel) block, and whether that block's mean was projected out.
    row_block = np.concatenate([np.full(int(m.sum()), li * len(signals) + si)
                                for li, m in enumerate(masks) for si in range(len(signals))])
    rows = {"time_s": row_times, "residual": r.copy(), "jacobian": J[:, :len(keys)].copy(),
            "x": sol.x[:len(keys)].copy(), "block": row_block,
            "block_offset": np.array([s_ in OFFSET_CHANNELS for _ in logs for s_ in signals])}
    # Per-channel residuals at the optimum, in the channel's unit and scaled.
    stats: dict[str, dict[str, Any]] = {}
    series: dict[str, dict[str, FloatArray]] = {}
    pos = 0
    for li, (log, m) in enumerate(zip(logs, masks, strict=True)):
        series[log.path] = {"time_s": log.time_s[m]}
        for s in signals:
            n = int(m.sum())
            rr = r[pos:pos + n]
            pos += n
            series[log.path][s] = rr * sigma[li][s]
            st = stats.setdefault(s, {"noise_sigma": [], "rms_residual": [],
                                      "rms_residual_scaled": []})
            st["noise_sigma"].append(float(sigma[li][s]))
            st["rms_residual"].append(float(np.sqrt(np.mean((rr * sigma[li][s]) ** 2))))
            st["rms_residual_scaled"].append(float(np.sqrt(np.mean(rr ** 2))))
    # The machine file gets the estimates the log determines; a key it does not see keeps
    # its initial value (the optimiser moved it only by the integrator's noise).
    written = np.where(np.isfinite(sig), estimates, [k.initial for k in keys])
    params_fit, _ = _set_values(base, keys, written)
    fit = {"status": int(sol.status), "message": str(sol.message), "nfev": int(sol.nfev),
           "njev": int(sol.njev or 0), "simulations": count["sims"], "residuals": int(r.size),
           "unknowns": int(sol.x.size), "cost": float(sol.cost),
           "optimality": float(sol.optimality),
           "diff_step": DIFF_STEP,
           "integrator_jitter": float(integ_noise),
           "step_to_integrator_noise": {k.key: float(f) for k, f in zip(keys, step_to_noise,
                                                                        strict=True)},
           "method": "scipy.optimize.least_squares trf, bounded",
           "offsets": f"constant offsets of {', '.join(OFFSET_CHANNELS)} eliminated "
                      "(variable projection); clock offsets fitted per log"}
    ident = Identification(keys=keys, estimates=estimates, sigmas=sig, correlation=corr,
                           condition_number=cond, reduced_chi_square=s2,
                           time_offsets_s=[float(v) for v in sol.x[n_k:]],
                           time_offset_sigmas_s=[float(v) for v in d[n_k:]],
                           channel_stats=stats, params=params_fit,
                           scenario=scenario_for(list(estimates)), logs=logs, fit=fit,
                           residual_series=series, rows=rows)
    # Nor does it get an estimate flagged unreliable (a σ of 250 % is no machine value).
    reliable = ident.reliability()
    if not all(ok for ok, _ in reliable.values()):
        kept = np.where([reliable[k.key][0] for k in keys], written,
                        [k.initial for k in keys])
        ident.params, _ = _set_values(base, keys, kept)
    return ident


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else "nan"
    return str(value)


def machine_file_text(params: HoistParams, header: Sequence[str] = ()) -> str:
    """A full machine file (the layout of ``hoisttwin params``) holding ``params``.

    ``header`` lines are written first as ``#`` comments. Floats are written with ``repr``
    (the shortest text that reads back as the same double): the file loads back with
    :func:`hoisttwin.params.load_params` to the same values.
    """
    lines = [f"# {h}" if h else "#" for h in header]
    for sec, table in params.to_dict().items():
        lines.append("")
        lines.append(f"[{sec}]")
        for key, value in table.items():
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"
