"""One result type for every backend, and how it is written to disk.

A backend (analytic or MuJoCo) supplies the generalised coordinates, their velocities, the
dynamic torque M and the energy integrals at the sample times; :func:`make_result` derives
every output column from those in one place, so both backends produce identical columns.
"""

from __future__ import annotations

import functools
import json
import platform
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from hoisttwin.files import jsonable, write_atomic
from hoisttwin.plant.controller import CONTROLLER_STATES, DriveController, SpeedLoop
from hoisttwin.plant.core.laws import (
    buffer_force,
    hydraulic_buffer_force,
    hydraulic_buffer_spring,
    imbalance_force,
    ripple_torque,
    tension_sheave_energy,
    tension_sheave_forces,
    tie_down_tension,
)
from hoisttwin.plant.core.tables import ripple_table
from hoisttwin.plant.events import STOP_KINDS, EventPlan
from hoisttwin.plant.ropes import (
    RopeModel,
    make_coupling,
    rope_tension,
    tension_sheave_law,
    tie_down_reference_m,
    tie_down_stiffness,
)
from hoisttwin.plant.safety import safety_summary, trip_plan
from hoisttwin.plant.scenario import Scenario
from hoisttwin.version import __version__

__all__ = ["RunResult", "make_result", "COLUMNS", "SLIP_COLUMNS", "DRIVE_COLUMNS",
           "EXCITATION_COLUMNS", "ALL_COLUMNS", "ENERGY_KEYS", "energy_balance", "drive_summary",
           "key_figures", "slack_summary", "slip_summary", "EVENT_COLUMNS",
           "events_summary", "BRAKE_SLIDING_SPEED_RAD_S", "Readouts", "run_warnings",
           "CAR_ERROR_WARNING_M", "register_plotter", "write_rows", "SAFETY_COLUMNS"]

#: Output columns: name -> (unit, description). The order is the CSV order. The names are a
#: contract users' scripts rely on: add columns, never rename or remove them.
COLUMNS: dict[str, tuple[str, str]] = {
    "time_s": ("s", "simulation time"),
    "car_position_m": ("m", "q4, car position, up positive, 0 at the top landing"),
    "car_position_ref_m": ("m", "reference car position"),
    "car_position_error_m": ("m", "car_position_m − car_position_ref_m"),
    "car_speed_m_s": ("m/s", "car speed, up positive"),
    "car_speed_ref_m_s": ("m/s", "reference car speed"),
    "car_speed_error_m_s": ("m/s", "car_speed_m_s − car_speed_ref_m_s"),
    "car_accel_m_s2": ("m/s^2", "car acceleration (T_car/m2 − g), up positive"),
    "car_accel_ref_m_s2": ("m/s^2", "reference car acceleration"),
    "rotor_angle_rad": ("rad", "q3, rotor/sheave angle, positive lifts the car"),
    "rotor_angle_ref_rad": ("rad", "reference rotor angle x_ref/r"),
    "rotor_angle_error_rad": ("rad", "rotor_angle_rad − rotor_angle_ref_rad"),
    "rotor_speed_rad_s": ("rad/s", "rotor speed"),
    "rotor_speed_ref_rad_s": ("rad/s", "reference rotor speed v_ref/r"),
    "rotor_speed_error_rad_s": ("rad/s", "rotor_speed_rad_s − rotor_speed_ref_rad_s"),
    "motor_torque_Nm": ("N·m", "M + M_bal, torque on the rotor (reaction on the stator)"),
    "dynamic_torque_Nm": ("N·m", "M, speed-loop torque of eq. (13)"),
    "balance_torque_Nm": ("N·m", "M_bal as the controller applies it (incl. any error)"),
    "stator_vertical_m": ("m", "q1, stator/frame vertical displacement, up positive"),
    "stator_angle_rad": ("rad", "q2, stator/frame rotation"),
    "counterweight_position_m": ("m", "q5, counterweight position, DOWN positive"),
    "counterweight_speed_m_s": ("m/s", "dq5/dt, down positive"),
    "rope_length_car_m": ("m", "free rope length, car side"),
    "rope_length_cw_m": ("m", "free rope length, counterweight side"),
    "rope_stiffness_car_N_per_m": ("N/m", "k3 = E·A/L_car"),
    "rope_stiffness_cw_N_per_m": ("N/m", "k4 = E·A/L_cw"),
    "rope_mass_car_kg": ("kg", "rope mass on the car side, ρ·A·L_car"),
    "rope_mass_cw_kg": ("kg", "rope mass on the counterweight side, ρ·A·L_cw"),
    "rope_tension_car_N": ("N", "T_car = k3·e_car + c3·de_car/dt while taut, else 0"),
    "rope_tension_cw_N": ("N", "T_cw = k4·e_cw + c4·de_cw/dt while taut, else 0"),
    "rope_elongation_car_m": ("m", "e_car = q1 + r·q3 − q4"),
    "rope_elongation_cw_m": ("m", "e_cw = q1 − r·q3 + q5 (+ s with slip)"),
}
#: Columns added when the rope can slip on the sheave (``coupling = "slip"``).
SLIP_COLUMNS: dict[str, tuple[str, str]] = {
    "rope_slip_m": ("m", "s, rope displacement relative to the sheave surface, + when the car "
                         "side moves down relative to the sheave"),
    "rope_slip_speed_m_s": ("m/s", "ds/dt"),
    "traction_ratio": ("-", "T_high/T_low, the larger over the smaller rope tension"),
    "traction_limit_ratio": ("-", "e^(f·α) in force: static while sticking, kinetic while "
                                  "sliding"),
    "friction_power_W": ("W", "power dissipated by rope–groove friction, −F·ds/dt ≥ 0"),
}
#: Columns added with a controller block other than the plain thesis loop (``controller`` pi
#: or cascade, or a torque limit; docs/control.md).
DRIVE_COLUMNS: dict[str, tuple[str, str]] = {
    "speed_command_rad_s": ("rad/s", "ω_cmd, speed command (v_ref/r plus the position loop's "
                                     "correction)"),
    "torque_command_Nm": ("N·m", "u, torque command into the motor filter, before the limit"),
    "speed_integral_rad": ("rad", "ξ_ω = ∫(ω_cmd − ω) dt, speed-loop integrator"),
    "position_integral_m_s": ("m·s", "ξ_x = ∫(x_ref − x_car) dt, position-loop integrator"),
    "torque_at_limit": ("-", "1 while the torque limit clips the command or M + M_bal, else 0"),
}
#: Columns added when an excitation is on (rotor imbalance or torque ripple; docs/control.md §6).
EXCITATION_COLUMNS: dict[str, tuple[str, str]] = {
    "imbalance_force_N": ("N", "m_u·e·ω²·sin(q3), rotor-imbalance force on the stator, up +"),
    "torque_ripple_Nm": ("N·m", "Σ A·sin(n·q3), torque ripple (included in motor_torque_Nm)"),
}
#: Columns added in runs with events or buffers (docs/events_model.md).
EVENT_COLUMNS: dict[str, tuple[str, str]] = {
    "brake_torque_N_m": ("N·m", "brake torque on the rotor (reaction on the stator): the "
                                "holding torque while held, the sliding torque while sliding"),
    "car_buffer_force_N": ("N", "force of the car buffer on the car, up positive"),
    "counterweight_buffer_force_N": ("N", "force of the counterweight buffer on the "
                                          "counterweight, up positive"),
    "drive_on": ("-", "1 while the drive's torque reaches the rotor, else 0"),
    "car_held": ("-", "1 while the car is held (stall_car), else 0"),
}
#: Columns of a machine with a tie-down on the compensation's tension sheave.
HOISTWAY_COLUMNS: dict[str, tuple[str, str]] = {
    "tie_down_force_N": ("N", "force holding the compensation's tension sheave down: twice "
                              "the tension the tie-down adds to each compensation fall"),
}

