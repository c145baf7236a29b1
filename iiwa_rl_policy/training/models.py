"""Loading a trained model to evaluate it: the model file checked, the training config
beside it read, SAC through the safe actor and DDPG through SB3. Errors a user can fix
are :class:`~iiwa_rl_policy.errors.UserError` (one line)."""

from __future__ import annotations

from pathlib import Path

from iiwa_rl_policy.errors import UserError


def load_for_evaluation(model_path: Path):
    """(model, TrainConfig) for a model file, with a one-line error if it is unusable.

    SB3's loader reads every member (and unpickles ``data``: only for files you trust), so
    the zip is checked first as a whole: sound directory, no member over
    ``model_zip.MAX_MEMBER_BYTES``, all of them under ``model_zip.MAX_ZIP_BYTES``."""
    from iiwa_rl_policy.model_zip import ModelFormatError, open_model_zip

    if not model_path.is_file():
        raise UserError(f"model file not found: {model_path}")
    try:
        open_model_zip(model_path, whole=True).close()
    except ModelFormatError as exc:
        raise UserError(str(exc)) from exc
    cfg = _config_for_model(model_path)
    if cfg is None:
        raise UserError(f"no config beside {model_path} ({model_path.stem}.config.yaml or config.yaml): "
                        "cannot know the sim/task settings it was trained with")
    from stable_baselines3.common.vec_env import DummyVecEnv

    from iiwa_rl_policy.training.algorithms import load_model
    from iiwa_rl_policy.training.trainer import make_env

    env = DummyVecEnv([lambda: make_env(cfg, cfg.num_stages)])  # SB3 needs an env to load a HER model
    try:
        model = load_model(cfg, model_path, env)
    except Exception as exc:  # SB3 raises many kinds on a corrupt file
        raise UserError(f"{model_path} could not be loaded as an SB3 {'DDPG' if cfg.is_ddpg else 'SAC'} model: "
                        f"{type(exc).__name__}: {exc}") from exc
    return model, cfg


def evaluation_policy(model_path: Path):
    """(obs -> action, TrainConfig). SAC models run through the safe actor (the policy
    node's loader: weights only, nothing unpickled); DDPG models through SB3."""
    from iiwa_rl_policy.actor import load_actor
    from iiwa_rl_policy.model_zip import ModelFormatError

    if not model_path.is_file():
        raise UserError(f"model file not found: {model_path}")
    cfg = _config_for_model(model_path)
    if cfg is not None and not cfg.is_ddpg:
        from iiwa_rl_sim.observation import ObservationBuilder

        task = cfg.task_config()
        obs_dim = ObservationBuilder.for_task(task).obs_dim
        try:
            return load_actor(model_path, obs_dim).act, cfg
        except ModelFormatError as exc:
            raise UserError(str(exc)) from exc
    from iiwa_rl_policy.training.algorithms import predictor

    model, cfg = load_for_evaluation(model_path)
    return predictor(model), cfg


def _config_for_model(model_path: Path):
    """training.config.config_for_model, its errors (bad YAML, bad values) as UserError."""
    from iiwa_rl_policy.training.config import config_for_model
    from iiwa_rl_sim.config import ConfigError

    try:
        return config_for_model(model_path)
    except ConfigError as exc:
        raise UserError(f"{model_path}: its training config is unusable: {exc}") from exc
