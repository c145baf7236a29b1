"""One fixed 300-step random-torque run of the simulator under the deploy limits (R820 joint
caps and torques, gravity compensation, EE speed limit 0.45 m/s): prints the final joint
angles, the EE-limit and joint-cap clamp counts. Run it at two revisions to compare their
motion: ``PYTHONPATH=CHECKOUT python scripts/ee_limit_trace.py`` (06fd00a against 4ce929a:
the same angles to 1e-8 rad, the same counts, 970 and 4212)."""
import numpy as np

from iiwa_rl_sim.config import IIWA14_R820_TORQUE_LIMITS as T, IIWA14_R820_VELOCITY_LIMITS as V, SimConfig
from iiwa_rl_sim.simulator import IiwaSimulator

cfg = SimConfig(randomize=False, gravity_compensation=True, max_torque=320.0, joint_velocity_limits=V,
                joint_torque_limits=T, ee_speed_limit=0.45)
actions = np.random.default_rng(0).uniform(-1, 1, (300, 7)) * np.array(T)
with IiwaSimulator(cfg) as sim:
    for a in actions:
        sim.step(a)
    print("q", np.array2string(sim.joint_state()[0], precision=10), "ee clamps", sim.ee_speed_clamps,
          "joint clamps", sim.speed_clamps)
