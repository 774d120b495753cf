# SPDX-License-Identifier: Apache-2.0
"""
The rrp_ik node's seed and its solve_ik_batch service, through real ROS 2 service calls.

Every per-pose answer of solve_ik_batch is what solve_ik answers for that pose with the same
seed: checked against the core on 10^5 poses and against the solve_ik service itself.
"""
import array
import math
import time

from geometry_msgs.msg import Pose2D
from helpers import call, spin_until
from kinodyn.core import rrp, rrp_batch
from kinodyn.nodes.rrp_ik_node import make_executor, RRPIKNode, set_bools
from kinodyn.ros.qos import SERVICE_CLIENT_QOS
from kinodyn_interfaces.srv import SolveIK, SolveIKBatch
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

PI = math.pi
ARM = rrp.RRPArm(1.0)
NAMES = ['theta1', 'theta2', 'd3']
rng = np.random.default_rng(20270102)


@pytest.fixture
def ik(executor, ros_context):
    """(solve_ik client, solve_ik_batch client), the node and the client on ``executor``."""
    server = RRPIKNode(context=ros_context)
    client = Node('ik_batch_test_client', context=ros_context)
    executor.add_node(server)
    executor.add_node(client)
    return (client.create_client(SolveIK, 'solve_ik', qos_profile=SERVICE_CLIENT_QOS),
            client.create_client(SolveIKBatch, 'solve_ik_batch', qos_profile=SERVICE_CLIENT_QOS))


@pytest.fixture
def on_node_executor(ros_context):
    """(executor, client node): rrp_ik and a client on the node's own executor (make_executor)."""
    server = RRPIKNode(context=ros_context)
    client = Node('ik_batch_test_client', context=ros_context)
    executor = make_executor(server)
    for node in (server, client):
        executor.add_node(node)
    yield executor, client
    executor.shutdown()             # after the callback the worker runs, if any
    for node in (server, client):
        node.destroy_node()


def seed_state(values, names=NAMES):
    return JointState(name=list(names), position=[float(v) for v in values])


def solve(executor, client, pose, seed=None):
    request = SolveIK.Request(pose=Pose2D(x=pose[0], y=pose[1], theta=pose[2]))
    if seed is not None:
        request.seed = seed
    return call(executor, client, request)


def batch_request(poses, seed=None, follow_path=False):
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    request = SolveIKBatch.Request(follow_path=follow_path)
    for field, column in zip(('x', 'y', 'theta'), poses.T):
        setattr(request, field, array.array('d', column.tobytes()))
    if seed is not None:
        request.seed = seed
    return request


def per_pose(response):
    """Split a batch answer into (status, [solutions], discriminant, singular) per pose."""
    positions = np.frombuffer(response.positions, float).reshape(-1, 3)
    out, row = [], 0
    for status, count, disc, singular in zip(response.status, response.solution_count,
                                             response.discriminant, response.singular):
        out.append((status, [tuple(p) for p in positions[row:row + count].tolist()], disc,
                    singular))
        row += count
    assert row == len(positions)
    return out


def assert_answers_equal(answers, expected):
    """Per pose: status and count identical, values to 1e-9, Delta to 1e-12 relative."""
    assert len(answers) == len(expected)
    for i, ((status, solutions, disc, singular), result) in enumerate(zip(answers, expected)):
        assert status == int(result.status), (i, result)
        assert len(solutions) == len(result.solutions), (i, result)
        assert singular == result.singular
        if math.isnan(result.discriminant):
            assert math.isnan(disc)
        else:
            assert disc == pytest.approx(result.discriminant, rel=1e-12, abs=1e-12)
        for got, want in zip(solutions, result.solutions):
            assert got == pytest.approx(want, abs=1e-9), (i, got, want)


def random_poses(n):
    half = n // 2
    joints = rng.uniform([-PI, -PI, 0.0], [PI, PI, 2.0], (half, 3))
    reachable = np.array([rrp.forward_kinematics(ARM, *q) for q in joints.tolist()])
    return np.concatenate([reachable, rng.uniform([-3, -3, -PI], [3, 3, PI], (n - half, 3))])


# --- SolveIK's seed --------------------------------------------------------------------------

