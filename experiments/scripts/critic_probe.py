"""Does a model's critic still know what its policy is worth? For each model, deterministic
Stage-3 episodes (seeds SEED, SEED+1, ...): the critic's Q(s0, pi(s0)) at the start against
the discounted return the policy then gets, the range of Q over every visited state (with
reward -1 a step until success, Q is bounded by [-1/(1-gamma), 0]), and the share of action
components saturated (|a| > 0.99).

    PYTHONPATH=. .venv/bin/python experiments/scripts/critic_probe.py MODEL.zip [MODEL.zip ...] [--episodes 10] [--seed 5000000]

SAC and DDPG models (SB3 zips with their config beside them); SAC's Q is the smaller of its
two critics. Measured the DDPG+HER collapses of the paper study (results/paper/README.md).
"""
import argparse
from pathlib import Path

import numpy as np
import torch

torch.set_num_threads(1)

from iiwa_rl_policy.training.models import load_for_evaluation  # noqa: E402
from iiwa_rl_policy.training.trainer import make_env  # noqa: E402


def probe(path: Path, episodes: int, seed: int) -> str:
    model, cfg = load_for_evaluation(path)
    gamma = cfg.sac.gamma
    env = make_env(cfg, 3)
    q_start, returns, q_all, saturated, successes = [], [], [], [], 0
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        rewards = []
        while True:
            act, _ = model.predict(obs, deterministic=True)
            with torch.no_grad():
                o, _ = model.policy.obs_to_tensor(obs)
                q = min(float(x.item()) for x in model.critic(o, torch.as_tensor(act, dtype=torch.float32)[None]))
            if not rewards:
                q_start.append(q)
            q_all.append(q)
            saturated.append(float(np.mean(np.abs(act) > 0.99)))
            obs, r, term, trunc, info = env.step(act)
            rewards.append(float(r))
            if term or trunc:
                successes += bool(info.get("is_success", False))
                break
        returns.append(sum(r * gamma**k for k, r in enumerate(rewards)))
    q_all = np.array(q_all)
    return (f"{path}\n  success {successes}/{episodes}; Q(s0, pi(s0)) {np.mean(q_start):.4g} against a discounted "
            f"return of {np.mean(returns):.1f}; Q over visited states [{q_all.min():.4g}, {q_all.max():.4g}] "
            f"(bounds with gamma {gamma}: [{-1 / (1 - gamma):.0f}, 0]); saturated action components "
            f"{np.mean(saturated):.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="+", type=Path)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=5_000_000)
    args = ap.parse_args()
    for path in args.models:
        print(probe(path, args.episodes, args.seed), flush=True)


if __name__ == "__main__":
    main()
