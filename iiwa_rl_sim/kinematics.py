"""Kinematic facts of the arm computed once from the configuration (no simulator to own).

:func:`home_ee_position` is the one place that computes the end-effector position at the
home pose (goals are kept away from it): the in-process env, the sim node's core, the ROS
env, the curriculum node and ``iiwa-rl env-info`` all call it, so none of them builds a
throwaway simulator of its own. Callers outside :mod:`iiwa_rl_sim` (the curriculum node)
use this function, never the simulator itself.
"""

from __future__ import annotations

import functools
from typing import Sequence

import numpy as np


def home_ee_position(home_pose: Sequence[float]) -> np.ndarray:
    """EE position at the joint angles ``home_pose`` (rad, (7,)): m, (3,), a fresh array.

    Forward kinematics of the URDF (fixed base; masses, friction, gravity and the physics
    rate do not enter), computed in a headless PyBullet client once per distinct pose and
    cached for the process.
    """
    return np.array(_home_ee(tuple(float(x) for x in home_pose)), dtype=np.float64)


@functools.lru_cache(maxsize=16)
def _home_ee(home_pose: tuple[float, ...]) -> tuple[float, float, float]:
    from iiwa_rl_sim.config import SimConfig
    from iiwa_rl_sim.simulator import IiwaSimulator

    with IiwaSimulator(SimConfig(home_pose=home_pose, randomize=False, load_floor=False)) as sim:
        return tuple(float(x) for x in sim.forward_kinematics(sim.home_pose))