def test_solve_ik_with_a_seed_orders_the_branches_by_it(executor, ik):
    solve_client, _ = ik
    plus, minus = (tuple(s.position) for s in solve(executor, solve_client, (1.1, 0.6, 0.0))
                   .solutions)
    assert plus[2] == pytest.approx(1.9)
    # names in any order, other joints ignored
    seed = JointState(name=['gripper', 'd3', 'theta2', 'theta1'],
                      position=[5.0, minus[2], minus[1], minus[0]])
    response = solve(executor, solve_client, (1.1, 0.6, 0.0), seed)
    assert response.success
    assert [tuple(s.position) for s in response.solutions] == [minus, plus]


def test_solve_ik_seed_picks_minus_pi_and_no_seed_reports_plus_pi(executor, ik):
    solve_client, _ = ik
    # boundary pose with theta1 exactly on the seam: +pi without a seed, -pi near -3
    response = solve(executor, solve_client, (-1.0, 0.0, PI / 2))
    assert response.solutions[0].position[0] == PI
    response = solve(executor, solve_client, (-1.0, 0.0, PI / 2), seed_state((-3.0, 0.0, 0.0)))
    assert response.solutions[0].position[0] == -PI


@pytest.mark.parametrize('seed, reason', [
    (JointState(name=['theta1', 'theta2'], position=[0.0, 0.0]), "'d3' is missing"),
    (JointState(name=NAMES, position=[0.0, math.nan, 0.0]), 'not finite'),
    (JointState(name=NAMES, position=[0.0, 1.0]), 'position has 2 value'),
    (JointState(name=NAMES), 'position is empty'),
    (JointState(name=['theta1', 'theta1', 'theta2', 'd3'], position=[0.0] * 4), 'listed 2'),
])
def test_solve_ik_invalid_seed_is_invalid_input(executor, ik, seed, reason):
    solve_client, batch_client = ik
    response = solve(executor, solve_client, (1.1, 0.6, 0.0), seed)
    assert response.status == SolveIK.Response.INVALID_INPUT and not response.success
    assert response.message.startswith('invalid seed') and reason in response.message
    assert response.solutions == [] and math.isnan(response.discriminant)
    # the batch refuses it as a whole
    response = call(executor, batch_client, batch_request([(1.1, 0.6, 0.0)] * 3, seed))
    assert not response.success and reason in response.message
    assert_empty(response)
    assert solve(executor, solve_client, (1.1, 0.6, 0.0)).success


def test_an_empty_seed_name_is_no_seed(executor, ik):
    solve_client, _ = ik
    response = solve(executor, solve_client, (1.1, 0.6, 0.0), JointState(position=[9.0]))
    assert response.success and response.solutions[0].position[2] == pytest.approx(1.9)


# --- SolveIKBatch ----------------------------------------------------------------------------

def assert_empty(response):
    for field in ('joint_names', 'status', 'solution_count', 'positions', 'discriminant',
                  'singular'):
        assert len(getattr(response, field)) == 0, field


def test_batch_lengths_that_differ_are_refused(executor, ik):
    _, batch_client = ik
    request = SolveIKBatch.Request(x=[1.0, 2.0], y=[0.0], theta=[0.0, 0.0])
    response = call(executor, batch_client, request)
    assert not response.success and 'one value per pose' in response.message
    assert '2, 1 and 2' in response.message
    assert_empty(response)


def test_a_batch_over_max_batch_poses_is_refused_and_the_limit_can_change(executor, ik):
    _, batch_client = ik
    server = next(node for node in executor.get_nodes() if isinstance(node, RRPIKNode))
    descriptor = server.describe_parameter('max_batch_poses')
    assert server.get_parameter('max_batch_poses').value == 10**6
    assert (descriptor.integer_range[0].from_value,
            descriptor.integer_range[0].to_value) == (1, 10**8)
    assert not server.set_parameters([Parameter('max_batch_poses', value=0)])[0].successful
    assert server.set_parameters([Parameter('max_batch_poses', value=3)])[0].successful
    poses = [(1.1, 0.6, 0.0), (0.5, -1.0, 0.0), (1.1, 0.6, 0.0)]
    assert call(executor, batch_client, batch_request(poses)).success       # 3 are allowed
    response = call(executor, batch_client, batch_request(poses + poses[:1]))
    assert not response.success
    assert response.message == ('4 poses is more than max_batch_poses (3): split the batch, '
                                'or raise the parameter')
    assert_empty(response)
    assert server.counts['batch refused'] == 1 and server.counts['batch poses'] == 3


