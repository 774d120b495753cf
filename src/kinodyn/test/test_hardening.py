# SPDX-License-Identifier: Apache-2.0
"""
Valid-looking inputs that once broke a node: each stays refused, counted and said.

One test per finding of the hardening review (FK overflow, a simulator poisoned by a huge
command, finite inputs with non-finite dynamics, lost service answers, megabyte reasons, a
limit missed by rounding, lost joint states), against the nodes in-process.
"""
import math
import time
from unittest import mock

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose2D
from helpers import call, spin_until
from kinodyn.core import ppr, rrp, rrp_batch, simulation
from kinodyn.core.reasons import MAX_LISTED
from kinodyn.nodes.dynamics_node import NON_FINITE_OUTPUT
from kinodyn.nodes.ppr_dynamics_node import PPRDynamicsNode
from kinodyn.nodes.ppr_sim_node import PPRSimNode
from kinodyn.nodes.rrp_ik_node import RRPIKNode
from kinodyn.ros.joint_states import JointStateError, select_joints
from kinodyn.ros.qos import JOINT_STATES_QOS, SERVICE_CLIENT_QOS, TOPIC_QOS
from kinodyn_interfaces.msg import DynamicsTerms
from kinodyn_interfaces.srv import ComputeDynamics, ComputeFK, SolveIK
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

NAMES = ['d1', 'd2', 'theta3']
IK_NAMES = ['theta1', 'theta2', 'd3']


@pytest.fixture
def peer(executor, ros_context):
    node = Node('hardening_peer', context=ros_context)
    executor.add_node(node)
    return node


def test_fk_of_overflowing_joints_is_refused_and_the_node_serves_on(executor, ros_context, peer):
    executor.add_node(RRPIKNode(context=ros_context))
    fk = peer.create_client(ComputeFK, 'compute_fk', qos_profile=SERVICE_CLIENT_QOS)
    for positions in ([1e308, 1e308, 0.5], [1e308, 1e308, 1e308], [-1.7e308, -1.7e308, 0.0]):
        answer = call(executor, fk, ComputeFK.Request(
            joint_state=JointState(name=IK_NAMES, position=positions)))
        assert not answer.success and 'not finite' in answer.message, positions
    answer = call(executor, fk, ComputeFK.Request(
        joint_state=JointState(name=IK_NAMES, position=[0.2, 3.0, 0.5])))
    assert answer.success
    expected = rrp.forward_kinematics(rrp.RRPArm(1.0), 0.2, 3.0, 0.5)
    assert (answer.pose.x, answer.pose.y, answer.pose.theta) == pytest.approx(expected)


def test_a_huge_command_saturates_and_a_valid_one_moves_the_arm_again(executor, ros_context,
                                                                      peer):
    sim = PPRSimNode(context=ros_context)
    executor.add_node(sim)
    states = []
    peer.create_subscription(JointState, 'joint_states', states.append, TOPIC_QOS)
    commands = peer.create_publisher(Float64MultiArray, 'effort_commands', TOPIC_QOS)
    assert spin_until(executor, lambda: commands.get_subscription_count() == 1 and states)
    commands.publish(Float64MultiArray(data=[1e12, 1e12, 1e12]))
    assert spin_until(executor, lambda: sim.counts['saturated'] == 1)
    start = len(states)
    assert spin_until(executor, lambda: len(states) > start + 500, timeout=30.0)   # > 1 s
    assert all(math.isfinite(v) for m in states for v in (*m.position, *m.velocity))
    assert list(states[-1].effort) == list(simulation.DEFAULT_EFFORT_LIMITS)
    assert max(abs(v) for v in states[-1].velocity) <= max(simulation.DEFAULT_VELOCITY_LIMITS)
    commands.publish(Float64MultiArray(data=[0.0, -50.0, 0.0]))
    assert spin_until(executor, lambda: list(states[-1].effort) == [0.0, -50.0, 0.0])
    mark = states[-1].velocity[1]
    assert spin_until(executor, lambda: states[-1].velocity[1] < mark - 1.0)   # moves again
    assert sim.counts['commands accepted'] == 2 and sim.counts['saturated'] == 1


def test_commands_that_alternate_around_the_limits_are_counted_not_logged_each(ros_context):
    sim = PPRSimNode(context=ros_context)
    lines = []
    logger = mock.Mock(warning=lines.append, info=lines.append)
    with mock.patch.object(sim, 'get_logger', return_value=logger):
        for _ in range(200):            # each command starts or ends an episode of saturation
            sim._command((1e12, 0.0, 0.0))
            sim._command((0.0, 0.0, 0.0))
    assert sim.counts['saturated'] == 200
    assert 1 <= len(lines) <= 2, lines         # 400 episode changes in well under a second
    sim.destroy_node()


