"""Deterministic evaluation: the paper's success figures and how the arm moves.

One evaluation runs each episode on to the time limit (``terminate_on_success=False``).
Under a deterministic policy the steps up to the first reach are exactly those of the
paper's episode (which would stop there), so both sets of figures come from one run:

* paper figures — success (reached within 0.05 m at some step), return (−1 per step
  before the reaching step), episode length, final distance of that episode;
* control quality — steps to first reach; EE speed at first reach (m/s, finite
  difference at the policy rate); hold fraction (share of the steps after the first
  reach spent within 0.05 m); action rate (mean ‖a_t − a_{t−1}‖); chatter per joint
  (share of steps on which the joint's velocity changes sign while above 1 rad/s on
  both sides); share of joint-steps at the speed cap; dwell success (the share of
  episodes that at some step had been within 0.05 m for N consecutive steps, N the
  task's ``success_dwell_steps`` — with N = 1 the paper's success);
* the real arm's limits — each joint's peak |q̇| and peak applied |τ| over every policy
  step (with gravity compensation the motors' total), their largest ratio to the LBR iiwa
  14 R820's axis limits (docs/FIDELITY.md "Joint limits"; ≤ 1: within them), the share of
  joint-steps on which the effort limiter bounded the torque, and the safety stops (an
  episode the robot's safety controller stopped ends there and counts as a failure).

Every figure is read from the simulator's true state (joint state, EE position, the torque
that acted), never from the policy's noisy observation.

Pure core: no rclpy. The policy is any ``obs -> action`` callable.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from iiwa_rl_policy.training.metrics import convergence_step, final_success  # re-exported
from iiwa_rl_sim.config import IIWA14_R820_TORQUE_LIMITS, IIWA14_R820_VELOCITY_LIMITS, NUM_JOINTS
from iiwa_rl_sim.env import IiwaReachEnv

Policy = Callable[[dict[str, np.ndarray]], np.ndarray]

#: A velocity sign change counts as chatter only above this speed on both sides, rad/s.
CHATTER_SPEED = 1.0


@dataclass
class EpisodeRecord:
    """What one run-on episode did (arrays over policy steps)."""

    distances: np.ndarray  # (T,) m, after each step
    ee: np.ndarray  # (T + 1, 3) m, from the reset on
    qd: np.ndarray  # (T + 1, 7) rad/s
    actions: np.ndarray  # (T, 7)
    tau: np.ndarray | None = None  # (T, 7) N·m, applied on the last physics step of each step
    limited: int = 0  # joint-steps (physics) on which the effort limiter bounded the torque
    physics_steps: int = 0  # physics steps of the episode
    safety_stop: str | None = None  # what stopped the arm (SafetyStop.describe), or None


@dataclass
class EvalResult:
    """Figures over the evaluation episodes (see the module docstring)."""

    episodes: int
    success_rate: float
    mean_return: float
    mean_length: float
    mean_final_distance: float
    mean_steps_to_reach: float | None
    mean_ee_speed_at_reach: float | None
    hold_fraction: float | None
    action_rate: float
    chatter_per_joint: list[float]
    chatter_max: float
    frac_at_velocity_cap: float
    mean_final_distance_runon: float
    dwell_steps: int = 1
    dwell_success_rate: float | None = None
    inside_at_limit: float | None = None  # share of episodes within δ at the time limit
    peak_joint_speed: list[float] = field(default_factory=list)  # (7,) rad/s, max |q̇|
    peak_joint_torque: list[float] | None = None  # (7,) N·m, max |τ| applied
    speed_limit_ratio: float | None = None  # max_i peak |q̇_i| / R820 limit_i
    torque_limit_ratio: float | None = None  # max_i peak |τ_i| / R820 limit_i
    limiter_share: float = 0.0  # joint-steps on which the effort limiter bounded the torque
    safety_stops: int = 0  # episodes the safety monitor stopped (each a failure)
    safety_stop_reasons: list[str] = field(default_factory=list)
    final_distance_median: float | None = None  # m, run-on episodes' last distance
    final_distance_p95: float | None = None
    # mean EE speed, m/s, from 1 s after the first reach to the episode's end (successful
    # episodes that run on that long): does the arm come to rest at the goal, or keep moving
    # inside the ball? (a hold fraction cannot tell)
    ee_speed_settled: float | None = None
    successes: list[bool] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


def run_episode(env: IiwaReachEnv, policy: Policy, seed: int | None = None) -> EpisodeRecord:
    """One episode run on to the time limit, whatever the env's termination setting."""
    keep, env.terminate_on_success = env.terminate_on_success, False
    try:
        obs, _ = env.reset(seed=seed)
        limited0, steps0 = env.sim.limited_steps, env.sim.physics_steps
        ee, qd, dist, acts, tau = [env.sim.ee_position()], [env.sim.joint_state()[1]], [], [], []
        while True:
            a = np.asarray(policy(obs), dtype=np.float64)
            obs, _, terminated, truncated, info = env.step(a)
            acts.append(np.clip(a, -1, 1))
            dist.append(info["distance"])
            ee.append(env.sim.ee_position())
            qd.append(env.sim.joint_state()[1])
            tau.append(env.sim.applied_torque)
            if truncated or terminated:  # run on: only a safety stop terminates here
                break
    finally:
        env.terminate_on_success = keep
    return EpisodeRecord(np.array(dist), np.array(ee), np.array(qd), np.array(acts), np.array(tau),
                         env.sim.limited_steps - limited0, env.sim.physics_steps - steps0, info.get("safety_stop"))


