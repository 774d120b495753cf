# SPDX-License-Identifier: Apache-2.0
"""
The urdf_ik node through real ROS 2 service calls, and the installed executable.

On the UR5 fixture: solve_ik against the core called directly, each solution through
compute_fk and Pinocchio; solve_ik_batch against solve_ik pose by pose; the refusals at start-up
(in-process and as a process: exit 2) and at run time; arbitrary requests (hypothesis) never
crash the node nor give a non-finite number.
"""
import math
import time

from geometry_msgs.msg import Point, Pose, Quaternion
from helpers import call, first_call, set_parameters
from hypothesis import given, HealthCheck, settings, strategies as st
from kinodyn.core.chain_ik import ChainIK
from kinodyn.nodes.urdf_ik_node import URDFIKNode
from kinodyn.ros.parameters import InvalidParameters, too_many_poses
from kinodyn.ros.qos import SERVICE_CLIENT_QOS
from kinodyn.tools.processes import NodeProcess
from kinodyn_interfaces.srv import ComputePoseFK, SolvePoseIK, SolvePoseIKBatch
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from test_chain_ik import joint_block_replaced, Oracle, PANDA, placement, same, UR5
import yaml

JOINTS = ['shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
          'wrist_2_joint', 'wrist_3_joint']
Q = [0.3, -1.2, 1.1, -0.4, 0.8, 2.5]


def urdf_ik(context, **overrides):
    values = {'robot_description': UR5, 'tip_link': 'tool0', **overrides}
    return URDFIKNode(context=context, parameter_overrides=[
        Parameter(name, value=value) for name, value in values.items()])


@pytest.fixture
def rig(executor, ros_context):
    """(server, client node, {service name: client}), all on ``executor``."""
    server = urdf_ik(ros_context)
    client = Node('urdf_ik_test_client', context=ros_context)
    executor.add_node(server)
    executor.add_node(client)
    clients = {name: client.create_client(kind, name, qos_profile=SERVICE_CLIENT_QOS)
               for name, kind in (('solve_ik', SolvePoseIK), ('compute_fk', ComputePoseFK),
                                  ('solve_ik_batch', SolvePoseIKBatch))}
    return server, client, clients


