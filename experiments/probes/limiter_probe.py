"""Stress the controller of a training config with an aggressive random command: how many of 10
Stage-3 episodes does the safety monitor stop, and how close do the joints come to their limits?

    python experiments/probes/limiter_probe.py CONFIG.yaml GAIN,KV14,KV57 [...]

GAIN: the Cartesian speed term's ee_speed_gain; KV14 / KV57: factors on the limiter's default
k_velocity for joints 1-4 / 5-7. The command is a <- clip(0.7 a + 0.6 U[-1, 1]) per policy step
(seeded, episodes seeded 100-109), 300 steps or a stop.
"""
import sys, numpy as np, dataclasses
sys.path.insert(0, str(__import__('pathlib').Path(__file__).resolve().parents[2]))
from iiwa_rl_policy.training.config import TrainConfig
from iiwa_rl_policy.training.trainer import make_env
from iiwa_rl_sim.config import DEFAULT_K_VELOCITY
base = TrainConfig.load(sys.argv[1])
for spec in sys.argv[2:]:
    gain, f14, f57 = (float(x) for x in spec.split(","))
    kv = [k * (f14 if i < 4 else f57) for i, k in enumerate(DEFAULT_K_VELOCITY)]
    cfg = dataclasses.replace(base, sim={**base.sim, "ee_speed_gain": gain, "k_velocity": kv})
    env = make_env(cfg, 3, terminate_on_success=False)
    rng = np.random.default_rng(0)
    stops, peaks, reasons = 0, [], []
    sim = env.unwrapped.sim
    lim = np.array(cfg.sim["joint_velocity_limits"])
    for ep in range(10):
        env.reset(seed=100+ep)
        a = np.zeros(7); pk = 0
        for t in range(300):
            a = np.clip(0.7*a + 0.6*rng.uniform(-1,1,7), -1, 1)
            o, r, term, trunc, info = env.step(a)
            q, qd = sim.joint_state(); pk = max(pk, float(np.max(np.abs(qd)/lim)))
            if info.get("safety_stop"): stops += 1; reasons.append(info["safety_stop"][:45]); break
        peaks.append(pk)
    print(f"ee gain {gain} kv x{f14} (1-4) x{f57} (5-7): stops {stops}/10, peak joint speed/limit median {np.median(peaks):.2f} max {max(peaks):.2f}", reasons[:3])
