"""``iiwa-rl study report``: known synthetic runs give the known table, the statistics
match scipy and hand calculations, every run is accounted for, the files are written."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.stats
import yaml

from conftest import REPO
from iiwa_rl_policy.study import stats as S
from iiwa_rl_policy.study.aggregate import study_stats, table3
from iiwa_rl_policy.study.markdown import robustness_markdown, table3_markdown
from iiwa_rl_policy.study.paper_numbers import PAPER_FIG6, paper_fig6
from iiwa_rl_policy.study.robustness_summary import mass_scale, robustness_summary
from iiwa_rl_policy.study.run_records import load_run, load_runs
from iiwa_rl_policy.study.spec import Study

FREQ, STEPS = 10_000, 100_000

STUDY = {
    "name": "synthetic",
    "steps": STEPS,
    "groups": [
        {"name": "Cur", "algo": "curriculum-sac-her", "profile": "default", "seeds": [1, 2, 3]},
        {"name": "Base", "algo": "sac-her", "profile": "default", "seeds": [11, 12, 13, 14]},
        {"name": "Slow", "algo": "ddpg", "profile": "paper", "seeds": [21, 22]},
    ],
    "comparisons": [["Cur", "Base"], ["Cur", "Slow"]],
    "robustness": {"groups": ["Cur"], "episodes": 100, "seed": 777},
}

#: success rates per evaluation (every 10,000 steps)
CURVES = {
    ("Cur", 1): [0, 0.2, 0.5, 0.8, 0.9, 0.9, 1, 1, 1, 1],  # final 0.98, converges at 40k
    ("Cur", 2): [0, 0, 0.1, 0.3, 0.6, 0.8, 0.8, 0.85, 0.9, 0.9],  # final 0.85, converges at 60k
    ("Cur", 3): [0, 0.5, 0.9, 0.9, 0.9, 0.9],  # incomplete: step 60k of 100k
    ("Base", 11): [0.1] * 10,  # final 0.10, never converges
    ("Base", 12): [0, 0, 0, 0, 0, 0.3, 0.3, 0.3, 0.3, 0.3],  # final 0.30
    # Base 13: no run folder (missing); Base 14: evaluations.json of another seed (mismatch)
    ("Slow", 21): [0] * 7 + [0.8, 0.9, 1.0],  # converges at 80k
    ("Slow", 22): [0] * 5 + [0.9] * 5 + [0.0, 0.0],  # converges at 60k; two evaluations past the budget
}


def _history(rates):
    return [{"step": (i + 1) * FREQ, "episodes": 30, "success_rate": r, "mean_return": -100.0 * (1 - r),
             "mean_length": 100.0, "hold_fraction": 0.9, "chatter_max": 0.05} for i, r in enumerate(rates)]


def _write_run(study_dir: Path, group: dict, seed: int, rates, claimed_seed: int | None = None) -> Path:
    run = study_dir / group["profile"] / group["algo"] / f"seed{seed}"
    run.mkdir(parents=True)
    (run / "config.yaml").write_text(yaml.safe_dump({"algo": group["algo"], "seed": seed,
                                                     "evaluation": {"freq": FREQ, "episodes": 30}}))
    (run / "evaluations.json").write_text(json.dumps({
        "algo": group["algo"], "profile": "default", "seed": seed if claimed_seed is None else claimed_seed,
        "steps": STEPS, "evaluations": _history(rates), "wall_time_s": 360.0 * len(rates)}))
    return run


def _condition(name, family, first_touch, hold, sim=None):
    """One condition as iiwa_rl_policy.study.robustness writes it."""
    return {"name": name, "family": family, "label": name.replace("_", " "), "sim": sim or {}, "task": {},
            "first_touch_success": first_touch, "chatter_per_joint": [0.01] * 7,
            "dwell_success": first_touch, "hold_fraction": hold, "inside_at_limit": 0.5, "chatter_max": 0.01,
            "ee_speed_at_reach": 1.0}


def _robustness(study_dir: Path, seed: int, ft: float, hold, episodes: int = 100, algo: str = "curriculum-sac-her",
                group: str = "Cur") -> None:
    path = study_dir / "robustness" / "default" / algo / f"seed{seed}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    conds = [
        _condition("nominal", "paper", ft, hold),
        _condition("mass_x1.5", "paper", ft - 0.2, 0.5, {"mass_scale_range": [1.35, 1.65]}),
        _condition("friction_x0.5", "paper", ft, 0.8, {"lateral_friction_range": [0.25, 0.6]}),
        _condition("damping_x0.3", "future", ft - 0.1, 0.7),
        _condition("mass_per_link_pm15", "future", ft, 0.9, {"mass_scale_range": [0.85, 1.15]}),
    ] + [_condition(f"mass_sweep_x{m:g}", "mass_sweep", max(0.0, ft - abs(m - 1.0) * 0.5), 0.8,
                    {"mass_scale_range": [0.9 * m, 1.1 * m]}) for m in (0.5, 1.0, 1.5, 2.0)]
    path.write_text(json.dumps({"model": f"runs/seed{seed}/best_model.zip", "run": f"default/{algo}/seed{seed}",
                                "group": group, "episodes": episodes, "seed": 777, "dwell_steps": 30,
                                "conditions": conds, "wall_time_s": 1.0}))


@pytest.fixture
def study_dir(tmp_path) -> Path:
    d = tmp_path / "study"
    groups = {g["name"]: g for g in STUDY["groups"]}
    for (name, seed), rates in CURVES.items():
        _write_run(d, groups[name], seed, rates)
    _write_run(d, groups["Base"], 14, [0.5] * 10, claimed_seed=99)
    _robustness(d, 1, 0.9, 0.95)
    _robustness(d, 2, 0.8, None)  # hold fraction null: left out of mean and listed
    _robustness(d, 3, 0.1, 0.1)  # its training run is incomplete: excluded
    return d


@pytest.fixture
def study_path(tmp_path) -> Path:
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(STUDY, sort_keys=False))
    return path


@pytest.fixture
def study(study_path) -> Study:
    return Study.load(study_path)


def _report(study, study_dir):
    runs = load_runs(study, study_dir)
    table = table3(study, study_dir, runs, seed=0, resamples=2000)
    stats = study_stats(study, table, runs, seed=0, resamples=2000)
    return runs, table, {g["name"]: g for g in table["groups"]}, stats


# ---------------------------------------------------------------------- Table 3
def test_known_runs_give_the_known_table(study, study_dir):
    runs, table, rows, _ = _report(study, study_dir)
    cur, base, slow = rows["Cur"], rows["Base"], rows["Slow"]

    assert cur["used_seeds"] == [1, 2]
    fs = cur["final_success_pct"]
    assert fs["per_seed"] == pytest.approx({"1": 98.0, "2": 85.0})
    assert fs["mean"] == pytest.approx(91.5)
    assert fs["std"] == pytest.approx(np.std([98.0, 85.0], ddof=1))  # sample std
    c = cur["convergence"]
    assert c["per_seed"] == {"1": 40_000, "2": 60_000}
    assert (c["converged"], c["of"], c["mean_step"]) == (2, 2, 50_000)
    assert 40_000 <= c["ci95"][0] <= c["ci95"][1] <= 60_000
    # return: mean of the last five evaluations' mean_return, then mean ± std over seeds
    r1, r2 = -100 * (1 - 0.98), -100 * (1 - 0.85)
    assert cur["average_return"]["mean"] == pytest.approx((r1 + r2) / 2)
    assert cur["average_return"]["std"] == pytest.approx(np.std([r1, r2], ddof=1))

    assert base["used_seeds"] == [11, 12]
    assert base["final_success_pct"]["mean"] == pytest.approx(20.0)
    assert base["convergence"] == {"converged": 0, "of": 2, "mean_step": None, "ci95": None,
                                   "per_seed": {"11": None, "12": None}, "not_converged": [11, 12]}

    # evaluations past the budget are not used: Slow 22's final is 0.9, not a mean with the zeros
    assert slow["final_success_pct"]["per_seed"]["22"] == pytest.approx(90.0)
    assert slow["convergence"]["per_seed"] == {"21": 80_000, "22": 60_000}
    assert "2 evaluations after step 100,000 not used" in next(r for r in slow["runs"] if r["seed"] == 22)["note"]

    # every run not used is named, with why
    assert cur["not_used"] == [{"seed": 3, "status": "incomplete", "note": "incomplete: step 60,000 of 100,000"}]
    why = {r["seed"]: r["status"] for r in base["not_used"]}
    assert why == {13: "missing", 14: "mismatch"}
    assert "seed=99" in next(r["note"] for r in base["not_used"] if r["seed"] == 14)

    # the paper's rows beside ours, by algorithm
    assert cur["paper"]["final_success_pct"] == {"mean": 84.8, "std": 11.0}
    assert base["paper"]["final_success_pct"] == {"mean": 70.3, "std": 33.6}
    assert slow["paper"]["average_return"] == {"mean": -42.2, "std": 3.8}


def test_trainer_time_is_summed_over_the_complete_runs_and_shown(study, study_dir):
    _, table, _, stats = _report(study, study_dir)
    c = table["compute"]
    # complete: Cur 1, 2, Base 11, 12, Slow 21 (10 evaluations, 3,600 s each) and Slow 22 (12: 4,320 s)
    assert c["complete"] == {"runs": 6, "timed": 6, "train_time_s": 5 * 3600.0 + 4320.0}
    # with the incomplete Cur 3 (6 evaluations); missing 13 and mismatched 14 are not counted
    assert c["all"] == {"runs": 7, "timed": 7, "train_time_s": 5 * 3600.0 + 4320.0 + 2160.0}
    assert c["per_group"]["Slow"]["train_time_s"] == 7920.0
    md = table3_markdown(table, stats)
    assert "Trainer time: 6.20 h over the 6 complete runs; 6.80 h with the incomplete ones" in md
    assert next(line for line in md.splitlines() if line.startswith("| Slow | 22 |")).endswith("| 1.20 |")


def test_markdown_shows_ours_the_papers_and_every_run_not_used(study, study_dir):
    _, table, _, stats = _report(study, study_dir)
    md = table3_markdown(table, stats, "iiwa-rl study report X")
    cur_row = next(line for line in md.splitlines() if line.startswith("| Cur "))
    assert "91.5 ± 9.2" in cur_row and "84.8 ± 11.0" in cur_row and "2 of 2" in cur_row
    assert "50,000 [" in cur_row and "2 of 3; 3 incomplete: step 60,000 of 100,000" in cur_row
    base_row = next(line for line in md.splitlines() if line.startswith("| Base "))
    assert "> 100,000 (none converged)" in base_row and "missing: 13" in base_row and "14 mismatch" in base_row
    assert "sample standard deviation" in md and "2,000 resamples" in md
    assert "- Cur seed 3: incomplete: step 60,000 of 100,000" in md
    assert "- Base seed 13: missing: no run folder" in md


def test_a_run_without_evaluations_yet_is_incomplete(tmp_path):
    study = Study.from_dict({**STUDY, "groups": STUDY["groups"][:1], "comparisons": [], "robustness": None})
    run = tmp_path / "default" / "curriculum-sac-her" / "seed1"
    run.mkdir(parents=True)
    rec = load_run(study.groups[0], 1, tmp_path, STEPS)
    assert rec.status == "incomplete" and "step 0 of 100,000" in rec.note
    (run / "evaluations.json").write_text("{not json")
    rec = load_run(study.groups[0], 1, tmp_path, STEPS)
    assert rec.status == "unreadable" and not rec.complete


def test_a_gap_in_the_evaluations_is_incomplete(tmp_path):
    group = Study.from_dict({**STUDY, "comparisons": [], "robustness": None}).groups[0]
    run = _write_run(tmp_path, STUDY["groups"][0], 1, [1.0] * 10)
    data = json.loads((run / "evaluations.json").read_text())
    del data["evaluations"][4]  # no evaluation at 50,000
    (run / "evaluations.json").write_text(json.dumps(data))
    rec = load_run(group, 1, tmp_path, STEPS)
    assert rec.status == "incomplete" and "no evaluation at step 50,000" in rec.note


# ---------------------------------------------------------------------- statistics
def test_p_values_are_scipys_on_the_same_data(study, study_dir):
    runs, _, rows, stats = _report(study, study_dir)
    for c in stats["comparisons"]:
        a = [100 * r.final_success for r in runs[c["a"]] if r.complete]
        b = [100 * r.final_success for r in runs[c["b"]] if r.complete]
        ref = scipy.stats.mannwhitneyu(a, b, alternative="greater")
        mw = c["mann_whitney"]
        assert mw["U"] == ref.statistic and mw["p"] == ref.pvalue
        assert (mw["n1"], mw["n2"]) == (len(a), len(b))
    cur_base = stats["comparisons"][0]
    assert cur_base["mann_whitney"]["method"] == "exact"  # no ties
    assert cur_base["mann_whitney"]["p"] == pytest.approx(1 / 6)  # both of a above both of b: 1 / C(4, 2)
    sa, sb = np.std([98, 85], ddof=1), np.std([10, 30], ddof=1)
    assert cur_base["variance_compression_pct"] == pytest.approx((1 - sa / sb) * 100)
    assert cur_base["sample_complexity_reduction_pct"] is None  # Base never converges
    assert cur_base["paper"]["p"] == 0.028
    red = stats["comparisons"][1]["sample_complexity_reduction_pct"]
    assert red["point"] == pytest.approx((1 - 50_000 / 70_000) * 100)
    assert red["ci95"][0] <= red["point"] <= red["ci95"][1]
    # the learning-curve area: the mean of every evaluation within the budget, per seed
    area = stats["learning_area"]["Cur"]["per_seed"]
    assert area["1"] == pytest.approx(100 * np.mean(CURVES[("Cur", 1)]))
    assert area["2"] == pytest.approx(100 * np.mean(CURVES[("Cur", 2)]))
    assert stats["learning_area"]["Slow"]["per_seed"]["22"] == pytest.approx(100 * np.mean(CURVES[("Slow", 22)][:10]))
    assert cur_base["mann_whitney_learning_area"]["U"] == 4.0  # both Cur areas above both Base areas


def test_paper_p_values_are_exact_mann_whitney():
    """With 5 vs 5 untied values the exact one-tailed p is (count of rankings) / C(10, 5)
    = k / 252: the paper's 0.008 is 2/252 and 0.028 is 7/252."""
    mw = S.mann_whitney_greater([6, 7, 8, 9, 10], [1, 2, 3, 4, 5])
    assert mw["method"] == "exact" and mw["p"] == pytest.approx(1 / 252) and mw["U"] == 25
    mw = S.mann_whitney_greater([5, 7, 8, 9, 10], [1, 2, 3, 4, 6])
    assert mw["p"] == pytest.approx(2 / 252)
    tied = S.mann_whitney_greater([1.0, 1.0, 0.9], [0.5, 1.0])
    assert tied["ties"] and tied["method"].startswith("asymptotic")
    assert tied["p"] == scipy.stats.mannwhitneyu([1.0, 1.0, 0.9], [0.5, 1.0], alternative="greater").pvalue
    assert not tied["all_tied"]
    same = S.mann_whitney_greater([1.0] * 5, [1.0] * 2)  # 100 % on every seed of both: nothing to order
    assert same["all_tied"] and same["p"] == scipy.stats.mannwhitneyu([1.0] * 5, [1.0] * 2, alternative="greater").pvalue
    assert S.mann_whitney_greater([], [1.0]) is None


