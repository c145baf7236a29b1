"""Episodes as the curriculum node runs them — pure logic, no rclpy.

:class:`EpisodeManager` joins the :class:`~iiwa_rl_curriculum.scheduler.CurriculumScheduler`
(stages), the :class:`~iiwa_rl_sim.task.ReachTask` (goal boxes, success radius) and a
seeded generator (goals), and judges each episode from time-stamped EE positions:

* success: ‖EE − goal‖ ≤ ``distance_threshold`` (m), judged from one policy step of sim
  time after the episode's first EE sample on (a goal is never drawn within
  ``min_start_distance`` of the home EE, so no real episode succeeds earlier, and
  samples still in flight from before a sim reset cannot count);
* failure: ``max_episode_steps / policy_hz`` s of sim time without success (500 / 60 s);
* hold (``hold_time`` > 0 s): after the first reach the episode runs on for ``hold_time``
  s of sim time, and the result reports the share of EE samples in that time that were
  within ``distance_threshold`` — a reach that holds, or one that flies through.

A trainer that judges episodes itself reports outcomes with :meth:`EpisodeManager.finish`.

:data:`CURRICULUM_NODE_PARAMS` is the curriculum node's parameter table (see
:mod:`iiwa_rl_sim.params`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass

import numpy as np
from gymnasium.utils import seeding

from iiwa_rl_curriculum.scheduler import CurriculumError, CurriculumScheduler
from iiwa_rl_sim.config import TaskConfig, as_vector
from iiwa_rl_sim.params import EXECUTOR, GOAL_PARAMS, HOME_POSE_PARAM, ROS_BUILTIN_PARAMS, SEED, ParamSpec
from iiwa_rl_sim.task import ReachTask, point_distance


@dataclass(frozen=True)
class EpisodeResult:
    """One finished episode.

    Attributes:
        episode: 1-based episode number.
        success: goal reached.
        stage: stage the episode was played at.
        duration: sim time from the first EE sample to the outcome, s (nan if reported
            by a trainer without timing).
        final_distance: EE-goal distance at the outcome, m (nan if unknown).
        rolling_success: the scheduler's window mean after recording it.
        advanced: the stage advanced on this episode.
        hold_fraction: share of the EE samples of the hold that were within δ (nan
            without a hold or without success).
    """

    episode: int
    success: bool
    stage: int
    duration: float
    final_distance: float
    rolling_success: float
    advanced: bool
    hold_fraction: float = float("nan")

    def to_dict(self) -> dict:
        return asdict(self)

    #: Layout of the ``/curriculum/episode`` message (std_msgs/Float64MultiArray).
    FIELDS = ("episode", "success", "stage", "duration", "final_distance", "rolling_success", "advanced",
              "hold_fraction")

    def to_vector(self) -> list[float]:
        return [float(getattr(self, f)) for f in self.FIELDS]

    @classmethod
    def from_vector(cls, data) -> "EpisodeResult":
        v = list(data)
        if len(v) not in (len(cls.FIELDS) - 1, len(cls.FIELDS)):  # without hold_fraction: an older node
            raise ValueError(f"episode result must have {len(cls.FIELDS)} values, got {len(v)}")
        hold = float(v[7]) if len(v) > 7 else float("nan")
        return cls(int(v[0]), bool(v[1]), int(v[2]), float(v[3]), float(v[4]), float(v[5]), bool(v[6]), hold)


class EpisodeManager:
    """Goals, stages and episode outcomes.

    Args:
        task_config: goal centre, stage half-extents, δ, start-distance check, 500 steps.
        scheduler: the curriculum (its stage is used for every new goal).
        home_ee: EE position at the home pose, m (3,) (goals are kept away from it).
        policy_hz: policy rate, Hz (sets the time limit, max_episode_steps / policy_hz).
        seed: goal generator seed; None draws one from the OS.
        hold_time: s of sim time an episode runs on after the first reach (0: it ends
            there, as in the paper).

    Attributes:
        results: the last :attr:`RESULTS_KEPT` results (bounded: a node runs for hours).
    """

    #: Results kept in :attr:`results` (as many as ``/curriculum/episode`` keeps for late joiners).
    RESULTS_KEPT = 100

    def __init__(
        self,
        task_config: TaskConfig,
        scheduler: CurriculumScheduler,
        home_ee: np.ndarray,
        policy_hz: float = 60.0,
        seed: int | None = None,
        hold_time: float = 0.0,
    ) -> None:
        if scheduler.num_stages != task_config.num_stages:
            raise CurriculumError(
                f"the scheduler has {scheduler.num_stages} stages but the task {task_config.num_stages}"
            )
        if not policy_hz > 0:
            raise ValueError(f"policy_hz must be > 0 Hz, got {policy_hz}")
        if not (np.isfinite(hold_time) and hold_time >= 0):
            raise ValueError(f"hold_time must be >= 0 s, got {hold_time}")
        self.hold_time = float(hold_time)
        self.task = ReachTask(task_config)
        self.scheduler = scheduler
        self.home_ee = as_vector(home_ee, 3, "home_ee")
        self.step_time = 1.0 / float(policy_hz)
        self.time_limit = task_config.max_episode_steps * self.step_time
        self.rng, _ = seeding.np_random(seed)
        self.goal = self.task.sample_goal(self.scheduler.stage, self.rng, self.home_ee)
        self._start: float | None = None
        self._reached: tuple[float, float] | None = None  # (elapsed, distance) at the first reach
        self._hold = [0, 0]  # samples within δ, samples, during the hold
        self.results: deque[EpisodeResult] = deque(maxlen=self.RESULTS_KEPT)

    @property
    def stage(self) -> int:
        return self.scheduler.stage

    @property
    def episode(self) -> int:
        """Number of the episode being played (1-based)."""
        return self.scheduler.episodes + 1

    def new_goal(self) -> np.ndarray:
        """Draw the next goal from the current stage's box and start a new episode."""
        self.goal = self.task.sample_goal(self.scheduler.stage, self.rng, self.home_ee)
        self._begin()
        return self.goal

    def restart(self) -> None:
        """Start the current episode again (same goal), e.g. after a sim reset."""
        self._begin()

    def _begin(self) -> None:
        self._start, self._reached, self._hold = None, None, [0, 0]

    def observe(self, t: float, ee: np.ndarray) -> EpisodeResult | None:
        """Judge an EE sample at sim time ``t`` (s); returns the result if the episode ended."""
        if self._start is None or t < self._start:
            self._begin()
            self._start = t  # first sample of the episode (or the sim clock went back)
            return None
        elapsed = t - self._start
        if elapsed < self.step_time - 1e-9:
            return None
        distance = point_distance(ee, self.goal)
        inside = distance <= self.task.config.distance_threshold
        if self._reached is not None:  # holding
            self._hold[0] += int(inside)
            self._hold[1] += 1
            if elapsed - self._reached[0] >= self.hold_time - 1e-9:
                return self.finish(True, *self._reached, hold_fraction=self._hold[0] / self._hold[1])
            return None
        if inside:
            if self.hold_time <= 0:
                return self.finish(True, elapsed, distance)
            self._reached = (elapsed, distance)
            return None
        if elapsed >= self.time_limit - 1e-9:
            return self.finish(False, elapsed, distance)
        return None

    def finish(self, success: bool, duration: float = float("nan"), distance: float = float("nan"),
               hold_fraction: float = float("nan")) -> EpisodeResult:
        """Record an outcome (judged here or reported by a trainer). ``duration`` and
        ``distance`` are those of the first reach for a success."""
        stage = self.scheduler.stage
        advanced = self.scheduler.record(bool(success))
        result = EpisodeResult(
            self.scheduler.episodes, bool(success), stage, float(duration), float(distance),
            self.scheduler.rolling_success, advanced, float(hold_fraction),
        )
        self.results.append(result)
        self._begin()
        return result

    def advance(self) -> str:
        """Advance one stage by hand; raises CurriculumError (with the reason) at the last."""
        before = self.scheduler.stage
        self.scheduler.advance()
        return f"advanced from stage {before} to stage {self.scheduler.stage} (window cleared)"

    def reset(self) -> str:
        before = self.scheduler.stage
        self.scheduler.reset()
        return (
            f"curriculum reset from stage {before} to stage 1 (window cleared; "
            f"{self.scheduler.episodes} episodes recorded so far)"
        )


