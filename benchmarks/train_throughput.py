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

Usage: .venv/bin/python benchmarks/train_throughput.py [--steps 10000] [--threads 1] [--backends sb3,sbx]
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


def run_loop(backend: str, steps: int, eval_freq: int, threads: int, updates: int) -> dict:
    """One full training loop of the default profile on ``backend``, then the bare update."""
    cfg = TrainConfig.load(profile_path("default"), steps=steps, seed=0, torch_threads=threads)
    cfg.backend = backend
    cfg.evaluation.freq = eval_freq
    cfg.checkpoint_freq = eval_freq
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(cfg, Path(tmp) / "run", progress=False)
        model = trainer.start()
        t0 = time.perf_counter()
        trainer.learn()
        loop = time.perf_counter() - t0
        n_updates = (steps - cfg.sac.learning_starts) * cfg.sac.gradient_steps // cfg.sac.train_freq
        model.train(gradient_steps=50, batch_size=cfg.sac.batch_size)  # warm-up
        t0 = time.perf_counter()
        for _ in range(updates):
            model.train(gradient_steps=1, batch_size=cfg.sac.batch_size)
        bare = (time.perf_counter() - t0) / updates
        evals = len(trainer.state.history)
        trainer.close()
    return {"backend": backend, "loop_s": loop, "bare_s": bare, "updates": n_updates, "evals": evals,
            "steps_per_s": steps / loop, "cfg": cfg}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--eval-freq", type=int, default=10_000)
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    ap.add_argument("--updates", type=int, default=2000, help="bare updates timed for the floor")
    ap.add_argument("--backends", default="sb3", help="comma-separated, run one after the other: sb3,sbx "
                    "prints the side-by-side ratio (same machine, same load)")
    args = ap.parse_args()
    results = [run_loop(b, args.steps, args.eval_freq, args.threads, args.updates) for b in args.backends.split(",")]
    print(f"threads: {args.threads} (torch; XLA for sbx)")
    for r in results:
        cfg = r["cfg"]
        floor = r["updates"] * r["bare_s"]
        print(f"[{r['backend']}] bare SAC update (batch {cfg.sac.batch_size}, nets {cfg.sac.net_arch}, HER buffer): "
              f"{r['bare_s'] * 1e3:.2f} ms")
        print(f"[{r['backend']}] full loop: {args.steps} env steps ({r['updates']} updates, {r['evals']} evaluations of "
              f"{cfg.evaluation.episodes} episodes) in {r['loop_s']:.1f} s = {r['steps_per_s']:.1f} env steps/s")
        print(f"[{r['backend']}] update floor: {floor:.1f} s -> overhead ratio {r['loop_s'] / floor:.3f}x")
        print(f"[{r['backend']}] projected 300k-step run: {300_000 / r['steps_per_s'] / 60:.0f} min")
    if len(results) > 1:
        ref = results[0]
        for r in results[1:]:
            print(f"side by side: {r['backend']} takes {ref['loop_s'] / r['loop_s']:.2f}x fewer seconds per env step "
                  f"than {ref['backend']} (target >= 1.6x)")


if __name__ == "__main__":
    main()
