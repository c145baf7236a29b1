"""``iiwa-rl env-info`` (URDF facts) and ``iiwa-rl rollout`` (a scripted policy)."""

from __future__ import annotations

import argparse

import numpy as np

from iiwa_rl_policy.cli.common import EPISODES, SEED, UserError, _add_config_args, _configs, _print_json
from iiwa_rl_sim.params import cli_type


# ---------------------------------------------------------------------- env-info
def cmd_env_info(args: argparse.Namespace) -> int:
    from iiwa_rl_sim.config import TaskConfig
    from iiwa_rl_sim.kinematics import home_ee_position
    from iiwa_rl_sim.simulator import EE_LINK_INDEX, URDF_PATH, IiwaSimulator

    cfg, _ = _configs(args)
    with IiwaSimulator(cfg) as sim:
        home_ee = home_ee_position(cfg.home_pose)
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
    from iiwa_rl_policy.training.rollout import make_policy, rollout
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


def register(sub) -> None:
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
