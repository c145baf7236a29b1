"""``IiwaReach-v0``: the paper's reaching task as a Gymnasium goal env.

The env is the junction of :class:`~iiwa_rl_sim.simulator.IiwaSimulator` (the robot) and
:class:`~iiwa_rl_sim.task.ReachTask` (goals, reward, success). One policy step holds the
torque ``300 N·m · a`` for 4 physics substeps; reward and success are read once, at the
end of the block.
Everything but the physics (spaces, validation, reward, judge, ``info``) is
:class:`~iiwa_rl_sim.env_core.ReachEnvCore`, which the ROS env shares.
"""

from __future__ import annotations

import numpy as np

from iiwa_rl_sim.config import NUM_JOINTS, SimConfig, TaskConfig
from iiwa_rl_sim.env_core import (  # noqa: F401  (re-exported: the judge's home was this module)
    EpisodeJudge,
    ReachEnvCore,
    judge_step,
    reward_with_penalty,
    step_penalty,
)
from iiwa_rl_sim.simulator import IiwaSimulator


class IiwaReachEnv(ReachEnvCore):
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

    def __init__(self, sim_config: SimConfig | dict | None = None, task_config: TaskConfig | dict | None = None,
                 stage: int = 1, terminate_on_success: bool = True,
                 render_mode: str | None = None, gui: bool = False) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        super().__init__(sim_config, task_config, stage, terminate_on_success)
        self.render_mode = render_mode
        self.sim = IiwaSimulator(self.sim_config, gui=gui)
        self._marker = self.sim.add_goal_marker(self.goal, self.task_config.distance_threshold) if self.sim.gui else None
        self.action_delay = 0  # policy steps, drawn per episode from task.action_delay_range

    def render(self) -> np.ndarray | None:
        """An RGB image (480, 640, 3) uint8 of the arm and goal with ``render_mode="rgb_array"``."""
        if self.render_mode != "rgb_array":
            return None
        return self.sim.camera_image(self.goal)

    def close(self) -> None:
        self.sim.close()

    # ------------------------------------------------------------------ transport: PyBullet here
    def _physics_reset(self, seed: int | None, goal: np.ndarray | None):
        if seed is not None:
            self.sim.rebuild()  # a seeded episode depends on nothing before it
        self.sim.reset(self.np_random)
        if goal is None:
            goal = self.task.sample_goal(self.stage, self.np_random, self.home_ee)
        if self._marker is not None:
            self.sim.move_body(self._marker, goal)
        lo, hi = self.task_config.action_delay_range
        self.action_delay = lo if lo == hi else int(self.np_random.integers(lo, hi + 1))
        self.sim.set_action_delay(self.action_delay)  # the actuator applies a_{t-d}
        dynamics = {"mass_scale": self.sim.dynamics.mass_scale.copy(),
                    "lateral_friction": self.sim.dynamics.lateral_friction}
        self.limited_joint_steps = self.sim.limited_steps
        return goal, dynamics, self._state()

    def _physics_step(self, action: np.ndarray):
        self.sim.step_normalized(action, self.judge.torque_scale)
        self.safety_stop = self.sim.safety_stop
        self.limited_joint_steps = self.sim.limited_steps
        return self._state()

    def _state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, qd = self.sim.joint_state()
        return q, qd, self.sim.ee_position()

    def _observation_noise(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        sq, sqd = self.task_config.obs_noise_std
        if sq or sqd:  # encoder noise: the policy sees it, the reward and success do not
            q = q + self.np_random.normal(0.0, sq, NUM_JOINTS) if sq else q
            qd = qd + self.np_random.normal(0.0, sqd, NUM_JOINTS) if sqd else qd
        return q, qd
