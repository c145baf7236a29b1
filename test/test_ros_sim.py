"""sim_node over real DDS: rate, command safety, services, lock-step."""

import re
import time

import numpy as np
import pytest

from iiwa_rl_sim.config import HOME_POSE_DEFAULT, JOINT_NAMES, SimConfig
from iiwa_rl_sim.lockstep_wire import STATUS_REJECTED, STATUS_RESET, STATUS_STEPPED, LockstepState, ResetRequest


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _sim_lag(arrivals, stamps, edge_s: float = 0.5) -> float:
    """How far sim time fell behind the wall clock between the first and the last
    ``edge_s`` of a window of /joint_states: the change in the least (arrival - stamp)
    over each edge (a late reader only adds to a sample's offset, so the least one is the
    sim's own lag plus the smallest transport latency)."""
    offset = np.asarray(arrivals) - np.asarray(stamps)
    k = max(1, int(edge_s * 240))
    return float(offset[-k:].min() - offset[:k].min())


class Recorder:
    def __init__(self, probe, msg_type, topic, depth=5000):
        self.msgs, self.arrivals = [], []
        probe.node.create_subscription(msg_type, topic, self._cb, depth)

    def _cb(self, msg):
        self.msgs.append(msg)
        self.arrivals.append(time.monotonic())


def _joint_states(probe):
    from sensor_msgs.msg import JointState

    return Recorder(probe, JointState, "joint_states")


@pytest.mark.timing
def test_free_run_publishes_240hz_for_5s(stack, probe):
    from geometry_msgs.msg import PointStamped

    js = _joint_states(probe)
    ee = Recorder(probe, PointStamped, "ee_position")
    stack.start("sim")
    probe.wait_for(lambda: len(js.msgs) > 0, 60, "first /joint_states")
    probe.spin_for(0.5)  # past discovery and start-up
    n0, t0 = len(js.msgs), time.monotonic()
    probe.spin_for(5.0)
    n1, t1 = len(js.msgs), time.monotonic()
    probe.spin_for(0.2)
    # rate from arrivals over >= 5 s of wall time, and from the stamps over the same messages
    window = js.msgs[n0:n1]
    wall_rate = (n1 - n0) / (t1 - t0)
    stamp_rate = (len(window) - 1) / (_stamp(window[-1]) - _stamp(window[0]))
    arrival_span = js.arrivals[n1 - 1] - js.arrivals[n0]
    lag = _sim_lag(js.arrivals[n0:n1], [_stamp(m) for m in window])
    print(f"sim rate {wall_rate:.2f} Hz from arrivals, {stamp_rate:.3f} Hz from stamps, "
          f"sim/wall {(_stamp(window[-1]) - _stamp(window[0])) / arrival_span:.4f}, sim lag {lag * 1e3:.1f} ms")
    # Paced by the wall clock: sim time never runs ahead of it, and behind it only by the
    # steps the pacer dropped when the node was starved of CPU for longer than max_catch_up
    # (8 steps, 33 ms), which the node then reports. How fast it runs under a given load is
    # a benchmark's figure (benchmarks/sim_flood.py: 240 Hz idle and flooded), not a test's:
    # CI at load ~4 with a trainer on the other core once received 222.8 Hz (sim/wall 0.928,
    # none skipped), against a bound of 228 Hz here until then.
    assert -0.04 <= lag <= 0.25 * 5.0, f"sim time moved {lag * 1e3:.0f} ms against the wall clock in 5 s"
    if lag > 0.05:  # beyond what catching up allows: steps were dropped
        assert "behind the wall clock" in stack.log("sim"), f"the sim fell {lag * 1e3:.0f} ms behind and did not say so"
    assert stamp_rate == pytest.approx(240.0, abs=1e-6)  # one substep (1/240 s) per message, none skipped
    m = window[-1]
    assert list(m.name) == list(JOINT_NAMES) and len(m.position) == len(m.velocity) == len(m.effort) == 7
    assert not any(m.effort)  # nobody commands: zero torque
    assert ee.msgs and ee.msgs[-1].header.frame_id == "world"


