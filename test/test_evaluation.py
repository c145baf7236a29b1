import numpy as np
import pytest

from iiwa_rl_policy.training.evaluation import EpisodeRecord, chatter, convergence_step, final_success, summarize


def H(rates, freq=10_000):
    return [{"step": (i + 1) * freq, "success_rate": r} for i, r in enumerate(rates)]


def test_final_success_is_mean_of_last_five():
    assert final_success(H([0, 0, 0.5, 1, 1, 1, 0.9, 0.6])) == pytest.approx((1 + 1 + 1 + 0.9 + 0.6) / 5)
    assert final_success(H([0.4, 0.6])) == pytest.approx(0.5)
    assert final_success([]) is None


def test_convergence_step_first_of_three_consecutive():
    # 0.8 at 30k but broken at 40k; 50k, 60k, 70k all >= 0.8 -> 50k
    assert convergence_step(H([0.1, 0.5, 0.8, 0.7, 0.8, 0.9, 0.85, 0.2])) == 50_000
    assert convergence_step(H([0.9, 0.9])) is None  # fewer than three
    assert convergence_step(H([0.9, 0.79, 0.9, 0.9])) is None
    assert convergence_step(H([0.8, 0.8, 0.8])) == 10_000


def test_chatter_counts_fast_reversals_only():
    qd = np.zeros((11, 7))
    qd[:, 0] = [5, -5] * 5 + [5]  # reverses every step above 1 rad/s
    qd[:, 1] = [0.5, -0.5] * 5 + [0.5]  # reverses, but slowly: not chatter
    qd[:, 2] = np.linspace(5, -5, 11)  # one smooth zero crossing through slow speeds
    c = chatter(qd)
    assert c[0] == 1.0 and c[1] == 0.0 and c[2] == 0.0


def _record(dist, T=10):
    ee = np.zeros((T + 1, 3))
    ee[:, 0] = np.arange(T + 1) * 0.01  # 0.01 m per step -> 0.6 m/s at 60 Hz
    return EpisodeRecord(np.asarray(dist, float), ee, np.zeros((T + 1, 7)), np.zeros((T, 7)))


def test_summarize_paper_and_quality_figures():
    reach_at_3_then_hold_half = [0.2, 0.1, 0.06, 0.04, 0.03, 0.07, 0.08, 0.02, 0.09, 0.1]
    never = [0.3] * 10
    res = summarize([_record(reach_at_3_then_hold_half), _record(never)], 0.05, 60.0, 10.0)
    assert res.success_rate == 0.5
    assert res.mean_return == pytest.approx((-3 + -10) / 2)  # -1 per step before the reaching step
    assert res.mean_length == pytest.approx((4 + 10) / 2)
    assert res.mean_steps_to_reach == 4
    assert res.mean_ee_speed_at_reach == pytest.approx(0.6)
    assert res.hold_fraction == pytest.approx(2 / 6)  # steps after the first reach within 0.05 m
    assert res.mean_final_distance == pytest.approx((0.04 + 0.3) / 2)


def test_settled_speed_is_the_ee_speed_from_one_second_after_the_reach():
    """The arm reaches at step 2 (of 130, policy 60 Hz), keeps moving at 0.6 m/s for 1 s, then
    at 0.06 m/s: the settled speed reads only the part from 1 s after the reach."""
    T = 130
    dist = np.full(T, 0.02)
    dist[:2] = 0.2
    ee = np.zeros((T + 1, 3))
    step = np.where(np.arange(T) < 2 + 1 + 60, 0.01, 0.001)  # m per step: 0.6, then 0.06 m/s
    ee[1:, 0] = np.cumsum(step)
    rec = EpisodeRecord(dist, ee, np.zeros((T + 1, 7)), np.zeros((T, 7)))
    res = summarize([rec, _record([0.3] * 10)], 0.05, 60.0, 10.0)
    assert res.ee_speed_settled == pytest.approx(0.06)
    short = summarize([_record([0.2, 0.04] + [0.03] * 8)], 0.05, 60.0, 10.0)  # 10 steps: no settled second
    assert short.success_rate == 1.0 and short.ee_speed_settled is None


def test_dwell_success_needs_a_long_enough_stay():
    stays_2 = [0.2, 0.04, 0.03, 0.07, 0.02, 0.09, 0.1, 0.1, 0.1, 0.1]  # in the ball for 2, then 1 step
    stays_3 = [0.2, 0.1, 0.04, 0.03, 0.02, 0.2, 0.2, 0.2, 0.2, 0.2]
    recs = [_record(stays_2), _record(stays_3)]
    assert summarize(recs, 0.05, 60.0, 10.0, dwell_steps=3).dwell_success_rate == 0.5
    assert summarize(recs, 0.05, 60.0, 10.0, dwell_steps=2).dwell_success_rate == 1.0
    one = summarize(recs, 0.05, 60.0, 10.0)
    assert one.dwell_steps == 1 and one.dwell_success_rate == one.success_rate == 1.0


