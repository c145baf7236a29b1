"""One training run of a study as a child process: ``iiwa-rl train`` with one thread
(``OMP/MKL/OPENBLAS_NUM_THREADS=1``), its output appended to the run's log, the run's lock
file held while it runs; the body of a local pool's job and of a Ray task.

Safe to run again for the same run (a Ray task retried after its node was lost): it waits
for a live trainer of the run to end, then resumes from the run's checkpoint. The trainer
dies with the process that started it (Linux ``PR_SET_PDEATHSIG``), so a retry elsewhere
never trains beside an orphan.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Callable

from iiwa_rl_policy.study.ledger import ledger_add
from iiwa_rl_policy.study.locks import LOCK, lock_pid
from iiwa_rl_policy.study.run_state import has_checkpoint
from iiwa_rl_policy.threads import THREAD_ENV



def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """The trainer gets SIGKILL when the process that started it dies (Linux prctl
    PR_SET_PDEATHSIG): a Ray worker lost with its node takes its run down with it, so the
    retry elsewhere never trains beside an orphan; the run resumes from its checkpoint."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)
    except (OSError, AttributeError):
        pass


class NodeLost(RuntimeError):
    """The Ray node this task ran on is gone (its raylet died): the run was stopped here."""


def run_training(argv: list[str], run_dir: str, log: str, root: str | None = None, key: str | None = None,
                 where: str | None = None, lost: Callable[[], bool] | None = None) -> int:
    """Run one training process with one thread, holding the run's lock file; returns
    its exit status. Used by the local pool and as the Ray task body.

    Safe to run again for the same run (a Ray task retried after its node was lost): it
    waits for a live trainer of the run to end, then trains from the run's checkpoint if it
    has one (``--resume``, whatever ``argv`` said) and, given ``root`` and ``key``, says so in
    the ledger (with ``where``, the node). ``lost()`` (polled every second) says the node is
    gone: the trainer is killed and :class:`NodeLost` raised, so nothing trains on where the
    cluster no longer looks."""
    run_dir_p = Path(run_dir)
    run_dir_p.mkdir(parents=True, exist_ok=True)
    while (pid := lock_pid(run_dir_p / LOCK)) is not None and pid != os.getpid():
        time.sleep(1.0)  # another trainer of this run (an earlier attempt) has not ended yet
    if has_checkpoint(run_dir_p) and "--resume" not in argv:
        argv = [*argv[: argv.index("train") + 1], "--resume", "--out", str(run_dir_p), "--no-progress"]
        if root is not None and key is not None:
            ledger_add(Path(root), {"run": key, "action": "resume (the earlier attempt was lost)",
                                     **({"where": where} if where else {})})
    elif root is not None and key is not None and where:
        ledger_add(Path(root), {"run": key, "action": "running", "where": where})
    env = {**os.environ, **THREAD_ENV}
    with open(log, "ab") as f:
        proc = subprocess.Popen(argv, stdout=f, stderr=subprocess.STDOUT, env=env, start_new_session=True,
                                preexec_fn=_die_with_parent)
        (run_dir_p / LOCK).write_text(json.dumps({"pid": proc.pid, "host": os.uname().nodename,
                                                  "started": time.time(), **({"where": where} if where else {})}))
        try:
            while True:
                try:
                    return proc.wait(timeout=1.0)
                except subprocess.TimeoutExpired:
                    if lost is not None and lost():
                        os.killpg(proc.pid, signal.SIGKILL)
                        proc.wait()
                        raise NodeLost(f"{run_dir}: the node was lost; the run stopped at its last checkpoint")
        except NodeLost:
            raise
        except BaseException:
            proc.send_signal(signal.SIGINT)  # the trainer keeps its last checkpoint
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
            raise
        finally:
            try:
                (run_dir_p / LOCK).unlink()
            except FileNotFoundError:
                pass


__all__ = ["NodeLost", "run_training"]
