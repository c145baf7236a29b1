"""Where the shipped configuration and models live, from a checkout or an install."""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = "iiwa_rl"
_REPO = Path(__file__).resolve().parents[1]


def _prefixes() -> list[Path]:
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return prefixes + [Path(sys.prefix)]


def config_dir() -> Path:
    """``config/`` of a source checkout (preferred, so edits take effect) or
    ``<prefix>/share/iiwa_rl/config`` of an install."""
    if (_REPO / "config").is_dir() and (_REPO / "package.xml").is_file():
        return _REPO / "config"
    for prefix in _prefixes():
        candidate = prefix / "share" / PACKAGE / "config"
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"no config directory found (checked {_REPO / 'config'} and the ament prefixes)")


def repo_root() -> Path | None:
    """The source checkout this code runs from, if it is one."""
    return _REPO if (_REPO / "package.xml").is_file() else None