def test_variance_compression_is_the_papers_std_ratio():
    assert S.variance_compression(11.0, 33.6) == pytest.approx(67.26, abs=0.01)  # the paper's "67 %"
    assert S.variance_compression(5.0, 0.0) is None and S.variance_compression(None, 3.0) is None


def test_iqm_by_hand_and_as_scipys_trim_mean():
    assert S.iqm([0.0, 1.0, 2.0, 3.0, 100.0]) == pytest.approx(2.0)  # n = 5: drop one each end
    assert S.iqm([4.0, 1.0, 3.0, 2.0]) == pytest.approx(2.5)  # n = 4: mean of 2 and 3
    assert S.iqm([1.0, 2.0, 9.0]) == pytest.approx(4.0)  # n = 3: floor(0.75) = 0 dropped
    x = np.random.default_rng(1).normal(size=(7, 13))
    assert S.iqm(x) == pytest.approx(scipy.stats.trim_mean(x, 0.25, axis=None))
    np.testing.assert_allclose(S.iqm(x, axis=1), scipy.stats.trim_mean(x, 0.25, axis=1))


def test_bootstrap_is_seeded_and_right_on_a_hand_case():
    x = [10.0, 20.0, 35.0, 40.0, 90.0]
    a = S.bootstrap_mean_ci(x, S.rng_for(0, "g"), 5000)
    assert a == S.bootstrap_mean_ci(x, S.rng_for(0, "g"), 5000)
    assert a != S.bootstrap_mean_ci(x, S.rng_for(1, "g"), 5000)
    assert S.bootstrap_mean_ci([7.0, 7.0, 7.0], S.rng_for(0), 100) == (7.0, 7.0)
    # two values {0, 1}: resampled means are 0, 0.5, 1 with probability 1/4, 1/2, 1/4, so
    # the 2.5th and 97.5th percentiles of many replicates are exactly 0 and 1
    assert S.bootstrap_mean_ci([0.0, 1.0], S.rng_for(0), 20_000) == (0.0, 1.0)
    assert S.bootstrap_mean_ci([], S.rng_for(0)) is None
    q1 = S.iqm_with_ci(x, S.rng_for(3, "iqm"), 4000)
    assert q1 == S.iqm_with_ci(x, S.rng_for(3, "iqm"), 4000)
    assert q1["iqm"] == pytest.approx((20 + 35 + 40) / 3) and q1["ci95"][0] <= q1["iqm"] <= q1["ci95"][1]


