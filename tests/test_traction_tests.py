"""The EN 81-50 traction tests as simulations (``hoisttwin traction-tests``, docs/events.md).

Physics: the simulated car-loading verdict flips where the capstan law says (the hand
formula's critical μ, ±1 %); the simulated verdicts agree with the hand formula where the
model's assumptions hold; MuJoCo and the analytic model agree on every shipped scenario with
events (stopping distance within 1 %, slip within 2 %). Output: the table, JSON, figures and
run folders that load back.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from hoisttwin import cli
from hoisttwin.analysis.sensors import en81_50_checks
from hoisttwin.analysis.traction_tests import (
    TABLE_COLUMNS,
    run_traction_tests,
    traction_test_scenarios,
)
from hoisttwin.io.runs import load_run
from hoisttwin.io.scenario_file import build_scenario, load_scenario_file, shipped_scenarios
from hoisttwin.params import load_params, thesis_params
from hoisttwin.plant.analytic import ShaftLimitError
from hoisttwin.plant.simulate import simulate


def test_four_traction_tests_are_shipped_one_per_check():
    """Each EN 81-50 check of the hand calculation has its simulated scenario."""
    checks = {c["name"] for c in en81_50_checks(thesis_params())}
    tests = {load_scenario_file(n).traction_test["check"] for n in traction_test_scenarios()}
    assert tests == checks


@pytest.mark.parametrize("factor, holds", [(1.01, True), (0.99, False)])
def test_car_loading_verdict_flips_at_the_capstan_limit(factor: float, holds: bool):
    """125 % load at the bottom landing, brake then drive off: with μ 1 % above the hand
    formula's critical μ = ln(T1/T2)/(α·f/μ) the ropes hold exactly (no slip at all), 1 %
    below they slip by more than 1 mm — the simulated verdict is the capstan law's."""
    p = thesis_params()
    hand = next(c for c in en81_50_checks(p) if c["name"] == "car loading")
    mu_crit = math.log(hand["ratio"]) / (math.radians(p.traction.wrap_angle_deg)
                                         * hand["groove_factor"])
    sf = load_scenario_file("en81_car_loading")
    result = simulate(build_scenario(sf, overrides={
        "traction.friction_coefficient": factor * mu_crit}), "analytic")
    slip = np.max(np.abs(result["rope_slip_m"]))
    if holds:
        assert slip == 0.0
    else:
        assert slip > 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("machine", ["thesis_machine", "mx_rope_corrected"])
def test_simulated_verdicts_beside_the_hand_formula(machine: str):
    """Every test: simulated verdict = hand verdict on both machines, the car-stalled test on
    20-link ropes (the default), and every verdict has its run (the empty-car-up braking test,
    whose car leaves the shaft, keeps its run up to then)."""
    report = run_traction_tests(machine)
    rows = {r["check"]: r for r in report.rows}
    assert set(TABLE_COLUMNS) <= set(next(iter(rows.values())))
    for row in rows.values():
        assert row["simulated_met"] == row["hand_met"], row
    assert rows["car stalled"]["rope"] == "segments"
    assert rows["car stalled"]["hand_met"] is (machine == "mx_rope_corrected")
    assert all(t.result is not None for t in report.tests)
    assert report.summary()["not_evaluable"] == []


