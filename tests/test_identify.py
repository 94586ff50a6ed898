"""``hoisttwin identify`` (docs/identify.md): parameters recovered from logs of the MuJoCo twin.

The slow tests make logs with the MuJoCo twin from a machine whose rope modulus is 10 %
below the thesis' (the truth), add noise, and fit with the analytic twin starting from the
thesis machine: the estimate must land within 2 % of the truth. The quick tests are the bad
inputs: each is one line on stderr, exit 2, and no output folder.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin import cli
from hoisttwin.analysis.identify import check_free_keys, machine_file_text
from hoisttwin.params import ParameterError, load_params

E_THESIS_PA = 210e9
E_TRUE_PA = 0.9 * E_THESIS_PA  # the logged machine: rope modulus −10 %
LOAD_KG = 320.0


@pytest.fixture(scope="module")
def mujoco_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A SYNTHETIC log of the MuJoCo twin with the rope modulus at −10 %, from
    ``hoisttwin synth`` (its sensor model: 2^16-count rotor encoder, speed 0.003 rad/s,
    car 0.3 mm, car speed 5 mm/s, accelerometer 0.02 m/s², torque 25 N·m and a 12 N·m
    offset; 0.35 s clock offset)."""
    folder = tmp_path_factory.mktemp("identify_logs") / "synth"
    assert _run(["synth", "--load", str(LOAD_KG), "--set", f"rope.youngs_modulus_Pa={E_TRUE_PA}",
                 "--out", str(folder), "--quiet"]) == 0
    return folder / "synthetic_run_1.csv"


def _run(argv: list[str]) -> int:
    try:
        return cli.main(argv)
    except SystemExit as exc:
        return int(exc.code)


