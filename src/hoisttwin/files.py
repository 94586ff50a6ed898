"""Writing files safely: atomic renames, outputs written as a unit, JSON-ready values.

The lowest layer of hoisttwin (it imports only :class:`~hoisttwin.params.ParameterError`), so
every layer may use it.

* :func:`write_atomic` writes one file through a temporary name and a rename.
* :class:`StagedOutput` writes a whole output — a folder of files, or a file with its
  companions (a video and its stills) — into a hidden temporary sibling folder and renames it
  into place at the end. Everything that can be checked about the output's name is checked
  when the stage is prepared (before any work is done); on any exception, interrupt included,
  the stage and any parent folder it created are removed, so the output's name never holds a
  half-written result. Signals are blocked during the final renames.
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import math
import os
import secrets
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from hoisttwin.params import ParameterError

__all__ = ["write_atomic", "jsonable", "StagedOutput", "OutputPathError", "OutputError",
           "discard_pending",
           "inside", "same_file", "size_text"]


class OutputPathError(ParameterError):
    """An output name that cannot be used as given (bad input: the CLI exits with 2)."""


class OutputError(OSError):
    """The output cannot be written: permissions, file system, free space (the CLI exits 4)."""


def write_atomic(path: Path, writer: Any, *, binary: bool = False) -> None:
    """Write a file via a temporary file in the same folder and an atomic rename.

    ``writer`` gets the open file (text, UTF-8, or binary with ``binary=True``); bytes may be
    passed instead of a callable. The file gets the permissions the umask allows (mkstemp
    alone would leave 0600).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        mode = "wb" if binary else "w"
        kwargs = {} if binary else {"encoding": "utf-8", "newline": "\n"}
        with os.fdopen(fd, mode, **kwargs) as fh:
            if isinstance(writer, (bytes, bytearray, str)):
                fh.write(writer)
            else:
                writer(fh)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def jsonable(obj: Any) -> Any:
    """Make a nested structure JSON-ready: numpy scalars to Python, non-finite floats to None."""
    return _jsonable(obj)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if hasattr(obj, "item") and hasattr(obj, "dtype") and getattr(obj, "ndim", None) == 0:
        obj = obj.item()  # numpy scalar (numpy is not imported here: this module stays light)
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


# -- paths ------------------------------------------------------------------------------------

def inside(path: str | Path, folder: str | Path) -> bool:
    """Whether ``path`` is ``folder`` or lies below it (both resolved, links followed)."""
    p, f = os.path.realpath(path), os.path.realpath(folder)
    return p == f or p.startswith(f.rstrip(os.sep) + os.sep)


def same_file(a: str | Path, b: str | Path) -> bool:
    """Whether two paths name the same file (resolved; also via hard links if both exist)."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


@contextlib.contextmanager
def _signals_blocked() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP back (delivered on exit) around a few renames."""
    sigs = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


#: Stages prepared and neither committed nor discarded yet (:func:`discard_pending`).
_PENDING: list[StagedOutput] = []


