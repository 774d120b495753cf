# SPDX-License-Identifier: Apache-2.0
"""The mathematics: kinematics, dynamics, descriptions, simulation (no ROS)."""
