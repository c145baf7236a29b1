"""The study's figures (matplotlib, Agg backend: no display needed).

Each function draws from the dicts of :mod:`iiwa_rl_policy.study.aggregate` and
:mod:`iiwa_rl_policy.study.robustness_summary` (or the runs of
:mod:`iiwa_rl_policy.study.run_records`), writes one PNG and returns what it used —
``{"file", "used", "not_used", "note"}`` — so the report can say, per figure, which runs
or models it shows. Only complete runs enter a mean or a band; incomplete runs are drawn
apart (dotted, outside the mean) and named.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib import lines as mlines  # noqa: E402
from matplotlib import patches as mpatches  # noqa: E402
from matplotlib import ticker as mticker  # noqa: E402
import numpy as np  # noqa: E402

from iiwa_rl_policy.study.paper_numbers import PAPER_MASS_PLATEAU_PCT, paper_fig6  # noqa: E402
from iiwa_rl_policy.study.robustness_summary import groups_with_results  # noqa: E402
from iiwa_rl_policy.study.run_records import RunRecord  # noqa: E402

#: One colour and line style per group, in the study's order (the paper: blue, grey, red).
COLORS = ["tab:blue", "dimgrey", "tab:red", "tab:orange", "tab:purple", "tab:green", "tab:brown", "tab:cyan"]
STYLES = ["-", "-.", "--", ":", (0, (5, 1)), (0, (3, 1, 1, 1)), "-", "--"]
DPI = 120


def _style(i: int) -> tuple[str, Any]:
    return COLORS[i % len(COLORS)], STYLES[i % len(STYLES)]


def _wrap(s: str, width: int = 16) -> str:
    return "\n".join(textwrap.wrap(s, width)) or s


def _label(r: RunRecord) -> str:
    return f"{r.group} seed {r.seed}"


# ---------------------------------------------------------------------- Fig. 4
def learning_curves(groups: list[tuple[str, list[RunRecord]]], steps: int, path: Path) -> dict:
    """Fig. 4: mean evaluation success ± 1 sample std over each group's complete runs.

    Args:
        groups: (group name, its runs) in table order.
        steps: the study's budget (x-axis limit), env steps.
    """
    fig, ax = plt.subplots(figsize=(11.5, 5.2))
    used, not_used, drew_incomplete = [], [], False
    for i, (name, runs) in enumerate(groups):
        color, ls = _style(i)
        done = [r for r in runs if r.complete]
        partial = sum(1 for r in runs if not r.complete and r.evaluations)
        extra = f"; {partial} incomplete, dotted" if partial else ""
        if done:
            common = sorted(set.intersection(*({e["step"] for e in r.evaluations} for r in done)))
            y = np.array([[next(e["success_rate"] for e in r.evaluations if e["step"] == s) for s in common]
                          for r in done]) * 100.0
            x = np.asarray(common, dtype=float)
            mean = y.mean(axis=0)
            ax.plot(x, mean, color=color, ls=ls, lw=2, label=f"{name} (n = {len(done)} of {len(runs)}{extra})")
            if len(done) > 1:
                sd = y.std(axis=0, ddof=1)
                ax.fill_between(x, np.clip(mean - sd, 0, 100), np.clip(mean + sd, 0, 100), color=color, alpha=0.18, lw=0)
            used += [_label(r) for r in done]
        else:
            ax.plot([], [], color=color, ls=ls, lw=2, label=f"{name} (no complete run{extra})")
        for r in runs:
            if r.complete:
                continue
            not_used.append(f"{_label(r)}: {r.note}")
            if r.evaluations:
                ax.plot([e["step"] for e in r.evaluations], [100 * e["success_rate"] for e in r.evaluations],
                        color=color, ls=":", lw=1, alpha=0.8)
                drew_incomplete = True
    if drew_incomplete:
        ax.plot([], [], color="k", ls=":", lw=1, label="incomplete run (dotted, not in the mean)")
    ax.axhline(80, color="k", lw=0.8, ls=(0, (1, 3)), alpha=0.7)
    ax.text(steps, 81, "80 % convergence threshold", ha="right", va="bottom", fontsize=8, alpha=0.8)
    ax.set_xlim(0, steps)
    ax.set_ylim(-2, 102)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("evaluation success rate, % (deterministic episodes)")
    ax.set_title("Fig. 4 — learning curves: mean ± 1 std over seeds (complete runs)")
    ax.xaxis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v / 1000:.0f}k"))
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return {"file": str(path), "used": used, "not_used": not_used,
            "note": "band = ±1 sample std (ddof = 1) across complete runs at each evaluation step"}


# ---------------------------------------------------------------------- convergence
def convergence(table: dict, path: Path) -> dict:
    """Per group: every complete run's convergence step (dots), the mean over converged runs
    with its bootstrap 95 % CI (bar), the runs that never converged (× above the budget) and
    the collapses (red ring: reached the threshold, ended below half of it)."""
    rows, steps = table["groups"], table["steps"]
    fig, ax = plt.subplots(figsize=(max(7.0, 1.6 * len(rows) + 3), 4.8))
    rng = np.random.default_rng(0)  # dot jitter only
    used = []
    for i, g in enumerate(rows):
        color, _ = _style(i)
        c = g["convergence"]
        per = [(s, c["per_seed"][str(s)]) for s in g["used_seeds"]]
        used += [f"{g['name']} seed {s}" for s in g["used_seeds"]]
        conv = [v for _, v in per if v is not None]
        if conv:
            ax.scatter(i + rng.uniform(-0.15, 0.15, len(conv)), conv, s=22, color=color, zorder=3)
            if c["ci95"]:
                ax.errorbar(i + 0.3, c["mean_step"], yerr=[[c["mean_step"] - c["ci95"][0]], [c["ci95"][1] - c["mean_step"]]],
                            fmt="s", color="k", ms=5, capsize=4, lw=1.2, zorder=4)
        n_not = sum(v is None for _, v in per)
        if n_not:
            ax.scatter(i + rng.uniform(-0.15, 0.15, n_not), [steps * 1.05] * n_not, marker="x", s=30, color=color)
        for s in g.get("collapses", []):
            v = c["per_seed"][str(s)]
            ax.scatter(i, steps * 1.05 if v is None else v, s=90, facecolors="none", edgecolors="red", lw=1.2, zorder=5)
        ax.text(i, steps * 1.11, f"{c['converged']} of {c['of']} conv.\n{len(g.get('collapses', []))} collapsed",
                ha="center", va="bottom", fontsize=7)
    ax.axhline(steps, color="k", lw=0.8, ls=":")
    ax.set_xticks(range(len(rows)))
    ax.set_xticklabels([_wrap(g["name"]) for g in rows], fontsize=8)
    ax.set_ylim(0, steps * 1.25)
    ax.set_ylabel("convergence step (first of 3 evaluations ≥ 80 %)")
    ax.yaxis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v / 1000:.0f}k"))
    ax.set_title("Convergence per seed; ■ mean of converged runs with its bootstrap 95 % CI; × never converged", fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return {"file": str(path), "used": used, "not_used": [],
            "note": "dots: converged runs; x: complete runs that never converged (drawn above the budget); red ring: collapse"}


# ---------------------------------------------------------------------- Fig. 5
def final_performance(table: dict, stats: dict, path: Path) -> dict:
    """Fig. 5: final success per group (bar = mean, error bar = ±1 std, dots = seeds),
    the paper's Table 3 values as markers and the comparisons' one-tailed p-values."""
    rows = table["groups"]
    fig, ax = plt.subplots(figsize=(max(8.0, 1.7 * len(rows) + 4), 5.6))
    xs = np.arange(len(rows))
    used, not_used = [], []
    rng = np.random.default_rng(0)  # dot jitter only
    paper_drawn = dots_drawn = False
    for i, g in enumerate(rows):
        color, _ = _style(i)
        fs = g["final_success_pct"]
        per = [fs["per_seed"][str(s)] for s in g["used_seeds"]]
        used += [f"{g['name']} seed {s}" for s in g["used_seeds"]]
        not_used += [f"{g['name']} seed {r['seed']}: {r['note']}" for r in g["not_used"]]
        if per:
            ax.bar(i, fs["mean"], width=0.6, color=color, alpha=0.55, edgecolor=color,
                   yerr=fs["std"] if fs["std"] is not None else None, capsize=6, error_kw={"lw": 1.2})
            ax.scatter(i + rng.uniform(-0.15, 0.15, len(per)), per, s=22, color="k", zorder=3,
                       label=None if dots_drawn else "per-seed final success")
            dots_drawn = True
        else:
            ax.text(i, 3, "no complete\nrun", ha="center", va="bottom", fontsize=8)
        p = g.get("paper")
        if p:
            ax.errorbar(i + 0.38, p["final_success_pct"]["mean"], yerr=p["final_success_pct"]["std"], fmt="D",
                        color="k", mfc="white", ms=6, capsize=3, lw=1, zorder=4,
                        label=None if paper_drawn else "paper, Table 3 (mean ± std)")
            paper_drawn = True
    names = [g["name"] for g in rows]
    top = 104.0
    for c in stats["comparisons"]:
        mw = c["mann_whitney"]
        if mw is None:
            continue
        a, b = names.index(c["a"]), names.index(c["b"])
        ax.plot([a, a, b, b], [top, top + 2, top + 2, top], color="k", lw=0.8)
        label = "all equal: no test" if mw.get("all_tied") else \
            f"p = {mw['p']:.3f}" + ("" if mw["method"] == "exact" else "*")
        ax.text((a + b) / 2, top + 2.3, label, ha="center", va="bottom", fontsize=8)
        top += 8
    ax.set_xticks(xs)
    ax.set_xticklabels([f"{_wrap(g['name'])}\n(n = {len(g['used_seeds'])} of {len(g['seeds'])})" for g in rows],
                       fontsize=8)
    ax.set_ylim(0, max(110.0, top + 4))
    ax.set_yticks(range(0, 101, 20))
    ax.set_ylabel("final success rate, % (mean of the last 5 evaluations)")
    ax.set_title("Fig. 5 — final performance; brackets: one-tailed Mann–Whitney U, a > b", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    handles.insert(0, mpatches.Patch(facecolor="lightgrey", edgecolor="grey"))
    labels.insert(0, "ours: bar = mean, error bar = ±1 std\n(complete runs)")
    ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, framealpha=0.9)
    if any(c["mann_whitney"] and c["mann_whitney"]["method"] != "exact" for c in stats["comparisons"]):
        fig.text(0.99, 0.005, "* normal approximation (tied values)", ha="right", va="bottom", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return {"file": str(path), "used": used, "not_used": not_used,
            "note": "bracket from the first group of a comparison to the second; p for H1 'first > second'"}


# ---------------------------------------------------------------------- Fig. 6 and the mass sweep
def _models(rob: dict) -> tuple[list[str], list[str]]:
    """The models behind a figure: the primary robustness group's."""
    group = rob.get("primary")
    mine = [m for m in rob["models"] if m.get("group", group) == group]
    used = [m["label"] for m in mine if m["status"] == "used"]
    return used, [f"{m['label']}: {m['note']}" for m in mine if m["status"] != "used"]


