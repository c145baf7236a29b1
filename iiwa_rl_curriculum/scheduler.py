"""The success-triggered curriculum scheduler (paper §2.3.1, Algorithm 1) — pure logic.

Episode outcomes go into a rolling window of the last ``window`` episodes. When the
window is full and its mean success is at least ``threshold`` and the stage is below the
last, the stage advances and the window is cleared, so the threshold is earned again
from scratch at the new stage. The scheduler never touches the replay buffer.

*Full window.* The paper writes S̄ = (1/W) Σ S_i over the last W episodes; we require W
outcomes before judging, so no stage can advance on fewer than W episodes.
"""

from __future__ import annotations

import json
from collections import deque
from dataclasses import dataclass
from typing import Any, Iterable, Mapping


class CurriculumError(ValueError):
    """A scheduler request that cannot be carried out (the message says why)."""


@dataclass(frozen=True)
class StageChange:
    """One stage transition.

    Attributes:
        episode: number of episodes recorded when it happened.
        from_stage, to_stage: stages, 1-based.
        reason: ``"threshold"``, ``"manual"``, ``"set"`` or ``"reset"``.
    """

    episode: int
    from_stage: int
    to_stage: int
    reason: str


class CurriculumScheduler:
    """Three-stage (by default) curriculum driven by episode outcomes.

    Args:
        num_stages: number of stages (paper: 3).
        window: rolling window W, episodes (paper: 100).
        threshold: mean success θ in the window that advances the stage (paper: 0.8).
        stage: starting stage, 1-based.
    """

    def __init__(self, num_stages: int = 3, window: int = 100, threshold: float = 0.8, stage: int = 1) -> None:
        if int(num_stages) != num_stages or num_stages < 1:
            raise CurriculumError(f"num_stages must be an integer >= 1, got {num_stages!r}")
        if int(window) != window or window < 1:
            raise CurriculumError(f"window must be an integer >= 1 episodes, got {window!r}")
        if not 0.0 < float(threshold) <= 1.0:
            raise CurriculumError(f"threshold must be in (0, 1], got {threshold!r}")
        self.num_stages = int(num_stages)
        self.window = int(window)
        self.threshold = float(threshold)
        self._outcomes: deque[bool] = deque(maxlen=self.window)
        self._stage = self._check(stage)
        self.episodes = 0
        self.history: list[StageChange] = []

    # ------------------------------------------------------------------ state
    @property
    def stage(self) -> int:
        """Current stage, 1-based."""
        return self._stage

    @property
    def at_last_stage(self) -> bool:
        return self._stage == self.num_stages

    @property
    def window_fill(self) -> int:
        """Outcomes currently in the window."""
        return len(self._outcomes)

    @property
    def rolling_success(self) -> float:
        """Mean success over the outcomes in the window (0.0 when empty)."""
        return sum(self._outcomes) / len(self._outcomes) if self._outcomes else 0.0

    @property
    def window_outcomes(self) -> list[bool]:
        """The outcomes in the window, oldest first."""
        return list(self._outcomes)

    def load_window(self, outcomes: Iterable[Any]) -> None:
        """Fill the window with ``outcomes`` (oldest first), as a resumed run had it; no
        stage changes on them (they were judged when they were recorded)."""
        outcomes = [bool(x) for x in outcomes]
        if len(outcomes) > self.window:
            raise CurriculumError(f"{len(outcomes)} outcomes exceed the window of {self.window}")
        self._outcomes.clear()
        self._outcomes.extend(outcomes)

    # ------------------------------------------------------------------ updates
    def record(self, success: bool) -> bool:
        """Record one episode's outcome; return True if the stage advanced."""
        self.episodes += 1
        self._outcomes.append(bool(success))
        if (
            not self.at_last_stage
            and len(self._outcomes) == self.window
            and self.rolling_success >= self.threshold
        ):
            self._change(self._stage + 1, "threshold")
            return True
        return False

    def advance(self) -> int:
        """Advance one stage by hand; raises :class:`CurriculumError` at the last stage."""
        if self.at_last_stage:
            raise CurriculumError(f"already at the last stage ({self.num_stages}); cannot advance")
        self._change(self._stage + 1, "manual")
        return self._stage

    def set_stage(self, stage: int) -> int:
        """Jump to ``stage`` (1-based); the window is cleared."""
        self._change(self._check(stage), "set")
        return self._stage

    def reset(self) -> int:
        """Back to stage 1 with an empty window (the episode count is kept)."""
        self._change(1, "reset")
        return self._stage

    def _change(self, stage: int, reason: str) -> None:
        self.history.append(StageChange(self.episodes, self._stage, stage, reason))
        self._stage = stage
        self._outcomes.clear()

    def _check(self, stage: Any) -> int:
        if isinstance(stage, bool) or int(stage) != stage or not 1 <= int(stage) <= self.num_stages:
            raise CurriculumError(f"stage must be an integer in 1..{self.num_stages}, got {stage!r}")
        return int(stage)

    # ------------------------------------------------------------------ serialization
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly where this scheduler is (JSON-safe)."""
        return {
            "num_stages": self.num_stages,
            "window": self.window,
            "threshold": self.threshold,
            "stage": self._stage,
            "episodes": self.episodes,
            "outcomes": [int(x) for x in self._outcomes],
            "history": [vars(h) for h in self.history],
        }

    @classmethod
    def from_state_dict(cls, state: Mapping[str, Any]) -> "CurriculumScheduler":
        try:
            sched = cls(state["num_stages"], state["window"], state["threshold"], state["stage"])
            sched.episodes = int(state["episodes"])
            sched.load_window(state["outcomes"])
            sched.history = [StageChange(**h) for h in state["history"]]
        except (KeyError, TypeError) as exc:
            raise CurriculumError(f"not a curriculum state: {exc}") from exc
        return sched

    def to_json(self) -> str:
        return json.dumps(self.state_dict())

    @classmethod
    def from_json(cls, text: str) -> "CurriculumScheduler":
        return cls.from_state_dict(json.loads(text))

    def __repr__(self) -> str:
        return (
            f"CurriculumScheduler(stage={self._stage}/{self.num_stages}, "
            f"window={self.window_fill}/{self.window}, rolling={self.rolling_success:.2f})"
        )
