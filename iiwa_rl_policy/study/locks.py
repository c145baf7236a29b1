"""Which process owns a run of a study, and a lock one process takes.

* a run folder's ``study.lock`` (JSON: ``pid``, ``host``, start time) names the trainer the
  runner started; :func:`lock_owner` also finds a trainer started another way (by hand,
  by another runner) from its command line (:mod:`.processes`);
* :func:`claim` takes a lock file for this process with a hard link (atomic, never seen
  empty): two robustness processes on one study never score one model twice, and a lock
  whose process is gone is taken over.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from iiwa_rl_policy.fileio import read_json
from iiwa_rl_policy.study.processes import pid_alive, training_pid
from iiwa_rl_policy.study.spec import StudyError

#: The lock file in a run folder while the runner's trainer runs.
LOCK = "study.lock"


def lock_owner(run_dir: Path) -> int | None:
    """PID of the live process training this run, or None: the study's lock file, else
    any process on this host whose command line trains into this directory (a run
    started by hand or by ``scripts/train_queue.sh`` is never started twice)."""
    return lock_pid(run_dir / LOCK) or training_pid(Path(run_dir))


def lock_pid(lock: Path) -> int | None:
    """PID of the live process a lock file (JSON with ``pid``) names, or None."""
    pid = int((read_json(lock) or {}).get("pid", -1))
    return pid if pid > 0 and pid_alive(pid) else None


def claim(lock: Path) -> int | None:
    """Take ``lock`` for this process (a hard link, atomic): None when taken, else the PID of the live
    process that holds it (two robustness processes on one study never score one model
    twice). A lock whose process is gone is taken over."""
    mine = lock.with_name(f"{lock.name}.{os.getpid()}")
    mine.write_text(json.dumps({"pid": os.getpid(), "host": os.uname().nodename}))
    try:
        for _ in range(2):
            try:
                os.link(mine, lock)  # atomic, fails if it exists: a lock is never seen empty
                return None
            except FileExistsError:
                pid = lock_pid(lock)
                if pid is not None and pid != os.getpid():
                    return pid
                lock.unlink(missing_ok=True)  # stale: its process ended without removing it
        raise StudyError(f"cannot take {lock}: another process keeps replacing it")
    finally:
        mine.unlink(missing_ok=True)


__all__ = ["LOCK", "claim", "lock_owner", "lock_pid"]
