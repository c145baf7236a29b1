"""The actuation chain: from a command to the torque the motors apply, once per physics step.

A real LBR iiwa in torque mode has no speed governor: what keeps it inside its limits is
the torque its controller commands, and its safety controller only *watches* (and stops the
arm on a violation). This module is that controller and that monitor, in pure numpy (no
PyBullet, no rclpy), so the in-process env, the lock-step and the free-running sim node and
the policy node all use the same chain, each step of it exactly once:

1. **scale** (:func:`scale_action`): a policy action a ∈ [-1, 1]^7 → a command in N·m (the
   policy side; the sim side takes N·m, as ros2_control's effort controller does);
2. **delay**: the command applied is the one sent ``delay`` commands earlier (zero before);
3. **latency**: a new command takes effect ``latency`` s after it arrives; on the physics
   step the switch falls in, the torque is the time-weighted mix of the old and new one;
4. **joint damping** (optional): −D·q̇ (``controller_damping``, per joint) and −M̂(q)·ζ·q̇
   (``damping_rate``, through the nominal mass matrix) from the measured speeds, as the real
   arm's torque mode overlays the command on a joint impedance controller with stiffness 0;
5. **Cartesian speed term** (optional): above ``ee_speed_limit`` a Cartesian damping force
   F = −k_c (‖v‖ − v_max) v̂ acts through Jᵀ — a torque, never a state change;
6. **effort limits** (ros2_control ``joint_limits``, :func:`effort_bounds`): no effort that
   drives a joint further past its speed limit or its soft position limit, a ``k_velocity``
   term that brings it back;
7. **gain** (the motor's error), then **gravity compensation** (the robot's own controller,
   with the nominal model), then the **per-joint torque clip** (the drive's limit).

What :meth:`Actuator.torque` returns is what acts on the arm and what ``/joint_states``
reports as effort. :class:`SafetyMonitor` watches the true joint (and EE) speeds and names
the first violation beyond a stated tolerance: a **safety stop**; after it the
:class:`Actuator` ignores commands and brakes (−:data:`BRAKE_FACTOR` · k_velocity · q̇ plus
gravity compensation, clipped) until the next reset.

Units: rad, rad/s, N·m, m, s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from iiwa_rl_sim.config import JOINT_NAMES, NUM_JOINTS, SimConfig

Vector = np.ndarray

#: The brake after a safety stop is −BRAKE_FACTOR · k_velocity · q̇ (+ gravity compensation).
#: Measured on the bundled deploy model's held-out episodes (30, its randomized masses and
#: damping, the policy commanding on after the stop): with the full k_velocity the brake rang
#: joint 7 (0.3 kg link, ×0.5–1.5) up to PyBullet's 10 rad/s cap in 6 of 30 episodes, with 0.5×
#: in 1, with 0.25× in none (joint speeds a median 0.07 rad/s at the episode's end).
BRAKE_FACTOR = 0.25


def scale_action(action: Vector, torque_limit: float | Vector, torque_scale: Vector | None = None) -> Vector:
    """Command (N·m, (7,)) of a normalized action ``a`` already in [-1, 1]: a · scale,
    clipped to ±``torque_limit``; the scale is ``torque_limit`` itself unless
    ``torque_scale`` (N·m per unit action, (7,)) is given. ``torque_limit`` is a float or
    (7,) (``SimConfig.torque_limit``)."""
    if torque_scale is None:
        return action * torque_limit
    return np.minimum(np.maximum(action * torque_scale, -torque_limit), torque_limit)


def velocity_bounds(q: Vector, max_velocity: Vector, soft_lower: Vector, soft_upper: Vector,
                    k_position: float | Vector) -> tuple[Vector, Vector]:
    """The speed bounds of ros2_control's soft limits: ``v_lo = clamp(-k_p (q - q_soft_lo),
    -v_max, v_max)``, ``v_hi = clamp(-k_p (q - q_soft_hi), -v_max, v_max)``."""
    v_lo = np.clip(-k_position * (q - soft_lower), -max_velocity, max_velocity)
    v_hi = np.clip(-k_position * (q - soft_upper), -max_velocity, max_velocity)
    return v_lo, v_hi


def model_limited(tau: Vector, qd: Vector, mass: Vector, v_lo: Vector, v_hi: Vector, horizon: float,
                  jacobian: Vector | None = None, ee_limit: float | None = None) -> Vector:
    """The command ``tau`` (N·m, gravity compensation not included) with the acceleration it asks
    of the arm model, a = M̂⁻¹ τ, clamped so that no joint's speed would leave [v_lo, v_hi]
    within ``horizon`` s: a_c = clip(a, (v_lo - q̇)/h, (v_hi - q̇)/h); with the EE's Jacobian
    and a Cartesian limit, the joint speeds that would follow, q̇ + a_c h, are scaled down
    until the EE's speed is within it; τ' = τ + M̂ (a_c - a). The joints are coupled through
    M̂, so a joint that another's torque would drag past its limit is held too (a per-joint
    limiter cannot see that); torque only, from the model."""
    a = np.linalg.solve(mass, tau)
    clamped = np.minimum(np.maximum(a, (v_lo - qd) / horizon), (v_hi - qd) / horizon)
    if jacobian is not None and ee_limit is not None:
        ahead = qd + clamped * horizon
        speed = float(np.linalg.norm(jacobian @ ahead))
        if speed > ee_limit:
            clamped = (ahead * (ee_limit / speed) - qd) / horizon
    if np.array_equal(clamped, a):
        return tau
    return tau + mass @ (clamped - a)


def effort_bounds(q: Vector, qd: Vector, max_velocity: Vector, max_effort: Vector, soft_lower: Vector,
                  soft_upper: Vector, k_position: float | Vector, k_velocity: Vector) -> tuple[Vector, Vector]:
    """ros2_control's soft joint limits for an effort-controlled joint (``joint_limits``,
    URDF ``<safety_controller>``): the position soft limits give velocity bounds
    ``v_lo = clamp(-k_p (q - q_soft_lo), -v_max, v_max)``, ``v_hi = clamp(-k_p (q - q_soft_hi), -v_max, v_max)``,
    those give effort bounds ``e_lo = clamp(-k_v (q̇ - v_lo), -e_max, e_max)``,
    ``e_hi = clamp(-k_v (q̇ - v_hi), -e_max, e_max)``; a command is clamped into [e_lo, e_hi]."""
    v_lo, v_hi = velocity_bounds(q, max_velocity, soft_lower, soft_upper, k_position)
    e_lo = np.clip(-k_velocity * (qd - v_lo), -max_effort, max_effort)
    e_hi = np.clip(-k_velocity * (qd - v_hi), -max_effort, max_effort)
    return e_lo, e_hi


@dataclass(frozen=True)
class SafetyStop:
    """The first violation the safety monitor saw in an episode.

    Attributes:
        kind: ``"joint_speed"``, ``"ee_speed"`` or ``"position"``.
        joint: the joint's index (0-based) for a joint violation, None for the EE.
        value: the speed (rad/s, m/s) or angle (rad) it saw.
        limit: the limit it was held to (the tolerance included).
        step: the physics step (since reset) it happened on.
    """

    kind: str
    joint: int | None
    value: float
    limit: float
    step: int

    @property
    def code(self) -> int:
        """On the wire (lock-step state, ``/diagnostics``): 0 none, 1..7 the joint, 8 the EE."""
        return 8 if self.joint is None else self.joint + 1

    def describe(self) -> str:
        what = "end effector" if self.joint is None else JOINT_NAMES[self.joint]
        unit = "rad" if self.kind == "position" else ("m/s" if self.joint is None else "rad/s")
        return f"{self.kind} of {what}: {self.value:+.3f} {unit} beyond {self.limit:.3f} {unit}"


class SafetyMonitor:
    """Watches the true state against the limits, as the robot's safety controller does.

    A joint speed over ``velocity_limits × (1 + tolerance)``, an EE speed over
    ``ee_speed_limit × (1 + tolerance)`` or an angle past the joint's (hard) position limit
    is a violation; :meth:`check` returns the first one as a :class:`SafetyStop`.
    """

    def __init__(self, velocity_limits: Vector, lower: Vector, upper: Vector, ee_speed_limit: float | None,
                 tolerance: float) -> None:
        self.speed_limit = np.asarray(velocity_limits, dtype=np.float64) * (1.0 + tolerance)
        self.lower, self.upper = np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64)
        self.ee_limit = None if ee_speed_limit is None else float(ee_speed_limit) * (1.0 + tolerance)

    def check(self, q: Vector, qd: Vector, ee_speed: float | None, step: int) -> SafetyStop | None:
        over = np.abs(qd) - self.speed_limit
        if np.any(over > 0):
            j = int(np.argmax(over))
            return SafetyStop("joint_speed", j, float(qd[j]), float(self.speed_limit[j]), step)
        if self.ee_limit is not None and ee_speed is not None and ee_speed > self.ee_limit:
            return SafetyStop("ee_speed", None, float(ee_speed), self.ee_limit, step)
        past = np.maximum(q - self.upper, self.lower - q)
        if np.any(past > 0):
            j = int(np.argmax(past))
            return SafetyStop("position", j, float(q[j]), float(self.upper[j] if q[j] > 0 else self.lower[j]), step)
        return None


class Actuator:
    """The controller between a command and the motors (see the module docstring).

    Args:
        config: the physics settings (limits, limiter gains, latency, gravity compensation).
        lower, upper: the joints' hard position limits (the URDF's), rad, (7,).
    """

    def __init__(self, config: SimConfig, lower: Vector, upper: Vector) -> None:
        self.config = config
        self.torque_limit = config.torque_limit
        self.max_effort = np.broadcast_to(np.asarray(config.torque_limit, dtype=np.float64), (NUM_JOINTS,)).copy()
        # the limiter's speed bounds sit ``soft_velocity_factor`` inside the monitored limits
        self.max_velocity = config.soft_velocity_factor * np.asarray(config.velocity_limits, dtype=np.float64)
        self.ee_limit = None if config.ee_speed_limit is None else config.soft_velocity_factor * config.ee_speed_limit
        margin = config.soft_limit_margin
        self.soft_lower = np.asarray(lower, dtype=np.float64) + margin
        self.soft_upper = np.asarray(upper, dtype=np.float64) - margin
        self.k_velocity = np.asarray(config.velocity_gains, dtype=np.float64)
        self.limits_effort = config.effort_limiter
        self.damping = None if config.controller_damping is None or not any(config.controller_damping) \
            else np.asarray(config.controller_damping, dtype=np.float64)
        self.mixes = config.latency_range != (0.0, 0.0)
        self.set_gain(np.ones(NUM_JOINTS))
        self.reset()
        self.limited_steps = 0  # joint-steps on which the effort limits changed the command

    # ------------------------------------------------------------------ commands
    def set_gain(self, gain: Vector) -> None:
        """The motors' gains (7,): they apply gain × the limited command."""
        self.gain = np.asarray(gain, dtype=np.float64)
        self.unit_gain = bool(np.all(self.gain == 1.0))

    def reset(self, delay: int = 0, rng: np.random.Generator | None = None) -> None:
        """A new episode: the action delay (commands) and the generator of the latency
        draws (None: the low end of ``latency_range``); no command, no stop."""
        self.set_delay(delay)
        self.rng = rng
        self.command_now = np.zeros(NUM_JOINTS)  # what the controller acts on (after delay and latency)
        self.previous = np.zeros(NUM_JOINTS)
        self.latency = 0.0
        self.since_command = 0  # physics steps since the last command arrived
        self.stopped = False
        self.last_limited = np.zeros(NUM_JOINTS, dtype=bool)

    def set_delay(self, delay: int) -> None:
        """Apply each command ``delay`` commands after it was sent (zeros until then)."""
        self.delay = int(delay)
        self._pending = [np.zeros(NUM_JOINTS)] * self.delay

    def command(self, tau: Vector) -> None:
        """A new command arrives (N·m, (7,), finite: the caller validated it): it goes
        through the delay, and takes effect after this command's latency (drawn now)."""
        if self.delay:
            self._pending.append(tau)
            tau = self._pending.pop(0)
        lo_hi = self.config.latency_range
        if self.mixes:
            self.latency = lo_hi[0] if self.rng is None or lo_hi[0] == lo_hi[1] else float(self.rng.uniform(*lo_hi))
        self.previous, self.command_now = self.command_now, tau
        self.since_command = 0

    def stop(self) -> None:
        """Safety stop: from now on commands are ignored and the arm is braked."""
        self.stopped = True

    # ------------------------------------------------------------------ one physics step
    def torque(self, q: Vector | None, qd: Vector | None, gravity: Callable[[Vector], Vector] | None = None,
               ee_jacobian: Callable[[Vector], Vector] | None = None,
               mass_matrix: Callable[[Vector], Vector] | None = None) -> Vector:
        """The torque the motors apply on the next physics step (N·m, (7,)), from the
        command in force and the measured state ``q``, ``qd``; ``gravity(q)`` is the
        nominal gravity torque (with ``gravity_compensation``), ``ee_jacobian(q)`` the
        EE's linear Jacobian (3, 7) (with ``ee_speed_limit`` and the limiter on),
        ``mass_matrix(q)`` the nominal mass matrix (with ``damping_rate`` or the model limiter). ``q`` and
        ``qd`` may be None where nothing reads them (no limiter, gravity compensation or
        monitor: the paper's chain, command and clip)."""
        cfg = self.config
        if self.stopped:
            brake = -BRAKE_FACTOR * self.k_velocity * qd
            if gravity is not None:
                brake = brake + gravity(q)
            return np.minimum(np.maximum(brake, -self.max_effort), self.max_effort)
        tau = self.command_now
        if self.mixes:
            dt = cfg.dt
            share = min(1.0, max(0.0, ((self.since_command + 1) * dt - self.latency) / dt))
            if share != 1.0:
                tau = share * tau + (1.0 - share) * self.previous
        self.since_command += 1
        # the model's matrices at q, each computed once per physics step whoever reads it
        model_limits = self.limits_effort and bool(cfg.model_limiter_horizon) and mass_matrix is not None
        mass = mass_matrix(q) if mass_matrix is not None and (cfg.damping_rate or model_limits) else None
        jac = None
        if self.limits_effort and ee_jacobian is not None and self.ee_limit is not None \
                and (model_limits or cfg.ee_speed_gain > 0):
            jac = ee_jacobian(q)
        if self.damping is not None:
            tau = tau - self.damping * qd
        if cfg.damping_rate and mass is not None:
            tau = tau - cfg.damping_rate * (mass @ qd)
        if self.limits_effort:
            held = None  # joints whose torque the model limiter changed
            if model_limits:
                v_lo, v_hi = velocity_bounds(q, self.max_velocity, self.soft_lower, self.soft_upper, cfg.k_position)
                limited = model_limited(tau, qd, mass, v_lo, v_hi, cfg.model_limiter_horizon, jac, self.ee_limit)
                held = limited != tau
                tau = limited
            if jac is not None and cfg.ee_speed_gain > 0:
                v = jac @ qd
                speed = float(np.linalg.norm(v))
                if speed > self.ee_limit:
                    force = -cfg.ee_speed_gain * (speed - self.ee_limit) * (v / speed)
                    tau = tau + jac.T @ force
            e_lo, e_hi = effort_bounds(q, qd, self.max_velocity, self.max_effort, self.soft_lower, self.soft_upper,
                                       cfg.k_position, self.k_velocity)
            bounded = np.minimum(np.maximum(tau, e_lo), e_hi)
            self.last_limited = bounded != tau if held is None else (bounded != tau) | held
            self.limited_steps += int(self.last_limited.sum())  # joint-steps either limiter changed, once each
            tau = bounded
        if not self.unit_gain:
            tau = self.gain * tau
        if gravity is not None:
            tau = tau + gravity(q)
        return np.minimum(np.maximum(tau, -self.torque_limit), self.torque_limit)


__all__ = ["BRAKE_FACTOR", "Actuator", "SafetyMonitor", "SafetyStop", "effort_bounds", "model_limited", "scale_action",
           "velocity_bounds"]
