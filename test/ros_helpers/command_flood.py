"""Test/benchmark helper: flood ``/effort_controller/commands`` from a process of its own.

    python test/ros_helpers/command_flood.py --phase valid:10 --phase invalid:10 [--rate 10000]

Waits until the topic has a subscriber (the sim node), then runs each ``--phase KIND:SECONDS``
in turn, publishing std_msgs/Float64MultiArray at ``--rate`` Hz on an absolute schedule (in
bursts of one millisecond's worth, so the rate does not depend on sleep resolution). KIND:

* ``valid``: ``--value`` N·m on every joint (7 finite values);
* ``invalid``: cycles NaN x 7, 6 values, inf + 6 zeros, 8 values (every one rejected);
* ``mixed``: ``invalid`` with a valid command as every 10th message;
* ``idle``: publishes nothing (a pause between phases).

Prints one JSON line per phase, ``{"phase": KIND, "seconds": s, "published": n, "rate_hz": r,
"t0": monotonic start, "t1": monotonic end}``, and exits 0 (3 if no subscriber came).
"""

import argparse
import json
import sys
import time

from iiwa_rl_sim.ros.dds import apply_ros_environment

apply_ros_environment()

import rclpy  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

KINDS = ("valid", "invalid", "mixed", "idle")
NAN, INF = float("nan"), float("inf")


def phase(text: str) -> tuple[str, float]:
    kind, _, seconds = text.partition(":")
    if kind not in KINDS or not seconds:
        raise argparse.ArgumentTypeError(f"phase must be KIND:SECONDS with KIND in {KINDS}, got {text!r}")
    return kind, float(seconds)


p = argparse.ArgumentParser()
p.add_argument("--phase", type=phase, action="append", required=True, help="KIND:SECONDS, repeatable")
p.add_argument("--rate", type=float, default=10_000.0, help="messages per second (default 10 kHz)")
p.add_argument("--value", type=float, default=7.0, help="torque of the valid commands, N·m")
p.add_argument("--wait", type=float, default=30.0, help="seconds to wait for a subscriber")
args = p.parse_args()

rclpy.init()
node = rclpy.create_node("command_flood")
pub = node.create_publisher(Float64MultiArray, "/effort_controller/commands", 10)
end = time.monotonic() + args.wait
while pub.get_subscription_count() == 0:
    if time.monotonic() > end:
        print(json.dumps({"error": "no subscriber"}), flush=True)
        sys.exit(3)
    time.sleep(0.01)
time.sleep(0.25)  # the reader matches us a moment after we match it

valid = Float64MultiArray(data=[args.value] * 7)
invalid = [Float64MultiArray(data=d) for d in ([NAN] * 7, [1.0] * 6, [INF] + [0.0] * 6, [1.0] * 8)]
burst = max(1, int(round(args.rate / 1000.0)))  # messages per millisecond
for kind, seconds in args.phase:
    t0 = time.monotonic()
    n = 0
    if kind == "idle":
        time.sleep(seconds)
    else:
        total = int(round(args.rate * seconds))
        while n < total:
            due = t0 + n / args.rate
            if (wait := due - time.monotonic()) > 0:
                time.sleep(wait)
            elif time.monotonic() > t0 + seconds + 1.0:
                break  # far behind schedule: stop at the phase's end (+1 s), report what went out
            for _ in range(min(burst, total - n)):
                if kind == "valid" or (kind == "mixed" and n % 10 == 9):
                    pub.publish(valid)
                else:
                    pub.publish(invalid[n % len(invalid)])
                n += 1
    t1 = time.monotonic()
    print(json.dumps({"phase": kind, "seconds": seconds, "published": n, "rate_hz": n / (t1 - t0),
                      "t0": t0, "t1": t1}), flush=True)
node.destroy_node()
rclpy.try_shutdown()
