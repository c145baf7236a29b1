"""Joint speeds a model's episodes show in the angles (Δq · policy_hz) beside the speeds the
simulator reports, each over the R820 caps: `python experiments/scripts/moved_speeds.py MODEL` (5 Stage-3
episodes, seeds 2000-2004, 200 steps, termination off). Measured the per-joint clamp leak of
2026-12-20 (docs/FIDELITY.md "Joint limits")."""
import sys, numpy as np, torch
torch.set_num_threads(1)
from pathlib import Path
from iiwa_rl_policy.training.models import evaluation_policy
from iiwa_rl_policy.training.trainer import make_env
from iiwa_rl_sim.config import IIWA14_R820_VELOCITY_LIMITS as V
policy, cfg = evaluation_policy(Path(sys.argv[1]))
env = make_env(cfg, 3); e = env.unwrapped; e.terminate_on_success=False
mx=np.zeros(7); state=np.zeros(7)
for ep in range(5):
    o,_=env.reset(seed=2000+ep); sim=e.sim; prev=sim.joint_state()[0]
    for t in range(200):
        o,r,te,tr,i=env.step(policy(o)); q,qd=sim.joint_state(); mx=np.maximum(mx,np.abs(q-prev)*60); state=np.maximum(state,np.abs(qd)); prev=q
print('moved/cap', np.round(mx/np.array(V),2), 'reported/cap', np.round(state/np.array(V),2))
