"""Benchmark: MCAP bag writing — messages/s and the zstd size ratio.

Not a test. For a stack-like mix (per physics step at 240 Hz: JointState, PointStamped,
Clock; every 4th step a Float64MultiArray command) it prints, in one run:
  * rclpy ``serialize_message`` alone (msgs/s);
  * ``BagWriter.write`` of pre-serialized bytes (what the recorder does), zstd and none;
  * serialize + write together;
  * file size with zstd chunks vs uncompressed chunks (ratio), and bytes per message, also
    with 1 MiB chunks (better ratio, but a crash would lose ~8 s of data);
  * the chunk rate with the default chunk settings at the stack's real rate (chunks per
    second of recorded time, i.e. what a SIGKILL can lose at most).

Usage: .venv/bin/python benchmarks/bag_write.py [--steps 20000]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run against this checkout

from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from iiwa_rl_policy import bag  # noqa: E402

DT_NS = 4_166_667  # 240 Hz
NAMES = [f"lbr_iiwa_joint_{j}" for j in range(1, 8)]
TOPICS = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/ee_position": "geometry_msgs/msg/PointStamped",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/effort_controller/commands": "std_msgs/msg/Float64MultiArray",
}


def make_messages(steps: int):
    """(topic, message, log_time_ns) of a plausible arm motion, steps physics steps long."""
    import math

    out = []
    t0 = time.time_ns()
    for i in range(steps):
        t = t0 + i * DT_NS
        q = [0.5 * math.sin(0.01 * i + j) for j in range(7)]
        js = JointState(name=NAMES, position=q, velocity=[0.01 * math.cos(0.01 * i + j) for j in range(7)],
                        effort=[3.0 * x for x in q])
        js.header.stamp.sec, js.header.stamp.nanosec = divmod(i * DT_NS, 1_000_000_000)
        out.append(("/joint_states", js, t))
        p = PointStamped()
        p.header = js.header
        p.point.x, p.point.y, p.point.z = 0.6 + 0.1 * q[0], 0.1 * q[1], 0.35 + 0.1 * q[2]
        out.append(("/ee_position", p, t))
        c = Clock()
        c.clock = js.header.stamp
        out.append(("/clock", c, t))
        if i % 4 == 0:
            out.append(("/effort_controller/commands", Float64MultiArray(data=[10.0 * x for x in q]), t))
    return out


def write_bag(path: Path, serialized, compression: str, chunk_size: int = bag.DEFAULT_CHUNK_SIZE) -> float:
    t0 = time.perf_counter()
    with bag.BagWriter(path, compression=compression, chunk_size=chunk_size) as w:
        for topic, typ in TOPICS.items():
            w.add_topic(topic, typ, [bag.qos_profile()])
        for topic, data, t in serialized:
            w.write(topic, data, t)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="physics steps (about 3.25 messages each)")
    args = ap.parse_args()

    messages = make_messages(args.steps)
    n = len(messages)
    t0 = time.perf_counter()
    serialized = [(topic, serialize_message(m), t) for topic, m, t in messages]
    t_ser = time.perf_counter() - t0
    payload = sum(len(d) for _, d, _ in serialized)

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t_zstd = write_bag(tmp / "zstd", serialized, "zstd")
        t_none = write_bag(tmp / "none", serialized, "none")
        write_bag(tmp / "big", serialized, "zstd", chunk_size=1 << 20)
        size_big = (tmp / "big" / "big_0.mcap").stat().st_size
        t0 = time.perf_counter()
        with bag.BagWriter(tmp / "both") as w:
            for topic, typ in TOPICS.items():
                w.add_topic(topic, typ, [bag.qos_profile()])
            for topic, m, t in messages:
                w.write(topic, serialize_message(m), t)
            chunks = w.chunk_count
        t_both = time.perf_counter() - t0
        size_zstd = (tmp / "zstd" / "zstd_0.mcap").stat().st_size
        size_none = (tmp / "none" / "none_0.mcap").stat().st_size
        recorded_s = args.steps * DT_NS / 1e9
        info = bag.bag_info(tmp / "zstd")
        assert info.message_count == n

    print(f"{n} messages ({args.steps} physics steps = {recorded_s:.1f} s of the stack at 240 Hz), "
          f"payload {payload / n:.0f} B/msg CDR")
    print(f"  serialize_message only         {n / t_ser:>10,.0f} msg/s")
    print(f"  write (zstd chunks)            {n / t_zstd:>10,.0f} msg/s")
    print(f"  write (uncompressed chunks)    {n / t_none:>10,.0f} msg/s")
    print(f"  serialize + write (zstd)       {n / t_both:>10,.0f} msg/s "
          f"({n / recorded_s:,.0f} msg/s needed for the stack)")
    print(f"  file size zstd {size_zstd / 1024:,.0f} KiB vs uncompressed {size_none / 1024:,.0f} KiB: "
          f"ratio {size_none / size_zstd:.1f}x ({size_zstd / n:.1f} B/msg); "
          f"with 1 MiB chunks {size_none / size_big:.1f}x")
    print(f"  default chunks: {chunks} for {recorded_s:.1f} s recorded = one per "
          f"{recorded_s / max(chunks, 1):.2f} s of data (chunk_size {bag.DEFAULT_CHUNK_SIZE} B, "
          f"flush_interval {bag.DEFAULT_FLUSH_INTERVAL_S} s wall)")


if __name__ == "__main__":
    main()
