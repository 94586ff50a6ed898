"""A seeded campaign of signals at random instants of hoisttwin commands (issue 24).

For each command the runner times one uninterrupted run (T), then starts it N more times,
each in a fresh folder, and sends SIGINT or SIGTERM (drawn at random) at an instant drawn
uniformly from [0, 1.1 T] — start-up, the compiled callback's load, the simulation, the
saving, and just after the output is written. Each trial is judged against the promise of
docs/reliability.md §4:

* the process ends within ``--within`` seconds (2) of the signal, without a second signal
  (one is sent only to record a hang, then SIGKILL);
* exit 128 + the signal (nothing written, or "the output was complete (it is kept)"), or 0
  once the output is whole;
* stderr is one line, never a traceback;
* ``--out`` is whole or absent: if it exists it carries hoisttwin's marker and passes the
  command's reader (``load_run`` for run; summary.json and its data file otherwise; the FMU
  a whole zip), and no hidden stage folder is left beside it.

Usage::

    python tools/signal_campaign.py --commands run,observe,synth --instants 20 --seed 1

prints a markdown table (per command and per phase of the run: the fifth of [0, 1.1 T]
the instant fell in) and the failing trials; ``--json FILE`` writes every trial.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

#: The command lines of the campaign, with small inputs so each T is a few seconds
#: (``{log}``: an 8 s SYNTHETIC log, ``{shortlog}``: a 4 s one, ``{longlog}``: the thesis'
#: two trips, for ``compare``; ``{run}``: a 2 s run folder, all made once beforehand;
#: ``{port}``: a free loopback port drawn for each trial).
COMMANDS: dict[str, list[str]] = {
    "run": ["run", "--case", "case1", "--model", "mujoco", "--duration", "4", "--out", "o"],
    "observe": ["observe", "{log}", "--out", "o"],
    "synth": ["synth", "--load", "500", "--model", "mujoco", "--duration", "4", "--out", "o"],
    "identify": ["identify", "{log}", "--free", "rope.youngs_modulus_Pa", "--load", "500",
                 "--out", "o"],
    "fmu": ["fmu", "--case", "case1", "--out", "o.fmu"],
    "monitor": ["monitor", "{log}", "--load", "500", "--detectors", "rope_slip,load_change",
                "--out", "o"],
    "compare": ["compare", "{longlog}", "--load", "500", "--out", "o"],
    "report": ["report", "{run}", "--no-static", "--no-thesis-setting", "--out", "o"],
    "render": ["render", "--run", "{run}", "--size", "320x180", "--fps", "10", "--out",
               "o.mp4"],
    "sweep": ["sweep", "--loads", "0:900:2", "--duration", "1", "--workers", "1",
              "--no-figures", "--out", "o"],
    "modes": ["modes", "--case", "case1", "--positions", "3", "--no-figures", "--out", "o"],
    "traction-tests": ["traction-tests", "--out", "o"],
    "crosscheck": ["crosscheck", "--case", "case1", "--duration", "1"],
    "mjcf": ["mjcf", "--case", "case1", "--out", "o.xml"],
    "live": ["live", "--replay", "{shortlog}", "--pace", "0", "--out", "o"],
    "machine": ["machine", "--serve", "opc.tcp://127.0.0.1:{port}", "--load", "500"],
    "view": ["view", "{run}", "--no-browser", "--port", "{port}"],
}
#: Where each command writes (``--out``), in its trial folder; None: it writes nothing.
OUT_NAME: dict[str, str | None] = {"fmu": "o.fmu", "render": "o.mp4", "mjcf": "o.xml",
                                   "crosscheck": None, "machine": None, "view": None}
#: Commands that serve until stopped: T is the time until their port accepts a connection
#: plus one second of serving, and a trial is ok if it ends within ``--within`` s of its
#: signal with 128 + the signal, one line, and its port free (a new server binds it).
SERVERS = {"machine", "view"}
#: Signals drawn for each trial.
SIGNALS = (signal.SIGINT, signal.SIGTERM)
MARKER = ".hoisttwin-output"


@dataclass
class Trial:
    """One signal sent to one command, and what came of it."""

    command: str
    signal: str
    at_s: float
    phase: int
    returncode: int
    stop_s: float
    stderr_lines: int
    traceback: bool
    second_signal: bool
    ended_before: bool  # the command had ended before the instant: no signal was sent
    output: str  # "absent", "whole", "partial (resumable)" (a sweep), "BROKEN: …"
    stages_left: int
    port_free: bool | None  # a server's port bound again after it ended (None: no server)
    #: hoisttwin's handlers were in place when the signal was sent (SIGTERM caught, read
    #: from /proc; Python itself never catches it); None: no signal sent or not readable.
    handlers_in_place: bool | None
    python_startup: bool  # sent before hoisttwin's handlers existed: Python's (not judged)
    ok: bool
    why: str
    stderr: str


#: Commands without ``--quiet``.
NOT_QUIET = {"fmu", "mjcf"}


def _cli(args: list[str], cwd: Path) -> subprocess.Popen:
    quiet = [] if args[0] in NOT_QUIET else ["--quiet"]
    return subprocess.Popen([sys.executable, "-m", "hoisttwin", *args, *quiet], cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _mp4_whole(path: Path) -> str:
    """'' if ``path`` is a whole MP4 (its top-level boxes tile the file, with ``ftyp``,
    ``moov`` and ``mdat``), else why not."""
    data = path.read_bytes()
    pos, kinds = 0, []
    while pos < len(data):
        if pos + 8 > len(data):
            return f"a cut box header at byte {pos}"
        size = int.from_bytes(data[pos:pos + 4], "big")
        kinds.append(data[pos + 4:pos + 8].decode("latin-1"))
        if size == 1:
            size = int.from_bytes(data[pos + 8:pos + 16], "big")
        if size < 8 or pos + size > len(data):
            return f"box {kinds[-1]!r} at byte {pos} runs past the end"
        pos += size
    missing = {"ftyp", "moov", "mdat"} - set(kinds)
    return f"no {', '.join(sorted(missing))} box" if missing else ""


def _check_sweep(out: Path, returncode: int) -> str:
    """A sweep writes its folder in place (it resumes): whole after exit 0, else absent or a
    resumable partial folder — never its lock left (it removes it as it ends)."""
    if (out / ".sweep.lock").exists():
        return "BROKEN: .sweep.lock left"
    if not (out / "sweep.json").is_file():
        left = sorted(os.listdir(out))
        return f"BROKEN: no sweep.json but {left[:3]}" if left else "BROKEN: an empty folder"
    from hoisttwin.io.dataset import read_cases

    if (out / "cases.parquet").exists() or returncode == 0:
        cases, _units = read_cases(out)  # checks the tables against their SHA-256
        if returncode == 0:
            done = sum(1 for s in cases["status"] if s == "done")
            if not (out / MARKER).is_file() or done != 2:
                return f"BROKEN: exit 0 with {done} of 2 cases done"
            return "whole"
    return "partial (resumable)"


def _check_output(command: str, out: Path | None, returncode: int = 0) -> str:
    """'absent', 'whole', 'partial (resumable)' (a sweep) or 'BROKEN: why' for the
    command's ``--out``."""
    if out is None or not os.path.lexists(out):
        return "absent"
    try:
        if command == "fmu":  # a file, written by one rename: a whole zip or nothing
            import zipfile

            with zipfile.ZipFile(out) as z:
                bad = z.testzip()
                if bad is not None or "modelDescription.xml" not in z.namelist():
                    return f"BROKEN: {bad or 'no modelDescription.xml'}"
            return "whole"
        if command == "render":
            why = _mp4_whole(out)
            return f"BROKEN: {why}" if why else "whole"
        if command == "mjcf":
            import xml.etree.ElementTree as ET

            root = ET.parse(out).getroot()
            return "whole" if root.tag == "mujoco" else f"BROKEN: root <{root.tag}>"
        if command == "sweep":
            return _check_sweep(out, returncode)
        if not (out / MARKER).is_file():
            return "BROKEN: no hoisttwin marker (not moved into place whole)"
        summary = json.loads((out / "summary.json").read_text()) if command not in (
            "report", "traction-tests") else {}
        if command == "run":
            import hoisttwin as ht

            ht.load_run(out)  # checks the time series against its SHA-256
        elif command == "identify":
            if not summary.get("estimates"):
                return "BROKEN: summary.json has no estimates"
        elif command in ("observe", "live"):
            if len((out / "estimates.csv").read_text().splitlines()) < 2:
                return "BROKEN: estimates.csv has no rows"
        elif command == "synth":
            from hoisttwin.io.measured import read_log

            read_log(out / "synthetic_run_1.csv")
        elif command == "monitor":
            if not (out / "alarms.csv").read_text().strip():
                return "BROKEN: alarms.csv is empty"
        elif command == "compare":
            if len((out / "metrics.csv").read_text().splitlines()) < 2:
                return "BROKEN: metrics.csv has no rows"
        elif command == "report":
            if "</html>" not in (out / "report.html").read_text():
                return "BROKEN: report.html is cut"
            (out / "report.md").read_text()
        elif command == "modes":
            if len((out / "modes.csv").read_text().splitlines()) < 2:
                return "BROKEN: modes.csv has no rows"
        elif command == "traction-tests":
            json.loads((out / "traction_tests.json").read_text())
            if len((out / "traction_tests.csv").read_text().splitlines()) < 2:
                return "BROKEN: traction_tests.csv has no rows"
    except Exception as exc:  # noqa: BLE001 - any failure to read it back is the verdict
        return f"BROKEN: {type(exc).__name__}: {' '.join(str(exc).split())[:120]}"
    return "whole"