def pose_message(position, quaternion) -> Pose:
    x, y, z = (float(v) for v in position)
    qx, qy, qz, qw = (float(v) for v in quaternion)
    return Pose(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def test_solve_ik_gives_the_cores_branches_each_verified_by_compute_fk(executor, rig):
    _, _, clients = rig
    oracle = Oracle(UR5, JOINTS, 'tool0')
    position, quaternion = oracle.pose(Q)
    seed = JointState(name=list(reversed(JOINTS)) + ['other'],
                      position=list(reversed(Q)) + [7.0])
    response = call(executor, clients['solve_ik'],
                    SolvePoseIK.Request(pose=pose_message(position, quaternion), seed=seed))
    assert response.status == SolvePoseIK.Response.SOLVED and response.success
    assert list(response.joint_names) == JOINTS
    expected = ChainIK(UR5, 'tool0').solve(position, quaternion, seed=Q)
    assert [list(s.position) for s in response.solutions] == [list(s) for s in
                                                              expected.solutions]
    assert list(response.solutions[0].position) == pytest.approx(Q, abs=1e-9)
    assert len(response.position_error) == len(response.orientation_error) == 8
    target = placement(position, quaternion)
    for solution in response.solutions:
        assert list(solution.name) == JOINTS
        assert max(oracle.errors(solution.position, target)) <= 1e-9
        fk = call(executor, clients['compute_fk'], ComputePoseFK.Request(joint_state=solution))
        assert fk.success
        p, o = fk.pose.position, fk.pose.orientation
        assert [p.x, p.y, p.z] == pytest.approx(list(position), abs=1e-9)
        assert same(placement([p.x, p.y, p.z], [o.x, o.y, o.z, o.w]).rotation.ravel(),
                    target.rotation.ravel(), 1e-9)


def test_solve_ik_refusals_and_unreachable(executor, rig):
    server, _, clients = rig
    cases = [
        (pose_message((0.3, 0.1, 0.2), (0, 0, 0, 1.1)), JointState(), 3, 'norm'),
        (pose_message((math.nan, 0.1, 0.2), (0, 0, 0, 1)), JointState(), 3, 'non-finite'),
        (pose_message((0.3, 0.1, 0.2), (0, 0, 0, 1)), JointState(name=JOINTS[:5],
                                                                 position=[0.0] * 5),
         3, "'wrist_3_joint' is missing"),
        (pose_message((0.3, 0.1, 0.2), (0, 0, 0, 1)), JointState(name=JOINTS,
                                                                 position=[math.inf] * 6),
         3, 'not finite'),
        (pose_message((3.0, 0.0, 0.2), (0, 0, 0, 1)), JointState(), 1, 'unreachable'),
    ]
    for pose, seed, status, reason in cases:
        response = call(executor, clients['solve_ik'], SolvePoseIK.Request(pose=pose, seed=seed))
        assert response.status == status and not response.success
        assert reason in response.message and response.solutions == []
    fk = call(executor, clients['compute_fk'], ComputePoseFK.Request(
        joint_state=JointState(name=JOINTS[:5], position=[0.0] * 5)))
    assert not fk.success and 'missing' in fk.message
    assert server.counts['invalid input'] == 4 and server.counts['fk refused'] == 1
    status = server._diagnostics.status()
    values = {v.key: v.value for v in status.values}
    assert values['invalid input'] == '4' and values['unreachable'] == '1'


def test_solve_ik_batch_answers_as_solve_ik_pose_by_pose(executor, rig):
    _, _, clients = rig
    oracle = Oracle(UR5, JOINTS, 'tool0')
    rng = np.random.default_rng(3)
    poses = [np.concatenate(oracle.pose(q)) for q in rng.uniform(-3, 3, (20, 6))]
    poses += [np.array([3.0, 0, 0, 0, 0, 0, 1]), np.array([0.3, 0, 0, 0, 0, 0, 2.0])]
    request = SolvePoseIKBatch.Request(poses=np.concatenate(poses).tolist(), follow_path=True,
                                       seed=JointState(name=JOINTS, position=Q))
    response = call(executor, clients['solve_ik_batch'], request)
    assert not response.success and response.message.startswith('22 poses: 20 SOLVED')
    assert list(response.joint_names) == JOINTS
    offset = 0
    seed = list(Q)
    for i, pose in enumerate(poses):
        single = call(executor, clients['solve_ik'], SolvePoseIK.Request(
            pose=pose_message(pose[:3], pose[3:]), seed=JointState(name=JOINTS, position=seed)))
        assert response.status[i] == single.status
        count = response.solution_count[i]
        assert count == len(single.solutions)
        rows = np.array(response.positions[6 * offset:6 * (offset + count)]).reshape(-1, 6)
        assert rows.tolist() == [list(s.position) for s in single.solutions]
        assert list(response.position_error[offset:offset + count]) == list(
            single.position_error)
        offset += count
        if single.solutions:
            seed = list(single.solutions[0].position)
    assert offset == len(response.position_error) == len(response.positions) // 6
    refused = call(executor, clients['solve_ik_batch'],
                   SolvePoseIKBatch.Request(poses=[0.0] * 8))
    assert not refused.success and '7 values per pose' in refused.message
    assert list(refused.status) == []
    empty = call(executor, clients['solve_ik_batch'], SolvePoseIKBatch.Request())
    assert empty.success and empty.message == '0 poses'


def test_start_up_refusals_say_why(ros_context):
    for overrides, reason in (({'tip_link': ''}, 'tip_link is empty'),
                              ({'robot_description': ''}, 'empty'),
                              ({'tip_link': 'nowhere'}, 'no such link'),
                              ({'base_link': 'tool0', 'tip_link': 'base_link'}, 'not below'),
                              ({'geometry_tolerance': 0.5}, 'geometry_tolerance'),
                              ({'robot_description': PANDA, 'tip_link': 'fer_hand_tcp'},
                               'fer_joint4')):
        with pytest.raises(InvalidParameters, match=reason):
            urdf_ik(ros_context, **overrides)


def test_run_time_changes_refused_with_the_reason_or_applied(executor, rig):
    server, client, clients = rig
    (result,) = set_parameters(executor, 'urdf_ik', client, {'tip_link': 'nowhere'})
    assert not result.successful and 'no such link' in result.reason
    assert server._config.model.ik.tip_link == 'tool0'
    results = set_parameters(executor, 'urdf_ik', client,
                             {'robot_description': PANDA, 'tip_link': 'fer_hand_tcp'})
    assert not results[0].successful                 # the UR5 has no fer_hand_tcp
    (result,) = set_parameters(executor, 'urdf_ik', client, {'tip_link': 'wrist_3_link'})
    assert result.successful
    assert server._config.model.ik.tip_link == 'wrist_3_link'


def params_file(directory, description: str, tip: str) -> str:
    """Write a parameter file with the URDF as a block scalar (-p would parse it as YAML)."""
    path = directory / f'{tip}.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'robot_description': description, 'tip_link': tip}}}))
    return str(path)


def process_client(executor, ros_context, kind, service: str):
    """Return a client of the node process's ``service``, its node on ``executor``."""
    node = Node(f'urdf_ik_{service}_client', context=ros_context)
    executor.add_node(node)
    return node.create_client(kind, service, qos_profile=SERVICE_CLIENT_QOS)


@pytest.mark.timeout(60)
def test_installed_node_serves_and_exits_2_on_a_refused_chain(executor, ros_context, tmp_path):
    log = tmp_path / 'urdf_ik.log'
    with NodeProcess(['urdf_ik_node'], params_file=params_file(tmp_path, UR5, 'tool0'),
                     log_path=str(log)) as node:
        client = process_client(executor, ros_context, SolvePoseIK, 'solve_ik')
        position, quaternion = Oracle(UR5, JOINTS, 'tool0').pose(Q)
        response = first_call(executor, client, SolvePoseIK.Request(
            pose=pose_message(position, quaternion)), timeout=20.0)
        assert response.status == SolvePoseIK.Response.SOLVED and len(response.solutions) == 8
        code = node.stop(timeout=15.0)
    output = log.read_text()
    assert code == 0, output
    assert 'ready' in output and 'THREE_INNER_PARALLEL' in output and 'Traceback' not in output
    log = tmp_path / 'refused.log'
    with NodeProcess(['urdf_ik_node'], params_file=params_file(tmp_path, PANDA, 'fer_hand_tcp'),
                     log_path=str(log)) as node:
        code = node.wait(timeout=30.0)
    assert code == 2
    assert "one of ['fer_joint4', 'fer_joint5', 'fer_joint6', 'fer_joint7']" in log.read_text()


def test_a_batch_over_max_batch_poses_is_refused_and_the_limit_can_change(executor, rig):
    server, client, clients = rig
    descriptor = server.describe_parameter('max_batch_poses')
    assert server.get_parameter('max_batch_poses').value == 10**6
    assert (descriptor.integer_range[0].from_value, descriptor.integer_range[0].to_value) == \
        (1, 10**8)
    (result,) = set_parameters(executor, 'urdf_ik', client, {'max_batch_poses': 0})
    assert not result.successful
    (result,) = set_parameters(executor, 'urdf_ik', client, {'max_batch_poses': 2})
    assert result.successful
    position, quaternion = Oracle(UR5, JOINTS, 'tool0').pose(Q)
    pose = [*position, *quaternion]
    response = call(executor, clients['solve_ik_batch'],
                    SolvePoseIKBatch.Request(poses=pose * 3))
    assert not response.success and response.message == too_many_poses(3, 2)
    assert list(response.status) == [] and server.counts['batch refused'] == 1
    response = call(executor, clients['solve_ik_batch'],
                    SolvePoseIKBatch.Request(poses=pose * 2))
    assert response.success and list(response.status) == [0, 0]


def test_a_solver_failure_is_answered_and_the_node_keeps_serving(executor, rig, monkeypatch):
    server, _, clients = rig
    position, quaternion = Oracle(UR5, JOINTS, 'tool0').pose(Q)

    def fails(*args, **kwargs):
        raise np.linalg.LinAlgError('a failure of the solver')
    for ik in server._config.model:
        monkeypatch.setattr(ik, 'solve', fails)
        monkeypatch.setattr(ik, 'solve_batch', fails)
    response = call(executor, clients['solve_ik'],
                    SolvePoseIK.Request(pose=pose_message(position, quaternion)))
    assert response.status == SolvePoseIK.Response.INVALID_INPUT
    assert 'LinAlgError: a failure of the solver' in response.message
    batch = call(executor, clients['solve_ik_batch'],
                 SolvePoseIKBatch.Request(poses=[*position, *quaternion]))
    assert not batch.success and 'LinAlgError' in batch.message
    monkeypatch.undo()
    response = call(executor, clients['solve_ik'],
                    SolvePoseIK.Request(pose=pose_message(position, quaternion)))
    assert response.status == SolvePoseIK.Response.SOLVED


def test_degenerate_joints_are_refused_at_run_time(executor, rig):
    server, client, _ = rig
    for old, new, reason in (('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', 'not a direction'),
                             ('lower="-3.141592653589793" upper="3.141592653589793"',
                              'lower="1.0" upper="-1.0"', 'lower 1 > upper -1')):
        text = joint_block_replaced(UR5, 'elbow_joint', old, new)
        (result,) = set_parameters(executor, 'urdf_ik', client, {'robot_description': text})
        assert not result.successful and reason in result.reason
    assert server._config.model.ik.limits[2] == (-math.pi, math.pi)


@pytest.mark.timeout(90)
def test_installed_node_exits_2_on_bad_arguments_and_stops_during_a_batch(
        executor, ros_context, tmp_path):
    # ROS arguments rcl cannot parse (a URDF's comment through -p): exit 2, the reason said
    log = tmp_path / 'arguments.log'
    with NodeProcess(['urdf_ik_node'], ros_args=['-p', 'robot_description:=a: b # c'],
                     log_path=str(log)) as node:
        assert node.wait(timeout=30.0) == 2
    assert 'cannot start' in log.read_text()
    # a degenerate joint: refused at start-up
    log = tmp_path / 'axis.log'
    axis = joint_block_replaced(UR5, 'elbow_joint', '<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>')
    with NodeProcess(['urdf_ik_node'], params_file=params_file(tmp_path, axis, 'tool0'),
                     log_path=str(log)) as node:
        assert node.wait(timeout=30.0) == 2
    assert 'not a direction' in log.read_text()
    # a stop signal during a batch of some 20 s: the node stops after the chunk it is in
    log = tmp_path / 'batch.log'
    with NodeProcess(['urdf_ik_node'], params_file=params_file(tmp_path, UR5, 'tool0'),
                     log_path=str(log)) as node:
        client = process_client(executor, ros_context, SolvePoseIKBatch, 'solve_ik_batch')
        oracle = Oracle(UR5, JOINTS, 'tool0')
        rng = np.random.default_rng(16)
        poses = [np.concatenate(oracle.pose(q)) for q in rng.uniform(-3, 3, (100, 6))]
        request = SolvePoseIKBatch.Request(poses=np.tile(np.concatenate(poses), 300).tolist())
        assert client.wait_for_service(timeout_sec=30.0)
        client.call_async(request)
        time.sleep(3.0)
        assert node.poll() is None
        sent = time.monotonic()
        code = node.stop(timeout=15.0)
        stopped = time.monotonic() - sent
    assert code == 0, log.read_text()
    assert stopped < 5.0, stopped


FLOAT = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                  st.sampled_from([0.0, 1.0, -1.0, 0.5, 1e-300, 1e300, math.pi]))


