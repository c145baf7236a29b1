"""iiwa_rl_sim: the PyBullet KUKA iiwa simulator core, the reach task and its env.

Importing this package registers ``IiwaReach-v0`` with Gymnasium. Nothing here imports
rclpy; the ROS node lives in :mod:`iiwa_rl_sim.sim_node`.
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

ENV_ID = "IiwaReach-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="iiwa_rl_sim.env:IiwaReachEnv")
