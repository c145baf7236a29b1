"""Start and stop the stack's node processes — pure Python, no rclpy.

Used by ``iiwa-rl up``, the ROS env, the benchmarks and the tests, so all of them start
the *installed* executables (``<prefix>/lib/<pkg>/<exe>``, what ``ros2 run`` runs) with
their ``config/*.yaml``, the loopback-only DDS environment of :mod:`iiwa_rl_sim.ros.dds`,
and a parent-death signal, so no child outlives its parent even if the parent is killed.
An editable install (``pip install -e .``) installs no ``lib/`` executables; the node's
module is run instead (``python -m iiwa_rl_sim.sim_node``: the same ``main()``), see
:func:`node_program`.
"""

from __future__ import annotations

import ctypes
import importlib.util
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from iiwa_rl_sim.ros import dds
from iiwa_rl_sim.paths import config_dir

#: node name -> (ROS package, executable, config file)
NODES: dict[str, tuple[str, str, str]] = {
    "sim": ("iiwa_rl_sim", "sim_node", "sim.yaml"),
    "policy": ("iiwa_rl_policy", "policy_node", "policy.yaml"),
    "curriculum": ("iiwa_rl_curriculum", "curriculum_node", "curriculum.yaml"),
}

_PR_SET_PDEATHSIG = 1


def executable(node: str, prefix: str | None = None) -> Path:
    """The installed executable of ``node`` (``sim``, ``policy``, ``curriculum``)."""
    pkg, exe, _ = NODES[node]
    path = Path(prefix or sys.prefix) / "lib" / pkg / exe
    if not path.is_file():
        raise FileNotFoundError(f"{path} is not installed; run scripts/setup.sh")
    return path


def node_module(node: str) -> str:
    """The module whose ``main()`` is ``node``'s executable, e.g. ``iiwa_rl_sim.sim_node``."""
    pkg, exe, _ = NODES[node]
    return f"{pkg}.{exe}"


def node_program(node: str, prefix: str | None = None) -> list[str]:
    """The start of ``node``'s argv: ``[python, <prefix>/lib/<pkg>/<exe>]`` when that is
    installed (a regular install: what ``ros2 run`` runs), else ``[python, -m, <module>]``
    when the module is importable (an editable install, ``pip install -e .``, puts no
    executables under ``lib/``; the module runs the same ``main()``).

    Raises FileNotFoundError (saying what to do) when neither is there.
    """
    try:
        return [sys.executable, str(executable(node, prefix))]
    except FileNotFoundError as missing:
        module = node_module(node)
        try:
            spec = importlib.util.find_spec(module)
        except ModuleNotFoundError:  # its package is missing too
            spec = None
        if spec is None:
            raise FileNotFoundError(f"{missing}; nor is its module {module} importable") from None
        return [sys.executable, "-m", module]


def node_command(node: str, params: Mapping[str, object] | None = None, params_file: str | Path | None = None,
                 extra: Sequence[str] = (), prefix: str | None = None) -> list[str]:
    """argv for ``node`` (:func:`node_program`) with its config YAML (or ``params_file``),
    ``-p`` overrides and ``extra`` program arguments (e.g. ``--model``)."""
    cfg = Path(params_file) if params_file else config_dir() / NODES[node][2]
    argv = [*node_program(node, prefix), *extra, "--ros-args", "--params-file", str(cfg)]
    for key, value in (params or {}).items():
        argv += ["-p", f"{key}:={_param_text(value)}"]
    return argv


def _param_text(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_param_text(v) for v in value) + "]"
    if isinstance(value, float):
        if value != value:
            return ".nan"  # YAML's spelling; repr's "nan" would arrive as a string
        if value in (float("inf"), float("-inf")):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    return str(value)  # a str is YAML text, as on a command line: "'101'" for the string 101


def _die_with_parent() -> None:  # pragma: no cover - runs in the child
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


def start(argv: Sequence[str], domain_id: int, log: str | Path | None = None, env: Mapping[str, str] | None = None) -> subprocess.Popen:
    """Start ``argv`` on DDS domain ``domain_id`` (loopback only), in its own session, with
    stdout+stderr to ``log`` (a file) or piped; it gets SIGTERM if this process dies.

    Call it from a thread that lives as long as the child should: Linux sends the
    parent-death signal when the *thread* that forked exits.
    """
    child_env = dds.child_environment(domain_id, env)
    out = open(log, "w") if log else subprocess.PIPE
    try:
        return subprocess.Popen(
            list(argv), env=child_env, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            start_new_session=True, preexec_fn=_die_with_parent, text=True,
        )
    finally:
        if log:
            out.close()


def stop(procs: Iterable[subprocess.Popen], timeout: float = 5.0) -> list[int | None]:
    """Stop processes: SIGINT (clean shutdown), then SIGTERM, then SIGKILL; returns codes."""
    procs = list(procs)
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        alive = [p for p in procs if p.poll() is None]
        if not alive:
            break
        for p in alive:
            try:
                p.send_signal(sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait
        for p in alive:
            try:
                p.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    return [p.poll() for p in procs]


def pid_alive(pid: int) -> bool:
    """True if ``pid`` exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False


__all__ = ["NODES", "executable", "node_command", "node_module", "node_program", "pid_alive", "start", "stop"]
