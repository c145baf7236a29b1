"""``iiwa-rl study run/status`` on tiny real runs: start, skip, resume after a kill, move a
run with another config aside, the local and the Ray backends; the robustness runner."""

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

from iiwa_rl_policy.study.run_state import status
from iiwa_rl_policy.study.runner import plan, run_study
from iiwa_rl_policy.study.spec import Study, StudyError

#: every run tiny: 200 steps, evaluations and checkpoints every 100
TINY = {
    "task": {"max_episode_steps": 40},
    "sac": {"learning_starts": 50, "buffer_size": 2000, "batch_size": 32, "net_arch": [32, 32]},
    "evaluation": {"freq": 100, "episodes": 1},
    "checkpoint_freq": 100,
}


def _study(tmp_path: Path, steps: int = 200, groups=None, name: str = "tiny") -> Path:
    data = {
        "name": name,
        "steps": steps,
        "groups": groups or [
            {"name": "A", "algo": "curriculum-sac-her", "profile": "default", "seeds": [1]},
            {"name": "B", "algo": "ddpg", "profile": "default", "seeds": [2]},
        ],
        "comparisons": [["A", "B"]] if groups is None else [],
        "overrides": TINY,
    }
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_study_file_is_validated(tmp_path):
    Study.load(Path(__file__).resolve().parents[1] / "config" / "studies" / "paper.yaml")  # the shipped one
    bad = [
        ({"groups": []}, "no groups"),
        ({"groups": [{"name": "A", "algo": "ppo", "profile": "default", "seeds": [1]}]}, "algo"),
        ({"groups": [{"name": "A", "algo": "ddpg", "profile": "nope", "seeds": [1]}]}, "no training profile"),
        ({"groups": [{"name": "A", "algo": "ddpg", "profile": "default", "seeds": [1, 1]}]}, "twice"),
        ({"steps": -3, "groups": [{"name": "A", "algo": "ddpg", "profile": "default", "seeds": [1]}]}, "steps"),
        ({"colour": 1, "groups": []}, "unknown key"),
    ]
    for data, match in bad:
        with pytest.raises(StudyError, match=match):
            Study.from_dict(data)
    p = tmp_path / "broken.yaml"
    p.write_text("groups: [\n")
    with pytest.raises(StudyError, match="not valid YAML"):
        Study.load(p)


def test_local_backend_start_skip_and_move_aside(tmp_path):
    path = _study(tmp_path)
    root = tmp_path / "study"
    messages = []
    summary = run_study(path, root, jobs=2, report=messages.append)
    assert summary == {"default/curriculum-sac-her/seed1": "exit 0", "default/ddpg/seed2": "exit 0"}, messages
    # the ledger says when each run was queued, launched and ended, as it happened
    ledger = json.loads((root / "ledger.json").read_text())["entries"]
    for key in summary:
        mine = [e for e in ledger if e["run"] == key]
        assert [e["action"] for e in mine] == ["queued (start)", "start", "exit 0"], mine
        assert mine[0]["time"] <= mine[1]["time"] <= mine[2]["time"]
    study = Study.load(path)
    for spec in study.runs():
        st = status(spec, root)
        assert st.state == "done" and st.step == 200
        ev = json.loads((spec.dir(root) / "evaluations.json").read_text())
        assert [e["step"] for e in ev["evaluations"]] == [100, 200]
        cfg = yaml.safe_load((spec.dir(root) / "config.yaml").read_text())
        assert cfg["seed"] == spec.seed and cfg["steps"] == 200 and cfg["sac"]["net_arch"] == [32, 32]
        assert cfg["algo"] == spec.algo
    # run again: nothing to do, both skipped
    assert [a for _, a in plan(study, root)] == ["skip", "skip"]
    assert run_study(path, root, jobs=2, report=messages.append) == {k: "skip" for k in summary}
    # a run whose stored config differs from the study's is moved aside, never mixed in
    cfg_file = study.runs()[1].dir(root) / "config.yaml"
    cfg = yaml.safe_load(cfg_file.read_text())
    cfg["sac"]["gamma"] = 0.9
    cfg_file.write_text(yaml.safe_dump(cfg))
    assert status(study.runs()[1], root).state == "stale"
    assert [a for _, a in plan(study, root)] == ["skip", "restart"]
    summary = run_study(path, root, jobs=1, report=messages.append)
    assert summary["default/ddpg/seed2"] == "exit 0" and summary["default/curriculum-sac-her/seed1"] == "skip"
    aside = [p for p in (root / "default" / "ddpg").glob("seed2.stale-*") if p.is_dir()]
    assert len(aside) == 1
    assert yaml.safe_load((aside[0] / "config.yaml").read_text())["sac"]["gamma"] == 0.9  # kept, not deleted
    ledger = json.loads((root / "ledger.json").read_text())["entries"]
    assert any(e["action"] == "moved aside" for e in ledger)
    # another study file in the same directory is refused
    other = _study(tmp_path, steps=300, name="other")
    with pytest.raises(StudyError, match="another study"):
        run_study(other, root, jobs=1, report=messages.append)
    # the same runs with more robustness groups: accepted, the stored copy follows, nothing retrains
    more = yaml.safe_load(path.read_text())
    more["robustness"] = {"groups": ["A", "B"], "episodes": 5, "seed": 3}
    path.write_text(yaml.safe_dump(more))
    assert run_study(path, root, jobs=1, report=messages.append) == {k: "skip" for k in summary}
    assert Study.load(root / "study.yaml").robustness_groups == ("A", "B")
    assert any("robustness changed" in m for m in messages)