def free_port() -> int:
    """A loopback port free now (the kernel's choice)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def port_bindable(port: int) -> bool:
    """Whether a new server can bind ``port`` on 127.0.0.1 now (as asyncio's servers do,
    with SO_REUSEADDR)."""
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
        return True


def port_listening(port: int) -> bool:
    """Whether something accepts a connection on 127.0.0.1:``port``."""
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


def handlers_installed(pid: int) -> bool | None:
    """Whether process ``pid`` catches SIGTERM now (hoisttwin installs its handlers for
    SIGINT, SIGTERM and SIGHUP together, by the package's first statement; Python alone
    catches only SIGINT). None if /proc cannot tell."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    except OSError:
        return None
    return None


def _argv(command: str, inputs: dict[str, str], port: int | None = None) -> list[str]:
    subs = {**inputs, "port": str(port)}
    return [a.format(**subs) if "{" in a else a for a in COMMANDS[command]]


def _trial(command: str, inputs: dict[str, str], at_s: float, sig: int, within_s: float,
           phase: int, python_start_s: float = 0.0) -> Trial:
    work = Path(tempfile.mkdtemp(prefix=f"sigcamp-{command}-"))
    server = command in SERVERS
    port = free_port() if server else None
    try:
        proc = _cli(_argv(command, inputs, port), work)
        time.sleep(at_s)
        sent = time.monotonic()
        ended_before = proc.poll() is not None
        in_place = None
        if not ended_before:
            in_place = handlers_installed(proc.pid)
            proc.send_signal(sig)
        second = False
        try:
            _, err = proc.communicate(timeout=within_s)
        except subprocess.TimeoutExpired:
            second = True  # recorded as a failure: one signal must be enough
            proc.send_signal(sig)
            try:
                _, err = proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                _, err = proc.communicate(timeout=10)
        stop_s = 0.0 if ended_before else time.monotonic() - sent
        rc = proc.returncode
        port_free = port_bindable(port) if port is not None else None
        name = OUT_NAME.get(command, "o")
        output = _check_output(command, work / name if name else None, rc)
        stages = [p.name for p in work.iterdir() if p.name.startswith(".")]
        strays = [p.name for p in work.iterdir() if not p.name.startswith(".")
                  and p.name != name]
        lines = [ln for ln in err.splitlines() if ln.strip()]
        problems = []
        if second:
            problems.append(f"not ended within {within_s:g} s")
        elif stop_s > within_s:
            problems.append(f"ended {stop_s:.2f} s after the signal")
        if "Traceback" in err:
            problems.append("traceback")
        if server and ended_before:
            problems.append(f"the server ended by itself ({rc})")
        elif rc == 0:
            if output not in ("whole", "absent") or (output == "absent" and name):
                problems.append(f"exit 0 with output {output}")
            if lines:
                problems.append("exit 0 with stderr")
        elif rc == 128 + sig:
            if len(lines) != 1:
                problems.append(f"{len(lines)} stderr lines")
            kept = "the output was complete (it is kept)" in err
            if output == "whole" and not kept and command != "sweep":
                problems.append("output kept but the line does not say so")
            if output.startswith("BROKEN"):
                problems.append(output)
            if output == "absent" and kept:
                problems.append("says kept, output absent")
        else:
            problems.append(f"exit {rc}")
        if port_free is False:
            problems.append(f"port {port} still bound")
        if stages:
            problems.append(f"stage left: {stages[0]}")
        if strays:
            problems.append(f"stray file left: {strays[0]}")
        # Before hoisttwin's first statement the signal meets Python's own handling (a
        # traceback of site, -15), which no program can change: counted apart, not judged.
        in_python = bool(problems) and (in_place is False if in_place is not None
                                        else at_s < python_start_s)
        return Trial(command=command, signal=signal.Signals(sig).name, at_s=round(at_s, 3),
                     phase=phase, returncode=rc, stop_s=round(stop_s, 3),
                     stderr_lines=len(lines), traceback="Traceback" in err,
                     second_signal=second, ended_before=ended_before, output=output,
                     stages_left=len(stages), port_free=port_free, handlers_in_place=in_place,
                     python_startup=in_python, ok=not problems or in_python,
                     why="; ".join(problems), stderr=" | ".join(lines)[:300])
    finally:
        if proc.poll() is None:  # never left running
            proc.kill()
            proc.wait()
        shutil.rmtree(work, ignore_errors=True)


