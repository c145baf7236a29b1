"""A recorded bag replayed into a fresh policy node reproduces the recorded commands."""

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


def _recorded_commands(bag_dir: Path) -> list[tuple[float, ...]]:
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from iiwa_rl_policy import bag

    return [tuple(deserialize_message(m.data, Float64MultiArray).data)
            for m in bag.read_messages(bag_dir, ["/effort_controller/commands"])]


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
    recorded = _recorded_commands(bag_dir)
    assert len(recorded) > 20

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
    # 3. every recorded command was computed again from the replayed inputs, bit for bit
    #    (a command sent on the old goal just before a new one arrived may be missing)
    assert replayed, stack.log("policy")
    replayed_set = set(replayed)
    hits = sum(c in replayed_set for c in recorded)
    print(f"{hits}/{len(recorded)} recorded commands reproduced bit for bit")
    missed = "".join("+" if c in replayed_set else "." for c in recorded)
    assert hits >= 0.95 * len(recorded), (
        f"{hits}/{len(recorded)} recorded commands reproduced ({missed}); the bag's /joint_states: "
        f"{_stamp_gaps(bag_dir)}; the recorded node: "
        + " | ".join(line for line in (tmp_path / "up" / "policy.log").read_text().splitlines()
                     if "missing before" in line or "new goal" in line)
    )


def _stamp_gaps(bag_dir: Path) -> str:
    """Where the bag's /joint_states stamps skip samples (lost by the recorder)."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from iiwa_rl_policy import bag

    stamps = [(m := deserialize_message(r.data, JointState)).header.stamp.sec + m.header.stamp.nanosec * 1e-9
              for r in bag.read_messages(bag_dir, ["/joint_states"])]
    gaps = [(a, round((b - a) * 240) - 1) for a, b in zip(stamps, stamps[1:]) if b - a > 1.5 / 240]
    return ", ".join(f"{n} missing after {a:.4f} s" for a, n in gaps) or "no sample missing"
