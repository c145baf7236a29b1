"""The actuation chain, the effort limiter, the safety monitor and the physics they leave
alone: real PyBullet throughout (iiwa_rl_sim.actuation, iiwa_rl_sim.simulator)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np
import pybullet as p
import pybullet_data
import pytest

from iiwa_rl_policy.training.config import TrainConfig, profile_path
from iiwa_rl_sim.actuation import Actuator, SafetyMonitor, effort_bounds, scale_action
from iiwa_rl_sim.config import (
    IIWA14_R820_TORQUE_LIMITS as T,
    IIWA14_R820_VELOCITY_LIMITS as V,
    ConfigError,
    SimConfig,
)
from iiwa_rl_sim.env import IiwaReachEnv
from iiwa_rl_sim.simulator import URDF_PATH, IiwaSimulator

PINNED = Path(__file__).parent / "data" / "pinned_trajectories.json"
PROFILES = ("default", "paper", "deploy", "fast", "smooth", "deploy+damping")
R820 = dict(max_torque=320.0, joint_velocity_limits=V, joint_torque_limits=T, gravity_compensation=True)


def profile(name: str) -> TrainConfig:
    """A shipped profile; ``deploy+damping``: the deploy profile with the controller's damping
    (per joint and through the mass matrix) and the speed margin on."""
    if name == "deploy+damping":
        cfg = TrainConfig.load(profile_path("deploy"))
        return dataclasses.replace(cfg, sim={**cfg.sim, "damping_rate": 20.0, "soft_velocity_factor": 0.8,
                                             "model_limiter_horizon": 0.0125,
                                             "controller_damping": [5.0, 8.0, 2.0, 2.0, 0.2, 0.1, 0.01]})
    return TrainConfig.load(profile_path(name))


# ---------------------------------------------------------------------- the formula
def test_effort_bounds_are_ros2_controls_soft_limits():
    """ros2_control's formula (docs/FIDELITY.md) by hand, on one joint: inside every limit the bounds leave room
    both ways; at the speed limit no effort drives it faster; past it the bound brakes
    (−k_v · excess); near the soft position limit the speed bound shrinks to k_p · room."""
    vmax, emax, lo, hi, kp, kv = np.array([1.0]), np.array([50.0]), np.array([-1.0]), np.array([1.0]), 10.0, np.array([20.0])
    bounds = lambda q, qd: [float(x[0]) for x in effort_bounds(np.array([q]), np.array([qd]), vmax, emax, lo, hi, kp, kv)]  # noqa: E731
    assert bounds(0.0, 0.0) == [-20.0, 20.0]  # v bounds ±1 (clamped), e = ∓k_v · 1
    assert bounds(0.0, 1.0) == [-40.0, 0.0]  # at +v_max: nothing more forward
    assert bounds(0.0, 1.5) == [-50.0, -10.0]  # past it: at least k_v · 0.5 of braking; -50 is e_max
    assert bounds(0.95, 0.0) == pytest.approx([-20.0, 10.0])  # v_hi = k_p · 0.05 = 0.5
    assert bounds(1.05, 0.0) == pytest.approx([-20.0, -10.0])  # past the soft limit: pushed back
    # the chain clamps a command into them, counts it, and a command inside passes exactly
    act = Actuator(SimConfig(**R820, effort_limiter=True), -np.full(7, 2.9), np.full(7, 2.9))
    act.command(np.full(7, 1000.0))
    tau = act.torque(np.zeros(7), np.array(V))  # every joint at its speed limit
    np.testing.assert_array_equal(tau, np.zeros(7)) and act.last_limited.all()
    act.command(np.full(7, 0.01))
    assert act.torque(np.zeros(7), np.zeros(7)).tolist() == [0.01] * 7 and not act.last_limited.any()


def test_scale_action_is_the_one_action_map():
    a = np.linspace(-1, 1, 7)
    np.testing.assert_array_equal(scale_action(a, 300.0), a * 300.0)
    np.testing.assert_array_equal(scale_action(np.ones(7), 300.0, np.full(7, 500.0)), np.full(7, 300.0))


def test_new_settings_are_validated_with_their_name():
    for bad in (dict(k_position=-1.0), dict(safety_tolerance=float("nan")), dict(k_velocity=[1.0] * 6),
                dict(soft_limit_margin=True)):
        with pytest.raises(ConfigError, match=list(bad)[0]):
            SimConfig(**bad)


# ---------------------------------------------------------------------- physics unchanged
def _pinned_trajectory(name: str) -> str:
    cfg = profile(name)
    env = IiwaReachEnv(cfg.sim_config(), cfg.task_config(), stage=3, terminate_on_success=False)
    rng = np.random.default_rng(20261222)
    h = hashlib.sha256()
    try:
        for ep in range(3):
            env.reset(seed=1000 + ep)
            for _ in range(200):
                obs, r, _, _, _ = env.step(rng.uniform(-1, 1, 7))
                q, qd = env.sim.joint_state()
                for arr in (q, qd, env.sim.ee_position(), env.sim.applied_torque, obs["observation"]):
                    h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
                h.update(np.float64(r).tobytes())
    finally:
        env.close()
    return h.hexdigest()


@pytest.mark.parametrize("name", ["default", "paper"])
def test_pinned_trajectories_of_the_study_profiles(name):
    """The default and paper profiles move bit for bit as at the revision the study's runs
    were trained at (test/data/pinned_trajectories.json says how it was recorded)."""
    assert _pinned_trajectory(name) == json.loads(PINNED.read_text())[name]["sha256"]


# ---------------------------------------------------------------------- no state writes
def test_no_code_path_writes_the_arms_state_outside_reset(monkeypatch):
    """Every write of the simulated arm's joint state (PyBullet's resetJointState on its body
    in its client) happens inside reset — over episodes of every profile, under random and
    bang-bang commands, through a safety stop, forward kinematics and the Jacobian."""
    writes, inside = [], {"reset": 0}
    real_reset_joint, real_reset = p.resetJointState, IiwaSimulator.reset

    def spy(body, joint, *args, physicsClientId=0, **kwargs):
        writes.append((body, physicsClientId, inside["reset"] > 0))
        return real_reset_joint(body, joint, *args, physicsClientId=physicsClientId, **kwargs)

    def reset(self, *args, **kwargs):
        inside["reset"] += 1
        try:
            return real_reset(self, *args, **kwargs)
        finally:
            inside["reset"] -= 1

    monkeypatch.setattr(p, "resetJointState", spy)
    monkeypatch.setattr(IiwaSimulator, "reset", reset)
    rng = np.random.default_rng(0)
    arms = []
    for name in PROFILES:
        cfg = profile(name)
        env = IiwaReachEnv(cfg.sim_config(), cfg.task_config(), stage=3, terminate_on_success=False)
        arms.append((env.sim.robot_id, env.sim.client_id))
        try:
            for ep, policy in enumerate((lambda t: rng.uniform(-1, 1, 7), lambda t: np.full(7, 1.0 if t % 40 < 20 else -1.0))):
                env.reset(seed=ep)
                for t in range(120):
                    _, _, terminated, _, _ = env.step(policy(t))
                    if terminated:
                        break
                env.sim.forward_kinematics(env.sim.home_pose)
                env.sim.ee_jacobian(env.sim.joint_state()[0])
        finally:
            env.close()
    on_arm = [w for w in writes if (w[0], w[1]) in arms]
    assert on_arm and all(w[2] for w in on_arm), [w for w in on_arm if not w[2]][:3]


def test_pybullets_speed_cap_never_binds_on_the_deploy_profile():
    """The deploy profile's limits are torque and a monitor: PyBullet's own solver cap
    (max_joint_velocity, 10 rad/s) is above anything they allow and is never hit under a
    bang-bang command: the controller holds it inside the limits (no stop), and with the
    whole arm at half its mass (which its model-based limiter cannot hold) the monitor stops
    the arm before the solver's cap is reached."""
    cfg = profile("deploy")
    light = cfg.sim_config().replace(mass_scale_range=(0.5, 0.5), mass_scale_per_link=False)
    for sim, stopped in ((cfg.sim_config(), False), (light, True)):
        env = IiwaReachEnv(sim, cfg.task_config(), stage=3, terminate_on_success=False)
        try:
            for ep in range(3):
                env.reset(seed=ep)
                for t in range(200):
                    _, _, terminated, _, _ = env.step(np.full(7, 1.0 if t % 30 < 15 else -1.0))
                    if terminated:
                        break
            assert env.sim.solver_cap_hits == 0 and (env.sim.safety_stops >= 1) == stopped, env.sim.safety_stops
        finally:
            env.close()


