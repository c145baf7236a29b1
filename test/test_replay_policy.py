"""A recorded bag replayed into a fresh policy node reproduces the recorded commands."""

import bisect
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO
from iiwa_rl_sim.ros import dds, launcher
from rosutil import Probe, Stack

# The bundled model feeds its own previous action back (smooth profile): its commands are
# reproduced only if the replay node acts on the very samples the recorded node acted on.
# Both place their actions by stamp from the first sample stamped after each new goal
# (iiwa_rl_policy/action_grid.py), at the default decimation 4.
BUNDLED = REPO / "models" / "curriculum_sac_her" / "best_model.zip"
CLI = [sys.executable, "-m", "iiwa_rl_policy"]


def _recorded_episodes(bag_dir: Path, starts_ns: list[int]) -> list[list[tuple[float, ...]]]:
    """The recorded commands by the episode of the recorded node they were sent in: episode
    k from ``starts_ns[k]`` (when the node took goal k, from its log) to the next, by each
    command's publish time (the recorder keeps the writer's source timestamp). Commands sent
    before the first start — the warm-up episode on the curriculum node's first goal,
    stamped 0 before any /clock, which each node starts at whatever sample reaches it first
    (``ActionGrid``: "a replay then need not reproduce it") — are left out."""
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from iiwa_rl_policy import bag

    episodes: list[list[tuple[float, ...]]] = [[] for _ in starts_ns]
    for m in bag.read_messages(bag_dir, ["/effort_controller/commands"]):
        k = bisect.bisect_right(starts_ns, m.publish_time_ns) - 1
        if k >= 0:
            episodes[k].append(tuple(deserialize_message(m.data, Float64MultiArray).data))
    return episodes


def _goals_taken(log: str) -> list[tuple[int, float, float]]:
    """(when, goal stamp, newest sample then) for each sim-clock goal the policy node placed
    on its stamp, from its "[INFO] [<wall time>] [policy]: new goal stamped X s: acting
    after the goal's stamp (N samples kept, A-B s)" lines."""
    return [(round(float(m[1]) * 1e9), float(m[2]), float(m[3])) for m in re.finditer(
        r"\[(\d+\.\d+)\] \[policy\]: new goal stamped ([0-9.]+) s: acting after the goal's stamp "
        r"\(\d+ samples kept, [0-9.]+-([0-9.]+) s\)", log)]


