# SPDX-License-Identifier: Apache-2.0
"""
Property-based tests (hypothesis): any value, any name, any length, any stamp.

The invariants of the hardening rule, over the math cores and over each node's message and
request handlers (called directly, as the executor calls them): no exception escapes; an answer
is a success with finite numbers or a refusal with a reason; the batch answers as the scalar;
the node still answers a valid request afterwards.
"""
import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose2D
from hypothesis import assume, example, given, HealthCheck, settings, strategies as st
from kinodyn.core import ppr, rrp, rrp_batch, simulation
from kinodyn.nodes.ppr_dynamics_node import PPRDynamicsNode
from kinodyn.nodes.ppr_sim_node import PPRSimNode
from kinodyn.nodes.rrp_ik_node import RRPIKNode
from kinodyn_interfaces.srv import ComputeDynamics, ComputeFK, SolveIK
import numpy as np
import pytest
import rclpy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)
FINITE = st.floats(allow_nan=False, allow_infinity=False, allow_subnormal=True)
EDGES = st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 1.7976931348623157e308,
                         -1.7976931348623157e308, math.inf, -math.inf, math.nan, math.pi,
                         -math.pi, 1.0, -1.0, 1e-12, -1e-12])
VALUE = st.one_of(ANY_FLOAT, EDGES)
ARMS = [rrp.RRPArm(1.0), rrp.RRPArm(0.7, theta1_limits=(-2.0, 2.5), theta2_limits=(-1.0, 4.0),
                                    d3_limits=(0.0, 2.5)),
        rrp.RRPArm(1.5, theta1_limits=(0.0, 2 * math.pi), d3_limits=(-1.0, 1.0))]
PARAMS = ppr.PPRParams(2.0, 1.5, 0.5, 0.4)
CORE = settings(max_examples=400, deadline=None)
NODE = settings(max_examples=150, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


def finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


# ------------------------------------------------------------------------------------------
# Cores
# ------------------------------------------------------------------------------------------

@CORE
@given(st.sampled_from(ARMS), VALUE, VALUE, VALUE)
@example(ARMS[0], -1.0, 0.0, math.pi / 2)           # d3 = -6e-17: on the limit by rounding
@example(ARMS[0], 1e200, 1e200, 0.3)                # the discriminant overflows
def test_solve_ik_answers_every_pose(arm, x, y, phi):
    result = rrp.solve_ik(arm, x, y, phi)
    assert isinstance(result.message, str) and result.message
    if result.status is rrp.IKStatus.SOLVED:
        assert result.solutions and all(finite(branch) for branch in result.solutions)
    else:
        assert result.solutions == ()
    if result.status is rrp.IKStatus.INVALID_INPUT:
        assert not finite((x, y, phi)) and math.isnan(result.discriminant)
    else:
        assert math.isfinite(result.discriminant)
    batch = rrp_batch.solve_ik_batch(arm, [x], [y], [phi])
    assert batch.status[0] == result.status and batch.count[0] == len(result.solutions)


@CORE
@given(st.sampled_from(ARMS),
       st.lists(st.tuples(VALUE, VALUE, VALUE), min_size=1, max_size=40))
def test_solve_ik_batch_answers_as_the_scalar(arm, poses):
    x, y, phi = (np.array(column, dtype=float) for column in zip(*poses))
    batch = rrp_batch.solve_ik_batch(arm, x, y, phi)
    for i, pose in enumerate(poses):
        scalar = rrp.solve_ik(arm, *pose)
        assert batch.status[i] == scalar.status and batch.count[i] == len(scalar.solutions)
        assert bool(batch.singular[i]) == scalar.singular
        for got, want in zip(batch.solutions[i], scalar.solutions):
            assert got[2] == pytest.approx(want[2], rel=1e-9, abs=1e-9)
            for a, b in zip(got[:2], want[:2]):
                assert abs(math.remainder(a - b, 2 * math.pi)) <= 1e-9 * max(1.0, abs(b))


@CORE
@given(st.sampled_from(ARMS), VALUE, VALUE, VALUE)
def test_forward_kinematics_never_raises(arm, theta1, theta2, d3):
    pose = rrp.forward_kinematics(arm, theta1, theta2, d3)
    if finite(pose):
        assert -math.pi < pose[2] <= math.pi


@CORE
@given(st.tuples(FINITE, FINITE, FINITE), st.tuples(FINITE, FINITE, FINITE),
       st.tuples(FINITE, FINITE, FINITE))
def test_dynamics_terms_are_finite_or_say_which_are_not(q, qd, qdd):
    terms = ppr.dynamics_terms(PARAMS, q, qd, qdd)
    flagged = set(terms.non_finite())
    for name, value in zip(terms._fields, terms):
        values = value if isinstance(value, tuple) else (value,)
        assert (name in flagged) == (not finite(values))


@CORE
@given(st.tuples(VALUE, VALUE, VALUE), st.integers(1, 50))
def test_the_simulator_stays_finite_under_any_saturated_command(effort, steps):
    assume(finite(effort))
    simulator = simulation.PPRSimulator(PARAMS, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1e-3,
                                        velocity_limits=simulation.DEFAULT_VELOCITY_LIMITS)
    command, _ = simulation.saturate(effort, simulation.DEFAULT_EFFORT_LIMITS)
    for _ in range(steps):
        simulator.step(command)
    assert finite(simulator.q + simulator.qd)
    assert simulator.step((0.0, 0.0, 0.0))               # and it still moves


# ------------------------------------------------------------------------------------------
# Node handlers, called as the executor calls them
# ------------------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def context():
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)


