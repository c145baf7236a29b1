"""``iiwa-rl record``, ``iiwa-rl bag-info``, ``iiwa-rl replay`` and ``iiwa-rl bag-figures``.

``bag-info`` is pure (``iiwa_rl_policy.bag``); ``record`` and ``replay`` import rclpy only
when they run (``iiwa_rl_policy.bag.recorder`` / ``.replayer``); ``bag-figures`` decodes
the recorded messages with rclpy and computes in the pure ``iiwa_rl_policy.training.recorded``.
"""

from __future__ import annotations

import argparse
import datetime as _dt

from iiwa_rl_policy.cli.common import UserError, _opt, _print_json, decoded_messages, header_stamp, print_reach_figures


def _fmt_time(ns: int) -> str:
    t = _dt.datetime.fromtimestamp(ns / 1e9, tz=_dt.timezone.utc)
    return t.strftime("%Y-%m-%d %H:%M:%S.%f")[:-3] + " UTC"


def _info_dict(info) -> dict:
    return {
        "path": str(info.path),
        "files": [str(f) for f in info.files],
        "file_stats": [{"path": f.name, "message_count": f.message_count, "start_time_ns": f.start_ns,
                        "end_time_ns": f.end_ns} for f in info.file_stats],
        "message_count": info.message_count,
        "start_time_ns": info.start_time_ns,
        "duration_ns": info.duration_ns,
        "topics": [
            {"name": t.name, "type": t.type, "message_count": t.message_count,
             "offered_qos_profiles": t.offered_qos_profiles}
            for t in info.topics
        ],
    }


def _print_info(info) -> None:
    size = sum(f.stat().st_size for f in info.files if f.is_file())
    dur = info.duration_ns / 1e9
    print(f"bag       {info.path}")
    if len(info.files) == 1:
        print(f"files     {info.files[0].name}  ({size / 1024:.1f} KiB, mcap, zstd chunks)")
    else:  # a split bag: one line per file
        print(f"files     {len(info.files)}  ({size / 1024:.1f} KiB in all, mcap, zstd chunks)")
        for f in info.file_stats:
            path = info.path / f.name
            kib = path.stat().st_size / 1024 if path.is_file() else float("nan")
            print(f"  {f.name}  {kib:9.1f} KiB  {f.message_count:>8} messages  "
                  f"{(f.end_ns - f.start_ns) / 1e9:9.3f} s")
    print(f"start     {_fmt_time(info.start_time_ns) if info.message_count else '-'}"
          f"  ({info.start_time_ns} ns)")
    print(f"duration  {dur:.3f} s")
    print(f"messages  {info.message_count}")
    width = max([len(t.name) for t in info.topics] + [5])
    for t in info.topics:
        rate = f"{(t.message_count - 1) / dur:8.1f} Hz" if dur > 0 and t.message_count > 1 else " " * 11
        print(f"  {t.name:<{width}}  {t.message_count:>8}  {rate}  {t.type}")


def cmd_bag_info(args: argparse.Namespace) -> int:
    from iiwa_rl_policy import bag

    if args.recover:
        try:
            report = bag.recover(args.bag, keep_original=not args.no_keep)
        except bag.BagError as exc:
            raise UserError(str(exc)) from exc
        state = "was complete" if report.complete else f"stopped at: {report.stopped_by}"
        print(
            f"recovered {report.messages} messages from {report.chunks} complete chunks "
            f"({report.bytes_read} of {report.bytes_total} bytes; {state})"
        )
        if report.original_kept_as is not None:
            print(f"original kept as {report.original_kept_as}")
    try:
        info = bag.bag_info(args.bag)
    except bag.IncompleteBagError as exc:
        raise UserError(str(exc)) from exc
    except bag.BagError as exc:
        raise UserError(str(exc)) from exc
    if args.json:
        _print_json(_info_dict(info))
    else:
        _print_info(info)
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    from iiwa_rl_policy.bag import recorder

    return recorder.run(args)


def cmd_replay(args: argparse.Namespace) -> int:
    from iiwa_rl_policy.bag import replayer

    return replayer.run(args)


FIGURE_TOPICS = ("/ee_position", "/joint_states", "/curriculum/goal", "/curriculum/episode", "/sim/safety_stop",
                 "/diagnostics")


