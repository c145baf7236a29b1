"""Zero-shot robustness: a trained model under one perturbation at a time.

Each model runs with the physics it was trained with (its own ``config.yaml``) plus one
perturbation per condition, deterministic, on the Stage-3 goals, every episode run on to
the time limit. Reported per condition: first-touch success (the paper's figure), dwell
success (within δ for ``dwell_steps`` consecutive steps), hold fraction (share of the
steps after the first reach spent within δ), share of episodes inside the ball at the
time limit, the worst joint's chatter and the EE speed at the first reach.

The conditions of the suite (:data:`CONDITIONS`), in four families:

* ``paper`` — the paper's Figure 6: nominal; contact ("joint lateral") friction ×2 and
  ×0.5; link mass ×1.5 and ×0.5; mass ×1.5 with friction ×2. A factor multiplies the
  model's training *range* (U[0.9, 1.1] mass becomes U[1.35, 1.65] at ×1.5), so the
  training randomization stays on around the perturbed value. PyBullet's lateral
  friction is a contact property (it acts on the floor contact only); the
  ``joint_friction`` family shows true joint (Coulomb) friction beside it.
* ``mass_sweep`` — mass ×0.25 … ×3.0.
* ``future`` — the paper's future-work set: per-link mass ±15 %, joint damping ×0.3 and
  ×1.5, actuator gain ×0.8 and ×1.2, control latency U[0, 3] ms per policy step,
  observation noise σ 0.01 rad / 0.05 rad/s, a one-policy-step action delay, goal box
  ×1.2 and ×1.5 (the last stage's half-extents, goals drawn outside the trained box).

Beside them, :data:`DEPLOY_CONDITIONS` (family ``deploy``, selected by name only) are the
conditions of the deploy targets (:mod:`iiwa_rl_policy.study.targets`).

Pure core (no rclpy).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from iiwa_rl_sim.config import SimConfig, TaskConfig

#: Dwell N used for "dwell success" when the model's own is the first touch: 30 policy
#: steps = 0.5 s within δ.
DEFAULT_DWELL_STEPS = 30


@dataclass(frozen=True)
class Condition:
    """One perturbation: functions of the model's own configs to the perturbed ones."""

    name: str
    family: str
    sim: Callable[[SimConfig], dict[str, Any]] = field(default=lambda s: {})
    task: Callable[[TaskConfig], dict[str, Any]] = field(default=lambda t: {})
    label: str = ""
    factor: float | None = None  # the mass or friction factor, where the condition has one

    def configs(self, sim: SimConfig, task: TaskConfig) -> tuple[SimConfig, TaskConfig]:
        return sim.replace(**self.sim(sim)), task.replace(**self.task(task))


def _scaled(rng: tuple[float, float], factor: float) -> tuple[float, float]:
    return (rng[0] * factor, rng[1] * factor)


def _mass(f: float) -> Callable[[SimConfig], dict[str, Any]]:
    return lambda s: {"mass_scale_range": _scaled(s.mass_scale_range, f)}


def _friction(f: float) -> Callable[[SimConfig], dict[str, Any]]:
    return lambda s: {"lateral_friction_range": _scaled(s.lateral_friction_range, f)}


def _goal_box(f: float) -> Callable[[TaskConfig], dict[str, Any]]:
    def change(t: TaskConfig) -> dict[str, Any]:
        boxes = list(t.stage_half_extents)
        boxes[-1] = tuple(x * f for x in boxes[-1])
        return {"stage_half_extents": tuple(boxes)}

    return change


MASS_SWEEP = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0)

#: The paper's future-work encoder noise, (σ rad, σ rad/s).
PAPER_OBS_NOISE = (0.01, 0.05)

