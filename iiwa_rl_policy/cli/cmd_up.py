"""``iiwa-rl up``: bring the ROS 2 stack up without ``ros2 launch`` and report on it.

Starts ``sim_node``, ``curriculum_node`` and ``policy_node`` as separate processes (the
installed executables, each with its ``config/*.yaml``) on a fresh DDS domain with the
loopback-only profile, prints each episode's outcome as the curriculum node judges it,
and at the end the success rate, mean time to goal, the sim's publishing rate and the
policy's control-loop latency percentiles. On completion, Ctrl-C or SIGTERM every child
is stopped (SIGINT, then SIGTERM, then SIGKILL); children also get SIGTERM from the
kernel if this process dies (PR_SET_PDEATHSIG).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from iiwa_rl_curriculum.episodes import CURRICULUM_NODE_PARAMS
from iiwa_rl_policy.cli.common import DEFAULT_MODEL, EPISODES, SEED, UserError, default_model
from iiwa_rl_sim.params import ParamSpec, cli_type, table

#: ``--hold`` becomes the curriculum node's ``hold_time`` (same range as its table).
HOLD = table(CURRICULUM_NODE_PARAMS)["hold_time"]
DOMAIN_ID = ParamSpec("domain_id", "int", 0, "[0, 232]")
TIMEOUT = ParamSpec("timeout", "float", 60.0, "(0, 86400]", "s")


def register(subparsers) -> None:
    p = subparsers.add_parser("up", help="start the sim, curriculum and policy nodes and report on the episodes")
    p.add_argument("--model", help=f"SB3 SAC .zip (default: {DEFAULT_MODEL} if it exists, else the scripted controller)")
    p.add_argument("--scripted", action="store_true", help="run the scripted IK + computed-torque controller")
    p.add_argument("--episodes", type=cli_type(EPISODES), default=10, help="episodes to run (default 10)")
    p.add_argument("--stage", type=int, choices=[1, 2, 3], default=3, help="curriculum stage of the goals (default 3)")
    p.add_argument("--seed", type=cli_type(SEED), default=0, help="seed of the goals and the domain randomization")
    p.add_argument("--hold", type=cli_type(HOLD), default=0.0, metavar="S",
                   help="run each episode on for S s of sim time after the first reach and report the share "
                        "of it spent within 0.05 m (default 0: an episode ends at the reach, as in the paper)")
    p.add_argument("--record", metavar="DIR", help="record every topic to an MCAP bag in DIR (needs iiwa-rl record)")
    p.add_argument("--log-dir", metavar="DIR", help="write each node's output to DIR/<node>.log (default: a temp folder)")
    p.add_argument("--domain-id", type=cli_type(DOMAIN_ID), help="DDS domain id (default: a fresh random one)")
    p.add_argument("--timeout", type=cli_type(TIMEOUT), default=60.0, help="give up if an episode takes longer than this, s of wall time")
    p.set_defaults(func=cmd_up)


def _policy_args(args) -> tuple[dict, Path | None, str]:
    """The policy node's parameters, its model (None for the scripted controller) and a
    phrase saying which policy runs."""
    if args.scripted:
        return {"policy": "scripted"}, None, "the SCRIPTED controller (--scripted; not a learned policy)"
    if args.model:
        if not Path(args.model).is_file():
            raise UserError(f"--model {args.model}: no such file")
        return {"policy": "sac"}, Path(args.model).resolve(), f"the SAC actor from {args.model}"
    bundled = default_model()
    if bundled is not None:
        return {"policy": "sac"}, Path(bundled), f"the SAC actor from {bundled}"
    return (
        {"policy": "scripted"}, None,
        f"the SCRIPTED controller: no trained model at {DEFAULT_MODEL} yet (pass --model to use one)",
    )


def _sim_params(model: Path | None) -> tuple[dict, str]:
    """The sim node's physics parameters: the model's (model_config.model_sim_params),
    else the node's own defaults (config/sim.yaml)."""
    if model is None:
        return {}, "the sim node's defaults (config/sim.yaml)"
    from iiwa_rl_policy.model_config import model_sim_params
    from iiwa_rl_sim.config import ConfigError

    try:
        return model_sim_params(model)
    except ConfigError as exc:
        raise UserError(f"--model {model}: its training config is unusable: {exc}") from exc


def _recorder_argv(directory: str) -> list[str]:
    """argv of the MCAP recorder: ``iiwa-rl record DIR`` (this interpreter)."""
    import sys

    return [sys.executable, "-m", "iiwa_rl_policy", "record", directory]


