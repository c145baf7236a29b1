"""What both transports of the reaching task share: the env core.

:class:`ReachEnvCore` is the Gymnasium side of ``IiwaReach`` without a transport: the
spaces, the stage, the validation of actions, reset options and seeds, the reward, the
episode judge (steps, dwell, success, shaping penalty) and ``info``. The in-process
:class:`~iiwa_rl_sim.env.IiwaReachEnv` (PyBullet in this process) and the ROS env
(``iiwa_rl_policy.training.ros_env.RosReachEnv``, a lock-step ``sim_node`` over DDS)
subclass it and differ only in how a reset and a step reach the physics, so they stay
bit-identical by construction (``test/test_ros_env.py`` checks it over 1,000 steps).

No simulator, no rclpy: the physics is behind :meth:`ReachEnvCore._physics_reset` and
:meth:`ReachEnvCore._physics_step`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from iiwa_rl_sim.config import NUM_JOINTS, SimConfig, TaskConfig
from iiwa_rl_sim.kinematics import home_ee_position
from iiwa_rl_sim.observation import ObservationBuilder
from iiwa_rl_sim.task import ReachTask, point_distance


def step_penalty(task_config: TaskConfig, action: np.ndarray, prev_action: np.ndarray, observation: np.ndarray) -> float:
    """Goal-independent shaping of one step (≤ 0): −λ‖a_t − a_{t−1}‖²/7 − μ‖q̇·scale‖²/7,
    with the scaled joint velocities taken from ``observation``."""
    penalty = 0.0
    if task_config.action_rate_penalty:
        da = action - prev_action
        penalty -= task_config.action_rate_penalty * float(da @ da) / NUM_JOINTS
    if task_config.joint_velocity_penalty:
        v = observation[NUM_JOINTS : 2 * NUM_JOINTS].astype(np.float64)
        penalty -= task_config.joint_velocity_penalty * float(v @ v) / NUM_JOINTS
    return penalty


def goal_speed_cost(task_config: TaskConfig, policy_hz: float, prev_achieved: np.ndarray, achieved: np.ndarray,
                    in_goal: np.ndarray, desired: np.ndarray | None = None) -> np.ndarray:
    """The cost of a step that ends within δ (≤ 0; 0 outside): −min(c, (v / v_ref)² + (d / d_ref)^p)
    with ``task_config.goal_speed_ref`` v_ref, ``goal_distance_ref`` d_ref, ``goal_distance_power`` p (each term off at
    0), ``goal_speed_cap`` c, v = ‖achieved − prev_achieved‖ · policy_hz the EE's speed over
    the step and d = ‖achieved − desired‖; vectorized over the leading axes, float32 like
    the sparse reward. The one definition the env's step reward and HER's relabelled
    reward share."""
    in_goal = np.asarray(in_goal, dtype=bool)
    if not task_config.shapes_in_goal:
        return np.zeros(in_goal.shape, dtype=np.float32)
    achieved = np.asarray(achieved, dtype=np.float64)
    cost = np.zeros(in_goal.shape, dtype=np.float64)
    if task_config.goal_speed_ref:
        step = achieved - np.asarray(prev_achieved, dtype=np.float64)
        v = np.sqrt(np.sum(step * step, axis=-1)) * float(policy_hz)
        cost = cost + (v / task_config.goal_speed_ref) ** 2
    if task_config.goal_distance_ref:
        if desired is None:
            raise ValueError("goal_distance_ref needs the desired goal")
        off = achieved - np.asarray(desired, dtype=np.float64)
        d = np.sqrt(np.sum(off * off, axis=-1))
        cost = cost + (d / task_config.goal_distance_ref) ** task_config.goal_distance_power
    cost = np.minimum(task_config.goal_speed_cap, cost)
    return -np.where(in_goal, cost, 0.0).astype(np.float32)


def judge_step(
    task_config: TaskConfig,
    obs: dict[str, np.ndarray],
    action: np.ndarray,
    prev_action: np.ndarray,
    elapsed: int,
    terminate_on_success: bool,
    stage: int,
    dwell: int = 0,
    penalty_scale: float = 1.0,
    prev_achieved: np.ndarray | None = None,
    policy_hz: float = 60.0,
) -> tuple[float, bool, bool, dict[str, Any]]:
    """(reward, terminated, truncated, info) of a policy step — the one definition that
    :class:`IiwaReachEnv` and the ROS env (``iiwa_rl_policy.training.ros_env``) share.

    Args:
        dwell: consecutive steps within δ before this one (the env's counter).
        penalty_scale: factor on the shaping penalty (a schedule may ramp it in).
        prev_achieved: the EE position before the step (for ``goal_speed_ref``; None: no
            arrival shaping on this step).
        policy_hz: the policy rate, for the EE speed of the arrival shaping.

    One distance, from the float32 goals HER will see, so reward, success and
    ``compute_reward`` can never disagree. ``info["in_goal"]`` is "within δ now" (what
    the reward follows), ``info["dwell"]`` the updated counter and ``info["is_success"]``
    the episode's success: ``dwell >= success_dwell_steps``."""
    distance = point_distance(obs["achieved_goal"], obs["desired_goal"])
    in_goal = distance <= task_config.distance_threshold
    dwell = dwell + 1 if in_goal else 0
    success = dwell >= task_config.success_dwell_steps
    penalty = penalty_scale * step_penalty(task_config, action, prev_action, obs["observation"])
    arrival = 0.0
    if task_config.shapes_in_goal and prev_achieved is not None:
        arrival = float(goal_speed_cost(task_config, policy_hz, prev_achieved, obs["achieved_goal"], in_goal,
                                        obs["desired_goal"]))
    reward = (0.0 if in_goal else -1.0) + arrival + penalty
    terminated = success and terminate_on_success
    truncated = elapsed >= task_config.max_episode_steps and not terminated
    info = {"is_success": success, "in_goal": in_goal, "dwell": dwell, "distance": distance, "stage": stage,
            "penalty": penalty, "goal_speed_cost": arrival, "terminate_on_success": bool(terminate_on_success)}
    return reward, terminated, truncated, info


class EpisodeJudge:
    """The per-episode bookkeeping both envs share: steps taken, the dwell counter, the
    previous action and the penalty scale; :meth:`judge` applies :func:`judge_step`.

    ``terminate_on_success`` and ``stage`` stay on the env (a wrapper may change them)."""

    def __init__(self, task_config: TaskConfig, policy_hz: float = 60.0) -> None:
        self.task_config = task_config
        self.policy_hz = float(policy_hz)
        self.penalty_scale = 1.0
        #: N·m per unit action per joint, or None (max_torque on every joint)
        self.torque_scale = None if task_config.torque_scale is None else np.array(task_config.torque_scale)
        self.reset()

    def set_penalty_scale(self, scale: float) -> None:
        """Scale the shaping penalty from the next step on (0 = off, 1 = as configured)."""
        if not (np.isfinite(scale) and scale >= 0):
            raise ValueError(f"penalty scale must be finite and >= 0, got {scale!r}")
        self.penalty_scale = float(scale)

    def success_at_reset(self, in_goal: bool) -> bool:
        """``info["is_success"]`` of a reset: in the ball, and no dwell to wait for."""
        return bool(in_goal) and self.task_config.success_dwell_steps == 1

    def reset(self) -> None:
        """A new episode (the env then sets ``prev_achieved``, the EE position at its start,
        for the arrival shaping of the first step)."""
        self.elapsed = 0
        self.dwell = 0
        self.prev_action = np.zeros(NUM_JOINTS)
        self.prev_achieved: np.ndarray | None = None

    def take(self, action: np.ndarray) -> np.ndarray:
        """Record the (clipped) action of the step about to be judged; returns a_{t−1}."""
        prev, self.prev_action = self.prev_action, action
        self.elapsed += 1
        return prev

    def judge(self, obs: dict[str, np.ndarray], action: np.ndarray, prev_action: np.ndarray,
              terminate_on_success: bool, stage: int) -> tuple[float, bool, bool, dict[str, Any]]:
        out = judge_step(self.task_config, obs, action, prev_action, self.elapsed, terminate_on_success, stage,
                         self.dwell, self.penalty_scale, self.prev_achieved, self.policy_hz)
        self.dwell = out[3]["dwell"]
        self.prev_achieved = np.array(obs["achieved_goal"])
        return out


def reward_with_penalty(task: ReachTask, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any,
                        policy_hz: float = 60.0) -> np.ndarray:
    """Vectorized reward as HER calls it: the sparse part from the goals, the step's
    goal-independent penalty from ``info["penalty"]`` (a dict, or one dict per row), and
    with ``goal_speed_ref`` the arrival shaping from ``info["prev_achieved_goal"]`` (a dict
    holding the EE positions before the steps; without it, none). HER buffers that pass no
    infos add the stored penalty themselves
    (:class:`iiwa_rl_policy.training.her.GoalTerminalHerReplayBuffer` does, and passes the
    positions before the steps)."""
    reward = task.compute_reward(achieved_goal, desired_goal)
    if isinstance(info, dict) and info.get("prev_achieved_goal") is not None and task.config.shapes_in_goal:
        reward = reward + goal_speed_cost(task.config, policy_hz, info["prev_achieved_goal"], achieved_goal,
                                          reward == 0, desired_goal)
    if isinstance(info, dict):
        reward = reward + np.float32(info.get("penalty", 0.0))
    elif info is not None and len(info) and isinstance(info[0], dict) and "penalty" in info[0]:
        reward = reward + np.array([i.get("penalty", 0.0) for i in info], dtype=np.float32).reshape(reward.shape)
    return reward


def check_action(action: Any) -> np.ndarray:
    """A policy action as the envs take it: float64 (7,), finite (else ``ValueError``),
    clipped to [-1, 1] — the one place an action entering an env is validated and clipped."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (NUM_JOINTS,):
        raise ValueError(f"action must have shape ({NUM_JOINTS},), got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"action must be finite, got {a.tolist()}")
    return np.minimum(np.maximum(a, -1.0), 1.0)


def check_goal_option(goal: Any) -> np.ndarray:
    """``options["goal"]`` of a reset: 3 finite values in m (else ``ValueError``)."""
    g = np.asarray(goal, dtype=np.float64)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"options['goal'] must be 3 finite values in m, got {goal!r}")
    return g


class ReachEnvCore(gym.Env):
    """The reaching task without a transport (see the module docstring).

    Subclasses set up their physics after ``super().__init__(...)`` and implement
    :meth:`_physics_reset` (start an episode, return the goal it uses and the episode's
    dynamics for ``info``) and :meth:`_physics_step` (apply one validated action, return
    the raw joint state and EE position after it).

    Args:
        sim_config: physics settings (``SimConfig()`` by default).
        task_config: task settings (``TaskConfig()`` by default).
        stage: initial curriculum stage, 1..``task_config.num_stages``.
        terminate_on_success: end the episode when the goal is reached (paper); with
            False episodes run on to the time limit.
    """

    def __init__(
        self,
        sim_config: SimConfig | dict | None = None,
        task_config: TaskConfig | dict | None = None,
        stage: int = 1,
        terminate_on_success: bool = True,
    ) -> None:
        super().__init__()
        self.sim_config = SimConfig.coerce(sim_config)
        self.task_config = TaskConfig.coerce(task_config)
        self.task = ReachTask(self.task_config)
        self.stage = self.task.check_stage(stage)
        self.terminate_on_success = bool(terminate_on_success)
        self.max_episode_steps = int(self.task_config.max_episode_steps)
        self.obs_builder = ObservationBuilder.for_task(self.task_config)
        self.observation_space = self.obs_builder.space
        self.action_space = spaces.Box(-1.0, 1.0, shape=(NUM_JOINTS,), dtype=np.float32)
        self.home_ee = home_ee_position(self.sim_config.home_pose)
        self.goal = self.task.sample_goal(self.stage, np.random.default_rng(0), self.home_ee)
        self.judge = EpisodeJudge(self.task_config, self.sim_config.policy_hz)
        #: the episode's safety stop (an :class:`~iiwa_rl_sim.actuation.SafetyStop`), set by
        #: the transport after each step; None while the monitor has seen no violation
        self.safety_stop = None
        #: joint-physics-steps on which the effort limiter bounded the torque, a running count
        #: the transport sets after each step (for ``limiter_penalty``)
        self.limited_joint_steps = 0

    # ------------------------------------------------------------------ API
    def set_stage(self, stage: int) -> None:
        """Set the curriculum stage (1-based); takes effect at the next reset."""
        self.stage = self.task.check_stage(stage)

    def set_penalty_scale(self, scale: float) -> None:
        """Scale the shaping penalty from the next step on (0 = off, 1 = as configured)."""
        self.judge.set_penalty_scale(scale)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: home pose at rest, new dynamics, new goal.

        ``options`` may hold ``"goal"`` (m, (3,)) to fix the goal and ``"stage"``.
        """
        options = options or {}
        self._check_seed(seed)
        super().reset(seed=seed)
        if "stage" in options:
            self.set_stage(options["stage"])
        goal = check_goal_option(options["goal"]) if "goal" in options else None
        self.goal, dynamics, (q, qd, ee) = self._physics_reset(seed, goal)
        self.safety_stop = None
        self.judge.reset()
        self.obs_builder.reset()
        obs = self._observe(q, qd, ee)  # reads the judge's a_{t-1}: after its reset
        self.judge.prev_achieved = np.array(obs["achieved_goal"])
        info = {
            "is_success": self.judge.success_at_reset(self.task.is_success(obs["achieved_goal"], obs["desired_goal"])),
            "stage": self.stage,
            **dynamics,
        }
        return obs, info

    def step(self, action: np.ndarray):
        a = check_action(action)
        limited_before = self.limited_joint_steps
        q, qd, ee = self._physics_step(a)
        prev = self.judge.take(a)
        obs = self._observe(q, qd, ee)
        reward, terminated, truncated, info = self.judge.judge(obs, a, prev, self.terminate_on_success, self.stage)
        if self.task_config.limiter_penalty:  # goal-independent, carried in info["penalty"] like the rest
            share = (self.limited_joint_steps - limited_before) / (NUM_JOINTS * self.sim_config.substeps)
            cost = self.task_config.limiter_penalty * share
            reward -= cost
            info["penalty"] -= cost
            info["limited_share"] = share
        if self.safety_stop is not None:  # the robot's safety controller stopped the arm: a failure
            info["is_success"] = False
            info["safety_stop"] = self.safety_stop.describe()
            terminated, truncated = True, False
            cost = self.task_config.safety_stop_penalty
            if cost:  # goal-independent: carried in info["penalty"] through HER's relabelling
                reward -= cost
                info["penalty"] -= cost
        self._episode_end(terminated or truncated, info)
        return obs, reward, terminated, truncated, info

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any = None) -> np.ndarray:
        """Vectorized reward, as HER calls it; shape ``(...)`` for ``(..., 3)`` inputs
        (see :func:`reward_with_penalty`)."""
        return reward_with_penalty(self.task, achieved_goal, desired_goal, info, self.sim_config.policy_hz)

    @property
    def elapsed_steps(self) -> int:
        return self.judge.elapsed

    @property
    def penalty_scale(self) -> float:
        return self.judge.penalty_scale

    # ------------------------------------------------------------------ transport
    def _physics_reset(self, seed: int | None, goal: np.ndarray | None):
        """Start the physics' episode (after ``gym.Env.reset`` has seeded ``np_random``);
        ``goal`` None means: sample one from the stage's box. Returns ``(goal, dynamics,
        (q, qd, ee))``: the goal used, ``{"mass_scale", "lateral_friction"}`` and the state."""
        raise NotImplementedError

    def _physics_step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Apply one checked, clipped action for one policy step; returns ``(q, qd, ee)``
        and sets :attr:`safety_stop` to the episode's stop, if the monitor made one."""
        raise NotImplementedError

    def _check_seed(self, seed: int | None) -> None:
        """Refuse a seed the transport cannot carry (the in-process env takes any)."""

    def _episode_end(self, done: bool, info: dict[str, Any]) -> None:
        """Called after every step with whether the episode ended (the ROS env reports it)."""

    def _observation_noise(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Encoder noise the policy sees (the reward and success do not); none by default."""
        return q, qd

    def _observe(self, q: np.ndarray, qd: np.ndarray, ee: np.ndarray) -> dict[str, np.ndarray]:
        q, qd = self._observation_noise(q, qd)
        return self.obs_builder.build(q, qd, ee, self.goal, self.judge.prev_action)
