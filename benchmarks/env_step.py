"""Benchmark: IiwaReach-v0 policy steps/s against the bare PyBullet calls it wraps.

Not a test. Prints, in one run:
  * the env's policy steps/s (random actions, resets included);
  * the cost of the same 4 raw PyBullet substeps + torque calls per policy step;
  * the overhead ratio env / raw (target <= 1.5x);
  * PandaReach-v3's steps/s for reference, if panda-gym is installed.

Usage: .venv/bin/python benchmarks/env_step.py [--steps 20000]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pybullet as p

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run against this checkout

import iiwa_rl_sim  # noqa: E402,F401
from iiwa_rl_sim.env import IiwaReachEnv  # noqa: E402


def bench_env(steps: int, seed: int = 0) -> tuple[float, list[bool]]:
    """Policy steps/s of the env under random actions; also returns where episodes ended."""
    env = IiwaReachEnv()
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(-1, 1, size=(steps, 7))
    ends = []
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        ends.append(term or trunc)
        if term or trunc:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return steps / dt, ends


def bench_raw(steps: int, ends: list[bool], seed: int = 0) -> float:
    """The same physics as :func:`bench_env` with bare PyBullet calls.

    A fresh env with the same seed replays the same torques and resets at the same
    steps (resets untimed), so the simulated motion — and the contact work it costs —
    is identical to the env run; only the 4 x (setJointMotorControlArray +
    stepSimulation) per policy step are timed.
    """
    env = IiwaReachEnv()
    env.reset(seed=seed)
    rid, joints, cid = env.sim.robot_id, env.sim.joint_indices, env.sim.client_id
    substeps = env.sim_config.substeps
    torques = (np.random.default_rng(seed).uniform(-1, 1, size=(steps, 7)) * env.sim_config.max_torque).tolist()
    elapsed = 0.0
    for tau, end in zip(torques, ends):
        t0 = time.perf_counter()
        for _ in range(substeps):
            p.setJointMotorControlArray(rid, joints, p.TORQUE_CONTROL, forces=tau, physicsClientId=cid)
            p.stepSimulation(physicsClientId=cid)
        elapsed += time.perf_counter() - t0
        if end:
            env.reset()
    env.close()
    return steps / elapsed


def bench_panda(steps: int) -> float | None:
    try:
        import gymnasium as gym
        import panda_gym  # noqa: F401
    except Exception:
        return None
    env = gym.make("PandaReach-v3")
    env.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return steps / dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    args = ap.parse_args()
    bench_env(500)  # warm-up
    env, ends = bench_env(args.steps)
    raw = bench_raw(args.steps, ends)
    print(f"IiwaReach-v0 env:        {env:9.0f} policy steps/s  ({1e6 / env:6.1f} us/step)")
    print(f"raw PyBullet 4 substeps: {raw:9.0f} policy steps/s  ({1e6 / raw:6.1f} us/step)")
    print(f"overhead ratio env/raw:  {raw / env:9.2f}x  (target <= 1.5x)")
    panda = bench_panda(min(args.steps, 5000))
    if panda is None:
        print("PandaReach-v3:           panda-gym not installed")
    else:
        print(f"PandaReach-v3 reference: {panda:9.0f} steps/s")


if __name__ == "__main__":
    main()