def interpreter_start_s() -> float:
    """Seconds this interpreter takes to start and exit here, now, with its ``site`` (the
    editable install's finder) but no hoisttwin code (median of 3): a signal before it meets
    Python's own handling, which no program can change (docs/reliability.md §4)."""
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], check=True)
        times.append(time.perf_counter() - t0)
    return sorted(times)[1]


def _baseline(command: str, inputs: dict[str, str]) -> float:
    """Seconds one uninterrupted run takes (it must succeed); for a server, the seconds until
    its port accepts a connection plus one second of serving (then it is stopped by SIGINT
    and must end with 130)."""
    work = Path(tempfile.mkdtemp(prefix=f"sigcamp-{command}-"))
    server = command in SERVERS
    port = free_port() if server else None
    try:
        t0 = time.monotonic()
        proc = _cli(_argv(command, inputs, port), work)
        if server:
            while not port_listening(port):
                if proc.poll() is not None or time.monotonic() - t0 > 300:
                    break
                time.sleep(0.02)
            listening = time.monotonic() - t0
            proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=600)
        if proc.returncode != (130 if server else 0):
            raise SystemExit(f"{command}: the uninterrupted run failed ({proc.returncode}): "
                             f"{err.strip()}")
        return listening + 1.0 if server else time.monotonic() - t0
    finally:
        shutil.rmtree(work, ignore_errors=True)


