# SPDX-License-Identifier: Apache-2.0
"""
kinodyn: exact kinematics and dynamics of robot arms, as ROS 2 nodes.

The subpackages are the roles: ``core`` the mathematics (no ROS imports: the spec arms' closed
forms, any arm from its URDF through Pinocchio and EAIK, the simulation), ``ros`` what the
nodes share (parameters, QoS, diagnostics, executors, stop signals, rclpy compatibility),
``nodes`` the nodes (thin ROS 2 shells around the cores) and ``tools`` the ``kinodyn`` command,
plots and the demo.
"""
