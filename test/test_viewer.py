"""What a viewer opens: ``/robot_description``, the marker array, and ``iiwa-rl render``.

The bag is a real ``iiwa-rl up --record`` run (three nodes and the recorder over loopback
DDS); it is read back with rosbags, an independent reader, and the markers are checked
against PyBullet's own forward kinematics (not the numpy chain that drew them).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from urllib.parse import urlparse
from xml.etree import ElementTree

import numpy as np
import pytest

from iiwa_rl_sim.config import JOINT_NAMES
from iiwa_rl_sim.robot_model import OUTCOME_COLORS, robot_description

IIWA_RL = str(Path(sys.executable).parent / "iiwa-rl")


def test_robot_description_is_the_simulators_urdf_with_resolvable_meshes():
    root = ElementTree.fromstring(robot_description())
    assert root.tag == "robot"
    joints = [j.get("name") for j in root.findall("joint") if j.get("type") == "revolute"]
    assert joints == list(JOINT_NAMES)
    meshes = [m.get("filename") for m in root.iter("mesh")]
    assert len(meshes) == 16  # a visual and a collision mesh for each of the 8 links
    for uri in meshes:
        parsed = urlparse(uri)
        assert parsed.scheme == "file" and Path(parsed.path).is_file(), uri


def test_frames_follow_goals_outcomes_and_stops():
    from iiwa_rl_policy.training.recorded import Goal, Stop, frames_of

    stamps = np.arange(0, 2.0, 1 / 240)
    joints = [(int(1e9 * t), float(t), np.full(7, t)) for t in stamps]
    goal = np.array([0.5, 0.0, 0.5])
    ee = {round(float(t), 9): goal + np.array([max(0.0, 0.2 - 0.2 * t), 0, 0]) for t in stamps}  # reaches at t = 0.75
    frames = frames_of(joints, ee, [Goal(int(0.2e9), goal)], [Stop(int(1.5e9), "joint_speed")], fps=10, threshold=0.05)
    assert len(frames) == 20 and frames[0].goal is None and frames[0].episode == 0
    by_t = {round(f.stamp, 2): f for f in frames}
    assert by_t[0.5].outcome == "pending" and by_t[0.8].outcome == "reached" and by_t[1.6].outcome == "stopped"
    assert by_t[0.8].distance == pytest.approx(0.2 - 0.2 * 0.8, abs=1e-6)
    assert len(by_t[1.0].trail) > len(by_t[0.5].trail) > 0
    assert len(frames_of(joints, ee, [], [], fps=10, threshold=0.05, start=0.5, duration=0.5)) == 6
    with pytest.raises(ValueError, match="fps"):
        frames_of(joints, ee, [], [], fps=0, threshold=0.05)


@pytest.fixture(scope="module")
def stack_bag(tmp_path_factory):
    """A two-episode Stage-1 run of the scripted controller, each held 1 s at the goal, recorded."""
    tmp = tmp_path_factory.mktemp("viewer")
    out = subprocess.run([IIWA_RL, "up", "--scripted", "--episodes", "2", "--stage", "1", "--seed", "3", "--hold", "1.0",
                          "--record", str(tmp / "bag"), "--log-dir", str(tmp / "logs")],
                         capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stdout + out.stderr
    return tmp / "bag"


def _read(bag: Path, topics):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    out = {t: [] for t in topics}
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _, raw in reader.messages(connections=conns):
            out[conn.topic].append(store.deserialize_cdr(raw, conn.msgtype))
    return out


def _stamp(header) -> float:
    return round(header.stamp.sec + header.stamp.nanosec * 1e-9, 9)


def test_the_bag_holds_the_description_and_markers_that_match_pybullet(stack_bag):
    import pybullet as p

    from iiwa_rl_sim.config import SimConfig
    from iiwa_rl_sim.simulator import IiwaSimulator

    got = _read(stack_bag, ("/robot_description", "/visualization_marker_array", "/joint_states", "/curriculum/goal"))
    assert [m.data for m in got["/robot_description"]] == [robot_description()]
    arrays, joints = got["/visualization_marker_array"], {_stamp(m.header): m for m in got["/joint_states"]}
    stamps = [_stamp(a.markers[0].header) for a in arrays]
    span = max(joints) - min(joints)  # the sim time the bag holds (how much depends on start-up timing)
    assert span >= 2.0 and len(arrays) >= 0.9 * 30 * span, (len(arrays), span)  # 30 Hz of sim time (76 over 2.61 s seen)
    gaps = np.diff(stamps)
    assert np.all(gaps > 0) and np.median(gaps) == pytest.approx(1 / 30, abs=1 / 240 + 1e-9)
    goals = {tuple(np.round([g.point.x, g.point.y, g.point.z], 9)) for g in got["/curriculum/goal"]}
    seen_outcomes = set()
    with IiwaSimulator(SimConfig(randomize=False)) as sim:
        for array in arrays[::7]:
            by_ns = {}
            for m in array.markers:
                assert m.header.frame_id == "world"
                by_ns.setdefault(m.ns, []).append(m)
            js = joints[_stamp(array.markers[0].header)]  # drawn from this joint state
            sim.reset(q=np.array(js.position))
            links = sorted(by_ns["arm"], key=lambda m: m.id)
            assert [m.id for m in links] == list(range(8))
            for m in links[1:]:
                s = p.getLinkState(sim.robot_id, m.id - 1, computeForwardKinematics=True, physicsClientId=sim._cid)
                pos = [m.pose.position.x, m.pose.position.y, m.pose.position.z]
                quat = np.array([m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w])
                np.testing.assert_allclose(pos, s[4], atol=1e-6)
                assert min(np.abs(quat - s[5]).max(), np.abs(quat + s[5]).max()) < 1e-6
                assert m.type == 10 and Path(urlparse(m.mesh_resource).path).is_file()  # MESH_RESOURCE
            (trail,) = by_ns["ee_trail"]
            assert trail.type == 4 and len(trail.points) >= 1  # LINE_STRIP
            if "goal" in by_ns:
                (ball,) = by_ns["goal"]
                assert ball.type == 2 and ball.scale.x == pytest.approx(0.1)  # SPHERE of radius δ = 5 cm
                assert tuple(np.round([ball.pose.position.x, ball.pose.position.y, ball.pose.position.z], 9)) in goals
                color = (ball.color.r, ball.color.g, ball.color.b, ball.color.a)
                outcome = next(k for k, v in OUTCOME_COLORS.items() if np.allclose(v, color, atol=1e-6))
                seen_outcomes.add(outcome)
    assert "reached" in seen_outcomes  # the scripted controller reaches Stage-1 goals


def test_render_writes_a_clip_whose_frames_move_and_show_the_goal(stack_bag, tmp_path):
    from PIL import Image

    clip = tmp_path / "clip.gif"
    out = subprocess.run([IIWA_RL, "render", str(stack_bag), "--out", str(clip), "--fps", "10", "--size", "160x120",
                          "--no-progress"], capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.startswith(f"wrote {clip}:")
    im = Image.open(clip)
    assert im.n_frames >= 20  # 10 fps over >= 2 s of sim time (two 1 s holds)
    frames = []
    for k in range(im.n_frames):
        im.seek(k)
        frames.append(np.asarray(im.convert("RGB"), dtype=np.int16))
    moved = [np.abs(a - b).mean() for a, b in zip(frames, frames[1:])]
    assert max(moved) > 1.0, moved  # the arm moves between frames

    def shows(frame, outcome):  # pixels of the ball's hue (the renderer shades it: compare chromaticity)
        rgb = np.array(OUTCOME_COLORS[outcome][:3])
        total = frame.sum(axis=2, keepdims=True)
        chroma = frame / np.maximum(total, 1)
        return int(((np.abs(chroma - rgb / rgb.sum()).max(axis=2) < 0.04) & (total[..., 0] > 90)).sum())

    assert max(shows(f, "reached") for f in frames) > 5 and max(shows(f, "pending") for f in frames) > 5
    # each frame shows the ball of its own outcome only: the bag's outcome per frame, as the CLI decodes it
    # (whether the recorder caught the arm before its first goal depends on start-up timing)
    from iiwa_rl_policy.cli.cmd_render import _decode
    from iiwa_rl_policy.training.recorded import frames_of

    planned = frames_of(*_decode(str(stack_bag)), 10.0, 0.05)
    assert len(planned) == len(frames)
    for f, image in zip(planned, frames):
        if f.goal is None:
            assert shows(image, "reached") == 0 and shows(image, "pending") == 0
        elif f.outcome == "pending":
            assert shows(image, "reached") == 0
        elif f.outcome == "reached":
            assert shows(image, "pending") == 0
    assert {"pending", "reached"} <= {f.outcome for f in planned}


def test_render_bad_input_is_one_line(stack_bag, tmp_path):
    for args, needle in (([str(stack_bag), "--out", str(tmp_path / "clip.txt")], ".gif or .mp4"),
                         ([str(tmp_path / "nothing"), "--out", str(tmp_path / "c.gif")], "nothing"),
                         ([str(stack_bag), "--out", str(tmp_path / "c.gif"), "--size", "10x10"], "16..4096")):
        out = subprocess.run([IIWA_RL, "render", *args], capture_output=True, text=True, timeout=120)
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1 and needle in out.stderr, out.stderr
        assert "Traceback" not in out.stderr


def test_lockstep_publishes_markers_of_its_own_goal(stack, probe):
    from std_msgs.msg import Float64MultiArray
    from visualization_msgs.msg import MarkerArray

    from iiwa_rl_sim.lockstep_wire import LockstepState, ResetRequest

    arrays, replies = [], []
    probe.node.create_subscription(MarkerArray, "/visualization_marker_array", arrays.append, 100)
    probe.node.create_subscription(Float64MultiArray, "/sim/lockstep/state",
                                   lambda m: replies.append(LockstepState.decode(m.data)), 100)
    cmd = probe.node.create_publisher(Float64MultiArray, "effort_controller/commands", 10)
    reset = probe.node.create_publisher(Float64MultiArray, "/sim/lockstep/reset", 10)
    stack.start("sim", {"mode": "lockstep", "marker_rate": 60.0})
    probe.wait_for(lambda: cmd.get_subscription_count() and reset.get_subscription_count()
                   and probe.node.count_publishers("/sim/lockstep/state")
                   and probe.node.count_publishers("/visualization_marker_array"), 60, "lock-step sim up, both ways")
    reset.publish(Float64MultiArray(data=ResetRequest(seed=9, stage=3).encode()))
    probe.wait_for(lambda: replies, 10, "reset reply")
    goal = replies[-1].goal
    for _ in range(30):  # 30 policy steps = 0.5 s of sim time: 30 arrays at 60 Hz
        n = len(replies)
        cmd.publish(Float64MultiArray(data=[0.0] * 7))
        probe.wait_for(lambda: len(replies) > n, 10, "step reply")
    probe.wait_for(lambda: len(arrays) >= 30, 10, "markers")
    balls = [m for a in arrays for m in a.markers if m.ns == "goal"]
    assert balls and all(np.allclose([b.pose.position.x, b.pose.position.y, b.pose.position.z], goal) for b in balls)
    assert len(arrays) <= 32  # at the marker rate of sim time, not the 240 Hz physics


def _layout_panels(node) -> list[str]:
    return [node] if isinstance(node, str) else _layout_panels(node["first"]) + _layout_panels(node["second"])


def test_the_rviz_config_and_the_foxglove_layout_open_the_stacks_topics():
    import json

    import yaml

    from conftest import REPO

    rviz = yaml.safe_load((REPO / "config" / "iiwa_rl.rviz").read_text())
    displays = {d["Class"]: d for d in rviz["Visualization Manager"]["Displays"]}
    assert rviz["Visualization Manager"]["Global Options"]["Fixed Frame"] == "world"  # the markers' frame_id
    assert displays["rviz_default_plugins/MarkerArray"]["Topic"]["Value"] == "/visualization_marker_array"
    model = displays["rviz_default_plugins/RobotModel"]
    assert model["Description Topic"]["Value"] == "/robot_description"
    assert model["Description Topic"]["Durability Policy"] == "Transient Local"  # the sim latches it
    fox = json.loads((REPO / "config" / "foxglove_layout.json").read_text())
    panels = _layout_panels(fox["layout"])
    assert sorted(panels) == sorted(fox["configById"])  # every panel laid out is configured, and only those
    scene = fox["configById"]["3D!iiwa"]
    assert scene["followTf"] == "world" and scene["topics"]["/visualization_marker_array"]["visible"]
    text = json.dumps(fox)
    for topic in ("/joint_states.velocity[6]", "/ee_position.point.z", "/sim/safety_stop", "/diagnostics"):
        assert topic in text


def test_the_launch_file_adds_the_viewers_that_are_installed(monkeypatch):
    """``launch`` and ``launch_ros`` are not on PyPI: the launch file runs here against
    stand-ins that record what it asks for (the real ones on a full ROS install)."""
    import runpy
    import types

    from conftest import REPO

    made = []

    class Thing:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs
            made.append(self)

    class Config(Thing):
        values = {"model": "", "policy": "sac", "seed": "0", "stage": "3", "rviz": "true"}

        def perform(self, context):
            return self.values[self.args[0]]

    installed = {"iiwa_rl": "/share/iiwa_rl", "robot_state_publisher": "/share/rsp", "tf2_ros": "/share/tf2"}

    def share(package):
        if package not in installed:
            raise LookupError(package)
        return installed[package]

    fakes = {
        "launch": types.SimpleNamespace(LaunchDescription=Thing),
        "launch.actions": types.SimpleNamespace(DeclareLaunchArgument=Thing, OpaqueFunction=Thing,
                                                SetEnvironmentVariable=Thing),
        "launch.substitutions": types.SimpleNamespace(LaunchConfiguration=Config),
        "launch_ros.actions": types.SimpleNamespace(Node=Thing),
        "ament_index_python.packages": types.SimpleNamespace(get_package_share_directory=share),
    }
    for name, module in fakes.items():
        monkeypatch.setitem(sys.modules, name, module)
    ns = runpy.run_path(str(REPO / "launch" / "iiwa_rl.launch.py"))
    description = ns["generate_launch_description"]()
    opaque = [a for a in description.args[0] if a.kwargs.get("function")]
    nodes = [n for f in opaque for n in f.kwargs["function"](None, *f.kwargs["args"])]
    by_exe = {n.kwargs["executable"]: n for n in nodes}
    assert set(by_exe) == {"sim_node", "robot_state_publisher", "static_transform_publisher"}  # no rviz2 installed
    assert by_exe["robot_state_publisher"].kwargs["parameters"] == [{"robot_description": robot_description()}]
    sim_params = by_exe["sim_node"].kwargs["parameters"][1]
    assert sim_params["effort_limiter"] is True  # the bundled model's physics, found with model:="" (the default)
    installed.pop("robot_state_publisher")
    installed["rviz2"] = "/share/rviz2"
    nodes = [n for f in opaque for n in f.kwargs["function"](None, *f.kwargs["args"])]
    assert {n.kwargs["executable"] for n in nodes} == {"sim_node", "static_transform_publisher", "rviz2"}


def test_render_writes_an_mp4_that_an_independent_decoder_reads(stack_bag, tmp_path):
    import imageio.v3 as iio

    clip = tmp_path / "clip.mp4"
    out = subprocess.run([IIWA_RL, "render", str(stack_bag), "--out", str(clip), "--fps", "10", "--size", "160x120",
                          "--duration", "2", "--no-progress"], capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stdout + out.stderr
    frames = iio.imread(clip, plugin="FFMPEG")  # FFmpeg decodes it (the encoder is ours to call, not ours to write)
    assert frames.shape[0] >= 19 and frames.shape[1:] == (120, 160, 3)
