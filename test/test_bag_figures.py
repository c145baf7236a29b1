"""``iiwa-rl bag-figures``: the evaluation figures of a recorded stack run.

The pure part on made-up samples (episodes cut by goals and results, the policy-rate
grid, the peaks over every sample); then the real thing: ``iiwa-rl up --record`` over
loopback DDS and the figures read back from its MCAP bag, checked against what the
curriculum node said of the same episodes.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from iiwa_rl_policy.training import recorded
from iiwa_rl_sim.config import IIWA14_R820_VELOCITY_LIMITS

UP = [str(Path(sys.executable).parent / "iiwa-rl"), "up"]
CLI = [sys.executable, "-m", "iiwa_rl_policy"]
MS = 1_000_000


def _samples(t0_ms, n, ee_of_k, qd=None):
    """n samples 1 ms apart in receive time, 1/240 s apart in sim time."""
    return [recorded.Sample((t0_ms + k) * MS, (t0_ms + k) / 240.0, np.asarray(ee_of_k(k), float),
                            np.zeros(7) if qd is None else qd(k), np.zeros(7)) for k in range(n)]


def test_episodes_are_cut_by_goal_and_result_and_read_on_the_policy_grid():
    g1, g2 = np.array([0.5, 0, 0.5]), np.array([0, 0.5, 0.5])
    # episode 1: 0.01 m per sample toward g1 from 0.2 m away: inside 0.05 m from sample 15 on
    ep1 = _samples(100, 40, lambda k: g1 + [0.2 - 0.01 * min(k, 20), 0, 0])
    # episode 2: far from g2 all along; joint 4 at 1.5 rad/s on one sample off the grid
    ep2 = _samples(300, 40, lambda k: g2 + [0.3, 0, 0],
                   qd=lambda k: np.eye(7)[3] * (1.5 if k == 9 else 0.0))
    stray = _samples(600, 5, lambda k: g2)  # after the last goal's result: no episode
    goals = [recorded.Goal(99 * MS, g1), recorded.Goal(299 * MS, g2), recorded.Goal(500 * MS, g1)]
    results = [recorded.Result(140 * MS, True, 0.9), recorded.Result(340 * MS, False, float("nan"))]
    out = recorded.figures(ep1 + ep2 + stray, goals, results, 0.05, 240.0, 60.0,
                           np.array(IIWA14_R820_VELOCITY_LIMITS), dwell_steps=3)
    f = out.figures
    assert f.episodes == 2 and out.incomplete_episodes == 1  # the third goal has no result
    assert f.success_rate == 0.5 and out.node_success_rate == 0.5 and out.node_hold_fraction == 0.9
    assert out.samples_per_step == 4
    # grid samples 0, 4, 8, ...: 0.2-0.04k m away -> step 4 (sample 16, 0.04 m) is the first inside
    assert f.mean_steps_to_reach == 4
    assert f.mean_ee_speed_at_reach == pytest.approx(0.04 * 60)  # 4 samples x 0.01 m per policy step
    assert f.hold_fraction == 1.0 and f.dwell_success_rate == 0.5  # stays at the goal from sample 20
    assert f.peak_joint_speed[3] == 0.0  # sample 9 is off the policy grid ...
    assert out.peak_joint_speed_all_samples[3] == 1.5  # ... but not off the recording
    assert out.speed_limit_ratio_all_samples == pytest.approx(1.5 / 1.31)
    assert f.action_rate is None  # the bag holds torques, not actions
    with pytest.raises(ValueError, match="no complete episode"):
        recorded.figures(stray, goals[2:], [], 0.05, 240.0, 60.0, 10.0)
    # a safety stop recorded inside episode 1 fails it (the node had said success); the sim's
    # counters give the limiter's share of the run
    stop = recorded.Stop(120 * MS, "joint_speed of lbr_iiwa_joint_2: +1.700 rad/s beyond 1.628 rad/s")
    stopped = recorded.figures(ep1 + ep2 + stray, goals, results, 0.05, 240.0, 60.0, np.array(IIWA14_R820_VELOCITY_LIMITS),
                               3, [stop, recorded.Stop(550 * MS, "after every episode")],
                               {"limited_steps": "70", "physics_steps": "100"})
    assert stopped.figures.safety_stops == 1 and stopped.figures.safety_stop_reasons == [stop.description]
    assert stopped.figures.success_rate == 0.0 and stopped.limiter_share_run == pytest.approx(0.1)
    assert out.limiter_share_run is None and out.figures.safety_stops == 0


def test_samples_of_the_neighbouring_episodes_inside_the_window_are_left_out():
    """A result received late lets the next episode's first samples (the arm at home after
    the reset) into the window, a goal received early the previous episode's last: the
    reset's jump cuts them off, so the hold counts this episode's samples only."""
    g, home = np.array([0.5, 0, 0.5]), np.array([0.0, 0.0, 1.2])
    before = _samples(95, 3, lambda k: g + [0.0, 0.4, 0.0])  # the previous episode's end (receive times after the goal)
    ep = _samples(100, 40, lambda k: g + [0.2 - 0.01 * min(k, 20), 0, 0])  # reaches at sample 15, stays
    after = _samples(140, 4, lambda k: home)  # the next episode, back home, before the late result
    before = [recorded.Sample(100 * MS - 1 + k, x.stamp, x.ee, x.qd, x.tau) for k, x in enumerate(before)]
    window = sorted(before + ep + after, key=lambda x: x.log_ns)
    assert recorded.between_resets(window) == ep
    assert recorded.between_resets(ep) == ep  # no reset inside: every sample kept
    out = recorded.figures(window, [recorded.Goal(99 * MS, g)], [recorded.Result(150 * MS, True, 1.0)],
                           0.05, 240.0, 60.0, np.array(IIWA14_R820_VELOCITY_LIMITS))
    assert out.figures.hold_fraction == 1.0 and out.figures.mean_steps_to_reach == 4


def test_samples_pair_by_sim_stamp():
    ee = [(10, 0.5, (1, 2, 3)), (11, 0.6, (4, 5, 6)), (12, 0.7, (7, 8, 9))]
    js = [(13, 0.5, np.ones(7), np.zeros(7)), (9, 0.7, 2 * np.ones(7), np.zeros(7))]  # 0.6 lost
    s = recorded.pair_samples(ee, js)
    assert [x.stamp for x in s] == [0.7, 0.5]  # by receive time, the later of the two
    assert s[0].qd[0] == 2 and list(s[1].ee) == [1, 2, 3]


def test_figures_of_a_recorded_stack_run_match_the_curriculum_nodes(tmp_path):
    out = subprocess.run(UP + ["--scripted", "--episodes", "4", "--stage", "3", "--seed", "2", "--hold", "1",
                               "--log-dir", str(tmp_path), "--record", str(tmp_path / "bag")],
                         capture_output=True, text=True, timeout=180)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    said = re.findall(r"^episode +\d+: (SUCCESS|failure)", text, re.M)
    assert len(said) == 4, text
    got = subprocess.run(CLI + ["bag-figures", str(tmp_path / "bag"), "--json"], capture_output=True, text=True,
                         timeout=120)
    assert got.returncode == 0, got.stderr
    d = json.loads(got.stdout)
    f = d["figures"]
    assert f["episodes"] == 4, d  # every episode up reported, cut out of the bag
    assert d["node_success_rate"] == pytest.approx(said.count("SUCCESS") / 4)
    # the bag's own reading of the same episodes: first touch within δ of the recorded goal
    assert f["success_rate"] == pytest.approx(d["node_success_rate"])
    if d["node_hold_fraction"] is not None:  # both: the share of the 1 s hold within δ
        assert f["hold_fraction"] == pytest.approx(d["node_hold_fraction"], abs=0.05)
    assert d["samples_per_step"] == 4
    peaks = np.array(d["peak_joint_speed_all_samples"])
    assert np.all(peaks <= 10.0 + 1e-6) and peaks.max() > 0.1  # the arm moved, within the sim's cap
    assert np.all(np.array(d["peak_joint_torque_all_samples"]) <= 300.0 + 1e-6)
    text = subprocess.run(CLI + ["bag-figures", str(tmp_path / "bag")], capture_output=True, text=True,
                          timeout=120).stdout
    assert "4 episodes" in text and "x the R820's limit at most" in text
    # the episode figure reads the same bag and cuts the same episode
    png = tmp_path / "episode.png"
    plot = subprocess.run([sys.executable, str(Path(__file__).parents[1] / "scripts" / "plot_episode.py"),
                           "--bag", str(tmp_path / "bag"), "--label", "scripted", "--episode", "2", "--out", str(png)],
                          capture_output=True, text=True, timeout=120)
    assert plot.returncode == 0, plot.stderr
    assert png.stat().st_size > 10_000 and plot.stdout.startswith("scripted: "), plot.stdout
    assert ("first touch at" in plot.stdout) == (said[1] == "SUCCESS"), (said, plot.stdout)
    assert "peak |q̇| / R820 limit per joint" in plot.stdout and "safety stop: none" in plot.stdout


def test_bag_figures_refuses_a_bag_without_episodes_in_one_line(tmp_path):
    from iiwa_rl_policy import bag

    path = tmp_path / "empty"
    with bag.BagWriter(path) as w:
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    got = subprocess.run(CLI + ["bag-figures", str(path)], capture_output=True, text=True, timeout=60)
    assert got.returncode == 2 and "no complete episode" in got.stderr
    assert len(got.stderr.strip().splitlines()) == 1, got.stderr
    missing = subprocess.run(CLI + ["bag-figures", str(tmp_path / "nope")], capture_output=True, text=True, timeout=60)
    assert missing.returncode == 2 and len(missing.stderr.strip().splitlines()) == 1, missing.stderr
