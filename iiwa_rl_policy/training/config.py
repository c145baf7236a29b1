"""Training configuration: typed dataclasses loaded from ``config/train/*.yaml``.

A training config names a *profile* (``paper`` or ``default``: the sim/task presets of
``docs/FIDELITY.md``) and may override any sim or task field on top of it. Every other
number of the run lives here, with the paper's value where the paper gives one.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from iiwa_rl_policy.model_config import (
    PROFILES,
    config_path_for_model,
    profile_sim_config,
    profile_task_config,
    read_config_file,
)
from iiwa_rl_sim.config import ConfigError, SimConfig, TaskConfig

ALGOS = ("curriculum-sac-her", "sac-her", "ddpg", "ddpg-her")

#: Training backends: SB3 (the paper's library, the reference) and SBX (its JAX port).
BACKENDS = ("sb3", "sbx")

#: Largest run seed: SB3 seeds NumPy's legacy generator, which takes 32 bits.
MAX_SEED = 2**32 - 1


def _whole(x: Any) -> bool:
    """An integer (not a bool, not a float that happens to be whole)."""
    return isinstance(x, int) and not isinstance(x, bool)


@dataclass
class SacConfig:
    """SAC (and, where they apply, DDPG) hyperparameters (paper Table 2)."""

    learning_rate: float = 3e-4  # Adam, constant
    batch_size: int = 256
    buffer_size: int = 500_000
    gamma: float = 0.99
    tau: float = 0.005  # soft target update
    net_arch: list[int] = field(default_factory=lambda: [256, 256])  # ReLU MLP, actor and critics
    learning_starts: int = 100  # random-action steps before the first update (SB3 default)
    ent_coef: str | float = "auto"  # automatic entropy tuning
    train_freq: int = 1  # env steps per update round
    gradient_steps: int = 1  # updates per round
    n_critics: int = 2  # Q networks (SAC's twin critics; rl-zoo3's Fetch/Panda-reach TQC uses 1)
    # DroQ (Hiraoka et al. 2022: SAC with dropout and layer norm in the critics, for many
    # updates per env step); the SBX backend only (SB3's SAC has neither)
    critic_layer_norm: bool = False
    critic_dropout: float = 0.0  # dropout rate in the critics, [0, 1)
    # where the exploration actions come from: "backend" (SB3's or SBX's own predict) or,
    # on SBX only, "numpy" (the same squashed Gaussian from a NumPy copy of the actor,
    # without two JAX dispatches per env step; sbx_backend.numpy_explore)
    rollout_actor: str = "backend"


@dataclass
class HerConfig:
    n_sampled_goal: int = 4  # k
    goal_selection_strategy: str = "future"


@dataclass
class CurriculumConfig:
    window: int = 100  # W, episodes
    threshold: float = 0.8  # θ


@dataclass
class DdpgConfig:
    """DDPG exploration noise: Ornstein–Uhlenbeck, as the paper implies ("typically OU"),
    with the original DDPG paper's θ = 0.15, σ = 0.2 (on actions in [-1, 1])."""

    noise: str = "ou"  # "ou" or "gaussian"
    noise_sigma: float = 0.2
    noise_theta: float = 0.15


@dataclass
class EvalConfig:
    freq: int = 10_000  # env steps between evaluations (training paused)
    episodes: int = 30  # deterministic episodes per evaluation
    stage: int = 3  # goal distribution of the evaluation
    seed_offset: int = 1_000_000  # eval env seed = run seed + offset
    best_by: str = "success"  # best_model.zip rule: "success" (paper) or "control" (training.best_key)


