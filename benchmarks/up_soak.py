"""Soak test of ``iiwa-rl up``: does a long run keep its memory and its sim rate? (Not CI.)

    .venv/bin/python benchmarks/up_soak.py [--seconds 3600] [--interval 30] [--warmup 60] [-- UP ARGS...]

Runs ``iiwa-rl up --episodes <the most it takes, 100000: ≈ 3 h at ≈ 9 episodes/s>`` (the bundled model unless UP ARGS say otherwise,
e.g. ``-- --scripted``) for ``--seconds``, and every ``--interval`` s samples the resident
memory (VmRSS) of ``iiwa-rl up`` and of each of its children, and the sim's ``/joint_states``
rate over the last interval as received by this process. Prints one line per sample and at
the end the drift from the first sample after ``--warmup`` to the last one, as the
difference and as a least-squares slope per hour. Targets: every process's memory flat
within 5 MB, the sim rate within 0.5 Hz, over an hour. Then stops the run with SIGINT
(``iiwa-rl up`` prints its summary) and checks that no child is left.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from iiwa_rl_sim.ros import dds  # noqa: E402
from iiwa_rl_sim.ros.launcher import pid_alive  # noqa: E402
from iiwa_rl_policy.cli.common import EPISODES  # noqa: E402


def rss_mb(pid: int) -> float:
    """Resident memory of ``pid``, MB (NaN if it is gone)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except FileNotFoundError:
        pass
    return float("nan")


def slope_per_hour(t: np.ndarray, y: np.ndarray) -> float:
    return float(np.polyfit(t, y, 1)[0] * 3600.0) if t.size >= 2 else float("nan")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=3600.0, help="how long to run, s (default 3600)")
    ap.add_argument("--interval", type=float, default=30.0, help="sampling interval, s")
    ap.add_argument("--warmup", type=float, default=60.0, help="s before the reference sample (start-up, caches)")
    ap.add_argument("up_args", nargs="*", help="extra arguments for iiwa-rl up (after --)")
    args = ap.parse_args()

    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    from iiwa_rl_sim.ros.node import make_executor

    domain = dds.fresh_domain_id()
    log_dir = Path(tempfile.mkdtemp(prefix="iiwa-rl-soak-"))
    out_path = log_dir / "up.out"
    up = [str(Path(sys.executable).parent / "iiwa-rl"), "up", "--episodes", str(int(EPISODES.bounds[1])), "--domain-id", str(domain),
          "--log-dir", str(log_dir), *args.up_args]
    print(f"soak: {' '.join(up)}  ({args.seconds:g} s; output in {out_path}; load average {os.getloadavg()[0]:.1f})",
          flush=True)
    out = open(out_path, "w")
    proc = subprocess.Popen(up, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)

    dds.apply_ros_environment(domain)
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("up_soak", context=context)
    count = [0]
    node.create_subscription(JointState, "joint_states", lambda m: count.__setitem__(0, count[0] + 1), 1000, raw=True)
    executor = make_executor("events", context)
    executor.add_node(node)

    def spin_until(t_end: float) -> None:
        while time.monotonic() < t_end:
            executor.spin_once(timeout_sec=min(0.1, max(0.0, t_end - time.monotonic())))

    samples = []  # (t, {name: rss}, rate, episodes)
    kids: dict[str, int] = {}
    start = time.monotonic()
    try:
        spin_until(start + 5.0)
        last_t, last_n = time.monotonic(), count[0]
        next_t = start + args.interval
        while next_t <= start + args.seconds + 1e-6 and proc.poll() is None:  # full intervals only
            spin_until(next_t)
            next_t += args.interval
            text = out_path.read_text()
            kids = {name: int(pid) for name, pid in re.findall(r"started (\w+) \(pid (\d+)\)", text)}
            episodes = len(re.findall(r"^episode +\d+:", text, re.M))
            now, n = time.monotonic(), count[0]
            rate = (n - last_n) / (now - last_t)
            last_t, last_n = now, n
            mem = {"up": rss_mb(proc.pid), **{k: rss_mb(p) for k, p in kids.items()}}
            samples.append((now - start, mem, rate, episodes))
            print(f"t {now - start:7.0f} s  rate {rate:7.2f} Hz  episodes {episodes:6d}  RSS MB "
                  + "  ".join(f"{k} {v:7.1f}" for k, v in mem.items()), flush=True)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            proc.wait(60)
        except subprocess.TimeoutExpired:
            proc.kill()
        out.close()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)

    print(f"\niiwa-rl up exited with {proc.returncode}; its summary:")
    text = out_path.read_text()
    print(text[text.find("== iiwa-rl up: summary"):].rstrip() if "== iiwa-rl up: summary" in text else text[-2000:])
    left = [f"{k} ({p})" for k, p in kids.items() if pid_alive(p)]
    print("children left behind: " + (", ".join(left) if left else "none"))
    ref = [s for s in samples if s[0] >= args.warmup]
    if len(ref) < 2:
        print("too short for a drift figure (need two samples after the warm-up)")
        return 1
    t = np.array([s[0] for s in ref])
    print(f"\ndrift from t = {ref[0][0]:.0f} s to t = {ref[-1][0]:.0f} s ({len(ref)} samples, "
          f"{ref[-1][3] - ref[0][3]} episodes; targets: memory within 5 MB, rate within 0.5 Hz over an hour)")
    ok = True
    for name in ref[0][1]:
        y = np.array([s[1].get(name, float("nan")) for s in ref])
        change, slope = y[-1] - y[0], slope_per_hour(t, y)
        ok &= abs(slope) <= 5.0
        print(f"  RSS {name:<11} {y[0]:8.1f} -> {y[-1]:8.1f} MB  ({change:+.1f} MB; slope {slope:+.1f} MB/h)")
    r = np.array([s[2] for s in ref])
    rate_slope = slope_per_hour(t, r)
    ok &= abs(rate_slope) <= 0.5
    print(f"  sim rate    {r[0]:8.2f} -> {r[-1]:8.2f} Hz  (min {r.min():.2f}, max {r.max():.2f}; slope {rate_slope:+.2f} Hz/h)")
    print("within the targets (by slope)" if ok else "NOT within the targets (by slope)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
