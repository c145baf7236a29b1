"""The numbers of a study report: Table 3, the statistics, the robustness summary.

Reads a study directory (the layout of :mod:`iiwa_rl_policy.study.spec`) and returns plain dicts
(written as ``table3.json``, ``stats.json``, ``robustness.json``) plus their Markdown.

Every run of the study is accounted for. A run is *complete* when it has an evaluation
at every multiple of its evaluation period up to the study's budget; only complete runs
enter means, stds, tests and curves. Any other run is listed with its status —
``missing`` (no run folder), ``incomplete: step X of Y``, ``unreadable`` or ``mismatch``
(its evaluations.json names another algorithm or seed) — and never averaged.

Per run (the paper's metrics, :mod:`iiwa_rl_policy.training.metrics`): final success = mean of
the last 5 evaluations' success; convergence step = the first evaluation from which 3
consecutive evaluations are ≥ 0.8; return = mean of the last 5 evaluations' mean_return.
Per group: mean ± sample std (ddof = 1) over complete runs; convergence mean over the
runs that converged, with a percentile-bootstrap 95 % CI (non-converged runs excluded and
counted as "k of n").

Pure: numpy, scipy and PyYAML (no simulator, no matplotlib).
"""

from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from iiwa_rl_policy.training.metrics import convergence_step, final_success
from iiwa_rl_policy.study import stats as S
from iiwa_rl_policy.study.spec import Group, RunSpec, Study, robustness_path, spec_of
from iiwa_rl_policy.training.config import EvalConfig

#: Evaluations averaged for final success and final return (the paper's last five).
LAST = 5
#: Convergence: ``CONSECUTIVE`` evaluations in a row at or above ``THRESHOLD``.
THRESHOLD, CONSECUTIVE = 0.8, 3

# ---------------------------------------------------------------------- the paper's numbers
#: Table 3 and §3.3 of the paper, by algorithm (the paper's own settings: our ``paper``
#: profile follows them, ``default`` departs from them where SPEC §3 measured a reason).
PAPER_TABLE3: dict[str, dict[str, Any]] = {
    "curriculum-sac-her": {
        "row": "Ours (Curriculum-SAC-HER)",
        "final_success_pct": {"mean": 84.8, "std": 11.0},
        "convergence": "≈ 205,000 (4 of 5 seeds)",
        "convergence_step": 205_000, "converged": 4, "of": 5, "convergence_ci95": [160_000, 252_500],
        "average_return": {"mean": -20.3, "std": 6.5},
        "note": "seed 405 reaches 80 % only at the last checkpoint (not converged by the 3-checkpoint rule)",
    },
    "sac-her": {
        "row": "Ablation (Standard SAC + HER)",
        "final_success_pct": {"mean": 70.3, "std": 33.6},
        "convergence": "≈ 260,000",
        "convergence_step": 260_000, "converged": None, "of": 5, "convergence_ci95": None,
        "average_return": {"mean": -25.4, "std": 14.2},
        "per_seed_final_pct": {"201": 58.7, "203": 9.3},
        "note": "seeds 202, 204, 205 above 90 %; 203 stagnates (9.3 %), 201 collapses at 230k (58.7 %)",
    },
    "ddpg": {
        "row": "Baseline (standard DDPG)",
        "final_success_pct": {"mean": 22.3, "std": 17.1},
        "convergence": "> 300,000 (0 of 5 seeds)",
        "convergence_step": None, "converged": 0, "of": 5, "convergence_ci95": None,
        "average_return": {"mean": -42.2, "std": 3.8},
        "note": "no seed reaches the 80 % criterion",
    },
}
PAPER_NO_ROW = {
    "ddpg-her": "no such group in the paper (SPEC §7's DDPG + HER ablation)",
}

#: The paper's comparisons (§3.3, conclusions), by (algo a, algo b).
PAPER_STATS: dict[tuple[str, str], dict[str, Any]] = {
    ("curriculum-sac-her", "sac-her"): {
        "p": 0.028, "variance_compression_pct": 67.0,
        "sample_complexity_reduction_pct": {"point": 21.2, "ci95": [2.9, 38.5]},
    },
    ("curriculum-sac-her", "ddpg"): {"p": 0.008},
}

#: Fig. 6: first-touch success of the best models, % (mean ± std over 5 seeds × 100 episodes).
PAPER_FIG6: dict[str, dict[str, float]] = {
    "nominal": {"mean": 94.0, "std": 9.5},
    "high friction": {"mean": 92.2, "std": 9.8},
    "low friction": {"mean": 94.0, "std": 7.2},
    "mass ×1.5": {"mean": 71.8, "std": 19.4},
    "mass ×0.5": {"mean": 33.8, "std": 32.5},
    "mass ×1.5 + friction ×2.0": {"mean": 75.4, "std": 17.5},
}
#: §3.4.3: "past ×1.5 mass, success plateaus near 13 %".
PAPER_MASS_PLATEAU_PCT = 13.0

