"""The command line's error boundary: every failure is one line on stderr and an exit code.

:func:`guard` runs a command and turns what can go wrong into one line on stderr and a
documented exit code (``docs/reliability.md``):

====  =====================================================================================
code  meaning
====  =====================================================================================
0     success
1     ``crosscheck`` only: the models differ beyond a tolerance
2     bad input (option, file, value, output name); nothing was written
3     the simulation failed or diverged; nothing was written
4     I/O error or lack of resources (cannot create or write, disk full, out of memory)
70    unexpected internal error (one line, plus ``run with --debug for the traceback``)
130   interrupted by SIGINT (Ctrl-C); 129 SIGHUP, 143 SIGTERM (128 + the signal's number)
141   standard output closed early (e.g. ``hoisttwin params | head -1``), silently
====  =====================================================================================

While a command runs, SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted` in the main
thread, so that every ``finally`` and context manager runs: staged outputs
(:class:`hoisttwin.files.StagedOutput`) remove their temporary folder. A second signal
during that clean-up is ignored (the clean-up finishes). The handler also sets the flag of
:mod:`hoisttwin.interrupt`, which stepping loops poll (an exception raised inside a C
callback is swallowed). From the module's import until a command runs, a signal ends the
process at once with 128 + its number and one line; after the command (while the
interpreter exits) likewise. Python warnings raised by a
command are collected and printed as one line each after a success, dropped after a
failure (the error line says what went wrong).

This module imports nothing heavy: the parser's start-up time is a test.
"""

from __future__ import annotations

# Only light modules (the interpreter has loaded most of them already): the handlers for a
# signal during start-up are installed right below, before any heavy import.
import contextlib
import errno
import os
import signal
import sys
import warnings
from collections.abc import Callable, Iterator

from hoisttwin import interrupt
from hoisttwin.interrupt import Interrupted

SIGNALS = interrupt.SIGNALS
#: (typing.Any is not imported: it costs milliseconds of start-up; ``object`` says as much.)
_state: dict[str, object] = {"signum": None, "late": False, "committed_before": 0,
                             "ending": False}


def _in_main_thread() -> bool:
    # threading is imported only if something started a thread (or imported it): without it,
    # this is the only thread. (Importing it would cost milliseconds of start-up.)
    threading = sys.modules.get("threading")
    return threading is None or threading.current_thread() is threading.main_thread()


# Already installed by the package facade in the hoisttwin process; here for a caller that
# imports the command line in-process (hoisttwin.cli's import ends the start-up again).
interrupt.begin_startup()

__all__ = ["EXIT_OK", "EXIT_USAGE", "EXIT_SIMULATION", "EXIT_IO", "EXIT_INTERNAL",
           "EXIT_INTERRUPTED", "EXIT_PIPE", "Interrupted", "guard", "take_debug",
           "one_line", "handle_signals", "end_startup", "end_process"]

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_SIMULATION = 3
EXIT_IO = 4
EXIT_INTERNAL = 70
EXIT_INTERRUPTED = 130
EXIT_PIPE = 141
DEBUG_FLAG = "--debug"


def one_line(text: object) -> str:
    """A message on one line: whitespace (newlines included) collapsed, never empty."""
    line = " ".join(str(text).split())
    return line or "(no message)"


def take_debug(argv: list[str]) -> bool:
    """Remove every ``--debug`` from ``argv`` (before ``--``); whether there was one."""
    end = argv.index("--") if "--" in argv else len(argv)
    found = DEBUG_FLAG in argv[:end]
    if found:
        argv[:end] = [a for a in argv[:end] if a != DEBUG_FLAG]
    return found


def end_startup() -> None:
    """Give the signals their previous handlers back (called when ``hoisttwin.cli`` is
    imported; a command then installs its own, :func:`handle_signals`)."""
    interrupt.end_startup()


def _committed() -> int:
    files = sys.modules.get("hoisttwin.files")
    return files.committed_count() if files is not None else 0


def written_in_place(describe: Callable[[], str | None]) -> None:
    """Declare that the running command writes its output in place (a sweep, which resumes):
    after an interrupt, ``describe()`` says what is left (None: nothing yet), instead of
    "nothing written"."""
    _state["in_place"] = describe


