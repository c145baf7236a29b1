"""Test helper: receive one topic in raw form and write what arrived as JSON.

Prints ``ready`` once subscribed, then writes ``{"received": [[monotonic_ns, hex], ...]}``
to ``--out`` when ``--count`` messages arrived or ``--timeout`` passed, and exits 0.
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
args = p.parse_args()

rclpy.init()
node = rclpy.create_node("test_subscriber")
received = []
node.create_subscription(message_class(args.type), args.topic,
                         lambda data: received.append((time.monotonic_ns(), data)),
                         QoSProfile(depth=1000), raw=True)
executor = SingleThreadedExecutor()
executor.add_node(node)
print("ready", flush=True)
end = time.monotonic() + args.timeout
while len(received) < args.count and time.monotonic() < end:
    executor.spin_once(timeout_sec=0.05)
with open(args.out, "w") as f:
    json.dump({"received": [[t, d.hex()] for t, d in received]}, f)
node.destroy_node()
rclpy.try_shutdown()
