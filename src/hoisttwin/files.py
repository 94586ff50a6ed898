"""Writing files safely: atomic renames, JSON-ready values.

The lowest layer of hoisttwin: it imports nothing from the package, so every layer may use it.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_atomic", "jsonable"]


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
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
