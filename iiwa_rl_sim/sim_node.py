"""``sim_node``: the PyBullet KUKA iiwa as a ROS 2 node (``ros2 run iiwa_rl_sim sim_node``).

A thin wrapper: the physics is :class:`~iiwa_rl_sim.simulator.IiwaSimulator`, the
parameters are :mod:`iiwa_rl_sim.sim_params`, command safety :mod:`iiwa_rl_sim.command_gate`,
pacing :mod:`iiwa_rl_sim.pacing`, the lock-step protocol :mod:`iiwa_rl_sim.lockstep` and
:mod:`iiwa_rl_sim.lockstep_wire`; this node
declares and validates parameters, converts messages and owns the timer.

Modes (parameter ``mode``):

``free_run``
    A steady 240 Hz timer does one physics substep per tick (late ticks catch up, see
    :class:`~iiwa_rl_sim.pacing.RealTimePacer`) and publishes ``/joint_states``,
    ``/ee_position`` and ``/clock`` after each one, stamped with sim time. The torque is
    the latest ``/effort_controller/commands`` (7 values, N·m, clipped to ±max_torque):
    each tick takes the newest command that arrived since the last one (keep-last 1, taken
    by the tick itself, no per-message callback: a flood costs what one command per tick
    costs, see :class:`~iiwa_rl_sim.ros.node.LatestSample`). A NaN/inf or
    wrong-length newest command is rejected (the previous accepted command stays in force)
    and logged at most once a second with the count held back; a command older than
    ``command_timeout`` (from its DDS reception) is replaced by zero torque, with a
    throttled warning.
``lockstep``
    Nothing moves without a command: each ``/effort_controller/commands`` message
    advances exactly one policy step (4 substeps) and is answered on
    ``/sim/lockstep/state`` (std_msgs/Float64MultiArray laid out as
    :data:`~iiwa_rl_sim.lockstep_wire.STATE_FIELDS`: status, step counter, episode, sim time,
    dynamics, joint state, EE position, applied effort), besides ``/joint_states``,
    ``/ee_position`` and ``/clock``. ``/sim/lockstep/reset`` (Float64MultiArray laid out
    as :data:`~iiwa_rl_sim.lockstep_wire.RESET_FIELDS`: seed or -1, stage or -1, goal or NaN)
    resets exactly as ``IiwaReachEnv.reset(seed=..., options={"stage", "goal"})`` does,
    goal draw included (parameters ``goal_center``, ``stage_half_extents``,
    ``min_start_distance``), and answers with the state, goal included.

Safety (parameters ``effort_limiter``, ``safety_monitor``; :mod:`iiwa_rl_sim.actuation`): the
limits act as torque; a violation the monitor sees is a **safety stop**: the arm is braked,
commands are ignored until ``/sim/reset``, ``/sim/safety_stop`` (std_msgs/String, latched;
"" while none) names it and ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, status
``sim: safety``, ERROR while stopped) reports it at once and then once a second with the
stop count, the limiter's joint-steps and PyBullet's speed-cap hits.

Viewer (what RViz or Foxglove opens first): ``/robot_description`` (std_msgs/String, latched:
the URDF the simulator loads, mesh paths as ``file://`` URIs; :mod:`iiwa_rl_sim.robot_model`)
and, ``marker_rate`` times per second of sim time (0: none), ``/visualization_marker_array``
(visualization_msgs/MarkerArray in ``frame_id``, stamped as the joint state it was drawn
from): each link's mesh at its pose, the goal ball of radius ``distance_threshold``
(amber until the EE has been within it, then green; red after a safety stop; free run:
the goal of ``/curriculum/goal``) and the EE's trail since the goal was set. Both modes.

Services: ``/sim/reset`` (std_srvs/Trigger; home pose at rest, next domain-randomization
draw, clears a safety stop) and ``/sim/pause`` (std_srvs/SetBool), both
``iiwa_rl_sim.ros.qos.SERVICE_QOS`` (keep-last 1000: a burst of concurrent calls is answered
in full).
"""

from __future__ import annotations

import collections
import sys
import time

import numpy as np

