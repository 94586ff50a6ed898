"""Reading inputs and writing outputs safely: bounded regular files, atomic renames, outputs
written as a unit, JSON-ready values.

The lowest layer of hoisttwin (it imports only :class:`~hoisttwin.errors.ParameterError`), so
every layer may use it.

* :func:`open_input` / :func:`read_input` open a file the user gave only if it is a regular
  file of bounded size: a named pipe (which would block forever), a device (which never ends)
  or a folder is refused with one line, before anything is read.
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
import stat
import tempfile
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, BinaryIO

from hoisttwin import interrupt
from hoisttwin.errors import ParameterError

__all__ = ["write_atomic", "jsonable", "StagedOutput", "OutputPathError", "OutputError",
           "discard_pending", "open_input", "read_input", "check_name_lengths",
           "OUTPUT_MARKER", "is_marked_output", "write_marker", "is_empty_dir",
           "committed_count",
           "inside", "same_file", "size_text"]


# -- inputs -----------------------------------------------------------------------------------

def _file_kind(mode: int) -> str:
    """What a non-regular file is, in words for a message."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def open_input(path: str | Path, where: str, *, max_bytes: int, expected: str,
               hint: str = "") -> BinaryIO:
    """Open a file the user gave for reading (binary), if it is a regular file of bounded size.

    Parameters
    ----------
    path : str or Path
        The file (links are followed).
    where : str
        How messages name it, e.g. ``scenario file 'x.toml'``.
    max_bytes : int
        Largest size accepted, bytes.
    expected : str
        What the file should be, for messages (``a TOML file ...``).
    hint : str
        Added to the message of a file that cannot be opened (what could be meant instead).

    Returns
    -------
    file
        Open in binary mode, positioned at the start; the caller closes it.

    Raises
    ------
    ParameterError
        The file is missing or unreadable, a folder, a named pipe, a device or a socket, or
        larger than ``max_bytes`` — one line naming it and what was expected.
    """
    text = os.fspath(path)
    extra = f"; {hint}" if hint else ""
    if "\0" in str(text):
        raise ParameterError(f"{where}: the name contains a NUL character: expected {expected}")
    # stat first: opening a FIFO blocks until a writer comes, opening a device may act.
    try:
        st = os.stat(text)
    except OSError as exc:
        raise ParameterError(f"{where}: cannot read ({exc.strerror or exc}{extra})") from None
    if not stat.S_ISREG(st.st_mode):
        raise ParameterError(f"{where}: is {_file_kind(st.st_mode)}: expected {expected}")
    try:
        # O_NONBLOCK: if the name was swapped for a FIFO since the stat, the open still
        # returns at once (and fstat refuses it below).
        fd = os.open(text, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0)
                     | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ParameterError(f"{where}: cannot read ({exc.strerror or exc}{extra})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ParameterError(f"{where}: is {_file_kind(st.st_mode)}: expected {expected}")
        if st.st_size > max_bytes:
            raise ParameterError(f"{where}: larger than {size_text(max_bytes)} "
                                 f"({size_text(st.st_size)}): expected {expected}")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_input(path: str | Path, where: str, *, max_bytes: int, expected: str,
               hint: str = "") -> bytes:
    """The bytes of a regular file of at most ``max_bytes`` (:func:`open_input`'s checks).

    A file that grows beyond ``max_bytes`` while it is read is refused too.
    """
    with open_input(path, where, max_bytes=max_bytes, expected=expected, hint=hint) as fh:
        try:
            raw = fh.read(max_bytes + 1)
        except OSError as exc:
            raise ParameterError(f"{where}: cannot read ({exc.strerror or exc})") from None
    if len(raw) > max_bytes:
        raise ParameterError(f"{where}: larger than {size_text(max_bytes)}: expected "
                             f"{expected}")
    return raw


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


#: Longest name of one path component, bytes (NAME_MAX of Linux file systems), and of a
#: whole path (PATH_MAX less the terminating NUL).
NAME_MAX_BYTES = 255
PATH_MAX_BYTES = 4095


def check_name_lengths(text: str | Path, option: str) -> None:
    """Refuse a path with a component longer than 255 bytes or longer than 4095 bytes in all.

    The file system would refuse it only when the output is moved into place, after all the
    work; this finds it before any.

    Raises
    ------
    OutputPathError
        Naming the option, the component and the limit.
    """
    raw = os.fsencode(os.path.abspath(os.fspath(text)))
    if len(raw) > PATH_MAX_BYTES:
        raise OutputPathError(f"{option} {str(text)[:60]!r}…: the path is {len(raw)} bytes: "
                              f"expected at most {PATH_MAX_BYTES} bytes")
    for part in raw.split(b"/"):
        if len(part) > NAME_MAX_BYTES:
            shown = os.fsdecode(part)
            raise OutputPathError(f"{option} {str(text)[:60]!r}…: the name {shown[:40]!r}… is "
                                  f"{len(part)} bytes: expected at most {NAME_MAX_BYTES} "
                                  "bytes per folder or file name")


def is_empty_dir(path: str | Path) -> bool:
    """Whether ``path`` is a folder without entries (False if it cannot be read)."""
    try:
        with os.scandir(path) as it:
            return next(it, None) is None
    except OSError:
        return False


#: Hidden file in every output folder hoisttwin wrote (a run, a report, a sweep …): the final
#: rename replaces a folder that appeared while a command ran only if it carries this mark.
OUTPUT_MARKER = ".hoisttwin-output"


def is_marked_output(folder: str | Path) -> bool:
    """Whether ``folder`` is an output folder hoisttwin wrote (it holds :data:`OUTPUT_MARKER`)."""
    try:
        return stat.S_ISREG(os.lstat(os.path.join(os.fspath(folder), OUTPUT_MARKER)).st_mode)
    except OSError:
        return False


def write_marker(folder: str | Path, what: str) -> None:
    """Mark ``folder`` as written by hoisttwin (:data:`OUTPUT_MARKER`; ``what`` wrote it)."""
    import json

    from hoisttwin.version import __version__

    body = json.dumps({"tool": f"hoisttwin {__version__}", "output": what}) + "\n"
    write_atomic(Path(folder) / OUTPUT_MARKER, body)


def _rename_noreplace(src: Path, dst: Path) -> None:
    """Rename ``src`` to ``dst`` only if ``dst`` does not exist (FileExistsError otherwise).

    Linux's renameat2(RENAME_NOREPLACE) makes the test and the rename one step, so two
    commands finishing at once cannot both win; where it is missing (another system, a file
    system without it) the test and the rename are two steps.
    """
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        renameat2 = None
    if renameat2 is not None:
        at_fdcwd, rename_noreplace = -100, 1
        if renameat2(at_fdcwd, os.fsencode(src), at_fdcwd, os.fsencode(dst),
                     rename_noreplace) == 0:
            return
        err = ctypes.get_errno()
        if err not in (errno.EINVAL, errno.ENOSYS, errno.EPERM):
            raise OSError(err, os.strerror(err), str(dst))
    if os.path.lexists(dst):
        raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(dst))
    os.rename(src, dst)


