"""Short training runs: every algorithm, the curriculum, resume after SIGKILL."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from iiwa_rl_curriculum.scheduler import CurriculumScheduler
from iiwa_rl_curriculum.wrapper import CurriculumWrapper
from iiwa_rl_policy.training.config import ALGOS, TrainConfig
from iiwa_rl_policy.training.trainer import Trainer, train
from iiwa_rl_sim.config import ConfigError, TaskConfig
from iiwa_rl_sim.env import IiwaReachEnv

from conftest import REPO

SMALL = dict(
    steps=300,
    task={"max_episode_steps": 40},
    sac={"learning_starts": 100, "buffer_size": 3000, "batch_size": 64, "net_arch": [32, 32]},
    evaluation={"freq": 150, "episodes": 1},
    checkpoint_freq=150,
)


@pytest.mark.parametrize("algo", ALGOS)
def test_smoke_run_each_algorithm(tmp_path, algo):
    cfg = TrainConfig.from_dict({**SMALL, "algo": algo, "seed": 3})
    out = train(cfg, tmp_path / algo, progress=False)
    assert [e["step"] for e in out["evaluations"]] == [150, 300]
    for name in ("best_model.zip", "final_model.zip", "config.yaml", "run_info.json", "evaluations.json"):
        assert (tmp_path / algo / name).is_file()
    info = json.loads((tmp_path / algo / "run_info.json").read_text())
    assert info["seed"] == 3 and info["versions"]["stable_baselines3"] and info["cpu"]
    e = out["evaluations"][-1]
    for key in ("success_rate", "mean_return", "mean_length", "stage", "hold_fraction", "chatter_per_joint",
                "action_rate", "mean_ee_speed_at_reach", "mean_steps_to_reach", "steps_per_s", "eta_s"):
        assert key in e
    assert e["steps_per_s"] > 0 and e["eta_s"] == 0.0  # the last evaluation: nothing left
    assert out["evaluations"][0]["eta_s"] == pytest.approx(150 / out["evaluations"][0]["steps_per_s"], abs=0.06)
    assert e["stage"] == 3 if algo != "curriculum-sac-her" else e["stage"] in (1, 2, 3)


def test_curriculum_advances_when_fed_successes():
    # δ = 0.5 m: every episode succeeds at once, so the window fills with successes
    env = IiwaReachEnv(task_config=TaskConfig(distance_threshold=0.5, min_start_distance=0.0))
    wrapped = CurriculumWrapper(env, CurriculumScheduler(window=3, threshold=0.8))
    stages = []
    wrapped.reset(seed=0)
    for _ in range(12):
        _, _, term, trunc, info = wrapped.step(env.action_space.sample() * 0)
        assert term and info["is_success"]
        stages.append(env.stage)  # the env's stage for the NEXT episode
        wrapped.reset()
    assert stages[:7] == [1, 1, 2, 2, 2, 3, 3]
    assert wrapped.scheduler.stage == 3
    env.close()


def test_curriculum_run_records_stage_changes(tmp_path):
    cfg = TrainConfig.from_dict({**SMALL, "task": {"max_episode_steps": 40, "distance_threshold": 0.5,
                                                   "min_start_distance": 0.0},
                                 "curriculum": {"window": 3, "threshold": 0.8}})
    out = train(cfg, tmp_path / "r", progress=False)
    assert [c["to_stage"] for c in out["stage_changes"]] == [2, 3]
    assert all(c["reason"] == "threshold" for c in out["stage_changes"])
    # the env step of each stage: stage 1 from the first step, then strictly later
    steps = out["stage_steps"]
    assert [s["stage"] for s in steps] == [1, 2, 3] and steps[0]["step"] == 1
    assert steps[0]["step"] < steps[1]["step"] < steps[2]["step"] <= cfg.steps


def test_train_episode_steps_shortens_training_episodes_only(tmp_path):
    cfg = TrainConfig.from_dict({**SMALL, "algo": "sac-her", "seed": 5, "train_episode_steps": 15,
                                 "terminate_on_success": False})
    trainer = Trainer(cfg, tmp_path / "r", progress=False)
    try:
        trainer.start()
        out = trainer.learn()
        lengths = trainer.model.env.envs[0].get_episode_lengths()  # the training env's Monitor
        assert trainer.base_env.max_episode_steps == 15 and trainer.eval_env.max_episode_steps == 40
    finally:
        trainer.close()
    assert len(lengths) == 300 // 15 and set(lengths) == {15}
    assert all(e["mean_length"] == 40 for e in out["evaluations"])  # evaluation keeps the task's limit
    saved = TrainConfig.load(tmp_path / "r" / "config.yaml")
    assert saved.train_episode_steps == 15 and saved.task_config().max_episode_steps == 40
    with pytest.raises(ConfigError, match="train_episode_steps"):
        TrainConfig.from_dict({"train_episode_steps": 0})
    with pytest.raises(ConfigError, match="success_dwell_steps"):  # the dwell must fit in a training episode
        TrainConfig.from_dict({"train_episode_steps": 10, "task": {"success_dwell_steps": 30}})


def test_bad_config_values_are_clear_errors(tmp_path):
    with pytest.raises(ConfigError, match="gamma"):
        TrainConfig.from_dict({"sac": {"gamma": 1.5}})
    with pytest.raises(ConfigError, match="unknown key"):
        TrainConfig.from_dict({"sac": {"gama": 0.9}})
    with pytest.raises(ConfigError, match="joint_damping"):
        TrainConfig.from_dict({"sim": {"joint_damping": -1}})
    bad = tmp_path / "bad.yaml"
    bad.write_text("sac: [1, 2")
    with pytest.raises(ConfigError, match="YAML"):
        TrainConfig.load(bad)


def _cli(*args, **kw):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen([sys.executable, "-m", "iiwa_rl_policy", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def test_cli_train_bad_input_one_line_error(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump({"sac": {"gamma": 2}}))
    p = _cli("train", "--config", str(cfg), "--out", str(tmp_path / "o"))
    out, err = p.communicate(timeout=120)
    assert p.returncode == 2 and "gamma" in err and "Traceback" not in err
    p = _cli("train", "--resume", "--out", str(tmp_path / "none"))
    out, err = p.communicate(timeout=120)
    assert p.returncode == 2 and "nothing to resume" in err


def test_resume_after_sigkill_continues_without_gaps(tmp_path):
    cfg_path = tmp_path / "small.yaml"
    cfg_path.write_text(yaml.safe_dump({**SMALL, "steps": 1000, "evaluation": {"freq": 200, "episodes": 1},
                                        "checkpoint_freq": 200,
                                        "curriculum": {"window": 3, "threshold": 0.3}}))
    run = tmp_path / "run"
    p = _cli("train", "--config", str(cfg_path), "--out", str(run), "--seed", "5", "--no-progress")
    state_file = run / "checkpoint" / "state.json"
    deadline = time.monotonic() + 240
    ckpt_step = 0
    while time.monotonic() < deadline and p.poll() is None:
        try:
            ckpt_step = json.loads(state_file.read_text())["num_timesteps"]
        except (OSError, ValueError):
            ckpt_step = 0
        if ckpt_step >= 400:
            break
        time.sleep(0.2)  # polling a file another process writes; the deadline bounds it
    assert p.poll() is None, "the run ended before it could be killed: " + p.stderr.read()
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    killed = json.loads(state_file.read_text())
    assert killed["num_timesteps"] >= 400
    before = [e["step"] for e in killed["history"]]
    assert before == list(range(200, killed["num_timesteps"] + 1, 200))
    sched_before = killed["scheduler"]

    p = _cli("train", "--resume", "--out", str(run), "--no-progress")
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    final = json.loads((run / "evaluations.json").read_text())
    assert [e["step"] for e in final["evaluations"]] == [200, 400, 600, 800, 1000]
    assert final["evaluations"][: len(before)] == killed["history"]  # kept, not redone
    last = json.loads(state_file.read_text())
    assert last["num_timesteps"] == 1000
    # the curriculum went on from where it was: same or more episodes, history kept
    assert last["scheduler"]["episodes"] > sched_before["episodes"]
    assert last["scheduler"]["history"][: len(sched_before["history"])] == sched_before["history"]
    # stage steps: kept across the resume, no entry invented at the resume point
    st = last["stage_steps"]
    assert st[: len(killed["stage_steps"])] == killed["stage_steps"] and st[0]["stage"] == 1
    assert [s["stage"] for s in st] == sorted({s["stage"] for s in st})
    assert len(st) == 1 + len([h for h in last["scheduler"]["history"] if h["reason"] == "threshold"])


def test_evaluate_json_on_a_trained_model_and_clear_errors(tmp_path):
    cfg = TrainConfig.from_dict({**SMALL, "seed": 2})
    train(cfg, tmp_path / "run", progress=False)
    p = _cli("evaluate", str(tmp_path / "run" / "best_model.zip"), "--episodes", "2", "--seed", "7", "--json")
    out, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    res = json.loads(out)
    assert res["episodes"] == 2 and 0.0 <= res["success_rate"] <= 1.0
    for key in ("mean_return", "mean_steps_to_reach", "mean_final_distance", "hold_fraction", "chatter_per_joint"):
        assert key in res
    # missing and corrupt files: one line, exit 2
    p = _cli("evaluate", str(tmp_path / "nope.zip"))
    _, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "not found" in err and "Traceback" not in err
    bad = tmp_path / "run" / "corrupt.zip"
    bad.write_bytes(b"PK\x03\x04 this is not a model")
    (tmp_path / "run" / "corrupt.config.yaml").write_text((tmp_path / "run" / "config.yaml").read_text())
    p = _cli("evaluate", str(bad))
    _, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1


BUNDLED = REPO / "models" / "curriculum_sac_her" / "best_model.zip"


@pytest.mark.skipif(not BUNDLED.is_file(), reason="no bundled model")
def test_evaluate_json_on_the_bundled_model():
    p = _cli("evaluate", str(BUNDLED), "--episodes", "20", "--stage", "3", "--seed", "12345", "--json")
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    res = json.loads(out)
    assert res["episodes"] == 20 and res["stage"] == 3
    assert res["success_rate"] >= 0.9, res
    assert len(res["chatter_per_joint"]) == 7 and res["mean_ee_speed_at_reach"] > 0


def test_the_bundled_model_is_the_deploy_model_on_the_honest_simulator():
    """``iiwa-rl up``'s default is the deploy model: its physics is the deploy profile's (R820
    limits as torque and a safety monitor, Cartesian limit, compensation), and on held-out
    episodes its own commands keep it inside the limits — no safety stop, the limiter
    bounding few joint-steps, every joint under its speed limit — and it comes to rest."""
    from iiwa_rl_policy.cli.common import default_model
    from iiwa_rl_policy.model_config import model_sim_params
    from iiwa_rl_sim.config import IIWA14_R820_TORQUE_LIMITS, IIWA14_R820_VELOCITY_LIMITS

    model = default_model()
    assert model == REPO / "models" / "curriculum_sac_her_deploy" / "best_model.zip", model
    physics, _ = model_sim_params(model)
    assert physics["joint_velocity_limits"] == list(IIWA14_R820_VELOCITY_LIMITS)
    assert physics["joint_torque_limits"] == list(IIWA14_R820_TORQUE_LIMITS)
    assert physics["ee_speed_limit"] == 0.45 and physics["gravity_compensation"] is True
    assert physics["effort_limiter"] is True and physics["safety_monitor"] is True
    p = _cli("evaluate", str(model), "--episodes", "10", "--stage", "3", "--seed", "24680", "--json")
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    res = json.loads(out)
    assert res["safety_stops"] == 0 and res["success_rate"] >= 0.8, res
    assert res["limiter_share"] <= 0.05 and res["speed_limit_ratio"] <= 1.0, res
    assert res["ee_speed_settled"] <= 0.05, res


def test_run_on_from_stage_switches_termination():
    env = IiwaReachEnv(task_config=TaskConfig(distance_threshold=0.5, min_start_distance=0.0))
    wrapped = CurriculumWrapper(env, CurriculumScheduler(window=2, threshold=0.8), run_on_from_stage=2)
    assert env.terminate_on_success
    wrapped.reset(seed=0)
    for _ in range(2):  # two instant successes: stage 2, where episodes run on
        _, _, term, _, _ = wrapped.step(np.zeros(7))
        assert term
        wrapped.reset()
    assert env.stage == 2 and not env.terminate_on_success
    _, _, term, _, info = wrapped.step(np.zeros(7))
    assert info["is_success"] and not term and info["terminate_on_success"] is False
    env.close()


@pytest.mark.parametrize("path", sorted([*(REPO / "config" / "train").glob("*.yaml"),
                                          *(REPO / "experiments").glob("*/*.yaml")]),
                         ids=lambda p: str(p.relative_to(REPO).with_suffix("")))
def test_every_shipped_training_profile_is_valid(path):
    """Every profile and every experiment's candidate loads and validates."""
    cfg = TrainConfig.load(path)
    cfg.sim_config(), cfg.task_config()
    assert cfg.evaluation.episodes == 30  # the paper's protocol, every profile
    if path.parent.name == "deploy_rest":  # the at-rest screening's budget
        assert cfg.steps == 100_000 and cfg.evaluation.freq == 10_000
    elif path.stem.startswith("fast"):  # the fast profile's budget: 20k steps, evaluated every 2k
        assert cfg.steps == 20_000 and cfg.evaluation.freq == 2_000
    elif path.stem == "deploy":  # the budget its seeds were trained to (rest_n, resumed to 160k)
        assert cfg.steps == 160_000 and cfg.evaluation.freq == 10_000
    else:
        assert cfg.steps == 300_000 and cfg.evaluation.freq == 10_000


