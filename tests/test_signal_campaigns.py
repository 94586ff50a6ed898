"""A few trials of the seeded campaigns in tools/ (issue 24; slow tier, real processes).

``tools/signal_campaign.py``: SIGINT/SIGTERM at random instants of ``run``, ``observe`` and
``synth`` end each within 2 s with 130/143 (or 0 once the output is whole), one line, no
traceback, never a half-written ``--out``. ``tools/sweep_kill_campaign.py``: a SIGKILLed
sweep leaves no worker behind, and its resume (one partition corrupted) equals an
uninterrupted sweep. The full campaigns and their tables: docs/reliability.md §4.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

import signal_campaign  # noqa: E402
import sweep_kill_campaign  # noqa: E402


@pytest.mark.slow
def test_signals_at_random_instants_of_run_observe_synth() -> None:
    trials, base = signal_campaign.campaign(["run", "observe", "synth"], instants=2, seed=7,
                                            within_s=2.0)
    assert len(trials) == 6 and set(base) == {"python", "run", "observe", "synth"}
    bad = [(t.command, t.signal, t.at_s, t.why, t.stderr) for t in trials if not t.ok]
    assert not bad, bad


@pytest.mark.slow
def test_a_sigkilled_sweep_leaves_no_worker_and_resumes_to_the_same_result(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Smaller than the campaign's sweep: 6 cases of 3 s.
    monkeypatch.setattr(sweep_kill_campaign, "SWEEP",
                        ["sweep", "--loads", "0:900:6", "--duration", "3", "--workers", "2",
                         "--no-figures", "--quiet"])
    ref, _ = sweep_kill_campaign.reference(tmp_path)
    # Its cases end within ~0.1 s of each other: kill at most 20 ms after the k-th partition.
    trials = [sweep_kill_campaign.trial(seed, ref, corrupt=True, reap_s=2.0, max_delay_s=0.02)
              for seed in (3, 11)]  # killed after 1 and after 3 of the 6 partitions
    bad = [(t.seed, t.kill_at_s, t.why) for t in trials if not t.ok]
    assert not bad, bad
    # A kill fell while workers ran (else the leak this guards against was not tried).
    assert any(t.workers_at_kill and not t.ended_before for t in trials), trials


@pytest.mark.slow
def test_signals_at_random_instants_of_a_server_and_a_sweep() -> None:
    # view serves until stopped: its trial is "ends within 2 s with 130/143, the port free";
    # a sweep writes in place: absent, whole or resumable, never its lock left.
    trials, base = signal_campaign.campaign(["view", "sweep"], instants=2, seed=7,
                                            within_s=2.0)
    assert len(trials) == 4 and set(base) == {"python", "view", "sweep"}
    bad = [(t.command, t.signal, t.at_s, t.why, t.stderr) for t in trials if not t.ok]
    assert not bad, bad
    assert all(t.port_free for t in trials if t.command == "view")


def test_the_campaign_judges_outputs_it_did_not_write(tmp_path: Path) -> None:
    # A cut MP4, a sweep folder with its lock left, an XML that is not MJCF: each broken.
    mp4 = tmp_path / "o.mp4"
    box = lambda kind, body: (8 + len(body)).to_bytes(4, "big") + kind + body  # noqa: E731
    mp4.write_bytes(box(b"ftyp", b"isom") + box(b"moov", b"x" * 10) + box(b"mdat", b"y" * 50))
    assert signal_campaign._check_output("render", mp4) == "whole"
    mp4.write_bytes(mp4.read_bytes()[:-5])
    assert signal_campaign._check_output("render", mp4).startswith("BROKEN")
    sw = tmp_path / "sw"
    sw.mkdir()
    (sw / ".sweep.lock").write_text("1\n")
    assert signal_campaign._check_output("sweep", sw, 130) == "BROKEN: .sweep.lock left"
    (tmp_path / "o.xml").write_text("<robot/>")
    assert signal_campaign._check_output("mjcf", tmp_path / "o.xml") == "BROKEN: root <robot>"
    assert signal_campaign._check_output("view", None) == "absent"
    import os

    assert signal_campaign.handlers_installed(os.getpid()) in (True, False)