# ---------------------------------------------------------------------- physical consistency
def _reference_arm(sim: IiwaSimulator) -> tuple[int, int]:
    """A fresh client holding the arm with the simulated arm's masses and inertias, set
    before its first inverse-dynamics call (PyBullet builds its inverse-dynamics tree once
    per body, from the masses then: measured, a later changeDynamics is not seen)."""
    cid = p.connect(p.DIRECT)
    p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
    p.setGravity(0, 0, sim.config.gravity, physicsClientId=cid)
    rid = p.loadURDF(URDF_PATH, useFixedBase=True, physicsClientId=cid)
    for j in range(7):
        d = p.getDynamicsInfo(sim.robot_id, j, physicsClientId=sim.client_id)
        p.changeDynamics(rid, j, mass=d[0], localInertiaDiagonal=d[2], physicsClientId=cid)
    return cid, rid


def _residuals(sim_cfg: SimConfig, rng: np.random.Generator, trials: int, impulse: float = 1.0):
    """Per trial: max |τ_ID(q, q̇, q̈ measured) − (τ applied − damping · q̇)| over the joints,
    N·m, after one physics step from a random state, masses and command; ``impulse`` < 1
    scales the speeds after the step the way a hidden state write would (a negative control)."""
    out, limited = [], 0
    lim = np.broadcast_to(np.asarray(sim_cfg.torque_limit, dtype=float), (7,))
    with IiwaSimulator(sim_cfg.replace(load_floor=False)) as sim:  # no contacts in the balance
        for _ in range(trials):
            sim.reset(rng, q=rng.uniform(-1.2, 1.2, 7) * np.array([1, 0.6, 1, 0.6, 1, 0.6, 1]),
                      qd=rng.uniform(-1.5, 1.5, 7) * np.array(V))
            sim.set_dynamics(rng.uniform(0.5, 1.5, 7), 0.8, rng.uniform(0.3, 1.5, 7), rng.uniform(0.8, 1.2, 7))
            sim.command(rng.uniform(-1, 1, 7) * np.minimum(lim, [100, 100, 30, 30, 3, 2, 0.2]))
            q0, qd0 = sim.joint_state()
            before = sim.limited_steps
            sim.advance(1)
            limited += sim.limited_steps - before
            q1, qd1 = sim.joint_state()
            if impulse != 1.0:
                qd1 = qd1 * impulse
            assert np.all(np.abs(qd1) < sim_cfg.max_joint_velocity)  # PyBullet's cap did not act
            cid, rid = _reference_arm(sim)
            try:
                tau_id = np.array(p.calculateInverseDynamics(rid, q0.tolist(), qd0.tolist(),
                                                             ((qd1 - qd0) / sim_cfg.dt).tolist(), physicsClientId=cid))
            finally:
                p.disconnect(cid)
            damping = sim_cfg.joint_damping * sim.dynamics.damping_scale * qd0
            out.append(float(np.abs(tau_id - (sim.applied_torque - damping)).max()))
    return np.array(out), limited