def test_screening_candidates_are_experiments_not_profiles():
    """``config/train/`` lists the profiles a user picks (installed); the screening
    candidates live in ``experiments/screening/`` (not installed, each with the result that
    decided it) and load with ``--config PATH`` only: no bare-name fallback."""
    from iiwa_rl_policy.training.config import profile_path

    shipped = {p.stem for p in (REPO / "config" / "train").glob("*.yaml")}
    assert shipped == {"default", "paper", "smooth", "fast", "deploy"}
    folder = REPO / "experiments" / "screening"
    screening = sorted(p.stem for p in folder.glob("*.yaml"))
    assert screening == sorted([f"smooth_{x}" for x in "abcdefghij"] + [f"deploy_{x}" for x in "abcdefghijk"] + [f"fast_{x}" for x in "abcdefghij"])
    for name in screening:
        assert "Result that decided it" in (folder / f"{name}.yaml").read_text()
        for spelled in (name, f"screening/{name}"):
            with pytest.raises(ConfigError, match="a YAML file goes with --config"):
                profile_path(spelled)
    assert TrainConfig.load(folder / "smooth_f.yaml").to_dict() == \
        TrainConfig.load(profile_path("smooth")).to_dict()  # smooth is smooth_f, chosen
    assert TrainConfig.load(folder / "fast_j.yaml").to_dict() == \
        TrainConfig.load(profile_path("fast")).to_dict()  # fast is fast_j, chosen
    rest_n = TrainConfig.load(REPO / "experiments" / "deploy_rest" / "rest_n.yaml")  # deploy is the at-rest
    assert dataclasses.replace(rest_n, steps=160_000).to_dict() == \
        TrainConfig.load(profile_path("deploy")).to_dict()  # screening's rest_n at its seeds' budget
    assert "screening" not in (REPO / "setup.py").read_text()  # no candidate is package data


