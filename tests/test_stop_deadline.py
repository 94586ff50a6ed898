"""The stop deadline (issue 24): a signal whose exception is lost still ends the process.

A signal raised inside a C callback is swallowed until the next poll of the interrupt flag;
a library loop may not poll for seconds, C code may hang. The command line's boundary
(:mod:`hoisttwin.cli.boundary`) therefore ends the ``hoisttwin`` process
``STOP_DEADLINE_S`` after the signal if the clean-up has not: the pending stage removed, the
hard-stop clean-ups run, one line, exit 128 + the signal. These tests run a command that
swallows every interrupt (the worst case of a lost signal) in a real process, through the
same boundary as ``hoisttwin``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hoisttwin.cli.boundary import STOP_DEADLINE_S

#: The promise: a signal ends the command within this many seconds (docs/reliability.md).
STOP_WITHIN_S = 2.0

#: The end of each program: ``command`` run as the ``hoisttwin`` process runs its command.
AS_THE_CLI = """
try:
    code = boundary.guard(command, process=True)
except SystemExit as exc:
    code = exc.code
boundary.end_process(code)
"""

#: A command that prepares a staged output and a hard-stop clean-up, says it is ready, then
#: loops swallowing every interrupt for 30 s (a signal lost inside a C callback).
PROGRAM = r"""
import sys, time
from pathlib import Path
from hoisttwin import interrupt
from hoisttwin.cli import boundary
from hoisttwin.files import StagedOutput

out, marker = Path(sys.argv[1]), Path(sys.argv[2])

def command():
    stage = StagedOutput(out, option="--out")
    with stage as folder, interrupt.at_hard_stop(lambda: marker.write_text("cleaned")):
        (folder / "part.csv").write_text("half")
        end = time.monotonic() + 30
        ready = False
        while time.monotonic() < end:
            try:
                if not ready:  # inside the try: a signal from now on is lost
                    print("ready", flush=True)
                    ready = True
                time.sleep(0.01)
            except KeyboardInterrupt:
                pass  # lost, as inside a C callback
    return 0

""" + AS_THE_CLI


def signal_when_ready(argv: list[str], sig: int, ready: str, cwd: Path,
                      **popen: object) -> tuple[int, float, str, str]:
    """Start ``argv``, wait for the line ``ready`` on its stdout, send ``sig``; the exit
    code, the seconds from the signal to the end, stdout and stderr (killed if it hangs)."""
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=cwd, **popen)
    try:
        assert proc.stdout.readline().strip() == ready
        t0 = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
        return proc.returncode, time.monotonic() - t0, out, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=10)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_swallowed_signal_ends_the_process_by_the_deadline(tmp_path: Path, sig: int) -> None:
    out, marker = tmp_path / "o", tmp_path / "cleaned.txt"
    code, took, _, err = signal_when_ready([sys.executable, "-c", PROGRAM, str(out),
                                            str(marker)], sig, "ready", tmp_path)
    assert code == 128 + sig, err
    assert STOP_DEADLINE_S - 0.05 <= took < STOP_WITHIN_S, took  # the deadline ended it
    lines = err.strip().splitlines()
    assert lines == [f"hoisttwin: interrupted ({signal.Signals(sig).name}); nothing written"]
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no stage
    assert marker.read_text() == "cleaned"


def test_a_normal_interrupt_is_not_cut_by_the_deadline(tmp_path: Path) -> None:
    """A command that unwinds at once ends by its own clean-up, long before the deadline
    (the deadline thread never prints a second line)."""
    out = tmp_path / "o"
    program = PROGRAM.replace("pass  # lost, as inside a C callback", "raise")
    code, took, _, err = signal_when_ready([sys.executable, "-c", program, str(out),
                                            str(tmp_path / "m")], signal.SIGTERM, "ready",
                                           tmp_path)
    assert code == 143, err
    assert took < STOP_DEADLINE_S, took
    assert err.strip().splitlines() == ["hoisttwin: interrupted (SIGTERM); nothing written"]
    assert not out.exists() and not (tmp_path / "m").exists()  # unwound: no hard stop
    assert os.listdir(tmp_path) == []


#: Opens a start-up window of 1 s: when the facade (which installs the start-up handlers)
#: imports ``hoisttwin.cli``, say so on stdout and sleep first.
SLOW_CLI_IMPORT = r"""
import sys, time
class _Slow:
    def find_spec(self, name, path=None, target=None):
        if name == "hoisttwin.cli":
            sys.stdout.write("importing\n")
            sys.stdout.flush()
            time.sleep(1.0)
        return None
sys.meta_path.insert(0, _Slow())
"""


def test_started_with_sigint_ignored_it_still_answers_sigint_at_start_up(
        tmp_path: Path) -> None:
    """A background job of a non-interactive shell starts with SIGINT ignored; hoisttwin
    answers it from its start-up on (130, one line), not only once the command runs."""
    (tmp_path / "sitecustomize.py").write_text(SLOW_CLI_IMPORT)

    def ignore_sigint() -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    code, took, _, err = signal_when_ready(
        [sys.executable, "-m", "hoisttwin", "run", "--case", "case1", "--quiet", "--out",
         str(tmp_path / "o")], signal.SIGINT, "importing", tmp_path,
        preexec_fn=ignore_sigint, env=env)  # "importing": inside the start-up
    assert code == 130, err
    assert took < STOP_WITHIN_S, took
    assert err.strip().splitlines() == [
        "hoisttwin: interrupted (SIGINT) during start-up; nothing written"], err
    assert not (tmp_path / "o").exists()


#: A package whose import reports an exception itself, as a C extension's initialiser does
#: (numpy's "ImportError: … failed to import"), and a command that imports it.
SLOW_PACKAGE = r"""
import sys, time
print("importing", flush=True)
try:
    for _ in range(50):
        time.sleep(0.01)
except BaseException as exc:
    print(f"slowpkg failed to import: {type(exc).__name__}", file=sys.stderr, flush=True)
    raise
done = True
"""
IMPORTING_PROGRAM = r"""
import sys
from hoisttwin import interrupt
from hoisttwin.cli import boundary

interrupt.defer_heavy_imports(frozenset({"slowpkg"}) | interrupt.HEAVY_PACKAGES)

def command():
    import slowpkg
    print("imported", slowpkg.done, flush=True)
    interrupt.check()
    return 0

""" + AS_THE_CLI


def test_a_signal_during_an_extension_import_is_acted_on_after_it(tmp_path: Path) -> None:
    """The import finishes (nothing reports a failed import), then the command ends with
    its one line: the signal is deferred while a listed package imports."""
    (tmp_path / "slowpkg").mkdir()
    (tmp_path / "slowpkg" / "__init__.py").write_text(SLOW_PACKAGE)
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    code, _, out, err = signal_when_ready([sys.executable, "-c", IMPORTING_PROGRAM],
                                          signal.SIGTERM, "importing", tmp_path, env=env)
    assert code == 143, err
    assert err.strip().splitlines() == ["hoisttwin: interrupted (SIGTERM); nothing written"]
    assert "imported" not in out  # raised at the import statement, once the import was whole
