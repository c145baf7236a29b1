"""``RosReachEnv``: the reaching task as a Gymnasium env that drives ``sim_node`` over ROS 2.

Same spaces, reward, ``compute_reward``, ``set_stage``, ``terminate_on_success`` and
``reset(seed=, options={"goal", "stage"})`` as :class:`~iiwa_rl_sim.env.IiwaReachEnv`; the
physics runs in a separate ``sim_node`` process in **lock-step** mode:

* ``reset`` publishes ``/sim/lockstep/reset`` (``[seed or -1, stage, goal or NaN]``) and
  waits for the ``/sim/lockstep/state`` reply. The node does what ``IiwaReachEnv.reset``
  does, in the same order, from one generator: a seed makes Gymnasium's
  ``np_random(seed)`` and rebuilds the world, then the domain randomization is drawn,
  then the goal from the stage's box (:class:`~iiwa_rl_sim.lockstep.LockstepSim`); the
  reply carries the goal. The node is the one owner of the episode generator, exactly
  as the in-process env is of its own.
* ``step`` publishes 300 N·m · clip(a, −1, 1) on ``/effort_controller/commands``; the node
  does exactly one policy step (4 substeps) and replies with the new state; the
  observation is built by the same :class:`~iiwa_rl_sim.observation.ObservationBuilder`.
* with ``publish_topics`` (the default) the run looks like a deployment on the public
  topics: the sim node publishes every physics sample (``/joint_states``,
  ``/ee_position``, ``/clock`` at 240 Hz of sim time), and this env publishes each
  episode's goal on ``/curriculum/goal`` (latched, stamped at the reset) unless a
  curriculum node does. ``record=DIR`` records all of it to MCAP (``iiwa-rl train
  --transport ros --record DIR [--max-bag-size BYTES]``). The lock-step extras beyond the
  public topics are the two private ones above: the reset request and the state reply.

Same seed + same actions ⇒ identical observations (``test/test_ros_env.py`` checks
≥ 1,000 steps across resets, randomization on).

Construction (the trainer's ``--transport ros``)::

    env = RosReachEnv(sim_config, task_config, stage=1, terminate_on_success=True)

starts its own ``sim_node`` (installed executable, lock-step mode, the physics of
``sim_config`` as parameters) on a fresh DDS domain and stops it on :meth:`close`. With
``start_sim=False`` it connects to a lock-step ``sim_node`` already running on
``domain_id``; its parameters (physics, goal boxes, ``mode: lockstep``) are read through
``/sim/get_parameters`` and any difference raises :class:`RosTransportError`.
With ``curriculum_node=True`` a ``curriculum_node`` (``judge:=false``) is the run's
curriculum, on its public topics: each reset takes the episode's goal from
``/curriculum/goal`` (a new one after every reported outcome; a reset that ends no episode
keeps the current goal) and its stage from ``/curriculum/stage``, and each finished
episode's success goes to ``/curriculum/outcome``. ``start_curriculum={params}`` starts
that node as a child process with these parameters (``iiwa-rl train --transport ros`` does,
from the run's config and scheduler: see :func:`curriculum_node_params`). When the
trainer's scheduler also calls :meth:`set_stage` (its ``CurriculumWrapper`` sees the same
outcomes, so it mirrors the node), a reset waits until the node's stage is the one set and
raises :class:`RosTransportError` if they part. Without a curriculum node the stage is the
env's own (``set_stage``, as with ``IiwaReachEnv``) and the sim node draws the goals.

The env's parts, each in its own module: the nodes' parameters (:mod:`.ros_node_params`),
the child processes (:mod:`.ros_children`), the lock-step RPC (:mod:`.ros_lockstep`), the
parameter check (:mod:`.ros_param_check`) and the curriculum link (:mod:`.ros_curriculum`).
"""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np

from iiwa_rl_policy.training.ros_children import start_node, tail
from iiwa_rl_policy.training.ros_curriculum import CurriculumLink
from iiwa_rl_policy.training.ros_errors import RosTransportError
from iiwa_rl_policy.training.ros_lockstep import LockstepClient
from iiwa_rl_policy.training.ros_node_params import (
    curriculum_node_params,
    node_yaml,
    refuse_untransported,
    sim_params_yaml,
    yaml_params,
)
from iiwa_rl_policy.training.ros_param_check import check_sim_parameters
from iiwa_rl_sim.actuation import scale_action
from iiwa_rl_sim.config import SimConfig, TaskConfig
from iiwa_rl_sim.env_core import ReachEnvCore
from iiwa_rl_sim.lockstep_wire import MAX_SEED, LockstepState, ResetRequest
from iiwa_rl_sim.ros import dds, launcher


