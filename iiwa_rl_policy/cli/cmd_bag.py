"""``iiwa-rl record``, ``iiwa-rl bag-info`` and ``iiwa-rl replay``.

``bag-info`` is pure (``iiwa_rl_policy.bag``); ``record`` and ``replay`` import rclpy only
when they run (``iiwa_rl_policy.bag.recorder`` / ``.replayer``).
"""

from __future__ import annotations

import argparse
import datetime as _dt

from iiwa_rl_policy.cli.common import UserError, _print_json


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
