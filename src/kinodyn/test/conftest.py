# SPDX-License-Identifier: Apache-2.0
"""
Test-wide set-up: DDS isolation and in-process ROS fixtures.

Every run gets its own random ROS_DOMAIN_ID and discovery stays on this host, so two runs on
one machine (or a user's robot on the same network) never see each other's traffic.
"""
import os
import random

_worker = os.environ.get('PYTEST_XDIST_WORKER')     # 'gw0', 'gw1', ... under pytest -n
if _worker:
    # the workers of one run share its id: a random domain for the run, the next ones for the
    # other workers, so that no two workers share one
    _run = int(os.environ['PYTEST_XDIST_TESTRUNUID'], 16)
    os.environ['ROS_DOMAIN_ID'] = str(1 + (_run + int(_worker[2:])) % 101)
else:
    os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 101))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import pytest  # noqa: E402
import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402


@pytest.fixture
def ros_context():
    """Yield a fresh, initialised rclpy context, shut down after the test."""
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)


@pytest.fixture
def executor(ros_context):
    """Yield a single-threaded executor on ``ros_context``; its nodes are destroyed afterwards."""
    executor = SingleThreadedExecutor(context=ros_context)
    yield executor
    for node in executor.get_nodes():
        executor.remove_node(node)
        node.destroy_node()
    executor.shutdown()