#: normalized condition names (see :func:`condition_key`) -> the key of PAPER_FIG6
_FIG6_ALIASES = {
    "nominal": "nominal",
    "highfriction": "high friction", "frictionhigh": "high friction", "friction2": "high friction",
    "lowfriction": "low friction", "frictionlow": "low friction", "friction0.5": "low friction",
    "mass1.5": "mass ×1.5", "mass0.5": "mass ×0.5",
    "mass1.5friction2": "mass ×1.5 + friction ×2.0", "friction2mass1.5": "mass ×1.5 + friction ×2.0",
}


def condition_key(name: str) -> str:
    """A robustness condition's name reduced for matching the paper's: lower case, only
    letters, digits and '.', no 'x'/'×' before a number, no trailing '.0'
    ("mass_x1.5_friction_x2.0" and "Mass ×1.5 + friction ×2" -> "mass1.5friction2")."""
    s = name.lower().replace("×", "x")
    s = re.sub(r"[^a-z0-9.]", "", s)
    s = re.sub(r"x(?=\d)", "", s)
    return re.sub(r"(\d)\.0+(?!\d)", r"\1", s)


def paper_fig6(name: str) -> tuple[str, dict[str, float]] | None:
    """(paper's condition name, {mean, std} %) for a condition of Fig. 6, else None."""
    key = _FIG6_ALIASES.get(condition_key(name))
    return (key, PAPER_FIG6[key]) if key else None


# ---------------------------------------------------------------------- one run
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


def _spec(group: Group, seed: int, steps: int) -> RunSpec:
    return spec_of(group, seed, steps)


def load_run(group: Group, seed: int, study_dir: Path, steps: int) -> RunRecord:
    """Read ``DIR/<profile>/<algo>/seed<N>/evaluations.json`` and classify the run."""
    run_dir = _spec(group, seed, steps).dir(study_dir)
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
    rec.train_time_s = float(wall) if _number(wall) else None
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


# ---------------------------------------------------------------------- Table 3
def _mean_std(values: list[float]) -> dict:
    return {"mean": float(np.mean(values)) if values else None, "std": S.sample_std(values), "n": len(values)}


def paper_protocol(group: Group, steps: int) -> bool:
    """The paper's numbers stand beside a group only on its protocol: the ``default`` or
    ``paper`` profile and no variant (an ablation arm on the fast settings is not the
    paper's experiment; ``steps`` is the study's budget, which the table states)."""
    return group.profile in ("default", "paper") and not group.variant


def group_row(group: Group, runs: list[RunRecord], seed: int, resamples: int, steps: int = 300_000) -> dict:
    """One row of Table 3 from the group's complete runs (the others listed)."""
    used = [r for r in runs if r.complete]
    finals = [100.0 * r.final_success for r in used]
    conv = [r.convergence_step for r in used if r.convergence_step is not None]
    ci = S.bootstrap_mean_ci(conv, S.rng_for(seed, "convergence", group.name), resamples)
    protocol = paper_protocol(group, steps)
    paper = PAPER_TABLE3.get(group.algo) if protocol else None
    return {
        "name": group.name,
        "algo": group.algo,
        "profile": group.profile,
        "seeds": list(group.seeds),
        "used_seeds": [r.seed for r in used],
        "not_used": [{"seed": r.seed, "status": r.status, "note": r.note} for r in runs if not r.complete],
        "final_success_pct": {**_mean_std(finals), "per_seed": {str(r.seed): 100.0 * r.final_success for r in used}},
        "convergence": {
            "converged": len(conv),
            "of": len(used),
            "mean_step": float(np.mean(conv)) if conv else None,
            "ci95": list(ci) if ci else None,
            "per_seed": {str(r.seed): r.convergence_step for r in used},
            "not_converged": [r.seed for r in used if r.convergence_step is None],
        },
        "average_return": {**_mean_std([r.final_return for r in used]),
                           "per_seed": {str(r.seed): r.final_return for r in used}},
        "best": {str(r.seed): {"success": r.best_success, "step": r.best_step} for r in used},
        # a collapse: an evaluation reached the convergence threshold, the final success is below half of it
        "collapses": [r.seed for r in used if r.best_success is not None and r.best_success >= THRESHOLD
                      and r.final_success is not None and r.final_success < THRESHOLD / 2],
        "runs": [r.summary() for r in runs],
        "paper": paper,
        "paper_protocol": protocol,
        "paper_note": None if paper else (PAPER_NO_ROW.get(group.algo, "no row in the paper") if protocol else
                                          "not the paper's protocol (its budget, profile or a variant)"),
    }


