"""The observation builder, shared by the training env and the ROS policy node (the
action-to-torque map is :func:`iiwa_rl_sim.actuation.scale_action`).

One function turns the robot state into the policy's input, so a policy trained in the
env sees exactly the same numbers when it runs on ``/joint_states`` in the ROS stack.

Layout (the paper's 20-d state is ``observation`` + ``desired_goal``):

* ``observation`` (17,): joint angles (rad, 7), joint velocities × ``velocity_scale``
  (7), end-effector position (m, 3) — and, optionally, the previous action (7), then
  optionally the ``history`` previous frames (joint angles, scaled velocities and, with
  the previous action on, that step's previous action: 14 or 21 each, newest first,
  zeros before the episode's first step);
* ``achieved_goal`` (3,): end-effector position, m;
* ``desired_goal`` (3,): goal position, m.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from iiwa_rl_sim.config import NUM_JOINTS

OBS_DIM = 2 * NUM_JOINTS + 3
GOAL_DIM = 3


class ObservationBuilder:
    """Builds the goal-env observation dict.

    Args:
        velocity_scale: factor on joint velocities (1.0 = raw rad/s, as in the paper).
        prev_action: append the previous action (7, in [-1, 1]) to ``observation``.
        history: append the frames of this many previous :meth:`build` calls of the
            episode (the paper's history-conditioned extension). The builder then keeps
            state: :meth:`reset` at every episode start, one :meth:`build` per step — the
            envs and the policy node all do exactly that.
    """

    def __init__(self, velocity_scale: float = 1.0, prev_action: bool = False, history: int = 0) -> None:
        self.velocity_scale = float(velocity_scale)
        self.prev_action = bool(prev_action)
        self.history = int(history)
        if self.history < 0:
            raise ValueError(f"history must be >= 0 frames, got {history!r}")
        self.frame_dim = 2 * NUM_JOINTS + (NUM_JOINTS if self.prev_action else 0)
        self.obs_dim = OBS_DIM + (NUM_JOINTS if self.prev_action else 0) + self.history * self.frame_dim
        self._frames = np.zeros((self.history, self.frame_dim), dtype=np.float32)

    @classmethod
    def for_task(cls, task, velocity_scale: float | None = None) -> "ObservationBuilder":
        """The builder of a :class:`~iiwa_rl_sim.config.TaskConfig` (the one way every env,
        the trainer and the policy node make it); ``velocity_scale`` overrides the task's."""
        vs = task.velocity_scale if velocity_scale is None else velocity_scale
        return cls(vs, task.prev_action_in_obs, task.obs_history)

    def reset(self) -> None:
        """Forget the history: the next :meth:`build` is an episode's first step."""
        self._frames[:] = 0.0

    @property
    def space(self) -> spaces.Dict:
        """The matching Gymnasium ``Dict`` space (float32, unbounded)."""
        box = lambda n: spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)  # noqa: E731
        return spaces.Dict(
            {"observation": box(self.obs_dim), "achieved_goal": box(GOAL_DIM), "desired_goal": box(GOAL_DIM)}
        )

    def build(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        ee: np.ndarray,
        goal: np.ndarray,
        prev_action: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """Observation dict from joint angles q (rad, (7,)), velocities qd (rad/s, (7,)),
        EE position (m, (3,)), goal (m, (3,)) and, if configured, the previous action
        ((7,), zeros when None); arrays are float32."""
        obs = np.empty(self.obs_dim, dtype=np.float32)
        obs[:NUM_JOINTS] = q
        obs[NUM_JOINTS : 2 * NUM_JOINTS] = qd
        obs[NUM_JOINTS : 2 * NUM_JOINTS] *= self.velocity_scale
        obs[2 * NUM_JOINTS : OBS_DIM] = ee
        if self.prev_action:
            obs[OBS_DIM : OBS_DIM + NUM_JOINTS] = 0.0 if prev_action is None else prev_action
        if self.history:
            now = OBS_DIM + (NUM_JOINTS if self.prev_action else 0)
            obs[now:] = self._frames.reshape(-1)
            # this step's frame becomes the newest previous one: (q, qd·scale[, a_{t-1}])
            self._frames[1:] = self._frames[:-1]
            self._frames[0, : 2 * NUM_JOINTS] = obs[: 2 * NUM_JOINTS]
            if self.prev_action:
                self._frames[0, 2 * NUM_JOINTS :] = obs[OBS_DIM : OBS_DIM + NUM_JOINTS]
        return {
            "observation": obs,
            "achieved_goal": np.array(ee, dtype=np.float32),
            "desired_goal": np.array(goal, dtype=np.float32),
        }
