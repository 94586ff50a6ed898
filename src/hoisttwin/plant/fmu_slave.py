"""The FMI 2.0 co-simulation slave of the MuJoCo twin (pythonfmu): what runs inside the FMU.

``hoisttwin fmu`` (:mod:`hoisttwin.io.fmu`) packs a one-line script importing
:class:`HoistTwin` into an FMU; on the target, pythonfmu's binary starts Python, imports that
script and drives this class through the FMI calls. So the target needs Python with
hoisttwin (and pythonfmu) installed; the FMU carries only the entry script, the machine
parameters it was built with (``resources/hoisttwin_fmu.json``) and pythonfmu's loader.

The slave holds a :class:`~hoisttwin.plant.mujoco_twin.MujocoTwin` in a stepping session
(``start`` → ``advance`` per ``doStep`` → ``stop``); nothing here restates a law:

* inputs: ``speed_reference_m_s`` (car speed, m/s, up +) used while ``use_speed_reference``
  is true — the callback reads it from the case record instead of the profile, held over the
  communication step; false (the default): the machine file's trips (the thesis' two trips),
  so that the FMU alone reproduces ``hoisttwin run --model mujoco``. ``brake_applied``: each
  change becomes a ``brake`` / ``release_brake`` event at that communication point
  (:mod:`hoisttwin.plant.events`: the brake engages after ``[brake].delay_s`` and rises over
  ``rise_time_s``; the drive keeps running), given to the twin's phase table while stepping.
* parameters: ``load_kg`` and ``machine_file`` (empty: the machine packed into the FMU).
* outputs: the run's columns at each communication point (:data:`OUTPUTS`), derived by
  :func:`~hoisttwin.plant.result.make_result` as a run derives them.

The communication step must be a whole multiple of the twin's time step (1.25e-4 s), e.g.
5 ms; the run ends with an error at the first step that diverges or leaves the shaft.
"""

from __future__ import annotations

import json
import math
import traceback
from pathlib import Path
from typing import Any

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from hoisttwin.params import HoistParams, ParameterError, load_params
from hoisttwin.plant.events import Event
from hoisttwin.plant.mujoco_twin import MujocoTwin
from hoisttwin.plant.result import ALL_COLUMNS, COLUMNS
from hoisttwin.plant.scenario import build_case
from hoisttwin.version import __version__

__all__ = ["HoistTwin", "pin_entry_namespace", "OUTPUTS", "INPUTS", "PARAMETERS", "CONFIG_FILE",
           "MAX_TIME_S"]

#: The file in the FMU's resources that holds the machine and the defaults it was built with.
CONFIG_FILE = "hoisttwin_fmu.json"
#: Outputs: the run's columns (``timeseries.csv`` names and units), and the brake's torque.
OUTPUTS: tuple[str, ...] = (*(k for k in COLUMNS if k != "time_s"), "brake_torque_N_m")
#: Inputs: name -> (unit, description).
INPUTS: dict[str, tuple[str, str]] = {
    "speed_reference_m_s": ("m/s", "car speed reference, up positive; used while "
                                   "use_speed_reference is true, held over each step"),
    "use_speed_reference": ("-", "true: follow speed_reference_m_s; false: the machine "
                                 "file's trips (the thesis reference)"),
    "brake_applied": ("-", "machine brake command: true applies it (engages after "
                           "[brake].delay_s, rises over rise_time_s), false releases it"),
}
#: Parameters: name -> (unit, description).
PARAMETERS: dict[str, tuple[str, str]] = {
    "load_kg": ("kg", "load in the car (0 … car.max_load_kg)"),
    "machine_file": ("-", "machine parameter file (TOML, layout of 'hoisttwin params') or a "
                          "shipped machine's name on the target; empty: the machine packed "
                          "into the FMU when it was built"),
}
#: Longest simulated time, s (a scenario's limit, :func:`~hoisttwin.plant.scenario.build_case`).
MAX_TIME_S = 3600.0


