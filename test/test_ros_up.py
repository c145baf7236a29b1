"""``iiwa-rl up`` end to end: three node processes, episodes, figures, no child left behind."""

import re
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from iiwa_rl_sim.ros.launcher import pid_alive

UP = [str(Path(sys.executable).parent / "iiwa-rl"), "up"]


def _children(text: str) -> dict[str, int]:
    return {name: int(pid) for name, pid in re.findall(r"started (\w+) \(pid (\d+)\)", text)}


@pytest.mark.timing  # the sim-rate bound (200-260 Hz) is wall clock
def test_up_runs_episodes_and_leaves_no_child(tmp_path):
    out = subprocess.run(
        # --hold 1: each episode lasts over 1 s, so the sim rate is measured after up's 1 s
        # warm-up (three bare reaches took 0.8 s: the rate then spans the start-up, 148 Hz once)
        UP + ["--scripted", "--episodes", "3", "--stage", "3", "--seed", "1", "--hold", "1", "--log-dir", str(tmp_path),
              "--record", str(tmp_path / "bag")],
        capture_output=True, text=True, timeout=180,
    )
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    kids = _children(text)
    assert set(kids) == {"sim", "curriculum", "policy", "recorder"}, text
    assert all(not pid_alive(pid) for pid in kids.values()), text
    assert "SCRIPTED" in text
    # the recorder closed its bag cleanly; the independent rosbags reader opens it
    from rosbags.rosbag2 import Reader

    with Reader(tmp_path / "bag") as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    for topic in ("/joint_states", "/ee_position", "/effort_controller/commands", "/curriculum/goal"):
        assert counts.get(topic, 0) > 0, counts
    assert len(re.findall(r"^episode +\d+: (SUCCESS|failure)", text, re.M)) == 3, text
    rate = float(re.search(r"success rate +([\d.]+)", text).group(1))
    assert rate >= 2 / 3, text  # the scripted controller reaches stage-3 goals
    assert re.search(r"mean time to goal +[\d.]+ s", text)
    sim_rate = float(re.search(r"sim rate +([\d.]+) Hz \(/joint_states as received here; target 240\)", text).group(1))
    assert 200 <= sim_rate <= 260, text  # after the warm-up, not over the start-up
    assert re.search(r"control loop +p50 [\d.]+ ms, p99 [\d.]+ ms", text), text
    for node in ("sim", "curriculum", "policy"):
        assert (tmp_path / f"{node}.log").stat().st_size > 0


def test_up_sigterm_stops_every_child(tmp_path):
    proc = subprocess.Popen(UP + ["--scripted", "--episodes", "1000", "--log-dir", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    seen, deadline = "", time.monotonic() + 120
    try:
        while "episode   1:" not in seen:
            assert time.monotonic() < deadline, f"no episode in 120 s:\n{seen}"
            ready, _, _ = select.select([proc.stdout], [], [], 1.0)
            if ready:
                line = proc.stdout.readline()
                assert line, f"iiwa-rl up ended early:\n{seen}"
                seen += line
        kids = _children(seen)
        assert len(kids) == 3 and all(pid_alive(p) for p in kids.values())
        proc.send_signal(signal.SIGTERM)
        rest, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, seen + rest
    assert "summary (interrupted)" in rest
    assert all(not pid_alive(p) for p in kids.values()), f"left behind: {kids}"


def test_up_rejects_a_missing_model():
    out = subprocess.run(UP + ["--model", "/nonexistent/model.zip"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "no such file" in out.stderr and "Traceback" not in out.stderr


def test_up_runs_a_sac_model(tmp_path, tiny_model):
    """The README's main path, with a model: the safe actor drives the arm through the stack,
    and the sim node runs the physics the model was trained with (its config beside it)."""
    model = tmp_path / "model" / tiny_model.name
    model.parent.mkdir()
    shutil.copy(tiny_model, model)
    model.with_name(model.stem + ".config.yaml").write_text(
        "algo: curriculum-sac-her\nprofile: paper\nsim: {gravity_compensation: true, ee_speed_limit: 0.45}\n")
    out = subprocess.run(UP + ["--model", str(model), "--episodes", "1", "--stage", "1", "--log-dir", str(tmp_path)],
                         capture_output=True, text=True, timeout=180)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert f"the SAC actor from {model}" in text and "SCRIPTED" not in text
    assert f"physics = as in training (the config beside {model.name})" in text
    sim_log = (tmp_path / "sim.log").read_text()
    # the paper's cap + the model's compensation and Cartesian limit
    assert "speed cap 100 rad/s, EE speed limit 0.45 m/s, gravity compensation on" in sim_log, sim_log
    assert len(re.findall(r"^episode +1: (SUCCESS|failure)", text, re.M)) == 1, text
    assert "policy sac" in text and "SAC actor 23 -> [64, 64] -> 7" in (tmp_path / "policy.log").read_text()
    assert all(not pid_alive(pid) for pid in _children(text).values())


def test_up_refuses_a_non_empty_record_dir_before_starting_anything(tmp_path):
    """``--record DIR`` into a folder that holds something: one line, exit 2, no node started."""
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "keep.txt").write_text("mine")
    out = subprocess.run(UP + ["--scripted", "--record", str(bag), "--log-dir", str(tmp_path / "logs")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stdout + out.stderr
    assert "not an empty directory" in out.stderr and "started" not in out.stdout
    assert (bag / "keep.txt").read_text() == "mine" and sorted(p.name for p in bag.iterdir()) == ["keep.txt"]


@pytest.mark.parametrize("layout", ["installed", "source"])
def test_up_runs_the_bundled_model_from_outside_the_checkout(tmp_path, layout):
    """From any working directory ``iiwa-rl up`` finds the bundled model (and the DDS
    profile): the venv's regular install (``<venv>/share/iiwa_rl``) and the source tree an
    editable install imports (``PYTHONPATH`` = the checkout, as the tests' own processes)."""
    import os

    from conftest import REPO

    env = dict(os.environ)
    if layout == "installed":
        env.pop("PYTHONPATH", None)
        where = Path(sys.prefix) / "share" / "iiwa_rl"
    else:
        where = REPO
    out = subprocess.run(UP + ["--episodes", "1", "--stage", "1", "--log-dir", str(tmp_path / "logs")],
                         capture_output=True, text=True, timeout=180, cwd=tmp_path, env=env)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert f"the SAC actor from {where / 'models' / 'curriculum_sac_her_deploy' / 'best_model.zip'}" in text, text
    assert "SCRIPTED" not in text and f"({where / 'config' / 'fastdds_loopback.xml'})" in text, text