@pytest.mark.skipif(not BUNDLED.is_file(), reason="no bundled model")
def test_replayed_inputs_reproduce_the_recorded_commands(tmp_path, subprocess_env):
    # 1. the stack with the bundled model, everything recorded; each episode held for 0.5 s
    #    after the reach (a fast policy reaches in 2-3 commands: too few to compare)
    bag_dir = tmp_path / "bag"
    up = subprocess.run(CLI + ["up", "--model", str(BUNDLED), "--episodes", "3", "--stage", "3", "--seed", "2",
                               "--hold", "0.5", "--record", str(bag_dir), "--log-dir", str(tmp_path / "up")],
                        capture_output=True, text=True, timeout=240, env=subprocess_env)
    assert up.returncode == 0, up.stdout + up.stderr
    assert "held" in up.stdout and "hold fraction" in up.stdout, up.stdout
    up_log = (tmp_path / "up" / "policy.log").read_text()
    taken = _goals_taken(up_log)
    episodes = _recorded_episodes(bag_dir, [t for t, _, _ in taken])
    recorded = [c for e in episodes for c in e]
    assert len(episodes) >= 3 and len(recorded) > 20, ([len(e) for e in episodes], up_log)

    # 2. a fresh policy node on a fresh domain, at the default decimation (every 4th sample
    #    from each new goal on, as the recorded node did)
    domain = dds.fresh_domain_id()
    (tmp_path / "replay").mkdir()
    stack = Stack(domain, tmp_path / "replay")
    probe = Probe(domain)
    replayed: list[tuple[float, ...]] = []
    try:
        from std_msgs.msg import Float64MultiArray

        probe.node.create_subscription(Float64MultiArray, "/effort_controller/commands",
                                       lambda m: replayed.append(tuple(m.data)), 1000)
        stack.start("policy", {"model": str(BUNDLED)})
        replay = launcher.start(CLI + ["replay", str(bag_dir), "--topics", "/joint_states", "/ee_position",
                                       "/curriculum/goal", "--wait-for-subscribers", "30", "--quiet",
                                       "--domain-id", str(domain)],
                                domain, tmp_path / "replay" / "replayer.log")
        probe.wait_for(lambda: replay.poll() is not None, 180, "the replay to finish")
        assert replay.returncode == 0, (tmp_path / "replay" / "replayer.log").read_text()
        probe.spin_for(1.0)  # the last commands in flight
    finally:
        stack.stop_all()
        probe.close()
    # 3. every recorded command was computed again from the replayed inputs, bit for bit,
    #    but at an episode's end: a node that had processed samples stamped after the next
    #    goal's stamp before that goal (the two topics come from two writers, in no set
    #    order) sent commands on the old goal that the other node never computes; a node
    #    that took the goal ahead of its backlog of older samples skipped the old episode's
    #    last commands. Each node logs where it stood at each goal (the newest sample it
    #    had), which bounds those; everything else must be reproduced, in one unbroken run
    #    from each episode's start — a lost or misplaced sample would change every later
    #    action of a policy that feeds back its previous action.
    assert replayed, stack.log("policy")
    replayed_set = set(replayed)
    hits = [[c in replayed_set for c in e] for e in episodes]
    n_hits = sum(map(sum, hits))
    print(f"{n_hits}/{len(recorded)} recorded commands reproduced bit for bit")
    replay_log = stack.log("policy")
    replayed_at = {goal: newest for _, goal, newest in _goals_taken(replay_log)}
    why = (f"{n_hits}/{len(recorded)} recorded commands reproduced, by episode: "
           + " ".join("".join("+" if h else "." for h in e) for e in hits)
           + f"; the bag's /joint_states: {_stamp_gaps(bag_dir)}; where each node stood at each goal "
           f"(goal stamp, newest sample): recorded {[(g, b) for _, g, b in taken]}, replay {replayed_at}; "
           "lost samples: " + " | ".join(line for line in (up_log + replay_log).splitlines() if "missing before" in line))
    assert "missing before" not in up_log + replay_log, why
    rate = 240.0 / 4  # the bundled model's physics rate / decimation: commands per second
    for k, e in enumerate(hits):
        if len(e) < 5 and k == len(hits) - 1:
            continue  # the last episode, cut short when `up` stopped
        assert e and e[0], why  # reproduced from the episode's first command
        tail = e[::-1].index(True)  # misses after the last reproduced command
        assert all(e[:len(e) - tail]), why  # one unbroken run
        if k + 1 < len(taken):  # the old-goal commands and the skipped ones before the next goal
            _, goal, recorded_newest = taken[k + 1]
            bound = (math.ceil(max(0.0, recorded_newest - goal) * rate)
                     + math.ceil(max(0.0, goal - replayed_at.get(goal, goal)) * rate) + 1)
        else:
            bound = 2  # the last commands before `up` stopped
        assert tail <= bound, f"episode {k}: {tail} commands missing at its end, at most {bound}: {why}"


def _stamp_gaps(bag_dir: Path) -> str:
    """Where the bag's /joint_states stamps skip samples (lost by the recorder)."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from iiwa_rl_policy import bag

    stamps = [(m := deserialize_message(r.data, JointState)).header.stamp.sec + m.header.stamp.nanosec * 1e-9
              for r in bag.read_messages(bag_dir, ["/joint_states"])]
    gaps = [(a, round((b - a) * 240) - 1) for a, b in zip(stamps, stamps[1:]) if b - a > 1.5 / 240]
    return ", ".join(f"{n} missing after {a:.4f} s" for a, n in gaps) or "no sample missing"