def test_bad_commands_leave_the_sim_alive_and_torque_clipped(stack, probe):
    from std_msgs.msg import Float64MultiArray

    js = _joint_states(probe)
    sim = stack.start("sim", {"command_timeout": 0.2})
    pub = probe.node.create_publisher(Float64MultiArray, "effort_controller/commands", 10)
    probe.wait_for(lambda: js.msgs and pub.get_subscription_count() > 0, 60, "sim up")

    def send_for(values, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            pub.publish(Float64MultiArray(data=values))
            probe.spin_for(1 / 60)

    for bad in ([float("nan")] * 7, [10.0] * 6, [float("inf")] + [0.0] * 6, []):
        send_for(bad, 0.3)
        assert sim.poll() is None, f"sim died on {bad}"
        assert not any(js.msgs[-1].effort), f"{bad} reached the physics"
    n = len(js.msgs)
    send_for([1e6, -1e6, 1e6, -1e6, 1e6, -1e6, 1e6], 1.0)
    assert sim.poll() is None
    pushed = js.msgs[n:]
    efforts = np.array([m.effort for m in pushed])
    assert np.abs(efforts).max() == 300.0  # clipped to ±300 N·m ...
    assert (np.abs(efforts[-50:]) == 300.0).all()  # ... and applied
    vel = np.array([m.velocity for m in pushed])
    pos = np.array([m.position for m in pushed])
    assert np.isfinite(pos).all() and np.abs(vel).max() <= SimConfig().max_joint_velocity + 1e-6
    # a valid command after the bad ones still works, and goes stale to zero torque
    send_for([5.0] * 7, 0.3)
    assert list(js.msgs[-1].effort) == [5.0] * 7
    log = stack.log("sim")
    assert "command rejected" in log and "clipped" in log
    probe.wait_for(lambda: not any(js.msgs[-1].effort), 2.0, "zero torque after the commands stop")
    probe.wait_for(lambda: "applying zero torque" in stack.log("sim"), 10, "the sim node's stale-command warning")


def test_a_safety_stop_brakes_the_arm_is_reported_and_waits_for_reset(stack, probe):
    """The R820's limits watched by the monitor (the limiter off, so a full command passes
    them): the sim node stops the arm, latches /sim/safety_stop naming the joint, reports
    ERROR on /diagnostics, ignores commands (the arm slows to rest under the brake), and a
    /sim/reset clears the stop (OK again, "" latched)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from std_msgs.msg import Float64MultiArray, String
    from std_srvs.srv import Trigger

    from iiwa_rl_sim.config import IIWA14_R820_TORQUE_LIMITS as T, IIWA14_R820_VELOCITY_LIMITS as V
    from iiwa_rl_sim.ros.qos import LATCHED_QOS

    js = _joint_states(probe)
    stops, diags = [], []
    probe.node.create_subscription(String, "/sim/safety_stop", lambda m: stops.append(m.data), LATCHED_QOS)
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diags.append(m.status[0]), 50)
    stack.start("sim", {"max_torque": 320.0, "joint_velocity_limits": list(V), "joint_torque_limits": list(T),
                        "gravity_compensation": True, "safety_monitor": True, "randomize": False})
    pub = probe.node.create_publisher(Float64MultiArray, "effort_controller/commands", 10)
    probe.wait_for(lambda: js.msgs and pub.get_subscription_count() > 0 and stops == [""], 60, "sim up, no stop")
    end = time.monotonic() + 1.5
    while time.monotonic() < end and not stops[-1]:
        pub.publish(Float64MultiArray(data=list(T)))
        probe.spin_for(1 / 60)
    assert stops[-1].startswith("joint_speed of lbr_iiwa_joint_"), stops
    probe.wait_for(lambda: any(d.level == DiagnosticStatus.ERROR for d in diags), 5, "ERROR on /diagnostics")
    error = next(d for d in diags if d.level == DiagnosticStatus.ERROR)
    assert "safety stop" in error.message and {kv.key for kv in error.values} >= {"safety_stops", "limited_steps"}
    for _ in range(90):  # 1.5 s more of full commands: ignored, the brake wins
        pub.publish(Float64MultiArray(data=list(T)))
        probe.spin_for(1 / 60)
    assert np.abs(np.array(js.msgs[-1].velocity)).max() < 0.05
    assert "command ignored" in stack.log("sim") and "safety stop at sim time" in stack.log("sim")
    assert probe.call(Trigger, "/sim/reset", Trigger.Request()).success
    probe.wait_for(lambda: stops[-1] == "", 5, "the stop cleared")
    probe.wait_for(lambda: diags[-1].level == DiagnosticStatus.OK, 5, "OK on /diagnostics")


def test_reset_and_pause_services(stack, probe):
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import SetBool, Trigger

    js = _joint_states(probe)
    stack.start("sim", {"seed": 3})
    pub = probe.node.create_publisher(Float64MultiArray, "effort_controller/commands", 10)
    probe.wait_for(lambda: js.msgs and pub.get_subscription_count() > 0, 60, "sim up")
    for _ in range(20):
        pub.publish(Float64MultiArray(data=[50.0] * 7))
        probe.spin_for(1 / 60)
    assert np.abs(np.array(js.msgs[-1].position) - HOME_POSE_DEFAULT).max() > 0.05  # it moved
    res = probe.call(Trigger, "/sim/reset", Trigger.Request())
    assert res.success and "home pose" in res.message and "mass scale" in res.message
    # the first state after the reset is the first one stamped after the reset's sim time
    # (samples published before it may still be queued here when the reply arrives; the
    # reply's time has 4 decimals, the stamps step by 1/240 s)
    t_reset = float(re.search(r"at sim time ([0-9.]+) s", res.message).group(1))

    def after_reset():
        return [m for m in js.msgs if _stamp(m) > t_reset + 0.5 / 240]

    probe.wait_for(lambda: len(after_reset()) > 2, 5, "state after reset")
    first = after_reset()[0]
    np.testing.assert_allclose(first.position, HOME_POSE_DEFAULT, atol=0.01)  # one substep from home
    res = probe.call(SetBool, "/sim/pause", SetBool.Request(data=True))
    assert res.success and res.message.startswith("paused")
    probe.spin_for(0.2)
    n = len(js.msgs)
    probe.spin_for(0.5)
    assert len(js.msgs) == n, "paused sim kept stepping"
    res = probe.call(SetBool, "/sim/pause", SetBool.Request(data=False))
    assert res.success and res.message.startswith("running")
    probe.wait_for(lambda: len(js.msgs) > n + 24, 5, "state after unpause")


def test_lockstep_moves_only_on_commands(stack, probe):
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger

    js = _joint_states(probe)
    replies = []
    probe.node.create_subscription(Float64MultiArray, "/sim/lockstep/state", lambda m: replies.append(LockstepState.decode(m.data)), 100)
    cmd = probe.node.create_publisher(Float64MultiArray, "effort_controller/commands", 10)
    reset = probe.node.create_publisher(Float64MultiArray, "/sim/lockstep/reset", 10)
    stack.start("sim", {"mode": "lockstep"})
    probe.wait_for(lambda: cmd.get_subscription_count() and reset.get_subscription_count(), 60, "lock-step sim up")
    probe.spin_for(0.5)
    assert not js.msgs and not replies, "the lock-step sim moved without a command"

    def request(pub, data):
        n = len(replies)
        pub.publish(Float64MultiArray(data=data))
        probe.wait_for(lambda: len(replies) > n, 10, "lock-step reply")
        return replies[-1]

    r0 = request(reset, ResetRequest(seed=5, stage=2).encode())
    assert r0.status == STATUS_RESET and r0.episode == 1 and r0.stage == 2
    np.testing.assert_allclose(r0.position, HOME_POSE_DEFAULT, atol=1e-12)
    r1 = request(cmd, [10.0] * 7)
    assert r1.status == STATUS_STEPPED and r1.step == r0.step + 1 and r1.episode_step == 1
    assert r1.sim_time == pytest.approx(r0.sim_time + 4 / 240, abs=1e-12)
    assert list(r1.effort) == [10.0] * 7
    probe.wait_for(lambda: js.msgs and _stamp(js.msgs[-1]) == pytest.approx(r1.sim_time, abs=1e-9), 5, "/joint_states of the step")
    np.testing.assert_array_equal(js.msgs[-1].position, r1.position)
    bad = request(cmd, [float("nan")] * 7)
    assert bad.status == STATUS_REJECTED and bad.sim_time == r1.sim_time and bad.step == r1.step
    r2 = request(cmd, [1e6] * 7)
    assert r2.status == STATUS_STEPPED and list(r2.effort) == [300.0] * 7
    res = probe.call(Trigger, "/sim/reset", Trigger.Request())
    assert res.success and "episode 2" in res.message
    probe.spin_for(0.3)
    assert replies[-1].status == STATUS_RESET and replies[-1].episode == 2
    bad_reset = request(reset, [0.5])
    assert bad_reset.status == STATUS_REJECTED


def test_bad_parameters_exit_2_with_one_line(domain_id):
    from iiwa_rl_sim.ros import launcher

    for params, needle in (({"physics_hz": 240}, "physics_hz"), ({"joint_damping": -1.0}, "joint_damping"),
                           ({"mode": "fast"}, "mode must be one of")):
        proc = launcher.start(launcher.node_command("sim", params), domain_id)
        out, _ = proc.communicate(timeout=60)
        errors = [line for line in out.splitlines() if line.startswith("sim_node: error:")]
        assert proc.returncode == 2 and len(errors) == 1 and needle in errors[0], out
        assert "Traceback" not in out


def test_runtime_parameter_validation(stack, probe):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    stack.start("sim")

    def set_param(name, value):
        if isinstance(value, int):
            v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
        else:
            v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        res = probe.call(SetParameters, "/sim/set_parameters", SetParameters.Request(parameters=[Parameter(name=name, value=v)]), timeout=60)
        return res.results[0]

    for value in (-1.0, 0.0, float("nan"), float("inf"), 60.0):
        bad = set_param("command_timeout", value)
        assert not bad.successful and "parameter command_timeout must be a finite number in (0, 10] s" in bad.reason, bad.reason
    bad_seed = set_param("seed", -5)
    assert not bad_seed.successful and "parameter seed must be -1 (random) or an integer" in bad_seed.reason
    ro = set_param("physics_hz", 120.0)
    assert not ro.successful and "read-only" in ro.reason.lower()
    assert set_param("command_timeout", 0.1).successful
    assert set_param("seed", 5).successful


@pytest.mark.timing
def test_rate_holds_under_a_10khz_command_flood(stack, probe, domain_id, tmp_path):
    """A flood of valid, then invalid commands from another process (10 kHz) neither slows
    the 240 Hz timer nor the sim clock (bounds relative to the unflooded rate of the same
    run, so they hold under load), the newest valid command is applied, the node survives,
    and its warnings stay throttled. Before the fix: 27-100 Hz and gaps of 0.5-2.5 s under
    the invalid flood (rclpy throttled logging and per-message callbacks starved the timer)."""
    import json
    import sys
    from pathlib import Path

    from sensor_msgs.msg import JointState

    from iiwa_rl_sim.ros import launcher

    got = []  # (arrival, stamp, effort[0])
    probe.node.create_subscription(
        JointState, "joint_states", lambda m: got.append((time.monotonic(), _stamp(m), m.effort[0])), 5000)
    sim = stack.start("sim", {"command_timeout": 10.0})  # the last valid command holds through the invalid flood (3 s)
    probe.wait_for(lambda: len(got) > 0, 60, "first /joint_states")
    probe.spin_for(0.5)
    flood = Path(__file__).parent / "ros_helpers" / "command_flood.py"
    argv = [sys.executable, str(flood), "--rate", "10000", "--value", "7.0",
            "--phase", "idle:3", "--phase", "valid:3", "--phase", "invalid:3"]
    proc = launcher.start(argv, domain_id, tmp_path / "flood.log")
    end = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < end:
        probe.spin_for(0.2)
    probe.spin_for(0.3)
    assert proc.poll() == 0, (tmp_path / "flood.log").read_text()
    assert sim.poll() is None, "the sim node died under the flood:\n" + stack.log("sim")
    phases = [json.loads(line) for line in (tmp_path / "flood.log").read_text().splitlines() if line.startswith("{")]
    a = np.array(got)
    figures = {}
    for ph in phases:
        sel = a[(a[:, 0] >= ph["t0"] + 0.3) & (a[:, 0] <= ph["t1"])]
        span = sel[-1, 0] - sel[0, 0]
        # sim time against the wall clock from the sim's lag (a starved reader's late
        # arrivals at the phase's end do not count against the sim)
        figures[ph["phase"]] = dict(rate=(len(sel) - 1) / span, gap=np.diff(sel[:, 0]).max(),
                                    sim_wall=1.0 - _sim_lag(sel[:, 0], sel[:, 1], 0.25) / span,
                                    effort=sel[:, 2], flood=ph["rate_hz"])
    print({k: {n: v for n, v in f.items() if n != "effort"} for k, f in figures.items()})
    base = figures["idle"]["rate"]
    for kind in ("valid", "invalid"):
        f = figures[kind]
        assert f["flood"] >= 2000, f"the flood only reached {f['flood']:.0f} Hz; the test needs a flood"
        # received rate: 0.72x at load 4.6 with the fix (samples lost to a starved reader,
        # while the stamps kept up), <= 0.42x before it (27-100 Hz): 0.6x tells them apart
        assert f["rate"] >= 0.6 * base, f"{kind} flood: {f['rate']:.1f} Hz against {base:.1f} Hz unflooded"
        assert f["sim_wall"] >= 0.9, f"{kind} flood: sim time ran at {f['sim_wall']:.3f} x the wall clock"
        assert f["gap"] <= 0.5, f"{kind} flood: a {f['gap'] * 1e3:.0f} ms gap between /joint_states"
    valid_effort = figures["valid"]["effort"]
    assert (valid_effort[len(valid_effort) // 2:] == 7.0).all()  # the newest valid command is applied ...
    assert (figures["invalid"]["effort"] == 7.0).all()  # ... and stays in force through the invalid flood
    sim_log = stack.log("sim")
    rejected = sim_log.count("command rejected")
    # (0 seen once, in a full suite at load ~5, with every other figure of the invalid phase
    # in bounds; not again in 9 runs of this test at load 4-6: the logs, to tell next time)
    assert 1 <= rejected <= 3 + 2, (f"{rejected} 'command rejected' lines in 3 s: not throttled\nsim log (end):\n"
                                    f"{sim_log[-2000:]}\nflood log:\n{(tmp_path / 'flood.log').read_text()[-1500:]}")