def table3(study: Study, study_dir: Path, runs: dict[str, list[RunRecord]], seed: int = 0,
           resamples: int = S.DEFAULT_RESAMPLES, study_file: str | Path | None = None) -> dict:
    """Table 3 as a dict (``table3.json``); ``study_file``: where ``study`` was read from."""
    return {
        "study": study.name,
        "study_file": str(study_file) if study_file else None,
        "study_dir": str(study_dir),
        "steps": study.steps,
        "definitions": {
            "final_success": f"mean success rate of the last {LAST} evaluations of a run, %",
            "std": "sample standard deviation across seeds (ddof = 1); null with fewer than 2 runs",
            "convergence_step": (f"step of the first evaluation from which {CONSECUTIVE} consecutive evaluations have "
                                 f"success >= {THRESHOLD:g}; mean over the runs that converged, the others excluded "
                                 "and counted ('converged' of 'of')"),
            "convergence_ci95": "percentile bootstrap of the mean over converged runs (runs resampled with replacement)",
            "average_return": f"per run the mean of the last {LAST} evaluations' mean_return; mean ± std over runs",
            "used": ("only complete runs (an evaluation at every multiple of the run's evaluation period up to "
                     "the budget) enter a row; every other run is listed in not_used with its status"),
        },
        "bootstrap": {"resamples": resamples, "seed": seed, "level": 0.95, "method": "percentile"},
        "episodes_per_evaluation": sorted({int(e["episodes"]) for rs in runs.values() for r in rs if r.complete
                                           for e in r.evaluations if "episodes" in e}),
        "groups": [group_row(g, runs[g.name], seed, resamples, study.steps) for g in study.groups],
        "compute": compute_summary(runs),
    }


def compute_summary(runs: dict[str, list[RunRecord]]) -> dict:
    """The trainers' wall-clock: each run's own clock, summed over its resumes (one torch thread per run)."""
    def total(recs: list[RunRecord]) -> dict:
        timed = [r.train_time_s for r in recs if r.train_time_s is not None]
        return {"runs": len(recs), "timed": len(timed), "train_time_s": float(sum(timed)) if timed else None}
    every = [r for rs in runs.values() for r in rs]
    return {
        "definition": ("per run the trainer's wall-clock from its evaluations.json (wall_time_s), summed over "
                       "its resumes; time a run spent paused counts, time between a kill and its resume does not"),
        "complete": total([r for r in every if r.complete]),
        "all": total([r for r in every if r.status in ("complete", "incomplete")]),
        "per_group": {name: total([r for r in rs if r.complete]) for name, rs in runs.items()},
    }


# ---------------------------------------------------------------------- statistics
def comparison(a: dict, b: dict, runs_a: list[RunRecord], runs_b: list[RunRecord], seed: int,
               resamples: int) -> dict:
    """Mann–Whitney U, variance compression and sample-complexity reduction of a vs b
    (``a``, ``b``: rows of :func:`table3`)."""
    fa = [100.0 * r.final_success for r in runs_a if r.complete]
    fb = [100.0 * r.final_success for r in runs_b if r.complete]
    ca = [r.convergence_step for r in runs_a if r.complete and r.convergence_step is not None]
    cb = [r.convergence_step for r in runs_b if r.complete and r.convergence_step is not None]
    sa, sb = a["final_success_pct"]["std"], b["final_success_pct"]["std"]
    red = S.relative_reduction(ca, cb, S.rng_for(seed, "reduction", a["name"], b["name"]), resamples)
    if red is not None:
        red.update(n_converged_a=len(ca), n_a=len(fa), n_converged_b=len(cb), n_b=len(fb))
    mw = S.mann_whitney_greater(fa, fb)
    if mw is not None:
        mw.update(seeds_a=a["used_seeds"], seeds_b=b["used_seeds"])
    mw_auc = S.mann_whitney_greater([learning_area(r) for r in runs_a if r.complete],
                                    [learning_area(r) for r in runs_b if r.complete])
    return {
        "a": a["name"],
        "b": b["name"],
        "hypothesis": f"final success of {a['name']} > {b['name']} (one-tailed)",
        "mann_whitney": mw,
        "mann_whitney_note": None if mw else "a group has no complete run",
        "mann_whitney_learning_area": mw_auc,
        "std_a_pct": sa,
        "std_b_pct": sb,
        "variance_compression_pct": S.variance_compression(sa, sb),
        "sample_complexity_reduction_pct": red,
        "sample_complexity_note": (
            "convergence steps of converged runs only; groups resampled independently" if red else
            "not computed: a group has no converged complete run"),
        "paper": PAPER_STATS.get((a["algo"], b["algo"])) if a.get("paper_protocol", True) and b.get("paper_protocol", True)
        else None,
    }