@pytest.mark.slow
@pytest.mark.parametrize("machine", ["thesis_machine", "mx_rope_corrected"])
def test_car_stalled_on_lumped_ropes_is_not_evaluable(machine: str):
    """On lumped ropes the buffer carries the counterweight-side rope mass, so the tension at
    the sheave falls below that rope's weight (checked here as the reason): the verdict is
    not evaluable, never met, and names the hand verdict. Thesis machine (the ropes hold, the
    counterweight rests on its buffer): on 20-link ropes the tension at the sheave is the
    hanging rope's weight, the hand formula's T2, within 2 %; on lumped ropes it is below."""
    lumped = run_traction_tests(machine, names=("en81_car_stalled",), rope="lumped")
    row = lumped.rows[0]
    assert row["simulated_met"] is None and row["simulated_verdict"] == "not evaluable"
    assert "not evaluable with lumped ropes" in row["verdict_reason"]
    assert lumped.summary()["all_simulated_met"] is False
    assert lumped.summary()["not_evaluable"] == ["car stalled"]
    if machine != "thesis_machine":
        return  # (the ropes slide: T2 is the kinetic capstan share, not the rope's weight)
    seg = run_traction_tests(machine, names=("en81_car_stalled",))
    hand_T2 = lumped.tests[0].hand["rope_tension_cw_N"]
    for rep, below in ((lumped, True), (seg, False)):
        r = rep.tests[0].result
        late = r.time_s > r.time_s[-1] - 1.0  # on the buffer, drive stopped
        T2 = float(np.mean(r["rope_tension_cw_N"][late]))
        if below:
            assert np.max(r["rope_tension_cw_N"][late]) < hand_T2
        else:
            assert T2 == pytest.approx(hand_T2, rel=0.02)


def test_car_loading_not_met_when_the_brake_slides():
    """A brake too weak for 125 % load at the bottom landing: the ropes hold but the car
    slides with the sliding brake — not met, with the car's movement in the reason."""
    report = run_traction_tests("thesis_machine", names=("en81_car_loading",),
                                overrides={"brake.torque_N_m": 3000.0})
    row = report.rows[0]
    assert row["car_movement_after_brake_m"] > 1e-3
    assert row["simulated_met"] is False and "brake did not hold" in row["verdict_reason"]


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in shipped_scenarios()
                                  if load_scenario_file(n).events
                                  or load_scenario_file(n).settings.get("buffers")])
def test_mujoco_and_analytic_agree_on_every_shipped_event_scenario(name: str):
    """Each shipped scenario with events (the traction tests with the standard's μ, as
    ``traction-tests`` runs them): stopping distance within 1 %, slip within 2 % (absolute
    floor 0.5 mm), buffer peak force within 1 %; a car that leaves the shaft does so in both
    models within 0.05 s."""
    sf = load_scenario_file(name)
    kw = {}
    if sf.traction_test:
        hand = next(c for c in en81_50_checks(thesis_params())
                    if c["name"] == sf.traction_test["check"])
        kw = {"overrides": {"traction.friction_coefficient": hand["friction_coefficient"]}}
    sc = build_scenario(sf, **kw)
    out = {}
    for model in ("analytic", "mujoco"):
        try:
            out[model] = simulate(sc, model)
        except ShaftLimitError as exc:
            out[model] = str(exc)
    a, m = out["analytic"], out["mujoco"]
    if isinstance(a, str) or isinstance(m, str):
        assert isinstance(a, str) and isinstance(m, str), (a, m)
        ta, tm = (float(x.split("t = ")[1].split(" s")[0]) for x in (a, m))
        assert abs(ta - tm) < 0.05
        return
    ea, em = a.summary()["events"], m.summary()["events"]
    for xa, xm in zip(ea["events"], em["events"], strict=True):
        if xa.get("stopped") and xm.get("stopped"):
            assert xm["stopping_distance_m"] == pytest.approx(xa["stopping_distance_m"],
                                                              rel=0.01)
        else:
            assert xa.get("stopped") == xm.get("stopped")
        assert xm["slip_during_event_m"] == pytest.approx(
            xa["slip_during_event_m"], rel=0.02, abs=5e-4)
    for side in ("car", "counterweight"):
        ba, bm = (e["buffers"][side] if e["buffers"] else None for e in (ea, em))
        if ba and ba["struck"]:
            assert bm["peak_force_N"] == pytest.approx(ba["peak_force_N"], rel=0.01)


