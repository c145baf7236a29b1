#!/usr/bin/env python3
"""Plot one episode of each recorded bag: distance, EE speed, each joint's speed against its limit.

Reads bags written by ``iiwa-rl up --record DIR`` and cuts out episode N of each the way
``iiwa-rl bag-figures`` does (goal to result, the neighbouring episodes' samples left out).
Draws one column per bag, over sim time: the EE-goal distance (log, the 5 cm success radius
and the 1 cm precision target), the EE speed over each policy step (the 0.05 m/s at-rest
target and the 0.45 m/s Cartesian limit), and each joint's |q̇| as a share of the LBR iiwa 14
R820's speed limit (1.0 the limit, 1.1 where the safety monitor stops the arm). Prints per
episode: the first touch and the EE speed there, the settled EE speed (mean from 1 s after
the first touch), the final distance, the hold (share of policy steps within 5 cm after the
first touch), each joint's peak speed against its limit, and the safety stop if any. Record
with ``--hold S`` so the episode runs on after the first touch.

Usage:
    python scripts/plot_episode.py --bag BAG1 --label deploy --bag BAG2 --label at-rest \
        --episode 1 --out docs/figures/episode.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

SUCCESS_RADIUS = 0.05  # m
PRECISION = 0.01  # m, the at-rest target for the final distance
SETTLED_SPEED = 0.05  # m/s
CARTESIAN_LIMIT = 0.45  # m/s, the deploy controller's
MONITOR = 1.1  # the safety monitor's factor on the speed limit
POLICY_HZ = 60.0
SIM_HZ = 240.0


def load_episode(bag: Path, episode: int) -> dict:
    """Episode ``episode`` (1-based) of ``bag`` as ``iiwa-rl bag-figures`` reads it: its
    :class:`EpisodeRecord` on the policy grid, the times of its steps, and every sample's joint
    speeds as shares of the R820's limits."""
    from iiwa_rl_policy.cli.cmd_bag import decode_figure_topics
    from iiwa_rl_policy.training import recorded
    from iiwa_rl_sim.config import IIWA14_R820_VELOCITY_LIMITS

    samples, goals, results, stops, _ = decode_figure_topics(str(bag))
    episodes, _ = recorded.segment(samples, goals, results)
    if len(episodes) < episode:
        raise SystemExit(f"{bag}: {len(episodes)} complete episodes recorded, asked for episode {episode}")
    goal, result, ep = episodes[episode - 1]
    step = max(1, int(round(SIM_HZ / POLICY_HZ)))
    if len(ep) <= step:
        raise SystemExit(f"{bag}: episode {episode} has less than two policy steps of samples")
    ep = sorted(ep, key=lambda x: x.stamp)
    stop = next((s.description for s in stops if goal.log_ns < s.log_ns <= result.log_ns), None)
    rec = recorded.record_of(goal, ep, step, stop)
    t0 = ep[0].stamp
    return {
        "record": rec,
        "t": np.array([x.stamp for x in ep[::step][1:]]) - t0,  # after each policy step
        "speed": np.linalg.norm(np.diff(rec.ee, axis=0), axis=1) * POLICY_HZ,  # over each step
        "t_all": np.array([x.stamp for x in ep]) - t0,
        "ratio": np.abs(np.array([x.qd for x in ep])) / np.array(IIWA14_R820_VELOCITY_LIMITS),
    }


def describe(label: str, ep: dict) -> str:
    """The episode's figures as ``bag-figures`` defines them (a safety stop fails the episode)."""
    from iiwa_rl_policy.training.evaluation import summarize
    from iiwa_rl_sim.config import IIWA14_R820_VELOCITY_LIMITS

    rec = ep["record"]
    f = summarize([rec], SUCCESS_RADIUS, POLICY_HZ, np.array(IIWA14_R820_VELOCITY_LIMITS))
    peaks = " ".join(f"{r:.2f}" for r in ep["ratio"].max(axis=0))
    tail = (f"final distance {rec.distances[-1]:.3f} m; peak |q̇| / R820 limit per joint {peaks}; "
            f"safety stop: {rec.safety_stop or 'none'}")
    if not f.success_rate:
        return f"{label}: no touch in {ep['t'][-1]:.2f} s; {tail}"
    settled = "n/a (episode too short)" if f.ee_speed_settled is None else f"{f.ee_speed_settled:.3f} m/s"
    return (f"{label}: first touch at {ep['t'][int(f.mean_steps_to_reach) - 1]:.2f} s, EE {f.mean_ee_speed_at_reach:.2f} m/s "
            f"there; settled EE speed {settled}; hold {f.hold_fraction:.3f}; {tail}")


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
    for b in args.bag:
        if not b.exists():
            ap.error(f"no bag at {b}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    eps = [load_episode(b, args.episode) for b in args.bag]
    fig, axes = plt.subplots(3, len(eps), figsize=(6.5 * len(eps), 8.5), sharex="col", squeeze=False)
    ratio_top = max(1.25, max(float(e["ratio"].max()) for e in eps) * 1.05)
    speed_top = max(0.5, max(float(e["speed"].max()) for e in eps) * 1.05)
    for col, (label, ep) in enumerate(zip(labels, eps)):
        print(describe(label, ep))
        ax = axes[0, col]
        ax.plot(ep["t"], np.maximum(ep["record"].distances, 1e-4), color="k", lw=1.0)
        ax.axhline(SUCCESS_RADIUS, color="tab:red", ls="--", lw=0.8, label="success radius 5 cm")
        ax.axhline(PRECISION, color="tab:green", ls=":", lw=0.8, label="precision target 1 cm")
        ax.set_yscale("log")
        ax.set_title(label + (" (safety stop)" if ep["record"].safety_stop else ""))
        ax.set_ylabel("EE-goal distance, m")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3, which="both")
        ax = axes[1, col]
        ax.plot(ep["t"], ep["speed"], color="tab:blue", lw=1.0)
        ax.axhline(CARTESIAN_LIMIT, color="tab:red", ls="--", lw=0.8, label="Cartesian limit 0.45 m/s")
        ax.axhline(SETTLED_SPEED, color="tab:green", ls=":", lw=0.8, label="at rest 0.05 m/s")
        ax.set_ylim(0, speed_top)
        ax.set_ylabel("EE speed, m/s")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        ax = axes[2, col]
        for j in range(ep["ratio"].shape[1]):
            ax.plot(ep["t_all"], ep["ratio"][:, j], lw=0.8, label=f"joint {j + 1}")
        ax.axhline(1.0, color="tab:red", ls="--", lw=0.8)
        ax.axhline(MONITOR, color="tab:red", ls="-", lw=0.8)
        ax.set_ylim(0, ratio_top)
        ax.set_ylabel("|q̇| / R820 limit (1.1: safety stop)")
        ax.set_xlabel("sim time since the episode's first sample, s")
        ax.grid(alpha=0.3)
        if col == 0:
            ax.legend(fontsize=7, ncol=4, loc="upper right")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