from iiwa_rl_sim.ros.node import LatestSample, declare_parameters, run_node
from iiwa_rl_sim.ros.qos import EPISODE_QOS, LATCHED_QOS, SAMPLE_STREAM_QOS, SERVICE_QOS
from iiwa_rl_sim.config import JOINT_NAMES, ConfigError, SimConfig, TaskConfig, task_config_from_params
from iiwa_rl_sim.params import check_update, limits_text
from iiwa_rl_sim.command_gate import CommandError, CommandGate, LogThrottle
from iiwa_rl_sim.lockstep import LockstepSim, safety_status
from iiwa_rl_sim.lockstep_wire import STATE_FIELDS, parse_reset_request, split_stamp
from iiwa_rl_sim.pacing import RealTimePacer
from iiwa_rl_sim.robot_model import GoalOutcome, arm_markers, goal_marker, robot_description, trail_marker
from iiwa_rl_sim.sim_params import SIM_NODE_PARAMS, SIM_PARAM_FIELDS, sim_config_from_params
from iiwa_rl_sim.simulator import IiwaSimulator
from iiwa_rl_sim.task import ReachTask

from geometry_msgs.msg import Point, PointStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import ColorRGBA, Float64MultiArray, MultiArrayDimension, String
from visualization_msgs.msg import Marker, MarkerArray
from std_srvs.srv import SetBool, Trigger

#: Parameters that may change while the node runs; all others are read-only.
RUNTIME_PARAMS = tuple(s.name for s in SIM_NODE_PARAMS if s.runtime and not s.builtin)


