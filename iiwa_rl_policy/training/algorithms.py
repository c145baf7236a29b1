"""The model of a run's config on Stable-Baselines3 (or SBX, ``backend: sbx``): built for
its algorithm (SAC or DDPG, HER's replay buffer where the config uses it), saved as a
best/final model, loaded from a model file or a checkpoint (its replay buffer too, under
today's module paths), and its deterministic ``obs -> action`` for evaluations.

SB3, SBX and torch are imported when a model is made, not with this module.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Callable

import numpy as np

from iiwa_rl_policy.training.config import TrainConfig


def build_model(cfg: TrainConfig, vec_env, tb_dir: Path | None):
    """The SB3 model for ``cfg.algo`` on ``vec_env``."""
    from stable_baselines3 import DDPG, SAC
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    from iiwa_rl_policy.training.her import GoalTerminalHerReplayBuffer

    s = cfg.sac
    common = dict(
        learning_rate=s.learning_rate,
        buffer_size=s.buffer_size,
        learning_starts=s.learning_starts,
        batch_size=s.batch_size,
        tau=s.tau,
        gamma=s.gamma,
        train_freq=s.train_freq,
        gradient_steps=s.gradient_steps,
        policy_kwargs=dict(net_arch=list(s.net_arch)),
        seed=cfg.seed,
        verbose=0,
        tensorboard_log=str(tb_dir) if tb_dir else None,
        device="cpu",
    )
    if s.n_critics != 2:  # SB3's and SBX's default, left out of the kwargs so old runs' configs stay equal
        common["policy_kwargs"]["n_critics"] = s.n_critics
    if s.critic_layer_norm or s.critic_dropout:  # DroQ; validate() allows it on sbx only
        common["policy_kwargs"].update(layer_norm=s.critic_layer_norm, dropout_rate=float(s.critic_dropout))
    if cfg.uses_her:
        common["replay_buffer_class"] = GoalTerminalHerReplayBuffer
        common["replay_buffer_kwargs"] = dict(
            n_sampled_goal=cfg.her.n_sampled_goal,
            goal_selection_strategy=cfg.her.goal_selection_strategy,
            terminate_on_success=cfg.terminate_on_success,
            distance_threshold=cfg.task_config().distance_threshold,
            success_dwell_steps=cfg.task_config().success_dwell_steps,
        )
    if cfg.is_ddpg:
        n = vec_env.action_space.shape[0]
        if cfg.ddpg.noise == "ou":
            noise = OrnsteinUhlenbeckActionNoise(np.zeros(n), cfg.ddpg.noise_sigma * np.ones(n), theta=cfg.ddpg.noise_theta)
        else:
            noise = NormalActionNoise(np.zeros(n), cfg.ddpg.noise_sigma * np.ones(n))
        return DDPG("MultiInputPolicy", vec_env, action_noise=noise, **common)
    if cfg.backend == "sbx":
        from iiwa_rl_policy.training import sbx_backend

        model = sbx_backend.sac_class()("MultiInputPolicy", vec_env, ent_coef=s.ent_coef, **common)
        model.rollout_actor = s.rollout_actor
        return model
    return SAC("MultiInputPolicy", vec_env, ent_coef=s.ent_coef, **common)


#: Module paths of classes pickled in checkpoints before the ``iiwa_rl_policy.training``
#: package existed -> where they live now, so a run started by an earlier revision resumes
#: with this one.
PICKLE_RENAMES = {"iiwa_rl_policy.her": "iiwa_rl_policy.training.her"}


class _RenamingUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        return super().find_class(PICKLE_RENAMES.get(module, module), name)


def load_replay_buffer(model, path: Path) -> None:
    """``model.load_replay_buffer(path, truncate_last_traj=True)`` for our own checkpoint
    files, with :data:`PICKLE_RENAMES` applied (SB3's loader would look for the buffer
    class under its old module path and fail)."""
    from stable_baselines3 import HerReplayBuffer

    with open(path, "rb") as f:
        buffer = _RenamingUnpickler(f).load()  # our own checkpoint file, as rng.pkl
    if isinstance(buffer, HerReplayBuffer):
        buffer.set_env(model.env)
        buffer.truncate_last_trajectory()
    buffer.device = model.device
    model.replay_buffer = buffer


def load_model(cfg: TrainConfig, path: Path, vec_env):
    """An SB3 model file of a run with config ``cfg``. The replay buffer class is given,
    not unpickled from the file: a zip saved before the ``iiwa_rl_policy.training``
    package existed names it by its old module path (``iiwa_rl_policy.her``)."""
    from stable_baselines3 import DDPG, SAC

    from iiwa_rl_policy.training.her import GoalTerminalHerReplayBuffer

    cls = DDPG if cfg.is_ddpg else SAC
    if cfg.backend == "sbx":
        from iiwa_rl_policy.training import sbx_backend

        cls = sbx_backend.sac_class()
    custom = {"replay_buffer_class": GoalTerminalHerReplayBuffer} if cfg.uses_her else None
    model = cls.load(str(path), env=vec_env, device="cpu", custom_objects=custom)
    if cfg.backend == "sbx":
        model.rollout_actor = cfg.sac.rollout_actor
    return model


def save_model(cfg: TrainConfig, model, path: Path) -> None:
    """A best/final model file: SB3's own zip, or for the SBX backend the actor in SB3's
    zip format plus the native ``<stem>.sbx.zip`` (see :mod:`~iiwa_rl_policy.training.sbx_backend`)."""
    if cfg.backend == "sbx":
        from iiwa_rl_policy.training import sbx_backend

        sbx_backend.save(model, path)
    else:
        model.save(path)


def predictor(model, backend: str = "sb3") -> Callable[[dict[str, np.ndarray]], np.ndarray]:
    """Deterministic ``obs -> action`` (the actor's mean): SB3's ``model.predict``; for
    the SBX backend the actor's weights copied once into a :class:`~iiwa_rl_policy.actor.SafeActor`
    (NumPy float32; the same actions as SBX's own to float32 rounding, at a fraction of a
    JAX dispatch per step, 0.9 ms here, which made the evaluations most of a fast run)."""
    if backend == "sbx":
        from iiwa_rl_policy.training import sbx_backend

        return sbx_backend.safe_actor(model).act
    return lambda obs: model.predict(obs, deterministic=True)[0]


__all__ = ["PICKLE_RENAMES", "build_model", "load_model", "load_replay_buffer", "predictor", "save_model"]
