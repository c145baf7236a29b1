import numpy as np
import pybullet as p
import pytest

from iiwa_rl_sim.config import ConfigError, SimConfig
from iiwa_rl_sim.simulator import IiwaSimulator


def _max_speed_at_zero_torque(cfg: SimConfig, steps: int = 480) -> np.ndarray:
    """Per-joint peak |q̇| over ``steps`` physics steps at zero torque, from home."""
    with IiwaSimulator(cfg) as sim:
        peak = np.zeros(7)
        for _ in range(steps):
            sim.substep(np.zeros(7))
            peak = np.maximum(peak, np.abs(sim.joint_state()[1]))
    return peak


def test_joint7_damping_instability_gone_and_reproducible():
    # The URDF's damping 0.5 (with PyBullet's 100 rad/s cap) drives joint 7 to the cap
    # at zero torque: the explicit-integration instability of docs/FIDELITY.md ...
    bad = _max_speed_at_zero_torque(SimConfig(joint_damping=0.5, max_joint_velocity=100.0))
    assert bad[6] > 99.0
    # ... and our settings remove it: joint 7 stays far below the cap while the arm falls.
    good = _max_speed_at_zero_torque(SimConfig())
    assert good[6] < 0.9 * SimConfig().max_joint_velocity


def test_joint_damping_really_reaches_pybullet():
    # PyBullet ignores jointDamping when it shares a changeDynamics call with
    # maxJointVelocity: a damped and an undamped arm must move differently.
    a = _max_speed_at_zero_torque(SimConfig(joint_damping=0.0, max_joint_velocity=100.0), 120)
    b = _max_speed_at_zero_torque(SimConfig(joint_damping=0.25, max_joint_velocity=100.0), 120)
    assert not np.allclose(a, b)


def test_velocity_motors_disabled():
    # With the URDF's default velocity motors the arm would hold its pose; disabled,
    # it falls under gravity at zero torque.
    with IiwaSimulator() as sim:
        q0 = sim.joint_state()[0]
        for _ in range(60):
            sim.substep(np.zeros(7))
        assert np.abs(sim.joint_state()[0] - q0).max() > 0.05


def test_torques_are_clipped_and_held_for_every_substep():
    with IiwaSimulator() as sim:
        sim.step(np.full(7, 1e6))
        np.testing.assert_array_equal(sim.applied_torque, np.full(7, 300.0))
        sim.step(np.array([-1e9, 5, 0, 0, 0, 0, 0]))
        assert sim.applied_torque[0] == -300.0 and sim.applied_torque[1] == 5.0
        n = sim.physics_steps
        sim.step(np.zeros(7))
        assert sim.physics_steps == n + 4
        for bad in (np.full(7, np.nan), np.zeros(6)):
            with pytest.raises(ValueError):
                sim.step(bad)
        assert sim.physics_steps == n + 4  # a rejected command never reached the physics


def test_clipped_torque_equals_torque_at_limit():
    """A 1e6 N·m command moves the arm exactly as 300 N·m does."""
    out = []
    for tau in (1e6, 300.0):
        with IiwaSimulator() as sim:
            for _ in range(10):
                sim.step(np.full(7, tau))
            out.append(sim.joint_state()[0])
    np.testing.assert_array_equal(out[0], out[1])


def test_speed_cap_holds():
    with IiwaSimulator() as sim:
        peak = 0.0
        for _ in range(120):
            sim.step(np.full(7, 300.0))
            peak = max(peak, np.abs(sim.joint_state()[1]).max())
        assert peak <= SimConfig().max_joint_velocity + 1e-6


def test_per_joint_limits_reach_the_ros_parameters():
    from iiwa_rl_sim.config import IIWA14_R820_TORQUE_LIMITS as T, IIWA14_R820_VELOCITY_LIMITS as V
    from iiwa_rl_sim.sim_params import params_from_sim_config, sim_config_from_params

    cfg = SimConfig(joint_velocity_limits=V, joint_torque_limits=T)
    params = params_from_sim_config(cfg)
    assert params["joint_torque_limits"] == list(T)
    assert sim_config_from_params(params) == cfg
    none = params_from_sim_config(SimConfig())
    assert none["joint_velocity_limits"] == [0.0] * 7  # "none": the scalar cap on every joint
    assert sim_config_from_params(none) == SimConfig()
    with pytest.raises(ConfigError, match="joint_torque_limits must be 7 finite values > 0"):
        sim_config_from_params({**none, "joint_torque_limits": [0.0] * 6 + [40.0]})


