"""A recorded bag replayed into a fresh policy node reproduces the recorded commands."""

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


def _recorded_episodes(bag_dir: Path) -> list[list[tuple[float, ...]]]:
    """The commands the recorder received, split at each goal it received, from the first
    goal stamped in sim time on. The curriculum node's first goal is stamped 0 (published
    before any /clock): on no clock the samples share, so each node starts that warm-up
    episode at whatever sample reaches it first (``ActionGrid``: "a replay then need not
    reproduce it")."""
    from geometry_msgs.msg import PointStamped
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from iiwa_rl_policy import bag

    episodes: list[list[tuple[float, ...]]] = []
    for m in bag.read_messages(bag_dir, ["/effort_controller/commands", "/curriculum/goal"]):
        if m.topic == "/curriculum/goal":
            stamp = deserialize_message(m.data, PointStamped).header.stamp
            if episodes or (stamp.sec, stamp.nanosec) != (0, 0):
                episodes.append([])
        elif episodes:
            episodes[-1].append(tuple(deserialize_message(m.data, Float64MultiArray).data))
    return episodes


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
    episodes = _recorded_episodes(bag_dir)
    recorded = [c for e in episodes for c in e]
    assert len(episodes) >= 3 and len(recorded) > 20, [len(e) for e in episodes]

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
    #    but around a goal change: a node that had processed samples stamped after the new
    #    goal's stamp before the goal itself (the two topics come from two writers, in no
    #    set order) sent a few commands on the old goal that the other node never computes;
    #    one that got the goal ahead of its backlog of older samples skipped the old
    #    episode's last commands. Each node logs where it stood at each goal (the newest
    #    sample it had), which bounds those commands; everything else must be reproduced,
    #    in one unbroken run per episode — a lost or misplaced sample would change every
    #    later action of a policy that feeds back its previous action.
    assert replayed, stack.log("policy")
    replayed_set = set(replayed)
    hits = [[c in replayed_set for c in e] for e in episodes]
    n_hits = sum(map(sum, hits))
    print(f"{n_hits}/{len(recorded)} recorded commands reproduced bit for bit")
    up_log, replay_log = (tmp_path / "up" / "policy.log").read_text(), stack.log("policy")
    recorded_at, replayed_at = _goal_positions(up_log), _goal_positions(replay_log)
    why = (f"{n_hits}/{len(recorded)} recorded commands reproduced, by episode: "
           + " ".join("".join("+" if h else "." for h in e) for e in hits)
           + f"; the bag's /joint_states: {_stamp_gaps(bag_dir)}; where the recorded node stood at each goal "
           f"(stamp: newest sample) {recorded_at}, the replay node {replayed_at}; lost samples: "
           + " | ".join(line for line in (up_log + replay_log).splitlines() if "missing before" in line))
    assert "missing before" not in up_log + replay_log, why
    goals = sorted(recorded_at)
    assert len(goals) == len(episodes), why
    rate = 240.0 / 4  # the bundled model's physics rate / decimation: commands per second
    for k, (e, goal) in enumerate(zip(hits, goals)):
        assert any(e) or len(e) < 5, why  # (the last episode may be cut short when `up` stops)
        if not any(e):
            continue
        head, tail = e.index(True), e[::-1].index(True)  # misses before the first and after the last hit
        assert all(e[head:len(e) - tail]), why  # one unbroken run
        previous_tail = hits[k - 1][::-1].index(True) if k and any(hits[k - 1]) else 0
        bound = (math.ceil(max(0.0, recorded_at[goal] - goal) * rate)  # the recorded node's old-goal commands
                 + math.ceil(max(0.0, goal - replayed_at.get(goal, goal)) * rate) + 2)  # the old episode's tail skipped
        assert previous_tail + head <= bound, (
            f"goal {goal:.4f} s: {previous_tail + head} commands missing around it, at most {bound}: {why}")
    assert not any(hits[-1]) or hits[-1][::-1].index(True) <= 2, why


def _goal_positions(log: str) -> dict[float, float]:
    """{goal stamp: the newest sample the node had when it took that goal} from the policy
    node's "new goal stamped X s: acting after the goal's stamp (N samples kept, A-B s)"
    lines (sim-clock goals only)."""
    return {float(m[1]): float(m[2]) for m in re.finditer(
        r"new goal stamped ([0-9.]+) s: acting after the goal's stamp \(\d+ samples kept, [0-9.]+-([0-9.]+) s\)", log)}


def _stamp_gaps(bag_dir: Path) -> str:
    """Where the bag's /joint_states stamps skip samples (lost by the recorder)."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from iiwa_rl_policy import bag

    stamps = [(m := deserialize_message(r.data, JointState)).header.stamp.sec + m.header.stamp.nanosec * 1e-9
              for r in bag.read_messages(bag_dir, ["/joint_states"])]
    gaps = [(a, round((b - a) * 240) - 1) for a, b in zip(stamps, stamps[1:]) if b - a > 1.5 / 240]
    return ", ".join(f"{n} missing after {a:.4f} s" for a, n in gaps) or "no sample missing"