def test_cli_writes_table_json_figures_and_run_folders(tmp_path: Path, capsys):
    """``traction-tests --out`` writes one row per test with the contract columns, the JSON
    summary, a figure per simulated test and run folders that ``load_run`` reads back; a
    second call with ``--overwrite`` replaces the folder (its ``runs/`` included)."""
    out = tmp_path / "tt"
    names = traction_test_scenarios()
    for _ in range(2):
        assert cli.main(["traction-tests", "--params", "mx_rope_corrected", "--quiet",
                         "--overwrite", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    with open(out / "traction_tests.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["scenario"] for r in rows] == list(names)
    assert list(rows[0]) == list(TABLE_COLUMNS)
    summary = json.loads((out / "traction_tests.json").read_text("utf-8"))
    assert summary["all_simulated_met"] == all(r["simulated_met"] == "True" for r in rows)
    assert "car loading" in printed and "simulated" in printed
    for r in rows:
        if (out / "runs" / r["scenario"]).exists():
            run = load_run(out / "runs" / r["scenario"])
            assert run.scenario.coupling == "slip"
            assert (out / f"{r['scenario']}.png").stat().st_size > 10_000
    assert load_params("mx_rope_corrected").traction.friction_coefficient == 0.1  # untouched


def test_car_stalled_with_model_mujoco_runs_on_the_analytic_chain():
    """``--model mujoco``: the car-stalled test needs slip on distributed ropes, which the
    segmented MuJoCo twin does not have, so that row runs on the analytic chain model and
    says so in its model column (before this, the whole command failed)."""
    rep = run_traction_tests("thesis_machine", model="mujoco", names=("en81_car_stalled",))
    row = rep.rows[0]
    assert (row["model"], row["rope"]) == ("analytic", "segments")
    assert row["simulated_met"] is False and row["hand_met"] is False


def test_emergency_braking_scenarios_adapt_to_the_machine():
    """Written for the thesis machine's 49.7 m, an emergency-braking test runs another
    machine over its own travel with the stop the same time before its reference
    decelerates (0.28 s: 8.5 s on the thesis machine); on the thesis machine it is the file."""
    from hoisttwin.analysis.traction_tests import adapt_to_machine
    from hoisttwin.io.scenario_file import load_scenario_file
    from hoisttwin.params import load_params, thesis_params

    sf = load_scenario_file("en81_emergency_braking_down")
    same, note = adapt_to_machine(sf, thesis_params())
    assert same is sf and note == ""
    p = load_params("highrise_6ms")
    other, note = adapt_to_machine(sf, p)
    assert other.trips[0]["distance_m"] == -150.0
    lead = 0.5 + 49.7 / 6.0 - 8.5  # the thesis' reference decelerates from start + d/v
    t_dec = 0.5 + 150.0 / 6.0
    assert other.events[0]["time_s"] == pytest.approx(t_dec - lead, abs=2e-3)
    assert "adapted to this machine" in note
    # Hydraulic buffers: the whole stroke (runby 0.2 m, stroke 0.2 m); the run drives on
    # 0.1 m beyond the solid stop (traction_tests._beyond_the_stop) and lasts 3 s after.
    stalled, note = adapt_to_machine(load_scenario_file("en81_car_stalled"),
                                     load_params("mrl_2to1_1p6ms"))
    assert stalled.trips[0]["distance_m"] == pytest.approx(0.2 + 0.2)
    assert "0.500 m" in note and "solid stop" in note
    linear = load_params("thesis_machine").replace({"buffers.counterweight_stroke_m": 0.5})
    stalled, note = adapt_to_machine(load_scenario_file("en81_car_stalled"), linear)
    assert stalled.trips[0]["distance_m"] == pytest.approx(0.3 + 0.9 * 0.5)


@pytest.mark.slow
@pytest.mark.parametrize("machine", ["highrise_6ms", "mrl_2to1_1p6ms"])
def test_traction_tests_on_the_built_machines(machine):
    """Each simulated verdict equals the extended hand formula, or says why not: not
    evaluable (with the reason), or the physics the hand formula lacks, named."""
    from hoisttwin.analysis.traction_tests import run_traction_tests

    report = run_traction_tests(machine)
    assert len(report.rows) == 4
    for row in report.rows:
        if row["simulated_met"] is None:
            assert "not evaluable" in row["verdict_reason"], row
        elif row["simulated_met"] != row["hand_met"]:
            assert "physics the hand formula lacks" in row["verdict_reason"], row


@pytest.mark.slow
def test_built_machine_traction_tests_agree_across_backends():
    """The 2:1 machine's traction tests on MuJoCo and on the analytic model: the same
    verdicts, slip and stopping distance within 1 %, peak tensions within 2 % (measured:
    0.01 % and 0.03 %)."""
    from hoisttwin.analysis.traction_tests import run_traction_tests

    a = run_traction_tests("mrl_2to1_1p6ms", model="analytic").rows
    m = run_traction_tests("mrl_2to1_1p6ms", model="mujoco").rows
    for ra, rm in zip(a, m, strict=True):
        assert ra["simulated_verdict"] == rm["simulated_verdict"], ra["test"]
        for key, tol in (("slip_distance_m", 0.01), ("stopping_distance_m", 0.01),
                         ("peak_tension_car_N", 0.02), ("peak_tension_cw_N", 0.02)):
            if ra[key] is None or ra[key] < 1e-6:
                assert rm[key] is None or rm[key] < 1e-3, (ra["test"], key)
                continue
            assert rm[key] == pytest.approx(ra[key], rel=tol), (ra["test"], key)


@pytest.mark.slow
@pytest.mark.parametrize("machine", ["highrise_6ms", "mrl_2to1_1p6ms"])
def test_car_stalled_on_the_hoistway_machines(machine: str):
    """The hoistway machines (hydraulic buffers; 1:1 with deflector, compensation, tie-down
    and cable; 2:1 with cable) run the car-stalled test on 20-link ropes: the counterweight
    rests on its buffer's solid stop carrying its weight, and the verdict — NOT met where the
    hand formula says met (measured lift 75.4 and 15.9 mm) — never passes and names the
    physics the hand formula lacks: the counterweight rope's stretch relief while the ropes
    still hold (≈ 58.0 and 6.6 mm) and the car's coasting (4.6 and 4.1 mm)."""
    from hoisttwin.analysis.traction_tests import STALLED_WEIGHT_SHARE

    rep = run_traction_tests(machine, names=("en81_car_stalled",))
    row = rep.rows[0]
    assert (row["model"], row["rope"]) == ("analytic", "segments")
    assert row["hand_met"] is True and row["simulated_met"] is False
    assert "physics the hand formula lacks" in row["verdict_reason"]
    assert "stretch" in row["verdict_reason"] and "coasting" in row["verdict_reason"]
    assert row["car_lift_m"] > 0.01
    r = rep.tests[0].result
    p = r.scenario.params
    weight = p.car.counterweight_mass_kg * p.environment.gravity_m_s2
    assert np.max(r["counterweight_buffer_force_N"]) > STALLED_WEIGHT_SHARE * weight
    assert np.max(r["counterweight_position_m"]) > p.buffers.counterweight_runby_m \
        + p.buffers.counterweight_stroke_m - 1e-3  # on the solid stop


def test_car_stalled_not_evaluable_before_the_buffer_carries_the_weight():
    """A counterweight that stops on a hydraulic buffer before its solid stop (the drive
    stopping mid-stroke: the orifice carries nothing at rest, the return spring a fraction)
    is not at rest on its buffer in the standard's sense: not evaluable, never met."""
    import dataclasses

    from hoisttwin.analysis.traction_tests import judge
    from hoisttwin.io.scenario_file import build_scenario, load_scenario_file
    from hoisttwin.params import load_params
    from hoisttwin.plant.simulate import simulate

    p = load_params("mrl_2to1_1p6ms").replace({"profile.speed_max_m_s": 0.3,
                                               "traction.friction_coefficient": 0.2})
    sf = load_scenario_file("en81_car_stalled")
    sf = dataclasses.replace(sf, trips=[{**sf.trips[0], "distance_m": 0.3}])
    sc = build_scenario(sf, params=p, overrides={}, coupling="slip", duration_s=3.0)
    r = simulate(sc, "analytic", rope="segments", rope_segments=10)
    hand = {c["name"]: c for c in en81_50_checks(p)}["car stalled"]
    row = judge(r, hand, sf)
    assert row["simulated_met"] is None and row["simulated_verdict"] == "not evaluable"
    assert "stalled condition was not reached" in row["verdict_reason"]
