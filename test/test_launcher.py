"""How the launcher finds a node's program: the installed executable, else its module."""

import sys

import pytest

from iiwa_rl_sim.ros import launcher


@pytest.mark.parametrize("node", sorted(launcher.NODES))
def test_installed_executable_is_preferred(tmp_path, node):
    pkg, exe, _ = launcher.NODES[node]
    path = tmp_path / "lib" / pkg / exe
    path.parent.mkdir(parents=True)
    path.write_text("#!/usr/bin/env python3\n")
    assert launcher.node_program(node, prefix=str(tmp_path)) == [sys.executable, str(path)]


@pytest.mark.parametrize("node", sorted(launcher.NODES))
def test_without_lib_executables_the_module_runs(tmp_path, node):
    """An editable install (pip install -e .) has no <prefix>/lib/<pkg>/<exe>."""
    argv = launcher.node_command(node, {"seed": 3}, prefix=str(tmp_path))
    module = launcher.node_module(node)
    assert argv[:3] == [sys.executable, "-m", module] and module.startswith(launcher.NODES[node][0] + ".")
    assert argv[3:6] == ["--ros-args", "--params-file", str(launcher.config_dir() / launcher.NODES[node][2])]
    assert argv[-2:] == ["-p", "seed:=3"]


def test_neither_executable_nor_module_says_what_to_do(tmp_path, monkeypatch):
    monkeypatch.setitem(launcher.NODES, "ghost", ("iiwa_rl_no_such_pkg", "ghost_node", "sim.yaml"))
    with pytest.raises(FileNotFoundError, match=r"is not installed; run scripts/setup.sh; nor is its module "
                                                r"iiwa_rl_no_such_pkg\.ghost_node importable"):
        launcher.node_program("ghost", prefix=str(tmp_path))


def test_the_module_fallback_really_runs_the_node(tmp_path, domain_id, probe):
    """The sim node started through the fallback (a prefix with no lib/) publishes."""
    from sensor_msgs.msg import JointState

    got = []
    probe.node.create_subscription(JointState, "joint_states", got.append, 10)
    argv = launcher.node_command("sim", prefix=str(tmp_path / "empty_prefix"))
    assert argv[1] == "-m"
    proc = launcher.start(argv, domain_id, tmp_path / "sim.log")
    try:
        probe.wait_for(lambda: len(got) > 10 or proc.poll() is not None, 60, "/joint_states from python -m iiwa_rl_sim.sim_node")
        assert proc.poll() is None, (tmp_path / "sim.log").read_text()
    finally:
        codes = launcher.stop([proc])
    log = (tmp_path / "sim.log").read_text()
    assert codes == [0] and "Traceback" not in log and "error" not in log.lower(), log
