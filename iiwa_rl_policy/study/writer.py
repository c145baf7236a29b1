"""Write a study's report folder: tables, statistics, robustness summary, figures, README.

``write_report`` is what ``iiwa-rl study report`` runs. A figure with nothing to draw is
not written, and an older file of that name in the folder is removed (so nothing stale
is left beside the new numbers); the README says which and why.
"""

from __future__ import annotations

from pathlib import Path

from iiwa_rl_policy.fileio import atomic_write_json
from iiwa_rl_policy.study.aggregate import study_stats, table3
from iiwa_rl_policy.study.markdown import robustness_markdown, table3_markdown
from iiwa_rl_policy.study.robustness_summary import robustness_summary
from iiwa_rl_policy.study.run_records import RunRecord, load_runs
from iiwa_rl_policy.study import stats as S
from iiwa_rl_policy.study.spec import Study

FILES = {
    "table3_md": "table3.md",
    "table3_json": "table3.json",
    "stats": "stats.json",
    "robustness": "robustness.json",
    "fig3": "fig3_task.png",
    "fig4": "fig4_learning_curves.png",
    "fig5": "fig5_final_performance.png",
    "fig6": "fig6_robustness.png",
    "fig6b": "fig6b_robustness_by_group.png",
    "mass": "fig_mass_sweep.png",
    "convergence": "fig_convergence.png",
    "readme": "README.md",
}


def _compact(labels: list[str]) -> str:
    """["A seed 1", "A seed 2", "B seed 7"] -> "A: 1, 2; B: 7"."""
    groups: dict[str, list[str]] = {}
    other: list[str] = []
    for lb in labels:
        name, sep, seed = lb.rpartition(" seed ")
        if sep:
            groups.setdefault(name, []).append(seed)
        else:
            other.append(lb)
    parts = [f"{n}: {', '.join(s)}" for n, s in groups.items()] + other
    return "; ".join(parts) if parts else "none"


def write_report(study: Study, study_dir: Path, out: Path, seed: int = 0, resamples: int = S.DEFAULT_RESAMPLES,
                 render: bool = True, command: str | None = None, study_file: str | Path | None = None) -> dict:
    """Compute and write everything into ``out``; returns a manifest (what was written,
    from which runs). ``render=False`` skips Fig. 3 (PyBullet, a model load);
    ``study_file``: where ``study`` was read from (named in the tables)."""
    from iiwa_rl_policy.study import figures

    study_dir, out = Path(study_dir), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = load_runs(study, study_dir)
    table = table3(study, study_dir, runs, seed, resamples, study_file)
    stats = study_stats(study, table, runs, seed, resamples)
    rob = robustness_summary(study, study_dir, runs)
    atomic_write_json(out / FILES["table3_json"], table, ensure_ascii=False, newline=True)
    atomic_write_json(out / FILES["stats"], stats, ensure_ascii=False, newline=True)
    atomic_write_json(out / FILES["robustness"], rob, ensure_ascii=False, newline=True)
    (out / FILES["table3_md"]).write_text(table3_markdown(table, stats, command))

    made: dict[str, dict] = {}
    made["fig4"] = figures.learning_curves([(g.name, runs[g.name]) for g in study.groups], study.steps,
                                           out / FILES["fig4"])
    made["fig5"] = figures.final_performance(table, stats, out / FILES["fig5"])
    made["convergence"] = figures.convergence(table, out / FILES["convergence"])
    made["fig6"] = figures.robustness(rob, out / FILES["fig6"])
    made["fig6b"] = figures.robustness_by_group(rob, out / FILES["fig6b"])
    made["mass"] = figures.mass_sweep(rob, out / FILES["mass"])
    if render:
        made["fig3"] = _fig3(study, runs, out / FILES["fig3"])
    else:
        made["fig3"] = {"file": None, "used": [], "not_used": [], "note": "not written: --no-render"}
    for key, info in made.items():
        if info["file"] is None:
            (out / FILES[key]).unlink(missing_ok=True)

    all_runs = [r for rs in runs.values() for r in rs]
    manifest = {
        "study": study.name,
        "study_dir": str(study_dir),
        "out": str(out),
        "command": command,
        "runs_total": len(all_runs),
        "runs_used": sum(r.complete for r in all_runs),
        "runs_not_used": [f"{r.group} seed {r.seed}: {r.note}" for r in all_runs if not r.complete],
        "figures": made,
    }
    (out / FILES["readme"]).write_text(readme(study, table, rob, manifest))
    return manifest