def test_summarize_peaks_against_the_real_arms_limits():
    from iiwa_rl_sim.config import IIWA14_R820_TORQUE_LIMITS as T, IIWA14_R820_VELOCITY_LIMITS as V

    a, b = _record([0.3] * 10), _record([0.3] * 10)
    a.qd[4] = np.array(V) * 0.5
    a.qd[5, 3] = -1.31 * 1.2  # joint 4 at 1.2x its R820 limit, backwards
    b.qd[2, 6] = 2.0
    a.tau, b.tau = np.zeros((10, 7)), np.zeros((10, 7))
    b.tau[3] = -np.array(T) * 0.25
    b.tau[7, 5] = 30.0
    a.limited, a.physics_steps, b.limited, b.physics_steps = 14, 40, 0, 40
    res = summarize([a, b], 0.05, 60.0, np.array(V))
    want = np.array(V) * 0.5
    want[3], want[6] = 1.31 * 1.2, 2.0
    np.testing.assert_allclose(res.peak_joint_speed, want, atol=1e-4)
    assert res.speed_limit_ratio == pytest.approx(1.2)
    want_tau = np.array(T) * 0.25
    want_tau[5] = 30.0
    np.testing.assert_allclose(res.peak_joint_torque, want_tau, atol=1e-3)
    assert res.torque_limit_ratio == pytest.approx(0.75)  # joint 6: 30 of 40 N·m
    assert res.limiter_share == pytest.approx(14 / (7 * 80)) and res.safety_stops == 0
    # per-joint caps: joint 4 past its own cap counts (1 of a's 70 joint-steps), joint 7 at
    # 2.0 of its 2.36 rad/s does not (one 2.0 rad/s cap for all: the reverse)
    assert res.frac_at_velocity_cap == pytest.approx(np.mean([1 / 70, 0.0]))
    assert summarize([a, b], 0.05, 60.0, 2.0).frac_at_velocity_cap == pytest.approx(np.mean([0.0, 1 / 70]))
    # a safety stop fails the episode, whatever the distances said
    a.distances[2] = b.distances[2] = 0.01  # both touch the goal
    b.safety_stop = "joint_speed of lbr_iiwa_joint_7: +2.700 rad/s beyond 2.596 rad/s"
    stopped = summarize([a, b], 0.05, 60.0, np.array(V))
    assert stopped.successes == [True, False] and stopped.success_rate == 0.5
    assert stopped.safety_stops == 1 and stopped.safety_stop_reasons == [b.safety_stop]


def test_evaluate_reports_safety_stops_and_the_limiter_under_the_deploy_settings():
    """Real PyBullet: a bang-bang policy on the deploy profile's limits with ros2_control's
    per-joint effort limiter (R820 limits as torque, the safety monitor on) is stopped by the
    monitor — the episode ends there, a failure, the reason names the joint — and the
    limiter's share is counted; with the monitor off the same policy runs on, far past the
    real limits (nothing clamps a speed); the deploy profile's own controller (the coupled,
    model-based limiter and damping) holds the same commands inside them, limiter bound."""
    from iiwa_rl_policy.training.config import TrainConfig, profile_path
    from iiwa_rl_policy.training.evaluation import evaluate
    from iiwa_rl_sim.env import IiwaReachEnv

    cfg = TrainConfig.load(profile_path("deploy"))
    k = {"n": 0}

    def bang(obs):
        k["n"] += 1
        return np.full(7, 1.0 if (k["n"] // 20) % 2 == 0 else -1.0)

    def run(sim_cfg):
        env = IiwaReachEnv(sim_config=sim_cfg, task_config=cfg.task_config(), stage=3)
        try:
            return evaluate(env, bang, episodes=2, seed=3)
        finally:
            env.close()

    per_joint = cfg.sim_config().replace(model_limiter_horizon=0.0, damping_rate=0.0)
    honest = run(per_joint)
    assert honest.safety_stops == 2 and honest.success_rate == 0.0
    assert all("lbr_iiwa_joint_" in r or "end effector" in r for r in honest.safety_stop_reasons)
    assert honest.mean_length < cfg.task_config().max_episode_steps  # stopped early
    assert 0.0 < honest.limiter_share <= 1.0
    unmonitored = run(per_joint.replace(safety_monitor=False))
    assert unmonitored.safety_stops == 0 and unmonitored.speed_limit_ratio > 1.5
    coupled = run(cfg.sim_config())
    assert coupled.safety_stops == 0 and coupled.speed_limit_ratio <= 1.0 and coupled.limiter_share > 0.3, coupled
