"""Modal analysis: analytic Jacobian, MuJoCo linearisation, closed forms, crossings, CLI.

Tolerances (docs/ropes.md §3 gives the measured values):

* poles of ``hoisttwin modes`` vs numpy's eigenvalues of the analytic Jacobian: 1e-6 relative;
* rope modes, analytic vs MuJoCo at the twin's step (1.25e-4 s): 0.5 % (measured 2e-4);
  every pole in the continuous limit (MuJoCo at h = 1e-6 s): 0.5 % (measured ≤ 2.9e-3, the
  stator tilt's O(h) discretisation error);
* closed forms: rope modes √(k/m)/2π (the sheave held by the speed loop) 0.1 % (measured
  5e-4: frame compliance and damping), drive √(Km/(τ·J2))/2π and stator √(k1/m1)/2π 0.1 %,
  stator tilt the roots of J1·s² + c2·s + k2 to 1e-9.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.analysis import modes as md
from hoisttwin.cli import main
from hoisttwin.constants import CONTROLLERS
from hoisttwin.plant.analytic import STATE_INDEX, AnalyticModel

L_TOT = 49.7
POSITIONS = (0.0, -0.5 * L_TOT, -L_TOT)


@pytest.fixture(scope="module")
def case1():
    return ht.build_case(case="case1")


@pytest.mark.parametrize("load", [0.0, 665.0, 1385.0])
def test_poles_are_the_eigenvalues_of_the_analytic_jacobian(load):
    sc = ht.build_case(load_kg=load)
    model = AnalyticModel(sc)
    for q4 in (*POSITIONS, -37.3):
        J, x = md.analytic_jacobian(model, q4)
        assert np.max(np.abs(model.rhs(0.0, x)[[STATE_INDEX[n] for n in md.MECH_STATES]])) \
            < 1e-8, "not an equilibrium"
        ours = md.analytic_modes(model, q4).eigenvalues()
        ref = np.linalg.eigvals(J)
        assert ours.size == ref.size == 11
        for lam in ref:  # each numpy eigenvalue is one of ours, and the other way round
            assert np.min(np.abs(ours - lam)) <= 1e-6 * abs(lam) + 1e-9
        for lam in ours:
            assert np.min(np.abs(ref - lam)) <= 1e-6 * abs(lam) + 1e-9
        ms = md.analytic_modes(model, q4)
        count = {f: sum(m.family == f for m in ms.modes) for f in md.FAMILIES}
        assert count == {"car_rope": 1, "counterweight_rope": 1, "drive": 1,
                         "stator_vertical": 1, "stator_tilt": 2, "rigid_body": 1}


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_every_controller_keeps_one_mode_per_rope(controller):
    """A controller's integrators add real poles of rigid-body shape (rotor, car and
    counterweight together); they are named rigid body, not rope modes."""
    sc = ht.build_case(case="case1", controller=controller)
    model = AnalyticModel(sc)
    for q4 in POSITIONS:
        ms = md.analytic_modes(model, q4)
        for fam in ("car_rope", "counterweight_rope", "drive", "stator_vertical"):
            assert [m.oscillatory for m in ms.modes if m.family == fam] == [True], fam
        assert ms.eigenvalues().size == md.analytic_jacobian(model, q4)[0].shape[0]


def test_equilibrium_at_puts_the_car_there(case1):
    model = AnalyticModel(case1)
    x = md.equilibrium_at(model, -20.0)
    assert x[STATE_INDEX["q4"]] == -20.0
    Tc, Tw = model.rope_tensions(x)
    *_, m2, m3 = model.ropes.at(-20.0)
    # q3 ≈ 100 rad: the elongations are differences of numbers ~20 m, good to ~1e-15 m.
    assert Tc == pytest.approx(m2 * 9.81, rel=1e-9)
    assert Tw == pytest.approx(m3 * 9.81, rel=1e-9)


@pytest.mark.parametrize("q4", [0.0, -L_TOT])
def test_closed_forms(case1, q4):
    model = AnalyticModel(case1)
    ms = md.analytic_modes(model, q4)
    kc, kw, _cc, _cw, m2, m3 = model.ropes.at(q4)
    two_pi = 2.0 * math.pi
    # The speed loop holds the sheave (its rim damping Km/r² = 2.5e8 N·s/m is 1e3 × k/ω):
    # each rope mode is the end mass on its rope.
    assert ms.get("car_rope").undamped_frequency_Hz == pytest.approx(
        math.sqrt(kc / m2) / two_pi, rel=1e-3)
    assert ms.get("counterweight_rope").undamped_frequency_Hz == pytest.approx(
        math.sqrt(kw / m3) / two_pi, rel=1e-3)
    assert ms.get("drive").undamped_frequency_Hz == pytest.approx(
        math.sqrt(model.Km / (model.tau * model.J2)) / two_pi, rel=1e-3)
    assert ms.get("stator_vertical").undamped_frequency_Hz == pytest.approx(
        math.sqrt(model.k1 / model.m1) / two_pi, rel=1e-3)
    tilt = sorted(np.roots([model.J1, model.c2, model.k2]).real)
    got = sorted(m.eigenvalue.real for m in ms.modes if m.family == "stator_tilt")
    assert got == pytest.approx(tilt, rel=1e-9)
    # docs/model.md §7: at the top the car rope is the 34 Hz mode and the counterweight rope
    # the 7.5 Hz one; at the bottom the roles are exchanged (8.7 Hz car, 28 Hz counterweight).
    hi, lo = ("car_rope", "counterweight_rope") if q4 == 0.0 else \
        ("counterweight_rope", "car_rope")
    assert ms.get(hi).frequency_Hz > 25.0 > 10.0 > ms.get(lo).frequency_Hz


def test_mujoco_linearisation_matches_the_rope_modes(case1):
    chk = md.mujoco_check(case1)
    assert chk["timestep_s"] == pytest.approx(1.25e-4)
    assert chk["max_rel_frequency_difference"] <= 5e-3
    assert chk["max_rel_damping_difference"] <= 5e-3
    assert chk["pass"]


def test_mujoco_continuous_limit_matches_every_pole():
    """At h = 1e-6 s MuJoCo's one-step map is the continuous system to O(h): every pole,
    drive and stator included, within 0.5 % of the analytic Jacobian's."""
    from hoisttwin.plant.mujoco_twin import MujocoTwin

    sc = ht.build_case(case="case3")
    model = AnalyticModel(sc)
    twin = MujocoTwin(sc, timestep_s=1e-6)
    for q4 in (0.0, -L_TOT):
        a, m = md.analytic_modes(model, q4), md.mujoco_modes(twin, q4)
        assert [(x.family, x.order) for x in a.modes] == [(x.family, x.order) for x in m.modes]
        for x, y in zip(a.modes, m.modes, strict=True):
            if x.family == "rigid_body":
                assert abs(y.eigenvalue) < md.RIGID_BODY_RATE_1_S
                continue
            assert abs(y.eigenvalue / x.eigenvalue - 1.0) <= 5e-3, (q4, x.label)


