"""Test helper: receive one topic in raw form and write what arrived as JSON.

Prints ``ready`` once subscribed, then writes ``{"received": [[monotonic_ns, hex], ...]}``
to ``--out`` when ``--count`` messages arrived or ``--timeout`` passed, and exits 0.
``--resume SERVICE``: once this subscription has matched a publisher (its own side of the
match: the publisher's side is what ``--wait-for-subscribers`` waits for), call SERVICE
(std_srvs/Trigger) — a replayer started with ``--start-paused`` — and print ``resumed``.
"""

import argparse
import json
import time

from iiwa_rl_sim.ros.dds import apply_ros_environment

apply_ros_environment()

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402

from iiwa_rl_policy.bag.ros import message_class  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("topic")
p.add_argument("type")
p.add_argument("--count", type=int, required=True)
p.add_argument("--timeout", type=float, default=20.0)
p.add_argument("--out", required=True)
p.add_argument("--resume", metavar="SERVICE", help="call this Trigger service once matched to a publisher")
args = p.parse_args()

rclpy.init()
node = rclpy.create_node("test_subscriber")
received = []
sub = node.create_subscription(message_class(args.type), args.topic,
                               lambda data: received.append((time.monotonic_ns(), data)),
                               QoSProfile(depth=1000), raw=True)
executor = SingleThreadedExecutor()
executor.add_node(node)
print("ready", flush=True)
end = time.monotonic() + args.timeout
if args.resume:
    from std_srvs.srv import Trigger

    from iiwa_rl_sim.ros.node import call_until_answered
    from iiwa_rl_sim.ros.qos import SERVICE_QOS

    client = node.create_client(Trigger, args.resume, qos_profile=SERVICE_QOS)
    while (sub.get_publisher_count() == 0 or not client.service_is_ready()) and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    # a request sent before the server's reader matched ours is lost: resend (resuming twice
    # is harmless) every second until one is answered
    answered = call_until_answered(client, Trigger.Request, executor, end)
    print("resumed" if answered is not None and answered.success else "resume failed", flush=True)
while len(received) < args.count and time.monotonic() < end:
    executor.spin_once(timeout_sec=0.05)
with open(args.out, "w") as f:
    json.dump({"received": [[t, d.hex()] for t, d in received]}, f)
node.destroy_node()
rclpy.try_shutdown()
