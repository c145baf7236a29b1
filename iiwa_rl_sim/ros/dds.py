"""Keep DDS on this host: the environment every iiwa_rl process runs ROS 2 under.

Fast DDS multicasts discovery on every interface by default (docs/ros.md). Every node, tool and
test therefore runs with

- ``ROS_AUTOMATIC_DISCOVERY_RANGE`` = ``DISCOVERY_RANGE`` (see there: ``SYSTEM_DEFAULT``, so
  that the profile below is the only transport configuration);
- a fresh ``ROS_DOMAIN_ID`` per run (random in ``DOMAIN_ID_RANGE``), so parallel runs and
  other users on the machine do not see each other's topics;
- the Fast DDS profile ``config/fastdds_loopback.xml`` (``FASTRTPS_DEFAULT_PROFILES_FILE``):
  shared memory + UDPv4 bound to 127.0.0.1 only, builtin transports off, unicast discovery
  to 127.0.0.1.

``ros_environment()`` gives these variables, ``child_environment()`` a whole environment
for a child process; ``apply_ros_environment()`` sets them in this process (call it before
``rclpy.init``). ``clean_stale_shm()`` removes the shared-memory files of dead Fast DDS
processes (a ``kill -9`` leaves them in ``/dev/shm``). This module does not import rclpy.
"""

from __future__ import annotations

import fcntl
import os
import random
import re
import sys
import time
from pathlib import Path
from typing import Iterable, Mapping, MutableMapping
from xml.etree import ElementTree

PROFILE_NAME = "fastdds_loopback.xml"

#: ``ROS_AUTOMATIC_DISCOVERY_RANGE``. Measured here (Jazzy, rmw_fastrtps, Fast DDS 2.14,
#: strace + /proc/net/udp): with ``LOCALHOST`` *and* the loopback profile, rmw_fastrtps adds
#: a second UDPv4 transport of its own: each participant also binds a socket to 0.0.0.0 and
#: one to the eth0 address, and sends every packet twice (both copies to 127.0.0.1).
#: With ``SYSTEM_DEFAULT`` ("leave the middleware's settings alone") and the profile, every
#: socket is bound to 127.0.0.1, each packet goes once, discovery takes ~0.1 s. Both keep all
#: traffic on 127.0.0.1; only the latter binds nothing but loopback (+ SHM). The profile is
#: checked to exist and parse before it is handed out, since without it SYSTEM_DEFAULT
#: would mean Fast DDS's multicast defaults.
DISCOVERY_RANGE = "SYSTEM_DEFAULT"

#: Domain ids drawn for a fresh run. Linux's ephemeral ports start at 32768; with the
#: profile's 32 participants per domain, ids up to 101 keep every DDS port below that.
DOMAIN_ID_RANGE = (1, 101)


#: Removed from the environment: a discovery server elsewhere, and the deprecated
#: ``ROS_LOCALHOST_ONLY`` (Jazzy warns about it and it would fight the discovery range).
_UNSET = ("ROS_DISCOVERY_SERVER", "ROS_LOCALHOST_ONLY")


class DdsConfigError(RuntimeError):
    """The loopback profile cannot be found, or a domain id is out of range."""


def profile_path() -> Path:
    """The loopback Fast DDS profile: the source tree's ``config/``, else the installed one
    under ``<prefix>/share/iiwa_rl/config/``."""
    from iiwa_rl_sim.paths import config_dir

    try:
        candidates = [config_dir() / PROFILE_NAME]
    except FileNotFoundError as exc:
        raise DdsConfigError(str(exc)) from exc
    for path in candidates:
        if path.is_file():
            try:
                root = ElementTree.parse(path).getroot()
            except ElementTree.ParseError as exc:
                raise DdsConfigError(f"{path}: not valid XML ({exc})") from exc
            if not root.tag.endswith("dds"):
                raise DdsConfigError(f"{path}: not a Fast DDS profile (root <{root.tag}>)")
            return path
    raise DdsConfigError(
        f"Fast DDS loopback profile not found (looked in {', '.join(map(str, candidates))}); "
        "reinstall the package (bash scripts/setup.sh)"
    )


#: Lock files of the domain ids held on this host (one per id, ``flock``-ed by its holder).
LOCK_DIR = Path(os.environ.get("IIWA_RL_DOMAIN_LOCKS", "/tmp/iiwa-rl-domains"))
_HELD: dict[int, int] = {}  # domain id -> fd of its locked file


