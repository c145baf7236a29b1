"""``iiwa-rl study report DIR``: Table 3, statistics, robustness summary and figures.

:func:`register_report` adds ``report`` to the ``study`` command's subparsers (built in
:mod:`iiwa_rl_policy.cli.cmd_study`, beside ``run`` and ``status``). Heavy imports stay
inside the command function.
"""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

from iiwa_rl_policy.errors import UserError

DEFAULT_STUDY = "config/studies/paper.yaml"
DEFAULT_OUT = "results/paper"


def _report_command(args: argparse.Namespace) -> str:
    """The command line that reproduces this report (for its README)."""
    from iiwa_rl_policy.study.stats import DEFAULT_RESAMPLES

    words = ["iiwa-rl", "study", "report", args.dir, "--out", args.out]
    if args.study is not None:
        words += ["--study", args.study]
    if args.seed != 0:
        words += ["--seed", str(args.seed)]
    if args.resamples != DEFAULT_RESAMPLES:
        words += ["--resamples", str(args.resamples)]
    if args.no_render:
        words.append("--no-render")
    return shlex.join(words)


def study_file(args: argparse.Namespace) -> Path:
    """--study, else the study.yaml the runs were started with (DIR/study.yaml), else
    config/studies/paper.yaml."""
    if args.study is not None:
        return Path(args.study)
    stored = Path(args.dir) / "study.yaml"
    return stored if stored.is_file() else Path(DEFAULT_STUDY)


def cmd_study_report(args: argparse.Namespace) -> int:
    from iiwa_rl_policy.study.spec import Study, StudyError
    from iiwa_rl_policy.study.writer import write_report

    study_dir = Path(args.dir)
    if not study_dir.is_dir():
        raise UserError(f"{study_dir}: no such study folder (expected DIR/<profile>/<algo>/seed<N>/ runs)")
    path = study_file(args)
    try:
        study = Study.load(path)
    except StudyError as exc:
        raise UserError(f"{exc}{'' if args.study else ' (pass --study FILE)'}") from exc
    if args.resamples < 100:
        raise UserError(f"--resamples must be >= 100, got {args.resamples}")
    m = write_report(study, study_dir, Path(args.out), seed=args.seed, resamples=args.resamples,
                     render=not args.no_render, command=_report_command(args), study_file=path)
    print(f"study {study.name}: {m['runs_used']} of {m['runs_total']} runs complete and used -> {args.out}")
    for line in m["runs_not_used"]:
        print(f"  not used: {line}")
    for key, info in m["figures"].items():
        if info["file"] is None:
            print(f"  {key}: {info['note']}")
    return 0


def register_report(study_sub: argparse._SubParsersAction) -> None:
    """Add ``report`` to the ``study`` command's subparsers."""
    from iiwa_rl_policy.study.stats import DEFAULT_RESAMPLES

    p = study_sub.add_parser(
        "report", help="Table 3, statistics, robustness summary and figures of a study folder",
        description="Read every run of the study in DIR (DIR/<profile>/<algo>/seed<N>/evaluations.json, "
                    "DIR/robustness/...) and write table3.md/.json, stats.json, robustness.json, the figures "
                    "and a README into --out. Only complete runs are averaged; every other run is listed.",
    )
    p.add_argument("dir", metavar="DIR", help="the study folder (as `iiwa-rl study run` writes it)")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"report folder (default {DEFAULT_OUT})")
    p.add_argument("--study", default=None,
                   help=f"study file (default: DIR/study.yaml, the one the runs were started with, else {DEFAULT_STUDY})")
    p.add_argument("--seed", type=int, default=0, help="seed of every bootstrap (default 0)")
    p.add_argument("--resamples", type=int, default=DEFAULT_RESAMPLES,
                   help=f"bootstrap resamples (default {DEFAULT_RESAMPLES:,}, as rliable)")
    p.add_argument("--no-render", action="store_true", help="skip Fig. 3 (the PyBullet rendering)")
    p.set_defaults(func=cmd_study_report)
