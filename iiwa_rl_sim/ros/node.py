"""What every node of the stack shares: DDS setup, the executor, the ``main()`` skeleton,
the stop flag, declaring and checking parameters from a node's table
(:mod:`iiwa_rl_sim.params`). The QoS profiles are in :mod:`iiwa_rl_sim.ros.qos`.

Executors (docs/ros.md): ``rclpy.experimental.EventsExecutor`` (default) or
``SingleThreadedExecutor``, driven by a ``spin_once`` loop (an EventsExecutor ``spin()``
stopped from another thread hung here); never ``MultiThreadedExecutor``.
"""

from __future__ import annotations

import re
import signal
import sys
from typing import Any, Iterable
import time

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from iiwa_rl_sim.config import ConfigError
from iiwa_rl_sim.params import ParamError, ParamSpec
from iiwa_rl_sim.ros import dds
from iiwa_rl_sim.ros.qos import LATEST_SAMPLE_QOS


class LatestSample:
    """A subscription that no executor serves: its owner takes the newest sample when it
    wants one (the sim node: once per physics tick).

    Keep-last depth 1, reliable: DDS keeps only the newest sample and overwrites older
    ones in the middleware's own thread, so however fast messages come they cost nothing
    in Python until taken; an executor-served subscription instead runs (GIL, take,
    deserialize, callback) per message, and its events queue up in front of the timer's:
    a 10 kHz command flood cost the sim node 40-70 % of a core and, with rclpy's throttled
    logging on each bad command, starved its 240 Hz timer to 27 Hz (``benchmarks/sim_flood.py``).

    Args:
        node: the owner; the subscription is created on it (so it is its endpoint in the
            graph, with its remappings) and then taken out of ``node.subscriptions``, the
            list every executor serves, so no callback is ever registered for it. The
            owner must call :meth:`destroy` before the node is destroyed.
        msg_type, topic: as for ``create_subscription``.
    """

    QOS = LATEST_SAMPLE_QOS

    def __init__(self, node: Node, msg_type, topic: str) -> None:
        self._sub = node.create_subscription(msg_type, topic, _never_called, self.QOS)
        # CRUCIAL: out of the node's list, or the executor would serve it message by message.
        # rclpy 7.1 (pinned in setup.py) keeps it in Node._subscriptions, which both
        # executors read through Node.subscriptions; test_ros_sim's flood test fails if not.
        node._subscriptions.remove(self._sub)
        self.msg_type = msg_type

    def take(self):
        """``(message, age s)`` of the newest sample not taken yet, or None. The age is
        from the middleware's reception time stamp (system clock) to now, >= 0."""
        # as rclpy.wait_for_message takes its sample
        taken = self._sub.handle.take_message(self.msg_type, False)
        if taken is None:
            return None
        msg, info = taken
        received = info.get("received_timestamp") or 0
        age = max(0.0, (time.time_ns() - received) * 1e-9) if received else 0.0
        return msg, age

    def destroy(self) -> None:
        self._sub.destroy()


def _never_called(msg) -> None:  # pragma: no cover - LatestSample's subscription has no executor
    raise AssertionError("LatestSample is polled, not spun")


def stamp_seconds(stamp) -> float:
    """A builtin_interfaces/Time (a header stamp) in seconds; the inverse of
    :func:`iiwa_rl_sim.lockstep_wire.split_stamp`."""
    return stamp.sec + stamp.nanosec * 1e-9


