# SPDX-License-Identifier: Apache-2.0
"""
kinodyn: closed-form kinematics and dynamics of two planar arms, as ROS 2 nodes.

``rrp`` and ``ppr`` are the pure-Python math cores (no ROS imports); the ``*_node`` modules are
thin ROS 2 shells around them.
"""