def test_the_controller_told_the_load_models_the_arm_it_drives():
    """``controller_knows_load``: the controller's gravity torque and mass matrix are the
    arm's own (a fresh model with its drawn masses), load after load; off, they stay the
    nominal arm's whatever the arm carries (an undeclared load). With every link at ×2 the
    loaded model's are exactly twice the nominal ones."""
    rng = np.random.default_rng(11)
    base = profile("deploy").sim_config().replace(load_floor=False)
    with IiwaSimulator(base.replace(controller_knows_load=True)) as told, IiwaSimulator(base) as blind:
        for scale in (rng.uniform(0.5, 1.5, 7), rng.uniform(0.5, 2.0, 7), np.full(7, 2.0)):
            q = rng.uniform(-1.0, 1.0, 7) * np.array([1, 0.6, 1, 0.6, 1, 0.6, 1])
            nominal_g, nominal_m = blind.gravity_torque(q), blind.mass_matrix(q)
            for sim in (told, blind):
                sim.set_dynamics(scale, 0.8)
            cid, rid = _reference_arm(told)
            try:
                zeros = [0.0] * 7
                g = np.array(p.calculateInverseDynamics(rid, q.tolist(), zeros, zeros, physicsClientId=cid))
                m = np.array(p.calculateMassMatrix(rid, q.tolist(), physicsClientId=cid))
            finally:
                p.disconnect(cid)
            assert np.abs(told.gravity_torque(q) - g).max() < 1e-9 and np.abs(told.mass_matrix(q) - m).max() < 1e-9
            assert np.abs(blind.gravity_torque(q) - nominal_g).max() < 1e-12
            assert np.abs(blind.mass_matrix(q) - nominal_m).max() < 1e-12
            assert np.abs(g - nominal_g).max() > 1.0  # the load is one the nominal model misses
            if np.all(scale == 2.0):
                assert np.allclose(g, 2 * nominal_g, atol=1e-9) and np.allclose(m, 2 * nominal_m, atol=1e-9)


