"""Shared fixtures. Tests run from the repository root against the source tree."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

import iiwa_rl_sim  # noqa: E402,F401  (registers IiwaReach-v0)
from iiwa_rl_sim.env import IiwaReachEnv  # noqa: E402


@pytest.fixture
def env():
    e = IiwaReachEnv()
    yield e
    e.close()


@pytest.fixture
def bin_dir() -> Path:
    """Folder of this interpreter's console scripts (the venv's bin/)."""
    return Path(sys.executable).parent


@pytest.fixture
def subprocess_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env
