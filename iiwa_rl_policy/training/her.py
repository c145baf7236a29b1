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

:meth:`GoalTerminalHerReplayBuffer.sample` draws the same transitions and goals as SB3's
(the same calls on NumPy's global generator, in the same order) and returns the same
tensors, in one pass over the buffer instead of two (real and virtual) and with the valid
transitions kept between calls instead of found again in the whole buffer every call
(``benchmarks/her_sample.py`` prints both side by side; ``test_her`` checks equality).

It also stores each step's goal-independent penalty (``info["penalty"]``, e.g. the
torque-rate penalty) in an array of its own and adds it to the relabelled sparse reward,
so the penalty survives relabelling without ``copy_info_dict`` (SB3 passes empty infos to
``compute_reward`` by default, and a penalty carried in ``info`` would silently vanish).
The goal-dependent arrival shaping (``goal_speed_ref``) is recomputed for the new goal:
``compute_reward`` gets the stored achieved goals before the steps as
``info["prev_achieved_goal"]``.

A step on which the robot's safety monitor stopped the arm (``info["safety_stop"]``) is
terminal for every goal, real or virtual: the episode ended there whatever it was aiming at;
its ``safety_stop_penalty`` is part of the stored goal-independent penalty.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy
from stable_baselines3.common.vec_env import VecNormalize


def _take(array: np.ndarray, flat: np.ndarray) -> np.ndarray:
    """``array[b, e]`` for ``flat = b * n_envs + e``: one ``np.take`` over the (buffer x
    envs) rows, ~3x faster than indexing with two index arrays."""
    return np.take(array.reshape(-1, *array.shape[2:]), flat, axis=0)