def study_stats(study: Study, table: dict, runs: dict[str, list[RunRecord]], seed: int = 0,
                resamples: int = S.DEFAULT_RESAMPLES) -> dict:
    """``stats.json``: the comparisons and the IQM of every group."""
    rows = {g["name"]: g for g in table["groups"]}
    iqm, area = {}, {}
    for g in study.groups:
        finals = [100.0 * r.final_success for r in runs[g.name] if r.complete]
        est = S.iqm_with_ci(finals, S.rng_for(seed, "iqm", g.name), resamples)
        iqm[g.name] = {"iqm_pct": est["iqm"] if est else None, "ci95_pct": est["ci95"] if est else None,
                       "n": len(finals), "seeds": rows[g.name]["used_seeds"]}
        areas = [learning_area(r) for r in runs[g.name] if r.complete]
        est = S.iqm_with_ci(areas, S.rng_for(seed, "iqm-area", g.name), resamples)
        area[g.name] = {"iqm_pct": est["iqm"] if est else None, "ci95_pct": est["ci95"] if est else None,
                        "mean_pct": float(np.mean(areas)) if areas else None, "std_pct": S.sample_std(areas),
                        "n": len(areas), "per_seed": {str(r.seed): learning_area(r) for r in runs[g.name] if r.complete}}
    return {
        "study": study.name,
        "definitions": {
            "mann_whitney": ("scipy.stats.mannwhitneyu(a, b, alternative='greater') on the per-seed final "
                             "successes of complete runs; H1: a > b; method as scipy chose it"),
            "variance_compression_pct": "(1 - std_a / std_b) * 100 with sample stds of final success "
                                        "(the paper's definition: its 67 % is 1 - 11.0/33.6)",
            "sample_complexity_reduction_pct": "(1 - mean_conv_a / mean_conv_b) * 100 over converged runs; "
                                               "percentile bootstrap CI",
            "iqm": ("interquartile mean of final success (trim 25 % each end, floor(0.25 n) runs) with a "
                    "stratified-bootstrap percentile CI as in rliable; one task, so runs are resampled "
                    "with replacement"),
            "learning_area": ("the mean evaluation success over every evaluation of a run within the budget, % "
                              "(the area under its learning curve: earlier learning scores higher even where every "
                              "run ends at 100 %); IQM and CI as for final success, Mann-Whitney as above"),
        },
        "bootstrap": {"resamples": resamples, "seed": seed, "level": 0.95, "method": "percentile"},
        "comparisons": [comparison(rows[a], rows[b], runs[a], runs[b], seed, resamples) for a, b in study.comparisons],
        "iqm": iqm,
        "learning_area": area,
    }


def learning_area(run: RunRecord) -> float:
    """Mean success over the run's evaluations within the budget, % (the learning curve's area)."""
    return 100.0 * float(np.mean([e["success_rate"] for e in run.evaluations])) if run.evaluations else 0.0


# ---------------------------------------------------------------------- robustness
#: Per-condition figures of a robustness result (fractions, except chatter and speed).
ROBUSTNESS_METRICS = ("first_touch_success", "dwell_success", "hold_fraction", "inside_at_limit",
                      "chatter_max", "ee_speed_at_reach")
_CONDITION_KEYS = {"name", "family", "label", "sim", "task"}


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def robustness_summary(study: Study, study_dir: Path, runs: dict[str, list[RunRecord]]) -> dict:
    """``robustness.json``: each condition's mean ± std over a robustness group's best
    models, per metric, with every model's value. A model is used when its result file
    reads, matches the study's episodes and seed, and its training run is complete.

    Groups are never pooled: ``by_group`` holds every robustness group's conditions;
    the top-level ``conditions`` (Fig. 6, the mass sweep, the paper's column) are the
    first group's, ``primary`` — the study's method, compared with the paper's Fig. 6."""
    groups = list(study.robustness_groups)
    out: dict[str, Any] = {"groups": groups, "primary": groups[0] if groups else None,
                           "episodes": study.robustness_episodes,
                           "seed": study.robustness_seed, "models": [], "metrics": [], "conditions": [],
                           "by_group": {},
                           "paper_fig6_pct": PAPER_FIG6, "paper_mass_plateau_pct": PAPER_MASS_PLATEAU_PCT,
                           "definitions": {"std": "sample std over models (ddof = 1)",
                                           "null": "a model's null value is left out of mean and std and "
                                                   "listed in null_models",
                                           "conditions": "over the primary group's models only; by_group: "
                                                         "each robustness group's, same layout"}}
    if not groups:
        out["note"] = "the study names no robustness groups"
        return out
    for name in groups:
        used = _robustness_models(study, study_dir, runs, name, out["models"])
        metrics, conditions = _robustness_conditions(used)
        out["by_group"][name] = {"models": [label for label, _ in used], "metrics": metrics, "conditions": conditions}
    primary = out["by_group"][out["primary"]]
    out["metrics"], out["conditions"] = primary["metrics"], primary["conditions"]
    return out