#: Columns added in runs with events or buffers on a machine with ``[safety_gear]``
#: (docs/safety_chain.md).
SAFETY_COLUMNS: dict[str, tuple[str, str]] = {
    "safety_gear_force_N": ("N", "force of the safety gear on the car while it grips, up +"),
    "governor_tripped": ("-", "1 from the overspeed governor's trip on, else 0"),
}
#: Columns of a machine with the moving tension sheave (``[compensation] sheave_model =
#: "moving"``, docs/hoistway.md §3a); with a tie-down, ``tie_down_force_N`` is its stop's.
SHEAVE_COLUMNS: dict[str, tuple[str, str]] = {
    "tension_sheave_position_m": ("m", "the compensation's tension sheave, up +, 0 where it "
                                       "would hang on unstretched compensation ropes"),
    "tension_sheave_speed_m_s": ("m/s", "its speed, up +"),
    "compensation_tension_sheave_N": ("N", "tension of each compensation fall at the sheave: "
                                           "k·e + c·de/dt of the loop while taut, else 0"),
    "compensation_tension_car_N": ("N", "tension of the car's compensation fall at the car: "
                                        "at the sheave + the fall's weight"),
    "compensation_tension_cw_N": ("N", "tension of the counterweight's compensation fall at "
                                       "the counterweight: at the sheave + the fall's weight"),
}
ALL_COLUMNS = {**COLUMNS, **SLIP_COLUMNS, **DRIVE_COLUMNS, **EXCITATION_COLUMNS,
               **EVENT_COLUMNS, **HOISTWAY_COLUMNS, **SAFETY_COLUMNS, **SHEAVE_COLUMNS}

#: Relative rotor–stator speed (rad/s) below which a sample counts as the brake holding
#: (the analytic model holds it at exactly 0, the MuJoCo twin's friction constraint creeps
#: at ~1e-7 rad/s).
BRAKE_SLIDING_SPEED_RAD_S = 1e-5

ENERGY_KEYS = ("W_motor", "W_gravity", "W_dissipated", "W_parametric", "W_friction")

#: Rows of ``timeseries.csv`` formatted per write (one write per chunk of rows, not per row).
_CSV_ROWS_PER_WRITE = 4096

#: The function :meth:`RunResult.plot` calls, ``plot(result, **options) -> Figure``. Plotting
#: lives in the viz layer, above this one, which may not be imported from here: the viz
#: module registers its function (:func:`register_plotter`) when it is imported, and the
#: package facade (``hoisttwin.simulate``, ``hoisttwin.load_run``, ``hoisttwin.plot_run``)
#: imports it, so results reached through ``import hoisttwin as ht`` can always plot.
_PLOTTER: dict[str, Callable[..., Any]] = {}


def register_plotter(function: Callable[..., Any]) -> Callable[..., Any]:
    """Make ``function(result, **options)`` the one :meth:`RunResult.plot` calls.

    Called by :mod:`hoisttwin.viz.run_plot` at import; returns ``function`` (usable as a
    decorator).
    """
    _PLOTTER["run"] = function
    return function


