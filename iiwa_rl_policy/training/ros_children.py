"""The nodes a ``RosReachEnv`` starts as child processes: each from a parameter file in a
temporary folder of its own, its output to a log there (or to a file given), on the env's
DDS domain (:func:`iiwa_rl_sim.ros.launcher.start`: loopback only, stopped with its
parent); and the last lines of a log, for the messages that say why a child is gone.
"""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path
from typing import NamedTuple

from iiwa_rl_sim.ros import launcher


class ChildNode(NamedTuple):
    """A node started by :func:`start_node`: its folder (removed with the object), log and process."""

    folder: tempfile.TemporaryDirectory
    log: Path
    proc: subprocess.Popen


def start_node(node: str, params_yaml: str, domain_id: int, *, prefix: str, params_name: str,
               log_name: str, log: str | Path | None = None) -> ChildNode:
    """Start ``node`` (a name of :data:`iiwa_rl_sim.ros.launcher.NODES`) with ``params_yaml``
    written to ``<folder>/<params_name>``; its output goes to ``log``, or ``<folder>/<log_name>``."""
    folder = tempfile.TemporaryDirectory(prefix=prefix)
    params = Path(folder.name) / params_name
    params.write_text(params_yaml)
    log_path = Path(log or Path(folder.name) / log_name)
    return ChildNode(folder, log_path, launcher.start(launcher.node_command(node, params_file=params), domain_id,
                                                      log_path))


def tail(log: Path, lines: int = 3) -> str:
    """The last ``lines`` lines of ``log``, joined by " | " (or why there are none)."""
    try:
        return " | ".join(log.read_text(errors="replace").strip().splitlines()[-lines:]) or "(no output)"
    except OSError:
        return "(no log)"


__all__ = ["ChildNode", "start_node", "tail"]
