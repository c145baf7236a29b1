"""Processes on this host as a study sees them, read from ``/proc``: whether one is alive
(not a zombie), and which one trains into a run folder (its command line names
``train ... --out DIR``), so a run started by hand or by another runner is never started
twice. Linux only; elsewhere no process is found training.
"""

from __future__ import annotations

import os
from pathlib import Path


def pid_alive(pid: int) -> bool:
    """A process that exists and is not a zombie (an exited child nobody reaped yet)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True
    return state not in ("Z", "X")


def training_pid(run_dir: Path) -> int | None:
    """PID of a process on this host whose command line trains into ``run_dir``
    (``... train ... --out run_dir``, a relative ``--out`` read from its working directory), or None."""
    targets = {str(run_dir), str(run_dir.resolve())}
    for entry in Path("/proc").iterdir() if Path("/proc").is_dir() else ():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        args = [a.decode(errors="replace") for a in argv]
        if "train" in args and "--out" in args:
            i = args.index("--out")
            if i + 1 < len(args):
                out = Path(args[i + 1])
                if not out.is_absolute():
                    try:
                        out = Path(os.readlink(entry / "cwd")) / out
                    except OSError:
                        continue
                if str(out) in targets or str(out.resolve()) in targets:
                    return int(entry.name)
    return None


__all__ = ["pid_alive", "training_pid"]
