"""The ``hoisttwin`` logger: where progress lines go.

Every progress line of the package (simulation time reached, report steps, rendered frames,
replication runs, traction tests, mode positions, files written by ``compare``) is a
:mod:`logging` record at INFO on a child of the logger ``hoisttwin`` (``hoisttwin.plant.
sampling``, ``hoisttwin.viz.report``, …), with the text it had when it was printed.

* The command line shows them on stderr, one line each, as before; ``--quiet`` silences them
  (:func:`cli_logging`, used by ``hoisttwin.cli.main``).
* In the Python API a function asked for ``progress=True`` logs them; if the ``hoisttwin``
  logger has no handler of its own, :func:`progress_logger` gives it one that writes the bare
  message to stderr, so progress shows as it always did. An application that routes logging
  itself adds its own handler to ``hoisttwin`` (then none is added) or raises its level.

The sweep's status line (:class:`hoisttwin.analysis.sweep.ProgressLine`) is not a log: on a
terminal it rewrites itself in place.
"""

from __future__ import annotations

import contextlib
import logging
import sys
from collections.abc import Iterator
from typing import Any

__all__ = ["LOGGER_NAME", "StderrHandler", "progress_logger", "cli_logging"]

#: The package's logger; every module logs on a child of it (``logging.getLogger(__name__)``).
LOGGER_NAME = "hoisttwin"


class StderrHandler(logging.StreamHandler):  # type: ignore[type-arg]
    """Write each record's bare message to the ``sys.stderr`` of the moment of the call.

    A plain ``StreamHandler`` keeps the stream it was made with; looking it up per record
    follows a redirected stderr (pytest's capture, ``contextlib.redirect_stderr``).
    """

    def __init__(self) -> None:
        super().__init__()
        self.setFormatter(logging.Formatter("%(message)s"))

    @property  # type: ignore[override]
    def stream(self) -> Any:  # noqa: D102
        return sys.stderr

    @stream.setter
    def stream(self, value: Any) -> None:  # the base class sets it; stderr is looked up
        pass

    def flush(self) -> None:  # noqa: D102 - progress must show while a command runs
        with contextlib.suppress(AttributeError, ValueError):
            sys.stderr.flush()


def _ensure_handler() -> logging.Logger:
    base = logging.getLogger(LOGGER_NAME)
    if not base.handlers:
        base.addHandler(StderrHandler())
    if base.level == logging.NOTSET:
        base.setLevel(logging.INFO)
    return base


def progress_logger(name: str) -> logging.Logger:
    """The logger for the progress lines of module ``name`` (a child of ``hoisttwin``).

    Called when progress was asked for: it gives ``hoisttwin`` a stderr handler and the level
    INFO if it has none (module docstring).
    """
    _ensure_handler()
    return logging.getLogger(name)


@contextlib.contextmanager
def cli_logging(quiet: bool) -> Iterator[logging.Logger]:
    """Progress lines on stderr while a command runs (none with ``quiet``); then as before.

    The command line is the application: it sets the handler and level of ``hoisttwin`` for
    the command and restores both afterwards (``main`` may run many times in one process).
    """
    base = logging.getLogger(LOGGER_NAME)
    handlers, level = list(base.handlers), base.level
    _ensure_handler()
    base.setLevel(logging.WARNING if quiet else logging.INFO)
    try:
        yield base
    finally:
        for h in list(base.handlers):
            if h not in handlers:
                base.removeHandler(h)
        base.setLevel(level)
