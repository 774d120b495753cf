# SPDX-License-Identifier: Apache-2.0
"""
The ppr_sim node on an in-process executor.

Physics, commands, and the closed loop sim -> ppr_dynamics that recovers the applied effort.
"""
import math

from helpers import declared_ppr_params, set_parameters, spin_until, stamp_ns
from kinodyn.core import ppr
from kinodyn.nodes.ppr_dynamics_node import PPRDynamicsNode
from kinodyn.nodes.ppr_sim_node import PPRSimNode
from kinodyn.ros.parameters import InvalidParameters
from kinodyn.ros.qos import TOPIC_QOS
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

PARAMS = declared_ppr_params()
Q0 = [0.1, 0.2, 0.6]


@pytest.fixture
def rig(executor, ros_context):
    """Return a simulator started at Q0 and a test node that records joint_states."""
    sim = PPRSimNode(context=ros_context,
                     parameter_overrides=[Parameter('initial_position', value=Q0)])
    probe = Node('sim_probe', context=ros_context)
    states = []
    probe.create_subscription(JointState, 'joint_states', states.append, TOPIC_QOS)
    commands = probe.create_publisher(Float64MultiArray, 'effort_commands', TOPIC_QOS)
    named = probe.create_publisher(JointState, 'joint_effort_commands', TOPIC_QOS)
    executor.add_node(sim)
    executor.add_node(probe)
    return sim, probe, states, commands, named


def stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def y_com_bc(q):
    return (PARAMS.mass_b * q[1] + PARAMS.mass_c * (q[1] + PARAMS.a3 * math.sin(q[2]))) / (
        PARAMS.mass_b + PARAMS.mass_c)


def test_publishes_at_the_rate_with_simulation_stamps_and_falls(executor, rig):
    sim, _, states, _, _ = rig
    assert spin_until(executor, lambda: len(states) >= 100, timeout=20.0)
    stamps = [stamp(m) for m in states]
    steps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert all(s == pytest.approx(1 / 500.0, abs=1e-9) for s in steps)     # sim clock, 500 Hz
    assert list(states[0].name) == ['d1', 'd2', 'theta3']
    # released from rest at Q0 with no command: y of the B-C centre of mass falls as g t^2/2
    # (from rest its initial velocity is zero)
    for msg in states[::10]:
        t = stamp(msg)
        assert y_com_bc(msg.position) == pytest.approx(y_com_bc(Q0) - 0.5 * 9.81 * t * t,
                                                       abs=1e-7)
        assert list(msg.effort) == [0.0, 0.0, 0.0]


def test_gravity_compensation_holds_still(executor, ros_context):
    """initial_effort = G(q0): the arm starts at rest and stays there; a command overrides it."""
    hold = list(ppr.gravity_effort(PARAMS, Q0))
    sim = PPRSimNode(context=ros_context, parameter_overrides=[
        Parameter('initial_position', value=Q0), Parameter('initial_effort', value=hold)])
    probe = Node('sim_probe', context=ros_context)
    states = []
    probe.create_subscription(JointState, 'joint_states', states.append, TOPIC_QOS)
    commands = probe.create_publisher(Float64MultiArray, 'effort_commands', TOPIC_QOS)
    executor.add_node(sim)
    executor.add_node(probe)
    assert spin_until(executor, lambda: len(states) >= 150, timeout=20.0)
    for msg in states:
        assert list(msg.position) == pytest.approx(Q0, abs=1e-12)
        assert list(msg.velocity) == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
        assert list(msg.effort) == pytest.approx(hold)
    commands.publish(Float64MultiArray(data=[0.0, 0.0, 0.0]))   # let go: it falls
    count = len(states)
    assert spin_until(executor, lambda: len(states) >= count + 100, timeout=20.0)
    assert states[-1].position[1] < Q0[1] - 0.01


