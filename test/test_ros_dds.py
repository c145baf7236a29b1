"""DDS stays on this host: the profile, the environment, and what running nodes bind."""

import os
import xml.etree.ElementTree as ET

import pytest

from iiwa_rl_sim.ros import dds
from rosutil import bound_sockets, fd_targets, is_loopback

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_profile_is_loopback_and_shm_only():
    root = ET.parse(dds.profile_path()).getroot()
    types = [t.text for t in root.iterfind(".//f:transport_descriptor/f:type", NS)]
    assert sorted(types) == ["SHM", "UDPv4"]
    assert [a.text for a in root.iterfind(".//f:interfaceWhiteList/f:address", NS)] == ["127.0.0.1"]
    assert root.find(".//f:participant/f:rtps/f:useBuiltinTransports", NS).text == "false"
    addresses = {a.text for a in root.iterfind(".//f:locator/f:udpv4/f:address", NS)}
    assert addresses == {"127.0.0.1"}
    assert root.find(".//f:participant", NS).get("is_default_profile") == "true"
    assert root.find(".//f:multicastLocatorList", NS) is None


def test_child_environment_sets_everything():
    env = dds.child_environment(42, {"ROS_LOCALHOST_ONLY": "1", "PATH": "/bin"})
    assert env["ROS_DOMAIN_ID"] == "42" and env["PATH"] == "/bin"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(dds.profile_path())
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == dds.DISCOVERY_RANGE
    assert "ROS_LOCALHOST_ONLY" not in env
    with pytest.raises(dds.DdsConfigError):
        dds.child_environment(300)


def test_running_nodes_and_this_process_bind_only_loopback(stack, probe):
    from sensor_msgs.msg import JointState

    from std_msgs.msg import Int32

    from iiwa_rl_sim.ros.qos import LATCHED_QOS

    got, stages = [], []
    probe.node.create_subscription(JointState, "joint_states", got.append, 10)
    probe.node.create_subscription(Int32, "/curriculum/stage", stages.append, LATCHED_QOS)
    sim = stack.start("sim")
    cur = stack.start("curriculum")
    # both nodes are participants once they have sent something (a loaded machine can take
    # seconds to import one): the sim's samples, the curriculum node's latched stage
    probe.wait_for(lambda: len(got) > 5, 60, "/joint_states from the sim node")
    probe.wait_for(lambda: stages, 60, "/curriculum/stage from the curriculum node")
    for proc in (sim, cur, None):
        pid = os.getpid() if proc is None else proc.pid
        socks = bound_sockets(pid)
        assert socks, f"pid {pid} has no inet socket: not a DDS participant?"
        bad = [s for s in socks if not is_loopback(*s)]
        assert not bad, f"pid {pid} bound non-loopback sockets {bad}"
    # the participants also use shared memory (Fast DDS SHM segments in /dev/shm)
    maps = open(f"/proc/{sim.pid}/maps").read()
    assert "/dev/shm/fastrtps_" in maps, "no Fast DDS shared-memory segment mapped"


def test_the_check_would_catch_a_wildcard_bind():
    assert not is_loopback("udp", "00000000:1B58")  # 0.0.0.0
    assert not is_loopback("udp", "020200C0:1B58")  # 192.0.2.2
    assert is_loopback("udp", "0100007F:1B58")


def test_domain_ids_are_reserved_on_the_host(subprocess_env):
    """Two processes never draw the same domain id while the first holds it (parallel
    test runs shared domains and saw each other's nodes); released, it is free again."""
    import subprocess
    import sys

    from iiwa_rl_sim.ros import dds

    mine = dds.fresh_domain_id()
    code = ("from iiwa_rl_sim.ros import dds; lo, hi = dds.DOMAIN_ID_RANGE; "
            "ids = set()\n"
            "try:\n    [ids.add(dds.fresh_domain_id()) for _ in range(hi - lo + 1)]\n"
            "except dds.DdsConfigError:\n    pass\n"
            f"print({mine} in ids)")
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=subprocess_env)
        assert out.stdout.strip() == "False", out.stderr
    finally:
        dds.release_domain_id(mine)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=subprocess_env)
    assert out.stdout.strip() == "True", out.stderr