def test_cli_unknown_profile_is_a_clear_error(tmp_path):
    p = _cli("train", "--profile", "no_such_profile", "--out", str(tmp_path / "o"))
    _, err = p.communicate(timeout=120)
    assert p.returncode == 2 and "no_such_profile" in err and "Traceback" not in err


def test_penalty_schedule_waits_for_the_stage_then_ramps():
    from iiwa_rl_policy.training.callbacks import penalty_scale

    steps = [{"step": 1, "stage": 1}, {"step": 500, "stage": 2}, {"step": 1000, "stage": 3}]
    assert penalty_scale(0, [], 1, 0) == 1.0  # on from the start
    assert penalty_scale(999, steps, 3, 0) == 0.0
    assert penalty_scale(1000, steps, 3, 0) == 1.0
    assert penalty_scale(1500, steps, 3, 1000) == pytest.approx(0.5)
    assert penalty_scale(5000, steps, 3, 1000) == 1.0
    assert penalty_scale(100, steps[:1], 3, 1000) == 0.0  # stage 3 not reached yet
    assert penalty_scale(250, [], 1, 1000) == pytest.approx(0.25)


def test_best_model_rule_control_prefers_holding_and_calm():
    from iiwa_rl_policy.training.trainer import best_key

    buzz = {"success_rate": 1.0, "mean_return": -3.0, "hold_fraction": 0.9, "chatter_max": 0.9}
    calm = {"success_rate": 1.0, "mean_return": -20.0, "hold_fraction": 0.99, "chatter_max": 0.01}
    assert best_key("success", buzz) > best_key("success", calm)  # the paper's rule: faster wins
    assert best_key("control", calm) > best_key("control", buzz)
    with pytest.raises(ValueError):
        best_key("fastest", calm)


