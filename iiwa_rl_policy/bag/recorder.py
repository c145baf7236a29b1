"""The recorder node: every topic (or a chosen few) in raw form into a rosbag2 MCAP bag.

Run as ``iiwa-rl record DIR`` or, without the console script (what ``iiwa-rl up --record``
starts as a child process), ``python -m iiwa_rl_policy.bag.recorder DIR [--topics ...]``.

The node scans the graph every ``--discovery-period`` seconds
(``get_topic_names_and_types``) and subscribes to each new topic with ``raw=True``, so the
CDR bytes go to the bag untouched. Its QoS matches every publisher seen
(``bag.subscription_qos``: transient-local publishers such as ``/curriculum/goal`` hand it
their latched message). Each message's log time is when it reached the recorder, its
publish time the writer's source timestamp (ns since the Unix epoch, as rosbag2's receive
and send timestamps; the in-process recorder of ``train --record`` keeps the log time as
both, see ``make_node``). SIGINT/SIGTERM or ``--duration`` end the recording with a clean close: the MCAP
summary and ``metadata.yaml`` are written. A SIGKILL leaves a bag that
``iiwa-rl bag-info --recover`` repairs, losing at most the open chunk (<= ~0.5 s).

DDS stays on this host (``iiwa_rl_sim.ros.dds``); the domain is ``--domain-id``, else
``$ROS_DOMAIN_ID``, else a fresh one, printed on start.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from typing import Iterable, Sequence

from iiwa_rl_policy import bag as bagmod
from iiwa_rl_policy.errors import UserError
from iiwa_rl_sim.ros import dds

#: Not recorded unless asked for with ``--topics``.
DEFAULT_EXCLUDE = ("/rosout", "/parameter_events")
#: The least keep-last depth of the recorder's readers (more where a publisher offers more):
#: a Python recorder starved of CPU loses what its queue cannot hold — 1000 is over 4 s of
#: a 240 Hz stream, at ~0.4 MB a topic.
RECORD_DEPTH = 1000


def _hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/") if part)


#: The recorder's ROS node name (``iiwa-rl up --record`` has the curriculum node wait for it).
NODE_NAME = "iiwa_rl_recorder"


def _log(text: str) -> None:
    print(f"record: {text}", flush=True)


def make_node(writer: bagmod.BagWriter, topics: Iterable[str] | None = None,
              discovery_period: float = 0.25, context=None, source_time: bool = True):
    """Build the recorder node (rclpy must be initialised; ``context``: rclpy's default).

    ``source_time``: ask rclpy for each message's info and keep its source timestamp as the
    publish time. rclpy 7.1's ``EventsExecutor`` cannot call a callback that takes the
    message info (``SystemError: null argument to internal routine``, measured); a node it
    spins needs ``source_time=False``, and its publish times are the log times."""
    from rclpy.node import Node
    from rclpy.qos import QoSProfile

    from iiwa_rl_policy.bag.ros import UnknownMessageType, message_class, qos_from_dict, qos_to_dict

    class RecorderNode(Node):
        """Subscribes (raw) to every discovered topic and writes what arrives into ``writer``."""

        def __init__(self):
            super().__init__(NODE_NAME, context=context)
            self.writer = writer
            self.wanted = None if topics is None else set(topics)
            self.subscriptions_by_topic: dict = {}
            self.skipped: set[str] = set()
            self.heard: set[str] = set()
            self.discovery_timer = self.create_timer(discovery_period, self.discovery_callback)
            self.flush_timer = self.create_timer(0.1, self.flush_callback)
            self.discovery_callback()

        def wants(self, topic: str) -> bool:
            if self.wanted is not None:
                return topic in self.wanted
            return topic not in DEFAULT_EXCLUDE and not _hidden(topic)

        def discovery_callback(self) -> None:
            for name, types in self.get_topic_names_and_types():
                if name in self.subscriptions_by_topic or name in self.skipped or not self.wants(name):
                    continue
                publishers = self.get_publishers_info_by_topic(name)
                if not publishers:
                    continue  # only subscribers so far: wait for a publisher and its QoS
                if len(types) != 1:
                    _log(f"skipping {name}: several types {types}")
                    self.skipped.add(name)
                    continue
                try:
                    cls = message_class(types[0])
                except UnknownMessageType as exc:
                    _log(f"skipping {name}: {exc}")
                    self.skipped.add(name)
                    continue
                offered = [qos_to_dict(p.qos_profile) for p in publishers]
                qos: QoSProfile = qos_from_dict(bagmod.subscription_qos(offered, depth=RECORD_DEPTH))
                self.writer.add_topic(name, types[0], offered)
                # rclpy passes the message info to a callback that takes two arguments
                callback = self.message_callback if source_time else self.message_callback_no_info
                self.subscriptions_by_topic[name] = self.create_subscription(
                    cls, name, functools.partial(callback, name), qos, raw=True
                )
                _log(f"recording {name} ({types[0]}, {qos.reliability.name.lower()}, "
                     f"{qos.durability.name.lower()})")

        def message_callback(self, topic: str, data: bytes, info: dict) -> None:
            # log time: when it reached us; publish time: the writer's source timestamp
            # (rosbag2's send_timestamp), so a bag tells when each message was sent too
            self.writer.write(topic, data, time.time_ns(), info.get("source_timestamp") or None)
            if topic not in self.heard:
                self.heard.add(topic)
                _log(f"first message on {topic}")

        def message_callback_no_info(self, topic: str, data: bytes) -> None:
            self.message_callback(topic, data, {})  # publish time: the log time

        def flush_callback(self) -> None:
            self.writer.maybe_flush()

    return RecorderNode()


class InProcessRecorder:
    """A recorder node that another node's executor spins (``iiwa-rl train --transport ros
    --record``: the ROS env spins it with its own node, so the bag holds every message of
    the run — see ``RosReachEnv``). Records every topic but the defaults excluded.

    Args:
        bag_dir: bag directory to create (new or empty).
        context: the rclpy context the node lives in.
        max_bag_size: split the bag into files of about this many bytes (0: one file).
    """

    def __init__(self, bag_dir: str, context, max_bag_size: int = 0, discovery_period: float = 0.05) -> None:
        self.writer = bagmod.BagWriter(bag_dir, max_bag_size=max_bag_size)
        # RosReachEnv spins it with an EventsExecutor: no message info (see make_node)
        self.node = make_node(self.writer, None, discovery_period, context=context, source_time=False)
        self.info: bagmod.BagInfo | None = None

    def subscribed(self, topics: Sequence[str]) -> bool:
        """A subscription on each topic, matched to at least one publisher."""
        subs = self.node.subscriptions_by_topic
        return all(t in subs and subs[t].get_publisher_count() >= 1 for t in topics)

    def counts(self) -> dict[str, int]:
        return {t.name: t.message_count for t in self.writer.topics}

    @property
    def size(self) -> int:
        return self.writer.size

    def close(self) -> bagmod.BagInfo:
        """Close the bag (its metadata.yaml written) and destroy the node; returns the info."""
        if self.info is None:
            self.info = self.writer.close()
            self.node.destroy_node()
            files = f" in {len(self.info.files)} files" if len(self.info.files) > 1 else ""
            _log(f"closed {self.info.path}: {self.info.message_count} messages on {len(self.info.topics)} "
                 f"topics{files}, {self.info.duration_ns / 1e9:.2f} s")
        return self.info


def _drain(executor, writer: bagmod.BagWriter, limit_s: float = 1.0) -> None:
    """Take what DDS has already delivered before closing (a clean stop loses nothing that
    arrived): spin until a pass writes nothing new, at most ``limit_s``."""
    end = time.monotonic() + limit_s
    while time.monotonic() < end:
        before = writer.message_count
        for _ in range(50):
            executor.spin_once(timeout_sec=0.005)
        if writer.message_count == before:
            break


def record(
    bag_dir: str,
    *,
    topics: Sequence[str] | None = None,
    duration: float | None = None,
    discovery_period: float = 0.25,
    domain_id: int | None = None,
    chunk_size: int | None = None,
    flush_interval: float | None = None,
    max_bag_size: int = 0,
) -> bagmod.BagInfo:
    """Record until SIGINT/SIGTERM or ``duration`` seconds; returns the closed bag's info."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from iiwa_rl_sim.ros.node import StopFlag

    options = {}
    if chunk_size is not None:
        options["chunk_size"] = chunk_size
    if flush_interval is not None:
        options["flush_interval_s"] = flush_interval
    writer = bagmod.BagWriter(bag_dir, max_bag_size=max_bag_size, **options)
    domain = dds.apply_ros_environment(domain_id)
    stop = StopFlag().install()
    node = None
    info = None
    try:
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        node = make_node(writer, topics, discovery_period)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        _log(f"writing {writer.mcap_path} (ROS_DOMAIN_ID={domain}; Ctrl-C to stop)")
        end = None if duration is None else time.monotonic() + duration
        while not stop and (end is None or time.monotonic() < end):
            executor.spin_once(timeout_sec=0.05)
        _drain(executor, writer)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        info = writer.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        stop.restore()
    files = f" in {len(info.files)} files" if len(info.files) > 1 else ""
    _log(f"closed {info.path}: {info.message_count} messages on {len(info.topics)} topics{files}, "
         f"{info.duration_ns / 1e9:.2f} s")
    return info


