"""A model's deterministic Stage-3 episodes, run on to the time limit (its own physics, true
state): per episode the start distance, the closest approach, the final distance, the goal and
the final EE, the last |action|, the smallest margin of any joint to its position limit, the
safety stop and the joint-physics-steps the effort limiter bounded. Shows whether the misses
stall short, leave, or touch and drift back.

    python experiments/probes/closest_approach.py MODEL.zip [EPISODES=20] [SEED=7100]
"""

import sys
from pathlib import Path

import numpy as np
import torch

from iiwa_rl_policy.training.evaluation import run_episode
from iiwa_rl_policy.training.models import evaluation_policy
from iiwa_rl_policy.training.trainer import make_env

torch.set_num_threads(1)
policy, cfg = evaluation_policy(Path(sys.argv[1]))
n = int(sys.argv[2]) if len(sys.argv) > 2 else 20
seed = int(sys.argv[3]) if len(sys.argv) > 3 else 7100
env = make_env(cfg, 3)
lo, hi = env.sim.lower_limits, env.sim.upper_limits
try:
    for k in range(n):
        rec = run_episode(env, policy, seed=seed + k)
        goal = env.goal
        q, _ = env.sim.joint_state()
        margin = np.minimum(q - lo, hi - q)
        d0, dmin = np.linalg.norm(rec.ee[0] - goal), rec.distances.min()
        print(f"seed {seed + k}: d0 {d0:.2f} min {dmin:.3f} final {rec.distances[-1]:.3f} touch {dmin <= 0.05} "
              f"stop {rec.safety_stop} goal {np.round(goal, 2)} ee {np.round(rec.ee[-1], 2)} "
              f"|a| {np.abs(rec.actions[-1]).max():.2f} min margin {margin.min():.2f} (j{int(np.argmin(margin)) + 1}) "
              f"lim {rec.limited}")
finally:
    env.close()