def test_smoke_run_with_dwell_penalty_ramp_and_control_rule(tmp_path):
    cfg = TrainConfig.from_dict(dict(
        algo="curriculum-sac-her", seed=3, steps=400,
        task={"success_dwell_steps": 5, "action_rate_penalty": 0.5, "prev_action_in_obs": True,
              "max_episode_steps": 50, "torque_scale": [300.0, 300.0, 300.0, 300.0, 10.0, 6.5, 0.36]},
        run_on_from_stage=3, penalty_from_stage=1, penalty_ramp_steps=200,
        sac={"learning_starts": 100, "batch_size": 32, "buffer_size": 2000, "net_arch": [16]},
        evaluation={"freq": 200, "episodes": 2, "best_by": "control"}, checkpoint_freq=200,
    ))
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    try:
        trainer.start()
        trainer.learn()
        assert trainer.base_env.penalty_scale == 1.0  # ramped in by step 200
        assert trainer.model.replay_buffer.success_dwell_steps == 5
        pen = trainer.model.replay_buffer.penalties[:400, 0]
        assert pen[0] == 0.0 and (pen[250:] < 0).all()  # scale 0 at the first step, full after 200
    finally:
        trainer.close()
    data = json.loads((tmp_path / "run" / "evaluations.json").read_text())
    assert [h["step"] for h in data["evaluations"]] == [200, 400]
    assert all(h["dwell_steps"] == 5 and h["dwell_success_rate"] is not None for h in data["evaluations"])
    assert (tmp_path / "run" / "best_model.zip").is_file()
    # the model's own config gives the policy node its action scale
    from iiwa_rl_policy.actor import model_task_config

    task, _ = model_task_config(tmp_path / "run" / "best_model.zip")
    assert task.torque_scale == (300.0, 300.0, 300.0, 300.0, 10.0, 6.5, 0.36) and task.success_dwell_steps == 5


