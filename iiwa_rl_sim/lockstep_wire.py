"""The lock-step protocol's wire format, without ROS: flat float64 vectors.

Requests and replies on ``/sim/lockstep/*`` are std_msgs/Float64MultiArray laid out as
:data:`RESET_FIELDS` / :data:`STATE_FIELDS`; :class:`LockstepState` and
:func:`parse_reset_request` decode them, :func:`encode_stop` / :func:`decode_stop` carry a
safety stop, :func:`split_stamp` a time stamp.

Units: rad, rad/s, N·m, m, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from iiwa_rl_sim.actuation import SafetyStop
from iiwa_rl_sim.config import NUM_JOINTS

#: Layout of a lock-step state message (std_msgs/Float64MultiArray on
#: ``/sim/lockstep/state``); ``layout.dim`` carries these labels and sizes.
STATE_FIELDS: tuple[tuple[str, int], ...] = (
    ("status", 1),            # STATUS_STEPPED / STATUS_RESET / STATUS_REJECTED
    ("step", 1),              # policy steps done since the node started
    ("episode", 1),           # resets done since the node started
    ("episode_step", 1),      # policy steps since the last reset
    ("sim_time", 1),          # s, physics_steps / physics_hz
    ("lateral_friction", 1),  # contact friction in force
    ("mass_scale", NUM_JOINTS),
    ("position", NUM_JOINTS),  # rad
    ("velocity", NUM_JOINTS),  # rad/s
    ("ee_position", 3),        # m, base frame
    ("effort", NUM_JOINTS),    # N·m, applied (clipped)
    ("goal", 3),               # m, the episode's goal (drawn at reset, or given)
    ("stage", 1),              # curriculum stage the goal was drawn from
    ("safety_stop", 4),        # the episode's stop: kind (0 none, see STOP_KINDS), joint (-1: the EE), value, limit
    ("limited_steps", 1),      # joint-steps the effort limiter bounded, since the node started
    ("observed_position", NUM_JOINTS),  # rad, as the encoders report it (obs_noise_std), for the policy
    ("observed_velocity", NUM_JOINTS),  # rad/s, likewise
)
#: ``safety_stop[0]`` on the wire: index + 1 of the stop's kind (0: no stop).
STOP_KINDS = ("joint_speed", "ee_speed", "position")
STATUS_STEPPED, STATUS_RESET, STATUS_REJECTED = 0.0, 1.0, -1.0


def _offsets() -> dict[str, slice]:
    out, i = {}, 0
    for name, n in STATE_FIELDS:
        out[name] = slice(i, i + n)
        i += n
    return out


STATE_SLICES: dict[str, slice] = _offsets()
STATE_SIZE: int = sum(n for _, n in STATE_FIELDS)

#: Seeds travel as float64: integers in [0, 2**53) are exact.
MAX_SEED = 2**53


@dataclass(frozen=True)
class LockstepState:
    """A decoded lock-step state message (see :data:`STATE_FIELDS`)."""

    status: float
    step: int
    episode: int
    episode_step: int
    sim_time: float
    lateral_friction: float
    mass_scale: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    ee_position: np.ndarray
    effort: np.ndarray
    goal: np.ndarray
    stage: int
    safety_stop: SafetyStop | None = None
    limited_steps: int = 0
    observed_position: np.ndarray | None = None
    observed_velocity: np.ndarray | None = None

    @classmethod
    def decode(cls, data: Sequence[float]) -> "LockstepState":
        arr = np.asarray(data, dtype=np.float64)
        if arr.shape != (STATE_SIZE,):
            raise ValueError(f"lock-step state must have {STATE_SIZE} values, got {arr.size}")
        s = STATE_SLICES
        return cls(
            status=float(arr[s["status"]][0]),
            step=int(arr[s["step"]][0]),
            episode=int(arr[s["episode"]][0]),
            episode_step=int(arr[s["episode_step"]][0]),
            sim_time=float(arr[s["sim_time"]][0]),
            lateral_friction=float(arr[s["lateral_friction"]][0]),
            mass_scale=arr[s["mass_scale"]].copy(),
            position=arr[s["position"]].copy(),
            velocity=arr[s["velocity"]].copy(),
            ee_position=arr[s["ee_position"]].copy(),
            effort=arr[s["effort"]].copy(),
            goal=arr[s["goal"]].copy(),
            stage=int(arr[s["stage"]][0]),
            safety_stop=decode_stop(arr[s["safety_stop"]], int(arr[s["step"]][0])),
            limited_steps=int(arr[s["limited_steps"]][0]),
            observed_position=arr[s["observed_position"]].copy(),
            observed_velocity=arr[s["observed_velocity"]].copy(),
        )


def encode_stop(stop: SafetyStop | None) -> list[float]:
    """A stop as the four ``safety_stop`` values of a lock-step state."""
    if stop is None:
        return [0.0, -1.0, 0.0, 0.0]
    return [float(STOP_KINDS.index(stop.kind) + 1), -1.0 if stop.joint is None else float(stop.joint),
            stop.value, stop.limit]


def decode_stop(values: Sequence[float], step: int = 0) -> SafetyStop | None:
    """The inverse of :func:`encode_stop` (the physics step is not carried: ``step``)."""
    kind, joint, value, limit = (float(v) for v in values)
    if kind == 0.0:
        return None
    return SafetyStop(STOP_KINDS[int(kind) - 1], None if joint < 0 else int(joint), value, limit, step)


#: Layout of a lock-step reset request (std_msgs/Float64MultiArray on
#: ``/sim/lockstep/reset``); trailing fields may be left out.
RESET_FIELDS: tuple[str, ...] = ("seed", "stage", "goal_x", "goal_y", "goal_z")


@dataclass(frozen=True)
class ResetRequest:
    """A decoded reset request.

    Attributes:
        seed: None (or -1 on the wire) = continue the generator; else a fresh one.
        stage: stage to draw the goal from; None = the previous reset's (1 at first).
        goal: the goal to use, m (3,); None (or NaN on the wire) = draw one.
    """

    seed: int | None = None
    stage: int | None = None
    goal: np.ndarray | None = None

    def encode(self) -> list[float]:
        out = [-1.0 if self.seed is None else float(self.seed), -1.0 if self.stage is None else float(self.stage)]
        out += [math.nan] * 3 if self.goal is None else [float(v) for v in self.goal]
        return out


def parse_reset_request(data: Sequence[float]) -> ResetRequest:
    """Decode ``[seed, stage, goal_x, goal_y, goal_z]`` (any trailing part may be left out).

    Raises ValueError for a non-integer seed (other than -1), a bad stage, or a goal that
    is partly NaN or not finite."""
    vals = [float(v) for v in data]
    if len(vals) not in (0, 1, 2, 5):
        raise ValueError(f"reset request must be [], [seed], [seed, stage] or [seed, stage, gx, gy, gz], got {len(vals)} values")
    seed = stage = goal = None
    if vals:
        v = vals[0]
        if v != -1.0:
            if not math.isfinite(v) or v != int(v) or not 0 <= v < MAX_SEED:
                raise ValueError(f"reset seed must be -1 or an integer in [0, 2**53), got {v!r}")
            seed = int(v)
    if len(vals) >= 2 and vals[1] != -1.0:
        if not math.isfinite(vals[1]) or vals[1] != int(vals[1]) or vals[1] < 1:
            raise ValueError(f"reset stage must be -1 or an integer >= 1, got {vals[1]!r}")
        stage = int(vals[1])
    if len(vals) == 5:
        g = np.array(vals[2:5])
        if np.all(np.isnan(g)):
            goal = None
        elif np.all(np.isfinite(g)):
            goal = g
        else:
            raise ValueError(f"reset goal must be 3 finite values in m (or all NaN to draw one), got {g.tolist()}")
    return ResetRequest(seed, stage, goal)



def split_stamp(t: float) -> tuple[int, int]:
    """Seconds -> (sec, nanosec) for a ROS time stamp."""
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


__all__ = ["LockstepState", "MAX_SEED", "RESET_FIELDS", "ResetRequest", "STATE_FIELDS", "STATE_SIZE", "STATE_SLICES", "STATUS_REJECTED", "STATUS_RESET", "STATUS_STEPPED", "STOP_KINDS", "decode_stop", "encode_stop", "parse_reset_request", "split_stamp"]