def test_named_effort_command_and_bad_commands(executor, rig):
    _, _, states, commands, named = rig
    assert spin_until(executor, lambda: len(states) >= 5, timeout=20.0)
    named.publish(JointState(name=['theta3', 'gripper', 'd2', 'd1'],
                             effort=[0.5, 9.0, 30.0, 1.0]))
    assert spin_until(executor, lambda: list(states[-1].effort) == [1.0, 30.0, 0.5], 10.0)
    for bad in ([1.0, 2.0], [1.0, math.nan, 2.0], [1.0, 2.0, 3.0, 4.0]):
        commands.publish(Float64MultiArray(data=bad))
    named.publish(JointState(name=['d1', 'd2'], effort=[0.0, 0.0]))        # theta3 missing
    named.publish(JointState(name=['d1', 'd2', 'theta3'], effort=[0.0, math.inf, 0.0]))
    count = len(states)
    assert spin_until(executor, lambda: len(states) >= count + 50, timeout=20.0)
    assert all(list(m.effort) == [1.0, 30.0, 0.5] for m in states[count:])  # still held


def test_closed_loop_recovers_the_applied_effort(executor, ros_context, rig):
    """
    Check the closed loop recovers the applied command.

    sim -> joint_states -> ppr_dynamics -> joint_efforts equals the applied command within
    the error of the backward difference of velocities.

    The dynamics node estimates qdd_k = (qd_k - qd_{k-1}) / dt, the mean acceleration over the
    last publish period dt = 2 ms; its error is at most (dt/2) max|q'''| per joint, and the
    effort error at most ||M||_inf (dt/2) max|q'''| plus the velocity-term change over dt. We
    measure max|q'''| on the published data itself and allow twice that bound.
    """
    sim, probe, states, commands, _ = rig
    dynamics = PPRDynamicsNode(context=ros_context)
    executor.add_node(dynamics)
    efforts = []
    probe.create_subscription(JointState, 'joint_efforts', efforts.append, TOPIC_QOS)
    applied = (3.0, 25.0, 0.8)
    commands.publish(Float64MultiArray(data=list(applied)))
    assert spin_until(executor, lambda: len(efforts) >= 300, timeout=30.0)
    by_stamp = {stamp_ns(m.header.stamp): m for m in states}
    dt, dt_ns = 1 / 500.0, 2_000_000
    checked = 0
    for msg in efforts[5:]:
        state = by_stamp[stamp_ns(msg.header.stamp)]
        if list(state.effort) != pytest.approx(applied):
            continue
        assert list(msg.position) == list(state.position)
        # bound from the data: third derivative by differences of accelerations
        t = stamp_ns(msg.header.stamp)
        around = [by_stamp.get(t + k * dt_ns) for k in (-3, -2, -1, 0)]
        if any(m is None for m in around):
            continue
        qdd = [ppr.forward_dynamics(PARAMS, m.position, m.velocity, applied) for m in around]
        jerk = max(abs(qdd[i + 1][j] - qdd[i][j]) / dt for i in range(3) for j in range(3))
        m_norm = max(sum(abs(x) for x in row) for row in ppr.mass_matrix(PARAMS, state.position))
        bound = 2 * (m_norm * dt / 2 * jerk) + 1e-9
        error = max(abs(a - b) for a, b in zip(msg.effort, applied))
        assert error <= bound, (t, list(msg.effort), applied, bound)
        checked += 1
    assert checked > 200


def test_invalid_parameters_are_refused(executor, ros_context, rig):
    _, probe, _, _, _ = rig
    for changes, reason in [({'time_step': 0.0}, 'time_step'), ({'mass_b': 0.0}, 'mass_b'),
                            ({'publish_rate': 5000.0}, 'publish_rate'),
                            ({'initial_position': [0.0, 1.0]}, 'initial_position'),
                            ({'position_lower_limits': [0.0, 2.0, 0.0],
                              'position_upper_limits': [1.0, 1.0, 1.0]}, 'lower <= upper')]:
        # set_parameters (not atomically) sets one at a time: the last one is refused
        results = set_parameters(executor, 'ppr_sim', probe, changes)
        assert not results[-1].successful and reason in results[-1].reason, changes
    with pytest.raises(InvalidParameters, match='mass_c'):
        PPRSimNode(context=ros_context, parameter_overrides=[Parameter('mass_c', value=-1.0)])