@pytest.mark.parametrize("name", PROFILES)
def test_accelerations_are_explained_by_the_applied_torque(name):
    """Over random states (up to 1.5x the R820's speeds), masses, damping, gains and commands,
    PyBullet's joint accelerations are those inverse dynamics gives for the reported applied
    torque (minus the joint damping) to 1e-6 N·m: no hidden impulse acts on the arm. On the
    deploy profile the limiter is bounding the torque on many of these steps. A state write
    of 1 % on the speeds would show as tens of N·m."""
    cfg = profile(name).sim_config()
    residual, limited = _residuals(cfg, np.random.default_rng(5), trials=25)
    assert residual.max() < 1e-6, residual.max()
    if cfg.effort_limiter:
        assert limited > 0
    if name == "deploy":
        hidden, _ = _residuals(cfg, np.random.default_rng(5), trials=5, impulse=0.99)
        assert hidden.min() > 1e-3, hidden


# ---------------------------------------------------------------------- the limiter holds
def test_the_limiter_holds_each_joint_near_its_limit_with_torque_alone():
    """A full constant command from rest (every joint, gravity compensation on): with the
    effort limiter every joint's speed settles within 10 % of its R820 limit — with torque
    only — while without it the joints pass 2x. The limiter is per joint, as ros2_control's:
    it cannot see coupling, so in the first steps joint 2's large permitted torque drags joint
    4 to 1.29x its limit (measured; the safety monitor, not the limiter, answers that)."""

    def peaks(limiter: bool):
        with IiwaSimulator(SimConfig(**R820, randomize=False, effort_limiter=limiter)) as sim:
            early, late = np.zeros(7), np.zeros(7)
            for k in range(45):
                sim.step(np.array(T))
                ratio = np.abs(sim.joint_state()[1]) / np.array(V)
                early, late = (np.maximum(early, ratio), late) if k < 15 else (early, np.maximum(late, ratio))
            return early, late, sim.limited_steps

    early, late, limited = peaks(True)
    assert late.max() <= 1.10 and early.max() <= 1.35 and limited > 0, (early, late)
    free_early, free_late, none = peaks(False)
    assert free_late.max() > 2.0 and none == 0


