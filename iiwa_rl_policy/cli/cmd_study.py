"""``iiwa-rl study run|status|report``, ``iiwa-rl robustness`` and ``iiwa-rl deploy-check``."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shlex
import time
from pathlib import Path

from iiwa_rl_policy.cli.common import _opt
from iiwa_rl_policy.errors import UserError


def _study_error(exc: Exception) -> UserError:
    return UserError(str(exc))


def default_jobs() -> int:
    return max(1, os.cpu_count() or 1)


def cmd_study_run(args: argparse.Namespace) -> int:
    from iiwa_rl_policy.study.robustness_runs import run_robustness
    from iiwa_rl_policy.study.runner import run_study
    from iiwa_rl_policy.study.spec import Study, StudyError

    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs must be >= 1, got {args.jobs}")
    try:
        study = Study.load(args.study)
    except StudyError as exc:
        raise _study_error(exc) from exc
    root = Path(args.dir or Path("runs") / study.name)
    cli = shlex.split(os.environ["IIWA_RL_CLI"]) if os.environ.get("IIWA_RL_CLI") else None
    t0 = time.monotonic()
    log = lambda msg: print(f"[study {time.strftime('%H:%M:%S')}] {msg}", flush=True)  # noqa: E731
    try:
        summary = run_study(Path(args.study), root, args.jobs or default_jobs(), args.backend, args.address, cli, log,
                            args.only)
        if not args.no_robustness:
            run_robustness(study, root, log)
    except StudyError as exc:
        raise _study_error(exc) from exc
    failed = {k: v for k, v in summary.items() if str(v).startswith("exit") and v != "exit 0"}
    log(f"{len(summary)} runs, {sum(v == 'skip' for v in summary.values())} finished before, "
        f"{len(failed)} failed; {time.monotonic() - t0:.0f} s; `iiwa-rl study status {root}`")
    if failed:
        raise UserError(f"runs failed: {', '.join(f'{k} ({v})' for k, v in failed.items())}; see their .log files")
    return 0


def cmd_study_robustness(args: argparse.Namespace) -> int:
    """The robustness suite alone, on the runs finished so far (results newer than their
    model are kept): a study that spans sessions gets each run's figures as it finishes."""
    from iiwa_rl_policy.study.robustness_runs import run_robustness
    from iiwa_rl_policy.study.spec import Study, StudyError

    try:
        study = Study.load(args.study)
    except StudyError as exc:
        raise _study_error(exc) from exc
    root = Path(args.dir or Path("runs") / study.name)
    if not root.is_dir():
        raise UserError(f"{root} is not a study directory (run `iiwa-rl study run {args.study}` first)")
    log = lambda msg: print(f"[study {time.strftime('%H:%M:%S')}] {msg}", flush=True)  # noqa: E731
    written = run_robustness(study, root, log)
    log(f"robustness: {len(written)} new result(s); `iiwa-rl study report {root}`")
    return 0