def test_stratified_bootstrap_resamples_within_each_task():
    """Task 0's runs are all 0 and task 1's all 1: resampling within tasks keeps every
    replicate's mean at exactly 0.5 (an unstratified bootstrap would spread it)."""
    scores = np.column_stack([np.zeros(4), np.ones(4)])
    lo, hi = S.stratified_bootstrap_ci(scores, lambda r: r.reshape(r.shape[0], -1).mean(axis=1), S.rng_for(0), 1000)
    assert lo == hi == 0.5


# ---------------------------------------------------------------------- robustness
def test_robustness_summary_over_the_complete_runs_models(study, study_dir):
    runs = load_runs(study, study_dir)
    rob = robustness_summary(study, study_dir, runs)
    status = {m["seed"]: m["status"] for m in rob["models"]}
    assert status == {1: "used", 2: "used", 3: "excluded"}
    assert "training run incomplete" in next(m["note"] for m in rob["models"] if m["seed"] == 3)
    nominal = next(c for c in rob["conditions"] if c["name"] == "nominal")
    ft = nominal["metrics"]["first_touch_success"]
    assert ft["mean"] == pytest.approx(0.85) and ft["std"] == pytest.approx(np.std([0.9, 0.8], ddof=1))
    assert ft["per_model"] == {"Cur seed 1": 0.9, "Cur seed 2": 0.8}
    hold = nominal["metrics"]["hold_fraction"]
    assert hold["n"] == 1 and hold["mean"] == 0.95 and hold["null_models"] == ["Cur seed 2"]
    assert nominal["paper"]["first_touch_success_pct"] == {"mean": 94.0, "std": 9.5}
    by_name = {c["name"]: c for c in rob["conditions"]}
    assert by_name["mass_x1.5"]["paper"]["condition"] == "mass ×1.5"
    assert by_name["friction_x0.5"]["paper"]["condition"] == "low friction"
    assert by_name["damping_x0.3"]["paper"] is None
    assert "chatter_per_joint" not in nominal["metrics"]  # lists are not averaged
    assert [c["mass_scale"] for c in rob["conditions"] if c["family"] == "mass_sweep"] == [0.5, 1.0, 1.5, 2.0]
    assert by_name["mass_per_link_pm15"]["mass_scale"] is None  # not a sweep point