def _flat_mode(freq_hz: float) -> list[md.ModeSet]:
    lam = complex(-0.1, 2.0 * math.pi * freq_hz)
    return [md.ModeSet(q4, (md.Mode("car_rope", 1, lam, {"car_rope": 1.0}),), "test")
            for q4 in (0.0, -L_TOT)]


def test_crossings_are_where_the_order_reaches_the_mode(case1):
    """A flat 20 Hz mode is met by order 6 where |v| = 20·2π·r/6 = 4.19 m/s: four times
    (accelerating and decelerating, both trips), at the reference's own instants."""
    r = case1.params.machine.sheave_radius_m
    v_hit = 20.0 * 2.0 * math.pi * r / 6.0
    found = md.resonance_crossings(_flat_mode(20.0), case1, md.excitations((6,)))
    assert len(found) == 4
    ref = case1.reference
    for c in found:
        assert abs(c["car_speed_m_s"]) == pytest.approx(v_hit, rel=1e-4)
        assert abs(ref.speed_at(c["time_s"])) == pytest.approx(v_hit, rel=1e-4)
        assert c["frequency_Hz"] == pytest.approx(20.0)
        assert c["car_position_m"] == pytest.approx(float(ref.sample(c["time_s"])
                                                          ["position_m"]), abs=1e-3)
    # Order 1 never reaches 20 Hz (the sheave turns at most 6/(2π·0.2) = 4.8 Hz).
    assert md.resonance_crossings(_flat_mode(20.0), case1, md.excitations((1,))) == []
    with pytest.raises(ht.ParameterError, match="order"):
        md.excitations((0,))


