# SPDX-License-Identifier: Apache-2.0
"""
The rrp_ik node through real ROS 2 service calls.

Server and client nodes in one process, on one executor.
"""
import math

from geometry_msgs.msg import Pose2D
from helpers import call, set_parameters
from kinodyn.core import rrp
from kinodyn.nodes.rrp_ik_node import RRPIKNode
from kinodyn.ros.parameters import InvalidParameters
from kinodyn.ros.qos import SERVICE_CLIENT_QOS
from kinodyn_interfaces.srv import ComputeFK, SolveIK
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

PI = math.pi


@pytest.fixture
def ik(executor, ros_context):
    """(server node, client node, solve_ik client, compute_fk client), all on ``executor``."""
    server = RRPIKNode(context=ros_context)
    client = Node('ik_test_client', context=ros_context)
    executor.add_node(server)
    executor.add_node(client)
    return (server, client, client.create_client(SolveIK, 'solve_ik',
                                                 qos_profile=SERVICE_CLIENT_QOS),
            client.create_client(ComputeFK, 'compute_fk', qos_profile=SERVICE_CLIENT_QOS))


def solve(executor, client, x, y, theta):
    return call(executor, client, SolveIK.Request(pose=Pose2D(x=x, y=y, theta=theta)))


def fk_request(names, positions, **fields):
    return ComputeFK.Request(joint_state=JointState(name=names, position=positions, **fields))


def test_two_branches_round_trip_through_compute_fk(executor, ik):
    _, _, solve_client, fk_client = ik
    response = solve(executor, solve_client, 1.1, 0.6, 0.0)      # d3 = 1.1 +- 0.8
    assert response.status == SolveIK.Response.SOLVED and response.success
    assert len(response.solutions) == 2 and not response.singular
    expected = rrp.solve_ik(rrp.RRPArm(1.0, d3_limits=(0.0, 2.0)), 1.1, 0.6, 0.0)
    assert [s.position[2] for s in response.solutions] == pytest.approx([1.9, 0.3])
    assert response.discriminant == pytest.approx(expected.discriminant)
    for solution, branch in zip(response.solutions, expected.solutions):
        assert list(solution.name) == ['theta1', 'theta2', 'd3']
        assert list(solution.position) == pytest.approx(branch)
        pose = call(executor, fk_client, ComputeFK.Request(joint_state=solution))
        assert pose.success
        assert (pose.pose.x, pose.pose.y, pose.pose.theta) == pytest.approx((1.1, 0.6, 0.0),
                                                                            abs=1e-12)


def test_boundary_pose_has_one_singular_branch(executor, ik):
    _, _, solve_client, _ = ik
    response = solve(executor, solve_client, 0.5, -1.0, 0.0)     # h = a1 = 1
    assert response.status == SolveIK.Response.SOLVED and response.singular
    assert len(response.solutions) == 1
    assert list(response.solutions[0].position) == pytest.approx([-PI / 2, PI, 0.5])
    assert 'boundary' in response.message


def test_unreachable_says_why(executor, ik):
    _, _, solve_client, _ = ik
    response = solve(executor, solve_client, 0.0, 3.0, 0.0)
    assert response.status == SolveIK.Response.UNREACHABLE and not response.success
    assert response.solutions == [] and response.discriminant < 0
    assert 'unreachable' in response.message


def test_out_of_limits_names_the_joint(executor, ik):
    _, _, solve_client, _ = ik
    response = solve(executor, solve_client, -2.0, 0.0, 0.0)     # d3 = -1 and -3
    assert response.status == SolveIK.Response.OUT_OF_LIMITS and not response.success
    assert response.solutions == [] and response.discriminant > 0
    assert response.message.count('d3 = ') == 2 and 'lower limit 0 m' in response.message


@pytest.mark.parametrize('pose', [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0),
                                  (0.0, 0.0, -math.inf)])
def test_invalid_input_then_keeps_serving(executor, ik, pose):
    _, _, solve_client, _ = ik
    response = solve(executor, solve_client, *pose)
    assert response.status == SolveIK.Response.INVALID_INPUT and not response.success
    assert math.isnan(response.discriminant) and 'finite' in response.message
    assert solve(executor, solve_client, 1.0, 1.0, 0.3).success


