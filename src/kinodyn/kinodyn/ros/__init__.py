# SPDX-License-Identifier: Apache-2.0
"""What the nodes share: parameters, QoS, diagnostics, executors, signals, rclpy."""