class HoistTwin(Fmi2Slave):
    """The MuJoCo twin of the hoisting machine as an FMI 2.0 co-simulation slave.

    Built by pythonfmu with ``instance_name`` and ``resources`` (the FMU's resources folder,
    holding :data:`CONFIG_FILE`). The twin is made in ``exit_initialization_mode`` (after
    the master has set the parameters) and started in static equilibrium at the start time.
    """

    author = "hoisttwin"
    description = ("Elevator hoisting machine (Sokka 2018): MuJoCo twin of hoisttwin "
                   f"{__version__}, lumped ropes; needs Python with hoisttwin installed")
    version = __version__
    #: The thesis run: 50 s, sampled every 5 ms as ``hoisttwin run``.
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=50.0, step_size=0.005)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        config = self._config()
        self._machine: dict[str, Any] | None = config.get("machine")
        self._machine_source = str(config.get("machine_source", "packed machine"))
        # FMI variables (attributes read and written by name through pythonfmu).
        self.load_kg = float(config.get("load_kg", 0.0))
        self.machine_file = ""
        self.speed_reference_m_s = 0.0
        self.use_speed_reference = False
        self.brake_applied = False
        self._out: dict[str, float] | None = None  # derived when first read after a step
        self._twin: MujocoTwin | None = None
        self._failed = False
        self._events: list[Event] = []
        self._brake = False
        self._start_s = 0.0
        fixed = Fmi2Variability.fixed
        self.register_variable(Real("load_kg", causality=Fmi2Causality.parameter,
                                    variability=fixed, description=_doc(PARAMETERS, "load_kg")))
        self.register_variable(String("machine_file", causality=Fmi2Causality.parameter,
                                      variability=fixed,
                                      description=_doc(PARAMETERS, "machine_file")))
        self.register_variable(Real("speed_reference_m_s", causality=Fmi2Causality.input,
                                    description=_doc(INPUTS, "speed_reference_m_s")))
        for name in ("use_speed_reference", "brake_applied"):
            self.register_variable(Boolean(name, causality=Fmi2Causality.input,
                                           variability=Fmi2Variability.discrete,
                                           description=_doc(INPUTS, name)))
        for name in OUTPUTS:
            unit, text = ALL_COLUMNS[name]
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        description=f"{text} [{unit}]",
                                        getter=lambda n=name: self._output(n)))

    def _config(self) -> dict[str, Any]:
        """The build's machine and defaults (:data:`CONFIG_FILE`), empty if not packed."""
        if self.resources is None:
            return {}
        path = Path(self.resources) / CONFIG_FILE
        if not path.is_file():
            return {}
        return json.loads(path.read_text("utf-8"))

    def _params(self) -> HoistParams:
        if self.machine_file:
            return load_params(self.machine_file)
        if self._machine is None:
            raise ParameterError(f"machine_file: empty, and the FMU packs no machine "
                                 f"({CONFIG_FILE} missing): expected a machine file")
        return HoistParams.from_dict(self._machine, source=self._machine_source)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """Keep the start time (the twin starts there); the stop time and tolerance are not
        needed (the step is the twin's, and it runs up to :data:`MAX_TIME_S`)."""
        self._start_s = float(start_time)

    def exit_initialization_mode(self) -> None:
        """Build the twin from the parameters and start it in static equilibrium."""
        try:
            params = self._params()
            if not 0.0 <= self._start_s < MAX_TIME_S:
                raise ParameterError(f"start time = {self._start_s!r}: expected 0 ≤ t < "
                                     f"{MAX_TIME_S:g} s")
            # No events yet (the brake input adds them), no buffers: the thesis' twin.
            scenario = build_case(load_kg=self.load_kg, params=params,
                                  duration_s=MAX_TIME_S, buffers=False)
            twin = MujocoTwin(scenario, live_events=params.brake is not None)
            twin.start(twin.initial_state(), self._start_s, hold=False)
            self._twin = twin
            self._brake = False
            self._events = []
            self._apply_inputs()
            self._out = None
        except Exception as exc:  # one line in the FMU's log; the master sees fmi2Error
            self._fail(exc)
            raise

    def _apply_inputs(self) -> None:
        twin = self._twin
        assert twin is not None
        if self.use_speed_reference:
            v = float(self.speed_reference_m_s)
            if not math.isfinite(v):
                raise ParameterError(f"speed_reference_m_s = {v!r}: expected a finite speed "
                                     "in m/s")
            twin.set_speed_reference(v)
        else:
            twin.set_speed_reference(None)
        applied = bool(self.brake_applied)
        if applied != self._brake:
            if twin.plan is None:
                raise ParameterError(f"brake_applied: the machine ({twin.params.source}) has no "
                                     "[brake] section (torque_N_m, delay_s, rise_time_s)")
            t = float(twin.data.time)
            self._events.append(Event(t, "brake" if applied else "release_brake"))
            twin.set_events(self._events)
            self._brake = applied

    def _output(self, name: str) -> float:
        """One output; the columns are derived once per step, when first asked for (a
        master that reads less often than it steps pays less: ~0.3 ms per derivation)."""
        if self._out is None:
            self._out = self._outputs()
        return self._out[name]

    def _outputs(self) -> dict[str, float]:
        if self._twin is None:  # before initialisation (the builder reads no outputs)
            return dict.fromkeys(OUTPUTS, 0.0)
        cols = self._twin.outputs()
        # brake_torque_N_m is a column of runs with events only: 0 before the first command.
        return {name: cols.get(name, 0.0) for name in OUTPUTS}

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Apply the inputs at ``current_time`` and step the twin by ``step_size`` (s)."""
        twin = self._twin
        if twin is None or self._failed:
            # A failed step may have left the twin diverged or half-stepped: no more steps.
            self.log("hoisttwin: doStep after a failed step or before initialisation",
                     Fmi2Status.error)
            return False
        try:
            h = twin.timestep_s
            if abs(float(twin.data.time) - current_time) > 0.5 * h:
                raise ParameterError(f"doStep at t = {current_time!r} s: the twin is at "
                                     f"{float(twin.data.time):.9g} s (no rollback)")
            if current_time + step_size >= MAX_TIME_S:
                raise ParameterError(f"doStep to {current_time + step_size:g} s: expected "
                                     f"less than {MAX_TIME_S:g} s")
            self._apply_inputs()
            twin.advance(current_time + step_size)
            self._out = None
            return True
        except Exception as exc:  # pythonfmu reports a False step as fmi2Discard
            self._fail(exc)
            self._failed = True
            return False

    def terminate(self) -> None:
        """End the twin's session; the outputs of the last step stay readable."""
        if self._twin is not None:
            if self._out is None:
                self._out = self._outputs()
            self._twin.stop()

    def _fail(self, exc: BaseException) -> None:
        text = " ".join(str(exc).split()) or type(exc).__name__
        self.log(f"hoisttwin: {text}", Fmi2Status.error)
        if not isinstance(exc, ParameterError):  # not bad input: where it happened
            self.log(traceback.format_exc(), Fmi2Status.error)


#: Extra references to the FMU entry module's namespace (:func:`pin_entry_namespace`).
_PINNED: list[dict[str, Any]] = []


def pin_entry_namespace(namespace: dict[str, Any]) -> None:
    """Hold one more reference to the FMU entry script's namespace; the script calls this.

    pythonfmu 0.7's loader (``findClass`` in its binary) executes the entry script again in
    the module's namespace at every instantiation and then releases a reference to that
    namespace which it only borrowed (``Py_DECREF`` of ``PyModule_GetDict``'s result).
    Without a reference per execution the namespace is freed after the first instance, and
    the second instance in one process (a master that instantiates twice, the tests) fails
    with "module has no attribute 'HoistTwin'". The cost is one list entry per instance.
    """
    _PINNED.append(namespace)


def _doc(table: dict[str, tuple[str, str]], name: str) -> str:
    unit, text = table[name]
    return f"{text} [{unit}]"
