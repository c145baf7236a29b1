"""A Ray cluster of real nodes on this host, every one on 127.0.0.1 (for trying the study's
multi-node backend on one machine; across machines use ``ray start``, see docs/study.md).

``ray start --node-ip-address=127.0.0.1`` replaces 127.0.0.1 by the machine's outward IP
(Ray 2.61), so the nodes here are started through ``ray.cluster_utils.Cluster`` with
``node_ip_address="127.0.0.1"``: a head (GCS + raylet) and N workers (raylets), separate
processes that listen on loopback only, no dashboard, no client server. The script prints
the address and every node's raylet PID, writes them to ``--info`` (JSON), and keeps the
cluster up until SIGTERM/SIGINT; SIGUSR1 adds one more worker node.

Usage::

    python scripts/ray_local_cluster.py --workers 1 --cpus 1 --info /tmp/cluster.json &
    iiwa-rl study run config/studies/ablation_fast.yaml --backend ray --address 127.0.0.1:PORT
    kill -KILL <a worker's raylet PID>     # a lost node: its runs resume on the others
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time


def _raylet_pid(node) -> int | None:
    info = node.all_processes.get("raylet") or []
    return info[0].process.pid if info else None


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=1, help="worker nodes besides the head")
    p.add_argument("--cpus", type=int, default=1, help="CPUs each node offers (runs at once per node)")
    p.add_argument("--info", default=None, help="write the address and the nodes' PIDs here (JSON)")
    args = p.parse_args()
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    from ray.cluster_utils import Cluster

    node = dict(num_cpus=args.cpus, node_ip_address="127.0.0.1")
    cluster = Cluster(initialize_head=True,
                      head_node_args=dict(**node, include_dashboard=False, ray_client_server_port=None))
    workers = [cluster.add_node(**node) for _ in range(args.workers)]
    cluster.wait_for_nodes()
    stop = {"now": False}

    def write_info() -> None:
        info = {"address": cluster.address, "head": {"node_id": cluster.head_node.node_id, "raylet_pid": _raylet_pid(cluster.head_node)},
                "workers": [{"node_id": w.node_id, "raylet_pid": _raylet_pid(w)} for w in workers]}
        print(json.dumps(info), flush=True)
        if args.info:
            with open(args.info, "w") as f:
                json.dump(info, f, indent=2)

    def add_worker(*_):
        workers.append(cluster.add_node(**node))
        write_info()

    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGUSR1, add_worker)
    write_info()
    try:
        while not stop["now"]:
            time.sleep(0.5)
    finally:
        cluster.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
