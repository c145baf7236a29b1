<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>iiwa_rl</name>
  <version>0.1.0</version>
  <description>
    ROS 2 control and training stack for a simulated 7-DOF KUKA LBR iiwa that learns to
    reach targets under sparse rewards (Curriculum-SAC-HER). Installs the Python packages
    iiwa_rl_sim, iiwa_rl_policy and iiwa_rl_curriculum and their ros2 run executables.
  </description>
  <maintainer email="dev@iiwa-rl.local">iiwa_rl developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
