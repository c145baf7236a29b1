"""Each perturbation setting reaches the physics or the observation (robustness suite,
domain randomization): measured on the joint accelerations a fixed torque produces."""

import numpy as np
import pytest

from iiwa_rl_sim.config import ConfigError, SimConfig, TaskConfig
from iiwa_rl_sim.env import IiwaReachEnv
from iiwa_rl_sim.simulator import IiwaSimulator

#: zero gravity, no damping, no randomization: from rest, Δq̇ = M(q)⁻¹ τ dt exactly
QUIET = dict(gravity=0.0, joint_damping=0.0, randomize=False, load_floor=False)
TAU = np.array([2.0, -3.0, 1.5, 2.0, -0.5, 0.3, 0.2])  # N·m, small: no speed cap in one step


def _velocity_after(cfg: SimConfig, substeps: int = 1, setup=None) -> np.ndarray:
    with IiwaSimulator(cfg) as sim:
        sim.reset()
        if setup is not None:
            setup(sim)
        if substeps == 1:
            sim.substep(TAU)
        else:
            sim.step(TAU)
        return sim.joint_state()[1]


def test_mass_scale_changes_accelerations_by_its_inverse():
    nominal = _velocity_after(SimConfig(**QUIET))
    light = _velocity_after(SimConfig(**QUIET), setup=lambda s: s.set_dynamics(0.5, 0.5))
    heavy = _velocity_after(SimConfig(**QUIET), setup=lambda s: s.set_dynamics(1.5, 0.5))
    big = np.abs(nominal) > 1e-4
    np.testing.assert_allclose(light[big] / nominal[big], 2.0, rtol=0.02)
    np.testing.assert_allclose(heavy[big] / nominal[big], 1 / 1.5, rtol=0.02)


def test_mass_range_reaches_the_env_draw():
    env = IiwaReachEnv(SimConfig(mass_scale_range=(0.5, 0.5)))
    try:
        _, info = env.reset(seed=0)
        np.testing.assert_array_equal(info["mass_scale"], 0.5)
    finally:
        env.close()
    env = IiwaReachEnv(SimConfig(mass_scale_range=(0.85, 1.15), mass_scale_per_link=True))
    try:
        _, info = env.reset(seed=0)
        assert len(set(info["mass_scale"].round(6))) == 7 and np.all((0.85 <= info["mass_scale"]) & (info["mass_scale"] <= 1.15))
    finally:
        env.close()


def test_actuator_gain_scales_the_applied_torque():
    nominal = _velocity_after(SimConfig(**QUIET))
    gained = _velocity_after(SimConfig(**QUIET, actuator_gain_range=(1.2, 1.2)))
    big = np.abs(nominal) > 1e-4
    np.testing.assert_allclose(gained[big] / nominal[big], 1.2, rtol=1e-3)
    with IiwaSimulator(SimConfig(**QUIET, actuator_gain_range=(0.8, 0.8))) as sim:
        sim.reset()
        sim.substep(TAU)
        np.testing.assert_allclose(sim.applied_torque, 0.8 * TAU)
    # a range draws one gain per joint at each reset (with an rng)
    with IiwaSimulator(SimConfig(actuator_gain_range=(0.8, 1.2))) as sim:
        d = sim.reset(np.random.default_rng(0))
        assert len(set(d.actuator_gain.round(6))) == 7 and np.all((0.8 <= d.actuator_gain) & (d.actuator_gain <= 1.2))


def test_damping_scale_changes_the_viscous_torque():
    """One joint at a time at q̇ = 1 rad/s: its Δq̇ over one physics step, minus the
    undamped one, is the damping's share — proportional to joint_damping × scale."""
    def dv(joint, damping, scale):
        cfg = SimConfig(**{**QUIET, "joint_damping": damping}, damping_scale_range=(scale, scale))
        with IiwaSimulator(cfg) as sim:
            qd = np.zeros(7)
            qd[joint] = 1.0
            sim.reset(np.random.default_rng(0), qd=qd)
            np.testing.assert_array_equal(sim.dynamics.damping_scale, scale)
            sim.substep(np.zeros(7))
            return sim.joint_state()[1][joint]
    for joint in range(4):
        free = dv(joint, 0.0, 1.0)
        low, one, high = (free - dv(joint, 0.2, s) for s in (0.3, 1.0, 1.5))
        assert 0 < low < one < high, (joint, low, one, high)
        np.testing.assert_allclose([one / low, high / low], [1.0 / 0.3, 1.5 / 0.3], rtol=0.05)


def test_damping_scale_survives_the_envs_seeded_rebuild():
    """A seeded reset rebuilds the world (nominal damping); the scale must be applied again
    (it was not: the robustness rows for damping ×0.3 / ×1.5 equalled the nominal one)."""
    def coast(scale):
        env = IiwaReachEnv(SimConfig(**{**QUIET, "joint_damping": 0.5}, damping_scale_range=(scale, scale)))
        try:
            env.reset(seed=0)
            env.sim.reset(q=env.sim.home_pose, qd=np.full(7, 1.0))
            env.sim.substep(np.zeros(7))
            return env.sim.joint_state()[1][:4]
        finally:
            env.close()
    free, low, high = coast(0.0), coast(0.3), coast(1.5)
    np.testing.assert_allclose((free - high) / (free - low), 1.5 / 0.3, rtol=0.05)