def test_robustness_groups_are_summarized_apart_never_pooled(study_path, study_dir, tmp_path):
    data = yaml.safe_load(study_path.read_text())
    data["robustness"]["groups"] = ["Cur", "Base"]
    study = Study.from_dict(data)
    _robustness(study_dir, 11, 0.5, 0.2, algo="sac-her", group="Base")
    _robustness(study_dir, 12, 0.3, 0.4, algo="sac-her", group="Base")
    rob = robustness_summary(study, study_dir, load_runs(study, study_dir))
    assert rob["primary"] == "Cur" and rob["groups"] == ["Cur", "Base"]
    # the top level (Fig. 6, the paper's column) is the primary group's alone
    nominal = next(c for c in rob["conditions"] if c["name"] == "nominal")
    assert nominal["metrics"]["first_touch_success"]["mean"] == pytest.approx(0.85)
    assert nominal["models"] == ["Cur seed 1", "Cur seed 2"]
    base = rob["by_group"]["Base"]
    assert base["models"] == ["Base seed 11", "Base seed 12"]
    b_nominal = next(c for c in base["conditions"] if c["name"] == "nominal")
    assert b_nominal["metrics"]["first_touch_success"]["mean"] == pytest.approx(0.4)
    assert b_nominal["metrics"]["hold_fraction"]["std"] == pytest.approx(np.std([0.2, 0.4], ddof=1))
    status = {m["label"]: m["status"] for m in rob["models"] if m["group"] == "Base"}
    assert status == {"Base seed 11": "used", "Base seed 12": "used", "Base seed 13": "missing",
                      "Base seed 14": "missing"}
    md = robustness_markdown(rob)
    row = next(line for line in md.splitlines() if line.startswith("| nominal |") and "/" in line)
    assert "40.0 ± 14.1 / 0.300 ± 0.141" in row and row.count("/") == 2
    from iiwa_rl_policy.study import figures
    made = figures.robustness_by_group(rob, tmp_path / "fig6b.png")
    assert made["file"] and (tmp_path / "fig6b.png").stat().st_size > 10_000
    assert "mass_x1.5" in made["note"] and "damping" not in made["note"]
    assert figures.robustness(rob, tmp_path / "fig6.png")["used"] == ["Cur seed 1", "Cur seed 2"]


