"""QoS profiles in rosbag2's version-9 form (plain dicts; no rclpy)."""

from __future__ import annotations

from typing import Any, Sequence

import yaml


def qos_profile(
    *,
    reliability: str = "reliable",
    durability: str = "volatile",
    history: str = "keep_last",
    depth: int = 10,
) -> dict[str, Any]:
    """One offered QoS profile in rosbag2's version-9 form (``offered_qos_profiles`` item).

    ``reliability``: reliable | best_effort; ``durability``: volatile | transient_local;
    ``history``: keep_last | keep_all. Deadline, lifespan and lease are left infinite
    (written as ``{sec: 0, nsec: 0}``, rosbag2's "default").
    """
    zero = {"sec": 0, "nsec": 0}
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(zero),
        "lifespan": dict(zero),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(zero),
        "avoid_ros_namespace_conventions": False,
    }


def subscription_qos(offered: Sequence[dict], depth: int = 100) -> dict[str, Any]:
    """A subscription QoS that matches every publisher in ``offered`` (rosbag2's rule).

    Reliable only if every publisher is reliable (a reliable reader does not match a
    best-effort writer); transient-local only if every publisher is transient-local (so a
    late-joining recorder still gets a latched goal, yet matches volatile writers too).
    """
    offered = list(offered)
    reliable = bool(offered) and all(p.get("reliability") == "reliable" for p in offered)
    latched = bool(offered) and all(p.get("durability") == "transient_local" for p in offered)
    return qos_profile(
        reliability="reliable" if reliable else "best_effort",
        durability="transient_local" if latched else "volatile",
        depth=max([depth] + [int(p.get("depth", 0)) for p in offered]),
    )


def publisher_qos(offered: dict | None, depth: int = 1000) -> dict[str, Any]:
    """The QoS a player publishes a recorded topic with: its first offered profile, with a
    keep-last depth that the discovery data does not carry (rosbag2 records ``history:
    unknown, depth: 0``) chosen for the player's role. A volatile stream gets at least
    ``depth``: a reliable writer's keep-last history is all it can resend, so a reader
    starved of CPU for longer than depth messages loses the rest (with 10, a policy node fed a
    240 Hz bag lost 457 samples while the machine was overloaded). A transient-local topic
    keeps its recorded depth, or 1 where none was recorded: a latched value, not a backlog of
    old goals for a late subscriber."""
    d = dict(offered or qos_profile())
    recorded = int(d.get("depth") or 0)
    if d.get("history") != "keep_all":
        d["history"] = "keep_last"
        if d.get("durability") == "transient_local":
            d["depth"] = recorded or 1
        else:
            d["depth"] = max(recorded, int(depth))
    return d


def _dump_qos(profiles: Sequence[dict]) -> str:
    return yaml.safe_dump(list(profiles), default_flow_style=False, sort_keys=False).strip()


def _load_qos(text: str) -> list[dict]:
    if not text:
        return []
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return list(value) if isinstance(value, list) else []
