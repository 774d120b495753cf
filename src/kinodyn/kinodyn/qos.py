# SPDX-License-Identifier: Apache-2.0
"""The QoS profiles of kinodyn's topics, written once for the nodes, the CLI and the tests."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Joint states in, efforts, terms and commands out: reliable, keep last 10, volatile (the ROS
# default profile, what joint_state_broadcaster publishes with).
TOPIC_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
