"""Hostile input, table-driven, across every command (docs/reliability.md).

Each case runs the command line in-process (``hoisttwin.cli.main``) in a fresh folder whose
current working folder is empty, and asserts the promise of the README:

* the documented exit code (2 bad input, 3 simulation failed, 4 I/O, 70 internal);
* exactly one line on stderr, ``hoisttwin: …``, no traceback, naming what is wrong;
* nothing written: no new file or folder anywhere under the test folder (no hidden stage
  folder, no ``MUJOCO_LOG.TXT`` in the current folder), and every input byte-for-byte as it
  was.

Signals (SIGINT, SIGTERM, SIGHUP at start-up, while simulating, while writing) and standard
output failures need a real process: they are at the end, in the slow tier.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import re
import shutil
import signal
import stat
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin import cli
from hoisttwin.params import thesis_params_text

ROOT = Path(__file__).resolve().parents[1]

# -- shared inputs (made once per module) -----------------------------------------------------


class _Assets:
    """Shared inputs, each made on first use (a case that needs none pays nothing): a valid
    run folder (3 s), a static run, a run of another duration, and a valid measured log."""

    def __init__(self, base: Path) -> None:
        self.base = base
        self.made: dict[str, Path] = {}

    def __getitem__(self, key: str) -> Path:
        if key not in self.made:
            self.made[key] = getattr(self, f"_{key}")()
        return self.made[key]

    def _save(self, name: str, **kw: Any) -> Path:
        ht.simulate(ht.build_case(case="case1", **kw)).save(self.base / name)
        return self.base / name

    def _run(self) -> Path:
        return self._save("run", duration_s=3.0)

    def _static(self) -> Path:
        return self._save("static", duration_s=3.0, profile="static", start="zero")

    def _short(self) -> Path:
        return self._save("short", duration_s=2.0)

    def _sweep(self) -> Path:
        from hoisttwin.analysis.sweep import build_sweep, run_sweep

        run_sweep(build_sweep(0.0, duration_s=1.0), self.base / "sweep", workers=1)
        return self.base / "sweep"

    def _log(self) -> Path:
        from hoisttwin.io.synthetic import synthetic_logs, write_logs

        src = ht.simulate(ht.build_case(load_kg=320.0, duration_s=30.0))
        write_logs(synthetic_logs(src, runs=1, seed=3), self.base / "logs")
        return next((self.base / "logs").glob("synthetic_run_*.csv"))

    def _obslog(self) -> Path:
        """A SYNTHETIC log of ``hoisttwin synth`` (all seven channels, 10 s, 320 kg), as
        observe/identify/monitor/live read them; its truth file is not copied with it."""
        code = cli.main(["synth", "--load", "320", "--model", "analytic", "--duration", "10",
                         "--quiet", "--out", str(self.base / "obs")])
        assert code == 0
        return self.base / "obs" / "synthetic_run_1.csv"


@pytest.fixture(scope="module")
def assets(tmp_path_factory) -> _Assets:
    return _Assets(tmp_path_factory.mktemp("assets"))


# -- the case table ---------------------------------------------------------------------------

@dataclass
class Ctx:
    """What a case's setup may use: the input folder and the shared assets."""

    tmp: Path
    inp: Path
    assets: Any

    def file(self, name: str, content: str | bytes) -> Path:
        p = self.inp / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(content, encoding="utf-8")
        return p

    def params(self, old: str = "", new: str = "", name: str = "m.toml") -> Path:
        text = thesis_params_text()
        if old:
            assert old in text, old
            text = text.replace(old, new)
        return self.file(name, text)

    def fifo(self, name: str) -> Path:
        p = self.inp / name
        p.parent.mkdir(parents=True, exist_ok=True)
        os.mkfifo(p)
        return p

    def sweep_copy(self, name: str = "sw") -> Path:
        d = self.inp / name
        shutil.copytree(self.assets["sweep"], d)
        return d

    def run_copy(self, name: str = "run", src: str = "run") -> Path:
        d = self.inp / name
        shutil.copytree(self.assets[src], d)
        return d

    def log_lines(self) -> list[str]:
        return self.assets["log"].read_text(encoding="utf-8").splitlines()

    def log(self, lines: list[str], name: str = "log.csv") -> Path:
        return self.file(name, "\n".join(lines) + "\n")

    def obs_lines(self) -> list[str]:
        return self.assets["obslog"].read_text(encoding="utf-8").splitlines()


@dataclass
class Case:
    """One hostile invocation.

    ``argv`` may contain ``{in}`` (the input folder), ``{tmp}`` (the test folder) and
    ``{log}`` (a fresh copy of the valid log); ``setup`` makes more inputs; ``patch`` gets
    pytest's ``monkeypatch`` to simulate a failing machine (disk full, a solver giving up).
    """

    id: str
    argv: list[str]
    code: int
    words: list[str]
    setup: Callable[[Ctx], Any] | None = None
    patch: Callable[[Any], Any] | None = None
    slow: bool = False
    marks: list[Any] = field(default_factory=list)
    #: Always in the quick tier (not only every QUICK_EVERY-th case).
    quick: bool = False


OUT = "{tmp}/out"
RUN = ["run", "--quiet", "--duration", "1", "--out", OUT]
CASE1 = [*RUN, "--case", "case1"]


def _set(*kv: str) -> list[str]:
    return [a for x in kv for a in ("--set", x)]


CASES: list[Case] = []


def case(*args: Any, **kw: Any) -> None:
    CASES.append(Case(*args, **kw))


# ---- run: options ----------------------------------------------------------------------------
for bad, words in [("-5", ["load_kg = -5", "0 to 1385 kg"]), ("abc", ["--load", "'abc'"]),
                   ("nan", ["--load", "finite"]), ("inf", ["--load", "finite"]),
                   ("1e400", ["--load", "finite"]), ("1e300", ["load_kg = 1e+300"]),
                   ("", ["--load", "''"]), ("0x10", ["--load", "'0x10'"])]:
    case(f"run-load-{bad or 'empty'}", [*RUN, "--load", bad], 2, words)
case("run-case-unknown", [*RUN, "--case", "case9"], 2, ["case = 'case9'", "case1"])
case("run-case-empty", [*RUN, "--case", ""], 2, ["case = ''"])
case("run-load-and-case", [*RUN, "--load", "5", "--case", "case1"], 2, ["not allowed"])
case("run-neither-load-nor-case", RUN, 2, ["--load", "--case"])
for bad, words in [("0", ["duration_s = 0"]), ("-1", ["duration_s = -1"]),
                   ("1e9", ["duration_s = 1000000000.0", "3600"]),
                   ("nan", ["--duration", "finite"]), ("ten", ["--duration", "'ten'"])]:
    case(f"run-duration-{bad}", [*CASE1, "--duration", bad], 2, words)
for bad, words in [("0", ["sample_interval_s = 0"]), ("-0.1", ["sample_interval_s = -0.1"]),
                   ("2", ["sample_interval_s = 2"]), ("1e-9", ["1e-09", "expected at most"]),
                   ("1e-5", ["1e-05", "--force"]), ("inf", ["--sample-interval", "finite"])]:
    case(f"run-sample-interval-{bad}", [*CASE1, "--duration", "50", "--sample-interval", bad],
         2, words)
case("run-sample-interval-beyond-duration", [*CASE1, "--sample-interval", "0.9",
                                             "--duration", "0.5"], 2, ["≤ duration_s"])
case("run-sample-interval-tiny-forced", [*CASE1, "--sample-interval", "1e-9", "--force"], 2,
     ["memory", "available"])
case("run-start", [*CASE1, "--start", "hot"], 2, ["--start", "'hot'"])
case("run-profile", [*CASE1, "--profile", "wavy"], 2, ["--profile", "'wavy'"])
case("run-model", [*CASE1, "--model", "simulink"], 2, ["--model", "'simulink'"])
case("run-balance-nan", [*CASE1, "--balance-torque-error", "nan"], 2,
     ["--balance-torque-error", "finite"])
case("run-unknown-option", [*CASE1, "--speed", "3"], 2, ["unrecognized", "--speed"])
case("run-mujoco-duration-off-step", [*CASE1, "--model", "mujoco", "--duration", "1.0001"],
     2, ["duration_s = 1.0001", "time step"])
case("run-mujoco-interval-off-step", [*CASE1, "--model", "mujoco", "--sample-interval",
                                      "0.0001"], 2, ["sample_interval_s = 0.0001", "time step"])

# ---- run: --set --------------------------------------------------------------------------------
for kv, words in [
    ("rope.count", ["--set", "section.key=value"]),
    ("=5", ["--set", "section.key=value"]),
    ("rope.nope=1", ["rope.nope", "unknown parameter"]),
    ("nosection.x=1", ["nosection.x", "unknown parameter"]),
    ("rope=1", ["'rope'", "unknown parameter"]),
    ("cases=5", ["cases.NAME=KG"]),
    ("cases.=5", ["cases.NAME=KG"]),
    ("cases.a b=5", ["case name"]),
    ("cases.x=5000", ["cases.x = 5000", "1385 kg"]),
    ("cases.x=abc", ["cases.x = 'abc'"]),
    ("rope.count=2.5", ["rope.count = 2.5", "whole number"]),
    ("rope.count=1e10", ["rope.count = 10000000000.0", "plausible: 1 to 100"]),
    ("rope.count=" + "9" * 400, ["rope.count", "plausible"]),
    ("rope.count=true", ["rope.count = True", "plausible: 1 to 100"]),
    ("car.car_mass_kg=1e300", ["car.car_mass_kg = 1e+300", "plausible: 10 to 100000 kg"]),
    ("car.car_mass_kg=-1", ["car.car_mass_kg = -1", "> 0 kg"]),
    ("car.car_mass_kg=abc", ["car.car_mass_kg = 'abc'", "kg"]),
    ("environment.gravity_m_s2=1e200", ["environment.gravity_m_s2 = 1e+200", "30 m/s^2"]),
    ("environment.gravity_m_s2=0", ["environment.gravity_m_s2 = 0"]),
    ("rope.length_beyond_travel_m=1e-9", ["rope.length_beyond_travel_m = 1e-09", "0.1"]),
    ("rope.travel_m=0.5", ["rope.travel_m = 0.5", "plausible: 1 to 1000 m"]),
    ("rope.youngs_modulus_Pa=1e20", ["rope.youngs_modulus_Pa = 1e+20", "1e+12"]),
    ("rope.damping_per_stiffness_s=-1", ["rope.damping_per_stiffness_s = -1", "≥ 0"]),
    ("machine.sheave_radius_m=0", ["machine.sheave_radius_m = 0", "> 0 m"]),
    ("machine.support_stiffness_N_per_m=nan", ["machine.support_stiffness_N_per_m"]),
    ("machine.stator_inertia_kg_m2=0.0146", ["c2/J1", "1e+07 1/s"]),
    ("drive.speed_gain_N_m_s=1e10", ["Km/J2", "1e+07 1/s"]),
    ("drive.time_constant_s=1e-9", ["drive.time_constant_s = 1e-09"]),
    ("car.max_load_kg=-1", ["car.max_load_kg = -1"]),
    ("profile.jerk_max_m_s3=abc", ["profile.jerk_max_m_s3 = 'abc'", "m/s^3"]),
    ("profile.speed_max_m_s=100", ["profile.speed_max_m_s = 100", "25 m/s"]),
    ("profile.speed_max_m_s=0.5", ["speed_max_m_s = 0.5", "each trip ends before"]),
    ("profile.accel_max_m_s2=0", ["profile.accel_max_m_s2 = 0"]),
    ("traction.groove=x", ["traction.groove = 'x'"]),
    ("traction.friction_coefficient=1e9", ["traction.friction_coefficient = 1000000000.0"]),
]:
    case(f"run-set-{kv[:40]}", [*CASE1, *_set(kv)], 2, words)
case("run-set-twice-cases", [*CASE1, *_set("cases.x=1", "cases.x=2e9")], 2, ["cases.x"])

# ---- run: --params ---------------------------------------------------------------------------
PAR = [*CASE1, "--params"]
case("params-missing", [*PAR, "{in}/nope.toml"], 2, ["nope.toml", "cannot read"])
case("params-folder", [*PAR, "{in}"], 2, ["is a folder"])
case("params-empty", [*PAR, "{in}/m.toml"], 2, ["missing section [environment]"],
     setup=lambda c: c.file("m.toml", ""))
case("params-not-utf8", [*PAR, "{in}/m.toml"], 2, ["not UTF-8"],
     setup=lambda c: c.file("m.toml", thesis_params_text().encode().replace(
         b"# KONE", b"# K\xd6NE")))
case("params-binary", [*PAR, "{in}/m.toml"], 2, ["m.toml"],
     setup=lambda c: c.file("m.toml", bytes(range(256)) * 4))
case("params-huge", [*PAR, "{in}/m.toml"], 2, ["larger than"],
     setup=lambda c: c.file("m.toml", "#" * 2_000_000))
case("params-dev-zero", [*PAR, "/dev/zero"], 2, ["/dev/zero", "character device"])
case("params-not-toml", [*PAR, "{in}/m.toml"], 2, ["not valid TOML"],
     setup=lambda c: c.file("m.toml", "this is = = not toml"))
case("params-json", [*PAR, "{in}/m.toml"], 2, ["not valid TOML"],
     setup=lambda c: c.file("m.toml", json.dumps({"rope": {"count": 5}})))
case("params-deep-nesting", [*PAR, "{in}/m.toml"], 2, ["not valid TOML"],
     setup=lambda c: c.file("m.toml", "a = " + "[" * 100_000 + "]" * 100_000))
case("params-unknown-section", [*PAR, "{in}/m.toml"], 2, ["unknown section [motor]"],
     setup=lambda c: c.params("[drive]", "[motor]\nx = 1\n\n[drive]"))
case("params-unknown-key", [*PAR, "{in}/m.toml"], 2, ["unknown key rope.travel_ft"],
     setup=lambda c: c.params("travel_m = 49.7", "travel_m = 49.7\ntravel_ft = 163"))
case("params-missing-key", [*PAR, "{in}/m.toml"], 2, ["missing key rope.travel_m"],
     setup=lambda c: c.params("travel_m = 49.7", ""))
case("params-section-not-table", [*PAR, "{in}/m.toml"], 2, ["[environment] = 5", "table"],
     setup=lambda c: c.params("[environment]\ngravity_m_s2 = 9.81", "environment = 5"))
case("params-string-value", [*PAR, "{in}/m.toml"], 2, ["rope.youngs_modulus_Pa = '210e9'"],
     setup=lambda c: c.params("youngs_modulus_Pa = 210e9", 'youngs_modulus_Pa = "210e9"'))
