"""DDS stays on this host: the profile, the environment, and what running nodes bind."""

import os
import xml.etree.ElementTree as ET

import pytest

from iiwa_rl_policy import dds
from rosutil import bound_sockets, is_loopback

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

    got = []
    probe.node.create_subscription(JointState, "joint_states", got.append, 10)
    sim = stack.start("sim")
    cur = stack.start("curriculum")
    probe.wait_for(lambda: len(got) > 5, 60, "/joint_states from the sim node")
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

    from iiwa_rl_policy import dds

    mine = dds.fresh_domain_id()
    code = ("from iiwa_rl_policy import dds; lo, hi = dds.DOMAIN_ID_RANGE; "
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
