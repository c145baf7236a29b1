"""Typed, validated settings of the simulator and the reaching task.

Every choice the paper leaves open (docs/FIDELITY.md) is a named field here with its unit;
``docs/FIDELITY.md`` gives the measurement behind each default. Two presets exist:
:meth:`SimConfig.paper` (the paper's choices, PyBullet's behaviour where the paper is
silent) and the default constructor (the measured, improved choices).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

NUM_JOINTS = 7

#: Joint names as in ``kuka_iiwa/model.urdf`` (and on ``/joint_states``).
JOINT_NAMES: tuple[str, ...] = tuple(f"lbr_iiwa_joint_{i}" for i in range(1, NUM_JOINTS + 1))

#: Centre of every goal box, m (paper §2.3.3).
GOAL_CENTER: tuple[float, float, float] = (0.6, 0.0, 0.35)

#: Half-extents R_k of the three curriculum stages, m (paper §2.3.3).
STAGE_HALF_EXTENTS: tuple[tuple[float, float, float], ...] = (
    (0.02, 0.05, 0.02),
    (0.05, 0.15, 0.075),
    (0.10, 0.30, 0.15),
)

#: Home pose: IK solution for the EE 0.07 m above g_c, rad (see docs/FIDELITY.md).
HOME_POSE_DEFAULT: tuple[float, ...] = (0.0, 0.621, 0.0, -1.4768, 0.0, 0.9212, 0.0)

#: Upright pose, q = 0 (the URDF's zero; EE at (0, 0, 1.261) m).
HOME_POSE_UPRIGHT: tuple[float, ...] = (0.0,) * NUM_JOINTS


class ConfigError(ValueError):
    """A setting is out of its valid range; the message names the field and the range."""


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise ConfigError(msg)


def _finite_number(value) -> bool:
    """An int or float (not a bool) that is finite."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_cost(name: str, value) -> None:
    """A penalty weight: a finite number >= 0 (not a bool)."""
    _check(_finite_number(value) and value >= 0, f"{name} must be a finite number >= 0, got {value!r}")


