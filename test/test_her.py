"""HER with termination on success: relabelled rewards, dones and penalties."""

import numpy as np
import pytest
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from iiwa_rl_policy.training.her import GoalTerminalHerReplayBuffer
from iiwa_rl_sim.config import TaskConfig
from iiwa_rl_sim.env import IiwaReachEnv
from iiwa_rl_sim.task import goal_distance


def _fill(env, buf, vec, episodes, action_scale, seed, before_step=None):
    """Random actions (uniform, times ``action_scale``) until ``episodes`` episodes ended;
    ``before_step(episodes_done)`` runs before every step."""
    rng = np.random.default_rng(seed)
    np.random.seed(seed)  # SB3's HER draws its goals (and _indices its transitions) from the global generator
    vec.seed(seed)  # the episodes' goals and dynamics: without it each run got other episodes (a flake)
    obs, eps = vec.reset(), 0
    while eps < episodes:
        if before_step is not None:
            before_step(eps)
        action = action_scale * rng.uniform(-1, 1, size=(1, 7))
        next_obs, reward, done, infos = vec.step(action)
        real_next = next_obs
        if done[0]:
            real_next = {k: np.expand_dims(v, 0) for k, v in infos[0]["terminal_observation"].items()}
            eps += 1
        buf.add(obs, real_next, action, reward, done, infos)
        obs = next_obs


def _filled_buffer(terminate_on_success=True, task=None, episodes=6, max_steps=40, seed=0):
    env = IiwaReachEnv(task_config=task or TaskConfig(max_episode_steps=max_steps),
                       terminate_on_success=terminate_on_success)
    vec = DummyVecEnv([lambda: Monitor(env)])
    buf = GoalTerminalHerReplayBuffer(
        5000, env.observation_space, env.action_space, vec, n_sampled_goal=4,
        goal_selection_strategy="future", terminate_on_success=terminate_on_success,
    )
    _fill(env, buf, vec, episodes, 1.0, seed)
    return buf, vec, env


def _check_samples(buf, samples, terminate_on_success):
    next_ag = samples.next_observations["achieved_goal"].numpy()
    goal = samples.observations["desired_goal"].numpy()
    np.testing.assert_array_equal(goal, samples.next_observations["desired_goal"].numpy())
    success = goal_distance(next_ag, goal) <= 0.05
    rewards = samples.rewards.numpy().ravel()
    dones = samples.dones.numpy().ravel()
    return success, rewards, dones


def test_relabelled_rewards_and_dones_follow_the_goal():
    buf, vec, env = _filled_buffer()
    for _ in range(5):
        s = buf._get_virtual_samples(*_indices(buf, 512))
        success, rewards, dones = _check_samples(buf, s, True)
        assert success.any() and (~success).any(), "need both kinds of relabelled transitions"
        # reached the virtual goal: reward 0 and terminal; not reached: -1 and not terminal
        np.testing.assert_array_equal(rewards[success], 0.0)
        np.testing.assert_array_equal(dones[success], 1.0)
        np.testing.assert_array_equal(rewards[~success], -1.0)
        np.testing.assert_array_equal(dones[~success], 0.0)
    env.close()


def _indices(buf, n):
    from numpy.random import randint

    is_valid = buf.ep_length > 0
    valid = np.flatnonzero(is_valid)
    pick = valid[randint(0, len(valid), size=n)]
    return np.unravel_index(pick, is_valid.shape)


def test_time_limit_truncation_is_never_terminal():
    buf, vec, env = _filled_buffer(max_steps=15, episodes=8)
    trunc = np.argwhere(buf.timeouts[: buf.pos, 0])
    assert len(trunc), "expected time-limit truncations"
    b, e = trunc[:, 0], np.zeros(len(trunc), dtype=int)
    real = buf._get_real_samples(b, e)
    _, rewards, dones = _check_samples(buf, real, True)
    np.testing.assert_array_equal(dones[rewards < 0], 0.0)  # truncated, not at the goal: bootstrap
    # SB3 stores done = 1 on those steps; our samples must not cut the bootstrap there
    assert buf.dones[b, e].all()
    env.close()