def _curriculum_node_params() -> tuple[ParamSpec, ...]:
    task = TaskConfig()
    center, extents, min_start = GOAL_PARAMS
    return (
        center,
        extents,
        ParamSpec("distance_threshold", "float", task.distance_threshold, "(0, 1]", "m", doc="success radius δ"),
        min_start,
        ParamSpec("max_episode_steps", "int", task.max_episode_steps, "[1, 1000000]", "policy steps",
                  doc="an episode fails after max_episode_steps / policy_hz s of sim time"),
        ParamSpec("policy_hz", "float", 60.0, "(0, 1000]", "Hz", doc="policy rate (the time limit's unit)"),
        HOME_POSE_PARAM,
        ParamSpec("window", "int", 100, "[1, 1000000]", "episodes", doc="rolling success window"),
        ParamSpec("threshold", "float", 0.8, "(0, 1]", read_only=False,
                  doc="mean success in a full window that advances the stage"),
        ParamSpec("stage", "int", 1, "[1, 100]", doc="starting stage (at most the number of stages)"),
        ParamSpec("window_outcomes", "str", "", pattern=r"[01]*", pattern_doc="a string of 0s and 1s",
                  doc="outcomes already in the window at the start, oldest first (1 success, 0 failure): "
                      "a resumed training run's"),
        ParamSpec("seed", **SEED, doc="goal generator seed"),
        ParamSpec("hold_time", "float", 0.0, "[0, 3600]", "s", doc="sim time an episode runs on after the first reach"),
        ParamSpec("judge", "bool", True, doc="judge episodes from /ee_position; false: outcomes on /curriculum/outcome"),
        ParamSpec("reset_sim", "bool", True, read_only=False, doc="call sim_reset_service before each new goal"),
        ParamSpec("sim_reset_service", "str", "/sim/reset", pattern=r"~?/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*",
                  pattern_doc="a ROS service name like /sim/reset", doc="the sim's reset service"),
        ParamSpec("wait_for_commands", "bool", True, doc="judge nothing until the first /effort_controller/commands"),
        ParamSpec("wait_for_recorder", "str", "", pattern=r"([A-Za-z_][A-Za-z0-9_]*)?",
                  pattern_doc="a ROS node name like iiwa_rl_recorder, or empty",
                  doc="with wait_for_commands: episode 1 also waits until this node (a recorder) subscribes to "
                      "every topic of an episode, so its bag holds the run from the start; empty: off"),
        ParamSpec("frame_id", "str", "world", nonempty=True, doc="frame of /curriculum/goal"),
        ParamSpec("executor", **EXECUTOR),
        *ROS_BUILTIN_PARAMS,
    )


#: The curriculum node's parameters, in declaration order; ``threshold`` and ``reset_sim``
#: may change while it runs.
CURRICULUM_NODE_PARAMS: tuple[ParamSpec, ...] = _curriculum_node_params()
