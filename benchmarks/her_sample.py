"""HER sampling cost, SB3's two-pass HerReplayBuffer.sample against our one-pass
GoalTerminalHerReplayBuffer.sample, side by side in one run, on the same buffer: 100k
transitions in 200-step episodes, in a 500k buffer (the paper's sizes) and in a full 100k
buffer (the fast configs' size), one torch thread. Batches of 256 (SB3's SAC, one update)
and 1024 (SBX at 4 gradient steps samples them all at once). Each figure: the min over 5
rounds of 200 calls, rounds of the two alternating. Then a profile of the one-pass sample.
Run: .venv/bin/python benchmarks/her_sample.py"""
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the source tree, not an installed copy

import numpy as np
import torch

torch.set_num_threads(1)
from stable_baselines3 import HerReplayBuffer  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

from iiwa_rl_policy.training.her import GoalTerminalHerReplayBuffer  # noqa: E402
from iiwa_rl_sim.env import IiwaReachEnv  # noqa: E402

env = DummyVecEnv([lambda: IiwaReachEnv()])


def filled(capacity, n=100_000):
    buf = GoalTerminalHerReplayBuffer(capacity, env.observation_space, env.action_space, env, device="cpu",
                                      n_sampled_goal=4, goal_selection_strategy="future")
    rng = np.random.default_rng(0)
    obs = {k: rng.normal(size=(1,) + v.shape).astype(np.float32) for k, v in env.observation_space.spaces.items()}
    info = [{"penalty": 0.0, "TimeLimit.truncated": False}]
    for i in range(n):
        buf.add(obs, obs, rng.uniform(-1, 1, (1, 7)).astype(np.float32), np.array([-1.0]), np.array([i % 200 == 199]), info)
    return buf


def per_call_ms(fn, batch, calls=200):
    t0 = time.perf_counter()
    for _ in range(calls):
        fn(batch)
    return (time.perf_counter() - t0) / calls * 1000


for capacity in (500_000, 100_000):
    buf = filled(capacity)
    two_pass = lambda b: HerReplayBuffer.sample(buf, b)  # noqa: E731
    for batch in (256, 1024):
        for f in (two_pass, buf.sample):
            f(batch)
        sb3, ours = [], []
        for _ in range(5):
            sb3.append(per_call_ms(two_pass, batch))
            ours.append(per_call_ms(buf.sample, batch))
        print(f"buffer {capacity:>7,} ({'full' if buf.full else f'{buf.pos:,} stored'}), batch {batch:>4}: "
              f"SB3 two-pass {min(sb3):.3f} ms, one-pass {min(ours):.3f} ms, {min(sb3) / min(ours):.2f}x")

import cProfile  # noqa: E402
import pstats  # noqa: E402

pr = cProfile.Profile()
pr.enable()
for _ in range(300):
    buf.sample(1024)
pr.disable()
pstats.Stats(pr).sort_stats("cumtime").print_stats(12)