@dataclass(frozen=True)
class SimConfig:
    """Physics settings of :class:`iiwa_rl_sim.simulator.IiwaSimulator`.

    Attributes:
        physics_hz: physics rate, Hz (paper: 240).
        policy_hz: policy rate, Hz (paper: 60); ``physics_hz / policy_hz`` must be an
            integer, the number of substeps a command is held for.
        max_torque: torque ceiling, N·m; every command is clipped to ±max_torque on
            every substep (the URDF's effort limit is ignored by PyBullet).
        joint_damping: viscous joint damping, N·m·s/rad, on all 7 joints (URDF: 0.5,
            which makes joint 7 unstable under explicit integration).
        max_joint_velocity: joint speed cap, rad/s (URDF: 10; PyBullet default: 100).
        joint_limit_force: maximum force of PyBullet's joint-limit constraint, N·m;
            ``None`` keeps PyBullet's default (soft limits that overshoot).
        joint_friction: Coulomb joint friction, N·m, modelled as a zero-velocity motor
            with this maximum force; 0 disables it (the paper has none).
        home_pose: joint angles at reset, rad, shape (7,).
        gravity: gravity along z, m/s².
        load_floor: load ``plane.urdf`` (the only contact the arm can make).
        randomize: apply domain randomization at every reset.
        mass_scale_range: link-mass scale range (low, high) (paper: U[0.9, 1.1]).
        mass_scale_per_link: draw one mass scale per link instead of one for the arm.
        lateral_friction_range: contact ("lateral") friction coefficient range applied
            to all links (paper: U[0.5, 1.2]; a contact property, see FIDELITY.md).
        gravity_compensation: add the gravity torque of the *nominal* arm (URDF masses,
            not the randomized ones) to every command on every physics step, as the real
            LBR iiwa's torque-command mode does (FRI superimposes the commanded torque on
            its own gravity compensation); the sum is clipped to ±max_torque. A zero
            command then holds the arm up to the ±10 % mass randomization. Off in the
            paper (a torque command there must hold the arm against gravity itself).
        damping_scale_range: per-joint factor on ``joint_damping`` drawn at each reset,
            (low, high) (the paper's future work: ×0.3–×1.5); (1, 1) = off.
        actuator_gain_range: per-joint actuator gain drawn at each reset: the motors
            apply gain × the commanded torque (before gravity compensation and the
            clip) (future work: ±20 %); (1, 1) = off.
        joint_velocity_limits: per-joint speed limits, rad/s, (7,) (None: ``max_joint_velocity``
            on every joint): what the effort limiter holds and the safety monitor watches.
            Nothing clamps a joint's speed to them (a real arm in torque mode has no
            governor); PyBullet's own cap stays ``max_joint_velocity``. The LBR iiwa 14
            R820's axis limits are :data:`IIWA14_R820_VELOCITY_LIMITS`.
        joint_torque_limits: per-joint torque limits, N·m, (7,): the torque the motors
            apply on joint i (command, gravity compensation included) is clipped to
            ±min(max_torque, limit_i) (None: ±max_torque on every joint). The R820's:
            :data:`IIWA14_R820_TORQUE_LIMITS`.
        ee_speed_limit: the controller's Cartesian speed limit, m/s (None: none): with the
            effort limiter on, above it a Cartesian damping force −``ee_speed_gain`` ·
            (‖v‖ − limit) v̂ acts through Jᵀ (a torque); the safety monitor watches it.
        effort_limiter: ros2_control's soft joint limits on every command
            (:func:`iiwa_rl_sim.actuation.effort_bounds`): no torque that drives a joint
            further past its speed limit or soft position limit, ``velocity_gains`` bringing
            it back. Off: the command is only clipped (the paper).
        k_position: the limiter's position gain, 1/s (ros2_control ``k_position``).
        k_velocity: the limiter's velocity gains, N·m·s/rad, (7,) (ros2_control
            ``k_velocity``; None: :data:`DEFAULT_K_VELOCITY`); also the brake after a stop.
        soft_limit_margin: the soft position limits lie this far inside the URDF's, rad.
        ee_speed_gain: k_c of the Cartesian speed term, N·s/m.
        safety_monitor: watch joint speeds, the EE speed (with ``ee_speed_limit``) and the
            joints' position limits; a violation beyond ``safety_tolerance`` is a safety
            stop: the episode fails, the arm is braked, commands are ignored until reset.
        safety_tolerance: the monitor trips at limit × (1 + tolerance).
        soft_velocity_factor: the limiter's speed bounds (joint and Cartesian) are this factor
            of the limits the safety monitor watches (1: the same; ros2_control's
            ``max_velocity`` set below the drive's, so coupling and delay overshoot into the
            margin, not into a stop).
        model_limiter_horizon: h, s — with the effort limiter, first hold the command's
            acceleration through the arm model (:func:`iiwa_rl_sim.actuation.model_limited`:
            no joint's speed may leave its soft bounds within h, the joints' coupling through
            the model's mass matrix included), then the per-joint limits; 0 = per joint only
            (ros2_control's limiter).
        controller_knows_load: the controller's model of the arm — its gravity compensation
            and the mass matrix of its damping and model-based limiter — uses the arm's actual
            link masses and inertias (the drawn or fixed mass scale), as a KUKA controller with
            its load data configured; off: the URDF's nominal masses whatever the arm carries
            (an undeclared load).
        damping_rate: ζ, 1/s — the controller's damping through its model of the arm:
            −M̂(q) ζ q̇ (M̂ the model's mass matrix: nominal, or the loaded arm's with
            ``controller_knows_load``) added to every physics step's command
            before the limiter, so every mode of the arm decays at the rate ζ whatever its
            inertia (explicit per-joint damping ``controller_damping`` is unstable at 240 Hz
            where two joint axes align and the mode between them is light; this stays stable
            for ζ·dt < 2, and with the real masses off the model by ×m, for ζ·dt·m < 2). 0 = off.
        controller_damping: the controller's joint damping D, N·m·s/rad, (7,) (None: off):
            −D·q̇ from the measured speeds is added to every physics step's command, before
            the limiter — the real arm's torque mode, whose commanded torque overlays a
            joint impedance controller with stiffness 0 and this damping. Physics-side
            damping (PyBullet's, ``joint_damping``) is the arm's own, this the controller's.
        latency_range: control latency, s, drawn at every policy step, (low, high): the
            new command takes effect ``latency`` after the step starts, the previous
            one is held until then (within a physics step, the torque is the
            time-weighted mix of the two) (future work: U[0, 3 ms]); (0, 0) = off.

    A range with low == high is applied as that value and draws nothing, so a config
    that leaves the new ranges at their defaults consumes the same random numbers as
    before they existed.
    """

    physics_hz: float = 240.0
    policy_hz: float = 60.0
    max_torque: float = 300.0
    joint_damping: float = 0.1
    max_joint_velocity: float = 10.0
    joint_limit_force: float | None = None
    joint_friction: float = 0.0
    home_pose: tuple[float, ...] = HOME_POSE_DEFAULT
    gravity: float = -9.81
    load_floor: bool = True
    randomize: bool = True
    mass_scale_range: tuple[float, float] = (0.9, 1.1)
    mass_scale_per_link: bool = False
    lateral_friction_range: tuple[float, float] = (0.5, 1.2)
    gravity_compensation: bool = False
    damping_scale_range: tuple[float, float] = (1.0, 1.0)
    actuator_gain_range: tuple[float, float] = (1.0, 1.0)
    latency_range: tuple[float, float] = (0.0, 0.0)
    joint_velocity_limits: tuple[float, ...] | None = None
    joint_torque_limits: tuple[float, ...] | None = None
    ee_speed_limit: float | None = None
    effort_limiter: bool = False
    k_position: float = 10.0
    k_velocity: tuple[float, ...] | None = None
    soft_limit_margin: float = 0.1
    ee_speed_gain: float = 200.0
    safety_monitor: bool = False
    safety_tolerance: float = 0.1
    soft_velocity_factor: float = 1.0
    damping_rate: float = 0.0
    model_limiter_horizon: float = 0.0
    controller_damping: tuple[float, ...] | None = None
    controller_knows_load: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "home_pose", tuple(float(x) for x in self.home_pose))
        for name in ("joint_velocity_limits", "joint_torque_limits", "k_velocity", "controller_damping"):
            v = getattr(self, name)
            if v is not None:
                v = tuple(float(x) for x in v)
                low = 0.0 if name == "controller_damping" else None
                _check(len(v) == NUM_JOINTS and all(math.isfinite(x) and (x >= 0 if low is not None else x > 0)
                                                     for x in v),
                       f"{name} must be 7 finite values {'>= 0' if low is not None else '> 0'} (or null), got {v}")
                object.__setattr__(self, name, v)
        for name in ("damping_scale_range", "actuator_gain_range", "latency_range"):
            object.__setattr__(self, name, tuple(float(x) for x in getattr(self, name)))
        object.__setattr__(self, "mass_scale_range", tuple(float(x) for x in self.mass_scale_range))
        object.__setattr__(
            self, "lateral_friction_range", tuple(float(x) for x in self.lateral_friction_range)
        )
        _check(self.physics_hz > 0 and self.policy_hz > 0, "physics_hz and policy_hz must be > 0 Hz")
        ratio = self.physics_hz / self.policy_hz
        _check(
            abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1,
            f"physics_hz / policy_hz must be a whole number of substeps, got {ratio:g}",
        )
        _check(self.max_torque > 0, f"max_torque must be > 0 N·m, got {self.max_torque}")
        _check(self.joint_damping >= 0, f"joint_damping must be >= 0, got {self.joint_damping}")
        _check(
            self.max_joint_velocity > 0,
            f"max_joint_velocity must be > 0 rad/s, got {self.max_joint_velocity}",
        )
        _check(
            self.joint_limit_force is None or self.joint_limit_force > 0,
            f"joint_limit_force must be > 0 N·m or null, got {self.joint_limit_force}",
        )
        _check(
            self.ee_speed_limit is None or (math.isfinite(self.ee_speed_limit) and self.ee_speed_limit > 0),
            f"ee_speed_limit must be a finite speed > 0 m/s or null, got {self.ee_speed_limit}",
        )
        _check(self.joint_friction >= 0, f"joint_friction must be >= 0 N·m, got {self.joint_friction}")
        for name, unit in (("k_position", "1/s"), ("soft_limit_margin", "rad"), ("ee_speed_gain", "N·s/m"),
                           ("safety_tolerance", ""), ("soft_velocity_factor", ""), ("damping_rate", "1/s"), ("model_limiter_horizon", "s")):
            v = getattr(self, name)
            _check(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0,
                   f"{name} must be a finite number >= 0 {unit}, got {v!r}".replace("  ", " "))
            object.__setattr__(self, name, float(v))
        _check(0 < self.soft_velocity_factor <= 1,
               f"soft_velocity_factor must be in (0, 1], got {self.soft_velocity_factor!r}")
        _check(
            len(self.home_pose) == NUM_JOINTS and all(math.isfinite(x) for x in self.home_pose),
            f"home_pose must be 7 finite angles in rad, got {self.home_pose}",
        )
        for name in ("mass_scale_range", "lateral_friction_range", "actuator_gain_range"):
            lo_hi = getattr(self, name)
            _check(
                len(lo_hi) == 2 and all(math.isfinite(x) for x in lo_hi) and 0 < lo_hi[0] <= lo_hi[1],
                f"{name} must be (low, high) with 0 < low <= high, got {lo_hi}",
            )
        for name in ("damping_scale_range", "latency_range"):
            lo_hi = getattr(self, name)
            _check(
                len(lo_hi) == 2 and all(math.isfinite(x) for x in lo_hi) and 0 <= lo_hi[0] <= lo_hi[1],
                f"{name} must be (low, high) with 0 <= low <= high, got {lo_hi}",
            )
        # Derived once: the physics substeps read it hundreds of times a second.
        limit = self.max_torque if self.joint_torque_limits is None else \
            np.minimum(np.array(self.joint_torque_limits), self.max_torque)
        if isinstance(limit, np.ndarray):
            limit.setflags(write=False)
        object.__setattr__(self, "_torque_limit", limit)

    @property
    def torque_limit(self) -> float | np.ndarray:
        """The clip of every applied torque, N·m: ``max_torque`` (a float), or with
        ``joint_torque_limits`` the per-joint ``min(max_torque, limit_i)``, (7,)."""
        return self._torque_limit

    @property
    def velocity_limits(self) -> tuple[float, ...]:
        """Each joint's speed cap, rad/s, (7,)."""
        return self.joint_velocity_limits or (self.max_joint_velocity,) * NUM_JOINTS

    @property
    def velocity_gains(self) -> tuple[float, ...]:
        """The limiter's (and the brake's) k_velocity per joint, N·m·s/rad, (7,)."""
        return self.k_velocity or DEFAULT_K_VELOCITY

    @property
    def substeps(self) -> int:
        """Physics steps per policy step (240 / 60 = 4)."""
        return int(round(self.physics_hz / self.policy_hz))

    @property
    def dt(self) -> float:
        """Physics time step, s."""
        return 1.0 / self.physics_hz

    @classmethod
    def paper(cls) -> "SimConfig":
        """The paper's setting where it says one, PyBullet's/URDF's where it is silent.

        URDF damping 0.5, PyBullet's 100 rad/s default speed cap, upright start.
        """
        return cls(joint_damping=0.5, max_joint_velocity=100.0, home_pose=HOME_POSE_UPRIGHT)

    def replace(self, **changes: Any) -> "SimConfig":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "SimConfig":
        return cls(**_known(cls, data))

    @classmethod
    def coerce(cls, value: "SimConfig | Mapping[str, Any] | None") -> "SimConfig":
        """``value`` as a SimConfig: itself, built from a dict, or the defaults for None."""
        if value is None:
            return cls()
        return cls.from_dict(value) if isinstance(value, Mapping) else value


