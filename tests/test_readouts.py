"""Readouts computed once (plant.result.Readouts, analysis.readouts): one definition of a
complete trip, stops only for complete trips, every consumer reading the same object."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.analysis.readouts import run_readouts
from hoisttwin.analysis.sensors import trip_windows as sensor_windows


@pytest.fixture(scope="module")
def cut():
    """Thesis case 1 cut off at 5 s, in the first trip's constant-speed phase."""
    return ht.simulate(ht.build_case(case="case1", duration_s=5.0))


def test_cut_off_trip_has_no_stop(cut):
    r = cut.readouts
    assert [w["complete"] for w in r.trips] == [False, False]
    assert r.drive["stops"] == []
    assert r.key_figures["trips"][0]["car_position_error_at_stop_m"] is None
    assert cut.summary()["drive"]["stops"] == []
    # The analysis layer's trip windows (ride quality) use the same flag.
    assert [w["complete"] for w in sensor_windows(cut)] == [False, False]
    assert all(w.get("metrics") is None for w in run_readouts(cut).ride_quality)


def test_computed_once(cut):
    assert cut.readouts is cut.readouts
    assert run_readouts(cut) is run_readouts(cut)
    assert run_readouts(cut).plant is cut.readouts


def test_full_run_stops_unchanged():
    """The full thesis run keeps both stops, read 1 s after each trip's end (levelling
    errors −3.298 and −0.209 mm as before the readouts were unified)."""
    r = ht.simulate(ht.build_case(case="case1"))
    stops = r.readouts.drive["stops"]
    assert [s["index"] for s in stops] == [1, 2]
    assert stops[0]["levelling_error_m"] == pytest.approx(-3.298e-3, abs=2e-6)
    assert stops[1]["levelling_error_m"] == pytest.approx(-0.209e-3, abs=2e-6)
    for s, tr in zip(stops, r.scenario.reference.trips, strict=True):
        assert s["t_s"] == pytest.approx(tr.end_s + 1.0, abs=0.005)


def test_an_event_makes_its_trip_incomplete():
    """An emergency stop in the first trip: that trip has no stop (the car stops where the
    brake holds it, not at a landing)."""
    r = ht.simulate(ht.build_case(case="case3", duration_s=12.0,
                                  events=[(8.5, "emergency_stop")]))
    assert r.readouts.trips[0]["complete"] is False
    assert r.readouts.drive["stops"] == []


def test_run_command_claims_no_levelling_error(tmp_path, capsys):
    from hoisttwin.cli import main

    assert main(["run", "--case", "case1", "--duration", "5", "--quiet",
                 "--out", str(tmp_path / "r")]) == 0
    assert "levelling error" not in capsys.readouterr().out
    summary = json.loads((tmp_path / "r" / "summary.json").read_text("utf-8"))
    assert summary["drive"]["stops"] == []
    assert all(tr["car_position_error_at_stop_m"] is None
               for tr in summary["key_figures"]["trips"])
    assert np.isfinite(summary["key_figures"]["car_position_error_m"]["min"])


def test_a_car_that_cannot_follow_is_a_warning(tmp_path, capsys):
    """A torque-rate limit of 1 N·m/s: the car stays behind by metres — the run succeeds
    but says so in one warning line and in summary.json; a normal run has no warning."""
    from hoisttwin.cli import main

    assert main(["run", "--case", "case1", "--controller", "cascade", "--duration", "10",
                 "--set", "drive.torque_rate_limit_N_m_s=1", "--quiet",
                 "--out", str(tmp_path / "w")]) == 0
    err = capsys.readouterr().err
    assert len([ln for ln in err.splitlines() if "warning" in ln]) == 1
    assert "car_position_error_m" in err and "did not follow" in err
    summary = json.loads((tmp_path / "w" / "summary.json").read_text("utf-8"))
    assert len(summary["warnings"]) == 1
    assert ht.simulate(ht.build_case(case="case1", duration_s=5.0)).readouts.warnings == []