def test_a_killed_run_resumes_and_is_not_started_twice(tmp_path):
    path = _study(tmp_path, steps=400, groups=[{"name": "A", "algo": "sac-her", "profile": "default", "seeds": [3]}])
    root = tmp_path / "study"
    study = Study.load(path)
    spec = study.runs()[0]
    # start the run by hand (as scripts/train_queue.sh would) and kill it after its first checkpoint
    from iiwa_rl_policy.study.runner import train_command

    root.mkdir()
    (root / "study.yaml").write_text(path.read_text())
    proc = subprocess.Popen(train_command(spec, root, resume=False), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        ckpt = spec.dir(root) / "checkpoint" / "state.json"
        while not ckpt.is_file():
            assert proc.poll() is None and time.monotonic() < deadline, "no checkpoint"
            time.sleep(0.2)
        # while it runs, the study sees it and does not start it again
        assert plan(study, root) == [(spec, "running")]
        assert status(spec, root).state == "running"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    st = status(spec, root)
    assert st.state == "partial" and 100 <= st.step < 400
    assert plan(study, root) == [(spec, "resume")]
    assert run_study(path, root, jobs=1, report=lambda m: None) == {spec.key: "exit 0"}
    ev = json.loads((spec.dir(root) / "evaluations.json").read_text())
    assert [e["step"] for e in ev["evaluations"]] == [100, 200, 300, 400]  # nothing lost, nothing twice
    ledger = json.loads((root / "ledger.json").read_text())["entries"]
    assert [e["action"] for e in ledger if e["run"] == spec.key] == ["queued (resume)", "resume", "exit 0"]


def test_ray_backend_finishes_a_two_run_study(tmp_path):
    pytest.importorskip("ray", reason="Ray is the optional extra .[ray] (scripts/setup.sh installs it)")
    path = _study(tmp_path)
    root = tmp_path / "study"
    summary = run_study(path, root, jobs=2, backend="ray", report=lambda m: None)
    assert summary == {"default/curriculum-sac-her/seed1": "exit 0", "default/ddpg/seed2": "exit 0"}
    assert all(status(s, root).state == "done" for s in Study.load(path).runs())
    ledger = json.loads((root / "ledger.json").read_text())["entries"]
    assert sorted(e["action"] for e in ledger) == sorted(["queued (start)", "start", "running", "exit 0"] * 2)
    assert all(e["where"].startswith("ray node ") for e in ledger if e["action"] == "running")


def test_ray_two_nodes_a_lost_worker_and_its_run_resumes_on_the_head(tmp_path):
    """A Ray cluster of two nodes on 127.0.0.1 (a head and a worker, one CPU each; every
    socket its processes listen on is on loopback): each node takes a run; the worker is
    killed (its raylet) once its run has a checkpoint. The run's trainer dies
    with it (no orphan trains on), the task is retried on the head, which resumes the run
    from its checkpoint: both runs finish, every evaluation once, and the ledger names the
    nodes and the resume. Only the raylet is killed: its worker processes live on, orphaned,
    and must notice it."""
    pytest.importorskip("ray", reason="Ray is the optional extra .[ray] (scripts/setup.sh installs it)")
    import threading

    import psutil
    from ray.cluster_utils import Cluster

    from iiwa_rl_policy.study.locks import LOCK

    groups = [{"name": "A", "algo": "sac-her", "profile": "default", "seeds": [1]},
              {"name": "B", "algo": "sac-her", "profile": "default", "seeds": [2]}]
    path = _study(tmp_path, steps=1500, groups=groups)
    root = tmp_path / "study"
    node = dict(num_cpus=1, node_ip_address="127.0.0.1")
    cluster = Cluster(initialize_head=True, head_node_args=dict(**node, include_dashboard=False,
                                                                 ray_client_server_port=None))
    try:
        worker = cluster.add_node(**node)
        cluster.wait_for_nodes()
        listening = [c.laddr.ip for p in psutil.process_iter() if p.name() in ("raylet", "gcs_server")
                     for c in p.net_connections("tcp") if c.status == psutil.CONN_LISTEN]
        assert listening and all(ip in ("127.0.0.1", "::ffff:127.0.0.1") for ip in listening), listening
        out: dict = {}
        runner = threading.Thread(target=lambda: out.update(
            run_study(path, root, jobs=2, backend="ray", address=cluster.address, report=lambda m: None)))
        runner.start()
        specs = Study.load(path).runs()
        deadline = time.monotonic() + 300
        on_worker = None
        while on_worker is None:
            assert time.monotonic() < deadline, "the worker node never checkpointed a run"
            for spec in specs:
                lock = json.loads((spec.dir(root) / LOCK).read_text()) if (spec.dir(root) / LOCK).is_file() else {}
                if worker.node_id.startswith(lock.get("where", "-").removeprefix("ray node ")) and \
                        (spec.dir(root) / "checkpoint" / "state.json").is_file():
                    on_worker, trainer = spec, lock["pid"]
            time.sleep(0.2)
        os.kill(worker.all_processes["raylet"][0].process.pid, signal.SIGKILL)  # the worker's raylet only
        deadline = time.monotonic() + 30
        while psutil.pid_exists(trainer) and psutil.Process(trainer).status() != psutil.STATUS_ZOMBIE:
            assert time.monotonic() < deadline, "the lost node's trainer trains on"
            time.sleep(0.2)
        runner.join(timeout=600)
        assert not runner.is_alive()
    finally:
        cluster.shutdown()
    assert out == {s.key: "exit 0" for s in specs}
    for spec in specs:
        ev = json.loads((spec.dir(root) / "evaluations.json").read_text())
        assert [e["step"] for e in ev["evaluations"]] == list(range(100, 1501, 100))  # nothing lost, nothing twice
    ledger = json.loads((root / "ledger.json").read_text())["entries"]
    mine = [e for e in ledger if e["run"] == on_worker.key]
    assert [e["action"] for e in mine] == ["queued (start)", "start", "running",
                                           "resume (the earlier attempt was lost)", "exit 0"], mine
    assert mine[2]["where"] != mine[3]["where"]  # another node resumed it


def test_study_status_cli(tmp_path):
    path = _study(tmp_path)
    root = tmp_path / "study"
    cli = [sys.executable, "-m", "iiwa_rl_policy"]
    out = subprocess.run([*cli, "study", "status", str(root)], capture_output=True, text=True)
    assert out.returncode == 2 and "not a study directory" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    root.mkdir()
    (root / "study.yaml").write_text(path.read_text())
    out = subprocess.run([*cli, "study", "status", str(root), "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    assert [(r["run"], r["state"], r["step"]) for r in rows] == [
        ("default/curriculum-sac-her/seed1", "left", 0), ("default/ddpg/seed2", "left", 0)]


def test_study_run_only_the_selected_runs(tmp_path):
    """``--only PATTERN``: the matching runs train, the others are left as they are; a
    pattern that matches no run is one line, exit 2, before anything starts."""
    path = _study(tmp_path)
    root = tmp_path / "study"
    cli = [sys.executable, "-m", "iiwa_rl_policy", "study", "run", str(path), "--dir", str(root), "--jobs", "1",
           "--no-robustness"]
    out = subprocess.run([*cli, "--only", "paper/*"], capture_output=True, text=True)
    assert out.returncode == 2 and "matches no run" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not root.exists()
    out = subprocess.run([*cli, "--only", "default/ddpg/*"], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    study = Study.load(path)
    assert [status(spec, root).state for spec in study.runs()] == ["left", "done"]
    assert not study.runs()[0].dir(root).exists()


def test_study_robustness_cli_on_the_runs_finished_so_far(tmp_path):
    """``iiwa-rl study robustness``: the suite on each finished run of the robustness groups,
    once (a result newer than its model is kept); an unknown directory is one line, exit 2."""
    path = _study(tmp_path, groups=[{"name": "A", "algo": "curriculum-sac-her", "profile": "default", "seeds": [1]}])
    data = yaml.safe_load(path.read_text())
    data["robustness"] = {"groups": ["A"], "episodes": 1, "seed": 3}
    path.write_text(yaml.safe_dump(data))
    root = tmp_path / "study"
    cli = [sys.executable, "-m", "iiwa_rl_policy", "study", "robustness", str(path), "--dir", str(root)]
    out = subprocess.run(cli, capture_output=True, text=True)
    assert out.returncode == 2 and "not a study directory" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert run_study(path, root, jobs=1, report=lambda m: None) == {"default/curriculum-sac-her/seed1": "exit 0"}
    # a model another live process is scoring is skipped; once that process is gone its lock is taken over
    lock = root / "robustness" / "default" / "curriculum-sac-her" / "seed1.json.lock"
    lock.parent.mkdir(parents=True)
    other = subprocess.Popen(["sleep", "60"])
    try:
        lock.write_text(json.dumps({"pid": other.pid}))
        out = subprocess.run(cli, capture_output=True, text=True)
        assert out.returncode == 0 and f"in flight in pid {other.pid}" in out.stdout, out.stdout + out.stderr
        assert "0 new result" in out.stdout and not lock.with_name("seed1.json").exists()
    finally:
        other.kill()
        other.wait()
    out = subprocess.run(cli, capture_output=True, text=True)
    assert out.returncode == 0 and "1 new result" in out.stdout, out.stdout + out.stderr
    assert sorted(p.name for p in lock.parent.iterdir()) == ["seed1.json"]  # no lock, no temporary left
    res = json.loads((root / "robustness" / "default" / "curriculum-sac-her" / "seed1.json").read_text())
    assert res["run"] == "default/curriculum-sac-her/seed1" and len(res["conditions"]) > 10
    again = subprocess.run(cli, capture_output=True, text=True)
    assert again.returncode == 0 and "0 new result" in again.stdout, again.stdout


def test_robustness_runner_on_a_tiny_model(tmp_path):
    """Every condition runs and is reported; the perturbations change what the arm does."""
    from iiwa_rl_policy.study.robustness import CONDITIONS, FAMILIES, robustness, select
    from iiwa_rl_policy.training.config import TrainConfig

    cfg = TrainConfig.from_dict({"task": {"max_episode_steps": 30}})
    rng = np.random.default_rng(0)
    w = rng.normal(0, 0.3, (7, 17))
    policy = lambda obs: np.tanh(w @ obs["observation"])  # noqa: E731  a fixed, deterministic controller
    res = robustness(policy, cfg, select(None), episodes=2, seed=5)
    rows = {r["name"]: r for r in res["conditions"]}
    assert list(rows) == [c.name for c in CONDITIONS] and {r["family"] for r in rows.values()} == set(FAMILIES)
    assert res["dwell_steps"] == 30
    for r in rows.values():
        for k in ("first_touch_success", "dwell_success", "inside_at_limit", "chatter_max", "mean_final_distance_runon"):
            assert 0.0 <= r[k] <= 10.0, (r["name"], k)
    assert rows["nominal"]["sim"] == {} and rows["nominal"]["task"] == {}
    assert rows["mass_x0.5"]["sim"] == {"mass_scale_range": [0.45, 0.55]}
    assert rows["goal_box_x1.5"]["task"]["stage_half_extents"][-1] == pytest.approx([0.15, 0.45, 0.225])
    # a perturbation reaches the physics: the same controller ends elsewhere
    nominal = rows["nominal"]["mean_final_distance_runon"]
    assert rows["mass_x0.5"]["mean_final_distance_runon"] != nominal
    assert rows["action_delay_1"]["mean_final_distance_runon"] != nominal
    with pytest.raises(ValueError, match="unknown robustness condition"):
        select(["mass_x9"])


def test_robustness_cli_json(tiny_model, tmp_path):
    """``iiwa-rl robustness`` on a saved SB3 model with its config beside it."""
    model = tmp_path / "m.zip"
    model.write_bytes(Path(tiny_model).read_bytes())
    (tmp_path / "m.config.yaml").write_text(yaml.safe_dump({"task": {"max_episode_steps": 20}}))
    out = subprocess.run([sys.executable, "-m", "iiwa_rl_policy", "robustness", str(model), "--episodes", "1",
                          "--conditions", "nominal,gain_x0.8", "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert [c["name"] for c in data["models"][0]["conditions"]] == ["nominal", "gain_x0.8"]
    bad = subprocess.run([sys.executable, "-m", "iiwa_rl_policy", "robustness", str(model), "--conditions", "nope"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_local_backend_counts_runs_of_another_process(tmp_path):
    """A run trained by another process holds one of the K slots until it ends."""
    from iiwa_rl_policy.study.backends import LocalBackend
    from iiwa_rl_policy.study.locks import LOCK
    from iiwa_rl_policy.study.spec import RunSpec

    other = tmp_path / "other"
    other.mkdir()
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(3)"])
    (other / LOCK).write_text(json.dumps({"pid": sleeper.pid}))
    spec = RunSpec("A", "ddpg", "default", 1, 10)
    marker = tmp_path / "started"
    argv = [sys.executable, "-c", f"open({str(marker)!r}, 'w').write('x')"]
    t0 = time.monotonic()
    LocalBackend(1, busy=[other], poll_s=0.1).run_all([(spec, argv, tmp_path / "run", tmp_path / "run.log")],
                                                       lambda m: None)
    sleeper.wait()
    assert marker.is_file() and time.monotonic() - t0 >= 2.5  # waited for the other run's slot


def test_deploy_targets_check_on_known_figures():
    """Each target met or missed exactly at its bound; a missing figure misses; every
    perturbed condition is judged by its hold, its final distance and its safety stops."""
    from types import SimpleNamespace

    from iiwa_rl_policy.study.targets import NOMINAL_TARGETS, ROBUST_FINAL_DISTANCE, ROBUST_HOLD, check

    good = dict(success_rate=0.98, dwell_success_rate=0.95, hold_fraction=0.97, ee_speed_settled=0.05,
                final_distance_median=0.01, final_distance_p95=0.025, chatter_max=0.05, mean_ee_speed_at_reach=0.5,
                speed_limit_ratio=1.0, torque_limit_ratio=1.0, limiter_share=0.05, safety_stops=0)
    robust = dict(hold_fraction=ROBUST_HOLD, final_distance_median=ROBUST_FINAL_DISTANCE, safety_stops=0)
    verdicts = check({"nominal": SimpleNamespace(**good), "mass_at_0.5": SimpleNamespace(**robust)})
    assert [v.target for v in verdicts] == [t.name for t in NOMINAL_TARGETS] + ["hold", "final_distance", "safety_stops"]
    assert all(v.met for v in verdicts), [v for v in verdicts if not v.met]
    for field, worse in [("success_rate", 0.97), ("dwell_success_rate", 0.94), ("hold_fraction", None),
                         ("ee_speed_settled", 0.051), ("final_distance_median", 0.0101), ("final_distance_p95", 0.026),
                         ("chatter_max", 0.051), ("mean_ee_speed_at_reach", 0.51), ("speed_limit_ratio", 1.01),
                         ("torque_limit_ratio", float("nan")), ("limiter_share", 0.051), ("safety_stops", 1)]:
        missed = [v for v in check({"nominal": SimpleNamespace(**{**good, field: worse})}) if not v.met]
        assert len(missed) == 1 and missed[0].value != missed[0].bound, (field, missed)
    delay = [v for v in check({"nominal": SimpleNamespace(**good),
                               "action_delay_1": SimpleNamespace(hold_fraction=0.18, final_distance_median=0.3,
                                                                 safety_stops=2)})
             if v.condition == "action_delay_1"]
    assert [(v.target, v.met, v.value) for v in delay] == [("hold", False, 0.18), ("final_distance", False, 0.3),
                                                           ("safety_stops", False, 2.0)]
    assert delay[0].bound == ROBUST_HOLD and delay[1].bound == ROBUST_FINAL_DISTANCE
    with pytest.raises(ValueError, match="nominal"):
        check({"mass_at_0.5": SimpleNamespace(hold_fraction=1.0)})


def test_deploy_conditions_fix_one_factor_of_the_models_own_physics():
    """``deploy`` is selected by name only; its mass conditions fix every link at ×0.5 / ×1.5
    / ×2.0 of the URDF's mass (not half the training range), the gains at ×0.7 / ×1.3, the
    delay at one and two steps; the observation noise doubles the model's own; the rest keep
    the model's own ranges."""
    from iiwa_rl_policy.study.robustness import CONDITIONS, DEPLOY_CONDITIONS, select
    from iiwa_rl_policy.training.config import TrainConfig

    assert select(["deploy"]) == list(DEPLOY_CONDITIONS) and select(["mass_at_0.5"]) == [DEPLOY_CONDITIONS[1]]
    assert select(None) == list(CONDITIONS) and not {"mass_at_0.5", "mass_at_1.5"} & {c.name for c in CONDITIONS}
    assert [c.name for c in DEPLOY_CONDITIONS] == ["nominal", "mass_at_0.5", "mass_at_1.5", "mass_at_2", "action_delay_1",
                                                   "action_delay_2", "latency_0_5ms", "obs_noise_x2", "gain_at_0.7",
                                                   "gain_at_1.3"]
    cfg = TrainConfig.from_dict({"sim": {"mass_scale_range": [0.5, 1.5], "mass_scale_per_link": True,
                                         "actuator_gain_range": [0.8, 1.2]}, "task": {"obs_noise_std": [0.01, 0.08]}})
    by = {c.name: c.configs(cfg.sim_config(), cfg.task_config()) for c in DEPLOY_CONDITIONS}
    assert by["mass_at_0.5"][0].mass_scale_range == (0.5, 0.5) and by["mass_at_1.5"][0].mass_scale_range == (1.5, 1.5)
    assert by["mass_at_2"][0].mass_scale_range == (2.0, 2.0)
    assert by["mass_at_0.5"][0].actuator_gain_range == (0.8, 1.2)  # the other randomization stays on
    assert by["gain_at_0.7"][0].actuator_gain_range == (0.7, 0.7) and by["gain_at_0.7"][0].mass_scale_range == (0.5, 1.5)
    assert by["gain_at_1.3"][0].actuator_gain_range == (1.3, 1.3)
    assert by["action_delay_1"][1].action_delay_range == (1, 1) and by["action_delay_2"][1].action_delay_range == (2, 2)
    assert by["latency_0_5ms"][0].latency_range == (0.0, 0.005)
    assert by["obs_noise_x2"][1].obs_noise_std == (0.02, 0.16)  # twice the model's own, at least twice (0.01, 0.05)
    assert by["nominal"][1].obs_noise_std == (0.01, 0.08)


def test_deploy_check_cli(tiny_model, tmp_path):
    """``iiwa-rl deploy-check``: every deploy condition evaluated, one verdict per target, exit 1
    when a target is missed (a 200-step model misses them); text mode ends with the count."""
    model = tmp_path / "m.zip"
    model.write_bytes(Path(tiny_model).read_bytes())
    (tmp_path / "m.config.yaml").write_text(yaml.safe_dump({"task": {"max_episode_steps": 20}}))
    cli = [sys.executable, "-m", "iiwa_rl_policy", "deploy-check", str(model), "--episodes", "1"]
    out = subprocess.run(cli + ["--json"], capture_output=True, text=True)
    assert out.returncode == 1, out.stderr
    data = json.loads(out.stdout)
    assert [c["name"] for c in data["conditions"]][:3] == ["nominal", "mass_at_0.5", "mass_at_1.5"]
    assert data["conditions"][1]["sim"] == {"mass_scale_range": [0.5, 0.5]}
    assert len(data["targets"]) == 12 + 9 * 3 and data["met"] is False  # nominal 12; hold, distance, stops per condition
    assert not data["targets"][0]["met"]  # first-touch success of a 200-step model
    text = subprocess.run(cli, capture_output=True, text=True)
    assert text.returncode == 1 and text.stdout.strip().splitlines()[-1].endswith("deploy targets"), text.stdout
    assert "misses" in text.stdout.strip().splitlines()[-1]
    told = subprocess.run(cli + ["--json", "--controller-knows-load"], capture_output=True, text=True)
    assert told.returncode == 1 and json.loads(told.stdout)["controller_knows_load"] is True, told.stderr
    assert json.loads(told.stdout)["conditions"][1]["sim"] == {"mass_scale_range": [0.5, 0.5]}  # the same conditions
