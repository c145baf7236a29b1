"""The pure bag writer/reader/recovery, read back by the independent ``rosbags`` reader.

Messages are serialized by rclpy (``rclpy.serialization``; no rclpy.init, no DDS) — the
bytes a raw subscription hands the recorder — and decoded by ``rosbags`` twice: with
rosbags' own Jazzy type store, and with types parsed from *our* ``ros2msg`` schemas only.
"""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree

import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from iiwa_rl_policy import bag
from iiwa_rl_policy.cli import main as cli
from iiwa_rl_sim.ros import dds

DELIM = "=" * 80

rclpy_serialization = pytest.importorskip("rclpy.serialization")
from geometry_msgs.msg import PointStamped  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension  # noqa: E402

T0 = 1_700_000_000_000_000_000  # ns since the Unix epoch


def _joint_state(i: int) -> JointState:
    m = JointState(name=[f"lbr_iiwa_joint_{j}" for j in range(1, 8)],
                   position=[0.1 * j + i for j in range(7)], velocity=[-0.5] * 7, effort=[float(i)] * 7)
    m.header.frame_id = str(i)
    m.header.stamp.sec = i
    return m


def _stack_messages(n: int = 240):
    """(topic, type, message, log_time_ns) for n physics steps of the stack's topics."""
    out = []
    for i in range(n):
        t = T0 + i * 4_166_667
        out.append(("/joint_states", "sensor_msgs/msg/JointState", _joint_state(i), t))
        p = PointStamped()
        p.header.frame_id = "world"
        p.point.x, p.point.y, p.point.z = 0.6, 0.001 * i, 0.35
        out.append(("/ee_position", "geometry_msgs/msg/PointStamped", p, t + 1000))
        c = Clock()
        c.clock.sec, c.clock.nanosec = divmod(i * 4_166_667, 1_000_000_000)
        out.append(("/clock", "rosgraph_msgs/msg/Clock", c, t + 2000))
        if i % 4 == 0:
            cmd = Float64MultiArray(data=[float(i)] * 7)
            cmd.layout.dim = [MultiArrayDimension(label="joints", size=7, stride=7)]
            out.append(("/effort_controller/commands", "std_msgs/msg/Float64MultiArray", cmd, t + 3000))
    return out


def _write(writer, messages) -> list[tuple[str, bytes]]:
    """Write ``messages``; returns (topic, the bytes written) of each. (Serialize once: the
    CDR alignment padding rclpy leaves is not initialized, so two serializations of one
    message may differ in those bytes.)"""
    types = {}
    for topic, typ, _, _ in messages:
        types.setdefault(topic, typ)
    for topic, typ in types.items():
        writer.add_topic(topic, typ, [bag.qos_profile(depth=100)])
    written = []
    for topic, _, msg, t in messages:
        data = rclpy_serialization.serialize_message(msg)
        writer.write(topic, data, t)
        written.append((topic, data))
    return written


def _assert_same(decoded, original) -> None:
    """A rosbags-decoded message equals the rclpy original, field by field."""
    if hasattr(original, "get_fields_and_field_types"):
        for name in original.get_fields_and_field_types():
            _assert_same(getattr(decoded, name), getattr(original, name))
    elif isinstance(original, (list, tuple)) or hasattr(original, "tolist"):
        orig = list(original)
        dec = list(decoded)
        assert len(dec) == len(orig)
        for d, o in zip(dec, orig):
            _assert_same(d, o)
    else:
        assert decoded == original


# ---------------------------------------------------------------------- schemas
def test_message_definition_is_rosbag2s_ros2msg_layout():
    text = bag.message_definition("sensor_msgs/msg/JointState")
    own = (Path(sys.prefix) / "share/sensor_msgs/msg/JointState.msg").read_text()
    assert text.startswith(own)
    assert f"\n{DELIM}\nMSG: std_msgs/Header\n" in text
    assert f"\n{DELIM}\nMSG: builtin_interfaces/Time\n" in text
    assert text.count("MSG: ") == 2  # each dependency once
    # package-relative field types ("Point point") resolve in the message's own package
    ps = bag.message_definition("geometry_msgs/PointStamped")
    assert sorted(line for line in ps.splitlines() if line.startswith("MSG: ")) == [
        "MSG: builtin_interfaces/Time", "MSG: geometry_msgs/Point", "MSG: std_msgs/Header"]
    fa = bag.message_definition("std_msgs/msg/Float64MultiArray")
    assert "MSG: std_msgs/MultiArrayLayout" in fa and "MSG: std_msgs/MultiArrayDimension" in fa


