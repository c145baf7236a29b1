"""The free-running sim node under a command flood: does it keep 240 Hz and real time?

    .venv/bin/python benchmarks/sim_flood.py [--seconds 10] [--rate 10000] [--sim KEY=VALUE ...]

Starts the real sim node (the installed executable, ``config/sim.yaml``) on a fresh
loopback DDS domain and, from a separate process (``test/ros_helpers/command_flood.py``),
publishes nothing for ``--seconds`` (the unflooded baseline), then valid commands at
``--rate`` Hz for ``--seconds``, then invalid ones (NaN, 6 and 8 values, inf) for
``--seconds``. This process receives ``/joint_states`` and prints, per phase: the rate as
received, the largest gap between two arrivals, the sim-time / wall-clock ratio (stamps
against arrival times), the node's CPU use, how many warning lines it logged, and the
flood's achieved rate. Goal (docs/ros.md, "Rate under flood"): >= 239 Hz, no gap > 10 ms, sim
time within 1 % of the wall clock, warnings throttled to about one per second.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "test"))

from iiwa_rl_sim.ros import dds, launcher  # noqa: E402

FLOOD = REPO / "test" / "ros_helpers" / "command_flood.py"


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of ``pid`` so far, s."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def phase_figures(arrivals: np.ndarray, stamps: np.ndarray, t0: float, t1: float, skip: float = 0.5) -> dict:
    """Figures of the /joint_states that arrived in [t0 + skip, t1] (monotonic s)."""
    sel = (arrivals >= t0 + skip) & (arrivals <= t1)
    a, s = arrivals[sel], stamps[sel]
    if a.size < 3:
        return {"n": int(a.size), "rate_hz": 0.0, "max_gap_ms": float("inf"), "sim_wall": 0.0}
    span = a[-1] - a[0]
    return {"n": int(a.size), "rate_hz": (a.size - 1) / span, "max_gap_ms": float(np.diff(a).max() * 1e3),
            "p99_gap_ms": float(np.percentile(np.diff(a), 99) * 1e3), "sim_wall": float((s[-1] - s[0]) / span)}


def run(seconds: float, rate: float, sim_params: dict, tmp: Path) -> list[dict]:
    from sensor_msgs.msg import JointState

    from rosutil import Probe, Stack

    domain = dds.fresh_domain_id()
    stack, probe = Stack(domain, tmp), Probe(domain, "bench_flood", executor="events")
    arrivals, stamps = [], []

    def cb(msg):
        arrivals.append(time.monotonic())
        stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)

    probe.node.create_subscription(JointState, "joint_states", cb, 5000)
    flood_log = tmp / "flood.log"
    try:
        sim = stack.start("sim", sim_params)
        probe.wait_for(lambda: len(arrivals) > 0, 60, "the sim's first /joint_states")
        probe.spin_for(1.0)
        phases = [("idle", seconds), ("valid", seconds), ("idle", 1.0), ("invalid", seconds)]
        argv = [sys.executable, str(FLOOD), "--rate", str(rate)] + [a for k, s in phases for a in ("--phase", f"{k}:{s}")]
        flood = launcher.start(argv, domain, flood_log)
        cpu, marks = [], []
        while flood.poll() is None:
            probe.spin_for(0.5)
            cpu.append((time.monotonic(), cpu_seconds(sim.pid)))
        probe.spin_for(0.5)
        assert sim.poll() is None, "the sim node died under the flood:\n" + stack.log("sim")
    finally:
        stack.stop_all()
        probe.close()
    for line in flood_log.read_text().splitlines():
        if line.startswith("{"):
            marks.append(json.loads(line))
    if len(marks) != len(phases):
        raise RuntimeError(f"the flood did not finish its phases:\n{flood_log.read_text()}")
    a, s = np.array(arrivals), np.array(stamps)
    cpu_t, cpu_s = np.array([c[0] for c in cpu]), np.array([c[1] for c in cpu])
    log = stack.log("sim").splitlines()
    out = []
    for m in marks:
        if m["phase"] == "idle" and m["seconds"] < seconds:
            continue
        fig = phase_figures(a, s, m["t0"], m["t1"])
        inside = (cpu_t >= m["t0"]) & (cpu_t <= m["t1"])
        ct, cs = cpu_t[inside], cpu_s[inside]
        fig["cpu"] = float((cs[-1] - cs[0]) / (ct[-1] - ct[0])) if ct.size > 1 else float("nan")
        fig["flood_hz"] = m["rate_hz"] if m["phase"] != "idle" else 0.0
        fig["phase"] = "no flood" if m["phase"] == "idle" else f"{m['phase']} flood"
        out.append(fig)
    warn = [ln for ln in log if "WARN" in ln or "ERROR" in ln]
    out.append({"warnings": len(warn), "warning_kinds": sorted({_kind(ln) for ln in warn})})
    return out


def _kind(line: str) -> str:
    import re

    return re.sub(r"\d+", "N", line.split("]: ", 1)[-1].split(":")[0])[:60]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="length of each phase, s")
    ap.add_argument("--rate", type=float, default=10_000.0, help="flood rate, messages/s")
    ap.add_argument("--sim", action="append", default=[], metavar="KEY=VALUE", help="sim node parameter (YAML value)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    import yaml

    params = {k: yaml.safe_load(v) for k, v in (kv.split("=", 1) for kv in args.sim)}
    tmp = Path(tempfile.mkdtemp(prefix="iiwa-rl-flood-"))
    res = run(args.seconds, args.rate, params, tmp)
    if args.json:
        print(json.dumps(res))
        return
    print(f"sim node under a /effort_controller/commands flood ({args.seconds:g} s per phase; "
          f"load average {os.getloadavg()[0]:.1f}; logs in {tmp})")
    print(f"{'phase':<16} {'flood Hz':>9} {'/joint_states Hz':>17} {'max gap ms':>11} {'p99 gap ms':>11} "
          f"{'sim/wall':>9} {'node CPU':>9}")
    for r in res[:-1]:
        print(f"{r['phase']:<16} {r['flood_hz']:>9.0f} {r['rate_hz']:>17.2f} {r['max_gap_ms']:>11.2f} "
              f"{r.get('p99_gap_ms', float('nan')):>11.2f} {r['sim_wall']:>9.4f} {r['cpu'] * 100:>8.0f}%")
    w = res[-1]
    print(f"warning/error lines in the sim's log: {w['warnings']} ({'; '.join(w['warning_kinds'])})")


if __name__ == "__main__":
    main()