def decode_figure_topics(path: str):
    """The recorded samples, goals, episode results, safety stops and the sim's last safety
    counters (``/diagnostics`` "sim: safety") of a stack bag (rclpy decodes)."""
    import numpy as np

    from iiwa_rl_policy.training import recorded
    from iiwa_rl_curriculum.episodes import EpisodeResult

    stamp = header_stamp
    ee, js, goals, results, stops, counters = [], [], [], [], [], {}
    for m, msg in decoded_messages(path, FIGURE_TOPICS):
        if m.topic == "/ee_position":
            ee.append((m.log_time_ns, stamp(msg.header), (msg.point.x, msg.point.y, msg.point.z)))
        elif m.topic == "/joint_states":
            if len(msg.velocity) == 7 and len(msg.effort) == 7:
                js.append((m.log_time_ns, stamp(msg.header), np.array(msg.velocity), np.array(msg.effort)))
        elif m.topic == "/curriculum/goal":
            goals.append(recorded.Goal(m.log_time_ns, np.array([msg.point.x, msg.point.y, msg.point.z])))
        elif m.topic == "/sim/safety_stop":
            if msg.data:
                stops.append(recorded.Stop(m.log_time_ns, msg.data))
        elif m.topic == "/diagnostics":
            for status in msg.status:
                if status.name == "sim: safety":
                    counters = {kv.key: kv.value for kv in status.values}
        else:
            r = EpisodeResult.from_vector(msg.data)
            results.append(recorded.Result(m.log_time_ns, r.success, r.hold_fraction))
    return recorded.pair_samples(ee, js), goals, results, stops, counters


def cmd_bag_figures(args: argparse.Namespace) -> int:
    import numpy as np

    from iiwa_rl_policy import bag
    from iiwa_rl_policy.cli.common import default_model
    from iiwa_rl_policy.model_config import model_configs
    from iiwa_rl_policy.training import recorded
    from iiwa_rl_sim.config import SimConfig, TaskConfig

    from iiwa_rl_sim.config import ConfigError

    model = args.model or default_model()
    try:
        configs = model_configs(model) if model is not None else None
    except ConfigError as exc:
        raise UserError(f"{model}: {exc}") from exc
    sim, task = configs if configs is not None else (SimConfig(), TaskConfig())
    dwell = task.success_dwell_steps if args.dwell_steps is None else args.dwell_steps
    if dwell < 1:
        raise UserError(f"--dwell-steps must be >= 1, got {dwell}")
    try:
        samples, goals, results, stops, counters = decode_figure_topics(args.bag)
        out = recorded.figures(samples, goals, results, task.distance_threshold, sim.physics_hz, sim.policy_hz,
                               np.array(sim.velocity_limits), dwell, stops, counters)
    except bag.BagError as exc:
        raise UserError(str(exc)) from exc
    except ValueError as exc:
        raise UserError(f"{args.bag}: {exc}") from exc
    if args.json:
        _print_json({"bag": str(args.bag), "model": None if model is None else str(model), **out.to_dict()})
        return 0
    f = out.figures
    print(f"{args.bag}: {f.episodes} episodes ({out.incomplete_episodes} without a result left out); "
          f"physics and δ of {model if model is not None else 'the defaults'}")
    print_reach_figures(f, task.distance_threshold,
                        success_note=f" (the curriculum node said {out.node_success_rate:.3f})",
                        steps_note="policy steps, ",
                        hold_note="(after the first reach to the episode's end; "
                                  f"the node's hold: {_opt(out.node_hold_fraction, '.3f')})")
    print(f"  peak joint speed         {out.peak_joint_speed_all_samples} rad/s over every sample "
          f"({out.speed_limit_ratio_all_samples:.2f} x the R820's limit at most)")
    print(f"  peak joint torque        {out.peak_joint_torque_all_samples} N·m over every sample "
          f"({out.torque_limit_ratio_all_samples:.2f} x the R820's limit at most)")
    print(f"  safety stops             {f.safety_stops} of {f.episodes} episodes"
          + (f" (first: {f.safety_stop_reasons[0]})" if f.safety_stops else ""))
    print(f"  limiter share            " + ("n/a (no sim safety counters in the bag)" if out.limiter_share_run is None
                                          else f"{out.limiter_share_run:.3f} of joint-steps over the run (the sim's counters)"))
    print(f"  policy step              every {out.samples_per_step} samples ({sim.physics_hz:g} / {sim.policy_hz:g} Hz)")
    return 0


def register(subparsers) -> None:
    from iiwa_rl_policy.bag import recorder, replayer  # no rclpy at import time

    p = subparsers.add_parser("record", help="record topics to a rosbag2 MCAP bag directory")
    recorder.add_args(p)
    p.set_defaults(func=cmd_record)

    p = subparsers.add_parser("bag-info", help="topics, types, counts and duration of a bag")
    p.add_argument("bag", metavar="BAG", help="bag directory (or its .mcap file)")
    p.add_argument("--recover", action="store_true",
                   help="repair a bag whose recorder died: keep every complete chunk, write metadata.yaml")
    p.add_argument("--no-keep", action="store_true", help="with --recover: delete the damaged file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_bag_info)

    p = subparsers.add_parser("replay", help="republish a bag with its recorded timing")
    replayer.add_args(p)
    p.set_defaults(func=cmd_replay)

    p = subparsers.add_parser("bag-figures", help="evaluation figures of a recorded stack run (iiwa-rl up --record)")
    p.add_argument("bag", metavar="BAG", help="bag directory recorded with iiwa-rl up --record")
    p.add_argument("--model", help="the model the run used, for its physics, δ and dwell (default: the bundled model)")
    p.add_argument("--dwell-steps", type=int, default=None, metavar="N",
                   help="dwell success: N consecutive policy steps within δ (default: the model's success_dwell_steps)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_bag_figures)
