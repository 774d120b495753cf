# SPDX-License-Identifier: Apache-2.0
cmake_minimum_required(VERSION 3.8)
project(kinodyn_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/DynamicsTerms.msg"
  "srv/SolveIK.srv"
  "srv/SolveIKBatch.srv"
  "srv/ComputeFK.srv"
  "srv/ComputeDynamics.srv"
  "srv/ComputeTrajectoryEfforts.srv"
  "srv/SolvePoseIK.srv"
  "srv/SolvePoseIKBatch.srv"
  "srv/ComputePoseFK.srv"
  DEPENDENCIES geometry_msgs sensor_msgs std_msgs trajectory_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