case("params-bool-value", [*PAR, "{in}/m.toml"], 2, ["rope.count = True"],
     setup=lambda c: c.params("count = 5", "count = true"))
case("params-array-value", [*PAR, "{in}/m.toml"], 2, ["car.car_mass_kg = [1350.0]"],
     setup=lambda c: c.params("car_mass_kg = 1350.0", "car_mass_kg = [1350.0]"))
case("params-huge-int", [*PAR, "{in}/m.toml"], 2, ["car.car_mass_kg", "chars"],
     setup=lambda c: c.params("car_mass_kg = 1350.0", "car_mass_kg = " + "9" * 500))
case("params-inf", [*PAR, "{in}/m.toml"], 2, ["car.car_mass_kg = inf"],
     setup=lambda c: c.params("car_mass_kg = 1350.0", "car_mass_kg = inf"))
case("params-no-cases", [*PAR, "{in}/m.toml"], 2, ["[cases] must name"],
     setup=lambda c: c.params("case1 = 0.0\ncase2 = 320.0\ncase3 = 665.0", ""))
case("params-case-name-empty", [*PAR, "{in}/m.toml"], 2, ["case name"],
     setup=lambda c: c.params("case1 = 0.0", 'case1 = 0.0\n"" = 5.0'))
case("params-case-table", [*PAR, "{in}/m.toml"], 2, ["cases.case1"],
     setup=lambda c: c.params("case1 = 0.0", "case1 = {kg = 0.0}"))
case("params-case-overload", [*PAR, "{in}/m.toml"], 2, ["cases.case3 = 5000"],
     setup=lambda c: c.params("case3 = 665.0", "case3 = 5000.0"))
case("params-stiff-combination", [*PAR, "{in}/m.toml"], 2, ["c2/J1"],
     setup=lambda c: c.params("stator_inertia_kg_m2 = 175.0", "stator_inertia_kg_m2 = 0.01"))

# ---- run: --scenario (scenario files, docs/events.md) --------------------------------------
SC = "{in}/s.toml"
SC_OK = '[scenario]\ncase = "case1"\nduration_s = 1.0\n'
for sid, text, words in [
    ("empty", "", ["no [scenario]"]),
    ("not-toml", "[scenario\n", ["not valid TOML"]),
    ("unknown-section", SC_OK + "[wheels]\nx = 1\n", ["[wheels]", "unknown section"]),
    ("unknown-key", SC_OK.replace("case1\"", "case1\"\nspeed = 3"), ["scenario.speed",
                                                                         "unknown key"]),
    ("no-load", '[scenario]\nduration_s = 1.0\n', ["no load", "load_kg"]),
    ("two-loads", SC_OK + "load_kg = 5\n", ["both load_kg and case", "exactly one"]),
    ("no-duration", '[scenario]\ncase = "case1"\n', ["scenario.duration_s", "missing"]),
    ("duration-text", SC_OK.replace("1.0", '"1 s"'), ["scenario.duration_s", "finite number"]),
    ("duration-zero", SC_OK.replace("1.0", "0"), ["duration_s = 0"]),
    ("coupling", SC_OK + 'coupling = "glue"\n', ["scenario.coupling = 'glue'", "noslip"]),
    ("overload", '[scenario]\nload_fraction_of_rated = 1.5\nduration_s = 1.0\n',
     ["load_fraction_of_rated = 1.5", "1.25"]),
    ("load-beyond-125", '[scenario]\nload_kg = 1800\nduration_s = 1.0\n',
     ["load_kg = 1800", "1.25"]),
    ("set-list", SC_OK + '[set]\n"rope.count" = [1, 2]\n', ["rope.count", "[1, 2]"]),
    ("set-table-list", SC_OK + '[set]\n"rope.count" = [{a = 1}]\n', ["set.rope.count",
                                                                     "list of numbers"]),
    ("set-unknown", SC_OK + '[set]\n"rope.nope" = 1\n', ["rope.nope", "unknown parameter"]),
    ("trip-no-start", SC_OK + "[[trips]]\ndistance_m = -5\n", ["trips[0].start_s",
                                                                "missing"]),
    ("trip-negative-start", SC_OK + "[[trips]]\nstart_s = -1\ndistance_m = -5\n",
     ["trips[0].start_s = -1", "≥ 0"]),
    ("trip-both", SC_OK + "[[trips]]\nstart_s = 0\ndistance_m = -5\nfrom_floor = 1\n",
     ["trips[0]", "either distance_m"]),
    ("trip-beyond-travel", SC_OK + "[[trips]]\nstart_s = 0\ndistance_m = -80\n",
     ["rope.travel_m", "-80"]),
    ("trip-overlap", SC_OK + "[[trips]]\nstart_s = 0\ndistance_m = -5\n"
     "[[trips]]\nstart_s = 0.5\ndistance_m = 5\n", ["trips", "before trips[0] ends"]),
    ("trips-and-profile", SC_OK + 'profile = "static"\n[[trips]]\nstart_s = 0\n'
     "distance_m = -5\n", ["scenario.profile", "not with [[trips]]"]),
    ("event-no-kind", SC_OK + "[[events]]\ntime_s = 0.5\n", ["events[0].kind", "missing"]),
    ("event-time-nan", SC_OK + '[[events]]\ntime_s = nan\nkind = "brake"\n',
     ["events[0].time_s", "finite"]),
    ("machine-missing", SC_OK + 'machine = "nomachine.toml"\n', ["nomachine.toml",
                                                                  "cannot read"]),
]:
    # No --duration on the command line: it would override the file's.
    case(f"scenario-{sid}", ["run", "--quiet", "--out", OUT, "--scenario", SC], 2, words,
         setup=lambda c, text=text: c.file("s.toml", text))
case("scenario-missing-file", [*RUN, "--scenario", "{in}/none.toml"], 2,
     ["none.toml", "cannot read", "thesis_trips"])
case("scenario-folder", [*RUN, "--scenario", "{in}"], 2, ["is a folder"])
case("scenario-copy-exists", ["scenarios", "--copy", "{in}"], 2, ["--copy", "--overwrite"],
     setup=lambda c: c.file("x.txt", "mine"))

# ---- traction-tests ---------------------------------------------------------------------------
TT = ["traction-tests", "--quiet", "--out", OUT]
case("traction-params-missing", [*TT, "--params", "{in}/none.toml"], 2,
     ["none.toml", "cannot read"])
case("traction-model", [*TT, "--model", "simulink"], 2, ["--model", "'simulink'"])
case("traction-set-unknown", [*TT, "--set", "rope.nope=1"], 2, ["rope.nope",
                                                                "unknown parameter"])
case("traction-set-bad-mu", [*TT, "--set", "traction.friction_coefficient=-1"], 2,
     ["friction_coefficient"])
case("traction-out-exists", [*TT], 2, ["--out", "--overwrite"],
     setup=lambda c: (c.tmp / "out").mkdir() or (c.tmp / "out" / "x.txt").write_text("x"))

# ---- run: the output name ----------------------------------------------------------------------
OUTC = ["run", "--quiet", "--duration", "1", "--case", "case1", "--out"]
case("out-empty", [*OUTC, ""], 2, ["--out ''", "empty name"])
case("out-blank", [*OUTC, "  "], 2, ["empty name"])
case("out-dot", [*OUTC, "."], 2, ["--out '.'", "name of its own"])
case("out-dotdot", [*OUTC, "{in}/.."], 2, ["name of its own"])
case("out-root", [*OUTC, "/", "--overwrite"], 2, ["name of its own"])
case("out-is-file", [*OUTC, "{in}/f"], 2, ["exists and is not a folder"],
     setup=lambda c: c.file("f", "x"))
case("out-under-file", [*OUTC, "{in}/f/x"], 2, ["is a file, not a folder"],
     setup=lambda c: c.file("f", "x"))
case("out-deep-under-file", [*OUTC, "{in}/f/a/b/c"], 2, ["is a file, not a folder"],
     setup=lambda c: c.file("f", "x"))
case("out-proc", [*OUTC, "/proc/hoisttwin-x"], 4, ["/proc", "cannot create"])
case("out-sys", [*OUTC, "/sys/hoisttwin-x/y"], 4, ["cannot create"])
case("out-exists", [*OUTC, "{in}/run"], 2, ["exists and holds", "--overwrite"],
     setup=lambda c: c.run_copy())
case("out-exists-other-files", [*OUTC, "{in}/mine"], 2, ["exists and holds 1 file"],
     setup=lambda c: c.file("mine/notes.txt", "keep me"))
case("out-overwrite-subfolders", [*OUTC, "{in}", "--overwrite"], 2, ["sub-folder"],
     setup=lambda c: c.file("a/b.txt", "keep me"))
case("out-overwrite-cwd", [*OUTC, "{tmp}/cwd", "--overwrite"], 2, ["current folder"],
     setup=lambda c: (c.tmp / "cwd" / "x.txt").write_text("keep"))
case("out-overwrite-input-inside", [*OUTC, "{in}/old", "--overwrite", "--params",
                                    "{in}/old/timeseries.csv"], 2, ["is inside it"],
     setup=lambda c: c.file("old/timeseries.csv", thesis_params_text()))
case("out-nul", [*OUTC, "{in}/a\x00b"], 2, ["NUL"])
case("out-too-big-for-disk", [*CASE1], 4, ["needs about", "free"],
     patch=lambda mp: mp.setattr(os, "statvfs", lambda p: os.statvfs_result(
         (4096, 4096, 100, 1, 1, 100, 1, 1, 0, 255))))

# ---- run: failing machines (the simulation or the disk) ---------------------------------------


def _disk_full(mp: Any) -> None:
    import hoisttwin.plant.result as res

    def write_rows(fh: Any, *a: Any, **k: Any) -> None:
        fh.write("0.1,0.2\n")
        raise OSError(errno.ENOSPC, "No space left on device")
    mp.setattr(res, "write_rows", write_rows)


def _solver_gives_up(mp: Any) -> None:
    import hoisttwin.plant.analytic as an

    def odeint(f: Any, x: Any, tt: Any, **k: Any) -> Any:
        return np.tile(x, (len(tt), 1)), {"message": "Excess work done on this call."}
    mp.setattr(an, "odeint", odeint)


def _boom(mp: Any) -> None:
    import hoisttwin.plant.simulate as sim

    def simulate(*a: Any, **k: Any) -> Any:
        raise ZeroDivisionError("float division by zero")
    mp.setattr(sim, "simulate", simulate)


def _no_memory(mp: Any) -> None:
    import hoisttwin.plant.simulate as sim

    def simulate(*a: Any, **k: Any) -> Any:
        raise MemoryError()
    mp.setattr(sim, "simulate", simulate)


def _interrupt_while_saving(mp: Any) -> None:
    from hoisttwin.plant.result import RunResult
    save = RunResult.save

    def interrupted(self: Any, out_dir: Any) -> Any:
        save(self, out_dir)  # the CSV and the summary are complete in the stage, then: ^C
        raise KeyboardInterrupt
    mp.setattr(RunResult, "save", interrupted)


case("run-disk-full", CASE1, 4, ["no space left", "disk full"], patch=_disk_full)
case("run-solver-gives-up", CASE1, 3, ["analytic solver failed", "Excess work done",
                                       "most likely cause"], patch=_solver_gives_up)
case("run-unexpected-error", CASE1, 70, ["internal error", "ZeroDivisionError",
                                         "--debug"], patch=_boom)
case("run-out-of-memory", CASE1, 4, ["out of memory"], patch=_no_memory)
case("run-interrupted-while-saving", CASE1, 130, ["interrupted", "nothing written"],
     patch=_interrupt_while_saving)
def _tiny_work_budget(mp: Any) -> None:
    import hoisttwin.plant.health as health

    # A machine too stiff for the tolerances makes LSODA take millions of steps; which one
    # does depends on the solver's details, so the budget is made small instead.
    mp.setattr(health, "WORK_PER_SIMULATED_S", 1)


case("run-analytic-work-budget", [*CASE1, "--duration", "3"], 3,
     ["gave up", "right-hand-side evaluations", "fastest mode"], patch=_tiny_work_budget)
case("run-analytic-car-leaves-shaft", [*CASE1, "--duration", "8", "--balance-torque-error",
                                       "2e4", *_set("drive.speed_gain_N_m_s=10")], 3,
     ["car", "shaft"])
case("run-analytic-balance-error-absurd", [*CASE1, "--balance-torque-error", "1e300"], 3,
     ["analytic solver failed", "most likely cause"])
case("run-mujoco-car-leaves-shaft", [*CASE1, "--model", "mujoco", "--duration", "8",
                                     "--balance-torque-error", "2e4",
                                     *_set("drive.speed_gain_N_m_s=10")], 3, ["car", "shaft"])
case("run-mujoco-support-too-stiff", [*CASE1, "--model", "mujoco", *_set(
    "machine.support_stiffness_N_per_m=1e13")], 3,
     ["MuJoCo", "diverged", "support is too stiff for the time step"])
case("run-mujoco-ropes-too-stiff", [*CASE1, "--model", "mujoco", *_set(
    "rope.youngs_modulus_Pa=1e12", "rope.length_beyond_travel_m=0.1", "rope.count=100",
    "rope.radius_m=0.05")], 3, ["ropes are too stiff for the time step"])
case("run-mujoco-rotation-too-stiff", [*CASE1, "--model", "mujoco", "--duration", "2.5",
                                       *_set("machine.support_rotational_stiffness_N_m_per_rad"
                                             "=1e12")], 3, ["rotational support"])
case("run-mujoco-speed-loop", [*CASE1, "--model", "mujoco", *_set(
    "drive.speed_gain_N_m_s=1e8")], 2, ["timestep_s", "speed loop"])

# ---- crosscheck, cases, params, replicate, the parser ----------------------------------------
XC = ["crosscheck", "--quiet", "--duration", "1"]
case("crosscheck-no-case", XC, 2, ["--load", "--case"])
case("crosscheck-bad-load", [*XC, "--load", "-1"], 2, ["load_kg = -1"])
case("crosscheck-tiny-interval", [*XC, "--case", "case1", "--sample-interval", "1e-7"], 2,
     ["expected at most"])
case("crosscheck-params-not-utf8", [*XC, "--case", "case1", "--params", "{in}/m.toml"], 2,
     ["not UTF-8"], setup=lambda c: c.file("m.toml", b"\xff\xfe\x00x = 1"))
case("cases-params-not-utf8", ["cases", "--params", "{in}/m.toml"], 2, ["not UTF-8"],
     setup=lambda c: c.file("m.toml", b"\xff\xfe\x00x = 1"))
case("cases-params-missing", ["cases", "--params", "{in}/x.toml"], 2, ["cannot read"])
case("cases-params-bad-value", ["cases", "--params", "{in}/m.toml"], 2, ["rope.count = -5"],
     setup=lambda c: c.params("count = 5", "count = -5"))
