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

Only the standard library; every layer may import it.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator

__all__ = ["Interrupted", "interrupted", "check", "deferred", "request", "clear"]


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
