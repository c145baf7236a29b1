"""The policy node's parameter table — pure Python, no rclpy (see :mod:`iiwa_rl_sim.params`).

:mod:`iiwa_rl_policy.policy_node` declares and checks every parameter from this table, at
start and in its set-parameters callback; ``input_timeout`` is the only one that may change
while it runs.
"""

from __future__ import annotations

from iiwa_rl_sim.params import EXECUTOR, ROS_BUILTIN_PARAMS, ParamSpec

#: The policy node's parameters, in declaration order.
POLICY_NODE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("model", "str", "", doc="SB3 SAC .zip; empty: models/curriculum_sac_her/best_model.zip"),
    ParamSpec("policy", "str", "sac", choices=("sac", "scripted"), doc="the trained actor or the scripted stand-in"),
    ParamSpec("velocity_scale", "float", -1.0, "(0, 100]", special=((-1.0, "from the model's training config"),),
              doc="joint-velocity factor of the observation"),
    ParamSpec("max_torque", "float", 300.0, "(0, 300]", "N·m", doc="command = max_torque · action"),
    ParamSpec("decimation", "int", 4, "[1, 1000]", "samples", doc="physics samples per action"),
    ParamSpec("physics_hz", "float", 240.0, "(0, 10000]", "Hz", doc="the sim's physics rate (sample stamps)"),
    ParamSpec("trigger", "str", "samples", choices=("samples", "timer"),
              doc="act on every decimation-th sample, or on a rate timer"),
    ParamSpec("rate", "float", 60.0, "(0, 1000]", "Hz", doc="timer rate with trigger: timer"),
    ParamSpec("input_timeout", "float", 0.1, "(0, 10]", "s", read_only=False,
              doc="older joint state / EE position: stop commanding"),
    ParamSpec("diagnostics_period", "float", 1.0, "(0, 3600]", "s", doc="time between /diagnostics messages"),
    ParamSpec("torch_threads", "int", 1, "[1, 256]", doc="torch intra-op threads"),
    ParamSpec("executor", **EXECUTOR),
    *ROS_BUILTIN_PARAMS,
)

__all__ = ["POLICY_NODE_PARAMS"]
