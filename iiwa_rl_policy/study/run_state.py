"""Where each run of a study stands, read from its folder: finished, running (a live
trainer owns it), partial (a checkpoint to resume from), left (nothing yet), or stale (its
``config.yaml`` is not the one the study asks for); with its step, stage and ETA.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from iiwa_rl_policy.fileio import read_json
from iiwa_rl_policy.study.locks import lock_owner
from iiwa_rl_policy.study.spec import RunSpec
from iiwa_rl_policy.training.config import TrainConfig
from iiwa_rl_sim.config import ConfigError


@dataclass
class RunStatus:
    spec: RunSpec
    state: str  # done | running | partial | left | stale
    step: int = 0
    stage: int | None = None
    wall_time_s: float | None = None
    eta_s: float | None = None
    revision: str | None = None
    note: str = ""


def config_matches(run_dir: Path, expected: TrainConfig) -> bool:
    stored = run_dir / "config.yaml"
    if not stored.is_file():
        return False
    try:
        return TrainConfig.load(stored).to_dict() == expected.to_dict()
    except ConfigError:
        return False


def is_finished(run_dir: Path, steps: int) -> bool:
    """Its last evaluation is at the budget and a model is there (``final_model.zip``, or
    only ``best_model.zip`` for a run restored from the committed results, which keep the
    small files and the best model but not the final model)."""
    ev = read_json(run_dir / "evaluations.json")
    if not ev or not ((run_dir / "final_model.zip").is_file() or (run_dir / "best_model.zip").is_file()):
        return False
    evs = ev.get("evaluations") or []
    return bool(evs) and int(evs[-1]["step"]) >= steps


def has_checkpoint(run_dir: Path) -> bool:
    """A checkpoint to resume from (``checkpoint/``, or ``checkpoint.old/`` of a trainer
    killed between its two renames)."""
    return any((run_dir / d / "state.json").is_file() for d in ("checkpoint", "checkpoint.old"))


def status(spec: RunSpec, root: Path) -> RunStatus:
    d = spec.dir(root)
    info = read_json(d / "run_info.json") or {}
    st = RunStatus(spec, "left", revision=info.get("git_revision"))
    if not d.exists():
        return st
    if not config_matches(d, spec.config()):
        st.state, st.note = "stale", "config differs from the study's: moved aside when the study runs"
        return st
    ev = read_json(d / "evaluations.json") or {}
    evs = ev.get("evaluations") or []
    ckpt = read_json(d / "checkpoint" / "state.json") or read_json(d / "checkpoint.old" / "state.json") or {}
    st.step = max(int(evs[-1]["step"]) if evs else 0, int(ckpt.get("num_timesteps", 0)))
    st.stage = evs[-1].get("stage") if evs else None
    st.wall_time_s = ev.get("wall_time_s")
    if is_finished(d, spec.steps):
        st.state, st.step = "done", spec.steps
        return st
    st.state = "running" if lock_owner(d) else ("partial" if st.step else "left")
    if evs and evs[-1].get("steps_per_s"):  # the trainer's own wall-clock throughput
        st.eta_s = (spec.steps - st.step) / float(evs[-1]["steps_per_s"])
    elif st.wall_time_s and st.step:  # runs of earlier revisions: training time only
        st.eta_s = (spec.steps - st.step) * st.wall_time_s / st.step
    return st


__all__ = ["RunStatus", "config_matches", "has_checkpoint", "is_finished", "status"]
