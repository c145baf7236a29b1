"""The robustness suite (:mod:`.robustness`) on the best model of every finished run of a
study's robustness groups, each result written once to ``robustness/<profile>/<algo>/seed<N>.json``:
a result newer than its model is kept, a model another process is scoring (its lock) is
skipped, and a reader never sees half a result.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

from iiwa_rl_policy.fileio import atomic_write_json
from iiwa_rl_policy.study.locks import claim
from iiwa_rl_policy.study.run_state import is_finished
from iiwa_rl_policy.study.spec import Study, robustness_path


def run_robustness(study: Study, root: Path, report: Callable[[str], None] = print,
                   conditions: list[str] | None = None) -> list[Path]:
    """The robustness suite on the best model of every finished run of the robustness
    groups (skipping results newer than their model); returns the files written. Runs in
    this process with one torch thread, as every training run does (a second thread only
    fights the run on the other core)."""
    import torch

    from iiwa_rl_policy.study.robustness import robustness, select
    from iiwa_rl_policy.training.models import evaluation_policy

    torch.set_num_threads(1)

    written = []
    for gname in study.robustness_groups:
        for spec in [r for r in study.runs() if r.group == gname]:
            d = spec.dir(root)
            model = d / "best_model.zip"
            out = robustness_path(spec, root)
            if not is_finished(d, spec.steps) or not model.is_file():
                report(f"robustness: {spec.key} not finished, skipped")
                continue
            if out.is_file() and out.stat().st_mtime >= model.stat().st_mtime:
                continue
            out.parent.mkdir(parents=True, exist_ok=True)
            lock = out.with_name(out.name + ".lock")
            owner = claim(lock)
            if owner is not None:
                report(f"robustness: {spec.key} in flight in pid {owner}, skipped")
                continue
            try:
                policy, cfg = evaluation_policy(model)
                t0 = time.perf_counter()
                res = robustness(policy, cfg, select(conditions), study.robustness_episodes, study.robustness_seed)
                res = {"model": str(model), "run": spec.key, "group": gname, **res,
                       "wall_time_s": round(time.perf_counter() - t0, 1)}
                atomic_write_json(out, res)  # a reader never sees half a result
            finally:
                lock.unlink(missing_ok=True)
            written.append(out)
            report(f"robustness: {spec.key} -> {out}")
    return written


__all__ = ["run_robustness"]
