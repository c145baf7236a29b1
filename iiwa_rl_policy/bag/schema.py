"""Message definitions: ROS type names, ``ros2msg`` schema text as rosbag2 writes it, type hashes."""

from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path
from typing import Iterable, Sequence

from .errors import MessageDefinitionError


SCHEMA_ENCODING = "ros2msg"
_DELIMITER = "=" * 80 + "\n"
_PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 "
    "string wstring".split()
)
# A field's type at the start of a line: "pkg/Type", "Type", "Type[]", "Type[3]", "Type[<=3]".
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
# Bounded strings ("string<=10 name") are primitives too.
_BOUNDED = re.compile(r"(?:^|\n)\s*w?string<=\d+")


def normalize_type(type_name: str) -> str:
    """``pkg/Name`` or ``pkg/msg/Name`` -> ``pkg/msg/Name``."""
    parts = type_name.strip().split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and all(parts):
        return type_name.strip()
    raise MessageDefinitionError(f"not a ROS message type name: {type_name!r}")


def share_directories(extra: Iterable[str | Path] = ()) -> list[Path]:
    """Folders searched for ``<pkg>/msg/<Name>.msg``: ``extra``, every
    ``AMENT_PREFIX_PATH`` entry's ``share/``, then this interpreter's ``share/``."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    dirs = [Path(p) for p in extra] + [Path(p) / "share" for p in prefixes]
    dirs.append(Path(sys.prefix) / "share")
    out: list[Path] = []
    for d in dirs:
        if d not in out:
            out.append(d)
    return out


def _find_interface_file(type_name: str, suffix: str, dirs: Sequence[Path]) -> Path | None:
    pkg, ns, name = normalize_type(type_name).split("/")
    for d in dirs:
        path = d / pkg / ns / f"{name}{suffix}"
        if path.is_file():
            return path
    return None


def _msg_dependencies(text: str, package: str) -> set[str]:
    """Field types of a ``.msg`` text that are messages, as rosbag2 spells them."""
    deps = set()
    for match in _FIELD_TYPE.finditer(_BOUNDED.sub("\n", text)):
        typ = match.group(1)
        if typ in _PRIMITIVES:
            continue
        deps.add(typ if "/" in typ else f"{package}/{typ}")
    return deps


def message_definition(type_name: str, share_dirs: Sequence[Path] | None = None) -> str:
    """The ``ros2msg`` schema text of a type, as rosbag2 writes it into MCAP.

    The type's own ``.msg`` text comes first; every message type it depends on
    (recursively, each once, depth first, sorted by name) follows, each preceded by a line
    of 80 ``=`` and a line ``MSG: pkg/Name``.

    Raises:
        MessageDefinitionError: a ``.msg`` file is missing under ``share_dirs``.
    """
    dirs = share_directories() if share_dirs is None else list(share_dirs)
    seen: set[str] = set()

    def load(name: str) -> str:
        path = _find_interface_file(name, ".msg", dirs)
        if path is None:
            raise MessageDefinitionError(
                f"no .msg definition for {name} under {', '.join(map(str, dirs))} "
                "(set AMENT_PREFIX_PATH to the prefix that installs it)"
            )
        return path.read_text(encoding="utf-8")

    def append(name: str, depth: int) -> str:
        if depth > 50:
            raise MessageDefinitionError(f"definition of {type_name} nests too deeply")
        text = load(name)
        package = normalize_type(name).split("/")[0]
        for dep in sorted(_msg_dependencies(text, package)):
            if dep in seen:
                continue
            seen.add(dep)
            text += "\n" + _DELIMITER + f"MSG: {dep}\n" + append(dep, depth + 1)
        return text

    return append(type_name, 0)


def type_description_hash(type_name: str, share_dirs: Sequence[Path] | None = None) -> str:
    """The type's ``RIHS01_...`` hash from its installed ``.json`` description ('' if none)."""
    dirs = share_directories() if share_dirs is None else list(share_dirs)
    path = _find_interface_file(type_name, ".json", dirs)
    if path is None:
        return ""
    try:
        hashes = json.loads(path.read_text(encoding="utf-8"))["type_hashes"]
    except (ValueError, KeyError):
        return ""
    full = normalize_type(type_name)
    return next((h["hash_string"] for h in hashes if h.get("type_name") == full), "")
