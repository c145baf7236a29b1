"""curriculum_node over real DDS: advance/reset at every stage, outcomes, judged episodes."""

import time

import numpy as np

from iiwa_rl_sim.config import TaskConfig
from iiwa_rl_sim.task import ReachTask


def _listen(probe):
    from geometry_msgs.msg import PointStamped
    from std_msgs.msg import Float64MultiArray, Int32

    from iiwa_rl_sim.ros.qos import EPISODE_QOS, LATCHED_QOS

    seen = {"goal": [], "stage": [], "episode": []}
    probe.node.create_subscription(PointStamped, "/curriculum/goal", lambda m: seen["goal"].append(np.array([m.point.x, m.point.y, m.point.z])), LATCHED_QOS)
    probe.node.create_subscription(Int32, "/curriculum/stage", lambda m: seen["stage"].append(m.data), LATCHED_QOS)
    probe.node.create_subscription(Float64MultiArray, "/curriculum/episode", lambda m: seen["episode"].append(list(m.data)), EPISODE_QOS)
    return seen


def _in_box(goal, stage):
    lo, hi = ReachTask(TaskConfig()).bounds(stage)
    return bool(np.all(goal >= lo - 1e-9) and np.all(goal <= hi + 1e-9))


def test_advance_and_reset_at_every_stage(stack, probe):
    from std_srvs.srv import Trigger

    seen = _listen(probe)
    stack.start("curriculum", {"judge": False, "seed": 1})
    probe.wait_for(lambda: seen["stage"] and seen["goal"], 60, "latched stage and goal")
    assert seen["stage"][-1] == 1 and _in_box(seen["goal"][-1], 1)

    def call(name):
        n = len(seen["goal"])
        res = probe.call(Trigger, f"/curriculum/{name}", Trigger.Request())
        if res.success:
            probe.wait_for(lambda: len(seen["goal"]) > n, 10, "a new goal")
        return res

    for stage in (1, 2):
        res = call("advance")
        assert res.success and f"from stage {stage} to stage {stage + 1}" in res.message
        probe.wait_for(lambda: seen["stage"][-1] == stage + 1, 10, f"stage {stage + 1}")
        assert _in_box(seen["goal"][-1], stage + 1)
    res = call("advance")  # at stage 3: refused
    assert not res.success and "refused" in res.message and "last stage (3)" in res.message
    probe.spin_for(0.2)
    assert seen["stage"][-1] == 3
    for stage in (3, 2, 1):  # reset works from every stage
        while seen["stage"][-1] < stage:
            assert call("advance").success
            probe.wait_for(lambda: seen["stage"][-1] >= stage, 10, f"stage {stage}")
        res = call("reset")
        assert res.success and f"from stage {stage} to stage 1" in res.message
        probe.wait_for(lambda: seen["stage"][-1] == 1, 10, "stage 1")
        assert _in_box(seen["goal"][-1], 1)


def test_trainer_outcomes_advance_the_stage(stack, probe):
    from std_msgs.msg import Bool

    seen = _listen(probe)
    stack.start("curriculum", {"judge": False, "window": 5, "threshold": 0.8})
    pub = probe.node.create_publisher(Bool, "/curriculum/outcome", 10)
    probe.wait_for(lambda: seen["stage"] and pub.get_subscription_count(), 60, "curriculum up")
    for ok in (True, False, True, True, True):  # 4/5 = 0.8 -> advance on the 5th
        pub.publish(Bool(data=ok))
    probe.wait_for(lambda: len(seen["episode"]) == 5, 10, "5 episode results")
    assert [e[1] for e in seen["episode"]] == [1.0, 0.0, 1.0, 1.0, 1.0]
    assert seen["episode"][-1][6] == 1.0  # advanced
    probe.wait_for(lambda: seen["stage"][-1] == 2, 10, "stage 2")


def test_a_node_started_with_window_outcomes_continues_that_window(stack, probe):
    """``window_outcomes`` (a resumed training run's): 3 of the window of 5 already in, so
    two more successes advance (4/5 with a failure among the 3), and not one before."""
    from std_msgs.msg import Bool

    seen = _listen(probe)
    stack.start("curriculum", {"judge": False, "window": 5, "threshold": 0.8, "stage": 2, "window_outcomes": "'101'"})
    pub = probe.node.create_publisher(Bool, "/curriculum/outcome", 10)
    probe.wait_for(lambda: seen["stage"] and pub.get_subscription_count(), 60, "curriculum up")
    assert seen["stage"][-1] == 2
    pub.publish(Bool(data=True))
    probe.wait_for(lambda: len(seen["episode"]) == 1, 10, "1 episode result")
    assert seen["episode"][0][6] == 0.0 and abs(seen["episode"][0][5] - 0.75) < 1e-12  # 3/4, window not full
    pub.publish(Bool(data=True))
    probe.wait_for(lambda: len(seen["episode"]) == 2, 10, "2 episode results")
    assert seen["episode"][1][6] == 1.0  # 4/5 = 0.8 -> advanced
    probe.wait_for(lambda: seen["stage"][-1] == 3, 10, "stage 3")


