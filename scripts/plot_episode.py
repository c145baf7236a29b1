#!/usr/bin/env python3
"""Plot one episode of each recorded bag: joint velocities and EE-goal distance.

Reads bags written by ``iiwa-rl up --record DIR`` (``/joint_states``, ``/ee_position``,
``/curriculum/goal``, ``/curriculum/episode``), cuts out episode N of each (between the
end of episode N-1 and the end of episode N, by receive time), and draws one column per
bag: joint velocities (rad/s) over sim time, and the EE-goal distance (m) with the
0.05 m success radius. Prints per episode: time to the first reach, peak joint speed,
velocity reversals above 1 rad/s per joint, and the share of samples after the reach
within 0.05 m. Record with ``--hold S`` so the episode runs on after the reach.

Usage:
    python scripts/plot_episode.py --bag BAG1 --label bang-bang --bag BAG2 --label smooth \
        --episode 1 --out docs/figures/episode.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def load_episode(bag: Path, episode: int) -> dict:
    from geometry_msgs.msg import PointStamped
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from iiwa_rl_policy.bag.reader import read_messages

    topics = ["/joint_states", "/ee_position", "/curriculum/goal", "/curriculum/episode"]
    ends, msgs = [], []
    for m in read_messages(bag, topics):
        msgs.append(m)
        if m.topic == "/curriculum/episode":
            ends.append((m.log_time_ns, list(deserialize_message(m.data, Float64MultiArray).data)))
    if len(ends) < episode:
        raise SystemExit(f"{bag}: only {len(ends)} episodes recorded, asked for episode {episode}")
    t_lo = ends[episode - 2][0] if episode > 1 else 0
    t_hi, result = ends[episode - 1]
    # the episode starts when its goal is published (the curriculum node resets the sim first)
    goal, t_start = None, t_lo
    for m in msgs:
        if m.topic == "/curriculum/goal" and m.log_time_ns <= t_hi:
            p = deserialize_message(m.data, PointStamped).point
            goal, t_start = np.array([p.x, p.y, p.z]), m.log_time_ns  # the latest goal before the end
    t, qd, dist_t, dist = [], [], [], []
    for m in msgs:
        if not t_start < m.log_time_ns <= t_hi:
            continue
        if m.topic == "/joint_states":
            js = deserialize_message(m.data, JointState)
            t.append(js.header.stamp.sec + js.header.stamp.nanosec * 1e-9)
            qd.append(list(js.velocity))
        elif m.topic == "/ee_position" and goal is not None:
            ps = deserialize_message(m.data, PointStamped)
            dist_t.append(ps.header.stamp.sec + ps.header.stamp.nanosec * 1e-9)
            dist.append(float(np.linalg.norm(np.array([ps.point.x, ps.point.y, ps.point.z]) - goal)))
    if not t or not dist:
        raise SystemExit(f"{bag}: episode {episode} has no /joint_states or /ee_position samples")
    t, qd, dist_t, dist = np.array(t), np.array(qd), np.array(dist_t), np.array(dist)
    order = np.argsort(t, kind="stable")
    t, qd = t[order], qd[order]
    order = np.argsort(dist_t, kind="stable")
    dist_t, dist = dist_t[order], dist[order]
    t0 = dist_t[0]
    return {"t": t - t0, "qd": qd, "dist_t": dist_t - t0, "dist": dist, "result": result}


def describe(label: str, ep: dict, threshold: float = 0.05) -> str:
    inside = ep["dist"] <= threshold
    first = int(np.argmax(inside)) if inside.any() else None
    qd = ep["qd"]
    a, b = qd[:-1], qd[1:]
    flips = ((a * b < 0) & (np.abs(a) > 1.0) & (np.abs(b) > 1.0)).sum(axis=0)
    reach = f"{ep['dist_t'][first]:.3f} s" if first is not None else "never"
    hold = f"{inside[first + 1:].mean():.3f}" if first is not None and first + 1 < len(inside) else "n/a"
    return (f"{label}: {len(ep['t'])} joint-state samples over {ep['t'][-1]:.2f} s; first reach {reach}; "
            f"peak joint speed {np.abs(qd).max():.2f} rad/s; reversals above 1 rad/s per joint "
            f"{flips.tolist()}; share within 0.05 m after the reach {hold}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bag", action="append", required=True, type=Path, help="bag directory (repeat)")
    ap.add_argument("--label", action="append", help="column title per bag (repeat, same order)")
    ap.add_argument("--episode", type=int, default=1, help="episode number, 1-based (default 1)")
    ap.add_argument("--out", type=Path, required=True, help="PNG to write")
    args = ap.parse_args(argv)
    labels = args.label or [b.name for b in args.bag]
    if len(labels) != len(args.bag):
        ap.error("give one --label per --bag")
    if args.episode < 1:
        ap.error("--episode must be >= 1")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    eps = [load_episode(b, args.episode) for b in args.bag]
    fig, axes = plt.subplots(2, len(eps), figsize=(6.5 * len(eps), 6), sharex="col", squeeze=False)
    vmax = max(np.abs(e["qd"]).max() for e in eps) * 1.05
    for col, (label, ep) in enumerate(zip(labels, eps)):
        print(describe(label, ep))
        ax = axes[0, col]
        for j in range(ep["qd"].shape[1]):
            ax.plot(ep["t"], ep["qd"][:, j], lw=0.8, label=f"joint {j + 1}")
        ax.set_ylim(-vmax, vmax)
        ax.set_title(f"{label}: joint velocities")
        ax.set_ylabel("rad/s")
        ax.grid(alpha=0.3)
        if col == 0:
            ax.legend(fontsize=7, ncol=4, loc="upper right")
        ax = axes[1, col]
        ax.plot(ep["dist_t"], ep["dist"], color="k", lw=1.0)
        ax.axhline(0.05, color="tab:red", ls="--", lw=0.8, label="success radius 0.05 m")
        ax.set_yscale("log")
        ax.set_xlabel("sim time since the episode's first sample, s")
        ax.set_ylabel("EE-goal distance, m")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
