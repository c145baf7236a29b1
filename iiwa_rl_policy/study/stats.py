"""Statistics of a study: the paper's tests and intervals, and rliable's IQM.

* sample standard deviation across seeds (``ddof=1``), as the paper's "± std";
* percentile bootstrap 95 % CIs of a mean (convergence steps) and of the relative
  sample-complexity reduction ``(1 − mean_a / mean_b) · 100`` (groups resampled
  independently);
* the paper's "variance compression" ``(1 − std_a / std_b) · 100`` — a ratio of standard
  deviations, not variances: the paper's 67 % is 1 − 11.0 / 33.6;
* one-tailed Mann–Whitney U (``scipy.stats.mannwhitneyu``, ``alternative="greater"``);
* the interquartile mean (IQM: the mean of the middle 50 %, ``trim_mean(x, 0.25)``) with a
  stratified-bootstrap percentile CI, as rliable (Agarwal et al. 2021) computes them,
  written here with numpy.

Every resampling takes a ``numpy.random.Generator``; :func:`rng_for` makes one per
statistic from a seed and names, so adding a group never changes another's interval.
Pure: numpy and scipy only.
"""

from __future__ import annotations

import zlib
from typing import Callable, Sequence

import numpy as np

#: Resamples of every bootstrap unless told otherwise (rliable's default is 50,000 too).
DEFAULT_RESAMPLES = 50_000


def rng_for(seed: int, *names: str) -> np.random.Generator:
    """A generator from ``seed`` and stable names (CRC-32 of each; Python's hash() is salted)."""
    return np.random.default_rng([int(seed)] + [zlib.crc32(n.encode()) for n in names])


def sample_std(values: Sequence[float]) -> float | None:
    """Standard deviation with ``ddof=1``; None for fewer than two values."""
    x = np.asarray(values, dtype=np.float64)
    return float(np.std(x, ddof=1)) if x.size >= 2 else None


def mean_std(values: Sequence[float]) -> dict:
    """``{"mean", "std", "n"}`` of ``values``: the mean (None if empty) and the sample std (:func:`sample_std`)."""
    return {"mean": float(np.mean(values)) if values else None, "std": sample_std(values), "n": len(values)}