def test_a_saturation_that_starts_within_a_second_of_the_last_is_said_once_it_lasts(
        ros_context, monkeypatch):
    from kinodyn.ros import throttle
    now = [100.0]
    monkeypatch.setattr(throttle.time, 'monotonic', lambda: now[0])
    sim = PPRSimNode(context=ros_context)
    warnings, infos = [], []
    logger = mock.Mock(warning=warnings.append, info=infos.append)
    with mock.patch.object(sim, 'get_logger', return_value=logger):
        sim._command((1e12, 0.0, 0.0))          # t = 0: said
        now[0] += 0.5
        sim._command((0.0, 0.0, 0.0))           # within again: said (its start was)
        now[0] += 0.2
        sim._command((1e12, 0.0, 0.0))          # a new episode 0.7 s after: not yet
        assert len(warnings) == 1 and len(infos) == 1
        now[0] += 0.4
        sim._command((1e12, 0.0, 0.0))          # it lasts: said now
        assert len(warnings) == 2 and 'saturated' in warnings[-1]
    sim.destroy_node()


def test_huge_parameter_values_give_bounded_reasons_and_log_lines(ros_context):
    node = PPRDynamicsNode(context=ros_context)
    lines = []
    logger = mock.Mock(warning=lines.append, info=lines.append)
    try:
        with mock.patch.object(node, 'get_logger', return_value=logger):
            refused = node.set_parameters([Parameter('joint_names', value=['x' * 100_000])])[0]
            names = [letter * 100_000 for letter in 'abc']
            accepted = node.set_parameters([Parameter('joint_names', value=names)])[0]
        assert not refused.successful and len(refused.reason) < 500, len(refused.reason)
        assert accepted.successful
        assert lines and max(len(line) for line in lines) < 500, [len(x) for x in lines]
    finally:
        node.destroy_node()


def test_a_step_that_would_not_be_finite_is_refused_and_the_state_holds():
    # no velocity limit, an effort that overflows the velocity within one step
    simulator = simulation.PPRSimulator(ppr.PPRParams(2.0, 1.5, 0.5, 0.4), (0.0,) * 3,
                                        (0.0,) * 3, 1e-3)
    assert not simulator.step((1e308, 1e308, 1e308))
    assert simulator.refused_steps == 1 and simulator.q == (0.0,) * 3
    assert simulator.step((0.0, 100.0, 0.0)) and simulator.qd[1] != 0.0


def test_finite_states_with_non_finite_dynamics_are_refused(executor, ros_context, peer):
    node = PPRDynamicsNode(context=ros_context)
    executor.add_node(node)
    client = peer.create_client(ComputeDynamics, 'compute_dynamics',
                                qos_profile=SERVICE_CLIENT_QOS)
    answer = call(executor, client, ComputeDynamics.Request(
        position=[0.1, 0.2, 1e200], velocity=[1e200] * 3, acceleration=[0.0] * 3))
    assert not answer.success and 'not finite' in answer.message
    terms = []
    peer.create_subscription(DynamicsTerms, 'dynamics_terms', terms.append, TOPIC_QOS)
    states = peer.create_publisher(JointState, 'joint_states', TOPIC_QOS)
    assert spin_until(executor, lambda: states.get_subscription_count() == 1)
    outputs = [p for p in node.publishers if p.topic_name == '/dynamics_terms']
    assert spin_until(executor, lambda: outputs[0].get_subscription_count() == 1)

    def state(t_ns, theta3_velocity):
        msg = JointState(name=NAMES, position=[0.0] * 3, velocity=[0.0, 0.0, theta3_velocity])
        msg.header.stamp = Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)
        return msg

    states.publish(state(10 * 10**9, 0.0))
    assert spin_until(executor, lambda: len(terms) == 1)
    states.publish(state(10 * 10**9 + 10**7, 1e200))        # finite, but K overflows
    assert spin_until(executor, lambda: node.counts[f'rejected: {NON_FINITE_OUTPUT}'] == 1)
    # the refused state took no part in the stream: the next one differences against the first
    states.publish(state(10 * 10**9 + 5 * 10**7, 1.0))
    assert spin_until(executor, lambda: len(terms) == 2)
    assert terms[1].acceleration_estimated
    assert list(terms[1].acceleration) == pytest.approx([0.0, 0.0, 1.0 / 0.05])
    assert node.counts['accepted'] == 2 and node.counts['rejected'] == 1


def test_reasons_name_at_most_a_few_items():
    names = [f'joint_{i}' for i in range(100_000)]
    msg = JointState(name=names, position=[0.0] * len(names))
    with pytest.raises(JointStateError) as refusal:
        select_joints(msg, NAMES, ('position',))
    assert len(str(refusal.value)) < 500
    assert f'and {len(names) - MAX_LISTED} more' in str(refusal.value)


def test_fk_failure_with_many_names_answers_a_short_message(executor, ros_context, peer):
    executor.add_node(RRPIKNode(context=ros_context))
    fk = peer.create_client(ComputeFK, 'compute_fk', qos_profile=SERVICE_CLIENT_QOS)
    names = [f'n{i}' for i in range(10_000)]
    answer = call(executor, fk, ComputeFK.Request(
        joint_state=JointState(name=names, position=[0.0] * len(names))))
    assert not answer.success and len(answer.message) < 500


