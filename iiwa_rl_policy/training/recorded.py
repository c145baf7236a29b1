"""The evaluation figures of a recorded stack run (``iiwa-rl up --record``), from its samples.

The same figures as :func:`~iiwa_rl_policy.training.evaluation.evaluate` — success, steps to
first reach, EE speed at first reach, hold fraction, chatter per joint, dwell success, each
joint's peak speed and applied torque against the LBR iiwa 14 R820's limits — but from what
the sim node published, so they describe the deployed stack (DDS, the policy node's timing,
the curriculum node's episodes), not the in-process env.

Episodes: one per ``/curriculum/goal`` that a ``/curriculum/episode`` result closes; its
samples are the ``/ee_position`` + ``/joint_states`` pairs (same sim-time stamp) received
between the two (receive times; the curriculum node resets the sim before it publishes a
goal), less any samples of a neighbouring episode that arrived inside that window: a reset
moves the EE farther in one sim tick than any motion can (:func:`between_resets`). The
samples run at the sim rate (240 Hz); the figures that :func:`summarize` defines per policy
step use every ``sim_hz / policy_hz``-th sample from the episode's first (the policy's grid
up to a phase), and the peaks are also given over every sample. A goal
with no result (the bag ended first) is left out and counted.

Pure core: no rclpy; the CLI decodes the messages (``iiwa-rl bag-figures``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Iterable

import numpy as np

from iiwa_rl_policy.training.evaluation import (
    EpisodeRecord,
    EvalResult,
    speed_limit_ratio,
    summarize,
    torque_limit_ratio,
)


@dataclass(frozen=True)
class Sample:
    """One sim tick as recorded: receive time (ns), sim stamp (s), EE (3,), q̇ (7,), τ (7,)."""

    log_ns: int
    stamp: float
    ee: np.ndarray
    qd: np.ndarray
    tau: np.ndarray


@dataclass(frozen=True)
class Goal:
    log_ns: int
    position: np.ndarray  # (3,) m


@dataclass(frozen=True)
class Stop:
    log_ns: int
    description: str  # /sim/safety_stop's text (SafetyStop.describe)


@dataclass(frozen=True)
class Result:
    log_ns: int
    success: bool  # the curriculum node's verdict
    hold_fraction: float  # the node's, nan without a hold


@dataclass
class RecordedFigures:
    """:class:`EvalResult` of the recorded episodes, plus what only a recording has."""

    figures: EvalResult
    node_success_rate: float  # the curriculum node's own verdicts, for comparison
    node_hold_fraction: float | None  # mean over its successful episodes with a hold
    peak_joint_speed_all_samples: list[float]  # (7,) rad/s over every sample, not every 4th
    peak_joint_torque_all_samples: list[float]  # (7,) N·m
    speed_limit_ratio_all_samples: float
    torque_limit_ratio_all_samples: float
    samples_per_step: int
    incomplete_episodes: int  # goals the bag holds no result for
    limiter_share_run: float | None = None  # the sim's own count over the whole run (/diagnostics)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["figures"].pop("successes")
        return d


def pair_samples(ee: Iterable[tuple[int, float, np.ndarray]],
                 joints: Iterable[tuple[int, float, np.ndarray, np.ndarray]]) -> list[Sample]:
    """Join ``/ee_position`` (log ns, stamp, xyz) and ``/joint_states`` (log ns, stamp, q̇,
    τ) by sim stamp; a stamp one topic lacks is dropped. Ordered by receive time (the later
    of the two)."""
    by_stamp = {round(s, 9): (t, q, tau) for t, s, q, tau in joints}
    out = []
    for t, s, xyz in ee:
        j = by_stamp.get(round(s, 9))
        if j is not None:
            out.append(Sample(max(t, j[0]), s, np.asarray(xyz, float), np.asarray(j[1], float), np.asarray(j[2], float)))
    out.sort(key=lambda x: x.log_ns)
    return out


def segment(samples: list[Sample], goals: list[Goal], results: list[Result]) -> tuple[list[tuple[Goal, Result, list[Sample]]], int]:
    """Episodes: each goal with the first result after it (and before the next goal), and
    the samples received between the two. Returns (episodes, goals without a result)."""
    goals = sorted(goals, key=lambda g: g.log_ns)
    results = sorted(results, key=lambda r: r.log_ns)
    episodes, missing, ri, si = [], 0, 0, 0
    for k, g in enumerate(goals):
        nxt = goals[k + 1].log_ns if k + 1 < len(goals) else None
        while ri < len(results) and results[ri].log_ns <= g.log_ns:
            ri += 1
        if ri == len(results) or (nxt is not None and results[ri].log_ns > nxt):
            missing += 1
            continue
        r = results[ri]
        while si < len(samples) and samples[si].log_ns <= g.log_ns:
            si += 1
        j = si
        while j < len(samples) and samples[j].log_ns < r.log_ns:
            j += 1
        episodes.append((g, r, between_resets(samples[si:j])))
        si = j
    return episodes, missing


#: An EE move between two consecutive sim ticks that no motion makes (5 cm in 1/240 s is
#: 12 m/s, over 25 times the arm's Cartesian limit): only a reset moves the arm like that.
RESET_JUMP = 0.05


def between_resets(samples: list[Sample], jump: float = RESET_JUMP) -> list[Sample]:
    """The one episode in a receive-time window: the longest run of samples (in sim-stamp
    order) with no EE jump over ``jump`` m between consecutive ones. A result received late
    lets the next episode's first samples (the arm back home after the reset) into the
    window, a goal received early the last of the previous one; a reset between them is a
    jump, and the episode is the longest piece."""
    if len(samples) < 2:
        return samples
    ordered = sorted(samples, key=lambda x: x.stamp)
    cuts = [k for k in range(1, len(ordered)) if np.linalg.norm(ordered[k].ee - ordered[k - 1].ee) > jump]
    if not cuts:
        return samples
    bounds = [0, *cuts, len(ordered)]
    a, b = max(zip(bounds, bounds[1:]), key=lambda ab: ab[1] - ab[0])
    kept = {id(x) for x in ordered[a:b]}
    return [x for x in samples if id(x) in kept]


def record_of(goal: Goal, samples: list[Sample], step: int, stop: str | None = None) -> EpisodeRecord:
    """The episode at the policy rate: every ``step``-th sample from the first (``stop``: the
    safety stop recorded in it, which fails it)."""
    s = samples[::step]
    ee = np.array([x.ee for x in s])
    return EpisodeRecord(
        distances=np.linalg.norm(ee[1:] - goal.position, axis=1),
        ee=ee,
        qd=np.array([x.qd for x in s]),
        actions=np.zeros((len(s) - 1, len(s[0].qd))),  # the bag has torques, not actions
        tau=np.array([x.tau for x in s[1:]]),
        safety_stop=stop,
    )


def figures(samples: list[Sample], goals: list[Goal], results: list[Result], threshold: float,
            sim_hz: float, policy_hz: float, speed_cap: float | np.ndarray, dwell_steps: int = 1,
            stops: Iterable[Stop] = (), counters: dict[str, str] | None = None) -> RecordedFigures:
    """The figures of every complete episode with at least two policy steps of samples; a
    safety stop received between an episode's goal and its result fails that episode;
    ``counters``: the sim's last "sim: safety" diagnostic values (the limiter's share)."""
    step = max(1, int(round(sim_hz / policy_hz)))
    episodes, missing = segment(samples, goals, results)
    episodes = [e for e in episodes if len(e[2]) > step]
    if not episodes:
        raise ValueError("the bag holds no complete episode (a /curriculum/goal, its samples and its /curriculum/episode)")
    stops = sorted(stops, key=lambda x: x.log_ns)
    stop_in = lambda g, r: next((x.description for x in stops if g.log_ns <= x.log_ns < r.log_ns), None)  # noqa: E731
    recs = [record_of(g, s, step, stop_in(g, r)) for g, r, s in episodes]
    res = summarize(recs, threshold, policy_hz, speed_cap, dwell_steps)
    res.action_rate = None  # the bag holds torques, not the policy's actions
    every = [x for _, _, s in episodes for x in s]
    peak_qd = np.max([np.abs(x.qd) for x in every], axis=0)
    peak_tau = np.max([np.abs(x.tau) for x in every], axis=0)
    holds = [r.hold_fraction for _, r, _ in episodes if r.success and r.hold_fraction == r.hold_fraction]
    return RecordedFigures(
        figures=res,
        node_success_rate=float(np.mean([r.success for _, r, _ in episodes])),
        node_hold_fraction=float(np.mean(holds)) if holds else None,
        peak_joint_speed_all_samples=[round(float(x), 4) for x in peak_qd],
        peak_joint_torque_all_samples=[round(float(x), 3) for x in peak_tau],
        speed_limit_ratio_all_samples=speed_limit_ratio(peak_qd),
        torque_limit_ratio_all_samples=torque_limit_ratio(peak_tau),
        samples_per_step=step,
        incomplete_episodes=missing,
        limiter_share_run=_limiter_share(counters),
    )


def _limiter_share(counters: dict[str, str] | None) -> float | None:
    try:
        return int(counters["limited_steps"]) / (7 * max(1, int(counters["physics_steps"])))
    except (TypeError, KeyError, ValueError):
        return None


@dataclass(frozen=True)
class Frame:
    """One picture of a recorded run: sim stamp (s), joint angles (7,), the goal in force
    (or None), its outcome so far, the EE trail since the goal (m, (N, 3)), the EE's
    distance to the goal (m, or None) and the episode's number (1-based; 0 before a goal)."""

    stamp: float
    q: np.ndarray
    goal: np.ndarray | None
    outcome: str
    trail: np.ndarray
    distance: float | None
    episode: int