def _after_text(before: int) -> str:
    """What an interrupt left: nothing, an output that was already complete, or what a
    command writing in place says it left."""
    if _committed() > before:
        return "after the output was complete (it is kept)"
    describe = _state.get("in_place")
    if callable(describe):
        with contextlib.suppress(Exception):  # the message must not fail
            text = describe()
            if text:
                return str(text)
    return "nothing written"


def _on_signal(signum: int, _frame: object) -> None:
    if _state.get("ending"):
        # The command has ended and the process is leaving the boundary (its context
        # managers exit before the late handler is installed): raised here, the interrupt
        # would escape the boundary as a traceback. End as a late signal does.
        _late_signal(signum, _frame)
    if _state["signum"] is not None:
        return  # already unwinding: let the clean-up finish (the deadline bounds it)
    _state["signum"] = signum
    _arm_deadline(signum)
    # The flag first: raised inside a callback of C code the exception may be swallowed;
    # the loop's next interrupt.check() (and the output's commit) raise it again. Inside
    # interrupt.deferred() nothing is raised here at all.
    if interrupt.request(signum):
        raise Interrupted(signum)


#: How long (s) the clean-up after a signal may take before the process ends without it.
#: The promise (docs/reliability.md §4) is an end within 2 s of the signal, and a signal can
#: be lost for a while: raised inside a C callback it is swallowed until the next poll of
#: the flag, which a library's long loop may not reach (1 trial in 80 of ``fmu``, 1 in 80 of
#: ``identify``: 5 s); C code may also hang. Past the deadline a thread removes the pending
#: stages, runs the hard-stop clean-ups (:func:`hoisttwin.interrupt.at_hard_stop`), prints
#: the same one line and ends the process with 128 + the signal. Not shorter: a clean-up
#: that finishes in time keeps what it must (``live`` its samples so far; the slowest
#: measured took 1.51 s on a loaded machine).
STOP_DEADLINE_S = 1.75


def _arm_deadline(signum: int) -> None:
    """Start the stop deadline (the ``hoisttwin`` process only: an in-process caller
    keeps its process)."""
    if not _state["late"] or _state.get("deadline") is not None:
        return
    import threading  # only now: not paid for at start-up

    _state["report_lock"] = threading.Lock()
    timer = threading.Timer(STOP_DEADLINE_S, _deadline_passed, args=(signum,))
    timer.daemon = True
    _state["deadline"] = timer
    timer.start()


def _deadline_passed(signum: int) -> None:
    """The clean-up after ``signum`` has not ended the process in time: end it now."""
    files = sys.modules.get("hoisttwin.files")
    if files is not None:
        with contextlib.suppress(Exception):
            files.discard_pending(timeout_s=0.2)
    interrupt.run_hard_stop()
    lock = _state["report_lock"]
    lock.acquire()  # held to the end: the main thread prints nothing more
    code = _state.get("reported")
    if code is None:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
        with contextlib.suppress(OSError):
            os.write(2, f"hoisttwin: interrupted ({signal.Signals(signum).name}); "
                        f"{_after_text(_state['committed_before'])}\n".encode())
        code = 128 + signum
    os._exit(int(code))  # type: ignore[arg-type]


def _report(prefix: str, message: str, code: int) -> int:
    """Print the interrupted command's line once (not if the deadline has printed it)."""
    lock = _state.get("report_lock")
    if lock is None:
        _print_error(prefix, message)
        return code
    with lock:  # type: ignore[attr-defined]
        _print_error(prefix, message)
        _state["reported"] = code
    return code


def _late_signal(signum: int, _frame: object) -> None:
    """A signal after the command ended (while the interpreter exits): 128 + the signal, one
    line, never a traceback or death by the signal."""
    with contextlib.suppress(Exception):
        sys.stdout.flush()
    with contextlib.suppress(OSError):
        os.write(2, f"hoisttwin: interrupted ({signal.Signals(signum).name}) as the command "
                    f"ended; {_after_text(_state['committed_before'])}\n"
                 .encode())
    os._exit(128 + signum)