CONDITIONS: tuple[Condition, ...] = (
    Condition("nominal", "paper", label="nominal"),
    Condition("friction_x2.0", "paper", sim=_friction(2.0), label="contact friction ×2.0 (high)"),
    Condition("friction_x0.5", "paper", sim=_friction(0.5), label="contact friction ×0.5 (low)"),
    Condition("mass_x1.5", "paper", sim=_mass(1.5), label="mass ×1.5"),
    Condition("mass_x0.5", "paper", sim=_mass(0.5), label="mass ×0.5"),
    Condition("mass_x1.5_friction_x2.0", "paper", sim=lambda s: {**_mass(1.5)(s), **_friction(2.0)(s)},
              label="mass ×1.5 + contact friction ×2.0"),
    Condition("joint_friction_1Nm", "joint_friction", sim=lambda s: {"joint_friction": 1.0},
              label="joint (Coulomb) friction 1 N·m"),
    Condition("joint_friction_5Nm", "joint_friction", sim=lambda s: {"joint_friction": 5.0},
              label="joint (Coulomb) friction 5 N·m"),
    *(Condition(f"mass_sweep_x{f:g}", "mass_sweep", sim=_mass(f), label=f"mass ×{f:g}", factor=f) for f in MASS_SWEEP),
    Condition("mass_per_link_pm15", "future", sim=lambda s: {"mass_scale_range": (0.85, 1.15), "mass_scale_per_link": True},
              label="per-link mass ±15 %"),
    Condition("damping_x0.3", "future", sim=lambda s: {"damping_scale_range": (0.3, 0.3)}, label="joint damping ×0.3"),
    Condition("damping_x1.5", "future", sim=lambda s: {"damping_scale_range": (1.5, 1.5)}, label="joint damping ×1.5"),
    Condition("gain_x0.8", "future", sim=lambda s: {"actuator_gain_range": (0.8, 0.8)}, label="actuator gain ×0.8"),
    Condition("gain_x1.2", "future", sim=lambda s: {"actuator_gain_range": (1.2, 1.2)}, label="actuator gain ×1.2"),
    Condition("latency_0_3ms", "future", sim=lambda s: {"latency_range": (0.0, 0.003)}, label="latency U[0, 3] ms"),
    Condition("obs_noise", "future", task=lambda t: {"obs_noise_std": PAPER_OBS_NOISE},
              label="observation noise σ 0.01 rad / 0.05 rad/s"),
    Condition("action_delay_1", "future", task=lambda t: {"action_delay_range": (1, 1)}, label="action delay 1 step"),
    Condition("goal_box_x1.2", "future", task=_goal_box(1.2), label="goal box ×1.2"),
    Condition("goal_box_x1.5", "future", task=_goal_box(1.5), label="goal box ×1.5"),
)
FAMILIES = ("paper", "joint_friction", "mass_sweep", "future")


def _named(name: str) -> Condition:
    return next(c for c in CONDITIONS if c.name == name)


def _fixed_mass(f: float) -> Condition:
    return Condition(f"mass_at_{f:g}", "deploy", sim=lambda s: {"mass_scale_range": (f, f)},
                     label=f"every link's mass ×{f:g} (fixed)", factor=f)


def _fixed_gain(g: float) -> Condition:
    return Condition(f"gain_at_{g:g}", "deploy", sim=lambda s: {"actuator_gain_range": (g, g)},
                     label=f"actuator gain ×{g:g} (fixed)")


#: The conditions of the deploy targets (docs/training.md; ``iiwa-rl deploy-check``), family
#: ``deploy``, not in the default suite: the model's own randomized physics with one factor
#: *fixed*. Unlike the paper's ``mass_x0.5`` (which halves the training range), the mass
#: conditions set every link to ×0.5 / ×1.5 / ×2.0 of the URDF's mass (×2.0: a payload past
#: the range a deploy model is trained on); the action delay is fixed at one and at two
#: policy steps; the observation noise is twice the model's own (at least twice the paper's
#: future-work σ 0.01 rad / 0.05 rad/s).
DEPLOY_CONDITIONS: tuple[Condition, ...] = (
    _named("nominal"),
    _fixed_mass(0.5),
    _fixed_mass(1.5),
    _fixed_mass(2.0),
    _named("action_delay_1"),
    Condition("action_delay_2", "deploy", task=lambda t: {"action_delay_range": (2, 2)}, label="action delay 2 steps"),
    Condition("latency_0_5ms", "deploy", sim=lambda s: {"latency_range": (0.0, 0.005)}, label="latency U[0, 5] ms"),
    Condition("obs_noise_x2", "deploy",
              task=lambda t: {"obs_noise_std": tuple(2.0 * max(own, paper) for own, paper in zip(t.obs_noise_std, PAPER_OBS_NOISE))},
              label="observation noise ×2 (σ twice the model's own, at least 0.02 rad / 0.1 rad/s)"),
    _fixed_gain(0.7),
    _fixed_gain(1.3),
)


