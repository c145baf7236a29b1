"""Measurement: how far the per-joint effort limiter holds the R820's speed limits.

Not a test, not timed. With the R820's limits as torque (``effort_limiter``), gravity
compensation and per-link masses U[0.5, 1.5], and no safety monitor (so nothing stops the
arm), it prints the worst peak |q̇_i| / limit_i over 6 seeds of 240 policy steps for:
  * a bang-bang command at the torque limits whose sign per joint is redrawn every 0.5 s;
  * the same at 0.3 of the limits;
  * a first-order-smoothed bang-bang (10 % of the gap per step);
each with k_velocity ×1 (the default), ×2 and ×4, side by side, and a full constant command
from rest on the nominal arm (early: the first 15 steps, late: the rest).

Usage: .venv/bin/python benchmarks/limiter_stress.py
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run against this checkout

import numpy as np  # noqa: E402

from iiwa_rl_sim.config import DEFAULT_K_VELOCITY as K  # noqa: E402
from iiwa_rl_sim.config import IIWA14_R820_TORQUE_LIMITS as T  # noqa: E402
from iiwa_rl_sim.config import IIWA14_R820_VELOCITY_LIMITS, SimConfig  # noqa: E402
from iiwa_rl_sim.simulator import IiwaSimulator  # noqa: E402

V = np.array(IIWA14_R820_VELOCITY_LIMITS)
R820 = dict(max_torque=320.0, joint_velocity_limits=tuple(V), joint_torque_limits=T, gravity_compensation=True,
            effort_limiter=True)


def worst_peak(cfg: SimConfig, seed: int, amp: float, smooth: bool, steps: int = 240, period: int = 30) -> np.ndarray:
    with IiwaSimulator(cfg) as sim:
        rng = np.random.default_rng(seed)
        sim.reset(rng)
        signs = rng.choice([-1, 1], size=(steps // period + 1, 7))
        peak, a = np.zeros(7), np.zeros(7)
        for k in range(steps):
            target = signs[k // period] * np.array(T) * amp
            a = a + 0.1 * (target - a) if smooth else target
            sim.step(a)
            peak = np.maximum(peak, np.abs(sim.joint_state()[1]) / V)
        return peak


def main() -> int:
    print("worst peak |qd| / R820 limit per joint, 6 seeds, masses x0.5-1.5 per link, no monitor")
    for factor in (1, 2, 4):
        for amp, smooth in ((1.0, False), (0.3, False), (1.0, True)):
            cfg = SimConfig(**R820, mass_scale_range=(0.5, 1.5), mass_scale_per_link=True,
                            k_velocity=tuple(np.array(K) * factor))
            worst = np.max([worst_peak(cfg, s, amp, smooth) for s in range(6)], axis=0)
            print(f"  k_v x{factor}  amplitude {amp:.1f}  {'smoothed ' if smooth else 'bang-bang'}  "
                  f"{np.array2string(worst, precision=2)}  (10 rad/s = PyBullet's cap)")
    with IiwaSimulator(SimConfig(**R820, randomize=False)) as sim:
        early, late = np.zeros(7), np.zeros(7)
        for k in range(45):
            sim.step(np.array(T))
            r = np.abs(sim.joint_state()[1]) / V
            early, late = (np.maximum(early, r), late) if k < 15 else (early, np.maximum(late, r))
    print(f"full constant command from rest, nominal arm: early {np.array2string(early, precision=2)}, "
          f"late {np.array2string(late, precision=2)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
