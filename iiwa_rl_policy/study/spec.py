"""A study: groups of training runs (algorithm × profile × seeds) and what to compare.

Read from ``config/studies/<name>.yaml``::

    name: paper
    steps: 300000                  # env steps per run
    groups:                        # order = table order
      - {name: Curriculum-SAC-HER, algo: curriculum-sac-her, profile: default, seeds: [401, 402]}
    comparisons:                   # one-tailed Mann-Whitney U, first > second
      - [Curriculum-SAC-HER, SAC+HER]
    robustness: {groups: [Curriculum-SAC-HER], episodes: 100, seed: 777}

A study directory holds one run per group and seed at ``DIR/<profile>/<algo>/seed<N>/``
and the robustness results of the best models at
``DIR/robustness/<profile>/<algo>/seed<N>.json``. Pure: PyYAML only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from iiwa_rl_policy.train_config import ALGOS, PROFILES


class StudyError(ValueError):
    """A study file is unusable; the message says what is wrong and where."""


@dataclass(frozen=True)
class Group:
    """One row of the table: an algorithm under a profile, over seeds."""

    name: str
    algo: str
    profile: str
    seeds: tuple[int, ...]

    def run_dir(self, study_dir: Path, seed: int) -> Path:
        """``DIR/<profile>/<algo>/seed<N>``: the training run of ``seed``."""
        return Path(study_dir) / self.profile / self.algo / f"seed{seed}"

    def robustness_file(self, study_dir: Path, seed: int) -> Path:
        """``DIR/robustness/<profile>/<algo>/seed<N>.json``: its best model's robustness."""
        return Path(study_dir) / "robustness" / self.profile / self.algo / f"seed{seed}.json"


@dataclass(frozen=True)
class RobustnessSpec:
    """Which groups' best models the robustness suite runs, and how."""

    groups: tuple[str, ...]
    episodes: int  # deterministic episodes per condition per model
    seed: int  # seed of the first reset of each condition


@dataclass(frozen=True)
class Study:
    name: str
    steps: int  # env steps per run
    groups: tuple[Group, ...]
    comparisons: tuple[tuple[str, str], ...]  # (a, b): H1 "a's final success > b's"
    robustness: RobustnessSpec | None
    path: Path | None = None

    def group(self, name: str) -> Group:
        for g in self.groups:
            if g.name == name:
                return g
        raise KeyError(name)


def _need(cond: bool, where: str, msg: str) -> None:
    if not cond:
        raise StudyError(f"{where}: {msg}")


def parse_study(data: Any, where: str = "study") -> Study:
    """A :class:`Study` from the YAML's mapping, validated (names unique and known)."""
    _need(isinstance(data, dict), where, "expected a mapping with name, steps, groups")
    unknown = set(data) - {"name", "steps", "groups", "comparisons", "robustness"}
    _need(not unknown, where, f"unknown keys {sorted(unknown)}")
    name = data.get("name")
    _need(isinstance(name, str) and name != "", where, "name must be a non-empty string")
    steps = data.get("steps")
    _need(isinstance(steps, int) and not isinstance(steps, bool) and steps > 0, where,
          f"steps must be a positive integer, got {steps!r}")
    raw_groups = data.get("groups")
    _need(isinstance(raw_groups, list) and raw_groups, where, "groups must be a non-empty list")
    groups = []
    for i, g in enumerate(raw_groups):
        at = f"{where}: groups[{i}]"
        _need(isinstance(g, dict) and set(g) == {"name", "algo", "profile", "seeds"}, at,
              "expected {name, algo, profile, seeds}")
        _need(isinstance(g["name"], str) and g["name"] != "", at, "name must be a non-empty string")
        _need(g["algo"] in ALGOS, at, f"algo must be one of {ALGOS}, got {g['algo']!r}")
        # a profile is a training config's name (config/train/<profile>.yaml) and the run
        # folder's name: "default", "paper", "smooth", ...
        _need(isinstance(g["profile"], str) and g["profile"] not in ("", ".", "..") and "/" not in g["profile"],
              at, f"profile must be a plain name (e.g. one of {PROFILES}), got {g['profile']!r}")
        seeds = g["seeds"]
        _need(isinstance(seeds, list) and seeds and all(isinstance(s, int) and not isinstance(s, bool) for s in seeds),
              at, "seeds must be a non-empty list of integers")
        _need(len(set(seeds)) == len(seeds), at, f"seeds repeat: {seeds}")
        groups.append(Group(g["name"], g["algo"], g["profile"], tuple(seeds)))
    names = [g.name for g in groups]
    _need(len(set(names)) == len(names), where, f"group names repeat: {names}")
    comparisons = []
    for i, c in enumerate(data.get("comparisons") or []):
        at = f"{where}: comparisons[{i}]"
        _need(isinstance(c, list) and len(c) == 2, at, f"expected [first, second], got {c!r}")
        for n in c:
            _need(n in names, at, f"{n!r} is not a group (groups: {names})")
        _need(c[0] != c[1], at, "a group compared with itself")
        comparisons.append((c[0], c[1]))
    robustness = None
    r = data.get("robustness")
    if r is not None:
        at = f"{where}: robustness"
        _need(isinstance(r, dict) and set(r) == {"groups", "episodes", "seed"}, at, "expected {groups, episodes, seed}")
        _need(isinstance(r["groups"], list) and all(n in names for n in r["groups"]), at,
              f"groups must name groups of the study ({names}), got {r['groups']!r}")
        _need(isinstance(r["episodes"], int) and r["episodes"] >= 1, at, "episodes must be a positive integer")
        _need(isinstance(r["seed"], int), at, "seed must be an integer")
        robustness = RobustnessSpec(tuple(r["groups"]), r["episodes"], r["seed"])
    return Study(name, steps, tuple(groups), tuple(comparisons), robustness)


def load_study(path: str | Path) -> Study:
    """Read and validate a study YAML (raises :class:`StudyError` with the file name)."""
    path = Path(path)
    if not path.is_file():
        raise StudyError(f"{path}: no such study file")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise StudyError(f"{path}: not valid YAML: {exc}") from exc
    study = parse_study(data, str(path))
    return Study(study.name, study.steps, study.groups, study.comparisons, study.robustness, path)


__all__ = ["Group", "RobustnessSpec", "Study", "StudyError", "load_study", "parse_study"]
