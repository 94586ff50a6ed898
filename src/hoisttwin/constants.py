"""Named choices and thesis numbers with one home each (no heavy imports: the CLI reads them).

Numbers that describe the machine live in the machine file (``data/thesis_machine.toml``);
this module holds what describes a *run* of the thesis and the names the layers share.
"""

from __future__ import annotations

__all__ = ["PROFILES", "STARTS", "THESIS_DURATION_S", "DEFAULT_SAMPLE_INTERVAL_S",
           "TEST_LOAD_FRACTION", "JOINTS", "COORDINATES", "THESIS_MEDIAN_ORDER",
           "SLIP_JOINT", "COUPLINGS", "CONTROLLERS"]

#: Reference profiles by name: the thesis' two trips (docs/model.md §4) or a zero reference
#: (Fig. 8).
PROFILES = ("thesis", "static")
#: Initial states: static equilibrium (docs/model.md §5) or all-zero (the thesis' integrators).
STARTS = ("equilibrium", "zero")
#: The thesis simulates 50 s.
THESIS_DURATION_S = 50.0
#: The thesis' measured and simulated data are sampled at 5 ms.
DEFAULT_SAMPLE_INTERVAL_S = 0.005
#: The thesis median-filters measured speeds over 100 samples (0.5 s at 5 ms).
THESIS_MEDIAN_ORDER = 100
#: The thesis coordinates q1..q5 (docs/model.md §1) ...
COORDINATES = ("q1", "q2", "q3", "q4", "q5")
#: ... and the MuJoCo joint of each (models/hoist.xml).
JOINTS = ("frame_z", "frame_tilt", "sheave", "car_z", "cw_z")
#: The joint of the rope slip s relative to the sheave rim (only with ``--coupling slip``).
SLIP_JOINT = "rope_slip"
#: Rope–sheave couplings by name (``--coupling``; hoisttwin.plant.ropes.COUPLINGS).
COUPLINGS = ("noslip", "slip")
#: Drive controllers by name (``--controller``; hoisttwin.plant.controller, docs/control.md):
#: the thesis' proportional speed loop, a PI speed loop, a car-position loop around it.
CONTROLLERS = ("thesis", "pi", "cascade")

#: Largest car load of a run as a fraction of the rated load ``car.max_load_kg``: EN 81-20's
#: car-loading traction test puts 125 % of the rated load in the car (scenario files, saved
#: runs and the EN 81-50 hand check use this one number).
TEST_LOAD_FRACTION = 1.25