def test_near_miss_when_the_order_runs_alongside_the_mode(case1):
    """Order 2 peaks at 2·6/(2π·0.2) = 9.549 Hz in cruise: a flat 9.6 Hz mode is never
    crossed but missed by 0.05 Hz (0.5 %), during the cruise of each trip."""
    flat = _flat_mode(9.6)
    exc = md.excitations((2,))
    assert md.resonance_crossings(flat, case1, exc) == []
    misses = md.near_misses(flat, case1, exc)
    assert [m["trip"] for m in misses] == [1, 2]
    for m in misses:
        assert m["gap_Hz"] == pytest.approx(2 * 6.0 / (2 * math.pi * 0.2) - 9.6, abs=1e-6)
        assert abs(m["car_speed_m_s"]) == pytest.approx(6.0)
        assert m["half_power_widths"] == pytest.approx(
            abs(m["gap_Hz"]) / (m["damping_ratio"] * 9.6))
    assert md.near_misses(flat, case1, md.excitations((1,))) == []  # 4.8 Hz: 50 % off


def test_modes_command_end_to_end(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["modes", "--case", "case1", "--positions", "21", "--ripple-orders", "24",
                 "--quiet", "--no-figures", "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} == {"modes.csv", "crossings.csv", "summary.json",
                                               ".hoisttwin-output"}
    with open(out / "modes.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(md.MODES_CSV_COLUMNS)
    assert len(rows) == 21 * 7
    top = {(r["mode"], r["order"]): r for r in rows if float(r["car_position_m"]) == 0.0}
    assert float(top[("car_rope", "1")]["frequency_Hz"]) == pytest.approx(34.39, abs=0.01)
    with open(out / "crossings.csv") as fh:
        cross = list(csv.DictReader(fh))
    assert {c["excitation"] for c in cross} >= {"sheave ×6", "sheave ×12",
                                                "torque ripple ×24"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mujoco_check"]["pass"]
    assert summary["crossings"]["count"] == len(cross)
    assert "21 positions" in capsys.readouterr().out


@pytest.mark.parametrize("args,words", [
    (["--orders", "0"], ["--orders", "> 0"]),
    (["--rope", "segments", "--rope-segments", "0"], ["--rope-segments"]),
    (["--positions", "1"], ["--positions", "from 2"]),
])
def test_modes_command_bad_input_writes_nothing(tmp_path, capsys, args, words):
    out = tmp_path / "m"
    with pytest.raises(SystemExit) as exc:
        main(["modes", "--case", "case1", "--quiet", "--out", str(out), *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert all(w in err for w in words), err
    assert not out.exists()


@pytest.mark.slow
def test_modes_command_draws_both_figures(tmp_path):
    out = tmp_path / "m"
    assert main(["modes", "--load", "320", "--positions", "11", "--quiet", "--no-check",
                 "--out", str(out)]) == 0
    from PIL import Image

    for name in ("modes.png", "campbell.png"):
        with Image.open(out / name) as im:
            assert im.size == (1100, 760)
            # Not blank: the plot has many distinct colours (lines, markers, text).
            assert len(im.convert("RGB").getcolors(maxcolors=1 << 16) or ()) > 50
    assert json.loads((out / "summary.json").read_text())["mujoco_check"] is None
