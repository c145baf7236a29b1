import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from iiwa_rl_sim.config import STAGE_HALF_EXTENTS, GOAL_CENTER, ConfigError, TaskConfig
from iiwa_rl_sim.env import IiwaReachEnv
from iiwa_rl_sim.task import ReachTask, compute_reward, goal_distance


def test_registered_and_passes_gymnasium_and_sb3_checkers():
    env = gym.make("IiwaReach-v0")
    check_env(env.unwrapped, skip_render_check=False)
    sb3_check_env(env.unwrapped, warn=False)
    env.close()


def test_spaces_and_paper_state(env):
    obs, info = env.reset(seed=0)
    assert env.action_space.shape == (7,) and env.action_space.low.min() == -1 and env.action_space.high.max() == 1
    assert obs["observation"].shape == (17,) and obs["desired_goal"].shape == (3,)
    # paper's 20-d state = observation + desired goal; achieved goal is the EE position
    np.testing.assert_allclose(obs["achieved_goal"], obs["observation"][14:17])
    assert "is_success" in info


def _trajectory(env, seed, steps=400):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    out = [np.concatenate([obs["observation"], obs["desired_goal"]])]
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 7))
        out.append(np.concatenate([obs["observation"], obs["desired_goal"], [r]]))
        if term or trunc:
            obs, _ = env.reset()
    return out


def test_same_seed_same_trajectory_in_two_envs_and_after_reuse():
    a, b = IiwaReachEnv(), IiwaReachEnv()
    try:
        ta, tb = _trajectory(a, 7), _trajectory(b, 7)
        tc = _trajectory(a, 7)
        for x, y, z in zip(ta, tb, tc):
            np.testing.assert_array_equal(x, y)
            np.testing.assert_array_equal(x, z)
        td = _trajectory(b, 8)
        assert any(not np.array_equal(x, y) for x, y in zip(ta, td))
    finally:
        a.close(), b.close()


def test_close_twice_is_fine():
    env = IiwaReachEnv()
    env.close()
    env.close()


@pytest.mark.parametrize("action", [np.full(7, np.nan), np.zeros(6), np.zeros((7, 1)), [0, 0, 0, 0, 0, 0, np.inf]])
def test_bad_action_raises_clear_error(env, action):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must"):
        env.step(action)


def test_every_step_reports_success_and_reward_matches(env):
    env.reset(seed=1)
    for _ in range(20):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert isinstance(info["is_success"], bool)
        assert r == (0.0 if info["is_success"] else -1.0)
        assert r == env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        if term or trunc:
            break


def test_terminate_on_success_true_ends_on_success(env):
    env.reset(seed=0)
    goal = env.sim.ee_position() + np.array([0.0, 0.0, -0.06])  # just outside δ below the EE
    obs, _ = env.reset(seed=0, options={"goal": goal})
    for _ in range(500):
        # fall under gravity (zero torque) until the EE passes through the goal ball
        obs, r, term, trunc, info = env.step(np.zeros(7))
        if info["is_success"]:
            assert term and r == 0.0
            return
        assert not term
    pytest.fail("EE never reached a goal 6 cm below it while falling")


def test_no_termination_runs_to_time_limit():
    env = gym.make("IiwaReach-v0", terminate_on_success=False)
    env.reset(seed=0)
    steps, successes = 0, 0
    goal = env.unwrapped.sim.ee_position() + np.array([0.0, 0.0, -0.06])
    env.reset(seed=0, options={"goal": goal})
    while True:
        _, _, term, trunc, info = env.step(np.zeros(7))
        steps += 1
        successes += info["is_success"]
        assert not term
        if trunc:
            break
    assert steps == 500 and successes >= 1
    env.close()


@pytest.mark.slow  # 4 s of resets
def test_stage_set_at_run_time_changes_goal_box(env):
    lo3 = np.array(GOAL_CENTER) - STAGE_HALF_EXTENTS[2]
    hi3 = np.array(GOAL_CENTER) + STAGE_HALF_EXTENTS[2]
    for stage in (1, 2, 3):
        env.unwrapped.set_stage(stage)
        r = np.array(STAGE_HALF_EXTENTS[stage - 1])
        goals = np.array([env.reset(seed=s)[0]["desired_goal"] for s in range(30)])
        assert np.all(goals >= np.array(GOAL_CENTER) - r - 1e-6) and np.all(goals <= np.array(GOAL_CENTER) + r + 1e-6)
        assert np.all(goals >= lo3 - 1e-6) and np.all(goals <= hi3 + 1e-6)
    with pytest.raises(ValueError):
        env.set_stage(4)


