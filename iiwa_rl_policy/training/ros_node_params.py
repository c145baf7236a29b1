"""The parameters of the nodes a ``RosReachEnv`` runs, built from the run's configs: the
lock-step sim node's (the env's physics and goal boxes) and the curriculum node's (the
run's goal boxes and scheduler), as dicts and as the ``--params-file`` YAML a node reads;
and the settings the lock-step transport does not carry, refused.

Pure: PyYAML and the configs (no rclpy).
"""

from __future__ import annotations

from typing import Any

from iiwa_rl_sim.config import ConfigError, SimConfig, TaskConfig, params_from_task_config
from iiwa_rl_sim.sim_params import params_from_sim_config

#: Settings the lock-step transport does not carry yet (the sim node does not draw them from
#: its generator in the in-process env's order): an env with any of them away from its
#: default is refused, never silently run without it. (Damping, gain and latency are sim
#: node parameters, drawn by the node as the in-process simulator draws them.)
UNTRANSPORTED: tuple[tuple[str, str], ...] = ()


def refuse_untransported(sim: SimConfig, task: TaskConfig) -> None:
    """Raise :class:`~iiwa_rl_sim.config.ConfigError` for a setting of :data:`UNTRANSPORTED`
    away from its default."""
    defaults = {"sim": SimConfig(), "task": TaskConfig()}
    given = {"sim": sim, "task": task}
    bad = [f"{kind}.{name}" for kind, name in UNTRANSPORTED
           if getattr(given[kind], name) != getattr(defaults[kind], name)]
    if bad:
        raise ConfigError(f"the ROS transport does not support {', '.join(bad)} yet; train in-process "
                          "(--transport inprocess) or leave them at their defaults")


def yaml_params(cfg: SimConfig, task: TaskConfig) -> dict:
    """The sim node parameters that make it this env's lock-step server."""
    params = params_from_sim_config(cfg)
    params["mode"] = "lockstep"
    params.update(params_from_task_config(task, ("goal_center", "stage_half_extents", "min_start_distance",
                                                 "action_delay_range", "obs_noise_std")))
    return params


def sim_params_yaml(cfg: SimConfig, task: TaskConfig, publish_topics: bool = True, markers: bool = False) -> str:
    """The lock-step sim node's parameter file (:func:`yaml_params`, ``lockstep_topics``; the
    viewer's markers only with ``markers``: a recorded run has them, a bare training run
    spends nothing on them — in lock-step sim time runs many times faster than real time)."""
    params = yaml_params(cfg, task)
    params["lockstep_topics"] = bool(publish_topics)
    params["marker_rate"] = 30.0 if markers else 0.0
    return node_yaml("sim", params)


def node_yaml(node: str, params: dict[str, Any]) -> str:
    """A node's parameter file: ``{node: {ros__parameters: params}}``."""
    import yaml

    return yaml.safe_dump({node: {"ros__parameters": dict(params)}}, sort_keys=False)


def curriculum_node_params(sim: SimConfig, task: TaskConfig, seed: int, stage: int,
                           scheduler: Any | None = None) -> dict[str, Any]:
    """The parameters of the ``curriculum_node`` a training run over ROS starts: the run's
    goal boxes, δ and time limit, ``judge: false`` (the env reports outcomes), no sim
    resets of its own (lock-step resets carry its goal), goals stamped in sim time, and the
    trainer's scheduler (``CurriculumScheduler``: window, threshold, stage and the outcomes
    in its window, so a resumed run's node starts where the scheduler was); without one
    (a baseline without curriculum) the fixed ``stage``. Goal generator seed: ``seed``, and
    on a resume after ``n`` episodes ``seed + 1000003 n`` (mod 2^32): a fresh goal sequence
    that does not repeat the first."""
    params = params_from_task_config(task)
    episodes = 0 if scheduler is None else int(scheduler.episodes)
    params.update(
        policy_hz=float(sim.policy_hz), home_pose=[float(x) for x in sim.home_pose],
        judge=False, reset_sim=False, wait_for_commands=False, use_sim_time=True, hold_time=0.0,
        seed=(int(seed) + 1_000_003 * episodes) % 2**32,  # the node's seed range [0, 2^32 - 1]
        stage=int(stage if scheduler is None else scheduler.stage),
        window=100 if scheduler is None else int(scheduler.window),
        threshold=0.8 if scheduler is None else float(scheduler.threshold),
        window_outcomes="" if scheduler is None else "".join("1" if o else "0" for o in scheduler.window_outcomes),
    )
    return params


__all__ = ["UNTRANSPORTED", "curriculum_node_params", "node_yaml", "refuse_untransported", "sim_params_yaml",
           "yaml_params"]
