"""A study's ``ledger.json``: which runs were queued, started, resumed, reused, moved
aside, and how each ended, each entry with its time (UTC). The runner and its tasks (Ray
workers, other processes) append to it at once; an exclusive lock makes each append whole.
"""

from __future__ import annotations

import time
from pathlib import Path

from iiwa_rl_policy.fileio import atomic_write_json, read_json

#: The ledger's file name in the study directory.
LEDGER = "ledger.json"


def ledger_add(root: Path, entry: dict) -> None:
    """Append one entry; an exclusive lock (``ledger.json.lock``) makes the read-modify-write
    whole when the runner and its tasks (Ray workers, other processes) write at once."""
    import fcntl

    path = Path(root) / LEDGER
    with open(path.with_name(path.name + ".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        data = read_json(path) or {"entries": []}
        data["entries"].append({"time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), **entry})
        atomic_write_json(path, data, per_process=True)


__all__ = ["LEDGER", "ledger_add"]