def test_no_poses_is_success_with_empty_arrays(executor, ik):
    _, batch_client = ik
    response = call(executor, batch_client, SolveIKBatch.Request())
    assert response.success and response.message == '0 poses'
    assert list(response.joint_names) == NAMES
    assert len(response.status) == len(response.positions) == 0


def test_batch_fields_and_counts(executor, ik):
    _, batch_client = ik
    poses = [(1.1, 0.6, 0.0), (0.0, 3.0, 0.0), (-2.0, 0.0, 0.0), (math.nan, 0.0, 0.0),
             (0.5, -1.0, 0.0)]
    response = call(executor, batch_client, batch_request(poses))
    assert not response.success
    assert response.message == ('5 poses: 2 SOLVED, 1 UNREACHABLE, 1 OUT_OF_LIMITS, '
                                '1 INVALID_INPUT')
    assert list(response.status) == [0, 1, 2, 3, 0]
    assert list(response.solution_count) == [2, 0, 0, 0, 1]
    assert list(response.singular) == [False, False, False, False, True]
    assert len(response.positions) == 9 and len(response.discriminant) == 5
    assert math.isnan(response.discriminant[3])
    # the buffer path: array.array, not lists, for the numeric fields
    assert isinstance(response.positions, array.array)
    assert isinstance(response.discriminant, array.array)
    response = call(executor, batch_client, batch_request(poses[:1] + poses[-1:]))
    assert response.success and response.message == '2 poses: 2 SOLVED'


@pytest.mark.parametrize('seeded', [False, True])
def test_batch_equals_the_core_scalar_on_1e5_poses(executor, ik, seeded):
    _, batch_client = ik
    poses = random_poses(10**5)
    seed = (2.0, -1.0, 0.5) if seeded else None
    response = call(executor, batch_client,
                    batch_request(poses, seed_state(seed) if seeded else None), timeout=60.0)
    expected = [rrp.solve_ik(ARM, *pose, seed=seed) for pose in poses.tolist()]
    assert_answers_equal(per_pose(response), expected)
    assert response.success == all(r.status == rrp.IKStatus.SOLVED for r in expected)


@pytest.mark.parametrize('seed', [None, (0.5, -0.5, 1.0)])
def test_batch_follow_path_equals_the_scalar_chain(executor, ik, seed):
    _, batch_client = ik
    s = np.linspace(0.0, 4 * PI, 20000)
    poses = np.column_stack([1.4 * np.cos(s), 1.4 * np.sin(0.5 * s),
                             np.remainder(1.5 * s, 2 * PI) - PI])
    request = batch_request(poses, None if seed is None else seed_state(seed), True)
    answers = per_pose(call(executor, batch_client, request, timeout=60.0))
    expected, current = [], seed
    for pose in poses.tolist():
        result = rrp.solve_ik(ARM, *pose, seed=current)
        expected.append(result)
        if result.solutions:
            current = result.solutions[0]
    assert_answers_equal(answers, expected)


def test_batch_equals_the_solve_ik_service_at_the_edges(executor, ik):
    """Pose by pose against real solve_ik calls: edges, +-pi, boundary, limits, bad input."""
    solve_client, batch_client = ik
    poses = [(0.5, 0.0, 0.0), (-1.0, 0.0, PI / 2), (0.5, -1.0, 0.0), (1.1, 0.6, 0.0),
             (0.0, 3.0, 0.0), (-2.0, 0.0, 0.0), (math.inf, 0.0, 0.0), (0.0, 0.0, math.nan),
             (1e300, 1e300, 0.0), (1.0, 1.0, 7 * PI), (1.0, 0.0, -PI), (1.0, 0.0, PI)]
    poses += random_poses(60).tolist()
    for seed in (None, seed_state((-3.0, 3.0, 1.0)), seed_state((PI, -PI, 0.0))):
        answers = per_pose(call(executor, batch_client, batch_request(poses, seed)))
        for pose, (status, solutions, disc, singular) in zip(poses, answers):
            single = solve(executor, solve_client, pose, seed)
            assert status == single.status and singular == single.singular
            assert len(solutions) == len(single.solutions)
            for got, want in zip(solutions, single.solutions):
                assert got == pytest.approx(tuple(want.position), abs=1e-9), (pose, seed)
            assert (math.isnan(disc) and math.isnan(single.discriminant)) or (
                disc == pytest.approx(single.discriminant, rel=1e-12, abs=1e-12))


