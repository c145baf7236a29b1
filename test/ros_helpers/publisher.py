"""Test helper: publish JointState at a fixed rate (and optionally the stack's other topics).

Every JointState carries its sequence number in ``header.frame_id`` and in
``header.stamp.sec``. Waits until every topic has a subscriber (the recorder), publishes on
an absolute schedule for ``--duration`` seconds (``--progress-every N``: a line
``{"progress": i}`` after every N JointStates), waits for reliable delivery, then prints
one JSON line ``{"published": {topic: count}}`` and exits 0 (3 if no subscriber came).
"""

import argparse
import json
import sys
import time

from iiwa_rl_sim.ros.dds import apply_ros_environment

apply_ros_environment()

import rclpy  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from iiwa_rl_sim.ros.qos import LATCHED_QOS  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("--rate", type=float, default=240.0)
p.add_argument("--duration", type=float, default=2.0)
p.add_argument("--extras", action="store_true", help="also /clock, /effort_controller/commands, /curriculum/goal")
p.add_argument("--progress-every", type=int, default=0, help="print {\"progress\": i} every N JointStates")
p.add_argument("--wait", type=float, default=20.0, help="seconds to wait for subscribers (0: do not wait)")
args = p.parse_args()

rclpy.init()
node = rclpy.create_node("test_publisher")
pubs = {"/joint_states": node.create_publisher(JointState, "/joint_states", 100)}
if args.extras:
    pubs["/clock"] = node.create_publisher(Clock, "/clock", 100)
    pubs["/effort_controller/commands"] = node.create_publisher(Float64MultiArray, "/effort_controller/commands", 100)
    pubs["/curriculum/goal"] = node.create_publisher(PointStamped, "/curriculum/goal", LATCHED_QOS)

end = time.monotonic() + args.wait
while args.wait > 0 and not all(pub.get_subscription_count() > 0 for pub in pubs.values()):
    if time.monotonic() > end:
        print(json.dumps({"error": "no subscriber"}), flush=True)
        sys.exit(3)
    time.sleep(0.01)
if args.wait > 0:
    time.sleep(0.25)  # the readers match us a moment after we match them (see replayer.SETTLE_S)

counts = dict.fromkeys(pubs, 0)
if args.extras:
    goal = PointStamped()
    goal.header.frame_id = "world"
    goal.point.x, goal.point.y, goal.point.z = 0.6, -0.1, 0.35
    pubs["/curriculum/goal"].publish(goal)
    counts["/curriculum/goal"] += 1

names = [f"lbr_iiwa_joint_{i}" for i in range(1, 8)]
n = int(round(args.rate * args.duration))
t0 = time.monotonic()
for i in range(n):
    due = t0 + i / args.rate
    while (wait := due - time.monotonic()) > 0:
        time.sleep(wait)
    js = JointState(name=names, position=[0.01 * i + j for j in range(7)],
                    velocity=[0.5] * 7, effort=[float(i % 300)] * 7)
    js.header.frame_id = str(i)
    js.header.stamp.sec = i
    pubs["/joint_states"].publish(js)
    counts["/joint_states"] += 1
    if args.progress_every and counts["/joint_states"] % args.progress_every == 0:
        print(json.dumps({"progress": counts["/joint_states"]}), flush=True)
    if args.extras:
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(i * 4_166_667, 1_000_000_000)
        pubs["/clock"].publish(clock)
        counts["/clock"] += 1
        if i % 4 == 0:
            pubs["/effort_controller/commands"].publish(Float64MultiArray(data=[float(i)] * 7))
            counts["/effort_controller/commands"] += 1

for pub in pubs.values():
    pub.wait_for_all_acked(Duration(seconds=5))
print(json.dumps({"published": counts}), flush=True)
node.destroy_node()
rclpy.try_shutdown()