def test_a_checkpoint_pickled_before_the_package_layout_resumes(tmp_path):
    """Replay buffers pickled when the class lived in ``iiwa_rl_policy.her`` (runs started
    before the issue-14 layout) load with today's code (PICKLE_RENAMES)."""
    import pickle
    import types

    from iiwa_rl_policy.training import algorithms
    from iiwa_rl_policy.training.her import GoalTerminalHerReplayBuffer

    cfg = TrainConfig.from_dict({**SMALL, "seed": 1, "steps": 150})
    run = tmp_path / "run"
    train(cfg, run, progress=False)
    pkl = run / "checkpoint" / "replay_buffer.pkl"
    with open(pkl, "rb") as f:
        buffer = pickle.load(f)
    old = types.ModuleType("iiwa_rl_policy.her")  # the old module, only while pickling
    Old = type("GoalTerminalHerReplayBuffer", (GoalTerminalHerReplayBuffer,), {"__module__": "iiwa_rl_policy.her"})
    old.GoalTerminalHerReplayBuffer = Old
    sys.modules["iiwa_rl_policy.her"] = old
    try:
        buffer.__class__ = Old
        pkl.write_bytes(pickle.dumps(buffer))
    finally:
        del sys.modules["iiwa_rl_policy.her"]
    assert b"iiwa_rl_policy.her" in pkl.read_bytes() and b"iiwa_rl_policy.training.her" not in pkl.read_bytes()
    with pytest.raises(ModuleNotFoundError):
        pickle.loads(pkl.read_bytes())  # what SB3's own loader would do
    cfg.steps = 300
    out = train(cfg, run, resume=True, progress=False)
    assert [e["step"] for e in out["evaluations"]] == [150, 300]
    assert algorithms.PICKLE_RENAMES["iiwa_rl_policy.her"] == GoalTerminalHerReplayBuffer.__module__


