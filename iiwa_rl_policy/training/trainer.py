"""A training run of Curriculum-SAC-HER or a baseline, resumable: its env, curriculum,
checkpoints, evaluations and best model (the model itself: :mod:`.algorithms`; where the
run came from: :mod:`.provenance`).

A run directory holds everything about one run::

    config.yaml          the TrainConfig (with its seed)
    run_info.json        git revision, package versions, command, times
    evaluations.json     every evaluation + final success, convergence step, stage changes
    best_model.zip       SB3 model with the best evaluation success so far
    final_model.zip      SB3 model at the end of the budget
    checkpoint/          model, replay buffer, scheduler, RNG states, evaluation history
    tb/                  TensorBoard scalars

Checkpoints are atomic (written to ``checkpoint.tmp/``, then renamed), so a run killed at
any moment resumes with ``--resume`` from its last checkpoint: the step counter,
evaluation history and curriculum continue, nothing duplicated or missing (evaluations
after the checkpoint are dropped and redone).
"""

from __future__ import annotations

import json
import os
import pickle
import random
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from iiwa_rl_curriculum.scheduler import CurriculumScheduler
from iiwa_rl_curriculum.wrapper import CurriculumWrapper
from iiwa_rl_policy.fileio import atomic_write_json, json_default
from iiwa_rl_policy.training.algorithms import build_model, load_model, load_replay_buffer, predictor, save_model
from iiwa_rl_policy.training.evaluation import convergence_step, evaluate, final_success
from iiwa_rl_policy.training.config import TrainConfig
from iiwa_rl_policy.training.provenance import run_info
from iiwa_rl_sim.env import IiwaReachEnv

CHECKPOINT = "checkpoint"
EVALUATIONS = "evaluations.json"


class TrainingError(RuntimeError):
    """A run cannot start or resume; the message says why and what to do."""


def make_env(cfg: TrainConfig, stage: int, terminate_on_success: bool | None = None,
             scheduler: CurriculumScheduler | None = None) -> IiwaReachEnv:
    """The training/evaluation env of a config (in-process transport). ``scheduler`` is
    not needed here (the trainer's ``CurriculumWrapper`` sets the stage); the ROS
    transport's factory starts its curriculum node from it."""
    return IiwaReachEnv(
        cfg.sim_config(),
        cfg.task_config(),
        stage=stage,
        terminate_on_success=cfg.terminate_on_success if terminate_on_success is None else terminate_on_success,
    )


# ---------------------------------------------------------------------- run state
@dataclass
class RunState:
    """What a checkpoint stores beside the model and the replay buffer."""

    history: list[dict] = field(default_factory=list)
    best_success: float = -1.0
    best_return: float = float("-inf")  # tie-break between equal success rates
    best_step: int | None = None
    scheduler: dict | None = None
    wall_time: float = 0.0
    stage_steps: list[dict] = field(default_factory=list)  # [{"step": n, "stage": k}], exact env steps
    best_key: list[float] | None = None  # best_key() of the best evaluation so far


def best_key(best_by: str, entry: Mapping[str, Any]) -> tuple[float, ...]:
    """Sort key of an evaluation for choosing ``best_model.zip`` (larger is better).

    * ``success``: highest success rate, ties broken by mean return (faster reaching);
    * ``control``: highest success + hold fraction − worst joint's chatter (each in
      [0, 1]; a policy that reaches, stays and does not buzz), ties by mean return.
    """
    if best_by == "success":
        return (float(entry["success_rate"]), float(entry["mean_return"]))
    if best_by == "control":
        hold = entry.get("hold_fraction") or 0.0
        score = float(entry["success_rate"]) + float(hold) - float(entry["chatter_max"])
        return (round(score, 9), float(entry["mean_return"]))
    raise ValueError(f"best_by must be 'success' or 'control', got {best_by!r}")


def summary(cfg: TrainConfig, state: RunState, scheduler: CurriculumScheduler | None) -> dict[str, Any]:
    changes = [vars(h) for h in scheduler.history] if scheduler else []
    return {
        "algo": cfg.algo,
        "profile": cfg.profile,
        "seed": cfg.seed,
        "steps": cfg.steps,
        "final_success": final_success(state.history),
        "convergence_step": convergence_step(state.history),
        "best_success": state.best_success if state.history else None,
        "best_step": state.best_step,
        "stage_changes": changes,
        "stage_steps": state.stage_steps,
        "evaluations": state.history,
        "wall_time_s": round(state.wall_time, 1),
    }


