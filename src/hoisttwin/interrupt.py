"""The interrupt flag: a signal the command line caught, for long loops to poll.

The command line's handler (:mod:`hoisttwin.cli.boundary`) raises :class:`Interrupted` in
the main thread when SIGINT, SIGTERM or SIGHUP arrives, so that every clean-up runs. Raised
inside a callback that C code calls (MuJoCo's control callback through ctypes or numba), the
exception is swallowed ("Exception ignored on calling ctypes callback function") and the run
would go on. So the handler also sets a flag here:

* :func:`interrupted` says whether (and by which signal) the command was interrupted;
* :func:`check` raises :class:`Interrupted` if it was — a stepping loop calls it between
  chunks, :class:`hoisttwin.files.StagedOutput` before it moves an output into place (so a
  swallowed signal never lets an output appear);
* inside :func:`deferred` the handler only sets the flag (nothing is raised inside a
  callback); the loop's next :func:`check` raises.

It also holds the handlers for a signal during start-up (:func:`begin_startup`): until a
command runs, a signal ends the ``hoisttwin`` process at once with 128 + its number and one
line (nothing can have been written yet). The package facade installs them first thing when
the process is the command line (:func:`is_cli_process`), before anything else is imported.

Only the standard library; every layer may import it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Iterator

__all__ = ["Interrupted", "interrupted", "check", "deferred", "request", "clear",
           "SIGNALS", "begin_startup", "end_startup", "is_cli_process", "at_hard_stop",
           "run_hard_stop", "defer_heavy_imports", "HEAVY_PACKAGES"]

#: The signals that interrupt a command cleanly.
SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(KeyboardInterrupt):
    """A command was interrupted by a signal (``signum``); clean-up runs as for Ctrl-C."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_state: dict[str, int | None] = {"signum": None, "deferring": 0}


def interrupted() -> int | None:
    """The signal that interrupted the command, or None."""
    return _state["signum"]


def check() -> None:
    """Raise :class:`Interrupted` if a signal was caught (a few ns when none was)."""
    signum = _state["signum"]
    if signum is not None:
        raise Interrupted(signum)


def request(signum: int) -> bool:
    """Record a caught signal; whether the handler should raise now (not :func:`deferred`)."""
    if _state["signum"] is None:
        _state["signum"] = signum
    return not _state["deferring"]


def clear() -> None:
    """Forget a caught signal (the command line does before each command)."""
    _state["signum"] = None


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """While inside, a caught signal only sets the flag; :func:`check` (and the exit) raise."""
    _state["deferring"] = (_state["deferring"] or 0) + 1
    try:
        yield
    finally:
        _state["deferring"] = max((_state["deferring"] or 1) - 1, 0)
    check()


# -- the hard stop ----------------------------------------------------------------------------
#: Quick clean-ups to run if the command line ends the process without unwinding (its stop
#: deadline, :mod:`hoisttwin.cli.boundary`): innermost last.
_hard_stop: list = []


@contextlib.contextmanager
def at_hard_stop(cleanup: object) -> Iterator[None]:
    """While inside, ``cleanup()`` (quick, no locks) also runs if the process is ended
    without unwinding — the clean-up a ``finally`` would do (a sweep's lock file)."""
    _hard_stop.append(cleanup)
    try:
        yield
    finally:
        with contextlib.suppress(ValueError):
            _hard_stop.remove(cleanup)


def run_hard_stop() -> None:
    """Run the :func:`at_hard_stop` clean-ups, innermost first; errors are ignored."""
    while _hard_stop:
        cleanup = _hard_stop.pop()
        with contextlib.suppress(Exception):
            cleanup()  # type: ignore[operator]


# -- start-up ---------------------------------------------------------------------------------
#: Handlers replaced by :func:`begin_startup` (signal -> previous handler), or None.
_startup: dict[int, object] | None = None


