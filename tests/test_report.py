"""``hoisttwin report`` end to end on short runs: PNGs, self-contained HTML, Markdown, errors."""

from __future__ import annotations

import argparse
import base64
import html
import json
import struct
from html.parser import HTMLParser
from pathlib import Path

import pytest
from conftest import THESIS_BALANCE_ERROR_N_M, run

import hoisttwin as ht
from hoisttwin.plant.controller import thesis_balance_torque_error_N_m
from hoisttwin.viz import figures
from hoisttwin.viz.report import (
    build_report,
    static_scenario_for,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(data: bytes) -> tuple[int, int]:
    """Width and height from the IHDR chunk, after checking the PNG signature."""
    assert data[:8] == PNG_SIGNATURE, "not a PNG (signature)"
    length, kind = struct.unpack(">I4s", data[8:16])
    assert kind == b"IHDR" and length == 13, "first chunk is not IHDR"
    return struct.unpack(">II", data[16:24])


class _Resources(HTMLParser):
    """Collects every tag and every attribute that can load something."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[str] = []
        self.images: list[dict[str, str]] = []
        self.refs: list[tuple[str, str, str]] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        a = {k: v or "" for k, v in attrs}
        if tag == "img":
            self.images.append(a)
        for key in ("src", "href", "srcset", "data", "poster"):
            if key in a:
                self.refs.append((tag, key, a[key]))


def cli_report(args: argparse.Namespace) -> int:
    return args.func(args)


def _parse_cli(argv: list[str]) -> argparse.Namespace:
    from hoisttwin import cli

    return cli.build_parser().parse_args(["report", *argv])


@pytest.fixture(scope="module")
def run_dirs(tmp_path_factory):
    base = tmp_path_factory.mktemp("runs")
    run("case1", duration=4.0).save(base / "case1-analytic")
    run("case1", start="zero", profile="static", err=THESIS_BALANCE_ERROR_N_M,
        duration=4.0).save(base / "static")
    return base


def _check_report(out: Path, files: dict[str, Path]) -> tuple[str, list[Path]]:
    pngs = sorted(out.glob("*.png"))
    assert pngs and all(p in files.values() for p in pngs)
    w, h = figures.FIGURE_SIZE_PX
    for p in pngs:
        assert png_size(p.read_bytes()) == (w, h), p.name
    assert not list(out.glob(".*.tmp")), "temporary files left behind"
    html_text = (out / "report.html").read_text(encoding="utf-8")
    res = _Resources()
    res.feed(html_text)
    assert "link" not in res.tags and "script" not in res.tags and "iframe" not in res.tags
    for tag, key, value in res.refs:
        assert tag == "img" and key == "src" and value.startswith("data:image/png;base64,"), \
            (tag, key, value[:40])
    assert len(res.images) == len(pngs)
    for img in res.images:
        data = base64.b64decode(img["src"].split(",", 1)[1], validate=True)
        assert png_size(data) == (int(img["width"]), int(img["height"])) == (w, h)
        assert img["alt"]
    assert "url(" not in html_text and "@import" not in html_text
    md = (out / "report.md").read_text(encoding="utf-8")
    for p in pngs:
        assert f"]({p.name})" in md, p.name
    return html_text, pngs


@pytest.mark.slow
def test_cli_report_end_to_end(run_dirs, tmp_path, capsys):
    out = tmp_path / "rep"
    args = _parse_cli([str(run_dirs / "case1-analytic"), str(run_dirs / "static"),
                       "--out", str(out)])
    assert cli_report(args) == 0
    assert "report of 2 run(s)" in capsys.readouterr().out
    files = {p.stem: p for p in out.iterdir()}
    html_text, pngs = _check_report(out, files)
    names = {p.stem for p in pngs}
    # Figs. 9–12 of case 1, 21, 22, 23, traction, motion and Fig. 8 from the static RUN_DIR.
    for stem in ("case1-analytic_fig09_rotor_angle", "case1-analytic_fig10_car_position",
                 "case1-analytic_fig11_rotor_speed", "case1-analytic_fig12_car_speed",
                 "case1-analytic_fig22_ropes", "case1-analytic_fig23_torque_stator",
                 "case1-analytic_traction", "case1-analytic_motion_sensors",
                 "fig21_car_position_error_all", "static_fig08_static_response"):
        assert stem in names, stem
    assert "simulated itself" not in html_text  # the static RUN_DIR was used
    doc = json.loads((out / "report.json").read_text(encoding="utf-8"))
    k = doc["runs"]["case1-analytic"]
    assert k["traction"]["min_margin"] == pytest.approx(0.7597, abs=1e-3)
    assert k["ranges"]["rope_stiffness_car_N_per_m"]["max"] == pytest.approx(6.597e7, rel=1e-3)
    assert k["trips"][0]["ride_quality"] is None  # 4 s: trip 1 is not complete
    st = doc["static_runs"]["static"]["static"]
    assert st["rotor_speed_mean_late_rad_s"] == pytest.approx(-1.2e-4, rel=0.05)
    assert doc["landings_at_rest"]["0 kg"]["top"]["traction_ratio"] == pytest.approx(1.94166,
                                                                                     abs=1e-5)
    for text in ("Running traction margin", "design-criterion margin", "Ride quality per trip",
                 "Hand calculation", "min margin", "EN 81-50 traction checks", "must slip",
                 "μ = 0.1 (machine file [traction])", "thesis' own setting"):
        assert html.escape(text) in html_text, text
    assert "would slip" not in html_text
    # EN 81-50 checks of the thesis machine: loading met; emergency braking and the stalled
    # car (which must slip) not met (tests/test_sensors.py has the hand calculations)
    checks = {c["name"]: c for c in doc["en81_50_checks"]["thesis default"]}
    assert checks["car loading"]["met"] and not checks["car stalled"]["met"]
    assert checks["car stalled"]["must"] == "slip"
    assert not checks["emergency braking, empty car up"]["met"]
    # Figs. 9–12 show the run beside the thesis setting (zero start + error), and say so
    assert "thesis setting: zero start + balance-torque error -1194.7 N·m" in html_text


@pytest.mark.slow
def test_build_report_simulates_the_static_run_and_says_so(tmp_path, capsys):
    r = run("case1", duration=4.0)
    files = build_report([r], tmp_path / "rep", progress=True)
    html_text, pngs = _check_report(tmp_path / "rep", files)
    assert "simulated itself" in html_text and "zero start" in html_text
    assert any("fig08" in p.name for p in pngs)
    assert {"report_html", "report_md", "report_json"} <= set(files)
    assert "[hoisttwin report]" in capsys.readouterr().err


def test_static_scenario_is_the_thesis_setting():
    r = run("case2", duration=4.0)
    sc = static_scenario_for(r, 50.0)
    assert (sc.profile_name, sc.start, sc.case_name, sc.duration_s) == ("static", "zero",
                                                                        "case2", 50.0)
    assert sc.balance_torque_error_N_m == pytest.approx(-1194.73, abs=0.01)
    assert thesis_balance_torque_error_N_m(ht.thesis_params()) == pytest.approx(
        THESIS_BALANCE_ERROR_N_M)


@pytest.mark.slow
def test_traction_from_the_machine_file_and_overrides(tmp_path):
    # --set traction.friction_coefficient=0.12 on the run: the report reads it from the run's
    # machine file; a --friction-coefficient option still overrides it.
    sc = ht.build_case(case="case1", duration_s=2.0,
                       overrides={"traction.friction_coefficient": 0.12})
    ht.simulate(sc).save(tmp_path / "mu012")
    out = tmp_path / "rep"
    assert cli_report(_parse_cli([str(tmp_path / "mu012"), "--no-static", "--quiet",
                                  "--no-thesis-setting", "--out", str(out)])) == 0
    doc = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert "μ = 0.12 (machine file [traction])" in doc["traction_assumptions"]
    k = doc["runs"]["mu012"]
    assert k["traction"]["friction_coefficient"] == 0.12
    assert not list(out.glob("*fig09*thesis*"))
    out2 = tmp_path / "rep2"
    assert cli_report(_parse_cli([str(tmp_path / "mu012"), "--no-static", "--quiet",
                                  "--no-thesis-setting", "--friction-coefficient", "0.1",
                                  "--out", str(out2)])) == 0
    doc2 = json.loads((out2 / "report.json").read_text(encoding="utf-8"))
    assert "μ = 0.1 (machine file [traction] + overrides)" in doc2["traction_assumptions"]
    # the EN 81-50 checks take μ from the standard, not from the file or the option
    assert [c["friction_coefficient"] for c in doc2["en81_50_checks"].popitem()[1]] == \
        pytest.approx([0.1, 0.0625, 0.0625, 0.2])


@pytest.mark.slow
def test_no_static(run_dirs, tmp_path):
    out = tmp_path / "rep"
    assert cli_report(_parse_cli([str(run_dirs / "case1-analytic"), "--no-static", "--quiet",
                                  "--friction-factor", "0.3", "--out", str(out)])) == 0
    assert not list(out.glob("*fig08*"))
    doc = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert "f = 0.3" in doc["traction_assumptions"]


@pytest.mark.parametrize("make_args, words", [
    (lambda d, t: [str(t / "nope"), "--out", str(t / "o")], ["nope", "does not exist"]),
    (lambda d, t: [str(t), "--out", str(t / "o")], ["missing timeseries.csv"]),
    (lambda d, t: [str(d / "case1-analytic"), "--out", str(d / "case1-analytic" /
                                                            "summary.json")],
     ["--out", "not a folder"]),
    (lambda d, t: [str(d / "case1-analytic"), "--static", str(d / "case1-analytic"),
                   "--out", str(t / "o")], ["--static", "'static' profile"]),
    (lambda d, t: [str(d / "case1-analytic"), "--undercut-angle", "150", "--out",
                   str(t / "o")], ["undercut_angle_rad"]),
    (lambda d, t: [str(d / "case1-analytic"), "--undercut-angle", "106", "--out",
                   str(t / "o")], ["undercut_angle_rad", "105"]),
    (lambda d, t: [str(d / "case1-analytic"), "--groove", "v", "--out", str(t / "o")],
     ["groove_angle_rad", "35"]),   # the file's γ = 30° is below the V-groove bound
])
def test_errors_name_the_folder_and_write_nothing(run_dirs, tmp_path, make_args, words):
    args = _parse_cli(make_args(run_dirs, tmp_path))
    with pytest.raises(ht.ParameterError) as exc:
        cli_report(args)
    for w in words:
        assert w in str(exc.value)
    assert not (tmp_path / "o").exists()


def test_cli_wiring_if_registered(run_dirs, tmp_path, capsys):
    """Once ``report`` is registered in hoisttwin.cli, errors are one line with exit code 2."""
    from hoisttwin import cli

    sub = next(a for a in cli.build_parser()._actions
               if isinstance(a, argparse._SubParsersAction))
    if "report" not in sub.choices:
        pytest.skip("report sub-command not wired into hoisttwin.cli yet")
    with pytest.raises(SystemExit) as exc:
        cli.main(["report", str(tmp_path / "missing"), "--out", str(tmp_path / "o")])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing" in err[0]