def test_unknown_type_is_a_typed_error():
    with pytest.raises(bag.MessageDefinitionError, match="no .msg definition"):
        bag.message_definition("no_such_msgs/msg/Nothing")
    with pytest.raises(bag.MessageDefinitionError):
        bag.normalize_type("JointState")


# ---------------------------------------------------------------------- round trips
def test_stream_round_trip_decodes_with_our_schemas_only():
    buf = io.BytesIO()
    messages = _stack_messages(120)
    w = bag.McapWriter(buf, chunk_size=8192)
    _write(w, messages)
    w.close()
    assert not buf.closed  # a stream given to the writer is not closed by it
    buf.seek(0)

    store = get_typestore(Stores.EMPTY)  # knows no types: everything comes from the file
    reader = make_reader(buf)
    summary = reader.get_summary()
    for schema in summary.schemas.values():
        assert schema.encoding == "ros2msg"
        store.register(get_types_from_msg(schema.data.decode(), schema.name))
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}
    got = [(ch.topic, sc.name, store.deserialize_cdr(m.data, sc.name), m.log_time)
           for sc, ch, m in reader.iter_messages(log_time_order=True)]
    assert len(got) == len(messages)
    for (topic, typ, dec, t), (otopic, otyp, orig, ot) in zip(got, messages):
        assert (topic, typ, t) == (otopic, otyp, ot)
        _assert_same(dec, orig)


