"""SYNTHETIC encoder logs, for trying out ``hoisttwin compare`` — these are not measured data.

No measured data ship with the thesis (Sokka 2018). To exercise the import and comparison
pipeline end to end, :func:`synthetic_logs` turns one simulated run into logs in the format
``hoisttwin compare`` reads (docs/measured_data.md): a ``time_s`` column plus rotor angle and
speed (the encoder on the rotor axle) and car position and speed (the encoder on the car),
sampled at 5 ms. On top of the simulation it injects effects the model lacks, each with a
known value so that a test can check the pipeline recovers them:

* a **time offset**: the logger's clock runs ahead of the reference, ``t_log = t_model + τ``,
  with ``τ = time_offset_s`` plus a small per-run jitter (trigger jitter of the five runs);
* a **position offset** of each encoder: its zero is not at the top landing;
* **rope creep**: the car drifts against rotor angle · r by ``creep_m_per_m`` for every metre
  travelled (slip of the ropes on the sheave, Section 4 of the thesis);
* white **encoder noise** on every signal, and sparse large **spikes** on the speeds — many on
  the car speed, plus a burst as the car stops at the end of the run (Sections 3.1 and 4.2:
  "the velocity obtained from the car" was the noisiest signal, with "a large noise spike at
  the end of the run").

Every file says it is synthetic, in its header comment and in a sidecar JSON that also lists
the injected values. All randomness comes from one explicit ``seed``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hoisttwin.constants import DEFAULT_SAMPLE_INTERVAL_S
from hoisttwin.files import write_atomic
from hoisttwin.io.measured import LOG_SIGNALS, SYNTHETIC_MARKER
from hoisttwin.io.sensor_model import (
    FAULT_KINDS,
    NOISE_KEYS,
    BrakeDrag,
    Fault,
    LoadChange,
    SensorModel,
    SlipEpisode,
    StiffnessDrop,
    parse_fault,
)
from hoisttwin.plant.result import RunResult
from hoisttwin.version import __version__

__all__ = ["SyntheticEffects", "SyntheticLog", "synthetic_logs", "make_synthetic_logs",
           "write_logs", "SIGNALS", "SensorModel", "SlipEpisode", "FAULT_KINDS", "parse_fault",
           "measured_logs", "load_change_changes", "MEASURED_SIGNALS", "TRUTH_COLUMNS",
           "stiffness_changes", "brake_drag_case", "StiffnessDrop", "BrakeDrag",
           "brake_test_case", "BRAKE_TEST_RAMP_N_M_S",
           "NOISE_KEYS",
           "SYNTH_SAMPLE_S", "read_truth"]

#: Columns written after ``time_s``, in order, with their units: the log format of
#: :mod:`hoisttwin.analysis.compare`. Every file's first comment line carries ``SYNTHETIC_MARKER``,
#: which makes ``hoisttwin compare`` label its outputs as synthetic.
SIGNALS: dict[str, str] = {name: unit for name, (unit, _) in LOG_SIGNALS.items()}


@dataclass(frozen=True)
class SyntheticEffects:
    """Effects injected into a simulated run, with their sizes.

    The defaults are of the order the thesis describes for its measurements (Section 3.1:
    measured car position errors of ~0.1 m, steady-state errors of a few cm, noisy speeds
    with large spikes) but are otherwise invented; they are not fitted to any data.

    Parameters
    ----------
    time_offset_s : float
        Constant offset of the log clock, s: an event at model time t is logged at t + τ.
    time_jitter_s : float
        Standard deviation of an extra per-run offset, s (trigger jitter between runs).
    car_position_offset_m : float
        Car encoder zero offset, m (added to the car position).
    rotor_angle_offset_rad : float
        Rotor encoder zero offset, rad (added to the rotor angle).
    creep_m_per_m : float
        Rope creep, m of car drift per m travelled (dimensionless; positive: the car ends up
        higher than rotor angle · r says). 2e-4 gives 9.9 mm per 49.7 m trip.
    rotor_angle_noise_rad : float
        Standard deviation of white noise on the rotor angle, rad.
    car_position_noise_m : float
        Standard deviation of white noise on the car position, m.
    rotor_speed_noise_rad_s : float
        Standard deviation of white noise on the rotor speed, rad/s.
    car_speed_noise_m_s : float
        Standard deviation of white noise on the car speed, m/s.
    rotor_speed_spike_rate : float
        Probability per sample of a spike on the rotor speed (dimensionless).
    rotor_speed_spike_rad_s : float
        Largest rotor-speed spike, rad/s (magnitudes uniform in 30–100 % of it, random sign).
    car_speed_spike_rate : float
        Probability per sample of a spike on the car speed (dimensionless).
    car_speed_spike_m_s : float
        Largest car-speed spike, m/s.
    stop_burst_samples : int
        Number of extra car-speed spikes within ``stop_burst_window_s`` after the last stop.
    stop_burst_window_s : float
        Length of the window after the last trip ends that holds the burst, s.
    sample_interval_s : float
        Log sample interval, s (the thesis imported its data at 0.005 s).
    """

    time_offset_s: float = 0.35
    time_jitter_s: float = 0.01
    car_position_offset_m: float = 0.025
    rotor_angle_offset_rad: float = 0.1
    creep_m_per_m: float = 2e-4
    rotor_angle_noise_rad: float = 2e-3
    car_position_noise_m: float = 1e-3
    rotor_speed_noise_rad_s: float = 0.05
    car_speed_noise_m_s: float = 0.04
    rotor_speed_spike_rate: float = 0.001
    rotor_speed_spike_rad_s: float = 1.0
    car_speed_spike_rate: float = 0.01
    car_speed_spike_m_s: float = 3.0
    stop_burst_samples: int = 20
    stop_burst_window_s: float = 0.5
    sample_interval_s: float = DEFAULT_SAMPLE_INTERVAL_S

    def __post_init__(self) -> None:
        """Check every value is finite, rates are in [0, 1] and sizes are not negative."""
        for name, value in asdict(self).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ValueError(f"{name} = {value!r}: expected a finite number")
        for name in ("time_jitter_s", "rotor_angle_noise_rad", "car_position_noise_m",
                     "rotor_speed_noise_rad_s", "car_speed_noise_m_s", "rotor_speed_spike_rad_s",
                     "car_speed_spike_m_s", "stop_burst_samples", "stop_burst_window_s"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: expected ≥ 0")
        for name in ("rotor_speed_spike_rate", "car_speed_spike_rate"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: expected 0 … 1")
        if self.sample_interval_s <= 0:
            raise ValueError(f"sample_interval_s = {self.sample_interval_s!r}: expected > 0 s")


@dataclass
class SyntheticLog:
    """One synthetic run: the log columns and what was injected.

    Attributes
    ----------
    name : str
        File stem, e.g. ``synthetic_run_1``.
    columns : dict[str, ndarray]
        ``time_s`` (s) and the :data:`SIGNALS` (SI units).
    injected : dict
        JSON-ready description: ``synthetic: true``, the source run, the effects and the
        values actually drawn for this run (time offset, spike counts).
    """

    name: str
    columns: dict[str, NDArray[np.float64]]
    injected: dict[str, Any] = field(default_factory=dict)
    #: The true states and virtual sensors on the log's time stamps (``measured_logs``
    #: only; written as ``<name>_truth.csv``).
    truth: dict[str, NDArray[np.float64]] | None = None

    def header_lines(self) -> list[str]:
        """Comment lines (without ``#``) that open the CSV file and say it is synthetic."""
        inj = self.injected
        if "sensors" in inj:
            return _measured_header(self)
        eff = inj["effects"]
        return [
            f"{SYNTHETIC_MARKER} DATA - NOT MEASURED. Generated by hoisttwin {__version__} "
            "(hoisttwin.io.synthetic) from a simulated run plus injected effects.",
            f"source: {inj['source']['model']} model, load {inj['source']['load_kg']:g} kg, "
            f"start {inj['source']['start']}, seed {inj['seed']}, run {inj['run']}",
            f"injected: time_offset_s={inj['time_offset_s']:.6f} "
            f"car_position_offset_m={eff['car_position_offset_m']:g} "
            f"rotor_angle_offset_rad={eff['rotor_angle_offset_rad']:g} "
            f"creep_m_per_m={eff['creep_m_per_m']:g}",
            f"noise (std): rotor_angle_rad={eff['rotor_angle_noise_rad']:g} "
            f"car_position_m={eff['car_position_noise_m']:g} "
            f"rotor_speed_rad_s={eff['rotor_speed_noise_rad_s']:g} "
            f"car_speed_m_s={eff['car_speed_noise_m_s']:g}; "
            f"spikes: rotor_speed {inj['spikes']['rotor_speed_rad_s']}, "
            f"car_speed {inj['spikes']['car_speed_m_s']}",
            f"all injected values: {self.name}.json",
        ]

    def write_csv(self, fh: Any) -> None:
        """Write the log as CSV (comment header, column header, rows) to a text stream."""
        for line in self.header_lines():
            fh.write(f"# {line}\n")
        names = ["time_s", *SIGNALS] if self.truth is None else list(self.columns)
        fh.write(",".join(names) + "\n")
        data = np.column_stack([self.columns[n] for n in names])
        np.savetxt(fh, data, delimiter=",", fmt="%.9g")


def synthetic_logs(result: RunResult, runs: int = 5, seed: int = 0,
                   effects: SyntheticEffects | None = None) -> list[SyntheticLog]:
    """Make ``runs`` synthetic encoder logs from one simulated run.

    Parameters
    ----------
    result : RunResult
        The simulated run the logs start from (any backend, any sample interval).
    runs : int
        Number of logs (the thesis measured each load case five times).
    seed : int
        Seed of all random draws (noise, spikes, jitter); the same seed gives the same logs.
    effects : SyntheticEffects, optional
        Sizes of the injected effects; the defaults when omitted.

    Returns
    -------
    list of SyntheticLog
        Logs covering log time 0 … duration at ``effects.sample_interval_s``. Where the
        shifted model time falls before 0 s or after the end, the run's first or last state
        is held (the car is at rest there).

    Raises
    ------
    ValueError
        If ``runs`` < 1.
    """
    eff = effects or SyntheticEffects()
    if isinstance(runs, bool) or int(runs) != runs or runs < 1:
        raise ValueError(f"runs = {runs!r}: expected a whole number ≥ 1")
    t_sim = result.time_s
    duration = float(t_sim[-1])
    n = int(round(duration / eff.sample_interval_s)) + 1
    t_log = np.arange(n) * eff.sample_interval_s
    sim = {k: result[k] for k in SIGNALS}
    # Distance travelled by the car, m: ∫|v| dt (trapezoid); the creep grows with it.
    speed = np.abs(sim["car_speed_m_s"])
    travelled = np.concatenate(([0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1])
                                                 * np.diff(t_sim))))
    last_stop_s = max((tr.end_s for tr in result.scenario.reference.trips), default=duration)
    streams = np.random.SeedSequence(seed).spawn(int(runs))
    logs = []
    for i, stream in enumerate(streams, start=1):
        rng = np.random.default_rng(stream)
        tau = eff.time_offset_s + eff.time_jitter_s * rng.standard_normal()
        t_model = t_log - tau
        cols = {k: np.interp(t_model, t_sim, v) for k, v in sim.items()}
        creep = eff.creep_m_per_m * np.interp(t_model, t_sim, travelled)
        creep_rate = eff.creep_m_per_m * np.abs(cols["car_speed_m_s"])
        cols["car_position_m"] += eff.car_position_offset_m + creep
        cols["car_speed_m_s"] += creep_rate
        cols["rotor_angle_rad"] += eff.rotor_angle_offset_rad
        noise = {"rotor_angle_rad": eff.rotor_angle_noise_rad,
                 "car_position_m": eff.car_position_noise_m,
                 "rotor_speed_rad_s": eff.rotor_speed_noise_rad_s,
                 "car_speed_m_s": eff.car_speed_noise_m_s}
        for k, sigma in noise.items():
            cols[k] += sigma * rng.standard_normal(n)
        spikes = {
            "rotor_speed_rad_s": _add_spikes(rng, cols["rotor_speed_rad_s"],
                                             rng.random(n) < eff.rotor_speed_spike_rate,
                                             eff.rotor_speed_spike_rad_s),
        }
        car_mask = rng.random(n) < eff.car_speed_spike_rate
        burst_window = np.flatnonzero((t_model >= last_stop_s)
                                      & (t_model < last_stop_s + eff.stop_burst_window_s))
        if burst_window.size and eff.stop_burst_samples:
            k = min(int(eff.stop_burst_samples), burst_window.size)
            car_mask[rng.choice(burst_window, size=k, replace=False)] = True
        spikes["car_speed_m_s"] = _add_spikes(rng, cols["car_speed_m_s"], car_mask,
                                              eff.car_speed_spike_m_s)
        injected = {
            "synthetic": True,
            "note": "SYNTHETIC data made from a simulation; not a measurement of any machine",
            "generator": f"hoisttwin {__version__} hoisttwin.io.synthetic.synthetic_logs",
            "seed": int(seed), "run": i, "runs": int(runs),
            "source": {"model": result.model, **result.scenario.describe()},
            "effects": asdict(eff),
            "time_offset_s": float(tau),
            "time_convention": "t_log = t_model + time_offset_s",
            "spikes": spikes,
            "creep_at_end_m": float(creep[-1]),
            "columns": {"time_s": "s", **SIGNALS},
        }
        logs.append(SyntheticLog(name=f"synthetic_run_{i}",
                                 columns={"time_s": t_log, **cols}, injected=injected))
    return logs


