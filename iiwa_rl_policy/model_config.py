"""The training config saved beside a model, read as far as *running* the model needs:
its sim/task profile and overrides (the observation must be built, and the arm simulated,
exactly as in training). Part of the policy core: it knows the file's ``profile``, ``sim``
and ``task`` keys, not the rest of :class:`~iiwa_rl_policy.training.config.TrainConfig`
(which resolves its own profile through :func:`profile_sim_config` /
:func:`profile_task_config`, so the two can never disagree).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import yaml

from iiwa_rl_sim.config import ConfigError, SimConfig, TaskConfig

#: The sim/task presets a training config names (``docs/FIDELITY.md``).
PROFILES = ("paper", "default")


def yaml_error_text(exc: Exception) -> str:
    """A YAML syntax or tag error in one line: where, and what (PyYAML's own text spans
    several lines, with the offending source quoted)."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    what = ": ".join(str(part) for part in (getattr(exc, "context", None), getattr(exc, "problem", None)) if part)
    text = " ".join((what or str(exc)).split())
    if "constructor for the tag" in text:
        text += " (only plain YAML is read: no tags)"
    return where + text


def read_config_file(path: str | Path) -> dict[str, Any]:
    """A config file's top-level mapping (``yaml.safe_load``: plain YAML, no tags).

    Raises:
        ConfigError: missing, unreadable, not valid YAML, or not a mapping (one line).
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {path}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {yaml_error_text(exc)}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot be read ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    return data


def _on_profile(cls, section: str, profile: str, overrides: Mapping[str, Any]):
    base = cls.paper() if profile == "paper" else cls()
    try:
        return base.replace(**overrides)
    except TypeError as exc:  # an unknown field
        raise ConfigError(f"{section}: {exc}") from exc


def profile_sim_config(profile: str, overrides: Mapping[str, Any]) -> SimConfig:
    """The profile's SimConfig with ``overrides`` (field -> value) on top, validated."""
    return _on_profile(SimConfig, "sim", profile, overrides)


def profile_task_config(profile: str, overrides: Mapping[str, Any]) -> TaskConfig:
    """The profile's TaskConfig with ``overrides`` (field -> value) on top, validated."""
    return _on_profile(TaskConfig, "task", profile, overrides)


def config_path_for_model(model_path: str | Path) -> Path | None:
    """The training config saved with a model: ``<stem>.config.yaml`` beside it (what
    runs and bundles hold for ``best_model.zip``), else ``config.yaml`` in its folder."""
    model_path = Path(model_path)
    for candidate in (model_path.with_name(model_path.stem + ".config.yaml"), model_path.parent / "config.yaml"):
        if candidate.is_file():
            return candidate
    return None


def model_configs(model_path: str | Path) -> tuple[SimConfig, TaskConfig] | None:
    """(SimConfig, TaskConfig) a model was trained with, from the config beside it
    (:func:`config_path_for_model`), or None without one.

    Raises:
        ConfigError: the config beside the model is unusable (bad YAML, bad values).
    """
    path = config_path_for_model(model_path)
    if path is None:
        return None
    data = read_config_file(path)
    profile = data.get("profile", "default")
    if profile not in PROFILES:
        raise ConfigError(f"profile must be one of {PROFILES}, got {profile!r}")
    sections = []
    for key in ("sim", "task"):
        section = data.get(key) or {}
        if not isinstance(section, Mapping):
            raise ConfigError(f"{key}.: expected a mapping, got {type(section).__name__}")
        sections.append(section)
    return profile_sim_config(profile, sections[0]), profile_task_config(profile, sections[1])


def model_sim_params(model_path: str | Path) -> tuple[dict[str, Any], str]:
    """The sim node's physics parameters for running a model: those of the training config
    beside it (a ``paper`` model gets the paper's physics, a gravity-compensated one its
    compensation), else ``{}`` (the node's defaults). Also a phrase saying which.

    Raises:
        ConfigError: the config beside the model is unusable.
    """
    from iiwa_rl_sim.sim_params import params_from_sim_config

    configs = model_configs(model_path)
    if configs is None:
        return {}, f"the sim node's defaults (no training config beside {Path(model_path).name})"
    return params_from_sim_config(configs[0]), f"as in training (the config beside {Path(model_path).name})"