def test_latency_holds_the_previous_command_for_part_of_the_step():
    """Latency 1.5 physics steps: substeps see 0, ½, 1, 1 of the new command (previous 0),
    so one policy step's impulse is 2.5/4 of the undelayed one."""
    dt = SimConfig().dt
    plain = _velocity_after(SimConfig(**QUIET), substeps=4)
    late = _velocity_after(SimConfig(**QUIET, latency_range=(1.5 * dt, 1.5 * dt)), substeps=4)
    big = np.abs(plain) > 1e-3
    np.testing.assert_allclose(late[big] / plain[big], 2.5 / 4, rtol=0.02)
    # drawn per policy step from the reset's generator
    cfg = SimConfig(latency_range=(0.0, 0.003))
    env = IiwaReachEnv(cfg)
    try:
        env.reset(seed=1)
        state = env.np_random.bit_generator.state
        env.step(np.zeros(7))
        assert env.np_random.bit_generator.state != state
    finally:
        env.close()


def test_observation_noise_reaches_the_observation_only():
    task = TaskConfig(obs_noise_std=(0.01, 0.05))
    env = IiwaReachEnv(task_config=task)
    try:
        env.reset(seed=3)
        dq, dqd, dee = [], [], []
        for _ in range(200):
            obs, *_ = env.step(np.zeros(7))
            q, qd = env.sim.joint_state()
            dq.append(obs["observation"][:7] - q)
            dqd.append(obs["observation"][7:14] / task.velocity_scale - qd)
            dee.append(obs["achieved_goal"] - env.sim.ee_position().astype(np.float32))
        assert abs(np.std(dq) - 0.01) < 0.0015 and abs(np.std(dqd) - 0.05) < 0.0075
        assert np.abs(dee).max() == 0.0  # the EE (reward, success) stays exact
    finally:
        env.close()


def test_action_delay_applies_the_action_one_step_later():
    env = IiwaReachEnv(SimConfig(randomize=False), TaskConfig(action_delay_range=(1, 1)))
    try:
        env.reset(seed=0)
        a1, a2 = np.full(7, 0.1), np.full(7, -0.2)
        env.step(a1)
        np.testing.assert_array_equal(env.sim.applied_torque, 0.0)  # nothing yet
        env.step(a2)
        np.testing.assert_allclose(env.sim.applied_torque, 300.0 * a1)
        env.reset()
        env.step(a2)
        np.testing.assert_array_equal(env.sim.applied_torque, 0.0)  # a new episode starts empty
    finally:
        env.close()


def test_defaults_draw_nothing_new():
    """The new ranges at their defaults leave the random stream (and so every old run) as it was."""
    env = IiwaReachEnv()
    try:
        env.reset(seed=5)
        for _ in range(5):
            env.step(np.full(7, 0.3))
        obs, _ = env.reset()
    finally:
        env.close()
    expected = np.array(obs["desired_goal"])
    env = IiwaReachEnv(SimConfig(damping_scale_range=(1.0, 1.0), latency_range=(0.0, 0.0)))
    try:
        env.reset(seed=5)
        for _ in range(5):
            env.step(np.full(7, 0.3))
        obs, _ = env.reset()
        np.testing.assert_array_equal(obs["desired_goal"], expected)
    finally:
        env.close()


@pytest.mark.parametrize("kw", [dict(latency_range=(0.003, 0.001)), dict(actuator_gain_range=(0.0, 1.0)),
                                dict(damping_scale_range=(float("nan"), 1.0))])
def test_bad_ranges_are_refused(kw):
    with pytest.raises(ConfigError):
        SimConfig(**kw)


def test_the_sim_nodes_parameters_carry_every_physics_and_robot_setting():
    """Every SimConfig field is a sim node parameter, and the robot's TaskConfig fields (the
    action delay, the encoder noise) too: the lock-step node a RosReachEnv starts gets the
    deploy profile whole (nothing is refused or silently dropped)."""
    import dataclasses

    from iiwa_rl_policy.training.config import TrainConfig, profile_path
    from iiwa_rl_policy.training.ros_node_params import UNTRANSPORTED, yaml_params
    from iiwa_rl_sim.config import ROBOT_TASK_FIELDS, task_config_from_params
    from iiwa_rl_sim.sim_params import SIM_NODE_PARAMS, SIM_PARAM_FIELDS, sim_config_from_params

    assert set(SIM_PARAM_FIELDS) == {f.name for f in dataclasses.fields(SimConfig)} and UNTRANSPORTED == ()
    assert set(ROBOT_TASK_FIELDS) <= {p.name for p in SIM_NODE_PARAMS}
    cfg = TrainConfig.load(profile_path("deploy"))
    params = yaml_params(cfg.sim_config(), cfg.task_config())
    assert sim_config_from_params(params) == cfg.sim_config()
    robot = task_config_from_params({n: params[n] for n in ROBOT_TASK_FIELDS})
    assert [getattr(robot, n) for n in ROBOT_TASK_FIELDS] == [getattr(cfg.task_config(), n) for n in ROBOT_TASK_FIELDS]