def test_without_termination_nothing_is_terminal():
    buf, vec, env = _filled_buffer(terminate_on_success=False)
    s = buf._get_virtual_samples(*_indices(buf, 512))
    success, rewards, dones = _check_samples(buf, s, False)
    np.testing.assert_array_equal(rewards[success], 0.0)
    np.testing.assert_array_equal(dones, 0.0)
    env.close()


def test_goal_independent_penalty_carried_through_relabelling():
    task = TaskConfig(max_episode_steps=40, action_rate_penalty=0.5, prev_action_in_obs=True)
    buf, vec, env = _filled_buffer(task=task)
    assert (buf.penalties[: buf.pos] < 0).all()
    b, e = _indices(buf, 512)
    s = buf._get_virtual_samples(b, e)
    success, rewards, _ = _check_samples(buf, s, True)
    pen = buf.penalties[b, e]
    np.testing.assert_allclose(rewards, np.where(success, 0.0, -1.0) + pen, rtol=0, atol=1e-6)
    # real samples: the stored env reward equals sparse + the same penalty
    real = buf._get_real_samples(b, e)
    r_succ, r_rewards, _ = _check_samples(buf, real, True)
    np.testing.assert_allclose(r_rewards, np.where(r_succ, 0.0, -1.0) + pen, rtol=0, atol=1e-6)
    # and the env's own compute_reward agrees when given the infos
    infos = [{"penalty": float(p)} for p in pen]
    np.testing.assert_allclose(
        env.compute_reward(s.next_observations["achieved_goal"].numpy(), s.observations["desired_goal"].numpy(), infos),
        rewards, atol=1e-6)
    env.close()


def test_run_on_episodes_are_never_terminal_beside_terminating_ones():
    """A run that switches to run-on episodes midway: each transition keeps the meaning of
    the episode it came from."""
    env = IiwaReachEnv(task_config=TaskConfig(max_episode_steps=40), terminate_on_success=True)
    vec = DummyVecEnv([lambda: Monitor(env)])
    buf = GoalTerminalHerReplayBuffer(5000, env.observation_space, env.action_space, vec, n_sampled_goal=4,
                                      terminate_on_success=True)
    # the switch, between episodes: the first 4 end on success, the next 4 run on
    _fill(env, buf, vec, 8, 1.0, 1, before_step=lambda eps: setattr(env, "terminate_on_success", eps < 4))
    flags = buf.ends_on_success[: buf.pos, 0]
    assert flags.any() and (~flags).any()
    b, e = _indices(buf, 2048)
    s = buf._get_virtual_samples(b, e)
    success, rewards, dones = _check_samples(buf, s, True)
    ends = buf.ends_on_success[b, e]
    np.testing.assert_array_equal(dones, (success & ends).astype(np.float32))
    assert (success & ~ends).any(), "need run-on transitions that meet their goal"
    np.testing.assert_array_equal(rewards[success], 0.0)  # the reward does not change
    env.close()


def test_dwell_dones_need_n_consecutive_steps_in_the_same_episode():
    """success_dwell_steps = 3: a relabelled transition is terminal exactly when it and the
    two before it in its episode end within 0.05 m of the virtual goal."""
    n = 3
    task = TaskConfig(max_episode_steps=30, success_dwell_steps=n)
    env = IiwaReachEnv(task_config=task, terminate_on_success=True)
    vec = DummyVecEnv([lambda: Monitor(env)])
    buf = GoalTerminalHerReplayBuffer(5000, env.observation_space, env.action_space, vec, n_sampled_goal=4,
                                      terminate_on_success=True, success_dwell_steps=n)
    _fill(env, buf, vec, episodes=10, action_scale=0.05, seed=3)
    b, e = _indices(buf, 4096)
    s = buf._get_virtual_samples(b, e)
    success, rewards, dones = _check_samples(buf, s, True)
    goal = s.observations["desired_goal"].numpy()
    ag = buf.next_observations["achieved_goal"][:, 0]
    expected = np.zeros(len(b), dtype=np.float32)
    for i, (t, g) in enumerate(zip(b, goal)):
        start = buf.ep_start[t, 0]
        ok = True
        for k in range(n):
            if t - k < start or goal_distance(ag[t - k], g) > 0.05:
                ok = False
                break
        expected[i] = ok
    np.testing.assert_array_equal(dones, expected)
    assert (expected == 1).any(), "need transitions that complete the dwell"
    assert (success & (expected == 0)).any(), "need transitions in the ball whose dwell is not complete"
    np.testing.assert_array_equal(rewards[success], 0.0)  # the step reward follows the distance only
    np.testing.assert_array_equal(rewards[~success], -1.0)
    # real samples: terminal exactly where the env ended the episode on success
    real = buf._get_real_samples(b, e)
    env_done = buf.dones[b, 0] * (1 - buf.timeouts[b, 0])
    np.testing.assert_array_equal(real.dones.numpy().ravel(), env_done)
    assert env_done.any(), "expected episodes that ended on a completed dwell"
    env.close()


