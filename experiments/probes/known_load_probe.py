"""Why the fixed-mass conditions break a deploy model: its controller's model is the nominal
arm. With every link at ×f, the gravity compensation and the mass matrix (the damping's and the
model-based limiter's) are off by the factor f unless the controller is told the load
(``sim.controller_knows_load``: its model takes the arm's actual masses, as a KUKA controller
with its load data configured). This probe runs a model's deterministic Stage-3 episodes (run
on, its own physics) at each fixed factor twice: with the model's own controller (what
``iiwa-rl deploy-check`` measures) and with ``controller_knows_load`` on. The policy is the same.

    python experiments/probes/known_load_probe.py MODEL.zip [EPISODES=100] [SEED=777001] [FACTORS=0.5,1.5,2]
"""

import dataclasses
import sys
from pathlib import Path

import torch

from iiwa_rl_policy.training.evaluation import evaluate
from iiwa_rl_policy.training.models import evaluation_policy
from iiwa_rl_sim.env import IiwaReachEnv

torch.set_num_threads(1)
model = Path(sys.argv[1])
episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 100
seed = int(sys.argv[3]) if len(sys.argv) > 3 else 777001
factors = [float(x) for x in (sys.argv[4] if len(sys.argv) > 4 else "0.5,1.5,2").split(",")]
policy, cfg = evaluation_policy(model)
sim_cfg, task = cfg.sim_config(), cfg.task_config()
print(f"{model}: {episodes} episodes per row, seed {seed}")
for f in factors:
    for told in (False, True):
        sim = dataclasses.replace(sim_cfg, mass_scale_range=(f, f), controller_knows_load=told)
        env = IiwaReachEnv(sim, task, stage=task.num_stages, terminate_on_success=False)
        try:
            r = evaluate(env, policy, episodes, seed)
        finally:
            env.close()
        print(f"  mass x{f:g}, controller model {'told the load' if told else 'nominal     '}: first touch "
              f"{r.success_rate:.2f}  stops {r.safety_stops}  hold {r.hold_fraction if r.hold_fraction is None else round(r.hold_fraction, 3)}  "
              f"final median {r.final_distance_median:.3f} m  settled {r.ee_speed_settled:.3f} m/s  "
              f"limiter {r.limiter_share:.3f}", flush=True)