def percentile_ci(samples: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """The ``(1 − level)/2`` and ``(1 + level)/2`` percentiles of bootstrap replicates."""
    lo, hi = np.percentile(samples, [50 * (1 - level), 50 * (1 + level)])
    return float(lo), float(hi)


def _resample(x: np.ndarray, resamples: int, rng: np.random.Generator) -> np.ndarray:
    """(resamples, n) draws with replacement from the 1-d array ``x``."""
    return x[rng.integers(0, x.size, size=(resamples, x.size))]


def bootstrap_mean_ci(values: Sequence[float], rng: np.random.Generator, resamples: int = DEFAULT_RESAMPLES,
                      level: float = 0.95) -> tuple[float, float] | None:
    """Percentile bootstrap CI of the mean of ``values``; None if there are none."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return None
    return percentile_ci(_resample(x, resamples, rng).mean(axis=1), level)


def relative_reduction(a: Sequence[float], b: Sequence[float], rng: np.random.Generator,
                       resamples: int = DEFAULT_RESAMPLES, level: float = 0.95) -> dict | None:
    """How much smaller mean(a) is than mean(b), in % of mean(b): ``(1 − ā/b̄)·100``.

    The paper's "sample-complexity reduction" with a and b the convergence steps of the
    seeds that converged. The CI resamples a and b independently. None if either is empty.
    """
    xa, xb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if xa.size == 0 or xb.size == 0:
        return None
    point = (1.0 - xa.mean() / xb.mean()) * 100.0
    reps = (1.0 - _resample(xa, resamples, rng).mean(axis=1) / _resample(xb, resamples, rng).mean(axis=1)) * 100.0
    return {"point": float(point), "ci95": list(percentile_ci(reps, level))}


def variance_compression(std_a: float | None, std_b: float | None) -> float | None:
    """The paper's variance compression of a relative to b, %: ``(1 − std_a/std_b)·100``
    (None when a std is missing or ``std_b`` is 0)."""
    if std_a is None or std_b is None or std_b == 0:
        return None
    return float((1.0 - std_a / std_b) * 100.0)


def iqm(values: Sequence[float] | np.ndarray, axis: int | None = None) -> float | np.ndarray:
    """Interquartile mean: sort, drop ``floor(0.25 n)`` values at each end, average the rest
    (``scipy.stats.trim_mean(x, 0.25)``, rliable's IQM). ``axis=None`` flattens."""
    x = np.asarray(values, dtype=np.float64)
    if axis is None:
        x, axis = x.ravel(), 0
    x = np.sort(np.moveaxis(x, axis, -1), axis=-1)
    n = x.shape[-1]
    if n == 0:
        raise ValueError("iqm of no values")
    k = int(0.25 * n)
    out = x[..., k : n - k].mean(axis=-1)
    return float(out) if np.ndim(out) == 0 else out


def stratified_bootstrap_ci(scores: np.ndarray, statistic: Callable[[np.ndarray], np.ndarray],
                            rng: np.random.Generator, resamples: int = DEFAULT_RESAMPLES,
                            level: float = 0.95) -> tuple[float, float]:
    """Percentile CI of ``statistic`` under rliable's stratified bootstrap.

    Args:
        scores: (runs, tasks): one score per run and task. The runs of each task (column)
            are resampled with replacement independently of the other tasks.
        statistic: maps (resamples, runs, tasks) replicates to (resamples,) values.
    """
    s = np.asarray(scores, dtype=np.float64)
    if s.ndim != 2 or s.shape[0] == 0:
        raise ValueError(f"scores must be (runs, tasks) with runs >= 1, got shape {s.shape}")
    runs, tasks = s.shape
    idx = rng.integers(0, runs, size=(resamples, runs, tasks))
    reps = np.take_along_axis(np.broadcast_to(s, (resamples, runs, tasks)), idx, axis=1)
    return percentile_ci(np.asarray(statistic(reps)), level)


def iqm_with_ci(values: Sequence[float], rng: np.random.Generator, resamples: int = DEFAULT_RESAMPLES,
                level: float = 0.95) -> dict | None:
    """IQM of one task's per-run scores and its stratified-bootstrap CI (one task: the
    strata are that task, so runs are resampled with replacement). None if no values."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return None
    ci = stratified_bootstrap_ci(x[:, None], lambda r: iqm(r.reshape(r.shape[0], -1), axis=1), rng, resamples, level)
    return {"iqm": iqm(x), "ci95": list(ci)}


def mann_whitney_greater(a: Sequence[float], b: Sequence[float]) -> dict | None:
    """One-tailed Mann–Whitney U test, H1: values of a tend to exceed those of b.

    ``scipy.stats.mannwhitneyu(a, b, alternative="greater")`` with scipy's automatic
    method, which is named in the result: exact when a sample has ≤ 8 values and no value
    ties, else the normal approximation (tie-corrected, with continuity correction).
    None if either sample is empty. ``all_tied``: every value of both samples is the same
    (e.g. 100 % on every seed of both groups): no test can order them, and scipy's
    normal approximation then returns p = 1.
    """
    from scipy.stats import mannwhitneyu

    xa, xb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if xa.size == 0 or xb.size == 0:
        return None
    res = mannwhitneyu(xa, xb, alternative="greater")
    distinct = np.unique(np.concatenate([xa, xb])).size
    ties = distinct < xa.size + xb.size
    exact = (xa.size <= 8 or xb.size <= 8) and not ties
    return {
        "U": float(res.statistic),
        "p": float(res.pvalue),
        "n1": int(xa.size),
        "n2": int(xb.size),
        "alternative": "greater",
        "method": "exact" if exact else "asymptotic (normal approximation, tie-corrected, continuity-corrected)",
        "ties": bool(ties),
        "all_tied": bool(distinct == 1),
    }


__all__ = [
    "DEFAULT_RESAMPLES",
    "bootstrap_mean_ci",
    "iqm",
    "iqm_with_ci",
    "mann_whitney_greater",
    "mean_std",
    "percentile_ci",
    "relative_reduction",
    "rng_for",
    "sample_std",
    "stratified_bootstrap_ci",
    "variance_compression",
]
