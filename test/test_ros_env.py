"""RosReachEnv (lock-step over ROS 2) reproduces IiwaReachEnv exactly."""

from pathlib import Path

import numpy as np
import pytest

from iiwa_rl_sim.config import TaskConfig
from iiwa_rl_sim.env import IiwaReachEnv


def _flat(obs):
    return np.concatenate([obs["observation"], obs["achieved_goal"], obs["desired_goal"]])


def _step_both(local, remote, act):
    """One step of each env with the same action: same reward, ends and success; returns
    both observations, whether the episode ended, and the largest observation difference."""
    a, ra, ta, tra, inf_a = local.step(act)
    b, rb, tb, trb, inf_b = remote.step(act)
    assert (ra, ta, tra, inf_a["is_success"]) == (rb, tb, trb, inf_b["is_success"])
    return a, b, ta or tra, float(np.abs(_flat(a) - _flat(b)).max())


@pytest.fixture
def ros_env(domain_id):
    from iiwa_rl_policy.training.ros_env import RosReachEnv

    env = RosReachEnv(task_config=TaskConfig(max_episode_steps=120), stage=3, domain_id=domain_id)
    yield env
    env.close()


def test_same_seed_same_actions_same_observations_across_resets(ros_env):
    """>= 1,000 steps, 10+ resets (seeded and unseeded, stages and a fixed goal), DR on."""
    local = IiwaReachEnv(task_config=TaskConfig(max_episode_steps=120), stage=3)
    rng = np.random.default_rng(2024)
    worst, steps, resets, masses = 0.0, 0, 0, set()
    plan = {2: dict(seed=99), 4: dict(options={"stage": 1}), 6: dict(options={"goal": [0.55, 0.1, 0.3]}), 8: dict(seed=5)}
    try:
        a, ia = local.reset(seed=7)
        b, ib = ros_env.reset(seed=7)
        worst = np.abs(_flat(a) - _flat(b)).max()
        while steps < 1100:
            act = rng.uniform(-1.2, 1.2, 7).astype(np.float32)  # a little outside [-1, 1]: clipping too
            a, b, done, delta = _step_both(local, ros_env, act)
            steps += 1
            worst = max(worst, delta)
            if done:
                resets += 1
                kw = plan.get(resets, {})
                a, ia = local.reset(**kw)
                b, ib = ros_env.reset(**kw)
                worst = max(worst, float(np.abs(_flat(a) - _flat(b)).max()))
                assert ia["stage"] == ib["stage"]
                np.testing.assert_array_equal(ia["mass_scale"], ib["mass_scale"])
                assert ia["lateral_friction"] == ib["lateral_friction"]
                masses.add(float(ia["mass_scale"][0]))
    finally:
        local.close()
    assert steps >= 1000 and resets >= 8
    assert len(masses) >= 5, "domain randomization was not exercised"
    assert worst <= 1e-9, worst
    # and not a tautology: a different seed gives different observations
    a, _ = local_env_first_obs(8)
    b, _ = ros_env.reset(seed=7)
    assert np.abs(_flat(a) - _flat(b)).max() > 1e-3


def local_env_first_obs(seed):
    env = IiwaReachEnv(task_config=TaskConfig(max_episode_steps=120), stage=3)
    try:
        return env.reset(seed=seed)
    finally:
        env.close()


def test_ros_env_api_matches(ros_env):
    from gymnasium.utils.env_checker import check_env

    local = IiwaReachEnv()
    try:
        assert ros_env.observation_space == local.observation_space
        assert ros_env.action_space == local.action_space
    finally:
        local.close()
    check_env(ros_env, skip_render_check=True)
    ros_env.reset(seed=0)
    for bad in (np.full(7, np.nan), np.zeros(6)):
        with pytest.raises(ValueError, match="action must"):
            ros_env.step(bad)
    ag = np.random.default_rng(0).uniform(size=(16, 3))
    assert ros_env.compute_reward(ag, ag + 0.01, [{}] * 16).tolist() == [0.0] * 16
    ros_env.set_stage(2)
    with pytest.raises(ValueError):
        ros_env.set_stage(4)


def test_close_twice_and_child_gone(domain_id):
    from iiwa_rl_sim.ros.launcher import pid_alive
    from iiwa_rl_policy.training.ros_env import RosReachEnv

    env = RosReachEnv(domain_id=domain_id)
    pid = env._proc.pid
    env.reset(seed=1)
    env.close()
    env.close()
    assert not pid_alive(pid)


