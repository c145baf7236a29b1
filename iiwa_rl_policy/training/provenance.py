"""Where a run came from (``run_info.json``): the git revision of the code, package
versions, Python, the machine and its CPU, the command and the start time (UTC).

The revision is the checkout's ``HEAD`` (``-dirty`` when tracked files differ from it); an
installed package reports the checkout it was started from, or None outside one.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Any

from iiwa_rl_policy.training.config import TrainConfig


def git_revision(mark_dirty: bool = False) -> str | None:
    """The checkout's ``git rev-parse HEAD`` (with ``-dirty`` appended when ``mark_dirty``
    and a tracked file differs), or None where git or the checkout is missing."""
    from iiwa_rl_sim.paths import repo_root

    root = repo_root() or Path.cwd()  # an installed package: the checkout it was started from
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10).stdout.strip() or None
        if rev and mark_dirty:
            dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                                   capture_output=True, text=True, timeout=10).stdout.strip()
            rev = f"{rev}{'-dirty' if dirty else ''}"
    except (OSError, subprocess.SubprocessError):
        return None
    return rev


def run_info(cfg: TrainConfig) -> dict[str, Any]:
    """``run_info.json`` of a run starting now with ``cfg``."""
    versions = {}
    for pkg in ("torch", "stable_baselines3", "gymnasium", "pybullet", "numpy", "iiwa_rl"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return {
        "seed": cfg.seed,
        "algo": cfg.algo,
        "profile": cfg.profile,
        "git_revision": git_revision(mark_dirty=True),
        "versions": versions,
        "python": platform.python_version(),
        "machine": f"{platform.machine()} {os.cpu_count()} cpus",
        "cpu": cpu_model(),  # wall times differ 2x between the CPUs this project has run on
        "command": " ".join(sys.argv),
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def cpu_model() -> str | None:
    """The CPU's model name (``/proc/cpuinfo``), or None where it cannot be read."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


__all__ = ["cpu_model", "git_revision", "run_info"]
