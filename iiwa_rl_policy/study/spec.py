"""A study file (``config/studies/*.yaml``) read and checked, and the runs it names.

A study is groups of training runs (algorithm × profile × seeds, with a ``variant`` and
``overrides`` for arms that differ in a setting), the budget every run trains to, the
comparisons of its report and the groups its robustness suite scores. Each (group, seed) is
a :class:`RunSpec`: its folder under the study directory, ``<profile>/<algo>[-<variant>]/seed<N>``,
and the exact :class:`~iiwa_rl_policy.training.config.TrainConfig` it must train with.
A file that is not a study raises :class:`StudyError` with one line that says why.
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from iiwa_rl_policy.training.config import ALGOS, TrainConfig, profile_path
from iiwa_rl_sim.config import ConfigError


class StudyError(ValueError):
    """A study file or directory is unusable; the message says why."""


@dataclass(frozen=True)
class Group:
    """One arm of a study. ``variant`` (a short name) and ``overrides`` (TrainConfig keys, over
    the study's) make arms of one algorithm and profile that differ in a setting — a
    curriculum threshold, say; their runs live under ``<profile>/<algo>-<variant>/``."""

    name: str
    algo: str
    profile: str
    seeds: tuple[int, ...]
    variant: str = ""
    overrides: dict[str, Any] = field(default_factory=dict, hash=False)


@dataclass(frozen=True)
class Study:
    """A study file (``config/studies/*.yaml``)."""

    name: str
    steps: int
    groups: tuple[Group, ...]
    comparisons: tuple[tuple[str, str], ...] = ()
    robustness_groups: tuple[str, ...] = ()
    robustness_episodes: int = 100
    robustness_seed: int = 777
    overrides: dict[str, Any] = field(default_factory=dict)  # TrainConfig keys applied to every run

    @classmethod
    def load(cls, path: str | Path) -> "Study":
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text())
        except FileNotFoundError:
            raise StudyError(f"study file not found: {path}") from None
        except yaml.YAMLError as exc:
            raise StudyError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
        if not isinstance(data, dict):
            raise StudyError(f"{path}: expected a mapping at the top level")
        return cls.from_dict(data, str(path))

    @classmethod
    def from_dict(cls, data: dict, where: str = "study") -> "Study":
        known = {"name", "steps", "groups", "comparisons", "robustness", "overrides"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise StudyError(f"{where}: unknown key(s) {unknown}; valid: {sorted(known)}")
        steps = data.get("steps", 300_000)
        if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
            raise StudyError(f"{where}: steps must be a whole number >= 1, got {steps!r}")
        groups = []
        for i, g in enumerate(data.get("groups") or []):
            if not isinstance(g, dict) or not {"name", "algo", "profile", "seeds"} <= set(g):
                raise StudyError(f"{where}: groups[{i}] needs name, algo, profile and seeds")
            extra = sorted(set(g) - {"name", "algo", "profile", "seeds", "variant", "overrides"})
            if extra:
                raise StudyError(f"{where}: groups[{i}]: unknown key(s) {extra}")
            variant, g_over = str(g.get("variant") or ""), g.get("overrides") or {}
            if variant and not re.fullmatch(r"[A-Za-z0-9_.]+", variant):
                raise StudyError(f"{where}: groups[{i}].variant must be letters, digits, '_' or '.', got {variant!r}")
            if not isinstance(g_over, dict) or (g_over and not variant):
                raise StudyError(f"{where}: groups[{i}].overrides must be a mapping, and needs a variant name")
            if g["algo"] not in ALGOS:
                raise StudyError(f"{where}: groups[{i}].algo must be one of {ALGOS}, got {g['algo']!r}")
            seeds = g["seeds"]
            if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) and s >= 0 for s in seeds):
                raise StudyError(f"{where}: groups[{i}].seeds must be a list of whole numbers >= 0")
            groups.append(Group(str(g["name"]), g["algo"], str(g["profile"]), tuple(seeds), variant, dict(g_over)))
        if not groups:
            raise StudyError(f"{where}: no groups")
        names = [g.name for g in groups]
        if len(set(names)) != len(names):
            raise StudyError(f"{where}: group names must be unique")
        runs = [(g.profile, g.algo, g.variant, s) for g in groups for s in g.seeds]
        if len(set(runs)) != len(runs):
            raise StudyError(f"{where}: a (profile, algo, variant, seed) run appears twice")
        comps = []
        for c in data.get("comparisons") or []:
            if not (isinstance(c, list) and len(c) == 2 and all(x in names for x in c)):
                raise StudyError(f"{where}: each comparison must be [group, group] of {names}, got {c!r}")
            comps.append((c[0], c[1]))
        rob = data.get("robustness") or {}
        rob_groups = tuple(rob.get("groups", []))
        for g in rob_groups:
            if g not in names:
                raise StudyError(f"{where}: robustness group {g!r} is not a group ({names})")
        episodes, seed = rob.get("episodes", 100), rob.get("seed", 777)
        if not isinstance(episodes, int) or episodes < 1 or not isinstance(seed, int) or seed < 0:
            raise StudyError(f"{where}: robustness.episodes must be >= 1 and robustness.seed >= 0")
        overrides = data.get("overrides") or {}
        if not isinstance(overrides, dict):
            raise StudyError(f"{where}: overrides must be a mapping of TrainConfig keys")
        study = cls(str(data.get("name", "study")), steps, tuple(groups), tuple(comps), rob_groups, episodes, seed,
                    dict(overrides))
        for run in study.runs():  # every profile exists and every override is valid
            run.config()
        return study

    def trains_like(self, other: "Study") -> bool:
        """Same runs (name, budget, groups, overrides): only what is done with finished
        runs (comparisons, robustness) may differ."""
        return (self.name, self.steps, self.groups, self.overrides) == (other.name, other.steps, other.groups,
                                                                          other.overrides)

    def runs(self) -> list["RunSpec"]:
        return [spec_of(g, s, self.steps, self.overrides) for g in self.groups for s in g.seeds]

    def group(self, name: str) -> Group:
        return next(g for g in self.groups if g.name == name)


@dataclass(frozen=True)
class RunSpec:
    """One run of a study: a group's seed, with the budget and the overrides it trains with."""

    group: str
    algo: str
    profile: str
    seed: int
    steps: int
    overrides: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)
    variant: str = ""

    @property
    def slug(self) -> str:
        """The run's folder under its profile: the algorithm, and ``-<variant>`` if any."""
        return f"{self.algo}-{self.variant}" if self.variant else self.algo

    @property
    def key(self) -> str:
        return f"{self.profile}/{self.slug}/seed{self.seed}"

    def dir(self, root: Path) -> Path:
        return Path(root) / self.profile / self.slug / f"seed{self.seed}"

    def config(self) -> TrainConfig:
        """The TrainConfig this run must have: the profile's file, this algo, seed and budget."""
        try:
            path = profile_path(self.profile)
            cfg = TrainConfig.load(path, algo=self.algo, seed=self.seed, steps=self.steps)
            if self.overrides:
                data = cfg.to_dict()
                _deep_update(data, self.overrides)
                cfg = TrainConfig.from_dict(data)
        except ConfigError as exc:
            raise StudyError(f"run {self.key}: {exc}") from exc
        return cfg


def spec_of(group: Group, seed: int, steps: int, overrides: dict[str, Any] | None = None) -> RunSpec:
    """The run of ``group`` for ``seed``: the study's ``overrides`` with the group's over them."""
    merged = copy.deepcopy(overrides or {})
    _deep_update(merged, copy.deepcopy(group.overrides))
    return RunSpec(group.name, group.algo, group.profile, seed, steps, merged, group.variant)


def _deep_update(base: dict, changes: dict) -> None:
    for k, v in changes.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            _deep_update(base[k], v)
        else:
            base[k] = v


def robustness_path(spec: RunSpec, root: Path) -> Path:
    """Where the robustness suite's result on ``spec``'s best model lives."""
    return Path(root) / "robustness" / spec.profile / spec.slug / f"seed{spec.seed}.json"


__all__ = ["Group", "RunSpec", "Study", "StudyError", "robustness_path", "spec_of"]
