"""Roll a policy out in ``IiwaReachEnv`` and measure what the arm does.

Pure core (no rclpy): used by ``iiwa-rl rollout`` and the fidelity measurements.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from iiwa_rl_sim.env import IiwaReachEnv

Policy = Callable[[dict[str, np.ndarray]], np.ndarray]

#: A joint counts as "at the cap" above this share of the speed cap.
CAP_FRACTION = 0.99
#: A joint counts as "at its limit" within this distance of (or beyond) it, rad.
LIMIT_MARGIN = 1e-3


def make_policy(name: str, env: IiwaReachEnv, seed: int) -> Policy:
    """A scripted policy: ``random`` (uniform actions, own RNG) or ``zero`` (no torque)."""
    if name == "random":
        rng = np.random.default_rng(seed + 7919)
        return lambda obs: rng.uniform(-1.0, 1.0, size=env.action_space.shape)
    if name == "zero":
        return lambda obs: np.zeros(env.action_space.shape)
    raise ValueError(f"unknown policy {name!r}; choose 'random' or 'zero'")


@dataclass
class RolloutStats:
    """Figures over all episodes of a rollout.

    Attributes:
        episodes: number of episodes.
        success_rate: share of episodes that reached the goal.
        mean_closest_approach: mean over episodes of the smallest EE–goal distance, m.
        mean_steps: mean episode length, policy steps.
        frac_at_velocity_cap: share of (step, joint) samples with |q̇| ≥ 0.99 · cap.
        frac_at_joint_limit: share of (step, joint) samples at or beyond a joint limit.
        max_limit_overshoot: largest excursion beyond a joint limit, rad.
        per_joint_at_velocity_cap: the velocity-cap share per joint, (7,).
    """

    episodes: int
    success_rate: float
    mean_closest_approach: float
    mean_steps: float
    frac_at_velocity_cap: float
    frac_at_joint_limit: float
    max_limit_overshoot: float
    per_joint_at_velocity_cap: list[float]

    def to_dict(self) -> dict:
        return asdict(self)


def rollout(env: IiwaReachEnv, policy: Policy, episodes: int, seed: int) -> RolloutStats:
    """Run ``episodes`` episodes (the first reset seeded with ``seed``) and measure them."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    cap = env.sim_config.max_joint_velocity
    lo, hi = env.sim.lower_limits, env.sim.upper_limits
    successes, closest, lengths = [], [], []
    at_cap = np.zeros(7)
    at_limit, samples, overshoot = 0, 0, 0.0
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed if ep == 0 else None)
        best, success, steps = np.inf, False, 0
        while True:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            steps += 1
            best = min(best, info["distance"])
            success = success or info["is_success"]
            q, qd = env.sim.joint_state()
            at_cap += np.abs(qd) >= CAP_FRACTION * cap
            at_limit += int(np.sum((q <= lo + LIMIT_MARGIN) | (q >= hi - LIMIT_MARGIN)))
            overshoot = max(overshoot, float(np.max(np.maximum(lo - q, q - hi))))
            samples += 7
            if terminated or truncated:
                break
        successes.append(success)
        closest.append(best)
        lengths.append(steps)
    n_steps = samples / 7
    return RolloutStats(
        episodes=episodes,
        success_rate=float(np.mean(successes)),
        mean_closest_approach=float(np.mean(closest)),
        mean_steps=float(np.mean(lengths)),
        frac_at_velocity_cap=float(at_cap.sum() / samples),
        frac_at_joint_limit=float(at_limit / samples),
        max_limit_overshoot=max(0.0, overshoot),
        per_joint_at_velocity_cap=(at_cap / n_steps).round(4).tolist(),
    )