def _assert_same_samples(a, b):
    for key in a.observations:
        np.testing.assert_array_equal(a.observations[key].numpy(), b.observations[key].numpy())
        np.testing.assert_array_equal(a.next_observations[key].numpy(), b.next_observations[key].numpy())
    for field in ("actions", "dones", "rewards"):
        x, y = getattr(a, field), getattr(b, field)
        assert x.dtype == y.dtype and x.shape == y.shape, field
        np.testing.assert_array_equal(x.numpy(), y.numpy())


@pytest.mark.parametrize("n_sampled_goal, dwell", [(4, 1), (1, 1), (4, 3)])
def test_one_pass_sample_equals_sb3s_two_pass_sample(n_sampled_goal, dwell):
    """sample() draws what SB3's HerReplayBuffer.sample draws (same global-generator calls)
    and returns the same tensors — also after more episodes, and once the buffer wraps
    around over old episodes (the kept valid indices must follow)."""
    from stable_baselines3 import HerReplayBuffer

    task = TaskConfig(max_episode_steps=25, success_dwell_steps=dwell)
    env = IiwaReachEnv(task_config=task, terminate_on_success=True)
    vec = DummyVecEnv([lambda: Monitor(env)])
    buf = GoalTerminalHerReplayBuffer(290, env.observation_space, env.action_space, vec,
                                      n_sampled_goal=n_sampled_goal, goal_selection_strategy="future",
                                      terminate_on_success=True, success_dwell_steps=dwell)
    for round_, episodes in enumerate((3, 4, 12)):  # the last fills the 290 and wraps around
        _fill(env, buf, vec, episodes, 0.3, 10 + round_)
        for batch in (1, 7, 512):
            np.random.seed(batch + round_)
            mine = buf.sample(batch)
            np.random.seed(batch + round_)
            reference = HerReplayBuffer.sample(buf, batch)
            _assert_same_samples(mine, reference)
    assert buf.full and (buf.ep_length[:, 0] == 0).any(), "the buffer should have wrapped over an old episode"
    np.testing.assert_array_equal(buf.valid_indices(), np.flatnonzero(buf.ep_length > 0))
    env.close()


V_REF = 5.0  # m/s: random full-scale torques move the EE at ~1-10 m/s, so the costs spread over (0, 1]


