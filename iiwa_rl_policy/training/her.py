"""HER that is right when episodes end on success, and that keeps shaping penalties.

SB3's :class:`~stable_baselines3.HerReplayBuffer` recomputes the reward of a relabelled
transition from its new (virtual) goal but keeps the *original* ``done``. With
termination on success that is wrong both ways:

* a transition that reached the *real* goal is stored with ``done = 1``; relabelled with
  a virtual goal it did not reach, it would still cut the bootstrap (as if the episode
  had ended there for that goal — it would not have);
* a transition that reaches the *virtual* goal (reward 0) keeps ``done = 0`` and
  bootstraps past a success at which the episode would have stopped.

:class:`GoalTerminalHerReplayBuffer` sets, for every sampled transition (real or
virtual), ``done = success(next achieved goal, goal)`` when the env terminates on success
and ``done = 0`` otherwise. Time-limit truncation is never terminal.

With a dwell (``success_dwell_steps`` N > 1: the episode ends once the EE has stayed in
the goal ball for N consecutive steps), a transition is terminal for a goal when it and
the N − 1 transitions before it *in the same episode* all end within δ of that goal —
computed from the stored achieved goals, so a virtual goal gets exactly the termination
the env would have given it. The step reward stays 0 / −1 by distance; the counter is
not in the observation, which is benign: inside the ball every step earns 0, so a state
that terminates there and one that stays there have the same value, 0.

It also stores each step's goal-independent penalty (``info["penalty"]``, e.g. the
torque-rate penalty) in an array of its own and adds it to the relabelled sparse reward,
so the penalty survives relabelling without ``copy_info_dict`` (SB3 passes empty infos to
``compute_reward`` by default, and a penalty carried in ``info`` would silently vanish).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize


class GoalTerminalHerReplayBuffer(HerReplayBuffer):
    """HER buffer whose ``done`` follows the goal each sample is judged against.

    Args (beyond :class:`~stable_baselines3.HerReplayBuffer`'s):
        terminate_on_success: the env ends episodes on success (so a transition that
            meets its goal is terminal) — the default for steps whose ``info`` does not
            say; each step's ``info["terminate_on_success"]`` (set by the env) wins, so a
            run can switch to run-on episodes midway (e.g. from Stage 3) and old and new
            transitions each keep their own meaning.
        distance_threshold: success radius δ, m — must match the env's.
        success_dwell_steps: N, consecutive steps within δ an episode needs to succeed
            — must match the env's (1 = the first touch).
    """

    def __init__(
        self,
        *args: Any,
        terminate_on_success: bool = True,
        distance_threshold: float = 0.05,
        success_dwell_steps: int = 1,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, **kwargs)
        if int(success_dwell_steps) < 1:
            raise ValueError(f"success_dwell_steps must be >= 1, got {success_dwell_steps!r}")
        self.terminate_on_success = bool(terminate_on_success)
        self.distance_threshold = float(distance_threshold)
        self.success_dwell_steps = int(success_dwell_steps)
        self.penalties = np.zeros((self.buffer_size, self.n_envs), dtype=np.float32)
        self.ends_on_success = np.zeros((self.buffer_size, self.n_envs), dtype=bool)

    def add(self, obs, next_obs, action, reward, done, infos) -> None:  # type: ignore[override]
        self.penalties[self.pos] = np.array([info.get("penalty", 0.0) for info in infos], dtype=np.float32)
        self.ends_on_success[self.pos] = [bool(info.get("terminate_on_success", self.terminate_on_success))
                                          for info in infos]
        super().add(obs, next_obs, action, reward, done, infos)

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        if "ends_on_success" not in state:  # a buffer pickled before the per-step flag
            self.ends_on_success = np.full((self.buffer_size, self.n_envs), self.terminate_on_success)
        if "success_dwell_steps" not in state:  # pickled before dwell existed: first touch
            self.success_dwell_steps = 1

    def _success(self, next_achieved: np.ndarray, goal: np.ndarray) -> np.ndarray:
        from iiwa_rl_sim.task import goal_distance

        return goal_distance(next_achieved, goal) <= self.distance_threshold

    def _dones(self, next_achieved: np.ndarray, goal: np.ndarray, batch_indices, env_indices) -> np.ndarray:
        """Terminal = the dwell for the goal completes here (for N = 1: the goal is met)
        *and* the transition's episode ended on success."""
        ends = self.ends_on_success[batch_indices, env_indices]
        met = self._success(next_achieved, goal)
        if self.success_dwell_steps > 1:
            batch_indices = np.asarray(batch_indices)
            in_episode = (batch_indices - self.ep_start[batch_indices, env_indices]) % self.buffer_size
            for k in range(1, self.success_dwell_steps):
                earlier = (batch_indices - k) % self.buffer_size
                ag = self.next_observations["achieved_goal"][earlier, env_indices]
                met &= (in_episode >= k) & self._success(ag, goal)
        return (met & ends).astype(np.float32)

    def _get_real_samples(self, batch_indices, env_indices, env: VecNormalize | None = None):
        samples = super()._get_real_samples(batch_indices, env_indices, env)
        next_ag = self.next_observations["achieved_goal"][batch_indices, env_indices]
        goal = self.observations["desired_goal"][batch_indices, env_indices]
        dones = self._dones(next_ag, goal, batch_indices, env_indices).reshape(-1, 1)
        return samples._replace(dones=self.to_torch(dones))

    def _get_virtual_samples(self, batch_indices, env_indices, env: VecNormalize | None = None):
        obs = {key: o[batch_indices, env_indices, :] for key, o in self.observations.items()}
        next_obs = {key: o[batch_indices, env_indices, :] for key, o in self.next_observations.items()}
        new_goals = self._sample_goals(batch_indices, env_indices)
        obs["desired_goal"] = new_goals
        next_obs["desired_goal"] = new_goals
        assert self.env is not None, "GoalTerminalHerReplayBuffer needs a VecEnv to compute rewards"
        sparse = self.env.env_method("compute_reward", next_obs["achieved_goal"], new_goals, None, indices=[0])[0]
        rewards = sparse.astype(np.float32) + self.penalties[batch_indices, env_indices]
        dones = self._dones(next_obs["achieved_goal"], new_goals, batch_indices, env_indices)
        obs = self._normalize_obs(obs, env)  # type: ignore[assignment]
        next_obs = self._normalize_obs(next_obs, env)  # type: ignore[assignment]
        return DictReplayBufferSamples(
            observations={k: self.to_torch(v) for k, v in obs.items()},
            actions=self.to_torch(self.actions[batch_indices, env_indices]),
            next_observations={k: self.to_torch(v) for k, v in next_obs.items()},
            dones=self.to_torch(dones.reshape(-1, 1)),
            rewards=self.to_torch(self._normalize_reward(rewards.reshape(-1, 1), env)),  # type: ignore[attr-defined]
        )
