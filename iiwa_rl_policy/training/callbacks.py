"""The SB3 callback of a training run: evaluation, checkpoints, progress, TensorBoard.

Bookkeeping lives in :class:`~iiwa_rl_policy.training.Trainer`; this callback only
decides *when* (every ``evaluation.freq`` and ``checkpoint_freq`` env steps; training is
paused meanwhile, as SB3 calls it between steps) and reports.
"""

from __future__ import annotations

import sys
import time
from collections import deque

from stable_baselines3.common.callbacks import BaseCallback


def penalty_scale(step: int, stage_steps: list[dict], from_stage: int, ramp_steps: int) -> float:
    """Factor on the shaping penalty at env step ``step``: 0 until the curriculum first
    reached ``from_stage`` (its step in ``stage_steps``; a run without a curriculum is at
    the last stage from step 0), then a linear ramp to 1 over ``ramp_steps`` steps (0: at once)."""
    if from_stage <= 1:
        start = 0
    else:
        reached = [e["step"] for e in stage_steps if e["stage"] >= from_stage]
        if not reached:
            return 0.0
        start = min(reached)
    if step < start:
        return 0.0
    return 1.0 if ramp_steps <= 0 else min(1.0, (step - start) / ramp_steps)


class TrainingCallback(BaseCallback):
    def __init__(self, trainer) -> None:
        super().__init__(verbose=0)
        self.trainer = trainer
        self.cfg = trainer.cfg
        self._bar = None
        self._recent: deque[bool] = deque(maxlen=100)
        self._t_last = time.perf_counter()
        self._steps_last = 0
        self._fps = 0.0

    def _apply_penalty_scale(self, n: int) -> None:
        """The penalty schedule (TrainConfig.penalty_from_stage, .penalty_ramp_steps)."""
        cfg = self.cfg
        if cfg.penalty_from_stage <= 1 and cfg.penalty_ramp_steps <= 0:
            return  # full weight throughout: nothing to schedule
        stage_steps = self.trainer.state.stage_steps
        if not self.trainer.scheduler:
            stage_steps = [{"step": 0, "stage": cfg.num_stages}]
        scale = penalty_scale(n, stage_steps, cfg.penalty_from_stage, cfg.penalty_ramp_steps)
        if scale != self._penalty_scale:
            self.trainer.base_env.set_penalty_scale(scale)
            self._penalty_scale = scale
            self.logger.record("train/penalty_scale", scale)

    def _on_training_start(self) -> None:
        self._penalty_scale = None
        self._apply_penalty_scale(self.num_timesteps)
        sched = self.trainer.scheduler
        # a fresh run records stage 1 at its first step; a resumed one only later changes
        self._last_stage = None if self.num_timesteps == 0 or sched is None else sched.stage
        self._t_last = time.perf_counter()
        self._steps_last = self.num_timesteps
        self._window = (time.perf_counter(), self.num_timesteps)  # wall clock of the evaluation window
        if self.trainer.progress:
            from tqdm import tqdm

            tty = sys.stderr.isatty()  # in a log file, one line a minute is plenty
            self._bar = tqdm(total=self.cfg.steps, initial=self.num_timesteps, unit="step", file=sys.stderr,
                             mininterval=2.0 if tty else 60.0, maxinterval=600.0 if tty else 120.0,
                             dynamic_ncols=tty, ascii=not tty, desc=self.cfg.algo)

    def _recorded_bytes(self) -> int | None:
        """Size of the run's bag (``train --transport ros --record``), or None."""
        try:
            values = self.training_env.get_attr("recorded_bytes")
        except AttributeError:
            return None
        return values[0] if values and values[0] is not None else None

    def _on_step(self) -> bool:
        infos, dones = self.locals.get("infos", []), self.locals.get("dones", [])
        for info, done in zip(infos, dones):
            if done:
                self._recent.append(bool(info.get("is_success", False)))
        n = self.num_timesteps
        sched = self.trainer.scheduler
        if sched is not None and sched.stage != self._last_stage:  # the wrapper just advanced
            self.trainer.state.stage_steps.append({"step": int(n), "stage": int(sched.stage)})
            self._last_stage = sched.stage
        self._apply_penalty_scale(n)
        if n % 1000 == 0:
            now = time.perf_counter()
            self._fps = (n - self._steps_last) / max(now - self._t_last, 1e-9)
            self.trainer.state.wall_time += now - self._t_last
            self._t_last, self._steps_last = now, n
            self.logger.record("curriculum/stage", self.trainer.stage)
            if sched:
                self.logger.record("curriculum/rolling_success", sched.rolling_success)
            if self._recent:
                self.logger.record("rollout/success_last100", sum(self._recent) / len(self._recent))
            self.logger.record("time/fps_recent", self._fps)
        if n % self.cfg.evaluation.freq == 0:
            now = time.perf_counter()
            # throughput over the window since the last evaluation, wall clock (training,
            # evaluation and checkpoints: what the ETA needs)
            rate = (n - self._window[1]) / max(now - self._window[0], 1e-9)
            eta = (self.cfg.steps - n) / rate if rate > 0 else None
            extra = {"steps_per_s": round(rate, 2), "eta_s": None if eta is None else round(eta, 1)}
            bag_bytes = self._recorded_bytes()
            if bag_bytes is not None:
                extra["bag_bytes"] = bag_bytes
            entry = self.trainer.run_evaluation(extra=extra)
            self.logger.record("eval/success_rate", entry["success_rate"])
            self.logger.record("eval/mean_return", entry["mean_return"])
            self.logger.record("eval/mean_length", entry["mean_length"])
            if entry["hold_fraction"] is not None:
                self.logger.record("eval/hold_fraction", entry["hold_fraction"])
            self.logger.record("eval/chatter_max", entry["chatter_max"])
            self.logger.record("eval/action_rate", entry["action_rate"])
            self.logger.dump(n)
            msg = (f"[{self.cfg.algo} seed {self.cfg.seed}] step {n}: eval success {entry['success_rate']:.2f} "
                   f"return {entry['mean_return']:.1f} stage {entry['stage']}, {rate:.0f} steps/s, "
                   f"ETA {_fmt_duration(eta)}" + ("" if bag_bytes is None else f", bag {bag_bytes / 2**20:.1f} MiB"))
            (self._bar.write if self._bar else print)(msg)
            self._t_last = time.perf_counter()  # evaluation time is not training fps
        if n % self.cfg.checkpoint_freq == 0:
            self.trainer.checkpoint()
            self._t_last = time.perf_counter()
        if n % self.cfg.evaluation.freq == 0:
            self._window = (now, n)  # the next window starts with this evaluation and checkpoint
        if self._bar is not None:
            self._bar.update(n - self._bar.n)
            if n % 500 == 0:
                post = {"stage": self.trainer.stage, "steps/s": f"{self._fps:.0f}"}
                if sched:
                    post["roll"] = f"{sched.rolling_success:.2f}"
                elif self._recent:
                    post["succ100"] = f"{sum(self._recent) / len(self._recent):.2f}"
                self._bar.set_postfix(post, refresh=False)
        return True

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _fmt_duration(seconds: float | None) -> str:
    if seconds is None:
        return "n/a"
    m, s = divmod(int(seconds), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m{s:02d}s"