def test_judged_episodes_with_sim_and_scripted_policy(stack, probe):
    seen = _listen(probe)
    stack.start("sim", {"seed": 0})
    stack.start("curriculum", {"seed": 0, "stage": 3})
    stack.start("policy", {"policy": "scripted"})
    probe.wait_for(lambda: len(seen["episode"]) >= 3 and len(seen["goal"]) >= 3, 90, "3 judged episodes")
    for e in seen["episode"][:3]:
        assert e[1] == 1.0 and e[2] == 3 and 0 < e[3] < 500 / 60 and e[4] <= 0.05
    assert all(_in_box(g, 3) for g in seen["goal"])
    # a new goal per episode (the first one is published twice: at start and when the policy starts)
    assert len({tuple(g) for g in seen["goal"]}) >= 3


def test_rejected_commands_do_not_start_episodes(stack, probe):
    """wait_for_commands arms on the first command the sim would accept, not on NaN or
    wrong-length ones (a real publisher of bad commands, then a good one)."""
    from std_msgs.msg import Float64MultiArray

    seen = _listen(probe)
    stack.start("sim", {"seed": 0})
    stack.start("curriculum", {"seed": 0, "stage": 1})
    pub = probe.node.create_publisher(Float64MultiArray, "effort_controller/commands", 10)
    probe.wait_for(lambda: pub.get_subscription_count() >= 2 and seen["goal"], 60, "sim and curriculum subscribed")

    def send_for(values, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            pub.publish(Float64MultiArray(data=values))
            probe.spin_for(1 / 60)

    for bad in ([float("nan")] * 7, [1.0] * 6, [float("inf")] + [0.0] * 6):
        send_for(bad, 0.5)
    log = stack.log("curriculum")
    assert "a controller is commanding" not in log, log
    assert "ignored a command the sim rejects too" in log, log
    assert not seen["episode"]
    send_for([0.0] * 7, 0.2)  # zero torque is a valid command: a controller holding still
    probe.wait_for(lambda: "a controller is commanding: episode 1 starts" in stack.log("curriculum"), 10,
                   "the curriculum node arming on the valid command")


def test_an_episode_begun_before_the_sim_is_up_starts_with_its_reset(stack, probe):
    """judge + reset_sim with no sim yet: a new episode waits for /sim/reset (no goal without
    a reset) and starts with the reset once the sim appears; episodes begun meanwhile share it."""
    from std_srvs.srv import Trigger

    seen = _listen(probe)
    stack.start("curriculum", {"seed": 0, "wait_for_commands": False})
    probe.wait_for(lambda: seen["goal"], 60, "the initial goal")
    for _ in range(3):  # three new episodes, no sim to reset
        assert probe.call(Trigger, "/curriculum/reset", Trigger.Request()).success
    probe.wait_for(lambda: "waiting for /sim/reset" in stack.log("curriculum"), 10, "the curriculum node waiting")
    goals_before_sim = len(seen["goal"])
    assert goals_before_sim == 1 and "sim reset service ready" not in stack.log("curriculum")
    stack.start("sim", {"seed": 0})
    probe.wait_for(lambda: len(seen["goal"]) >= 2, 60, "the episode's goal once the sim has reset")
    sim_log = stack.log("sim")
    assert sim_log.count("reset to the home pose") == 1, sim_log  # one reset for the three episodes
    log = stack.log("curriculum")
    assert "sim reset service ready" in log and "sim reset failed" not in log, log


def test_episode_one_waits_for_the_recorder_on_every_episode_topic(stack, probe, tmp_path):
    """wait_for_recorder: with the sim up and a controller commanding, no episode starts
    until the named recorder subscribes to every episode topic; then the bag holds episode 1
    from its first sample: its goal before its samples, its result, the commands."""
    import sys

    from iiwa_rl_policy import bag
    from iiwa_rl_policy.bag.recorder import NODE_NAME
    from iiwa_rl_sim.ros import launcher

    seen = _listen(probe)
    stack.start("sim", {"seed": 0})
    stack.start("curriculum", {"seed": 0, "stage": 3, "wait_for_recorder": NODE_NAME})
    stack.start("policy", {"policy": "scripted"})
    probe.wait_for(lambda: "waiting for the recorder" in stack.log("curriculum"), 60, "the curriculum node waiting")
    probe.spin_for(2.0)  # a scripted reach takes < 1 s: without the gate an episode would end now
    assert not seen["episode"] and "episode 1 starts" not in stack.log("curriculum"), stack.log("curriculum")
    path = tmp_path / "bag"
    stack.procs["recorder"] = launcher.start([sys.executable, "-m", "iiwa_rl_policy", "record", str(path)],
                                             stack.domain_id, tmp_path / "recorder.log")
    probe.wait_for(lambda: len(seen["episode"]) >= 1, 90, "episode 1 once the recorder is on")
    assert f"recorder {NODE_NAME} is on every episode topic" in stack.log("curriculum")
    probe.spin_for(0.5)
    launcher.stop([stack.procs.pop("recorder")])
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from iiwa_rl_curriculum.episodes import EpisodeResult

    msgs = list(bag.read_messages(path, ("/curriculum/goal", "/curriculum/episode", "/ee_position")))
    goals = [m.log_time_ns for m in msgs if m.topic == "/curriculum/goal"]
    results = [m for m in msgs if m.topic == "/curriculum/episode"]
    samples = [m.log_time_ns for m in msgs if m.topic == "/ee_position"]
    assert results and goals and results[0].log_time_ns > goals[0], "episode 1's result and a goal before it"
    first = EpisodeResult.from_vector(deserialize_message(results[0].data, Float64MultiArray).data)
    assert first.episode == 1, first
    start = max(g for g in goals if g < results[0].log_time_ns)  # the goal episode 1 ran to
    assert sum(start < t < results[0].log_time_ns for t in samples) >= 10  # its samples are in the bag