def _fmt_eta(s: float | None) -> str:
    if s is None:
        return "-"
    h, m = divmod(int(s) // 60, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m"


def cmd_study_status(args: argparse.Namespace) -> int:
    from iiwa_rl_policy.study.run_state import status
    from iiwa_rl_policy.study.spec import Study, StudyError

    root = Path(args.dir)
    stored = root / "study.yaml"
    if not stored.is_file():
        raise UserError(f"{root} is not a study directory (no study.yaml); start one with `iiwa-rl study run`")
    try:
        study = Study.load(stored)
        rows = [status(spec, root) for spec in study.runs()]
    except StudyError as exc:
        raise _study_error(exc) from exc
    if args.json:
        print(json.dumps([{"run": r.spec.key, "group": r.spec.group, "state": r.state, "step": r.step,
                           "steps": r.spec.steps, "stage": r.stage, "eta_s": r.eta_s, "revision": r.revision,
                           "note": r.note} for r in rows], indent=2))
        return 0
    counts = {s: sum(r.state == s for r in rows) for s in ("done", "running", "partial", "left", "stale")}
    print(f"study {study.name} in {root}: {counts['done']} done, {counts['running']} running, "
          f"{counts['partial'] + counts['left'] + counts['stale']} left ({counts['partial']} partial, "
          f"{counts['stale']} with another config) of {len(rows)}")
    print(f"{'run':<34} {'group':<36} {'state':<8} {'step':>14} {'stage':>5} {'ETA':>7}")
    for r in rows:
        step = f"{r.step}/{r.spec.steps}"
        print(f"{r.spec.key:<34} {r.spec.group:<36} {r.state:<8} {step:>14} {r.stage if r.stage else '-':>5} "
              f"{_fmt_eta(r.eta_s) if r.state in ('running', 'partial') else '-':>7}")
    return 0


def cmd_robustness(args: argparse.Namespace) -> int:
    from iiwa_rl_policy.training.models import evaluation_policy
    from iiwa_rl_policy.study.robustness import robustness, select

    if args.episodes < 1:
        raise UserError(f"--episodes must be >= 1, got {args.episodes}")
    if args.dwell_steps is not None and args.dwell_steps < 1:
        raise UserError(f"--dwell-steps must be >= 1, got {args.dwell_steps}")
    try:
        conditions = select(args.conditions.split(",") if args.conditions else None)
    except ValueError as exc:
        raise UserError(str(exc)) from exc
    import torch

    torch.set_num_threads(1)
    out = []
    for model in args.model:
        policy, cfg = evaluation_policy(Path(model))

        def progress(row):
            if not args.json:
                hold = "n/a" if row["hold_fraction"] is None else f"{row['hold_fraction']:.3f}"
                speed = "n/a" if row["ee_speed_at_reach"] is None else f"{row['ee_speed_at_reach']:.2f}"
                print(f"  {row['name']:<26} first-touch {row['first_touch_success']:.3f}  dwell {row['dwell_success']:.3f}"
                      f"  hold {hold}  inside@end {row['inside_at_limit']:.3f}  chatter {row['chatter_max']:.3f}"
                      f"  EE {speed} m/s  stops {row['safety_stops']}  limiter {row['limiter_share']:.3f}", flush=True)

        if not args.json:
            print(f"{model}: {args.episodes} deterministic Stage-3 episodes per condition, seed {args.seed}")
        res = robustness(policy, cfg, conditions, args.episodes, args.seed, args.dwell_steps, progress)
        out.append({"model": str(model), **res})
    if args.json:
        print(json.dumps({"models": out}, indent=2))
    return 0


def cmd_deploy_check(args: argparse.Namespace) -> int:
    """The deploy targets (docs/training.md) on one model: exit 0 if it meets every one, 1 if not."""
    from iiwa_rl_policy.study import targets
    from iiwa_rl_policy.study.robustness import DEPLOY_CONDITIONS, evaluate_condition
    from iiwa_rl_policy.training.models import evaluation_policy

    if args.episodes < 1:
        raise UserError(f"--episodes must be >= 1, got {args.episodes}")
    import torch

    torch.set_num_threads(1)
    policy, cfg = evaluation_policy(Path(args.model))
    if args.controller_knows_load:  # the load data configured: the controller's model is the loaded arm
        cfg = dataclasses.replace(cfg, sim={**cfg.sim, "controller_knows_load": True})
    if not args.json:
        told = ", the controller told the load" if args.controller_knows_load else ""
        print(f"{args.model}: {args.episodes} deterministic Stage-3 episodes per condition, seed {args.seed}, "
              f"its own physics{told}; dwell {targets.DWELL_STEPS} steps", flush=True)
    results, rows = {}, []
    for c in DEPLOY_CONDITIONS:
        res, sim, task = evaluate_condition(policy, cfg, c, args.episodes, args.seed, targets.DWELL_STEPS)
        results[c.name] = res
        row = {"name": c.name, "label": c.label, "sim": sim, "task": task, **res.to_dict()}
        row.pop("successes")
        rows.append(row)
        if not args.json:
            print(f"  {c.name:<16} first-touch {res.success_rate:.3f}  dwell {res.dwell_success_rate:.3f}"
                  f"  hold {_opt(res.hold_fraction, '.3f')}  chatter {res.chatter_max:.3f}"
                  f"  EE {_opt(res.mean_ee_speed_at_reach, '.2f')} m/s  at cap {res.frac_at_velocity_cap:.3f}"
                  f"  EE settled {_opt(res.ee_speed_settled, '.3f')} m/s  stops {res.safety_stops}"
                  f"  limiter {res.limiter_share:.3f}", flush=True)
    verdicts = targets.check(results)
    missed = [v for v in verdicts if not v.met]
    if args.json:
        print(json.dumps({"model": str(args.model), "episodes": args.episodes, "seed": args.seed,
                          "controller_knows_load": bool(args.controller_knows_load),
                          "dwell_steps": targets.DWELL_STEPS, "conditions": rows,
                          "targets": [v.to_dict() for v in verdicts], "met": not missed}, indent=2, default=float))
        return 1 if missed else 0
    print("targets:")
    for v in verdicts:
        value = "n/a" if v.value is None else f"{v.value:.3f}"
        print(f"  {'met ' if v.met else 'MISS'}  {v.condition:<16} {v.label:<32} {value:>7} {v.op} {v.bound:g}")
    print(f"{args.model}: meets all {len(verdicts)} deploy targets" if not missed
          else f"{args.model}: misses {len(missed)} of {len(verdicts)} deploy targets")
    return 1 if missed else 0


def register(sub: argparse._SubParsersAction) -> None:
    from iiwa_rl_policy.cli.common import EPISODES, SEED
    from iiwa_rl_sim.params import ParamSpec, cli_type

    jobs = ParamSpec("jobs", "int", 1, "[1, 1024]")
    dwell = ParamSpec("dwell-steps", "int", 30, "[1, 500]")
    p = sub.add_parser("study", help="run, watch and report a multi-seed study (the paper's Table 3 and figures)")
    ss = p.add_subparsers(dest="study_command", required=True, metavar="ACTION")

    r = ss.add_parser("run", help="run (or resume) every run of a study, then the robustness suite")
    r.add_argument("study", help="study file, e.g. config/studies/paper.yaml")
    r.add_argument("--dir", help="study directory (default runs/<study name>)")
    r.add_argument("--jobs", type=cli_type(jobs), default=None, help="runs at once (default: one per core, one thread each)")
    r.add_argument("--backend", choices=["local", "ray"], default="local")
    r.add_argument("--address", default=None, help="Ray cluster address (default: a local Ray)")
    r.add_argument("--no-robustness", action="store_true", help="train only")
    r.add_argument("--only", action="append", metavar="PATTERN",
                   help="only the runs whose key matches (shell pattern, repeatable), e.g. 'paper/*/seed40[12]'")
    r.set_defaults(func=cmd_study_run)

    rb = ss.add_parser("robustness", help="the robustness suite on the runs finished so far (no training)")
    rb.add_argument("study", help="study file, e.g. config/studies/paper.yaml")
    rb.add_argument("--dir", help="study directory (default runs/<study name>)")
    rb.set_defaults(func=cmd_study_robustness)

    s = ss.add_parser("status", help="runs done / running / left, each run's step, stage and ETA")
    s.add_argument("dir", help="study directory")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_study_status)

    try:  # the report lives in its own module
        from iiwa_rl_policy.cli.cmd_study_report import register_report
    except ImportError:
        pass
    else:
        register_report(ss)

    p = sub.add_parser("robustness", help="zero-shot robustness of trained models under perturbations")
    p.add_argument("model", nargs="+", help="model .zip files (each with its config beside it)")
    p.add_argument("--episodes", type=cli_type(EPISODES), default=100, help="per condition per model")
    p.add_argument("--seed", type=cli_type(SEED), default=777)
    p.add_argument("--conditions", default=None,
                   help="comma-separated condition names or families (paper, joint_friction, mass_sweep, future; "
                        "deploy: the deploy targets' conditions, not in the default); default all but deploy")
    p.add_argument("--dwell-steps", type=cli_type(dwell), default=None,
                   help="N of the dwell success (default: the model's own if > 1, else 30 = 0.5 s)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_robustness)

    p = sub.add_parser("deploy-check", help="a model against the deploy targets (held-out; exit 1 if it misses one)")
    p.add_argument("model", help="model .zip (with its config beside it)")
    p.add_argument("--episodes", type=cli_type(EPISODES), default=100, help="per condition")
    p.add_argument("--seed", type=cli_type(SEED), default=616161, help="use a seed the model never trained or was picked on")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--controller-knows-load", action="store_true",
                   help="every condition with the controller's model told the arm's load (sim.controller_knows_load)")
    p.set_defaults(func=cmd_deploy_check)


__all__ = ["register"]