def test_a_pose_exactly_on_a_limit_is_solved_and_reported_unmoved():
    arm = rrp.RRPArm(1.0)
    result = rrp.solve_ik(arm, -1.0, 0.0, math.pi / 2)
    assert result.status is rrp.IKStatus.SOLVED, result.message
    d3 = [branch[2] for branch in result.solutions]
    assert min(d3) < 0.0 and min(d3) > -1e-12        # -6e-17, below 0 by rounding, unmoved
    batch = rrp_batch.solve_ik_batch(arm, np.array([-1.0]), np.array([0.0]),
                                     np.array([math.pi / 2]))
    assert batch.status[0] == rrp.IKStatus.SOLVED and batch.count[0] == len(result.solutions)
    # beyond the tolerance it is a violation again
    tolerance = rrp.LIMIT_TOLERANCE * (arm.a1 + 2.0)
    outside = rrp.solve_ik(rrp.RRPArm(1.0, d3_limits=(1.0 + 10 * tolerance, 2.0)), 1.0, 1.0, 0.0)
    assert all(branch[2] >= 1.0 for branch in outside.solutions)


def test_the_discriminant_of_a_pose_far_out_is_finite():
    result = rrp.solve_ik(rrp.RRPArm(1.0), 1e200, 1e200, 0.3)
    assert result.status is rrp.IKStatus.UNREACHABLE
    assert result.discriminant == rrp.MOST_NEGATIVE
    batch = rrp_batch.solve_ik_batch(rrp.RRPArm(1.0), [1e200], [1e200], [0.3])
    assert batch.discriminant[0] == rrp.MOST_NEGATIVE


def test_lost_joint_states_are_counted_exactly(executor, ros_context, peer):
    node = PPRDynamicsNode(context=ros_context)
    executor.add_node(node)
    states = peer.create_publisher(JointState, 'joint_states', TOPIC_QOS)
    assert spin_until(executor, lambda: states.get_subscription_count() == 1)

    def publish(k):
        msg = JointState(name=NAMES, position=[0.0, 0.0, 0.01 * k], velocity=[0.0] * 3)
        msg.header.stamp = Time(sec=100, nanosec=k * 1_000_000)
        states.publish(msg)

    publish(0)
    assert spin_until(executor, lambda: node.counts['accepted'] == 1)
    depth = JOINT_STATES_QOS.depth
    for k in range(1, depth + 41):             # nobody takes them: the queue keeps the last
        publish(k)
    time.sleep(0.5)
    assert spin_until(executor, lambda: node.counts['accepted'] == 1 + depth)
    assert node.counts['lost'] == 40


def test_bytes_that_are_no_joint_state_are_rejected_and_the_stream_goes_on(
        executor, ros_context, peer):
    node = PPRDynamicsNode(context=ros_context)
    executor.add_node(node)
    states = peer.create_publisher(JointState, 'joint_states', TOPIC_QOS)
    assert spin_until(executor, lambda: states.get_subscription_count() == 1)
    good = JointState(name=NAMES, position=[0.0, 0.0, 0.1], velocity=[0.0] * 3)
    good.header.stamp = Time(sec=100)
    data = serialize_message(good)
    for broken in (b'', b'\x00\x01\x00\x00', data[:30], b'\x00\x01\x00\x00' + b'\xff' * 64):
        states.publish(broken)                 # (bytes: published as they are)
    states.publish(data)
    assert spin_until(executor, lambda: node.counts['accepted'] == 1)
    assert node.counts['rejected: malformed message'] == 4, dict(node.counts)
    assert node.counts['rejected'] == 4


def test_clients_with_the_project_qos_keep_every_answer(executor, ros_context):
    """Four clients of one service, each with many calls in flight: every answer arrives."""
    executor.add_node(RRPIKNode(context=ros_context))
    nodes = [Node(f'busy_client_{i}', context=ros_context) for i in range(4)]
    clients = []
    for node in nodes:
        executor.add_node(node)
        clients.append(node.create_client(SolveIK, 'solve_ik', qos_profile=SERVICE_CLIENT_QOS))
    assert all(client.wait_for_service(timeout_sec=10.0) for client in clients)
    request = SolveIK.Request(pose=Pose2D(x=1.1, y=0.6, theta=0.0))
    calls = 150                                # per client, one in flight at a time
    done = [[] for _ in clients]
    pending = [client.call_async(request) for client in clients]
    deadline = time.monotonic() + 40.0
    while any(len(d) < calls for d in done) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        for i, future in enumerate(pending):
            if future.done() and len(done[i]) < calls:
                done[i].append(future.result())
                if len(done[i]) < calls:
                    pending[i] = clients[i].call_async(request)
    assert [len(d) for d in done] == [calls] * len(clients)
    assert all(answer.status == rrp.IKStatus.SOLVED for d in done for answer in d)