def test_bag_directory_is_read_by_rosbags(tmp_path):
    messages = _stack_messages(240)
    with bag.BagWriter(tmp_path / "run1") as w:
        written = _write(w, messages)
    meta = yaml.safe_load((tmp_path / "run1" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["run1_0.mcap"]
    assert meta["message_count"] == len(messages)
    assert meta["starting_time"]["nanoseconds_since_epoch"] == T0
    assert meta["duration"]["nanoseconds"] == messages[-1][3] - T0

    store = get_typestore(Stores.ROS2_JAZZY)
    counts: dict[str, int] = {}
    with Reader(tmp_path / "run1") as r:
        assert r.message_count == len(messages)
        assert {c.topic: c.msgtype for c in r.connections} == {t: ty for t, ty, _, _ in messages}
        for c in r.connections:
            assert c.ext.serialization_format == "cdr"
            assert c.ext.offered_qos_profiles[0].depth == 100
        decoded = [(c.topic, store.deserialize_cdr(raw, c.msgtype), t) for c, t, raw in r.messages()]
    for topic, _, _ in decoded:
        counts[topic] = counts.get(topic, 0) + 1
    assert counts == {"/joint_states": 240, "/ee_position": 240, "/clock": 240,
                      "/effort_controller/commands": 60}
    for (topic, dec, t), (otopic, _, orig, ot) in zip(decoded, messages):
        assert (topic, t) == (otopic, ot)
        _assert_same(dec, orig)
    # our own reader agrees, bytes for bytes
    ours = list(bag.read_messages(tmp_path / "run1", ["/joint_states"]))
    assert [m.data for m in ours] == [data for topic, data in written if topic == "/joint_states"]


# ---------------------------------------------------------------------- chunking
def test_chunks_close_by_size_and_by_time():
    now = [0.0]
    buf = io.BytesIO()
    w = bag.McapWriter(buf, chunk_size=4096, flush_interval_s=0.5, clock=lambda: now[0])
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    data = rclpy_serialization.serialize_message(_joint_state(0))
    for i in range(100):
        w.write("/joint_states", data, T0 + i)
    by_size = w.chunk_count
    assert by_size == pytest.approx(100 * (len(data) + 31) / 4096, abs=1)
    # one small message, then time passes: the chunk closes without further messages
    open_before = w.chunk_count
    w.write("/joint_states", data, T0 + 1000)
    assert not w.maybe_flush()
    now[0] = 0.6
    assert w.maybe_flush()
    assert w.chunk_count == open_before + 1
    # everything written so far is readable from the unfinished stream, chunk by chunk
    n = 0
    try:
        for rec in StreamReader(io.BytesIO(buf.getvalue())).records:
            n += type(rec).__name__ == "Message"
    except Exception:
        pass
    assert n == w.message_count == 101
    w.close()
    w.close()  # twice is fine


# ---------------------------------------------------------------------- recovery
def _killed_bag(path: Path, chunks: int = 10, per_chunk: int = 100, unflushed: int = 50):
    """A bag as a SIGKILL leaves it: no metadata, last chunk cut in half, open chunk lost.
    Returns the number of messages in the complete chunks."""
    w = bag.BagWriter(path, chunk_size=1 << 30, flush_interval_s=1e9)
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState", [bag.qos_profile(depth=100)])
    sizes = []
    i = 0
    for _ in range(chunks):
        for _ in range(per_chunk):
            w.write("/joint_states", rclpy_serialization.serialize_message(_joint_state(i)), T0 + i * 4_166_667)
            i += 1
        w.flush()
        sizes.append(w.mcap_path.stat().st_size)
    for _ in range(unflushed):  # in the open chunk: never reaches the file
        w.write("/joint_states", rclpy_serialization.serialize_message(_joint_state(i)), T0 + i)
        i += 1
    cut = (sizes[-2] + sizes[-1]) // 2  # inside the last flushed chunk
    with open(w.mcap_path, "r+b") as f:
        f.truncate(cut)
    return (chunks - 1) * per_chunk


def test_killed_bag_is_reported_and_recovered(tmp_path, capsys):
    path = tmp_path / "killed"
    expected = _killed_bag(path)
    with pytest.raises(bag.IncompleteBagError, match="--recover"):
        bag.bag_info(path)
    assert cli.main(["bag-info", str(path)]) == 2
    assert "--recover" in capsys.readouterr().err

    assert cli.main(["bag-info", str(path), "--recover"]) == 0
    out = capsys.readouterr().out
    assert f"recovered {expected} messages from 9 complete chunks" in out
    assert "/joint_states" in out
    assert (path / "killed_0.mcap.orig").is_file()  # the damaged original is kept

    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(path) as r:
        seqs = [int(store.deserialize_cdr(raw, c.msgtype).header.frame_id) for c, _, raw in r.messages()]
        assert r.connections[0].ext.offered_qos_profiles[0].depth == 100
    assert seqs == list(range(expected))
    assert bag.bag_info(path).message_count == expected


def test_recover_truncated_file_with_metadata_and_complete_file(tmp_path):
    # metadata present but the .mcap cut short (e.g. copied while recording)
    path = tmp_path / "cut"
    expected = _killed_bag(path, chunks=4, per_chunk=50)
    (path / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    with pytest.raises(bag.BagError):
        bag.bag_info(path)
    report = bag.recover(path, keep_original=False)
    assert report.messages == expected and not report.complete
    assert not list(path.glob("*.orig"))
    # a complete file without metadata.yaml: everything comes back
    path2 = tmp_path / "nometa"
    with bag.BagWriter(path2) as w:
        _write(w, _stack_messages(50))
    (path2 / "metadata.yaml").unlink()
    with pytest.raises(bag.IncompleteBagError):
        bag.bag_info(path2)
    report = bag.recover(path2)
    assert report.complete and report.messages == len(_stack_messages(50))
    with Reader(path2) as r:
        assert r.message_count == report.messages
    # not an MCAP at all: a clear error, nothing crashes
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "junk_0.mcap").write_bytes(b"not an mcap file")
    report = bag.recover(junk)
    assert report.messages == 0 and "InvalidMagic" in report.stopped_by


def test_split_bag_is_one_bag_to_rosbags_and_to_us(tmp_path, capsys):
    """max_bag_size splits the bag as rosbag2 does: run_0.mcap, run_1.mcap, … each a finished
    MCAP with every topic, metadata.yaml listing them in order with their own counts; the
    independent rosbags reader sees one bag with every message, in order."""
    messages = _stack_messages(2400)
    path = tmp_path / "run"
    with bag.BagWriter(path, max_bag_size=24 * 1024, chunk_size=8 * 1024) as w:
        _write(w, messages)
        assert len(w.files) > 1 and w.message_count == len(messages)
    files = sorted(path.glob("*.mcap"))
    assert len(files) >= 11  # 2400 steps of the stack (zstd): > 10 files of 24 KiB
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    names = meta["relative_file_paths"]
    assert names == [f"run_{i}.mcap" for i in range(len(files))]  # run_10 after run_9
    assert sum(f["message_count"] for f in meta["files"]) == meta["message_count"] == len(messages)
    for f in files[:-1]:
        assert 12 * 1024 < f.stat().st_size < 24 * 1024 + 10 * 1024  # split at the first chunk past the size
    starts = [f["starting_time"]["nanoseconds_since_epoch"] for f in meta["files"]]
    assert starts == sorted(starts) and starts[0] == T0
    with Reader(path) as r:
        assert r.message_count == len(messages)
        got = [(c.topic, t) for c, t, _ in r.messages()]
    assert got == [(m[0], m[3]) for m in messages]
    ours = list(bag.read_messages(path))
    assert [(m.topic, m.log_time_ns) for m in ours] == got
    # bag-info: one line per file
    assert cli.main(["bag-info", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"files     {len(files)}" in out and "run_0.mcap" in out and f"run_{len(files) - 1}.mcap" in out


def test_split_bag_killed_in_its_last_file_is_recovered_whole(tmp_path):
    """A split bag whose recorder died: the finished files stay as they are, the last one's
    complete chunks are kept, and metadata.yaml lists every file."""
    path = tmp_path / "split"
    w = bag.BagWriter(path, max_bag_size=32 * 1024, chunk_size=8 * 1024, flush_interval_s=1e9)
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState", [bag.qos_profile(depth=100)])
    i = 0
    while len(w.files) < 4:
        w.write("/joint_states", rclpy_serialization.serialize_message(_joint_state(i)), T0 + i * 4_166_667)
        i += 1
    written = i
    finished = w.files[:-1]
    before = [f.read_bytes() for f in finished]
    for _ in range(200):  # some complete chunks in the last file, then a SIGKILL
        w.write("/joint_states", rclpy_serialization.serialize_message(_joint_state(i)), T0 + i * 4_166_667)
        i += 1
    w.flush()
    last = w.files[-1]
    kept_in_last = i - written
    chunks = w.chunk_count
    for _ in range(10):  # the open chunk (< 8 KiB): lost
        w.write("/joint_states", rclpy_serialization.serialize_message(_joint_state(i)), T0 + i * 4_166_667)
        i += 1
    assert w.chunk_count == chunks and len(w.files) == 4  # still open, in the last file
    assert not (path / "metadata.yaml").exists() and not bag.reader._has_footer(last)
    report = bag.recover(path, keep_original=False)
    assert report.files == finished + [last] and report.mcap_path == last
    assert report.messages == written + kept_in_last
    assert [f.read_bytes() for f in finished] == before  # complete files untouched
    info = bag.bag_info(path)
    assert [f.name for f in info.files] == [f.name for f in finished + [last]]
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(path) as r:
        seqs = [int(store.deserialize_cdr(raw, c.msgtype).header.frame_id) for c, _, raw in r.messages()]
    assert seqs == list(range(written + kept_in_last))


def test_bad_max_bag_size_is_refused(tmp_path):
    with pytest.raises(bag.BagError, match="max_bag_size must be >= 0 bytes"):
        bag.BagWriter(tmp_path / "x", max_bag_size=-1)


def test_writer_refuses_a_non_empty_directory(tmp_path):
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "file").write_text("")
    with pytest.raises(bag.BagError, match="not an empty directory"):
        bag.BagWriter(tmp_path / "x")


def test_subscription_qos_matches_every_publisher():
    latched = bag.qos_profile(durability="transient_local", depth=1)
    assert bag.subscription_qos([latched])["durability"] == "transient_local"
    mixed = [latched, bag.qos_profile()]
    assert bag.subscription_qos(mixed)["durability"] == "volatile"
    assert bag.subscription_qos([bag.qos_profile(reliability="best_effort")])["reliability"] == "best_effort"
    assert bag.subscription_qos([bag.qos_profile(depth=500)])["depth"] == 500


def test_publisher_qos_gives_a_stream_history_and_keeps_a_latched_topic_latched():
    # what discovery reports and so what a bag holds: no history kind, depth 0
    unknown = dict(bag.qos_profile(), history="unknown", depth=0)
    assert bag.publisher_qos(unknown)["history"] == "keep_last"
    assert bag.publisher_qos(unknown)["depth"] == 1000
    assert bag.publisher_qos(unknown, depth=50)["depth"] == 50
    assert bag.publisher_qos(dict(unknown, depth=2000))["depth"] == 2000
    latched = dict(unknown, durability="transient_local")
    assert bag.publisher_qos(latched)["depth"] == 1
    assert bag.publisher_qos(dict(latched, depth=5))["depth"] == 5
    assert bag.publisher_qos(bag.qos_profile(history="keep_all", depth=0))["history"] == "keep_all"
    assert bag.publisher_qos(None)["depth"] == 1000 and bag.publisher_qos(None)["reliability"] == "reliable"
    assert unknown["depth"] == 0  # the recorded profile is not changed


# ---------------------------------------------------------------------- no rclpy, DDS env
def test_bag_modules_import_without_rclpy(subprocess_env):
    script = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] == 'rclpy': raise ImportError('blocked')\n"
        "sys.meta_path.insert(0, Block())\n"
        "import iiwa_rl_policy.bag, iiwa_rl_policy.bag.recovery, iiwa_rl_sim.ros.dds, iiwa_rl_policy.cli.cmd_bag, iiwa_rl_policy.cli.main,"
        " iiwa_rl_policy.bag.recorder, iiwa_rl_policy.bag.replayer\n"
        "iiwa_rl_policy.cli.main.build_parser()\n"
        "assert not any(k.split('.')[0] == 'rclpy' for k in sys.modules)\n"
        "print('OK')\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=60, env=subprocess_env)
    assert out.returncode == 0 and "OK" in out.stdout, out.stderr


def test_loopback_profile_and_environment():
    env = dds.ros_environment()
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == dds.DISCOVERY_RANGE == "SYSTEM_DEFAULT"
    lo, hi = dds.DOMAIN_ID_RANGE
    assert lo <= int(env["ROS_DOMAIN_ID"]) <= hi
    assert dds.ros_environment(7)["ROS_DOMAIN_ID"] == "7"
    with pytest.raises(dds.DdsConfigError):
        dds.ros_environment(400)
    ns = {"d": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ElementTree.parse(env["FASTRTPS_DEFAULT_PROFILES_FILE"]).getroot()
    assert root.find(".//d:useBuiltinTransports", ns).text == "false"
    kinds = {t.find("d:type", ns).text: t for t in root.findall(".//d:transport_descriptor", ns)}
    assert set(kinds) == {"SHM", "UDPv4"}
    assert [a.text for a in kinds["UDPv4"].findall(".//d:address", ns)] == ["127.0.0.1"]
    addresses = {a.text for a in root.findall(".//d:address", ns)}
    assert addresses == {"127.0.0.1"}
    environ = {"ROS_DOMAIN_ID": "42", "ROS_LOCALHOST_ONLY": "1"}
    assert dds.apply_ros_environment(environ=environ) == 42  # keeps a run's domain
    assert "ROS_LOCALHOST_ONLY" not in environ