@dataclass
class RunResult:
    """Result of one run on any backend.

    Attributes
    ----------
    scenario : Scenario
        What was run.
    model : str
        ``"analytic"`` or ``"mujoco"``.
    columns : dict[str, ndarray]
        Time series by name (see :data:`COLUMNS` for units); ``result["car_position_m"]``.
    energy : dict[str, ndarray]
        Energy integrals in J at the sample times (:data:`ENERGY_KEYS`) and the stored
        mechanical energy ``E_mech`` (kinetic + elastic).
    solver : dict
        Backend and solver settings and statistics.
    wall_time_s : float
        Wall-clock time of the simulation itself, s.
    comparisons : dict
        Figures of other runs reported beside this one's, by name (e.g. ``noslip``:
        :func:`hoisttwin.analysis.readouts.noslip_comparison`); in summary.json under
        ``comparisons`` when not empty.
    """

    scenario: Scenario
    model: str
    columns: dict[str, np.ndarray]
    energy: dict[str, np.ndarray]
    solver: dict[str, Any]
    wall_time_s: float
    created: str = field(default_factory=lambda: datetime.now(UTC).isoformat())
    comparisons: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.columns:
            raise KeyError(f"no column {name!r}; known: {', '.join(self.columns)}")
        return self.columns[name]

    @property
    def time_s(self) -> np.ndarray:
        """Sample times in s."""
        return self.columns["time_s"]

    @property
    def units(self) -> dict[str, str]:
        """Unit of every column."""
        return {k: ALL_COLUMNS[k][0] for k in self.columns}

    @functools.cached_property
    def readouts(self) -> Readouts:
        """The run's readouts, computed once on first use (:class:`Readouts`): what the
        printout, summary.json, the report, the sweep tables and the traction tests read."""
        return Readouts.of(self)

    def to_pandas(self) -> Any:
        """The time series as a :class:`pandas.DataFrame`, as ``timeseries.csv`` holds it.

        Columns are the CSV's columns in its order, except ``time_s``, which is the index
        (name ``time_s``); values are the arrays of this result (not copies rounded to text).
        The units are in ``frame.attrs["units"]`` (column -> unit, the index's included).

        Raises
        ------
        ImportError
            If pandas is not installed (it is an optional extra: ``pip install
            'hoisttwin[pandas]'``).
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("RunResult.to_pandas() needs pandas, an optional extra of "
                              "hoisttwin: pip install 'hoisttwin[pandas]' (or pip install "
                              "pandas)") from None
        index = pd.Index(self.columns["time_s"], name="time_s")
        frame = pd.DataFrame({k: v for k, v in self.columns.items() if k != "time_s"},
                             index=index)
        frame.attrs["units"] = self.units
        return frame

    def plot(self, **options: Any) -> Any:
        """Plot the run: :func:`hoisttwin.plot_run` (``hoisttwin.viz.run_plot.plot_run``).

        ``options`` go to that function (e.g. ``columns=[...]``, ``axes=[...]``); returns
        its :class:`matplotlib.figure.Figure`.
        """
        plotter = _PLOTTER.get("run")
        if plotter is None:
            raise RuntimeError("no plot function is registered: import hoisttwin.viz.run_plot "
                               "(hoisttwin.plot_run does), or call "
                               "hoisttwin.plot_run(result)")
        return plotter(self, **options)

    def summary(self) -> dict[str, Any]:
        """Key figures, inputs, parameters and solver settings as a JSON-ready dict."""
        return {
            "tool": f"hoisttwin {__version__}",
            "created_utc": self.created,
            "model": self.model,
            "scenario": self.scenario.describe(),
            "parameters": self.scenario.params.to_dict(),
            "solver": self.solver,
            "wall_time_s": self.wall_time_s,
            "realtime_factor": self.scenario.duration_s / self.wall_time_s
            if self.wall_time_s > 0 else None,
            "key_figures": self.readouts.key_figures,
            "energy_balance": self.readouts.energy_balance,
            "slack": self.readouts.slack,
            "slip": self.readouts.slip,
            "drive": self.readouts.drive,
            "events": self.readouts.events,
            "safety": self.readouts.safety,
            "warnings": self.readouts.warnings,
            **({"comparisons": self.comparisons} if self.comparisons else {}),
            "columns": {k: {"unit": ALL_COLUMNS[k][0], "description": ALL_COLUMNS[k][1]}
                        for k in self.columns},
            "platform": {"python": platform.python_version(), "machine": platform.machine()},
        }

    def save(self, out_dir: str | Path) -> dict[str, Path]:
        """Write ``timeseries.csv`` and ``summary.json`` into ``out_dir`` (atomically each).

        ``summary.json`` records the SHA-256 and the shape (rows, columns) of the CSV it
        belongs to, so that :func:`hoisttwin.io.runs.load_run` can refuse a time series that
        was changed, cut short or swapped for another run's.
        """
        import hashlib

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        names = list(self.columns)
        data = np.column_stack([self.columns[n] for n in names])
        csv_path, json_path = out / "timeseries.csv", out / "summary.json"
        digest = hashlib.sha256()

        class _Hashing:  # the bytes written are the UTF-8 of the text (newline="\n")
            def __init__(self, fh: Any) -> None:
                self.fh = fh

            def write(self, text: str) -> None:
                digest.update(text.encode("utf-8"))
                self.fh.write(text)

        def write_csv(fh: Any) -> None:
            w = _Hashing(fh)
            w.write(",".join(names) + "\n")
            write_rows(w, data)

        write_atomic(csv_path, write_csv)
        summary = self.summary()
        summary["files"] = {"timeseries": csv_path.name,
                            "timeseries_sha256": digest.hexdigest(),
                            "timeseries_shape": [int(data.shape[0]), len(names)]}
        write_atomic(json_path, lambda fh: json.dump(jsonable(summary), fh, indent=2))
        return {"timeseries": csv_path, "summary": json_path}


def write_rows(fh: Any, data: np.ndarray) -> None:
    """Write the rows of ``data`` as CSV lines, every value to the last bit.

    ``repr`` of a Python float is the shortest text that reads back as the same double (at
    most 17 significant digits, e.g. ``0.005``, ``-4.386501234567891e-07``, ``inf``), so
    :func:`hoisttwin.io.runs.load_run` of a saved run is bit-identical to the run.
    """
    rows = data.tolist()
    for k in range(0, len(rows), _CSV_ROWS_PER_WRITE):
        fh.write("".join(",".join(map(repr, row)) + "\n"
                         for row in rows[k:k + _CSV_ROWS_PER_WRITE]))


def make_result(scenario: Scenario, model: str, t: np.ndarray, q: np.ndarray, v: np.ndarray,
                M: np.ndarray, energy: dict[str, np.ndarray], solver: dict[str, Any],
                wall_time_s: float,
                drive_states: dict[str, np.ndarray] | None = None,
                reference: dict[str, np.ndarray] | None = None,
                sheave: dict[str, np.ndarray] | None = None) -> RunResult:
    """Derive every output column from the coordinates (shared by all backends).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times, s.
    q, v : ndarray, shape (N, 5) or (N, 6)
        Generalised coordinates q1..q5 (thesis coordinates, docs/model.md §1), and the rope
        slip s as a sixth column with the slip coupling, and their rates.
    M : ndarray, shape (N,)
        Dynamic torque of eq. (13), N·m.
    energy : dict
        Energy integrals at the samples, J (keys :data:`ENERGY_KEYS`).
    drive_states : dict, optional
        The controller's integrals at the samples (keys
        :data:`~hoisttwin.plant.controller.CONTROLLER_STATES`; zeros if not given).
    reference : dict, optional
        The reference the plant followed at the samples (``position_m``, ``speed_m_s``,
        ``accel_m_s2``), when it was not the scenario's (an external speed reference, the
        FMU's input); the scenario's reference by default.
    sheave : dict, optional
        The moving tension sheave's position ``y_ts`` (m) and speed ``v_ts`` (m/s) at the
        samples, with ``sheave_model = "moving"`` (zeros if not given).
    """
    p = scenario.params
    r = p.machine.sheave_radius_m
    rc, i = p.car_radius_m, p.roping.ratio  # the car's travel per sheave radian, r/i
    g = p.environment.gravity_m_s2
    ropes = RopeModel(p, scenario.load_kg)
    loop = SpeedLoop.from_params(p, scenario.balance_torque_error_N_m)
    coupling = make_coupling(scenario.coupling, p)
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    if q.shape[1] == 5:
        q = np.column_stack([q, np.zeros(len(q))])
        v = np.column_stack([v, np.zeros(len(v))])
    q4 = q[:, 3]
    props = ropes.properties(q4)
    m2, m3 = ropes.side_masses(q4)
    ec, ew = coupling.elongations(q)
    ecd, ewd = coupling.elongations(v)
    Tc = rope_tension(props.stiffness_car_N_per_m, props.damping_car_N_s_per_m, ec, ecd)
    Tw = rope_tension(props.stiffness_cw_N_per_m, props.damping_cw_N_s_per_m, ew, ewd)
    Mbal = loop.balance_torque(m2, m3)
    ref = scenario.reference.sample(t) if reference is None else reference
    drive = DriveController.from_params(p, scenario.controller, scenario.load_kg)
    torque = M + Mbal
    drive_cols: dict[str, np.ndarray] = {}
    if not drive.plain:
        n = len(t)
        xs = {k: np.asarray(drive_states[k], dtype=float) if drive_states is not None
              else np.zeros(n) for k in CONTROLLER_STATES}
        outs = [drive.evaluate(float(ref["position_m"][i]), float(ref["speed_m_s"][i]),
                               float(q4[i]), float(v[i, 2]), float(M[i]), float(Mbal[i]),
                               float(xs["xi_speed"][i]), float(xs["xi_position"][i]))
                for i in range(n)]
        torque = np.array([o[4] for o in outs])
        drive_cols = {
            "speed_command_rad_s": np.array([o[0] for o in outs]),
            "torque_command_Nm": np.array([o[1] for o in outs]),
            "speed_integral_rad": xs["xi_speed"],
            "position_integral_m_s": xs["xi_position"],
            "torque_at_limit": np.array([1.0 if (o[7] or o[9]) else 0.0 for o in outs]),
        }
    mach = p.machine
    imb = mach.imbalance_mass_kg * mach.imbalance_eccentricity_m
    rip_terms = p.drive.ripple_terms()
    exc_cols: dict[str, np.ndarray] = {}
    if imb != 0.0 or rip_terms:  # the laws of both backends, per sample
        table = ripple_table(rip_terms)
        ripple = np.array([ripple_torque(float(x), table) for x in q[:, 2]])
        torque = torque + ripple
        exc_cols = {"imbalance_force_N": np.array([imbalance_force(imb, float(w), float(x))
                                                   for w, x in zip(v[:, 2], q[:, 2],
                                                                   strict=True)]),
                    "torque_ripple_Nm": ripple}
    ev_cols: dict[str, np.ndarray] = {}
    buf = p.buffers if scenario.buffers_active else None
    Fc = Fw = np.zeros(len(t))
    e_buf = np.zeros(len(t))
    # The tie-down of the compensation's tension sheave (plant.core.laws.tie_down_tension),
    # its reference from the run's first sample (the initial state).
    Ttd = np.zeros(len(t))
    hw_cols: dict[str, np.ndarray] = {}
    td = tie_down_stiffness(p)
    if td is not None and len(t):
        e0 = tie_down_reference_m(p, float(q[0, 3]), float(q[0, 4]))
        Ttd = np.array([tie_down_tension(float(a4), float(a5), float(b4), float(b5), e0, *td)
                        for a4, a5, b4, b5 in zip(q[:, 3], q[:, 4], v[:, 3], v[:, 4],
                                                  strict=True)])
        e_td = np.maximum(q[:, 3] - q[:, 4] - e0, 0.0)
        e_buf = e_buf + 0.5 * td[0] * e_td**2  # its elastic energy, stored as the buffers'
        hw_cols = {"tie_down_force_N": 2.0 * Ttd}
    sheave_cols, e_sheave, share = _sheave_columns(p, q, v, sheave, hw_cols)
    if sheave_cols:  # the loop pulls car and counterweight down; the sheave is its own body
        Ttd = sheave_cols["compensation_tension_sheave_N"]
        m2, m3 = m2 - share, m3 - share
    car_accel = (i * Tc - Ttd) / m2 - g
    safety_cols: dict[str, np.ndarray] = {}
    if scenario.events or buf is not None:  # -- events, brake, buffers (events_model.md)
        # A governor trip opened the safety chain: an emergency stop from the trip, the
        # gear gripping from its engagement to the car's stop, then holding it.
        chain = solver.get("safety_chain") or {} if isinstance(solver, dict) else {}
        plan = trip_plan(scenario, chain.get("trip_s"))
        phases = [plan.phase_at(float(tk)) for tk in t]
        on = np.array([ph.drive_torque_on for ph in phases])
        offset = np.array([ph.torque_offset_N_m for ph in phases])
        t_engage, t_stop = chain.get("gear_engage_s"), chain.get("gear_stop_s")
        gear_held = (t >= t_stop) if t_stop is not None else np.zeros(len(t), dtype=bool)
        gripping = ((t >= t_engage) & ~gear_held) if t_engage is not None \
            else np.zeros(len(t), dtype=bool)
        held = np.array([ph.car_held for ph in phases]) | gear_held
        if p.safety_gear is not None:
            Fg = np.where(gripping, p.safety_gear.braking_force_N, 0.0)
            safety_cols = {"safety_gear_force_N": Fg,
                           "governor_tripped": (t >= chain["trip_s"]).astype(float)
                           if "trip_s" in chain else np.zeros(len(t))}
        torque = np.where(on, torque + offset, 0.0)
        cap = np.array([plan.brake_capacity(ph, float(tk)) for ph, tk in zip(phases, t,
                                                                              strict=True)])
        w = v[:, 2] - v[:, 1]
        # The holding torque from the rotor and stator rows: a3 + T/J2 = a2 − T/J1.
        mach = p.machine
        a2u = (-mach.support_rotational_stiffness_N_m_per_rad * q[:, 1]
               - mach.support_rotational_damping_N_m_s_per_rad * v[:, 1] - torque) \
            / mach.stator_inertia_kg_m2
        J2 = mach.rotor_inertia_kg_m2 + p.deflector_inertia_at_rotor_kg_m2
        a3u = (r * (Tw - Tc) + torque) / J2
        need = (a2u - a3u) / (1.0 / mach.stator_inertia_kg_m2 + 1.0 / J2)
        brake = np.where(np.abs(w) > BRAKE_SLIDING_SPEED_RAD_S,
                         -np.sign(w) * plan.kinetic_ratio * cap, np.clip(need, -cap, cap))
        brake = np.where(cap > 0.0, brake, 0.0)
        if buf is not None:
            kb, cb = buf.stiffness_N_m, buf.damping_N_s_m
            xc = -p.rope.travel_m - buf.car_runby_m - q4
            xw = q[:, 4] - buf.counterweight_runby_m
            if buf.type == "hydraulic":  # the orifice law (docs/safety_chain.md §1)
                hyd = np.vectorize(hydraulic_buffer_force, otypes=[float])
                spring = np.vectorize(lambda k, s_, x: hydraulic_buffer_spring(k, s_, x)[1],
                                      otypes=[float])
                Fc = hyd(buf.car_orifice_N_s2_m2, buf.car_stroke_m, kb, cb, xc, -v[:, 3])
                Fw = hyd(buf.counterweight_orifice_N_s2_m2, buf.counterweight_stroke_m, kb,
                         cb, xw, v[:, 4])
                e_buf = e_buf + (spring(kb, buf.car_stroke_m, xc)
                         + spring(kb, buf.counterweight_stroke_m, xw))
            else:
                force = np.vectorize(buffer_force, otypes=[float])
                Fc = force(kb, cb, xc, -v[:, 3])
                Fw = force(kb, cb, xw, v[:, 4])
                e_buf = e_buf + 0.5 * kb * (np.maximum(xc, 0.0) ** 2 + np.maximum(xw, 0.0) ** 2)
        F_gear = safety_cols.get("safety_gear_force_N", 0.0)
        car_accel = np.where(held, 0.0, (i * Tc + Fc + F_gear - Ttd) / m2 - g)
        ev_cols = {"brake_torque_N_m": brake, "car_buffer_force_N": Fc,
                   "counterweight_buffer_force_N": Fw, "drive_on": on.astype(float),
                   "car_held": held.astype(float)}
    cols = {
        "time_s": t,
        "car_position_m": q4,
        "car_position_ref_m": ref["position_m"],
        "car_position_error_m": q4 - ref["position_m"],
        "car_speed_m_s": v[:, 3],
        "car_speed_ref_m_s": ref["speed_m_s"],
        "car_speed_error_m_s": v[:, 3] - ref["speed_m_s"],
        "car_accel_m_s2": car_accel,
        "car_accel_ref_m_s2": ref["accel_m_s2"],
        "rotor_angle_rad": q[:, 2],
        "rotor_angle_ref_rad": ref["position_m"] / rc,
        "rotor_angle_error_rad": q[:, 2] - ref["position_m"] / rc,
        "rotor_speed_rad_s": v[:, 2],
        "rotor_speed_ref_rad_s": ref["speed_m_s"] / rc,
        "rotor_speed_error_rad_s": v[:, 2] - ref["speed_m_s"] / rc,
        "motor_torque_Nm": torque,
        "dynamic_torque_Nm": M,
        "balance_torque_Nm": Mbal,
        "stator_vertical_m": q[:, 0],
        "stator_angle_rad": q[:, 1],
        "counterweight_position_m": q[:, 4],
        "counterweight_speed_m_s": v[:, 4],
        "rope_length_car_m": props.length_car_m,
        "rope_length_cw_m": props.length_cw_m,
        "rope_stiffness_car_N_per_m": props.stiffness_car_N_per_m,
        "rope_stiffness_cw_N_per_m": props.stiffness_cw_N_per_m,
        "rope_mass_car_kg": props.rope_mass_car_kg,
        "rope_mass_cw_kg": props.rope_mass_cw_kg,
        "rope_tension_car_N": Tc,
        "rope_tension_cw_N": Tw,
        "rope_elongation_car_m": ec,
        "rope_elongation_cw_m": ew,
    }
    m = p.machine
    e_mech = 0.5 * (m.frame_mass_kg * v[:, 0] ** 2 + m.stator_inertia_kg_m2 * v[:, 1] ** 2
                    + (m.rotor_inertia_kg_m2 + p.deflector_inertia_at_rotor_kg_m2)
                    * v[:, 2] ** 2 + m2 * v[:, 3] ** 2
                    + m3 * v[:, 4] ** 2
                    + m.support_stiffness_N_per_m * q[:, 0] ** 2
                    + m.support_rotational_stiffness_N_m_per_rad * q[:, 1] ** 2
                    + props.stiffness_car_N_per_m * np.maximum(ec, 0.0) ** 2
                    + props.stiffness_cw_N_per_m * np.maximum(ew, 0.0) ** 2) + e_buf + e_sheave
    if coupling.has_slip:
        s, vs = q[:, 5], v[:, 5]
        e_mech = e_mech + 0.5 * coupling.slip_inertia_kg * vs**2
        sliding = vs != 0.0  # both backends hold ds/dt at exactly 0 while sticking
        F = coupling.friction_array(vs, Tc, Tw, sliding)
        high, low = np.maximum(Tc, Tw), np.minimum(Tc, Tw)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(low > 0.0, high / np.where(low > 0.0, low, 1.0), np.inf)
        cols.update({
            "rope_slip_m": s,
            "rope_slip_speed_m_s": vs,
            "traction_ratio": ratio,
            "traction_limit_ratio": coupling.limit_ratio(sliding),
            "friction_power_W": -F * vs,
        })
    cols.update(drive_cols)
    cols.update(exc_cols)
    cols.update(ev_cols)
    cols.update(hw_cols)
    cols.update(safety_cols)
    cols.update(sheave_cols)
    energy = dict(energy)
    energy["E_mech"] = e_mech
    expected = [*COLUMNS, *(SLIP_COLUMNS if coupling.has_slip else ()),
                *(DRIVE_COLUMNS if drive_cols else ()),
                *(EXCITATION_COLUMNS if exc_cols else ()),
                *(EVENT_COLUMNS if ev_cols else ()),
                *(HOISTWAY_COLUMNS if hw_cols else ()),
                *(SAFETY_COLUMNS if safety_cols else ()),
                *(SHEAVE_COLUMNS if sheave_cols else ())]
    assert list(cols) == expected, "column list out of sync with COLUMNS"
    return RunResult(scenario=scenario, model=model, columns=cols, energy=energy, solver=solver,
                     wall_time_s=wall_time_s)


def _sheave_columns(p: Any, q: np.ndarray, v: np.ndarray,
                    sheave: dict[str, np.ndarray] | None, hw_cols: dict[str, np.ndarray]
                    ) -> tuple[dict[str, np.ndarray], Any, Any, Any]:
    """The moving tension sheave's columns (:data:`SHEAVE_COLUMNS`; ``tie_down_force_N``
    into ``hw_cols``), its kinetic and elastic energy (J) and the mass to take from each
    static side mass (half the sheave, kg; the loop's tension carries it), by
    :func:`~hoisttwin.plant.core.laws.tension_sheave_forces`. Empty without it."""
    law = tension_sheave_law(p)
    if law is None:
        return {}, 0.0, 0.0
    n = len(q)
    y = np.asarray(sheave["y_ts"], dtype=float) if sheave is not None else np.zeros(n)
    vy = np.asarray(sheave["v_ts"], dtype=float) if sheave is not None else np.zeros(n)
    q4, q5, v4, v5 = q[:, 3], q[:, 4], v[:, 3], v[:, 4]
    e0 = float(q4[0] - q5[0]) if n else 0.0  # q4 − q5 of the start (AnalyticModel.sheave_e0)
    y_stop = (float(y[0]) if n else 0.0) + law.clearance_m
    args = [(float(a), float(b), float(c), float(d), float(e), float(f), e0,
             law.stiffness_N_m, law.damping_N_s_m, y_stop, law.stop_stiffness_N_m,
             law.stop_damping_N_s_m) for a, b, c, d, e, f in zip(q4, q5, v4, v5, y, vy,
                                                                    strict=True)]
    forces = np.array([tension_sheave_forces(*a) for a in args]).reshape(n, 2)
    energy = np.array([tension_sheave_energy(*a)[0] for a in args]).reshape(n)
    T = forces[:, 0]
    if law.stop_stiffness_N_m > 0.0:
        hw_cols["tie_down_force_N"] = forces[:, 1]
    comp = p.compensation
    w = comp.mass_per_length_kg_m * p.environment.gravity_m_s2
    cols = {"tension_sheave_position_m": y, "tension_sheave_speed_m_s": vy,
            "compensation_tension_sheave_N": T,
            "compensation_tension_car_N": T + w * (comp.hang_below_m + p.rope.travel_m + q4 - y),
            "compensation_tension_cw_N": T + w * (comp.hang_below_m - q5 - y)}
    return cols, energy + 0.5 * law.mass_kg * vy**2, 0.5 * law.mass_kg


def energy_balance(result: RunResult) -> dict[str, float]:
    """Energy balance over the run, in J.

    ``W_motor + W_gravity = ΔE_mech + W_dissipated + W_friction − W_parametric`` holds exactly
    for eq. (11)
    with position-dependent masses and stiffnesses (see :mod:`hoisttwin.plant.analytic`); the
    residuals are reported relative to the gross motor work ∫|P_motor| dt.
    """
    e = result.energy
    if not np.isfinite(e["W_motor"][-1]):
        return {"computed": False,
                "reason": "energy integrals not available for this run (MuJoCo with "
                           "track_energy=False, or a run read back from files)"}
    W_m, W_g = float(e["W_motor"][-1]), float(e["W_gravity"][-1])
    W_d, W_p = float(e["W_dissipated"][-1]), float(e["W_parametric"][-1])
    W_f = float(e["W_friction"][-1]) if "W_friction" in e else 0.0
    dE = float(e["E_mech"][-1] - e["E_mech"][0])
    gross = float(e["W_motor_gross"][-1]) if "W_motor_gross" in e else float("nan")
    resid_full = W_m + W_g - dE - W_d - W_f + W_p
    resid_thesis = W_m + W_g - dE - W_d - W_f
    scale = gross if gross > 0 else float("nan")
    return {
        "computed": True,
        "motor_work_J": W_m, "motor_work_gross_J": gross, "gravity_work_J": W_g,
        "delta_mechanical_energy_J": dE, "dissipated_J": W_d, "parametric_work_J": W_p,
        "friction_work_J": W_f,
        "residual_J": resid_full, "residual_rel_gross_motor_work": resid_full / scale,
        "residual_without_parametric_J": resid_thesis,
        "residual_without_parametric_rel": resid_thesis / scale,
    }


def _window_stats(t: np.ndarray, y: np.ndarray, mask: np.ndarray) -> dict[str, float]:
    tt, yy = t[mask], y[mask]
    if yy.size == 0:
        return {}
    i_min, i_max = int(np.argmin(yy)), int(np.argmax(yy))
    return {"min": float(yy[i_min]), "t_min_s": float(tt[i_min]),
            "max": float(yy[i_max]), "t_max_s": float(tt[i_max]), "end": float(yy[-1])}


#: The levelling error is read this long after the end of each trip, s.
LEVELLING_DELAY_S = 1.0


def trip_windows(result: RunResult) -> list[dict[str, Any]]:
    """Each reference trip as the run saw it: the one place that decides what a trip is.

    Keys per trip: ``index``, ``start_s``, ``end_s``, ``window_end_s`` (the next trip's start
    or the run's end), ``in_run`` (it started before the run ended) and ``complete``: the
    run reached :data:`LEVELLING_DELAY_S` after the trip's end and no event acted between its
    start and then (an event stops the car away from the landing the reference goes to).
    Only complete trips have a stop, a levelling error and an error at the stop.
    """
    t = result.time_s
    t_last = float(t[-1])
    trips = result.scenario.reference.trips
    event_times = [ev.time_s for ev in result.scenario.events]
    out = []
    for i, tr in enumerate(trips):
        t_read = tr.end_s + LEVELLING_DELAY_S
        complete = (t_read <= t_last + 1e-9
                    and not any(tr.start_s <= te <= t_read for te in event_times))
        out.append({"index": i + 1, "start_s": tr.start_s, "end_s": tr.end_s,
                    "window_end_s": float(trips[i + 1].start_s if i + 1 < len(trips)
                                          else t_last),
                    "in_run": tr.start_s < t_last, "complete": complete})
    return out


def key_figures(result: RunResult) -> dict[str, Any]:
    """Extremes of car-position and rotor-angle error per trip window, and ranges.

    ``car_position_error_at_stop_m`` is None for a trip that is not complete
    (:func:`trip_windows`).
    """
    t = result.time_s
    out: dict[str, Any] = {"trips": []}
    for w in trip_windows(result):
        t_end = min(w["window_end_s"], float(t[-1]))
        mask = (t >= w["start_s"]) & (t <= t_end)
        at_stop = min(int(np.searchsorted(t, w["end_s"])), t.size - 1)
        out["trips"].append({
            "index": w["index"], "start_s": w["start_s"], "end_s": w["end_s"],
            "window_end_s": float(t_end), "complete": w["complete"],
            "car_position_error_m": _window_stats(t, result["car_position_error_m"], mask),
            "car_position_error_at_stop_m": (float(result["car_position_error_m"][at_stop])
                                             if w["complete"] else None),
            "rotor_angle_error_rad": _window_stats(t, result["rotor_angle_error_rad"], mask),
        })
    everything = np.ones_like(t, dtype=bool)
    for name in ("car_position_error_m", "rotor_angle_error_rad", "rotor_speed_error_rad_s",
                 "motor_torque_Nm", "dynamic_torque_Nm", "stator_angle_rad",
                 "stator_vertical_m", "rope_tension_car_N", "rope_tension_cw_N",
                 "rope_stiffness_car_N_per_m", "car_accel_m_s2"):
        out[name] = _window_stats(t, result[name], everything)
    return out


def drive_summary(result: RunResult) -> dict[str, Any]:
    """The controller block, its peak torque, time at the torque limit and the levelling error.

    The levelling error of a stop is the car-position error :data:`LEVELLING_DELAY_S` after the
    end of the trip; only complete trips (:func:`trip_windows`) have a stop. Keys: the block's gains
    and limits (:meth:`DriveController.describe`), ``peak_torque_N_m`` (largest |M + M_bal|
    on the rotor, ripple included) and ``peak_torque_t_s`` (when), ``stops`` (per trip:
    ``index``, ``t_s``, ``levelling_error_m``, ``car_position_ref_m`` — the landing), and with
    a torque limit ``torque_limit_active``, ``time_at_torque_limit_s`` and
    ``torque_limit_intervals_s``.
    """
    sc = result.scenario
    drive = DriveController.from_params(sc.params, sc.controller, sc.load_kg)
    t = result.time_s
    torque = np.asarray(result["motor_torque_Nm"])
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    at_limit = np.asarray(result.columns["torque_at_limit"]) > 0.5 \
        if "torque_at_limit" in result.columns else np.zeros(t.size, dtype=bool)
    err = np.asarray(result["car_position_error_m"])
    ref_pos = np.asarray(result["car_position_ref_m"])
    stops = []
    for w in trip_windows(result):
        if not w["complete"]:
            continue  # cut off by the run's end or by an event: no stop at a landing
        k = min(int(np.searchsorted(t, w["end_s"] + LEVELLING_DELAY_S - 1e-12)), t.size - 1)
        stops.append({"index": w["index"], "t_s": float(t[k]),
                      "levelling_error_m": float(err[k]), "car_position_ref_m": float(ref_pos[k])})
    k_peak = int(np.argmax(np.abs(torque))) if torque.size else 0
    out: dict[str, Any] = {
        **drive.describe(),
        "peak_torque_N_m": float(np.max(np.abs(torque))) if torque.size else 0.0,
        "peak_torque_t_s": float(t[k_peak]) if torque.size else 0.0,
        "stops": stops,
    }
    if drive.torque_limit_N_m > 0.0:
        runs = _intervals(t, at_limit)
        out["torque_limit_active"] = bool(runs)
        out["time_at_torque_limit_s"] = float(at_limit.sum() * dt)
        out["torque_limit_intervals_s"] = [list(r) for r in runs]
    return out


def _intervals(t: np.ndarray, flag: np.ndarray) -> list[tuple[float, float]]:
    """(start, end) times of the runs of True samples in ``flag`` (sample-resolution)."""
    if not flag.any():
        return []
    edges = np.diff(np.concatenate(([0], flag.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends, strict=True)]


def slack_summary(result: RunResult) -> dict[str, Any]:
    """When each rope side carried no tension (slack, or limp while shortening fast).

    Samples at t = 0 of a zero start (ropes unstretched by construction) are not counted.

    Returns
    -------
    dict
        Per side (``car``, ``counterweight``): ``slack`` (bool), ``first_s`` (s or None),
        ``total_s`` (time with T = 0, s, at sample resolution) and ``intervals`` (count).
    """
    t = result.time_s
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    out: dict[str, Any] = {}
    for side, col in (("car", "rope_tension_car_N"), ("counterweight", "rope_tension_cw_N")):
        flag = (np.asarray(result[col]) <= 0.0) & (t > 0.0)
        runs = _intervals(t, flag)
        out[side] = {"slack": bool(runs), "first_s": runs[0][0] if runs else None,
                     "total_s": float(flag.sum() * dt), "intervals": len(runs)}
    return out


def slip_summary(result: RunResult) -> dict[str, Any] | None:
    """Rope slip on the sheave per trip and per run (None without the slip coupling).

    Sliding means ds/dt ≠ 0: both backends hold ds/dt at exactly 0 while the ropes stick.

    Returns
    -------
    dict
        ``total_slip_m`` (s at the end minus s at the start), ``slip_travel_m`` (∫|ds/dt|),
        ``max_slip_speed_m_s``, ``friction_energy_J``, ``sliding_intervals_s`` (list of
        [onset, end]), ``first_onset_s`` and per trip ``trips``: slip over the trip window.
    """
    if "rope_slip_m" not in result.columns:
        return None
    t = result.time_s
    s, vs = np.asarray(result["rope_slip_m"]), np.asarray(result["rope_slip_speed_m_s"])
    runs = _intervals(t, vs != 0.0)
    trips = []
    tr_list = result.scenario.reference.trips
    for i, tr in enumerate(tr_list):
        t_end = tr_list[i + 1].start_s if i + 1 < len(tr_list) else t[-1]
        mask = (t >= tr.start_s) & (t <= t_end)
        if mask.any():
            trips.append({"index": i + 1, "slip_m": float(s[mask][-1] - s[mask][0]),
                          "slip_travel_m": float(np.trapezoid(np.abs(vs[mask]), t[mask])),
                          "max_slip_speed_m_s": float(np.max(np.abs(vs[mask])))})
    return {
        "total_slip_m": float(s[-1] - s[0]),
        "slip_travel_m": float(np.trapezoid(np.abs(vs), t)),
        "max_slip_speed_m_s": float(np.max(np.abs(vs))),
        "friction_energy_J": float(np.trapezoid(result["friction_power_W"], t)),
        "sliding_intervals_s": [list(r) for r in runs],
        "first_onset_s": runs[0][0] if runs else None,
        "trips": trips,
    }


def _crossing(t: np.ndarray, y: np.ndarray, i0: int, sign: float) -> float | None:
    """First time after sample ``i0`` at which ``sign·y`` reaches 0 or below (linear
    interpolation between samples), or None."""
    z = sign * y[i0:]
    below = np.flatnonzero(z <= 0.0)
    if below.size == 0:
        return None
    j = int(below[0]) + i0
    if j == i0:
        return float(t[i0])
    ya, yb = float(sign * y[j - 1]), float(sign * y[j])
    return float(t[j - 1] + (t[j] - t[j - 1]) * ya / (ya - yb)) if ya != yb else float(t[j])


#: A stop is one the car stays in: after it, within the event's window, the car moves no more
#: than this (m). The rope bounce of an emergency stop held by the brake is ~1.5 mm.
HOLD_TOLERANCE_M = 0.01
#: Car speed (m/s) above which the car is moving again after a stop that did not hold.
MOVING_SPEED_M_S = 1e-3


def _held_stop(t: np.ndarray, v: np.ndarray, x: np.ndarray, i0: int, sign: float,
               t_event: float, moving: bool) -> float | None:
    """The time of the first stop after sample ``i0`` that the car stays in, or None.

    A candidate is a zero crossing of the car speed (or the event itself, for a car at rest
    then); it counts only if the car then moves less than :data:`HOLD_TOLERANCE_M` until the
    window's end — a speed that crosses zero once while the car moves on (no brake torque,
    a released brake) is no stop.
    """
    t_stop = _crossing(t, v, i0, sign) if moving else t_event
    while t_stop is not None:
        k = min(int(np.searchsorted(t, t_stop)), t.size - 1)
        if np.max(np.abs(x[k:] - _at(t, x, t_stop))) <= HOLD_TOLERANCE_M:
            return t_stop
        again = np.flatnonzero(np.abs(v[k:]) > MOVING_SPEED_M_S)
        if again.size == 0:
            return None
        j = k + int(again[0])
        t_stop = _crossing(t, v, j, 1.0 if v[j] > 0.0 else -1.0)
    return None


def _at(t: np.ndarray, y: np.ndarray, tk: float) -> float:
    return float(np.interp(tk, t, y))


def events_summary(result: RunResult) -> dict[str, Any] | None:
    """Per event: what it did to the car and the ropes; and the buffers' peaks.

    Each event's window runs from its time to the next event (or the end of the run). For
    ``emergency_stop``, ``power_loss`` and ``brake`` the stop is measured: the car is at rest
    at the first zero crossing of its speed (interpolated between samples);
    ``stopping_distance_m`` is the car's travel from the event to then, ``stopping_time_s``
    the time, ``mean_decel_m_s2`` = speed at the event / stopping time,
    ``mean_decel_braking_m_s2`` the same from the instant the brake reaches full torque,
    ``peak_decel_m_s2`` the largest car acceleration against the motion. ``None`` without
    events and buffers.
    """
    sc = result.scenario
    if not sc.events and not sc.buffers_active:
        return None
    t = result.time_s
    plan = EventPlan(sc.events, sc.params.brake)
    x, v, a = (np.asarray(result[c]) for c in ("car_position_m", "car_speed_m_s",
                                               "car_accel_m_s2"))
    tc, tw = np.asarray(result["rope_tension_car_N"]), np.asarray(result["rope_tension_cw_N"])
    s = np.asarray(result.columns["rope_slip_m"]) if "rope_slip_m" in result.columns else None
    out_events = []
    for n, ev in enumerate(sc.events):
        t_end = sc.events[n + 1].time_s if n + 1 < len(sc.events) else float(t[-1])
        i0 = int(np.searchsorted(t, ev.time_s - 1e-12))
        i1 = int(np.searchsorted(t, t_end + 1e-12, side="right"))
        win = slice(i0, max(i1, i0 + 1))
        item: dict[str, Any] = {**ev.describe()}
        tmin = float(min(tc[win].min(), tw[win].min()))
        item.update({
            "peak_tension_car_N": float(tc[win].max()),
            "peak_tension_counterweight_N": float(tw[win].max()),
            "min_tension_N": tmin, "slack": bool(tmin <= 0.0),
            "slip_during_event_m": (float(s[win][-1] - s[win][0]) if s is not None else 0.0),
        })
        if ev.kind in STOP_KINDS:
            v0 = _at(t, v, ev.time_s)
            x0 = _at(t, x, ev.time_s)
            sign = 1.0 if v0 >= 0.0 else -1.0
            t_stop = _held_stop(t[:i1], v[:i1], x[:i1], i0, sign, ev.time_s, abs(v0) > 1e-6)
            item["speed_at_event_m_s"] = v0
            if t_stop is None:
                item.update({"stopped": False, "stopping_distance_m": None,
                             "stopping_time_s": None, "mean_decel_m_s2": None,
                             "mean_decel_braking_m_s2": None, "peak_decel_m_s2": None})
            else:
                dt_stop = t_stop - ev.time_s
                t_full = ev.time_s + plan.delay_s + plan.rise_s
                k_stop = int(np.searchsorted(t, t_stop, side="right"))
                seg = slice(i0, max(k_stop, i0 + 1))
                item.update({
                    "stopped": True,
                    "stop_time_s": t_stop,
                    "stopping_distance_m": abs(_at(t, x, t_stop) - x0),
                    "stopping_time_s": dt_stop,
                    "mean_decel_m_s2": abs(v0) / dt_stop if dt_stop > 0.0 else None,
                    "mean_decel_braking_m_s2": (abs(_at(t, v, t_full)) / (t_stop - t_full)
                                                if t_stop > t_full else None),
                    "peak_decel_m_s2": float(np.max(-sign * a[seg])),
                    "slip_to_stop_m": (_at(t, s, t_stop) - _at(t, s, ev.time_s)
                                       if s is not None else 0.0),
                })
        out_events.append(item)
    buffers: dict[str, Any] | None = None
    if sc.buffers_active:
        b = sc.params.buffers
        assert b is not None
        xc = -sc.params.rope.travel_m - b.car_runby_m - x
        xw = np.asarray(result["counterweight_position_m"]) - b.counterweight_runby_m
        buffers = {}
        for name, comp, force, stroke in (
                ("car", xc, result["car_buffer_force_N"], b.car_stroke_m),
                ("counterweight", xw, result["counterweight_buffer_force_N"],
                 b.counterweight_stroke_m)):
            force = np.asarray(force)
            k = int(np.argmax(force))
            buffers[name] = {"struck": bool(np.any(comp > 0.0)),
                             "peak_force_N": float(force[k]), "t_peak_force_s": float(t[k]),
                             "peak_compression_m": float(max(np.max(comp), 0.0)),
                             "stroke_m": stroke,
                             # a hydraulic buffer has a solid stop: resting on it (a few mm
                             # into its 1e7 N/m) is not beyond the stroke, 1 cm is
                             "beyond_stroke": bool(np.max(comp) > stroke + (
                                 0.01 if b.type == "hydraulic" else 0.0))}
    return {"events": out_events, "buffers": buffers}



#: A run whose car leaves its reference by more than this (m; before the first event) is
#: not a normal run: it is said in one warning line and in summary.json. The thesis
#: machine's largest error on its trips is ~5 mm.
CAR_ERROR_WARNING_M = 0.05


def run_warnings(result: RunResult) -> list[str]:
    """What a user must not overlook in a run that did not fail: the car far from its
    reference (beyond :data:`CAR_ERROR_WARNING_M`, before any event: after one the
    reference goes on without the car) and a rope that went slack."""
    out = []
    t = result.time_s
    err = np.asarray(result["car_position_error_m"])
    if result.scenario.events:
        err = err[t <= result.scenario.events[0].time_s]
    if err.size and np.max(np.abs(err)) > CAR_ERROR_WARNING_M:
        k = int(np.argmax(np.abs(err)))
        # The part a drive levelling by the rotor angle cannot see: the ropes' static
        # stretch under the car side's weight, m2·g/(i·k) per fall, the car sinking by 1/i.
        p = result.scenario.params
        i = p.roping.ratio
        kc, _kw, _cc, _cw, m2, _m3 = RopeModel(p, result.scenario.load_kg).at(
            float(result["car_position_m"][k]))
        stretch = m2 * p.environment.gravity_m_s2 / (i * i * kc)
        out.append(f"car_position_error_m = {err[k]:+.3f} m at t = {t[k]:.2f} s: the car did "
                   f"not follow its reference (expected within ±{CAR_ERROR_WARNING_M:g} m; "
                   f"the ropes' static stretch there is {-stretch:+.3f} m; a torque or rate "
                   "limit, a weak drive or slip?)")
    if "tie_down_force_N" in result.columns:
        f = np.asarray(result["tie_down_force_N"])
        limit = result.scenario.params.compensation.tie_down_force_limit_N
        if f.size and float(f.max()) > limit:
            k = int(np.argmax(f))
            out.append(f"tie_down_force_N = {f[k] / 1e3:.1f} kN at t = {t[k]:.2f} s: beyond "
                       f"compensation.tie_down_force_limit_N = {limit / 1e3:g} kN (the model "
                       "holds the sheave whatever the force; a real tie-down would give way)")
    for side, info in slack_summary(result).items():
        if info["slack"]:
            out.append(f"rope_tension_{'car' if side == 'car' else 'cw'}_N = 0 from "
                       f"t = {info['first_s']:.3f} s: the {side}-side rope went slack "
                       f"({info['total_s']:.3f} s in all)")
    return out


@dataclass(frozen=True)
class Readouts:
    """Everything read off a run once: the plant-level readouts of :class:`RunResult`.

    Attributes
    ----------
    trips : list of dict
        :func:`trip_windows`: each reference trip with its ``complete`` flag.
    key_figures : dict
        :func:`key_figures` (error extremes per trip, the error at the stop of complete
        trips, ranges).
    drive : dict
        :func:`drive_summary` (the controller, peak torque, the stops of complete trips).
    slack, slip, events, energy_balance : dict or None
        :func:`slack_summary`, :func:`slip_summary`, :func:`events_summary`,
        :func:`energy_balance`.
    warnings : list of str
        :func:`run_warnings`: what makes the run not a normal one, one line each.
    safety : dict or None
        :func:`~hoisttwin.plant.safety.safety_summary`: buffer strikes, the governor trip
        and the safety gear's stop, the brake per set (runs with events or buffers).
    """

    trips: list[dict[str, Any]]
    key_figures: dict[str, Any]
    drive: dict[str, Any]
    slack: dict[str, Any]
    slip: dict[str, Any] | None
    events: dict[str, Any] | None
    energy_balance: dict[str, Any]
    warnings: list[str]
    safety: dict[str, Any] | None = None

    @classmethod
    def of(cls, result: RunResult) -> Readouts:
        """Compute the readouts of ``result`` (use ``result.readouts``: computed once)."""
        return cls(trips=trip_windows(result), key_figures=key_figures(result),
                   drive=drive_summary(result), slack=slack_summary(result),
                   slip=slip_summary(result), events=events_summary(result),
                   energy_balance=energy_balance(result), warnings=run_warnings(result),
                   safety=safety_summary(result))
