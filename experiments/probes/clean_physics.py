"""How much of a model's miss is the randomization: its deterministic Stage-3 episodes (run on)
under its own physics, with every link at its nominal mass, and with nothing drawn at all
(nominal masses, damping and gains, no latency, no delay, no observation noise).

    python experiments/probes/clean_physics.py MODEL.zip [EPISODES=30] [SEED=8100]
"""
import sys, dataclasses, numpy as np, torch
from pathlib import Path
from iiwa_rl_policy.training.models import evaluation_policy
from iiwa_rl_policy.training.evaluation import evaluate
from iiwa_rl_sim.env import IiwaReachEnv
torch.set_num_threads(1)
policy, cfg = evaluation_policy(Path(sys.argv[1]))
n = int(sys.argv[2]) if len(sys.argv) > 2 else 30
seed = int(sys.argv[3]) if len(sys.argv) > 3 else 8100
sim, task = cfg.sim_config(), cfg.task_config()
variants = {"own": (sim, task),
            "mass_x1": (dataclasses.replace(sim, mass_scale_range=(1.0, 1.0)), task),
            "clean": (dataclasses.replace(sim, mass_scale_range=(1.0, 1.0), damping_scale_range=(1.0, 1.0), actuator_gain_range=(1.0, 1.0), latency_range=(0.0, 0.0)),
                      dataclasses.replace(task, obs_noise_std=(0.0, 0.0), action_delay_range=(0, 0)))}
for name, (s, t) in variants.items():
    env = IiwaReachEnv(s, t, stage=t.num_stages, terminate_on_success=False)
    r = evaluate(env, policy, n, seed); env.close()
    print(name, f"touch {r.success_rate:.2f} stops {r.safety_stops} hold {r.hold_fraction:.2f} final med {r.final_distance_median:.3f} p95 {r.final_distance_p95:.3f} settled {r.ee_speed_settled:.3f}", flush=True)
