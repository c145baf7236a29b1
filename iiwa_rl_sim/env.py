"""``IiwaReach-v0``: the paper's reaching task as a Gymnasium goal env.

The env is the junction of :class:`~iiwa_rl_sim.simulator.IiwaSimulator` (the robot) and
:class:`~iiwa_rl_sim.task.ReachTask` (goals, reward, success). One policy step holds the
torque ``300 N·m · a`` for 4 physics substeps; reward and success are read once, at the
end of the block.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from iiwa_rl_sim.config import NUM_JOINTS, SimConfig, TaskConfig
from iiwa_rl_sim.kinematics import home_ee_position
from iiwa_rl_sim.observation import ObservationBuilder
from iiwa_rl_sim.simulator import IiwaSimulator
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
) -> tuple[float, bool, bool, dict[str, Any]]:
    """(reward, terminated, truncated, info) of a policy step — the one definition that
    :class:`IiwaReachEnv` and the ROS env (``iiwa_rl_policy.training.ros_env``) share.

    Args:
        dwell: consecutive steps within δ before this one (the env's counter).
        penalty_scale: factor on the shaping penalty (a schedule may ramp it in).

    One distance, from the float32 goals HER will see, so reward, success and
    ``compute_reward`` can never disagree. ``info["in_goal"]`` is "within δ now" (what
    the reward follows), ``info["dwell"]`` the updated counter and ``info["is_success"]``
    the episode's success: ``dwell >= success_dwell_steps``."""
    distance = point_distance(obs["achieved_goal"], obs["desired_goal"])
    in_goal = distance <= task_config.distance_threshold
    dwell = dwell + 1 if in_goal else 0
    success = dwell >= task_config.success_dwell_steps
    penalty = penalty_scale * step_penalty(task_config, action, prev_action, obs["observation"])
    reward = (0.0 if in_goal else -1.0) + penalty
    terminated = success and terminate_on_success
    truncated = elapsed >= task_config.max_episode_steps and not terminated
    info = {"is_success": success, "in_goal": in_goal, "dwell": dwell, "distance": distance, "stage": stage,
            "penalty": penalty, "terminate_on_success": bool(terminate_on_success)}
    return reward, terminated, truncated, info


class EpisodeJudge:
    """The per-episode bookkeeping both envs share: steps taken, the dwell counter, the
    previous action and the penalty scale; :meth:`judge` applies :func:`judge_step`.

    ``terminate_on_success`` and ``stage`` stay on the env (a wrapper may change them)."""

    def __init__(self, task_config: TaskConfig) -> None:
        self.task_config = task_config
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
        self.elapsed = 0
        self.dwell = 0
        self.prev_action = np.zeros(NUM_JOINTS)

    def take(self, action: np.ndarray) -> np.ndarray:
        """Record the (clipped) action of the step about to be judged; returns a_{t−1}."""
        prev, self.prev_action = self.prev_action, action
        self.elapsed += 1
        return prev

    def judge(self, obs: dict[str, np.ndarray], action: np.ndarray, prev_action: np.ndarray,
              terminate_on_success: bool, stage: int) -> tuple[float, bool, bool, dict[str, Any]]:
        out = judge_step(self.task_config, obs, action, prev_action, self.elapsed, terminate_on_success, stage,
                         self.dwell, self.penalty_scale)
        self.dwell = out[3]["dwell"]
        return out


def reward_with_penalty(task: ReachTask, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
    """Vectorized reward as HER calls it: the sparse part from the goals, the step's
    goal-independent penalty from ``info["penalty"]`` (a dict, or one dict per row).
    HER buffers that pass no infos add the stored penalty themselves
    (:class:`iiwa_rl_policy.training.her.GoalTerminalHerReplayBuffer` does)."""
    reward = task.compute_reward(achieved_goal, desired_goal)
    if isinstance(info, dict):
        reward = reward + np.float32(info.get("penalty", 0.0))
    elif info is not None and len(info) and isinstance(info[0], dict) and "penalty" in info[0]:
        reward = reward + np.array([i.get("penalty", 0.0) for i in info], dtype=np.float32).reshape(reward.shape)
    return reward


class IiwaReachEnv(gym.Env):
    """Reach a goal with the end effector, sparse reward, torque actions in [-1, 1]^7.

    Args:
        sim_config: physics settings (``SimConfig()`` by default).
        task_config: task settings (``TaskConfig()`` by default).
        stage: initial curriculum stage, 1..3; change with :meth:`set_stage`.
        terminate_on_success: end the episode when the goal is reached (paper); with
            False episodes run on to the time limit.
        render_mode: ``"rgb_array"`` makes :meth:`render` return a camera image
            (TinyRenderer, works headless); ``None`` renders nothing.
        gui: open PyBullet's GUI window (needs a display) and show the goal sphere.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 60}

    def __init__(
        self,
        sim_config: SimConfig | dict | None = None,
        task_config: TaskConfig | dict | None = None,
        stage: int = 1,
        terminate_on_success: bool = True,
        render_mode: str | None = None,
        gui: bool = False,
    ) -> None:
        super().__init__()
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.sim_config = SimConfig.coerce(sim_config)
        self.task_config = TaskConfig.coerce(task_config)
        self.task = ReachTask(self.task_config)
        self.stage = self.task.check_stage(stage)
        self.terminate_on_success = bool(terminate_on_success)
        self.render_mode = render_mode
        self.max_episode_steps = int(self.task_config.max_episode_steps)
        self.sim = IiwaSimulator(self.sim_config, gui=gui)
        self.obs_builder = ObservationBuilder(self.task_config.velocity_scale, self.task_config.prev_action_in_obs)
        self.observation_space = self.obs_builder.space
        self.action_space = spaces.Box(-1.0, 1.0, shape=(NUM_JOINTS,), dtype=np.float32)
        self.home_ee = home_ee_position(self.sim_config.home_pose)
        self.goal = self.task.sample_goal(self.stage, np.random.default_rng(0), self.home_ee)
        self._marker = self.sim.add_goal_marker(self.goal, self.task_config.distance_threshold) if self.sim.gui else None
        self.judge = EpisodeJudge(self.task_config)
        self._last_obs: dict[str, np.ndarray] | None = None
        self.action_delay = 0  # policy steps, drawn per episode from task.action_delay_range
        self._pending: list[np.ndarray] = []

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
        super().reset(seed=seed)
        options = options or {}
        if "stage" in options:
            self.set_stage(options["stage"])
        if seed is not None:
            self.sim.rebuild()  # a seeded episode depends on nothing before it
        self.sim.reset(self.np_random)
        if "goal" in options:
            goal = np.asarray(options["goal"], dtype=np.float64)
            if goal.shape != (3,) or not np.all(np.isfinite(goal)):
                raise ValueError(f"options['goal'] must be 3 finite values in m, got {options['goal']!r}")
            self.goal = goal
        else:
            self.goal = self.task.sample_goal(self.stage, self.np_random, self.home_ee)
        if self._marker is not None:
            self.sim.move_body(self._marker, self.goal)
        self.judge.reset()
        lo, hi = self.task_config.action_delay_range
        self.action_delay = lo if lo == hi else int(self.np_random.integers(lo, hi + 1))
        self._pending = [np.zeros(NUM_JOINTS)] * self.action_delay
        obs = self._observe()
        info = {
            "is_success": self.judge.success_at_reset(self.task.is_success(obs["achieved_goal"], obs["desired_goal"])),
            "stage": self.stage,
            "mass_scale": self.sim.dynamics.mass_scale.copy(),
            "lateral_friction": self.sim.dynamics.lateral_friction,
        }
        return obs, info

    def step(self, action: np.ndarray):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (NUM_JOINTS,):
            raise ValueError(f"action must have shape ({NUM_JOINTS},), got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a.tolist()}")
        a = np.minimum(np.maximum(a, -1.0), 1.0)
        applied = a
        if self.action_delay:  # the policy's action reaches the motors d steps later
            self._pending.append(a)
            applied = self._pending.pop(0)
        self.sim.step_normalized(applied, self.judge.torque_scale)
        prev = self.judge.take(a)
        obs = self._observe()
        reward, terminated, truncated, info = self.judge.judge(obs, a, prev, self.terminate_on_success, self.stage)
        return obs, reward, terminated, truncated, info

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any = None) -> np.ndarray:
        """Vectorized reward, as HER calls it; shape ``(...)`` for ``(..., 3)`` inputs
        (see :func:`reward_with_penalty`)."""
        return reward_with_penalty(self.task, achieved_goal, desired_goal, info)

    def render(self) -> np.ndarray | None:
        """An RGB image (480, 640, 3) uint8 of the arm and goal with ``render_mode="rgb_array"``."""
        if self.render_mode != "rgb_array":
            return None
        return self.sim.camera_image(self.goal)

    def close(self) -> None:
        self.sim.close()

    # ------------------------------------------------------------------ internals
    def _observe(self) -> dict[str, np.ndarray]:
        q, qd = self.sim.joint_state()
        sq, sqd = self.task_config.obs_noise_std
        if sq or sqd:  # encoder noise: the policy sees it, the reward and success do not
            q = q + self.np_random.normal(0.0, sq, NUM_JOINTS) if sq else q
            qd = qd + self.np_random.normal(0.0, sqd, NUM_JOINTS) if sqd else qd
        self._last_obs = self.obs_builder.build(q, qd, self.sim.ee_position(), self.goal, self.judge.prev_action)
        return self._last_obs

    @property
    def elapsed_steps(self) -> int:
        return self.judge.elapsed

    @property
    def penalty_scale(self) -> float:
        return self.judge.penalty_scale