def select(names: list[str] | None) -> list[Condition]:
    """Conditions by name or family (all for None); an unknown name raises ValueError."""
    if not names:
        return list(CONDITIONS)
    by_name = {c.name: c for c in CONDITIONS + DEPLOY_CONDITIONS}
    out: list[Condition] = []
    for n in names:
        if n == "deploy":
            out += [c for c in DEPLOY_CONDITIONS if c not in out]
        elif n in FAMILIES:
            out += [c for c in CONDITIONS if c.family == n and c not in out]
        elif n in by_name:
            if by_name[n] not in out:
                out.append(by_name[n])
        else:
            raise ValueError(f"unknown robustness condition {n!r}; families: {', '.join(FAMILIES + ('deploy',))}; "
                             f"conditions: {', '.join(by_name)}")
    return out


def _config_dict(cfg) -> dict[str, Any]:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in cfg.to_dict().items()}


def _changed(base, perturbed) -> dict[str, Any]:
    """The fields of ``perturbed`` that differ from ``base`` (JSON-ready values)."""
    before = _config_dict(base)
    return {k: v for k, v in _config_dict(perturbed).items() if v != before[k]}


def evaluate_condition(policy, train_cfg, condition: Condition, episodes: int, seed: int, dwell_steps: int):
    """One condition for one model: (its EvalResult, the changed sim fields, the changed
    task fields)."""
    from iiwa_rl_policy.training.evaluation import evaluate
    from iiwa_rl_sim.env import IiwaReachEnv

    base_sim, base_task = train_cfg.sim_config(), train_cfg.task_config()
    sim, task = condition.configs(base_sim, base_task)
    env = IiwaReachEnv(sim, task, stage=task.num_stages, terminate_on_success=False)
    try:
        res = evaluate(env, policy, episodes, seed, dwell_steps=dwell_steps)
    finally:
        env.close()
    return res, _changed(base_sim, sim), _changed(base_task, task)


def run_condition(policy, train_cfg, condition: Condition, episodes: int, seed: int, dwell_steps: int) -> dict[str, Any]:
    """One condition for one model: the figures of :mod:`iiwa_rl_policy.training.evaluation`."""
    res, changed_sim, changed_task = evaluate_condition(policy, train_cfg, condition, episodes, seed, dwell_steps)
    return {
        "name": condition.name,
        "family": condition.family,
        "label": condition.label,
        "factor": condition.factor,
        "sim": changed_sim,
        "task": changed_task,
        "first_touch_success": res.success_rate,
        "dwell_success": res.dwell_success_rate,
        "hold_fraction": res.hold_fraction,
        "inside_at_limit": res.inside_at_limit,
        "chatter_max": res.chatter_max,
        "chatter_per_joint": res.chatter_per_joint,
        "ee_speed_at_reach": res.mean_ee_speed_at_reach,
        "mean_return": res.mean_return,
        "mean_final_distance_runon": res.mean_final_distance_runon,
        "action_rate": res.action_rate,
        "safety_stops": res.safety_stops,
        "limiter_share": res.limiter_share,
        "ee_speed_settled": res.ee_speed_settled,
        "final_distance_median": res.final_distance_median,
    }


def robustness(policy, train_cfg, conditions: list[Condition], episodes: int = 100, seed: int = 777,
               dwell_steps: int | None = None, progress: Callable[[dict], None] | None = None) -> dict[str, Any]:
    """Every condition for one model (``policy``: obs -> action; ``train_cfg``: its
    TrainConfig). ``dwell_steps`` default: the model's own N if > 1, else
    :data:`DEFAULT_DWELL_STEPS`."""
    own = train_cfg.task_config().success_dwell_steps
    dwell = int(dwell_steps) if dwell_steps is not None else (own if own > 1 else DEFAULT_DWELL_STEPS)
    rows = []
    for c in conditions:
        row = run_condition(policy, train_cfg, c, episodes, seed, dwell)
        rows.append(row)
        if progress is not None:
            progress(row)
    return {"episodes": int(episodes), "seed": int(seed), "dwell_steps": dwell, "conditions": rows}


__all__ = ["CONDITIONS", "Condition", "DEFAULT_DWELL_STEPS", "DEPLOY_CONDITIONS", "FAMILIES", "MASS_SWEEP",
           "evaluate_condition", "robustness", "run_condition", "select"]