@dataclass
class TrainConfig:
    """One training run.

    Attributes:
        algo: one of :data:`ALGOS`.
        profile: sim/task preset, ``paper`` or ``default``.
        steps: budget, env (policy) steps.
        seed: run seed (model, env, HER sampling).
        sim, task: overrides of the profile's SimConfig / TaskConfig fields.
        terminate_on_success: end training episodes on success (paper).
        run_on_from_stage: from this curriculum stage on (1..num_stages), training episodes
            run on to the time limit instead (the agent then trains on staying); None: never.
            Without a curriculum (the last stage throughout) any value means from the start.
        penalty_from_stage: the shaping penalties (task.action_rate_penalty,
            task.joint_velocity_penalty) are off until the curriculum first reaches this
            stage (1: on from the start; without a curriculum the run is at the last
            stage from step 0) ...
        penalty_ramp_steps: ... and then grow linearly to their full weight over this many
            env steps (0: at once). Each transition keeps the penalty it was collected
            with, so HER relabelling stays consistent.
        train_episode_steps: the time limit of training episodes, policy steps (None: the
            task's ``max_episode_steps``, as the paper). Evaluation, the exported model's
            config and the study keep the task's limit; a shorter one only resets the
            training env more often (more goals and starts per env step).
        checkpoint_freq: env steps between resumable checkpoints.
        torch_threads: PyTorch intra-op threads (1 lets two runs share 2 cores).
    """

    algo: str = "curriculum-sac-her"
    profile: str = "default"
    steps: int = 300_000
    seed: int = 0
    sim: dict[str, Any] = field(default_factory=dict)
    task: dict[str, Any] = field(default_factory=dict)
    terminate_on_success: bool = True
    run_on_from_stage: int | None = None
    penalty_from_stage: int = 1
    penalty_ramp_steps: int = 0
    train_episode_steps: int | None = None
    sac: SacConfig = field(default_factory=SacConfig)
    her: HerConfig = field(default_factory=HerConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    ddpg: DdpgConfig = field(default_factory=DdpgConfig)
    evaluation: EvalConfig = field(default_factory=EvalConfig)
    checkpoint_freq: int = 10_000
    torch_threads: int = 1
    backend: str = "sb3"  # "sb3" (the reference) or "sbx" (SBX's JAX SAC; iiwa_rl_policy.training.sbx_backend)

    def __post_init__(self) -> None:
        self.validate()

    # ------------------------------------------------------------------ checks
    def validate(self) -> None:
        def need(cond: bool, msg: str) -> None:
            if not cond:
                raise ConfigError(msg)

        need(self.algo in ALGOS, f"algo must be one of {ALGOS}, got {self.algo!r}")
        need(self.profile in PROFILES, f"profile must be one of {PROFILES}, got {self.profile!r}")
        need(_whole(self.steps) and self.steps >= 1, f"steps must be an integer >= 1, got {self.steps!r}")
        need(_whole(self.seed) and 0 <= self.seed <= MAX_SEED,
             f"seed must be an integer in [0, {MAX_SEED}], got {self.seed!r}")
        s = self.sac
        need(s.learning_rate > 0, f"sac.learning_rate must be > 0, got {s.learning_rate}")
        need(s.batch_size >= 1 and s.buffer_size >= s.batch_size, "sac.buffer_size must be >= sac.batch_size >= 1")
        need(0 < s.gamma <= 1, f"sac.gamma must be in (0, 1], got {s.gamma}")
        need(0 < s.tau <= 1, f"sac.tau must be in (0, 1], got {s.tau}")
        need(isinstance(s.net_arch, list) and len(s.net_arch) >= 1 and all(_whole(n) and n >= 1 for n in s.net_arch),
             f"sac.net_arch must list layer sizes (integers >= 1), got {s.net_arch!r}")
        need(s.learning_starts >= 0, "sac.learning_starts must be >= 0")
        need(s.ent_coef == "auto" or (isinstance(s.ent_coef, (int, float)) and s.ent_coef > 0)
             or (isinstance(s.ent_coef, str) and s.ent_coef.startswith("auto")),
             f"sac.ent_coef must be 'auto', 'auto_<init>' or a number > 0, got {s.ent_coef!r}")
        need(self.her.n_sampled_goal >= 1, "her.n_sampled_goal must be >= 1")
        need(self.her.goal_selection_strategy in ("future", "final", "episode"),
             "her.goal_selection_strategy must be future, final or episode")
        need(self.curriculum.window >= 1, "curriculum.window must be >= 1")
        need(0 < self.curriculum.threshold <= 1, "curriculum.threshold must be in (0, 1]")
        need(self.ddpg.noise in ("ou", "gaussian"), "ddpg.noise must be 'ou' or 'gaussian'")
        need(self.ddpg.noise_sigma > 0, "ddpg.noise_sigma must be > 0")
        e = self.evaluation
        need(e.freq >= 1 and e.episodes >= 1, "evaluation.freq and evaluation.episodes must be >= 1")
        need(e.best_by in ("success", "control"), f"evaluation.best_by must be 'success' or 'control', got {e.best_by!r}")
        need(self.checkpoint_freq >= 1, "checkpoint_freq must be >= 1")
        need(self.torch_threads >= 1, "torch_threads must be >= 1")
        need(_whole(s.n_critics) and s.n_critics >= 1, f"sac.n_critics must be an integer >= 1, got {s.n_critics!r}")
        need(self.backend in BACKENDS, f"backend must be one of {BACKENDS}, got {self.backend!r}")
        need(self.backend == "sb3" or not self.is_ddpg, f"backend sbx runs the SAC algorithms only, not {self.algo}")
        need(isinstance(s.critic_layer_norm, bool), f"sac.critic_layer_norm must be true or false, got {s.critic_layer_norm!r}")
        need(isinstance(s.critic_dropout, (int, float)) and not isinstance(s.critic_dropout, bool)
             and 0 <= s.critic_dropout < 1, f"sac.critic_dropout must be in [0, 1), got {s.critic_dropout!r}")
        need(self.backend == "sbx" or not (s.critic_layer_norm or s.critic_dropout),
             "sac.critic_layer_norm and sac.critic_dropout (DroQ) need backend sbx (SB3's SAC has neither)")
        need(s.rollout_actor in ("backend", "numpy"), f"sac.rollout_actor must be 'backend' or 'numpy', got {s.rollout_actor!r}")
        need(self.backend == "sbx" or s.rollout_actor == "backend",
             "sac.rollout_actor: numpy needs backend sbx (SB3's SAC samples in torch)")
        need(_whole(self.penalty_ramp_steps) and self.penalty_ramp_steps >= 0,
             f"penalty_ramp_steps must be an integer >= 0, got {self.penalty_ramp_steps!r}")
        need(self.train_episode_steps is None or (_whole(self.train_episode_steps) and self.train_episode_steps >= 1),
             f"train_episode_steps must be null or an integer >= 1, got {self.train_episode_steps!r}")
        self.sim_config()  # the overrides must be valid too
        self.training()  # ... and the training episodes' limit with them (success_dwell_steps fits in it)
        n = self.num_stages  # the task's stages (TaskConfig.stage_half_extents)

        def stage(x: Any) -> bool:
            return _whole(x) and 1 <= x <= n

        need(stage(e.stage), f"evaluation.stage must be an integer in [1, {n}] (the task's stages), got {e.stage!r}")
        need(self.run_on_from_stage is None or stage(self.run_on_from_stage),
             f"run_on_from_stage must be null or an integer in [1, {n}], got {self.run_on_from_stage!r}")
        need(stage(self.penalty_from_stage),
             f"penalty_from_stage must be an integer in [1, {n}], got {self.penalty_from_stage!r}")

    # ------------------------------------------------------------------ derived
    def sim_config(self) -> SimConfig:
        return profile_sim_config(self.profile, self.sim)

    def task_config(self) -> TaskConfig:
        return profile_task_config(self.profile, self.task)

    def training(self) -> "TrainConfig":
        """The config the training env is built from: ``task.max_episode_steps`` set to
        ``train_episode_steps`` when that is given (else this config itself)."""
        if self.train_episode_steps is None:
            return self
        return dataclasses.replace(self, task={**self.task, "max_episode_steps": int(self.train_episode_steps)},
                                   train_episode_steps=None)

    @property
    def num_stages(self) -> int:
        """Stages of the task (its goal boxes); the last is the full goal distribution, where
        a run without a curriculum trains throughout."""
        return self.task_config().num_stages

    @property
    def uses_her(self) -> bool:
        return self.algo in ("curriculum-sac-her", "sac-her", "ddpg-her")

    @property
    def uses_curriculum(self) -> bool:
        return self.algo == "curriculum-sac-her"

    @property
    def is_ddpg(self) -> bool:
        return self.algo.startswith("ddpg")

    # ------------------------------------------------------------------ I/O
    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "TrainConfig":
        return _build(cls, data, "")

    @classmethod
    def load(cls, path: str | Path, **overrides: Any) -> "TrainConfig":
        """Read a YAML file; ``overrides`` (non-None) replace top-level keys."""
        data = read_config_file(path)
        data.update({k: v for k, v in overrides.items() if v is not None})
        return cls.from_dict(data)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))


