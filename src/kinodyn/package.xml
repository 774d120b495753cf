<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>kinodyn</name>
  <version>0.2.0</version>
  <description>Kinematics and dynamics as ROS 2 nodes: a closed-form inverse-kinematics service for a planar RRP arm, a Lagrangian dynamics node for a planar PPR arm, and inverse dynamics of any fixed-base arm from its URDF (Pinocchio).</description>
  <maintainer email="dev@kinodyn.example.com">kinodyn developers</maintainer>
  <license>Apache-2.0</license>

  <!-- core/_chain.c, urdf_ik's compiled per-pose work: Python's C API -->
  <build_depend>python3-dev</build_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>kinodyn_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- urdf_dynamics: rigid-body dynamics from a URDF (PyPI: pin) -->
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
