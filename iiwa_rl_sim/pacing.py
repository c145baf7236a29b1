"""Real-time pacing of the free-running simulator: how many physics steps are due.

:class:`RealTimePacer`: how many 240 Hz physics steps are due at a given steady time, so
a late timer tick catches up (up to a bound) instead of slowing the simulation down.
"""

from __future__ import annotations

import math

class RealTimePacer:
    """Physics steps due at a steady time, for a simulation that keeps up with the wall.

    The simulation owes ``floor((now - start) · rate)`` steps at ``now``. A late timer
    tick therefore does the missed steps at once (at most ``max_catch_up`` per tick);
    a lag beyond that is dropped (the simulation then runs behind the wall clock) and
    counted in :attr:`dropped`; :attr:`untaken` counts those since :meth:`take_dropped`
    last handed them out (for a throttled log line).
    """

    def __init__(self, rate: float, start: float, max_catch_up: int = 8) -> None:
        if not rate > 0:
            raise ValueError(f"rate must be > 0 Hz, got {rate}")
        if int(max_catch_up) < 1:
            raise ValueError(f"max_catch_up must be >= 1, got {max_catch_up}")
        self.rate = float(rate)
        self.max_catch_up = int(max_catch_up)
        self.restart(start)

    def restart(self, start: float) -> None:
        self._start = float(start)
        self._done = 0
        self.dropped = 0
        self.untaken = 0

    def due(self, now: float) -> int:
        """How many steps to do now (0..max_catch_up); they count as done."""
        owed = int(math.floor((now - self._start) * self.rate + 1e-9)) - self._done
        if owed <= 0:
            return 0
        if owed > self.max_catch_up:
            self.dropped += owed - self.max_catch_up
            self.untaken += owed - self.max_catch_up
            self._done += owed - self.max_catch_up
            owed = self.max_catch_up
        self._done += owed
        return owed

    def take_dropped(self) -> int:
        """Steps dropped since the last call (or the last :meth:`restart`)."""
        n, self.untaken = self.untaken, 0
        return n


__all__ = ["RealTimePacer"]
