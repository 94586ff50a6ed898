"""The bad-input promise on the paths that need more than one invocation (docs/reliability.md).

The table of ``tests/test_bad_input.py`` throws one hostile invocation at a time. Here: a
sweep resumed over a damaged partition, a second sweep into a locked folder, an output that
appears while a command runs (another writer), results without a value (no ``nan`` in a
table), the interrupt flag that stepping loops poll, and signals just after the output is
written (real processes, slow tier).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

import hoisttwin as ht
from hoisttwin import cli, interrupt
from hoisttwin.files import OUTPUT_MARKER, OutputPathError, StagedOutput, is_marked_output

SWEEP = ["sweep", "--loads", "0:100:2", "--duration", "1", "--workers", "1", "--no-figures",
         "--quiet"]


def _tree(root: Path) -> dict[str, str]:
    """Every file under ``root`` -> SHA-256 (folders: "dir")."""
    out = {}
    for p in sorted(root.rglob("*")):
        out[str(p.relative_to(root))] = "dir" if p.is_dir() else \
            hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _main(argv: list[str], capsys: Any) -> tuple[int, str, str]:
    capsys.readouterr()
    try:
        code = cli.main(argv)
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(err: str, *words: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hoisttwin: "), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], f"{w!r} not in {lines[0]}"
    return lines[0]


# -- sweeps: resume verifies what it reuses; one sweep per folder -------------------------------

def test_a_resumed_sweep_reruns_a_damaged_partition_and_removes_stale_stages(tmp_path, capsys):
    out = tmp_path / "sw"
    assert _main([*SWEEP, "--out", str(out)], capsys)[0] == 0
    part = out / "dataset" / "case=c0001" / "part-0.parquet"
    recorded = (part.parent / ".part-0.parquet.sha256").read_text().strip()
    assert recorded == hashlib.sha256(part.read_bytes()).hexdigest()
    ledger = [json.loads(x) for x in (out / "cases.jsonl").read_text().splitlines()]
    assert {r["case_id"]: r["sha256"] for r in ledger}["c0001"] == recorded
    summary = json.loads((out / "summary.json").read_text())
    assert summary["files"]["cases_parquet_sha256"] == hashlib.sha256(
        (out / "cases.parquet").read_bytes()).hexdigest()
    with open(part, "ab") as fh:  # damaged after it was completed
        fh.write(b"x")
    stale = out / "dataset" / ".case=c0000.abcd1234.tmp"  # a killed sweep's stage
    stale.mkdir()
    (stale / "part-0.parquet").write_bytes(b"half")
    code, stdout, _ = _main([*SWEEP, "--out", str(out)], capsys)
    assert code == 0
    assert "re-ran 1 case(s) whose partition failed its SHA-256: c0001" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resume"] == {"damaged_rerun": ["c0001"],
                                 "stale_stages_removed": [stale.name]}
    assert summary["counts"]["ran_this_time"] == 1
    assert summary["counts"]["skipped_already_done"] == 1
    assert not stale.exists()
    assert ht.load_run(out, case="c0001").time_s.size == 201  # whole again


def test_load_run_and_read_cases_refuse_what_fails_its_hash(tmp_path, capsys):
    from hoisttwin.io.dataset import read_cases

    out = tmp_path / "sw"
    assert _main([*SWEEP, "--out", str(out)], capsys)[0] == 0
    part = out / "dataset" / "case=c0000" / "part-0.parquet"
    part.write_bytes(part.read_bytes()[:-1] + b"\0")
    with pytest.raises(ht.ParameterError, match="fails its recorded SHA-256"):
        ht.load_run(out, case="c0000")
    with open(out / "cases.parquet", "ab") as fh:
        fh.write(b"\0")
    with pytest.raises(ht.ParameterError, match="cases table .* fails the SHA-256"):
        read_cases(out)


def test_a_second_sweep_into_a_locked_folder_is_one_line(tmp_path, capsys):
    out = tmp_path / "sw"
    assert _main([*SWEEP, "--out", str(out)], capsys)[0] == 0
    assert not (out / ".sweep.lock").exists()  # a finished sweep removes its lock
    before = _tree(out)
    fd = os.open(out / ".sweep.lock", os.O_RDWR | os.O_CREAT)  # as a running sweep holds it
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.pwrite(fd, b"4242\n", 0)
        code, stdout, err = _main([*SWEEP, "--out", str(out)], capsys)
    finally:
        os.close(fd)
    assert code == 2 and stdout == ""
    _one_line(err, "--out", "another sweep (process 4242) is writing into it")
    after = _tree(out)
    # The holder's lock is untouched.
    assert after.pop(".sweep.lock") == hashlib.sha256(b"4242\n").hexdigest()
    assert after == before


def _fail_writing(exc: BaseException) -> Any:
    def write_partition(*_a: Any, **_k: Any) -> Any:
        raise exc
    return write_partition


@pytest.mark.parametrize("exc, code, words", [
    (None, 0, ""),
    (OSError(28, "No space left on device"), 4, "disk full"),
    # The folder is kept (to resume), and the line says so instead of "nothing written".
    (interrupt.Interrupted(signal.SIGINT), 130, "is kept as far as it got (rerun the same"),
    (interrupt.Interrupted(signal.SIGTERM), 143, "SIGTERM"),
], ids=["success", "failure", "sigint", "sigterm"])
def test_a_sweep_that_ends_removes_its_lock(tmp_path, capsys, monkeypatch, exc, code, words):
    import hoisttwin.analysis.sweep as sweep_mod
    from hoisttwin.io.dataset import SweepFolder

    if exc is not None:  # raised where a case's partition is written, inside the lock
        monkeypatch.setattr(sweep_mod, "write_partition", _fail_writing(exc))
        if isinstance(exc, OSError):  # a partition that cannot be written fails its case:
            monkeypatch.setattr(SweepFolder, "record", _fail_writing(exc))  # the log
    out = tmp_path / "sw"
    got, _, err = _main([*SWEEP, "--out", str(out)], capsys)
    assert got == code, err
    assert words in err
    assert out.is_dir() and not (out / ".sweep.lock").exists(), sorted(os.listdir(out))
    if code == 0:  # and the next sweep into the folder takes the lock again (all skipped)
        assert _main([*SWEEP, "--out", str(out)], capsys)[0] == 0
        assert not (out / ".sweep.lock").exists()


def test_a_refused_rerun_removes_the_lock_it_took(tmp_path, capsys):
    out = tmp_path / "sw"
    assert _main([*SWEEP, "--out", str(out)], capsys)[0] == 0
    before = _tree(out)
    code, _, err = _main([*SWEEP[:2], "0:100:3", *SWEEP[3:], "--out", str(out)], capsys)
    assert code == 2 and "another definition" in err
    assert _tree(out) == before  # no lock left, nothing changed


def test_a_lock_removed_between_open_and_flock_is_taken_anew(tmp_path, monkeypatch):
    # Sweep A ends (unlinks its lock, then closes it) just after sweep B opened the file: B's
    # flock then succeeds on a file no longer in the folder, and sweep C could lock a new one
    # at the same time. B must notice and lock the file the name leads to.
    from hoisttwin.io.dataset import SweepFolder

    folder = SweepFolder(tmp_path / "sw")
    folder.root.mkdir()
    lock = folder.root / SweepFolder.LOCK
    lock.write_text("1\n")
    real_flock, calls = fcntl.flock, []

    def flock(fd: int, op: int) -> None:
        if not calls:  # A's end, between B's open and B's flock
            lock.unlink()
        calls.append(fd)
        real_flock(fd, op)

    monkeypatch.setattr(fcntl, "flock", flock)
    with folder.lock():
        assert len(calls) == 2  # the first lock was on the unlinked file: taken again
        held = os.open(lock, os.O_RDWR)
        try:  # the file the name leads to is the one held
            with pytest.raises(BlockingIOError):
                real_flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        finally:
            os.close(held)
        assert lock.read_text() == f"{os.getpid()}\n"
    assert not lock.exists()


@pytest.mark.slow  # the client tries for its 10 s time-out
def test_a_refused_sweep_leaves_no_folder(tmp_path, capsys):
    code, _, err = _main([*SWEEP, "--scheduler", "tcp://127.0.0.1:1", "--out",
                          str(tmp_path / "sw")], capsys)
    assert code == 2  # (argparse: --workers and --scheduler exclude each other)
    code, _, err = _main(["sweep", "--loads", "0", "--duration", "1", "--quiet",
                          "--scheduler", "tcp://127.0.0.1:1", "--out", str(tmp_path / "sw")],
                         capsys)
    assert code == 2
    _one_line(err, "--scheduler", "cannot connect")
    assert not list(tmp_path.iterdir())


# -- outputs: another writer's folder is never replaced silently --------------------------------

def _result() -> Any:
    return ht.simulate(ht.build_case(case="case1", duration_s=1.0))


def test_two_commands_into_one_output_the_second_is_refused(tmp_path):
    r = _result()
    a, b = StagedOutput(tmp_path / "o"), StagedOutput(tmp_path / "o")
    r.save(a.prepare())
    r.save(b.prepare())  # both checked while "o" did not exist
    a.commit()
    first = _tree(tmp_path / "o")
    with pytest.raises(OutputPathError, match="appeared while this command ran"):
        b.commit()
    assert _tree(tmp_path / "o") == first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]  # b's stage is gone
    assert is_marked_output(tmp_path / "o")


def test_with_overwrite_only_a_marked_folder_that_appeared_is_replaced(tmp_path):
    r = _result()
    a, b = StagedOutput(tmp_path / "o"), StagedOutput(tmp_path / "o", overwrite=True)
    r.save(a.prepare())
    r.save(b.prepare())
    a.commit()
    b.commit()  # another hoisttwin output: --overwrite replaces it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]
    c = StagedOutput(tmp_path / "u", overwrite=True)
    r.save(c.prepare())
    (tmp_path / "u").mkdir()
    (tmp_path / "u" / "notes.txt").write_text("the user's")  # appears meanwhile, not ours
    with pytest.raises(OutputPathError, match="not written by hoisttwin"):
        c.commit()
    assert [p.name for p in (tmp_path / "u").iterdir()] == ["notes.txt"]


def test_run_refuses_an_output_that_appeared_while_it_ran(tmp_path, monkeypatch, capsys):
    import hoisttwin.plant.simulate as sim

    real = sim.simulate
    out = tmp_path / "o"

    def simulate_while_another_writes(*a: Any, **k: Any) -> Any:
        res = real(*a, **k)
        out.mkdir()  # another run finished first into the same --out
        (out / "summary.json").write_text('{"from": "the other run"}')
        (out / OUTPUT_MARKER).write_text("{}")
        return res

    monkeypatch.setattr(sim, "simulate", simulate_while_another_writes)
    code, stdout, err = _main(["run", "--case", "case1", "--duration", "1", "--quiet",
                               "--out", str(out)], capsys)
    assert code == 2 and stdout == ""
    _one_line(err, "--out", "appeared while this command ran", "--overwrite")
    assert json.loads((out / "summary.json").read_text()) == {"from": "the other run"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


# -- results without a value: empty with a reason, never nan ------------------------------------

@pytest.mark.parametrize("argv", [
    ["--rope", "segments", "--rope-segments", "1", "--positions", "3"],
    ["--rope", "segments", "--rope-segments", "2"],  # rigid-body modes at 17 of 101 positions
    pytest.param(["--model", "mujoco", "--positions", "3"], marks=pytest.mark.slow),
])
def test_modes_write_no_nan(tmp_path, capsys, argv):
    out = tmp_path / "m"
    code, _, err = _main(["modes", "--case", "case1", "--no-figures", "--no-check", "--quiet",
                          *argv, "--out", str(out)], capsys)
    assert code == 0, err
    for name in ("modes.csv", "crossings.csv"):
        text = (out / name).read_text()
        assert not any(c.lower() in ("nan", "inf", "-inf")
                       for line in text.splitlines()[1:] for c in line.split(",")), name
    summary = (out / "summary.json").read_text()
    assert "NaN" not in summary and "Infinity" not in summary
    empty = json.loads(summary)["empty_values"]
    assert empty  # the rigid-body modes' damping ratios, written empty
    for entry in empty.values():  # each empty cell is counted and explained
        assert entry["count"] >= 1 and "written empty" in entry["reason"]
    if "modes.csv:damping_ratio" in empty:
        assert "rigid-body mode" in empty["modes.csv:damping_ratio"]["reason"]


# -- the interrupt flag (hoisttwin.interrupt): what a stepping loop polls -----------------------

def test_a_signal_inside_deferred_only_sets_the_flag(tmp_path):
    from hoisttwin.cli.boundary import handle_signals

    with handle_signals():
        with pytest.raises(interrupt.Interrupted) as exc:
            with interrupt.deferred():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.01)  # the handler has run: no exception inside (a C callback)
                assert interrupt.interrupted() == signal.SIGTERM
        assert exc.value.signum == signal.SIGTERM  # ... raised when the loop ends (or checks)
        stage = StagedOutput(tmp_path / "o")
        stage.prepare()
        with pytest.raises(interrupt.Interrupted):  # a swallowed signal: no output appears
            stage.commit()
    interrupt.clear()
    assert not list(tmp_path.iterdir())


def test_an_interrupt_swallowed_in_a_c_callback_prints_no_traceback(monkeypatch):
    """A signal inside a ctypes callback (numba's cache notifier while the compiled MuJoCo
    callback loads) is swallowed; Python printed it as "Exception ignored …" with a traceback
    (8 lines on stderr, found by tools/signal_campaign.py). Only that one is dropped."""
    import ctypes

    from hoisttwin.cli.boundary import handle_signals

    seen: list[type] = []
    monkeypatch.setattr(sys, "unraisablehook", lambda info: seen.append(info.exc_type))
    callback = ctypes.CFUNCTYPE(None, ctypes.c_int)

    def raising(kind: int) -> None:
        if kind == 0:
            raise interrupt.Interrupted(signal.SIGTERM)
        raise ZeroDivisionError("another error")

    c_function = callback(raising)
    with handle_signals():
        c_function(0)  # swallowed by ctypes: the hook drops it
        c_function(1)  # any other error still reaches the previous hook
    assert seen == [ZeroDivisionError]
    c_function(0)  # outside a command: as before
    assert seen == [ZeroDivisionError, interrupt.Interrupted]


# -- real processes --------------------------------------------------------------------------

def _cli(*args: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "hoisttwin.cli", *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("delay", [0.0, 0.01, 0.05])
def test_a_signal_just_after_the_output_ends_cleanly(tmp_path, sig, delay):
    proc = _cli("run", "--case", "case1", "--duration", "1", "--quiet", "--out", "o",
                cwd=tmp_path)
    while not (tmp_path / "o" / "summary.json").exists() and proc.poll() is None:
        time.sleep(0.0005)
    time.sleep(delay)
    if proc.poll() is None:
        proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (0, 128 + sig), (proc.returncode, err)
    assert "Traceback" not in err, err
    if proc.returncode:
        assert "the output was complete (it is kept)" in err, err
    ht.load_run(tmp_path / "o")  # complete either way


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
@pytest.mark.parametrize("delay", [0.1, 0.2])
def test_sigterm_and_sighup_during_start_up(tmp_path, sig, delay):
    from conftest import interpreter_start_s

    start = interpreter_start_s()
    proc = _cli("run", "--case", "case1", "--quiet", "--out", "o", cwd=tmp_path)
    time.sleep(start + delay)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert "Traceback" not in err, err
    if proc.returncode == 0:
        return  # finished first
    assert proc.returncode == 128 + sig, (proc.returncode, err)
    assert len(err.strip().splitlines()) == 1 and "interrupted" in err
    assert not list(tmp_path.iterdir())


def test_no_stage_or_marker_is_left_by_the_table(tmp_path):
    """The marker exists only inside committed folders (never next to them)."""
    r = _result()
    with StagedOutput(tmp_path / "o") as folder:
        r.save(folder)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]
    marker = json.loads((tmp_path / "o" / OUTPUT_MARKER).read_text())
    assert marker["tool"].startswith("hoisttwin ")
    shutil.rmtree(tmp_path / "o")
