"""One model's deterministic Stage-3 episodes, run on to the time limit, step by step:
distance to the goal, EE speed, the largest |action| and joint speed / R820 limit, on the
true state. Shows what an arm does after its first touch (stays, drifts, leaves).

    python experiments/probes/episode_trace.py MODEL.zip [EPISODES=3] [SEED=900] [EVERY=10]
"""

import sys
from pathlib import Path

import numpy as np
import torch

from iiwa_rl_policy.training.models import evaluation_policy
from iiwa_rl_policy.training.evaluation import run_episode
from iiwa_rl_policy.training.trainer import make_env
from iiwa_rl_sim.config import IIWA14_R820_VELOCITY_LIMITS

torch.set_num_threads(1)
model = Path(sys.argv[1])
episodes, seed, every = (int(a) for a in (sys.argv[2:] + ["3", "900", "10"][len(sys.argv) - 2:])[:3])
policy, cfg = evaluation_policy(model)
env = make_env(cfg, 3)
hz = cfg.sim_config().policy_hz
limits = np.array(IIWA14_R820_VELOCITY_LIMITS)
try:
    for k in range(episodes):
        rec = run_episode(env, policy, seed=seed + k)
        speed = np.linalg.norm(np.diff(rec.ee, axis=0), axis=1) * hz
        ratio = np.abs(rec.qd[1:]) / limits
        touch = int(np.argmax(rec.distances <= 0.05)) if (rec.distances <= 0.05).any() else None
        print(f"episode seed {seed + k}: {len(rec.distances)} steps, first touch at step {touch}, "
              f"stop: {rec.safety_stop}")
        print("  step  dist_m  ee_m/s  max|a|  max qd/lim (joint)")
        for i in range(0, len(rec.distances), every):
            j = int(np.argmax(ratio[i]))
            print(f"  {i:4d}  {rec.distances[i]:.3f}   {speed[i]:.3f}   {np.abs(rec.actions[i]).max():.2f}   "
                  f"{ratio[i, j]:.2f} ({j + 1})")
finally:
    env.close()
