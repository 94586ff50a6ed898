"""The live link's loops: the twin beside the machine, sample by sample (docs/live.md).

:func:`play_machine` plays the MuJoCo twin as the physical machine: a stepping session of
:class:`~hoisttwin.plant.mujoco_twin.MujocoTwin` (start → advance → outputs → stop, as the
FMU slave runs it), advanced 5 ms at a time against the wall clock, its encoder and torque
channels (with a sensor model and kinematic slip faults, as ``hoisttwin synth`` makes them)
handed to a publisher. :func:`follow` runs the observer over a stream of samples (a log
replayed at a pace, or an OPC UA source) and publishes each estimate; it records what it
published, the time each sample took from its arrival to its published estimate, and the
deadline misses (a sample whose estimate was published later than one sample interval
after it arrived: the next sample was then already waiting).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hoisttwin import interrupt
from hoisttwin.io.opcua import MACHINE_CHANNELS, WALL_TIME, Source

__all__ = ["LOAD_ESTIMATE", "TRANSPORT", "published_names", "replay_samples",
           "source_samples", "follow", "LiveRun", "play_machine", "latency_stats"]

#: The published load estimate (the observer's ``load_kg`` under the summary's name).
LOAD_ESTIMATE = "load_estimate_kg"
#: Key a source stream adds to each sample: its transport delay, s (receipt − publication).
TRANSPORT = "_transport_s"


def source_samples(source: Source, *, clock: Callable[[], float] = time.perf_counter
                   ) -> Iterator[tuple[float, float, dict[str, float]]]:
    """A connected :class:`~hoisttwin.io.opcua.Source` as a stream for :func:`follow`: the
    arrival on ``clock``, the machine's ``time_s``, and the sample with its transport delay
    (receipt − the machine's ``wall_time_s``, one host's clock) under :data:`TRANSPORT`."""
    for arrived_unix, sample in source.samples():
        now_unix, now = time.time(), clock()
        sample[TRANSPORT] = arrived_unix - sample.get(WALL_TIME, arrived_unix)
        yield now - (now_unix - arrived_unix), float(sample["time_s"]), sample


def published_names(columns: Sequence[str]) -> tuple[str, ...]:
    """What ``live --serve`` publishes: ``time_s``, the observer's columns (run's names and
    ``<name>_sigma``), ``load_estimate_kg`` and ``load_estimate_sigma_kg``."""
    return ("time_s", *columns, LOAD_ESTIMATE, "load_estimate_sigma_kg")


def replay_samples(time_s: NDArray[np.float64], columns: Mapping[str, NDArray[np.float64]],
                   pace: float, *, clock: Callable[[], float] = time.perf_counter,
                   sleep: Callable[[float], None] = time.sleep
                   ) -> Iterator[tuple[float, float, dict[str, float]]]:
    """A log as a stream: (arrival time on ``clock``, sample time, sample by name).

    ``pace`` 1 plays the log at wall-clock speed (sample k arrives at t0 + (t_k − t_0)),
    ``pace`` X at X times that speed, 0 as fast as the consumer takes them (each sample
    arrives when it is asked for).
    """
    keys = list(columns)
    series = [np.asarray(columns[k], dtype=float) for k in keys]
    t0_wall = clock()
    t_first = float(time_s[0])
    for i in range(time_s.size):
        t = float(time_s[i])
        if pace > 0:
            due = t0_wall + (t - t_first) / pace
            wait = due - clock()
            if wait > 0:
                sleep(wait)
            arrived = due
        else:
            arrived = clock()
        yield arrived, t, {k: float(s[i]) for k, s in zip(keys, series, strict=True)}


def latency_stats(latency_s: NDArray[np.float64], budget_s: float) -> dict[str, Any]:
    """Median, p99 and max of per-sample latencies (s) and the misses of ``budget_s``."""
    lat = np.asarray(latency_s, dtype=float)
    if lat.size == 0:
        return {"samples": 0}
    return {"samples": int(lat.size), "median_s": float(np.median(lat)),
            "p99_s": float(np.percentile(lat, 99)), "max_s": float(lat.max()),
            "budget_s": float(budget_s), "deadline_misses": int(np.sum(lat > budget_s)),
            "deadline_miss_fraction": float(np.mean(lat > budget_s))}


@dataclass
class LiveRun:
    """What :func:`follow` published, sample by sample."""

    time_s: NDArray[np.float64]
    columns: dict[str, NDArray[np.float64]]
    measured: dict[str, NDArray[np.float64]]
    latency_s: NDArray[np.float64]
    step_s: NDArray[np.float64]
    transport_s: NDArray[np.float64]
    summary: dict[str, Any] = field(default_factory=dict)
    #: The signal that ended the stream (``follow(keep_on_interrupt=True)``), or None.
    interrupted_by: int | None = None


def follow(stream: Iterable[tuple[float, float, Mapping[str, float]]], observer: Any, *,
           publish: Callable[[Mapping[str, float]], None] | None = None,
           channels: Sequence[str], budget_s: float, max_samples: int | None = None,
           clock: Callable[[], float] = time.perf_counter,
           keep_on_interrupt: bool = False) -> LiveRun:
    """Run ``observer`` over ``stream`` and publish each estimate.

    Parameters
    ----------
    stream : iterable of (arrival, t_s, sample)
        Arrival time on ``clock`` (s), sample time (s), and the sample by name (the input
        ``motor_torque_Nm`` and channels; a source's ``wall_time_s``, Unix time of the
        machine's publication, gives the transport delay).
    observer : Observer
        :class:`hoisttwin.analysis.observer.Observer`; ``step(t, sample)`` per sample.
    publish : callable, optional
        Called with the published values (:func:`published_names`) of each sample.
    channels : sequence of str
        The measured channels given to the observer (besides the input), as ``observe``.
    budget_s : float
        Deadline per sample, s (the sample interval).
    max_samples : int, optional
        Stop after this many samples.
    keep_on_interrupt : bool
        A signal (:class:`hoisttwin.interrupt.Interrupted`) ends the stream instead of the
        call: what was published so far is returned, with the signal in
        :attr:`LiveRun.interrupted_by` (the caller writes it and then reports the signal).
        Each sample is published and recorded whole or not at all either way.
    """
    from hoisttwin.analysis.observer import INPUT

    cols = tuple(observer.columns)
    keys = (INPUT, *channels)
    times: list[float] = []
    rows: list[list[float]] = []
    meas: list[list[float]] = []
    lat: list[float] = []
    step: list[float] = []
    transport: list[float] = []
    stopped_by: int | None = None
    try:
        for arrived, t, sample in stream:
            interrupt.check()
            # A sample is published and recorded whole or not at all: a signal in between
            # only sets the flag, and the end of the block raises (the wait for the next
            # sample, outside, is interrupted at once).
            with interrupt.deferred():
                s = {k: sample[k] for k in keys if k in sample}
                w0 = clock()
                est = observer.step(t, s)
                w1 = clock()
                if publish is not None:
                    values = {"time_s": t, **est, LOAD_ESTIMATE: est["load_kg"],
                              "load_estimate_sigma_kg": est["load_kg_sigma"]}
                    publish(values)
                done = clock()
                times.append(t)
                rows.append([est[c] for c in cols])
                meas.append([s.get(k, math.nan) for k in keys])
                lat.append(done - arrived)
                step.append(w1 - w0)
                if TRANSPORT in sample:
                    transport.append(float(sample[TRANSPORT]))
            if max_samples is not None and len(times) >= max_samples:
                break
    except interrupt.Interrupted as exc:
        if not keep_on_interrupt:
            raise
        stopped_by = exc.signum
    data = np.array(rows) if rows else np.zeros((0, len(cols)))
    m = np.array(meas) if meas else np.zeros((0, len(keys)))
    run = LiveRun(time_s=np.array(times), columns={c: data[:, j] for j, c in enumerate(cols)},
                  measured={k: m[:, j] for j, k in enumerate(keys)},
                  latency_s=np.array(lat), step_s=np.array(step),
                  transport_s=np.array(transport))
    run.summary = {"latency_per_sample": latency_stats(run.latency_s, budget_s),
                   "transport": latency_stats(run.transport_s, budget_s),
                   "observer_step": latency_stats(run.step_s, budget_s),
                   "latency_definition": "from the sample's arrival (its due time in a "
                                         "replay, its receipt from the source) to its "
                                         "estimate published (in the server's address space "
                                         "with --serve)",
                   "deadline_definition": f"latency above one sample interval ({budget_s:g} "
                                          "s): the next sample was already waiting"}
    run.interrupted_by = stopped_by
    return run


def play_machine(scenario: Any, publish: Callable[[Mapping[str, float]], None], *,
                 duration_s: float, dt_s: float = 0.005, pace: float = 1.0,
                 sensors: Any = None, faults: Sequence[Any] = (), seed: int = 0,
                 substeps: int = 5, on_ready: Callable[[], None] | None = None,
                 clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep) -> dict[str, Any]:
    """Step the MuJoCo twin of ``scenario`` at ``pace`` × real time and publish its channels.

    Every ``dt_s`` the twin is advanced (in ``substeps`` parts, over which the motor torque
    is averaged: the drive logs the mean over the interval that ends at the stamp, as
    ``hoisttwin synth``) and :data:`~hoisttwin.io.opcua.MACHINE_CHANNELS` are published,
    after ``sensors`` (a :class:`~hoisttwin.io.synthetic.SensorModel`: rotor encoder counts,
    white noise, torque offset; None: ideal sensors) and ``faults`` (kinematic slip episodes,
    :class:`~hoisttwin.io.synthetic.SlipEpisode`). ``on_ready`` is called once the twin is
    built and started, before the first step (the wall clock starts after it). Returns a
    summary: samples, late samples (the twin fell behind the wall clock), step time.
    """
    from hoisttwin.plant.mujoco_twin import MujocoTwin

    twin = MujocoTwin(scenario)
    h = twin.timestep_s
    k_sub = int(round(dt_s / h / substeps))
    if k_sub < 1 or abs(k_sub * substeps * h - dt_s) > 1e-9:
        raise ValueError(f"dt_s = {dt_s!r}: expected a multiple of {substeps} MuJoCo steps "
                         f"({substeps * h:g} s)")
    rng = np.random.default_rng(seed)
    n = int(math.floor(duration_s / dt_s + 1e-9))
    q_rev = 2.0 * math.pi / sensors.rotor_counts_per_rev if sensors is not None else 0.0
    late = 0
    work: list[float] = []
    twin.start(twin.initial_state(), 0.0)
    try:
        out = twin.outputs()
        m_prev = float(twin.get_state()[2])
        bal = out["motor_torque_Nm"] - m_prev  # M + M_bal (+ ripple) is the motor torque
        if on_ready is not None:
            on_ready()
        t0_wall = clock()
        for k in range(1, n + 1):
            interrupt.check()
            w0 = clock()
            t_k = k * dt_s
            acc = 0.5 * m_prev
            for j in range(1, substeps + 1):
                twin.advance(round((k - 1) * dt_s / h + j * k_sub) * h)
                m_now = float(twin.get_state()[2])
                acc += m_now if j < substeps else 0.5 * m_now
            m_prev = m_now
            out = twin.outputs()
            # M_bal follows the rope masses as the car moves: its mean over the interval is
            # that of its two ends (it changes by < 0.1 N·m per 5 ms).
            bal_now = out["motor_torque_Nm"] - m_now
            sample = {c: out[c] for c in MACHINE_CHANNELS if c in out}
            sample["time_s"] = t_k
            sample["motor_torque_Nm"] = acc / substeps + 0.5 * (bal + bal_now)
            bal = bal_now
            for f in faults:
                # float() of a 1-element 1-d array is a TypeError in numpy ≥ 2.
                s, sd, sdd = (float(v[0]) for v in f.at(np.array([t_k])))
                sample["car_position_m"] -= s
                sample["car_speed_m_s"] -= sd
                sample["car_accel_m_s2"] -= sdd
            if sensors is not None:
                sample["rotor_angle_rad"] = round(sample["rotor_angle_rad"] / q_rev) * q_rev
                sample["rotor_speed_rad_s"] += sensors.rotor_speed_noise_rad_s * rng.normal()
                sample["car_position_m"] += sensors.car_position_noise_m * rng.normal()
                sample["car_speed_m_s"] += sensors.car_speed_noise_m_s * rng.normal()
                sample["car_accel_m_s2"] += sensors.car_accel_noise_m_s2 * rng.normal()
                sample["motor_torque_Nm"] += (sensors.torque_offset_Nm
                                              + sensors.torque_noise_Nm * rng.normal())
            publish(sample)
            work.append(clock() - w0)
            if pace > 0:
                due = t0_wall + t_k / pace
                wait = due - clock()
                if wait > 0:
                    sleep(wait)
                elif -wait > dt_s / pace:
                    late += 1
    finally:
        twin.stop()
    w = np.array(work) if work else np.zeros(1)
    return {"samples": n, "sample_interval_s": dt_s, "pace": pace, "late_samples": late,
            "step_and_publish_s": {"median": float(np.median(w)),
                                   "p99": float(np.percentile(w, 99)),
                                   "max": float(w.max())},
            "load_kg": float(scenario.load_kg), "model": "mujoco",
            "sensors": None if sensors is None else {
                k: getattr(sensors, k) for k in ("rotor_counts_per_rev",
                                                 "rotor_speed_noise_rad_s",
                                                 "car_position_noise_m", "car_speed_noise_m_s",
                                                 "car_accel_noise_m_s2", "torque_noise_Nm",
                                                 "torque_offset_Nm")},
            "faults": [f.describe() for f in faults]}