def test_connects_to_a_running_sim_node_and_checks_its_parameters(stack, domain_id):
    from iiwa_rl_policy.training.ros_env import RosReachEnv
    from iiwa_rl_policy.training.ros_errors import RosTransportError
    from iiwa_rl_policy.training.ros_node_params import sim_params_yaml
    from iiwa_rl_sim.config import SimConfig

    params = stack.log_dir / "lockstep.yaml"
    params.write_text(sim_params_yaml(SimConfig(), TaskConfig()))
    stack.start("sim", params_file=params)
    env = RosReachEnv(start_sim=False, domain_id=domain_id)
    try:
        local = IiwaReachEnv()
        a, _ = local.reset(seed=3)
        b, _ = env.reset(seed=3)
        a, *_ = local.step(np.full(7, 0.5))
        b, *_ = env.step(np.full(7, 0.5))
        np.testing.assert_array_equal(_flat(a), _flat(b))
        local.close()
    finally:
        env.close()
    assert stack.procs["sim"].poll() is None  # not ours to stop
    with pytest.raises(RosTransportError, match="joint_damping"):
        RosReachEnv(SimConfig(joint_damping=0.5), start_sim=False, domain_id=domain_id)


def test_with_the_curriculum_node_outcomes_and_stage(stack, probe, domain_id):
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger

    from iiwa_rl_sim.ros.qos import EPISODE_QOS
    from iiwa_rl_policy.training.ros_env import RosReachEnv

    results = []
    # transient-local: results published before the node's writer matched this reader still arrive
    sub = probe.node.create_subscription(Float64MultiArray, "/curriculum/episode", lambda m: results.append(list(m.data)), EPISODE_QOS)
    stack.start("curriculum", {"judge": False})
    # the env waits until its outcome writer has matched the node's reader (and the
    # node's latched stage has arrived); the probe waits for its own reader's match
    env = RosReachEnv(task_config=TaskConfig(max_episode_steps=5), curriculum_node=True, domain_id=domain_id)
    try:
        assert env._curriculum.outcome_pub.get_subscription_count() >= 1 and env._curriculum.stage_seen
        probe.wait_for(lambda: sub.get_publisher_count() >= 1, 30, "the curriculum node's /curriculum/episode writer")
        env.reset(seed=0)
        outcomes = []
        for _ in range(3):
            for _ in range(5):
                _, _, term, trunc, info = env.step(np.zeros(7))
                if term or trunc:
                    break
            outcomes.append(info["is_success"])
            env.reset()
        probe.wait_for(lambda: len(results) == 3, 10, "3 outcomes at the curriculum node")
        assert [bool(r[1]) for r in results] == outcomes
        assert probe.call(Trigger, "/curriculum/advance", Trigger.Request()).success
        stages = []
        probe.wait_for(lambda: stages.append(env.reset()[1]["stage"]) or stages[-1] == 2, 10, "the env at stage 2")
    finally:
        env.close()


def test_goals_from_the_curriculum_node_same_observations_as_in_process(domain_id):
    """The default of ``iiwa-rl train --transport ros``: a curriculum node (started by the
    env) draws every goal; fed the same goals, the in-process env gives identical
    observations over >= 1,000 steps and 10+ resets, and the goals are the node's
    (its generator, seeded, draws the same sequence here)."""
    from iiwa_rl_curriculum.episodes import EpisodeManager
    from iiwa_rl_curriculum.scheduler import CurriculumScheduler
    from iiwa_rl_policy.training.ros_env import RosReachEnv
    from iiwa_rl_policy.training.ros_node_params import curriculum_node_params
    from iiwa_rl_sim.config import SimConfig
    from iiwa_rl_sim.kinematics import home_ee_position

    sim, task = SimConfig(), TaskConfig(max_episode_steps=60)
    params = curriculum_node_params(sim, task, seed=11, stage=2)
    remote = RosReachEnv(sim, task, stage=2, start_curriculum=params, domain_id=domain_id)
    local = IiwaReachEnv(sim, task, stage=2)
    expected = EpisodeManager(task, CurriculumScheduler(3, 100, 0.8, 2), home_ee_position(sim.home_pose), seed=11)
    rng = np.random.default_rng(5)
    steps, goals = 0, []
    try:
        b, ib = remote.reset(seed=4)
        a, ia = local.reset(seed=4, options={"goal": remote.goal})
        goals.append(remote.goal.copy())
        worst = np.abs(_flat(a) - _flat(b)).max()
        while steps < 1000 or len(goals) < 11:
            act = rng.uniform(-1, 1, 7)
            a, b, done, delta = _step_both(local, remote, act)
            steps += 1
            worst = max(worst, delta)
            if done:
                b, ib = remote.reset()
                a, ia = local.reset(options={"goal": remote.goal})
                goals.append(remote.goal.copy())
                worst = max(worst, float(np.abs(_flat(a) - _flat(b)).max()))
                assert ia["stage"] == ib["stage"] == 2
                np.testing.assert_array_equal(ia["mass_scale"], ib["mass_scale"])
    finally:
        local.close(), remote.close()
    assert worst <= 1e-9, worst
    drawn = [expected.goal.copy()]
    for _ in goals[1:]:
        expected.finish(False)
        expected.new_goal()
        drawn.append(expected.goal.copy())
    np.testing.assert_array_equal(np.array(goals), np.array(drawn))
    assert len({tuple(g) for g in goals}) == len(goals)