# ---------------------------------------------------------------------- the SBX backend
def _native_sbx(cfg: TrainConfig, path: Path):
    """A run's native SBX file, loaded as the trainer loads it (``algorithms.load_model``)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from iiwa_rl_policy.training.algorithms import load_model

    task = cfg.task_config()
    return load_model(cfg, path, DummyVecEnv([lambda: IiwaReachEnv(task_config=task)]))


def test_sbx_backend_trains_resumes_and_exports_an_actor_the_node_loads(tmp_path):
    """``backend: sbx``: SBX's JAX SAC behind the same trainer — same files, the
    evaluations; ``best_model.zip``/``final_model.zip`` are the actor in SB3's zip format
    (loaded weights-only by the policy node's loader, giving SBX's own deterministic
    actions to float32 rounding); the native ``.sbx.zip`` and the checkpoint resume."""
    pytest.importorskip("sbx", reason="the sbx extra is not installed (pip install '.[sbx]')")
    from iiwa_rl_policy.actor import load_actor
    from iiwa_rl_policy.training.models import load_for_evaluation  # noqa: F401  (the CLI's loader)
    from iiwa_rl_policy.training.algorithms import predictor

    cfg = TrainConfig.from_dict({**SMALL, "algo": "curriculum-sac-her", "seed": 3, "backend": "sbx"})
    out = train(cfg, tmp_path / "sbx", progress=False)
    assert [e["step"] for e in out["evaluations"]] == [150, 300]
    run = tmp_path / "sbx"
    for name in ("best_model.zip", "best_model.sbx.zip", "final_model.zip", "final_model.sbx.zip"):
        assert (run / name).is_file()
    safe = load_actor(run / "final_model.zip")  # the policy node's loader: weights only
    task = cfg.task_config()
    native = _native_sbx(cfg, run / "final_model.sbx.zip")
    in_training = predictor(native, "sbx")  # what the trainer's evaluations run
    env = IiwaReachEnv(task_config=task)
    try:
        obs, _ = env.reset(seed=0)
        gap = 0.0
        for _ in range(40):
            a = native.predict(obs, deterministic=True)[0]
            gap = max(gap, float(np.abs(a - safe.act(obs)).max()), float(np.abs(a - in_training(obs)).max()))
            obs, *_ = env.step(a)
    finally:
        env.close()
    assert gap < 1e-5, gap
    # resume: the checkpoint holds the SBX model; extend the budget
    cfg.steps = 450
    more = train(cfg, run, resume=True, progress=False)
    assert [e["step"] for e in more["evaluations"]] == [150, 300, 450]
    # the CLI evaluates the exported actor like any SAC model
    res = subprocess.run([sys.executable, "-m", "iiwa_rl_policy", "evaluate", str(run / "best_model.zip"),
                          "--episodes", "2", "--json"], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["episodes"] == 2


def test_sbx_backend_refuses_ddpg_and_unknown_backends():
    with pytest.raises(ConfigError, match="backend sbx runs the SAC algorithms only"):
        TrainConfig.from_dict({"algo": "ddpg", "backend": "sbx"})
    with pytest.raises(ConfigError, match="backend must be one of"):
        TrainConfig.from_dict({"backend": "tf"})


def test_droq_critics_on_sbx_only(tmp_path):
    """``sac.critic_layer_norm`` / ``sac.critic_dropout`` (DroQ) reach SBX's critics —
    their parameters hold a LayerNorm, the actor's do not, so the exported actor is the
    plain one — and are refused on SB3, whose SAC has neither; a bad rate is one line."""
    with pytest.raises(ConfigError, match="need backend sbx"):
        TrainConfig.from_dict({"sac": {"critic_layer_norm": True}})
    with pytest.raises(ConfigError, match=r"sac.critic_dropout must be in \[0, 1\)"):
        TrainConfig.from_dict({"backend": "sbx", "sac": {"critic_dropout": 1.5}})
    pytest.importorskip("sbx", reason="the sbx extra is not installed (pip install '.[sbx]')")
    from iiwa_rl_policy.actor import load_actor

    cfg = TrainConfig.from_dict({**SMALL, "algo": "sac-her", "seed": 3, "backend": "sbx",
                                 "sac": {**SMALL["sac"], "critic_layer_norm": True, "critic_dropout": 0.01,
                                         "gradient_steps": 2}})
    train(cfg, tmp_path / "droq", progress=False)
    native = _native_sbx(cfg, tmp_path / "droq" / "final_model.sbx.zip")
    assert native.policy.layer_norm is True and native.policy.dropout_rate == 0.01
    critic = str(native.policy.qf_state.params)
    assert "LayerNorm" in critic, critic[:300]
    assert "LayerNorm" not in str(native.policy.actor_state.params)
    load_actor(tmp_path / "droq" / "final_model.zip")  # the policy node's loader still takes it


def test_sbx_numpy_rollout_actor_samples_sbxs_distribution_and_trains(tmp_path):
    """``sac.rollout_actor: numpy``: the exploration actions come from a NumPy copy of the
    actor — for a fixed observation, atanh of many draws has the mean and the std of the
    Gaussian SBX's own actor gives (its ``loc`` and ``scale``), the copy follows the weights
    as training changes them, a run trains, checkpoints and resumes with it, and it is
    refused on SB3 and with an unknown value."""
    with pytest.raises(ConfigError, match="rollout_actor: numpy needs backend sbx"):
        TrainConfig.from_dict({"sac": {"rollout_actor": "numpy"}})
    with pytest.raises(ConfigError, match="sac.rollout_actor must be 'backend' or 'numpy'"):
        TrainConfig.from_dict({"backend": "sbx", "sac": {"rollout_actor": "torch"}})
    pytest.importorskip("sbx", reason="the sbx extra is not installed (pip install '.[sbx]')")
    from iiwa_rl_policy.training import sbx_backend

    cfg = TrainConfig.from_dict({**SMALL, "algo": "sac-her", "seed": 4, "backend": "sbx",
                                 "sac": {**SMALL["sac"], "rollout_actor": "numpy"}})
    run = tmp_path / "np"
    out = train(cfg, run, progress=False)
    assert [e["step"] for e in out["evaluations"]] == [150, 300]
    model = _native_sbx(cfg, run / "final_model.sbx.zip")
    assert model.rollout_actor == "numpy" and not hasattr(model, "_numpy_actor")  # the cache is not saved
    env = IiwaReachEnv(task_config=cfg.task_config())
    try:
        obs, _ = env.reset(seed=1)
    finally:
        env.close()
    batch = {k: np.repeat(v[None], 20000, axis=0) for k, v in obs.items()}
    np.random.seed(0)
    pre = np.arctanh(np.clip(sbx_backend.numpy_explore(model, batch), -0.999999, 0.999999))
    flat = model.policy.prepare_obs(batch)[0][:1]
    dist = model.policy.actor_state.apply_fn(model.policy.actor_state.params, flat).distribution
    loc, scale = np.asarray(dist.loc)[0], np.asarray(dist.stddev())[0]
    np.testing.assert_allclose(pre.mean(axis=0), loc, atol=4 * scale.max() / np.sqrt(20000) + 1e-4)
    np.testing.assert_allclose(pre.std(axis=0), scale, rtol=0.03)
    one = model.predict(obs, deterministic=False)[0]  # one unbatched observation, as a rollout asks
    assert one.shape == (7,) and np.all(np.abs(one) <= 1)
    cached = model._numpy_actor[1][0][0].copy()
    model.policy.actor_state = model.policy.actor_state.replace(
        params=__import__("jax").tree_util.tree_map(lambda p: p + 1.0, model.policy.actor_state.params))
    model.predict(obs, deterministic=False)
    np.testing.assert_allclose(model._numpy_actor[1][0][0], cached + 1.0, rtol=1e-6)  # the copy followed
    cfg.steps = 450
    more = train(cfg, run, resume=True, progress=False)
    assert [e["step"] for e in more["evaluations"]] == [150, 300, 450]


def test_sbx_keeps_its_compilations_on_disk_unless_told_not_to(tmp_path):
    """``IIWA_RL_JAX_CACHE``: XLA's compilations of an SBX model land there (a later run
    loads them); ``off`` writes nothing."""
    pytest.importorskip("sbx", reason="the sbx extra is not installed (pip install '.[sbx]')")
    code = ("from stable_baselines3.common.vec_env import DummyVecEnv\n"
            "from iiwa_rl_policy.training import sbx_backend\n"
            "from iiwa_rl_sim.env import IiwaReachEnv\n"
            "SAC = sbx_backend.sac_class()\n"
            "m = SAC('MultiInputPolicy', DummyVecEnv([lambda: IiwaReachEnv()]), policy_kwargs=dict(net_arch=[8]), seed=0)\n"
            "m.predict(m.env.reset(), deterministic=True)\n")
    for case, setting, expect_files in (("on", "cache", True), ("off", "off", False)):
        where = tmp_path / case  # HOME and the working directory: the default cache would land here
        where.mkdir()
        env = {**os.environ, "PYTHONPATH": str(REPO), "HOME": str(where),
               "IIWA_RL_JAX_CACHE": str(where / setting) if setting != "off" else "off"}
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env,
                             cwd=where)
        assert res.returncode == 0, res.stderr[-2000:]
        written = [p for p in where.rglob("*") if p.is_file()]
        assert bool(written) == expect_files, written
        assert all(p.is_relative_to(where / "cache") for p in written), written