def test_ee_speed_term_acts_through_the_jacobian_and_reaches_ros():
    """``ee_speed_limit`` with the effort limiter: above the limit a Cartesian damping force
    acts through Jᵀ (a torque, the state untouched): under a full command the EE's peak speed
    is lower with it than without it (``ee_speed_gain`` 0). The Jacobian it uses is PyBullet's
    own EE velocity at any state and mass; the ROS parameter carries the limit (0 = none)."""
    from iiwa_rl_sim.config import IIWA14_R820_TORQUE_LIMITS as T, IIWA14_R820_VELOCITY_LIMITS as V
    from iiwa_rl_sim.sim_params import params_from_sim_config, sim_config_from_params

    base = dict(randomize=False, gravity_compensation=True, max_torque=320.0, joint_velocity_limits=V,
                joint_torque_limits=T, effort_limiter=True, ee_speed_limit=0.4)

    def peak(gain):
        with IiwaSimulator(SimConfig(**base, ee_speed_gain=gain)) as sim:
            top = 0.0
            for _ in range(45):
                sim.step(np.array(T) * 0.3)
                top = max(top, float(np.linalg.norm(sim.ee_velocity())))
            return top

    assert peak(200.0) < 0.9 * peak(0.0)
    with IiwaSimulator(SimConfig(randomize=True, mass_scale_range=(0.5, 1.5), mass_scale_per_link=True)) as sim:
        rng = np.random.default_rng(3)
        for _ in range(5):
            q, qd = rng.uniform(-2.0, 2.0, 7), rng.uniform(-1.5, 1.5, 7)
            sim.reset(rng, q=q, qd=qd)
            np.testing.assert_allclose(sim.ee_jacobian(q) @ qd, sim.ee_velocity(), rtol=1e-6, atol=1e-7)
    params = params_from_sim_config(SimConfig(ee_speed_limit=0.5))
    assert params["ee_speed_limit"] == 0.5 and sim_config_from_params(params).ee_speed_limit == 0.5
    assert params_from_sim_config(SimConfig())["ee_speed_limit"] == 0.0
    assert sim_config_from_params(params_from_sim_config(SimConfig())).ee_speed_limit is None
    with pytest.raises(ValueError, match="ee_speed_limit must be a finite speed > 0"):
        SimConfig(ee_speed_limit=-1.0)


def test_domain_randomization_inside_ranges():
    cfg = SimConfig()
    rng = np.random.default_rng(0)
    with IiwaSimulator(cfg) as sim:
        scales, frictions = [], []
        for _ in range(200):
            d = sim.reset(rng)
            scales.append(d.mass_scale[0])
            frictions.append(d.lateral_friction)
            info = p.getDynamicsInfo(sim.robot_id, 3, physicsClientId=sim.client_id)
            assert info[0] == pytest.approx(sim.nominal_masses[3] * d.mass_scale[3])
            assert info[1] == pytest.approx(d.lateral_friction)
            assert np.all(d.mass_scale == d.mass_scale[0])  # one factor for the arm (paper)
        assert 0.9 <= min(scales) and max(scales) <= 1.1 and max(scales) - min(scales) > 0.15
        assert 0.5 <= min(frictions) and max(frictions) <= 1.2 and max(frictions) - min(frictions) > 0.5
        d = sim.reset(None)  # no rng: nominal dynamics
        np.testing.assert_array_equal(d.mass_scale, np.ones(7))
        assert p.getDynamicsInfo(sim.robot_id, 3, physicsClientId=sim.client_id)[0] == pytest.approx(2.7)


def test_reset_restores_home_at_rest():
    with IiwaSimulator() as sim:
        for _ in range(20):
            sim.step(np.full(7, 100.0))
        sim.reset()
        q, qd = sim.joint_state()
        np.testing.assert_allclose(q, sim.home_pose, atol=1e-12)
        np.testing.assert_allclose(qd, 0.0, atol=1e-12)


