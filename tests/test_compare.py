"""Measured-data import and comparison (issue #6): recovery of injected effects from SYNTHETIC
logs, the median filter against scipy, phases, outputs, and one test per kind of bad input.

The logs here are synthetic (hoisttwin.io.synthetic): a simulated run plus known effects.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import ndimage, signal

import hoisttwin as ht
from hoisttwin import cli
from hoisttwin.analysis.compare import (
    SPEED_SIGNALS,
    compare_logs,
    estimate_time_offset,
    median_filter,
    noise_level,
    phase_windows,
)
from hoisttwin.io.measured import GRID_S, MeasuredLog
from hoisttwin.io.synthetic import SyntheticEffects, synthetic_logs, write_logs

LOAD_KG = 320.0
RUNS = 5
SEED = 7

# Tolerances of the recovery test (what the pipeline must get back from the synthetic logs).
#: Time offset of each file, s (one grid step is 5 ms; the fit interpolates between steps).
TOL_TIME_OFFSET_S = 2e-3
#: Car encoder zero offset, m (injected 25 mm; the noise of its estimate is ~0.02 mm).
TOL_CAR_OFFSET_M = 1e-4
#: Rotor encoder zero offset, rad (injected 0.1 rad; estimate noise ~0.05 mrad).
TOL_ROTOR_OFFSET_RAD = 5e-4
#: Noise σ of each file and signal, relative (spikes bias the MAD estimate up by a few %).
TOL_NOISE_REL = 0.10
#: Rope creep at each stop (car − r·rotor, measured − simulated), m.
TOL_CREEP_M = 5e-4


@pytest.fixture(scope="module")
def source_run():
    return ht.simulate(ht.build_case(load_kg=LOAD_KG))


@pytest.fixture(scope="module")
def logs(source_run):
    return synthetic_logs(source_run, runs=RUNS, seed=SEED)


@pytest.fixture(scope="module")
def log_dir(tmp_path_factory, logs):
    d = tmp_path_factory.mktemp("synthetic")
    write_logs(logs, d)
    return d


@pytest.fixture(scope="module")
def paths(log_dir):
    return sorted(str(p) for p in log_dir.glob("synthetic_run_*.csv"))


@pytest.fixture(scope="module")
def comparison(paths, source_run):
    return compare_logs(paths, source_run.scenario, result=source_run)


def run_cli(argv: list[str]) -> int:
    """``hoisttwin compare …`` as the console script runs it (one-line errors, exit code 2)."""
    return cli.main(["compare", *argv])


# -- recovery of the injected effects ---------------------------------------------------------

def test_recovers_injected_time_offsets(comparison, logs):
    for a, log in zip(comparison.alignments, logs, strict=True):
        injected = log.injected["time_offset_s"]
        assert abs(a.offset_s - injected) <= TOL_TIME_OFFSET_S, (a.file, a.offset_s, injected)
        assert a.signal == "rotor_speed_rad_s" and a.correlation > 0.999


@pytest.mark.parametrize("cut_s", [29.6, 20.0, 12.0])
def test_time_offset_of_a_log_cut_off_mid_motion(logs, source_run, cut_s):
    # A log that ends during a ramp (29.6 s: trip 2 accelerating) or a cruise must still
    # align: the coarse search minimises the mean squared difference, not the raw correlation.
    log = logs[1]
    keep = log.columns["time_s"] <= cut_s
    cut = MeasuredLog(path="cut.csv", time_s=log.columns["time_s"][keep],
                      columns={k: v[keep] for k, v in log.columns.items() if k != "time_s"},
                      lines=np.arange(keep.sum()) + 2, comments=(), sha256="")
    a = estimate_time_offset(cut, source_run.scenario)
    assert abs(a.offset_s - log.injected["time_offset_s"]) <= TOL_TIME_OFFSET_S


def test_recovers_injected_position_offsets(comparison, source_run):
    eff = SyntheticEffects()
    z = comparison.zero_offsets
    # The estimate is measured − reference at rest: the encoder offset plus the car's static
    # rope stretch, which the simulation has too (car_position_error_m at t = 0, ≈ −0.26 mm).
    stretch = float(source_run["car_position_error_m"][0])
    assert abs(z["car_position_m"]["offset"] - (eff.car_position_offset_m + stretch)) \
        <= TOL_CAR_OFFSET_M
    assert abs(z["rotor_angle_rad"]["offset"] - eff.rotor_angle_offset_rad) <= TOL_ROTOR_OFFSET_RAD
    assert z["car_position_m"]["removed"]
    # Removed: the measured error before the first trip is centred on zero.
    e = comparison.error("car_position_m", "measured")[comparison.time_s < 1.75]
    assert abs(np.median(e)) < 1e-9


def test_recovers_injected_noise_and_spikes(comparison, logs):
    eff = SyntheticEffects()
    injected = {"rotor_angle_rad": eff.rotor_angle_noise_rad,
                "car_position_m": eff.car_position_noise_m,
                "rotor_speed_rad_s": eff.rotor_speed_noise_rad_s,
                "car_speed_m_s": eff.car_speed_noise_m_s}
    for s, sigma in injected.items():
        for est in comparison.noise[s]["sigma_per_file"]:
            assert abs(est / sigma - 1.0) <= TOL_NOISE_REL, (s, est, sigma)
    for s, (lo, hi) in {"car_speed_m_s": (0.95, 1.05), "rotor_speed_rad_s": (0.6, 1.1)}.items():
        found = comparison.noise[s]["spikes_per_file"]
        made = [log.injected["spikes"][s] for log in logs]
        for f, m in zip(found, made, strict=True):
            assert lo * m <= f <= hi * m, (s, found, made)


def test_recovers_injected_rope_creep(comparison):
    eff = SyntheticEffects()
    stops = {s["window"]: s for s in comparison.slip["stops"]}
    for window, metres in (("standstill after trip 1", 49.7), ("standstill after trip 2", 99.4)):
        got = stops[window]["measured_minus_simulated_m"]
        assert abs(got - eff.creep_m_per_m * metres) <= TOL_CREEP_M, (window, got)


def test_synthetic_is_labelled(log_dir, comparison):
    first = (log_dir / "synthetic_run_1.csv").read_text().splitlines()[0]
    assert first.startswith("# SYNTHETIC DATA - NOT MEASURED")
    side = json.loads((log_dir / "synthetic_run_1.json").read_text())
    assert side["synthetic"] is True and "time_offset_s" in side
    assert comparison.synthetic and comparison.summary()["synthetic"] is True


def test_same_seed_same_logs(source_run):
    a = synthetic_logs(source_run, runs=2, seed=3)
    b = synthetic_logs(source_run, runs=2, seed=3)
    c = synthetic_logs(source_run, runs=2, seed=4)
    assert np.array_equal(a[1].columns["car_speed_m_s"], b[1].columns["car_speed_m_s"])
    assert not np.array_equal(a[1].columns["car_speed_m_s"], c[1].columns["car_speed_m_s"])


# -- median filter ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def noisy():
    rng = np.random.default_rng(11)
    x = np.cumsum(rng.normal(size=3000)) * 0.01 + rng.normal(scale=0.05, size=3000)
    x[rng.random(3000) < 0.02] += 5.0  # spikes
    return x


@pytest.mark.parametrize("order", [3, 11, 101])
def test_median_filter_odd_equals_scipy_medfilt(noisy, order):
    assert np.array_equal(median_filter(noisy, order), signal.medfilt(noisy, order))


def test_median_filter_even_order_100(noisy):
    n = 100
    y = median_filter(noisy, n)
    # scipy: mean of the two middle ranks over the same zero-padded window.
    lo = ndimage.rank_filter(noisy, n // 2 - 1, size=n, mode="constant", cval=0.0)
    hi = ndimage.median_filter(noisy, size=n, mode="constant", cval=0.0)  # upper middle
    assert np.array_equal(y, 0.5 * (lo + hi))
    # Independent: MATLAB medfilt1 for even n, the median of x(k-n/2 … k+n/2-1), zero padding.
    padded = np.concatenate([np.zeros(n // 2), noisy, np.zeros(n // 2)])
    brute = np.median(np.lib.stride_tricks.sliding_window_view(padded, n)[:noisy.size], axis=1)
    np.testing.assert_allclose(y, brute, rtol=0, atol=1e-15)


def test_median_filter_matches_matlab_documented_examples():
    # MathWorks, "Median Filtering" (Signal Processing Toolbox user guide).
    x = [4, 3, 5, 2, 8, 9, 1]
    assert median_filter(x, 4).tolist() == [1.5, 3.5, 3.5, 4.0, 6.5, 5.0, 4.5]
    assert median_filter(x, 3).tolist() == [3, 4, 3, 5, 8, 8, 1]
    assert median_filter(x, 1).tolist() == x


def test_pipeline_filter_equals_scipy_on_the_averaged_speeds(paths, source_run, comparison):
    comp = compare_logs(paths, source_run.scenario, result=source_run, median_order=101)
    for s in SPEED_SIGNALS:
        assert np.array_equal(comp.measured[s], signal.medfilt(comp.measured_unfiltered[s], 101))
    # The default (thesis) order 100 on the same averaged data:
    for s in SPEED_SIGNALS:
        assert np.array_equal(comparison.measured[s],
                              median_filter(comparison.measured_unfiltered[s], 100))


def test_noise_level_of_white_noise():
    x = np.random.default_rng(0).normal(scale=0.3, size=20000) + np.linspace(0, 50, 20000)
    assert abs(noise_level(x) / 0.3 - 1) < 0.03


# -- phases and metrics -----------------------------------------------------------------------

def test_phases_follow_reference_accel_and_speed(source_run):
    sc = source_run.scenario
    ref = sc.reference
    windows = phase_windows(sc)
    assert [w.phase for w in windows] == ["standstill", "accelerating", "constant speed",
                                          "decelerating", "standstill", "accelerating",
                                          "constant speed", "decelerating", "standstill"]
    vmax = sc.params.profile.speed_max_m_s
    for w in windows:
        t = np.linspace(w.start_s, w.end_s, 401)[1:-1]
        v, a = np.asarray(ref.speed_m_s(t)), np.asarray(ref.accel_m_s2(t))
        if w.phase == "standstill":
            assert np.all(v == 0) and np.all(a == 0)
        elif w.phase == "accelerating":
            assert np.all(a * v > 0)
        elif w.phase == "decelerating":
            assert np.all(a * v < 0)
        else:
            assert np.all(a == 0) and np.allclose(np.abs(v), vmax, rtol=0, atol=1e-12)


def test_metrics_cover_every_window_signal_and_source(comparison):
    rows = comparison.metrics
    assert len(rows) == 4 * 2 * 9
    for r in rows:
        assert r["rms"] >= 0 and abs(r["extreme"]) >= r["rms"] - 1e-15
        assert (r["steady_state"] is None) == (r["phase"] != "standstill")
    by = {(r["signal"], r["source"], r["window"]): r for r in rows}
    # The simulated car-position error at the bottom stop is the rope stretch (~ −3.8 mm at
    # 320 kg); the measured one adds the 9.9 mm creep of trip 1.
    sim = by[("car_position_m", "simulated", "standstill after trip 1")]["steady_state"]
    meas = by[("car_position_m", "measured", "standstill after trip 1")]["steady_state"]
    assert -5e-3 < sim < -3e-3
    assert abs(meas - sim - 9.94e-3) < 1e-3


# -- the command ------------------------------------------------------------------------------

@pytest.mark.slow
def test_cli_writes_plots_and_tables(paths, tmp_path, capsys):
    out = tmp_path / "cmp"
    assert run_cli([*paths, "--load", str(LOAD_KG), "--out", str(out), "--quiet"]) == 0
    stdout = capsys.readouterr().out.strip().splitlines()
    assert len(stdout) == 1 and "SYNTHETIC" in stdout[0]
    names = {p.name for p in out.iterdir() if p.name != ".hoisttwin-output"}
    assert names == {"rotor_angle_rad.png", "rotor_speed_rad_s.png", "car_position_m.png",
                     "car_speed_m_s.png", "metrics.csv", "metrics.md", "summary.json",
                     "comparison.csv"}
    for p in out.glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["synthetic"] is True
    assert summary["options"]["median_order"] == 100
    assert math.isclose(summary["options"]["median_window_s"], 0.5)
    assert len(summary["alignment"]["per_file"]) == RUNS
    assert summary["grid"]["interval_s"] == GRID_S
    md = (out / "metrics.md").read_text()
    assert md.startswith("> **SYNTHETIC DATA") and "| trip 1 decelerating |" in md
    header = (out / "metrics.csv").read_text().splitlines()[0]
    assert header == ("signal,unit,source,window,phase,trip,start_s,end_s,samples,rms,extreme,"
                      "t_extreme_s,steady_state")


def test_map_and_scale_read_other_names_and_units(log_dir, tmp_path, source_run, comparison):
    src = (log_dir / "synthetic_run_1.csv").read_text().splitlines()
    i = next(k for k, line in enumerate(src) if line.startswith("time_s"))
    rows = [line.split(",") for line in src[i + 1:]]
    text = ["t,theta,omega,pos_mm,v,temperature_C"]
    text += [f"{r[0]},{r[1]},{r[2]},{float(r[3]) * 1e3!r},{r[4]},21.5" for r in rows]
    f = tmp_path / "renamed.csv"
    f.write_text("\n".join(text) + "\n")
    comp = compare_logs(
        [str(f)], source_run.scenario, result=source_run,
        column_map={"t": "time_s", "theta": "rotor_angle_rad", "omega": "rotor_speed_rad_s",
                    "pos_mm": "car_position_m", "v": "car_speed_m_s", "temperature_C": "-"},
        scales={"car_position_m": 1e-3})
    assert abs(comp.alignments[0].offset_s - comparison.alignments[0].offset_s) < 1e-9
    assert not comp.synthetic  # the copy lost the SYNTHETIC comment: labelled as measured


# -- bad input: one test per kind -------------------------------------------------------------
# The synthetic CSV has 5 comment lines, the header on line 6 and data row k on line 7 + k.
HEADER_LINE = 6


def _row(k: int) -> int:
    return HEADER_LINE + 1 + k


def _edit(lines: list[str], fn) -> list[str]:
    out = list(lines)
    fn(out)
    return out


def _set_field(lines, line_no, col, value):
    fields = lines[line_no - 1].split(",")
    fields[col] = value
    lines[line_no - 1] = ",".join(fields)


def _scale_col(lines, col, factor):
    for n in range(HEADER_LINE + 1, len(lines) + 1):
        fields = lines[n - 1].split(",")
        fields[col] = repr(float(fields[col]) * factor)
        lines[n - 1] = ",".join(fields)


def _drop_col(lines, col):
    for n in range(HEADER_LINE, len(lines) + 1):
        fields = lines[n - 1].split(",")
        del fields[col]
        lines[n - 1] = ",".join(fields)


# (id, edit of run 1 or None, edit of run 2 or None, extra args, words the message must hold)
BAD = [
    ("misspelt-column",
     lambda L: L.__setitem__(HEADER_LINE - 1, L[HEADER_LINE - 1].replace("rotor_speed_rad_s",
                                                                          "rotor_speed_rads")),
     None, [], ["line 6, column 3", "unknown column 'rotor_speed_rads'",
                "did you mean 'rotor_speed_rad_s'"]),
    ("time-column-misnamed",
     lambda L: L.__setitem__(HEADER_LINE - 1, L[HEADER_LINE - 1].replace("time_s", "time")),
     None, [], ["line 6, column 1", "unknown column 'time'", "did you mean 'time_s'",
                "--map time=time_s"]),
    ("column-missing-in-one-run", None, lambda L: _drop_col(L, 4), [],
     ["synthetic_run_2.csv: no column 'car_speed_m_s'", "synthetic_run_1.csv has",
      "same columns in every run"]),
    ("non-monotonic-time",
     lambda L: L.__setitem__(slice(_row(1000) - 1, _row(1001)), [L[_row(1001) - 1],
                                                                L[_row(1000) - 1]]),
     None, [], [f"line {_row(1001)}", "time_s = 5 s is before 5.005 s", f"on line {_row(1000)}",
                "strictly increasing"]),
    ("duplicated-time-stamp",
     lambda L: L.insert(_row(1000), L[_row(1000) - 1]),
     None, [], [f"line {_row(1001)}", f"time_s = 5 s repeats line {_row(1000)}",
                "duplicated time stamp"]),
    ("gap", lambda L: L.__delitem__(slice(_row(2000) - 1, _row(2200) - 1)), None, [],
     [f"line {_row(2000)}", "gap of 1.005 s", f"after line {_row(1999)}", "9.995 s → 11 s"]),
    ("nan", lambda L: _set_field(L, _row(3000), 4, "nan"), None, [],
     [f"line {_row(3000)}, column 'car_speed_m_s'", "'nan' is not finite", "m/s"]),
    ("text-in-number", lambda L: _set_field(L, _row(4000), 1, "abc"), None, [],
     [f"line {_row(4000)}, column 'rotor_angle_rad'", "'abc' is not a number",
      "expected a number in rad"]),
    ("empty-field", lambda L: _set_field(L, _row(4500), 3, ""), None, [],
     [f"line {_row(4500)}, column 'car_position_m'", "empty value"]),
    ("wrong-field-count",
     lambda L: L.__setitem__(_row(5000) - 1, L[_row(5000) - 1].rsplit(",", 1)[0]),
     None, [], [f"line {_row(5000)}", "4 values", "expected 5"]),
    ("degrees", lambda L: _scale_col(L, 1, 180 / math.pi), None, [],
     ["column 'rotor_angle_rad'", "expected about 248.5 rad", "looks like degrees",
      "--scale rotor_angle_rad=0.0174533"]),
    ("millimetres", lambda L: _scale_col(L, 3, 1e3), None, [],
     ["column 'car_position_m'", "expected about 49.7 m", "looks like millimetres",
      "--scale car_position_m=0.001"]),
    ("speed-in-mm-per-s", lambda L: _scale_col(L, 4, 1e3), None, [],
     ["column 'car_speed_m_s'", "expected about 6 m/s", "looks like mm/s"]),
    ("rotor-speed-in-rpm", lambda L: _scale_col(L, 2, 60 / (2 * math.pi)), None, [],
     ["column 'rotor_speed_rad_s'", "expected about 30 rad/s", "looks like rpm"]),
    ("time-in-ms", lambda L: _scale_col(L, 0, 1e3), None, [],
     ["column 'time_s'", "median step 5", "looks like milliseconds"]),
    ("opposite-sign", lambda L: _scale_col(L, 3, -1.0), None, [],
     ["column 'car_position_m'", "anti-correlated", "opposite sign"]),
    ("runs-overlap-too-little", None, lambda L: L.__delitem__(slice(_row(6000) - 1, None)), [],
     # run 2 (cut at 30 s log time) is aligned too: it spans ≈ -0.36 … 29.6 s in model time
     ["synthetic_run_1.csv: spans -0.3", "overlaps", "synthetic_run_2.csv (-0.3", "… 29.6",
      "60 % of its span", "≥ 90 %"]),
    ("semicolons", lambda L: L.__setitem__(slice(HEADER_LINE - 1, None),
                                           [x.replace(",", ";") for x in L[HEADER_LINE - 1:]]),
     None, [], ["line 6", "separated by semicolons"]),
    ("header-only", lambda L: L.__delitem__(slice(HEADER_LINE, None)), None, [],
     ["no data rows after the header (line 6)"]),
    ("too-short", lambda L: L.__delitem__(slice(_row(100) - 1, None)), None, [],
     ["100 data rows", "at least 200"]),
    ("unknown-map-target", None, None, ["--map", "time_s=tme_s"],
     ["--map time_s=tme_s", "did you mean 'time_s'"]),
]


@pytest.mark.parametrize("case_id,edit1,edit2,extra,words", BAD, ids=[b[0] for b in BAD])
def test_bad_input_one_line_naming_file_and_place_nothing_written(
        log_dir, tmp_path, capsys, case_id, edit1, edit2, extra, words):
    lines = [(log_dir / f"synthetic_run_{i}.csv").read_text().splitlines() for i in (1, 2)]
    files = []
    for i, (L, edit) in enumerate(zip(lines, (edit1, edit2), strict=True), start=1):
        f = tmp_path / f"synthetic_run_{i}.csv"
        f.write_text("\n".join(_edit(L, edit) if edit else L) + "\n")
        files.append(str(f))
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        run_cli([*files, "--load", str(LOAD_KG), "--out", str(out), "--quiet", *extra])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("hoisttwin: error:") and "Traceback" not in err
    for w in words:
        assert w in err, f"{w!r} not in: {err}"
    assert not out.exists()


def test_missing_file_and_out_is_a_file(paths, tmp_path, capsys):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        run_cli([paths[0], str(tmp_path / "nope.csv"), "--load", "320", "--out", str(out)])
    assert exc.value.code == 2 and "nope.csv: cannot read" in capsys.readouterr().err
    assert not out.exists()
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(SystemExit):
        run_cli([paths[0], "--load", "320", "--out", str(f)])
    assert "exists and is not a folder" in capsys.readouterr().err and f.read_text() == "x"


@pytest.mark.parametrize("args,words", [
    (["--median-order", "0"], ["--median-order '0'", "≥ 1"]),
    (["--align", "soon"], ["--align 'soon'", "auto, none or a time offset in s"]),
    (["--scale", "car_position_m=abc"], ["--scale", "a number after '='"]),
])
def test_bad_options(paths, tmp_path, capsys, args, words):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        run_cli([paths[0], "--load", "320", "--out", str(out), *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and all(w in err for w in words), err
    assert not out.exists()