def test_solve_ik_is_served_during_a_batch_of_1e6_poses(on_node_executor):
    """On the node's executor (make_executor) solve_ik does not wait for a long batch."""
    executor, client = on_node_executor
    solve_client = client.create_client(SolveIK, 'solve_ik', qos_profile=SERVICE_CLIENT_QOS)
    batch_client = client.create_client(SolveIKBatch, 'solve_ik_batch',
                                        qos_profile=SERVICE_CLIENT_QOS)
    assert batch_client.wait_for_service(timeout_sec=10.0)
    assert solve_client.wait_for_service(timeout_sec=10.0)
    poses = rng.uniform([-3, -3, -PI], [3, 3, PI], (10**6, 3))
    batch = batch_client.call_async(batch_request(poses, follow_path=True))
    assert spin_until(executor, lambda: False, timeout=0.05) is False   # the batch starts
    started = time.monotonic()
    single = solve_client.call_async(SolveIK.Request(pose=Pose2D(x=1.1, y=0.6, theta=0.0)))
    assert spin_until(executor, single.done, timeout=30.0)
    waited = time.monotonic() - started
    assert not batch.done(), 'the batch finished before solve_ik was answered'
    assert single.result().success
    assert spin_until(executor, batch.done, timeout=120.0)
    assert len(batch.result().status) == 10**6
    assert waited < 5.0


def test_a_batch_never_sees_half_of_a_set_parameters_call(on_node_executor):
    """A SetParameters call of {a1, d3_limits} sets one at a time; a batch sees neither half."""
    executor, client = on_node_executor
    arms = {'A': rrp.RRPArm(1.0, d3_limits=(0.0, 2.0)), 'B': rrp.RRPArm(0.5, d3_limits=(0.5, 1.5)),
            'mixed 1': rrp.RRPArm(0.5, d3_limits=(0.0, 2.0)),
            'mixed 2': rrp.RRPArm(1.0, d3_limits=(0.5, 1.5))}
    changes = [[Parameter('a1', value=0.5), Parameter('d3_limits', value=[0.5, 1.5])],
               [Parameter('a1', value=1.0), Parameter('d3_limits', value=[0.0, 2.0])]]
    poses = rng.uniform([-2, -2, -PI], [2, 2, PI], (3000, 3))
    expected = {name: rrp_batch.solve_ik_batch(arm, *poses.T) for name, arm in arms.items()}
    batch_client = client.create_client(SolveIKBatch, 'solve_ik_batch',
                                        qos_profile=SERVICE_CLIENT_QOS)
    parameters = client.create_client(SetParameters, '/rrp_ik/set_parameters',
                                      qos_profile=SERVICE_CLIENT_QOS)
    assert batch_client.wait_for_service(10.0) and parameters.wait_for_service(10.0)
    seen, change, sets = [], None, 0
    batch = batch_client.call_async(batch_request(poses))
    end = time.monotonic() + 6.0
    while time.monotonic() < end:
        if change is None or change.done():
            sets += 1
            change = parameters.call_async(SetParameters.Request(
                parameters=[p.to_parameter_msg() for p in changes[sets % 2]]))
        executor.spin_once(timeout_sec=0.01)
        if batch.done():
            answer = batch.result()
            status = np.frombuffer(answer.status, np.uint8)
            positions = np.frombuffer(answer.positions, float)
            seen += [name for name, e in expected.items()
                     if np.array_equal(status, e.status) and np.array_equal(
                         positions, e.solutions[np.arange(2) < e.count[:, None]].ravel())]
            batch = batch_client.call_async(batch_request(poses))
    assert len(seen) >= 20 and sets >= 20, (len(seen), sets)
    assert set(seen) <= {'A', 'B'}, seen


@pytest.mark.parametrize('check_fields', [False, True])
def test_set_bools_gives_the_values_rclpy_sends(check_fields):
    values = [True, False, False, True, True]
    response = SolveIKBatch.Response(check_fields=check_fields)
    set_bools(response, 'singular', bytearray(values))
    # (a message that checks its fields holds the list its check requires)
    assert isinstance(response.singular, list) == check_fields
    sent = deserialize_message(serialize_message(response), SolveIKBatch.Response)
    assert sent.singular == values
