"""Streaming statistics for long runs (``iiwa-rl up``): constant memory however long it runs.

* :class:`ArrivalStats`: a topic's rate and inter-arrival percentiles from arrival times,
  without keeping them (a fixed histogram of 10 µs bins up to 100 ms, exact max beyond).
* :class:`EpisodeTally`: success rate, mean time to goal and mean hold fraction from
  episode results, without keeping them.

Pure Python, no rclpy. Times in seconds.
"""

from __future__ import annotations

import math


class _Span:
    """Arrivals from one point on: their count, first and last, and a fixed histogram of
    the gaps between them (``bins`` bins of ``bin_s`` s, then an overflow bin)."""

    def __init__(self, bin_s: float, bins: int) -> None:
        self.bin_s = bin_s
        self.hist = [0] * (bins + 1)  # the last bin: overflow
        self.first: float | None = None
        self.last: float | None = None
        self.count = 0
        self.max_gap = 0.0

    def add(self, t: float) -> None:
        if self.last is not None:
            gap = t - self.last
            self.hist[min(int(gap / self.bin_s), len(self.hist) - 1)] += 1
            if gap > self.max_gap:
                self.max_gap = gap
        else:
            self.first = t
        self.last = t
        self.count += 1

    @property
    def rate(self) -> float:
        if self.count <= 10 or self.last == self.first:
            return math.nan
        return (self.count - 1) / (self.last - self.first)

    def percentiles(self, qs) -> list[float]:
        total = sum(self.hist)
        if total == 0:
            return [math.nan] * len(qs)
        out = []
        for q in qs:
            rank = max(1, math.ceil(total * q / 100.0))
            seen = 0
            for i, n in enumerate(self.hist):
                seen += n
                if seen >= rank:
                    edge = self.max_gap if i == len(self.hist) - 1 else (i + 1) * self.bin_s
                    out.append(min(edge, self.max_gap) * 1e3)
                    break
        return out


class ArrivalStats:
    """Rate and inter-arrival percentiles of a stream of arrival times (monotonic s).

    Arrivals in the first ``warmup`` s after the first one are left out (discovery,
    start-up), unless the run is too short to leave more than 10 after it: then the
    figures cover every arrival (:attr:`whole_run`). Memory is fixed: inter-arrival times
    go into ``bins`` bins of ``bin_s`` (10 µs by default, up to 100 ms); longer gaps are
    counted in an overflow bin whose percentile reads as the largest gap seen.

    Args:
        warmup: seconds after the first arrival to leave out.
        bin_s: histogram bin width, s.
        bins: number of bins (the histogram covers ``bins * bin_s`` s).
    """

    def __init__(self, warmup: float = 1.0, bin_s: float = 1e-5, bins: int = 10_000) -> None:
        if not (warmup >= 0 and bin_s > 0 and bins >= 1):
            raise ValueError(f"need warmup >= 0, bin_s > 0, bins >= 1; got {warmup}, {bin_s}, {bins}")
        self.warmup = float(warmup)
        self._all = _Span(float(bin_s), int(bins))  # every arrival
        self._counted = _Span(float(bin_s), int(bins))  # the arrivals after the warm-up

    def add(self, t: float) -> None:
        """One arrival at ``t`` s."""
        self._all.add(t)
        if t >= self._all.first + self.warmup:
            self._counted.add(t)

    @property
    def count(self) -> int:
        """Arrivals counted (after the warm-up)."""
        return self._counted.count

    @property
    def _hist(self) -> list[int]:
        return self._counted.hist

    @property
    def whole_run(self) -> bool:
        """The figures cover every arrival, the warm-up's too: a run too short to leave more
        than 10 arrivals after its warm-up (e.g. ``iiwa-rl up --episodes 3`` with a fast
        controller) still gets a rate instead of NaN."""
        return self._counted.count <= 10

    @property
    def rate(self) -> float:
        """Arrivals per second over the counted span (over every arrival when
        :attr:`whole_run`; NaN with fewer than 11 arrivals in all)."""
        return (self._all if self.whole_run else self._counted).rate

    def percentiles(self, qs=(50, 99)) -> list[float]:
        """Inter-arrival percentiles, ms (the upper edge of the bin; NaN without data)."""
        return (self._all if self.whole_run else self._counted).percentiles(qs)


class EpisodeTally:
    """Running totals of episode results (anything with ``success``, ``duration`` s and
    ``hold_fraction``, NaN when not measured, e.g. ``EpisodeResult``)."""

    def __init__(self) -> None:
        self.episodes = 0
        self.successes = 0
        self._duration_sum = 0.0
        self._hold_sum = 0.0
        self._holds = 0

    def add(self, result) -> None:
        self.episodes += 1
        if not result.success:
            return
        self.successes += 1
        self._duration_sum += result.duration
        if result.hold_fraction == result.hold_fraction:
            self._hold_sum += result.hold_fraction
            self._holds += 1

    @property
    def success_rate(self) -> float:
        return self.successes / self.episodes if self.episodes else math.nan

    @property
    def mean_time_to_goal(self) -> float:
        """Mean duration of the successful episodes, s (NaN if none)."""
        return self._duration_sum / self.successes if self.successes else math.nan

    @property
    def mean_hold_fraction(self) -> float:
        """Mean hold fraction of the successful episodes that measured one (NaN if none)."""
        return self._hold_sum / self._holds if self._holds else math.nan


__all__ = ["ArrivalStats", "EpisodeTally"]