def test_no_goal_starts_within_threshold_of_home_ee():
    env = IiwaReachEnv(stage=3)
    rng = np.random.default_rng(0)
    try:
        for stage in (1, 2, 3):
            goals = np.array([env.task.sample_goal(stage, rng, env.home_ee) for _ in range(3000)])
            assert goal_distance(goals, env.home_ee).min() >= 0.05
        # the check is a real one: without it, stage 3 draws goals near the home EE
        unchecked = ReachTask(TaskConfig(min_start_distance=0.0))
        goals = np.array([unchecked.sample_goal(3, rng, env.home_ee) for _ in range(3000)])
        assert goal_distance(goals, env.home_ee).min() < 0.05
    finally:
        env.close()


def test_compute_reward_vectorized_on_batches(env):
    rng = np.random.default_rng(0)
    ag = rng.uniform(-1, 1, size=(64, 3))
    dg = ag + rng.normal(scale=0.05, size=(64, 3))
    batch = env.compute_reward(ag, dg, [{}] * 64)
    single = np.array([env.compute_reward(a, d, {}) for a, d in zip(ag, dg)])
    assert batch.shape == (64,) and batch.dtype == np.float32
    np.testing.assert_array_equal(batch, single)
    assert set(np.unique(batch)) <= {0.0, -1.0} and (batch == 0).any() and (batch == -1).any()
    assert compute_reward(ag.reshape(8, 8, 3), dg.reshape(8, 8, 3), 0.05).shape == (8, 8)
    # boundary: exactly δ is success
    assert compute_reward(np.zeros(3), np.array([0.05, 0, 0]), 0.05) == 0.0


def test_reward_identical_across_stages(env):
    ag, dg = np.array([0.6, 0.0, 0.35]), np.array([0.6, 0.04, 0.35])
    values = []
    for stage in (1, 2, 3):
        env.set_stage(stage)
        env.reset(seed=0)
        values.append(float(env.compute_reward(ag, dg, {})))
    assert values == [0.0, 0.0, 0.0]


