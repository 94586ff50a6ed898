"""Scenario files (``hoisttwin run --scenario``, ``hoisttwin scenarios``): what they say is what
runs, the command line overrides them, every shipped one builds. Bad files: test_bad_input.py.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hoisttwin import cli
from hoisttwin.io.scenario_file import (
    build_scenario,
    load_scenario_file,
    scenario_text,
    shipped_scenarios,
)
from hoisttwin.params import thesis_params_text
from hoisttwin.plant.scenario import build_case
from hoisttwin.plant.simulate import simulate


def test_thesis_trips_scenario_is_the_thesis_run_exactly():
    """The shipped thesis_trips file (explicit [[trips]]) is the thesis case-1 run, bit for bit."""
    sf = load_scenario_file("thesis_trips")
    sc = build_scenario(sf)
    ref = build_case(case="case1")
    assert sc.profile_name == "trips" and sc.load_kg == ref.load_kg
    t = np.linspace(0.0, 50.0, 1001)
    assert np.array_equal(sc.reference.position_m(t), ref.reference.position_m(t))
    a, b = simulate(sc, "analytic"), simulate(ref, "analytic")
    assert a.columns.keys() == b.columns.keys()
    for key, col in a.columns.items():
        assert np.array_equal(col, b.columns[key]), key


def test_command_line_overrides_the_file(tmp_path: Path):
    """Given options replace the file's values; options not given keep them."""
    text = ('[scenario]\ncase = "case2"\ncoupling = "slip"\nduration_s = 2.0\n'
            'balance_torque_error_N_m = -100\n[set]\n"rope.youngs_modulus_Pa" = 1.9e11\n')
    path = tmp_path / "s.toml"
    path.write_text(text, "utf-8")
    sf = load_scenario_file(path)
    base = build_scenario(sf)
    assert (base.case_name, base.coupling, base.duration_s) == ("case2", "slip", 2.0)
    assert base.balance_torque_error_N_m == -100.0
    assert base.params.rope.youngs_modulus_Pa == 1.9e11
    over = build_scenario(sf, load_kg=500.0, coupling="noslip", duration_s=1.0,
                          overrides={"rope.count": 6})
    assert (over.case_name, over.load_kg, over.coupling, over.duration_s) == \
        (None, 500.0, "noslip", 1.0)
    assert over.params.rope.youngs_modulus_Pa == 1.9e11 and over.params.rope.count == 6
    assert over.balance_torque_error_N_m == -100.0


def test_set_as_nested_tables_equals_dotted_keys_and_machine_path_is_relative(tmp_path: Path):
    """``[set.rope]`` and ``"rope.x"`` are the same override; ``machine`` is read relative to
    the scenario file, not the current folder."""
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "m.toml").write_text(
        thesis_params_text().replace("travel_m = 49.7", "travel_m = 40.0"), "utf-8")
    a = tmp_path / "sub" / "a.toml"
    a.write_text('[scenario]\nmachine = "m.toml"\nload_kg = 100\nduration_s = 1\n'
                 'profile = "static"\n'
                 '[set.rope]\ncount = 6\n', "utf-8")
    b = tmp_path / "b.toml"
    b.write_text('[scenario]\nmachine = "sub/m.toml"\nload_kg = 100\nduration_s = 1\n'
                 'profile = "static"\n'
                 '[set]\n"rope.count" = 6\n', "utf-8")
    sa, sb = build_scenario(load_scenario_file(a)), build_scenario(load_scenario_file(b))
    assert sa.params.rope.travel_m == sb.params.rope.travel_m == 40.0
    assert sa.params.rope.count == sb.params.rope.count == 6


def test_load_fraction_of_rated_admits_the_en81_test_load():
    """``load_fraction_of_rated = 1.25`` is 125 % of car.max_load_kg (EN 81-20's car loading)."""
    from hoisttwin.io.scenario_file import parse_scenario

    sf = parse_scenario({"scenario": {"load_fraction_of_rated": 1.25, "duration_s": 1.0}},
                        "test", name="t", base_dir=None)
    sc = build_scenario(sf)
    assert sc.load_kg == pytest.approx(1.25 * sc.params.car.max_load_kg, rel=1e-15)