def test_robustness_with_other_episodes_is_excluded(study, study_dir):
    _robustness(study_dir, 2, 0.8, 0.9, episodes=30)
    rob = robustness_summary(study, study_dir, load_runs(study, study_dir))
    m2 = next(m for m in rob["models"] if m["seed"] == 2)
    assert m2["status"] == "excluded" and "episodes=30" in m2["note"]


def test_condition_names_match_the_papers():
    # the runner's names (iiwa_rl_policy.study.robustness.CONDITIONS) and a few spellings
    for name, key in [("nominal", "nominal"), ("friction_x2.0", "high friction"), ("friction_x0.5", "low friction"),
                      ("mass_x0.5", "mass ×0.5"), ("friction_high", "high friction"), ("High friction", "high friction"),
                      ("low_friction", "low friction"), ("mass_x1.5", "mass ×1.5"), ("mass ×0.5", "mass ×0.5"),
                      ("mass_x1.5_friction_x2.0", "mass ×1.5 + friction ×2.0"),
                      ("Mass ×1.5 + friction ×2", "mass ×1.5 + friction ×2.0")]:
        assert paper_fig6(name)[0] == key, name
    assert paper_fig6("damping_x0.3") is None and paper_fig6("mass_x1.25") is None


# ---------------------------------------------------------------------- the command and files
def _png(path: Path) -> bool:
    return path.is_file() and path.stat().st_size > 1000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_command_writes_tables_stats_figures_and_readme(study_path, study_dir, tmp_path):
    from iiwa_rl_policy.cli.main import main

    out = tmp_path / "report"
    out.mkdir()
    (out / "fig3_task.png").write_bytes(b"stale")  # not rendered this time: must not survive
    rc = main(["study", "report", str(study_dir), "--out", str(out), "--study", str(study_path),
               "--resamples", "1000", "--no-render"])
    assert rc == 0
    for name in ("table3.md", "table3.json", "stats.json", "robustness.json", "README.md"):
        assert (out / name).stat().st_size > 100, name
    for name in ("fig4_learning_curves.png", "fig5_final_performance.png", "fig6_robustness.png",
                 "fig_mass_sweep.png"):
        assert _png(out / name), name
    assert not (out / "fig3_task.png").exists()
    readme = (out / "README.md").read_text()
    assert "--resamples 1000 --no-render" in readme
    assert "Cur seed 3: incomplete: step 60,000 of 100,000" in readme and "Base seed 13: missing" in readme
    assert "Cur: 1, 2" in readme  # the runs each figure used
    assert json.loads((out / "table3.json").read_text())["bootstrap"]["resamples"] == 1000