def test_a_trainer_stage_the_curriculum_node_does_not_share_is_refused(domain_id):
    """A scheduler that mirrors the node (``set_stage``) must agree with it at each reset."""
    from iiwa_rl_policy.training.ros_env import RosReachEnv
    from iiwa_rl_policy.training.ros_errors import RosTransportError
    from iiwa_rl_policy.training.ros_node_params import curriculum_node_params
    from iiwa_rl_sim.config import SimConfig

    sim, task = SimConfig(), TaskConfig(max_episode_steps=5)
    env = RosReachEnv(sim, task, stage=1, start_curriculum=curriculum_node_params(sim, task, seed=1, stage=1),
                      domain_id=domain_id, timeout=2.0)
    try:
        env.set_stage(1)
        assert env.reset(seed=0)[1]["stage"] == 1
        env.set_stage(2)  # the node saw no outcome that would advance it
        with pytest.raises(RosTransportError, match="at stage 1, the trainer's scheduler at 2"):
            env.reset()
    finally:
        env.close()


def test_training_through_ros_transport(tmp_path):
    """``Trainer`` with the ROS transport: the same trainer, a lock-step sim_node child."""
    from iiwa_rl_policy.training.ros_env import make_ros_env_factory
    from iiwa_rl_policy.training.config import TrainConfig
    from iiwa_rl_policy.training.trainer import train

    cfg = TrainConfig.from_dict(dict(
        steps=200, seed=4, task={"max_episode_steps": 40},
        sac={"learning_starts": 100, "buffer_size": 2000, "batch_size": 32, "net_arch": [32, 32]},
        evaluation={"freq": 200, "episodes": 1}, checkpoint_freq=200,
    ))
    out = train(cfg, tmp_path / "ros", progress=False, env_factory=make_ros_env_factory())
    assert [e["step"] for e in out["evaluations"]] == [200]
    assert (tmp_path / "ros" / "checkpoint" / "state.json").is_file()

    # resumed: the curriculum node starts where the run's scheduler was (stage, window, goals on)
    import json

    import yaml

    from iiwa_rl_policy.training.trainer import Trainer

    saved = json.loads((tmp_path / "ros" / "checkpoint" / "state.json").read_text())["scheduler"]
    assert saved["episodes"] >= 5 and saved["outcomes"]
    cfg.steps = 300
    trainer = Trainer(cfg, tmp_path / "ros", progress=False, env_factory=make_ros_env_factory())
    try:
        trainer.start(resume=True)
        env = trainer.base_env
        started = yaml.safe_load((Path(env._tmp_c.name) / "curriculum.yaml").read_text())["curriculum"]["ros__parameters"]
        assert started["window_outcomes"] == "".join(str(o) for o in saved["outcomes"])
        assert started["stage"] == saved["stage"] and started["seed"] == (4 + 1_000_003 * saved["episodes"]) % 2**32
        trainer.learn()
        assert trainer.model.num_timesteps == 300 and trainer.scheduler.episodes > saved["episodes"]
    finally:
        trainer.close()


def test_same_rewards_with_penalties_and_previous_action(domain_id):
    """The step rules are shared (``judge_step``): penalties, the previous action and a
    two-step history in the observation come out identical over ROS too, across resets."""
    from iiwa_rl_policy.training.ros_env import RosReachEnv

    task = TaskConfig(max_episode_steps=60, prev_action_in_obs=True, action_rate_penalty=0.5,
                      joint_velocity_penalty=0.2, obs_history=2)
    local = IiwaReachEnv(task_config=task, stage=3)
    remote = RosReachEnv(task_config=task, stage=3, domain_id=domain_id)
    rng = np.random.default_rng(11)
    try:
        a, _ = local.reset(seed=3)
        b, _ = remote.reset(seed=3)
        assert a["observation"].shape == (24 + 2 * 21,) == b["observation"].shape
        for _ in range(300):
            act = rng.uniform(-1, 1, 7)
            a, ra, ta, tra, ia = local.step(act)
            b, rb, tb, trb, ib = remote.step(act)
            assert np.abs(_flat(a) - _flat(b)).max() <= 1e-9
            assert ra == rb and ia["penalty"] == ib["penalty"] < 0 and (ta, tra) == (tb, trb)
            if ta or tra:
                local.reset(), remote.reset()
    finally:
        local.close(), remote.close()


