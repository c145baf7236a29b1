"""A running sim node's parameters read back (``/sim/get_parameters``) and compared with
what a ``RosReachEnv`` expects of it (:func:`~iiwa_rl_policy.training.ros_node_params.yaml_params`:
lock-step mode, the env's physics and goal boxes); any difference is a
:class:`~iiwa_rl_policy.training.ros_errors.RosTransportError` naming each parameter.

The round trip is also the handshake before the first request: matching is one-sided, and
the env's readers seeing the node's writers does not mean its writers see the env's
readers; a reply written before they do is lost (volatile QoS), and the first reset then
waits out its timeout (CI, under load). A participant announces its readers in order on
one reliable discovery writer, and this client's reply reader is announced after every
reader of the env and its recorder, so a reply from the node's parameter service means
the node has matched all of them. The request is read-only, so it is re-sent each second
until one is answered (:func:`iiwa_rl_sim.ros.node.call_until_answered`).
"""

from __future__ import annotations

import time
from typing import Any, Sequence

from iiwa_rl_policy.training.ros_errors import RosTransportError


def check_sim_parameters(node: Any, executor: Any, expected: dict[str, Any], timeout: float) -> None:
    """Read ``expected``'s parameters from the sim node within ``timeout`` s; raise if any differs."""
    from rcl_interfaces.srv import GetParameters

    from iiwa_rl_sim.ros.node import call_until_answered

    client = node.create_client(GetParameters, "/sim/get_parameters")
    deadline = time.monotonic() + timeout
    while not client.service_is_ready():
        if time.monotonic() > deadline:
            raise RosTransportError("the sim node's parameter service /sim/get_parameters did not appear")
        executor.spin_once(timeout_sec=0.05)
    names = list(expected)
    reply = call_until_answered(client, lambda: GetParameters.Request(names=names), executor, deadline)
    if reply is None:
        raise RosTransportError("the sim node did not report its parameters")
    from rclpy.parameter import parameter_value_to_python

    wrong = parameter_mismatches(expected, names, [parameter_value_to_python(v) for v in reply.values])
    node.destroy_client(client)
    if wrong:
        raise RosTransportError("the running sim node does not match this env: " + ", ".join(wrong))


def parameter_mismatches(expected: dict[str, Any], names: Sequence[str], values: Sequence[Any]) -> list[str]:
    """``"name=got (this env: want)"`` for each parameter whose value differs (lists
    element by element, as floats)."""
    wrong = []
    for name, got in zip(names, values):
        want = expected[name]
        if isinstance(want, list):
            same = isinstance(got, (list, tuple)) and len(got) == len(want) and all(float(a) == float(b) for a, b in zip(got, want))
        else:
            same = got == want
        if not same:
            wrong.append(f"{name}={got!r} (this env: {want!r})")
    return wrong


__all__ = ["check_sim_parameters", "parameter_mismatches"]