def _add_spikes(rng: np.random.Generator, x: NDArray[np.float64], mask: NDArray[np.bool_],
                largest: float) -> int:
    """Add spikes of random sign and magnitude 30–100 % of ``largest`` where ``mask``; count."""
    k = int(mask.sum())
    x[mask] += largest * rng.uniform(0.3, 1.0, k) * rng.choice((-1.0, 1.0), k)
    return k


def make_synthetic_logs(load_kg: float | None = None, case: str | None = None, *,
                        runs: int = 5, seed: int = 0, model: str = "analytic",
                        effects: SyntheticEffects | None = None,
                        **case_options: Any) -> list[SyntheticLog]:
    """Simulate a case and turn it into synthetic logs (see :func:`synthetic_logs`).

    Parameters
    ----------
    load_kg : float, optional
        Load in the car, kg (or give ``case``).
    case : str, optional
        Named load case.
    runs, seed, effects
        As for :func:`synthetic_logs`.
    model : {"analytic", "mujoco"}
        Backend that simulates the source run.
    **case_options
        Passed to :func:`hoisttwin.build_case` (``start``, ``duration_s``, ``params``, …).
    """
    from hoisttwin.plant.scenario import build_case
    from hoisttwin.plant.simulate import simulate

    scenario = build_case(load_kg=load_kg, case=case, **case_options)
    return synthetic_logs(simulate(scenario, model), runs=runs, seed=seed, effects=effects)