def chatter(qd: np.ndarray, speed: float = CHATTER_SPEED) -> np.ndarray:
    """Per-joint share of steps whose velocity reverses while |q̇| > speed on both sides.

    Args:
        qd: joint velocities, (T, 7) rad/s.
    Returns:
        (7,) shares in [0, 1].
    """
    a, b = qd[:-1], qd[1:]
    flips = (a * b < 0) & (np.abs(a) > speed) & (np.abs(b) > speed)
    return flips.mean(axis=0) if len(flips) else np.zeros(qd.shape[1])


def longest_run(inside: np.ndarray) -> int:
    """The longest run of consecutive True values in a boolean array."""
    best = run = 0
    for x in inside:
        run = run + 1 if x else 0
        best = max(best, run)
    return best


def speed_limit_ratio(peak_qd) -> float:
    """max_i peak |q̇_i| / the R820's speed limit of joint i (≤ 1: every joint within its limit)."""
    return float(np.max(np.asarray(peak_qd) / np.array(IIWA14_R820_VELOCITY_LIMITS)))


def torque_limit_ratio(peak_tau) -> float:
    """max_i peak |τ_i| / the R820's torque limit of joint i (≤ 1: every joint within its limit)."""
    return float(np.max(np.asarray(peak_tau) / np.array(IIWA14_R820_TORQUE_LIMITS)))


