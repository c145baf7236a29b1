"""A study's runs summed up: Table 3 (``table3.json``: one row per group beside the paper's,
and the trainers' compute) and the statistics (``stats.json``: the comparisons and the IQMs).

Per group: mean ± sample std (ddof = 1) over complete runs (:mod:`.run_records`);
convergence mean over the runs that converged, with a percentile-bootstrap 95 % CI
(non-converged runs excluded and counted as "k of n"). The paper's numbers
(:mod:`.paper_numbers`) stand beside a group only on the paper's protocol.

Pure: numpy and scipy (no simulator, no matplotlib).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from iiwa_rl_policy.study import stats as S
from iiwa_rl_policy.study.paper_numbers import PAPER_NO_ROW, PAPER_STATS, PAPER_TABLE3
from iiwa_rl_policy.study.run_records import CONSECUTIVE, LAST, THRESHOLD, RunRecord
from iiwa_rl_policy.study.spec import Group, Study


# ---------------------------------------------------------------------- Table 3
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
        "final_success_pct": {**S.mean_std(finals), "per_seed": {str(r.seed): 100.0 * r.final_success for r in used}},
        "convergence": {
            "converged": len(conv),
            "of": len(used),
            "mean_step": float(np.mean(conv)) if conv else None,
            "ci95": list(ci) if ci else None,
            "per_seed": {str(r.seed): r.convergence_step for r in used},
            "not_converged": [r.seed for r in used if r.convergence_step is None],
        },
        "average_return": {**S.mean_std([r.final_return for r in used]),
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


__all__ = ["comparison", "compute_summary", "group_row", "learning_area", "paper_protocol", "study_stats", "table3"]