def frames_of(joints: list[tuple[int, float, np.ndarray]], ee: dict[float, np.ndarray], goals: list[Goal],
              stops: list[Stop], fps: float, threshold: float, start: float | None = None,
              duration: float | None = None) -> list[Frame]:
    """The frames of a clip at ``fps`` per second of sim time from a bag's ``/joint_states``
    (log ns, sim stamp, q), ``/ee_position`` (stamp -> xyz), goals and safety stops: each
    frame shows the last joint state at or before its time; the goal in force is the last
    one received before that sample, "reached" once the EE has been within ``threshold`` of
    it, "stopped" once a safety stop came after it. ``start``/``duration`` (s of sim time)
    cut the clip."""
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps!r}")
    joints = sorted(joints, key=lambda j: j[1])
    if not joints:
        return []
    goals = sorted(goals, key=lambda g: g.log_ns)
    stops = sorted(stops, key=lambda s: s.log_ns)
    t0 = joints[0][1] if start is None else max(start, joints[0][1])
    t_end = joints[-1][1] if duration is None else min(joints[-1][1], t0 + duration)
    frames: list[Frame] = []
    gi, episode, goal, goal_ns, reached, trail = -1, 0, None, 0, False, []
    next_t = t0
    for log_ns, stamp, q in joints:
        while gi + 1 < len(goals) and goals[gi + 1].log_ns <= log_ns:
            gi += 1
            episode, goal, goal_ns, reached, trail = gi + 1, goals[gi].position, goals[gi].log_ns, False, []
        xyz = ee.get(round(stamp, 9))
        distance = None
        if goal is not None and xyz is not None:
            distance = float(np.linalg.norm(np.asarray(xyz) - goal))
            reached = reached or distance <= threshold
        if stamp + 1e-9 < next_t:
            continue
        if stamp > t_end + 1e-9:
            break
        if xyz is not None and goal is not None:
            trail.append(np.asarray(xyz, dtype=np.float64))
        stopped = any(goal_ns <= s.log_ns <= log_ns for s in stops) if goal is not None else False
        outcome = "stopped" if stopped else ("reached" if reached else "pending")
        frames.append(Frame(stamp, np.asarray(q, dtype=np.float64), goal, outcome,
                            np.array(trail).reshape(-1, 3), distance, episode))
        next_t += 1.0 / fps
        while next_t <= stamp:
            next_t += 1.0 / fps
    return frames
