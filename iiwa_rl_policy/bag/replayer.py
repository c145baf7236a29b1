"""The replayer: republish a bag's messages with their recorded timing.

``iiwa-rl replay BAG [--rate R] [--topics ...] [--loop] [--wait-for-subscribers S]
[--start-paused]``, or ``python -m iiwa_rl_policy.bag.replayer BAG ...``.

Messages go out as the recorded CDR bytes (``Publisher.publish(bytes)``, rclpy >= Jazzy),
in receive-time order, message *i* at ``start + (t_i - t_0) / rate``. Each topic is
published with its recorded QoS (the first offered profile): ``/curriculum/goal`` stays
transient-local, so a node started after the replay still gets the goal. The depth, which
the recording cannot know, is ``bag.publisher_qos``'s: 1000 messages of history for a
volatile stream (a starved reader can catch up on 4 s of a 240 Hz topic), the recorded
depth or 1 for a latched one.

To feed a node from a bag (e.g. the policy node from ``/joint_states``, ``/ee_position``,
``/curriculum/goal``), start the node first and replay with ``--topics`` and
``--wait-for-subscribers``, so nothing is published before the node has matched.

Matching has two sides, and a writer sees only its own: a reader that has not yet matched
our writer drops what it sends (measured: a 2x replay into a fresh subscriber lost its
first messages, or got them ~80 ms late, 2 loop runs in 50 at load 3.5-4.5, with only the
0.25 s settle below). Where every message must arrive on time, ``--start-paused``: the
replayer publishes nothing until ``~/resume`` (std_srvs/Trigger, ``/iiwa_rl_replayer/resume``)
is called — by the subscriber, once *it* has matched the replayer's writers, the way the
tests do (``test/ros_helpers/subscriber.py --resume``), or by hand as with rosbag2's
``--start-paused``.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from typing import Callable, Sequence

from iiwa_rl_policy import bag as bagmod
from iiwa_rl_policy.errors import UserError
from iiwa_rl_sim.ros import dds


#: Seconds between "every topic has a subscriber" and the first message (see replay()).
SETTLE_S = 0.25


@dataclass
class ReplayStats:
    """What a replay sent. ``lateness_*``: how late each publish was against its schedule."""

    messages: int
    loops: int
    wall_s: float
    bag_s: float
    lateness_p50_ms: float
    lateness_max_ms: float
    interrupted: bool


def _log(text: str, *, end: str = "\n") -> None:
    print(f"replay: {text}", end=end, flush=True)


def _select_topics(info: bagmod.BagInfo, topics: Sequence[str] | None) -> list[bagmod.TopicInfo]:

    by_name = {t.name: t for t in info.topics}
    if topics is None:
        return list(info.topics)
    missing = [t for t in topics if t not in by_name]
    if missing:
        raise UserError(
            f"not in {info.path}: {', '.join(missing)} (it has {', '.join(sorted(by_name)) or 'no topics'})"
        )
    return [by_name[t] for t in dict.fromkeys(topics)]


def replay(
    bag_path: str,
    *,
    rate: float = 1.0,
    topics: Sequence[str] | None = None,
    loop: bool = False,
    wait_for_subscribers: float = 0.0,
    start_paused: bool = False,
    domain_id: int | None = None,
    progress: Callable[[str], None] | None = _log,
) -> ReplayStats:
    """Republish ``bag_path``; returns when it ends (or on SIGINT/SIGTERM). With
    ``start_paused``, nothing goes out before a call of ``~/resume``."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.signals import SignalHandlerOptions

    from iiwa_rl_policy.bag.ros import UnknownMessageType, message_class, qos_from_dict
    from iiwa_rl_sim.ros.node import StopFlag

    if not rate > 0:
        raise UserError(f"--rate must be > 0, got {rate}")
    try:
        info = bagmod.bag_info(bag_path)
    except bagmod.BagError as exc:
        raise UserError(str(exc)) from exc
    selected = [t for t in _select_topics(info, topics) if t.message_count > 0]
    names = [t.name for t in selected]
    domain = dds.apply_ros_environment(domain_id)
    stop = StopFlag().install()
    node = None
    lateness: list[int] = []
    sent = loops = 0
    t_wall0 = time.monotonic()
    bag_s = 0.0
    try:
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node("iiwa_rl_replayer")
        publishers = {}
        for t in selected:
            try:
                cls = message_class(t.type)
            except UnknownMessageType as exc:
                raise UserError(f"cannot replay {t.name}: {exc}") from exc
            profile = bagmod.publisher_qos(t.offered_qos_profiles[0] if t.offered_qos_profiles else None)
            publishers[t.name] = node.create_publisher(cls, t.name, qos_from_dict(profile))
        if progress:
            progress(f"{info.path}: {sum(t.message_count for t in selected)} messages on "
                     f"{len(selected)} topics, {info.duration_ns / 1e9:.2f} s at rate {rate:g} "
                     f"(ROS_DOMAIN_ID={domain})")
        if wait_for_subscribers > 0:
            end = time.monotonic() + wait_for_subscribers
            while not stop and time.monotonic() < end:
                if all(p.get_subscription_count() > 0 for p in publishers.values()):
                    break
                time.sleep(0.01)
            lonely = [n for n, p in publishers.items() if p.get_subscription_count() == 0]
            if lonely and progress:
                progress(f"no subscriber after {wait_for_subscribers:g} s on: {', '.join(lonely)}")
            # Our writers matched their readers; the readers match our writers in the same
            # discovery exchange, a little later, and drop data from writers they do not know
            # yet. Give them that moment so the first messages are not lost.
            time.sleep(SETTLE_S)
        if start_paused:
            _wait_for_resume(node, stop, progress)
        while not stop:
            t0_log = start_ns = None
            next_report = time.monotonic() + 1.0
            for m in bagmod.read_messages(info.path, names):
                if t0_log is None:  # the clock starts at the first message, file opened
                    t0_log, start_ns = m.log_time_ns, time.monotonic_ns()
                due = start_ns + int((m.log_time_ns - t0_log) / rate)
                while not stop:
                    wait = (due - time.monotonic_ns()) / 1e9
                    if wait <= 0:
                        break
                    time.sleep(min(wait, 0.1))
                if stop:
                    break
                publishers[m.topic].publish(m.data)
                lateness.append(time.monotonic_ns() - due)
                sent += 1
                bag_s = (m.log_time_ns - t0_log) / 1e9
                if progress and time.monotonic() >= next_report:
                    next_report += 1.0
                    progress(f"{bag_s:7.2f} / {info.duration_ns / 1e9:.2f} s  {sent} messages")
            if not stop:
                loops += 1  # complete passes only
            if not loop:
                break
        for p in publishers.values():  # let reliable readers get the tail before we leave
            p.wait_for_all_acked(Duration(seconds=2))
    except KeyboardInterrupt:
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        stop.restore()
    lateness.sort()
    stats = ReplayStats(
        messages=sent,
        loops=loops,
        wall_s=time.monotonic() - t_wall0,
        bag_s=bag_s,
        lateness_p50_ms=lateness[len(lateness) // 2] / 1e6 if lateness else 0.0,
        lateness_max_ms=lateness[-1] / 1e6 if lateness else 0.0,
        interrupted=bool(stop),
    )
    return stats


def _wait_for_resume(node, stop, progress) -> None:
    """Serve ``~/resume`` until it is called (or SIGINT/SIGTERM)."""
    import rclpy
    from std_srvs.srv import Trigger

    from iiwa_rl_sim.ros.qos import SERVICE_QOS

    resumed = []

    def resume(request, response):
        resumed.append(True)
        response.success, response.message = True, "replaying"
        return response

    srv = node.create_service(Trigger, "~/resume", resume, qos_profile=SERVICE_QOS)
    if progress:
        progress(f"paused: call {srv.service_name} (std_srvs/srv/Trigger) to start")
    while not stop and not resumed:
        rclpy.spin_once(node, timeout_sec=0.05)
    for _ in range(20):  # let the reply go out before the node stops spinning
        rclpy.spin_once(node, timeout_sec=0.0)


def add_args(p: argparse.ArgumentParser) -> None:
    """The options of ``iiwa-rl replay`` (and of this module's ``main``)."""
    p.add_argument("bag", metavar="BAG", help="bag directory (or its .mcap file)")
    p.add_argument("--rate", type=float, default=1.0, metavar="R", help="time scale: 2 = twice as fast (default 1)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="replay only these topics")
    p.add_argument("--loop", action="store_true", help="start again at the end (until Ctrl-C)")
    p.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="S",
                   help="before starting, wait up to S seconds until every replayed topic has a subscriber")
    p.add_argument("--start-paused", action="store_true",
                   help="publish nothing until ~/resume (std_srvs/Trigger) is called, e.g. by a subscriber that has matched")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else a fresh one, printed)")


def run(args: argparse.Namespace) -> int:
    """Entry for ``iiwa-rl replay`` and ``python -m iiwa_rl_policy.bag.replayer``."""
    stats = replay(
        args.bag,
        rate=args.rate,
        topics=args.topics,
        loop=args.loop,
        wait_for_subscribers=args.wait_for_subscribers,
        start_paused=args.start_paused,
        domain_id=args.domain_id,
        progress=None if args.quiet else _log,
    )
    _log(f"done: {stats.messages} messages, {stats.loops} complete pass(es) in {stats.wall_s:.2f} s, "
         f"lateness p50 {stats.lateness_p50_ms:.2f} ms, max {stats.lateness_max_ms:.2f} ms"
         + (" (interrupted)" if stats.interrupted else ""))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m iiwa_rl_policy.bag.replayer",
                                     description="Republish a rosbag2 MCAP bag with its recorded timing.")
    add_args(parser)
    try:
        return run(parser.parse_args(argv))
    except UserError as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