def _tensor(array: np.ndarray, device) -> th.Tensor:
    """SB3's ``to_torch`` without its copy (the arrays here are fresh: a CPU tensor can
    share their memory)."""
    return th.as_tensor(array, device=device)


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
        self.stops = np.zeros((self.buffer_size, self.n_envs), dtype=bool)  # the safety monitor ended it here

    def add(self, obs, next_obs, action, reward, done, infos) -> None:  # type: ignore[override]
        self.penalties[self.pos] = np.array([info.get("penalty", 0.0) for info in infos], dtype=np.float32)
        self.ends_on_success[self.pos] = [bool(info.get("terminate_on_success", self.terminate_on_success))
                                          for info in infos]
        self.stops[self.pos] = ["safety_stop" in info for info in infos]
        if np.any(done) or np.any(self.ep_length[self.pos] > 0):  # an episode ends, or an old one is overwritten
            self._valid = None
        super().add(obs, next_obs, action, reward, done, infos)

    def truncate_last_trajectory(self) -> None:
        self._valid = None
        super().truncate_last_trajectory()

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state.pop("_valid", None)  # a cache: found again after loading
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        self._valid = None
        if "ends_on_success" not in state:  # a buffer pickled before the per-step flag
            self.ends_on_success = np.full((self.buffer_size, self.n_envs), self.terminate_on_success)
        if "success_dwell_steps" not in state:  # pickled before dwell existed: first touch
            self.success_dwell_steps = 1
        if "stops" not in state:  # pickled before the safety monitor: no stops
            self.stops = np.zeros((self.buffer_size, self.n_envs), dtype=bool)

    _valid: np.ndarray | None = None  # flat indices of the transitions of finished episodes

    def valid_indices(self) -> np.ndarray:
        """``np.flatnonzero(ep_length > 0)``, as SB3's sample finds it, kept until an
        episode ends or an old one is overwritten (``add``) or the last one is truncated."""
        if self._valid is None:
            self._valid = np.flatnonzero(self.ep_length > 0)
        return self._valid

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> DictReplayBufferSamples:  # type: ignore[override]
        """SB3's ``HerReplayBuffer.sample``, in one pass: the first ``her_ratio`` of the
        drawn transitions get virtual goals, and the batch is the real ones then the virtual
        ones, as SB3 concatenates them."""
        valid = self.valid_indices()
        if valid.size == 0:
            raise RuntimeError(
                "Unable to sample before the end of the first episode. We recommend choosing a value "
                "for learning_starts that is greater than the maximum number of timesteps in the environment."
            )
        drawn = np.random.choice(valid, size=batch_size, replace=True)
        n_virtual = int(self.her_ratio * batch_size)
        n_real = batch_size - n_virtual
        # real rows first, then the virtual ones (SB3's order); flat = batch * n_envs + env
        flat = np.concatenate([drawn[n_virtual:], drawn[:n_virtual]])
        obs = {key: _take(o, flat) for key, o in self.observations.items()}
        next_obs = {key: _take(o, flat) for key, o in self.next_observations.items()}
        new_goals = self._drawn_goals(flat[n_real:])
        obs["desired_goal"][n_real:] = new_goals
        next_obs["desired_goal"][n_real:] = new_goals
        rewards = _take(self.rewards, flat).astype(np.float32)
        if n_virtual:
            assert self.env is not None, "GoalTerminalHerReplayBuffer needs a VecEnv to compute rewards"
            before = {"prev_achieved_goal": obs["achieved_goal"][n_real:]}  # for the arrival shaping
            sparse = self.env.env_method("compute_reward", next_obs["achieved_goal"][n_real:], new_goals, before,
                                         indices=[0])[0]
            rewards[n_real:] = sparse.astype(np.float32) + _take(self.penalties, flat[n_real:])
        b, e = np.unravel_index(flat, self.ep_length.shape)
        dones = self._dones(next_obs["achieved_goal"], obs["desired_goal"], b, e)
        obs = self._normalize_obs(obs, env)  # type: ignore[assignment]
        next_obs = self._normalize_obs(next_obs, env)  # type: ignore[assignment]
        return DictReplayBufferSamples(
            observations={k: _tensor(v, self.device) for k, v in obs.items()},
            actions=_tensor(_take(self.actions, flat), self.device),
            next_observations={k: _tensor(v, self.device) for k, v in next_obs.items()},
            dones=_tensor(dones.reshape(-1, 1), self.device),
            rewards=_tensor(self._normalize_reward(rewards.reshape(-1, 1), env), self.device),  # type: ignore[attr-defined]
        )

    def _drawn_goals(self, flat: np.ndarray) -> np.ndarray:
        """SB3's ``_sample_goals`` for flat indices: the same draws from the global
        generator (one ``randint`` for future and episode, none for final)."""
        start, length = _take(self.ep_start, flat), _take(self.ep_length, flat)
        if self.goal_selection_strategy == GoalSelectionStrategy.FINAL:
            in_episode = length - 1
        elif self.goal_selection_strategy == GoalSelectionStrategy.FUTURE:
            in_episode = np.random.randint((flat // self.n_envs - start) % self.buffer_size, length)
        elif self.goal_selection_strategy == GoalSelectionStrategy.EPISODE:
            in_episode = np.random.randint(0, length)
        else:
            raise ValueError(f"Strategy {self.goal_selection_strategy} for sampling goals not supported!")
        rows = (in_episode + start) % self.buffer_size
        return _take(self.next_observations["achieved_goal"], rows * self.n_envs + flat % self.n_envs)

    def _success(self, next_achieved: np.ndarray, goal: np.ndarray) -> np.ndarray:
        from iiwa_rl_sim.task import goal_distance

        return goal_distance(next_achieved, goal) <= self.distance_threshold

    def _dones(self, next_achieved: np.ndarray, goal: np.ndarray, batch_indices, env_indices) -> np.ndarray:
        """Terminal = the dwell for the goal completes here (for N = 1: the goal is met)
        *and* the transition's episode ended on success — or the safety monitor stopped the
        arm on it (terminal whatever the goal: the episode ended there for every goal)."""
        ends = self.ends_on_success[batch_indices, env_indices]
        met = self._success(next_achieved, goal)
        if self.success_dwell_steps > 1:
            batch_indices = np.asarray(batch_indices)
            in_episode = (batch_indices - self.ep_start[batch_indices, env_indices]) % self.buffer_size
            for k in range(1, self.success_dwell_steps):
                earlier = (batch_indices - k) % self.buffer_size
                ag = self.next_observations["achieved_goal"][earlier, env_indices]
                met &= (in_episode >= k) & self._success(ag, goal)
        return ((met & ends) | self.stops[batch_indices, env_indices]).astype(np.float32)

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
        before = {"prev_achieved_goal": obs["achieved_goal"]}  # for the arrival shaping
        sparse = self.env.env_method("compute_reward", next_obs["achieved_goal"], new_goals, before, indices=[0])[0]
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
