"""The lock-step RPC of a ``RosReachEnv`` with its sim node: a reset request on
``/sim/lockstep/reset`` or a step command on ``/effort_controller/commands``, published
once, answered by the first ``/sim/lockstep/state`` reply that fits it (the wire format:
:mod:`iiwa_rl_sim.lockstep_wire`).

A request is never re-sent: the topics are reliable and the env's writers have matched
the node's readers before the first request, so nothing is lost; a resent reset could
land after the next step command (another topic) and reset mid-episode. A reply the node
marks rejected (paused, or an invalid request) raises
:class:`~iiwa_rl_policy.training.ros_errors.RosTransportError`, as does silence past the
timeout.
"""

from __future__ import annotations

import time
from collections import Counter
from typing import Any, Callable

import numpy as np

from iiwa_rl_policy.training.ros_errors import RosTransportError
from iiwa_rl_sim.lockstep_wire import STATUS_REJECTED, STATUS_RESET, STATUS_STEPPED, LockstepState, ResetRequest


class LockstepClient:
    """The three lock-step endpoints on ``node``, and the requests over them.

    Args:
        node: the env's rclpy node (the endpoints are made here, in this order).
        sent: messages published and replies heard, per topic (the env's count, for the bag).
        timeout: seconds to wait for a reply.
        spin: ``spin(seconds)``: one turn of the env's executor.
        silence: the message when no reply came in time (which node, and why, if known).
    """

    def __init__(self, node: Any, sent: Counter, timeout: float, spin: Callable[[float], None],
                 silence: Callable[[], str]) -> None:
        from rclpy.qos import QoSProfile
        from std_msgs.msg import Float64MultiArray

        self._Float64MultiArray = Float64MultiArray
        self._sent = sent
        self.timeout = float(timeout)
        self._spin = spin
        self._silence = silence
        self._replies: list[LockstepState] = []
        qos = QoSProfile(depth=10)
        self.cmd_pub = node.create_publisher(Float64MultiArray, "effort_controller/commands", qos)
        self.reset_pub = node.create_publisher(Float64MultiArray, "/sim/lockstep/reset", qos)
        self.state_sub = node.create_subscription(Float64MultiArray, "/sim/lockstep/state", self._state_callback, qos)

    def connected(self) -> bool:
        """The node's readers see our writers and our reader sees its writer."""
        return bool(self.cmd_pub.get_subscription_count() and self.reset_pub.get_subscription_count()
                    and self.state_sub.get_publisher_count())

    def reset(self, request: ResetRequest) -> LockstepState:
        """Send a reset; the node's reply once it has reset."""
        return self._request(self.reset_pub, request.encode(),
                             lambda r: r.status == STATUS_RESET or _raise_rejected(r, "reset"))

    def step(self, tau: np.ndarray, step: int) -> LockstepState:
        """Send the torques ``tau``; the node's reply once it has done step number ``step``."""
        return self._request(self.cmd_pub, tau.tolist(),
                             lambda r: (r.status == STATUS_STEPPED and r.step == step) or _raise_rejected(r, "command"))

    def _request(self, pub, data: list[float], accept) -> LockstepState:
        """Publish ``data`` and wait for the first reply ``accept`` takes."""
        msg = self._Float64MultiArray()
        msg.data = data
        self._replies.clear()
        pub.publish(msg)
        topic = pub.topic_name
        self._sent[topic] += 1
        start = time.monotonic()
        while True:
            while self._replies:
                reply = self._replies.pop(0)
                verdict = accept(reply)
                if verdict:
                    self._replies.clear()
                    return reply
            now = time.monotonic()
            if now - start > self.timeout:
                raise RosTransportError(self._silence())
            self._spin(0.01)

    def _state_callback(self, msg) -> None:
        self._sent["/sim/lockstep/state"] += 1
        try:
            self._replies.append(LockstepState.decode(msg.data))
        except ValueError:
            pass


def _raise_rejected(reply: LockstepState, what: str) -> bool:
    if reply.status == STATUS_REJECTED:
        raise RosTransportError(f"the sim node rejected the {what} (paused, or invalid); see its log")
    return False


__all__ = ["LockstepClient"]