def _metric(c: dict, key: str, scale: float) -> tuple[float | None, float | None, list[float]]:
    m = c["metrics"].get(key) or {}
    vals = [scale * v for v in (m.get("per_model") or {}).values() if v is not None]
    mean = None if m.get("mean") is None else scale * m["mean"]
    std = None if m.get("std") is None else scale * m["std"]
    return mean, std, vals


def robustness(rob: dict, path: Path) -> dict:
    """Fig. 6: per condition, first-touch success and hold fraction side by side (both in
    %; the paper's six conditions, then joint friction and the future-work set; the mass
    sweep has its own figure): bars = mean ± std over the best models, dots = models,
    diamonds = the paper's Fig. 6. Nothing is written when there are no conditions (the
    return says why)."""
    used, not_used = _models(rob)
    conds = [c for c in rob["conditions"] if c["family"] != "mass_sweep"]
    if not conds:
        return {"file": None, "used": used, "not_used": not_used,
                "note": "not written: no robustness conditions (outside the mass sweep) in the results"}
    order = {"paper": 0, "joint_friction": 1, "future": 3}
    conds.sort(key=lambda c: order.get(c["family"], 2))  # stable: the runner's order inside a family
    fig, ax = plt.subplots(figsize=(max(9.0, 0.8 * len(conds) + 3), 6.0))
    rng = np.random.default_rng(0)
    fam_color = {"paper": "tab:blue", "joint_friction": "tab:orange", "future": "tab:green"}
    w = 0.36
    for i, c in enumerate(conds):
        color = fam_color.get(c["family"], "tab:grey")
        for dx, key, style in ((-w / 2, "first_touch_success", {"alpha": 0.55}),
                               (w / 2, "hold_fraction", {"alpha": 0.25, "hatch": "///"})):
            mean, std, vals = _metric(c, key, 100.0)
            if mean is None:
                ax.text(i + dx, 1, "n/a", ha="center", fontsize=6, rotation=90)
                continue
            ax.bar(i + dx, mean, width=w, color=color, edgecolor=color, yerr=std, capsize=3,
                   error_kw={"lw": 1}, **style)
            ax.scatter(i + dx + rng.uniform(-0.07, 0.07, len(vals)), vals, s=9, color="k", zorder=3)
        if c.get("paper"):
            pp = c["paper"]["first_touch_success_pct"]
            ax.errorbar(i - w / 2, pp["mean"], yerr=pp["std"], fmt="D", color="k", mfc="white", ms=6, capsize=4,
                        lw=1.2, zorder=4, alpha=0.9)
    fam = [c["family"] for c in conds]
    for i in range(1, len(conds)):
        if fam[i] != fam[i - 1]:
            ax.axvline(i - 0.5, color="k", lw=0.6, ls="--", alpha=0.6)
    ax.set_xlim(-0.6, len(conds) - 0.4)
    ax.set_ylim(0, 110)
    ax.set_ylabel("%  (first touch: of episodes; hold: of steps after the touch)",
                  fontsize=8)
    ax.set_xticks(np.arange(len(conds)))
    ax.set_xticklabels([_wrap(c.get("label") or c["name"], 18) for c in conds], rotation=60, ha="right", fontsize=7)
    ax.grid(axis="y", alpha=0.3)
    handles = [mpatches.Patch(facecolor="lightgrey", edgecolor="grey", label="first-touch success (solid)"),
               mpatches.Patch(facecolor="white", edgecolor="grey", hatch="///", label="hold fraction (hatched)")]
    handles += [mpatches.Patch(color=fam_color.get(f, "tab:grey"), alpha=0.55, label=f"{f.replace('_', ' ')} conditions")
                for f in dict.fromkeys(fam)]
    handles += [mlines.Line2D([], [], ls="", marker="o", color="k", ms=3, label="per model"),
                mlines.Line2D([], [], ls="", marker="D", color="k", mfc="white", ms=5,
                              label="paper Fig. 6, first-touch (mean ± std)")]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.32), ncol=min(4, len(handles)),
              fontsize=8, frameon=False)
    ax.set_title(f"Fig. 6 — zero-shot robustness of the best models: mean ± std over {len(used)} models, "
                 f"{rob['episodes']} episodes per condition each", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return {"file": str(path), "used": used, "not_used": not_used,
            "note": "conditions: " + ", ".join(c["name"] for c in conds)}


def robustness_by_group(rob: dict, path: Path) -> dict:
    """Fig. 6b: every robustness group side by side on the paper's six conditions and the
    one-step action delay — first-touch success (top) and hold fraction (bottom), bars =
    mean ± std over each group's best models, dots = models. Written only when two or more
    groups have results."""
    groups = groups_with_results(rob)
    used = [lb for g in groups for lb in rob["by_group"][g]["models"]]
    not_used = [f"{m['label']}: {m['note']}" for m in rob["models"] if m["status"] != "used"]
    if len(groups) < 2:
        return {"file": None, "used": used, "not_used": not_used,
                "note": "not written: fewer than two robustness groups with results"}
    names = list(dict.fromkeys(c["name"] for g in groups for c in rob["by_group"][g]["conditions"]
                               if c["family"] == "paper" or c["name"].startswith("action_delay")))
    labels = {c["name"]: c.get("label") or c["name"] for g in groups for c in rob["by_group"][g]["conditions"]}
    fig, axes = plt.subplots(2, 1, figsize=(max(9.0, 1.3 * len(names) + 3), 7.5), sharex=True)
    rng = np.random.default_rng(0)
    w = 0.8 / len(groups)
    for ax, key, ylabel in ((axes[0], "first_touch_success", "first-touch success, % of episodes"),
                            (axes[1], "hold_fraction", "hold, % of steps after the touch")):
        for j, g in enumerate(groups):
            color, _ = _style(j)
            by_name = {c["name"]: c for c in rob["by_group"][g]["conditions"]}
            for i, name in enumerate(names):
                x = i - 0.4 + w * (j + 0.5)
                if name not in by_name:
                    continue
                mean, std, vals = _metric(by_name[name], key, 100.0)
                if mean is None:
                    ax.text(x, 1, "n/a", ha="center", fontsize=6, rotation=90)
                    continue
                ax.bar(x, mean, width=w, color=color, alpha=0.6, yerr=std, capsize=2, error_kw={"lw": 0.8},
                       label=f"{g} (n = {len(rob['by_group'][g]['models'])})" if i == 0 else None)
                ax.scatter(x + rng.uniform(-0.25 * w, 0.25 * w, len(vals)), vals, s=6, color="k", zorder=3)
        ax.set_ylim(0, 110)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)  # off the bars
    axes[1].set_xticks(np.arange(len(names)))
    axes[1].set_xticklabels([_wrap(labels[n], 18) for n in names], rotation=30, ha="right", fontsize=7)
    axes[0].set_title(f"Fig. 6b — zero-shot robustness per group (best models, {rob['episodes']} episodes per "
                      "condition each)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return {"file": str(path), "used": used, "not_used": not_used,
            "note": "groups: " + ", ".join(groups) + "; conditions: " + ", ".join(names)}


