"""The sim node's parameters, without ROS: the table and the SimConfig it stands for.

* :data:`SIM_NODE_PARAMS`: the node's parameter table (name, type, range, unit,
  read-only; see :mod:`iiwa_rl_sim.params`), used to declare and to check them, and to
  write ``docs/parameters.md``.
* :func:`sim_config_from_params` / :func:`params_from_sim_config`: the node's ROS
  parameters <-> :class:`~iiwa_rl_sim.config.SimConfig` (one name per field: every
  physics setting is a parameter).
"""

from __future__ import annotations

from typing import Any, Mapping

from iiwa_rl_sim.config import NUM_JOINTS, ConfigError, SimConfig
from iiwa_rl_sim.params import EXECUTOR, GOAL_PARAMS, HOME_POSE_PARAM, ROS_BUILTIN_PARAMS, SEED, ParamSpec

#: Node parameter name -> SimConfig field, for the physics settings (read-only at run time).
SIM_PARAM_FIELDS: tuple[str, ...] = (
    "physics_hz",
    "policy_hz",
    "max_torque",
    "joint_damping",
    "max_joint_velocity",
    "joint_limit_force",
    "joint_friction",
    "home_pose",
    "gravity",
    "load_floor",
    "randomize",
    "mass_scale_range",
    "mass_scale_per_link",
    "lateral_friction_range",
    "gravity_compensation",
    "joint_velocity_limits",
    "joint_torque_limits",
    "ee_speed_limit",
    "damping_scale_range",
    "actuator_gain_range",
    "latency_range",
    "effort_limiter",
    "k_position",
    "k_velocity",
    "soft_limit_margin",
    "ee_speed_gain",
    "safety_monitor",
    "safety_tolerance",
    "soft_velocity_factor",
    "damping_rate",
    "model_limiter_horizon",
    "controller_damping",
    "controller_knows_load",
)

MODES = ("free_run", "lockstep")

#: The per-joint limits: a ROS double array of 7, all zeros for "none" (SimConfig's None).
PER_JOINT_LIMITS = ("joint_velocity_limits", "joint_torque_limits", "k_velocity", "controller_damping")

#: The optional scalars: a ROS double, 0 (or less) for "none" (SimConfig's None).
OPTIONAL_SCALARS = ("joint_limit_force", "ee_speed_limit")


def params_from_sim_config(cfg: SimConfig) -> dict[str, Any]:
    """ROS parameter values for ``cfg`` (``joint_limit_force=None`` becomes 0.0, a per-joint
    limit of None seven zeros)."""
    d = cfg.to_dict()
    out: dict[str, Any] = {}
    for name in SIM_PARAM_FIELDS:
        v = d[name]
        if name in OPTIONAL_SCALARS:
            v = 0.0 if v is None else float(v)
        elif name in PER_JOINT_LIMITS:
            v = [0.0] * NUM_JOINTS if v is None else [float(x) for x in v]
        elif isinstance(v, (tuple, list)):
            v = [float(x) for x in v]
        elif isinstance(v, bool):
            v = bool(v)
        else:
            v = float(v)
        out[name] = v
    return out


def sim_config_from_params(params: Mapping[str, Any]) -> SimConfig:
    """A validated SimConfig from node parameter values; raises ConfigError with the name.

    ``joint_limit_force <= 0`` means PyBullet's default (the config's ``None``), ``ee_speed_limit
    <= 0`` no limit; seven zeros
    in a per-joint limit mean none (the scalar cap on every joint).
    """
    kwargs = {}
    for name in SIM_PARAM_FIELDS:
        if name not in params:
            continue
        v = params[name]
        if name in OPTIONAL_SCALARS:
            v = None if v is None or float(v) <= 0 else float(v)
        elif name in PER_JOINT_LIMITS:
            v = None if v is None or all(float(x) == 0.0 for x in v) else tuple(float(x) for x in v)
        elif name in ("home_pose", "mass_scale_range", "lateral_friction_range", "damping_scale_range",
                      "actuator_gain_range", "latency_range"):
            v = tuple(float(x) for x in v)
        kwargs[name] = v
    try:
        return SimConfig(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc)) from exc


