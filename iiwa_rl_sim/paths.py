"""The one way to find the package's files (``config/``, the bundled model), from a source
checkout, an editable install or a regular one, whatever the working directory.

- A source checkout or an editable install: the files beside the code — the repository
  holding this package (it has ``package.xml``), so edits take effect at once.
- A regular install (``pip install .``, ``colcon build``): ``<prefix>/share/iiwa_rl/``, where
  ``setup.py`` installs them, under each ``AMENT_PREFIX_PATH`` entry (a ROS workspace) and then
  the interpreter's ``sys.prefix`` (a virtual environment).

Nothing here depends on the working directory: a relative path a user passes stays theirs
to resolve; the package's own files resolve through :func:`data_dir`.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = "iiwa_rl"
_REPO = Path(__file__).resolve().parents[1]

#: The bundled model, relative to :func:`data_dir` (``iiwa-rl up``'s and the policy node's
#: default policy).
BUNDLED_MODEL = "models/curriculum_sac_her_deploy/best_model.zip"


def _prefixes() -> list[Path]:
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return prefixes + [Path(sys.prefix)]


def repo_root() -> Path | None:
    """The source checkout this code runs from (a checkout or an editable install), if it is one."""
    return _REPO if (_REPO / "package.xml").is_file() else None


def data_dir() -> Path:
    """The folder holding ``config/`` (and ``models/`` where the bundled model is installed):
    the source checkout, else the first ``<prefix>/share/iiwa_rl`` that has ``config/``."""
    root = repo_root()
    if root is not None and (root / "config").is_dir():
        return root
    for prefix in _prefixes():
        candidate = prefix / "share" / PACKAGE
        if (candidate / "config").is_dir():
            return candidate
    looked = [str(_REPO)] + [str(p / "share" / PACKAGE) for p in _prefixes()]
    raise FileNotFoundError(f"the iiwa_rl package files are not installed (looked in {', '.join(looked)}); "
                            "reinstall the package (bash scripts/setup.sh)")


def config_dir() -> Path:
    """``config/`` of the checkout or the install."""
    return data_dir() / "config"


def data_file(relative: str | Path) -> Path:
    """A file of the package, ``relative`` to :func:`data_dir` (it may not exist)."""
    return data_dir() / relative


def bundled_model() -> Path | None:
    """The bundled model's ``.zip`` (:data:`BUNDLED_MODEL`), or None where it is not there."""
    try:
        path = data_file(BUNDLED_MODEL)
    except FileNotFoundError:
        return None
    return path if path.is_file() else None


__all__ = ["BUNDLED_MODEL", "PACKAGE", "bundled_model", "config_dir", "data_dir", "data_file", "repo_root"]