def _unraisable(hook: Callable[[object], object]) -> Callable[[object], None]:
    """An unraisable-exception hook that drops the interrupt swallowed inside a C callback.

    Raised inside a ctypes callback (numba's cache notifier while the compiled MuJoCo
    callback loads, measured: 1 signal in 40 into ``synth``), the exception is swallowed and
    Python printed "Exception ignored on calling ctypes callback function" with its
    traceback: 8 lines on stderr. The flag still ends the command (the loop's check), with
    its one line; anything else goes to the previous hook.
    """
    def drop_interrupts(info: object) -> None:
        if isinstance(getattr(info, "exc_value", None), KeyboardInterrupt):
            return
        hook(info)

    return drop_interrupts


@contextlib.contextmanager
def handle_signals(*, late: bool = False) -> Iterator[None]:
    """Install the interrupting handlers for SIGINT, SIGTERM, SIGHUP; restore them after.

    With ``late=True`` (the ``hoisttwin`` process itself, not a caller in-process) they are
    not restored but replaced by a handler that exits with 128 + the signal at once: a signal
    while the interpreter shuts down must not end in a traceback or a death by the signal.
    """
    if not _in_main_thread():
        yield
        return
    _state["signum"] = None
    _state["ending"] = False
    _state["deadline"] = None
    _state["reported"] = None
    interrupt.clear()
    old_hook = sys.unraisablehook
    sys.unraisablehook = _unraisable(old_hook)
    old = {s: signal.getsignal(s) for s in SIGNALS}
    for s in SIGNALS:
        if old[s] is signal.SIG_IGN and s == signal.SIGHUP:
            continue  # started under nohup: keep ignoring hang-ups
        signal.signal(s, _on_signal)
    try:
        yield
    finally:
        if not late:  # the process itself keeps it: a signal may still come as it exits
            sys.unraisablehook = old_hook
        for s, h in old.items():
            if late and not (h is signal.SIG_IGN and s == signal.SIGHUP):
                signal.signal(s, _late_signal)
            else:
                signal.signal(s, h if h is not None else signal.SIG_DFL)


def _print_traceback() -> None:
    import traceback  # only with --debug: not paid for at start-up

    traceback.print_exc()


def _print_error(prefix: str, message: str) -> None:
    with contextlib.suppress(OSError, ValueError):
        print(f"hoisttwin: {prefix}{one_line(message)}", file=sys.stderr, flush=True)


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush cannot fail again."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


class _StdoutError(OSError):
    """Writing to standard output failed (a full disk, a closed pipe)."""


class _GuardedStdout:
    """Standard output, with its write errors tagged as :class:`_StdoutError`."""

    def __init__(self, stream: object) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except OSError as exc:
            raise _StdoutError(exc.errno, exc.strerror) from None

    def flush(self) -> None:
        try:
            self._stream.flush()
        except OSError as exc:
            raise _StdoutError(exc.errno, exc.strerror) from None

    def __getattr__(self, name: str) -> object:
        return getattr(self._stream, name)


@contextlib.contextmanager
def _guarded_stdout() -> Iterator[None]:
    old = sys.stdout
    sys.stdout = _GuardedStdout(old)
    try:
        yield
    finally:
        sys.stdout = old


def _os_message(exc: OSError) -> str:
    from hoisttwin.files import OutputError

    if isinstance(exc, OutputError):
        return str(exc.strerror)
    what = exc.strerror or str(exc)
    if exc.errno == errno.ENOSPC:
        what = "no space left on the device (disk full)"
    if exc.filename:
        return f"{exc.filename}: {what}"
    return what


def _classify(exc: BaseException) -> tuple[int, str, str]:
    """(exit code, prefix, message) of an exception."""
    from hoisttwin.files import OutputPathError
    from hoisttwin.params import ParameterError

    if isinstance(exc, (ParameterError, OutputPathError)):
        return EXIT_USAGE, "error: ", str(exc)
    sim_error = _simulation_error_class()
    if (sim_error is not None and isinstance(exc, sim_error)) or (
            isinstance(exc, RuntimeError) and type(exc).__module__.startswith("hoisttwin.plant")):
        # A failed run: SimulationError, or any RuntimeError a backend raises (the car left
        # the shaft, the solver gave up).
        return EXIT_SIMULATION, "error: ", str(exc)
    if isinstance(exc, MemoryError):
        return EXIT_IO, "error: ", ("out of memory: the run needs more memory than is "
                                    "available (shorten --duration, raise --sample-interval)")
    if isinstance(exc, OSError):
        return EXIT_IO, "error: ", _os_message(exc)
    name = type(exc).__name__
    return (EXIT_INTERNAL, "internal error: ",
            f"{name}: {one_line(exc)} (run with --debug for the traceback)")