def make_inputs(folder: Path, commands: list[str]) -> dict[str, str]:
    """The inputs the commands read: 8 s and 4 s SYNTHETIC logs (analytic twin), a full log
    (``compare``), a 2 s run folder — each made only if a command needs it."""
    def hoisttwin(*args: str) -> None:
        proc = subprocess.run([sys.executable, "-m", "hoisttwin", *args, "--quiet"],
                              capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            raise SystemExit(f"making the inputs ({' '.join(args)}) failed: "
                             f"{proc.stderr.strip()}")

    needs = {k for c in commands for a in COMMANDS[c]
             for k in ("log", "shortlog", "longlog", "run")
             if "{" + k + "}" in a}
    inputs: dict[str, str] = {}
    if "log" in needs:
        hoisttwin("synth", "--load", "500", "--model", "analytic", "--duration", "8",
                  "--out", str(folder / "log"))
        inputs["log"] = str(folder / "log" / "synthetic_run_1.csv")
    if "shortlog" in needs:
        hoisttwin("synth", "--load", "500", "--model", "analytic", "--duration", "4",
                  "--out", str(folder / "shortlog"))
        inputs["shortlog"] = str(folder / "shortlog" / "synthetic_run_1.csv")
    if "longlog" in needs:
        hoisttwin("synth", "--load", "500", "--model", "analytic", "--out",
                  str(folder / "longlog"))
        inputs["longlog"] = str(folder / "longlog" / "synthetic_run_1.csv")
    if "run" in needs:
        hoisttwin("run", "--case", "case1", "--duration", "2", "--out", str(folder / "run"))
        inputs["run"] = str(folder / "run")
    return inputs


def campaign(commands: list[str], instants: int | dict[str, int], seed: int,
             within_s: float, progress: Callable[[Trial], None] | None = None,
             on_baseline: Callable[[str, float], None] | None = None,
             baseline_runs: int = 1) -> tuple[list[Trial], dict[str, float]]:
    """Run the campaign; the trials and each command's uninterrupted time, s.

    ``instants`` is the number of trials per command, or a number for each command; T is
    the median of ``baseline_runs`` uninterrupted runs (on a loaded machine one run can take
    ten times the others: a modes run took 26.8 s, the next 3.0 s).
    """
    # A campaign started in the background of a non-interactive shell (`cmd &`) inherits
    # SIGINT ignored, and so would every command it starts: hoisttwin keeps an ignored SIGINT
    # ignored during its start-up, so those trials would test `nohup`, not Ctrl-C.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    rng = random.Random(seed)
    trials: list[Trial] = []
    base: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="sigcamp-log-") as tmp:
        inputs = make_inputs(Path(tmp), commands)
        base["python"] = interpreter_start_s()
        for command in commands:
            runs = sorted(_baseline(command, inputs) for _ in range(baseline_runs))
            base[command] = runs[len(runs) // 2]
            if on_baseline is not None:
                on_baseline(command, base[command])
            span = 1.1 * base[command]
            n = instants if isinstance(instants, int) else instants[command]
            for _ in range(n):
                at = rng.uniform(0.0, span)
                sig = rng.choice(SIGNALS)
                t = _trial(command, inputs, at, sig, within_s, min(int(5 * at / span), 4),
                           base["python"])
                trials.append(t)
                if progress is not None:
                    progress(t)
    return trials, base


def table(trials: list[Trial], base: dict[str, float]) -> str:
    """The markdown table: per command, per fifth of [0, 1.1 T]."""
    lines = [f"The interpreter (with its site, no hoisttwin code) started in "
             f"{base.get('python', float('nan')):.3f} s at the campaign's start; a trial "
             "whose signal came before hoisttwin's handlers were in place (its SIGTERM not "
             "yet caught, read from /proc just before the signal) and failed is counted "
             "under 'in Python's start-up' (not a failure: no program can change it).", "",
             "| command | T (s) | phase (fifth of 1.1 T) | trials | ended before the signal "
             "| ok | exit 0 | 130/143 nothing written | 130/143 output kept | worst stop (s) "
             "| in Python's start-up | failures |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for command in (c for c in base if c != "python"):
        for phase in range(5):
            ts = [t for t in trials if t.command == command and t.phase == phase]
            if not ts:
                continue
            kept = sum(1 for t in ts if t.returncode in (130, 143) and t.output == "whole")
            lines.append(
                f"| {command} | {base[command]:.1f} | {phase + 1} | {len(ts)} "
                f"| {sum(t.ended_before for t in ts)} | {sum(t.ok for t in ts)} "
                f"| {sum(t.returncode == 0 for t in ts)} "
                f"| {sum(t.returncode in (130, 143) and t.output != 'whole' for t in ts)} "
                f"| {kept} | {max(t.stop_s for t in ts):.2f} "
                f"| {sum(t.python_startup for t in ts)} | {len(ts) - sum(t.ok for t in ts)} |")
    return "\n".join(lines)


def read_jsonl(paths: list[str]) -> tuple[list[Trial], dict[str, float]]:
    """The trials and baselines that ``--jsonl`` files recorded (a campaign stopped halfway
    still gives its table)."""
    trials: list[Trial] = []
    base: dict[str, float] = {}
    for path in paths:
        for line in Path(path).read_text().splitlines():
            rec = json.loads(line)
            if "baseline_s" in rec:
                base[rec["command"]] = rec["baseline_s"]
            else:
                rec.setdefault("handlers_in_place", None)  # older records
                trials.append(Trial(**rec))
    return trials, base


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--commands", default="run,observe,synth",
                   help=f"comma-separated, of {', '.join(COMMANDS)}")
    p.add_argument("--instants", type=int, default=20, help="trials per command")
    p.add_argument("--instants-of", action="append", default=[], metavar="COMMAND=N",
                   help="trials of one command (instead of --instants)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--baseline-runs", type=int, default=1, metavar="N",
                   help="T is the median of N uninterrupted runs (default 1)")
    p.add_argument("--within", type=float, default=2.0, help="seconds a signal may take")
    p.add_argument("--json", help="write every trial here")
    p.add_argument("--jsonl", help="append each trial (and each T) here as it is done")
    p.add_argument("--table-from", nargs="+", metavar="JSONL",
                   help="print the table of recorded --jsonl files and stop")
    a = p.parse_args(argv)
    if a.table_from:
        trials, base = read_jsonl(a.table_from)
        print(table(trials, base))
        return 0
    commands = [c for c in a.commands.split(",") if c]
    for c in commands:
        if c not in COMMANDS:
            p.error(f"--commands: {c!r}: expected one of {', '.join(COMMANDS)}")
    counts = dict.fromkeys(commands, a.instants)
    for item in a.instants_of:
        name, _, n = item.partition("=")
        if name not in counts or not n.isdigit():
            p.error(f"--instants-of {item!r}: expected COMMAND=N for a command of --commands")
        counts[name] = int(n)

    def record(rec: dict) -> None:
        if a.jsonl:
            with open(a.jsonl, "a") as fh:
                fh.write(json.dumps(rec) + "\n")

    def show(t: Trial) -> None:
        record(asdict(t))
        print(f"{t.command:8s} {t.signal:7s} at {t.at_s:6.2f} s -> {t.returncode:4d} in "
              f"{t.stop_s:5.2f} s, output {t.output}{'' if t.ok else '  FAIL: ' + t.why}",
              file=sys.stderr, flush=True)

    def baseline(command: str, seconds: float) -> None:
        record({"command": command, "baseline_s": seconds})
        print(f"{command}: T = {seconds:.2f} s", file=sys.stderr, flush=True)

    trials, base = campaign(commands, counts, a.seed, a.within, show, baseline,
                            a.baseline_runs)
    record({"command": "python", "baseline_s": base["python"]})
    print(table(trials, base))
    bad = [t for t in trials if not t.ok or t.python_startup]
    for t in bad:
        what = "in Python's start-up" if t.python_startup else "FAIL"
        print(f"\n{what} {t.command} {t.signal} at {t.at_s} s: {t.why}; stderr: {t.stderr}")
    if a.json:
        Path(a.json).write_text(json.dumps({"seed": a.seed, "baseline_s": base,
                                            "trials": [asdict(t) for t in trials]}, indent=1))
    return 1 if any(not t.ok for t in trials) else 0


if __name__ == "__main__":
    raise SystemExit(main())