case("params-extra-argument", ["params", "extra"], 2, ["unrecognized"])
case("replicate-out-empty", ["replicate", "--quiet", "--out", ""], 2, ["empty name"])
case("replicate-out-exists", ["replicate", "--quiet", "--out", "{in}/r"], 2,
     ["exists and holds"], setup=lambda c: c.file("r/replication.md", "old"))
case("replicate-out-under-file", ["replicate", "--quiet", "--out", "{in}/f/r"], 2,
     ["is a file"], setup=lambda c: c.file("f", "x"))
case("no-command", [], 2, ["command"])
case("unknown-command", ["simulate"], 2, ["invalid choice", "'simulate'"])
case("unknown-global-option", ["--verbose", "params"], 2, ["unrecognized", "--verbose"])

# ---- report and render: run folders that are not what they claim ----------------------------


def _csv(d: Path) -> tuple[list[str], np.ndarray]:
    with open(d / "timeseries.csv", encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    return header, np.loadtxt(d / "timeseries.csv", delimiter=",", skiprows=1, ndmin=2)


def _write_csv(d: Path, header: list[str], data: np.ndarray) -> None:
    with open(d / "timeseries.csv", "w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(header) + "\n")
        np.savetxt(fh, data, delimiter=",", fmt="%.10g")


def _summary(d: Path) -> dict[str, Any]:
    return json.loads((d / "summary.json").read_text(encoding="utf-8"))


def _write_summary(d: Path, s: Any) -> None:
    (d / "summary.json").write_text(json.dumps(s), encoding="utf-8")


def _legacy(d: Path) -> None:
    """Remove the hash and shape (a folder of an earlier version): the other checks remain."""
    s = _summary(d)
    s["files"] = {"timeseries": "timeseries.csv"}
    _write_summary(d, s)


def _corrupt(edit: Callable[[Path], Any], legacy: bool = True) -> Callable[[Ctx], Any]:
    def setup(c: Ctx) -> None:
        d = c.run_copy()
        if legacy:
            _legacy(d)
        edit(d)
    return setup


def _edit_csv(fn: Callable[[list[str], np.ndarray], tuple[list[str], np.ndarray]]
              ) -> Callable[[Path], None]:
    def edit(d: Path) -> None:
        h, x = _csv(d)
        _write_csv(d, *fn(h, x.copy()))
    return edit


def _nan(h: list[str], x: np.ndarray) -> tuple[list[str], np.ndarray]:
    x[7, 3] = np.nan
    return h, x


def _inf(h: list[str], x: np.ndarray) -> tuple[list[str], np.ndarray]:
    x[9, h.index("rope_tension_car_N")] = np.inf
    return h, x


def _shuffle(h: list[str], x: np.ndarray) -> tuple[list[str], np.ndarray]:
    return h, x[np.random.default_rng(1).permutation(len(x))]


def _drop_col(h: list[str], x: np.ndarray) -> tuple[list[str], np.ndarray]:
    k = h.index("rope_tension_cw_N")
    return h[:k] + h[k + 1:], np.delete(x, k, axis=1)


def _cut(h: list[str], x: np.ndarray) -> tuple[list[str], np.ndarray]:
    return h, x[:-10]


def _shift_time(h: list[str], x: np.ndarray) -> tuple[list[str], np.ndarray]:
    x[:, 0] += 0.5
    return h, x


def _duplicate_time(h: list[str], x: np.ndarray) -> tuple[list[str], np.ndarray]:
    x[5, 0] = x[4, 0]
    return h, x


def _foreign_setup(src: str) -> Callable[[Ctx], Any]:
    def setup(c: Ctx) -> None:
        d = c.run_copy()
        _legacy(d)
        shutil.copyfile(c.assets[src] / "timeseries.csv", d / "timeseries.csv")
    return setup


def _summary_edit(fn: Callable[[dict[str, Any]], Any]) -> Callable[[Path], None]:
    def edit(d: Path) -> None:
        s = _summary(d)
        fn(s)  # edits in place
        _write_summary(d, s)
    return edit


RUN_FOLDER_CASES: list[tuple[str, Callable[[Ctx], Any] | None, str, list[str]]] = [
    ("missing", None, "{in}/nope", ["does not exist"]),
    ("is-a-file", lambda c: c.file("run", "x"), "{in}/run", ["is not a folder"]),
    ("no-csv", _corrupt(lambda d: (d / "timeseries.csv").unlink()), "{in}/run",
     ["missing timeseries.csv"]),
    ("no-summary", _corrupt(lambda d: (d / "summary.json").unlink()), "{in}/run",
     ["missing summary.json"]),
    ("empty-csv", _corrupt(lambda d: (d / "timeseries.csv").write_text("")), "{in}/run",
     ["timeseries.csv is empty"]),
    ("header-only", _corrupt(lambda d: (d / "timeseries.csv").write_text(
        (d / "timeseries.csv").read_text().splitlines()[0] + "\n")), "{in}/run",
     ["no rows"]),
    ("changed-csv", _corrupt(_edit_csv(_nan), legacy=False), "{in}/run",
     ["does not belong to summary.json", "SHA-256"]),
    ("shuffled-hashed", _corrupt(_edit_csv(_shuffle), legacy=False), "{in}/run",
     ["does not belong"]),
    ("nan", _corrupt(_edit_csv(_nan)), "{in}/run", ["row 8", "nan", "finite"]),
    ("inf", _corrupt(_edit_csv(_inf)), "{in}/run", ["rope_tension_car_N", "inf"]),
    ("shuffled", _corrupt(_edit_csv(_shuffle)), "{in}/run", ["strictly increasing"]),
    ("duplicate-time", _corrupt(_edit_csv(_duplicate_time)), "{in}/run",
     ["strictly increasing"]),
    ("missing-column", _corrupt(_edit_csv(_drop_col)), "{in}/run",
     ["lacks the column 'rope_tension_cw_N'"]),
    ("cut-short", _corrupt(_edit_csv(_cut)), "{in}/run", ["591 rows", "expected 601"]),
    ("shifted-time", _corrupt(_edit_csv(_shift_time)), "{in}/run", ["row 1", "time_s = 0.5"]),
    ("foreign-static", _foreign_setup("static"), "{in}/run", ["reference of summary.json"]),
    ("foreign-short", _foreign_setup("short"), "{in}/run", ["401 rows", "expected 601"]),
    ("ragged-row", _corrupt(lambda d: (d / "timeseries.csv").write_text(
        (d / "timeseries.csv").read_text() + "1,2,3\n")), "{in}/run", ["timeseries.csv"]),
    ("csv-not-utf8", _corrupt(lambda d: (d / "timeseries.csv").write_bytes(
        b"time_s,\xff\xfe\n1,2\n")), "{in}/run", ["not UTF-8"]),
    ("csv-text-value", _corrupt(lambda d: (d / "timeseries.csv").write_text(
        (d / "timeseries.csv").read_text().replace("\n0.01,", "\nabc,", 1))), "{in}/run",
     ["timeseries.csv", "abc"]),
    ("csv-far-too-big", _corrupt(lambda d: (d / "timeseries.csv").write_text(
        (d / "timeseries.csv").read_text() + "#" * 3_000_000)), "{in}/run", ["far more"]),
    ("summary-list", _corrupt(lambda d: _write_summary(d, [1, 2])), "{in}/run",
     ["holds a list"]),
    ("summary-string", _corrupt(lambda d: _write_summary(d, "run")), "{in}/run",
     ["holds a str"]),
    ("summary-not-json", _corrupt(lambda d: (d / "summary.json").write_text("{nope")),
     "{in}/run", ["not valid JSON"]),
    ("summary-not-utf8", _corrupt(lambda d: (d / "summary.json").write_bytes(b"{\"\xff\":1}")),
     "{in}/run", ["summary.json is not UTF-8"]),
    ("summary-deep", _corrupt(lambda d: (d / "summary.json").write_text(
        "[" * 100_000 + "]" * 100_000)), "{in}/run", ["summary.json"]),
    ("summary-no-scenario", _corrupt(_summary_edit(lambda s: s.pop("scenario"))), "{in}/run",
     ["no object 'scenario'"]),
    ("summary-scenario-list", _corrupt(_summary_edit(
        lambda s: s.__setitem__("scenario", []))), "{in}/run", ["no object 'scenario'"]),
    ("summary-no-duration", _corrupt(_summary_edit(lambda s: s["scenario"].pop("duration_s"))),
     "{in}/run", ["no 'duration_s'"]),
    ("summary-duration-text", _corrupt(_summary_edit(
        lambda s: s["scenario"].__setitem__("duration_s", "3"))), "{in}/run",
     ["duration_s = '3'"]),
    ("summary-bad-parameter", _corrupt(_summary_edit(
        lambda s: s["parameters"]["rope"].__setitem__("count", 1e10))), "{in}/run",
     ["rope.count = 10000000000.0"]),
    ("summary-parameters-list", _corrupt(_summary_edit(
        lambda s: s.__setitem__("parameters", [1]))), "{in}/run", ["'parameters'"]),
    ("summary-case-number", _corrupt(_summary_edit(
        lambda s: s["scenario"].__setitem__("case", 5))), "{in}/run", ["case = 5"]),
    ("summary-columns-list", _corrupt(_summary_edit(
        lambda s: s.__setitem__("columns", [1]))), "{in}/run", ["'columns'"]),
    ("summary-files-list", _corrupt(_summary_edit(
        lambda s: s.__setitem__("files", [1]))), "{in}/run", ["'files' is not an object"]),
    ("summary-shape-wrong", _corrupt(_summary_edit(lambda s: s["files"].__setitem__(
        "timeseries_shape", [5, 32]))), "{in}/run", ["recorded 5 × 32"]),
    ("summary-hash-garbage", _corrupt(_summary_edit(lambda s: s["files"].__setitem__(
        "timeseries_sha256", "abc"))), "{in}/run", ["SHA-256 hex digest"]),
    ("summary-samples-absurd", _corrupt(_summary_edit(
        lambda s: s["scenario"].__setitem__("sample_interval_s", 1e-9))), "{in}/run",
     ["samples", "at most"]),
]
for rid, setup, path, words in RUN_FOLDER_CASES:
    case(f"report-run-{rid}", ["report", "--quiet", "--no-static", path, "--out", OUT], 2,
         words, setup=setup)
    case(f"render-run-{rid}", ["render", "--quiet", "--run", path, "--out", "{tmp}/v.mp4"], 2,
         words, setup=setup)

# ---- report: options and outputs ---------------------------------------------------------------
REP = ["report", "--quiet", "--no-static", "{in}/run", "--out"]
case("report-friction-1e9", [*REP, OUT, "--friction-coefficient", "1e9"], 2,
     ["--friction-coefficient 1e+09", "0 to 2"], setup=lambda c: c.run_copy())
case("report-wrap-angle-huge", [*REP, OUT, "--wrap-angle", "1e6"], 2, ["--wrap-angle"],
     setup=lambda c: c.run_copy())
case("report-friction-factor-huge", [*REP, OUT, "--friction-factor", "1e6"], 2,
     ["--friction-factor"], setup=lambda c: c.run_copy())
case("report-out-is-input", [*REP, "{in}/run", "--overwrite"], 2, ["is inside it"],
     setup=lambda c: c.run_copy())
case("report-out-is-parent-of-input", [*REP, "{in}", "--overwrite"], 2, ["is inside it"],
     setup=lambda c: c.run_copy())
case("report-out-exists", [*REP, "{in}/old"], 2, ["exists and holds"],
     setup=lambda c: (c.run_copy(), c.file("old/report.html", "old")))
case("report-static-not-static", ["report", "--quiet", "{in}/run", "--static", "{in}/run",
                                  "--out", OUT], 2, ["--static", "'static' profile"],
     setup=lambda c: c.run_copy())


def _report_fails_halfway(mp: Any) -> None:
    import hoisttwin.viz.report as rep

    def build_report(results: Any, out_dir: Any, *a: Any, **k: Any) -> Any:
        (Path(out_dir) / "fig01.png").write_bytes(b"\x89PNG half")  # a figure, then a failure
        raise OSError(errno.EIO, "Input/output error", str(Path(out_dir) / "report.html"))
    mp.setattr(rep, "build_report", build_report)


case("report-fails-halfway", [*REP, OUT], 4, ["Input/output error"],
     setup=lambda c: c.run_copy(), patch=_report_fails_halfway)

# ---- mjcf: the self-standing model file ----------------------------------------------------------
MJ = ["mjcf", "--case", "case1", "--out"]
case("mjcf-load-negative", ["mjcf", "--load", "-5", "--out", "{tmp}/m.xml"], 2,
     ["load_kg = -5", "kg"])
case("mjcf-case-unknown", ["mjcf", "--case", "case9", "--out", "{tmp}/m.xml"], 2,
     ["case = 'case9'"])
case("mjcf-not-xml", [*MJ, "{tmp}/m.txt"], 2, ["--out", ".xml"])
case("mjcf-out-exists", [*MJ, "{in}/m.xml"], 2, ["exists", "--overwrite"],
     setup=lambda c: c.file("m.xml", "<mujoco/>"))
case("mjcf-out-folder", [*MJ, "{in}/m.xml"], 2, ["m.xml", "folder"],
     setup=lambda c: c.file("m.xml/a", "x"))
case("mjcf-out-under-file", [*MJ, "{in}/f/m.xml"], 2, ["is a file"],
     setup=lambda c: c.file("f", "x"))
case("mjcf-out-proc", [*MJ, "/proc/hoisttwin-x/m.xml"], 4, ["cannot create"])
case("mjcf-segments-zero", [*MJ, "{tmp}/m.xml", "--rope", "segments", "--rope-segments", "0"],
     2, ["--rope-segments"])
case("mjcf-set-unknown", [*MJ, "{tmp}/m.xml", "--set", "rope.nope=1"], 2,
     ["rope.nope", "unknown parameter"])

# ---- view: the browser viewer (refused before it serves anything) -------------------------------
VW = ["view", "--no-browser", "--stop-after", "1"]
case("view-host-any", [*VW, "--case", "case1", "--host", "0.0.0.0"], 2,
     ["--host '0.0.0.0'", "loopback"])
case("view-host-lan", [*VW, "{in}/run", "--host", "192.168.1.2"], 2, ["--host", "loopback"],
     setup=lambda c: c.run_copy())
case("view-nothing", VW, 2, ["RUN_DIR", "--load"])
case("view-run-and-load", [*VW, "{in}/run", "--load", "5"], 2, ["RUN_DIR and --load"],
     setup=lambda c: c.run_copy())
case("view-run-missing", [*VW, "{in}/nothing"], 2, ["does not exist"])
case("view-run-no-csv", [*VW, "{in}/run"], 2, ["missing timeseries.csv"],
     setup=lambda c: (c.run_copy() / "timeseries.csv").unlink())
case("view-port-huge", [*VW, "--case", "case1", "--port", "70000"], 2, ["--port", "65535"])
case("view-port-text", [*VW, "--case", "case1", "--port", "eighty"], 2, ["--port", "integer"])
case("view-stop-after-zero", ["view", "--no-browser", "--case", "case1", "--stop-after", "0"],
     2, ["--stop-after", "> 0 s"])
case("view-load-negative", [*VW, "--load", "-5"], 2, ["load_kg = -5", "kg"])

# ---- render: options and outputs ---------------------------------------------------------------
RND = ["render", "--quiet", "--case", "case1", "--duration", "1", "--out"]
case("render-not-mp4", [*RND, "{tmp}/x.avi"], 2, ["--out", ".mp4"])
case("render-out-folder", [*RND, "{in}/x.mp4"], 2, ["x.mp4", "folder"],
     setup=lambda c: c.file("x.mp4/a", "x"))
case("render-out-exists", [*RND, "{in}/x.mp4"], 2, ["exists", "--overwrite"],
     setup=lambda c: c.file("x.mp4", "old video"))
case("render-still-exists", [*RND, "{in}/x.mp4", "--stills", "2"], 2, ["x_still_7.png"],
     setup=lambda c: c.file("x_still_7.png", "old still"))
case("render-out-is-params", [*RND, "{in}/x.mp4", "--overwrite", "--params", "{in}/x.mp4"],
     2, ["would replace the input"], setup=lambda c: c.params(name="x.mp4"))
case("render-out-under-file", [*RND, "{in}/f/x.mp4"], 2, ["is a file"],
     setup=lambda c: c.file("f", "x"))
case("render-size", [*RND, "{tmp}/x.mp4", "--size", "641x360"], 2, ["size", "even"])
case("render-size-text", [*RND, "{tmp}/x.mp4", "--size", "big"], 2, ["WIDTHxHEIGHT"])
case("render-size-huge", [*RND, "{tmp}/x.mp4", "--size", "100000x100000"], 2, ["size"])
case("render-fps-0", [*RND, "{tmp}/x.mp4", "--fps", "0"], 2, ["fps"])
case("render-fps-huge", [*RND, "{tmp}/x.mp4", "--fps", "1e9"], 2, ["fps"])
case("render-stills-negative", [*RND, "{tmp}/x.mp4", "--stills", "-1"], 2, ["stills"])
case("render-stills-huge", [*RND, "{tmp}/x.mp4", "--stills", "1000000"], 2, ["stills"])
case("render-stills-text", [*RND, "{tmp}/x.mp4", "--stills", "two"], 2, ["--stills"])
case("render-exaggerate-negative", [*RND, "{tmp}/x.mp4", "--exaggerate", "-3"], 2,
     ["exaggerate"])
case("render-exaggerate-huge", [*RND, "{tmp}/x.mp4", "--exaggerate", "1e300"], 2,
     ["--exaggerate", "at most"])
case("render-start-negative", [*RND, "{tmp}/x.mp4", "--start-time", "-1"], 2,
     ["--start-time"])
case("render-duration-zero", [*RND, "{tmp}/x.mp4", "--duration", "0"], 2, ["--duration"])
case("render-duration-huge", [*RND, "{tmp}/x.mp4", "--duration", "1e9"], 2,
     ["duration_s"])
case("render-load-and-run", ["render", "--load", "5", "--run", "{in}/run", "--out",
                             "{tmp}/x.mp4"], 2, ["not allowed"])
case("render-bad-set", [*RND, "{tmp}/x.mp4", *_set("rope.count=0")], 2, ["rope.count = 0"])

# ---- compare -----------------------------------------------------------------------------------
CMP = ["--quiet", "--load", "320", "--duration", "30", "--out", OUT]


def _log_edit(fn: Callable[[list[str]], list[str]], name: str = "log.csv"
              ) -> Callable[[Ctx], Any]:
    return lambda c: c.log(fn(c.log_lines()), name)


def _data_start(lines: list[str]) -> int:
    return next(i for i, L in enumerate(lines) if L.startswith("time_s")) + 1


def _negate(cols: tuple[int, ...] | None = None) -> Callable[[list[str]], list[str]]:
    def fn(lines: list[str]) -> list[str]:
        k = _data_start(lines)
        out = lines[:k]
        for L in lines[k:]:
            f = L.split(",")
            for j in (cols or range(1, len(f))):
                f[j] = repr(-float(f[j]))
            out.append(",".join(f))
        return out
    return fn


def _swap(a: int, b: int) -> Callable[[list[str]], list[str]]:
    def fn(lines: list[str]) -> list[str]:
        k = _data_start(lines)
        out = lines[:k]
        for L in lines[k:]:
            f = L.split(",")
            f[a], f[b] = f[b], f[a]
            out.append(",".join(f))
        return out
    return fn


def _replace_row(k: int, text: str) -> Callable[[list[str]], list[str]]:
    def fn(lines: list[str]) -> list[str]:
        i = _data_start(lines) + k
        return lines[:i] + [text] + lines[i + 1:]
    return fn


def _field(k: int, j: int, value: str) -> Callable[[list[str]], list[str]]:
    def fn(lines: list[str]) -> list[str]:
        i = _data_start(lines) + k
        f = lines[i].split(",")
        f[j] = value
        return lines[:i] + [",".join(f)] + lines[i + 1:]
    return fn


def _scale_time(factor: float) -> Callable[[list[str]], list[str]]:
    def fn(lines: list[str]) -> list[str]:
        k = _data_start(lines)
        return lines[:k] + [",".join([repr(float(L.split(",")[0]) * factor),
                                      *L.split(",")[1:]]) for L in lines[k:]]
    return fn


LOG = "{in}/log.csv"
CM = "compare"
copy_log = _log_edit(lambda L: L)
case("compare-sign-flipped", [CM, LOG, *CMP], 2, ["anti-correlated", "opposite sign"],
     setup=_log_edit(_negate()))
case("compare-rotor-speed-flipped", [CM, LOG, *CMP], 2, ["'rotor_speed_rad_s'",
                                                     "anti-correlated"],
     setup=_log_edit(_negate((2,))))
case("compare-car-speed-flipped", [CM, LOG, *CMP], 2, ["'car_speed_m_s'", "anti-correlated"],
     setup=_log_edit(_negate((4,))))
case("compare-position-speed-swapped", [CM, LOG, *CMP], 2, ["log.csv"],
     setup=_log_edit(_swap(1, 2)))
case("compare-median-order-huge", [CM, LOG, *CMP, "--median-order", "100000000"], 2,
     ["--median-order 100000000", "longer than the log"], setup=copy_log)
case("compare-median-order-edges", [CM, LOG, *CMP, "--median-order", "1000"], 2,
     ["--median-order 1000", "cover the whole window"], setup=copy_log)
case("compare-median-order-zero", [CM, LOG, *CMP, "--median-order", "0"], 2, ["≥ 1"],
     setup=copy_log)
case("compare-median-order-text", [CM, LOG, *CMP, "--median-order", "1e3"], 2, ["≥ 1"],
     setup=copy_log)
case("compare-log-not-utf8", [CM, LOG, *CMP], 2, ["not a UTF-8 text file"],
     setup=lambda c: c.file("log.csv", b"time_s,rotor_speed_rad_s\n\xff\xfe,1\n"))
case("compare-log-missing", ["compare", "{in}/nope.csv", *CMP], 2, ["nope.csv: cannot read"])
case("compare-log-folder", ["compare", "{in}", *CMP], 2, ["is a folder"])
case("compare-log-device", ["compare", "/dev/zero", *CMP], 2, ["character device"])
case("compare-log-empty", [CM, LOG, *CMP], 2, ["no header row"],
     setup=lambda c: c.file("log.csv", ""))
case("compare-log-comments-only", [CM, LOG, *CMP], 2, ["no header row"],
     setup=lambda c: c.file("log.csv", "# nothing\n# here\n"))
case("compare-log-header-only", [CM, LOG, *CMP], 2, ["no data rows"],
     setup=lambda c: c.file("log.csv", "time_s,rotor_speed_rad_s\n"))
case("compare-log-semicolons", [CM, LOG, *CMP], 2, ["semicolons"],
     setup=_log_edit(lambda L: [x.replace(",", ";") for x in L]))
case("compare-log-unknown-column", [CM, LOG, *CMP], 2, ["unknown column 'rotor_speed'"],
     setup=_log_edit(lambda L: [x.replace("rotor_speed_rad_s", "rotor_speed") for x in L]))
case("compare-log-no-time", [CM, LOG, *CMP], 2, ["unknown column 'time_x'",
                                                  "did you mean 'time_s'"],
     setup=_log_edit(lambda L: [x.replace("time_s", "time_x") for x in L]))
case("compare-log-text-value", [CM, LOG, *CMP], 2, ["'abc' is not a number"],
     setup=_log_edit(_field(50, 1, "abc")))
case("compare-log-nan-value", [CM, LOG, *CMP], 2, ["'nan' is not finite"],
     setup=_log_edit(_field(60, 2, "nan")))
case("compare-log-short-row", [CM, LOG, *CMP], 2, ["2 values: expected 5"],
     setup=_log_edit(_replace_row(70, "0.35,1")))
case("compare-log-time-backwards", [CM, LOG, *CMP], 2, ["strictly increasing"],
     setup=_log_edit(_field(80, 0, "0.1")))
case("compare-log-time-in-ms", [CM, LOG, *CMP], 2, ["looks like milliseconds"],
     setup=_log_edit(_scale_time(1000.0)))
case("compare-log-gap", [CM, LOG, *CMP], 2, ["gap of"],
     setup=_log_edit(lambda L: L[:_data_start(L) + 100] + L[_data_start(L) + 400:]))
case("compare-log-too-short", [CM, LOG, *CMP], 2, ["at least 200"],
     setup=_log_edit(lambda L: L[:_data_start(L) + 50]))
case("compare-log-in-mm", [CM, LOG, *CMP], 2, ["looks like millimetres"],
     setup=_log_edit(lambda L: L[:_data_start(L)] + [
         ",".join(f if j != 3 else repr(1e3 * float(f)) for j, f in enumerate(x.split(",")))
         for x in L[_data_start(L):]]))
case("compare-log-twice", [CM, LOG, LOG, *CMP], 2, ["given twice"], setup=copy_log)
case("compare-map-bad", [CM, LOG, *CMP, "--map", "time_s=tme_s"], 2, ["did you mean 'time_s'"],
     setup=copy_log)
case("compare-map-unused", [CM, LOG, *CMP, "--map", "t=time_s"], 2, ["no file has a column 't'"],
     setup=copy_log)
case("compare-scale-zero", [CM, LOG, *CMP, "--scale", "car_position_m=0"], 2, ["non-zero"],
     setup=copy_log)
case("compare-scale-text", [CM, LOG, *CMP, "--scale", "car_position_m=abc"], 2,
     ["a number after '='"], setup=copy_log)
case("compare-align-text", [CM, LOG, *CMP, "--align", "soon"], 2, ["--align 'soon'"],
     setup=copy_log)
case("compare-align-inf", [CM, LOG, *CMP, "--align", "inf"], 2, ["--align"], setup=copy_log)
case("compare-align-far", [CM, LOG, *CMP, "--align", "1000"], 2, ["log.csv"], setup=copy_log)
case("compare-params-not-utf8", [CM, LOG, *CMP, "--params", "{in}/m.toml"], 2, ["not UTF-8"],
     setup=lambda c: (copy_log(c), c.file("m.toml", b"\xff\xfe\x00")))
case("compare-out-exists", ["compare", LOG, "--quiet", "--load", "320", "--out", "{in}/old"],
     2, ["exists and holds"],
     setup=lambda c: (copy_log(c), c.file("old/metrics.csv", "old")))
case("compare-log-inside-out", ["compare", "{in}/old/comparison.csv", "--quiet", "--load",
                                "320", "--out", "{in}/old", "--overwrite"], 2, ["is inside it"],
     setup=lambda c: c.log(c.log_lines(), "old/comparison.csv"))
case("compare-out-under-file", ["compare", LOG, "--quiet", "--load", "320", "--out", "{in}/f/o"], 2,
     ["is a file"], setup=lambda c: (copy_log(c), c.file("f", "x")))
case("compare-bad-load", ["compare", LOG, "--quiet", "--load", "1e9", "--out", OUT], 2,
     ["load_kg = 1000000000.0"], setup=copy_log)


# ---- every file input: a regular file of bounded size (never a FIFO, a device, a folder) -----
# A FIFO opened for reading blocks until a writer comes: each of these used to hang (or, for
# the time series, to be called "missing"). The case runner fails a case after 120 s.
FIFO = ["named pipe (FIFO)"]


def _fifo_in_run(name: str) -> Callable[[Ctx], None]:
    def setup(c: Ctx) -> None:
        d = c.run_copy()
        (d / name).unlink()
        os.mkfifo(d / name)
    return setup


def _scenario_with_machine(c: Ctx) -> None:
    c.fifo("m.toml")
    c.file("s.toml", '[scenario]\nmachine = "m.toml"\nload_kg = 0.0\nduration_s = 1.0\n')


SWS = ["sweep", "--quiet", "--no-figures", "--duration", "1"]
SW = [*SWS, "--workers", "1"]
for cid, argv, words, setup in [
    ("run-scenario-fifo", [*RUN, "--scenario", "{in}/s.toml"], ["s.toml", *FIFO],
     lambda c: c.fifo("s.toml")),
    ("run-params-fifo", [*CASE1, "--params", "{in}/m.toml"], ["params file", *FIFO],
     lambda c: c.fifo("m.toml")),
    ("run-scenario-machine-fifo", [*RUN, "--scenario", "{in}/s.toml"], ["m.toml", *FIFO],
     _scenario_with_machine),
    ("run-params-dev-null", [*CASE1, "--params", "/dev/null"], ["/dev/null",
                                                                "character device"], None),
    ("cases-params-fifo", ["cases", "--params", "{in}/m.toml"], ["m.toml", *FIFO],
     lambda c: c.fifo("m.toml")),
    ("traction-params-fifo", [*TT, "--params", "{in}/m.toml"], ["m.toml", *FIFO],
     lambda c: c.fifo("m.toml")),
    ("modes-params-fifo", ["modes", "--quiet", "--case", "case1", "--params", "{in}/m.toml",
                           "--out", OUT], ["m.toml", *FIFO], lambda c: c.fifo("m.toml")),
    ("compare-log-fifo", ["compare", "{in}/log.csv", *CMP], ["log.csv", *FIFO],
     lambda c: c.fifo("log.csv")),
    ("report-summary-fifo", [*REP, OUT], ["summary.json", *FIFO], _fifo_in_run("summary.json")),
    ("report-csv-fifo", [*REP, OUT], ["timeseries.csv", *FIFO],
     _fifo_in_run("timeseries.csv")),
    ("render-run-csv-fifo", ["render", "--quiet", "--run", "{in}/run", "--out",
                             "{tmp}/v.mp4"], ["timeseries.csv", *FIFO],
     _fifo_in_run("timeseries.csv")),
    ("sweep-params-fifo", [*SW, "--loads", "0", "--params", "{in}/m.toml", "--out", OUT],
     ["m.toml", *FIFO], lambda c: c.fifo("m.toml")),
    ("sweep-scheduler-fifo", [*SWS, "--loads", "0", "--scheduler", "{in}/s.json", "--out", OUT],
     ["--scheduler", *FIFO], lambda c: c.fifo("s.json")),
    ("report-partition-fifo", [*REP[:-2], "{in}/sw/dataset/case=c0000", "--out", OUT],
     ["part-0.parquet", *FIFO],
     lambda c: (c.sweep_copy(), (c.inp / "sw/dataset/case=c0000/part-0.parquet").unlink(),
                os.mkfifo(c.inp / "sw/dataset/case=c0000/part-0.parquet"))),
]:
    case(cid, argv, 2, words, setup=setup, quick=True)

# ---- counts bounded before anything is allocated ---------------------------------------------
# (--loads 0:100:1e9 used to build the whole grid first: 11.8 GB and 40 s, then the refusal.)
for cid, argv, words in [
    ("sweep-loads-1e9", ["--loads", "0:100:1e9"], ["--loads '0:100:1e9'", "N = 1000000000",
                                                   "at most 100000"]),
    ("sweep-vary-1e8", ["--loads", "0", "--vary", "rope.count=1:100:1e8"],
     ["rope.count=1:100:1e8", "at most 100000"]),
    ("sweep-grid-product", ["--loads", "0:100:400", "--vary", "rope.count=1:100:400"],
     ["160000 cases", "400 × 400", "at most 100000"]),
    ("sweep-sample-huge", ["--loads", "0:100", "--sample", "1000000000"],
     ["1000000000 cases", "at most 100000"]),
    ("sweep-workers-huge", ["--loads", "0:100:3", "--workers", "100000"],
     ["--workers 100000", "at most", "per core"]),
]:
    case(cid, [*SW, *argv, "--out", OUT], 2, words, quick=True)
case("modes-orders-too-many", ["modes", "--quiet", "--case", "case1", "--orders",
                               ",".join(["1"] * 65), "--out", OUT], 2,
     ["--orders", "65 orders", "at most 64"], quick=True)
case("compare-log-too-many-lines", ["compare", "{in}/log.csv", *CMP], 2,
     ["log.csv", "lines: expected at most 100"], setup=copy_log, quick=True,
     patch=lambda mp: mp.setattr("hoisttwin.io.measured.MAX_LOG_LINES", 100))

# ---- --scheduler: an address, or a scheduler file (JSON with an address) ---------------------
for cid, arg, words, setup in [
    ("sweep-scheduler-garbage", "{in}/s.json", ["--scheduler", "not JSON"],
     lambda c: c.file("s.json", "garbage {")),
    ("sweep-scheduler-binary", "{in}/s.json", ["--scheduler", "not JSON"],
     lambda c: c.file("s.json", bytes(range(256)))),
    ("sweep-scheduler-no-address", "{in}/s.json", ["--scheduler", "no 'address'"],
     lambda c: c.file("s.json", '{"id": "x"}')),
    ("sweep-scheduler-bad-address-in-file", "{in}/s.json", ["address 'nowhere'"],
     lambda c: c.file("s.json", '{"address": "nowhere"}')),
    ("sweep-scheduler-folder", "{in}", ["--scheduler", "is a folder"], None),
    ("sweep-scheduler-not-an-address", "not an address", ["--scheduler 'not an address'",
                                                          "tcp://host:port"], None),
]:
    case(cid, [*SWS, "--loads", "0", "--scheduler", arg, "--out", OUT], 2, words, setup=setup,
         quick=True)

# ---- outputs never alias inputs or another command's output ---------------------------------
def _user_folder(c: Ctx) -> None:
    c.file("mine/summary.json", "{}")
    c.file("mine/dataset/notes.txt", "mine")
    c.file("mine/figures/plot.png", "png")


def _link_to_run(c: Ctx) -> None:
    c.run_copy()
    os.symlink(c.inp / "run", c.inp / "link")


for cid, argv, words, setup in [
    ("sweep-out-run-folder", [*SW, "--loads", "0", "--out", "{in}/run"],
     ["--out", "a sweep did not write", "summary.json"], lambda c: c.run_copy()),
    ("sweep-out-user-folder", [*SW, "--loads", "0", "--out", "{in}/mine"],
     ["a sweep did not write", "'dataset'"], _user_folder),
    ("sweep-out-user-folder-overwrite", [*SW, "--loads", "0", "--overwrite", "--out",
                                         "{in}/mine"], ["a sweep did not write"], _user_folder),
    ("sweep-out-holds-params", [*SW, "--loads", "0", "--params", "{in}/m.toml", "--out",
                                "{in}"], ["the input", "m.toml", "is inside it"],
     lambda c: c.params()),
    ("report-out-inside-run", [*REP, "{in}/run/rep"], ["inside the input folder"],
     lambda c: c.run_copy()),
    ("report-out-link-to-run", [*REP, "{in}/link", "--overwrite"], ["is inside it"],
     _link_to_run),
    ("report-out-inside-partition", [*REP[:-2], "{in}/sw/dataset/case=c0000", "--out",
                                     "{in}/sw/dataset/case=c0000/rep"],
     ["inside the input folder"], lambda c: c.sweep_copy()),
    ("render-out-in-dataset", ["render", "--quiet", "--run", "{in}/sw/dataset/case=c0000",
                               "--out", "{in}/sw/dataset/v.mp4"], ["sweep dataset"],
     lambda c: c.sweep_copy()),
    ("run-out-holds-scenario-machine", [*RUN[:-1], "{in}/mach", "--overwrite", "--scenario",
                                        "{in}/s.toml"], ["the input", "is inside it"],
     lambda c: (c.params(name="mach/m.toml"),
                c.file("s.toml", '[scenario]\nmachine = "mach/m.toml"\nload_kg = 0.0\n'
                                 'duration_s = 1.0\n'))),
    ("report-partition-changed", [*REP[:-2], "{in}/sw/dataset/case=c0000", "--out", OUT],
     ["fails its recorded SHA-256"],
     lambda c: (c.sweep_copy(), open(c.inp / "sw/dataset/case=c0000/part-0.parquet",
                                     "ab").write(b"x"))),
]:
    case(cid, argv, 2, words, setup=setup, quick=True)

# ---- limits of a name: found before any work (traction-tests used to find it after 13 s) -----
LONG = "x" * 300
for cid, argv in [("run", OUTC), ("traction-tests", TT[:-1]),
                  ("sweep", [*SW, "--loads", "0", "--out"]),
                  ("report", REP), ("modes", ["modes", "--quiet", "--case", "case1", "--out"]),
                  ("compare", ["compare", "{in}/log.csv", *CMP[:-1]])]:
    case(f"{cid}-out-name-300-bytes", [*argv, f"{{tmp}}/{LONG}"], 2,
         ["--out", "300 bytes", "at most 255 bytes"],
         setup=(lambda c: c.run_copy()) if cid == "report" else
         copy_log if cid == "compare" else None, quick=True)
case("run-out-path-5000-bytes", [*OUTC, "{tmp}/" + "d/" * 2500 + "o"], 2,
     ["the path is", "at most 4095 bytes"], quick=True)


# ---- the commands of this round: observe, identify, monitor, live, synth, machine, fmu --------
# Their logs are SYNTHETIC logs of `hoisttwin synth` (seven channels); each case breaks one
# thing. The first case of each kind is in the quick tier.
OLOG = "{in}/log.csv"
OBS = ["observe", OLOG, "--quiet", "--out", OUT]
IDN = ["identify", OLOG, "--quiet", "--free", "rope.youngs_modulus_Pa", "--load", "320",
       "--out", OUT]
MON = ["monitor", OLOG, "--quiet", "--load", "320", "--out", OUT]
LIVE = ["live", "--replay", OLOG, "--pace", "0", "--quiet", "--out", OUT]
SYN = ["synth", "--quiet", "--load", "500", "--model", "analytic", "--duration", "2",
       "--out", OUT]
MCH = ["machine", "--quiet", "--load", "500", "--duration", "1", "--serve"]
SERVE = "opc.tcp://127.0.0.1:48999"
FMU = ["fmu", "--out", "{tmp}/o.fmu"]


def _obs_edit(fn: Callable[[list[str]], list[str]], name: str = "log.csv"
              ) -> Callable[[Ctx], Any]:
    return lambda c: c.log(fn(c.obs_lines()), name)


copy_obs = _obs_edit(lambda L: L)


def _cut_mid_line(lines: list[str]) -> list[str]:
    k = _data_start(lines) + 200
    return [*lines[:k], lines[k][: len(lines[k]) // 2]]


def _cut_mid_line_file(c: Ctx) -> None:  # no newline at the end: a cut write
    c.file("log.csv", "\n".join(_cut_mid_line(c.obs_lines())))


def _header_only(lines: list[str]) -> list[str]:
    return lines[:_data_start(lines)]


def _rename_column(old: str, new: str) -> Callable[[list[str]], list[str]]:
    def fn(lines: list[str]) -> list[str]:
        k = _data_start(lines) - 1
        return [*lines[:k], lines[k].replace(old, new), *lines[k + 1:]]
    return fn


def _drop_columns(*names: str) -> Callable[[list[str]], list[str]]:
    def fn(lines: list[str]) -> list[str]:
        k = _data_start(lines) - 1
        keep = [j for j, n in enumerate(lines[k].split(",")) if n not in names]
        return [*lines[:k], *(",".join(L.split(",")[j] for j in keep) for L in lines[k:])]
    return fn


def _swap_rows(a: int, b: int) -> Callable[[list[str]], list[str]]:
    def fn(lines: list[str]) -> list[str]:
        out = list(lines)
        i, j = _data_start(lines) + a, _data_start(lines) + b
        out[i], out[j] = out[j], out[i]
        return out
    return fn


def _dup_row(k: int) -> Callable[[list[str]], list[str]]:
    def fn(lines: list[str]) -> list[str]:
        i = _data_start(lines) + k
        return [*lines[:i + 1], lines[i], *lines[i + 1:]]
    return fn


def _not_utf8(c: Ctx) -> None:
    c.file("log.csv", "\n".join(c.obs_lines()[:40]).encode() + b"\n0.5,\xff\xfe,1,2,3,4,5\n")


_PORTS: list[Any] = []  # sockets held while a case runs (a port in use)


def _port_in_use(c: Ctx) -> None:
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    _PORTS.append(s)
    port = s.getsockname()[1]
    c.file("port", str(port))


# ---- observe
for cid, setup, words in [
    ("truncated-mid-line", _cut_mid_line_file, ["log.csv"]),
    ("nan", _obs_edit(_field(30, 2, "nan")), ["'nan' is not finite"]),
    ("inf", _obs_edit(_field(30, 3, "inf")), ["is not finite"]),
    ("minus-inf", _obs_edit(_field(31, 6, "-inf")), ["is not finite"]),
    ("time-backwards", _obs_edit(_swap_rows(40, 41)), ["strictly increasing"]),
    ("time-duplicate", _obs_edit(_dup_row(50)), ["strictly increasing"]),
    ("column-duplicate", _obs_edit(_rename_column("car_speed_m_s", "car_position_m")),
     ["car_position_m"]),
    ("column-unknown", _obs_edit(_rename_column("car_speed_m_s", "car_sped_m_s")),
     ["unknown column 'car_sped_m_s'"]),
    ("empty", lambda c: c.file("log.csv", ""), ["no header row"]),
    ("header-only", _obs_edit(_header_only), ["no data rows"]),
    ("not-utf8", _not_utf8, ["not a UTF-8 text file"]),
    ("fifo", lambda c: c.fifo("log.csv"), FIFO),
    ("folder", lambda c: c.file("log.csv/x", "x"), ["is a folder"]),
    ("no-torque", _obs_edit(_drop_columns("motor_torque_Nm")), ["motor_torque_Nm"]),
    ("text-value", _obs_edit(_field(20, 1, "abc")), ["'abc' is not a number"]),
    ("short-row", _obs_edit(_replace_row(25, "0.5,1,2")), ["expected 7"]),
]:
    case(f"observe-log-{cid}", OBS, 2, words, setup=setup, quick=cid == "truncated-mid-line")
case("observe-log-too-many-lines", OBS, 2, ["log.csv", "lines: expected at most 100"],
     setup=copy_obs, patch=lambda mp: mp.setattr("hoisttwin.io.measured.MAX_LOG_LINES", 100))
case("observe-log-missing", ["observe", "{in}/nope.csv", "--quiet", "--out", OUT], 2,
     ["nope.csv", "cannot read"])
case("observe-log-device", ["observe", "/dev/zero", "--quiet", "--out", OUT], 2,
     ["character device"])
for cid, extra, words in [
    ("map-no-equals", ["--map", "time_s"], ["--map", "'time_s'"]),
    ("map-unknown-target", ["--map", "t=tme_s"], ["tme_s"]),
    ("map-unused", ["--map", "t=time_s"], ["no file has a column 't'"]),
    ("scale-zero", ["--scale", "car_position_m=0"], ["non-zero"]),
    ("scale-nan", ["--scale", "car_position_m=nan"], ["--scale"]),
    ("scale-text", ["--scale", "car_position_m=abc"], ["a number after '='"]),
    ("scale-unknown-column", ["--scale", "car_positon_m=0.001"], ["car_positon_m"]),
    ("load-negative", ["--load", "-5"], ["--load", "-5"]),
    ("load-huge", ["--load", "1e9"], ["--load = 1000000000.0", "1385 kg"]),
    ("load-nan", ["--load", "nan"], ["--load", "finite"]),
    ("channels-unknown", ["--channels", "rotor_angle_rad,sonar_m"], ["--channels", "sonar_m"]),
    ("channels-duplicate", ["--channels", "rotor_angle_rad,rotor_angle_rad"], ["--channels"]),
    ("channels-empty", ["--channels", ""], ["--channels"]),
    ("channels-unobservable", ["--channels", "car_accel_m_s2"], ["car_accel_m_s2"]),
    ("truth-unknown", ["--truth", "maybe"], ["--truth", "'maybe'"]),
    ("set-roping-ratio-3", _set("roping.ratio=3"), ["roping.ratio = 3", "1 (1:1"]),
    ("params-missing", ["--params", "{in}/none.toml"], ["none.toml"]),
]:
    case(f"observe-{cid}", [*OBS, *extra], 2, words, setup=copy_obs,
         quick=cid == "map-no-equals")
case("observe-out-holds-log", ["observe", OLOG, "--quiet", "--overwrite", "--out", "{in}"], 2,
     ["is inside it"], setup=copy_obs, quick=True)
case("observe-out-is-log", ["observe", OLOG, "--quiet", "--overwrite", "--out", OLOG], 2,
     ["--out"], setup=copy_obs)
case("observe-out-exists", ["observe", OLOG, "--quiet", "--out", "{in}/old"], 2,
     ["exists", "--overwrite"], setup=lambda c: (copy_obs(c), c.file("old/estimates.csv", "x")))

# ---- identify
for cid, extra, words in [
    ("free-unknown", ["--free", "rope.stretchiness"], ["rope.stretchiness"]),
    ("free-duplicate", ["--free", "rope.youngs_modulus_Pa,rope.youngs_modulus_Pa"],
     ["rope.youngs_modulus_Pa"]),
    ("free-empty", ["--free", ""], ["--free", "KEY[,KEY...]"]),
    ("free-trailing-comma", ["--free", "rope.youngs_modulus_Pa,"], ["--free"]),
    ("free-not-a-number", ["--free", "buffers.type"], ["buffers.type"]),
    ("free-whole-number", ["--free", "rope.count"], ["rope.count"]),
    ("free-section", ["--free", "rope"], ["rope"]),
    ("channels-unknown", ["--channels", "sonar_m"], ["--channels 'sonar_m'"]),
    ("channels-duplicate", ["--channels", "rotor_angle_rad,rotor_angle_rad"],
     ["--channels", "given twice"]),
    ("align-text", ["--align", "soon"], ["--align 'soon'"]),
    ("align-nan", ["--align", "nan"], ["--align"]),
    ("duration-negative", ["--duration", "-1"], ["duration"]),
    ("load-negative", ["--load", "-5"], ["-5", "kg"]),
    ("map-no-equals", ["--map", "x"], ["--map"]),
    ("scale-zero", ["--scale", "rotor_angle_rad=0"], ["non-zero"]),
    ("controller-unknown", ["--controller", "pid"], ["--controller", "'pid'"]),
]:
    case(f"identify-{cid}", [*IDN, *extra], 2, words, setup=copy_obs,
         quick=cid == "free-unknown")
for cid, setup, words in [
    ("truncated-mid-line", _cut_mid_line_file, ["log.csv"]),
    ("nan", _obs_edit(_field(30, 2, "nan")), ["'nan' is not finite"]),
    ("time-backwards", _obs_edit(_swap_rows(40, 41)), ["strictly increasing"]),
    ("empty", lambda c: c.file("log.csv", ""), ["no header row"]),
    ("fifo", lambda c: c.fifo("log.csv"), FIFO),
    ("folder", lambda c: c.file("log.csv/x", "x"), ["is a folder"]),
    ("not-utf8", _not_utf8, ["not a UTF-8 text file"]),
]:
    case(f"identify-log-{cid}", IDN, 2, words, setup=setup)
case("identify-out-holds-log", ["identify", OLOG, "--quiet", "--free", "rope.youngs_modulus_Pa",
                                "--load", "320", "--overwrite", "--out", "{in}"], 2,
     ["is inside it"], setup=copy_obs, quick=True)
case("identify-params-start-outside-bounds",
     [*IDN[:-2], "--free", "machine.support_stiffness_N_per_m", "--params", "{in}/m.toml",
      "--out", OUT], 2, ["machine.support_stiffness_N_per_m"],
     setup=lambda c: (copy_obs(c), c.params("support_stiffness_N_per_m = ",
                                            "support_stiffness_N_per_m = 1e14 #")))

# ---- monitor
for cid, extra, words in [
    ("detectors-unknown", ["--detectors", "rope_slip,smoke"], ["--detectors", "smoke"]),
    ("detectors-duplicate", ["--detectors", "rope_slip,rope_slip"], ["--detectors"]),
    ("detectors-empty", ["--detectors", ""], ["--detectors"]),
    ("detectors-comma", ["--detectors", ","], ["--detectors"]),
    ("load-negative", ["--load", "-5"], ["-5", "kg"]),
    ("load-inf", ["--load", "inf"], ["--load", "finite"]),
    ("map-unused", ["--map", "t=time_s"], ["no file has a column 't'"]),
    ("scale-text", ["--scale", "car_speed_m_s=fast"], ["a number after '='"]),
    ("set-unknown", _set("roping.nope=1"), ["roping.nope"]),
]:
    case(f"monitor-{cid}", [*MON, *extra], 2, words, setup=copy_obs,
         quick=cid == "detectors-unknown")
for cid, setup, words in [
    ("truncated-mid-line", _cut_mid_line_file, ["log.csv"]),
    ("inf", _obs_edit(_field(30, 4, "inf")), ["is not finite"]),
    ("header-only", _obs_edit(_header_only), ["no data rows"]),
    ("fifo", lambda c: c.fifo("log.csv"), FIFO),
    ("column-unknown", _obs_edit(_rename_column("rotor_speed_rad_s", "rotor_rpm")),
     ["unknown column 'rotor_rpm'"]),
]:
    case(f"monitor-log-{cid}", MON, 2, words, setup=setup)
case("monitor-out-holds-log", ["monitor", OLOG, "--quiet", "--overwrite", "--out", "{in}"], 2,
     ["is inside it"], setup=copy_obs, quick=True)

# ---- live: replayed logs, the pace, the addresses
for cid, setup, words in [
    ("truncated-mid-line", _cut_mid_line_file, ["log.csv"]),
    ("nan", _obs_edit(_field(30, 2, "nan")), ["'nan' is not finite"]),
    ("time-backwards", _obs_edit(_swap_rows(40, 41)), ["strictly increasing"]),
    ("empty", lambda c: c.file("log.csv", ""), ["no header row"]),
    ("header-only", _obs_edit(_header_only), ["no data rows"]),
    ("fifo", lambda c: c.fifo("log.csv"), FIFO),
    ("folder", lambda c: c.file("log.csv/x", "x"), ["is a folder"]),
    ("no-torque", _obs_edit(_drop_columns("motor_torque_Nm")), ["motor_torque_Nm"]),
]:
    case(f"live-replay-{cid}", LIVE, 2, words, setup=setup, quick=cid == "truncated-mid-line")
for cid, extra, words in [
    ("pace-negative", ["--pace", "-1"], ["--pace", "-1"]),
    ("pace-nan", ["--pace", "nan"], ["--pace", "finite"]),
    ("pace-text", ["--pace", "fast"], ["--pace", "'fast'"]),
    ("serve-http", ["--serve", "http://127.0.0.1:4840"], ["--serve", "opc.tcp://"]),
    ("serve-any-host", ["--serve", "opc.tcp://0.0.0.0:4840"], ["--serve", "127.0.0.1"]),
    ("serve-lan-host", ["--serve", "opc.tcp://192.168.1.2:4840"], ["--serve", "127.0.0.1"]),
    ("serve-port-0", ["--serve", "opc.tcp://127.0.0.1:0"], ["--serve", "PORT 1 … 65535"]),
    ("serve-port-65536", ["--serve", "opc.tcp://127.0.0.1:65536"], ["--serve", "PORT 1 … 65535"]),
    ("serve-no-port", ["--serve", "opc.tcp://127.0.0.1"], ["--serve"]),
    ("map-no-equals", ["--map", "t"], ["--map"]),
    ("scale-zero", ["--scale", "car_position_m=0"], ["non-zero"]),
    ("load-negative", ["--load", "-5"], ["--load", "-5"]),
    ("duration-zero", ["--duration", "0"], ["--duration 0"]),
    ("idle-timeout-zero", ["--idle-timeout", "0"], ["--idle-timeout"]),
    ("connect-timeout-negative", ["--connect-timeout", "-1"], ["--connect-timeout"]),
]:
    case(f"live-{cid}", [*LIVE, *extra], 2, words, setup=copy_obs, quick=cid == "serve-http")
# A port in use is a resource, exit 4 (docs/live.md; `view` says 2: docs/viewer.md).
case("live-serve-port-in-use", [*LIVE, "--serve", "opc.tcp://127.0.0.1:{port}"], 4,
     ["--serve", "cannot listen", "in use"], setup=lambda c: (copy_obs(c), _port_in_use(c)))
case("live-replay-and-source", ["live", "--replay", OLOG, "--source", SERVE, "--quiet",
                                "--out", OUT], 2, ["--source", "not allowed"], setup=copy_obs)
case("live-neither-replay-nor-source", ["live", "--quiet", "--out", OUT], 2,
     ["--replay", "--source"])
case("live-source-http", ["live", "--source", "http://127.0.0.1:4840", "--quiet", "--out",
                          OUT], 2, ["--source", "opc.tcp://"])
case("live-source-port-0", ["live", "--source", "opc.tcp://127.0.0.1:0", "--quiet", "--out",
                            OUT], 2, ["--source", "PORT 1 … 65535"])
case("live-source-with-pace", ["live", "--source", SERVE, "--pace", "2", "--quiet", "--out",
                               OUT], 2, ["--pace", "--replay only"])
case("live-source-with-map", ["live", "--source", SERVE, "--map", "t=time_s", "--quiet",
                              "--out", OUT], 2, ["--map", "--replay only"])
case("live-out-holds-log", ["live", "--replay", OLOG, "--pace", "0", "--quiet", "--overwrite",
                            "--out", "{in}"], 2, ["is inside it"], setup=copy_obs, quick=True)
case("live-out-is-log", ["live", "--replay", OLOG, "--pace", "0", "--quiet", "--overwrite",
                         "--out", OLOG], 2, ["--out"], setup=copy_obs)

# ---- synth: the sensor model, the faults
for cid, extra, words in [
    ("load-negative", ["--load", "-5"], ["load_kg = -5"]),
    ("load-over-max", ["--load", "5000"], ["load_kg = 5000", "kg"]),
    ("runs-zero", ["--runs", "0"], ["--runs"]),
    ("runs-huge", ["--runs", "1000000"], ["--runs", "≤ 100"]),
    ("runs-text", ["--runs", "two"], ["--runs"]),
    ("noise-unknown", ["--noise", "sonar=1"], ["--noise", "sonar"]),
    ("noise-negative", ["--noise", "car_speed=-0.1"], ["--noise", "car_speed"]),
    ("noise-nan", ["--noise", "torque=nan"], ["--noise", "torque"]),
    ("noise-no-equals", ["--noise", "torque"], ["--noise", "'torque'"]),
    ("noise-huge", ["--noise", "car_position=1e9"], ["--noise", "car_position_noise_m"]),
    ("resolution-zero", ["--noise", "rotor_counts=0"], ["rotor_counts"]),
    ("resolution-fraction", ["--noise", "rotor_counts=1000.5"], ["rotor_counts"]),
    ("resolution-huge", ["--noise", "rotor_counts=1e30"], ["rotor_counts", "2^32"]),
    ("torque-offset-nan", ["--torque-offset", "nan"], ["--torque-offset", "finite"]),
    ("torque-offset-huge", ["--torque-offset", "1e12"], ["--torque-offset", "at most"]),
    ("clock-offset-nan", ["--clock-offset", "nan"], ["--clock-offset", "finite"]),
    ("clock-offset-huge", ["--clock-offset", "1e9"], ["--clock-offset"]),
    ("clock-offset-very-negative", ["--clock-offset=-1e5"], ["--clock-offset", "3600"]),
    ("fault-unknown-kind", ["--fault", "fire:1:2"], ["--fault", "fire"]),
    ("fault-empty", ["--fault", ""], ["--fault"]),
    ("fault-slip-fields-missing", ["--fault", "slip:0.5"], ["--fault", "slip"]),
    ("fault-slip-text", ["--fault", "slip:a:b:c"], ["--fault", "slip"]),
    ("fault-slip-end-before-start", ["--fault", "slip:1.5:0.5:2"], ["--fault", "slip"]),
    ("fault-slip-negative-start", ["--fault", "slip:-1:0.5:2"], ["--fault", "slip"]),
    ("fault-slip-beyond-run", ["--fault", "slip:5:6:2"], ["--fault", "slip", "2 s"]),
    ("fault-slip-mm-nan", ["--fault", "slip:0.5:1:nan"], ["--fault", "slip"]),
    ("fault-slip-mm-huge", ["--fault", "slip:0.5:1:1e9"], ["--fault", "10000 mm"]),
    ("fault-load-beyond-run", ["--fault", "load:10:100"], ["--fault", "load", "2 s"]),
    ("fault-load-negative-kg", ["--model", "mujoco", "--fault", "load:1:-5000"],
     ["--fault load:1:-5000", "would be -4500 kg"]),
    ("fault-load-too-many-fields", ["--fault", "load:1:100:7"], ["--fault", "load"]),
    ("fault-stiffness", ["--fault", "stiffness:1:0.5"], ["--fault", "stiffness"]),
    ("fault-brake", ["--fault", "brake:100"], ["--fault", "brake"]),
    ("effects-unknown", ["--effects", "all"], ["--effects", "'all'"]),
    ("duration-zero", ["--duration", "0"], ["duration_s = 0"]),
    ("set-roping-ratio-3", _set("roping.ratio=3"), ["roping.ratio = 3"]),
]:
    case(f"synth-{cid}", [*SYN, *extra], 2, words, quick=cid in ("load-negative",
                                                                 "fault-unknown-kind"))
case("synth-load-and-case", [*SYN, "--case", "case1"], 2, ["not allowed"])
case("synth-out-holds-params", ["synth", "--quiet", "--load", "5", "--model", "analytic",
                                "--duration", "2", "--params", "{in}/m.toml", "--overwrite",
                                "--out", "{in}"], 2, ["is inside it"],
     setup=lambda c: c.params(), quick=True)
case("synth-params-fifo", [*SYN, "--params", "{in}/m.toml"], 2, ["m.toml", *FIFO],
     setup=lambda c: c.fifo("m.toml"))

# ---- machine: the OPC UA stand-in (refused before it serves)
for cid, serve, extra, words in [
    ("serve-any-host", "opc.tcp://0.0.0.0:48999", [], ["--serve", "127.0.0.1"]),
    ("serve-lan-host", "opc.tcp://10.0.0.7:48999", [], ["--serve", "127.0.0.1"]),
    ("serve-http", "http://127.0.0.1:48999", [], ["--serve", "opc.tcp://"]),
    ("serve-port-0", "opc.tcp://127.0.0.1:0", [], ["--serve", "PORT 1 … 65535"]),
    ("serve-port-65536", "opc.tcp://127.0.0.1:65536", [], ["--serve", "PORT 1 … 65535"]),
    ("serve-port-text", "opc.tcp://127.0.0.1:opc", [], ["--serve"]),
    ("load-negative", SERVE, ["--load", "-5"], ["-5", "kg"]),
    ("load-nan", SERVE, ["--load", "nan"], ["--load", "finite"]),
    ("load-over-max", SERVE, ["--load", "1e6"], ["kg"]),
    ("fault-unknown", SERVE, ["--fault", "fire:1:2:3"], ["--fault"]),
    ("fault-fields", SERVE, ["--fault", "slip:1"], ["--fault"]),
    ("fault-end-before-start", SERVE, ["--fault", "slip:2:1:3"], ["--fault"]),
    ("fault-beyond-run", SERVE, ["--fault", "slip:5:6:3"], ["--fault", "ends after the run"]),
    ("duration-zero", SERVE, ["--duration", "0"], ["--duration"]),
    ("pace-negative", SERVE, ["--pace", "-1"], ["--pace"]),
    ("sensors-unknown", SERVE, ["--sensors", "perfect"], ["--sensors", "'perfect'"]),
    ("start-delay-negative", SERVE, ["--start-delay", "-1"], ["--start-delay"]),
    ("params-missing", SERVE, ["--params", "{in}/none.toml"], ["none.toml"]),
]:
    case(f"machine-{cid}", [*MCH, serve, *extra], 2, words, quick=cid == "serve-any-host")
case("machine-serve-port-in-use", [*MCH, "opc.tcp://127.0.0.1:{port}"], 4,
     ["--serve", "cannot listen", "in use"], setup=_port_in_use)  # ~5 s: slow tier

# ---- fmu, view, mjcf: more of their inputs
case("fmu-load-nan", [*FMU, "--load", "nan"], 2, ["--load", "finite"], quick=True)
case("fmu-out-folder", ["fmu", "--out", "{in}/o.fmu"], 2, ["o.fmu", "folder"],
     setup=lambda c: c.file("o.fmu/a", "x"))
case("fmu-out-under-file", ["fmu", "--out", "{in}/f/o.fmu"], 2, ["is a file"],
     setup=lambda c: c.file("f", "x"))
case("fmu-set-roping-ratio-3", [*FMU, *_set("roping.ratio=3")], 2, ["roping.ratio = 3"])
case("fmu-params-fifo", [*FMU, "--params", "{in}/m.toml"], 2, ["m.toml", *FIFO],
     setup=lambda c: c.fifo("m.toml"))
case("fmu-out-is-params", ["fmu", "--out", "{in}/m.fmu", "--overwrite", "--params",
                           "{in}/m.fmu"], 2, ["input"], setup=lambda c: c.params(name="m.fmu"))
case("view-run-summary-not-json", [*VW, "{in}/run"], 2, ["summary.json"],
     setup=lambda c: (c.run_copy() / "summary.json").write_text("{nope"), quick=True)
case("view-run-is-file", [*VW, "{in}/run"], 2, ["run"], setup=lambda c: c.file("run", "x"))
case("view-port-negative", [*VW, "--case", "case1", "--port", "-1"], 2, ["--port"])
case("view-port-in-use", [*VW, "--case", "case1", "--port", "{port}"], 2, ["--port", "in use"],
     setup=_port_in_use, quick=True)
case("mjcf-segments-huge", [*MJ, "{tmp}/m.xml", "--rope", "segments", "--rope-segments",
                            "100000"], 2, ["--rope-segments"], quick=True)
case("mjcf-set-roping-ratio-3", [*MJ, "{tmp}/m.xml", *_set("roping.ratio=3")], 2,
     ["roping.ratio = 3"])
case("mjcf-params-fifo", [*MJ, "{tmp}/m.xml", "--params", "{in}/m.toml"], 2,
     ["m.toml", *FIFO], setup=lambda c: c.fifo("m.toml"))

# ---- the hoistway sections of the machine file (docs/hoistway.md, docs/safety_chain.md)
for kv, words in [
    ("roping.ratio=3", ["roping.ratio = 3", "1 (1:1 roping) or 2"]),
    ("roping.ratio=0", ["roping.ratio = 0"]),
    ("roping.ratio=1.5", ["roping.ratio = 1.5"]),
    ("roping.ratio=true", ["roping.ratio = True", "expected a finite number"]),
    ("roping.deflector_radius_m=-0.1", ["roping.deflector_radius_m = -0.1"]),
    ("roping.deflector_radius_m=3", ["roping.deflector_radius_m = 3"]),
    ("compensation.mass_per_length_kg_m=-1", ["compensation.mass_per_length_kg_m = -1"]),
    ("compensation.tension_sheave_mass_kg=-10", ["compensation.tension_sheave_mass_kg = -10"]),
    ("compensation.hang_below_m=100", ["compensation.hang_below_m = 100"]),
    ("travelling_cable.mass_per_length_kg_m=-2", ["travelling_cable.mass_per_length_kg_m"]),
    ("travelling_cable.loop_below_car_m=50", ["travelling_cable.loop_below_car_m = 50"]),
    ("buffers.type=oil", ["buffers.type", "'oil'", "linear, hydraulic"]),
    ("buffers.car_stroke_m=0", ["buffers.car_stroke_m = 0"]),
    ("buffers.counterweight_stroke_m=-0.2", ["buffers.counterweight_stroke_m = -0.2"]),
    ("buffers.car_orifice_N_s2_m2=-1", ["buffers.car_orifice_N_s2_m2 = -1"]),
    ("safety_gear.governor_trip_speed_m_s=6.5", ["governor_trip_speed_m_s", "6.9"]),
    ("safety_gear.governor_trip_speed_m_s=8", ["governor_trip_speed_m_s", "7.5"]),
    ("safety_gear.governor_trip_speed_m_s=0", ["governor_trip_speed_m_s = 0"]),
    ("safety_gear.response_delay_s=5", ["safety_gear.response_delay_s = 5"]),
    ("safety_gear.ucm_detection_m=2", ["safety_gear.ucm_detection_m = 2"]),
    ("safety_gear.braking_force_N=-1", ["safety_gear.braking_force_N = -1"]),
    ("brake.sets=0", ["brake.sets = 0"]),
    ("brake.sets=-1", ["brake.sets = -1"]),
    ("brake.sets=1.5", ["brake.sets = 1.5"]),
    ("brake.sets=5", ["brake.sets = 5"]),
]:
    case(f"run-set-{kv.replace('=', '-')}", [*CASE1, *_set(kv)], 2, words,
         quick=kv in ("roping.ratio=3", "buffers.type=oil", "brake.sets=0"))
for cid, kvs, words in [
    ("deflector-overlaps-sheave", ["roping.deflector_radius_m=0.5",
                                   "roping.deflector_horizontal_m=0.1"], ["overlaps"]),
    ("deflector-does-not-deflect", ["roping.deflector_radius_m=0.05",
                                    "roping.deflector_horizontal_m=0.0",
                                    "roping.deflector_vertical_m=1.0"], ["does not deflect"]),
    ("deflector-at-the-sheave", ["roping.deflector_radius_m=0.2"], ["deflector"]),
    ("tie-down-without-compensation", ["compensation.tie_down=true",
                                       "compensation.axial_stiffness_N=1e7"],
     ["compensation.tie_down = true", "mass_per_length_kg_m > 0"]),
    ("tie-down-without-stiffness", ["compensation.tie_down=true",
                                    "compensation.mass_per_length_kg_m=5"],
     ["compensation.axial_stiffness_N", "tie_down = true"]),
    ("hydraulic-no-orifice", ["buffers.type=hydraulic"], ["orifice", "hydraulic"]),
    ("hydraulic-stroke-zero", ["buffers.type=hydraulic", "buffers.car_orifice_N_s2_m2=1e4",
                               "buffers.counterweight_orifice_N_s2_m2=1e4",
                               "buffers.car_stroke_m=0"], ["buffers.car_stroke_m = 0"]),
    ("hydraulic-stroke-short", ["buffers.type=hydraulic", "buffers.car_orifice_N_s2_m2=1e4",
                                "buffers.counterweight_orifice_N_s2_m2=1e4",
                                "buffers.car_stroke_m=0.1"], ["car_stroke_m", "0.1"]),
]:
    case(f"run-hoistway-{cid}", [*CASE1, *_set(*kvs)], 2, words,
         quick=cid == "deflector-overlaps-sheave")
for cid, old, new, words in [
    ("roping-unknown-key", "[safety_gear]", "[roping]\nratio = 1\nwraps = 2\n\n[safety_gear]",
     ["roping.wraps"]),
    ("roping-ratio-text", "[safety_gear]", '[roping]\nratio = "2:1"\n\n[safety_gear]',
     ["roping.ratio = '2:1'", "expected a finite number"]),
    ("compensation-not-a-table", "[environment]", "compensation = 5\n[environment]",
     ["[compensation] = 5", "expected a table"]),
    ("compensation-tie-down-text", "[safety_gear]",
     '[compensation]\nmass_per_length_kg_m = 5.0\ntie_down = "yes"\n\n[safety_gear]',
     ["compensation.tie_down"]),
    ("travelling-cable-unknown-key", "[safety_gear]",
     "[travelling_cable]\nmass_per_length_kg_m = 1.0\nweight_kg = 3\n\n[safety_gear]",
     ["travelling_cable.weight_kg"]),
    ("safety-gear-missing-trip", "governor_trip_speed_m_s = 7.0\n", "",
     ["safety_gear.governor_trip_speed_m_s"]),
    ("brake-sets-text", "kinetic_ratio = 1.0\n", 'kinetic_ratio = 1.0\nsets = "two"\n',
     ["brake.sets"]),
    ("buffers-type-number", 'type = "linear"', "type = 1", ["buffers.type"]),
]:
    case(f"params-{cid}", [*CASE1, "--params", "{in}/m.toml"], 2, words,
         setup=lambda c, o=old, n=new: c.params(o, n), quick=cid == "roping-unknown-key")

# ---- scenario event kinds (docs/events.md §2)
for cid, ev, words in [
    ("event-kind-unknown", 'time_s = 0.5\nkind = "explode"\n', ["explode", "emergency_stop"]),
    ("event-kind-number", "time_s = 0.5\nkind = 3\n", ["kind"]),
    ("event-time-negative", 'time_s = -1.0\nkind = "brake"\n', ["time_s"]),
    ("event-time-beyond-run", 'time_s = 100.0\nkind = "brake"\n', ["time_s", "100"]),
    ("event-drive-fault-value-nan", 'time_s = 0.5\nkind = "drive_fault"\nvalue = nan\n',
     ["value"]),
    ("event-drive-fault-value-text", 'time_s = 0.5\nkind = "drive_fault"\nvalue = "big"\n',
     ["value"]),
    ("event-brake-with-value", 'time_s = 0.5\nkind = "brake"\nvalue = 100.0\n', ["value"]),
    ("event-unknown-key", 'time_s = 0.5\nkind = "brake"\nforce_N = 1.0\n', ["force_N"]),
]:
    case(f"run-scenario-{cid}", [*RUN, "--scenario", "{in}/s.toml"], 2, words,
         setup=lambda c, e=ev: c.file("s.toml", SC_OK + "[[events]]\n" + e),
         quick=cid == "event-kind-unknown")


# -- running one case --------------------------------------------------------------------------

def _snapshot(root: Path) -> dict[str, str]:
    """Every entry under ``root`` -> hash of its bytes (folders: "dir")."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            out[os.path.relpath(os.path.join(dirpath, d), root)] = "dir"
        for f in filenames:
            p = os.path.join(dirpath, f)
            st = os.lstat(p)
            if not stat.S_ISREG(st.st_mode):  # a FIFO, a link: never opened (it would block)
                out[os.path.relpath(p, root)] = f"special {stat.S_IFMT(st.st_mode)}"
                continue
            with open(p, "rb") as fh:
                out[os.path.relpath(p, root)] = hashlib.sha256(fh.read()).hexdigest()
    return out


class _HangError(Exception):
    """A case ran longer than its time limit (an input that blocks)."""


@contextlib.contextmanager
def _time_limit(seconds: int) -> Any:
    """Fail a case that hangs (a FIFO opened for reading blocks until a writer comes)."""
    def on_alarm(_signum: int, _frame: Any) -> None:
        raise _HangError(f"no answer within {seconds} s")
    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _fill(arg: str, tmp: Path) -> str:
    if "{port}" in arg and (tmp / "in" / "port").is_file():  # the port a setup holds
        arg = arg.replace("{port}", (tmp / "in" / "port").read_text())
    return arg.replace("{tmp}", str(tmp)).replace("{in}", str(tmp / "in"))


def _argv(c: Case, tmp: Path) -> list[str]:
    return [_fill(a, tmp) for a in c.argv]


def run_case(c: Case, tmp: Path, assets: Any, monkeypatch: Any,
             capsys: Any) -> tuple[int, str, str]:
    (tmp / "in").mkdir()
    (tmp / "cwd").mkdir()
    ctx = Ctx(tmp=tmp, inp=tmp / "in", assets=assets)
    if c.setup is not None:
        c.setup(ctx)
    monkeypatch.chdir(tmp / "cwd")
    if c.patch is not None:
        c.patch(monkeypatch)
    before = _snapshot(tmp)
    capsys.readouterr()
    try:
        with _time_limit(120):
            code = cli.main(_argv(c, tmp))
    except SystemExit as exc:
        code = exc.code
    finally:
        while _PORTS:
            _PORTS.pop().close()
    out, err = capsys.readouterr()
    assert _snapshot(tmp) == before, "something was written or an input changed"
    return code, out, err


#: Every QUICK_EVERY-th case runs in the quick tier (pytest -m "not slow"); all run in the
#: full suite. (All 280 take ~5 s; the quick tier has a 30 s budget for everything.)
QUICK_EVERY = 7


def _params(cases: list[Case]) -> list[Any]:
    return [pytest.param(c, id=c.id, marks=[pytest.mark.slow]
                         if c.slow or (i % QUICK_EVERY and not c.quick) else [])
            for i, c in enumerate(cases)]


@pytest.mark.parametrize("c", _params(CASES))
def test_hostile_input(c: Case, tmp_path, assets, monkeypatch, capsys):
    code, out, err = run_case(c, tmp_path, assets, monkeypatch, capsys)
    lines = err.strip().splitlines()
    assert code == c.code, err
    assert len(lines) == 1, err
    assert lines[0].startswith("hoisttwin: "), err
    assert "Traceback" not in err
    for w in c.words:
        assert w in lines[0], f"{w!r} not in: {lines[0]}"
    if c.code != 1:
        assert out == "", out


def test_the_table_is_large_and_covers_every_command():
    assert len(CASES) >= 312 + 150, len(CASES)  # issue 24: +150 over the round's start
    commands = {_argv(c, Path("/t"))[0] for c in CASES if c.argv}
    assert {"run", "crosscheck", "cases", "params", "replicate", "report", "render",
            "compare", "view", "observe", "identify", "monitor", "live", "synth", "machine",
            "fmu", "mjcf", "traction-tests", "sweep", "modes"} <= commands, commands
    assert len({c.id for c in CASES}) == len(CASES), "case ids must be unique"
    assert {c.code for c in CASES} >= {2, 3, 4, 70, 130}


def test_debug_prints_the_traceback(tmp_path, monkeypatch, capsys):
    _boom(monkeypatch)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", "--case", "case1", "--quiet", "--out", "o", "--debug"])
    err = capsys.readouterr().err
    assert exc.value.code == 70
    assert "Traceback" in err and "ZeroDivisionError" in err
    assert err.strip().splitlines()[-1].startswith("hoisttwin: internal error:")
    assert not list(tmp_path.iterdir())


# -- good input still works: the rules do not refuse what they should not ---------------------

def test_machine_with_a_slip_fault_plays_it(tmp_path, capsys):
    # `machine --fault` was an internal error (exit 70) for every fault: float() of a
    # 1-element array is a TypeError in numpy 2. The fault now reaches the car position.
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    argv = ["machine", "--quiet", "--load", "500", "--duration", "0.4", "--pace", "0",
            "--start-delay", "0", "--serve", f"opc.tcp://127.0.0.1:{port}"]
    capsys.readouterr()
    assert cli.main([*argv, "--fault", "slip:0.1:0.3:40"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert json.loads(out)["url"].endswith(f":{port}")


def test_synth_whole_counts_still_work_and_runs_at_the_limit_are_accepted(tmp_path, capsys):
    from hoisttwin.cli.synth import MAX_RUNS

    argv = ["synth", "--quiet", "--load", "500", "--model", "analytic", "--duration", "1",
            "--noise", "rotor_counts=4096.0", "--torque-offset=-1e6", "--clock-offset",
            "3600", "--fault", "slip:0.2:0.5:10000", "--out", str(tmp_path / "o")]
    assert cli.main(argv) == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["sensors"]["rotor_counts_per_rev"] == 4096
    assert MAX_RUNS == 100


def test_new_folder_works_as_before_and_records_the_csv(tmp_path, capsys):
    out = tmp_path / "a" / "b" / "run"          # missing parents are made, as before
    assert cli.main(["run", "--case", "case1", "--duration", "1", "--quiet",
                     "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    digest = hashlib.sha256((out / "timeseries.csv").read_bytes()).hexdigest()
    assert s["files"]["timeseries_sha256"] == digest
    assert s["files"]["timeseries_shape"] == [201, len(s["columns"])]
    assert sorted(p.name for p in out.iterdir()) == [".hoisttwin-output", "summary.json",
                                                     "timeseries.csv"]
    assert sorted(p.name for p in out.parent.iterdir()) == ["run"]  # no stage left over
    ht.load_run(out)


def test_overwrite_replaces_the_folder_as_a_whole(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    assert cli.main(["run", "--case", "case1", "--duration", "1", "--quiet",
                     "--out", str(out)]) == 0        # an empty folder is used as it is
    (out / "stale.txt").write_text("from before")
    assert cli.main(["run", "--case", "case2", "--duration", "1", "--quiet", "--overwrite",
                     "--out", str(out)]) == 0
    assert not (out / "stale.txt").exists()
    assert json.loads((out / "summary.json").read_text())["scenario"]["case"] == "case2"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_params_with_bom_and_crlf_are_read(tmp_path, capsys):
    f = tmp_path / "m.toml"
    f.write_bytes(b"\xef\xbb\xbf" + thesis_params_text().replace("\n", "\r\n").encode())
    assert cli.main(["cases", "--params", str(f)]) == 0
    assert "case3" in capsys.readouterr().out


def test_a_log_with_old_mac_line_ends_is_read(assets, tmp_path):
    from hoisttwin.io.measured import read_log

    text = assets["log"].read_text(encoding="utf-8")
    f = tmp_path / "mac.csv"
    f.write_text(text.replace("\n", "\r"), encoding="utf-8", newline="")
    mixed = tmp_path / "mixed.csv"  # half \r, half \n: the row buffer grows
    lines = text.splitlines()
    mixed.write_text("".join(L + ("\r" if i % 2 else "\n") for i, L in enumerate(lines)),
                     encoding="utf-8", newline="")
    a, b, c = read_log(assets["log"]), read_log(f), read_log(mixed)
    assert np.array_equal(a.time_s, b.time_s) and np.array_equal(a.time_s, c.time_s)
    for k in a.columns:
        assert np.array_equal(a.columns[k], b.columns[k])
        assert np.array_equal(a.columns[k], c.columns[k])


def test_health_names_the_cause_from_the_state():
    from hoisttwin.plant.health import check_trajectory, limits_for

    p = ht.thesis_params()
    lim = limits_for(p)
    n = 4
    t = np.arange(n) * 0.1
    q, v, M = np.zeros((n, 5)), np.zeros((n, 5)), np.zeros(n)
    assert check_trajectory(p, t, q, v, M) is None
    q2 = q.copy()
    q2[2, 3] = q2[2, 4] = lim.car_min_m - 1.0  # rotor and counterweight follow: ropes slack
    q2[2, 2] = q2[2, 3] / p.machine.sheave_radius_m
    assert "outside the shaft" in check_trajectory(p, t, q2, v, M)
    q2 = q.copy()
    q2[1, 1] = 1.0  # the stator tipped over (the ropes do not notice)
    assert "support" in check_trajectory(p, t, q2, v, M)
    q2 = q.copy()
    q2[3, 2] = 1e6  # the rope stretched by the rotor: tension beyond the bound
    msg = check_trajectory(p, t, q2, v, M)
    assert "rope tension" in msg and "ropes" in msg
    v2 = v.copy()
    v2[1, 3] = 100.0
    assert "drive loop" in check_trajectory(p, t, q, v2, M)
    q2 = q.copy()
    q2[2:, :] = np.nan
    q2[1, 1] = 0.4  # near its bound just before the blow-up
    msg = check_trajectory(p, t, q2, v, M)
    assert "non-finite" in msg and "support" in msg
    assert "at t = 0.2000 s" in msg


# -- real processes: signals, standard output, start-up ---------------------------------------

def _cli(*args: str, **kw: Any) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "hoisttwin.cli", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _wait_for(pred: Callable[[], bool], timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout:
            raise AssertionError("timed out waiting")
        time.sleep(0.005)


def _assert_interrupted(proc: subprocess.Popen, sig: int, folder: Path) -> None:
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, (proc.returncode, err)
    lines = err.strip().splitlines()
    assert lines and "interrupted" in lines[-1] and "Traceback" not in err, err
    assert not list(folder.iterdir()), list(folder.iterdir())  # no output, no stage, no tmp


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_signal_while_simulating(tmp_path, sig):
    _signal_in_the_mujoco_loop(tmp_path, sig, "run", "--case", "case1", "--model", "mujoco",
                               "--out", str(tmp_path / "o"))


def _signal_in_the_mujoco_loop(tmp_path: Path, sig: int, *args: str) -> None:
    """Run the CLI (without --quiet) and send ``sig`` once its first MuJoCo progress line
    shows the simulation loop runs; then assert the clean interruption.

    (A fixed sleep after the stage appeared was, on a loaded machine, still inside MuJoCo's
    import, where a signal can land in an import lock's weakref callback, which swallows the
    exception: the command then finished with exit 0.)
    """
    proc = _cli(*args, cwd=tmp_path)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(proc.stderr.readline, "")),
                              daemon=True)
    reader.start()
    _wait_for(lambda: any(line.startswith("[hoisttwin] mujoco") for line in lines),
              timeout=120)
    proc.send_signal(sig)
    proc.wait(timeout=60)
    reader.join(timeout=60)
    proc.stdout.close()
    proc.stderr.close()
    err = "".join(lines)
    assert proc.returncode == 128 + sig, (proc.returncode, err)
    assert "interrupted" in err.strip().splitlines()[-1] and "Traceback" not in err, err
    assert not list(tmp_path.iterdir()), list(tmp_path.iterdir())  # no output, stage, tmp


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_signal_while_writing_the_csv(tmp_path, sig):
    # 100 001 samples: the CSV takes a second or two to write.
    proc = _cli("run", "--case", "case1", "--duration", "50", "--sample-interval", "0.0005",
                "--quiet", "--out", str(tmp_path / "o"), cwd=tmp_path)

    def writing() -> bool:
        return any(".timeseries.csv." in p.name for s in tmp_path.glob(".o.*.tmp")
                   for p in s.iterdir())
    _wait_for(writing)
    proc.send_signal(sig)
    _assert_interrupted(proc, sig, tmp_path)


#: hoisttwin modules that run before the CLI's start-up SIGINT handler exists (boundary.py
#: installs it at its ``_begin_startup()`` line, after its own imports).
_BEFORE_HANDLER = ("hoisttwin/__init__.py", "hoisttwin/version.py", "hoisttwin/cli/__init__.py")


def _before_start_up_handler(err: str) -> bool:
    """Whether ``err`` is Python's own KeyboardInterrupt traceback from before the start-up
    handler existed: in the interpreter's start-up, or in a hoisttwin module that runs before
    the handler (boundary.py above its ``_begin_startup()`` line). 0.1 s after the process
    start ends there on a loaded machine (pytest -n 2 on a contended 2-core machine); the
    interpreter's start-up cannot be protected by any handler of ours."""
    if not err.rstrip().endswith("KeyboardInterrupt"):
        return False
    boundary = (ROOT / "src" / "hoisttwin" / "cli" / "boundary.py").read_text(encoding="utf-8")
    begin = next(i for i, line in enumerate(boundary.splitlines(), 1)
                 if line.startswith("_begin_startup()"))
    ours = [(f, int(n)) for f, n in re.findall(r'File "([^"]+)", line (\d+)', err)
            if "/hoisttwin/" in f]
    if not ours:
        return True
    name, line = ours[-1]
    if name.endswith("hoisttwin/cli/boundary.py"):
        return line < begin
    return name.endswith(_BEFORE_HANDLER)


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.1, 0.2, 0.4])
def test_sigint_during_start_up(tmp_path, delay):
    from conftest import interpreter_start_s

    start = interpreter_start_s()
    proc = _cli("run", "--case", "case1", "--quiet", "--out", str(tmp_path / "o"),
                cwd=tmp_path)
    time.sleep(start + delay)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    if _before_start_up_handler(err):
        pytest.skip(f"SIGINT after {delay} s came before the start-up handler existed (a "
                    "loaded machine): nothing of hoisttwin's to test")
    assert "Traceback" not in err, err
    if proc.returncode == 0:  # finished before the signal: a complete output
        assert (tmp_path / "o" / "summary.json").is_file()
        return
    assert proc.returncode == 130, (proc.returncode, err)
    assert len(err.strip().splitlines()) == 1 and "interrupted" in err
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_sigterm_while_writing_a_report(assets, tmp_path):
    shutil.copytree(assets["run"], tmp_path / "run")
    proc = _cli("report", str(tmp_path / "run"), "--no-static", "--quiet", "--out",
                str(tmp_path / "rep"), cwd=tmp_path)

    def a_figure() -> bool:
        return any(p.suffix == ".png" for s in tmp_path.glob(".rep.*.tmp") for p in s.iterdir())
    _wait_for(a_figure, timeout=120)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


@pytest.mark.slow
def test_sigint_while_comparing(assets, tmp_path):
    _signal_in_the_mujoco_loop(tmp_path, signal.SIGINT, "compare", str(assets["log"]),
                               "--load", "320", "--duration", "30", "--model", "mujoco",
                               "--out", str(tmp_path / "c"))


@pytest.mark.slow
def test_params_to_a_full_disk_is_one_line_exit_4(tmp_path):
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "hoisttwin.cli", "params"], stdout=full,
                              stderr=subprocess.PIPE, text=True)
    assert proc.returncode == 4, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "standard output" in lines[0] and "disk full" in lines[0]


