"""``iiwa-rl``: the command-line entry point (subcommands).

Each subcommand is a small function that parses its arguments, calls the pure core and
prints; errors the user can fix end with a one-line message and exit status 2. Numeric
options are checked while parsing against a :class:`~iiwa_rl_sim.params.ParamSpec`
(``--episodes nan`` -> ``iiwa-rl up: error: argument --episodes: must be an integer in
[1, 100000], got 'nan'``), and argparse's own errors are one line too.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from typing import Sequence

import numpy as np


from iiwa_rl_policy.errors import UserError
from iiwa_rl_sim.params import ParamSpec, cli_type

#: Numeric options several subcommands share (argparse ``type=cli_type(...)``).
EPISODES = ParamSpec("episodes", "int", 10, "[1, 100000]")
SEED = ParamSpec("seed", "int", 0, "[0, 4294967295]")


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser (and subparsers) whose errors are one line on stderr, exit status 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} --help)\n")


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


def _print_json(obj) -> None:
    print(json.dumps(obj, indent=2, default=_json_default))


def _parse_overrides(items: Sequence[str] | None, flag: str) -> dict:
    """``["key=value", ...]`` -> dict; values are read as YAML scalars/lists."""
    import yaml

    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UserError(f"{flag} expects KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            from iiwa_rl_policy.train_config import yaml_error_text

            raise UserError(f"{flag} {key.strip()}: not a plain YAML value ({yaml_error_text(exc)})") from None
    return out


def _configs(args: argparse.Namespace):
    """Sim and task configs from ``--profile`` plus ``--sim``/``--task`` overrides."""
    from iiwa_rl_sim.config import ConfigError, SimConfig, TaskConfig

    sim_cfg = SimConfig.paper() if args.profile == "paper" else SimConfig()
    task_cfg = TaskConfig.paper() if args.profile == "paper" else TaskConfig()
    try:
        sim_cfg = sim_cfg.replace(**_parse_overrides(args.sim, "--sim"))
        task_cfg = task_cfg.replace(**_parse_overrides(args.task, "--task"))
    except TypeError as exc:
        raise UserError(f"unknown setting: {exc}") from exc
    except ConfigError as exc:
        raise UserError(str(exc)) from exc
    return sim_cfg, task_cfg


def _add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", choices=["default", "paper"], default="default",
                   help="sim/task preset: measured defaults or the paper's choices")
    p.add_argument("--sim", action="append", metavar="KEY=VALUE",
                   help="override a SimConfig field, e.g. --sim joint_damping=0.5 (repeatable)")
    p.add_argument("--task", action="append", metavar="KEY=VALUE",
                   help="override a TaskConfig field, e.g. --task velocity_scale=1.0 (repeatable)")


# ---------------------------------------------------------------------- env-info
def cmd_env_info(args: argparse.Namespace) -> int:
    from iiwa_rl_sim.config import SimConfig, TaskConfig
    from iiwa_rl_sim.simulator import EE_LINK_INDEX, URDF_PATH, IiwaSimulator

    cfg, _ = _configs(args)
    with IiwaSimulator(cfg) as sim:
        home_ee = sim.forward_kinematics(sim.home_pose)
        import pybullet as p

        joints = []
        for j in sim.joint_indices:
            ji = p.getJointInfo(sim.robot_id, j, physicsClientId=sim.client_id)
            joints.append(
                {
                    "index": j,
                    "name": ji[1].decode(),
                    "child_link": ji[12].decode(),
                    "lower_limit_rad": sim.lower_limits[j],
                    "upper_limit_rad": sim.upper_limits[j],
                    "urdf_effort_limit_Nm": sim.urdf_effort_limits[j],
                    "urdf_velocity_limit_rad_s": sim.urdf_velocity_limits[j],
                    "urdf_damping": sim.urdf_damping[j],
                    "link_mass_kg": sim.nominal_masses[j],
                }
            )
        info = {
            "urdf": URDF_PATH,
            "profile": args.profile,
            "ee_link": joints[EE_LINK_INDEX]["child_link"],
            "total_mass_kg": float(sim.nominal_masses.sum()),
            "joints": joints,
            "home_pose_rad": sim.home_pose,
            "home_ee_position_m": home_ee,
            "goal_center_m": TaskConfig().goal_center,
            "sim_config": cfg.to_dict(),
        }
    if args.json:
        _print_json(info)
        return 0
    print(f"URDF {info['urdf']}  (profile: {args.profile}; EE link {info['ee_link']}, "
          f"arm mass {info['total_mass_kg']:.1f} kg)")
    print(f"{'#':>2} {'joint':<18} {'limits rad':>17} {'effort':>7} {'vel':>6} {'damp':>5} {'mass kg':>8}")
    for j in joints:
        print(
            f"{j['index']:>2} {j['name']:<18} {j['lower_limit_rad']:>8.3f} {j['upper_limit_rad']:>8.3f} "
            f"{j['urdf_effort_limit_Nm']:>7.0f} {j['urdf_velocity_limit_rad_s']:>6.1f} "
            f"{j['urdf_damping']:>5.2f} {j['link_mass_kg']:>8.2f}"
        )
    print("home pose rad:", np.round(info["home_pose_rad"], 4).tolist())
    print("home EE m:    ", np.round(home_ee, 4).tolist(), " goal centre m:", list(info["goal_center_m"]))
    print(
        f"settings: damping {cfg.joint_damping}, speed cap {cfg.max_joint_velocity} rad/s, "
        f"torque clip ±{cfg.max_torque} N·m, {cfg.substeps} substeps at {cfg.physics_hz:g} Hz"
    )
    return 0


# ---------------------------------------------------------------------- rollout
def cmd_rollout(args: argparse.Namespace) -> int:
    from iiwa_rl_policy.rollout import make_policy, rollout
    from iiwa_rl_sim.config import SimConfig, TaskConfig
    from iiwa_rl_sim.env import IiwaReachEnv

    if args.episodes < 1:
        raise UserError(f"--episodes must be >= 1, got {args.episodes}")
    sim_cfg, task_cfg = _configs(args)
    env = IiwaReachEnv(sim_cfg, task_cfg, stage=args.stage, terminate_on_success=not args.no_terminate)
    try:
        stats = rollout(env, make_policy(args.policy, env, args.seed), args.episodes, args.seed)
    finally:
        env.close()
    result = {"policy": args.policy, "stage": args.stage, "seed": args.seed, "profile": args.profile}
    result.update(stats.to_dict())
    if args.json:
        _print_json(result)
    else:
        print(
            f"{args.policy} policy, stage {args.stage}, {stats.episodes} episodes (seed {args.seed}, "
            f"profile {args.profile}):\n"
            f"  success rate          {stats.success_rate:.3f}\n"
            f"  closest approach      {stats.mean_closest_approach:.3f} m (mean over episodes)\n"
            f"  episode length        {stats.mean_steps:.1f} steps\n"
            f"  at velocity cap       {stats.frac_at_velocity_cap:.3f} of joint-steps "
            f"(per joint {stats.per_joint_at_velocity_cap})\n"
            f"  at joint limits       {stats.frac_at_joint_limit:.3f} of joint-steps, "
            f"max overshoot {stats.max_limit_overshoot:.3f} rad"
        )
    return 0


# ---------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="iiwa-rl", description="Train, evaluate and run the KUKA iiwa reaching stack."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("env-info", help="URDF facts: joints, limits, masses, EE link, home pose")
    _add_config_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_env_info)

    p = sub.add_parser("rollout", help="run a scripted policy and measure the arm")
    p.add_argument("--policy", choices=["random", "zero"], default="random")
    p.add_argument("--stage", type=int, choices=[1, 2, 3], default=1)
    p.add_argument("--episodes", type=cli_type(EPISODES), default=20)
    p.add_argument("--seed", type=cli_type(SEED), default=0)
    _add_config_args(p)
    p.add_argument("--no-terminate", action="store_true", help="run every episode to the time limit")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_rollout)

    for module in COMMAND_MODULES:
        importlib.import_module(module).register(sub)
    return parser


#: Modules that add subcommands: each has ``register(subparsers) -> None`` and must keep
#: its heavy imports (torch, rclpy, ...) inside the command functions, so ``--help`` and
#: the light commands stay fast.
COMMAND_MODULES: list[str] = ["iiwa_rl_policy.cmd_train", "iiwa_rl_policy.cmd_bag", "iiwa_rl_policy.cmd_up",
                             "iiwa_rl_policy.cmd_study"]


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"iiwa-rl {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"iiwa-rl {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