def test_the_model_limiter_holds_the_coupled_joints_the_per_joint_one_lets_through():
    """The same full constant command with the model-based limiter (``model_limiter_horizon``:
    the command's acceleration through the nominal mass matrix, clamped so no joint's speed
    leaves its bound within the horizon): no joint passes its limit by more than 5 % (the model
    leaves out Coriolis and the command is held for a policy step; measured 1.03x), joint 4
    included, which the per-joint limiter lets joint 2 drag to 1.29x; torque only (the
    consistency test above covers it as well)."""
    cfg = SimConfig(**R820, randomize=False, effort_limiter=True, model_limiter_horizon=0.0125)
    with IiwaSimulator(cfg) as sim:
        peak = np.zeros(7)
        for _ in range(45):
            sim.step(np.array(T))
            peak = np.maximum(peak, np.abs(sim.joint_state()[1]) / np.array(V))
        assert peak.max() <= 1.05 and peak.max() > 0.9 and sim.limited_steps > 0, peak


def test_model_limited_clamps_through_the_coupling_and_the_cartesian_limit():
    from iiwa_rl_sim.actuation import model_limited

    mass = np.array([[2.0, 1.0], [1.0, 1.0]])  # a torque on joint 1 alone accelerates joint 2 the other way
    qd = np.zeros(2)
    lo, hi = np.array([-1.0, -0.5]), np.array([1.0, 0.5])
    tau = np.array([1.0, 0.0])  # a = M^-1 tau = (1, -1): joint 2 would reach -1 in 1 s, past its -0.5
    out = model_limited(tau, qd, mass, lo, hi, horizon=1.0)
    a = np.linalg.solve(mass, out)
    np.testing.assert_allclose(a, [1.0, -0.5])  # joint 2 held at its bound, joint 1 untouched
    assert not np.allclose(out, tau) and out[1] != 0.0  # so joint 2 gets a torque it was not sent
    np.testing.assert_array_equal(model_limited(np.array([0.1, 0.0]), qd, mass, lo, hi, 1.0), [0.1, 0.0])  # inside: as sent
    jac = np.array([[1.0, 0.0]])  # the EE moves with joint 1
    out = model_limited(tau, qd, mass, lo, hi, 1.0, jac, ee_limit=0.25)
    ahead = qd + np.linalg.solve(mass, out) * 1.0
    assert float(np.linalg.norm(jac @ ahead)) == pytest.approx(0.25)


# ---------------------------------------------------------------------- the safety monitor
def test_a_violation_is_a_safety_stop_the_arm_brakes_and_commands_wait_for_reset():
    """Without the limiter a bang-bang command passes the R820's speed limits: the monitor
    stops the arm on the first violation beyond the tolerance (naming the joint); from then
    on commands are ignored and the brake (−k_v·q̇ + gravity compensation) slows every joint;
    the env ends the episode there as a failure with info["safety_stop"]; a reset clears it."""
    cfg = SimConfig(**R820, randomize=False, safety_monitor=True)
    with IiwaSimulator(cfg) as sim:
        for _ in range(60):
            sim.step(np.array(T))
            if sim.safety_stop is not None:
                break
        stop = sim.safety_stop
        assert stop is not None and stop.kind == "joint_speed"
        assert abs(stop.value) > V[stop.joint] * 1.1 and stop.limit == pytest.approx(V[stop.joint] * 1.1)
        assert "lbr_iiwa_joint_" in stop.describe()
        speed0 = np.abs(sim.joint_state()[1])
        for _ in range(60):  # 1 s of full commands: ignored
            sim.step(np.array(T))
        assert np.all(np.abs(sim.joint_state()[1]) < np.maximum(speed0 * 0.5, 0.05))
        assert sim.safety_stops == 1
        sim.reset()
        assert sim.safety_stop is None
    env = IiwaReachEnv(cfg, {"max_episode_steps": 200}, stage=3, terminate_on_success=False)
    try:
        env.reset(seed=0)
        for t in range(200):
            _, _, terminated, truncated, info = env.step(np.ones(7))
            if terminated or truncated:
                break
        assert terminated and not truncated and info["is_success"] is False
        assert "lbr_iiwa_joint_" in info["safety_stop"]
        env.reset(seed=1)
        assert env.safety_stop is None and env.sim.safety_stop is None
    finally:
        env.close()


