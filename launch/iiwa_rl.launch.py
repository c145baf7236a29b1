"""Launch the iiwa_rl stack with a full ROS 2 install: ``ros2 launch iiwa_rl iiwa_rl.launch.py``.

Starts sim_node, curriculum_node and policy_node with their config/*.yaml and the
loopback-only Fast DDS profile (what ``iiwa-rl up`` does without ``ros2 launch``). With
policy:=sac the sim node gets the physics the model was trained with (the training config
beside the model: speed cap, damping, home pose, gravity compensation), as ``iiwa-rl up``.

With ``robot_state_publisher`` installed it starts one on the sim's ``/joint_states`` with the
simulator's URDF, so RViz's RobotModel display and TF show the arm; without it the sim
node's ``/visualization_marker_array`` draws the arm anyway (no TF needed). ``rviz:=true``
also opens RViz with ``config/iiwa_rl.rviz``.

Arguments:
    model:=PATH     SB3 SAC .zip for the policy node (default: the bundled deploy model)
    policy:=sac     sac | scripted (the IK + computed-torque stand-in)
    stage:=3        curriculum stage of the goals
    seed:=0         goal and domain-randomization seed
    rviz:=false     true: open RViz with config/iiwa_rl.rviz (needs rviz2)
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from iiwa_rl_policy.policy_params import BUNDLED_MODEL
from iiwa_rl_sim.paths import bundled_model
from iiwa_rl_sim.robot_model import robot_description


def _installed(package: str) -> bool:
    try:
        get_package_share_directory(package)
    except Exception:  # PackageNotFoundError (ament_index_python), whatever its module
        return False
    return True


def _sim_node(context, config):
    """sim_node with config/sim.yaml, overridden by the model's training physics."""
    physics = {}
    model = LaunchConfiguration("model").perform(context) or str(bundled_model() or "")
    if LaunchConfiguration("policy").perform(context) == "sac" and os.path.isfile(model):
        from iiwa_rl_policy.model_config import model_sim_params

        physics, _ = model_sim_params(model)
    seed = int(LaunchConfiguration("seed").perform(context))
    return [Node(package="iiwa_rl_sim", executable="sim_node", name="sim", output="screen",
                 parameters=[os.path.join(config, "sim.yaml"), {**physics, "seed": seed}])]


def _viewers(context, config):
    """robot_state_publisher (TF from /joint_states) where it is installed; RViz on request."""
    nodes = []
    if _installed("robot_state_publisher"):
        nodes.append(Node(package="robot_state_publisher", executable="robot_state_publisher",
                          name="robot_state_publisher", output="screen",
                          parameters=[{"robot_description": robot_description()}]))
    if _installed("tf2_ros"):  # the markers' frame_id "world" is the URDF's base: one identity transform
        nodes.append(Node(package="tf2_ros", executable="static_transform_publisher", name="world_to_base",
                          arguments=["--frame-id", "world", "--child-frame-id", "lbr_iiwa_link_0"]))
    if LaunchConfiguration("rviz").perform(context).lower() in ("true", "1") and _installed("rviz2"):
        nodes.append(Node(package="rviz2", executable="rviz2", name="rviz2",
                          arguments=["-d", os.path.join(config, "iiwa_rl.rviz")]))
    return nodes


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
        DeclareLaunchArgument("rviz", default_value="false", description="true: open RViz with config/iiwa_rl.rviz"),
        # DDS stays on this host (see iiwa_rl_sim/ros/dds.py for why not LOCALHOST)
        SetEnvironmentVariable("FASTRTPS_DEFAULT_PROFILES_FILE", os.path.join(config, "fastdds_loopback.xml")),
        SetEnvironmentVariable("FASTDDS_DEFAULT_PROFILES_FILE", os.path.join(config, "fastdds_loopback.xml")),
        SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", "SYSTEM_DEFAULT"),
        SetEnvironmentVariable("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"),
        OpaqueFunction(function=_sim_node, args=[config]),
        OpaqueFunction(function=_viewers, args=[config]),
        Node(package="iiwa_rl_curriculum", executable="curriculum_node", name="curriculum", output="screen",
             parameters=[os.path.join(config, "curriculum.yaml"), {"stage": stage, "seed": seed}]),
        Node(package="iiwa_rl_policy", executable="policy_node", name="policy", output="screen",
             parameters=[os.path.join(config, "policy.yaml"), {"model": model, "policy": policy}]),
    ])
