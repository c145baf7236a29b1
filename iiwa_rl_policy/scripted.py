"""A scripted reaching controller — the stand-in policy until a trained model exists.

Not learned: computed-torque joint-space PD towards an inverse-kinematics solution for
the goal; IK and inverse dynamics come from PyBullet on a private, nominal-dynamics copy
of the arm (its own DIRECT client):

    q*  = IK(goal)                          (once per goal, seeded at the home pose)
    q̈_d = ωₙ² (q* − q) − 2 ζ ωₙ q̇           (a critically damped 2nd-order response)
    τ   = M(q) q̈_d + C(q, q̇) q̇ + g(q)      (PyBullet calculateInverseDynamics)
    a   = clip(τ / max_torque, −1, 1)

Plain PD gains would have to differ by orders of magnitude between joint 2 and the
light joint 7 to stay stable with a torque held for 1/60 s; the mass matrix does that
scaling.

It reads the same observation dict a trained actor reads (so it runs through the same
policy node and the same :class:`~iiwa_rl_sim.observation.ObservationBuilder`) and
returns an action in [-1, 1]^7. Pure core: no rclpy.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
import pybullet as p

from iiwa_rl_sim.config import NUM_JOINTS, SimConfig
from iiwa_rl_sim.simulator import IiwaSimulator


class ScriptedReacher:
    """IK + computed-torque PD reaching controller.

    Args:
        sim_config: physics settings of the arm it controls (nominal masses are used).
        velocity_scale: the observation's joint-velocity factor (to recover rad/s).
        omega: natural frequency ωₙ of the joint-space response, rad/s.
        zeta: damping ratio ζ.
    """

    def __init__(self, sim_config: SimConfig | None = None, velocity_scale: float = 0.1, omega: float = 8.0, zeta: float = 1.0) -> None:
        cfg = (sim_config or SimConfig()).replace(randomize=False)
        self.model = IiwaSimulator(cfg)
        self.max_torque = cfg.max_torque
        self.velocity_scale = float(velocity_scale)
        self.kp, self.kd = float(omega) ** 2, 2.0 * float(zeta) * float(omega)
        self._goal: np.ndarray | None = None
        self._target = self.model.home_pose

    def describe(self) -> str:
        return f"scripted IK + computed-torque PD controller (Kp {self.kp:g} 1/s², Kd {self.kd:g} 1/s; not a learned policy)"

    def act(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        o = np.asarray(obs["observation"], dtype=np.float64)
        q, qd = o[:NUM_JOINTS], o[NUM_JOINTS : 2 * NUM_JOINTS] / self.velocity_scale
        goal = np.asarray(obs["desired_goal"], dtype=np.float64)
        if self._goal is None or not np.array_equal(goal, self._goal):
            self._goal = goal.copy()
            self._target = self.model.inverse_kinematics(goal, rest=self.model.home_pose)
        qdd = self.kp * (self._target - q) - self.kd * qd
        tau = np.array(
            p.calculateInverseDynamics(
                self.model.robot_id, q.tolist(), qd.tolist(), qdd.tolist(), physicsClientId=self.model.client_id
            )
        )
        return np.clip(tau / self.max_torque, -1.0, 1.0).astype(np.float32)

    __call__ = act

    def close(self) -> None:
        self.model.close()
