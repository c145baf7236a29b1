"""Recorder and replayer over real DDS between real processes (loopback only).

Each test module draws a fresh ROS_DOMAIN_ID; every process gets the loopback Fast DDS
profile (``iiwa_rl_sim.ros.dds``). Waits are on process output or exit, with timeouts.
"""

from __future__ import annotations

import json
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from iiwa_rl_policy import bag
from iiwa_rl_policy.cli import main as cli
from iiwa_rl_sim.ros import dds
from rosutil import bound_sockets

HELPERS = Path(__file__).parent / "ros_helpers"


class Proc:
    """A child process whose stdout lines are collected by a thread (never blocks a test)."""

    def __init__(self, args, env):
        self.args = args
        self.p = subprocess.Popen([sys.executable, *args], stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True, env=env)
        self.lines: "queue.Queue[str]" = queue.Queue()
        self.seen: list[str] = []
        self._pump_thread = threading.Thread(target=self._pump, daemon=True)
        self._pump_thread.start()

    def _pump(self):
        for line in self.p.stdout:
            self.lines.put(line.rstrip("\n"))

    def wait_for(self, predicate, timeout: float) -> str:
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                raise AssertionError(f"timeout waiting on {self.args}; output so far: {self.seen}")
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                continue
            self.seen.append(line)
            if predicate(line):
                return line

    def wait_exit(self, timeout: float) -> int:
        try:
            rc = self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            rc = None
        if rc is not None:
            self._pump_thread.join(timeout=5)  # its stdout closed: the pump has every line
        while not self.lines.empty():
            self.seen.append(self.lines.get())
        if rc is None:
            raise AssertionError(f"{self.args} still running after {timeout} s; its output: {self.seen}")
        return rc

    def stop(self):
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait(timeout=10)


@pytest.fixture(scope="module")
def ros_env():
    env = dds.child_environment()
    repo = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = repo + (":" + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


@pytest.fixture
def procs():
    started: list[Proc] = []
    yield started
    for p in started:
        p.stop()


def _published(proc: Proc, timeout: float = 40.0) -> dict:
    line = proc.wait_for(lambda l: l.startswith("{"), timeout)
    data = json.loads(line)
    assert "published" in data, data
    return data["published"]


def test_killed_recorder_leaves_a_recoverable_bag(tmp_path, ros_env, procs, capsys):
    path = tmp_path / "killed"
    rec = Proc(["-m", "iiwa_rl_policy.bag.recorder", str(path), "--topics", "/joint_states"], ros_env)
    procs.append(rec)
    rec.wait_for(lambda l: "writing" in l, 30)
    pub = Proc([str(HELPERS / "publisher.py"), "--rate", "240", "--duration", "3.0",
                "--progress-every", "24"], ros_env)
    procs.append(pub)
    rec.wait_for(lambda l: "recording /joint_states" in l, 30)
    # DDS stays on this host: every UDP socket of both participants is bound to 127.0.0.1
    for proc in (rec, pub):
        sockets = [(proto, local.split(":")[0]) for proto, local in bound_sockets(proc.p.pid) if proto.startswith("udp")]
        assert sockets and all(s == ("udp", "0100007F") for s in sockets), sockets
    # kill the recorder mid-stream, 2 s (480 messages) into the publication
    pub.wait_for(lambda l: l.startswith('{"progress"') and json.loads(l)["progress"] >= 480, 40)
    rec.p.send_signal(signal.SIGKILL)
    assert rec.wait_exit(10) == -signal.SIGKILL
    n = 480

    assert not (path / "metadata.yaml").exists()
    assert cli.main(["bag-info", str(path)]) == 2
    assert "--recover" in capsys.readouterr().err
    assert cli.main(["bag-info", str(path), "--recover"]) == 0
    assert "recovered" in capsys.readouterr().out

    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(path) as r:
        seqs = [int(store.deserialize_cdr(raw, c.msgtype).header.frame_id) for c, _, raw in r.messages()]
    # complete chunks hold a gap-free prefix of what was published, lacking at most ~1 s
    assert seqs == list(range(len(seqs)))
    assert n - 240 <= len(seqs) <= n + 24, (n, len(seqs))  # +24: published while we killed


def test_late_recorder_gets_the_latched_goal(tmp_path, ros_env, procs):
    """A recorder started after /curriculum/goal was published still records it
    (transient-local publisher -> transient-local subscription)."""
    pub = Proc([str(HELPERS / "publisher.py"), "--extras", "--wait", "0", "--duration", "30",
                "--progress-every", "24"], ros_env)
    procs.append(pub)
    pub.wait_for(lambda l: l.startswith('{"progress"'), 40)  # the goal went out before this
    path = tmp_path / "late"
    rec = Proc(["-m", "iiwa_rl_policy.bag.recorder", str(path), "--topics", "/curriculum/goal",
                "--duration", "30"], ros_env)
    procs.append(rec)
    rec.wait_for(lambda l: "first message on /curriculum/goal" in l, 30)
    rec.p.send_signal(signal.SIGTERM)
    assert rec.wait_exit(20) == 0, rec.seen
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(path) as r:
        goals = [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in r.messages()]
    assert len(goals) == 1 and goals[0].point.y == pytest.approx(-0.1)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, ros_env):
    """A bag recorded from the publisher helper with all stack-like topics, closed by SIGTERM."""
    path = tmp_path_factory.mktemp("rec") / "stack"
    rec = Proc(["-m", "iiwa_rl_policy.bag.recorder", str(path)], ros_env)
    pub = Proc([str(HELPERS / "publisher.py"), "--extras", "--duration", "1.5"], ros_env)
    try:
        rec.wait_for(lambda l: "writing" in l, 30)
        counts = _published(pub)
        rec.p.send_signal(signal.SIGTERM)
        rc = rec.wait_exit(20)
    finally:
        pub.stop()
        rec.stop()
    return path, counts, rc, rec.seen