def _build(cls: type, data: Mapping[str, Any], where: str):
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where or 'config'}: expected a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where or 'config'}: unknown key(s) {unknown}; valid: {sorted(fields)}")
    kwargs = {}
    for name, value in data.items():
        sub = fields[name].default_factory if fields[name].default_factory is not dataclasses.MISSING else None
        if sub is not None and dataclasses.is_dataclass(sub):
            kwargs[name] = _build(sub, value or {}, f"{where}{name}.")
        else:
            kwargs[name] = value
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"{where or 'config'}: {exc}") from None


def profile_path(profile: str) -> Path:
    """``config/train/<profile>.yaml`` of the checkout or the install (a profile is a name;
    a candidate under ``experiments/`` is passed with ``--config PATH``)."""
    from iiwa_rl_sim.paths import config_dir

    path = config_dir() / "train" / f"{profile}.yaml"
    if "/" in profile or "\\" in profile or not path.is_file():
        names = ", ".join(sorted(p.stem for p in (config_dir() / "train").glob("*.yaml")))
        raise ConfigError(f"no training profile {profile!r} (profiles: {names}; a YAML file goes with --config)")
    return path


def config_for_model(model_path: str | Path) -> "TrainConfig | None":
    """The TrainConfig a model was trained with (the file
    :func:`~iiwa_rl_policy.model_config.config_path_for_model` finds), or None."""
    path = config_path_for_model(model_path)
    return None if path is None else TrainConfig.load(path)