@pytest.mark.slow
def test_params_into_a_closed_pipe_is_silent(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "hoisttwin.cli", "params"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader went away (| head -0)
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert proc.returncode == 141 and err == "", (proc.returncode, err)


@pytest.mark.slow
def test_no_mujoco_log_in_the_current_folder(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "hoisttwin.cli", "run", "--case", "case1",
                           "--model", "mujoco", "--quiet", "--set",
                           "machine.support_stiffness_N_per_m=1e13", "--out", "o"],
                          cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 3, proc.stderr
    assert "QACC" in proc.stderr  # MuJoCo's own words are in the message ...
    assert not list(tmp_path.iterdir())  # ... not in MUJOCO_LOG.TXT here


@pytest.mark.slow
def test_the_make_run_tools_replace_their_outputs(tmp_path):
    """tools/run_thesis.py writes its folders with StagedOutput(overwrite=True): a second
    run replaces the first (checked here on one folder, the way the tool does it)."""
    from hoisttwin.files import StagedOutput

    r = ht.simulate(ht.build_case(case="case1", duration_s=1.0))
    for _ in range(2):
        with StagedOutput(tmp_path / "case1-analytic", overwrite=True) as folder:
            r.save(folder)
    (tmp_path / "case1-analytic" / "animation.mp4").write_bytes(b"old")
    with StagedOutput(tmp_path / "case1-analytic", overwrite=True) as folder:
        r.save(folder)
    assert sorted(p.name for p in (tmp_path / "case1-analytic").iterdir()) == [
        ".hoisttwin-output", "summary.json", "timeseries.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case1-analytic"]
    assert "--overwrite" in (ROOT / "Makefile").read_text(encoding="utf-8")


def test_reliability_doc_lists_the_bounds_of_the_code():
    from hoisttwin.params import bounds_table

    doc = (ROOT / "docs" / "reliability.md").read_text(encoding="utf-8")
    block = doc.split("<!-- bounds:start -->\n", 1)[1].split("\n<!-- bounds:end -->", 1)[0]
    assert block == bounds_table(), (
        "docs/reliability.md is out of date: paste the output of `.venv/bin/python -c "
        "'from hoisttwin.params import bounds_table; print(bounds_table())'` between its "
        "bounds markers")
    assert f"a table of {len(CASES)} hostile invocations" in doc