# ---------------------------------------------------------------------- the run
class Trainer:
    """One training run in ``run_dir``.

    Args:
        cfg: the run's configuration.
        run_dir: its directory (created).
        progress: show a progress bar on stderr.
        env_factory: ``(cfg, stage, terminate_on_success, scheduler=None) -> env`` for the
            training env (in-process by default; the ROS transport passes its own, which
            starts a curriculum node from the scheduler — restored first on a resume).
    """

    def __init__(self, cfg: TrainConfig, run_dir: Path, progress: bool = True,
                 env_factory: Callable[..., Any] | None = None) -> None:
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.progress = progress
        self.env_factory = env_factory or make_env
        self.state = RunState()
        self.scheduler: CurriculumScheduler | None = None

    @property
    def stage(self) -> int:
        """The curriculum's stage; without a curriculum the last stage throughout."""
        return self.scheduler.stage if self.scheduler else self.cfg.num_stages

    # ------------------------------------------------------------------ setup
    def _make_vec_env(self, restored: CurriculumScheduler | None = None):
        from stable_baselines3.common.monitor import Monitor
        from stable_baselines3.common.vec_env import DummyVecEnv

        cfg = self.cfg
        if cfg.uses_curriculum:
            self.scheduler = restored or CurriculumScheduler(cfg.num_stages, cfg.curriculum.window,
                                                             cfg.curriculum.threshold)
            stage = self.scheduler.stage
        else:
            stage = cfg.num_stages
        run_on_now = cfg.run_on_from_stage is not None and stage >= cfg.run_on_from_stage
        env = self.env_factory(cfg.training(), stage, cfg.terminate_on_success and (self.scheduler is not None or not run_on_now),
                               scheduler=self.scheduler)
        self.base_env = env
        if self.scheduler is not None:
            env = CurriculumWrapper(env, self.scheduler, cfg.run_on_from_stage)
        self.wrapped_env = env
        vec = DummyVecEnv([lambda: Monitor(env)])
        vec.seed(cfg.seed)
        return vec

    def start(self, resume: bool = False):
        import torch

        torch.set_num_threads(self.cfg.torch_threads)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        ckpt = self._checkpoint_dir()
        if resume and ckpt is None:
            raise TrainingError(f"{self.run_dir}: no checkpoint to resume from; start without --resume")
        if not resume and (self.run_dir / EVALUATIONS).exists():
            raise TrainingError(f"{self.run_dir} already holds a run; pass --resume to continue it "
                                "or choose another --out")
        vec = self._make_vec_env(self._checkpoint_scheduler(ckpt) if resume else None)
        self.eval_env = make_env(self.cfg, self.cfg.evaluation.stage, terminate_on_success=False)
        if resume:
            self.model = self._restore(ckpt, vec)
        else:
            self.cfg.save(self.run_dir / "config.yaml")
            atomic_write_json(self.run_dir / "run_info.json", run_info(self.cfg))
            self.model = build_model(self.cfg, vec, self.run_dir / "tb")
        return self.model

    # ------------------------------------------------------------------ checkpoints
    def _checkpoint_dir(self) -> Path | None:
        for name in (CHECKPOINT, CHECKPOINT + ".old"):  # .old: killed between the two renames
            d = self.run_dir / name
            if (d / "state.json").is_file() and (d / "model.zip").is_file():
                return d
        return None

    def checkpoint(self) -> None:
        """Write model, buffer, scheduler, RNG states and history; atomically."""
        tmp = self.run_dir / (CHECKPOINT + ".tmp")
        final = self.run_dir / CHECKPOINT
        old = self.run_dir / (CHECKPOINT + ".old")
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        self.model.save(tmp / "model.zip")
        self.model.save_replay_buffer(tmp / "replay_buffer.pkl")
        import torch

        rng = {
            "python": random.getstate(),
            "numpy": np.random.get_state(),
            "torch": torch.get_rng_state(),
            "env": self.base_env.np_random.bit_generator.state,
            "action_space": self.base_env.action_space.np_random.bit_generator.state,
        }
        with open(tmp / "rng.pkl", "wb") as f:
            pickle.dump(rng, f)
        self.state.scheduler = self.scheduler.state_dict() if self.scheduler else None
        state = {"num_timesteps": int(self.model.num_timesteps), **vars(self.state)}
        (tmp / "state.json").write_text(json.dumps(state, default=json_default))
        if final.exists():
            shutil.rmtree(old, ignore_errors=True)
            os.replace(final, old)
        os.replace(tmp, final)
        shutil.rmtree(old, ignore_errors=True)

    def _checkpoint_scheduler(self, ckpt: Path) -> CurriculumScheduler | None:
        """The scheduler a checkpoint holds, restored (the env is made from it on a resume,
        so a curriculum node starts where it was)."""
        try:
            state = json.loads((ckpt / "state.json").read_text())["scheduler"]
            return None if state is None else CurriculumScheduler.from_state_dict(state)  # CurriculumError: a ValueError
        except (OSError, ValueError, KeyError) as exc:
            raise TrainingError(f"checkpoint {ckpt} is unreadable ({exc}); the run cannot resume") from exc

    def _restore(self, ckpt: Path, vec):
        try:
            state = json.loads((ckpt / "state.json").read_text())
            model = load_model(self.cfg, ckpt / "model.zip", vec)
            load_replay_buffer(model, ckpt / "replay_buffer.pkl")
            with open(ckpt / "rng.pkl", "rb") as f:
                rng = pickle.load(f)  # our own checkpoint file
        except (OSError, ValueError, KeyError, pickle.UnpicklingError, EOFError) as exc:
            raise TrainingError(f"checkpoint {ckpt} is unreadable ({exc}); the run cannot resume") from exc
        if int(model.num_timesteps) != int(state["num_timesteps"]):
            raise TrainingError(f"checkpoint {ckpt}: model step {model.num_timesteps} != state "
                                f"{state['num_timesteps']}")
        self.state = RunState(
            history=state["history"], best_success=state["best_success"],
            best_return=state.get("best_return", float("-inf")), best_step=state["best_step"],
            scheduler=state["scheduler"], wall_time=state["wall_time"],
            stage_steps=state.get("stage_steps", []), best_key=state.get("best_key"),
        )
        import torch

        random.setstate(rng["python"])
        np.random.set_state(rng["numpy"])
        torch.set_rng_state(rng["torch"])
        self.base_env.np_random.bit_generator.state = rng["env"]
        self.base_env.action_space.np_random.bit_generator.state = rng["action_space"]
        # evaluations.json may hold evaluations made after this checkpoint: redo them.
        self._write_evaluations()
        return model

    # ------------------------------------------------------------------ evaluation
    def run_evaluation(self, extra: Mapping[str, Any] | None = None) -> dict:
        """Evaluate now (the paper's protocol), keep the best model, write evaluations.json.
        ``extra``: more fields for this evaluation's entry (the callback's steps/s, ETA)."""
        cfg = self.cfg
        step = int(self.model.num_timesteps)
        t0 = time.perf_counter()
        res = evaluate(self.eval_env, predictor(self.model, cfg.backend), cfg.evaluation.episodes,
                       cfg.seed + cfg.evaluation.seed_offset)
        entry = {"step": step, **res.to_dict()}
        entry.pop("successes")
        entry["stage"] = self.stage
        entry["rolling_success"] = self.scheduler.rolling_success if self.scheduler else None
        entry["eval_seconds"] = round(time.perf_counter() - t0, 2)
        entry.update(extra or {})
        self.state.history.append(entry)
        key = best_key(cfg.evaluation.best_by, entry)
        if self.state.best_key is None and self.state.best_step is not None:  # a pre-best_by checkpoint
            self.state.best_key = [self.state.best_success, self.state.best_return]
        if self.state.best_key is None or key > tuple(self.state.best_key):
            self.state.best_success, self.state.best_return = res.success_rate, res.mean_return
            self.state.best_key = list(key)
            self.state.best_step = step
            save_model(self.cfg, self.model, self.run_dir / "best_model.zip")
            self._write_bundle_config()
        self._write_evaluations()
        return entry

    def _write_bundle_config(self) -> None:
        """``best_model.config.yaml``: what a user of best_model.zip needs (sim/task)."""
        self.cfg.save(self.run_dir / "best_model.config.yaml")

    def _write_evaluations(self) -> None:
        atomic_write_json(self.run_dir / EVALUATIONS, summary(self.cfg, self.state, self.scheduler))

    # ------------------------------------------------------------------ learn
    def learn(self) -> dict[str, Any]:
        from iiwa_rl_policy.training.callbacks import TrainingCallback

        remaining = self.cfg.steps - int(self.model.num_timesteps)
        if remaining > 0:
            callback = TrainingCallback(self)
            self.model.learn(total_timesteps=remaining, reset_num_timesteps=False, callback=callback,
                             tb_log_name="run", log_interval=10)
            callback.close()
        save_model(self.cfg, self.model, self.run_dir / "final_model.zip")
        self._write_evaluations()
        return summary(self.cfg, self.state, self.scheduler)

    def close(self) -> None:
        for env in (getattr(self, "eval_env", None), getattr(self, "base_env", None)):
            if env is not None:
                env.close()


def train(cfg: TrainConfig, run_dir: Path, resume: bool = False, progress: bool = True,
          env_factory: Callable[..., Any] | None = None) -> dict[str, Any]:
    """Train (or resume) a run; returns the summary written to evaluations.json."""
    trainer = Trainer(cfg, run_dir, progress=progress, env_factory=env_factory)
    try:
        trainer.start(resume=resume)
        return trainer.learn()
    finally:
        trainer.close()
