"""The KUKA LBR iiwa in PyBullet under joint torque control — the one simulator class.

The training env, the ROS sim node and every tool use this class, so the PyBullet traps
of docs/FIDELITY.md are handled once, here:

* each instance owns its own PyBullet client (DIRECT unless ``gui=True``); no call ever
  goes to the global default connection;
* the URDF's velocity motors are disabled (VELOCITY_CONTROL with force 0) before torque
  control — otherwise they hold every joint;
* a PyBullet torque lasts one physics step only, so every physics step asks the
  :class:`~iiwa_rl_sim.actuation.Actuator` for the torque to apply (the one chain from a
  command to the motors: delay, latency, limits as torque, gain, gravity compensation,
  clip) and applies exactly that;
* the arm's state is written only in :meth:`IiwaSimulator.reset` (and the rebuild that
  calls it): nothing after it clamps a speed or an angle — the
  :class:`~iiwa_rl_sim.actuation.SafetyMonitor` watches the true state and a violation is
  a safety stop;
* damping, PyBullet's speed cap, joint-limit force and joint friction are set from
  :class:`~iiwa_rl_sim.config.SimConfig`, never left to the URDF by accident.

Units: rad, rad/s, N·m, m, s.
"""

from __future__ import annotations

import contextlib
import os
import sys
from dataclasses import dataclass, field

import numpy as np


@contextlib.contextmanager
def _quiet_c_output():
    """Silence what PyBullet's C code prints on import and connect ("pybullet build
    time", "argv[0]=") so CLI output and one-line errors stay clean."""
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no usable fds (embedded interpreter): print as usual
        yield
        return
    for stream in (sys.stdout, sys.stderr):  # what Python holds must not land in /dev/null
        if stream is not None:
            stream.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


with _quiet_c_output():
    import pybullet as p
import pybullet_data  # noqa: E402

from iiwa_rl_sim.actuation import Actuator, SafetyMonitor, SafetyStop, scale_action
from iiwa_rl_sim.config import JOINT_NAMES, NUM_JOINTS, SimConfig, as_vector

URDF_PATH = "kuka_iiwa/model.urdf"
EE_LINK_INDEX = 6  # lbr_iiwa_link_7; its frame origin is the end-effector point


@dataclass(frozen=True)
class DynamicsSample:
    """The physical parameters in force since the last reset.

    Attributes:
        mass_scale: per-link mass (and inertia) scale, shape (7,).
        lateral_friction: contact friction coefficient of the arm's links.
        damping_scale: per-joint factor on ``config.joint_damping``, shape (7,).
        actuator_gain: per-joint gain on the commanded torque, shape (7,).
    """

    mass_scale: np.ndarray
    lateral_friction: float
    damping_scale: np.ndarray = field(default_factory=lambda: np.ones(NUM_JOINTS))
    actuator_gain: np.ndarray = field(default_factory=lambda: np.ones(NUM_JOINTS))


def draw_range(rng: np.random.Generator | None, lo_hi: tuple[float, float], size: int | None = None):
    """U[low, high] from ``rng``; a degenerate range (low == high) or ``rng=None`` gives
    ``low`` and draws nothing (so adding a range at its default changes no stream)."""
    lo, hi = lo_hi
    if rng is None or lo == hi:
        return float(lo) if size is None else np.full(size, float(lo))
    return float(rng.uniform(lo, hi)) if size is None else rng.uniform(lo, hi, size=size)


def draw_dynamics(config: SimConfig, rng: np.random.Generator | None) -> DynamicsSample:
    """The domain-randomization draw of one reset.

    The one place the draws are made, in a fixed order (mass scale, friction, then the
    damping and gain ranges where they are not degenerate), so a process that mirrors a
    simulator's generator (the ROS env does, see :mod:`iiwa_rl_policy.training.ros_env`) consumes
    exactly the same random numbers. With ``rng=None`` or ``config.randomize`` off:
    nominal dynamics, nothing drawn, and the damping / gain ranges at their low end.
    """
    if rng is not None and config.randomize:
        lo, hi = config.mass_scale_range
        n = NUM_JOINTS if config.mass_scale_per_link else 1
        scale = np.broadcast_to(rng.uniform(lo, hi, size=n), (NUM_JOINTS,)).copy()
        friction = float(rng.uniform(*config.lateral_friction_range))
        damping = draw_range(rng, config.damping_scale_range, NUM_JOINTS)
        gain = draw_range(rng, config.actuator_gain_range, NUM_JOINTS)
        return DynamicsSample(scale, friction, damping, gain)
    return DynamicsSample(np.ones(NUM_JOINTS), 0.5, draw_range(None, config.damping_scale_range, NUM_JOINTS),
                          draw_range(None, config.actuator_gain_range, NUM_JOINTS))