@settings(max_examples=80, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(pose=st.lists(FLOAT, min_size=7, max_size=7),
       seed=st.one_of(st.none(), st.lists(FLOAT, min_size=6, max_size=6)),
       unit=st.booleans())
def test_any_request_gets_a_finite_answer(ik_node, pose, seed, unit):
    if unit and all(math.isfinite(v) and abs(v) < 1e6 for v in pose[3:]):
        norm = math.sqrt(sum(v * v for v in pose[3:]))
        if norm > 1e-3:
            pose[3:] = [v / norm for v in pose[3:]]
    request = SolvePoseIK.Request(pose=Pose(
        position=Point(x=pose[0], y=pose[1], z=pose[2]),
        orientation=Quaternion(x=pose[3], y=pose[4], z=pose[5], w=pose[6])))
    if seed is not None:
        request.seed = JointState(name=JOINTS, position=seed)
    response = ik_node._solve_ik(request, SolvePoseIK.Response())
    assert response.message and response.success == (response.status == 0)
    assert response.status in (0, 1, 2, 3)
    for solution in response.solutions:
        assert all(math.isfinite(v) for v in solution.position)
    assert all(math.isfinite(v) for v in response.position_error)
    batch = ik_node._solve_ik_batch(SolvePoseIKBatch.Request(
        poses=[float(v) for v in pose] * 2, seed=request.seed), SolvePoseIKBatch.Response())
    assert all(math.isfinite(v) for v in batch.positions)
    fk = ik_node._compute_fk(ComputePoseFK.Request(
        joint_state=JointState(name=JOINTS, position=pose[:6])), ComputePoseFK.Response())
    if fk.success:
        p, o = fk.pose.position, fk.pose.orientation
        assert all(math.isfinite(v) for v in (p.x, p.y, p.z, o.x, o.y, o.z, o.w))


@pytest.fixture(scope='module')
def ik_node():
    """One urdf_ik node for the property test (its handlers are called directly)."""
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    node = urdf_ik(context)
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)