def is_cli_process() -> bool:
    """Whether this process is the command line: ``hoisttwin …``, ``python -m hoisttwin[.cli]``.

    Read from the interpreter's own command line (``sys.orig_argv``), so a program that
    imports hoisttwin keeps its signal handlers untouched.
    """
    argv = list(getattr(sys, "orig_argv", None) or [])
    for i, a in enumerate(argv[1:], start=1):
        if a == "-m":
            return i + 1 < len(argv) and argv[i + 1] in ("hoisttwin", "hoisttwin.cli")
        if a.startswith("-m"):
            return a[2:] in ("hoisttwin", "hoisttwin.cli")
        if not a.startswith("-"):
            return os.path.basename(a) == "hoisttwin"  # the console script
    return False


def _startup_signal(signum: int, _frame: object) -> None:
    """A signal while the command line is still importing: nothing to clean up, no traceback."""
    with contextlib.suppress(OSError, ValueError):
        os.write(2, f"hoisttwin: interrupted ({signal.Signals(signum).name}) during start-up; "
                    "nothing written\n".encode())
    os._exit(128 + signum)


def begin_startup() -> None:
    """Install the start-up handlers (idempotent; main thread only).

    Only over the default handlers: an embedding program's handler stays, and a hang-up
    ignored under ``nohup`` stays ignored. In the ``hoisttwin`` process an ignored SIGINT
    (a background job of a non-interactive shell) is taken over as the command's handler
    takes it over: hoisttwin answers SIGINT from its first line to its last.
    """
    global _startup
    if _startup is not None:
        return
    threading = sys.modules.get("threading")  # not imported: this is the only thread
    if threading is not None and threading.current_thread() is not threading.main_thread():
        return
    saved: dict[int, object] = {}
    for s in SIGNALS:
        h = signal.getsignal(s)
        if (h is signal.default_int_handler or h is signal.SIG_DFL
                or (h is signal.SIG_IGN and s == signal.SIGINT and is_cli_process())):
            saved[s] = h
            signal.signal(s, _startup_signal)
    _startup = saved


# -- imports of C extensions ----------------------------------------------------------------
#: Packages whose import runs C extension initialisers that report an exception themselves:
#: an interrupt raised inside ``import numpy`` made numpy (or an extension importing it)
#: print its own "ImportError: … failed to import" before hoisttwin's line.
HEAVY_PACKAGES = frozenset({"numpy", "scipy", "mujoco", "numba", "llvmlite", "matplotlib",
                            "PIL", "pandas", "pyarrow", "dask", "distributed", "asyncua",
                            "cryptography", "fmpy", "pythonfmu", "mediapy", "tqdm"})


class _DeferringLoader:
    """A loader that runs the real one's ``exec_module`` inside :func:`deferred`."""

    def __init__(self, loader: object) -> None:
        self._loader = loader

    def create_module(self, spec: object) -> object:
        return self._loader.create_module(spec)  # type: ignore[attr-defined]

    def exec_module(self, module: object) -> None:
        with deferred():  # a signal now sets the flag; raised when the import is whole
            self._loader.exec_module(module)  # type: ignore[attr-defined]

    def __getattr__(self, name: str) -> object:  # resources, get_data, is_package, …
        return getattr(self._loader, name)


class _DeferringFinder:
    """A meta-path finder that hands the top-level :data:`HEAVY_PACKAGES` to
    :class:`_DeferringLoader` (it finds them through the rest of ``sys.meta_path``)."""

    def __init__(self, names: frozenset[str]) -> None:
        self.names = names

    def find_spec(self, name: str, path: object = None, target: object = None) -> object:
        if name not in self.names:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(name, path, target)
            if spec is not None:
                if getattr(spec, "loader", None) is not None and hasattr(spec.loader,
                                                                         "exec_module"):
                    spec.loader = _DeferringLoader(spec.loader)
                return spec
        return None


def defer_heavy_imports(names: frozenset[str] = HEAVY_PACKAGES) -> None:
    """While ``names`` import (their whole package ``__init__``), signals only set the flag;
    the import statement raises :class:`Interrupted` once the import is whole (the
    ``hoisttwin`` process; idempotent)."""
    if not any(isinstance(f, _DeferringFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _DeferringFinder(names))


def end_startup() -> None:
    """Give the signals their previous handlers back (a command then installs its own)."""
    global _startup
    for s, h in (_startup or {}).items():
        if signal.getsignal(s) is _startup_signal:
            signal.signal(s, h)  # type: ignore[arg-type]
    _startup = None
