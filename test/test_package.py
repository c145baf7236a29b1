"""Packaging: console scripts, the ros2-run layout in the venv, and a colcon build."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

ROS_EXECUTABLES = {
    "iiwa_rl_sim": "sim_node",
    "iiwa_rl_policy": "policy_node",
    "iiwa_rl_curriculum": "curriculum_node",
}


def run(cmd, **kw):
    kw.setdefault("timeout", 300)
    return subprocess.run(cmd, capture_output=True, text=True, **kw)


def test_iiwa_rl_env_info_console_script(bin_dir):
    exe = bin_dir / "iiwa-rl"
    assert exe.exists(), "iiwa-rl not installed: run scripts/setup.sh"
    out = run([str(exe), "env-info", "--json"])
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    assert [j["name"] for j in info["joints"]] == [f"lbr_iiwa_joint_{i}" for i in range(1, 8)]
    assert info["ee_link"] == "lbr_iiwa_link_7"
    assert len(info["home_pose_rad"]) == 7 and len(info["home_ee_position_m"]) == 3
    text = run([str(exe), "env-info"])
    assert text.returncode == 0 and "lbr_iiwa_joint_7" in text.stdout


def test_rollout_console_script_json(bin_dir):
    out = run([str(bin_dir / "iiwa-rl"), "rollout", "--policy", "zero", "--episodes", "1", "--json"])
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    for key in ("success_rate", "mean_closest_approach", "frac_at_velocity_cap", "frac_at_joint_limit"):
        assert key in res


def test_bad_cli_input_gives_one_line_error(bin_dir):
    out = run([str(bin_dir / "iiwa-rl"), "rollout", "--episodes", "0"])
    assert out.returncode == 2 and "error" in out.stderr and "Traceback" not in out.stderr
    out = run([str(bin_dir / "iiwa-rl"), "rollout", "--sim", "joint_damping=-1"])
    assert out.returncode == 2 and "joint_damping" in out.stderr and "Traceback" not in out.stderr
    out = run([str(bin_dir / "iiwa-rl"), "rollout", "--sim", "no_such_setting=1"])
    assert out.returncode == 2 and "no_such_setting" in out.stderr


def _check_ros2_run_layout(prefix: Path) -> None:
    """What `ros2 run PKG EXE` resolves: the package marker, then <prefix>/lib/PKG/EXE."""
    for pkg, exe in ROS_EXECUTABLES.items():
        marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / pkg
        assert marker.is_file(), f"missing ament marker {marker}"
        path = prefix / "lib" / pkg / exe
        assert path.is_file() and os.access(path, os.X_OK), f"missing executable {path}"
        assert (prefix / "share" / pkg / "package.xml").is_file()


def test_venv_is_an_ament_prefix_with_ros2_run_layout():
    _check_ros2_run_layout(Path(sys.prefix))


@pytest.mark.skipif(shutil.which("colcon", path=str(Path(sys.executable).parent)) is None,
                    reason="colcon not installed (pip install .[colcon])")
def test_colcon_build_gives_ros2_run_layout(tmp_path):
    ws = tmp_path / "ws"
    src = ws / "src" / "iiwa_rl"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
        ".git", ".venv*", "build", "install", "log", "runs", "models", "__pycache__", "*.egg-info"))
    env = dict(os.environ)
    venv = sys.prefix
    env.update(
        AMENT_PREFIX_PATH=venv, CMAKE_PREFIX_PATH=venv, COLCON_HOME=str(ws / ".colcon"),
        COLCON_LOG_PATH=str(ws / "log"), PATH=str(Path(sys.executable).parent) + os.pathsep + env["PATH"],
    )
    colcon = str(Path(sys.executable).parent / "colcon")
    out = run([colcon, "build", "--base-paths", "src", "--build-base", "build", "--install-base", "install"],
              cwd=ws, env=env, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    prefix = ws / "install" / "iiwa_rl"
    if not prefix.exists():  # --merge-install layout
        prefix = ws / "install"
    _check_ros2_run_layout(prefix)
    assert (prefix / "share" / "iiwa_rl" / "package.xml").is_file()
    # the CLI installed by colcon runs from the install tree
    site = next(prefix.glob("lib/python3*/site-packages"))
    env["PYTHONPATH"] = str(site)
    cli = prefix / "lib" / "iiwa_rl" / "iiwa-rl"
    assert cli.is_file()
    info = run([sys.executable, str(cli), "env-info", "--json"], env=env, cwd=tmp_path)
    assert info.returncode == 0, info.stderr
    # the three ros2-run executables of the colcon install start (from the install tree)
    env["AMENT_PREFIX_PATH"] = str(prefix) + os.pathsep + venv
    for name in ("sim.yaml", "policy.yaml", "curriculum.yaml", "fastdds_loopback.xml"):
        assert (prefix / "share" / "iiwa_rl" / "config" / name).is_file()
    assert (prefix / "share" / "iiwa_rl" / "launch" / "iiwa_rl.launch.py").is_file()
    found = run([sys.executable, "-c", _PATHS], env=env, cwd=tmp_path)  # the install tree's share/ comes first
    assert found.returncode == 0 and found.stdout.split()[0] == str(prefix / "share" / "iiwa_rl"), found
    _check_executables_start(prefix, env)


def _start_until(argv, env, marker: str, timeout: float = 90.0):
    """Start ``argv`` (loopback DDS, fresh domain) and read its output until ``marker``."""
    import select
    import time

    from iiwa_rl_sim.ros import dds, launcher

    proc = launcher.start(argv, dds.fresh_domain_id(), env=env)
    seen, deadline = "", time.monotonic() + timeout
    while marker not in seen:
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"{argv[1]}: no {marker!r} within {timeout:g} s:\n{seen}")
        ready, _, _ = select.select([proc.stdout], [], [], 1.0)
        if ready:
            line = proc.stdout.readline()
            if not line:
                break
            seen += line
    return proc, seen


def _check_executables_start(prefix: Path, env: dict) -> None:
    """Each installed executable starts (and stops cleanly on SIGINT); a bad model exits 2."""
    import signal

    for pkg, exe in ROS_EXECUTABLES.items():
        path = str(prefix / "lib" / pkg / exe)
        extra = ["--ros-args", "-p", "policy:=scripted"] if exe == "policy_node" else []
        proc, seen = _start_until([sys.executable, path, *extra], env, "ready")
        assert proc.poll() is None, seen
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=30)
        assert proc.returncode == 0, seen + rest
    proc, seen = _start_until([sys.executable, str(prefix / "lib/iiwa_rl_policy/policy_node"), "--model", "/no/such.zip"],
                              env, "error")
    rest, _ = proc.communicate(timeout=30)
    assert proc.returncode == 2 and "model file not found" in seen + rest


_PATHS = ("from iiwa_rl_sim import paths; from iiwa_rl_sim.ros.dds import profile_path; "
          "print(paths.data_dir(), paths.config_dir(), paths.bundled_model(), profile_path(), sep='\\n')")


@pytest.mark.parametrize("layout", ["installed", "source"])
def test_package_files_resolve_from_any_working_directory(tmp_path, layout):
    """One way to the package's files: the regular install's ``<prefix>/share/iiwa_rl`` (the
    venv, started elsewhere, nothing on PYTHONPATH) and the checkout an editable install or
    PYTHONPATH imports; never the working directory (here an empty one with a decoy)."""
    (tmp_path / "config").mkdir()  # a decoy: the working directory is not where the files are
    (tmp_path / "config" / "fastdds_loopback.xml").write_text("<dds/>")
    env = dict(os.environ)
    if layout == "installed":
        env.pop("PYTHONPATH", None)
        where = Path(sys.prefix) / "share" / "iiwa_rl"
    else:
        env["PYTHONPATH"] = str(REPO)
        where = REPO
    out = run([sys.executable, "-c", _PATHS], cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [str(where), str(where / "config"),
                                  str(where / "models" / "curriculum_sac_her_deploy" / "best_model.zip"),
                                  str(where / "config" / "fastdds_loopback.xml")]


def test_venv_executables_start():
    _check_executables_start(Path(sys.prefix), dict(os.environ))


def test_launch_file_is_valid_python_with_a_launch_description():
    import ast

    src = (REPO / "launch" / "iiwa_rl.launch.py").read_text()
    tree = ast.parse(src)  # no `launch` on PyPI: check syntax and shape without importing it
    names = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in names
    for exe in ROS_EXECUTABLES.values():
        assert f'executable="{exe}"' in src
    for cfg in ("sim.yaml", "curriculum.yaml", "policy.yaml", "fastdds_loopback.xml"):
        assert cfg in src