@dataclass(frozen=True)
class TaskConfig:
    """Settings of the reaching task.

    Attributes:
        goal_center: g_c, m, shape (3,).
        stage_half_extents: R_1..R_3, m, each shape (3,).
        distance_threshold: success radius δ, m (paper: 0.05).
        min_start_distance: a goal closer than this to the EE at home is re-drawn, m
            (so no episode starts already solved); 0 disables the check.
        max_episode_steps: truncation, policy steps (paper: 500).
        velocity_scale: joint velocities are multiplied by this in the observation
            (paper: 1.0, raw rad/s).
        action_rate_penalty: λ of the torque-rate penalty −λ‖a_t − a_{t−1}‖²/7 added to
            every step's reward (paper's future work; 0 = off). Goal-independent, so HER
            carries it unchanged through relabelling.
        joint_velocity_penalty: μ of −μ‖q̇ · velocity_scale‖²/7 per step (0 = off).
        goal_speed_ref: v_ref, m/s — arrival shaping: a step that ends within δ earns
            −min(1, (v / v_ref)²) instead of 0, v = ‖Δx_EE‖ · policy_hz the EE's speed over
            the step, so passing through the ball fast earns what missing it does and
            arriving slowly and staying still earns ~0 (0 = off: the paper's 0 inside δ).
            Goal-dependent: HER recomputes it for a relabelled goal from the stored
            achieved goals before and after the step.
        goal_speed_cap: the most a step within δ can cost, −min(cap, (v / v_ref)²) (1: a fast
            step inside is worth a miss, so only the final stillness pays — braking inside
            the ball costs what braking before it does; > 1: a fast step inside costs more
            than one outside, so slowing *before* entering pays).
        goal_distance_ref: d_ref, m — precision shaping inside the ball: a step that ends
            within δ at distance d costs (d / d_ref)² more, inside the same cap, so the step
            cost inside is −min(cap, (v / v_ref)² + (d / d_ref)²) (0 = off). Goal-dependent
            like ``goal_speed_ref``: HER recomputes it for a relabelled goal.
        goal_distance_power: p of that term, (d / d_ref)^p (2: the quadratic bowl; 1: a
            cone, whose pull toward the goal does not fade near it).
        prev_action_in_obs: append a_{t−1} (7) to ``observation`` (needed for the
            action-rate penalty to be Markov).
        torque_scale: N·m per unit action, one per joint (7), or None: ``max_torque`` on
            every joint (the paper: τ = 300 N·m · a). The torque is clipped to
            ±max_torque either way. Lets the action resolution follow each joint's inertia
            (see docs/FIDELITY.md, "Action scale").
        success_dwell_steps: N — an episode succeeds once the EE has stayed within δ for
            N consecutive policy steps (1 = the paper: the first touch). The step reward
            stays 0 / −1 by distance; with termination on success the episode ends on
            the step the dwell completes.
        obs_noise_std: zero-mean Gaussian noise added to the observed joint angles (rad)
            and joint velocities (rad/s, before ``velocity_scale``), (σ_q, σ_q̇) (the
            paper's future work: (0.01, 0.05)); the EE position, goals, reward and
            success stay exact. (0, 0) = off.
        obs_history: H — append the H previous steps' joint angles, scaled joint
            velocities and (with ``prev_action_in_obs``) previous actions to
            ``observation`` (the paper's history-conditioned extension: a policy can then
            tell an action delay or a payload from its own recent effect); 0 = off.
        action_delay_range: the action applied at step t is a_{t−d} (zero before the
            episode's d-th step), d policy steps drawn per episode from the whole
            numbers in [low, high]; (0, 0) = off.
        safety_stop_penalty: P ≥ 0 — the step on which the safety monitor stops the arm
            (the episode ends there, a failure) earns −P more (goal-independent: HER keeps
            it, and the stop stays terminal for every relabelled goal). Without it an
            early stop *saves* the −1 of every step it cuts off; −1/(1 − γ) (= 100 at
            γ 0.99) prices it as never reaching. 0 = off.
        limiter_penalty: κ ≥ 0 — each step earns −κ × the share of its joint-physics-steps
            on which the effort limiter bounded the commanded torque (goal-independent: HER
            keeps it): the policy is asked to stay inside the limits itself, the limiter
            being a safety net, not the controller. 0 = off.
    """

    goal_center: tuple[float, float, float] = GOAL_CENTER
    stage_half_extents: tuple[tuple[float, float, float], ...] = STAGE_HALF_EXTENTS
    distance_threshold: float = 0.05
    min_start_distance: float = 0.05
    max_episode_steps: int = 500
    velocity_scale: float = 0.1
    action_rate_penalty: float = 0.0
    joint_velocity_penalty: float = 0.0
    goal_speed_ref: float = 0.0
    goal_speed_cap: float = 1.0
    goal_distance_ref: float = 0.0
    goal_distance_power: float = 2.0
    prev_action_in_obs: bool = False
    success_dwell_steps: int = 1
    torque_scale: tuple[float, ...] | None = None
    obs_noise_std: tuple[float, float] = (0.0, 0.0)
    action_delay_range: tuple[int, int] = (0, 0)
    obs_history: int = 0
    safety_stop_penalty: float = 0.0
    limiter_penalty: float = 0.0

    def __post_init__(self) -> None:
        _check(isinstance(self.obs_history, (int, np.integer)) and not isinstance(self.obs_history, bool)
               and 0 <= self.obs_history <= 16,
               f"obs_history must be a whole number of steps in [0, 16], got {self.obs_history!r}")
        noise = tuple(float(x) for x in self.obs_noise_std)
        _check(len(noise) == 2 and all(math.isfinite(x) and x >= 0 for x in noise),
               f"obs_noise_std must be (σ rad, σ rad/s), each finite and >= 0, got {self.obs_noise_std}")
        object.__setattr__(self, "obs_noise_std", noise)
        delay = tuple(self.action_delay_range)
        _check(len(delay) == 2 and all(isinstance(x, (int, np.integer)) and not isinstance(x, bool) for x in delay)
               and 0 <= delay[0] <= delay[1] <= 50,
               f"action_delay_range must be (low, high) whole policy steps, 0 <= low <= high <= 50, got {self.action_delay_range}")
        object.__setattr__(self, "action_delay_range", tuple(int(x) for x in delay))
        if self.torque_scale is not None:
            object.__setattr__(self, "torque_scale", tuple(float(x) for x in self.torque_scale))
            _check(
                len(self.torque_scale) == NUM_JOINTS and all(math.isfinite(x) and x > 0 for x in self.torque_scale),
                f"torque_scale must be 7 values > 0 N·m (or null), got {self.torque_scale}",
            )
        object.__setattr__(self, "goal_center", tuple(float(x) for x in self.goal_center))
        object.__setattr__(
            self,
            "stage_half_extents",
            tuple(tuple(float(x) for x in r) for r in self.stage_half_extents),
        )
        _check(len(self.goal_center) == 3, f"goal_center must have 3 values in m, got {self.goal_center}")
        _check(
            len(self.stage_half_extents) >= 1
            and all(len(r) == 3 and min(r) >= 0 for r in self.stage_half_extents),
            "stage_half_extents must be a list of (x, y, z) half-extents >= 0 m",
        )
        _check(self.distance_threshold > 0, "distance_threshold must be > 0 m")
        _check(self.min_start_distance >= 0, "min_start_distance must be >= 0 m")
        _check(int(self.max_episode_steps) >= 1, "max_episode_steps must be >= 1")
        _check(self.velocity_scale > 0, "velocity_scale must be > 0")
        _check(self.action_rate_penalty >= 0, "action_rate_penalty must be >= 0")
        _check(self.joint_velocity_penalty >= 0, "joint_velocity_penalty must be >= 0")
        _check_cost("safety_stop_penalty", self.safety_stop_penalty)
        _check_cost("limiter_penalty", self.limiter_penalty)
        _check(math.isfinite(self.goal_speed_ref) and self.goal_speed_ref >= 0,
               f"goal_speed_ref must be a finite speed >= 0 m/s (0: off), got {self.goal_speed_ref!r}")
        _check(math.isfinite(self.goal_distance_ref) and self.goal_distance_ref >= 0,
               f"goal_distance_ref must be a finite distance >= 0 m (0: off), got {self.goal_distance_ref!r}")
        _check(_finite_number(self.goal_distance_power) and 0.5 <= self.goal_distance_power <= 4,
               f"goal_distance_power must be a number in [0.5, 4], got {self.goal_distance_power!r}")
        _check(math.isfinite(self.goal_speed_cap) and self.goal_speed_cap > 0,
               f"goal_speed_cap must be a finite cost > 0 per step, got {self.goal_speed_cap!r}")
        _check(
            isinstance(self.success_dwell_steps, (int, np.integer))
            and not isinstance(self.success_dwell_steps, bool)
            and 1 <= self.success_dwell_steps <= self.max_episode_steps,
            f"success_dwell_steps must be a whole number in [1, max_episode_steps], got {self.success_dwell_steps!r}",
        )

    @property
    def num_stages(self) -> int:
        return len(self.stage_half_extents)

    @property
    def shapes_in_goal(self) -> bool:
        """Whether a step within δ costs anything (``goal_speed_ref`` or ``goal_distance_ref``)."""
        return bool(self.goal_speed_ref or self.goal_distance_ref)

    @classmethod
    def paper(cls) -> "TaskConfig":
        """Raw joint velocities in the observation, no start-distance check."""
        return cls(velocity_scale=1.0, min_start_distance=0.0)

    def replace(self, **changes: Any) -> "TaskConfig":
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "TaskConfig":
        return cls(**_known(cls, data))

    @classmethod
    def coerce(cls, value: "TaskConfig | Mapping[str, Any] | None") -> "TaskConfig":
        """``value`` as a TaskConfig: itself, built from a dict, or the defaults for None."""
        if value is None:
            return cls()
        return cls.from_dict(value) if isinstance(value, Mapping) else value