@pytest.mark.parametrize("name", shipped_scenarios())
def test_every_shipped_scenario_builds(name: str):
    """Each shipped file parses, builds a valid scenario and names itself."""
    sf = load_scenario_file(name)
    sc = build_scenario(sf)
    assert sf.description and sc.duration_s > 0.0


def test_cli_run_scenario_writes_the_file_beside_the_run_and_copy(tmp_path: Path, capsys):
    """``run --scenario NAME`` keeps a copy of the scenario in the run folder;
    ``scenarios --copy`` writes every shipped file byte for byte."""
    out = tmp_path / "run"
    assert cli.main(["run", "--scenario", "thesis_trips", "--duration", "2", "--quiet",
                     "--out", str(out)]) == 0
    assert (out / "scenario.toml").read_text("utf-8") == scenario_text("thesis_trips")
    summary = json.loads((out / "summary.json").read_text("utf-8"))
    assert summary["scenario"]["profile"] == "trips"
    assert summary["scenario"]["duration_s"] == 2.0
    copy = tmp_path / "mine"
    assert cli.main(["scenarios", "--copy", str(copy)]) == 0
    assert sorted(p.stem for p in copy.iterdir() if not p.name.startswith(".")) == \
        list(shipped_scenarios())
    for name in shipped_scenarios():
        assert (copy / f"{name}.toml").read_text("utf-8") == scenario_text(name)
    assert cli.main(["scenarios"]) == 0
    listed = capsys.readouterr().out
    assert all(name in listed for name in shipped_scenarios())


@pytest.mark.slow
def test_event_run_reads_back_and_reports_its_events(tmp_path: Path):
    """A run with events saved by ``run --scenario`` reads back with its events, trips and
    start position (``load_run``), and ``report`` draws its event figure."""
    from hoisttwin.io.runs import load_run

    run = tmp_path / "run"
    assert cli.main(["run", "--scenario", "power_loss_up_slip", "--duration", "10", "--quiet",
                     "--out", str(run)]) == 0
    back = load_run(run)
    sc = build_scenario(load_scenario_file("power_loss_up_slip"), duration_s=10.0)
    assert back.scenario.events == sc.events and back.scenario.trips == sc.trips
    assert back.scenario.start_position_m == sc.start_position_m < 0.0
    assert cli.main(["report", str(run), "--no-static", "--out", str(tmp_path / "rep")]) == 0
    assert (tmp_path / "rep" / "run_events.png").stat().st_size > 10_000


def test_trips_by_floor_from_a_start_floor(tmp_path: Path):
    """[[trips]] by from_floor/to_floor with start_floor: the distances of the floor table,
    the reference starting at that landing; mixing floors and distances is refused."""
    from hoisttwin.params import ParameterError

    text = ('[scenario]\nload_kg = 200\nduration_s = 30\nstart_floor = "M"\n'
            '[set]\n"landings.heights_m" = [0.0, 20.0, 49.7]\n'
            '"landings.names" = ["B", "M", "T"]\n'
            '[[trips]]\nstart_s = 1\nfrom_floor = "M"\nto_floor = "B"\n'
            '[[trips]]\nstart_s = 12\nfrom_floor = "B"\nto_floor = 2\n')
    path = tmp_path / "f.toml"
    path.write_text(text, "utf-8")
    sc = build_scenario(load_scenario_file(path))
    assert sc.start_position_m == pytest.approx(-29.7, abs=1e-12)
    assert [round(t[1], 9) for t in sc.trips] == [-20.0, 49.7]
    assert sc.reference.position_at(30.0) == pytest.approx(0.0, abs=1e-12)
    path.write_text(text.replace('from_floor = "B"\nto_floor = 2', 'distance_m = 49.7'),
                    "utf-8")
    with pytest.raises(ParameterError, match="every trip by floors"):
        build_scenario(load_scenario_file(path))
