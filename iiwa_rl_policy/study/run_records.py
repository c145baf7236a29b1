"""Every run of a study accounted for: each (group, seed) read from its folder
(``DIR/<profile>/<algo>/seed<N>/evaluations.json``, the layout of :mod:`iiwa_rl_policy.study.spec`)
into a :class:`RunRecord` with its status and the paper's per-run metrics.

A run is *complete* when it has an evaluation at every multiple of its evaluation period
up to the study's budget; only complete runs enter means, stds, tests and curves. Any
other run is listed with its status — ``missing`` (no run folder), ``incomplete: step X of
Y``, ``unreadable`` or ``mismatch`` (its evaluations.json names another algorithm or seed)
— and never averaged.

Per run (the paper's metrics, :mod:`iiwa_rl_policy.training.metrics`): final success = mean of
the last 5 evaluations' success; convergence step = the first evaluation from which 3
consecutive evaluations are ≥ 0.8; return = mean of the last 5 evaluations' mean_return.

Pure: numpy and PyYAML (no simulator).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from iiwa_rl_policy.study.spec import Group, Study, spec_of
from iiwa_rl_policy.training.config import EvalConfig
from iiwa_rl_policy.training.metrics import convergence_step, final_success

#: Evaluations averaged for final success and final return (the paper's last five).
LAST = 5
#: Convergence: ``CONSECUTIVE`` evaluations in a row at or above ``THRESHOLD``.
THRESHOLD, CONSECUTIVE = 0.8, 3


@dataclass
class RunRecord:
    """What the report knows about one (group, seed) run."""

    group: str
    seed: int
    path: str  # the run folder
    status: str  # complete | incomplete | missing | unreadable | mismatch
    note: str  # one line for the tables, e.g. "incomplete: step 120,000 of 300,000"
    eval_freq: int
    expected_evaluations: int
    evaluations: list[dict] = field(default_factory=list)  # those at steps <= the budget
    last_step: int = 0
    final_success: float | None = None  # 0..1
    convergence_step: int | None = None
    final_return: float | None = None
    best_success: float | None = None
    best_step: int | None = None
    best_model: str | None = None  # path of best_model.zip if present
    train_time_s: float | None = None  # the trainer's wall-clock over all its resumes (evaluations.json)

    @property
    def complete(self) -> bool:
        return self.status == "complete"

    def summary(self) -> dict:
        """The record without the evaluation list (for table3.json)."""
        d = asdict(self)
        d["evaluations"] = len(self.evaluations)
        return d


def _eval_freq(run_dir: Path) -> tuple[int, str]:
    """The run's evaluation period from its config.yaml (the TrainConfig default if absent)."""
    cfg = run_dir / "config.yaml"
    default = EvalConfig().freq
    if not cfg.is_file():
        return default, f"no config.yaml: evaluation period taken as {default:,}"
    try:
        freq = int(((yaml.safe_load(cfg.read_text()) or {}).get("evaluation") or {}).get("freq", default))
    except (yaml.YAMLError, TypeError, ValueError, AttributeError):
        return default, f"config.yaml unreadable: evaluation period taken as {default:,}"
    return freq, ""


def load_run(group: Group, seed: int, study_dir: Path, steps: int) -> RunRecord:
    """Read ``DIR/<profile>/<algo>/seed<N>/evaluations.json`` and classify the run."""
    run_dir = spec_of(group, seed, steps).dir(study_dir)
    freq, freq_note = _eval_freq(run_dir)
    expected = steps // freq
    rec = RunRecord(group.name, seed, str(run_dir), "missing", "missing: no run folder", freq, expected)
    if not run_dir.is_dir():
        return rec
    best = run_dir / "best_model.zip"
    rec.best_model = str(best) if best.is_file() else None
    ev_path = run_dir / "evaluations.json"
    if not ev_path.is_file():
        rec.status, rec.note = "incomplete", f"incomplete: no evaluation yet (step 0 of {steps:,})"
        return rec
    try:
        data = json.loads(ev_path.read_text())
        history = sorted(data["evaluations"], key=lambda e: e["step"])
        _ = [(int(e["step"]), float(e["success_rate"]), float(e["mean_return"])) for e in history]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        rec.status, rec.note = "unreadable", f"unreadable: evaluations.json: {type(exc).__name__}: {exc}"
        return rec
    wrong = [f"{k}={data.get(k)!r} (expected {v!r})" for k, v in (("algo", group.algo), ("seed", seed))
             if data.get(k) != v]
    if wrong:
        rec.status, rec.note = "mismatch", "mismatch: evaluations.json has " + ", ".join(wrong)
        return rec
    within = [e for e in history if e["step"] <= steps]
    beyond = [e for e in history if e["step"] > steps]
    rec.evaluations = within
    wall = data.get("wall_time_s")
    rec.train_time_s = float(wall) if is_number(wall) else None
    rec.last_step = int(within[-1]["step"]) if within else 0
    have = {int(e["step"]) for e in within}
    want = [freq * k for k in range(1, expected + 1)]
    gaps = [s for s in want if s not in have]
    notes = [n for n in (freq_note,) if n]
    if beyond:
        notes.append(f"{len(beyond)} evaluations after step {steps:,} not used (run went to {int(beyond[-1]['step']):,})")
    if not gaps:
        rec.status = "complete"
        extra = len(within) - expected
        if extra:
            notes.append(f"{extra} evaluations off the {freq:,}-step grid also used")
    elif rec.last_step < steps:
        rec.status = "incomplete"
        notes.insert(0, f"incomplete: step {rec.last_step:,} of {steps:,}")
    else:
        rec.status = "incomplete"
        shown = ", ".join(f"{s:,}" for s in gaps[:5]) + (" ..." if len(gaps) > 5 else "")
        notes.insert(0, f"incomplete: no evaluation at step {shown}")
    rec.note = "; ".join(notes) if notes else "complete"
    if within:
        rec.final_success = final_success(within, LAST)
        rec.convergence_step = convergence_step(within, THRESHOLD, CONSECUTIVE)
        rec.final_return = float(np.mean([e["mean_return"] for e in within[-LAST:]]))
        top = max(within, key=lambda e: (e["success_rate"], e["mean_return"]))
        rec.best_success, rec.best_step = float(top["success_rate"]), int(top["step"])
    return rec


def load_runs(study: Study, study_dir: Path) -> dict[str, list[RunRecord]]:
    """Every (group, seed) of the study, in the study's order."""
    return {g.name: [load_run(g, s, Path(study_dir), study.steps) for s in g.seeds] for g in study.groups}


def is_number(v: Any) -> bool:
    """An int or a float, not a bool (a JSON number)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


__all__ = ["CONSECUTIVE", "LAST", "THRESHOLD", "RunRecord", "is_number", "load_run", "load_runs"]
