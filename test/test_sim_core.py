"""The pure logic behind the nodes: command safety, pacing, lock-step protocol, episodes."""

import math

import numpy as np
import pytest

from iiwa_rl_curriculum.episodes import EpisodeManager, EpisodeResult
from iiwa_rl_curriculum.scheduler import CurriculumScheduler
from iiwa_rl_sim.config import ConfigError, SimConfig, TaskConfig
from iiwa_rl_sim.env import IiwaReachEnv
from iiwa_rl_sim.observation import ObservationBuilder
from iiwa_rl_sim.command_gate import CommandError, CommandGate, LogThrottle, validate_command
from iiwa_rl_sim.lockstep import LockstepSim
from iiwa_rl_sim.lockstep_wire import (
    STATE_SIZE,
    STATUS_REJECTED,
    STATUS_RESET,
    STATUS_STEPPED,
    LockstepState,
    ResetRequest,
    parse_reset_request,
    split_stamp,
)
from iiwa_rl_sim.pacing import RealTimePacer
from iiwa_rl_sim.sim_params import params_from_sim_config, sim_config_from_params
from iiwa_rl_sim.simulator import IiwaSimulator
from iiwa_rl_sim.task import ReachTask


@pytest.mark.parametrize("cfg", [SimConfig(), SimConfig.paper(), SimConfig(joint_limit_force=50.0, mass_scale_per_link=True),
                                 SimConfig(gravity_compensation=True)])
def test_sim_params_round_trip(cfg):
    assert sim_config_from_params(params_from_sim_config(cfg)) == cfg


@pytest.mark.parametrize("bad", [dict(joint_damping=-1.0), dict(home_pose=[0.0] * 6), dict(policy_hz=70.0)])
def test_bad_sim_params_rejected_with_name(bad):
    params = params_from_sim_config(SimConfig())
    params.update(bad)
    with pytest.raises(ConfigError, match=list(bad)[0]):
        sim_config_from_params(params)


def test_validate_command_flags_and_rejects():
    # the command passes unchanged (the actuator clips it, once); over the limit is flagged
    tau, over = validate_command([1e6, -1e6, 5, 0, 0, 0, 0], 300.0)
    assert over and tau.tolist() == [1e6, -1e6, 5.0, 0.0, 0.0, 0.0, 0.0]
    assert validate_command([1.0] * 7, 300.0)[1] is False
    for bad in ([0.0] * 6, [0.0] * 8, [math.nan] + [0.0] * 6, [math.inf] * 7, []):
        with pytest.raises(CommandError):
            validate_command(bad, 300.0)


def test_command_gate_keeps_previous_on_reject_and_zeroes_when_stale():
    gate = CommandGate(300.0, timeout=0.05)
    assert gate.is_stale(0.0) and not gate.torque(0.0).any()  # nothing yet: zero torque
    gate.submit([10.0] * 7, now=1.0)
    assert gate.torque(1.01).tolist() == [10.0] * 7
    with pytest.raises(CommandError):
        gate.submit([math.nan] * 7, now=1.02)
    assert gate.torque(1.03).tolist() == [10.0] * 7  # previous command kept (and still ageing)
    assert gate.torque(1.049).tolist() == [10.0] * 7  # within the timeout: still valid
    assert not gate.torque(1.0501).any()  # older than command_timeout: zero torque
    assert gate.accepted == 1 and gate.rejected == 1
    with pytest.raises(ValueError):
        gate.timeout = 0.0


def test_command_gate_and_lockstep_clip_each_joint_to_its_own_limit():
    """Per-joint torque limits (SimConfig.torque_limit) at the sim node's two command paths:
    the free-run gate and the lock-step server."""
    from iiwa_rl_sim.config import IIWA14_R820_TORQUE_LIMITS as T
    from iiwa_rl_sim.simulator import IiwaSimulator
    from iiwa_rl_sim.lockstep import LockstepSim
    from iiwa_rl_sim.task import ReachTask

    cfg = SimConfig(max_torque=320.0, joint_torque_limits=T, randomize=False)
    gate = CommandGate(cfg.torque_limit, timeout=0.05)
    assert gate.submit([1000.0] * 7, now=1.0) is True  # over the limit (the actuator clips it)
    assert gate.torque(1.01).tolist() == [1000.0] * 7
    assert gate.submit([-39.0] * 7, now=1.02) is False  # within every joint's limit (40 N·m on 6-7)
    assert gate.torque(1.03).tolist() == [-39.0] * 7
    with IiwaSimulator(cfg) as sim:
        server = LockstepSim(sim, ReachTask(TaskConfig()))
        server.reset()
        samples = []
        server.step([-1000.0] * 7, on_substep=lambda: samples.append(sim.applied_torque.copy()))
        assert len(samples) == cfg.substeps and all(s.tolist() == [-x for x in T] for s in samples)