def declare_parameters(node: Node, specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """Declare every parameter of a node's table and check its value; returns name -> value.

    Each is declared with the table's default and read-only flag, its allowed range as the
    descriptor's ``additional_constraints`` (``ros2 param describe`` shows it), and checked
    at once, so the first bad one ends the start with the table's one-line message
    (:class:`~iiwa_rl_sim.params.ParamError`, a ConfigError: exit status 2). A value of
    the wrong ROS type (``seed:=abc``, ``physics_hz:=240``) gets the same message.
    Parameters rclpy declares itself (``use_sim_time``) are only checked.
    """
    values: dict[str, Any] = {}
    for spec in specs:
        if spec.builtin:
            value = node.get_parameter(spec.name).value
        else:
            descriptor = ParameterDescriptor(description=spec.doc, additional_constraints=spec.describe(),
                                             read_only=spec.read_only)
            try:
                value = node.declare_parameter(spec.name, spec.default, descriptor).value
            except InvalidParameterTypeException:
                # not declared; read what was given through a dynamically typed declaration
                given = node.declare_parameter(spec.name, None, ParameterDescriptor(dynamic_typing=True)).value
                problem = spec.problem(given) or f"must be {spec.describe()}, got {given!r}"
                raise ParamError(f"parameter {spec.name} {problem}") from None
        values[spec.name] = spec.check(value)
    return values


_WRONG_TYPE = re.compile(r"Trying to set parameter '([^']*)' to '(.*)' of type '(\w+)', expecting type '(\w+)'")


def parameter_exception_text(exc: ParameterException) -> str:
    """One line for a ParameterException that escaped :func:`declare_parameters` (e.g. a
    parameter rclpy declares itself); the decimal-point hint only when it applies: an
    integer given for a floating-point parameter."""
    text = " ".join(str(exc).split())
    m = _WRONG_TYPE.search(text)
    if m is None:
        return text
    name, given, given_type, expected = m.groups()
    text = f"parameter {name} must be of type {expected.lower()}, got {given!r} ({given_type.lower()})"
    if given_type == "INTEGER" and expected == "DOUBLE" or given_type == "INTEGER_ARRAY" and expected == "DOUBLE_ARRAY":
        text += "; write floating-point values with a decimal point, e.g. 240.0"
    return text


def make_executor(kind: str, context=None):
    """``events`` (rclpy.experimental.EventsExecutor, default) or ``single``
    (SingleThreadedExecutor); never MultiThreadedExecutor (it starves here, docs/ros.md)."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    raise ConfigError(f"executor must be 'events' or 'single', got {kind!r}")


def call_until_answered(client, make_request, executor, deadline: float, resend_s: float = 1.0):
    """Call ``client`` and re-send ``make_request()`` every ``resend_s`` until any of the
    calls is answered, spinning ``executor``; the response, or None at ``deadline``
    (``time.monotonic()``). Only for idempotent requests: a request sent before the
    server's reader (or its reply writer) has matched ours is lost, and re-sending is the
    only cure a client has; every call stays pending, so a late answer to an earlier one
    counts."""
    futures: list = []
    while time.monotonic() < deadline:
        futures.append(client.call_async(make_request()))
        resend = min(time.monotonic() + resend_s, deadline)
        while time.monotonic() < resend:
            executor.spin_once(timeout_sec=0.05)
            done = next((f for f in futures if f.done()), None)
            if done is not None:
                return done.result()
    return None


class StopFlag:
    """Set by SIGINT/SIGTERM; a ``spin_once`` loop checks it between calls, so a callback
    is never cut off half-way by a context shutting down under it and the owner always
    leaves through its ``finally`` (close the bag, destroy the node, shut down).

    Use with ``rclpy.init(signal_handler_options=SignalHandlerOptions.NO)`` so rclpy does
    not install its own handlers. ``StopFlag()`` installs nothing; :meth:`install` does
    (and returns the flag), :meth:`restore` puts the previous handlers back.

    Attributes:
        signal: the number of the signal that set the flag, or None.
    """

    def __init__(self) -> None:
        self.signal: int | None = None
        self._previous: dict = {}

    def install(self, signals=(signal.SIGINT, signal.SIGTERM)) -> "StopFlag":
        for sig in signals:
            self._previous.setdefault(sig, signal.signal(sig, self._handler))
        return self

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def _handler(self, signum, frame) -> None:
        self.signal = signum

    def __bool__(self) -> bool:
        return self.signal is not None


def spin_node(node: Node, kind: str, stop: StopFlag | None = None) -> None:
    """Spin ``node`` with a ``spin_once`` loop until ``stop`` is set or the context ends."""
    executor = make_executor(kind, node.context)
    executor.add_node(node)
    try:
        while rclpy.ok(context=node.context) and not stop:
            try:
                executor.spin_once(timeout_sec=0.1)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception as exc:  # a bad message must never take the node down
                node.get_logger().error(f"callback failed and was skipped: {exc!r}", throttle_duration_sec=1.0)
    finally:
        executor.shutdown(timeout_sec=1.0)


def run_node(factory, name: str, args=None) -> int:
    """The common ``main()``: DDS setup, init, build, spin, always destroy + try_shutdown.

    SIGINT and SIGTERM end the spin loop between callbacks (exit status 0). A
    configuration error (bad parameter, bad model) ends the process with one line on
    stderr and exit status 2.
    """
    dds.apply_ros_environment()
    stop = StopFlag()
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as exc:  # a malformed -p rule or --params-file (rcl logs its own line first)
        detail = " ".join(str(exc).split(", at ")[0].split())
        print(f"{name}: error: the ROS arguments could not be parsed: {detail}", file=sys.stderr, flush=True)
        return 2
    stop.install()
    node = None
    try:
        node = factory()
        spin_node(node, node.get_parameter("executor").value if node.has_parameter("executor") else "events", stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        print(f"{name}: error: {' '.join(str(exc).split())}", file=sys.stderr, flush=True)  # one line
        return 2
    except ParameterException as exc:  # one rclpy declared itself, e.g. use_sim_time:=abc
        print(f"{name}: error: {parameter_exception_text(exc)}", file=sys.stderr, flush=True)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
