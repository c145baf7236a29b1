"""Our IQM and its stratified-bootstrap CI against rliable's on the studies' own numbers.

Runs in a separate venv (rliable pulls arch, pandas and seaborn, which the project does not
need; measured 2026-12-22: rliable 1.2.0 installs beside numpy 2.4.6 / scipy 1.17.1, but
arch 7.2.0 fails to import under pandas 3.1.2, so pandas < 3):

    python3 -m venv /tmp/rlvenv && /tmp/rlvenv/bin/pip install numpy==2.4.6 scipy==1.17.1 rliable "pandas<3"
    /tmp/rlvenv/bin/python experiments/scripts/rliable_check.py > results/rliable_check.json

For every group of results/paper and results/ablation_fast it prints rliable's IQM point and
95 % CI (50,000 reps, ``np.random.seed(0)``) beside ours from stats.json: final success, and
for the ablation the learning-curve area.
"""
import json, sys, numpy as np
from rliable import library as rly, metrics
out = {}
for path, key in (("results/paper/stats.json", "iqm"), ("results/ablation_fast/stats.json", "iqm"), ("results/ablation_fast/stats.json", "learning_area")):
    s = json.load(open(path))
    t = json.load(open(path.replace("stats.json", "table3.json")))
    for g in t["groups"]:
        if key == "iqm":
            vals = [g["final_success_pct"]["per_seed"][str(x)] for x in g["used_seeds"]]
        else:
            vals = list(s["learning_area"][g["name"]]["per_seed"].values())
        if not vals: continue
        scores = {g["name"]: np.array(vals, dtype=float).reshape(-1, 1)}
        np.random.seed(0)
        point, ci = rly.get_interval_estimates(scores, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=50000)
        ours = s[key][g["name"]]
        out[f"{path.split('/')[1]} {key} {g['name']}"] = {"rliable": [float(point[g['name']][0]), [float(c) for c in ci[g['name']][:, 0]]],
                                                       "ours": [ours["iqm_pct"], ours["ci95_pct"]]}
json.dump(out, sys.stdout, indent=1)
