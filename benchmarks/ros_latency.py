"""Latency and rate of the ROS 2 stack over real DDS (loopback), idle and with the other core busy.

    .venv/bin/python benchmarks/ros_latency.py [--seconds 5] [--model M]

1. sim_node free-running: publishing rate and /joint_states inter-arrival jitter (p50/p99
   of |interval − 1/240 s|) as received by a separate process.
2. policy_node: observation → command latency. This process plays the simulator: it
   publishes /joint_states + /ee_position pairs (same stamp) at 240 Hz and times each
   command from the publish of the sample that triggered it to its arrival here (both
   DDS hops included), p50/p99; plus the node's own loop latency from /diagnostics.
3. Both again with a busy-loop process pinned to keep one core at 100 % (bounded).

Goals (the design's): 240 Hz held, p99 jitter <= 1 ms idle, policy latency p99 <= 1 ms. Prints figures.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))

from iiwa_rl_sim.ros import dds, launcher  # noqa: E402


def busy_core(seconds: float) -> subprocess.Popen:
    """A process that spins one core for ``seconds`` (then exits by itself)."""
    code = f"import time\nend = time.monotonic() + {seconds}\nwhile time.monotonic() < end: pass\n"
    return subprocess.Popen([sys.executable, "-c", code])


def sim_rate(seconds: float, tmp: Path) -> dict:
    from sensor_msgs.msg import JointState

    from rosutil import Probe, Stack

    domain = dds.fresh_domain_id()
    stack, probe = Stack(domain, tmp), Probe(domain, "bench_rate", executor="events")
    arrivals = []
    probe.node.create_subscription(JointState, "joint_states", lambda m: arrivals.append(time.perf_counter()), 5000)
    try:
        stack.start("sim")
        probe.wait_for(lambda: len(arrivals) > 0, 60, "sim")
        probe.spin_for(1.0)
        n0 = len(arrivals)
        probe.spin_for(seconds)
        a = np.array(arrivals[n0:])
    finally:
        stack.stop_all()
        probe.close()
    d = np.diff(a)
    return {"rate": (a.size - 1) / (a[-1] - a[0]), "jitter": np.percentile(np.abs(d - 1 / 240) * 1e3, [50, 99]),
            "interval": np.percentile(d * 1e3, [50, 99])}


def policy_latency(seconds: float, tmp: Path, model: str | None) -> dict:
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from iiwa_rl_sim.config import HOME_POSE_DEFAULT, JOINT_NAMES
    from iiwa_rl_sim.ros.qos import LATCHED_QOS
    from rosutil import Probe, Stack

    domain = dds.fresh_domain_id()
    stack, probe = Stack(domain, tmp), Probe(domain, "bench_policy", executor="events")
    node = probe.node
    goal_pub = node.create_publisher(PointStamped, "/curriculum/goal", LATCHED_QOS)
    js_pub = node.create_publisher(JointState, "joint_states", 10)
    ee_pub = node.create_publisher(PointStamped, "ee_position", 10)
    sent, lat, diag = [], [], {}

    def cmd_cb(msg):
        t = time.perf_counter()
        if sent:
            lat.append(t - sent[-1])

    def diag_cb(msg):
        for s in msg.status:
            diag.update({kv.key: kv.value for kv in s.values})

    node.create_subscription(Float64MultiArray, "effort_controller/commands", cmd_cb, 100)
    node.create_subscription(DiagnosticArray, "/diagnostics", diag_cb, 10)
    g = PointStamped()
    g.point.x, g.point.y, g.point.z = 0.6, 0.1, 0.3
    goal_pub.publish(g)
    extra = ["--model", model] if model else []
    try:
        stack.start("policy", extra=extra)
        probe.wait_for(lambda: js_pub.get_subscription_count() and ee_pub.get_subscription_count(), 60, "policy node")
        js, ee = JointState(), PointStamped()
        js.name = list(JOINT_NAMES)
        js.position, js.velocity, js.effort = list(HOME_POSE_DEFAULT), [0.0] * 7, [0.0] * 7
        ee.point.x, ee.point.y, ee.point.z = 0.6, 0.0, 0.42
        k, start = 0, time.perf_counter()
        end = start + seconds + 1.0
        while time.perf_counter() < end:
            k += 1
            due = start + k / 240
            while time.perf_counter() < due:  # pace at 240 Hz, serving callbacks meanwhile
                probe.executor.spin_once(timeout_sec=max(0.0, min(0.001, due - time.perf_counter())))
            sec, ns = divmod(k * 1_000_000_000 // 240, 1_000_000_000)
            js.header.stamp.sec = ee.header.stamp.sec = int(sec)
            js.header.stamp.nanosec = ee.header.stamp.nanosec = int(ns)
            js_pub.publish(js)
            ee_pub.publish(ee)
            sent.append(time.perf_counter())
        probe.spin_for(1.5)  # one more diagnostics report
    finally:
        stack.stop_all()
        probe.close()
    lat_ms = np.array(lat[60:]) * 1e3  # skip the first second
    return {"n": lat_ms.size, "latency": np.percentile(lat_ms, [50, 99]), "diag": diag}


def make_model(tmp: Path) -> str:
    """An untrained SB3 SAC of the real size ([256, 256]) — inference costs the same."""
    from stable_baselines3 import SAC

    from iiwa_rl_sim.env import IiwaReachEnv

    env = IiwaReachEnv()
    path = tmp / "sac_256.zip"
    SAC("MultiInputPolicy", env, policy_kwargs=dict(net_arch=[256, 256]), device="cpu").save(path)
    env.close()
    return str(path)


def main() -> None:
    ap = argparse.ArgumentParser(description="ROS 2 stack latency benchmark")
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--model", help="SB3 SAC zip (default: an untrained [256, 256] SAC)")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="iiwa-rl-bench-"))
    model = args.model or make_model(tmp)
    for label in ("idle", "other core busy"):
        busy = busy_core(2 * args.seconds + 30) if label != "idle" else None
        try:
            r = sim_rate(args.seconds, tmp)
            p = policy_latency(args.seconds, tmp, model)
        finally:
            if busy is not None:
                busy.kill()
                busy.wait()
        d = p["diag"]
        print(f"[{label}] sim rate {r['rate']:.2f} Hz; inter-arrival {r['interval'][0]:.3f} / {r['interval'][1]:.3f} ms "
              f"(p50/p99); jitter |dt - 1/240| p50 {r['jitter'][0]:.3f} ms, p99 {r['jitter'][1]:.3f} ms")
        print(f"[{label}] policy observation->command (2 DDS hops) p50 {p['latency'][0]:.3f} ms, p99 {p['latency'][1]:.3f} ms "
              f"over {p['n']} commands; in-node loop p50 {d.get('loop_p50_ms', '?')} / p99 {d.get('loop_p99_ms', '?')} ms, "
              f"inference p50 {d.get('inference_p50_ms', '?')} / p99 {d.get('inference_p99_ms', '?')} ms")


if __name__ == "__main__":
    main()
