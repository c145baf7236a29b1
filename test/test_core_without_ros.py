"""The pure core must import and run with rclpy made unimportable."""

import subprocess
import sys

CORE_MODULES = [
    "iiwa_rl_sim",
    "iiwa_rl_sim.config",
    "iiwa_rl_sim.simulator",
    "iiwa_rl_sim.task",
    "iiwa_rl_sim.observation",
    "iiwa_rl_sim.env",
    "iiwa_rl_sim.env_core",
    "iiwa_rl_curriculum.scheduler",
    "iiwa_rl_sim.kinematics",
    "iiwa_rl_policy.training.rollout",
    "iiwa_rl_policy.training.config",
    "iiwa_rl_policy.model_config",
    "iiwa_rl_policy.cli.main",
    "iiwa_rl_sim.sim_params",
    "iiwa_rl_sim.command_gate",
    "iiwa_rl_sim.pacing",
    "iiwa_rl_sim.lockstep_wire",
    "iiwa_rl_sim.lockstep",
    "iiwa_rl_sim.params",
    "iiwa_rl_policy.policy_params",
    "iiwa_rl_curriculum.episodes",
    "iiwa_rl_policy.actor",
    "iiwa_rl_policy.model_zip",
    "iiwa_rl_policy.model_weights",
    "iiwa_rl_policy.scripted",
    "iiwa_rl_policy.action_grid",
    "iiwa_rl_sim.ros",
    "iiwa_rl_sim.ros.dds",
    "iiwa_rl_sim.ros.launcher",
    "iiwa_rl_policy.bag",
    "iiwa_rl_policy.cli.cmd_up",
    "iiwa_rl_policy.cli.run_stats",
    "iiwa_rl_policy.fileio",
    "iiwa_rl_policy.training.ros_node_params",
]

SCRIPT = """
import importlib, sys

class BlockROS:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('rclpy', 'rosidl_runtime_py', 'rclpy_message_converter'):
            raise ImportError('rclpy is blocked in this test')
        return None

sys.meta_path.insert(0, BlockROS())
try:
    import rclpy  # noqa
except ImportError:
    pass
else:
    raise SystemExit('blocker failed')
for m in {modules!r}:
    importlib.import_module(m)
import numpy as np
from iiwa_rl_sim.env import IiwaReachEnv
env = IiwaReachEnv()
env.reset(seed=0)
env.step(np.zeros(7))
env.close()
from iiwa_rl_policy.cli.main import build_parser
build_parser()  # registers every subcommand module; none may import rclpy at import time
assert not any(k.split('.')[0] == 'rclpy' for k in sys.modules)
print('CORE-OK')
"""


def test_core_imports_and_runs_without_rclpy(subprocess_env):
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT.format(modules=CORE_MODULES)],
        capture_output=True, text=True, timeout=120, env=subprocess_env,
    )
    assert out.returncode == 0, out.stderr
    assert "CORE-OK" in out.stdout


THREADS_SCRIPT = """
import os, sys
import iiwa_rl_policy.cli.main  # the entry point sets the default before any subcommand loads torch
assert 'torch' not in sys.modules, 'the CLI entry point imported torch'
from iiwa_rl_policy.study.train_process import run_training  # noqa: F401 (a study's trainer env)
from iiwa_rl_policy.threads import THREAD_ENV
print(','.join(os.environ[v] for v in THREAD_ENV))
"""


def test_one_thread_by_default_and_the_users_setting_kept(subprocess_env):
    """``iiwa-rl`` runs torch and BLAS on one thread unless the environment chose a number."""
    def threads(**env):
        base = {k: v for k, v in subprocess_env.items() if k not in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
        out = subprocess.run([sys.executable, "-c", THREADS_SCRIPT], capture_output=True, text=True,
                             timeout=120, env={**base, **env})
        assert out.returncode == 0, out.stderr
        return out.stdout.strip()

    assert threads() == "1,1,1"
    assert threads(OMP_NUM_THREADS="3") == "3,1,1"