#: The LBR iiwa 14 R820's axis speed limits, rad/s (85, 85, 100, 75, 130, 135, 135 °/s;
#: KUKA's LBR iiwa specification): the arm PyBullet's ``kuka_iiwa/model.urdf`` has the
#: geometry of (docs/FIDELITY.md, "Joint limits").
IIWA14_R820_VELOCITY_LIMITS = (1.48, 1.48, 1.75, 1.31, 2.27, 2.36, 2.36)
#: The LBR iiwa 14 R820's maximum axis torques, N·m.
IIWA14_R820_TORQUE_LIMITS = (320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0)

#: The effort limiter's default k_velocity, N·m·s/rad: 120 × the smallest effective joint
#: inertia 1/(M⁻¹)_ii over Stage-3 reaching poses (nominal masses: 0.193, 1.315, 0.089, 0.235,
#: 0.0141, 0.0099, 0.0006 kg·m²), so k_v·dt / I stays ≤ 1 down to half the link masses at
#: 240 Hz: the limiter brakes a joint back to its limit in about one physics step without
#: ringing (docs/FIDELITY.md, "Limits as torque").
DEFAULT_K_VELOCITY = (23.0, 158.0, 10.6, 28.0, 1.7, 1.2, 0.072)

#: TaskConfig fields that have ROS parameters of the same name on some node.
TASK_PARAM_FIELDS = ("goal_center", "stage_half_extents", "distance_threshold", "min_start_distance",
                     "max_episode_steps")
