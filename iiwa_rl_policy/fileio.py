"""Files written whole or not at all, and the one JSON encoder for NumPy values and paths.

A reader of a file written here sees the old contents or the new, never half of them: the
bytes go to a temporary file beside the target (same folder, so the same file system),
which is then renamed over it (``os.replace``, atomic on POSIX). A write that fails
leaves the target as it was and removes its temporary file.

* :func:`atomic_write_bytes`, :func:`atomic_write_text`, :func:`atomic_write_json`;
  ``fsync=True`` flushes the data to disk before the rename (a bag's ``metadata.yaml``
  survives a power cut), ``per_process=True`` names the temporary file after this
  process (``<name>.<pid>.tmp``) for a file that several processes replace in turn;
* :func:`atomic_path` for writers that need a file name (a zip, an MCAP file);
* :func:`json_default`, the ``default=`` of every ``json.dumps`` of the code base: NumPy
  arrays as lists, NumPy scalars as Python numbers, paths as strings;
* :func:`read_json`: a JSON file's value, or None when it is absent or unreadable.

Pure: the standard library only (NumPy values are recognised when NumPy is loaded).
"""

from __future__ import annotations

import json
import os
import sys
from contextlib import contextmanager
from pathlib import Path, PurePath
from typing import Any, Iterator


def json_default(o: Any) -> Any:
    """``json.dumps(..., default=json_default)``: NumPy arrays and scalars, paths."""
    np = sys.modules.get("numpy")  # an object can be a NumPy value only once NumPy is loaded
    if np is not None:
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, np.generic):
            return o.item()
    if isinstance(o, PurePath):
        return str(o)
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


@contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp", per_process: bool = False) -> Iterator[Path]:
    """A temporary path beside ``path`` (``<name><suffix>``, or ``<name>.<pid><suffix>``
    with ``per_process``) to write; renamed over ``path`` when the block ends, removed if
    it raises."""
    path = Path(path)
    tmp = path.with_name(f"{path.name}.{os.getpid()}{suffix}" if per_process else path.name + suffix)
    try:
        yield tmp
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)


def atomic_write_bytes(path: str | Path, data: bytes, *, fsync: bool = False, per_process: bool = False) -> None:
    """Write ``data`` to ``path`` atomically (see the module docstring)."""
    with atomic_path(path, per_process=per_process) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            if fsync:
                f.flush()
                os.fsync(f.fileno())


def atomic_write_text(path: str | Path, text: str, *, fsync: bool = False, per_process: bool = False) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"), fsync=fsync, per_process=per_process)


def atomic_write_json(path: str | Path, obj: Any, *, indent: int | None = 2, ensure_ascii: bool = True,
                      newline: bool = False, fsync: bool = False, per_process: bool = False) -> None:
    """Write ``obj`` as JSON (:func:`json_default` for NumPy values and paths) to ``path``
    atomically; ``newline``: end the file with one."""
    text = json.dumps(obj, indent=indent, ensure_ascii=ensure_ascii, default=json_default)
    atomic_write_text(path, text + ("\n" if newline else ""), fsync=fsync, per_process=per_process)


def read_json(path: str | Path) -> Any | None:
    """The value of the JSON file ``path``, or None when it is absent or unreadable."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_json", "atomic_write_text", "json_default", "read_json"]