class SimNode(Node):
    """The simulator node; see the module docstring for topics and services."""

    def __init__(self) -> None:
        super().__init__("sim")
        # every parameter from the table: declared, then checked (ParamError -> main() exits 2)
        values = declare_parameters(self, SIM_NODE_PARAMS)
        params = {n: values[n] for n in SIM_PARAM_FIELDS}
        self.config = sim_config_from_params(params)  # cross-field rules; ConfigError -> main() exits 2
        self.mode = values["mode"]
        timeout = values["command_timeout"]
        self.gate = CommandGate(self.config.torque_limit, timeout)
        self._commanded = None  # the gate's array last handed to the simulator's controller
        self.frame_id = self.get_parameter("frame_id").value
        self.add_on_set_parameters_callback(self.parameters_callback)

        self.sim = IiwaSimulator(self.config, gui=self.get_parameter("gui").value)
        self.rng = _rng(self.get_parameter("seed").value)
        self.paused = False

        self.joint_pub = self.create_publisher(JointState, "joint_states", SAMPLE_STREAM_QOS)
        self.ee_pub = self.create_publisher(PointStamped, "ee_position", SAMPLE_STREAM_QOS)
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10)
        self.stop_pub = self.create_publisher(String, "~/safety_stop", LATCHED_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._stopped = None  # the stop last reported (None: none)
        self.refused_log = LogThrottle(1.0)
        self.create_timer(1.0, self.publish_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_service(Trigger, "~/reset", self.reset_callback, qos_profile=SERVICE_QOS)
        self.create_service(SetBool, "~/pause", self.pause_callback, qos_profile=SERVICE_QOS)
        self._joint_msg = JointState()
        self._joint_msg.name = list(JOINT_NAMES)
        # what a viewer draws: the URDF (latched) and markers in frame_id, from the true state
        self.description_pub = self.create_publisher(String, "/robot_description", LATCHED_QOS)
        self.description_pub.publish(String(data=robot_description()))
        rate = float(self.get_parameter("marker_rate").value)
        self.marker_period = 1.0 / rate if rate > 0 else None
        self._next_marker = 0.0
        self.outcome = GoalOutcome(self.get_parameter("distance_threshold").value)
        self._trail_points = collections.deque(maxlen=300)  # the EE trail: 10 s at 30 Hz, each point built once
        if self.marker_period is not None:
            self.marker_pub = self.create_publisher(MarkerArray, "/visualization_marker_array", 10)
            self.create_subscription(PointStamped, "/curriculum/goal", self.goal_callback, EPISODE_QOS)

        if self.mode == "lockstep":
            self.lockstep = LockstepSim(self.sim, ReachTask(self._task_config()))
            self.lockstep_topics = bool(self.get_parameter("lockstep_topics").value)
            qos = QoSProfile(depth=10)
            self.state_pub = self.create_publisher(Float64MultiArray, "~/lockstep/state", qos)
            self.create_subscription(Float64MultiArray, "effort_controller/commands", self.lockstep_command_callback, qos)
            self.create_subscription(Float64MultiArray, "~/lockstep/reset", self.lockstep_reset_callback, qos)
            self._state_msg = Float64MultiArray()
            self._state_msg.layout.dim = [
                MultiArrayDimension(label=name, size=n, stride=n) for name, n in STATE_FIELDS
            ]
        else:
            self.lockstep = None
            self.sim.reset(self.rng)
            self.commands = LatestSample(self, Float64MultiArray, "effort_controller/commands")  # taken per tick
            self.reject_log, self.clip_log, self.stale_log = LogThrottle(1.0), LogThrottle(1.0), LogThrottle(1.0)
            self.behind_log = LogThrottle(1.0)
            self.pacer = RealTimePacer(
                self.config.physics_hz, time.monotonic(), self.get_parameter("max_catch_up").value
            )
            self.timer = self.create_timer(
                1.0 / self.config.physics_hz, self.timer_callback, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
        self.get_logger().info(
            f"ready: mode {self.mode}, {self.config.physics_hz:g} Hz physics, {self.config.substeps} substeps "
            f"per policy step, torque clip ±{limits_text(self.config.torque_limit)} N·m, command_timeout {timeout:g} s, "
            f"speed cap {limits_text(self.config.velocity_limits)} rad/s, "
            f"EE speed limit {'none' if self.config.ee_speed_limit is None else f'{self.config.ee_speed_limit:g} m/s'}, "
            f"gravity compensation {'on' if self.config.gravity_compensation else 'off'}, "
            f"effort limiter {'on' if self.config.effort_limiter else 'off'}, "
            f"safety monitor {'on (tolerance ' + format(self.config.safety_tolerance, 'g') + ')' if self.config.safety_monitor else 'off'}"
        )
        self.report_safety()

    def _task_config(self) -> TaskConfig:
        names = ("goal_center", "stage_half_extents", "min_start_distance", "action_delay_range", "obs_noise_std")
        return task_config_from_params({n: self.get_parameter(n).value for n in names})

    # ------------------------------------------------------------------ parameters
    def parameters_callback(self, params) -> SetParametersResult:
        reason = check_update(SIM_NODE_PARAMS, [(p.name, p.value) for p in params])
        if reason is not None:
            return SetParametersResult(successful=False, reason=reason)
        for p in params:
            if p.name == "command_timeout":
                self.gate.timeout = float(p.value)
            elif p.name == "seed":
                self.rng = _rng(p.value)  # takes effect at the next reset
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ free-running
    def take_command(self, now: float) -> None:
        """Validate the newest command that arrived since the last tick, if any (older ones
        are gone: keep-last 1), as a ros2_control forward controller reads its realtime
        buffer once per update. Its age counts from its DDS reception."""
        taken = self.commands.take()
        if taken is None:
            return
        msg, age = taken
        if self.sim.safety_stop is not None and (held := self.refused_log.due(now)) is not None:
            self.get_logger().error(f"command ignored: {self.sim.safety_stop.describe()} stopped the arm; "
                                    f"call /sim/reset{_held(held)}")
        try:
            clipped = self.gate.submit(msg.data, now - age)
        except CommandError as exc:
            if (held := self.reject_log.due(now)) is not None:
                self.get_logger().error(f"command rejected: {exc}; keeping the previous command{_held(held)}")
            return
        if clipped and (held := self.clip_log.due(now)) is not None:
            self.get_logger().warning(f"command clipped to ±{limits_text(self.config.torque_limit)} N·m{_held(held)}")

    def timer_callback(self) -> None:
        if self.paused:
            return
        now = time.monotonic()
        n = self.pacer.due(now)
        self.report_lag(now)
        if n == 0:
            return
        self.take_command(now)
        # CRUCIAL: judge staleness at the end of the substep about to run, so no command is
        # ever applied longer than command_timeout after it arrived (not timeout + 1 tick).
        horizon = now + self.config.dt
        if self.gate.is_stale(horizon):
            age = self.gate.age(horizon)
            if self.gate.accepted and self.stale_log.due(now) is not None:
                self.get_logger().warning(
                    f"no command for {age * 1e3:.0f} ms (> command_timeout {self.gate.timeout * 1e3:.0f} ms): "
                    "applying zero torque"
                )
        tau = self.gate.torque(horizon)
        if tau is not self._commanded:  # a new command (or the stale stop) reaches the controller
            self.sim.command(tau)
            self._commanded = tau
        for _ in range(n):
            self.sim.advance(1)
            self.publish_state()
        if self.sim.safety_stop is not self._stopped:
            self.report_safety()

    def report_lag(self, now: float) -> None:
        """At most once a second, warn of the physics steps the pacer dropped (the node was
        starved of CPU for longer than ``max_catch_up`` steps: sim time now runs behind the
        wall clock by that much); the pacer keeps the count until then."""
        if self.pacer.untaken and self.behind_log.due(now) is not None:
            n, hz = self.pacer.take_dropped(), self.config.physics_hz
            self.get_logger().warning(
                f"behind the wall clock: {n} physics steps dropped "
                f"({n / hz * 1e3:.0f} ms of sim time; a tick came more than max_catch_up = "
                f"{self.pacer.max_catch_up} steps late), {self.pacer.dropped} since the start"
            )

    # ------------------------------------------------------------------ lock-step
    def lockstep_command_callback(self, msg: Float64MultiArray) -> None:
        if self.paused:
            self.get_logger().warning("paused: lock-step command ignored", throttle_duration_sec=1.0)
            state = self.lockstep.state(-1.0)
        else:
            # with lockstep_topics every physics sample is published, as in free run
            state = self.lockstep.step(msg.data, self.publish_state if self.lockstep_topics else None)
            if self.sim.safety_stop is not self._stopped:
                self.report_safety()
            if state[0] < 0:
                self.get_logger().error(
                    f"lock-step command rejected (need {len(JOINT_NAMES)} finite values in N·m, got "
                    f"{list(msg.data)[:8]}); the simulator did not move", throttle_duration_sec=1.0,
                )
        self.publish_lockstep(state)

    def lockstep_reset_callback(self, msg: Float64MultiArray) -> None:
        try:
            state = self.lockstep.reset(parse_reset_request(msg.data))
        except ValueError as exc:
            self.get_logger().error(f"lock-step reset rejected: {exc}")
            self.publish_lockstep(self.lockstep.state(-1.0))
            return
        if self.lockstep_topics:
            self.publish_state()
        if self.sim.safety_stop is not self._stopped:
            self.report_safety()
        self.publish_lockstep(state)

    def publish_lockstep(self, state: np.ndarray) -> None:
        self._state_msg.data = state.tolist()
        self.state_pub.publish(self._state_msg)

    # ------------------------------------------------------------------ services
    def reset_callback(self, request, response):
        if self.lockstep is not None:
            state = self.lockstep.reset()
            self.publish_state()
            self.publish_lockstep(state)
            episode = self.lockstep.episode
        else:
            self.sim.reset(self.rng)
            self.gate.clear()
            episode = None
        if self.sim.safety_stop is not self._stopped:
            self.report_safety()
        d = self.sim.dynamics
        response.success = True
        response.message = (
            f"reset to the home pose at sim time {self.sim.sim_time:.4f} s"
            + (f" (episode {episode})" if episode is not None else "")
            + f"; mass scale {d.mass_scale[0]:.4f}, contact friction {d.lateral_friction:.4f}"
        )
        self.get_logger().info(response.message)
        return response

    def pause_callback(self, request, response):
        was = self.paused
        self.paused = bool(request.data)
        if was and not self.paused and self.lockstep is None:
            self.pacer.restart(time.monotonic())
            self.gate.clear()
        response.success = True
        response.message = ("paused" if self.paused else "running") + f" at sim time {self.sim.sim_time:.4f} s"
        return response

    # ------------------------------------------------------------------ output
    def report_safety(self) -> None:
        """The stop in force changed (or the node started): latch it, log it, diagnose it."""
        stop = self._stopped = self.sim.safety_stop
        self.stop_pub.publish(String(data="" if stop is None else stop.describe()))
        if stop is not None:
            self.get_logger().error(f"safety stop at sim time {self.sim.sim_time:.4f} s: {stop.describe()}; "
                                    "the arm is braked, commands are ignored until /sim/reset")
        self.publish_diagnostics()

    def publish_diagnostics(self) -> None:
        stopped, message, values = safety_status(self.sim)
        status = DiagnosticStatus(level=DiagnosticStatus.ERROR if stopped else DiagnosticStatus.OK,
                                  name="sim: safety", message=message, hardware_id="iiwa_rl_sim",
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp.sec, msg.header.stamp.nanosec = split_stamp(self.sim.sim_time)
        self.diag_pub.publish(msg)

    def goal_callback(self, msg: PointStamped) -> None:
        """Free run: the curriculum's goal of the episode (lock-step: the sim's own)."""
        if self.lockstep is None and self.outcome.set_goal((msg.point.x, msg.point.y, msg.point.z)):
            self._trail_points.clear()

    def publish_markers(self, q: np.ndarray, ee: np.ndarray, stamp: tuple[int, int]) -> None:
        """The links at ``q``, the goal ball coloured by the outcome so far, the EE trail:
        one MarkerArray stamped as the joint state it was drawn from."""
        if self.lockstep is not None and self.outcome.set_goal(self.lockstep.goal):
            self._trail_points.clear()
        self._trail_points.append(Point(x=float(ee[0]), y=float(ee[1]), z=float(ee[2])))
        state = self.outcome.update(ee, self.sim.safety_stop is not None)
        specs = arm_markers(q) + [trail_marker()]
        if self.outcome.goal is not None:
            specs.append(goal_marker(self.outcome.goal, self.outcome.radius, state))
        msg = MarkerArray()
        for spec in specs:
            m = Marker()
            m.header.stamp.sec, m.header.stamp.nanosec = stamp
            m.header.frame_id = self.frame_id
            m.ns, m.id, m.action = spec.ns, spec.id, Marker.ADD
            m.type = {"mesh": Marker.MESH_RESOURCE, "sphere": Marker.SPHERE, "line_strip": Marker.LINE_STRIP}[spec.kind]
            m.pose.position.x, m.pose.position.y, m.pose.position.z = spec.position
            o = m.pose.orientation
            o.x, o.y, o.z, o.w = spec.orientation
            m.scale.x, m.scale.y, m.scale.z = spec.scale
            m.color = ColorRGBA(r=spec.color[0], g=spec.color[1], b=spec.color[2], a=spec.color[3])
            m.mesh_resource = spec.mesh
            m.frame_locked = False
            if spec.kind == "line_strip":
                m.points = list(self._trail_points)
            msg.markers.append(m)
        self.marker_pub.publish(msg)

    def publish_state(self) -> None:
        sim = self.sim
        q, qd = sim.joint_state()
        ee = sim.ee_position()
        sec, nsec = split_stamp(sim.sim_time)
        if self.marker_period is not None and sim.sim_time + 1e-9 >= self._next_marker:
            self._next_marker = sim.sim_time + self.marker_period
            self.publish_markers(q, ee, (sec, nsec))
        js = self._joint_msg
        js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
        js.position = q.tolist()
        js.velocity = qd.tolist()
        js.effort = sim.applied_torque.tolist()
        self.joint_pub.publish(js)
        pt = PointStamped()
        pt.header.stamp.sec, pt.header.stamp.nanosec = sec, nsec
        pt.header.frame_id = self.frame_id
        pt.point.x, pt.point.y, pt.point.z = (float(v) for v in ee)
        self.ee_pub.publish(pt)
        clk = ClockMsg()
        clk.clock.sec, clk.clock.nanosec = sec, nsec
        self.clock_pub.publish(clk)

    def destroy_node(self) -> None:
        if self.lockstep is None:
            self.commands.destroy()
        self.sim.close()
        super().destroy_node()


def _held(count: int) -> str:
    return f" ({count} more since the last report)" if count else ""


def _rng(seed: int) -> np.random.Generator:
    from gymnasium.utils import seeding

    return seeding.np_random(None if seed is None or seed < 0 else int(seed))[0]


def main(args=None) -> int:
    return run_node(SimNode, "sim_node", args)


if __name__ == "__main__":
    sys.exit(main())

