"""Keep DDS on this host: the one place that sets up the middleware environment.

Every node process, test, benchmark and ``iiwa-rl up`` takes its DDS settings from here:

* ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``: the XML profile alone decides.
  Measured here (rmw_fastrtps_cpp 8.4.3, Fast DDS 2.14.5): with ``LOCALHOST`` the RMW
  adds transports of its own on top of the profile, and every participant then binds a
  UDP socket on the host's eth0 address and one on 0.0.0.0; with ``SYSTEM_DEFAULT``
  (or ``SUBNET``) and the profile, every socket is bound to 127.0.0.1
  (``test/test_ros_dds.py`` checks this on the running nodes);
* ``FASTRTPS_DEFAULT_PROFILES_FILE`` = ``config/fastdds_localhost.xml``: builtin
  transports off, shared memory + UDPv4 whitelisted to 127.0.0.1, unicast discovery
  to 127.0.0.1 only (Fast DDS otherwise multicasts discovery on every interface);
* ``RMW_IMPLEMENTATION=rmw_fastrtps_cpp`` (the only RMW in the PyPI wheels);
* a fresh ``ROS_DOMAIN_ID`` per run, so concurrent runs and tests never see each other.

Pure Python, no rclpy: call :func:`apply_in_process` *before* ``rclpy.init()`` and pass
:func:`child_env` to every child process.
"""

from __future__ import annotations

import os
import random
import sys
from pathlib import Path
from typing import Mapping

PROFILE_NAME = "fastdds_localhost.xml"

#: See the module docstring: ``LOCALHOST`` makes the RMW bind non-loopback sockets.
DISCOVERY_RANGE = "SYSTEM_DEFAULT"

#: Domain ids handed out by :func:`fresh_domain_id`. Fast DDS maps domain d to UDP port
#: 7400 + 250·d (+ offsets), valid up to d = 232; 0 (everyone's default) is avoided.
DOMAIN_RANGE = (1, 200)


def config_dir() -> Path:
    """The ``config/`` folder: the source checkout's if it has one, else the install's
    ``<prefix>/share/iiwa_rl/config``."""
    here = Path(__file__).resolve().parents[1] / "config"
    if (here / PROFILE_NAME).is_file():
        return here
    for prefix in [sys.prefix, *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)]:
        candidate = Path(prefix) / "share" / "iiwa_rl" / "config"
        if prefix and (candidate / PROFILE_NAME).is_file():
            return candidate
    raise FileNotFoundError(
        f"cannot find iiwa_rl's config/{PROFILE_NAME} in the source tree or under "
        f"{sys.prefix}/share/iiwa_rl; reinstall with scripts/setup.sh"
    )


def profile_path() -> Path:
    """The loopback-only Fast DDS profile shipped in ``config/``."""
    return config_dir() / PROFILE_NAME


def fresh_domain_id(rng: random.Random | None = None) -> int:
    """A random domain id in :data:`DOMAIN_RANGE` (one per run)."""
    return (rng or random.SystemRandom()).randint(*DOMAIN_RANGE)


def dds_settings(domain_id: int) -> dict[str, str]:
    """The environment variables that pin DDS to this host on domain ``domain_id``."""
    if not isinstance(domain_id, int) or not 0 <= domain_id <= 232:
        raise ValueError(f"domain_id must be an integer in 0..232, got {domain_id!r}")
    return {
        "ROS_DOMAIN_ID": str(domain_id),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": DISCOVERY_RANGE,
        "ROS_LOCALHOST_ONLY": "",  # deprecated in Jazzy; never mix it with the above
        "FASTRTPS_DEFAULT_PROFILES_FILE": str(profile_path()),
        "FASTDDS_DEFAULT_PROFILES_FILE": str(profile_path()),
        "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp",
        "AMENT_PREFIX_PATH": _ament_prefix_path(),
    }


def child_env(domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """``base`` (default: ``os.environ``) with the DDS settings for ``domain_id``;
    ``ROS_LOCALHOST_ONLY`` is removed (Jazzy warns when it is set with the new range)."""
    env = dict(os.environ if base is None else base)
    env.update(dds_settings(domain_id))
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def apply_in_process(domain_id: int | None = None) -> int:
    """Set the DDS settings in this process (before ``rclpy.init``); returns the domain id.

    Without ``domain_id`` the one already in ``ROS_DOMAIN_ID`` is kept (a node started
    by ``iiwa-rl up`` or a test inherits its parent's), else 0, the ROS default, so a
    node started by hand finds the others started by hand.
    """
    if domain_id is None:
        current = os.environ.get("ROS_DOMAIN_ID", "").strip()
        domain_id = int(current) if current.isdigit() else 0
    for key, value in dds_settings(domain_id).items():
        if key == "ROS_LOCALHOST_ONLY":
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
    return domain_id


def _ament_prefix_path() -> str:
    parts = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in parts:
        parts.insert(0, sys.prefix)
    return os.pathsep.join(parts)