def cmd_up(args: argparse.Namespace) -> int:
    import tempfile

    from iiwa_rl_policy.bag import recorder
    from iiwa_rl_sim.ros import dds, launcher

    if args.episodes < 1:
        raise UserError(f"--episodes must be >= 1, got {args.episodes}")
    if not (args.hold >= 0 and args.hold < float("inf")):
        raise UserError(f"--hold must be >= 0 s, got {args.hold}")
    if args.record:
        out = Path(args.record)
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise UserError(f"--record {args.record}: exists and is not an empty directory (a bag is never "
                            "written over; choose a new DIR)")
    policy_params, model, policy_text = _policy_args(args)
    policy_extra = [] if model is None else ["--model", str(model)]
    domain = args.domain_id if args.domain_id is not None else dds.fresh_domain_id()
    log_dir = Path(args.log_dir or tempfile.mkdtemp(prefix="iiwa-rl-up-"))
    log_dir.mkdir(parents=True, exist_ok=True)
    print(f"iiwa-rl up: DDS domain {domain}, loopback only ({dds.profile_path()}); logs in {log_dir}")
    stale = dds.clean_stale_shm()  # of earlier runs that were killed (a live process's files are never touched)
    if stale:
        print(f"iiwa-rl up: removed {len(stale)} shared-memory files of dead DDS processes from {dds.SHM_DIR}")
    print(f"iiwa-rl up: policy = {policy_text}")

    sim_params, sim_text = _sim_params(model)
    print(f"iiwa-rl up: physics = {sim_text}")
    commands = {
        "sim": launcher.node_command("sim", {**sim_params, "seed": args.seed}),
        # with --record, episode 1 waits for the recorder on every episode topic: the bag holds it all
        "curriculum": launcher.node_command("curriculum", {"seed": args.seed, "stage": args.stage,
                                                           "hold_time": float(args.hold),
                                                           **({"wait_for_recorder": recorder.NODE_NAME} if args.record else {})}),
        "policy": launcher.node_command("policy", policy_params, extra=policy_extra),
    }
    if args.record:
        commands["recorder"] = _recorder_argv(args.record)

    from iiwa_rl_sim.ros.node import StopFlag

    stop = StopFlag().install()  # before any child exists: a signal now still stops them all
    procs: dict[str, object] = {}
    try:
        for name, argv in commands.items():
            procs[name] = launcher.start(argv, domain, log_dir / f"{name}.log")
            print(f"iiwa-rl up: started {name} (pid {procs[name].pid})")
        report = _monitor(domain, args, procs, stop)
    finally:
        codes = launcher.stop(procs.values())
        left = [p.pid for p in procs.values() if launcher.pid_alive(p.pid)]
        print(f"iiwa-rl up: stopped {len(procs)} processes (exit codes {codes})" + (f"; STILL ALIVE: {left}" if left else ""))
    _print_report(report)
    if report["interrupted"]:
        return 130
    return 0 if report["episodes"] >= args.episodes else 1


