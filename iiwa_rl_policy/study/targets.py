"""The deploy targets (docs/training.md) and the check of a model's figures against them.

A model for the real LBR iiwa must, on held-out Stage-3 episodes with termination off and
its own (randomized) physics:

* reach — first-touch success ≥ 0.98, dwell success (30 policy steps = 0.5 s in δ) ≥ 0.95;
* hold — the share of the steps after the first reach spent within δ ≥ 0.95;
* move smoothly — worst-joint chatter ≤ 0.05, EE speed at the first reach ≤ 0.5 m/s;
* stay within the R820's limits — every joint's peak speed and torque ≤ 1 × its limit, and
  no safety stop (the robot's monitor stopping the arm) in any episode of any condition;
* keep holding (≥ 0.90) with each of :data:`~iiwa_rl_policy.study.robustness.DEPLOY_CONDITIONS`
  but the nominal one: every link's mass ×0.5 and ×1.5, a one-step action delay, latency
  U[0, 3] ms, observation noise, actuator gain ×0.8 and ×1.2.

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
    Target("hold", "hold fraction", "hold_fraction", ">=", 0.95),
    Target("chatter", "worst-joint chatter", "chatter_max", "<=", 0.05),
    Target("ee_speed", "EE speed at first reach, m/s", "mean_ee_speed_at_reach", "<=", 0.5),
    Target("peak_speed", "peak joint speed / R820 limit", "speed_limit_ratio", "<=", 1.0),
    Target("peak_torque", "peak joint torque / R820 limit", "torque_limit_ratio", "<=", 1.0),
    Target("safety_stops", "safety stops (episodes)", "safety_stops", "<=", 0),
)
#: What every perturbed condition must keep.
ROBUST_TARGETS: tuple[Target, ...] = (
    Target("hold", "hold fraction", "hold_fraction", ">=", ROBUST_HOLD),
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
    """One verdict per target: :data:`NOMINAL_TARGETS` on ``results["nominal"]``, and a hold
    ≥ :data:`ROBUST_HOLD` on every other condition in ``results`` (name -> EvalResult).

    Raises ValueError if ``results`` has no ``"nominal"``."""
    if "nominal" not in results:
        raise ValueError("the deploy targets need the nominal condition's figures")
    out = [_verdict("nominal", t, getattr(results["nominal"], t.field)) for t in NOMINAL_TARGETS]
    out += [_verdict(name, t, getattr(res, t.field)) for name, res in results.items() if name != "nominal"
            for t in ROBUST_TARGETS]
    return out


__all__ = ["DWELL_STEPS", "NOMINAL_TARGETS", "ROBUST_HOLD", "ROBUST_TARGETS", "Target", "Verdict", "check"]