#: TaskConfig fields that are the robot's, not the task's: the sim node draws them (lock-step)
#: as the in-process env does — the action delay per episode, the encoders' noise per step.
ROBOT_TASK_FIELDS = ("action_delay_range", "obs_noise_std")


def params_from_task_config(task: TaskConfig, names: Sequence[str] = TASK_PARAM_FIELDS) -> dict[str, Any]:
    """ROS parameter values of ``task``'s fields ``names``: floats, ints, flat float lists
    (``stage_half_extents`` flattened to 3 values per stage) — the inverse of
    :func:`task_config_from_params`."""
    out: dict[str, Any] = {}
    for name in names:
        if name not in TASK_PARAM_FIELDS + ROBOT_TASK_FIELDS:
            raise KeyError(f"TaskConfig.{name} has no ROS parameter")
        v = getattr(task, name)
        if name == "stage_half_extents":
            out[name] = [float(x) for r in v for x in r]
        elif isinstance(v, tuple):
            out[name] = [float(x) for x in v]
        else:
            out[name] = int(v) if name == "max_episode_steps" else float(v)
    return out


def task_config_from_params(params: Mapping[str, Any], base: TaskConfig | None = None) -> TaskConfig:
    """A validated TaskConfig from ROS parameter values (any subset of
    :data:`TASK_PARAM_FIELDS`; the rest from ``base``, default ``TaskConfig()``); raises
    :class:`ConfigError` naming the parameter."""
    changes: dict[str, Any] = {}
    for name in TASK_PARAM_FIELDS + ROBOT_TASK_FIELDS:
        if name not in params:
            continue
        v = params[name]
        if name == "stage_half_extents":
            flat = [float(x) for x in v]
            if len(flat) == 0 or len(flat) % 3:
                raise ConfigError(f"stage_half_extents must hold 3 values (m) per stage, got {len(flat)}")
            v = tuple(tuple(flat[i : i + 3]) for i in range(0, len(flat), 3))
        elif name in ("goal_center", "obs_noise_std"):
            v = tuple(float(x) for x in v)
        elif name == "action_delay_range":  # whole policy steps, carried as doubles
            v = tuple(int(x) if float(x) == int(x) else float(x) for x in v)
        changes[name] = v
    try:
        return dataclasses.replace(base or TaskConfig(), **changes)
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc)) from exc


def _known(cls: type, data: Mapping[str, Any]) -> dict[str, Any]:
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{cls.__name__}: unknown setting(s) {unknown}; valid: {sorted(names)}")
    return dict(data)


def as_vector(values: Any, size: int, name: str) -> np.ndarray:
    """Return ``values`` as a finite float64 array of shape ``(size,)`` or raise ValueError."""
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


__all__ = [
    "ConfigError",
    "DEFAULT_K_VELOCITY",
    "GOAL_CENTER",
    "HOME_POSE_DEFAULT",
    "HOME_POSE_UPRIGHT",
    "IIWA14_R820_TORQUE_LIMITS",
    "IIWA14_R820_VELOCITY_LIMITS",
    "JOINT_NAMES",
    "NUM_JOINTS",
    "STAGE_HALF_EXTENTS",
    "SimConfig",
    "ROBOT_TASK_FIELDS",
    "TASK_PARAM_FIELDS",
    "TaskConfig",
    "as_vector",
    "params_from_task_config",
    "task_config_from_params",
]
