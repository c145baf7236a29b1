"""The paper's own numbers, for the report to stand ours beside: Table 3 (final success,
convergence, return per algorithm), the §3.3 comparisons (p-values, variance compression,
sample-complexity reduction) and Fig. 6 (first-touch success per robustness condition),
with the matching of a robustness condition's name to the paper's.

Pure: data and the standard library.
"""

from __future__ import annotations

import re
from typing import Any

#: Table 3 and §3.3 of the paper, by algorithm (the paper's own settings: our ``paper``
#: profile follows them, ``default`` departs from them where docs/FIDELITY.md measured a reason).
PAPER_TABLE3: dict[str, dict[str, Any]] = {
    "curriculum-sac-her": {
        "row": "Ours (Curriculum-SAC-HER)",
        "final_success_pct": {"mean": 84.8, "std": 11.0},
        "convergence": "≈ 205,000 (4 of 5 seeds)",
        "convergence_step": 205_000, "converged": 4, "of": 5, "convergence_ci95": [160_000, 252_500],
        "average_return": {"mean": -20.3, "std": 6.5},
        "note": "seed 405 reaches 80 % only at the last checkpoint (not converged by the 3-checkpoint rule)",
    },
    "sac-her": {
        "row": "Ablation (Standard SAC + HER)",
        "final_success_pct": {"mean": 70.3, "std": 33.6},
        "convergence": "≈ 260,000",
        "convergence_step": 260_000, "converged": None, "of": 5, "convergence_ci95": None,
        "average_return": {"mean": -25.4, "std": 14.2},
        "per_seed_final_pct": {"201": 58.7, "203": 9.3},
        "note": "seeds 202, 204, 205 above 90 %; 203 stagnates (9.3 %), 201 collapses at 230k (58.7 %)",
    },
    "ddpg": {
        "row": "Baseline (standard DDPG)",
        "final_success_pct": {"mean": 22.3, "std": 17.1},
        "convergence": "> 300,000 (0 of 5 seeds)",
        "convergence_step": None, "converged": 0, "of": 5, "convergence_ci95": None,
        "average_return": {"mean": -42.2, "std": 3.8},
        "note": "no seed reaches the 80 % criterion",
    },
}
PAPER_NO_ROW = {
    "ddpg-her": "no such group in the paper (an added ablation: DDPG + HER)",
}

#: The paper's comparisons (§3.3, conclusions), by (algo a, algo b).
PAPER_STATS: dict[tuple[str, str], dict[str, Any]] = {
    ("curriculum-sac-her", "sac-her"): {
        "p": 0.028, "variance_compression_pct": 67.0,
        "sample_complexity_reduction_pct": {"point": 21.2, "ci95": [2.9, 38.5]},
    },
    ("curriculum-sac-her", "ddpg"): {"p": 0.008},
}

#: Fig. 6: first-touch success of the best models, % (mean ± std over 5 seeds × 100 episodes).
PAPER_FIG6: dict[str, dict[str, float]] = {
    "nominal": {"mean": 94.0, "std": 9.5},
    "high friction": {"mean": 92.2, "std": 9.8},
    "low friction": {"mean": 94.0, "std": 7.2},
    "mass ×1.5": {"mean": 71.8, "std": 19.4},
    "mass ×0.5": {"mean": 33.8, "std": 32.5},
    "mass ×1.5 + friction ×2.0": {"mean": 75.4, "std": 17.5},
}
#: §3.4.3: "past ×1.5 mass, success plateaus near 13 %".
PAPER_MASS_PLATEAU_PCT = 13.0

#: normalized condition names (see :func:`condition_key`) -> the key of PAPER_FIG6
_FIG6_ALIASES = {
    "nominal": "nominal",
    "highfriction": "high friction", "frictionhigh": "high friction", "friction2": "high friction",
    "lowfriction": "low friction", "frictionlow": "low friction", "friction0.5": "low friction",
    "mass1.5": "mass ×1.5", "mass0.5": "mass ×0.5",
    "mass1.5friction2": "mass ×1.5 + friction ×2.0", "friction2mass1.5": "mass ×1.5 + friction ×2.0",
}


def condition_key(name: str) -> str:
    """A robustness condition's name reduced for matching the paper's: lower case, only
    letters, digits and '.', no 'x'/'×' before a number, no trailing '.0'
    ("mass_x1.5_friction_x2.0" and "Mass ×1.5 + friction ×2" -> "mass1.5friction2")."""
    s = name.lower().replace("×", "x")
    s = re.sub(r"[^a-z0-9.]", "", s)
    s = re.sub(r"x(?=\d)", "", s)
    return re.sub(r"(\d)\.0+(?!\d)", r"\1", s)


def paper_fig6(name: str) -> tuple[str, dict[str, float]] | None:
    """(paper's condition name, {mean, std} %) for a condition of Fig. 6, else None."""
    key = _FIG6_ALIASES.get(condition_key(name))
    return (key, PAPER_FIG6[key]) if key else None


__all__ = ["PAPER_FIG6", "PAPER_MASS_PLATEAU_PCT", "PAPER_NO_ROW", "PAPER_STATS", "PAPER_TABLE3", "condition_key",
           "paper_fig6"]
