"""Which physics samples the policy node acts on — pure logic, no rclpy.

The env acts on its reset state and then every ``decimation`` physics steps. Over ROS the
sim runs free at ``physics_hz`` and a new episode starts when a new goal arrives; the
node should act on the same grid: the first sample of the episode, then every
``decimation``-th, by **stamp** (sim time), so the choice depends only on the stamps of
the samples and of the goal — not on whether a sample reached the node before or after
the goal. Then a bag replayed into a fresh node is answered on the very samples the
recorded node answered, and a policy with state (its previous action) gives the same
commands bit for bit.

* An episode's samples are those stamped after the goal's stamp (the curriculum node
  stamps goals in sim time). Samples that arrived before the goal and are stamped after
  it are answered when the goal arrives (the last ``keep_s`` = 1 s of samples are kept:
  the goal and the samples come from two writers, in no set order, and a starved node
  can take its goal well behind them — with 8 kept, a goal 9 samples late lost its grid).
  A goal stamped *ahead* of the newest sample is a node behind its sample stream: its
  episode starts once the stream reaches the stamp (up to ``foreign_clock_s`` = 10 s
  ahead; with 1 s, a replay node 1.2 s behind its stream lost four goals' grids).
* A sample lost in transit does not shift the grid: the next sample in the same grid
  cell is answered instead (late), and the grid stays where it was.
* A goal stamped on another clock — ahead of the newest sample by more than
  ``foreign_clock_s``, or older than every sample kept (e.g. a zero stamp) — or a goal
  before any sample starts the episode at the next sample to arrive (a replay then need
  not reproduce it exactly).
* A sample stamped before the newest one (the sim was restarted) starts the grid again.
"""

from __future__ import annotations

import math
from collections import OrderedDict, deque
from typing import Any, Hashable


class ActionGrid:
    """Decides, sample by sample, when to act. ``item`` is whatever the caller acts on."""

    def __init__(self, decimation: int, physics_hz: float, keep: int | None = None, foreign_clock_s: float = 10.0,
                 keep_s: float = 1.0) -> None:
        if decimation < 1 or not physics_hz > 0:
            raise ValueError(f"need decimation >= 1 and physics_hz > 0, got {decimation} and {physics_hz}")
        self.decimation = int(decimation)
        self.physics_hz = float(physics_hz)
        self.foreign_clock_s = float(foreign_clock_s)
        # the samples of the last keep_s: a goal that reaches the node up to that long after
        # samples stamped after it still starts its episode on its stamp
        keep = keep or max(2 * self.decimation, math.ceil(self.physics_hz * keep_s))
        self._recent: deque[tuple[float, Any]] = deque(maxlen=keep)
        self._after = -math.inf  # this episode's samples are stamped after this (s)
        self._t0: float | None = None  # stamp of the episode's first sample
        self._acted = -1  # last grid point (physics steps from _t0) acted on
        self._last_t = -math.inf
        #: samples missing between consecutive stamps since the start (lost in transit or
        #: by a reader that fell more than its queue depth behind); the grid answers the
        #: next sample of a cell late, so a policy with state may then differ from a replay
        self.lost = 0
        #: how the last episode's grid was placed (for logs)
        self.start = ""

    def sample(self, t: float, item: Any) -> bool:
        """A new sample stamped ``t`` (s); True: act on it now. A repeated stamp is ignored
        (False); an older one means the sim clock went back (a restarted sim): the grid
        starts again from this sample."""
        if t == self._last_t:
            return False
        if t < self._last_t:
            self._recent.clear()
            self._after, self._t0, self._acted = -math.inf, None, -1
        elif self._last_t > -math.inf:
            self.lost += max(0, round((t - self._last_t) * self.physics_hz) - 1)
        self._last_t = t
        self._recent.append((t, item))
        return t > self._after and self._on_grid(t)

    def new_episode(self, goal_time: float) -> list[Any]:
        """A new goal stamped ``goal_time`` (s): the items of the samples kept that are
        stamped after it and fall on the new grid, oldest first — act on them now."""
        self._t0, self._acted = None, -1
        if not self._recent:  # no sample to compare clocks with: start at the next one
            self._after = -math.inf
            self.start = "at the next sample (none kept yet)"
            return []
        oldest, newest = self._recent[0][0], self._recent[-1][0]
        if oldest <= goal_time <= newest + self.foreign_clock_s:
            self._after = goal_time
            self.start = f"after the goal's stamp ({len(self._recent)} samples kept, {oldest:.4f}-{newest:.4f} s)"
        else:
            self._after = newest
            self.start = (f"at the next sample: the goal's stamp is outside the {len(self._recent)} samples kept "
                          f"({oldest:.4f}-{newest:.4f} s)")
        return [item for t, item in self._recent if t > self._after and self._on_grid(t)]

    def _on_grid(self, t: float) -> bool:
        if self._t0 is None:
            self._t0 = t
        k = round((t - self._t0) * self.physics_hz)
        k -= k % self.decimation  # the grid point of this sample's cell (late after a lost one)
        if k > self._acted:
            self._acted = k
            return True
        return False


class SamplePairer:
    """Pairs the two messages of one physics sample (a ``/joint_states`` and an
    ``/ee_position`` with the same stamp) whichever arrives second — pure logic, no rclpy.

    The two topics come from two writers; each arrives in order, but not in step with the
    other: under load the node may take two joint states before the first EE position.
    Keeping only the latest of each then never matched the first sample, and its grid
    point was answered late (a replay differed). Here each side's unmatched messages wait
    (at most ``limit``); when a pair completes, older unmatched ones are dropped (each
    topic is in order, so their partners were lost), and a stamp older than the newest
    seen on its side (a restarted sim) starts afresh.
    """

    def __init__(self, limit: int = 1000) -> None:
        self.limit = int(limit)
        self._waiting: tuple[OrderedDict, OrderedDict] = (OrderedDict(), OrderedDict())
        self._newest: list[Hashable | None] = [None, None]

    def add(self, side: int, stamp: Hashable, item: Any) -> tuple[Any, Any] | None:
        """``side`` 0 (joint state) or 1 (EE position) with its ``stamp`` (comparable, e.g.
        ``(sec, nanosec)``): the ``(side-0 item, side-1 item)`` pair it completes, or None."""
        newest = self._newest[side]
        if newest is not None and stamp < newest:  # the clock went back
            for waiting in self._waiting:
                waiting.clear()
            self._newest = [None, None]
        self._newest[side] = stamp
        mine, other = self._waiting[side], self._waiting[1 - side]
        partner = other.pop(stamp, None)
        if partner is None:
            mine[stamp] = item
            if len(mine) > self.limit:
                mine.popitem(last=False)
            return None
        for waiting in self._waiting:  # older unmatched messages can no longer be matched
            while waiting and next(iter(waiting)) < stamp:
                waiting.popitem(last=False)
        return (item, partner) if side == 0 else (partner, item)
