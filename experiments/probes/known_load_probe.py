"""Why the fixed-mass conditions break a deploy model: its controller's model is the nominal
arm. With every link at ×f, the gravity compensation and the mass matrix (the damping's and the
model-based limiter's) are off by the factor f unless the controller is told the load
(``sim.controller_knows_load``: its model takes the arm's actual masses, as a KUKA controller
with its load data configured). This probe runs ``iiwa-rl deploy-check``'s fixed-mass
conditions (``mass_at_F``) twice, through the same evaluation: with the model's own controller
and with ``controller_knows_load`` on. The policy is the same.

    python experiments/probes/known_load_probe.py MODEL.zip [EPISODES=100] [SEED=777001] [FACTORS=0.5,1.5,2]
"""

import dataclasses
import sys
from pathlib import Path

import torch

from iiwa_rl_policy.study.robustness import evaluate_condition, select
from iiwa_rl_policy.study.targets import DWELL_STEPS
from iiwa_rl_policy.training.models import evaluation_policy

torch.set_num_threads(1)
model = Path(sys.argv[1])
episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 100
seed = int(sys.argv[3]) if len(sys.argv) > 3 else 777001
factors = [float(x) for x in (sys.argv[4] if len(sys.argv) > 4 else "0.5,1.5,2").split(",")]
policy, cfg = evaluation_policy(model)
told_cfg = dataclasses.replace(cfg, sim={**cfg.sim, "controller_knows_load": True})
print(f"{model}: {episodes} episodes per row, seed {seed}")
for f, condition in zip(factors, select([f"mass_at_{f:g}" for f in factors])):
    for told, train_cfg in ((False, cfg), (True, told_cfg)):
        r, _, _ = evaluate_condition(policy, train_cfg, condition, episodes, seed, DWELL_STEPS)
        print(f"  mass x{f:g}, controller model {'told the load' if told else 'nominal     '}: first touch "
              f"{r.success_rate:.2f}  stops {r.safety_stops}  hold {r.hold_fraction if r.hold_fraction is None else round(r.hold_fraction, 3)}  "
              f"final median {r.final_distance_median:.3f} m  settled {r.ee_speed_settled:.3f} m/s  "
              f"limiter {r.limiter_share:.3f}", flush=True)
