"""Summarize every run under runs/ (or the given run dirs) from its evaluations.json.

Prints one line per run — steps done, the env step at which each stage began, the
convergence step, the final success (mean of the last 5 evaluations), the best
evaluation and the last evaluation's control-quality figures — and, with --out, writes
the same as JSON and a Markdown table.

With --keep DIR, copies each run's small files (evaluations.json with every evaluation,
config.yaml, run_info.json) to DIR/<profile>/<algo>/seed<N>/, so the full learning curves
can be committed without the models and replay buffers.

Usage: .venv/bin/python experiments/scripts/summarize_runs.py [RUN_DIR ...] [--out results/training_summary] [--keep results/runs]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _tb_stages(run: Path) -> list[tuple[int, float]]:
    """(step, stage) of the TensorBoard scalar ``curriculum/stage`` (logged every 1,000 steps)."""
    try:
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    except ImportError:
        return []
    out = []
    for events in sorted(run.glob("tb/*/events.out.tfevents.*")):
        acc = EventAccumulator(str(events), size_guidance={"scalars": 0})
        acc.Reload()
        if "curriculum/stage" in acc.Tags().get("scalars", []):
            out += [(e.step, e.value) for e in acc.Scalars("curriculum/stage")]
    return sorted(out)


def stage_starts(ev: dict, run: Path) -> dict[int, int | str | None]:
    """Env step at which stages 2 and 3 began: exact (``stage_steps``) when the run recorded
    it, else "<=N" from TensorBoard (1,000-step resolution) or the evaluations (10,000)."""
    out: dict[int, int | str | None] = {2: None, 3: None}
    recorded = ev.get("stage_steps") or []
    if recorded and recorded[0]["stage"] != 1:
        recorded = []  # resumed from a checkpoint that predates the record: not exact
    for s in recorded:
        if s["stage"] in out and out[s["stage"]] is None:
            out[s["stage"]] = s["step"]
    tb = _tb_stages(run) if None in out.values() else []
    for k in out:
        if out[k] is None:
            seen = [step for step, stage in tb if stage >= k] or [e["step"] for e in ev["evaluations"] if e["stage"] >= k]
            out[k] = f"<={seen[0]}" if seen else None
    return out


def _r(v, nd: int = 3):
    return None if v is None else round(float(v), nd)


def summarize(run: Path) -> dict:
    ev = json.loads((run / "evaluations.json").read_text())
    evals = ev["evaluations"]
    last = evals[-1] if evals else {}
    starts = stage_starts(ev, run) if ev["algo"] == "curriculum-sac-her" else {2: None, 3: 0}
    return {
        "run": str(run),
        "algo": ev["algo"],
        # the profile the run was started with (runs/<profile>/<algo>/seed<N>); the config's
        # own `profile` field names only its base preset (default or paper)
        "profile": run.parent.parent.name if run.parent.name == ev["algo"] else ev["profile"],
        "seed": ev["seed"],
        "steps_done": last.get("step", 0),
        "budget": ev["steps"],
        "stage2_step": starts[2],
        "stage3_step": starts[3],
        "convergence_step": ev["convergence_step"],
        "final_success": ev["final_success"],
        "best_success": ev["best_success"],
        "best_step": ev["best_step"],
        "curve": [(e["step"], round(e["success_rate"], 3)) for e in evals],
        # (step, success, hold fraction, worst joint's chatter, EE speed at reach m/s, action rate)
        "control_curve": [(e["step"], round(e["success_rate"], 3), _r(e.get("hold_fraction")),
                           _r(e.get("chatter_max")), _r(e.get("mean_ee_speed_at_reach")), _r(e.get("action_rate")))
                          for e in evals],
        "last_eval": {k: last.get(k) for k in ("success_rate", "dwell_success_rate", "mean_return",
                                               "mean_steps_to_reach", "mean_ee_speed_at_reach", "hold_fraction",
                                               "action_rate", "chatter_max", "chatter_per_joint",
                                               "frac_at_velocity_cap")},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="*", type=Path)
    ap.add_argument("--out", type=Path, help="write <out>.json and <out>.md")
    ap.add_argument("--keep", type=Path, help="copy each run's evaluations.json, config.yaml, run_info.json here")
    args = ap.parse_args()
    runs = args.runs or sorted(p.parent for p in Path("runs").glob("*/*/seed*/evaluations.json"))
    rows = [summarize(r) for r in runs]
    fmt = lambda v: "-" if v is None else (f"{v:.3f}" if isinstance(v, float) else str(v))  # noqa: E731
    head = ("profile", "algo", "seed", "steps_done", "stage2_step", "stage3_step", "convergence_step",
            "final_success", "best_success")
    lines = ["| " + " | ".join(head) + " | EE speed at reach | hold | chatter max |",
             "|" + "---|" * (len(head) + 3)]
    for r in rows:
        q = r["last_eval"]
        lines.append("| " + " | ".join(fmt(r[h]) for h in head) + " | "
                     + " | ".join(fmt(q[k]) for k in ("mean_ee_speed_at_reach", "hold_fraction", "chatter_max"))
                     + " |")
    print("\n".join(lines))
    for r in rows:
        print(f"{r['profile']}/{r['algo']}/seed{r['seed']} curve: {r['curve']}")
    if args.keep:
        import shutil

        for run, r in zip(runs, rows):
            dest = args.keep / r["profile"] / r["algo"] / f"seed{r['seed']}"
            dest.mkdir(parents=True, exist_ok=True)
            for name in ("evaluations.json", "config.yaml", "run_info.json"):
                if (run / name).is_file():
                    shutil.copy2(run / name, dest / name)
        print(f"kept the small files of {len(rows)} runs under {args.keep}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.with_suffix(".json").write_text(json.dumps(rows, indent=2))
        args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
