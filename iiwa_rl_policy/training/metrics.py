"""The paper's per-run training metrics, computed from an evaluation history.

A history is the ``evaluations`` list of a run's ``evaluations.json``: one dict per
periodic evaluation with at least ``step`` (env steps) and ``success_rate`` (0..1).
Pure: numpy only (no simulator), so reports can import it without PyBullet.
"""

from __future__ import annotations

import numpy as np


def final_success(history: list[dict], last: int = 5) -> float | None:
    """Paper's final success: mean success rate of the last ``last`` evaluations."""
    if not history:
        return None
    return float(np.mean([h["success_rate"] for h in history[-last:]]))


def convergence_step(history: list[dict], threshold: float = 0.8, consecutive: int = 3) -> int | None:
    """Paper's convergence step: the step of the first evaluation that starts
    ``consecutive`` evaluations in a row with success ≥ ``threshold``; None if none."""
    rates = [h["success_rate"] for h in history]
    for i in range(len(rates) - consecutive + 1):
        if all(r >= threshold for r in rates[i : i + consecutive]):
            return int(history[i]["step"])
    return None


__all__ = ["convergence_step", "final_success"]