def test_report_command_errors_are_one_line(tmp_path, capsys):
    from iiwa_rl_policy.cli.main import main

    assert main(["study", "report", str(tmp_path / "nowhere")]) == 2
    assert "no such study folder" in capsys.readouterr().err
    assert main(["study", "report", str(tmp_path), "--study", str(tmp_path / "none.yaml")]) == 2
    assert "study file not found" in capsys.readouterr().err


def test_report_reads_the_study_file_the_runs_were_started_with(study_path, study_dir, tmp_path):
    from iiwa_rl_policy.cli.main import main

    (study_dir / "study.yaml").write_text(study_path.read_text())  # as `iiwa-rl study run` leaves it
    assert main(["study", "report", str(study_dir), "--out", str(tmp_path / "r"), "--resamples", "200",
                 "--no-render"]) == 0
    table = json.loads((tmp_path / "r" / "table3.json").read_text())
    assert table["study"] == "synthetic" and table["study_file"] == str(study_dir / "study.yaml")


def test_figures_with_no_robustness_results_are_not_written(study, tmp_path):
    from iiwa_rl_policy.study.writer import write_report

    d = tmp_path / "empty"
    _write_run(d, STUDY["groups"][0], 1, CURVES[("Cur", 1)])
    m = write_report(study, d, tmp_path / "out", resamples=200, render=False)
    assert _png(tmp_path / "out" / "fig4_learning_curves.png")
    assert m["figures"]["fig6"]["file"] is None and not (tmp_path / "out" / "fig6_robustness.png").exists()
    assert "not written" in (tmp_path / "out" / "README.md").read_text()


