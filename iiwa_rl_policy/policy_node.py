"""``policy_node``: the SAC actor (or the scripted stand-in) as a ROS 2 node.

``ros2 run iiwa_rl_policy policy_node --model best_model.zip`` (or the ROS parameter
``model``). The actor is loaded by :func:`iiwa_rl_policy.actor.load_actor` — only the
weights, ``torch.load(weights_only=True)``, nothing unpickled; a file that does not match
ends the node with one line on stderr and exit status 2.

Every ``decimation`` (240 / 60 = 4) physics samples — a ``/joint_states`` and an
``/ee_position`` message with the same stamp — counted by stamp from the first sample
stamped after each new ``/curriculum/goal`` (a new episode: its previous action starts at
zero, as in the env; see :meth:`PolicyNode._new_episode`), the node builds the observation with the
**same** :class:`~iiwa_rl_sim.observation.ObservationBuilder` as the training env (on the
latest ``/curriculum/goal``), runs the actor and publishes ``/effort_controller/commands``
(std_msgs/Float64MultiArray, 7 values, N·m = max_torque · a). With ``trigger: timer`` a
``rate`` Hz timer runs it on the latest inputs instead. It stops commanding when the
samples stop, or with the timer (and says so) when the joint state or EE position is older
than ``input_timeout``, or when no goal arrived; the sim's ``command_timeout`` then zeroes
the torque. Latency statistics go to
``/diagnostics`` (diagnostic_msgs/DiagnosticArray) every ``diagnostics_period`` s.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import deque
from pathlib import Path

import numpy as np

from iiwa_rl_policy.action_grid import ActionGrid, SamplePairer
from iiwa_rl_policy.model_zip import ModelFormatError
from iiwa_rl_sim.actuation import scale_action
from iiwa_rl_policy.policy_params import BUNDLED_MODEL, POLICY_NODE_PARAMS
from iiwa_rl_sim.paths import bundled_model
from iiwa_rl_sim.ros.node import declare_parameters, run_node, stamp_seconds
from iiwa_rl_sim.ros.qos import LATCHED_QOS, SAMPLE_STREAM_QOS
from iiwa_rl_sim.params import check_update, limits_text
from iiwa_rl_sim.config import NUM_JOINTS, ConfigError, SimConfig, TaskConfig
from iiwa_rl_sim.observation import ObservationBuilder

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray


class LatencyStats:
    """Rolling latency samples (s) -> percentiles in ms."""

    def __init__(self, size: int = 2000) -> None:
        self.samples: deque[float] = deque(maxlen=size)

    def add(self, seconds: float) -> None:
        self.samples.append(seconds)

    def percentiles(self, qs=(50, 99)) -> list[float]:
        if not self.samples:
            return [float("nan")] * len(qs)
        return [float(v) * 1e3 for v in np.percentile(np.fromiter(self.samples, float), qs)]


class PolicyNode(Node):
    """See the module docstring."""

    def __init__(self, model_override: str | None = None) -> None:
        overrides = [Parameter("model", value=model_override)] if model_override else []
        super().__init__("policy", parameter_overrides=overrides)
        # every parameter from the table: declared, then checked (ParamError -> main() exits 2)
        values = declare_parameters(self, POLICY_NODE_PARAMS)
        g = lambda n: self.get_parameter(n).value  # noqa: E731

        kind = g("policy")
        sim_config, physics_source = None, "the parameters (no training config)"
        task = TaskConfig()  # the scripted policy's observation: the defaults
        torque_scale = None  # N·m per unit action per joint, from the model's training config
        vs = float(g("velocity_scale"))
        source = "parameter velocity_scale"
        if kind == "sac":
            model = g("model") or str(bundled_model() or BUNDLED_MODEL)
            if not Path(model).is_file():
                raise ModelFormatError(f"model file not found: {model} (pass --model PATH, or -p policy:=scripted)")
            import torch  # here, not at the top: a scripted node (or a bad parameter) starts 1.3 s faster

            from iiwa_rl_policy.actor import load_actor, model_sim_config, model_task_config

            torch.set_num_threads(int(g("torch_threads")))
            task, task_source = model_task_config(model)
            sim_config = model_sim_config(model)
            if sim_config is not None:
                physics_source = task_source
            torque_scale = task.torque_scale
            self.policy = load_actor(model, ObservationBuilder.for_task(task).obs_dim)
            if vs <= 0:
                vs, source = task.velocity_scale, task_source
            self.description = self.policy.describe()
        elif kind == "scripted":
            from iiwa_rl_policy.scripted import ScriptedReacher

            vs = vs if vs > 0 else TaskConfig().velocity_scale
            self.policy = ScriptedReacher(velocity_scale=vs)
            self.description = self.policy.describe()
        else:
            raise ConfigError(f"policy must be 'sac' or 'scripted', got {kind!r}")
        self.kind = kind
        # the previous action (normalized, as the env feeds it) when the model was trained
        # with it; zeroed at every new goal, as the env zeroes it at every reset
        self.builder = ObservationBuilder.for_task(task, velocity_scale=vs)
        self._prev_action = np.zeros(7)
        self.max_torque, self.decimation, self.physics_hz = self._physics(values, sim_config, physics_source)
        self.input_timeout = float(values["input_timeout"])
        self.torque_scale = None if torque_scale is None else np.array(torque_scale, dtype=np.float64)
        self.add_on_set_parameters_callback(self.parameters_callback)

        self._js: JointState | None = None
        self._js_time = -np.inf
        self._ee: PointStamped | None = None
        self._ee_time = -np.inf
        self._goal: np.ndarray | None = None
        self._goal_stamp: tuple[int, int] | None = None
        self.grid = ActionGrid(self.decimation, self.physics_hz)
        self.pairer = SamplePairer()
        self.commands = 0
        self.stale_skips = 0
        self.inference = LatencyStats()
        self.loop = LatencyStats()
        self._window_start, self._window_commands = time.monotonic(), 0

        self.cmd_pub = self.create_publisher(Float64MultiArray, "effort_controller/commands", 10)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(JointState, "joint_states", self.joint_state_callback, SAMPLE_STREAM_QOS)
        self.create_subscription(PointStamped, "ee_position", self.ee_callback, SAMPLE_STREAM_QOS)
        self.create_subscription(PointStamped, "curriculum/goal", self.goal_callback, LATCHED_QOS)
        self.trigger = g("trigger")
        if self.trigger == "timer":
            self.create_timer(1.0 / float(g("rate")), self.timer_callback)
        elif self.trigger != "samples":
            raise ConfigError(f"trigger must be 'samples' or 'timer', got {self.trigger!r}")
        self.create_timer(float(g("diagnostics_period")), self.diagnostics_callback)
        self._cmd = Float64MultiArray()
        self.get_logger().info(f"ready: {self.description}; velocity_scale {vs:g} (from {source}); trigger {self.trigger}; "
                               f"physics from {physics_source}: decimation {self.decimation}, {self.physics_hz:g} Hz, "
                               f"torque limit {limits_text(self.max_torque)} N·m")
        if kind == "scripted":
            self.get_logger().warning("running the SCRIPTED controller, not a trained policy")

    def _physics(self, values: dict, sim_config, source: str):
        """(torque limit, decimation, physics_hz): the model's training physics when its
        config is there (a parameter that disagrees is named and ignored), else the
        parameters, else the defaults (300 N·m, 4, 240 Hz)."""
        default = SimConfig()
        if sim_config is not None:
            model = {"max_torque": sim_config.torque_limit, "decimation": sim_config.substeps,
                     "physics_hz": sim_config.physics_hz}
            for name, want in model.items():
                given = values[name]
                if given != -1 and np.any(np.asarray(given) != np.asarray(want)):
                    self.get_logger().warning(f"parameter {name}={given:g} ignored: the model was trained with "
                                              f"{limits_text(want)} ({source})")
            return model["max_torque"], int(model["decimation"]), float(model["physics_hz"])
        pick = lambda name, fallback: fallback if values[name] == -1 else values[name]  # noqa: E731
        return (float(pick("max_torque", default.max_torque)), int(pick("decimation", default.substeps)),
                float(pick("physics_hz", default.physics_hz)))

    # ------------------------------------------------------------------ parameters
    def parameters_callback(self, params) -> SetParametersResult:
        reason = check_update(POLICY_NODE_PARAMS, [(p.name, p.value) for p in params])
        if reason is not None:
            return SetParametersResult(successful=False, reason=reason)
        for p in params:  # input_timeout, the only runtime parameter
            self.input_timeout = float(p.value)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ inputs
    def joint_state_callback(self, msg: JointState) -> None:
        now = time.perf_counter()
        if len(msg.position) != NUM_JOINTS or len(msg.velocity) != NUM_JOINTS:
            self.get_logger().error(f"/joint_states needs {NUM_JOINTS} positions and velocities; ignored", throttle_duration_sec=5.0)
            return
        self._js, self._js_time = msg, now
        if self.trigger == "samples":
            self._on_sample(now, 0, msg)

    def ee_callback(self, msg: PointStamped) -> None:
        now = time.perf_counter()
        self._ee, self._ee_time = msg, now
        if self.trigger == "samples":
            self._on_sample(now, 1, msg)

    def goal_callback(self, msg: PointStamped) -> None:
        goal = np.array([msg.point.x, msg.point.y, msg.point.z])
        if not np.all(np.isfinite(goal)):
            self.get_logger().error("non-finite goal ignored")
            return
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        new_episode = self._goal is None or not np.array_equal(goal, self._goal) or stamp != self._goal_stamp
        self._goal, self._goal_stamp = goal, stamp
        if new_episode:
            self._new_episode(stamp_seconds(msg.header.stamp))

    def _new_episode(self, goal_time: float) -> None:
        """A new goal (a new position, or a new stamp: the curriculum node stamps each goal
        it publishes, the same one again after a sim reset) starts an episode: as the env
        does at reset, the previous action starts at zero; with ``trigger: samples`` the
        actions fall on the :class:`~iiwa_rl_policy.action_grid.ActionGrid` from the goal's
        stamp, and samples here already that are stamped after it are answered now."""
        self._prev_action = np.zeros(7)
        self.builder.reset()
        if self.trigger == "samples":
            now = self.grid.new_episode(goal_time)
            line = f"new goal stamped {goal_time:.4f} s: acting {self.grid.start}; {len(now)} answered now"
            if self.grid.start.startswith("after"):  # (rclpy: one severity per call site)
                self.get_logger().info(line)
            else:
                self.get_logger().warning(line)
            for js, ee in now:
                self.act(time.perf_counter(), js, ee)

    # ------------------------------------------------------------------ control
    def _on_sample(self, arrival: float, side: int, msg) -> None:
        """A ``/joint_states`` (side 0) or an ``/ee_position`` (side 1); with its partner of
        the same stamp (:class:`~iiwa_rl_policy.action_grid.SamplePairer`): one physics sample."""
        stamp = msg.header.stamp
        pair = self.pairer.add(side, (stamp.sec, stamp.nanosec), msg)
        if pair is None:
            return
        js, ee = pair
        lost = self.grid.lost
        act = self.grid.sample(stamp_seconds(stamp), (js, ee))
        if self.grid.lost > lost:
            self.get_logger().warning(
                f"{self.grid.lost - lost} sample(s) missing before the one stamped {stamp_seconds(stamp):.4f} s "
                f"({self.grid.lost} in all): lost in transit or this node fell behind; the grid answers late",
                throttle_duration_sec=2.0,
            )
        if act:
            self.act(arrival, js, ee)

    def timer_callback(self) -> None:
        self.act(time.perf_counter())

    def act(self, t0: float, js: JointState | None = None, ee: PointStamped | None = None) -> None:
        """Command from the given sample (``trigger: samples``: a complete sample on the
        grid, fresh by construction) or from the latest inputs (``trigger: timer``: they
        must be younger than ``input_timeout``). A sample is never skipped for the time the
        node took to get to it: with the arrival times checked, a node descheduled for
        0.1 s between a sample's joint state and its EE position dropped that sample's
        command, and every later action of a policy that feeds back its previous action
        changed (a replay then differed from the recording)."""
        now = time.perf_counter()
        if self._goal is None or (
            js is None and (now - self._js_time > self.input_timeout or now - self._ee_time > self.input_timeout)
        ):
            self.stale_skips += 1
            self.get_logger().warning(
                "inputs stale or missing (joint state, EE position or goal): not commanding", throttle_duration_sec=2.0
            )
            return
        js = self._js if js is None else js
        ee = self._ee if ee is None else ee
        obs = self.builder.build(
            np.asarray(js.position), np.asarray(js.velocity),
            np.array([ee.point.x, ee.point.y, ee.point.z]), self._goal, self._prev_action,
        )
        t1 = time.perf_counter()
        a = self.policy.act(obs)
        t2 = time.perf_counter()
        if not np.all(np.isfinite(a)):
            self.get_logger().error("policy produced a non-finite action: not commanding", throttle_duration_sec=1.0)
            return
        self._prev_action = np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0)
        self._cmd.data = scale_action(self._prev_action, self.max_torque, self.torque_scale).tolist()
        self.cmd_pub.publish(self._cmd)
        t3 = time.perf_counter()
        self.inference.add(t2 - t1)
        self.loop.add(t3 - t0)
        self.commands += 1
        self._window_commands += 1

    def diagnostics_callback(self) -> None:
        now = time.monotonic()
        rate = self._window_commands / max(now - self._window_start, 1e-9)
        self._window_start, self._window_commands = now, 0
        inf50, inf99 = self.inference.percentiles()
        loop50, loop99 = self.loop.percentiles()
        stale = self.commands == 0 or rate == 0.0
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if stale else DiagnosticStatus.OK,
            name="policy_node: control loop",
            hardware_id="iiwa_rl",
            message="not commanding (inputs stale or missing)" if stale else f"commanding at {rate:.1f} Hz",
            values=[
                KeyValue(key=k, value=v)
                for k, v in (
                    ("policy", self.kind),
                    ("description", self.description),
                    ("command_rate_hz", f"{rate:.2f}"),
                    ("commands", str(self.commands)),
                    ("stale_skips", str(self.stale_skips)),
                    ("lost_samples", str(self.grid.lost)),
                    ("inference_p50_ms", f"{inf50:.4f}"),
                    ("inference_p99_ms", f"{inf99:.4f}"),
                    ("loop_p50_ms", f"{loop50:.4f}"),
                    ("loop_p99_ms", f"{loop99:.4f}"),
                )
            ],
        )
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(msg)


def parse_cli(argv: list[str]) -> str | None:
    """``--model PATH`` from the non-ROS command-line arguments."""
    parser = argparse.ArgumentParser(prog="policy_node", description="Run the SAC actor as a ROS 2 node.")
    parser.add_argument("--model", help="SB3 SAC .zip (also the ROS parameter 'model')")
    args, _ = parser.parse_known_args(argv)
    return args.model


def main(args=None) -> int:
    from rclpy.utilities import remove_ros_args

    argv = sys.argv if args is None else args
    model = parse_cli(remove_ros_args(argv)[1:])
    return run_node(lambda: PolicyNode(model), "policy_node", argv)


if __name__ == "__main__":
    sys.exit(main())
