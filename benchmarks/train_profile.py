"""Where a training run's wall time goes: cProfile of one ``iiwa-rl train`` run (not CI).

    .venv/bin/python benchmarks/train_profile.py [--config experiments/screening/fast_g.yaml]
        [--seed 799] [--steps 4000] [--top 25] [--sort tottime|cumtime]

Prints the wall time and the functions by their own time. The figures quoted in
docs/benchmarks.md and results/fast/README.md (the `fast` screening: HER sampling 2.5 ms per update round, SBX
``predict`` 0.9 ms per step, ≈ 20 s of XLA compilation) come from the defaults here
(2026-12-18, one core, the other busy).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from iiwa_rl_policy.cli.main import main as cli  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default=str(REPO / "experiments/screening/fast_g.yaml"))
    p.add_argument("--seed", type=int, default=799)
    p.add_argument("--steps", type=int, default=4000)
    p.add_argument("--top", type=int, default=25)
    p.add_argument("--sort", default="tottime", choices=["tottime", "cumtime"],
                   help="own time (default) or time including callees")
    args = p.parse_args()
    with tempfile.TemporaryDirectory(prefix="iiwa-rl-profile-") as out:
        argv = ["train", "--config", args.config, "--seed", str(args.seed), "--steps", str(args.steps),
                "--out", out, "--no-progress"]
        prof = cProfile.Profile()
        t0 = time.perf_counter()
        prof.enable()
        rc = cli(argv)
        prof.disable()
        print(f"wall {time.perf_counter() - t0:.1f} s for iiwa-rl {' '.join(argv)} (exit {rc})")
    pstats.Stats(prof).sort_stats(args.sort).print_stats(args.top)
    return 0 if rc == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