class IiwaSimulator:
    """One KUKA iiwa, fixed base, torque-controlled, in its own PyBullet client.

    Args:
        config: physics settings; ``SimConfig()`` by default.
        gui: open PyBullet's GUI instead of a headless DIRECT client.
    """

    def __init__(self, config: SimConfig | None = None, gui: bool = False) -> None:
        self.config = config if config is not None else SimConfig()
        with _quiet_c_output():
            self._cid = p.connect(p.GUI if gui else p.DIRECT)
        if self._cid < 0:
            raise RuntimeError("could not connect to PyBullet")
        self._closed = False
        self.gui = gui
        cid = self._cid
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        self._build_world()
        info = [p.getJointInfo(self.robot_id, j, physicsClientId=cid) for j in self.joint_indices]
        names = tuple(i[1].decode() for i in info)
        if names != JOINT_NAMES:
            raise RuntimeError(f"unexpected joints in {URDF_PATH}: {names}")
        self.lower_limits = np.array([i[8] for i in info])
        self.upper_limits = np.array([i[9] for i in info])
        self.urdf_effort_limits = np.array([i[10] for i in info])
        self.urdf_velocity_limits = np.array([i[11] for i in info])
        self.urdf_damping = np.array([i[6] for i in info])
        dyn = [p.getDynamicsInfo(self.robot_id, j, physicsClientId=cid) for j in self.joint_indices]
        self.nominal_masses = np.array([d[0] for d in dyn])
        self.nominal_inertia = np.array([d[2] for d in dyn])
        self._home = np.asarray(self.config.home_pose, dtype=np.float64)
        self._torque = np.zeros(NUM_JOINTS)
        self.dynamics = DynamicsSample(np.ones(NUM_JOINTS), 0.5)
        self.physics_steps = 0
        #: joint-steps on which PyBullet's own speed cap (``max_joint_velocity``) held a joint:
        #: counted with the safety monitor on, where the limits must leave it idle (0)
        self.solver_cap_hits = 0
        self.actuator = Actuator(self.config, self.lower_limits, self.upper_limits)
        cfg = self.config
        self.monitor = SafetyMonitor(cfg.velocity_limits, self.lower_limits, self.upper_limits, cfg.ee_speed_limit,
                                     cfg.safety_tolerance) if cfg.safety_monitor else None
        self.safety_stop: SafetyStop | None = None  # the episode's first stop (None: none)
        self.safety_stops = 0  # since construction
        self._markers: list[tuple[int, list[float], float]] = []
        self._model_cid = -1
        self._model_scale = np.ones(NUM_JOINTS)  # the mass scale the controller's model holds
        self._gravity = None
        if cfg.gravity_compensation:
            self._connect_nominal_model()
            self._gravity = self.gravity_torque
        self._jacobian = self.ee_jacobian if cfg.effort_limiter and cfg.ee_speed_limit is not None else None
        self._mass_matrix = self.mass_matrix if cfg.damping_rate > 0 or (cfg.effort_limiter and cfg.model_limiter_horizon > 0) \
            else None
        self._reads_state = (cfg.gravity_compensation or cfg.effort_limiter or cfg.safety_monitor
                            or cfg.controller_damping is not None or cfg.damping_rate > 0)
        self.reset()

    def _connect_nominal_model(self) -> int:
        """A second, headless client holding the controller's model of the arm: the URDF's
        (nominal) masses, unaffected by the randomization — or, with
        ``config.controller_knows_load``, the arm's actual ones (:meth:`_sync_model_load`).
        The gravity compensation, the mass matrix and the forward kinematics compute with it
        (connected once, on first use)."""
        if self._model_cid >= 0:
            return self._model_cid
        with _quiet_c_output():
            cid = p.connect(p.DIRECT)
        if cid < 0:
            raise RuntimeError("could not connect to PyBullet (the nominal model)")
        p.setGravity(0.0, 0.0, self.config.gravity, physicsClientId=cid)
        self._model_robot = p.loadURDF(URDF_PATH, useFixedBase=True, physicsClientId=cid)
        self._model_cid = cid
        self._sync_model_load()
        return cid

    def _sync_model_load(self) -> None:
        """With ``config.controller_knows_load``, give the controller's model the arm's
        current link masses and inertias. PyBullet builds a body's inverse-dynamics tree
        from its masses at the first inverse-dynamics call and never again (measured: a later
        ``changeDynamics`` is not seen), so a changed load reloads the model's body and sets
        them before any call."""
        if not self.config.controller_knows_load or self._model_cid < 0:
            return
        scale = np.asarray(self.dynamics.mass_scale, dtype=np.float64)
        if np.array_equal(scale, self._model_scale):
            return
        cid = self._model_cid
        p.removeBody(self._model_robot, physicsClientId=cid)
        self._model_robot = p.loadURDF(URDF_PATH, useFixedBase=True, physicsClientId=cid)
        for j in range(NUM_JOINTS):
            p.changeDynamics(self._model_robot, j, **self._link_mass(j, scale), physicsClientId=cid)
        self._model_scale = scale.copy()

    def _link_mass(self, j: int, scale: np.ndarray) -> dict:
        """``changeDynamics`` arguments for link ``j`` at mass scale ``scale[j]``: its mass and
        inertia scaled together (a uniform change of density)."""
        return {"mass": float(self.nominal_masses[j] * scale[j]),
                "localInertiaDiagonal": (self.nominal_inertia[j] * scale[j]).tolist()}

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """Torque (N·m, (7,)) that holds the controller's model of the arm still at ``q``
        against gravity (the nominal arm; the loaded one with ``controller_knows_load``).

        Available with ``config.gravity_compensation`` on (the nominal model is loaded then).
        """
        self._connect_nominal_model()
        zeros = [0.0] * NUM_JOINTS
        tau = p.calculateInverseDynamics(
            self._model_robot, [float(x) for x in q], zeros, zeros, physicsClientId=self._model_cid
        )
        return np.asarray(tau, dtype=np.float64)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """The joint-space mass matrix at ``q`` (kg·m², (7, 7)) of the controller's model: the
        URDF masses, unaffected by the randomization (the actual ones with
        ``controller_knows_load``)."""
        self._connect_nominal_model()
        m = p.calculateMassMatrix(self._model_robot, [float(x) for x in q], physicsClientId=self._model_cid)
        return np.asarray(m, dtype=np.float64)

    # ------------------------------------------------------------------ setup
    def _build_world(self) -> None:
        """Load floor and robot into an empty world and configure the joints."""
        cid = self._cid
        p.setGravity(0.0, 0.0, self.config.gravity, physicsClientId=cid)
        p.setTimeStep(self.config.dt, physicsClientId=cid)
        self.floor_id = p.loadURDF("plane.urdf", physicsClientId=cid) if self.config.load_floor else -1
        self.robot_id = p.loadURDF(URDF_PATH, useFixedBase=True, physicsClientId=cid)
        self.joint_indices = list(range(NUM_JOINTS))
        self._configure_joints()

    def rebuild(self) -> None:
        """Empty the world and load it again.

        PyBullet keeps state that no reset of joint states clears (broad-phase pair
        cache, contact manifolds, warm-started constraint impulses), so after a few
        floor contacts the same commands no longer give the same motion. A rebuild
        makes the next episode depend on nothing before it; the env does it on every
        seeded reset.
        """
        p.resetSimulation(physicsClientId=self._cid)
        self._build_world()
        markers, self._markers = self._markers, []
        for _, pos, radius in markers:
            self.add_goal_marker(np.asarray(pos), radius)
        self.reset()

    def _configure_joints(self) -> None:
        cfg, cid, rid = self.config, self._cid, self.robot_id
        self._applied_damping = np.ones(NUM_JOINTS)  # the damping scale in force: nominal
        settings: list[dict] = [
            {"linearDamping": 0.0},
            {"angularDamping": 0.0},
            {"jointDamping": cfg.joint_damping},
        ]
        if cfg.joint_limit_force is not None:
            settings.append({"jointLimitForce": cfg.joint_limit_force})
        # PyBullet's maxJointVelocity is a solver-side clamp, one for the whole multibody (the
        # last call wins, measured): ``max_joint_velocity`` (the paper's 100 rad/s, the URDF's
        # 10 by default). Per-joint limits are not clamps: the effort limiter holds them with
        # torque and the safety monitor watches them (see iiwa_rl_sim.actuation).
        settings.append({"maxJointVelocity": float(cfg.max_joint_velocity)})
        for j in self.joint_indices:
            # CRUCIAL: one property per changeDynamics call. Passed together with
            # maxJointVelocity, jointDamping is silently ignored (measured, FIDELITY.md).
            for kwargs in settings:
                p.changeDynamics(rid, j, physicsClientId=cid, **kwargs)
        # CRUCIAL: the URDF's default velocity motors hold every joint. Disable them
        # (force 0) — or, with joint friction on, keep a zero-velocity motor whose
        # maximum force is the friction torque (Coulomb friction).
        p.setJointMotorControlArray(
            rid,
            self.joint_indices,
            p.VELOCITY_CONTROL,
            targetVelocities=[0.0] * NUM_JOINTS,
            forces=[cfg.joint_friction] * NUM_JOINTS,
            physicsClientId=cid,
        )

    # ------------------------------------------------------------------ control
    def reset(
        self,
        rng: np.random.Generator | None = None,
        q: np.ndarray | None = None,
        qd: np.ndarray | None = None,
    ) -> DynamicsSample:
        """Put the arm at ``q`` (default: home pose) at rest and draw new dynamics.

        Args:
            rng: source of the domain randomization; with ``None`` (or
                ``config.randomize`` off) the nominal dynamics are restored.
            q: joint angles, rad, shape (7,); the home pose if omitted.
            qd: joint velocities, rad/s, shape (7,); zero if omitted.

        Returns:
            The dynamics now in force.
        """
        q = self._home if q is None else as_vector(q, NUM_JOINTS, "q")
        qd = np.zeros(NUM_JOINTS) if qd is None else as_vector(qd, NUM_JOINTS, "qd")
        d = draw_dynamics(self.config, rng)
        self.set_dynamics(d.mass_scale, d.lateral_friction, d.damping_scale, d.actuator_gain)
        # the per-command latency draws come from the episode's generator (none: no draws)
        self.actuator.reset(0, rng if self.config.randomize else None)
        self.safety_stop = None
        # CRUCIAL: the only place the arm's state is written (test_actuation checks it)
        for j in self.joint_indices:
            p.resetJointState(
                self.robot_id, j, float(q[j]), float(qd[j]), physicsClientId=self._cid
            )
        self._torque = np.zeros(NUM_JOINTS)
        return self.dynamics

    def set_action_delay(self, delay: int) -> None:
        """Apply each command ``delay`` commands (policy steps) after it was sent, zero
        torque before (the episode's action delay; reset clears it)."""
        self.actuator.set_delay(delay)

    def set_dynamics(self, mass_scale: np.ndarray | float, lateral_friction: float,
                     damping_scale: np.ndarray | float = 1.0, actuator_gain: np.ndarray | float = 1.0) -> None:
        """Scale link masses (and inertias, as for a uniform change of density), set the
        contact friction of every link, scale each joint's damping (``config.joint_damping``
        × ``damping_scale``) and set each actuator's gain. Used by reset and the
        robustness tools."""
        scale = np.broadcast_to(np.asarray(mass_scale, dtype=np.float64), (NUM_JOINTS,)).copy()
        if np.any(scale <= 0) or not np.all(np.isfinite(scale)):
            raise ValueError(f"mass_scale must be finite and > 0, got {scale.tolist()}")
        if not np.isfinite(lateral_friction) or lateral_friction < 0:
            raise ValueError(f"lateral_friction must be finite and >= 0, got {lateral_friction}")
        damping = np.broadcast_to(np.asarray(damping_scale, dtype=np.float64), (NUM_JOINTS,)).copy()
        gain = np.broadcast_to(np.asarray(actuator_gain, dtype=np.float64), (NUM_JOINTS,)).copy()
        if np.any(damping < 0) or not np.all(np.isfinite(damping)):
            raise ValueError(f"damping_scale must be finite and >= 0, got {damping.tolist()}")
        if np.any(gain <= 0) or not np.all(np.isfinite(gain)):
            raise ValueError(f"actuator_gain must be finite and > 0, got {gain.tolist()}")
        if not np.array_equal(damping, self._applied_damping):  # (re)built worlds start nominal
            self._applied_damping = damping
            for j in self.joint_indices:  # one property per changeDynamics call (see _configure_joints)
                p.changeDynamics(self.robot_id, j, jointDamping=float(self.config.joint_damping * damping[j]),
                                 physicsClientId=self._cid)
        for j in self.joint_indices:
            p.changeDynamics(self.robot_id, j, **self._link_mass(j, scale), lateralFriction=float(lateral_friction),
                             physicsClientId=self._cid)
        p.changeDynamics(self.robot_id, -1, lateralFriction=float(lateral_friction), physicsClientId=self._cid)
        self.dynamics = DynamicsSample(scale, float(lateral_friction), damping, gain)
        self.actuator.set_gain(gain)
        self._sync_model_load()

    def command(self, torque: np.ndarray) -> None:
        """A new torque command (N·m, shape (7,), finite) for the controller: it acts from the
        next physics step on, through the actuation chain (delay, latency, limits, gain,
        gravity compensation, the clip), until the next command."""
        self.actuator.command(as_vector(torque, NUM_JOINTS, "torque"))

    def advance(self, physics_steps: int = 1) -> None:
        """Run ``physics_steps`` physics steps under the command in force."""
        for _ in range(physics_steps):
            self._step_physics()

    def substep(self, torque: np.ndarray) -> None:
        """Command ``torque`` (N·m, shape (7,)) and run one physics step."""
        self.command(torque)
        self._step_physics()

    def step(self, torque: np.ndarray) -> None:
        """Command ``torque`` (N·m, shape (7,)) for one policy step: ``config.substeps``
        physics steps, the torque computed anew on each."""
        self.command(torque)
        self.advance(self.config.substeps)

    def step_normalized(self, action: np.ndarray, torque_scale: np.ndarray | None = None) -> None:
        """One policy step of a normalized ``action`` (a checked finite (7,) array in
        [-1, 1]: the env core validates and clips it): the command
        :func:`~iiwa_rl_sim.actuation.scale_action` (the same arithmetic the ROS env and the
        policy node use, so all send the same torques bit for bit)."""
        self.actuator.command(scale_action(action, self.config.torque_limit, torque_scale))
        self.advance(self.config.substeps)

    def _step_physics(self) -> None:
        """One physics step: the actuator's torque from the state now, ``stepSimulation``,
        then the safety monitor on the state it left (a stop brakes the arm from the next
        step on). Nothing here writes the arm's state."""
        rid, cid = self.robot_id, self._cid
        q = qd = None
        if self._reads_state:
            q, qd = self.joint_state()
        tau = self.actuator.torque(q, qd, self._gravity, self._jacobian, self._mass_matrix)
        # CRUCIAL: a PyBullet torque lasts one stepSimulation only; it is set on every step.
        p.setJointMotorControlArray(rid, self.joint_indices, p.TORQUE_CONTROL, forces=tau.tolist(),
                                    physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)
        self._torque = tau
        self.physics_steps += 1
        if self.monitor is not None:
            self._watch()

    def _watch(self) -> None:
        q, qd = self.joint_state()
        self.solver_cap_hits += int(np.sum(np.abs(qd) >= self.config.max_joint_velocity * (1.0 - 1e-9)))
        if self.safety_stop is not None:
            return
        ee_speed = None
        if self.config.ee_speed_limit is not None:
            ee_speed = float(np.linalg.norm(self.ee_jacobian(q) @ qd))
        stop = self.monitor.check(q, qd, ee_speed, self.physics_steps)
        if stop is not None:
            self.safety_stop = stop
            self.safety_stops += 1
            self.actuator.stop()

    @property
    def limited_steps(self) -> int:
        """Joint-steps (since construction) on which the effort limiter bounded the torque."""
        return self.actuator.limited_steps

    def ee_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Linear Jacobian of the EE point (the origin of ``lbr_iiwa_link_7``) at angles ``q``,
        (3, 7): v_EE = J q̇. Computed from ``q`` alone (PyBullet's ``calculateJacobian``),
        reading and writing no joint state.

        CRUCIAL: ``localPosition`` is in the *link* frame, not around the centre of mass as
        PyBullet's guide says (measured: [0, 0, 0] gives :meth:`ee_velocity`; the link's
        CoM offset, 0.02 m, gives a velocity 3 % off)."""
        zeros = [0.0] * NUM_JOINTS
        lin, _ = p.calculateJacobian(self.robot_id, EE_LINK_INDEX, [0.0, 0.0, 0.0], [float(x) for x in q], zeros, zeros,
                                     physicsClientId=self._cid)
        return np.asarray(lin, dtype=np.float64)

    def ee_velocity(self) -> np.ndarray:
        """Linear velocity of the EE point (the origin of ``lbr_iiwa_link_7``), m/s, (3,):
        the link's centre-of-mass velocity plus ω × (origin − centre of mass)."""
        s = p.getLinkState(self.robot_id, EE_LINK_INDEX, computeLinkVelocity=True, computeForwardKinematics=True,
                           physicsClientId=self._cid)
        com, origin = np.array(s[0]), np.array(s[4])
        return np.array(s[6]) + np.cross(np.array(s[7]), origin - com)

    # ------------------------------------------------------------------ state
    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (rad) and velocities (rad/s), each shape (7,)."""
        states = p.getJointStates(self.robot_id, self.joint_indices, physicsClientId=self._cid)
        cols = list(zip(*states))
        return np.array(cols[0], dtype=np.float64), np.array(cols[1], dtype=np.float64)

    def ee_position(self) -> np.ndarray:
        """End-effector position (origin of ``lbr_iiwa_link_7``) in the base frame, m, (3,)."""
        state = p.getLinkState(
            self.robot_id, EE_LINK_INDEX, computeForwardKinematics=True, physicsClientId=self._cid
        )
        return np.array(state[4], dtype=np.float64)

    @property
    def applied_torque(self) -> np.ndarray:
        """The torque that acted on the last physics step, N·m, shape (7,): the actuator's
        output (limits, gain and gravity compensation included, clipped)."""
        return self._torque.copy()

    @property
    def sim_time(self) -> float:
        """Simulated time since construction, s."""
        return self.physics_steps * self.config.dt

    @property
    def home_pose(self) -> np.ndarray:
        return self._home.copy()

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """EE position (m, (3,)) at joint angles ``q``, from the nominal model (the simulated
        arm's state is neither read nor written)."""
        cid = self._connect_nominal_model()
        for j in self.joint_indices:
            p.resetJointState(self._model_robot, j, float(q[j]), 0.0, physicsClientId=cid)
        state = p.getLinkState(self._model_robot, EE_LINK_INDEX, computeForwardKinematics=True, physicsClientId=cid)
        return np.array(state[4], dtype=np.float64)

    def inverse_kinematics(self, target: np.ndarray, rest: np.ndarray | None = None) -> np.ndarray:
        """Joint angles (rad, (7,)) that put the EE at ``target`` (m), near ``rest``."""
        rest = self._home if rest is None else rest
        q = p.calculateInverseKinematics(
            self.robot_id,
            EE_LINK_INDEX,
            [float(x) for x in target],
            lowerLimits=self.lower_limits.tolist(),
            upperLimits=self.upper_limits.tolist(),
            jointRanges=(self.upper_limits - self.lower_limits).tolist(),
            restPoses=[float(x) for x in rest],
            maxNumIterations=200,
            residualThreshold=1e-6,
            physicsClientId=self._cid,
        )
        return np.array(q, dtype=np.float64)

    def camera_image(self, look_at: np.ndarray | None = None, width: int = 640, height: int = 480) -> np.ndarray:
        """RGB image (height, width, 3) uint8 from a fixed camera (TinyRenderer, headless)."""
        target = [0.4, 0.0, 0.4] if look_at is None else [float(x) for x in look_at]
        view = p.computeViewMatrixFromYawPitchRoll(target, 1.6, 45.0, -25.0, 0.0, 2, physicsClientId=self._cid)
        proj = p.computeProjectionMatrixFOV(60.0, width / height, 0.05, 10.0, physicsClientId=self._cid)
        _, _, rgba, _, _ = p.getCameraImage(
            width, height, view, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=self._cid
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()

    def add_goal_marker(self, position: np.ndarray, radius: float) -> int:
        """A visual-only sphere (no collision) at ``position``; returns its body id."""
        vis = p.createVisualShape(
            p.GEOM_SPHERE, radius=radius, rgbaColor=[0.1, 0.8, 0.1, 0.5], physicsClientId=self._cid
        )
        body = p.createMultiBody(
            baseMass=0, baseVisualShapeIndex=vis, basePosition=list(position), physicsClientId=self._cid
        )
        self._markers.append((body, [float(x) for x in position], radius))
        return body

    def move_body(self, body_id: int, position: np.ndarray) -> None:
        p.resetBasePositionAndOrientation(body_id, list(position), [0, 0, 0, 1], physicsClientId=self._cid)

    # ------------------------------------------------------------------ lifetime
    @property
    def client_id(self) -> int:
        return self._cid

    def close(self) -> None:
        """Disconnect the client; calling it again does nothing."""
        if not self._closed:
            self._closed = True
            for cid in (self._cid, getattr(self, "_model_cid", -1)):
                if cid < 0:
                    continue
                try:
                    p.disconnect(physicsClientId=cid)
                except p.error:  # already gone (e.g. GUI window closed)
                    pass

    def __enter__(self) -> "IiwaSimulator":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort at interpreter exit
        try:
            self.close()
        except Exception:
            pass