def test_recorder_records_every_topic_and_closes_on_sigterm(recorded, capsys):
    path, counts, rc, output = recorded
    assert rc == 0, output
    assert any(l.startswith("record: closed") for l in output)
    store = get_typestore(Stores.ROS2_JAZZY)
    got: dict[str, int] = {}
    with Reader(path) as r:
        types = {c.topic: c.msgtype for c in r.connections}
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in r.connections}
        for c, _, raw in r.messages():
            store.deserialize_cdr(raw, c.msgtype)  # every message decodes
            got[c.topic] = got.get(c.topic, 0) + 1
    assert types == {"/joint_states": "sensor_msgs/msg/JointState", "/clock": "rosgraph_msgs/msg/Clock",
                     "/effort_controller/commands": "std_msgs/msg/Float64MultiArray",
                     "/curriculum/goal": "geometry_msgs/msg/PointStamped"}
    assert got == counts  # reliable, matched before the first message, drained on close
    # publish time = the writer's source timestamp: before the receive time, by DDS latency
    sent = [(m.publish_time_ns, m.log_time_ns) for m in bag.read_messages(path, ["/joint_states"])]
    lag_ms = sorted((log - pub) / 1e6 for pub, log in sent)
    assert lag_ms[0] >= 0 and lag_ms[len(lag_ms) // 2] > 0, lag_ms[:5]
    assert lag_ms[len(lag_ms) // 2] < 1000, lag_ms[len(lag_ms) // 2]
    assert qos["/curriculum/goal"].durability.name == "TRANSIENT_LOCAL"
    assert cli.main(["bag-info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "/joint_states" in out and str(counts["/joint_states"]) in out


def _replay_into_subscriber(path, topic, typ, ros_env, procs, tmp_path, *extra):
    expected = list(bag.read_messages(path, [topic]))
    out = tmp_path / f"received_{len(procs)}.json"
    # matched on both sides before the first message: the replayer waits for its writer to
    # see the reader, then (paused) for the reader to see the writer and resume it
    sub = Proc([str(HELPERS / "subscriber.py"), topic, typ, "--count", str(len(expected)),
                "--timeout", "30", "--out", str(out), "--resume", "/iiwa_rl_replayer/resume"], ros_env)
    procs.append(sub)
    sub.wait_for(lambda l: l == "ready", 30)
    rep = Proc(["-m", "iiwa_rl_policy.bag.replayer", str(path), "--topics", topic,
                "--wait-for-subscribers", "20", "--start-paused", *extra], ros_env)
    procs.append(rep)
    sub.wait_for(lambda l: l == "resumed", 30)
    assert rep.wait_exit(60) == 0, rep.seen
    assert any("done:" in l for l in rep.seen)
    assert sub.wait_exit(40) == 0, sub.seen
    received = json.loads(out.read_text())["received"]
    return expected, [(t, bytes.fromhex(h)) for t, h in received]


# Timing bounds (ms) on each message's receive time against the bag's schedule, both replays.
# Idle: p90 < 10 ms, max < 60 ms. At load 3.6 on 2 cores (a study run, an SBX run and the test)
# the 2x replay's p90 was 21.7 ms (a 20 ms bound failed 1 run in 5), so the bounds sit well above
# that; they still fail a replay that ignores time or rate: the bag spans 1.5 s (0.75 s at 2x),
# so a burst or an unscaled replay is off by hundreds of ms.
P90_MS, MAX_MS = 50.0, 250.0


def _timing_errors_ms(expected, received, rate=1.0):
    r = np.array([t for t, _ in received], dtype=np.float64)
    l = np.array([m.log_time_ns for m in expected], dtype=np.float64)
    e = ((r - r[0]) - (l - l[0]) / rate) / 1e6
    return e - np.median(e)


@pytest.mark.timing
def test_replay_republishes_same_bytes_with_recorded_timing(recorded, ros_env, procs, tmp_path):
    path = recorded[0]
    expected, received = _replay_into_subscriber(
        path, "/joint_states", "sensor_msgs/msg/JointState", ros_env, procs, tmp_path)
    assert [d for _, d in received] == [m.data for m in expected]
    err = np.abs(_timing_errors_ms(expected, received))
    assert np.percentile(err, 90) < P90_MS and err.max() < MAX_MS, (np.percentile(err, 90), err.max())


@pytest.mark.timing
def test_replay_rate_scales_time(recorded, ros_env, procs, tmp_path):
    path = recorded[0]
    expected, received = _replay_into_subscriber(
        path, "/effort_controller/commands", "std_msgs/msg/Float64MultiArray", ros_env, procs,
        tmp_path, "--rate", "2", "--quiet")
    assert [d for _, d in received] == [m.data for m in expected]
    span_bag = (expected[-1].log_time_ns - expected[0].log_time_ns) / 1e9
    span_rx = (received[-1][0] - received[0][0]) / 1e9
    assert span_rx == pytest.approx(span_bag / 2, rel=0.05, abs=0.02)
    err = np.abs(_timing_errors_ms(expected, received, rate=2.0))
    assert np.percentile(err, 90) < P90_MS and err.max() < MAX_MS, (np.percentile(err, 90), err.max())


def test_replay_rejects_unknown_topic_and_incomplete_bag(recorded, tmp_path, capsys):
    assert cli.main(["replay", str(recorded[0]), "--topics", "/nope"]) == 2
    assert "/nope" in capsys.readouterr().err
    broken = tmp_path / "b"
    broken.mkdir()
    (broken / "b_0.mcap").write_bytes(bag.MCAP_MAGIC)
    assert cli.main(["replay", str(broken)]) == 2
    assert "--recover" in capsys.readouterr().err
