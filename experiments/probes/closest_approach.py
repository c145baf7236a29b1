"""A model's deterministic Stage-3 episodes, run on to the time limit (its own physics, true
state): per episode the start distance, the closest approach, the final distance, the goal and
the final EE, the last |action|, the smallest margin of any joint to its position limit, the
safety stop and the joint-physics-steps the effort limiter bounded. Shows whether the misses
stall short, leave, or touch and drift back.

    python experiments/probes/closest_approach.py MODEL.zip [EPISODES=20] [SEED=7100]
"""
import sys, numpy as np, torch
from pathlib import Path
from iiwa_rl_policy.training.models import evaluation_policy
from iiwa_rl_policy.training.trainer import make_env
torch.set_num_threads(1)
policy, cfg = evaluation_policy(Path(sys.argv[1]))
n = int(sys.argv[2]) if len(sys.argv) > 2 else 20
seed = int(sys.argv[3]) if len(sys.argv) > 3 else 7100
env = make_env(cfg, 3)
lo, hi = env.sim.lower_limits, env.sim.upper_limits
for k in range(n):
    obs, _ = env.reset(seed=seed + k); env.terminate_on_success = False
    goal = obs["desired_goal"].copy(); d0 = np.linalg.norm(env.sim.ee_position() - goal)
    dists, lim0 = [], env.sim.limited_steps
    while True:
        a = np.asarray(policy(obs)); obs, r, te, tr, info = env.step(a); dists.append(info["distance"])
        if te or tr: break
    q, qd = env.sim.joint_state()
    margin = np.minimum(q - lo, hi - q)
    dmin = min(dists); touch = dmin <= 0.05
    print(f"seed {seed+k}: d0 {d0:.2f} min {dmin:.3f} final {dists[-1]:.3f} touch {touch} stop {info.get('safety_stop')} "
          f"goal {np.round(goal,2)} ee {np.round(env.sim.ee_position(),2)} |a| {np.abs(a).max():.2f} "
          f"min margin {margin.min():.2f} (j{int(np.argmin(margin))+1}) lim {(env.sim.limited_steps-lim0)}")