def summarize(records: list[EpisodeRecord], threshold: float, policy_hz: float, speed_cap: float | np.ndarray,
              dwell_steps: int = 1) -> EvalResult:
    """Paper and control-quality figures from run-on episodes. ``speed_cap``: the
    simulator's speed cap, rad/s, one for every joint or (7,) per joint."""
    succ, returns, lengths, final_d, final_d_runon, dwelled = [], [], [], [], [], []
    reach_steps, reach_speed, holds, rates, flips, at_cap, settled = [], [], [], [], [], [], []
    settle = int(round(policy_hz))  # 1 s of policy steps
    for r in records:
        inside = r.distances <= threshold
        first = int(np.argmax(inside)) if inside.any() and r.safety_stop is None else None  # a stop fails
        T = len(r.distances)
        succ.append(first is not None)
        if first is None:
            returns.append(-float(T))
            lengths.append(T)
            final_d.append(float(r.distances[-1]))
        else:
            returns.append(-float(first))  # -1 per step before the reaching step, 0 on it
            lengths.append(first + 1)
            final_d.append(float(r.distances[first]))
            reach_steps.append(first + 1)
            # EE speed over each step: speeds[k] from ee[k] to ee[k + 1] (ee[k + 1] is after step k)
            speeds = np.linalg.norm(np.diff(r.ee, axis=0), axis=1) * policy_hz
            reach_speed.append(float(speeds[first]))
            after = inside[first + 1 :]
            holds.append(float(after.mean()) if len(after) else 1.0)
            if len(speeds[first + 1 + settle :]):
                settled.append(float(speeds[first + 1 + settle :].mean()))
        final_d_runon.append(float(r.distances[-1]))
        dwelled.append(longest_run(inside) >= dwell_steps)
        if len(r.actions) > 1:
            rates.append(np.linalg.norm(np.diff(r.actions, axis=0), axis=1).mean())
        flips.append(chatter(r.qd))
        at_cap.append(np.mean(np.abs(r.qd[1:]) >= 0.99 * speed_cap))
    per_joint = np.mean(flips, axis=0)
    peak_qd = np.max([np.abs(r.qd).max(axis=0) for r in records], axis=0)
    taus = [r.tau for r in records if r.tau is not None and len(r.tau)]
    peak_tau = np.max([np.abs(t).max(axis=0) for t in taus], axis=0) if taus else None
    mean = lambda xs: float(np.mean(xs)) if xs else None  # noqa: E731
    return EvalResult(
        episodes=len(records),
        success_rate=float(np.mean(succ)),
        mean_return=float(np.mean(returns)),
        mean_length=float(np.mean(lengths)),
        mean_final_distance=float(np.mean(final_d)),
        mean_steps_to_reach=mean(reach_steps),
        mean_ee_speed_at_reach=mean(reach_speed),
        hold_fraction=mean(holds),
        action_rate=float(np.mean(rates)) if rates else 0.0,
        chatter_per_joint=[round(float(x), 4) for x in per_joint],
        chatter_max=float(per_joint.max()),
        frac_at_velocity_cap=float(np.mean(at_cap)),
        mean_final_distance_runon=float(np.mean(final_d_runon)),
        dwell_steps=int(dwell_steps),
        dwell_success_rate=float(np.mean(dwelled)),
        inside_at_limit=float(np.mean(np.array(final_d_runon) <= threshold)),
        peak_joint_speed=[round(float(x), 4) for x in peak_qd],
        peak_joint_torque=None if peak_tau is None else [round(float(x), 3) for x in peak_tau],
        speed_limit_ratio=speed_limit_ratio(peak_qd),
        torque_limit_ratio=None if peak_tau is None else torque_limit_ratio(peak_tau),
        limiter_share=float(sum(r.limited for r in records) / max(1, NUM_JOINTS * sum(r.physics_steps for r in records))),
        safety_stops=sum(r.safety_stop is not None for r in records),
        safety_stop_reasons=[r.safety_stop for r in records if r.safety_stop is not None],
        final_distance_median=float(np.median(final_d_runon)),
        final_distance_p95=float(np.percentile(final_d_runon, 95)),
        ee_speed_settled=mean(settled),
        successes=[bool(s) for s in succ],
    )


def evaluate(env: IiwaReachEnv, policy: Policy, episodes: int, seed: int, dwell_steps: int | None = None) -> EvalResult:
    """``episodes`` deterministic run-on episodes; the first reset is seeded with ``seed``
    (so every evaluation with the same seed sees the same goals and dynamics).
    ``dwell_steps``: N of the dwell success (default: the task's ``success_dwell_steps``)."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    records = [run_episode(env, policy, seed if i == 0 else None) for i in range(episodes)]
    return summarize(
        records, env.task_config.distance_threshold, env.sim_config.policy_hz, np.array(env.sim_config.velocity_limits),
        env.task_config.success_dwell_steps if dwell_steps is None else int(dwell_steps),
    )


__all__ = [
    "EvalResult",
    "EpisodeRecord",
    "NUM_JOINTS",
    "chatter",
    "convergence_step",
    "evaluate",
    "final_success",
    "longest_run",
    "run_episode",
    "summarize",
]
