"""A ``RosReachEnv``'s link to a ``curriculum_node`` (``judge:=false``) that is the run's
curriculum, on its public topics: each reset takes the episode's goal from
``/curriculum/goal`` (a new one after every reported outcome; a reset that ends no episode
keeps the current goal) and its stage from ``/curriculum/stage``, and each finished
episode's success goes to ``/curriculum/outcome``.

When the trainer's scheduler mirrors the node (its ``CurriculumWrapper`` sees the same
outcomes and sets the env's stage), a reset waits until the node's stage is the one set,
and :class:`~iiwa_rl_policy.training.ros_errors.RosTransportError` says so if they part.
"""

from __future__ import annotations

import time
from collections import Counter
from typing import Any, Callable

import numpy as np

from iiwa_rl_policy.training.ros_errors import RosTransportError


class CurriculumLink:
    """The curriculum node's three topics on ``node``, and what was last heard on them.

    Args:
        node: the env's rclpy node (the endpoints are made here, in this order).
        check_stage: the task's stage check (a stage out of range is not taken).
        sent: messages published and heard, per topic (the env's count, for the bag).
        timeout: seconds to wait for the node's goal (or stage) at a reset.
        spin: ``spin(seconds)``: one turn of the env's executor.
        gone: why the node may be silent (" (it exited ...)"), or "".
    """

    def __init__(self, node: Any, check_stage: Callable[[int], int], sent: Counter, timeout: float,
                 spin: Callable[[float], None], gone: Callable[[], str]) -> None:
        from geometry_msgs.msg import PointStamped
        from std_msgs.msg import Bool, Int32

        from iiwa_rl_sim.ros.qos import LATCHED_QOS

        self._Bool = Bool
        self._check_stage = check_stage
        self._sent = sent
        self.timeout = float(timeout)
        self._spin = spin
        self._gone = gone
        self.stage: int | None = None  # the node's, as last heard
        self.stage_wanted: int | None = None  # set_stage's, when a trainer's scheduler mirrors the node
        self.goal: np.ndarray | None = None
        self.goals_heard = 0  # /curriculum/goal messages received
        self._goals_taken = 0  # ... when the current episode took its goal
        self._outcome_pending = False  # an outcome sent since the last reset: a new goal is due
        self.outcome_pub = node.create_publisher(Bool, "/curriculum/outcome", 10)
        self.stage_sub = node.create_subscription(Int32, "/curriculum/stage", self._stage_callback, LATCHED_QOS)
        self.goal_sub = node.create_subscription(PointStamped, "/curriculum/goal", self._goal_callback, LATCHED_QOS)

    @property
    def stage_seen(self) -> bool:
        """The curriculum node's latched stage has arrived."""
        return self.stage is not None

    def connected(self) -> bool:
        """The node reads our outcomes, its stage and a goal have arrived (so the first
        reset already uses them)."""
        return bool(self.outcome_pub.get_subscription_count() and self.stage_sub.get_publisher_count()
                    and self.stage_seen and self.goals_heard)

    def next_goal(self) -> tuple[np.ndarray, int]:
        """(goal, stage) of the episode a reset starts: after an outcome a goal newer than
        the last one taken, else the current one; with a mirroring scheduler, once the
        node's stage is :attr:`stage_wanted`."""
        need = self._goals_taken + 1 if self._outcome_pending else 1
        deadline = time.monotonic() + self.timeout
        for _ in range(10):  # pick up what has arrived (an advance by service, a new stage)
            self._spin(0.0)
        while self.goals_heard < need or (self.stage_wanted is not None and self.stage != self.stage_wanted):
            if time.monotonic() > deadline:
                if self.goals_heard < need:
                    raise RosTransportError(f"the curriculum node sent no new goal within {self.timeout:g} s of the "
                                            "episode's outcome" + self._gone())
                raise RosTransportError(f"the curriculum node is at stage {self.stage}, the trainer's "
                                        f"scheduler at {self.stage_wanted}: they saw different outcomes")
            self._spin(0.01)
        self._goals_taken, self._outcome_pending = self.goals_heard, False
        return self.goal.copy(), self.stage

    def report_outcome(self, success: bool) -> None:
        """An episode ended: its success to the node (which then draws a new goal)."""
        self.outcome_pub.publish(self._Bool(data=bool(success)))
        self._sent["/curriculum/outcome"] += 1
        self._outcome_pending = True

    def _stage_callback(self, msg) -> None:
        try:
            self.stage = self._check_stage(int(msg.data))
        except ValueError:
            pass
        self._sent["/curriculum/stage"] += 1

    def _goal_callback(self, msg) -> None:
        goal = np.array([msg.point.x, msg.point.y, msg.point.z], dtype=np.float64)
        if np.all(np.isfinite(goal)):
            self.goal = goal
            self.goals_heard += 1


__all__ = ["CurriculumLink"]