def test_each_simulator_has_its_own_client():
    a, b = IiwaSimulator(), IiwaSimulator()
    try:
        assert a.client_id != b.client_id
        a.step(np.full(7, 300.0))
        np.testing.assert_allclose(b.joint_state()[0], b.home_pose, atol=1e-12)
    finally:
        a.close(), b.close()


@pytest.mark.parametrize(
    "kwargs",
    [dict(policy_hz=70.0), dict(max_torque=0.0), dict(joint_damping=-1.0), dict(home_pose=(0.0,) * 6),
     dict(mass_scale_range=(1.1, 0.9)), dict(max_joint_velocity=0.0),
     dict(joint_velocity_limits=(1.0,) * 6), dict(joint_torque_limits=(100.0,) * 6 + (0.0,)),
     dict(joint_velocity_limits=(1.0,) * 6 + (float("nan"),))],
)
def test_bad_sim_config_rejected(kwargs):
    with pytest.raises(ConfigError):
        SimConfig(**kwargs)


def test_substeps_from_rates():
    assert SimConfig().substeps == 4 and SimConfig(policy_hz=120.0).substeps == 2


def test_gravity_compensation_holds_the_nominal_arm_and_not_a_heavier_one():
    # With compensation a zero command holds the (nominal) arm still; the compensation
    # is the nominal model's, so a randomized mass leaves a small residual to correct.
    with IiwaSimulator(SimConfig(gravity_compensation=True, randomize=False)) as sim:
        e0 = sim.ee_position()
        for _ in range(60):  # 1 s
            sim.step(np.zeros(7))
        assert np.linalg.norm(sim.ee_position() - e0) < 1e-6
        q = sim.joint_state()[0]
        np.testing.assert_allclose(sim.applied_torque, sim.gravity_torque(q), atol=1e-6)
        assert abs(sim.gravity_torque(q)[1]) > 10.0  # the shoulder carries the arm
        sim.step(np.full(7, 1e6))  # command + compensation, clipped together
        assert np.all(np.abs(sim.applied_torque) <= 300.0) and sim.applied_torque.max() == 300.0
    with IiwaSimulator(SimConfig(gravity_compensation=False, randomize=False)) as sim:
        e0 = sim.ee_position()
        for _ in range(60):
            sim.step(np.zeros(7))
        assert np.linalg.norm(sim.ee_position() - e0) > 0.1  # falls without it
        # the nominal model answers on demand (forward kinematics uses it too); nothing applies it
        assert abs(sim.gravity_torque(sim.home_pose)[1]) > 10.0 and np.all(sim.applied_torque == 0.0)
    with IiwaSimulator(SimConfig(gravity_compensation=True, mass_scale_range=(1.1, 1.1))) as sim:
        sim.reset(np.random.default_rng(0))
        e0 = sim.ee_position()
        for _ in range(60):
            sim.step(np.zeros(7))
        assert 1e-3 < np.linalg.norm(sim.ee_position() - e0) < 1.0  # 10 % heavier sags


def test_pure_kinematics_match_pybullets_forward_kinematics():
    """``iiwa_rl_sim.kinematics`` (numpy, the URDF's chain as constants) gives every link's
    frame as PyBullet does at random poses, and the home EE as the simulator's own FK."""
    import pybullet as p

    from iiwa_rl_sim import kinematics

    rng = np.random.default_rng(7)
    with IiwaSimulator(SimConfig(randomize=False)) as sim:
        for _ in range(25):
            q = rng.uniform(-2.9, 2.9, 7)
            sim.reset(q=q)
            frames = kinematics.link_frames(q)
            for link in range(7):
                s = p.getLinkState(sim.robot_id, link, computeForwardKinematics=True, physicsClientId=sim._cid)
                assert np.allclose(frames[link + 1, :3, 3], s[4], atol=1e-6)
                quat = kinematics.quaternion_xyzw(frames[link + 1, :3, :3])
                assert min(np.abs(quat - s[5]).max(), np.abs(quat + s[5]).max()) < 1e-6
            assert np.allclose(kinematics.ee_position(q), sim.ee_position(), atol=1e-6)
        assert np.allclose(kinematics.home_ee_position(sim.home_pose), sim.forward_kinematics(sim.home_pose), atol=1e-6)
    with pytest.raises(ValueError, match="7 joint angles"):
        kinematics.link_frames(np.zeros(6))