def test_arrival_shaping_recomputed_for_relabelled_goals():
    """``goal_speed_ref``: a step ending within δ of a goal earns −min(1, (v/v_ref)²) instead
    of 0 — in the env's reward and, for a relabelled goal, from the stored EE positions
    before and after the step; steps outside δ stay at −1 (+ penalty)."""
    task = TaskConfig(max_episode_steps=40, goal_speed_ref=V_REF)
    buf, vec, env = _filled_buffer(task=task, terminate_on_success=False)
    b, e = _indices(buf, 1024)
    s = buf._get_virtual_samples(b, e)
    success, rewards, _ = _check_samples(buf, s, False)
    v = np.linalg.norm(s.next_observations["achieved_goal"].numpy().astype(np.float64)
                       - s.observations["achieved_goal"].numpy(), axis=-1) * env.sim_config.policy_hz
    expected = np.where(success, -np.minimum(1.0, (v / V_REF) ** 2), -1.0)
    np.testing.assert_allclose(rewards, expected, rtol=0, atol=1e-6)
    inside = rewards[success]
    assert success.sum() > 20 and (inside < 0).all() and (inside > -1).any(), inside  # the cost reaches the reward
    # the env's step rewards are the same function of the stored positions
    real = buf._get_real_samples(b, e)
    r_succ, r_rewards, _ = _check_samples(buf, real, False)
    v = np.linalg.norm(real.next_observations["achieved_goal"].numpy().astype(np.float64)
                       - real.observations["achieved_goal"].numpy(), axis=-1) * env.sim_config.policy_hz
    np.testing.assert_allclose(r_rewards, np.where(r_succ, -np.minimum(1.0, (v / V_REF) ** 2), -1.0), rtol=0, atol=1e-6)
    # a cap above 1: a fast step inside δ costs more than a miss
    capped = IiwaReachEnv(task_config=TaskConfig(max_episode_steps=40, goal_speed_ref=V_REF, goal_speed_cap=4.0))
    before, after = s.observations["achieved_goal"].numpy()[success], s.next_observations["achieved_goal"].numpy()[success]
    got = capped.compute_reward(after, s.observations["desired_goal"].numpy()[success], {"prev_achieved_goal": before})
    v_in = np.linalg.norm(after.astype(np.float64) - before, axis=-1) * env.sim_config.policy_hz
    np.testing.assert_allclose(got, -np.minimum(4.0, (v_in / V_REF) ** 2), rtol=0, atol=1e-6)
    assert got.min() < -1.0, got.min()  # some steps inside δ were faster than v_ref
    capped.close()
    # off (the default): 0 inside δ, whatever the speed
    assert env.compute_reward(s.next_observations["achieved_goal"].numpy()[success][:3],
                              s.observations["desired_goal"].numpy()[success][:3],
                              {"prev_achieved_goal": s.observations["achieved_goal"].numpy()[success][:3]}).min() < 0
    plain = IiwaReachEnv(task_config=TaskConfig(max_episode_steps=40))
    np.testing.assert_array_equal(
        plain.compute_reward(s.next_observations["achieved_goal"].numpy()[success],
                             s.observations["desired_goal"].numpy()[success],
                             {"prev_achieved_goal": s.observations["achieved_goal"].numpy()[success]}), 0.0)
    plain.close()
    env.close()


def test_a_safety_stop_is_terminal_for_every_goal_and_keeps_its_penalty():
    """Random full torques on the R820's limits with the safety monitor: episodes end in
    stops; each stop's step is terminal for its real goal and for every relabelled one, and
    carries safety_stop_penalty (−100 more) through relabelling; the env pays it once."""
    from iiwa_rl_sim.config import IIWA14_R820_TORQUE_LIMITS as T, IIWA14_R820_VELOCITY_LIMITS as V, SimConfig

    sim = SimConfig(max_torque=320.0, joint_velocity_limits=V, joint_torque_limits=T, gravity_compensation=True,
                    safety_monitor=True, randomize=False)
    env = IiwaReachEnv(sim, TaskConfig(max_episode_steps=40, safety_stop_penalty=100.0), terminate_on_success=True)
    vec = DummyVecEnv([lambda: Monitor(env)])
    buf = GoalTerminalHerReplayBuffer(5000, env.observation_space, env.action_space, vec, n_sampled_goal=4,
                                      goal_selection_strategy="future", terminate_on_success=True)
    _fill(env, buf, vec, 6, 1.0, 0)
    stops = np.argwhere(buf.stops[: buf.pos, 0])[:, 0]
    assert len(stops) >= 3, "expected safety stops"
    assert (buf.rewards[stops, 0] <= -100.0).all() and (buf.penalties[stops, 0] <= -100.0).all()
    others = np.setdiff1d(np.arange(buf.pos), stops)
    assert (buf.penalties[others, 0] == 0.0).all()
    e = np.zeros(len(stops), dtype=int)
    real = buf._get_real_samples(stops, e)
    np.testing.assert_array_equal(real.dones.numpy().ravel(), 1.0)
    virtual = buf._get_virtual_samples(stops, e)
    success, rewards, dones = _check_samples(buf, virtual, True)
    np.testing.assert_array_equal(dones, 1.0)  # whatever the virtual goal
    np.testing.assert_allclose(rewards, np.where(success, 0.0, -1.0) - 100.0, atol=1e-6)
    env.close()
