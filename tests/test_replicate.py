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
    md = (out / "replication.md").read_text()
    assert "| Fig. 8 |" in md and "Consistent balance" in md
    for png in ("replication_fig8_static.png", "replication_car_position_error.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