def test_rgb_array_render():
    env = IiwaReachEnv(render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (480, 640, 3) and img.dtype == np.uint8 and img.std() > 0
    env.close()


def test_step_distance_path_matches_batch_path_bit_for_bit():
    from iiwa_rl_sim.task import point_distance

    rng = np.random.default_rng(5)
    ag = rng.uniform(0, 1, size=(5000, 3)).astype(np.float32)
    dg = (ag + rng.normal(scale=0.03, size=ag.shape)).astype(np.float32)
    batch = goal_distance(ag, dg)
    single = np.array([point_distance(a, d) for a, d in zip(ag, dg)])
    np.testing.assert_array_equal(batch, single)


def test_dwell_success_needs_consecutive_steps_in_the_ball():
    from iiwa_rl_sim.env import judge_step

    task = TaskConfig(success_dwell_steps=3)
    obs_in = {"achieved_goal": np.zeros(3, np.float32), "desired_goal": np.array([0.01, 0, 0], np.float32),
              "observation": np.zeros(17, np.float32)}
    obs_out = dict(obs_in, desired_goal=np.array([0.2, 0, 0], np.float32))
    a = np.zeros(7)
    dwell, seen = 0, []
    for obs in (obs_in, obs_in, obs_out, obs_in, obs_in, obs_in):
        r, term, trunc, info = judge_step(task, obs, a, a, 1, True, 3, dwell)
        dwell = info["dwell"]
        seen.append((r, term, info["in_goal"], info["is_success"], dwell))
    assert [x[4] for x in seen] == [1, 2, 0, 1, 2, 3]
    assert [x[0] for x in seen] == [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]  # the reward follows the distance
    assert [x[1] for x in seen] == [False] * 5 + [True]  # ends when the dwell completes
    assert [x[3] for x in seen] == [False] * 5 + [True]


def test_dwell_episode_in_the_env_ends_after_n_steps_in_the_ball():
    env = IiwaReachEnv(task_config=TaskConfig(success_dwell_steps=3))
    obs, info = env.reset(seed=0, options={"goal": env.home_ee})
    assert not info["is_success"]
    outcomes = []
    for _ in range(3):
        obs, r, term, trunc, info = env.step(np.zeros(7))
        outcomes.append((info["in_goal"], info["dwell"], term))
    assert outcomes == [(True, 1, False), (True, 2, False), (True, 3, True)]
    env.close()


def test_bad_dwell_setting_is_a_clear_error():
    with pytest.raises(ConfigError, match="success_dwell_steps"):
        TaskConfig(success_dwell_steps=0)
    with pytest.raises(ConfigError, match="success_dwell_steps"):
        TaskConfig(success_dwell_steps=2.5)


def test_penalty_scale_multiplies_the_shaping_penalty():
    env = IiwaReachEnv(task_config=TaskConfig(action_rate_penalty=0.5, prev_action_in_obs=True))
    env.reset(seed=1)
    _, _, _, _, full = env.step(np.full(7, 0.5))
    env.reset(seed=1)
    env.set_penalty_scale(0.25)
    _, _, _, _, quarter = env.step(np.full(7, 0.5))
    assert full["penalty"] < 0
    assert quarter["penalty"] == pytest.approx(0.25 * full["penalty"])
    with pytest.raises(ValueError, match="penalty scale"):
        env.set_penalty_scale(float("nan"))
    env.close()


def test_torque_scale_maps_actions_per_joint_and_the_clip_still_holds():
    from iiwa_rl_sim.actuation import scale_action

    scale = (300.0, 300.0, 300.0, 300.0, 10.0, 6.5, 0.36)
    env = IiwaReachEnv(task_config=TaskConfig(torque_scale=scale))
    env.reset(seed=0)
    a = np.array([0.5, -0.2, 1.0, -1.0, 0.5, -0.5, 1.0])
    env.step(a)
    np.testing.assert_allclose(env.sim.applied_torque, a * np.array(scale))
    np.testing.assert_array_equal(scale_action(np.full(7, 1.0), 300.0, np.full(7, 500.0)), np.full(7, 300.0))
    np.testing.assert_array_equal(scale_action(a, 300.0), a * 300.0)
    # out-of-range actions are clipped once, where they enter the env
    env.step(np.full(7, 2.0))
    np.testing.assert_array_equal(env.sim.applied_torque, np.array(scale))
    env.close()
    with pytest.raises(ConfigError, match="torque_scale"):
        TaskConfig(torque_scale=(1.0, 2.0))
    with pytest.raises(ConfigError, match="torque_scale"):
        TaskConfig(torque_scale=(300.0,) * 6 + (0.0,))


def test_history_observation_holds_the_previous_frames_and_resets_per_episode():
    """task.obs_history = H: the observation ends with the H previous steps' (q, q̇·scale,
    a_{t−1}) frames, newest first, zeros at the episode's first step — built by the one
    ObservationBuilder the ROS env and the policy node use too."""
    task = TaskConfig(prev_action_in_obs=True, obs_history=2)
    env = IiwaReachEnv(task_config=task, terminate_on_success=False)
    try:
        assert env.observation_space["observation"].shape == (17 + 7 + 2 * 21,)
        obs, _ = env.reset(seed=3)
        o = obs["observation"]
        assert np.all(o[24:] == 0.0)  # nothing before the first step
        frames = [np.concatenate([o[:14], o[17:24]])]  # (q, q̇·s, a_{t−1}) of step 0
        rng = np.random.default_rng(0)
        for _ in range(5):
            obs, *_ = env.step(rng.uniform(-0.3, 0.3, 7))
            o = obs["observation"]
            hist = o[24:].reshape(2, 21)
            np.testing.assert_array_equal(hist[0], frames[-1])
            np.testing.assert_array_equal(hist[1], frames[-2] if len(frames) > 1 else np.zeros(21))
            frames.append(np.concatenate([o[:14], o[17:24]]))
        obs, _ = env.reset(seed=4)
        assert np.all(obs["observation"][24:] == 0.0)  # a new episode forgets the last one
    finally:
        env.close()


def test_history_observation_of_the_policy_node_is_the_envs(tmp_path):
    """The policy node builds its observation with ObservationBuilder.for_task from the
    model's config, reset at every new goal and built once per action — driven that way on
    the env's own states, it gives the env's observations bit for bit."""
    from iiwa_rl_sim.observation import ObservationBuilder

    task = TaskConfig(prev_action_in_obs=True, obs_history=3)
    env = IiwaReachEnv(task_config=task)
    node_builder = ObservationBuilder.for_task(task)  # as PolicyNode.__init__
    try:
        rng = np.random.default_rng(1)
        for seed in (5, 6):
            obs, _ = env.reset(seed=seed)
            node_builder.reset()  # as PolicyNode._new_episode
            prev = np.zeros(7)
            for _ in range(20):
                q, qd = env.sim.joint_state()
                mine = node_builder.build(q, qd, env.sim.ee_position(), env.goal, prev)
                np.testing.assert_array_equal(mine["observation"], obs["observation"])
                prev = rng.uniform(-0.2, 0.2, 7)
                obs, *_ = env.step(prev)
    finally:
        env.close()


def test_bad_history_setting_is_a_clear_error():
    with pytest.raises(ConfigError, match="obs_history must be a whole number of steps in \\[0, 16\\]"):
        TaskConfig(obs_history=-1)
    with pytest.raises(ConfigError, match="obs_history"):
        TaskConfig(obs_history=1.5)


def test_limiter_penalty_prices_the_share_of_limited_joint_steps():
    """``limiter_penalty`` κ: each step costs κ × (joint-physics-steps the effort limiter
    bounded in it) / (7 × substeps) more, carried in ``info["penalty"]``; same physics."""
    from iiwa_rl_policy.training.config import TrainConfig, profile_path

    cfg = TrainConfig.load(profile_path("deploy"))
    sim, task = cfg.sim_config(), cfg.task_config().replace(max_episode_steps=100)
    envs = [IiwaReachEnv(sim, task.replace(limiter_penalty=k), stage=3, terminate_on_success=False) for k in (0.0, 2.0)]
    rng = np.random.default_rng(5)
    shares = []
    try:
        for e in envs:
            e.reset(seed=8)
        for t in range(100):
            act = np.sign(rng.uniform(-1, 1, 7)) if t > 20 else rng.uniform(-0.2, 0.2, 7)
            before = envs[1].sim.limited_steps
            (oa, ra, _, _, ia), (ob, rb, tb, trb, ib) = (e.step(act) for e in envs)
            np.testing.assert_array_equal(oa["achieved_goal"], ob["achieved_goal"])  # the penalty changes no physics
            share = (envs[1].sim.limited_steps - before) / (7 * sim.substeps)
            assert "limited_share" not in ia and ib["limited_share"] == share
            assert rb == pytest.approx(ra - 2.0 * share, abs=1e-9)
            assert ib["penalty"] == pytest.approx(ia["penalty"] - 2.0 * share, abs=1e-9)
            shares.append(share)
            if tb or trb:
                break
    finally:
        for e in envs:
            e.close()
    assert 0 < max(shares) <= 1 and min(shares) == 0  # gentle steps are free, bang-bang ones are not


def test_the_precision_term_inside_the_ball_is_a_bowl_or_a_cone():
    """``goal_distance_ref`` d_ref with ``goal_distance_power`` p: a still step ending d from
    the goal inside δ costs min(cap, (d/d_ref)^p); outside δ nothing is added; the speed term
    shares the cap; a power outside [0.5, 4] is refused."""
    from iiwa_rl_sim.env_core import goal_speed_cost

    goal = np.zeros(3)
    d = np.array([0.0, 0.01, 0.02, 0.04, 0.06])
    at = np.stack([d, np.zeros_like(d), np.zeros_like(d)], axis=1)
    inside = d <= 0.05
    for p, expected in ((2.0, [0.0, 0.04, 0.16, 0.64, 0.0]), (1.0, [0.0, 0.2, 0.4, 0.8, 0.0])):
        task = TaskConfig(goal_distance_ref=0.05, goal_distance_power=p, goal_speed_cap=1.0)
        got = goal_speed_cost(task, 60.0, at, at, inside, goal)  # still: prev == now
        np.testing.assert_allclose(-got, expected, atol=1e-6)
    # the default power is the quadratic bowl; the speed term (0.5 m/s over the step) joins inside the cap
    moving = goal_speed_cost(TaskConfig(goal_distance_ref=0.05, goal_speed_ref=1.0, goal_speed_cap=0.5),
                             60.0, at - [0.5 / 60.0, 0, 0], at, inside, goal)
    np.testing.assert_allclose(-moving, [0.25, 0.29, 0.41, 0.5, 0.0], atol=1e-6)
    for bad in (0.0, 5.0, float("nan"), True):
        with pytest.raises(ConfigError, match="goal_distance_power"):
            TaskConfig(goal_distance_power=bad)