#: Seconds between our node seeing the recorder's readers and the first request.
RECORDER_SETTLE_S = 1.0


class TopicRecorder(Protocol):
    """What :class:`RosReachEnv` needs of a recorder it spins (the bag package's
    ``InProcessRecorder`` is one; training does not import the bag package)."""

    node: Any  # an rclpy Node in the env's context

    def subscribed(self, topics: list[str]) -> bool: ...  # a matched subscription on each

    def counts(self) -> dict[str, int]: ...  # messages written per topic

    @property
    def size(self) -> int: ...  # bytes written

    def close(self) -> Any: ...


class RosReachEnv(ReachEnvCore):
    """``IiwaReach`` over ROS 2 in lock-step (see the module docstring).

    Args:
        sim_config: physics settings, sent to the sim node as parameters.
        task_config: task settings (goals, δ, time limit, velocity scale).
        stage: initial curriculum stage, 1..3.
        terminate_on_success: end the episode when the goal is reached.
        domain_id: DDS domain; default a fresh one (``start_sim``) or ``ROS_DOMAIN_ID``.
        start_sim: start a lock-step ``sim_node`` child process (and stop it on close).
        timeout: seconds to wait for any reply of the sim node.
        startup_timeout: seconds to wait for the node to start and be discovered.
        curriculum_node: goals from ``/curriculum/goal``, stages from ``/curriculum/stage``,
            outcomes to ``/curriculum/outcome`` (a ``curriculum_node`` with ``judge:=false``).
        start_curriculum: parameters of a ``curriculum_node`` to start as a child process
            (and stop on close); implies ``curriculum_node``.
        log: file for the sim node's output (default: a temporary file).
        publish_topics: the sim node also publishes ``/joint_states``, ``/ee_position``
            and ``/clock`` at every physics step (sim parameter ``lockstep_topics``), and
            the observation is read from those samples, as a deployed policy reads them;
            False: from the lock-step reply only (less work, nothing to record or view).
        recorder: ``context -> recorder`` (see :class:`TopicRecorder`; ``iiwa-rl train
            --record`` passes :class:`iiwa_rl_policy.bag.recorder.InProcessRecorder`): a
            recorder node spun by this env's executor on its domain. The first request
            waits until it has matched every topic of the run, and :meth:`close` until it
            has every message sent, so the bag holds the whole run. Needs ``publish_topics``.
    """

    metadata = {"render_modes": [], "render_fps": 60}

    def __init__(
        self, sim_config: SimConfig | dict | None = None, task_config: TaskConfig | dict | None = None,
        stage: int = 1, terminate_on_success: bool = True,
        domain_id: int | None = None,
        start_sim: bool = True,
        timeout: float = 10.0,
        startup_timeout: float = 60.0,
        curriculum_node: bool = False,
        log: str | Path | None = None,
        publish_topics: bool = True,
        recorder: Callable[[Any], "TopicRecorder"] | None = None,
        start_curriculum: dict[str, Any] | None = None,
    ) -> None:
        self._closed = True  # until the core is built (close() may run from __del__)
        super().__init__(sim_config, task_config, stage, terminate_on_success)
        refuse_untransported(self.sim_config, self.task_config)
        self.timeout = float(timeout)
        self.use_curriculum_node = bool(curriculum_node) or start_curriculum is not None
        if recorder is not None and not publish_topics:
            raise ValueError("a recorder needs publish_topics (the sim node's /joint_states, /ee_position, /clock)")
        self.publish_topics = bool(publish_topics)
        self._make_recorder = recorder
        self.recorder: TopicRecorder | None = None
        self._recorder_seen: float | None = None
        self._sent: Counter[str] = Counter()  # messages this env published per topic, and replies heard
        self._closed = False
        self._proc = None
        self._curriculum_proc = None
        self._ctx = None
        self._node = None
        self._executor = None
        self._lockstep: LockstepClient | None = None
        self._curriculum: CurriculumLink | None = None  # with a curriculum node
        self._own_domain = False

        if domain_id is None:
            env_id = os.environ.get("ROS_DOMAIN_ID", "")
            if start_sim or not env_id.isdigit():
                domain_id, self._own_domain = dds.fresh_domain_id(), True
            else:
                domain_id = int(env_id)
        self.domain_id = int(domain_id)
        try:
            if start_sim:
                self._tmp, self.log_path, self._proc = start_node(
                    "sim", sim_params_yaml(self.sim_config, self.task_config, publish_topics,
                                           markers=recorder is not None), self.domain_id,
                    prefix="iiwa-rl-rosenv-", params_name="sim_lockstep.yaml", log_name="sim_node.log", log=log)
            if start_curriculum is not None:
                self._tmp_c, self.curriculum_log_path, self._curriculum_proc = start_node(
                    "curriculum", node_yaml("curriculum", start_curriculum), self.domain_id,
                    prefix="iiwa-rl-rosenv-curriculum-", params_name="curriculum.yaml", log_name="curriculum_node.log")
            self._connect(startup_timeout)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ ROS plumbing
    def _connect(self, startup_timeout: float) -> None:
        import time

        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from iiwa_rl_sim.ros.node import make_executor
        from iiwa_rl_sim.ros.qos import LATCHED_QOS

        dds.apply_ros_environment(self.domain_id)
        self._ctx = rclpy.Context()
        rclpy.init(context=self._ctx, domain_id=self.domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self._node = rclpy.create_node("ros_reach_env", context=self._ctx)
        self._lockstep = LockstepClient(self._node, self._sent, self.timeout, self._spin, self._sim_silence)
        self._samples: dict[str, dict[tuple[int, int], Any]] = {"js": {}, "ee": {}}
        self._js_sub = self._ee_sub = None
        if self.publish_topics:
            # the observation comes from the public state topics, as a deployed policy's does
            from geometry_msgs.msg import PointStamped
            from sensor_msgs.msg import JointState

            self._js_sub = self._node.create_subscription(JointState, "/joint_states", self._js_callback, 100)
            self._ee_sub = self._node.create_subscription(PointStamped, "/ee_position", self._ee_callback, 100)
        self._goal_pub = None
        if self.publish_topics and not self.use_curriculum_node:
            # this env is the run's curriculum: each episode's goal on /curriculum/goal,
            # latched and stamped at the reset's sim time, as curriculum_node publishes it
            from geometry_msgs.msg import PointStamped

            self._PointStamped = PointStamped
            self._goal_pub = self._node.create_publisher(PointStamped, "/curriculum/goal", LATCHED_QOS)
        if self.use_curriculum_node:
            self._curriculum = CurriculumLink(self._node, self.task.check_stage, self._sent, self.timeout, self._spin,
                                              self._curriculum_alive)
        self._executor = make_executor("events", self._ctx)
        self._executor.add_node(self._node)
        if self._make_recorder is not None:
            self.recorder = self._make_recorder(self._ctx)
            self._executor.add_node(self.recorder.node)
        deadline = time.monotonic() + startup_timeout
        while not self._connected():
            if self._proc is not None and self._proc.poll() is not None:
                raise RosTransportError(f"sim_node exited with status {self._proc.returncode}; see {self.log_path}")
            if self._curriculum_proc is not None and self._curriculum_proc.poll() is not None:
                raise RosTransportError(f"curriculum_node exited with status {self._curriculum_proc.returncode}: "
                                        + tail(self.curriculum_log_path))
            if time.monotonic() > deadline:
                missing = ("a lock-step sim_node" if not self._sim_connected()
                           else "the recorder subscribed to every topic" if not self._recorder_connected()
                           else "a curriculum_node (judge:=false) answering")
                raise RosTransportError(f"no {missing} found on DDS domain {self.domain_id} within {startup_timeout:g} s")
            self._executor.spin_once(timeout_sec=0.05)
        self._check_remote_parameters(max(5.0, deadline - time.monotonic()))

    def _recorder_connected(self) -> bool:
        """The recorder has a subscription, matched to its publisher, on every topic of the
        run; then a moment more, so the sim node's writers have matched it too (they learn
        of its readers from the same discovery traffic)."""
        import time

        if self.recorder is None:
            return True
        if self._recorder_seen is not None:
            return time.monotonic() - self._recorder_seen >= RECORDER_SETTLE_S
        if self.recorder.subscribed(self._run_topics()) and self._lockstep.cmd_pub.get_subscription_count() >= 2:
            self._recorder_seen = time.monotonic()
        return False

    def _run_topics(self) -> list[str]:
        topics = ["/joint_states", "/ee_position", "/clock", "/effort_controller/commands",
                  "/sim/lockstep/reset", "/sim/lockstep/state"]
        if self.use_curriculum_node:
            return topics + ["/curriculum/goal", "/curriculum/stage", "/curriculum/outcome", "/curriculum/episode"]
        return topics + (["/curriculum/goal"] if self._goal_pub is not None else [])

    @property
    def recorded_bytes(self) -> int | None:
        """Bytes of the run's bag so far (every file of a split bag), or None when not recording."""
        return None if self.recorder is None else self.recorder.size

    def _expected_recording(self) -> dict[str, int]:
        """Messages the bag must hold once everything sent has arrived."""
        n = dict(self._sent)
        samples = self.sim_config.substeps * n.get("/effort_controller/commands", 0) + n.get("/sim/lockstep/reset", 0)
        for topic in ("/joint_states", "/ee_position", "/clock"):
            n[topic] = samples
        if self.use_curriculum_node:  # the curriculum node's: one result per outcome, and what we heard
            n["/curriculum/episode"] = n.get("/curriculum/outcome", 0)
            n["/curriculum/goal"] = self._curriculum.goals_heard
        return n

    def _sim_connected(self) -> bool:
        topics = self._js_sub is None or (self._js_sub.get_publisher_count() and self._ee_sub.get_publisher_count())
        return bool(self._lockstep.connected() and topics)

    def _connected(self) -> bool:
        """Every endpoint matched before the first request, so no sample can be lost: our
        writers see the sim's readers (and the curriculum node's outcome reader), our
        readers see their writers, and the curriculum node's latched stage has arrived
        (so the first reset already uses it). Publishing before the match is what lost
        outcomes (the writer had 0 subscribers)."""
        if not self._sim_connected() or not self._recorder_connected():
            return False
        return self._curriculum is None or self._curriculum.connected()

    def _check_remote_parameters(self, timeout: float) -> None:
        """The sim node runs lock-step with our physics and goal boxes, and knows our readers
        (the handshake before the first request: :mod:`.ros_param_check`)."""
        expected = yaml_params(self.sim_config, self.task_config)
        expected["lockstep_topics"] = self.publish_topics
        check_sim_parameters(self._node, self._executor, expected, timeout)

    def _js_callback(self, msg) -> None:
        self._keep("js", msg.header.stamp, (np.array(msg.position, dtype=np.float64),
                                            np.array(msg.velocity, dtype=np.float64)))

    def _ee_callback(self, msg) -> None:
        self._keep("ee", msg.header.stamp, np.array([msg.point.x, msg.point.y, msg.point.z], dtype=np.float64))

    def _keep(self, kind: str, stamp, value) -> None:
        store = self._samples[kind]
        store[(stamp.sec, stamp.nanosec)] = value
        while len(store) > 64:  # the last few steps' samples are all a request can need
            store.pop(next(iter(store)))

    def _public_state(self, state: LockstepState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, EE) from the ``/joint_states`` and ``/ee_position`` samples stamped at the
        reply's sim time — the same doubles the reply carries, read as a deployed policy
        reads them. Without ``publish_topics``, the reply's own; with ``obs_noise_std`` the
        reply's observed joint state (the node draws the encoder noise, /joint_states stays
        the truth)."""
        import time

        if any(self.task_config.obs_noise_std):
            return state.observed_position, state.observed_velocity, state.ee_position
        if self._js_sub is None:
            return state.position, state.velocity, state.ee_position
        from iiwa_rl_sim.lockstep_wire import split_stamp

        key = split_stamp(state.sim_time)
        deadline = time.monotonic() + self.timeout
        while key not in self._samples["js"] or key not in self._samples["ee"]:
            if time.monotonic() > deadline:
                raise RosTransportError(f"no /joint_states + /ee_position sample stamped {key} within "
                                        f"{self.timeout:g} s of the sim node's reply")
            self._executor.spin_once(timeout_sec=0.01)
        q, qd = self._samples["js"][key]
        return q, qd, self._samples["ee"][key]

    def set_stage(self, stage: int) -> None:
        """As :meth:`IiwaReachEnv.set_stage`; with a curriculum node the next reset also
        waits until the node is at this stage (a trainer's scheduler mirrors the node)."""
        super().set_stage(stage)
        if self.use_curriculum_node:
            self._curriculum.stage_wanted = self.stage

    def _curriculum_alive(self) -> str:
        proc = self._curriculum_proc
        if proc is None or proc.poll() is None:
            return ""
        return f" (it exited with status {proc.returncode}: {tail(self.curriculum_log_path)})"

    def _sim_silence(self) -> str:
        """Why no reply came: the sim node's exit status and log, where it is ours."""
        alive = self._proc is None or self._proc.poll() is None
        return (f"sim_node did not answer within {self.timeout:g} s on DDS domain {self.domain_id}"
                + ("" if alive else f" (it exited with status {self._proc.returncode})")
                + ("" if self._proc is None else f"; its log: {tail(self.log_path)}"))

    def _spin(self, timeout: float) -> None:
        self._executor.spin_once(timeout_sec=timeout)

    # ------------------------------------------------------------------ transport: the sim node
    def _check_seed(self, seed: int | None) -> None:
        if seed is not None and not 0 <= int(seed) < MAX_SEED:
            raise ValueError(f"seed must be an integer in [0, 2**53), got {seed!r}")

    def _physics_reset(self, seed: int | None, goal: np.ndarray | None):
        if self.use_curriculum_node:
            node_goal, self.stage = self._curriculum.next_goal()
            goal = node_goal if goal is None else goal  # a goal given in options wins
        state = self._lockstep.reset(ResetRequest(None if seed is None else int(seed), self.stage, goal))
        self._step_count = state.step
        self.limited_joint_steps = state.limited_steps
        if self._goal_pub is not None:
            self._publish_goal(state)
        dynamics = {"mass_scale": state.mass_scale.copy(), "lateral_friction": state.lateral_friction}
        return state.goal, dynamics, self._public_state(state)

    def _physics_step(self, action: np.ndarray):
        # the same arithmetic as IiwaSimulator.step_normalized, so the torques are equal bit for bit
        tau = scale_action(action, self.sim_config.torque_limit, self.judge.torque_scale)
        state = self._lockstep.step(tau, self._step_count + 1)
        self._step_count = state.step
        self.safety_stop = state.safety_stop
        self.limited_joint_steps = state.limited_steps
        self.last_state = state  # the lock-step reply (its effort: the torque that acted)
        return self._public_state(state)

    def _publish_goal(self, state: LockstepState) -> None:
        from iiwa_rl_sim.lockstep_wire import split_stamp

        msg = self._PointStamped()
        msg.header.frame_id = "world"
        msg.header.stamp.sec, msg.header.stamp.nanosec = split_stamp(state.sim_time)
        msg.point.x, msg.point.y, msg.point.z = (float(v) for v in state.goal)
        self._goal_pub.publish(msg)
        self._sent["/curriculum/goal"] += 1

    def _episode_end(self, done: bool, info: dict[str, Any]) -> None:
        if self.use_curriculum_node and done:
            self._curriculum.report_outcome(bool(info["is_success"]))

    def close(self) -> None:
        """Stop the sim node (if started here) and the ROS context; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            if self.recorder is not None:
                self._drain_recorder()
            if self._executor is not None:
                self._executor.shutdown(timeout_sec=1.0)
            if self._node is not None:
                self._node.destroy_node()
            if self._ctx is not None:
                import rclpy

                rclpy.try_shutdown(context=self._ctx)
        finally:
            launcher.stop([p for p in (self._proc, self._curriculum_proc) if p is not None])
            if self._own_domain:
                dds.release_domain_id(self.domain_id)

    def _drain_recorder(self, timeout: float = 10.0) -> None:
        """Spin until the recorder has every message sent (all of it is on this host
        already), then close the bag; a shortfall after ``timeout`` s is said, not hidden."""
        import sys
        import time

        want = self._expected_recording()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            got = self.recorder.counts()
            if all(got.get(t, 0) >= n for t, n in want.items()):
                break
            self._executor.spin_once(timeout_sec=0.01)
        got = self.recorder.counts()
        short = {t: (got.get(t, 0), n) for t, n in want.items() if got.get(t, 0) < n}
        if short:
            print(f"RosReachEnv: the bag misses messages (recorded, sent): {short}", file=sys.stderr)
        self.recorder.close()

    def __del__(self) -> None:  # pragma: no cover
        try:
            self.close()
        except Exception:
            pass


def make_ros_env_factory(start_curriculum: bool = True, **kwargs: Any):
    """``(cfg, stage, terminate_on_success, scheduler=None) -> RosReachEnv`` for
    :class:`~iiwa_rl_policy.training.Trainer`: ``iiwa-rl train --transport ros`` trains
    through a lock-step ``sim_node`` child process and, with ``start_curriculum``, a
    ``curriculum_node`` child (:func:`curriculum_node_params` from the run's config, seed
    and scheduler) over real DDS, with the same trainer as the in-process transport.
    ``kwargs`` go to :class:`RosReachEnv` (e.g. ``start_sim=False`` to use a running node)."""

    def factory(cfg, stage: int, terminate_on_success: bool, scheduler=None) -> RosReachEnv:
        sim, task = cfg.sim_config(), cfg.task_config()
        extra = dict(kwargs)
        if start_curriculum:
            extra["start_curriculum"] = curriculum_node_params(sim, task, cfg.seed, stage, scheduler)
        return RosReachEnv(sim, task, stage=stage, terminate_on_success=terminate_on_success, **extra)

    return factory
