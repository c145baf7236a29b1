"""The lock-step simulator a trainer drives, without ROS, and the sim's safety status.

:class:`LockstepSim`: each command advances exactly one policy step; a reset takes an
optional seed, stage and goal and draws domain randomization, the goal, the action delay,
the control latency and the encoder noise from one generator in the order
:class:`~iiwa_rl_sim.env.IiwaReachEnv` does, so a trainer driving the node sees the env's
numbers bit for bit. The messages are :mod:`iiwa_rl_sim.lockstep_wire`'s.
:func:`safety_status` is what ``/diagnostics`` says of the arm's safety.

Units: rad, rad/s, N·m, m, s.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
from gymnasium.utils import seeding

from iiwa_rl_sim.command_gate import CommandError, validate_command
from iiwa_rl_sim.config import NUM_JOINTS
from iiwa_rl_sim.kinematics import home_ee_position
from iiwa_rl_sim.lockstep_wire import (STATE_SIZE, STATE_SLICES, STATUS_REJECTED, STATUS_RESET, STATUS_STEPPED,
                                       ResetRequest, encode_stop)
from iiwa_rl_sim.simulator import IiwaSimulator
from iiwa_rl_sim.task import ReachTask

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


__all__ = ["LockstepSim", "safety_status"]