def test_monitor_checks_ee_speed_and_position():
    mon = SafetyMonitor(np.ones(7), -np.ones(7), np.ones(7), ee_speed_limit=0.5, tolerance=0.1)
    assert mon.check(np.zeros(7), np.full(7, 1.09), 0.54, 0) is None
    assert mon.check(np.zeros(7), np.zeros(7), 0.56, 3).kind == "ee_speed"
    stop = mon.check(np.array([0, 0, 1.2, 0, 0, 0, 0.0]), np.zeros(7), 0.0, 4)
    assert stop.kind == "position" and stop.joint == 2 and stop.code == 3


def test_latency_and_delay_live_in_the_actuator():
    """The delay (commands) and the latency mix (within a physics step) are the actuator's:
    a delay of 2 applies each command two commands late; a latency of half a physics step
    mixes the old and new command half and half on the first step only."""
    cfg = SimConfig(latency_range=(0.5 / 240, 0.5 / 240))
    act = Actuator(cfg, -np.full(7, 3.0), np.full(7, 3.0))
    act.reset(delay=2)
    seen = []
    for k in range(4):
        act.command(np.full(7, float(k + 1)))
        seen.append([act.torque(None, None)[0] for _ in range(4)])
    assert seen[0] == [0.0] * 4 and seen[1] == [0.0] * 4
    assert seen[2] == [0.5, 1.0, 1.0, 1.0] and seen[3] == [1.5, 2.0, 2.0, 2.0]


@pytest.mark.parametrize("factor, rings", [(None, False), (1.0, True)])
def test_the_brake_is_stable_on_the_lightest_wrist(monkeypatch, factor, rings):
    """After a stop, the brake holds still an arm with a light wrist (link 7 at ×0.5–0.7 of its
    mass, damping ×1.0–1.5): no joint rings up to PyBullet's cap under 2 s of ignored full
    commands. The full k_velocity as a brake (the negative control) rings joint 7 up, as it
    did on the bundled model's episodes. (Link 7 at ×0.5 *with* damping ×1.5 — a corner of
    the deploy profile's ranges — rings up at zero torque with no brake at all: PyBullet's
    joint damping is unstable there, docs/FIDELITY.md; it is left out here.) The arm is driven
    into the stop through ros2_control's per-joint limiter (the deploy profile's coupled one
    holds these commands inside the limits)."""
    import iiwa_rl_sim.actuation as actuation

    if factor is not None:
        monkeypatch.setattr(actuation, "BRAKE_FACTOR", factor)
    cfg = profile("deploy").sim_config().replace(randomize=False, model_limiter_horizon=0.0, damping_rate=0.0)
    peaks = []
    for link7, damping in ((0.5, 1.0), (0.6, 1.5), (0.7, 1.5)):
        with IiwaSimulator(cfg) as sim:
            sim.set_dynamics(np.array([1, 1, 1, 1, 0.5, 0.5, link7]), 0.8, damping, 1.0)
            k = 0
            while sim.safety_stop is None and k < 120:
                sim.step(np.array(T) * (1 if k % 20 < 10 else -1))
                k += 1
            assert sim.safety_stop is not None
            for _ in range(120):
                sim.step(np.array(T))
            peaks.append((sim.solver_cap_hits, float(np.abs(sim.joint_state()[1]).max())))
    if rings:
        assert any(hits > 0 for hits, _ in peaks), peaks
    else:
        # (a creep of ~0.3 rad/s remains: the compensation is the nominal arm's, links 5-6 weigh half)
        assert all(hits == 0 and speed < 0.5 for hits, speed in peaks), peaks
