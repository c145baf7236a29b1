"""Forward kinematics of the arm in pure numpy: no simulator, no PyBullet.

The chain is the URDF's (``kuka_iiwa/model.urdf`` of ``pybullet_data``, the model the
simulator loads): each joint's fixed origin (xyz, rpy) from its parent link, then a rotation
about its z axis. ``test/test_simulator.py`` checks these constants against PyBullet's own
forward kinematics at random poses, so the two cannot drift apart.

:func:`home_ee_position` is the one place that computes the end-effector position at the
home pose (goals are kept away from it): the in-process env, the sim node's core, the ROS
env, the curriculum node and ``iiwa-rl env-info`` all call it. :func:`link_frames` gives
every link's pose (the viewer markers, ``iiwa-rl render``).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

#: Joint i's origin in its parent link's frame: (xyz m, rpy rad), from the URDF, i = 1..7.
JOINT_ORIGINS: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = (
    ((0.0, 0.0, 0.1575), (0.0, 0.0, 0.0)),
    ((0.0, 0.0, 0.2025), (1.57079632679, 0.0, 3.14159265359)),
    ((0.0, 0.2045, 0.0), (1.57079632679, 0.0, 3.14159265359)),
    ((0.0, 0.0, 0.2155), (1.57079632679, 0.0, 0.0)),
    ((0.0, 0.1845, 0.0), (-1.57079632679, 3.14159265359, 0.0)),
    ((0.0, 0.0, 0.2155), (1.57079632679, 0.0, 0.0)),
    ((0.0, 0.081, 0.0), (-1.57079632679, 3.14159265359, 0.0)),
)


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


_ORIGINS = []
for _xyz, _rpy_angles in JOINT_ORIGINS:
    _t = np.eye(4)
    _t[:3, :3] = _rpy(*_rpy_angles)
    _t[:3, 3] = _xyz
    _ORIGINS.append(_t)


def link_frames(q: Sequence[float]) -> np.ndarray:
    """The frames of ``lbr_iiwa_link_0`` .. ``lbr_iiwa_link_7`` in the base frame at joint
    angles ``q`` (rad, (7,)): (8, 4, 4) homogeneous transforms (link 0 is the identity)."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (len(_ORIGINS),):
        raise ValueError(f"q must be {len(_ORIGINS)} joint angles, got shape {q.shape}")
    frames = np.empty((len(_ORIGINS) + 1, 4, 4))
    frames[0] = np.eye(4)
    for i, (origin, angle) in enumerate(zip(_ORIGINS, q)):
        c, s = np.cos(angle), np.sin(angle)
        rot = np.array([[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
        frames[i + 1] = frames[i] @ origin @ rot
    return frames


def ee_position(q: Sequence[float]) -> np.ndarray:
    """The EE point (origin of ``lbr_iiwa_link_7``) at joint angles ``q``: m, (3,)."""
    return link_frames(q)[-1, :3, 3].copy()


def home_ee_position(home_pose: Sequence[float]) -> np.ndarray:
    """EE position at the joint angles ``home_pose`` (rad, (7,)): m, (3,), a fresh array
    (masses, friction, gravity and the physics rate do not enter)."""
    return ee_position(home_pose)


def quaternion_xyzw(rotation: np.ndarray) -> np.ndarray:
    """A rotation matrix (3, 3) as a unit quaternion (x, y, z, w), w ≥ 0 (ROS's order)."""
    m = np.asarray(rotation, dtype=np.float64)
    w = np.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2.0
    x = np.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2.0
    y = np.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2.0
    z = np.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2.0
    x = np.copysign(x, m[2, 1] - m[1, 2])
    y = np.copysign(y, m[0, 2] - m[2, 0])
    z = np.copysign(z, m[1, 0] - m[0, 1])
    quat = np.array([x, y, z, w])
    return quat / np.linalg.norm(quat)


__all__ = ["JOINT_ORIGINS", "ee_position", "home_ee_position", "link_frames", "quaternion_xyzw"]
