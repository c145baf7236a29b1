"""A study report's tables in Markdown: Table 3 beside the paper's (with every run's values
and the runs not used), the statistics of ``stats.json`` and the robustness summary of
``robustness.json``, from the dicts of :mod:`.aggregate` and :mod:`.robustness_summary`.

Pure: string formatting only.
"""

from __future__ import annotations

from iiwa_rl_policy.study.robustness_summary import groups_with_results
from iiwa_rl_policy.study.run_records import CONSECUTIVE, LAST, THRESHOLD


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
        "measured profile (docs/FIDELITY.md).",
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


def _as_pct(m: dict) -> dict:
    return {k: (None if m[k] is None else 100 * m[k]) for k in ("mean", "std")}


def _fraction(m: dict) -> str:
    if m["mean"] is None:
        return "—"
    return f"{m['mean']:.3f}" + ("" if m["std"] is None else f" ± {m['std']:.3f}")


__all__ = ["robustness_markdown", "stats_markdown", "table3_markdown"]