def add_args(p: argparse.ArgumentParser) -> None:
    """The options of ``iiwa-rl record`` (and of this module's ``main``)."""
    p.add_argument("bag", metavar="DIR", help="bag directory to create (must not exist, or be empty)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC",
                   help="record only these topics (default: every topic but /rosout, /parameter_events)")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds (default: until Ctrl-C/SIGTERM)")
    p.add_argument("--discovery-period", type=float, default=0.25, metavar="S",
                   help="seconds between topic discovery scans (default 0.25)")
    p.add_argument("--chunk-size", type=int, default=None, metavar="BYTES",
                   help="uncompressed bytes per MCAP chunk (default 65536)")
    p.add_argument("--flush-interval", type=float, default=None, metavar="S",
                   help="close a chunk at most S seconds after its first message (default 0.5)")
    p.add_argument("--max-bag-size", type=int, default=0, metavar="BYTES",
                   help="split the bag into files of about this size, as rosbag2 does (default 0: one file)")
    p.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else a fresh one, printed)")


def run(args: argparse.Namespace) -> int:
    """Entry for ``iiwa-rl record`` and ``python -m iiwa_rl_policy.bag.recorder``."""
    if args.duration is not None and args.duration <= 0:
        raise UserError(f"--duration must be > 0 s, got {args.duration}")
    if args.max_bag_size < 0:
        raise UserError(f"--max-bag-size must be >= 0 bytes (0: one file), got {args.max_bag_size}")
    if args.discovery_period <= 0:
        raise UserError(f"--discovery-period must be > 0 s, got {args.discovery_period}")
    try:
        record(
            args.bag,
            topics=args.topics,
            duration=args.duration,
            discovery_period=args.discovery_period,
            domain_id=args.domain_id,
            chunk_size=args.chunk_size,
            flush_interval=args.flush_interval,
            max_bag_size=args.max_bag_size,
        )
    except (bagmod.BagError, dds.DdsConfigError) as exc:
        raise UserError(str(exc)) from exc
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m iiwa_rl_policy.bag.recorder",
                                     description="Record ROS 2 topics to a rosbag2 MCAP bag.")
    add_args(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except UserError as exc:
        print(f"record: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
