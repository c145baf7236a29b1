"""Benchmark: our full training loop against the bare SAC update it is built on.

Not a test. In one run:
  1. the full loop: ``Trainer`` with the default profile (env, HER sampling, curriculum,
     evaluation every ``--eval-freq`` steps with 30 episodes, checkpoints, logging) over
     ``--steps`` env steps, of which ``learning_starts`` are random (no update);
  2. the floor: the same SAC (same nets, batch 256, HER buffer) doing bare
     ``model.train(gradient_steps=1)`` calls on the buffer the run filled;
and prints env steps/s and the overhead ratio loop / (updates x bare update cost).
Target <= 1.15x. Evaluation is scaled with the steps (default: one evaluation of 30
episodes per 10,000 steps, as in a real run).

Usage: .venv/bin/python benchmarks/train_throughput.py [--steps 10000] [--threads 1]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run against this checkout

from iiwa_rl_policy.training.config import TrainConfig, profile_path  # noqa: E402
from iiwa_rl_policy.training.trainer import Trainer  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--eval-freq", type=int, default=10_000)
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    ap.add_argument("--updates", type=int, default=2000, help="bare updates timed for the floor")
    args = ap.parse_args()
    cfg = TrainConfig.load(profile_path("default"), steps=args.steps, seed=0, torch_threads=args.threads)
    cfg.evaluation.freq = args.eval_freq
    cfg.checkpoint_freq = args.eval_freq
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, Path(tmp) / "run", progress=False)
        model = trainer.start()
        t0 = time.perf_counter()
        trainer.learn()
        loop = time.perf_counter() - t0
        n_updates = (args.steps - cfg.sac.learning_starts) * cfg.sac.gradient_steps // cfg.sac.train_freq
        model.train(gradient_steps=50, batch_size=cfg.sac.batch_size)  # warm-up
        t0 = time.perf_counter()
        for _ in range(args.updates):
            model.train(gradient_steps=1, batch_size=cfg.sac.batch_size)
        bare = (time.perf_counter() - t0) / args.updates
        evals = len(trainer.state.history)
        trainer.close()
    floor = n_updates * bare
    print(f"torch threads: {args.threads}")
    print(f"bare SAC update (batch {cfg.sac.batch_size}, nets {cfg.sac.net_arch}, HER buffer): {bare * 1e3:.2f} ms")
    print(f"full loop: {args.steps} env steps ({n_updates} updates, {evals} evaluations of "
          f"{cfg.evaluation.episodes} episodes) in {loop:.1f} s = {args.steps / loop:.1f} env steps/s")
    print(f"update floor: {floor:.1f} s -> overhead ratio {loop / floor:.3f}x (target <= 1.15x)")
    print(f"projected 300k-step run: {300_000 / (args.steps / loop) / 60:.0f} min")


if __name__ == "__main__":
    main()
