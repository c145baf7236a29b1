"""Streaming statistics of `iiwa-rl up`: same figures as from the full lists, fixed memory."""

import math
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from iiwa_rl_policy.cli.run_stats import ArrivalStats, EpisodeTally


def test_arrival_stats_match_the_figures_of_the_whole_list():
    rng = np.random.default_rng(0)
    t = 100.0 + np.cumsum(rng.uniform(0.003, 0.0053, 20_000))  # ~240 Hz with jitter
    t = np.concatenate([[99.0, 99.5], t, [t[-1] + 0.25]])  # start-up arrivals, then one long gap
    stats = ArrivalStats(warmup=1.0)
    for x in t:
        stats.add(float(x))
    kept = t[t >= t[0] + 1.0]
    assert stats.count == kept.size
    assert stats.rate == pytest.approx((kept.size - 1) / (kept[-1] - kept[0]), rel=1e-12)
    p50, p99 = np.percentile(np.diff(kept) * 1e3, [50, 99])
    got = stats.percentiles((50, 99))
    assert got[0] == pytest.approx(p50, abs=0.011) and got[1] == pytest.approx(p99, abs=0.011)  # 10 µs bins
    assert stats.percentiles((100,))[0] == pytest.approx(250.0)  # beyond the histogram: the real max
    assert sys.getsizeof(stats._hist) < 100_000  # fixed, whatever the run's length


def test_arrival_stats_without_data():
    stats = ArrivalStats()
    assert math.isnan(stats.rate) and all(math.isnan(v) for v in stats.percentiles())
    stats.add(1.0)
    assert math.isnan(stats.rate)


def test_a_run_shorter_than_the_warmup_gets_the_figures_of_every_arrival():
    # `iiwa-rl up --episodes 3` with a fast controller can end 0.8 s after the first sample
    t = 50.0 + np.arange(192) / 240.0  # 0.8 s at 240 Hz, all inside the 1 s warm-up
    stats = ArrivalStats(warmup=1.0)
    for x in t:
        stats.add(float(x))
    assert stats.count == 0 and stats.whole_run
    assert stats.rate == pytest.approx(240.0, rel=1e-9)
    assert stats.percentiles((50,))[0] == pytest.approx(1e3 / 240.0, abs=0.011)
    for x in t[-1] + np.arange(1, 481) / 240.0:  # 2 s more: the warm-up's figures are left out again
        stats.add(float(x))
    assert not stats.whole_run and abs(stats.count - 432) <= 1  # from 1 s after the first arrival on
    assert stats.rate == pytest.approx(240.0, rel=1e-6)


def test_episode_tally():
    r = lambda ok, d, h=math.nan: SimpleNamespace(success=ok, duration=d, hold_fraction=h)  # noqa: E731
    tally = EpisodeTally()
    assert math.isnan(tally.success_rate) and math.isnan(tally.mean_time_to_goal)
    for x in (r(True, 0.2, 0.9), r(False, math.nan), r(True, 0.4), r(True, 0.3, 0.7)):
        tally.add(x)
    assert tally.episodes == 4 and tally.successes == 3 and tally.success_rate == 0.75
    assert tally.mean_time_to_goal == pytest.approx(0.3) and tally.mean_hold_fraction == pytest.approx(0.8)
