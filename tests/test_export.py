"""``hoisttwin mjcf``: the self-standing MJCF loads, holds still, carries the case's masses."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import mujoco
import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.cli import main
from hoisttwin.plant.export import KEYFRAME, mjcf_spec, mjcf_text
from hoisttwin.plant.ropes import RopeModel

#: The car may move less than this in 1 s of plain mj_step from the keyframe, m (brief: 1 mm;
#: measured ~3e-10 m).
DRIFT_LIMIT_M = 1e-3


@functools.cache
def _written(case: str, rope: str = "lumped", segments: int | None = None) -> str:
    return mjcf_text(ht.build_case(case=case), rope=rope, segments=segments)


def _load(tmp_path: Path, text: str) -> mujoco.MjModel:
    path = tmp_path / "hoist_case.xml"
    path.write_text(text, encoding="utf-8")
    return mujoco.MjModel.from_xml_path(str(path))


def _drift_in_one_second(model: mujoco.MjModel) -> float:
    """Largest |car displacement| over 1 s of plain mj_step from the keyframe, m."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(KEYFRAME).id)
    adr = model.joint("car_z").qposadr[0]
    z0, worst = float(data.qpos[adr]), 0.0
    for _ in range(round(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        worst = max(worst, abs(float(data.qpos[adr]) - z0))
    assert np.all(np.isfinite(data.qpos))
    assert not any(w.number for w in data.warning), "MuJoCo warned"
    return worst


@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_file_loads_holds_still_and_carries_the_case_masses(tmp_path, case):
    model = _load(tmp_path, _written(case))
    assert model.nkey == 1 and model.key(KEYFRAME).id == 0
    assert _drift_in_one_second(model) < DRIFT_LIMIT_M
    sc = ht.build_case(case=case)
    q4 = float(model.key_qpos[0, model.joint("car_z").qposadr[0]])
    m2, m3 = RopeModel(sc.params, sc.load_kg).side_masses(q4)
    car = [model.body(i).name for i in range(model.nbody) if "car" in model.body(i).name]
    assert car == ["car"]
    # car + load + the lumped car-side rope mass at the equilibrium position, to the bit
    assert model.body_mass[model.body("car").id] == float(m2)
    assert model.body_mass[model.body("counterweight").id] == float(m3)
    p = sc.params.machine
    assert model.body_mass[model.body("sheave").id] == p.rotor_mass_kg
    assert model.body_inertia[model.body("sheave").id][1] == p.rotor_inertia_kg_m2
    assert model.body_mass[model.body("machine").id] \
        + model.body_mass[model.body("stator").id] == p.stator_mass_kg


def test_written_numbers_are_the_compiled_ones_to_the_bit(tmp_path):
    """MuJoCo's writer prints 6 digits; the file carries every number of the dynamics exactly."""
    sc = ht.build_case(case="case2")
    ref = mjcf_spec(sc).compile()
    model = _load(tmp_path, _written("case2"))
    for name in ("body_mass", "body_inertia", "body_pos", "jnt_stiffness", "dof_damping",
                 "tendon_stiffness", "tendon_damping", "tendon_lengthspring", "wrap_prm",
                 "actuator_gainprm", "actuator_biasprm", "key_qpos", "body_gravcomp"):
        assert np.array_equal(getattr(model, name), getattr(ref, name)), name
    assert model.opt.timestep == ref.opt.timestep
    assert np.array_equal(model.opt.gravity, ref.opt.gravity)


def test_rope_numbers_are_those_of_the_twin_at_the_start(tmp_path):
    sc = ht.build_case(case="case3")
    model = _load(tmp_path, _written("case3"))
    q4 = float(model.key_qpos[0, model.joint("car_z").qposadr[0]])
    kc, kw, cc, cw, _, _ = RopeModel(sc.params, sc.load_kg).at(q4)
    assert model.tendon_stiffness[model.tendon("rope_car").id] == kc
    assert model.tendon_stiffness[model.tendon("rope_cw").id] == kw
    assert model.tendon_damping[model.tendon("rope_car").id] == cc
    assert model.tendon_damping[model.tendon("rope_cw").id] == cw


def test_speed_servo_moves_the_car_when_commanded(tmp_path):
    """ctrl of 'motor' is the rotor-speed reference: 1 rad/s lifts the car at ≈ r m/s."""
    model = _load(tmp_path, _written("case2"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.ctrl[model.actuator("motor").id] = 1.0
    for _ in range(round(0.5 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    r = ht.thesis_params().machine.sheave_radius_m
    assert data.qvel[model.joint("car_z").dofadr[0]] == pytest.approx(r, rel=0.02)


def test_segmented_ropes_hold_still(tmp_path):
    model = _load(tmp_path, _written("case2", "segments", 10))
    assert model.nq == 5 + 2 * 9  # q1..q5 and the interior nodes of both ropes
    assert _drift_in_one_second(model) < DRIFT_LIMIT_M


def test_cli_writes_the_file_and_refuses_bad_input(tmp_path, capsys):
    out = tmp_path / "twin.xml"
    assert main(["mjcf", "--case", "case1", "--out", str(out)]) == 0
    assert "keyframe 'equilibrium'" in capsys.readouterr().out
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.body("car").mass[0] > 0.0
    before = out.read_bytes()
    for argv, code, words in (
            (["--load", "-5", "--out", str(tmp_path / "n.xml")], 2, ["load_kg = -5", "kg"]),
            (["--case", "case1", "--out", str(out)], 2, ["exists", "--overwrite"]),
            (["--case", "case1", "--out", str(tmp_path / "n.txt")], 2, [".xml"]),
            (["--case", "case1", "--out", "/proc/hoisttwin-x/n.xml"], 4, ["cannot create"]),
            (["--case", "case1", "--rope", "segments", "--rope-segments", "0", "--out",
              str(tmp_path / "n.xml")], 2, ["--rope-segments"]),
    ):
        with pytest.raises(SystemExit) as exc:
            main(["mjcf", *argv])
        err = capsys.readouterr().err.strip().splitlines()
        assert exc.value.code == code, err
        assert len(err) == 1 and "Traceback" not in err[0], err
        for w in words:
            assert w in err[0], (w, err)
    assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["twin.xml"]  # nothing else written
    assert main(["mjcf", "--case", "case2", "--overwrite", "--out", str(out)]) == 0
    assert out.read_bytes() != before


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
def test_cli_unwritable_folder_is_one_line_exit_4(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(SystemExit) as exc:
            main(["mjcf", "--case", "case1", "--out", str(ro / "twin.xml")])
    finally:
        ro.chmod(0o700)
    assert exc.value.code == 4
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not list(ro.iterdir())


@pytest.mark.parametrize("kw,words", [
    ({"coupling": "slip"}, ["coupling = 'slip'", "noslip"]),
    ({"controller": "pi"}, ["controller = 'pi'", "thesis"]),
    ({"events": [(1.0, "emergency_stop")]}, ["events = 1", "none"]),
])
def test_what_the_file_cannot_hold_is_refused(kw, words):
    with pytest.raises(ht.ParameterError) as exc:
        mjcf_spec(ht.build_case(case="case1", **kw))
    for w in words:
        assert w in str(exc.value)