def _simulation_error_class() -> type | None:
    # The class lives in the plant layer (with numpy); only look it up if it was imported,
    # so that a failing parser or a fast command pays nothing for it.
    mod = sys.modules.get("hoisttwin.plant.health")
    return getattr(mod, "SimulationError", None) if mod is not None else None


def end_process(code: int) -> None:
    """End the ``hoisttwin`` process with ``code`` now: flush, run the exit functions, exit.

    The interpreter's own shutdown (tearing down numpy, MuJoCo, numba) takes a while and
    gives the signals their default action back first, so a signal then killed the process
    (−2, −15) or printed a traceback; this ends it before that, with :func:`_late_signal`
    still answering a signal (128 + its number). Files are closed by their ``with`` blocks;
    standard output and error are flushed here.
    """
    import atexit

    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    with contextlib.suppress(Exception):
        atexit._run_exitfuncs()  # noqa: SLF001 - the documented hooks, run while we can
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(code)


def guard(command: Callable[[], int], *, debug: bool = False, process: bool = False) -> int:
    """Run ``command()`` behind the error boundary.

    Returns the command's own exit code (0, or 1 for a failed ``crosscheck``); every failure
    raises ``SystemExit`` with its code after printing its one line (as argparse does), so
    that ``sys.exit(main())`` and in-process callers see the same codes. ``process``: this is
    the ``hoisttwin`` process itself, which ends after the command (signals then exit at
    once, :func:`handle_signals`).
    """
    _state["late"] = process
    code = _guarded(command, debug)
    if code not in (EXIT_OK, 1):
        raise SystemExit(code)
    return code


def _guarded(command: Callable[[], int], debug: bool) -> int:
    try:
        return _run(command, debug)
    finally:
        # A stage the command prepared but did not commit (it failed, or was interrupted):
        # remove it. Loaded only if a command used it (files is light anyway).
        files = sys.modules.get("hoisttwin.files")
        if files is not None:
            files.discard_pending()


def _run(command: Callable[[], int], debug: bool) -> int:
    before = _committed()
    _state["committed_before"] = before
    _state["in_place"] = None
    with handle_signals(late=bool(_state["late"])), _guarded_stdout(), \
            warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            code = int(command() or 0)
            sys.stdout.flush()  # a full disk or a closed pipe shows here at the latest
            interrupt.check()  # a signal swallowed inside a C callback ends here at the latest
            # From here a signal to the process ends it at once (_late_signal): the command
            # is over, only the boundary's context managers are still to exit.
            _state["ending"] = bool(_state["late"])
        except SystemExit as exc:  # fail() and argparse: already printed their line
            return exc.code if isinstance(exc.code, int) else EXIT_USAGE
        except KeyboardInterrupt as exc:
            signum = _state["signum"] or getattr(exc, "signum", signal.SIGINT)
            if debug:
                _print_traceback()
            return _report("", f"interrupted ({signal.Signals(signum).name}); "
                               f"{_after_text(before)}", 128 + int(signum))
        except BaseException as exc:  # noqa: BLE001 - the boundary: classify everything
            if debug:
                _print_traceback()
            if _state["signum"] is not None:  # a failure caused by the interrupt itself
                return _report("", f"interrupted ({signal.Signals(_state['signum']).name}); "
                                   f"{_after_text(before)}", 128 + int(_state["signum"]))
            if isinstance(exc, _StdoutError):
                _silence_stdout()
                if exc.errno == errno.EPIPE:
                    return EXIT_PIPE  # the reader went away (| head): not an error
                _print_error("error: ", f"cannot write to standard output: {_os_message(exc)}")
                return EXIT_IO
            code, prefix, message = _classify(exc)
            _print_error(prefix, message)
            return code
        for w in caught:
            _print_error("warning: ", f"{w.category.__name__}: {w.message}")
    return code