def discard_pending() -> int:
    """Discard every stage still pending (the CLI's error boundary calls it on failure)."""
    n = 0
    while _PENDING:
        _PENDING[-1].discard()
        n += 1
    return n


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class StagedOutput:
    """One command's output, written into a temporary sibling folder and renamed into place.

    Use it as a context manager around the work *and* the writing::

        with StagedOutput("outputs/run1", option="--out") as stage:   # name checked here
            result = simulate(...)
            result.save(stage)                                         # writes stage/...
        # here outputs/run1 holds the complete result, or (on any exception) nothing changed

    Parameters
    ----------
    target : str or Path
        The output: a folder (``kind="folder"``) or a file (``kind="file"``).
    kind : {"folder", "file"}
        A folder is replaced as a whole. A file is written as ``stage / target.name`` together
        with companion files (``companions``, glob patterns of names next to it, e.g. video
        stills); they are moved next to the target at the end, the target last.
    overwrite : bool
        Replace an existing output. Without it an existing non-empty folder (or an existing
        file, or companion) is refused. With it, a folder is still refused if it holds
        sub-folders (other than ``own_subfolders``), the current working folder or one of
        ``inputs`` — it does not look like
        the output of one command, and replacing it would destroy more than that.
    inputs : iterable of path
        Files and folders the command reads; none may be (inside) what the output replaces.
    option : str
        The option's name in messages (``--out``).
    own_subfolders : iterable of str
        Names of sub-folders the command writes itself (``traction-tests``: ``runs``).
    expected_bytes : float, optional
        Estimated size of the output; refused (:class:`OutputError`) if the file system has
        less free space than that.

    Raises
    ------
    OutputPathError
        The name cannot be used (empty, ``.``/``..``, inside a file, exists, an input inside).
    OutputError
        The folder cannot be created or written, or the disk is too full.
    """

    def __init__(self, target: str | Path, *, kind: str = "folder", overwrite: bool = False,
                 inputs: Iterable[str | Path] = (), option: str = "--out",
                 expected_bytes: float | None = None,
                 companions: Iterable[str] = (), own_subfolders: Iterable[str] = ()) -> None:
        if kind not in ("folder", "file"):
            raise ValueError(f"kind = {kind!r}: expected 'folder' or 'file'")
        self.text = str(target)
        self.kind = kind
        self.overwrite = overwrite
        self.inputs = [str(i) for i in inputs if i is not None and str(i) != ""]
        self.option = option
        self.expected_bytes = expected_bytes
        self.companions = tuple(companions)
        #: Sub-folder names the command itself writes (e.g. ``runs``): an output holding only
        #: these sub-folders (with files, no deeper folders) may still be replaced.
        self.own_subfolders = tuple(own_subfolders)
        self.target = Path(os.path.abspath(self.text)) if self.text.strip() else Path()
        self.path: Path | None = None  #: the stage folder while prepared
        self._created: list[Path] = []  # parent folders we made, outermost first
        self.committed = False

    # -- checks ------------------------------------------------------------------------------
    def _bad(self, what: str) -> OutputPathError:
        return OutputPathError(f"{self.option} {self.text!r}: {what}")

    def check(self) -> None:
        """Check the name (no side effects); :meth:`prepare` calls it."""
        text = self.text
        if not text.strip():
            raise self._bad("empty name: expected a "
                            + ("folder" if self.kind == "folder" else "file") + " name")
        name = os.path.basename(os.path.normpath(text))
        if text.rstrip("/").endswith(("/.", "/..")) or name in ("", ".", "..") \
                or os.path.normpath(text) in (".", "..", os.sep):
            raise self._bad("expected a name of its own (not '.', '..' or '/'): the output "
                            "replaces it as a whole")
        if "\0" in text:
            raise self._bad("contains a NUL character")
        target = self.target
        anc = target.parent
        while not os.path.lexists(anc):
            anc = anc.parent
        if not anc.is_dir():
            raise self._bad(f"'{anc}' is a file, not a folder: expected a path whose parent "
                            "folders are folders")
        if self.kind == "folder":
            self._check_folder(target)
        else:
            self._check_file(target)

    def _check_folder(self, target: Path) -> None:
        for i in self.inputs:
            if os.path.lexists(target) and inside(i, target):
                raise self._bad(f"the input {i!r} is inside it: the output would replace its "
                                "own input (choose another output name)")
        if not os.path.lexists(target):
            return
        if not target.is_dir():
            raise self._bad("exists and is not a folder: expected a folder name")
        try:
            entries = list(os.scandir(target))
        except OSError as exc:
            raise OutputError(exc.errno, f"{self.option} {self.text!r}: cannot read the "
                                         f"existing folder ({exc.strerror})") from None
        if not entries:
            return  # an empty folder is replaced as it is
        if not self.overwrite:
            raise self._bad(f"exists and holds {len(entries)} file(s): pass --overwrite to "
                            "replace it as a whole, or choose a new name")
        cwd = os.getcwd()
        if inside(cwd, target):
            raise self._bad("is (or holds) the current folder: refusing to replace it")
        if os.path.ismount(target) or os.path.realpath(target) == os.path.realpath(
                os.path.expanduser("~")):
            raise self._bad("is a mount point or the home folder: refusing to replace it")
        subs = [e.name for e in entries if e.is_dir(follow_symlinks=False)
                and not self._own_subfolder(target / e.name)]
        if subs:
            raise self._bad(f"holds the sub-folder {subs[0]!r}: not the output of one "
                            "command; refusing to replace it (remove it yourself)")

    def _own_subfolder(self, path: Path) -> bool:
        """``path`` is a sub-folder this command writes: its name is one of
        :attr:`own_subfolders` and it holds folders of files only (two levels, no deeper)."""
        if path.name not in self.own_subfolders or path.is_symlink():
            return False
        for sub in path.iterdir():
            if sub.is_symlink() or (sub.is_dir() and any(x.is_dir() for x in sub.iterdir())):
                return False
        return True

    def _existing_files(self, target: Path) -> list[Path]:
        found = [target] if os.path.lexists(target) else []
        if self.companions and target.parent.is_dir():
            for e in os.scandir(target.parent):
                if any(fnmatch.fnmatchcase(e.name, pat) for pat in self.companions):
                    found.append(Path(e.path))
        return found

    def _check_file(self, target: Path) -> None:
        if self.text.endswith(os.sep):
            raise self._bad("ends with '/': expected a file name")
        if target.is_dir():
            raise self._bad("is a folder: expected a file name")
        existing = self._existing_files(target)
        for i in self.inputs:
            for f in [target, *existing]:
                if same_file(i, f):
                    raise self._bad(f"the output would replace the input {i!r}")
        if existing and not self.overwrite:
            what = "exists" if existing[0] == target else f"'{existing[0].name}' exists"
            raise self._bad(f"{what}: pass --overwrite to replace it, or choose a new name")

    def _check_space(self, folder: Path) -> None:
        if not self.expected_bytes:
            return
        try:
            st = os.statvfs(folder)
        except OSError:
            return
        free = st.f_bavail * st.f_frsize
        if st.f_blocks == 0:
            return  # a pseudo file system (/proc): creating the folder will tell
        if free < self.expected_bytes:
            raise OutputError(errno.ENOSPC, f"{self.option} {self.text!r}: the output needs "
                                            f"about {size_text(self.expected_bytes)}, the disk "
                                            f"has {size_text(free)} free")

    # -- life cycle --------------------------------------------------------------------------
    def prepare(self) -> Path:
        """Check the name and create the (empty) stage folder; returns the folder to write."""
        self.check()
        parent = self.target.parent
        anc = parent
        while not anc.exists():
            anc = anc.parent
        self._check_space(anc)
        with _signals_blocked():
            where = parent
            try:
                missing = []
                p = parent
                while not p.exists():
                    missing.append(p)
                    p = p.parent
                for folder in reversed(missing):
                    where = folder
                    os.mkdir(folder)
                    self._created.append(folder)
                where = parent
                # (The name is cut: a stage of a 250-character name must still fit 255.)
                stage = tempfile.mkdtemp(prefix=f".{self.target.name[:100]}.", suffix=".tmp",
                                         dir=parent)
                os.chmod(stage, 0o777 & ~_umask())
            except OSError as exc:
                self._remove_created()
                what = f"cannot create a folder in '{where}'" if where == parent else \
                    f"cannot create the folder '{where}'"
                raise OutputError(exc.errno or errno.EIO, f"{self.option} {self.text!r}: "
                                  f"{what} ({exc.strerror or exc})") from None
            self.path = Path(stage)
            _PENDING.append(self)
        return self.path

    def file(self) -> Path:
        """For ``kind="file"``: the path to write the target to inside the stage."""
        if self.path is None:
            raise RuntimeError("StagedOutput.file() before prepare()")
        return self.path / self.target.name

    def commit(self) -> Path:
        """Rename the stage into place (replacing an existing output); returns the target."""
        if self.path is None:
            raise RuntimeError("StagedOutput.commit() before prepare()")
        target = self.target
        with _signals_blocked():
            try:
                if self.kind == "folder":
                    self._commit_folder(target)
                else:
                    self._commit_file(target)
            except OSError as exc:
                self.discard()
                raise OutputError(exc.errno or errno.EIO,
                                  f"{self.option} {self.text!r}: cannot move the output into "
                                  f"place ({exc.strerror or exc})") from None
            self.committed = True
            self.path = None
            if self in _PENDING:
                _PENDING.remove(self)
        return target

    def _commit_folder(self, target: Path) -> None:
        stage = self.path
        old = None
        if os.path.lexists(target):
            old = target.with_name(f".{target.name[:100]}.{secrets.token_hex(4)}.old")
            os.rename(target, old)
        try:
            os.rename(stage, target)
        except OSError:
            if old is not None:
                os.rename(old, target)
            raise
        if old is not None:
            if old.is_symlink():
                old.unlink()  # a link to a folder was replaced, not the folder it named
            else:
                shutil.rmtree(old, ignore_errors=True)

    def _commit_file(self, target: Path) -> None:
        stage = self.path
        made = sorted(os.listdir(stage))
        # Stale companions of an earlier output would mix with the new ones.
        if self.overwrite:
            for f in self._existing_files(target):
                if f != target and f.name not in made:
                    f.unlink(missing_ok=True)
        for name in [n for n in made if n != target.name] + \
                [n for n in made if n == target.name]:
            os.replace(stage / name, target.parent / name)
        os.rmdir(stage)

    def discard(self) -> None:
        """Remove the stage and the parent folders it created (idempotent)."""
        with _signals_blocked():
            if self.path is not None:
                shutil.rmtree(self.path, ignore_errors=True)
                self.path = None
            self._remove_created()
            if self in _PENDING:
                _PENDING.remove(self)

    def _remove_created(self) -> None:
        for folder in reversed(self._created):
            with contextlib.suppress(OSError):
                os.rmdir(folder)
        self._created = []

    def __enter__(self) -> Path:
        return self.prepare()

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


def size_text(n: float) -> str:
    """A byte count for messages: ``127 kB``, ``3.1 GB``."""
    for unit, f in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= f:
            return f"{n / f:.3g} {unit}"
    return f"{n:.0f} bytes"