def _robustness_models(study: Study, study_dir: Path, runs: dict[str, list[RunRecord]], name: str,
                       models: list[dict]) -> list[tuple[str, list[dict]]]:
    """The usable (label, conditions) of group ``name``'s best models; appends every
    model's status to ``models``."""
    used: list[tuple[str, list[dict]]] = []
    g = study.group(name)
    by_seed = {r.seed: r for r in runs[name]}
    for s in g.seeds:
        label = f"{name} seed {s}"
        path = robustness_path(_spec(g, s, study.steps), study_dir)
        m = {"label": label, "group": name, "seed": s, "file": str(path), "status": "used", "note": "",
             "model": None, "training": by_seed[s].note}
        if not path.is_file():
            m.update(status="missing", note="missing: no result file")
        else:
            try:
                data = json.loads(path.read_text())
                conds = list(data["conditions"])
                assert all(isinstance(c, dict) and "name" in c for c in conds), "a condition without a name"
            except (OSError, ValueError, KeyError, TypeError, AssertionError) as exc:
                m.update(status="unreadable", note=f"unreadable: {type(exc).__name__}: {exc}")
            else:
                m["model"] = data.get("model")
                m["dwell_steps"] = data.get("dwell_steps")
                bad = [f"{k}={data.get(k)!r} (study: {v!r})" for k, v in (("episodes", study.robustness_episodes),
                                                                        ("seed", study.robustness_seed))
                       if data.get(k) != v]
                if bad:
                    m.update(status="excluded", note="excluded: " + ", ".join(bad))
                elif not by_seed[s].complete:
                    m.update(status="excluded", note=f"excluded: training run {by_seed[s].note}")
                else:
                    used.append((label, conds))
        models.append(m)
    return used


def _robustness_conditions(used: list[tuple[str, list[dict]]]) -> tuple[list[str], list[dict]]:
    """Per condition (in the order first met), each metric's mean ± std over ``used``."""
    names: list[str] = []
    first: dict[str, dict] = {}
    metrics: list[str] = list(ROBUSTNESS_METRICS)
    for _, conds in used:
        for c in conds:
            if c["name"] not in first:
                names.append(c["name"])
                first[c["name"]] = c
            metrics += [k for k, v in c.items() if k not in _CONDITION_KEYS and k not in metrics
                        and (_number(v) or v is None)]
    out = []
    for name in names:
        c0 = first[name]
        entry: dict[str, Any] = {"name": name, "family": c0.get("family"), "label": c0.get("label") or name,
                                 "sim": c0.get("sim"), "task": c0.get("task"),
                                 "models": [], "missing_models": [], "settings_differ": False, "metrics": {}}
        have = []
        for label, conds in used:
            c = next((c for c in conds if c["name"] == name), None)
            if c is None:
                entry["missing_models"].append(label)
                continue
            entry["models"].append(label)
            have.append((label, c))
            if c.get("sim") != c0.get("sim") or c.get("task") != c0.get("task") or c.get("family") != c0.get("family"):
                entry["settings_differ"] = True
        for k in metrics:
            per = {label: (float(c[k]) if _number(c.get(k)) else None) for label, c in have}
            vals = [v for v in per.values() if v is not None]
            entry["metrics"][k] = {**_mean_std(vals), "per_model": per,
                                   "null_models": [lb for lb, v in per.items() if v is None]}
        match = paper_fig6(name)
        entry["paper"] = {"condition": match[0], "first_touch_success_pct": match[1]} if match else None
        entry["mass_scale"] = mass_scale(c0) if c0.get("family") == "mass_sweep" else None
        out.append(entry)
    return metrics, out


def mass_scale(condition: dict) -> float | None:
    """A condition's link-mass factor: the number after "mass" in its name (the runner
    scales the model's training range by it: ``mass_sweep_x1.5``), else ``sim.mass_scale``
    or a fixed ``sim.mass_scale_range``; None if none of these."""
    m = re.search(r"mass[^0-9]*([0-9]+(?:\.[0-9]+)?)", str(condition.get("name", "")).lower())
    if m:
        return float(m.group(1))
    sim = condition.get("sim") or {}
    v = sim.get("mass_scale")
    if _number(v):
        return float(v)
    r = sim.get("mass_scale_range")
    if isinstance(r, (list, tuple)) and len(r) == 2 and all(_number(x) for x in r) and r[0] == r[1]:
        return float(r[0])
    return None


