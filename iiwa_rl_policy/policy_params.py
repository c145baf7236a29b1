"""The policy node's parameter table — pure Python, no rclpy (see :mod:`iiwa_rl_sim.params`).

:mod:`iiwa_rl_policy.policy_node` declares and checks every parameter from this table, at
start and in its set-parameters callback; ``input_timeout`` is the only one that may change
while it runs.
"""

from __future__ import annotations

from iiwa_rl_sim.params import EXECUTOR, ROS_BUILTIN_PARAMS, ParamSpec

from iiwa_rl_sim.paths import BUNDLED_MODEL  # the model ``iiwa-rl up``, the launch file and the policy node run

#: What -1 means for the physics parameters: the model's training config decides; a value
#: given is the fallback for a model without one (and for the scripted policy).
FROM_MODEL = "from the model's training config, else 300 N·m / 4 / 240 Hz"

#: The policy node's parameters, in declaration order.
POLICY_NODE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("model", "str", "", doc=f"SB3 SAC .zip; empty: the bundled {BUNDLED_MODEL}"),
    ParamSpec("policy", "str", "sac", choices=("sac", "scripted"), doc="the trained actor or the scripted stand-in"),
    ParamSpec("velocity_scale", "float", -1.0, "(0, 100]", special=((-1.0, "from the model's training config"),),
              doc="joint-velocity factor of the observation"),
    ParamSpec("max_torque", "float", -1.0, "(0, 1000]", "N·m", special=((-1.0, FROM_MODEL),),
              doc="command = max_torque · action (clipped; per joint with the model's limits)"),
    ParamSpec("decimation", "int", -1, "[1, 1000]", "samples", special=((-1, FROM_MODEL),),
              doc="physics samples per action"),
    ParamSpec("physics_hz", "float", -1.0, "(0, 10000]", "Hz", special=((-1.0, FROM_MODEL),),
              doc="the sim's physics rate (sample stamps)"),
    ParamSpec("trigger", "str", "samples", choices=("samples", "timer"),
              doc="act on every decimation-th sample, or on a rate timer"),
    ParamSpec("rate", "float", 60.0, "(0, 1000]", "Hz", doc="timer rate with trigger: timer"),
    ParamSpec("input_timeout", "float", 0.1, "(0, 10]", "s", read_only=False,
              doc="trigger timer: older joint state / EE position: stop commanding"),
    ParamSpec("diagnostics_period", "float", 1.0, "(0, 3600]", "s", doc="time between /diagnostics messages"),
    ParamSpec("torch_threads", "int", 1, "[1, 256]", doc="torch intra-op threads"),
    ParamSpec("executor", **EXECUTOR),
    *ROS_BUILTIN_PARAMS,
)

__all__ = ["POLICY_NODE_PARAMS"]
