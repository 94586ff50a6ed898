"""A self-standing MJCF of one case: the compiled twin, holding still without Python.

The twins (:class:`~hoisttwin.plant.mujoco_twin.MujocoTwin`,
:class:`~hoisttwin.plant.segmented.SegmentedTwin`) compile ``models/hoist.xml`` through
:func:`~hoisttwin.plant.mujoco_twin.build_spec` and then write the rope numbers and the speed
loop per step from a callback. :func:`mjcf_spec` builds the same twin, puts it at the case's
static equilibrium, and writes into its ``MjSpec`` what the callback would hold constant
there, so that plain ``mj_step`` (or MuJoCo's viewer, ``python -m mujoco.viewer --mjcf``
the file) holds still:

* masses and inertias of every body, rope stiffness and damping of every rope tendon: the
  values the twin's rope update writes for the equilibrium car position (read back from the
  twin's compiled model, not computed again here);
* the speed loop as actuator ``motor``: a velocity servo on the air-gap tendon ``motor_gap``
  (rotor +, stator −), force Km·(ctrl − ω_gap), ``ctrl`` the speed reference in rad/s (0:
  hold). The thesis loop's 1 ms torque filter (eq. 13) is left out: a filter state can only
  follow a command that depends on the state through a callback;
* the balance torque M_bal = r·g·(m2 − m3) (+ the balance-torque error) as actuator
  ``balance``: a constant bias force (``biasprm[0]``), independent of ``ctrl``;
* with segmented ropes, the rope half-segments riding on the sheave: their weight on q1 and
  torque on q3 (the twin's ``qfrc_applied``) as constant bias forces too
  (actuators ``rim_rope_<joint>``);
* a keyframe ``equilibrium`` with the equilibrium ``qpos`` (velocities 0, ``ctrl`` 0);
* integrator ``implicitfast``: the servo's damping Km/J2 ≈ 1.5e5 1/s would need h < 1.3e-5 s
  explicitly; implicit in velocity it is stable at the twin's step.

What the file lacks against the full twin is in ``models/README.md`` (the rope numbers are
frozen at the start position, no slip, no events, no filter).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from hoisttwin.plant.analytic import STATE_INDEX
from hoisttwin.plant.mujoco_twin import DEFAULT_TIMESTEP_S, INTEGRATORS, MujocoTwin
from hoisttwin.plant.scenario import Scenario
from hoisttwin.version import __version__

__all__ = ["mjcf_spec", "mjcf_text", "EXPORT_INTEGRATOR", "KEYFRAME", "ROPES"]

#: Integrator of the exported file (module docstring).
EXPORT_INTEGRATOR = "implicitfast"
#: Name of the keyframe with the static equilibrium.
KEYFRAME = "equilibrium"
#: Rope models that can be exported (``hoisttwin mjcf --rope``).
ROPES = ("lumped", "segments")

_FIXED = mujoco.mjtGain.mjGAIN_FIXED
_AFFINE = mujoco.mjtBias.mjBIAS_AFFINE
_NO_DYN = mujoco.mjtDyn.mjDYN_NONE


def _equilibrium_twin(scenario: Scenario, rope: str, segments: int | None
                      ) -> tuple[Any, np.ndarray, float, float]:
    """The twin at static equilibrium: (twin, qpos, M_bal in N·m, Km in N·m·s)."""
    if rope == "lumped":
        twin = MujocoTwin(scenario, callback="python")
        x = twin._analytic.initial_state()  # the analytic model's equilibrium, as a run starts
        q = x[[STATE_INDEX[n] for n in ("q1", "q2", "q3", "q4", "q5")]]
        twin.set_state(q, np.zeros(5), 0.0)  # writes the rope numbers for this car position
        m2, m3 = twin.ropes.side_masses(float(q[3]))
        mujoco.mj_forward(twin.model, twin.data)
        return twin, twin.data.qpos.copy(), float(twin.loop.balance_torque(m2, m3)), \
            float(twin.loop.gain_N_m_s)
    from hoisttwin.plant.segmented import DEFAULT_SEGMENTS, SegmentedTwin

    twin = SegmentedTwin(scenario, segments or DEFAULT_SEGMENTS)
    qpos, q4 = twin.equilibrium()
    twin.data.qpos[:] = qpos
    twin.data.qvel[:] = 0.0
    mujoco.mj_forward(twin.model, twin.data)  # link lengths for the slack test of set_ropes
    twin.set_ropes(q4)
    m2, m3 = twin.side_masses(q4)
    return twin, qpos, float(twin.loop.balance_torque(m2, m3)), float(twin.loop.gain_N_m_s)


def mjcf_spec(scenario: Scenario, *, rope: str = "lumped", segments: int | None = None
              ) -> mujoco.MjSpec:
    """The twin of ``scenario`` as a self-standing ``MjSpec`` (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The case (load, machine, start position); its profile and events are not exported.
    rope : {"lumped", "segments"}
        The lumped twin, or the twin with N-link ropes.
    segments : int, optional
        Links per rope with ``rope="segments"`` (default that twin's default, 20).

    Returns
    -------
    mujoco.MjSpec
        Compiles on its own; ``spec.to_xml()`` is the file.
    """
    from hoisttwin.params import ParameterError

    if rope not in ROPES:
        raise ParameterError(f"rope = {rope!r}: expected one of {', '.join(ROPES)}")
    if scenario.coupling != "noslip":
        raise ParameterError(f"coupling = {scenario.coupling!r}: the exported model has no "
                             "slip law (it runs in the twin's callback): expected noslip")
    if scenario.events or scenario.buffers_active:
        raise ParameterError(f"events = {len(scenario.events)} event(s): the exported model "
                             "has no events, brake or buffers (they run in the twin's "
                             "callback): expected none")
    if scenario.controller != "thesis":
        raise ParameterError(f"controller = {scenario.controller!r}: the exported model's "
                             "speed loop is the thesis' P loop (a velocity servo): expected "
                             "thesis")
    twin, qpos, m_bal, km = _equilibrium_twin(scenario, rope, segments)
    spec, model = twin.spec, twin.model
    spec.option.integrator = INTEGRATORS[EXPORT_INTEGRATOR]
    spec.option.timestep = DEFAULT_TIMESTEP_S
    # Masses, inertias and rope numbers as the twin's rope update left them in the model.
    for body in spec.bodies:
        if body.name == "world":
            continue
        i = model.body(body.name).id
        body.explicitinertial = True
        body.mass = float(model.body_mass[i])
        body.inertia = model.body_inertia[i].tolist()
        body.ipos = model.body_ipos[i].tolist()
        body.iquat = model.body_iquat[i].tolist()
    for tendon in spec.tendons:
        i = model.tendon(tendon.name).id
        tendon.stiffness = [float(model.tendon_stiffness[i]), 0.0, 0.0]
        tendon.damping = [float(model.tendon_damping[i]), 0.0, 0.0]
    # The speed loop at rest: a velocity servo on the air gap, ctrl = ω_ref (rad/s).
    motor = spec.actuator("motor")
    motor.dyntype = _NO_DYN
    motor.actearly = 0
    motor.gaintype, motor.gainprm[0] = _FIXED, km
    motor.biastype = _AFFINE
    motor.biasprm[:3] = [0.0, 0.0, -km]
    balance = spec.actuator("balance")
    balance.gaintype, balance.gainprm[0] = _FIXED, 0.0
    balance.biastype = _AFFINE
    balance.biasprm[:3] = [m_bal, 0.0, 0.0]
    # Constant generalised forces the twin applies (the segmented rope's rim half-segments).
    applied = twin.data.qfrc_applied
    for j in range(model.njnt):
        force = float(applied[model.jnt_dofadr[j]])
        if force != 0.0:
            act = spec.add_actuator(name=f"rim_rope_{model.joint(j).name}",
                                    target=model.joint(j).name,
                                    trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.gaintype, act.gainprm[0] = _FIXED, 0.0
            act.biastype = _AFFINE
            act.biasprm[:3] = [force, 0.0, 0.0]
    spec.nuserdata = 0  # the compiled callback's case record is not part of the file
    nu = len(spec.actuators)
    spec.add_key(name=KEYFRAME, qpos=qpos.tolist(), qvel=[0.0] * model.nv, ctrl=[0.0] * nu)
    return spec


def _numbers(values: Any, count: int) -> str:
    """The first ``count`` values as the shortest text that reads back bit-identical."""
    texts = (repr(float(v)) for v in np.ravel(values)[:count])
    return " ".join(s[:-2] if s.endswith(".0") else s for s in texts)  # 875.0 -> 875


def _exact_numbers(xml: str, model: mujoco.MjModel) -> str:
    """``xml`` with every number of the dynamics written to the last bit.

    MuJoCo's XML writer prints 6 significant digits (a car mass of 1731.2589 kg becomes
    1731.26). Each attribute that carries a number of the model is rewritten here from the
    compiled model (same element by name, same number of values as MuJoCo wrote):
    positions, masses, inertias, joint and tendon stiffness, damping and spring lengths,
    tendon coefficients, actuator parameters, the keyframe and the time step and gravity.
    """
    import xml.etree.ElementTree as ET

    root = ET.fromstring(xml)

    def put(el: ET.Element, attr: str, values: Any) -> None:
        if attr in el.attrib:
            el.set(attr, _numbers(values, len(el.get(attr, "").split())))

    opt = root.find("option")
    if opt is not None:
        put(opt, "timestep", [model.opt.timestep])
        put(opt, "gravity", model.opt.gravity)
    for el in root.iter("body"):
        i = model.body(el.get("name")).id
        put(el, "pos", model.body_pos[i])
        inertial = el.find("inertial")
        if inertial is not None:
            put(inertial, "mass", [model.body_mass[i]])
            put(inertial, "diaginertia", model.body_inertia[i])
            put(inertial, "pos", model.body_ipos[i])
    for el in root.iter("joint"):
        if "joint" in el.attrib:  # a tendon's <joint joint=... coef=...>: below
            continue
        j = model.joint(el.get("name"))
        put(el, "stiffness", [model.jnt_stiffness[j.id]])
        put(el, "damping", [model.dof_damping[j.dofadr[0]]])
    for tag, pos, size in (("site", model.site_pos, model.site_size),
                           ("geom", model.geom_pos, model.geom_size)):
        for el in root.iter(tag):
            if el.get("name") is None:
                continue
            i = (model.site if tag == "site" else model.geom)(el.get("name")).id
            put(el, "pos", pos[i])
            put(el, "size", size[i])
    tendons = root.find("tendon")
    for el in tendons if tendons is not None else ():
        i = model.tendon(el.get("name")).id
        put(el, "stiffness", [model.tendon_stiffness[i]])
        put(el, "damping", [model.tendon_damping[i]])
        put(el, "springlength", model.tendon_lengthspring[i])
        adr = int(model.tendon_adr[i])
        for k, wrap in enumerate(el):
            put(wrap, "coef", [model.wrap_prm[adr + k]])
    actuators = root.find("actuator")
    for el in actuators if actuators is not None else ():
        i = model.actuator(el.get("name")).id
        for attr, values in (("gainprm", model.actuator_gainprm[i]),
                             ("biasprm", model.actuator_biasprm[i]),
                             ("dynprm", model.actuator_dynprm[i]),
                             ("gear", model.actuator_gear[i])):
            put(el, attr, values)
    for el in root.iter("key"):
        k = model.key(el.get("name")).id
        put(el, "qpos", model.key_qpos[k])
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def mjcf_text(scenario: Scenario, *, rope: str = "lumped", segments: int | None = None
              ) -> str:
    """The MJCF of :func:`mjcf_spec` as text, with a header comment saying what it is.

    Every number of the dynamics is written to the last bit (:func:`_exact_numbers`): the
    file compiles to the same masses, stiffnesses, actuator parameters and keyframe as the
    spec.
    """
    spec = mjcf_spec(scenario, rope=rope, segments=segments)
    model = spec.compile()  # refuses a spec that would not load, before anything is written
    xml = _exact_numbers(spec.to_xml(), model)
    rope_text = "lumped rope masses" if rope == "lumped" else \
        f"{segments or 'default'}-link ropes"
    header = (
        f"<!--\n  Exported by hoisttwin {__version__} ('hoisttwin mjcf'): {scenario.label}, "
        f"{rope_text},\n  machine {Path(str(scenario.params.source)).name}, car at "
        f"{scenario.start_position_m:g} m.\n"
        "  Self-standing: masses, inertias and rope stiffness/damping of the static "
        "equilibrium,\n  the speed loop as the velocity servo 'motor' (ctrl = speed "
        "reference, rad/s), the balance\n  torque as the constant bias of 'balance'. "
        f"Keyframe '{KEYFRAME}': the equilibrium.\n  Not in it (models/README.md): the "
        "per-step rope update, the speed loop's torque filter,\n  slip, events, brake and "
        "buffers.\n-->\n")
    return header + xml
