"""``curriculum_node``: goals and stages over ROS 2 (``ros2 run iiwa_rl_curriculum curriculum_node``).

Wraps :class:`~iiwa_rl_curriculum.episodes.EpisodeManager` (scheduler + task + goal
generator). Publishes ``/curriculum/goal`` (geometry_msgs/PointStamped) and
``/curriculum/stage`` (std_msgs/Int32), both transient-local so late joiners get the
current ones, and one ``/curriculum/episode`` (std_msgs/Float64MultiArray, layout
:attr:`EpisodeResult.FIELDS`) per finished episode, transient-local with the last 100
results (``iiwa_rl_sim.ros.qos.EPISODE_QOS``) so a late subscriber misses none.

With ``judge: true`` it judges episodes from ``/ee_position`` (sim-time stamps) and, with
``reset_sim: true``, calls ``/sim/reset`` before each new goal (and publishes the goal once
the sim has answered; until the node has discovered the service, a new episode waits for
it — logged once — and starts with the reset as soon as the service appears: no goal
without a reset); with ``wait_for_commands``
the first episode starts (from a sim reset) when the first valid
``/effort_controller/commands`` arrives (7 finite values: the sim's own
:func:`~iiwa_rl_sim.command_gate.validate_command`; a NaN or wrong-length command starts
nothing), so a policy that is still loading does not lose episodes; with
``wait_for_recorder: NAME`` it also waits until the node NAME (``iiwa-rl up --record``'s
recorder) has subscribed to every topic of an episode (:data:`EPISODE_TOPICS` and the
node's own three), so the bag holds episode 1 from its first sample. With ``judge: false`` a
trainer reports outcomes on ``/curriculum/outcome`` (std_msgs/Bool). Services
``/curriculum/advance`` and ``/curriculum/reset`` (std_srvs/Trigger, ``iiwa_rl_sim.ros.qos.SERVICE_QOS``:
keep-last 1000, so a burst of concurrent calls is answered in full).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from iiwa_rl_curriculum.episodes import CURRICULUM_NODE_PARAMS, EpisodeManager, EpisodeResult
from iiwa_rl_curriculum.scheduler import CurriculumError, CurriculumScheduler
from iiwa_rl_sim.config import TASK_PARAM_FIELDS, ConfigError, task_config_from_params
from iiwa_rl_sim.kinematics import home_ee_position
from iiwa_rl_sim.params import check_update
from iiwa_rl_sim.ros.node import declare_parameters, run_node, stamp_seconds
from iiwa_rl_sim.ros.qos import EPISODE_QOS, LATCHED_QOS, SAMPLE_STREAM_QOS, SERVICE_QOS
from iiwa_rl_sim.command_gate import CommandError, LogThrottle, validate_command

from geometry_msgs.msg import PointStamped  # noqa: E402
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Bool, Float64MultiArray, Int32
from std_srvs.srv import Trigger

RUNTIME_PARAMS = tuple(s.name for s in CURRICULUM_NODE_PARAMS if s.runtime and not s.builtin)

#: The other nodes' topics an episode is made of (``wait_for_recorder`` checks the recorder
#: subscribes to these and to the curriculum node's goal, stage and episode topics).
EPISODE_TOPICS = ("joint_states", "ee_position", "effort_controller/commands")


class CurriculumNode(Node):
    """See the module docstring."""

    def __init__(self) -> None:
        super().__init__("curriculum")
        # every parameter from the table: declared, then checked (ParamError -> main() exits 2)
        values = declare_parameters(self, CURRICULUM_NODE_PARAMS)
        g = lambda n: self.get_parameter(n).value  # noqa: E731
        task = task_config_from_params({n: g(n) for n in TASK_PARAM_FIELDS})
        if values["stage"] > task.num_stages:
            raise ConfigError(f"parameter stage must be an integer in [1, {task.num_stages}] (the stages of "
                              f"stage_half_extents), got {values['stage']}")
        if len(g("window_outcomes")) > g("window"):
            raise ConfigError(f"parameter window_outcomes must hold at most window ({g('window')}) outcomes, "
                              f"got {len(g('window_outcomes'))}")
        try:
            scheduler = CurriculumScheduler(task.num_stages, g("window"), g("threshold"), g("stage"))
            scheduler.load_window(c == "1" for c in g("window_outcomes"))
        except CurriculumError as exc:
            raise ConfigError(str(exc)) from exc
        home_ee = home_ee_position(g("home_pose"))
        seed = g("seed")
        try:
            self.manager = EpisodeManager(task, scheduler, home_ee, g("policy_hz"), None if seed < 0 else seed,
                                          hold_time=float(g("hold_time")))
        except ValueError as exc:
            raise ConfigError(str(exc)) from exc
        self.judge = bool(g("judge"))
        self.reset_sim = bool(g("reset_sim"))
        self.frame_id = g("frame_id")
        self.add_on_set_parameters_callback(self.parameters_callback)

        self.goal_pub = self.create_publisher(PointStamped, "~/goal", LATCHED_QOS)
        self.stage_pub = self.create_publisher(Int32, "~/stage", LATCHED_QOS)
        self.episode_pub = self.create_publisher(Float64MultiArray, "~/episode", EPISODE_QOS)
        if self.judge:  # judge: false takes outcomes, not samples (a trainer's 240 Hz stream, unread)
            self.create_subscription(PointStamped, "ee_position", self.ee_callback, SAMPLE_STREAM_QOS)
        self.create_subscription(Bool, "~/outcome", self.outcome_callback, 10)
        self.create_service(Trigger, "~/advance", self.advance_callback, qos_profile=SERVICE_QOS)
        self.create_service(Trigger, "~/reset", self.reset_callback, qos_profile=SERVICE_QOS)
        self.sim_reset = self.create_client(Trigger, g("sim_reset_service"), qos_profile=SERVICE_QOS)
        self._resetting = False  # a new episode waits for the sim's reset (sent or not yet)
        self._reset_waiting = False  # ... and the service was not there yet to send it to
        self._sim_reset_seen = False
        # the service's appearance is a graph event the node only sees by looking: 10 Hz
        self.create_timer(0.1, self._watch_sim_reset)
        # judge nothing until a controller commands: the first episode then starts from a
        # sim reset, not from an arm that fell while the policy was still loading
        self._armed = not (self.judge and g("wait_for_commands"))
        self._recorder = g("wait_for_recorder") if not self._armed else ""
        self._commanded = False  # a valid command came; with a recorder to wait for, not armed yet
        self._recorder_log = LogThrottle(5.0)
        if not self._armed:  # depth 1: only the newest command matters
            self._cmd_sub = self.create_subscription(Float64MultiArray, "effort_controller/commands", self.command_callback, 1)
            self._reject_log = LogThrottle(1.0)

        self.publish_stage()
        self.publish_goal()
        self.get_logger().info(
            f"ready: stage {self.manager.stage}/{scheduler.num_stages}, window {scheduler.window}, "
            f"threshold {scheduler.threshold:g}, judge {'on' if self.judge else 'off (outcomes from a trainer)'}, "
            f"goal {np.round(self.manager.goal, 4).tolist()} m"
        )

    # ------------------------------------------------------------------ parameters
    def parameters_callback(self, params) -> SetParametersResult:
        reason = check_update(CURRICULUM_NODE_PARAMS, [(p.name, p.value) for p in params])
        if reason is not None:
            return SetParametersResult(successful=False, reason=reason)
        for p in params:
            if p.name == "threshold":
                self.manager.scheduler.threshold = float(p.value)
            else:
                self.reset_sim = bool(p.value)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ inputs
    def command_callback(self, msg: Float64MultiArray) -> None:
        if self._armed:
            return
        # only a command the sim accepts is a controller commanding: the sim's own check
        # (7 finite values; clipping is no rejection), so NaN or wrong-length ones start nothing
        try:
            validate_command(msg.data, float("inf"))
        except CommandError as exc:
            if (held := self._reject_log.due(time.monotonic())) is not None:
                self.get_logger().warning(f"waiting for a controller: ignored a command the sim rejects too ({exc})"
                                          + (f"; {held} more since the last report" if held else ""))
            return
        if not self._commanded:
            self._commanded = True
            self.destroy_subscription(self._cmd_sub)
        self._try_arm()

    def _recorder_missing(self) -> list[str]:
        """The episode topics the ``wait_for_recorder`` node does not subscribe to yet."""
        topics = [self.resolve_topic_name(t) for t in EPISODE_TOPICS]
        topics += [p.topic_name for p in (self.goal_pub, self.stage_pub, self.episode_pub)]
        return [t for t in topics
                if not any(i.node_name == self._recorder for i in self.get_subscriptions_info_by_topic(t))]

    def _try_arm(self) -> None:
        """Episode 1 starts once a controller commands and (``wait_for_recorder``) the
        recorder is on every episode topic; called per command and by the 10 Hz timer."""
        if self._armed or not self._commanded:
            return
        if self._recorder:
            missing = self._recorder_missing()
            if missing:
                if self._recorder_log.due(time.monotonic()) is not None:
                    self.get_logger().info(f"a controller is commanding; waiting for the recorder {self._recorder} "
                                           f"to subscribe to {', '.join(missing)}")
                return
            self.get_logger().info(f"recorder {self._recorder} is on every episode topic")
        self._armed = True
        self.get_logger().info("a controller is commanding: episode 1 starts")
        self.next_episode(new_goal=False)

    def ee_callback(self, msg: PointStamped) -> None:
        if not self.judge or self._resetting or not self._armed:
            return
        t = stamp_seconds(msg.header.stamp)
        ee = np.array([msg.point.x, msg.point.y, msg.point.z])
        if not np.all(np.isfinite(ee)):
            self.get_logger().error("non-finite /ee_position ignored", throttle_duration_sec=1.0)
            return
        result = self.manager.observe(t, ee)
        if result is not None:
            self.end_episode(result)

    def outcome_callback(self, msg: Bool) -> None:
        if self.judge:
            self.get_logger().warning("outcome ignored: this node judges episodes itself (judge: true)", throttle_duration_sec=5.0)
            return
        self.end_episode(self.manager.finish(bool(msg.data)))

    # ------------------------------------------------------------------ services
    def advance_callback(self, request, response):
        try:
            response.message = self.manager.advance()
            response.success = True
        except CurriculumError as exc:
            response.success, response.message = False, f"refused: {exc}"
            return response
        self.publish_stage()
        self.next_episode()
        self.get_logger().info(response.message)
        return response

    def reset_callback(self, request, response):
        response.message = self.manager.reset()
        response.success = True
        self.publish_stage()
        self.next_episode()
        self.get_logger().info(response.message)
        return response

    # ------------------------------------------------------------------ episodes
    def end_episode(self, result: EpisodeResult) -> None:
        self.episode_pub.publish(Float64MultiArray(data=result.to_vector()))
        self.get_logger().info(
            f"episode {result.episode}: {'success' if result.success else 'failure'} at stage {result.stage}"
            + (f" after {result.duration:.2f} s" if result.duration == result.duration else "")
            + f", rolling success {result.rolling_success:.2f}"
        )
        if result.advanced:
            self.get_logger().info(f"stage advanced to {self.manager.stage}")
            self.publish_stage()
        self.next_episode()

    def next_episode(self, new_goal: bool = True) -> None:
        """New goal; with ``reset_sim`` the goal is published once the sim has reset."""
        if new_goal:
            self.manager.new_goal()
        else:
            self.manager.restart()
        if not (self.reset_sim and self.judge):
            self.publish_goal()
            return
        self._resetting = True
        if not self.sim_reset.service_is_ready():  # sent by _watch_sim_reset once it is
            if not self._reset_waiting:
                self.get_logger().warning(f"waiting for {self.sim_reset.srv_name}: the episode starts once the sim has reset")
            self._reset_waiting = True
            return
        self.sim_reset.call_async(Trigger.Request()).add_done_callback(self.sim_reset_done_callback)

    def _watch_sim_reset(self) -> None:
        """Note the sim's reset service once it appears, and send the reset an episode is
        waiting for (one for however many episodes began meanwhile: the newest goal is
        the one that starts); and look again for the recorder episode 1 waits for."""
        self._try_arm()
        if self._reset_waiting and not self.reset_sim:  # reset_sim turned off meanwhile
            self._reset_waiting = self._resetting = False
            self.publish_goal()
        if not (self.reset_sim and self.judge) or not self.sim_reset.service_is_ready():
            return
        if not self._sim_reset_seen:
            self._sim_reset_seen = True
            self.get_logger().info(f"sim reset service ready: {self.sim_reset.srv_name}")
        if self._reset_waiting:
            self._reset_waiting = False
            self.sim_reset.call_async(Trigger.Request()).add_done_callback(self.sim_reset_done_callback)

    def sim_reset_done_callback(self, future) -> None:
        self._resetting = False
        if future.exception() is not None:
            self.get_logger().error(f"sim reset failed: {future.exception()}")
        self.publish_goal()

    # ------------------------------------------------------------------ output
    def publish_goal(self) -> None:
        msg = PointStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.frame_id
        msg.point.x, msg.point.y, msg.point.z = (float(v) for v in self.manager.goal)
        self.goal_pub.publish(msg)

    def publish_stage(self) -> None:
        self.stage_pub.publish(Int32(data=self.manager.stage))


def main(args=None) -> int:
    return run_node(CurriculumNode, "curriculum_node", args)


if __name__ == "__main__":
    sys.exit(main())