def _shm_files_of(pid: int) -> set[str]:
    """The /dev/shm file names process ``pid`` has open or mapped."""
    names = {t[len("/dev/shm/"):] for t in fd_targets(pid) if t.startswith("/dev/shm/")}
    with open(f"/proc/{pid}/maps") as f:
        names |= {line.split("/dev/shm/", 1)[1].split()[0] for line in f if "/dev/shm/" in line}
    return names


def test_stale_shm_rules_on_a_fake_shm_dir(tmp_path, monkeypatch):
    import fcntl
    import time

    old = time.time() - 60

    def make(name, age=old):
        path = tmp_path / name
        path.write_bytes(b"x")
        os.utime(path, (age, age))
        return path

    dead = [make("fastrtps_0123456789abcdef"), make("fastrtps_0123456789abcdef_el")]
    young = [make("fastrtps_fedcba9876543210"), make("fastrtps_fedcba9876543210_el", age=time.time())]
    live = [make("fastrtps_aaaaaaaaaaaaaaaa"), make("fastrtps_aaaaaaaaaaaaaaaa_el")]
    port = [make("fastrtps_port7411"), make("fastrtps_port7411_sl"), make("sem.fastrtps_port7411_mutex")]
    sharing = [make("fast_datasharing_01.0f.1d.90.d8.ac.a8.ff.01.00.00.00_0.0.1f.3")]
    other = [make("fastrtps_not_a_segment"), make("lttng-ust-wait-6")]
    held = os.open(live[1], os.O_RDONLY)  # a live owner: holds the lock (and the file open)
    fcntl.flock(held, fcntl.LOCK_EX)
    scan = dds._files_in_use
    try:
        # a lock-less data-sharing segment counts as stale only if every process could be read
        monkeypatch.setattr(dds, "_files_in_use", lambda d: (scan(d)[0], False))
        assert sorted(map(sorted, dds.stale_shm_files(tmp_path))) == sorted([sorted(dead), sorted(port)])
        monkeypatch.setattr(dds, "_files_in_use", lambda d: (scan(d)[0], True))
        assert sorted(map(sorted, dds.stale_shm_files(tmp_path))) == sorted([sorted(dead), sorted(port), sharing])
        assert [sorted(g) for g in dds.stale_shm_files(tmp_path, only=[dead[0].name])] == [sorted(dead)]
        removed = dds.clean_stale_shm(tmp_path)
        assert sorted(removed) == sorted(dead + port + sharing)
        assert all(p.exists() for p in young + live + other)
    finally:
        os.close(held)
    monkeypatch.setattr(dds, "_files_in_use", scan)
    assert [sorted(g) for g in dds.stale_shm_files(tmp_path)] == [sorted(live)]  # its owner is gone now


def test_kill_9_leftovers_are_cleaned_and_live_segments_kept(stack, domain_id):
    """A real SIGKILL of a node leaves its Fast DDS segment; the cleaner removes exactly
    that, and leaves the segment of a live node (started beside it) alone."""
    import signal
    import time

    sim = stack.start("sim")
    live = stack.start("curriculum", {"judge": False})
    deadline = time.monotonic() + 60

    def segments(pid):
        return {n for n in _shm_files_of(pid) if n.startswith("fastrtps_")}

    while not (segments(sim.pid) and segments(live.pid)):
        assert time.monotonic() < deadline, "no Fast DDS segment appeared"
        time.sleep(0.2)
    def with_locks(names):  # a segment and its lock file, whichever of the two a process shows
        bases = {n[:-3] if n.endswith("_el") else n for n in names}
        return bases | {b + "_el" for b in bases}

    sim_files, live_files = with_locks(segments(sim.pid)), with_locks(segments(live.pid))
    time.sleep(2.5)  # older than the min_age below: never probe a lock being created
    os.kill(sim.pid, signal.SIGKILL)
    sim.wait(10)
    assert all((dds.SHM_DIR / n).exists() for n in sim_files), "the SIGKILLed node left nothing to clean"
    only = sim_files | live_files
    stale = {p.name for group in dds.stale_shm_files(min_age=2.0, only=only) for p in group}
    assert stale == sim_files, f"stale {stale}, the dead node's {sim_files}, the live node's {live_files}"
    removed = {p.name for p in dds.clean_stale_shm(min_age=2.0, only=only)}
    assert removed == sim_files
    assert not any((dds.SHM_DIR / n).exists() for n in sim_files)
    assert all((dds.SHM_DIR / n).exists() for n in live_files) and live.poll() is None