# ---------------------------------------------------------------------- Markdown
def _pct(ms: dict, nd: int = 1) -> str:
    if ms.get("mean") is None:
        return "—"
    if ms.get("std") is None:
        return f"{ms['mean']:.{nd}f} (n = 1, no std)"
    return f"{ms['mean']:.{nd}f} ± {ms['std']:.{nd}f}"


def _steps(x: float | None) -> str:
    return "—" if x is None else f"{x:,.0f}"


def _paper_cell(g: dict, what: str) -> str:
    p = g["paper"]
    if not p:
        return "no row"
    if what == "final":
        return _pct(p["final_success_pct"])
    if what == "conv":
        ci = p.get("convergence_ci95")
        return p["convergence"] + (f", CI [{ci[0]:,}, {ci[1]:,}]" if ci else "")
    return _pct(p["average_return"])


def _conv_cell(g: dict, steps: int) -> str:
    c = g["convergence"]
    if c["of"] == 0:
        return "—"
    if c["mean_step"] is None:
        return f"> {steps:,} (none converged)"
    if c["converged"] == 1:
        return f"{_steps(c['mean_step'])} (one run: no CI)"
    ci = c["ci95"]
    return f"{_steps(c['mean_step'])} [{_steps(ci[0])}, {_steps(ci[1])}]"


def _runs_cell(g: dict) -> str:
    """"3 of 5; missing: 404, 405; 403 incomplete: step 120,000 of 300,000"."""
    parts = [f"{len(g['used_seeds'])} of {len(g['seeds'])}"]
    missing = [str(r["seed"]) for r in g["not_used"] if r["status"] == "missing"]
    if missing:
        parts.append("missing: " + ", ".join(missing))
    parts += [f"{r['seed']} {r['note']}" for r in g["not_used"] if r["status"] != "missing"]
    return "; ".join(parts)


def _hours(seconds: float | None) -> str:
    return "—" if seconds is None else f"{seconds / 3600:.2f}"


def _compute_line(c: dict) -> str:
    done, every = c["complete"], c["all"]
    parts = [f"Trainer time: {_hours(done['train_time_s'])} h over the {done['timed']} complete runs"
             + (f" ({done['runs'] - done['timed']} without a recorded time)" if done["runs"] > done["timed"] else "")]
    if every["train_time_s"] is not None and every["runs"] > done["runs"]:
        parts.append(f"{_hours(every['train_time_s'])} h with the incomplete ones")
    groups = "; ".join(f"{name} {_hours(t['train_time_s'])} h" for name, t in c["per_group"].items() if t["timed"])
    return ("; ".join(parts) + (f" ({groups})" if groups else "") + ". Each run's own wall-clock, one torch thread, "
            "summed over its resumes; time paused counts.")


def _episodes(table: dict) -> str:
    eps = table.get("episodes_per_evaluation") or []
    return " or ".join(str(e) for e in eps) if eps else "?"


