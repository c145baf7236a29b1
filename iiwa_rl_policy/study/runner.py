"""A study run to completion across interruptions: each run planned (start, resume,
skip, move aside), then trained locally (K processes) or on Ray (:mod:`.backends`).
The study file: :mod:`.spec`; the robustness suite on the finished runs: :mod:`.robustness_runs`.

A study directory holds::

    study.yaml                          the study file it was started with
    <profile>/<algo>/seed<N>/           one run (see iiwa_rl_policy.training.trainer)
    <profile>/<algo>/seed<N>.log        its output
    robustness/<profile>/<algo>/seed<N>.json   the robustness suite on its best model
    ledger.json                         which runs were queued, started, resumed, reused, moved
                                        aside, and how each ended, each with its time (UTC)

Rules, per run (:func:`plan`):

* no directory → **start** it;
* a directory whose ``config.yaml`` equals the config the study asks for → **resume**
  it from its checkpoint, or **skip** it when it has finished (``final_model.zip`` and
  the last evaluation at the budget) — a finished run from an earlier revision is
  *reused* this way, and the ledger says which revision made it;
* a directory whose config differs (another revision's defaults, another budget) is
  never mixed in: it is **moved aside** to ``seed<N>.stale-<time>/`` (nothing is
  deleted) and the run starts afresh.

Every run is the SB3 path of ``iiwa-rl train`` in its own process with one torch thread
(``OMP/MKL/OPENBLAS_NUM_THREADS=1`` too; :mod:`.train_process`). Pure Python, no rclpy.
"""

from __future__ import annotations

import fnmatch
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any, Callable

from iiwa_rl_policy.fileio import read_json
from iiwa_rl_policy.study.backends import LocalBackend, RayBackend
from iiwa_rl_policy.study.ledger import ledger_add
from iiwa_rl_policy.study.locks import lock_owner
from iiwa_rl_policy.study.run_state import config_matches, has_checkpoint, is_finished
from iiwa_rl_policy.study.spec import RunSpec, Study, StudyError
from iiwa_rl_policy.training.provenance import git_revision


# ---------------------------------------------------------------------- planning
def plan(study: Study, root: Path) -> list[tuple[RunSpec, str]]:
    """(run, action) with action in start | resume | skip | running | restart (stale)."""
    out = []
    for spec in study.runs():
        d = spec.dir(root)
        if not d.exists():
            out.append((spec, "start"))
        elif lock_owner(d):
            out.append((spec, "running"))
        elif not config_matches(d, spec.config()):
            out.append((spec, "restart"))
        elif is_finished(d, spec.steps):
            out.append((spec, "skip"))
        elif has_checkpoint(d):
            out.append((spec, "resume"))
        else:
            out.append((spec, "restart"))  # started but no checkpoint yet: nothing to keep
    return out


def move_aside(run_dir: Path) -> Path:
    stamp = time.strftime("%Y%m%dT%H%M%S")
    dest = run_dir.with_name(f"{run_dir.name}.stale-{stamp}")
    os.replace(run_dir, dest)
    log = run_dir.with_name(run_dir.name + ".log")
    if log.exists():
        os.replace(log, dest.with_name(dest.name + ".log"))
    return dest


def train_command(spec: RunSpec, root: Path, resume: bool, cli: list[str] | None = None) -> list[str]:
    """argv of one run: ``iiwa-rl train`` (``cli``: another install's, e.g. a snapshot)."""
    base = list(cli) if cli else [sys.executable, "-m", "iiwa_rl_policy"]
    out = str(spec.dir(root))
    if resume:
        return [*base, "train", "--resume", "--out", out, "--no-progress"]
    # the exact config the study asks for (profile + algo + seed + budget + overrides)
    cfg_file = Path(root) / "configs" / f"{spec.profile}-{spec.slug}-seed{spec.seed}.yaml"
    cfg_file.parent.mkdir(parents=True, exist_ok=True)
    spec.config().save(cfg_file)
    return [*base, "train", "--config", str(cfg_file), "--out", out, "--no-progress"]


# ---------------------------------------------------------------------- the study
def run_study(study_path: Path, root: Path, jobs: int, backend: str = "local", address: str | None = None,
              cli: list[str] | None = None, report: Callable[[str], None] = print,
              only: list[str] | None = None) -> dict[str, Any]:
    """Plan, then run every run that is not finished; returns {key: action/exit}.
    ``only``: shell patterns on run keys (``paper/curriculum-sac-her/seed40*``); the other
    runs are left as they are ("not selected")."""
    study = Study.load(study_path)
    for pattern in only or []:
        if not any(fnmatch.fnmatchcase(r.key, pattern) for r in study.runs()):
            raise StudyError(f"--only {pattern!r} matches no run of the study (runs are named like "
                             f"{study.runs()[0].key})")
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    stored = root / "study.yaml"
    if stored.exists():
        before = Study.load(stored)
        if not before.trains_like(study):
            raise StudyError(f"{root} holds another study ({stored}); use another directory")
        if before != study:  # the same runs; new comparisons or robustness groups
            shutil.copyfile(study_path, stored)
            report(f"{stored}: comparisons or robustness changed (the runs did not); updated from {study_path}")
    else:
        shutil.copyfile(study_path, stored)
    revision = git_revision()
    tasks, summary, busy, resumed = [], {}, [], set()
    for spec, action in plan(study, root):
        d = spec.dir(root)
        if only and not any(fnmatch.fnmatchcase(spec.key, p) for p in only):
            summary[spec.key] = "not selected"
            continue
        summary[spec.key] = action
        if action == "running":
            report(f"running elsewhere (pid {lock_owner(d)}): {spec.key}")
            busy.append(d)
            continue
        if action == "skip":
            info = read_json(d / "run_info.json") or {}
            rev = info.get("git_revision")
            reused = rev is not None and revision is not None and not str(rev).startswith(revision)
            ledger_add(root, {"run": spec.key, "action": "skip (finished)", "revision": rev, "reused": reused})
            report(f"finished already{' (reused from revision ' + str(rev) + ')' if reused else ''}: {spec.key}")
            continue
        if action == "restart" and d.exists():
            dest = move_aside(d)
            ledger_add(root, {"run": spec.key, "action": "moved aside", "to": dest.name})
            report(f"config differs or nothing to resume: moved {d.name} aside to {dest.name}")
        resume = action == "resume"
        if resume:
            resumed.add(spec.key)
        ledger_add(root, {"run": spec.key, "action": "queued (resume)" if resume else "queued (start)",
                           "revision": revision})
        d.parent.mkdir(parents=True, exist_ok=True)
        tasks.append((spec, train_command(spec, root, resume, cli), d, d.with_name(d.name + ".log")))
    if not tasks:
        return summary

    def on_start(spec: RunSpec) -> None:
        ledger_add(root, {"run": spec.key, "action": "resume" if spec.key in resumed else "start",
                           "revision": revision})

    def on_exit(spec: RunSpec, rc: int) -> None:
        summary[spec.key] = f"exit {rc}"
        ledger_add(root, {"run": spec.key, "action": f"exit {rc}"})

    if backend == "ray":
        be = RayBackend(address, jobs)
        try:
            be.run_all(tasks, report, on_start, on_exit)
        finally:
            be.close()
    elif backend == "local":
        LocalBackend(jobs, busy).run_all(tasks, report, on_start, on_exit)
    else:
        raise StudyError(f"backend must be 'local' or 'ray', got {backend!r}")
    return summary


__all__ = ["move_aside", "plan", "run_study", "train_command"]
