"""A study's robustness results summed up (``robustness.json``): per robustness group, each
condition's mean ± std over the group's best models, per metric, with every model's
value, the paper's Fig. 6 number beside the paper's conditions and the mass factor of the
mass sweep. A model is used when its result file reads, matches the study's episodes and
seed, and its training run is complete; every other model is listed with why not.

Pure: numpy and scipy (no simulator, no matplotlib).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from iiwa_rl_policy.study import stats as S
from iiwa_rl_policy.study.paper_numbers import PAPER_FIG6, PAPER_MASS_PLATEAU_PCT, paper_fig6
from iiwa_rl_policy.study.run_records import RunRecord, is_number
from iiwa_rl_policy.study.spec import Study, robustness_path, spec_of

#: Per-condition figures of a robustness result (fractions, except chatter and speed).
ROBUSTNESS_METRICS = ("first_touch_success", "dwell_success", "hold_fraction", "inside_at_limit",
                      "chatter_max", "ee_speed_at_reach")
_CONDITION_KEYS = {"name", "family", "label", "sim", "task"}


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
        path = robustness_path(spec_of(g, s, study.steps), study_dir)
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
                        and (is_number(v) or v is None)]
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
            per = {label: (float(c[k]) if is_number(c.get(k)) else None) for label, c in have}
            vals = [v for v in per.values() if v is not None]
            entry["metrics"][k] = {**S.mean_std(vals), "per_model": per,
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
    if is_number(v):
        return float(v)
    r = sim.get("mass_scale_range")
    if isinstance(r, (list, tuple)) and len(r) == 2 and all(is_number(x) for x in r) and r[0] == r[1]:
        return float(r[0])
    return None


def groups_with_results(rob: dict) -> list[str]:
    """The robustness groups of ``robustness.json`` with at least one condition summarized,
    in the study's order."""
    return [g for g, v in (rob.get("by_group") or {}).items() if v["conditions"]]


__all__ = ["ROBUSTNESS_METRICS", "groups_with_results", "mass_scale", "robustness_summary"]
