"""How much of a model's miss is the randomization: its deterministic Stage-3 episodes (run on)
under its own physics, with every link at its nominal mass, and with nothing drawn at all
(nominal masses, damping and gains, no latency, no delay, no observation noise).

    python experiments/probes/clean_physics.py MODEL.zip [EPISODES=30] [SEED=8100]
"""

import sys
from pathlib import Path

import torch

from iiwa_rl_policy.study.robustness import Condition, evaluate_condition
from iiwa_rl_policy.study.targets import DWELL_STEPS
from iiwa_rl_policy.training.models import evaluation_policy

NOMINAL_MASS = {"mass_scale_range": (1.0, 1.0)}
VARIANTS = (
    Condition("own", "probe"),
    Condition("mass_x1", "probe", sim=lambda s: NOMINAL_MASS),
    Condition("clean", "probe",
              sim=lambda s: {**NOMINAL_MASS, "damping_scale_range": (1.0, 1.0), "actuator_gain_range": (1.0, 1.0),
                             "latency_range": (0.0, 0.0)},
              task=lambda t: {"obs_noise_std": (0.0, 0.0), "action_delay_range": (0, 0)}),
)

torch.set_num_threads(1)
policy, cfg = evaluation_policy(Path(sys.argv[1]))
n = int(sys.argv[2]) if len(sys.argv) > 2 else 30
seed = int(sys.argv[3]) if len(sys.argv) > 3 else 8100
for condition in VARIANTS:
    r, _, _ = evaluate_condition(policy, cfg, condition, n, seed, DWELL_STEPS)
    print(f"{condition.name} touch {r.success_rate:.2f} stops {r.safety_stops} hold {r.hold_fraction:.2f} "
          f"final med {r.final_distance_median:.3f} p95 {r.final_distance_p95:.3f} settled {r.ee_speed_settled:.3f}",
          flush=True)