def fresh_domain_id() -> int:
    """A domain id in ``DOMAIN_ID_RANGE`` that no other process on this host holds.

    Drawn at random (OS entropy, not the seeded ``random``) and *reserved*: an exclusive
    ``flock`` on ``LOCK_DIR/<id>.lock``, held by this process until
    :func:`release_domain_id` or its exit (the kernel drops the lock of a dead process,
    even after ``kill -9``). So two test runs, a study and ``iiwa-rl up`` on one machine
    never share a domain — a shared one mixes their topics (a lock-step reply from the
    other run's sim node, a curriculum node at another stage). Children do not inherit
    the lock; the parent holds it for them."""
    import fcntl

    lo, hi = DOMAIN_ID_RANGE
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    try:
        os.chmod(LOCK_DIR, 0o1777)  # other users' runs share the ids (sticky, like /tmp)
    except OSError:
        pass
    ids = list(range(lo, hi + 1))
    random.SystemRandom().shuffle(ids)
    for domain_id in ids:
        if domain_id in _HELD:
            continue
        fd = os.open(LOCK_DIR / f"{domain_id}.lock", os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        _HELD[domain_id] = fd
        return domain_id
    raise DdsConfigError(f"every DDS domain id in {lo}..{hi} is held by another process on this host")


def release_domain_id(domain_id: int) -> None:
    """Give back a domain id reserved by :func:`fresh_domain_id` (no-op if not held)."""
    fd = _HELD.pop(int(domain_id), None)
    if fd is not None:
        os.close(fd)  # closing the file drops the flock


def _check_domain_id(domain_id: int) -> int:
    domain_id = int(domain_id)
    if not 0 <= domain_id <= 232:
        raise DdsConfigError(f"ROS_DOMAIN_ID must be in 0..232, got {domain_id}")
    return domain_id


def ros_environment(
    domain_id: int | None = None, discovery_range: str = DISCOVERY_RANGE
) -> dict[str, str]:
    """Environment variables that confine ROS 2 / Fast DDS to this host.

    Args:
        domain_id: ``ROS_DOMAIN_ID`` to use; ``None`` draws a fresh one.
        discovery_range: ``ROS_AUTOMATIC_DISCOVERY_RANGE`` (``SYSTEM_DEFAULT`` or
            ``LOCALHOST``; see ``DISCOVERY_RANGE`` for why the default).

    Returns:
        ``{name: value}`` to merge into a child process's environment.
    """
    if discovery_range not in ("SYSTEM_DEFAULT", "LOCALHOST"):
        raise DdsConfigError(f"discovery_range must be SYSTEM_DEFAULT or LOCALHOST, got {discovery_range!r}")
    domain_id = fresh_domain_id() if domain_id is None else _check_domain_id(domain_id)
    profile = str(profile_path())
    return {
        "ROS_DOMAIN_ID": str(domain_id),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": discovery_range,
        "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp",
        "FASTRTPS_DEFAULT_PROFILES_FILE": profile,
        "FASTDDS_DEFAULT_PROFILES_FILE": profile,
        # No static peers on other hosts, and no discovery server.
        "ROS_STATIC_PEERS": "",
        # The wheels install an ament index under the venv, but nothing points at it.
        "AMENT_PREFIX_PATH": _ament_prefix_path(),
    }


def apply_ros_environment(
    domain_id: int | None = None, environ: MutableMapping[str, str] | None = None
) -> int:
    """Set the loopback environment in this process (before ``rclpy.init``).

    Args:
        domain_id: ``ROS_DOMAIN_ID``; ``None`` keeps one already set in the environment
            (a run started by ``iiwa-rl up`` or a test passes its id down that way) and
            otherwise uses 0, ROS's default, so nodes started by hand (``ros2 run`` in
            several terminals) find each other.
        environ: the mapping to update (default ``os.environ``).

    Returns:
        The domain id in effect.
    """
    environ = os.environ if environ is None else environ
    if domain_id is None:
        current = environ.get("ROS_DOMAIN_ID", "").strip()
        domain_id = int(current) if current.isdigit() else 0
    env = ros_environment(domain_id)
    environ.update(env)
    for name in _UNSET:
        environ.pop(name, None)
    return int(env["ROS_DOMAIN_ID"])


def child_environment(
    domain_id: int | None = None, base: Mapping[str, str] | None = None
) -> dict[str, str]:
    """``base`` (default ``os.environ``) plus ``ros_environment(domain_id)``."""
    env = dict(os.environ if base is None else base)
    env.update(ros_environment(domain_id))
    for name in _UNSET:
        env.pop(name, None)
    return env


def _ament_prefix_path() -> str:
    parts = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in parts:
        parts.insert(0, sys.prefix)
    return os.pathsep.join(parts)


# ---------------------------------------------------------------------- shared memory
#: Where Fast DDS keeps its shared memory on Linux (boost.interprocess: POSIX shm).
SHM_DIR = Path("/dev/shm")

#: A lock file younger than this is never probed: Fast DDS creates a lock file and takes
#: its lock in one go, so an old unlocked one is a dead owner's, never one being set up.
SHM_MIN_AGE_S = 10.0

_SEGMENT_LOCK = re.compile(r"^fastrtps_[0-9a-z]{16}_el$")  # + the segment fastrtps_<id>
_PORT_LOCK = re.compile(r"^fastrtps_port\d{1,5}_(el|sl)$")  # + fastrtps_port<N>, sem.fastrtps_port<N>_mutex
_DATASHARING = re.compile(r"^fast_datasharing_[0-9a-f.]+_[0-9a-f.]+$")  # no lock file


def _files_in_use(shm_dir: Path) -> tuple[set[str], bool]:
    """Names of the files in ``shm_dir`` that a live process has open or mapped (from
    /proc/<pid>/fd and /proc/<pid>/maps), and whether every process could be read."""
    used: set[str] = set()
    complete = True
    prefix = str(shm_dir).rstrip("/") + "/"
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            for fd in os.scandir(f"/proc/{entry.name}/fd"):
                try:
                    target = os.readlink(fd.path)
                except OSError:
                    continue
                if target.startswith(prefix):
                    used.add(target[len(prefix):].split(" ", 1)[0])
            with open(f"/proc/{entry.name}/maps") as maps:
                for line in maps:
                    at = line.find(prefix)
                    if at >= 0:
                        used.add(line[at + len(prefix):].rstrip("\n").split(" ", 1)[0])
        except FileNotFoundError:
            continue  # exited meanwhile
        except PermissionError:
            complete = False
    return used, complete


def _unlocked(path: Path) -> bool:
    """True if nobody holds a flock on ``path`` (Fast DDS's owner and listeners do, for as
    long as they live: the kernel drops it when they die). Probes with a non-blocking
    exclusive lock, released at once, as ``fastdds shm clean`` does."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return True
    finally:
        os.close(fd)


def stale_shm_files(shm_dir: Path = SHM_DIR, min_age: float = SHM_MIN_AGE_S,
                    now: float | None = None, only: Iterable[str] | None = None) -> list[list[Path]]:
    """Fast DDS shared-memory files of dead processes, in groups to remove together.

    The liveness rules (Fast DDS 2.x, ``RobustExclusiveLock`` / ``RobustSharedLock`` and
    ``fastdds shm clean``): a segment ``fastrtps_<16 chars>`` belongs to the process that
    holds an exclusive flock on ``fastrtps_<id>_el``; a port ``fastrtps_port<N>`` is in use
    while a listener holds a flock on ``fastrtps_port<N>_el`` or ``_sl`` (and has the
    semaphore ``sem.fastrtps_port<N>_mutex``); data-sharing segments
    ``fast_datasharing_<guid>_<entity>`` have no lock file. A group is stale only if all of:

    * it is ours (same uid) and its lock file (or, without one, the segment) is older
      than ``min_age`` s;
    * no live process has any of its files open or mapped (``/proc/*/fd``, ``/proc/*/maps``;
      a lock-less data-sharing segment is only judged if every process could be read);
    * its lock file, if it has one, is not locked by anyone.

    ``only`` restricts the search to groups holding one of these file names (tests).
    """
    now = time.time() if now is None else now
    try:
        names = set(os.listdir(shm_dir))
    except FileNotFoundError:
        return []
    candidates: list[tuple[str, list[str]]] = []  # (the file whose age and lock decide, the group)
    for name in names:
        if _SEGMENT_LOCK.match(name):
            candidates.append((name, [name[:-3], name]))
        elif _PORT_LOCK.match(name):
            port = name[:-3]
            candidates.append((name, [port, name, f"sem.{port}_mutex"]))
        elif _DATASHARING.match(name):
            candidates.append((name, [name]))
    if only is not None:
        wanted = set(only)
        candidates = [(key, group) for key, group in candidates if wanted.intersection(group)]
    if not candidates:
        return []
    in_use, complete = _files_in_use(shm_dir)
    uid = os.getuid()
    stale = []
    for key, group in candidates:
        path = shm_dir / key
        try:
            st = path.stat()
        except FileNotFoundError:
            continue
        if st.st_uid != uid or now - st.st_mtime < min_age:
            continue
        if any(f in in_use for f in group):
            continue
        locked_kind = key.endswith(("_el", "_sl"))
        if locked_kind and not _unlocked(path):
            continue
        if not locked_kind and not complete:
            continue
        stale.append([shm_dir / f for f in group if f in names])
    return stale


def clean_stale_shm(shm_dir: Path = SHM_DIR, min_age: float = SHM_MIN_AGE_S,
                    only: Iterable[str] | None = None) -> list[Path]:
    """Remove the Fast DDS shared-memory files of dead processes (:func:`stale_shm_files`,
    same arguments); returns the paths removed. A live process's files are never touched.
    Call it before starting a run: a node killed with SIGKILL leaves its ~0.5 MB segment
    behind, and nothing else removes it until a live peer notices."""
    removed = []
    for group in stale_shm_files(shm_dir, min_age, only=only):
        for path in _segment_first(group):
            try:
                path.unlink()
                removed.append(path)
            except FileNotFoundError:
                pass
            except OSError:
                break  # not ours to remove after all: leave the rest of the group
    return removed


def _segment_first(group: Iterable[Path]) -> list[Path]:
    """The data files before their lock file, so the group never looks alive half-removed."""
    return sorted(group, key=lambda p: p.name.endswith(("_el", "_sl")))
