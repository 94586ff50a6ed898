"""Replication report end to end: files, every large deviation explained, key claims close."""

from __future__ import annotations

import json

import pytest

from hoisttwin.cli import main


@pytest.mark.slow
def test_replicate_writes_report(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["replicate", "--out", str(out), "--quiet"]) == 0
    data = json.loads((out / "replication.json").read_text())
    assert data["balance_torque_error_N_m"] == pytest.approx(-1194.73, abs=0.01)
    claims = data["claims"]
    assert len(claims) >= 20
    for c in claims:
        if c["deviation"] > 0.10:
            assert len(c["note"]) > 20, f"unexplained deviation: {c['what']}"
    by = {c["what"]: c for c in claims}
    assert by["car-position error, first-trip minimum"]["ours"] == pytest.approx(-4.0e-3,
                                                                                abs=0.15e-3)
    # The claims that follow from the fitted error are grouped as one piece of evidence;
    # the Section 3 car-position extremes are the independent test of it.
    groups = data["groups"]
    assert set(groups["fitted"]["claims"]) == {
        "rotor angle after 50 s (zero reference)", "steady rotor speed error",
        "rotor-angle error at the end of the run", "mean speed error at standstill"}
    assert set(groups["independent"]["claims"]) == {
        "car-position error, first-trip minimum",
        "car-position error, second-trip (global) minimum",
        "car-position error at the end of the second trip"}
    assert all(c["group"] in groups for c in claims)
    md = (out / "replication.md").read_text()
    first_paragraph = md.split("\n\n")[1]
    assert "replicates the thesis' simulation, not the machine" in first_paragraph
    assert "0.10–0.15" in first_paragraph
    assert "one piece of evidence" in md and "Start-transient test" in md
    assert "| Fig. 8 |" in md and "Consistent balance" in md
    # The start-transient test: no unstated zero-start detail reproduces Fig. 8b (2.7e-3 rad/s,
    # ≤ 5 % left after 15 s). Pre-loading any state lowers the amplitude below the all-zero
    # start's 7.3e-4; the speed relative to the stator overshoots it (3.8e-3); doubled rope
    # damping gives the decay (3 %) but not the amplitude.
    v = {x["name"]: x for x in data["start_transient_variants"]}
    assert not any(x["reproduces"] for x in v.values())
    zero = v["all zero"]["amplitude_rad_s"]
    assert zero == pytest.approx(7.33e-4, rel=0.02)
    for name in ("stator pre-loaded", "car rope pre-stretched",
                 "counterweight rope pre-stretched", "both ropes pre-stretched"):
        assert v[name]["amplitude_rad_s"] <= zero * 1.001, name
    assert v["all zero, speed relative to the stator"]["amplitude_rad_s"] > 2.7e-3
    assert v["rope damping doubled"]["left_after_15_s"] <= 0.05
    assert v["rope damping doubled"]["amplitude_deviation"] > 0.5
    assert "no variant reproduces" in md
    for png in ("replication_fig8_static.png", "replication_car_position_error.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