def test_log_throttle_counts_what_it_holds_back():
    t = LogThrottle(1.0)
    assert t.due(10.0) == 0
    assert [t.due(10.0 + i * 0.1) for i in range(1, 10)] == [None] * 9
    assert t.due(11.0) == 9 and t.due(11.5) is None and t.due(12.2) == 1
    with pytest.raises(ValueError):
        LogThrottle(-1.0)


def test_pacer_catches_up_and_caps():
    p = RealTimePacer(240.0, start=0.0, max_catch_up=8)
    assert p.due(0.001) == 0
    assert p.due(1 / 240 + 1e-6) == 1
    assert p.due(1 / 240 + 2e-6) == 0
    assert p.due(5 / 240 + 1e-6) == 4  # a late tick does the missed steps
    assert p.due(1.0) == 8 and p.dropped == 240 - 5 - 8
    assert p.take_dropped() == 240 - 5 - 8 and p.take_dropped() == 0  # handed out once
    assert p.due(1.0 + 20 / 240 + 1e-6) == 8 and p.take_dropped() == 12 and p.dropped == 240 - 5 - 8 + 12
    p.restart(2.0)
    assert p.dropped == 0 and p.take_dropped() == 0
    # over a long run the count is exact
    p = RealTimePacer(240.0, start=0.0)
    total = sum(p.due(t) for t in np.arange(0.0, 5.0, 0.0037))
    assert total == math.floor(np.arange(0.0, 5.0, 0.0037)[-1] * 240 + 1e-9)


def test_reset_request_round_trip_and_errors():
    assert parse_reset_request([]) == ResetRequest()
    assert parse_reset_request([7.0]).seed == 7
    r = parse_reset_request(ResetRequest(3, 2, np.array([0.6, 0.1, 0.3])).encode())
    assert r.seed == 3 and r.stage == 2 and r.goal.tolist() == [0.6, 0.1, 0.3]
    r = parse_reset_request(ResetRequest(None, None, None).encode())
    assert r.seed is None and r.stage is None and r.goal is None
    for bad in ([1.5], [-2.0], [math.nan], [0.0, 0.5], [0.0, 1.0, 0.1], [0.0, 1.0, math.nan, 0.0, 0.0]):
        with pytest.raises(ValueError):
            parse_reset_request(bad)


@pytest.mark.parametrize("gravity_compensation", [False, True])
def test_lockstep_sim_matches_env_bit_for_bit(gravity_compensation):
    """The lock-step core, run in-process, reproduces IiwaReachEnv exactly (DR on)."""
    task = TaskConfig(max_episode_steps=50)
    env = IiwaReachEnv(SimConfig(gravity_compensation=gravity_compensation), task_config=task, stage=3)
    sim = IiwaSimulator(env.sim_config)
    core = LockstepSim(sim, ReachTask(task))
    builder = ObservationBuilder(task.velocity_scale)
    rng = np.random.default_rng(1)
    try:
        for episode, seed in enumerate([11, None, None, 12, None]):
            obs, info = env.reset(seed=seed)
            state = LockstepState.decode(core.reset(ResetRequest(seed, 3)))
            assert state.status == STATUS_RESET and state.episode == episode + 1
            np.testing.assert_array_equal(state.goal, env.goal)
            np.testing.assert_array_equal(state.mass_scale, info["mass_scale"])
            for _ in range(50):
                a = rng.uniform(-1, 1, 7)
                obs, *_ = env.step(a)
                state = LockstepState.decode(core.step(np.minimum(np.maximum(a, -1), 1) * 300.0))
                mine = builder.build(state.position, state.velocity, state.ee_position, state.goal)
                for k in obs:
                    np.testing.assert_array_equal(obs[k], mine[k])
        assert state.status == STATUS_STEPPED and state.step == 250 and state.episode_step == 50
        n = sim.physics_steps
        assert LockstepSim.step(core, [np.nan] * 7)[0] == STATUS_REJECTED and sim.physics_steps == n
        assert core.state(0.0).shape == (STATE_SIZE,)
    finally:
        env.close(), sim.close()


