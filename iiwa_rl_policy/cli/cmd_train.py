"""``iiwa-rl train`` and ``iiwa-rl evaluate``."""

from __future__ import annotations

import argparse
from pathlib import Path

from iiwa_rl_policy.cli.common import EPISODES, SEED, _print_json, print_reach_figures
from iiwa_rl_policy.errors import UserError
from iiwa_rl_policy.training.config import ALGOS
from iiwa_rl_policy.training.models import evaluation_policy
from iiwa_rl_sim.params import ParamSpec, cli_type

STEPS = ParamSpec("steps", "int", 300_000, "[1, 1000000000]", "env steps")


def cmd_train(args: argparse.Namespace) -> int:
    from iiwa_rl_policy.training.config import TrainConfig, profile_path
    from iiwa_rl_policy.training.trainer import TrainingError, train
    from iiwa_rl_sim.config import ConfigError

    out = Path(args.out)
    try:
        if args.resume:
            stored = out / "config.yaml"
            if not stored.is_file():
                raise UserError(f"{out}: no config.yaml, nothing to resume; start without --resume")
            cfg = TrainConfig.load(stored)
            for name, value in (("algo", args.algo), ("seed", args.seed), ("backend", args.backend)):
                if value is not None and getattr(cfg, name) != value:
                    raise UserError(f"--resume: the run in {out} has {name}={getattr(cfg, name)!r}, not {value!r}")
            if args.steps is not None:
                cfg.steps = args.steps  # extending a run's budget is allowed
        else:
            path = Path(args.config) if args.config else profile_path(args.profile)
            cfg = TrainConfig.load(path, algo=args.algo, seed=args.seed, steps=args.steps)
            if args.backend is not None:
                cfg.backend = args.backend
        cfg.validate()
    except ConfigError as exc:
        raise UserError(str(exc)) from exc
    env_factory = None
    if args.record is not None and args.transport != "ros":
        raise UserError("--record needs --transport ros (the in-process env publishes no topics)")
    if args.max_bag_size < 0 or (args.max_bag_size and args.record is None):
        raise UserError(f"--max-bag-size must be >= 0 bytes and goes with --record, got {args.max_bag_size}")
    if args.record is not None and Path(args.record).exists() and (
            not Path(args.record).is_dir() or any(Path(args.record).iterdir())):
        raise UserError(f"--record: {args.record} exists and is not an empty directory")
    if args.transport == "ros":
        try:
            from iiwa_rl_policy.training.ros_env import make_ros_env_factory
        except ImportError as exc:
            raise UserError(f"--transport ros is not available: {exc}") from exc
        recorder = None
        if args.record is not None:
            from iiwa_rl_policy.bag.recorder import InProcessRecorder

            def recorder(context, bag_dir=args.record, max_bag_size=args.max_bag_size):
                return InProcessRecorder(bag_dir, context, max_bag_size)
        env_factory = make_ros_env_factory(recorder=recorder)
    if cfg.backend == "sbx":
        import importlib.util

        from iiwa_rl_policy.training.sbx_backend import INSTALL_HINT

        if importlib.util.find_spec("sbx") is None:
            raise UserError(INSTALL_HINT)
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


def with_overrides(cfg, sim: list[str] | None, task: list[str] | None):
    """The model's TrainConfig with ``--sim``/``--task KEY=VALUE`` overrides on top of its
    own sim and task settings (as ``iiwa-rl rollout`` takes them)."""
    if not sim and not task:
        return cfg
    from iiwa_rl_policy.cli.common import _parse_overrides
    from iiwa_rl_policy.training.config import TrainConfig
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


def cmd_evaluate(args: argparse.Namespace) -> int:
    from iiwa_rl_policy.training.evaluation import evaluate
    from iiwa_rl_policy.training.trainer import make_env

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
    print(f"{args.model}: stage {args.stage}, {res.episodes} deterministic episodes, seed {args.seed}")
    print_reach_figures(res, cfg.task_config().distance_threshold)
    print(f"  mean return              {res.mean_return:.1f}")
    print(f"  mean final distance      {res.mean_final_distance:.4f} m (at episode end)")
    print(f"  action rate              {res.action_rate:.3f} (mean |a_t - a_t-1|)")
    print(f"  peak joint speed         {res.peak_joint_speed} rad/s ({res.speed_limit_ratio:.2f} x the R820's limit at most)")
    if res.peak_joint_torque is not None:
        print(f"  peak joint torque        {res.peak_joint_torque} N·m ({res.torque_limit_ratio:.2f} x the R820's limit at most)")
    print(f"  limiter share            {res.limiter_share:.3f} of joint-steps (the effort limits bounded the torque)")
    print(f"  safety stops             {res.safety_stops} of {res.episodes} episodes"
          + (f" (first: {res.safety_stop_reasons[0]})" if res.safety_stops else ""))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train Curriculum-SAC-HER or a baseline (resumable)")
    p.add_argument("--algo", choices=ALGOS, default=None, help="default: the config's (curriculum-sac-her)")
    p.add_argument("--seed", type=cli_type(SEED), default=None)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--profile", default="default",
                   help="training profile: config/train/<profile>.yaml (default, paper, smooth, fast, deploy)")
    g.add_argument("--config", help="a training config YAML instead of a profile")
    p.add_argument("--out", required=True, help="run directory")
    p.add_argument("--steps", type=cli_type(STEPS), default=None, help="budget in env steps (default: the config's, 300000)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last checkpoint")
    p.add_argument("--backend", choices=["sb3", "sbx"], default=None,
                   help="sb3 (the reference, default) or sbx (SBX's JAX SAC: pip install '.[sbx]')")
    p.add_argument("--transport", choices=["inprocess", "ros"], default="inprocess",
                   help="in-process env, or over ROS 2: a lock-step sim_node and a curriculum_node (judge:=false) "
                        "started for the run, goals and stages from their topics")
    p.add_argument("--record", metavar="DIR", default=None,
                   help="with --transport ros: record every topic of the run to an MCAP bag in DIR (new or empty)")
    p.add_argument("--max-bag-size", type=int, default=0, metavar="BYTES",
                   help="with --record: split the bag into files of about this size, as rosbag2 does (0: one file)")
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