def _monitor(domain: int, args, procs: dict, stop) -> dict:
    """Watch the stack from a node of our own until enough episodes are done."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, String

    from iiwa_rl_curriculum.episodes import EpisodeResult
    from iiwa_rl_sim.ros import dds
    from iiwa_rl_sim.ros.node import make_executor
    from iiwa_rl_sim.ros.qos import EPISODE_QOS, LATCHED_QOS
    from iiwa_rl_policy.cli.run_stats import ArrivalStats, EpisodeTally

    dds.apply_ros_environment(domain)
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("iiwa_rl_up", context=context)
    # bounded state however long the run: running totals, not lists of results or arrivals
    tally = EpisodeTally()
    arrivals = ArrivalStats(warmup=1.0)  # skip the first second (discovery, start-up)
    diag: dict[str, str] = {}

    def episode_callback(msg):
        if tally.episodes >= args.episodes:
            return
        try:
            r = EpisodeResult.from_vector(msg.data)
        except ValueError:
            return
        tally.add(r)
        took = f"{r.duration:.2f} s" if r.duration == r.duration else "?"
        held = f", held {r.hold_fraction:.2f} of {args.hold:g} s" if r.hold_fraction == r.hold_fraction else ""
        print(
            f"episode {tally.episodes:3d}: {'SUCCESS' if r.success else 'failure'} after {took} of sim time "
            f"(stage {r.stage}, distance {r.final_distance * 100:.1f} cm, rolling success {r.rolling_success:.2f}{held})",
            flush=True,
        )

    reports = [0]

    safety: dict[str, str] = {}
    stops: list[str] = []

    def diagnostics_callback(msg):
        for s in msg.status:
            if s.name.startswith("policy_node"):
                diag.update({kv.key: kv.value for kv in s.values})
                reports[0] += 1
            elif s.name == "sim: safety":
                safety.update({kv.key: kv.value for kv in s.values})

    def stop_callback(msg):
        if msg.data:
            stops.append(msg.data)
            print(f"SAFETY STOP in episode {tally.episodes + 1}: {msg.data} (the arm is braked until the next reset)",
                  flush=True)

    node.create_subscription(Float64MultiArray, "curriculum/episode", episode_callback, EPISODE_QOS)
    # raw: only the arrival time matters, so the message is never deserialized
    node.create_subscription(JointState, "joint_states", lambda m: arrivals.add(time.monotonic()), 1000, raw=True)
    node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics_callback, 10)
    node.create_subscription(String, "/sim/safety_stop", stop_callback, LATCHED_QOS)
    executor = make_executor("events", context)
    executor.add_node(node)
    start = time.monotonic()
    last_progress, last_count, failed = start, 0, None
    try:
        while tally.episodes < args.episodes and not stop:
            executor.spin_once(timeout_sec=0.1)
            dead = [n for n, p in procs.items() if p.poll() is not None]
            if dead:
                failed = f"{', '.join(dead)} exited early (see the logs)"
                break
            now = time.monotonic()
            if tally.episodes != last_count:
                last_progress, last_count = now, tally.episodes
            # the first episode also waits for start-up and discovery
            limit = args.timeout + (30.0 if last_count == 0 else 0.0)
            if now - last_progress > limit:
                failed = f"no episode ended in {limit:g} s"
                break
        if not stop and not failed:  # one more latency report, covering the last episode
            seen, end = reports[0], time.monotonic() + 1.5
            while reports[0] == seen and time.monotonic() < end and not stop:
                executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    if failed:
        print(f"iiwa-rl up: {failed}")
    return {
        "episodes": tally.episodes,
        "tally": tally,
        "interrupted": bool(stop),
        "wall_s": time.monotonic() - start,
        "sim_rate_hz": arrivals.rate,
        "rate_whole_run": arrivals.whole_run,
        "rate_warmup_s": arrivals.warmup,
        "interarrival_ms": arrivals.percentiles((50, 99)),
        "diag": diag,
        "safety": safety,
        "stops": stops,
        "failed": failed,
    }


def _print_report(r: dict) -> None:
    import math

    t = r["tally"]
    n = t.episodes
    print("\n== iiwa-rl up: summary" + (" (interrupted)" if r["interrupted"] else ""))
    if n == 0:
        print("no episode finished")
    else:
        print(f"episodes          {n}")
        print(f"success rate      {t.success_rate:.3f} ({t.successes}/{n})")
        print(f"mean time to goal {t.mean_time_to_goal:.3f} s of sim time (successful episodes)")
        if not math.isnan(t.mean_hold_fraction):
            print(f"hold fraction     {t.mean_hold_fraction:.3f} (share of the hold within 0.05 m, successful episodes)")
    span = (f"; the run was shorter than the {r['rate_warmup_s']:g} s warm-up, so over every arrival"
            if r["rate_whole_run"] else "")
    print(f"sim rate          {r['sim_rate_hz']:.1f} Hz (/joint_states as received here; target 240{span})")
    print(f"  inter-arrival   p50 {r['interarrival_ms'][0]:.2f} ms, p99 {r['interarrival_ms'][1]:.2f} ms")
    sf = r.get("safety") or {}
    if sf:
        steps = max(1, int(sf.get("physics_steps", "0")))
        print(f"safety stops      {len(r.get('stops', []))} seen here, {sf.get('safety_stops', '?')} in the sim "
              f"(monitor {sf.get('monitor', '?')}); effort limiter {sf.get('effort_limiter', '?')}: bounded "
              f"{int(sf.get('limited_steps', '0')) / (7 * steps):.3f} of joint-steps; PyBullet's speed cap "
              f"held {sf.get('solver_cap_hits', '?')}")
    d = r["diag"]
    if d:
        print(f"control loop      p50 {d.get('loop_p50_ms', '?')} ms, p99 {d.get('loop_p99_ms', '?')} ms "
              f"(sample arrival -> command published, in the policy node)")
        print(f"inference         p50 {d.get('inference_p50_ms', '?')} ms, p99 {d.get('inference_p99_ms', '?')} ms; "
              f"command rate {d.get('command_rate_hz', '?')} Hz; policy {d.get('policy', '?')}")
    else:
        print("control loop      no /diagnostics received from the policy node")
