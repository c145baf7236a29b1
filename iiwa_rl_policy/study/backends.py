"""Where a study's runs train: :class:`LocalBackend` (K child processes of this one, slots
shared with runs another process trains) or :class:`RayBackend` (one Ray task a run, on a
local Ray kept on 127.0.0.1 or a cluster). Both start each run with
:func:`~iiwa_rl_policy.study.train_process.run_training` and report each start and exit as
it happens, so a record survives a runner killed half-way.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from pathlib import Path
from typing import Any, Callable

from iiwa_rl_policy.study.locks import lock_owner
from iiwa_rl_policy.study.spec import RunSpec, StudyError
from iiwa_rl_policy.study.train_process import NodeLost, run_training
from iiwa_rl_policy.threads import THREAD_ENV


class LocalBackend:
    """K runs at once as child processes of this one. Runs of the study that another
    process is training (``busy``: their directories) hold a slot until they end, so the
    machine never runs more than K."""

    def __init__(self, jobs: int, busy: list[Path] | None = None, poll_s: float = 30.0) -> None:
        self.jobs = int(jobs)
        self.busy = list(busy or [])
        self.poll_s = float(poll_s)

    def run_all(self, tasks: list[tuple[RunSpec, list[str], Path, Path]], report: Callable[[str], None],
                on_start: Callable[[RunSpec], None] = lambda spec: None,
                on_exit: Callable[[RunSpec, int], None] = lambda spec, rc: None) -> dict[str, int]:
        """Runs ``tasks``; ``on_start``/``on_exit`` are called (in this thread) as each run
        is launched and as it ends, so a record survives a runner killed half-way."""
        results: dict[str, int] = {}
        with ThreadPoolExecutor(max_workers=self.jobs) as pool:
            pending: dict[Future, RunSpec] = {}
            queue = list(tasks)
            while queue or pending:
                self.busy = [d for d in self.busy if lock_owner(d)]
                while queue and len(pending) + len(self.busy) < self.jobs:
                    spec, argv, run_dir, log = queue.pop(0)
                    report(f"started  {spec.key}")
                    on_start(spec)
                    pending[pool.submit(run_training, argv, str(run_dir), str(log))] = spec
                if not pending:
                    time.sleep(self.poll_s)  # only runs of another process hold the slots
                    continue
                done, _ = wait(pending, timeout=self.poll_s if self.busy else None, return_when=FIRST_COMPLETED)
                for fut in done:
                    spec = pending.pop(fut)
                    results[spec.key] = fut.result()
                    report(f"finished {spec.key} (exit {results[spec.key]})")
                    on_exit(spec, results[spec.key])
        return results


def is_loopback(address: str | None) -> bool:
    """A Ray address on this host's loopback (``127.x.y.z:port``, ``localhost:port``), or None."""
    if not address:
        return True
    host = address.rsplit(":", 1)[0].strip("[]")
    return host == "localhost" or host.startswith("127.") or host == "::1"


def _single_host_ray(ray) -> None:
    """Keep Ray on 127.0.0.1. Ray replaces 127.0.0.1 / localhost — in an address to connect
    to and as a node's IP — by the machine's outward IP unless it runs in its single-host
    mode (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, read at import; measured with Ray 2.61: a
    local ``ray.init`` then binds its raylet to 127.0.0.1, and a driver reaches a cluster whose
    nodes were started on 127.0.0.1). Set for this process and the workers it starts."""
    os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    from ray._private import ray_constants

    ray_constants.ENABLE_RAY_CLUSTER = False


class RayBackend:
    """Each run a Ray task (``num_cpus=1``, one thread); the study directory must be on a
    path every node shares. ``address=None`` starts a local Ray on 127.0.0.1; an address on
    127.0.0.1 joins a cluster of nodes on this host (scripts/ray_local_cluster.py), kept on
    loopback too; any other address is a cluster across machines (``ray start`` on each)."""

    def __init__(self, address: str | None, jobs: int) -> None:
        try:
            import ray
        except ImportError as exc:
            raise StudyError("--backend ray needs Ray: pip install '.[ray]'") from exc
        self.ray = ray
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if is_loopback(address):
                _single_host_ray(ray)
            if address:
                kwargs["address"] = address
            else:
                tmp = Path("/tmp") / f"iiwa-rl-ray-{os.getpid()}"  # short: Ray's socket paths are length-limited
                kwargs.update(num_cpus=int(jobs), _temp_dir=str(tmp), _node_ip_address="127.0.0.1")
            ray.init(**kwargs, runtime_env={"env_vars": THREAD_ENV})

    def run_all(self, tasks, report, on_start=lambda spec: None, on_exit=lambda spec, rc: None) -> dict[str, int]:
        """As :meth:`LocalBackend.run_all`; a run counts as started when it is submitted
        (Ray decides when its task begins)."""
        # a task whose node is lost is retried on another (max_retries): run_training then
        # resumes the run from its checkpoint and the ledger says where
        remote = self.ray.remote(num_cpus=1, max_retries=3)(_ray_training)
        refs = {}
        for spec, argv, run_dir, log in tasks:
            report(f"submitted {spec.key}")
            on_start(spec)
            refs[remote.remote(argv, str(run_dir), str(log), str(Path(run_dir).parents[2]), spec.key)] = spec
        results = {}
        pending = list(refs)
        while pending:
            done, pending = self.ray.wait(pending, num_returns=1)
            for ref in done:
                spec = refs[ref]
                results[spec.key] = int(self.ray.get(ref))
                report(f"finished {spec.key} (exit {results[spec.key]})")
                on_exit(spec, results[spec.key])
        return results

    def close(self) -> None:
        self.ray.shutdown()


def _ray_training(argv: list[str], run_dir: str, log: str, root: str, key: str) -> int:
    """The Ray task: :func:`run_training`, naming the node it runs on in the ledger."""
    import ray

    node = ray.get_runtime_context().get_node_id()
    raylet = os.getppid()  # a Ray worker is its raylet's child: orphaned, the node is gone
    try:
        return run_training(argv, run_dir, log, root, key, where=f"ray node {node[:12]}",
                            lost=lambda: os.getppid() != raylet)
    except NodeLost:
        os._exit(1)  # as the node's other processes: the owner retries the task elsewhere


__all__ = ["LocalBackend", "RayBackend", "is_loopback"]
