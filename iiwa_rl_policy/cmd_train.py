"""``iiwa-rl train`` and ``iiwa-rl evaluate``."""

from __future__ import annotations

import argparse
from pathlib import Path

from iiwa_rl_policy.cli import EPISODES, SEED, _print_json
from iiwa_rl_policy.errors import UserError
from iiwa_rl_policy.train_config import ALGOS
from iiwa_rl_sim.params import ParamSpec, cli_type

STEPS = ParamSpec("steps", "int", 300_000, "[1, 1000000000]", "env steps")


def cmd_train(args: argparse.Namespace) -> int:
    from iiwa_rl_policy.train_config import TrainConfig, profile_path
    from iiwa_rl_policy.training import TrainingError, train
    from iiwa_rl_sim.config import ConfigError

    out = Path(args.out)
    try:
        if args.resume:
            stored = out / "config.yaml"
            if not stored.is_file():
                raise UserError(f"{out}: no config.yaml, nothing to resume; start without --resume")
            cfg = TrainConfig.load(stored)
            for name, value in (("algo", args.algo), ("seed", args.seed)):
                if value is not None and getattr(cfg, name) != value:
                    raise UserError(f"--resume: the run in {out} has {name}={getattr(cfg, name)!r}, not {value!r}")
            if args.steps is not None:
                cfg.steps = args.steps  # extending a run's budget is allowed
        else:
            path = Path(args.config) if args.config else profile_path(args.profile)
            cfg = TrainConfig.load(path, algo=args.algo, seed=args.seed, steps=args.steps)
        cfg.validate()
    except ConfigError as exc:
        raise UserError(str(exc)) from exc
    env_factory = None
    if args.transport == "ros":
        try:
            from iiwa_rl_policy.ros_env import make_ros_env_factory
        except ImportError as exc:
            raise UserError(f"--transport ros is not available: {exc}") from exc
        env_factory = make_ros_env_factory()
    try:
        result = train(cfg, out, resume=args.resume, progress=not args.no_progress, env_factory=env_factory)
    except TrainingError as exc:
        raise UserError(str(exc)) from exc
    fs, cs = result["final_success"], result["convergence_step"]
    print(f"done: {cfg.algo} seed {cfg.seed}, {cfg.steps} steps -> {out}")
    print(f"  final success (mean of last 5 evaluations): {fs if fs is None else round(fs, 3)}")
    print(f"  convergence step: {cs}")
    print(f"  stage changes: {[(c['episode'], c['to_stage']) for c in result['stage_changes']]}")
    return 0


def load_for_evaluation(model_path: Path):
    """(model, TrainConfig) for a model file, with a one-line error if it is unusable.

    SB3's loader reads every member (and unpickles ``data``: only for files you trust), so
    the zip is checked first as a whole: sound directory, no member over
    ``actor.MAX_MEMBER_BYTES``, all of them under ``actor.MAX_ZIP_BYTES``."""
    from iiwa_rl_policy.actor import ModelFormatError, open_model_zip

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
    from stable_baselines3 import DDPG, SAC
    from stable_baselines3.common.vec_env import DummyVecEnv

    from iiwa_rl_policy.training import make_env

    cls = DDPG if cfg.is_ddpg else SAC
    env = DummyVecEnv([lambda: make_env(cfg, 3)])  # SB3 needs an env to load a HER model
    try:
        model = cls.load(str(model_path), env=env, device="cpu")
    except Exception as exc:  # SB3 raises many kinds on a corrupt file
        raise UserError(f"{model_path} could not be loaded as an SB3 {cls.__name__} model: "
                        f"{type(exc).__name__}: {exc}") from exc
    return model, cfg


def evaluation_policy(model_path: Path):
    """(obs -> action, TrainConfig). SAC models run through the safe actor (the policy
    node's loader: weights only, nothing unpickled); DDPG models through SB3."""
    from iiwa_rl_policy.actor import ModelFormatError, load_actor

    if not model_path.is_file():
        raise UserError(f"model file not found: {model_path}")
    cfg = _config_for_model(model_path)
    if cfg is not None and not cfg.is_ddpg:
        from iiwa_rl_sim.observation import ObservationBuilder

        task = cfg.task_config()
        obs_dim = ObservationBuilder(task.velocity_scale, task.prev_action_in_obs).obs_dim
        try:
            return load_actor(model_path, obs_dim).act, cfg
        except ModelFormatError as exc:
            raise UserError(str(exc)) from exc
    from iiwa_rl_policy.training import predictor

    model, cfg = load_for_evaluation(model_path)
    return predictor(model), cfg


