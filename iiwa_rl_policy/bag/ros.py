"""Small rclpy helpers shared by the recorder and the replayer (imports rclpy).

- ``message_class``: ``pkg/msg/Name`` -> the generated Python class;
- ``qos_to_dict`` / ``qos_from_dict``: rclpy ``QoSProfile`` <-> rosbag2's version-9 dict;

The stop flag they poll is :class:`iiwa_rl_sim.ros.node.StopFlag`; :mod:`iiwa_rl_policy.bag`
itself (the format) never imports this module or rclpy.
"""

from __future__ import annotations

import importlib
from typing import Any

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from iiwa_rl_policy.bag.schema import normalize_type


class UnknownMessageType(LookupError):
    """The Python module of a ROS message type is not installed."""


def message_class(type_name: str) -> type:
    """``sensor_msgs/msg/JointState`` -> ``sensor_msgs.msg.JointState``."""
    pkg, ns, name = normalize_type(type_name).split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{ns}"), name)
    except (ImportError, AttributeError) as exc:
        raise UnknownMessageType(f"{type_name}: no Python message class ({exc})") from exc


def _duration_dict(d: Duration) -> dict[str, int]:
    ns = int(d.nanoseconds)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_to_dict(qos: QoSProfile) -> dict[str, Any]:
    """An rclpy QoS profile as one rosbag2 version-9 ``offered_qos_profiles`` entry."""
    return {
        "history": qos.history.name.lower(),
        "depth": int(qos.depth),
        "reliability": qos.reliability.name.lower(),
        "durability": qos.durability.name.lower(),
        "deadline": _duration_dict(qos.deadline),
        "lifespan": _duration_dict(qos.lifespan),
        "liveliness": qos.liveliness.name.lower(),
        "liveliness_lease_duration": _duration_dict(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def _policy(enum, value, default):
    if isinstance(value, int):
        try:
            return enum(value)
        except ValueError:
            return default
    try:
        member = enum[str(value).upper()]
    except KeyError:
        return default
    return default if member.name in ("UNKNOWN", "SYSTEM_DEFAULT") else member


def qos_from_dict(d: dict[str, Any] | None) -> QoSProfile:
    """A rosbag2 QoS dict as an rclpy profile (history, depth, reliability, durability,
    liveliness; deadline/lifespan/lease keep rclpy's defaults, as ``ros2 bag play`` does)."""
    d = d or {}
    history = _policy(HistoryPolicy, d.get("history", "keep_last"), HistoryPolicy.KEEP_LAST)
    return QoSProfile(
        history=history,
        depth=max(1, int(d.get("depth", 10) or 10)),
        reliability=_policy(ReliabilityPolicy, d.get("reliability", "reliable"), ReliabilityPolicy.RELIABLE),
        durability=_policy(DurabilityPolicy, d.get("durability", "volatile"), DurabilityPolicy.VOLATILE),
        liveliness=_policy(LivelinessPolicy, d.get("liveliness", "automatic"), LivelinessPolicy.AUTOMATIC),
    )
