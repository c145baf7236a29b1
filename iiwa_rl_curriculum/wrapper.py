"""Feed a goal env's episode outcomes to the scheduler — exactly at the episode boundary.

A vectorized env resets an episode inside its own ``step`` call, before any training
callback sees the outcome. Recording the outcome here, in the wrapper's ``step``, lets an
advance take effect on the very next episode (Algorithm 1: outcome → scheduler → next
goal), with no one-episode lag.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from iiwa_rl_curriculum.scheduler import CurriculumScheduler


class CurriculumWrapper(gym.Wrapper):
    """Drives ``env.set_stage`` from a :class:`CurriculumScheduler`.

    Args:
        env: an env with ``set_stage(k)`` and ``terminate_on_success`` on its unwrapped
            object and ``info["is_success"]`` on every step.
        scheduler: the scheduler; its current stage is applied at once.
        run_on_from_stage: from this stage on, episodes no longer end on success but
            run on to the time limit (so the agent learns to stay); None keeps the env's
            setting throughout.
    """

    def __init__(self, env: gym.Env, scheduler: CurriculumScheduler, run_on_from_stage: int | None = None) -> None:
        super().__init__(env)
        self.scheduler = scheduler
        self.run_on_from_stage = run_on_from_stage
        self._ends_on_success = bool(env.unwrapped.terminate_on_success)
        self.sync_stage()

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            if self.scheduler.record(bool(info.get("is_success", False))):
                self.sync_stage()
            info = dict(info, curriculum_stage=self.scheduler.stage)
        return obs, reward, terminated, truncated, info

    def sync_stage(self) -> None:
        """Apply the scheduler's stage (after an advance, a manual change or a restore)
        and the termination rule that goes with it."""
        env = self.env.unwrapped
        env.set_stage(self.scheduler.stage)
        run_on = self.run_on_from_stage is not None and self.scheduler.stage >= self.run_on_from_stage
        env.terminate_on_success = self._ends_on_success and not run_on

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        return self.env.unwrapped.compute_reward(achieved_goal, desired_goal, info)