def mass_sweep(rob: dict, path: Path) -> dict:
    """The mass sweep: first-touch success (%) and hold fraction against the link-mass
    factor (mean ± 1 std band over models, dots per model), with the paper's ×0.5, ×1.0,
    ×1.5 values and its ≈13 % plateau past ×1.5."""
    used, not_used = _models(rob)
    conds = [c for c in rob["conditions"] if c["family"] == "mass_sweep"]
    skipped = [c["name"] for c in conds if c.get("mass_scale") is None]
    conds = sorted((c for c in conds if c.get("mass_scale") is not None), key=lambda c: c["mass_scale"])
    if not conds:
        return {"file": None, "used": used, "not_used": not_used,
                "note": "not written: no mass-sweep conditions with a mass factor in the results"}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    x = np.array([c["mass_scale"] for c in conds])
    for ax, key, scale, ylabel in ((axes[0], "first_touch_success", 100.0, "first-touch success, %"),
                                   (axes[1], "hold_fraction", 1.0, "hold fraction")):
        stats = [_metric(c, key, scale) for c in conds]
        ok = np.array([s[0] is not None for s in stats])
        mean = np.array([s[0] if s[0] is not None else np.nan for s in stats])
        std = np.array([s[1] if s[1] is not None else 0.0 for s in stats])
        ax.plot(x[ok], mean[ok], "o-", color="tab:blue", label=f"ours: mean ± 1 std (n = {len(used)} models)")
        ax.fill_between(x[ok], np.clip(mean[ok] - std[ok], 0, scale), np.clip(mean[ok] + std[ok], 0, scale),
                        color="tab:blue", alpha=0.18, lw=0)
        for xi, s in zip(x, stats):
            ax.scatter(np.full(len(s[2]), xi), s[2], s=10, color="k", alpha=0.6, zorder=3)
        if key == "first_touch_success":
            pts = [(m, paper_fig6(n)) for m, n in ((0.5, "mass 0.5"), (1.0, "nominal"), (1.5, "mass 1.5"))]
            ax.errorbar([m for m, _ in pts], [p[1]["mean"] for _, p in pts], yerr=[p[1]["std"] for _, p in pts],
                        fmt="D", color="k", mfc="white", ms=6, capsize=3, lw=1, label="paper Fig. 6 (mean ± std)")
            if x.max() > 1.5:
                ax.hlines(PAPER_MASS_PLATEAU_PCT, 1.5, x.max(), colors="k", linestyles="--", lw=1,
                          label=f"paper: plateau ≈ {PAPER_MASS_PLATEAU_PCT:.0f} % past ×1.5")
        ax.axvline(1.0, color="k", lw=0.5, alpha=0.4)
        ax.set_xlabel("link-mass factor (× nominal)")
        ax.set_ylabel(ylabel)
        ax.set_ylim(0, 1.05 * scale)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(f"Mass sweep — best models, {rob['episodes']} episodes per factor per model", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    note = "factors: " + ", ".join(f"{m:g}" for m in x)
    if skipped:
        note += "; not drawn (no mass factor): " + ", ".join(skipped)
    return {"file": str(path), "used": used, "not_used": not_used, "note": note}


# ---------------------------------------------------------------------- Fig. 3
def task_sequence(frames, path: Path) -> dict:
    """Fig. 3: the three frames of :func:`iiwa_rl_policy.study.render.render_task`."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.3))
    last = "success" if frames.reached else "closest approach (no touch)"
    titles = ["(a) reset (step 0)", f"(b) reaching (step {frames.steps[1]})", f"(c) {last} (step {frames.steps[2]})"]
    for ax, img, title, d in zip(axes, frames.images, titles, frames.distances):
        ax.imshow(img)
        ax.set_title(f"{title}\nEE–goal distance {d:.3f} m", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    g = ", ".join(f"{v:.2f}" for v in frames.goal)
    fig.suptitle(f"Fig. 3 — reaching a Stage-3 goal ({g}) m; red sphere: success radius {frames.threshold:g} m",
                 fontsize=10)
    fig.text(0.5, 0.01, _wrap(f"driven by the {frames.policy}; episode seed {frames.episode_seed}", 160),
             ha="center", va="bottom", fontsize=7)
    fig.tight_layout(rect=(0, 0.04, 1, 0.95))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return {"file": str(path), "used": [frames.policy], "not_used": [],
            "note": f"episode seed {frames.episode_seed}; " + ("touched the goal" if frames.reached else
                                                                "did not touch the goal: closest approach shown")}


__all__ = ["final_performance", "learning_curves", "mass_sweep", "robustness", "robustness_by_group",
           "task_sequence"]