def test_deploy_physics_over_ros_same_torques_and_safety_stops(domain_id):
    """The deploy profile through the sim node's parameters — R820 limits as torque, the
    safety monitor, gravity compensation, per-link payload, damping, motor gain, latency,
    an action delay of 0-2 steps and the encoder noise all drawn by the node: the torque that
    acted, the (noisy) observations and the safety stops equal the in-process env's, across
    resets (bang-bang stretches trip the monitor: the whole arm at half its mass, which the
    controller's model-based limiter, predicting with the nominal masses, cannot hold)."""
    from iiwa_rl_policy.training.config import TrainConfig, profile_path
    from iiwa_rl_policy.training.ros_env import RosReachEnv

    cfg = TrainConfig.load(profile_path("deploy"))
    sim = cfg.sim_config().replace(mass_scale_range=(0.5, 0.5), mass_scale_per_link=False)
    task = cfg.task_config().replace(max_episode_steps=80, action_delay_range=(0, 2), limiter_penalty=1.5)
    local = IiwaReachEnv(sim, task, stage=3, terminate_on_success=False)
    remote = RosReachEnv(sim, task, stage=3, terminate_on_success=False, domain_id=domain_id)
    rng = np.random.default_rng(12)
    stops, worst_tau, limited = 0, 0.0, 0
    try:
        a, _ = local.reset(seed=4)
        b, _ = remote.reset(seed=4)
        for t in range(400):
            act = np.sign(rng.uniform(-1, 1, 7)) if (t // 40) % 2 else rng.uniform(-0.3, 0.3, 7)
            a, ra, ta, tra, ia = local.step(act)
            b, rb, tb, trb, ib = remote.step(act)
            assert np.abs(_flat(a) - _flat(b)).max() <= 1e-9
            worst_tau = max(worst_tau, float(np.abs(local.sim.applied_torque - remote.last_state.effort).max()))
            assert (ra, ta, tra, ia.get("safety_stop")) == (rb, tb, trb, ib.get("safety_stop"))
            assert ia["limited_share"] == ib["limited_share"]  # the limiter penalty's share, from the node's counter
            limited += ia["limited_share"] > 0
            if ta or tra:
                stops += "safety_stop" in ia
                local.reset(), remote.reset()
    finally:
        local.close(), remote.close()
    assert worst_tau == 0.0 and stops >= 1 and limited >= 10


def test_the_controllers_load_data_over_ros(domain_id):
    """``controller_knows_load`` through the sim node's parameter: with the whole arm at ×2,
    the torque that acted over ROS is the in-process env's, and it differs from what the
    controller without the load data applies to the same commands."""
    from iiwa_rl_policy.training.config import TrainConfig, profile_path
    from iiwa_rl_policy.training.ros_env import RosReachEnv

    cfg = TrainConfig.load(profile_path("deploy"))
    heavy = cfg.sim_config().replace(mass_scale_range=(2.0, 2.0), mass_scale_per_link=False)
    told = heavy.replace(controller_knows_load=True)
    task = cfg.task_config().replace(max_episode_steps=60)
    local = IiwaReachEnv(told, task, stage=3, terminate_on_success=False)
    blind = IiwaReachEnv(heavy, task, stage=3, terminate_on_success=False)
    remote = RosReachEnv(told, task, stage=3, terminate_on_success=False, domain_id=domain_id)
    rng = np.random.default_rng(3)
    differs = 0.0
    try:
        for env in (local, blind, remote):
            env.reset(seed=9)
        for _ in range(40):
            act = rng.uniform(-0.3, 0.3, 7)
            for env in (local, blind, remote):
                env.step(act)
            assert np.abs(local.sim.applied_torque - remote.last_state.effort).max() == 0.0
            differs = max(differs, float(np.abs(local.sim.applied_torque - blind.sim.applied_torque).max()))
    finally:
        local.close(), blind.close(), remote.close()
    assert differs > 1.0, differs  # N·m: the load data change what the controller applies


def test_training_over_ros_recorded_and_replayed_like_a_deployment(tmp_path, subprocess_env):
    """``iiwa-rl train --transport ros --record DIR --max-bag-size N``: every topic of the
    run in a split MCAP bag — the sim's 240 Hz samples, the commands, each episode's goal —
    its size in evaluations.json, and the bag replays into a policy node as a deployment bag
    does (the node acts on every 4th sample of each episode's goal)."""
    import subprocess
    import sys

    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from conftest import REPO  # noqa: F401  (the repo on sys.path)
    from iiwa_rl_policy import bag
    from iiwa_rl_policy.training.config import TrainConfig
    from iiwa_rl_sim.ros import dds, launcher
    from rosutil import Probe, Stack

    cli = [sys.executable, "-m", "iiwa_rl_policy"]
    cfg = tmp_path / "tiny.yaml"
    TrainConfig.from_dict(dict(
        steps=300, task={"max_episode_steps": 50},
        sac={"learning_starts": 100, "buffer_size": 2000, "batch_size": 32, "net_arch": [32, 32]},
        evaluation={"freq": 300, "episodes": 1}, checkpoint_freq=300,
    )).save(cfg)
    bag_dir, run = tmp_path / "bag", tmp_path / "run"
    out = subprocess.run(cli + ["train", "--config", str(cfg), "--seed", "3", "--out", str(run), "--transport", "ros",
                                "--record", str(bag_dir), "--max-bag-size", str(64 * 1024), "--no-progress"],
                         capture_output=True, text=True, timeout=300, env=subprocess_env)
    assert out.returncode == 0, out.stdout + out.stderr
    info = bag.bag_info(bag_dir)
    counts = {t.name: t.message_count for t in info.topics}
    assert len(info.files) > 1  # split by size
    assert counts["/effort_controller/commands"] == 300  # every training step
    episodes = counts["/curriculum/goal"]
    assert episodes >= 6  # 300 steps of <= 50-step episodes
    # the curriculum node's side of the run: its first goal, then one outcome -> one result -> one goal
    assert counts["/curriculum/outcome"] == counts["/curriculum/episode"] == episodes - 1
    assert counts["/curriculum/stage"] >= 1
    assert counts["/joint_states"] == counts["/ee_position"] == counts["/clock"] == 4 * 300 + episodes
    import json
    ev = json.loads((run / "evaluations.json").read_text())["evaluations"]
    on_disk = sum(f.stat().st_size for f in info.files)
    assert 0.5 * on_disk < ev[-1]["bag_bytes"] < 2 * on_disk  # at the last evaluation: open chunk uncompressed

    # replay the run's inputs into a policy node running the trained actor
    domain = dds.fresh_domain_id()
    (tmp_path / "replay").mkdir()
    stack, probe = Stack(domain, tmp_path / "replay"), Probe(domain)
    replayed = []
    try:
        probe.node.create_subscription(Float64MultiArray, "/effort_controller/commands",
                                       lambda m: replayed.append(tuple(m.data)), 1000)
        stack.start("policy", {"model": str(run / "final_model.zip")})
        # at a quarter of the recorded pace: the random-action steps before learning starts
        # ran ~10x faster than real time (a deployment's 240 Hz would not come in bursts)
        replay = launcher.start(cli + ["replay", str(bag_dir), "--topics", "/joint_states", "/ee_position",
                                       "/curriculum/goal", "--rate", "0.25", "--wait-for-subscribers", "30", "--quiet",
                                       "--domain-id", str(domain)],
                                domain, tmp_path / "replay" / "replayer.log")
        probe.wait_for(lambda: replay.poll() is not None, 180, "the replay to finish")
        assert replay.returncode == 0, (tmp_path / "replay" / "replayer.log").read_text()
        probe.spin_for(1.0)
    finally:
        stack.stop_all()
        dds.release_domain_id(domain)
        probe.close()
    recorded = [deserialize_message(m.data, Float64MultiArray).data
                for m in bag.read_messages(bag_dir, ["/effort_controller/commands"])]
    # one command per 4 samples of each episode, as in training; the curriculum node stamps
    # each goal with its sim clock, which may lag the reset by a few physics ticks, so the
    # node may act once more per episode on the previous episode's last samples (and an
    # episode's last samples may fall after the next goal has arrived: one fewer)
    assert 0.9 * len(recorded) <= len(replayed) <= len(recorded) + episodes, (
        len(replayed), len(recorded), episodes, stack.log("policy"))