def with_overrides(cfg, sim: list[str] | None, task: list[str] | None):
    """The model's TrainConfig with ``--sim``/``--task KEY=VALUE`` overrides on top of its
    own sim and task settings (as ``iiwa-rl rollout`` takes them)."""
    if not sim and not task:
        return cfg
    from iiwa_rl_policy.cli import _parse_overrides
    from iiwa_rl_policy.train_config import TrainConfig
    from iiwa_rl_sim.config import ConfigError

    data = cfg.to_dict()
    data["sim"] = {**data["sim"], **_parse_overrides(sim, "--sim")}
    data["task"] = {**data["task"], **_parse_overrides(task, "--task")}
    try:
        out = TrainConfig.from_dict(data)
        out.sim_config(), out.task_config()
    except (ConfigError, TypeError, ValueError) as exc:
        raise UserError(f"bad --sim/--task override: {exc}") from exc
    return out


def _config_for_model(model_path: Path):
    """train_config.config_for_model, its errors (bad YAML, bad values) as UserError."""
    from iiwa_rl_policy.train_config import config_for_model
    from iiwa_rl_sim.config import ConfigError

    try:
        return config_for_model(model_path)
    except ConfigError as exc:
        raise UserError(f"{model_path}: its training config is unusable: {exc}") from exc


def cmd_evaluate(args: argparse.Namespace) -> int:
    from iiwa_rl_policy.evaluation import evaluate
    from iiwa_rl_policy.training import make_env

    if args.episodes < 1:
        raise UserError(f"--episodes must be >= 1, got {args.episodes}")
    import torch

    torch.set_num_threads(1)  # small nets: more threads only fight other processes
    policy, cfg = evaluation_policy(Path(args.model))
    cfg = with_overrides(cfg, args.sim, args.task)
    env = make_env(cfg, args.stage)
    try:
        res = evaluate(env, policy, args.episodes, args.seed)
    finally:
        env.close()
    out = {"model": str(args.model), "stage": args.stage, "seed": args.seed, **res.to_dict()}
    out.pop("successes")
    if args.json:
        _print_json(out)
        return 0
    opt = lambda v, f: "n/a" if v is None else format(v, f)  # noqa: E731
    print(f"{args.model}: stage {args.stage}, {res.episodes} deterministic episodes, seed {args.seed}")
    print(f"  success rate             {res.success_rate:.3f}")
    if res.dwell_steps > 1:
        print(f"  dwell success            {res.dwell_success_rate:.3f} ({res.dwell_steps} consecutive steps within 0.05 m)")
    print(f"  mean return              {res.mean_return:.1f}")
    print(f"  mean steps to goal       {opt(res.mean_steps_to_reach, '.1f')} (successful episodes)")
    print(f"  mean final distance      {res.mean_final_distance:.4f} m (at episode end)")
    print(f"  EE speed at first reach  {opt(res.mean_ee_speed_at_reach, '.2f')} m/s")
    print(f"  hold fraction            {opt(res.hold_fraction, '.3f')} (run on to 500 steps)")
    print(f"  action rate              {res.action_rate:.3f} (mean |a_t - a_t-1|)")
    print(f"  chatter per joint        {res.chatter_per_joint} (max {res.chatter_max:.3f})")
    print(f"  at velocity cap          {res.frac_at_velocity_cap:.3f} of joint-steps")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train Curriculum-SAC-HER or a baseline (resumable)")
    p.add_argument("--algo", choices=ALGOS, default=None, help="default: the config's (curriculum-sac-her)")
    p.add_argument("--seed", type=cli_type(SEED), default=None)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--profile", default="default",
                   help="training profile: config/train/<profile>.yaml (default, paper, smooth_*, ...)")
    g.add_argument("--config", help="a training config YAML instead of a profile")
    p.add_argument("--out", required=True, help="run directory")
    p.add_argument("--steps", type=cli_type(STEPS), default=None, help="budget in env steps (default: the config's, 300000)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last checkpoint")
    p.add_argument("--transport", choices=["inprocess", "ros"], default="inprocess",
                   help="in-process env, or a running sim_node in lock-step over ROS 2")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("evaluate", help="deterministic evaluation of a trained model")
    p.add_argument("model", help="SB3 .zip (with its .config.yaml or config.yaml beside it)")
    p.add_argument("--episodes", type=cli_type(EPISODES), default=100)
    p.add_argument("--stage", type=int, choices=[1, 2, 3], default=3)
    p.add_argument("--seed", type=cli_type(SEED), default=12345)
    p.add_argument("--sim", action="append", metavar="KEY=VALUE",
                   help="override a SimConfig field of the model's physics, e.g. --sim mass_scale_range=[0.45,0.55]")
    p.add_argument("--task", action="append", metavar="KEY=VALUE",
                   help="override a TaskConfig field, e.g. --task action_delay_range=[1,1]")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_evaluate)


__all__ = ["register"]
