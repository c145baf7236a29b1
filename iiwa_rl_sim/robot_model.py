"""The arm's model for a viewer, without ROS: ``/robot_description`` and the markers.

* :func:`robot_description`: the URDF the simulator loads (``kuka_iiwa/model.urdf`` of
  ``pybullet_data``) with every mesh path made an absolute ``file://`` URI, so RViz,
  Foxglove or ``robot_state_publisher`` resolve them from any working directory.
* :func:`arm_markers`, :func:`goal_marker`, :func:`trail_marker`: what a viewer draws without TF,
  in one fixed frame — each link's mesh at its pose (:func:`iiwa_rl_sim.kinematics.link_frames`,
  the URDF's chain), the goal ball of radius δ coloured by the episode's outcome so far, and
  the EE's trail. They are plain data (:class:`MarkerSpec`); the sim node turns them into
  ``visualization_msgs/MarkerArray``.

Units: m, rad.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence
from xml.etree import ElementTree

import numpy as np

from iiwa_rl_sim.kinematics import link_frames, quaternion_xyzw

#: The simulator's URDF, relative to ``pybullet_data``'s folder.
URDF_RELATIVE = "kuka_iiwa/model.urdf"

#: Marker namespaces.
NS_ARM, NS_GOAL, NS_TRAIL = "arm", "goal", "ee_trail"

#: The goal ball's colour (RGBA) by outcome: not reached yet, reached (the EE has been within
#: δ), a safety stop ended the episode.
OUTCOME_COLORS: dict[str, tuple[float, float, float, float]] = {
    "pending": (1.0, 0.75, 0.0, 0.45),
    "reached": (0.1, 0.8, 0.2, 0.45),
    "stopped": (0.9, 0.1, 0.1, 0.55),
}
TRAIL_COLOR = (0.2, 0.5, 1.0, 0.9)


def urdf_path() -> Path:
    """The URDF file the simulator loads."""
    import pybullet_data  # a data package (no physics): its folder holds the URDF and meshes

    return Path(pybullet_data.getDataPath()) / URDF_RELATIVE


@functools.lru_cache(maxsize=1)
def robot_description() -> str:
    """The simulator's URDF as text, each ``<mesh filename>`` an absolute ``file://`` URI."""
    path = urdf_path()
    tree = ElementTree.parse(path)
    for mesh in tree.getroot().iter("mesh"):
        name = mesh.get("filename", "")
        if name and "://" not in name:
            mesh.set("filename", (path.parent / name).resolve().as_uri())
    return ElementTree.tostring(tree.getroot(), encoding="unicode")


@dataclass(frozen=True)
class LinkVisual:
    """A link's visual: mesh URI and colour (the URDF's origins are all zero)."""

    link: str
    mesh: str
    color: tuple[float, float, float, float]


@functools.lru_cache(maxsize=1)
def link_visuals() -> tuple[LinkVisual, ...]:
    """Each link's visual mesh and material colour, link 0 to link 7 (from the URDF)."""
    root = ElementTree.fromstring(robot_description())
    colors = {}
    for m in root.findall("material"):
        c = m.find("color")
        if c is not None:
            colors[m.get("name")] = tuple(float(x) for x in c.get("rgba").split())
    out = []
    for link in root.findall("link"):
        visual = link.find("visual")
        if visual is None:
            continue
        mesh = visual.find("geometry/mesh")
        material = visual.find("material")
        color = colors.get(material.get("name") if material is not None else None, (0.7, 0.7, 0.7, 1.0))
        out.append(LinkVisual(link.get("name"), mesh.get("filename"), color))
    return tuple(out)


@dataclass
class MarkerSpec:
    """One marker as plain data (``visualization_msgs/Marker``'s fields that we use)."""

    ns: str
    id: int
    kind: str  # "mesh", "sphere" or "line_strip"
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)  # x, y, z, w
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    mesh: str = ""
    points: list[tuple[float, float, float]] = field(default_factory=list)


def arm_markers(q: Sequence[float]) -> list[MarkerSpec]:
    """The eight link meshes at joint angles ``q`` (rad, (7,)), in the base frame."""
    frames = link_frames(q)
    out = []
    for i, visual in enumerate(link_visuals()):
        t = frames[i]
        out.append(MarkerSpec(NS_ARM, i, "mesh", tuple(float(x) for x in t[:3, 3]),
                              tuple(float(x) for x in quaternion_xyzw(t[:3, :3])), (1.0, 1.0, 1.0),
                              visual.color, visual.mesh))
    return out


def goal_marker(goal: Sequence[float], radius: float, outcome: str) -> MarkerSpec:
    """The goal ball: a sphere of ``radius`` (δ, m) at ``goal`` coloured by ``outcome``."""
    d = 2.0 * float(radius)
    return MarkerSpec(NS_GOAL, 0, "sphere", tuple(float(x) for x in goal), scale=(d, d, d),
                      color=OUTCOME_COLORS[outcome])


def trail_marker(points: Sequence[Sequence[float]] = (), width: float = 0.006) -> MarkerSpec:
    """The EE's trail: a line strip through ``points`` (m, (N, 3)); the sim node fills in
    its own cached point messages instead."""
    return MarkerSpec(NS_TRAIL, 0, "line_strip", scale=(width, 0.0, 0.0), color=TRAIL_COLOR,
                      points=[tuple(float(x) for x in pt) for pt in points])


class GoalOutcome:
    """The outcome so far of the episode whose goal is ``goal``: pending, reached (the EE
    came within ``radius``), or stopped (a safety stop)."""

    def __init__(self, radius: float) -> None:
        self.radius = float(radius)
        self.goal: np.ndarray | None = None
        self.state = "pending"

    def set_goal(self, goal: Sequence[float] | None) -> bool:
        """A goal (None: none yet); True when it is a new one (the outcome starts over)."""
        g = None if goal is None else np.asarray(goal, dtype=np.float64)
        if g is None or not np.all(np.isfinite(g)):
            return False
        if self.goal is not None and np.array_equal(g, self.goal):
            return False
        self.goal, self.state = g, "pending"
        return True

    def update(self, ee: Sequence[float], stopped: bool) -> str:
        if stopped:
            self.state = "stopped"
        elif self.state == "pending" and self.goal is not None and \
                float(np.linalg.norm(np.asarray(ee) - self.goal)) <= self.radius:
            self.state = "reached"
        return self.state


__all__ = ["GoalOutcome", "LinkVisual", "MarkerSpec", "NS_ARM", "NS_GOAL", "NS_TRAIL", "OUTCOME_COLORS",
           "arm_markers", "goal_marker", "link_visuals", "robot_description", "trail_marker", "urdf_path"]