@pytest.fixture(scope='module')
def ik_node(context):
    node = RRPIKNode(context=context)
    yield node
    node.destroy_node()


@pytest.fixture(scope='module')
def dynamics_node(context):
    node = PPRDynamicsNode(context=context)
    yield node
    node.destroy_node()


@pytest.fixture(scope='module')
def sim_node(context):
    node = PPRSimNode(context=context)
    yield node
    node.destroy_node()


NAMES = st.lists(st.one_of(st.sampled_from(['theta1', 'theta2', 'd3', 'd1', 'd2', 'theta3']),
                           st.text(max_size=8)), max_size=8)
ARRAY = st.lists(VALUE, max_size=8)


def joint_state(names, position, velocity, effort, sec=0, nanosec=0):
    msg = JointState(name=names, position=position, velocity=velocity, effort=effort)
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    return msg


def check_ik_still_answers(node):
    response = node._solve_ik(SolveIK.Request(pose=Pose2D(x=1.1, y=0.6, theta=0.0)),
                              SolveIK.Response())
    assert response.success and len(response.solutions) == 2


@NODE
@given(x=VALUE, y=VALUE, theta=VALUE)
def test_solve_ik_handler(ik_node, x, y, theta):
    response = ik_node._solve_ik(SolveIK.Request(pose=Pose2D(x=x, y=y, theta=theta)),
                                 SolveIK.Response())
    assert response.message
    assert response.success == (response.status == SolveIK.Response.SOLVED)
    for solution in response.solutions:
        assert finite(solution.position)
    check_ik_still_answers(ik_node)


@NODE
@given(names=NAMES, position=ARRAY, velocity=ARRAY)
@example(names=['theta1', 'theta2', 'd3'], position=[1e308, 1e308, 1e308], velocity=[])
def test_compute_fk_handler(ik_node, names, position, velocity):
    request = ComputeFK.Request(joint_state=joint_state(names, position, velocity, []))
    response = ik_node._compute_fk(request, ComputeFK.Response())
    assert response.message
    if response.success:
        assert finite((response.pose.x, response.pose.y, response.pose.theta))
    check_ik_still_answers(ik_node)


@NODE
@given(names=NAMES, position=ARRAY, velocity=ARRAY, effort=ARRAY,
       sec=st.integers(-2**31, 2**31 - 1), nanosec=st.integers(0, 2**32 - 1))
@example(names=['d1', 'd2', 'theta3'], position=[0.1, 0.2, 1e200], velocity=[1e200] * 3,
         effort=[], sec=5, nanosec=0)
def test_joint_state_handler(dynamics_node, names, position, velocity, effort, sec, nanosec):
    counts = dict(dynamics_node.counts)
    dynamics_node._handle_joint_state(serialize_message(
        joint_state(names, position, velocity, effort, sec, nanosec)))
    new = {key: dynamics_node.counts[key] - counts.get(key, 0) for key in dynamics_node.counts}
    assert new.get('accepted', 0) + new.get('rejected', 0) == 1     # each state is one or other
    response = dynamics_node._compute_dynamics(
        ComputeDynamics.Request(position=[0.1, 0.2, 0.5], velocity=[0.0, 0.0, 1.0],
                                acceleration=[0.0] * 3), ComputeDynamics.Response())
    assert response.success


@NODE
@given(position=st.lists(VALUE, min_size=3, max_size=3),
       velocity=st.lists(VALUE, min_size=3, max_size=3),
       acceleration=st.lists(VALUE, min_size=3, max_size=3))
def test_compute_dynamics_handler(dynamics_node, position, velocity, acceleration):
    response = dynamics_node._compute_dynamics(
        ComputeDynamics.Request(position=position, velocity=velocity,
                                acceleration=acceleration), ComputeDynamics.Response())
    assert response.message
    if response.success:
        t = response.terms
        assert finite([*t.effort, *t.mass_matrix, *t.velocity_effort, *t.gravity_effort,
                       t.kinetic_energy, t.potential_energy, t.lagrangian])


@NODE
@given(data=ARRAY, names=NAMES, effort=ARRAY, ticks=st.integers(1, 5))
@example(data=[1e12, 1e12, 1e12], names=[], effort=[], ticks=5)
def test_command_handlers_keep_the_simulation_finite(sim_node, data, names, effort, ticks):
    sim_node._on_effort_array(Float64MultiArray(data=data))
    sim_node._on_joint_efforts(joint_state(names, [], [], effort))
    for _ in range(ticks):
        sim_node._on_timer()
    assert finite(sim_node.simulator.q + sim_node.simulator.qd)
    assert finite(sim_node._effort)
