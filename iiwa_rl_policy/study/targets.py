"""The deploy targets (docs/training.md) and the check of a model's figures against them.

A model for the real LBR iiwa must, on held-out Stage-3 episodes with termination off and
its own (randomized) physics, the effort limiter and the safety monitor on:

* reach — first-touch success ≥ 0.98, dwell success (30 policy steps = 0.5 s in δ) ≥ 0.95;
* come to rest on the goal — hold (the share of the steps after the first reach spent
  within δ) ≥ 0.97, EE speed settled (mean from 1 s after the first touch) ≤ 0.05 m/s,
  final distance median ≤ 1 cm and 95th percentile ≤ 2.5 cm;
* move smoothly — worst-joint chatter ≤ 0.05, EE speed at the first reach ≤ 0.5 m/s;
* stay within the R820's limits by its own commands — every joint's peak speed and torque
  ≤ 1 × its limit, the effort limiter bounding ≤ 5 % of joint-steps, and no safety stop
  (the robot's monitor stopping the arm) in any episode of any condition;
* keep holding (≥ 0.90) with a final distance median ≤ 2 cm under each of
  :data:`~iiwa_rl_policy.study.robustness.DEPLOY_CONDITIONS` but the nominal one: every
  link's mass ×0.5, ×1.5 and ×2.0, a fixed one- and two-step action delay, latency
  U[0, 5] ms, observation noise ×2, actuator gain ×0.7 and ×1.3.

:func:`check` turns the figures into one verdict per target; a missing figure (no episode
reached the goal, so no hold or arrival speed) misses its target. Pure core (no rclpy).
"""

from __future__ import annotations

import operator
from dataclasses import asdict, dataclass
from typing import Any, Callable

#: Dwell N of the deploy targets' dwell success: 30 policy steps = 0.5 s at 60 Hz.
DWELL_STEPS = 30

#: Hold fraction each perturbed condition must keep.
ROBUST_HOLD = 0.90

#: Final distance median, m, each perturbed condition must keep.
ROBUST_FINAL_DISTANCE = 0.02

_OPS: dict[str, Callable[[float, float], bool]] = {">=": operator.ge, "<=": operator.le}


@dataclass(frozen=True)
class Target:
    name: str
    label: str
    field: str  # an EvalResult attribute
    op: str  # ">=" or "<="
    bound: float


#: The targets on the nominal condition (the model's own physics).
NOMINAL_TARGETS: tuple[Target, ...] = (
    Target("first_touch", "first-touch success", "success_rate", ">=", 0.98),
    Target("dwell", f"dwell success ({DWELL_STEPS} steps)", "dwell_success_rate", ">=", 0.95),
    Target("hold", "hold fraction", "hold_fraction", ">=", 0.97),
    Target("settled_speed", "EE speed settled (from 1 s after the first touch), m/s", "ee_speed_settled", "<=", 0.05),
    Target("final_distance", "final distance median, m", "final_distance_median", "<=", 0.01),
    Target("final_distance_p95", "final distance 95th percentile, m", "final_distance_p95", "<=", 0.025),
    Target("chatter", "worst-joint chatter", "chatter_max", "<=", 0.05),
    Target("ee_speed", "EE speed at first reach, m/s", "mean_ee_speed_at_reach", "<=", 0.5),
    Target("peak_speed", "peak joint speed / R820 limit", "speed_limit_ratio", "<=", 1.0),
    Target("peak_torque", "peak joint torque / R820 limit", "torque_limit_ratio", "<=", 1.0),
    Target("limiter_share", "joint-steps the effort limiter bounded", "limiter_share", "<=", 0.05),
    Target("safety_stops", "safety stops (episodes)", "safety_stops", "<=", 0),
)
#: What every perturbed condition must keep.
ROBUST_TARGETS: tuple[Target, ...] = (
    Target("hold", "hold fraction", "hold_fraction", ">=", ROBUST_HOLD),
    Target("final_distance", "final distance median, m", "final_distance_median", "<=", ROBUST_FINAL_DISTANCE),
    Target("safety_stops", "safety stops (episodes)", "safety_stops", "<=", 0),
)


@dataclass(frozen=True)
class Verdict:
    condition: str
    target: str
    label: str
    value: float | None
    op: str
    bound: float
    met: bool

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _verdict(condition: str, target: Target, value) -> Verdict:
    value = None if value is None else float(value)
    met = value is not None and value == value and _OPS[target.op](value, target.bound)
    return Verdict(condition, target.name, target.label, value, target.op, target.bound, bool(met))


def check(results: dict[str, Any]) -> list[Verdict]:
    """One verdict per target: :data:`NOMINAL_TARGETS` on ``results["nominal"]``, and
    :data:`ROBUST_TARGETS` on every other condition in ``results`` (name -> EvalResult).

    Raises ValueError if ``results`` has no ``"nominal"``."""
    if "nominal" not in results:
        raise ValueError("the deploy targets need the nominal condition's figures")
    out = [_verdict("nominal", t, getattr(results["nominal"], t.field)) for t in NOMINAL_TARGETS]
    out += [_verdict(name, t, getattr(res, t.field)) for name, res in results.items() if name != "nominal"
            for t in ROBUST_TARGETS]
    return out


__all__ = ["DWELL_STEPS", "NOMINAL_TARGETS", "ROBUST_FINAL_DISTANCE", "ROBUST_HOLD", "ROBUST_TARGETS", "Target",
           "Verdict", "check"]