def test_split_stamp():
    assert split_stamp(1.5) == (1, 500_000_000)
    assert split_stamp(1000 / 240) == (4, 166_666_667)


def _manager(**kw):
    task = TaskConfig()
    return EpisodeManager(task, CurriculumScheduler(window=kw.pop("window", 100)), np.array([0.6, 0.0, 0.42]), seed=0, **kw)


def test_episode_manager_judges_success_and_timeout():
    m = _manager()
    g = m.goal.copy()
    assert m.observe(10.0, g) is None  # first sample starts the episode
    assert m.observe(10.0 + 0.5 / 60, g) is None  # less than one policy step: not judged
    r = m.observe(10.0 + 1 / 60, g + [0.049, 0, 0])
    assert r.success and r.episode == 1 and r.stage == 1 and r.duration == pytest.approx(1 / 60)
    m.new_goal()
    far = m.goal + [1.0, 0, 0]
    assert m.observe(20.0, far) is None
    assert m.observe(20.0 + 8.3, far) is None
    r = m.observe(20.0 + 500 / 60, far)
    assert not r.success and r.episode == 2 and r.duration == pytest.approx(500 / 60)
    assert EpisodeResult.from_vector(r.to_vector()) == r


def test_episode_manager_keeps_bounded_results():
    """A node runs for hours: the manager keeps only the last results (it kept all, ~300 B each)."""
    task = TaskConfig()
    m = EpisodeManager(task, CurriculumScheduler(task.num_stages, 100, 0.8), np.zeros(3), seed=0)
    for i in range(EpisodeManager.RESULTS_KEPT + 50):
        m.finish(i % 2 == 0)
    assert len(m.results) == EpisodeManager.RESULTS_KEPT and m.results[-1].episode == EpisodeManager.RESULTS_KEPT + 50


def test_episode_manager_goals_follow_stage_and_advance_refused_at_last():
    m = _manager(window=3)
    for _ in range(3):
        r = m.finish(True)
    assert r.advanced and m.stage == 2
    lo, hi = ReachTask(TaskConfig()).bounds(2)
    for _ in range(50):
        g = m.new_goal()
        assert np.all(g >= lo) and np.all(g <= hi)
    assert "stage 2 to stage 3" in m.advance()
    from iiwa_rl_curriculum.scheduler import CurriculumError

    with pytest.raises(CurriculumError, match="last stage"):
        m.advance()
    assert "to stage 1" in m.reset() and m.stage == 1


def test_episode_manager_hold_runs_on_after_the_reach_and_reports_the_share_inside():
    m = _manager(hold_time=0.5)
    g = m.goal.copy()
    dt = 1 / 60
    assert m.observe(0.0, g) is None
    assert m.observe(dt, g) is None  # reached at 1/60 s: the hold starts, the episode goes on
    t, r = dt, None
    for k in range(1, 31):  # 30 samples of hold: 10 of them outside the ball
        t = dt + k * dt
        r = m.observe(t, g + ([0.2, 0, 0] if k % 3 == 0 else [0, 0, 0]))
        if r is not None:
            break
    assert r is not None and r.success and k == 30
    assert r.duration == pytest.approx(dt) and r.hold_fraction == pytest.approx(20 / 30)
    assert EpisodeResult.from_vector(r.to_vector()).hold_fraction == pytest.approx(20 / 30)
    # a failure has no hold; a result without the field (an older node) still decodes
    m.new_goal()
    far = m.goal + [1.0, 0, 0]
    m.observe(50.0, far)
    f = m.observe(50.0 + 500 / 60, far)
    assert not f.success and f.hold_fraction != f.hold_fraction
    assert EpisodeResult.from_vector(f.to_vector()[:-1]).episode == f.episode
    with pytest.raises(ValueError, match="hold_time"):
        _manager(hold_time=-1.0)