def _sim_node_params() -> tuple[ParamSpec, ...]:
    d = params_from_sim_config(SimConfig())
    physics = (
        ParamSpec("physics_hz", "float", d["physics_hz"], "(0, 10000]", "Hz", doc="physics rate"),
        ParamSpec("policy_hz", "float", d["policy_hz"], "(0, 1000]", "Hz",
                  doc="policy rate; physics_hz / policy_hz substeps per lock-step command"),
        ParamSpec("max_torque", "float", d["max_torque"], "(0, 1000]", "N·m", doc="every command is clipped to ±max_torque"),
        ParamSpec("joint_damping", "float", d["joint_damping"], "[0, 100]", "N·m·s/rad", doc="viscous joint damping"),
        ParamSpec("max_joint_velocity", "float", d["max_joint_velocity"], "(0, 1000]", "rad/s", doc="joint speed cap"),
        ParamSpec("joint_limit_force", "float", d["joint_limit_force"], "[0, 100000]", "N·m",
                  doc="force of the joint-limit constraint; 0 = PyBullet's default"),
        ParamSpec("joint_friction", "float", d["joint_friction"], "[0, 1000]", "N·m", doc="Coulomb joint friction; 0 = none"),
        HOME_POSE_PARAM,
        ParamSpec("gravity", "float", d["gravity"], "[-100, 100]", "m/s²", doc="gravity along z"),
        ParamSpec("load_floor", "bool", d["load_floor"], doc="load plane.urdf"),
        ParamSpec("randomize", "bool", d["randomize"], doc="domain randomization at every reset"),
        ParamSpec("mass_scale_range", "floats", d["mass_scale_range"], "(0, 10]", length=2,
                  doc="link-mass scale U[low, high]"),
        ParamSpec("mass_scale_per_link", "bool", d["mass_scale_per_link"], doc="one mass scale per link"),
        ParamSpec("lateral_friction_range", "floats", d["lateral_friction_range"], "(0, 10]", length=2,
                  doc="contact friction U[low, high]"),
        ParamSpec("gravity_compensation", "bool", d["gravity_compensation"],
                  doc="add the nominal arm's gravity torque to every command"),
        ParamSpec("joint_velocity_limits", "floats", d["joint_velocity_limits"], "[0, 1000]", "rad/s",
                  length=NUM_JOINTS, doc="per-joint speed caps; all 0 = max_joint_velocity on every joint"),
        ParamSpec("joint_torque_limits", "floats", d["joint_torque_limits"], "[0, 1000]", "N·m",
                  length=NUM_JOINTS, doc="per-joint torque clip (with max_torque); all 0 = max_torque only"),
        ParamSpec("ee_speed_limit", "float", d["ee_speed_limit"], "[0, 100]", "m/s",
                  doc="Cartesian EE speed limit (held by a Jᵀ damping term, watched by the monitor); 0 = none"),
        ParamSpec("damping_scale_range", "floats", d["damping_scale_range"], "[0, 10]", length=2,
                  doc="per-joint factor on joint_damping, U[low, high] per reset"),
        ParamSpec("actuator_gain_range", "floats", d["actuator_gain_range"], "(0, 10]", length=2,
                  doc="per-joint motor gain, U[low, high] per reset"),
        ParamSpec("latency_range", "floats", d["latency_range"], "[0, 1]", "s", length=2,
                  doc="control latency per command, U[low, high]"),
        ParamSpec("effort_limiter", "bool", d["effort_limiter"],
                  doc="ros2_control soft joint limits on every command (limits as torque)"),
        ParamSpec("k_position", "float", d["k_position"], "[0, 1000]", "1/s", doc="the limiter's position gain"),
        ParamSpec("k_velocity", "floats", d["k_velocity"], "[0, 100000]", "N·m·s/rad", length=NUM_JOINTS,
                  doc="the limiter's (and the brake's) velocity gains; all 0 = the measured defaults"),
        ParamSpec("soft_limit_margin", "float", d["soft_limit_margin"], "[0, 1]", "rad",
                  doc="soft position limits this far inside the URDF's"),
        ParamSpec("ee_speed_gain", "float", d["ee_speed_gain"], "[0, 100000]", "N·s/m",
                  doc="gain of the Cartesian speed term"),
        ParamSpec("safety_monitor", "bool", d["safety_monitor"],
                  doc="stop the arm on a speed (or position) violation beyond the tolerance"),
        ParamSpec("safety_tolerance", "float", d["safety_tolerance"], "[0, 10]",
                  doc="the monitor trips at limit x (1 + tolerance)"),
        ParamSpec("soft_velocity_factor", "float", d["soft_velocity_factor"], "(0, 1]",
                  doc="the limiter's speed bounds as a factor of the monitored limits"),
        ParamSpec("damping_rate", "float", d["damping_rate"], "[0, 480]", "1/s",
                  doc="the controller's damping through the nominal mass matrix, -M(q) ζ q̇; 0 = none"),
        ParamSpec("model_limiter_horizon", "float", d["model_limiter_horizon"], "[0, 1]", "s",
                  doc="effort limiter: hold the command's acceleration through the arm model so no joint "
                  "leaves its speed bounds within this horizon (coupling included); 0 = per joint only"),
        ParamSpec("controller_damping", "floats", d["controller_damping"], "[0, 100000]", "N·m·s/rad",
                  length=NUM_JOINTS, doc="the controller's joint damping -D·q̇ (torque mode's joint impedance, "
                  "stiffness 0); all 0 = none"),
        ParamSpec("controller_knows_load", "bool", d["controller_knows_load"],
                  doc="the controller's model (gravity compensation, mass matrix) uses the arm's actual link "
                  "masses, as with its load data configured; false = the nominal masses"),
    )
    assert tuple(s.name for s in physics) == SIM_PARAM_FIELDS
    return physics + (
        ParamSpec("mode", "str", "free_run", choices=MODES, doc="free_run (240 Hz timer) or lockstep"),
        ParamSpec("command_timeout", "float", 0.05, "(0, 10]", "s", read_only=False,
                  doc="a command older than this is replaced by zero torque"),
        ParamSpec("seed", **SEED, read_only=False, doc="free-run domain-randomization seed"),
        ParamSpec("max_catch_up", "int", 8, "[1, 1000]", "steps", doc="physics steps one late timer tick may catch up"),
        ParamSpec("frame_id", "str", "world", nonempty=True, doc="frame of /ee_position and the markers"),
        ParamSpec("marker_rate", "float", 30.0, "[0, 240]", "Hz",
                  doc="/visualization_marker_array per second of sim time (links, goal ball, EE trail); 0 = none"),
        ParamSpec("distance_threshold", "float", 0.05, "(0, 1]", "m",
                  doc="radius δ of the goal ball the markers draw"),
        ParamSpec("gui", "bool", False, doc="open PyBullet's GUI"),
        ParamSpec("executor", **EXECUTOR),
        ParamSpec("lockstep_topics", "bool", True, doc="lock-step: also publish /joint_states, /ee_position, /clock"),
        *GOAL_PARAMS,
        ParamSpec("action_delay_range", "floats", [0.0, 0.0], "[0, 50]", "policy steps", length=2,
                  doc="lock-step: the action delay d, whole policy steps drawn per episode from [low, high]"),
        ParamSpec("obs_noise_std", "floats", [0.0, 0.0], "[0, 10]", length=2,
                  doc="lock-step: encoder noise σ (rad, rad/s) in the reply's observed joint state"),
        *ROS_BUILTIN_PARAMS,
    )


#: The sim node's parameters, in declaration order; all read-only but ``command_timeout``
#: and ``seed``.
SIM_NODE_PARAMS: tuple[ParamSpec, ...] = _sim_node_params()


__all__ = ["MODES", "OPTIONAL_SCALARS", "PER_JOINT_LIMITS", "SIM_NODE_PARAMS", "SIM_PARAM_FIELDS", "params_from_sim_config", "sim_config_from_params"]