#: Outputs committed in this process (the CLI tells an interrupt after the output was
#: complete from one before).
_COMMITTED = [0]


def committed_count() -> int:
    """How many outputs :class:`StagedOutput` has moved into place in this process."""
    return _COMMITTED[0]


#: Held while a stage is renamed into place or removed: the command line's stop deadline
#: (:func:`hoisttwin.cli.boundary`) discards pending stages from another thread, and must
#: never remove a stage that is being moved into place (it would empty the output).
_STAGE_LOCK = threading.RLock()


@contextlib.contextmanager
def _signals_blocked() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP back (delivered on exit) around a few renames, and
    the stage lock."""
    sigs = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
    with _STAGE_LOCK:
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


def discard_pending(timeout_s: float | None = None) -> int:
    """Discard every stage still pending (the CLI's error boundary calls it on failure).

    ``timeout_s``: give up (returning −1) if a stage is still being moved into place or
    removed by another thread after that long (the stop deadline's call).
    """
    if timeout_s is not None:
        if not _STAGE_LOCK.acquire(timeout=timeout_s):
            return -1
        try:
            return discard_pending()
        finally:
            _STAGE_LOCK.release()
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
        Files and folders the command reads; none may be (inside) what the output replaces,
        and a folder output may not lie inside an input folder.
    option : str
        The option's name in messages (``--out``).
    own_subfolders : iterable of str
        Names of sub-folders the command writes itself (``traction-tests``: ``runs``).
    expected_bytes : float, optional
        Estimated size of the output; refused (:class:`OutputError`) if the file system has
        less free space than that.

    The target is resolved (a symlinked ``--out`` is judged and replaced as what it names).
    :meth:`commit` marks a folder output as hoisttwin's (:data:`OUTPUT_MARKER`) and never
    replaces an output that appeared after :meth:`prepare` checked the name (another writer,
    the user's files) — with ``overwrite``, one that carries the mark.

    Raises
    ------
    OutputPathError
        The name cannot be used (empty, ``.``/``..``, a name over 255 bytes, inside a file,
        exists, an input inside, inside an input folder), or (at :meth:`commit`) an output
        appeared under it meanwhile.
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
        # Resolved: a symlinked --out is judged (and replaced) as the folder it names, and
        # an input reached through a link is still found to be inside it.
        self.target = Path(os.path.realpath(os.path.abspath(self.text))) \
            if self.text.strip() and "\0" not in self.text else Path()
        self.path: Path | None = None  #: the stage folder while prepared
        #: (device, inode, was empty) of the target when checked; None if it did not exist.
        self._seen: tuple[int, int, bool] | None = None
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
        check_name_lengths(text, self.option)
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
        if os.path.lexists(target) and not target.is_dir():
            raise self._bad("exists and is not a folder: expected a folder name")
        for i in self.inputs:
            if inside(i, target):
                raise self._bad(f"the input {i!r} is inside it: the output would replace its "
                                "own input (choose another output name)")
            if os.path.isdir(i) and inside(target, i):
                raise self._bad(f"is inside the input folder {i!r}: the output would change "
                                "its own input (choose an output outside it)")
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
        self._seen = self._identity(self.target)
        return self.path

    @staticmethod
    def _identity(target: Path) -> tuple[int, int, bool] | None:
        try:
            st = os.lstat(target)
        except OSError:
            return None
        empty = stat.S_ISDIR(st.st_mode) and is_empty_dir(target)
        return st.st_dev, st.st_ino, empty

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
        try:
            # A signal swallowed on its way (raised inside a C callback) still stops the
            # output from appearing.
            interrupt.check()
        except BaseException:
            self.discard()
            raise
        with _signals_blocked():
            try:
                if self.kind == "folder":
                    self._commit_folder(target)
                else:
                    self._commit_file(target)
            except OutputPathError:
                self.discard()
                raise
            except OSError as exc:
                self.discard()
                raise OutputError(exc.errno or errno.EIO,
                                  f"{self.option} {self.text!r}: cannot move the output into "
                                  f"place ({exc.strerror or exc})") from None
            self.committed = True
            _COMMITTED[0] += 1
            self.path = None
            if self in _PENDING:
                _PENDING.remove(self)
        return target

    def _appeared(self, target: Path) -> bool:
        """Whether ``target`` is not what :meth:`prepare` checked: it appeared, was replaced
        or (an empty folder then) filled since — another writer, or the user's files."""
        now = self._identity(target)
        if now is None:
            return False
        if self._seen is None or now[:2] != self._seen[:2]:
            return not now[2]  # an empty folder that appeared is used as it is
        return self._seen[2] and not now[2]

    def _refuse_appeared(self, target: Path) -> None:
        if not self.overwrite:
            raise self._bad("appeared while this command ran (another command writing the "
                            "same output?): refusing to replace it; the result of this one "
                            "was discarded (pass --overwrite, or choose a new name)")
        if not is_marked_output(target):
            raise self._bad("appeared while this command ran and was not written by "
                            f"hoisttwin (no {OUTPUT_MARKER}): refusing to replace it")

    def _commit_folder(self, target: Path) -> None:
        stage = self.path
        write_marker(stage, self.option)
        old = None
        if self._appeared(target):
            self._refuse_appeared(target)
        if os.path.lexists(target) and not (self._identity(target) or (0, 0, False))[2]:
            old = target.with_name(f".{target.name[:100]}.{secrets.token_hex(4)}.old")
            os.rename(target, old)
        try:
            if old is None and not os.path.isdir(target):
                try:
                    _rename_noreplace(stage, target)
                except FileExistsError:  # another writer got there first, just now
                    self._refuse_appeared(target)
                    raise
            else:
                os.rename(stage, target)  # over the moved-away name, or an empty folder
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
            if self.overwrite:
                os.replace(stage / name, target.parent / name)
                continue
            try:  # checked when prepared; another writer may have made it since
                _rename_noreplace(stage / name, target.parent / name)
            except FileExistsError:
                raise self._bad(f"'{name}' appeared while this command ran (another command "
                                "writing the same output?): refusing to replace it (pass "
                                "--overwrite, or choose a new name)") from None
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