def table3_markdown(table: dict, stats: dict | None = None, command: str | None = None) -> str:
    """Table 3 in Markdown: ours beside the paper's, per-seed values, runs not used."""
    steps = table["steps"]
    b = table["bootstrap"]
    lines = [
        f"# Table 3 — study `{table['study']}` ({steps:,} env steps per run)",
        "",
        f"Runs from `{table['study_dir']}`" + (f"; study file `{table['study_file']}`" if table["study_file"] else "")
        + (f"; written by `{command}`." if command else "."),
        "Only complete runs are averaged; every other run is named in the last column and below.",
        "",
        "| Algorithm | Final success % (ours) | Paper | Convergence step (ours; 95 % CI) | Converged | Paper | "
        "Average return (ours) | Paper | Runs used |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for g in table["groups"]:
        c = g["convergence"]
        lines.append(
            f"| {g['name']} (`{g['profile']}`) | {_pct(g['final_success_pct'])} | {_paper_cell(g, 'final')} | "
            f"{_conv_cell(g, steps)} | {c['converged']} of {c['of']} | {_paper_cell(g, 'conv')} | "
            f"{_pct(g['average_return'])} | {_paper_cell(g, 'return')} | {_runs_cell(g)} |"
        )
    lines += [
        "",
        f"Final success: mean of the last {LAST} evaluations ({_episodes(table)} deterministic episodes each) per run; "
        "± is the sample standard deviation across seeds (ddof = 1). "
        f"Convergence step: first evaluation from which {CONSECUTIVE} consecutive evaluations are ≥ "
        f"{100 * THRESHOLD:.0f} %; the mean is over converged runs only (the others are excluded and counted in "
        f"'Converged'), CI by percentile bootstrap ({b['resamples']:,} resamples, seed {b['seed']}). "
        f"Average return: per run the mean of the last {LAST} evaluations' mean return; mean ± sample std over runs. "
        "The paper's numbers are for its own settings, which the `paper` profile follows; `default` is our "
        "measured profile (SPEC §3).",
        "",
        "## Per run",
        "",
        "| Group | Seed | Status | Final success % | Convergence step | Return (last 5) | Best evaluation % (step) | "
        "Trainer time (h) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for g in table["groups"]:
        for r in g["runs"]:
            fs = "—" if r["final_success"] is None else f"{100 * r['final_success']:.1f}"
            cs = "not converged" if r["convergence_step"] is None else f"{r['convergence_step']:,}"
            ret = "—" if r["final_return"] is None else f"{r['final_return']:.1f}"
            best = "—" if r["best_success"] is None else f"{100 * r['best_success']:.1f} ({r['best_step']:,})"
            if not r["status"] == "complete":
                fs = f"({fs}, not used)" if fs != "—" else fs
                cs = "—" if r["final_success"] is None else f"({cs}, not used)"
                ret = f"({ret}, not used)" if ret != "—" else ret
            lines.append(f"| {g['name']} | {r['seed']} | {r['note']} | {fs} | {cs} | {ret} | {best} | "
                         f"{_hours(r['train_time_s'])} |")
    lines += ["", _compute_line(table["compute"])]
    missing = [(g["name"], r) for g in table["groups"] for r in g["not_used"]]
    lines += ["", "## Runs not used", ""]
    if missing:
        lines += [f"- {name} seed {r['seed']}: {r['note']}" for name, r in missing]
    else:
        lines.append("None: every run of the study is complete and used.")
    notes = [(g["name"], g["paper"]["note"]) for g in table["groups"] if g["paper"] and g["paper"].get("note")]
    notes += [(g["name"], g["paper_note"]) for g in table["groups"] if g["paper_note"]]
    if notes:
        seen: dict[str, str] = {}
        lines += ["", "## The paper's rows", ""]
        for n, t in notes:
            lines.append(f"- {n}: {t}" if t not in seen else f"- {n}: the paper's row of {seen[t]} (same algorithm)")
            seen.setdefault(t, n)
    if stats:
        lines += ["", stats_markdown(stats)]
    return "\n".join(lines) + "\n"


def _p(p: float | None) -> str:
    return "—" if p is None else (f"{p:.3f}" if p >= 0.001 else f"{p:.1e}")


def stats_markdown(stats: dict) -> str:
    """The comparisons and IQMs of ``stats.json`` as Markdown tables."""
    b = stats["bootstrap"]
    lines = [
        "## Statistics (stats.json)",
        "",
        "| a > b | U | p (one-tailed) | n | Paper p | Variance compression % | Paper | "
        "Sample-complexity reduction % (95 % CI) | Paper |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in stats["comparisons"]:
        mw, paper = c["mann_whitney"], c["paper"] or {}
        vc = "—" if c["variance_compression_pct"] is None else f"{c['variance_compression_pct']:.0f}"
        red = c["sample_complexity_reduction_pct"]
        red_s = "—" if red is None else f"{red['point']:.1f} [{red['ci95'][0]:.1f}, {red['ci95'][1]:.1f}]"
        pr = paper.get("sample_complexity_reduction_pct")
        pr_s = "—" if not pr else f"{pr['point']} [{pr['ci95'][0]}, {pr['ci95'][1]}]"
        if mw is None:
            u_s = p_s = n_s = "—"
        else:
            u_s, n_s = f"{mw['U']:g}", f"{mw['n1']} vs {mw['n2']}"
            p_s = _p(mw["p"]) + ("" if mw["method"] == "exact" else " (asymptotic)")
            if mw.get("all_tied"):
                p_s += ", every value equal: no test"
        lines.append(
            f"| {c['a']} > {c['b']} | {u_s} | {p_s} | {n_s} | {_p(paper.get('p'))} | {vc} | "
            f"{paper.get('variance_compression_pct', '—')} | {red_s} | {pr_s} |"
        )
    lines += ["", "| Group | IQM of final success % (95 % CI) | n |", "|---|---|---|"]
    for name, q in stats["iqm"].items():
        cell = "—" if q["iqm_pct"] is None else f"{q['iqm_pct']:.1f} [{q['ci95_pct'][0]:.1f}, {q['ci95_pct'][1]:.1f}]"
        lines.append(f"| {name} | {cell} | {q['n']} |")
    if stats.get("learning_area"):
        lines += ["", "| Group | Learning-curve area %: mean ± std | IQM (95 % CI) | n |", "|---|---|---|---|"]
        for name, q in stats["learning_area"].items():
            if q["mean_pct"] is None:
                lines.append(f"| {name} | — | — | 0 |")
                continue
            std = "" if q["std_pct"] is None else f" ± {q['std_pct']:.1f}"
            lines.append(f"| {name} | {q['mean_pct']:.1f}{std} | {q['iqm_pct']:.1f} [{q['ci95_pct'][0]:.1f}, "
                         f"{q['ci95_pct'][1]:.1f}] | {q['n']} |")
        lines += ["", "| a > b (learning-curve area) | U | p (one-tailed) |", "|---|---|---|"]
        for c in stats["comparisons"]:
            m = c.get("mann_whitney_learning_area")
            p_s = "—" if m is None else _p(m["p"]) + (", every value equal: no test" if m.get("all_tied") else "")
            lines.append(f"| {c['a']} > {c['b']} | {'—' if m is None else format(m['U'], 'g')} | {p_s} |")
    lines += ["", f"Mann–Whitney U: scipy.stats.mannwhitneyu(alternative='greater'), exact unless marked "
              "(ties or large samples: normal approximation). Variance compression = (1 − std_a/std_b)·100, the "
              "paper's definition. Reduction = (1 − mean convergence a / mean convergence b)·100 over converged "
              f"runs. IQM CIs: stratified bootstrap as in rliable; all bootstraps {b['resamples']:,} resamples, "
              f"seed {b['seed']}, percentile intervals."]
    return "\n".join(lines)


def robustness_markdown(rob: dict) -> str:
    """A short Markdown view of ``robustness.json`` (first-touch success and hold): the
    primary group's table, then every robustness group side by side."""
    lines = ["## Robustness (robustness.json)", ""]
    primary = rob.get("primary")
    used = rob["by_group"][primary]["models"] if primary in (rob.get("by_group") or {}) else []
    lines.append(f"Best models used{f' ({primary})' if primary else ''}: {', '.join(used) if used else 'none'}.")
    not_used = [f"- {m['label']}: {m['note']}" for m in rob["models"] if m["status"] != "used"]
    if not_used:
        lines += ["", "Models not used:", ""] + not_used
    if rob["conditions"]:
        lines += ["", "| Condition | Family | First-touch success % | Paper | Hold fraction | n |", "|---|---|---|---|---|---|"]
        for c in rob["conditions"]:
            ft = c["metrics"]["first_touch_success"]
            paper = _pct(c["paper"]["first_touch_success_pct"]) if c["paper"] else "—"
            lines.append(f"| {c['name']} | {c['family']} | {_pct(_as_pct(ft))} | {paper} | "
                         f"{_fraction(c['metrics']['hold_fraction'])} | {ft['n']} |")
    groups = groups_with_results(rob)
    if len(groups) > 1:
        lines += ["", "### Every robustness group (first-touch success % / hold fraction, mean ± std over its models)",
                  "", "| Condition | " + " | ".join(f"{g} (n = {len(rob['by_group'][g]['models'])})" for g in groups) + " |",
                  "|---|" + "---|" * len(groups)]
        names = list(dict.fromkeys(c["name"] for g in groups for c in rob["by_group"][g]["conditions"]))
        for name in names:
            cells = []
            for g in groups:
                c = next((c for c in rob["by_group"][g]["conditions"] if c["name"] == name), None)
                cells.append("—" if c is None else f"{_pct(_as_pct(c['metrics']['first_touch_success']))} / "
                                                   f"{_fraction(c['metrics']['hold_fraction'])}")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def groups_with_results(rob: dict) -> list[str]:
    """The robustness groups of ``robustness.json`` with at least one condition summarized,
    in the study's order."""
    return [g for g, v in (rob.get("by_group") or {}).items() if v["conditions"]]


def _as_pct(m: dict) -> dict:
    return {k: (None if m[k] is None else 100 * m[k]) for k in ("mean", "std")}


def _fraction(m: dict) -> str:
    if m["mean"] is None:
        return "—"
    return f"{m['mean']:.3f}" + ("" if m["std"] is None else f" ± {m['std']:.3f}")


__all__ = [
    "PAPER_FIG6",
    "PAPER_STATS",
    "PAPER_TABLE3",
    "RunRecord",
    "condition_key",
    "groups_with_results",
    "load_run",
    "load_runs",
    "mass_scale",
    "paper_fig6",
    "robustness_markdown",
    "robustness_summary",
    "stats_markdown",
    "study_stats",
    "table3",
    "table3_markdown",
]
