"""Launch the iiwa_rl stack with a full ROS 2 install: ``ros2 launch iiwa_rl iiwa_rl.launch.py``.

Starts sim_node, curriculum_node and policy_node with their config/*.yaml and the
loopback-only Fast DDS profile (what ``iiwa-rl up`` does without ``ros2 launch``). With
policy:=sac the sim node gets the physics the model was trained with (the training config
beside the model: speed cap, damping, home pose, gravity compensation), as ``iiwa-rl up``.

Arguments:
    model:=PATH     SB3 SAC .zip for the policy node (default: the bundled deploy model)
    policy:=sac     sac | scripted (the IK + computed-torque stand-in)
    stage:=3        curriculum stage of the goals
    seed:=0         goal and domain-randomization seed
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from iiwa_rl_policy.policy_params import BUNDLED_MODEL


def _sim_node(context, config):
    """sim_node with config/sim.yaml, overridden by the model's training physics."""
    physics = {}
    model = LaunchConfiguration("model").perform(context)
    if LaunchConfiguration("policy").perform(context) == "sac" and os.path.isfile(model):
        from iiwa_rl_policy.model_config import model_sim_params

        physics, _ = model_sim_params(model)
    seed = int(LaunchConfiguration("seed").perform(context))
    return [Node(package="iiwa_rl_sim", executable="sim_node", name="sim", output="screen",
                 parameters=[os.path.join(config, "sim.yaml"), {**physics, "seed": seed}])]


def generate_launch_description():
    config = os.path.join(get_package_share_directory("iiwa_rl"), "config")
    model = LaunchConfiguration("model")
    policy = LaunchConfiguration("policy")
    stage = LaunchConfiguration("stage")
    seed = LaunchConfiguration("seed")
    return LaunchDescription([
        DeclareLaunchArgument("model", default_value="",
                              description=f"SB3 SAC .zip for the policy node (empty: the bundled {BUNDLED_MODEL})"),
        DeclareLaunchArgument("policy", default_value="sac", description="sac | scripted"),
        DeclareLaunchArgument("stage", default_value="3", description="curriculum stage of the goals"),
        DeclareLaunchArgument("seed", default_value="0", description="goal and randomization seed"),
        # DDS stays on this host (see iiwa_rl_sim/ros/dds.py for why not LOCALHOST)
        SetEnvironmentVariable("FASTRTPS_DEFAULT_PROFILES_FILE", os.path.join(config, "fastdds_loopback.xml")),
        SetEnvironmentVariable("FASTDDS_DEFAULT_PROFILES_FILE", os.path.join(config, "fastdds_loopback.xml")),
        SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", "SYSTEM_DEFAULT"),
        SetEnvironmentVariable("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"),
        OpaqueFunction(function=_sim_node, args=[config]),
        Node(package="iiwa_rl_curriculum", executable="curriculum_node", name="curriculum", output="screen",
             parameters=[os.path.join(config, "curriculum.yaml"), {"stage": stage, "seed": seed}]),
        Node(package="iiwa_rl_policy", executable="policy_node", name="policy", output="screen",
             parameters=[os.path.join(config, "policy.yaml"), {"model": model, "policy": policy}]),
    ])