def _fig3(study: Study, runs: dict[str, list[RunRecord]], path: Path) -> dict:
    """Fig. 3 from a best model of the study (the robustness groups first), else the
    scripted reacher; a model that fails to load falls back to the reacher, and says so."""
    from iiwa_rl_policy.errors import UserError
    from iiwa_rl_policy.study import figures, render

    prefer = list(study.robustness_groups)
    rec = render.choose_model(runs, prefer)
    note = ""
    frames = None
    if rec is not None:
        try:
            frames = render.render_task(Path(rec.best_model))
        except (UserError, OSError, ValueError, RuntimeError) as exc:
            note = f"{rec.best_model} could not be run ({type(exc).__name__}: {exc}); scripted reacher instead. "
    if frames is None:
        frames = render.render_task(None)
        if rec is None:
            note = "no complete run of the study has a best_model.zip: scripted reacher. "
    info = figures.task_sequence(frames, path)
    if rec is not None and not note:
        info["used"] = [f"{rec.group} seed {rec.seed}"]
        note = f"best_model.zip of {rec.group} seed {rec.seed} (best evaluation {100 * (rec.best_success or 0):.1f} %). "
    info["note"] = note + info["note"]
    return info


def readme(study: Study, table: dict, rob: dict, manifest: dict) -> str:
    """The report folder's README: files, the command, and the runs behind each."""
    f = manifest["figures"]
    g_used = _compact([f"{g['name']} seed {s}" for g in table["groups"] for s in g["used_seeds"]])
    rob_used = _compact([m["label"] for m in rob["models"] if m["status"] == "used"])  # every group

    def fig_row(key: str, what: str) -> str:
        info = f[key]
        name = FILES[key]
        if info["file"] is None:
            return f"| ~~{name}~~ | {what} — {info['note']} | — |"
        return f"| [{name}]({name}) | {what}; {info['note']} | {_compact(info['used'])} |"

    lines = [
        f"# Study `{study.name}`: report",
        "",
        f"Written by `{manifest['command'] or 'iiwa-rl study report'}` from the runs in `{manifest['study_dir']}`"
        + (f" (study file `{table['study_file']}`)" if table["study_file"] else "") + ".",
        f"{manifest['runs_used']} of {manifest['runs_total']} runs are complete and used; "
        f"{len(manifest['runs_not_used'])} are not (listed below — none is dropped silently). "
        f"Bootstraps: {table['bootstrap']['resamples']:,} resamples, seed {table['bootstrap']['seed']}.",
        "",
        "| File | What | Runs / models used |",
        "|---|---|---|",
        f"| [table3.md](table3.md), [table3.json](table3.json) | Table 3: final success, convergence, return, "
        f"beside the paper's; per-run values; statistics summary | {g_used} |",
        f"| [stats.json](stats.json) | one-tailed Mann–Whitney U, variance compression, sample-complexity "
        f"reduction (bootstrap CI), IQM with stratified-bootstrap CIs | {g_used} |",
        f"| [robustness.json](robustness.json) | every robustness condition: mean ± std over best models per "
        f"metric, per-model values | {rob_used} |",
        fig_row("fig3", "Fig. 3: the task at reset, mid-reach and success (TinyRenderer)"),
        fig_row("fig4", "Fig. 4: learning curves, mean ± 1 std"),
        fig_row("fig5", "Fig. 5: final success, per-seed dots, paper markers, p-values"),
        fig_row("convergence", "Convergence steps per seed, never-converged runs and collapses"),
        fig_row("fig6", "Fig. 6: robustness, first-touch success and hold fraction per condition"),
        fig_row("fig6b", "Fig. 6b: robustness of every robustness group, the paper's conditions and the action delay"),
        fig_row("mass", "Mass sweep: success and hold against the link-mass factor"),
        "",
        "## Runs not used",
        "",
    ]
    lines += [f"- {x}" for x in manifest["runs_not_used"]] or ["None."]
    lines += ["", robustness_markdown(rob).rstrip(), "",
              "Regenerate with the command above; the numbers are deterministic for a given seed."]
    return "\n".join(lines) + "\n"


__all__ = ["FILES", "readme", "write_report"]