@pytest.mark.slow
def test_identify_recovers_rope_modulus_from_mujoco_logs(mujoco_log: Path, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "ident"
    assert _run(["identify", str(mujoco_log), "--free", "rope.youngs_modulus_Pa", "--load",
                 str(LOAD_KG), "--out", str(out), "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    e = s["estimates"]["rope.youngs_modulus_Pa"]
    # One round trip: within 2 % of the truth (measured: 190.16 GPa, +0.6 %; the rest is the
    # analytic twin's mismatch against the MuJoCo twin, which the noise does not explain).
    assert abs(e["value"] / E_TRUE_PA - 1.0) < 0.02
    assert e["unit"] == "Pa" and e["ci95"][0] < e["value"] < e["ci95"][1]
    assert math.isclose(e["ci95"][1] - e["value"], 1.959964 * e["sigma"], rel_tol=1e-6)
    # The honest noise levels: reduced χ² near 1 (measured 0.92).
    assert 0.5 < s["reduced_chi_square"] < 3.0
    assert abs(s["time_offsets_s"][str(mujoco_log)]["value"] - 0.35) < 1e-4
    # identified.toml is a full machine file with the estimate, loadable with --params.
    p = load_params(out / "identified.toml")
    assert p.rope.youngs_modulus_Pa == e["value"]
    assert p.to_dict() == ht.thesis_params().replace(
        {"rope.youngs_modulus_Pa": e["value"]}).to_dict()
    text = (out / "identified.toml").read_text()
    assert text.startswith("# SYNTHETIC") and "identify" in text.splitlines()[1]
    assert (out / "residuals.png").stat().st_size > 1000


@pytest.mark.slow
def test_identify_several_keys_reports_separation(mujoco_log: Path) -> None:
    from hoisttwin.analysis.identify import identify

    ident = identify([mujoco_log], ["rope.youngs_modulus_Pa", "rope.damping_per_stiffness_s",
                                    "balance_torque_error_N_m"], load_kg=LOAD_KG,
                     duration_s=50.0)
    s = ident.summary()
    assert abs(s["estimates"]["rope.youngs_modulus_Pa"]["value"] / E_TRUE_PA - 1) < 0.02
    # The truth of the other two (damping 1e-4 s, no balance error) within 10 % and 5 N·m:
    # measured 9.46e-5 s (−5.4 %, 6.6 σ: the σ counts the noise only, not the analytic
    # twin's mismatch against the MuJoCo twin that made the log).
    d = s["estimates"]["rope.damping_per_stiffness_s"]
    assert abs(d["value"] - 1e-4) < 1e-5
    b = s["estimates"]["balance_torque_error_N_m"]
    assert abs(b["value"]) < max(5 * b["sigma"], 5.0)
    c = np.array(s["correlation"]["matrix"])
    assert c.shape == (3, 3) and np.allclose(c, c.T) and np.allclose(np.diag(c), 1.0)
    assert s["not_separable"] == [p for p in s["not_separable"]
                                  if abs(p["correlation"]) > 0.95]


def test_separation_rules() -> None:
    """The report names a pair with |correlation| > 0.95, a key without a finite σ or with σ
    above its value, and an ill-conditioned fit (the rules, on a made-up fit)."""
    from hoisttwin.analysis.identify import Identification

    p = ht.thesis_params()
    keys = check_free_keys(["rope.youngs_modulus_Pa", "machine.support_stiffness_N_per_m",
                            "machine.stator_mass_kg", "rope.damping_per_stiffness_s"], p,
                           load_kg=LOAD_KG)
    corr = np.array([[1.0, 0.2, -0.97, 0.1], [0.2, 1.0, 0.0, 0.0],
                     [-0.97, 0.0, 1.0, 0.0], [0.1, 0.0, 0.0, 1.0]])
    sc = ht.build_case(load_kg=LOAD_KG)
    ident = Identification(keys=keys, estimates=np.array([1.9e11, 1e11, 1750.0, 1e-4]),
                           sigmas=np.array([1e8, 2e11, 5.0, np.inf]), correlation=corr,
                           condition_number=1e7, reduced_chi_square=1.0, time_offsets_s=[],
                           time_offset_sigmas_s=[], channel_stats={}, params=p, scenario=sc,
                           logs=[], fit={})
    s = ident.summary()
    assert s["not_separable"] == [{"keys": ["rope.youngs_modulus_Pa", "machine.stator_mass_kg"],
                                   "correlation": -0.97}]
    assert s["undetermined"] == ["machine.support_stiffness_N_per_m",
                                 "rope.damping_per_stiffness_s"]
    assert s["ill_conditioned"] is True
    e = s["estimates"]
    assert e["rope.damping_per_stiffness_s"]["sigma"] is None
    assert e["rope.damping_per_stiffness_s"]["ci95"] is None
    assert e["rope.youngs_modulus_Pa"]["ci95"] == pytest.approx([1.9e11 - 1.959964e8,
                                                                 1.9e11 + 1.959964e8])


def test_free_keys_checked() -> None:
    p = ht.thesis_params()
    keys = check_free_keys(["rope.youngs_modulus_Pa", "balance_torque_error_N_m"], p,
                           load_kg=None)
    assert [k.key for k in keys] == ["rope.youngs_modulus_Pa", "balance_torque_error_N_m",
                                     "load_kg"]
    assert keys[0].multiplicative and keys[0].value(0.9) == pytest.approx(0.9 * E_THESIS_PA)
    assert not keys[1].multiplicative and keys[1].value(1.0) == 0.0
    lo, hi = keys[2].x_bounds()
    assert keys[2].value(lo) == pytest.approx(0.0) and keys[2].value(hi) == pytest.approx(1385.0)
    with pytest.raises(ParameterError, match="unknown parameter"):
        check_free_keys(["rope.modulus"], p, load_kg=0.0)


def test_machine_file_text_round_trips(tmp_path: Path) -> None:
    p = ht.thesis_params().replace({"rope.youngs_modulus_Pa": 1.8912345678901e11})
    text = machine_file_text(p, ["fitted by a test"])
    assert text.startswith("# fitted by a test\n")
    path = tmp_path / "m.toml"
    path.write_text(text)
    assert load_params(path).to_dict() == p.to_dict()
    assert tomllib.loads(text)["rope"]["youngs_modulus_Pa"] == 1.8912345678901e11


def _short_log(path: Path, rows: int) -> Path:
    t = np.arange(rows) * 0.005
    lines = ["time_s,rotor_angle_rad"] + [f"{x:.3f},0.0" for x in t]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize(("argv", "needle"), [
    (["--free", "rope.youngs_modulus", "--load", "320"],
     "--free rope.youngs_modulus: unknown parameter"),
    (["--free", "traction.groove", "--load", "320"],
     "--free traction.groove = 'semicircular': not a real-valued parameter"),
    (["--free", "rope.count", "--load", "320"], "--free rope.count = 5: not a real-valued"),
    (["--free", "rope.youngs_modulus_Pa,rope.youngs_modulus_Pa", "--load", "320"],
     "given twice"),
    (["--free", "load_kg", "--load", "320"], "--free load_kg: the load is given"),
    (["--free", "rope.youngs_modulus_Pa,", "--load", "320"], "expected KEY[,KEY...]"),
    (["--free", "rope.youngs_modulus_Pa", "--load", "5000"], "--load = 5000"),
])
def test_identify_bad_keys(argv: list[str], needle: str, tmp_path: Path,
                           capsys: pytest.CaptureFixture) -> None:
    log = _short_log(tmp_path / "log.csv", 400)
    out = tmp_path / "out"
    assert _run(["identify", str(log), *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hoisttwin: error:") and needle in err[0], err
    assert not out.exists()


def test_identify_log_too_short(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    log = _short_log(tmp_path / "log.csv", 150)
    out = tmp_path / "out"
    assert _run(["identify", str(log), "--free", "rope.youngs_modulus_Pa", "--load", "320",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "150 data rows: expected at least 200" in err[0], err
    assert not out.exists()


def test_identify_log_without_a_trip(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """A log of the standstill before the first trip (1.5 s) cannot identify anything."""
    log = _short_log(tmp_path / "log.csv", 300)
    out = tmp_path / "out"
    assert _run(["identify", str(log), "--free", "rope.youngs_modulus_Pa", "--load", "320",
                 "--align", "none", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "covering at least one trip" in err[0] or "spans" in err[0], err
    assert not out.exists()


def test_reliability_rule_on_a_made_up_fit() -> None:
    """reliable: false with the reason for a σ beyond 50 % of the value, a σ that is not
    finite, and — in an ill-conditioned fit — the keys of the pair the log cannot
    separate; the others stay reliable and only reliable keys go to identified.toml."""
    from hoisttwin.analysis.identify import MAX_RELATIVE_SIGMA, Identification

    p = ht.thesis_params()
    keys = check_free_keys(["rope.youngs_modulus_Pa", "machine.support_stiffness_N_per_m",
                            "machine.stator_mass_kg", "rope.damping_per_stiffness_s",
                            "machine.rotor_inertia_kg_m2"], p, load_kg=LOAD_KG)
    corr = np.eye(5)
    corr[0, 2] = corr[2, 0] = -0.99
    sc = ht.build_case(load_kg=LOAD_KG)
    values = np.array([1.9e11, 1e11, 1750.0, 1e-4, 10.0])
    sig = np.array([1e8, 0.51e11, 5.0, np.inf, 0.49 * 10.0])
    ident = Identification(keys=keys, estimates=values, sigmas=sig, correlation=corr,
                           condition_number=1e7, reduced_chi_square=1.0, time_offsets_s=[],
                           time_offset_sigmas_s=[], channel_stats={}, params=p, scenario=sc,
                           logs=[], fit={})
    e = ident.summary()["estimates"]
    assert MAX_RELATIVE_SIGMA == 0.5
    assert e["machine.support_stiffness_N_per_m"]["reliable"] is False
    assert "relative σ 0.51 > 0.5" in e["machine.support_stiffness_N_per_m"][
        "unreliable_reason"]
    assert e["rope.damping_per_stiffness_s"]["reliable"] is False
    assert "no finite σ" in e["rope.damping_per_stiffness_s"]["unreliable_reason"]
    for k in ("rope.youngs_modulus_Pa", "machine.stator_mass_kg"):
        assert e[k]["reliable"] is False and "ill-conditioned" in e[k]["unreliable_reason"]
    assert "machine.stator_mass_kg" in e["rope.youngs_modulus_Pa"]["unreliable_reason"]
    # σ at 49 % of the value, in no inseparable pair: reliable.
    assert e["machine.rotor_inertia_kg_m2"]["reliable"] is True
    assert e["machine.rotor_inertia_kg_m2"]["unreliable_reason"] is None
    assert e["machine.rotor_inertia_kg_m2"]["written_to_machine_file"] is True
    assert e["machine.support_stiffness_N_per_m"]["written_to_machine_file"] is False
    # Well conditioned, the same pair is only reported as correlated, not unreliable.
    ident.condition_number = 10.0
    assert ident.summary()["estimates"]["machine.stator_mass_kg"]["reliable"] is True


@pytest.mark.slow
def test_identify_flags_keys_a_log_cannot_determine(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture) -> None:
    """The rotor speed alone (the speed loop makes it follow the reference whatever the
    rope) cannot determine the rope modulus nor the rope radius: both come out with σ of
    more than 50 % (measured ~250 %), reliable: false in summary.json and NOT RELIABLE on
    stdout, and identified.toml keeps the machine file's values. With the encoder channels
    the same log determines the modulus (reliable). About 35 s."""
    folder = tmp_path / "synth"
    assert _run(["synth", "--load", str(LOAD_KG), "--duration", "18", "--seed", "2",
                 "--out", str(folder), "--quiet"]) == 0
    log = folder / "synthetic_run_1.csv"
    out = tmp_path / "ident"
    capsys.readouterr()
    assert _run(["identify", str(log), "--free", "rope.youngs_modulus_Pa,rope.radius_m",
                 "--channels", "rotor_speed_rad_s", "--load", str(LOAD_KG), "--out",
                 str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    s = json.loads((out / "summary.json").read_text())
    assert sorted(s["unreliable"]) == ["rope.radius_m", "rope.youngs_modulus_Pa"]
    for k in s["unreliable"]:
        e = s["estimates"][k]
        assert e["reliable"] is False and e["relative_sigma"] > 0.5
        assert "relative σ" in e["unreliable_reason"]
        assert f"{k} = " in printed and "NOT RELIABLE" in printed
    p = load_params(out / "identified.toml")
    assert p.rope.youngs_modulus_Pa == E_THESIS_PA
    assert p.rope.radius_m == ht.thesis_params().rope.radius_m
    out2 = tmp_path / "ident2"
    assert _run(["identify", str(log), "--free", "rope.youngs_modulus_Pa", "--load",
                 str(LOAD_KG), "--out", str(out2), "--quiet"]) == 0
    e = json.loads((out2 / "summary.json").read_text())["estimates"]["rope.youngs_modulus_Pa"]
    assert e["reliable"] is True and abs(e["value"] / E_THESIS_PA - 1) < 0.02
