"""HER sampling cost: GoalTerminalHerReplayBuffer.sample(256) on a 100k-transition buffer
(500k capacity, the paper's sizes), one thread; min of 5 rounds of 200 samples, then a
profile. Run: .venv/bin/python benchmarks/her_sample.py"""
import time, numpy as np, torch
torch.set_num_threads(1)
from stable_baselines3.common.vec_env import DummyVecEnv
from iiwa_rl_sim.env import IiwaReachEnv
from iiwa_rl_policy.training.her import GoalTerminalHerReplayBuffer
env = DummyVecEnv([lambda: IiwaReachEnv()])
buf = GoalTerminalHerReplayBuffer(500_000, env.observation_space, env.action_space, env, device="cpu", n_sampled_goal=4, goal_selection_strategy="future")
rng = np.random.default_rng(0)
N = 100_000
obs = {k: rng.normal(size=(1,)+v.shape).astype(np.float32) for k, v in env.observation_space.spaces.items()}
t=0
for i in range(N):
    done = (i % 200) == 199
    buf.add(obs, obs, rng.uniform(-1,1,(1,7)).astype(np.float32), np.array([-1.0]), np.array([done]), [{"penalty":0.0, "TimeLimit.truncated": False}])
for _ in range(50): buf.sample(256, None)
ts=[]
for _ in range(5):
    t0=time.perf_counter()
    for _ in range(200): buf.sample(256, None)
    ts.append((time.perf_counter()-t0)/200*1000)
print("sample ms", min(ts), ts)
import cProfile, pstats
pr=cProfile.Profile(); pr.enable()
for _ in range(300): buf.sample(256, None)
pr.disable(); pstats.Stats(pr).sort_stats("cumtime").print_stats(18)
