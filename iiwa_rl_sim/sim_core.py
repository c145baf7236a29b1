"""The logic of the ROS sim node, without ROS: parameters, command safety, pacing, lock-step.

:mod:`iiwa_rl_sim.sim_node` only converts messages and owns timers; everything it decides
is decided here and unit-tested without rclpy (``test/test_sim_core.py``).

* :data:`SIM_NODE_PARAMS`: the node's parameter table (name, type, range, unit,
  read-only; see :mod:`iiwa_rl_sim.params`), used to declare and to check them.
* :func:`sim_config_from_params` / :func:`params_from_sim_config`: the node's ROS
  parameters <-> :class:`~iiwa_rl_sim.config.SimConfig` (one name per field).
* :class:`CommandGate`: validates effort commands (7 finite values, N·m), counts those over
  the torque limit (the actuator clips them, once), and replaces a command older than
  ``command_timeout`` by zero torque.
* :class:`LogThrottle`: at most one log line per period, counting the ones held back (far
  cheaper than rclpy's ``throttle_duration_sec``, which inspects the caller's frame and
  source file on every call, ~0.1-0.4 ms here).
* :class:`RealTimePacer`: how many 240 Hz physics steps are due at a given steady time,
  so a late timer tick catches up instead of slowing the simulation down.
* :class:`LockstepSim`: the lock-step protocol. Each command advances exactly one policy
  step; a reset takes an optional seed, stage and goal and draws domain randomization,
  the goal, the action delay, the control latency and the encoder noise from one generator
  in the order :class:`~iiwa_rl_sim.env.IiwaReachEnv` does, so a trainer driving the node sees the env's numbers bit for bit. Requests and
  replies are flat float64 vectors laid out as :data:`RESET_FIELDS` / :data:`STATE_FIELDS`.

Units: rad, rad/s, N·m, m, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from gymnasium.utils import seeding

from iiwa_rl_sim.actuation import SafetyStop
from iiwa_rl_sim.config import NUM_JOINTS, ConfigError, SimConfig
from iiwa_rl_sim.kinematics import home_ee_position
from iiwa_rl_sim.params import EXECUTOR, GOAL_PARAMS, HOME_POSE_PARAM, ROS_BUILTIN_PARAMS, SEED, ParamSpec
from iiwa_rl_sim.simulator import IiwaSimulator
from iiwa_rl_sim.task import ReachTask

# ---------------------------------------------------------------------- parameters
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
)

MODES = ("free_run", "lockstep")

#: The per-joint limits: a ROS double array of 7, all zeros for "none" (SimConfig's None).
PER_JOINT_LIMITS = ("joint_velocity_limits", "joint_torque_limits", "k_velocity")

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
    )
    assert tuple(s.name for s in physics) == SIM_PARAM_FIELDS
    return physics + (
        ParamSpec("mode", "str", "free_run", choices=MODES, doc="free_run (240 Hz timer) or lockstep"),
        ParamSpec("command_timeout", "float", 0.05, "(0, 10]", "s", read_only=False,
                  doc="a command older than this is replaced by zero torque"),
        ParamSpec("seed", **SEED, read_only=False, doc="free-run domain-randomization seed"),
        ParamSpec("max_catch_up", "int", 8, "[1, 1000]", "steps", doc="physics steps one late timer tick may catch up"),
        ParamSpec("frame_id", "str", "world", nonempty=True, doc="frame of /ee_position"),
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


# ---------------------------------------------------------------------- commands
class CommandError(ValueError):
    """An effort command that cannot be applied (the message says why)."""


def validate_command(values: Sequence[float], max_torque: float | np.ndarray) -> tuple[np.ndarray, bool]:
    """Check an effort command (the actuator clips it, once: :mod:`iiwa_rl_sim.actuation`).

    Args:
        values: the command, N·m; must be 7 finite numbers.
        max_torque: the torque limit, N·m: one for every joint, or (7,) per joint
            (``SimConfig.torque_limit``).

    Returns:
        The command (7,) float64, and whether it exceeds the limit (and will be clipped).

    Raises:
        CommandError: wrong length or a NaN/inf value (nothing reaches the physics).
    """
    tau = np.asarray(values, dtype=np.float64).reshape(-1)
    if tau.shape != (NUM_JOINTS,):
        raise CommandError(f"effort command must have {NUM_JOINTS} values (N·m), got {tau.size}")
    if not np.all(np.isfinite(tau)):
        raise CommandError(f"effort command must be finite, got {tau.tolist()}")
    return tau, bool(np.any(np.abs(tau) > max_torque))


class CommandGate:
    """The torque the free-running simulator applies, from the commands it was sent.

    * a valid command is held (the actuator clips it to ±``max_torque``);
    * an invalid one (wrong length, NaN/inf) is rejected: the previous command stays in
      force (and still ages);
    * a command older than ``timeout`` s is replaced by zero torque (the arm then falls
      under gravity, damped: a "limp" stop, the safe choice for a torque-controlled arm
      with no brakes in simulation).

    Times are steady-clock seconds given by the caller.
    """

    def __init__(self, max_torque: float | np.ndarray, timeout: float) -> None:
        self.max_torque = max_torque if isinstance(max_torque, np.ndarray) else float(max_torque)
        self.timeout = timeout
        self._tau = np.zeros(NUM_JOINTS)
        self._zero = np.zeros(NUM_JOINTS)  # one object: the caller can tell a new command by identity
        self._zero.setflags(write=False)
        self._stamp: float | None = None
        self.accepted = 0
        self.rejected = 0
        self.clipped = 0

    @property
    def timeout(self) -> float:
        return self._timeout

    @timeout.setter
    def timeout(self, value: float) -> None:
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"command_timeout must be > 0 s, got {value!r}")
        self._timeout = float(value)

    def submit(self, values: Sequence[float], now: float) -> bool:
        """Offer a command received at ``now``; returns True if it exceeds the torque limit.

        Raises CommandError if it is rejected (the caller logs it)."""
        try:
            tau, clipped = validate_command(values, self.max_torque)
        except CommandError:
            self.rejected += 1
            raise
        self._tau, self._stamp = tau, now
        self.accepted += 1
        self.clipped += clipped
        return clipped

    def torque(self, now: float) -> np.ndarray:
        """The torque to command at ``now``, N·m (7,): the last command, or zero if stale
        (the same array object until the command changes)."""
        if self.is_stale(now):
            return self._zero
        return self._tau

    def is_stale(self, now: float) -> bool:
        return self._stamp is None or now - self._stamp > self._timeout

    def age(self, now: float) -> float:
        """Seconds since the last valid command (inf if none)."""
        return math.inf if self._stamp is None else now - self._stamp

    def clear(self) -> None:
        """Forget the held command (after a reset)."""
        self._tau, self._stamp = np.zeros(NUM_JOINTS), None


class LogThrottle:
    """Lets one log line through per ``period`` s and counts the ones it held back.

    ``due(now)`` returns None while a line would be too soon (and counts it), else the
    number held back since the last line that went out (0 the first time)::

        if (held := throttle.due(time.monotonic())) is not None:
            log(f"command rejected ({held} more since the last report)")
    """

    def __init__(self, period: float = 1.0) -> None:
        if not period >= 0:
            raise ValueError(f"period must be >= 0 s, got {period!r}")
        self.period = float(period)
        self._last = -math.inf
        self._held = 0

    def due(self, now: float) -> int | None:
        if now - self._last < self.period:
            self._held += 1
            return None
        held, self._last, self._held = self._held, now, 0
        return held


# ---------------------------------------------------------------------- pacing
class RealTimePacer:
    """Physics steps due at a steady time, for a simulation that keeps up with the wall.

    The simulation owes ``floor((now - start) · rate)`` steps at ``now``. A late timer
    tick therefore does the missed steps at once (at most ``max_catch_up`` per tick);
    a lag beyond that is dropped (the simulation then runs behind the wall clock) and
    counted in :attr:`dropped`; :attr:`untaken` counts those since :meth:`take_dropped`
    last handed them out (for a throttled log line).
    """

    def __init__(self, rate: float, start: float, max_catch_up: int = 8) -> None:
        if not rate > 0:
            raise ValueError(f"rate must be > 0 Hz, got {rate}")
        if int(max_catch_up) < 1:
            raise ValueError(f"max_catch_up must be >= 1, got {max_catch_up}")
        self.rate = float(rate)
        self.max_catch_up = int(max_catch_up)
        self.restart(start)

    def restart(self, start: float) -> None:
        self._start = float(start)
        self._done = 0
        self.dropped = 0
        self.untaken = 0

    def due(self, now: float) -> int:
        """How many steps to do now (0..max_catch_up); they count as done."""
        owed = int(math.floor((now - self._start) * self.rate + 1e-9)) - self._done
        if owed <= 0:
            return 0
        if owed > self.max_catch_up:
            self.dropped += owed - self.max_catch_up
            self.untaken += owed - self.max_catch_up
            self._done += owed - self.max_catch_up
            owed = self.max_catch_up
        self._done += owed
        return owed

    def take_dropped(self) -> int:
        """Steps dropped since the last call (or the last :meth:`restart`)."""
        n, self.untaken = self.untaken, 0
        return n


# ---------------------------------------------------------------------- lock-step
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


class LockstepSim:
    """The simulator as a trainer drives it: nothing moves without a command.

    A reset does what :meth:`IiwaReachEnv.reset <iiwa_rl_sim.env.IiwaReachEnv.reset>`
    does, in the same order and from the same generator: a seed makes a fresh generator
    (Gymnasium's ``np_random(seed)``) and rebuilds the world; without a seed the
    generator continues (one is made from OS entropy if there is none yet); then the
    domain randomization is drawn, then the goal (unless one is given) with the same
    :class:`~iiwa_rl_sim.task.ReachTask`, then the action delay; each command draws its
    latency, each reply the encoder noise of its observed joint state. So for the same seeds, stages and actions the
    states equal the in-process env's bit for bit.

    Args:
        sim: the simulator (owned by the caller).
        task: goal sampling (goal centre, stage boxes, start-distance check).
    """

    def __init__(self, sim: IiwaSimulator, task: ReachTask) -> None:
        self.sim = sim
        self.task = task
        self.home_ee = home_ee_position(sim.config.home_pose)  # as IiwaReachEnv.__init__
        self.rng: np.random.Generator | None = None
        self.stage = 1
        self.goal = np.asarray(task.config.goal_center, dtype=np.float64)
        self.step_count = 0
        self.episode = 0
        self.episode_step = 0
        self.observed = sim.joint_state()

    def reset(self, request: ResetRequest | None = None) -> np.ndarray:
        """Reset; returns the state vector with STATUS_RESET. Raises ValueError for a
        stage outside the task's (nothing changes then)."""
        request = request or ResetRequest()
        stage = self.stage if request.stage is None else self.task.check_stage(request.stage)
        if request.seed is not None:
            self.rng, _ = seeding.np_random(request.seed)
            self.sim.rebuild()
        elif self.rng is None:
            self.rng, _ = seeding.np_random(None)
        self.sim.reset(self.rng)
        self.stage = stage
        if request.goal is not None:
            self.goal = np.asarray(request.goal, dtype=np.float64)
        else:
            self.goal = self.task.sample_goal(stage, self.rng, self.home_ee)
        lo, hi = self.task.config.action_delay_range  # as IiwaReachEnv._physics_reset, after the goal
        self.sim.set_action_delay(lo if lo == hi else int(self.rng.integers(lo, hi + 1)))
        self.episode += 1
        self.episode_step = 0
        self._observe()
        return self.state(STATUS_RESET)

    def _observe(self) -> None:
        """The encoders' reading of the state now (IiwaReachEnv._observation_noise's draws)."""
        q, qd = self.sim.joint_state()
        sq, sqd = self.task.config.obs_noise_std
        if sq:
            q = q + self.rng.normal(0.0, sq, NUM_JOINTS)
        if sqd:
            qd = qd + self.rng.normal(0.0, sqd, NUM_JOINTS)
        self.observed = (q, qd)

    def step(self, values: Sequence[float], on_substep: Callable[[], None] | None = None) -> np.ndarray:
        """One policy step with the command ``values`` (N·m); STATUS_REJECTED (and no
        motion) for an invalid command. ``on_substep`` is called after each physics step
        (the sim node publishes every 240 Hz sample there, as in free run); the physics is
        the same as one :meth:`IiwaSimulator.step` either way."""
        try:
            tau, _ = validate_command(values, self.sim.config.torque_limit)
        except CommandError:
            return self.state(STATUS_REJECTED)
        self.sim.command(tau)
        if on_substep is None:
            self.sim.advance(self.sim.config.substeps)
        else:
            for _ in range(self.sim.config.substeps):
                self.sim.advance(1)
                on_substep()
        self.step_count += 1
        self.episode_step += 1
        self._observe()
        return self.state(STATUS_STEPPED)

    def state(self, status: float) -> np.ndarray:
        """The state vector (:data:`STATE_FIELDS`, float64)."""
        sim = self.sim
        q, qd = sim.joint_state()
        ee = sim.ee_position()
        out = np.empty(STATE_SIZE)
        s = STATE_SLICES
        out[s["status"]] = status
        out[s["step"]] = self.step_count
        out[s["episode"]] = self.episode
        out[s["episode_step"]] = self.episode_step
        out[s["sim_time"]] = sim.sim_time
        out[s["lateral_friction"]] = sim.dynamics.lateral_friction
        out[s["mass_scale"]] = sim.dynamics.mass_scale
        out[s["position"]] = q
        out[s["velocity"]] = qd
        out[s["ee_position"]] = ee
        out[s["effort"]] = sim.applied_torque
        out[s["goal"]] = self.goal
        out[s["stage"]] = self.stage
        out[s["safety_stop"]] = encode_stop(sim.safety_stop)
        out[s["limited_steps"]] = sim.limited_steps
        out[s["observed_position"]], out[s["observed_velocity"]] = self.observed
        return out


def safety_status(sim: IiwaSimulator) -> tuple[bool, str, dict[str, str]]:
    """What ``/diagnostics`` says of the arm's safety: (stopped, message, key values) —
    the stop in force (or "ok"), the stops since the start, the joint-steps the effort limiter
    bounded and the joint-steps PyBullet's own speed cap held (0 where the limits work)."""
    stop = sim.safety_stop
    message = "ok" if stop is None else f"safety stop: {stop.describe()}; commands ignored until /sim/reset"
    values = {"safety_stops": str(sim.safety_stops), "limited_steps": str(sim.limited_steps),
              "solver_cap_hits": str(sim.solver_cap_hits), "physics_steps": str(sim.physics_steps),
              "monitor": "on" if sim.monitor is not None else "off",
              "effort_limiter": "on" if sim.config.effort_limiter else "off"}
    return stop is not None, message, values


def split_stamp(t: float) -> tuple[int, int]:
    """Seconds -> (sec, nanosec) for a ROS time stamp."""
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


__all__ = [
    "CommandError",
    "CommandGate",
    "LockstepSim",
    "LockstepState",
    "LogThrottle",
    "MODES",
    "RESET_FIELDS",
    "RealTimePacer",
    "ResetRequest",
    "SIM_PARAM_FIELDS",
    "STATE_FIELDS",
    "STATE_SIZE",
    "STATE_SLICES",
    "STATUS_REJECTED",
    "STATUS_RESET",
    "STATUS_STEPPED",
    "STOP_KINDS",
    "decode_stop",
    "encode_stop",
    "params_from_sim_config",
    "parse_reset_request",
    "safety_status",
    "sim_config_from_params",
    "split_stamp",
    "validate_command",
]
