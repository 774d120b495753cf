# SPDX-License-Identifier: Apache-2.0
"""The installed rrp_ik_node as its own process, configured by config/rrp_ik.yaml."""
import math
import os

from geometry_msgs.msg import Pose2D
from helpers import config_arm, first_call, IK_CONFIG
from kinodyn.core import rrp
from kinodyn.ros import middleware
from kinodyn.ros.qos import SERVICE_CLIENT_QOS
from kinodyn.tools.processes import NodeProcess
from kinodyn_interfaces.srv import SolveIK
import pytest
from rclpy.node import Node

CONFIG = str(IK_CONFIG)


@pytest.mark.timeout(60)
def test_installed_node_serves_and_stops_cleanly_on_sigint(executor, ros_context, tmp_path):
    log = tmp_path / 'rrp_ik.log'
    # (Fast DDS configured by nothing else: the node applies kinodyn's profile)
    env = {k: v for k, v in os.environ.items() if k != middleware.PROFILE_VARIABLE}
    with NodeProcess(['rrp_ik_node'], params_file=CONFIG, log_path=str(log), env=env) as node:
        client_node = Node('process_test_client', context=ros_context)
        executor.add_node(client_node)
        client = client_node.create_client(SolveIK, 'solve_ik', qos_profile=SERVICE_CLIENT_QOS)
        arm = config_arm()
        for pose in [(1.1, 0.6, 0.0), (0.5, -1.0, 0.0), (0.0, 3.0, 0.0), (-2.0, 0.0, 0.0),
                     (math.nan, 0.0, 0.0)]:
            response = first_call(executor, client,
                                  SolveIK.Request(pose=Pose2D(x=pose[0], y=pose[1],
                                                              theta=pose[2])),
                                  timeout=20.0)
            expected = rrp.solve_ik(arm, *pose)
            assert response.status == expected.status, response.message
            assert [list(s.position) for s in response.solutions] == [
                pytest.approx(b) for b in expected.solutions]
        assert node.poll() is None, node.output()
        code = node.stop(timeout=15.0)
    output = log.read_text()
    assert code == 0, output
    assert 'ready' in output and 'Traceback' not in output
    assert f'Fast DDS profile {middleware.profile_path()}' in output
    assert 'XMLPARSER' not in output and 'Error' not in output     # Fast DDS read the profile


@pytest.mark.timeout(60)
def test_installed_node_refuses_invalid_parameters_and_says_why(tmp_path):
    log = tmp_path / 'rrp_ik.log'
    with NodeProcess(['rrp_ik_node'], params_file=CONFIG, ros_args=['-p', 'a1:=-1.0'],
                     log_path=str(log)) as node:
        code = node.wait(timeout=30.0)
    assert code not in (None, 0)
    assert 'a1 must be a finite length > 0 m' in log.read_text()
