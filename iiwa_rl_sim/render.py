"""Offscreen pictures of the arm: PyBullet's TinyRenderer, no GUI, no ROS.

:class:`ArmRenderer` owns a PyBullet client of its own holding a *viewer copy* of the arm
(the URDF the simulator loads) and a goal ball; :meth:`ArmRenderer.frame` poses the copy at
recorded joint angles and returns an RGB image with the EE trail and a caption drawn in.
The copy is a picture, not a simulation: nothing steps it, and the simulated arm is never
touched (``iiwa-rl render`` draws a bag's joint states with it).

Units: m, rad; images (H, W, 3) uint8.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pybullet as p
import pybullet_data

from iiwa_rl_sim.robot_model import OUTCOME_COLORS, TRAIL_COLOR, URDF_RELATIVE

#: Camera: looking at the workspace from the front-left, a little above.
CAMERA = {"target": (0.4, 0.0, 0.5), "distance": 1.35, "yaw": 55.0, "pitch": -20.0, "fov": 50.0}


class ArmRenderer:
    """Renders the arm at given joint angles with the goal ball (radius ``radius``, m)."""

    def __init__(self, width: int = 480, height: int = 360, radius: float = 0.05) -> None:
        if not (16 <= width <= 4096 and 16 <= height <= 4096):
            raise ValueError(f"image size must be within 16..4096 pixels a side, got {width}x{height}")
        self.width, self.height = int(width), int(height)
        self._cid = p.connect(p.DIRECT)
        cid = self._cid
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        self.floor = p.loadURDF("plane.urdf", physicsClientId=cid)
        self.robot = p.loadURDF(URDF_RELATIVE, useFixedBase=True, physicsClientId=cid)
        self.joints = list(range(p.getNumJoints(self.robot, physicsClientId=cid)))[:7]
        self._goal_shapes = {
            outcome: p.createVisualShape(p.GEOM_SPHERE, radius=float(radius), rgbaColor=color, physicsClientId=cid)
            for outcome, color in OUTCOME_COLORS.items()
        }
        self._goal_bodies = {
            outcome: p.createMultiBody(baseMass=0, baseVisualShapeIndex=shape, basePosition=[0, 0, -10],
                                       physicsClientId=cid)
            for outcome, shape in self._goal_shapes.items()
        }
        c = CAMERA
        self.view = p.computeViewMatrixFromYawPitchRoll(c["target"], c["distance"], c["yaw"], c["pitch"], 0.0, 2,
                                                        physicsClientId=cid)
        self.projection = p.computeProjectionMatrixFOV(c["fov"], self.width / self.height, 0.05, 10.0,
                                                       physicsClientId=cid)

    def close(self) -> None:
        if self._cid is not None:
            p.disconnect(physicsClientId=self._cid)
            self._cid = None

    def __enter__(self) -> "ArmRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def project(self, points: np.ndarray) -> np.ndarray:
        """World points (N, 3) -> pixel coordinates (N, 2) (x right, y down)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        view = np.array(self.view).reshape(4, 4).T  # PyBullet's matrices are column-major
        proj = np.array(self.projection).reshape(4, 4).T
        hom = np.c_[pts, np.ones(len(pts))] @ (proj @ view).T
        ndc = hom[:, :3] / hom[:, 3:4]
        return np.c_[(ndc[:, 0] + 1) * 0.5 * self.width, (1 - ndc[:, 1]) * 0.5 * self.height]

    def frame(self, q: Sequence[float], goal: Sequence[float] | None = None, outcome: str = "pending",
              trail: Sequence[Sequence[float]] = (), caption: str = "") -> np.ndarray:
        """The arm at joint angles ``q`` (rad, (7,)), the goal ball at ``goal`` coloured by
        ``outcome`` (see :data:`~iiwa_rl_sim.robot_model.OUTCOME_COLORS`), the EE ``trail``
        (m, (N, 3)) and ``caption`` at the top: (H, W, 3) uint8."""
        cid = self._cid
        for j, angle in zip(self.joints, q):
            p.resetJointState(self.robot, j, float(angle), physicsClientId=cid)  # the viewer copy only
        for name, body in self._goal_bodies.items():
            where = list(goal) if (goal is not None and name == outcome) else [0.0, 0.0, -10.0]
            p.resetBasePositionAndOrientation(body, where, [0, 0, 0, 1], physicsClientId=cid)
        _, _, rgba, _, _ = p.getCameraImage(self.width, self.height, self.view, self.projection,
                                            renderer=p.ER_TINY_RENDERER, physicsClientId=cid)
        image = np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)[:, :, :3]
        if len(trail) < 2 and not caption:
            return np.ascontiguousarray(image)
        from PIL import Image, ImageDraw

        picture = Image.fromarray(np.ascontiguousarray(image))
        draw = ImageDraw.Draw(picture)
        if len(trail) >= 2:
            xy = [tuple(map(float, pt)) for pt in self.project(np.asarray(trail))]
            draw.line(xy, fill=tuple(int(255 * c) for c in TRAIL_COLOR[:3]), width=2)
        if caption:
            draw.rectangle([0, 0, self.width, 18], fill=(255, 255, 255))
            draw.text((6, 3), caption, fill=(0, 0, 0))
        return np.asarray(picture)


__all__ = ["ArmRenderer", "CAMERA"]
