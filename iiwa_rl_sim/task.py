"""The reaching task: goal boxes, sparse reward, success — pure NumPy, no simulator.

The reward means the same in every stage (0 within δ of the goal, −1 otherwise); stages
only change the box goals are drawn from. :func:`compute_reward` is vectorized over any
leading batch shape, as HER needs.
"""

from __future__ import annotations

import math

import numpy as np

from iiwa_rl_sim.config import TaskConfig


def goal_distance(achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
    """Euclidean distance, m, over the last axis; shape ``(...)`` for inputs ``(..., 3)``.

    Computed in float64 as ``sqrt(dx² + dy² + dz²)``, element by element, so that
    :func:`point_distance` (the env's per-step path) gives the same bits for one pair
    as this function gives for a batch HER recomputes from the same float32 goals.
    """
    a = np.asarray(achieved_goal, dtype=np.float64)
    d = np.asarray(desired_goal, dtype=np.float64)
    dx, dy, dz = a[..., 0] - d[..., 0], a[..., 1] - d[..., 1], a[..., 2] - d[..., 2]
    return np.sqrt(dx * dx + dy * dy + dz * dz)


def point_distance(achieved_goal: np.ndarray, desired_goal: np.ndarray) -> float:
    """:func:`goal_distance` for a single pair of (3,) points, as a Python float (fast path)."""
    ax, ay, az = (float(v) for v in achieved_goal)
    bx, by, bz = (float(v) for v in desired_goal)
    dx, dy, dz = ax - bx, ay - by, az - bz
    return math.sqrt(dx * dx + dy * dy + dz * dz)


def compute_reward(
    achieved_goal: np.ndarray, desired_goal: np.ndarray, distance_threshold: float
) -> np.ndarray:
    """Sparse reward: 0.0 where ``‖achieved − desired‖ ≤ δ``, else −1.0; float32, shape ``(...)``."""
    d = goal_distance(achieved_goal, desired_goal)
    return -(d > distance_threshold).astype(np.float32)


def is_success(achieved_goal: np.ndarray, desired_goal: np.ndarray, distance_threshold: float) -> np.ndarray:
    """``‖achieved − desired‖ ≤ δ``; bool, shape ``(...)``."""
    return goal_distance(achieved_goal, desired_goal) <= distance_threshold


class ReachTask:
    """Goal sampling for curriculum stage k: g ~ U(g_c − R_k, g_c + R_k).

    Args:
        config: task settings (goal centre, half-extents, δ, start-distance check).
    """

    #: Give up redrawing after this many goals fall too close to the start.
    MAX_REDRAWS = 1000

    def __init__(self, config: TaskConfig | None = None) -> None:
        self.config = config if config is not None else TaskConfig()
        self._center = np.asarray(self.config.goal_center, dtype=np.float64)
        self._extents = np.asarray(self.config.stage_half_extents, dtype=np.float64)

    @property
    def num_stages(self) -> int:
        return self.config.num_stages

    def bounds(self, stage: int) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corner of stage ``stage`` (1-based), m, each (3,)."""
        self.check_stage(stage)
        r = self._extents[stage - 1]
        return self._center - r, self._center + r

    def check_stage(self, stage: int) -> int:
        if int(stage) != stage or not 1 <= stage <= self.num_stages:
            raise ValueError(f"stage must be an integer in 1..{self.num_stages}, got {stage!r}")
        return int(stage)

    def sample_goal(self, stage: int, rng: np.random.Generator, start_ee: np.ndarray | None = None) -> np.ndarray:
        """Draw a goal (m, (3,)) uniformly from stage ``stage``'s box.

        Goals within ``min_start_distance`` of ``start_ee`` are re-drawn (rejection
        sampling), so no episode starts already solved.
        """
        lo, hi = self.bounds(stage)
        for _ in range(self.MAX_REDRAWS):
            goal = rng.uniform(lo, hi)
            if start_ee is None or self.config.min_start_distance <= 0:
                return goal
            if goal_distance(goal, start_ee) >= self.config.min_start_distance:
                return goal
        raise RuntimeError(
            f"stage {stage}: no goal at least {self.config.min_start_distance} m from the start "
            f"EE {np.round(start_ee, 3).tolist()} in {self.MAX_REDRAWS} draws; move the home pose"
        )

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return compute_reward(achieved_goal, desired_goal, self.config.distance_threshold)

    def is_success(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return is_success(achieved_goal, desired_goal, self.config.distance_threshold)