def test_compute_fk_by_name_in_any_order(executor, ik):
    _, _, _, fk_client = ik
    request = fk_request(['gripper', 'd3', 'theta1', 'theta2'], [9.0, 0.5, 0.2, 3.0])
    response = call(executor, fk_client, request)
    x, y, phi = rrp.forward_kinematics(rrp.RRPArm(1.0), 0.2, 3.0, 0.5)
    assert response.success
    assert (response.pose.x, response.pose.y, response.pose.theta) == pytest.approx((x, y, phi))
    assert -PI < response.pose.theta <= PI


@pytest.mark.parametrize('names, positions, reason', [
    (['theta1', 'theta2'], [0.0, 0.0], "'d3' is missing"),
    (['theta1', 'theta2', 'd3'], [0.0, math.nan, 1.0], 'not finite'),
    (['theta1', 'theta2', 'd3'], [0.0, 1.0], 'position has 2 value'),
    (['theta1', 'theta2', 'd3'], [], 'position is empty'),
    (['theta1', 'theta1', 'theta2', 'd3'], [0.0, 0.0, 0.0, 0.0], 'listed 2 times'),
])
def test_compute_fk_refuses_bad_joint_states(executor, ik, names, positions, reason):
    _, _, _, fk_client = ik
    response = call(executor, fk_client, fk_request(names, positions))
    assert not response.success and reason in response.message


def test_parameters_are_declared_with_descriptions(ik):
    server = ik[0]
    for name in ('a1', 'joint_names', 'theta1_limits', 'theta2_limits', 'd3_limits',
                 'singularity_tolerance'):
        descriptor = server.describe_parameter(name)
        assert descriptor.description, name


def test_parameter_change_at_run_time_is_used(executor, ik):
    server, client, solve_client, _ = ik
    results = set_parameters(executor, 'rrp_ik', client,
                             {'a1': 2.0, 'd3_limits': [-5.0, 5.0],
                              'joint_names': ['shoulder', 'elbow', 'slide']})
    assert all(r.successful for r in results)
    response = solve(executor, solve_client, 0.0, 3.0, 0.0)      # |h| = 3 > 2: unreachable
    assert response.status == SolveIK.Response.UNREACHABLE
    response = solve(executor, solve_client, 1.0, 1.0, 0.3)
    expected = rrp.solve_ik(rrp.RRPArm(2.0, d3_limits=(-5.0, 5.0)), 1.0, 1.0, 0.3)
    assert [list(s.position) for s in response.solutions] == [
        pytest.approx(b) for b in expected.solutions]
    assert list(response.solutions[0].name) == ['shoulder', 'elbow', 'slide']


@pytest.mark.parametrize('changes, reason', [
    ({'a1': 0.0}, 'a1'), ({'a1': -1.0}, 'a1'), ({'a1': math.nan}, 'a1'),
    ({'d3_limits': [1.0, 0.0]}, 'd3_limits'), ({'theta1_limits': [0.0, math.inf]}, 'finite'),
    ({'theta2_limits': [0.0]}, 'theta2_limits'), ({'joint_names': ['a', 'b']}, 'joint_names'),
    ({'singularity_tolerance': -1.0}, 'singularity_tolerance'),
])
def test_invalid_parameter_change_is_refused_and_old_values_stay(executor, ik, changes, reason):
    server, client, solve_client, _ = ik
    name = next(iter(changes))
    old_value = list(server.get_parameter(name).value) if name != 'a1' and name != \
        'singularity_tolerance' else server.get_parameter(name).value
    before = solve(executor, solve_client, 1.0, 1.0, 0.3)
    (result,) = set_parameters(executor, 'rrp_ik', client, changes)
    assert not result.successful and reason in result.reason
    value = server.get_parameter(name).value
    assert (value if isinstance(value, float) else list(value)) == old_value
    after = solve(executor, solve_client, 1.0, 1.0, 0.3)
    assert [list(s.position) for s in after.solutions] == [list(s.position)
                                                           for s in before.solutions]


def test_wrong_parameter_type_is_refused(executor, ik):
    _, client, _, _ = ik
    (result,) = set_parameters(executor, 'rrp_ik', client, {'a1': 'long'})
    assert not result.successful


@pytest.mark.parametrize('overrides, reason', [
    ([Parameter('a1', value=-1.0)], 'a1'),
    ([Parameter('d3_limits', value=[2.0, 1.0])], 'd3_limits'),
    ([Parameter('joint_names', value=['x'])], 'joint_names'),
    ([Parameter('a1', value=1)], 'a1'),              # an integer where a double is declared
])
def test_invalid_start_up_parameters_are_refused(ros_context, overrides, reason):
    with pytest.raises(InvalidParameters, match=reason):
        RRPIKNode(context=ros_context, parameter_overrides=overrides)