def write_logs(logs: list[SyntheticLog], out_dir: str | Path) -> list[Path]:
    """Write each log as ``<name>.csv`` plus its sidecar ``<name>.json`` (atomically each).

    Parameters
    ----------
    logs : list of SyntheticLog
        From :func:`synthetic_logs`.
    out_dir : str or Path
        Output folder (created if missing).

    Returns
    -------
    list of Path
        The CSV files written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for log in logs:
        csv_path = out / f"{log.name}.csv"
        write_atomic(csv_path, log.write_csv)
        if log.truth is not None:
            write_atomic(out / f"{log.name}_truth.csv",
                         lambda fh, log=log: _write_truth(log, fh))
        write_atomic(out / f"{log.name}.json",
                     lambda fh, log=log: json.dump(log.injected, fh, indent=2))
        paths.append(csv_path)
    return paths


# -- logs in the measured format with realistic sensors and the truth beside them ----------
#: Sample interval of the source simulation for :func:`measured_logs`, s: the log's 5 ms
#: samples fall between simulation samples (clock offset), and linear interpolation of the
#: 35 Hz rope mode from 1 ms samples errs by (2π·35·0.001)²/8 ≈ 0.6 % of its amplitude.
SYNTH_SAMPLE_S = 0.001
#: Log columns of :func:`measured_logs` after ``time_s`` (run's names and units).
MEASURED_SIGNALS: dict[str, str] = {
    "rotor_angle_rad": "rad", "rotor_speed_rad_s": "rad/s", "car_position_m": "m",
    "car_speed_m_s": "m/s", "car_accel_m_s2": "m/s^2", "motor_torque_Nm": "N·m"}
#: Truth columns (run's names) beside each log, after ``time_s`` (log time) and
#: ``model_time_s``.
TRUTH_COLUMNS: dict[str, str] = {
    "car_position_m": "m", "car_speed_m_s": "m/s", "car_accel_m_s2": "m/s^2",
    "rotor_angle_rad": "rad", "rotor_speed_rad_s": "rad/s", "motor_torque_Nm": "N·m",
    "stator_vertical_m": "m", "stator_angle_rad": "rad", "counterweight_position_m": "m",
    "counterweight_speed_m_s": "m/s", "rope_tension_car_N": "N", "rope_tension_cw_N": "N",
    "rope_elongation_car_m": "m", "rope_elongation_cw_m": "m", "rope_slip_m": "m",
    "traction_ratio": "-", "load_kg": "kg", "torque_offset_Nm": "N·m",
    "brake_torque_N_m": "N·m", "rope_youngs_modulus_Pa": "Pa"}


def measured_logs(result: RunResult, runs: int = 1, seed: int = 0,
                  sensors: SensorModel | None = None,
                  faults: tuple[Fault, ...] = (),
                  brake_command_s: tuple[float, float] | None = None,
                  extra: dict[str, Any] | None = None) -> list[SyntheticLog]:
    """Logs in the measured format (docs/measured_data.md) with the truth beside them.

    Parameters
    ----------
    result : RunResult
        The simulated run (sampled at :data:`SYNTH_SAMPLE_S` or finer for accurate truth).
    runs : int
        Number of logs (independent noise, same run).
    seed : int
        Seed of every random draw.
    sensors : SensorModel, optional
        The sensor model (defaults: :class:`SensorModel`).
    faults : tuple of SlipEpisode, LoadChange, StiffnessDrop or BrakeDrag
        Faults injected. A slip episode is applied here (kinematic); the others must be in
        ``result`` already (simulated with :func:`load_change_changes`,
        :func:`stiffness_changes`, :func:`brake_drag_case`): here a load change only sets
        the truth's ``load_kg``, a stiffness drop its ``rope_youngs_modulus_Pa`` and rope
        tensions (the run derives them with the machine file's modulus).

    brake_command_s : (float, float), optional
        Model times at which the brake was commanded on and off: the log then has a
        ``brake_command`` column (1 from the first, 0 again from the second; a brake test,
        :func:`brake_test_case`).
    extra : dict, optional
        Further JSON-ready entries for each log's sidecar (the brake test's description).

    Returns
    -------
    list of SyntheticLog
        Each with ``columns`` (``time_s`` and :data:`MEASURED_SIGNALS`), ``truth``
        (``time_s``, ``model_time_s`` and :data:`TRUTH_COLUMNS`) and ``injected``.
    """
    sen = sensors or SensorModel()
    if isinstance(runs, bool) or int(runs) != runs or runs < 1:
        raise ValueError(f"runs = {runs!r}: expected a whole number ≥ 1")
    t_sim = result.time_s
    dt = sen.sample_interval_s
    duration = float(t_sim[-1])
    n = int(math.floor(duration / dt + 1e-9)) + 1
    t_log = np.arange(n) * dt
    t_model = t_log - sen.clock_offset_s

    def at(name: str) -> NDArray[np.float64]:
        return np.interp(t_model, t_sim, result[name])

    truth: dict[str, NDArray[np.float64]] = {"time_s": t_log, "model_time_s": t_model}
    for k in TRUTH_COLUMNS:
        if k in result.columns:
            truth[k] = at(k)
    # The torque as the drive logs it: the mean over the interval ending at each stamp.
    tq = result["motor_torque_Nm"]
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (tq[1:] + tq[:-1]) * np.diff(t_sim))))
    lo = np.clip(t_model - dt, t_sim[0], t_sim[-1])
    hi = np.clip(t_model, t_sim[0], t_sim[-1])
    span = hi - lo
    mean = np.where(span > 0, (np.interp(hi, t_sim, cum) - np.interp(lo, t_sim, cum))
                    / np.where(span > 0, span, 1.0), np.interp(hi, t_sim, tq))
    truth["motor_torque_Nm"] = mean
    slip = np.zeros(n)
    for f in faults:
        if not isinstance(f, SlipEpisode):
            continue
        s, sd, sdd = f.at(t_model)
        slip += s
        truth["car_position_m"] = truth["car_position_m"] - s
        truth["car_speed_m_s"] = truth["car_speed_m_s"] - sd
        truth["car_accel_m_s2"] = truth["car_accel_m_s2"] - sdd
        truth["counterweight_position_m"] = truth["counterweight_position_m"] - s
        truth["counterweight_speed_m_s"] = truth["counterweight_speed_m_s"] - sd
    truth["rope_slip_m"] = slip + (truth["rope_slip_m"] if "rope_slip_m" in truth else 0.0)
    truth["load_kg"] = np.full(n, float(result.scenario.load_kg))
    for f in faults:
        if isinstance(f, LoadChange):
            truth["load_kg"] = truth["load_kg"] + np.where(t_model >= f.time_s, f.delta_kg, 0.0)
    truth["torque_offset_Nm"] = np.full(n, sen.torque_offset_Nm)
    if "brake_torque_N_m" not in truth:  # a run without events has no brake column
        truth["brake_torque_N_m"] = np.zeros(n)
    e_file = float(result.scenario.params.rope.youngs_modulus_Pa)
    factor = np.ones(n)
    for f in sorted((f for f in faults if isinstance(f, StiffnessDrop)),
                    key=lambda f: f.time_s):
        factor = np.where(t_model >= f.time_s, f.factor, factor)
    # The run derives the tensions k·e + c·ė with the file's E·A; both k and c scale with
    # E·A in the plant (record EA), so the plant's tensions are the factor times them.
    truth["rope_tension_car_N"] = truth["rope_tension_car_N"] * factor
    truth["rope_tension_cw_N"] = truth["rope_tension_cw_N"] * factor
    truth["rope_youngs_modulus_Pa"] = e_file * factor
    tc, tw = truth["rope_tension_car_N"], truth["rope_tension_cw_N"]
    hi_t, lo_t = np.maximum(tc, tw), np.minimum(tc, tw)
    truth["traction_ratio"] = np.where(lo_t > 0, hi_t / np.where(lo_t > 0, lo_t, 1.0), np.inf)
    truth = {k: truth[k] for k in ("time_s", "model_time_s", *TRUTH_COLUMNS)}
    q = 2.0 * math.pi / sen.rotor_counts_per_rev
    streams = np.random.SeedSequence(seed).spawn(int(runs))
    logs = []
    for i, stream in enumerate(streams, start=1):
        rng = np.random.default_rng(stream)
        cols = {"time_s": t_log,
                "rotor_angle_rad": np.round(truth["rotor_angle_rad"] / q) * q,
                "rotor_speed_rad_s": truth["rotor_speed_rad_s"]
                + sen.rotor_speed_noise_rad_s * rng.standard_normal(n),
                "car_position_m": truth["car_position_m"]
                + sen.car_position_noise_m * rng.standard_normal(n),
                "car_speed_m_s": truth["car_speed_m_s"]
                + sen.car_speed_noise_m_s * rng.standard_normal(n),
                "car_accel_m_s2": truth["car_accel_m_s2"]
                + sen.car_accel_noise_m_s2 * rng.standard_normal(n),
                "motor_torque_Nm": truth["motor_torque_Nm"] + sen.torque_offset_Nm
                + sen.torque_noise_Nm * rng.standard_normal(n)}
        if brake_command_s is not None:
            on, off = brake_command_s
            cols["brake_command"] = ((t_model >= on) & (t_model < off)).astype(float)
        injected = {
            "synthetic": True,
            "note": "SYNTHETIC data made from a simulation; not a measurement of any machine",
            "generator": f"hoisttwin {__version__} hoisttwin.io.synthetic.measured_logs",
            "seed": int(seed), "run": i, "runs": int(runs),
            "source": {"model": result.model, **result.scenario.describe()},
            "load_kg": float(result.scenario.load_kg),
            # The rope as simulated (a worn rope is made with --set): what a monitor's
            # stiffness detector is scored against.
            "rope_youngs_modulus_Pa": float(result.scenario.params.rope.youngs_modulus_Pa),
            "rope_youngs_modulus_end_Pa": float(truth["rope_youngs_modulus_Pa"][-1]),
            "sensors": asdict(sen),
            "rotor_quantisation_rad": q,
            "torque_sample": "mean over the sample interval that ends at the time stamp",
            "time_convention": "t_log = t_model + clock_offset_s",
            "faults": [f.describe() for f in faults],
            "columns": {"time_s": "s", **MEASURED_SIGNALS,
                        **({"brake_command": "-"} if brake_command_s is not None else {})},
            **(extra or {}),
            "truth_file": f"synthetic_run_{i}_truth.csv",
            "truth_columns": {"time_s": "s", "model_time_s": "s", **TRUTH_COLUMNS},
        }
        logs.append(SyntheticLog(name=f"synthetic_run_{i}", columns=cols, injected=injected,
                                 truth=truth))
    return logs


def load_change_changes(result_scenario: Any, faults: tuple[Fault, ...]
                        ) -> list[tuple[float, str, float]]:
    """The MuJoCo twin's record changes (:meth:`MujocoTwin.run
    <hoisttwin.plant.mujoco_twin.MujocoTwin.run>`) that make the load changes of ``faults``.

    The car side's fixed mass ``M2FIX`` (car + load + the masses hanging below it, kg) is
    set to its value at the start plus the sum of the changes so far.
    """
    from hoisttwin.plant.ropes import RopeModel

    sc = result_scenario
    base = RopeModel(sc.params, sc.load_kg).car_side_fixed_kg
    changes, total = [], 0.0
    for f in sorted((f for f in faults if isinstance(f, LoadChange)), key=lambda f: f.time_s):
        total += f.delta_kg
        changes.append((f.time_s, "M2FIX", base + total))
    return changes


def stiffness_changes(result_scenario: Any, faults: tuple[Fault, ...]
                      ) -> list[tuple[float, str, float]]:
    """The MuJoCo twin's record changes that make the stiffness drops of ``faults``: the
    record's ``EA`` (E·A of the ropes, N) set to the machine file's times each drop's factor
    (the factors of successive drops multiply)."""
    from hoisttwin.plant.ropes import RopeModel

    sc = result_scenario
    base = float(RopeModel(sc.params, sc.load_kg).EA_N)
    changes, factor = [], 1.0
    for f in sorted((f for f in faults if isinstance(f, StiffnessDrop)),
                    key=lambda f: f.time_s):
        factor *= f.factor
        changes.append((f.time_s, "EA", base * factor))
    return changes


def brake_drag_case(params: Any, faults: tuple[Fault, ...]
                    ) -> tuple[list[tuple[float, str]], dict[str, float]]:
    """Events and parameter overrides that make the brake drags of ``faults``.

    Returns ``(events, overrides)`` for :func:`hoisttwin.plant.scenario.build_case`: a
    ``brake`` event ``brake.delay_s`` before each drag's start and a ``release_brake`` at its
    end; ``brake.torque_N_m`` = drag / ``brake.kinetic_ratio`` (one drag torque per run: the
    plant's brake has one torque).

    Raises
    ------
    ParameterError
        Without a ``[brake]`` section, for drags of different torques, overlapping drags,
        or a drag that starts before the brake's delay.
    """
    from hoisttwin.params import ParameterError

    drags = sorted((f for f in faults if isinstance(f, BrakeDrag)), key=lambda f: f.start_s)
    if not drags:
        return [], {}
    b = params.brake
    if b is None:
        raise ParameterError("--fault brake:…: the machine file has no [brake] section "
                             "(torque_N_m, delay_s, rise_time_s): expected one")
    if len({f.torque_N_m for f in drags}) > 1:
        raise ParameterError("--fault brake:…: drags of different torques: expected one drag "
                             "torque per run (the plant's brake has one torque)")
    events: list[tuple[float, str]] = []
    for prev, f in zip([None, *drags[:-1]], drags, strict=True):
        if f.start_s - b.delay_s < 0:
            raise ParameterError(f"--fault brake:{f.start_s:g}:…: starts before the brake's "
                                 f"delay ({b.delay_s:g} s): expected START_S ≥ {b.delay_s:g}")
        if prev is not None and f.start_s - b.delay_s <= prev.end_s:
            raise ParameterError(f"--fault brake:{f.start_s:g}:…: overlaps the drag ending at "
                                 f"{prev.end_s:g} s (with the brake's delay {b.delay_s:g} s)")
        events += [(f.start_s - b.delay_s, "brake"), (f.end_s, "release_brake")]
    return events, {"brake.torque_N_m": drags[0].torque_N_m / b.kinetic_ratio}


def _fault_text(f: dict[str, Any]) -> str:
    if f["kind"] == "slip":
        return f"slip {f['slip_m'] * 1e3:g} mm {f['start_s']:g}–{f['end_s']:g} s"
    if f["kind"] == "load":
        return f"load {f['delta_kg']:+g} kg at {f['start_s']:g} s"
    if f["kind"] == "stiffness":
        return f"rope modulus ×{f['factor']:g} at {f['start_s']:g} s"
    return f"brake drag {f['torque_N_m']:g} N·m {f['start_s']:g}–{f['end_s']:g} s"


def _measured_header(log: SyntheticLog) -> list[str]:
    inj = log.injected
    sen = inj["sensors"]
    faults = "; ".join(_fault_text(f) for f in inj["faults"]) or "none"
    return [
        f"{SYNTHETIC_MARKER} DATA - NOT MEASURED. Generated by hoisttwin {__version__} "
        "(hoisttwin synth) from a simulated run plus a sensor model.",
        f"source: {inj['source']['model']} model, load {inj['load_kg']:g} kg, seed "
        f"{inj['seed']}, run {inj['run']}",
        f"sensors: rotor {sen['rotor_counts_per_rev']} counts/rev, noise (std) rotor_speed "
        f"{sen['rotor_speed_noise_rad_s']:g} rad/s, car_position {sen['car_position_noise_m']:g}"
        f" m, car_speed {sen['car_speed_noise_m_s']:g} m/s, car_accel "
        f"{sen['car_accel_noise_m_s2']:g} m/s^2, torque {sen['torque_noise_Nm']:g} N·m; "
        f"torque offset {sen['torque_offset_Nm']:g} N·m; clock offset "
        f"{sen['clock_offset_s']:g} s",
        f"faults: {faults}",
        f"truth: {log.name}_truth.csv; all injected values: {log.name}.json",
    ]


def _write_truth(log: SyntheticLog, fh: Any) -> None:
    assert log.truth is not None
    fh.write(f"# {SYNTHETIC_MARKER} TRUTH of {log.name}.csv (time_s = log time)\n")
    names = list(log.truth)
    fh.write(",".join(names) + "\n")
    np.savetxt(fh, np.column_stack([log.truth[k] for k in names]), delimiter=",", fmt="%.10g")


def read_truth(path: str | Path) -> dict[str, NDArray[np.float64]]:
    """Read a ``<name>_truth.csv`` written by :func:`write_logs` (columns by name)."""
    from hoisttwin.params import ParameterError

    try:
        with open(path, encoding="utf-8") as fh:
            lines = [ln for ln in fh if ln.strip() and not ln.startswith("#")]
        names = lines[0].strip().split(",") if lines else []
        data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    except (OSError, ValueError, IndexError) as exc:
        raise ParameterError(f"{path}: cannot read the truth file ({str(exc)[:120]})") \
            from None
    if "time_s" not in names or data.shape[1] != len(names):
        raise ParameterError(f"{path}: expected a truth file of hoisttwin synth (a header "
                             "with time_s, one value per column)")
    return {n: data[:, i].copy() for i, n in enumerate(names)}


# -- a service brake test ----------------------------------------------------------------
#: Timeline of :func:`brake_test_case`, s of model time: the car rests held by the drive
#: (brake lifted) until the brake command; the ramp starts this long after the brake's torque
#: has fully risen; the reached torque is held, then taken off, then the brake is lifted.
BRAKE_TEST_REST_S = 1.5
BRAKE_TEST_SETTLE_S = 0.5
BRAKE_TEST_HOLD_S = 0.5
#: Ramp rate of the drive's torque against the closed brake, N·m/s: at the log's 5 ms one
#: sample is 5 N·m of ramp, far below the torque channel's 25 N·m noise, and the thesis
#: machine's 1.5 × 3179 N·m test torque is reached in 4.8 s.
BRAKE_TEST_RAMP_N_M_S = 1000.0
#: Step of the drive's torque staircase, s (the plant's drive_fault events; a drive sets its
#: torque reference once per control period).
BRAKE_TEST_STEP_S = 0.005


def brake_test_case(params: Any, load_kg: float, test_torque_N_m: float, *,
                    ramp_N_m_s: float = BRAKE_TEST_RAMP_N_M_S,
                    start_position_m: float = 0.0) -> dict[str, Any]:
    """The events of a service brake test (static torque test against the closed brake).

    The car rests at a landing with ``load_kg``, held by the drive with the brake lifted;
    the brake is commanded at :data:`BRAKE_TEST_REST_S`; once its torque has risen the drive
    ramps its torque at ``ramp_N_m_s`` *in the direction the load pulls* — through the point
    where the drive no longer holds the load at all (the brake alone holds it: the "drive
    off, brake holding" check) — on to ``test_torque_N_m`` beyond the torque that held the
    car, holds it, takes it off and lifts the brake. A brake weaker than the test torque
    slips: the sheave turns (the drive's speed loop, still running, then fights the slide).

    Parameters
    ----------
    params : HoistParams
        The machine (with ``[brake]``: its ``torque_N_m`` is the brake as tested).
    load_kg : float
        Load in the car, kg (the sign of the imbalance picks the ramp's direction).
    test_torque_N_m : float
        Largest torque against the brake, N·m (beyond the holding torque of the start).
    ramp_N_m_s : float
        Ramp rate, N·m/s.
    start_position_m : float
        Car position, m (a landing).

    Returns
    -------
    dict
        ``events`` (for :func:`~hoisttwin.plant.scenario.build_case`), ``duration_s``,
        ``brake_command_s`` (command on, off: model time), ``ramp_start_s``,
        ``ramp_end_s``, ``ramp_sign`` (+1: the ramp raises the drive's torque) and
        ``test_torque_N_m``.
    """
    from hoisttwin.params import ParameterError
    from hoisttwin.plant.ropes import RopeModel

    b = params.brake
    if b is None:
        raise ParameterError("--brake-test: the machine file has no [brake] section "
                             "(torque_N_m, delay_s, rise_time_s): expected one")
    if not (math.isfinite(test_torque_N_m) and test_torque_N_m > 0):
        raise ParameterError(f"--brake-test-torque {test_torque_N_m!r}: expected > 0 N·m")
    m2, m3 = RopeModel(params, load_kg).side_masses(np.array([start_position_m]))
    # The drive holds +imbalance (positive torque lifts the car); the load pulls the car
    # down when the car side is heavier: the ramp lowers the drive's torque then.
    sign = -1.0 if float(m2[0]) >= float(m3[0]) else 1.0
    t_cmd = BRAKE_TEST_REST_S
    t_ramp = t_cmd + b.delay_s + b.rise_time_s + BRAKE_TEST_SETTLE_S
    n = int(math.ceil(test_torque_N_m / (ramp_N_m_s * BRAKE_TEST_STEP_S)))
    step = test_torque_N_m / n
    events: list[tuple[float, str, float | None]] = [(t_cmd, "brake", None)]
    events += [(t_ramp + k * BRAKE_TEST_STEP_S, "drive_fault", sign * step) for k in range(n)]
    t_end_ramp = t_ramp + (n - 1) * BRAKE_TEST_STEP_S
    t_off = t_end_ramp + BRAKE_TEST_HOLD_S
    t_lift = t_off + BRAKE_TEST_HOLD_S
    events += [(t_off, "drive_fault", -sign * step * n), (t_lift, "release_brake", None)]
    return {"events": events, "duration_s": t_lift + BRAKE_TEST_HOLD_S,
            "brake_command_s": (t_cmd, t_lift), "ramp_start_s": t_ramp,
            "ramp_end_s": t_end_ramp, "ramp_sign": sign, "test_torque_N_m": test_torque_N_m,
            "ramp_N_m_s": ramp_N_m_s, "ramp_step_s": BRAKE_TEST_STEP_S}