def test_fig3_renders_the_scripted_reacher_without_a_model(study, study_dir, tmp_path):
    from iiwa_rl_policy.study import figures, render

    runs = load_runs(study, study_dir)
    assert render.choose_model(runs, ["Cur"]) is None  # no best_model.zip in the synthetic runs
    t0 = time.monotonic()
    frames = render.render_task(None)
    info = figures.task_sequence(frames, tmp_path / "fig3.png")
    assert time.monotonic() - t0 < 60
    assert frames.reached and frames.distances[-1] <= frames.threshold
    assert frames.steps[0] == 0 < frames.steps[1] < frames.steps[2]
    assert all(img.shape == (480, 640, 3) and img.std() > 5 for img in frames.images)
    assert _png(Path(info["file"])) and "scripted" in info["used"][0]


def test_report_core_imports_without_pybullet_or_matplotlib(subprocess_env):
    code = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('pybullet', 'matplotlib', 'torch', 'rclpy'):
            raise ImportError(name + ' is blocked in this test')
sys.meta_path.insert(0, Block())
import iiwa_rl_policy.study.paper_numbers, iiwa_rl_policy.study.run_records, iiwa_rl_policy.study.aggregate
import iiwa_rl_policy.study.robustness_summary, iiwa_rl_policy.study.markdown
import iiwa_rl_policy.study.stats, iiwa_rl_policy.training.metrics
print('PURE-OK')
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=subprocess_env)
    assert out.returncode == 0, out.stderr
    assert "PURE-OK" in out.stdout


def test_fig3_uses_a_best_model_of_the_study_when_there_is_one(study, study_dir, tmp_path):
    import shutil

    from iiwa_rl_policy.study.writer import _fig3

    bundled = REPO / "models" / "curriculum_sac_her"
    run = study_dir / "default" / "curriculum-sac-her" / "seed2"
    for name in ("best_model.zip", "best_model.config.yaml"):
        shutil.copy(bundled / name, run / name)
    runs = load_runs(study, study_dir)
    info = _fig3(study, runs, tmp_path / "fig3.png")
    assert info["used"] == ["Cur seed 2"] and "best_model.zip of Cur seed 2" in info["note"]
    assert _png(tmp_path / "fig3.png")


def test_every_paper_condition_of_the_runner_has_the_papers_number():
    from iiwa_rl_policy.study.robustness import CONDITIONS

    paper = [c.name for c in CONDITIONS if c.family == "paper"]
    assert all(paper_fig6(n) for n in paper), paper
    assert {paper_fig6(n)[0] for n in paper} == set(PAPER_FIG6)
    sweep = [c for c in CONDITIONS if c.family == "mass_sweep"]
    assert all(mass_scale({"name": c.name, "family": c.family}) is not None for c in sweep)
