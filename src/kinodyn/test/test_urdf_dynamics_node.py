# SPDX-License-Identifier: Apache-2.0
"""
The urdf_dynamics node in-process, through real topics and services.

On the PPR arm's URDF it must agree with ppr_dynamics, two independent implementations
(Pinocchio on the description; the closed forms of kinodyn.core.ppr), on streams, services and
trajectories; both run side by side in their own namespaces and get the same inputs. On the
6-joint fixture its outputs are checked against Pinocchio called directly. Then every refusal:
start-up, run-time parameter changes, joint states, service requests.

Accuracy of the efforts on a smooth trajectory with given velocities (as in test_ppr_node, bound
A): the node's q̈ is the backward difference of q̇, so per joint i
|Δτ_i| <= Σ_j |M_ij(q)| · ((h/2)·max|q⃛_j| + (h²/6)·max|q⁗_j|).
"""
import math
import random

from builtin_interfaces.msg import Duration, Time
from helpers import (call, configuration, exit_of, first_call, in_order, Sinusoid,
                     spin_until, stamp_ns, tangent)
from kinodyn.core import ppr, rigid_body
from kinodyn.nodes.ppr_dynamics_node import PPRDynamicsNode
from kinodyn.nodes.urdf_dynamics_node import URDFDynamicsNode
from kinodyn.ros.parameters import InvalidParameters
from kinodyn.ros.qos import SERVICE_CLIENT_QOS, TOPIC_QOS
from kinodyn_interfaces.msg import DynamicsTerms
from kinodyn_interfaces.srv import ComputeDynamics, ComputeTrajectoryEfforts
import numpy as np
import pinocchio as pin
import pytest
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from test_rigid_body import ARM6, ARM6_JOINTS, edit, joint, PPR, PPR_URDF, REFUSALS
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

NAMES = ['d1', 'd2', 'theta3']
MS = 1_000_000
T0 = 1000 * 10**9
CLOSE = {'rel': 1e-9, 'abs': 1e-9}


def joint_state(t_ns, q, qd=None, names=NAMES, frame_id=''):
    msg = JointState(name=list(names), position=[float(x) for x in q],
                     velocity=[] if qd is None else [float(x) for x in qd])
    msg.header.stamp = Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    msg.header.frame_id = frame_id
    return msg


def trajectory(names, points, seconds=1e-3):
    """Return a JointTrajectory of (q, qd, qdd) points, ``seconds`` apart, joints ``names``."""
    out = JointTrajectory(joint_names=list(names))
    out.header.frame_id = 'base_link'
    for k, (q, qd, qdd) in enumerate(points):
        t_ns = round(k * seconds * 1e9)
        out.points.append(JointTrajectoryPoint(
            positions=[float(v) for v in q], velocities=[float(v) for v in qd],
            accelerations=[float(v) for v in qdd],
            time_from_start=Duration(sec=t_ns // 10**9, nanosec=t_ns % 10**9)))
    return out


class Endpoint:
    """One dynamics node under test, in namespace ``ns``, and the peer's ends of its topics."""

    def __init__(self, rig, node, ns):
        self.node, self.ns = node, ns
        peer = rig.peer
        self.pub = peer.create_publisher(JointState, f'/{ns}/joint_states', TOPIC_QOS)
        self.efforts, self.terms, self.gravity = [], [], []
        self.subs = [
            peer.create_subscription(JointState, f'/{ns}/joint_efforts', self.efforts.append,
                                     TOPIC_QOS),
            peer.create_subscription(DynamicsTerms, f'/{ns}/dynamics_terms', self.terms.append,
                                     TOPIC_QOS),
            peer.create_subscription(Float64MultiArray, f'/{ns}/gravity_efforts',
                                     self.gravity.append, TOPIC_QOS)]
        self.dynamics = peer.create_client(ComputeDynamics, f'/{ns}/compute_dynamics',
                                           qos_profile=SERVICE_CLIENT_QOS)
        self.trajectory = peer.create_client(ComputeTrajectoryEfforts,
                                             f'/{ns}/compute_trajectory_efforts',
                                             qos_profile=SERVICE_CLIENT_QOS)
        self.atomic = peer.create_client(SetParametersAtomically,
                                         f'/{ns}/{node.get_name()}/set_parameters_atomically',
                                         qos_profile=SERVICE_CLIENT_QOS)

    def matched(self) -> bool:
        outputs = [p for p in self.node.publishers if p.topic_name.rsplit('/', 1)[-1] in
                   ('joint_efforts', 'dynamics_terms', 'gravity_efforts')]
        return (len(outputs) == 3 and self.pub.get_subscription_count() >= 1
                and all(s.get_publisher_count() >= 1 for s in self.subs)
                and all(p.get_subscription_count() >= 1 for p in outputs))

    def counts(self):
        return len(self.efforts), len(self.terms), len(self.gravity)


class Rig:
    """Nodes under test and one peer on one executor, every endpoint matched."""

    def __init__(self, executor, context, nodes):
        self.executor = executor
        self.peer = Node('urdf_dynamics_peer', context=context)
        executor.add_node(self.peer)
        self.ends = {}
        for ns, node in nodes.items():
            executor.add_node(node)
            self.ends[ns] = Endpoint(self, node, ns)
        assert spin_until(executor, lambda: all(e.matched() for e in self.ends.values()),
                          15.0), 'endpoints not matched'

    def send(self, msgs, window: int = 4):
        """Publish each state to every node; wait for one output per state on every topic."""
        start = {ns: end.counts() for ns, end in self.ends.items()}

        def have(k):
            return all(min(c - s for c, s in zip(end.counts(), start[ns])) >= k
                       for ns, end in self.ends.items())
        for i, msg in enumerate(msgs):
            for end in self.ends.values():
                end.pub.publish(msg)
            assert spin_until(self.executor, lambda: have(i + 1 - window))
        assert spin_until(self.executor, lambda: have(len(msgs))), 'outputs missing'
        return {ns: (end.efforts[start[ns][0]:], end.terms[start[ns][1]:],
                     end.gravity[start[ns][2]:]) for ns, end in self.ends.items()}

    def settle(self, seconds: float = 0.3):
        spin_until(self.executor, lambda: False, seconds)

    def compute(self, ns, q, qd, qdd):
        return call(self.executor, self.ends[ns].dynamics, ComputeDynamics.Request(
            position=[float(v) for v in q], velocity=[float(v) for v in qd],
            acceleration=[float(v) for v in qdd]))

    def efforts_of(self, ns, trajectory_msg):
        return call(self.executor, self.ends[ns].trajectory,
                    ComputeTrajectoryEfforts.Request(trajectory=trajectory_msg))

    def set_atomically(self, ns, **values):
        request = SetParametersAtomically.Request(parameters=[
            rclpy.parameter.Parameter(name, value=value).to_parameter_msg()
            for name, value in values.items()])
        return call(self.executor, self.ends[ns].atomic, request).result


def urdf_node(context, ns='urdf', description=PPR_URDF, **overrides):
    values = {'robot_description': description, **overrides}
    return URDFDynamicsNode(context=context, namespace=ns, parameter_overrides=[
        Parameter(name, value=value) for name, value in values.items()])


@pytest.fixture
def pair(executor, ros_context):
    """ppr_dynamics (/ppr) and urdf_dynamics on the PPR URDF (/urdf), same inputs."""
    return Rig(executor, ros_context, {
        'ppr': PPRDynamicsNode(context=ros_context, namespace='ppr'),
        'urdf': urdf_node(ros_context)})


def assert_same_terms(a: DynamicsTerms, b: DynamicsTerms):
    assert list(a.joint_names) == list(b.joint_names)
    assert a.acceleration_estimated == b.acceleration_estimated
    for field in ('position', 'velocity', 'acceleration'):
        assert list(getattr(a, field)) == pytest.approx(list(getattr(b, field)), rel=1e-12,
                                                        abs=1e-12), field
    for field in ('effort', 'mass_matrix', 'velocity_effort', 'gravity_effort'):
        assert list(getattr(a, field)) == pytest.approx(list(getattr(b, field)), **CLOSE), field
    for field in ('kinetic_energy', 'potential_energy', 'lagrangian'):
        assert getattr(a, field) == pytest.approx(getattr(b, field), **CLOSE), field


def assert_terms_are_ppr(terms: DynamicsTerms):
    """Check the ppr_dynamics node's terms are kinodyn.core.ppr's, at the state it reports."""
    q, qd, qdd = (tuple(getattr(terms, f)) for f in ('position', 'velocity', 'acceleration'))
    exact = ppr.dynamics_terms(PPR, q, qd, qdd)
    assert tuple(terms.effort) == exact.effort
    assert tuple(terms.mass_matrix) == exact.mass_matrix
    assert tuple(terms.gravity_effort) == exact.gravity_effort
    assert terms.lagrangian == exact.lagrangian


# --------------------------------------------------------------------------------------------
# The PPR arm: urdf_dynamics agrees with ppr_dynamics
# --------------------------------------------------------------------------------------------

def test_streams_agree_with_ppr_dynamics(pair):
    """With and without velocities, gaps, a restart, other joints and bad states in between."""
    shuffle = random.Random(12)
    msgs, h = [], 1e-3
    for k in range(240):
        t = k * h
        q, qd = Sinusoid.at(t), Sinusoid.at(t, 1)
        order = NAMES + ['gripper']
        shuffle.shuffle(order)
        pos = dict(zip(NAMES, q), gripper=0.02)
        vel = dict(zip(NAMES, qd), gripper=math.nan)          # another joint's NaN is ignored
        given = k < 120 or k % 40 == 0                         # from k = 120 on mostly none
        stamp = T0 + k * MS + (300 * MS if k >= 200 else 0)    # a gap: a new stream at k = 200
        msgs.append(joint_state(stamp, [pos[j] for j in order],
                                [vel[j] for j in order] if given else None, order, 'base_link'))
    bad = joint_state(T0 + 70 * MS, (0.1, math.nan, 0.3))
    out = pair.send(msgs[:70] + [msgs[70]])
    for end in pair.ends.values():
        end.pub.publish(bad)
    out2 = pair.send(msgs[71:])
    pair.settle()
    for ns in ('ppr', 'urdf'):
        efforts, terms, gravity = (a + b for a, b in zip(out[ns], out2[ns]))
        assert len(efforts) == len(terms) == len(gravity) == len(msgs), ns
    ppr_e, ppr_t, ppr_g = (a + b for a, b in zip(out['ppr'], out2['ppr']))
    urdf_e, urdf_t, urdf_g = (a + b for a, b in zip(out['urdf'], out2['urdf']))
    for k, msg in enumerate(msgs):
        a, b = ppr_e[k], urdf_e[k]
        assert a.header == b.header == msg.header
        assert list(a.name) == list(b.name) == NAMES
        assert list(a.position) == list(b.position)
        assert list(a.velocity) == pytest.approx(list(b.velocity), rel=1e-12, abs=1e-12)
        assert list(a.effort) == pytest.approx(list(b.effort), **CLOSE)
        assert ppr_t[k].header == urdf_t[k].header == msg.header
        assert_same_terms(ppr_t[k], urdf_t[k])
        assert_terms_are_ppr(ppr_t[k])
        assert list(ppr_g[k].data) == list(ppr_t[k].gravity_effort)
        assert list(urdf_g[k].data) == list(urdf_t[k].gravity_effort)
    estimated = [t.acceleration_estimated for t in urdf_t]
    assert not estimated[0] and not estimated[200] and all(estimated[1:200] + estimated[201:])
    for key in ('accepted', 'rejected', 'stream restarts', 'rejected: non-finite value'):
        assert pair.ends['ppr'].node.counts[key] == pair.ends['urdf'].node.counts[key], key
    assert pair.ends['urdf'].node.counts['rejected'] == 1


def test_compute_dynamics_agrees_with_ppr_dynamics(pair):
    rng = np.random.default_rng(5)
    for q, qd, qdd in rng.uniform(-3, 3, (30, 3, 3)):
        a, b = pair.compute('ppr', q, qd, qdd), pair.compute('urdf', q, qd, qdd)
        assert a.success and b.success and a.message == b.message == 'ok'
        assert_same_terms(a.terms, b.terms)
        assert_terms_are_ppr(a.terms)
        assert not b.terms.acceleration_estimated and stamp_ns(b.terms.header.stamp) == 0
    for q, qd, qdd, reason in [((0.1, 0.2), (0.0,) * 3, (0.0,) * 3, 'position has 2 value(s)'),
                               ((0.1,) * 3, (), (0.0,) * 3, 'velocity has 0 value(s)'),
                               ((0.1,) * 3, (0.0,) * 3, (0.0,) * 4, 'acceleration has 4'),
                               ((0.1,) * 3, (0.0, math.inf, 0.0), (0.0,) * 3,
                                "velocity of joint 'd2' (inf) is not finite"),
                               ((0.1, 0.2, 1e200), (1e200,) * 3, (0.0,) * 3, 'not finite')]:
        for ns in ('ppr', 'urdf'):
            answer = pair.compute(ns, q, qd, qdd)
            assert not answer.success and reason in answer.message, (ns, answer.message)
    assert pair.compute('urdf', (0.1,) * 3, (0.0,) * 3, (0.0,) * 3).success


def test_trajectory_efforts_agree_with_ppr_dynamics(pair):
    h, n = 2e-3, 250
    points = [(Sinusoid.at(k * h), Sinusoid.at(k * h, 1), Sinusoid.at(k * h, 2))
              for k in range(n)]
    order = [2, 0, 1]                                    # the trajectory's own joint order
    names = [NAMES[i] for i in order]
    request = trajectory(names, [(q[order], qd[order], qdd[order]) for q, qd, qdd in points], h)
    answers = {ns: pair.efforts_of(ns, request) for ns in ('ppr', 'urdf')}
    expected = ppr.inverse_dynamics_batch(PPR, *(np.array([p[i] for p in points])
                                                 for i in range(3)))[:, order]
    for ns, answer in answers.items():
        assert answer.success and answer.message == f'ok: {n} points', (ns, answer.message)
        out = answer.trajectory
        assert list(out.joint_names) == names and out.header == request.header
        assert len(out.points) == n
        for k, (got, sent) in enumerate(zip(out.points, request.points)):
            assert list(got.positions) == list(sent.positions)
            assert list(got.velocities) == list(sent.velocities)
            assert list(got.accelerations) == list(sent.accelerations)
            assert got.time_from_start == sent.time_from_start
            assert list(got.effort) == pytest.approx(expected[k], **CLOSE), (ns, k)
    for a, b in zip(answers['ppr'].trajectory.points, answers['urdf'].trajectory.points):
        assert list(a.effort) == pytest.approx(list(b.effort), **CLOSE)
    empty = pair.efforts_of('urdf', JointTrajectory(joint_names=NAMES))
    assert empty.success and len(empty.trajectory.points) == 0


def _trajectory_refusals():
    good = (0.1, 0.2, 0.3), (0.0, 0.5, 1.0), (1.0, -1.0, 2.0)

    def with_point(k, **fields):
        points = [good] * 4
        msg = trajectory(NAMES, points)
        for field, value in fields.items():
            setattr(msg.points[k], field, value)
        return msg
    return {
        'a joint the arm lacks': (trajectory(['d1', 'd2', 'wrist'], [good]),
                                  "names ['wrist'], not one of the arm's joints"),
        'a joint missing': (trajectory(['d1', 'theta3'], [tuple(v[:2] for v in good)]),
                            "joint_names lacks ['d2']"),
        'a joint twice': (trajectory(NAMES + ['d1'], [good]), "lists ['d1'] more than once"),
        'two positions': (with_point(2, positions=[0.1, 0.2]), 'point 2 has 2 positions'),
        'no velocities': (with_point(0, velocities=[]), 'point 0 has 0 velocities'),
        'no accelerations anywhere': (trajectory(NAMES, [(good[0], good[1], ())] * 3),
                                      'point 0 has 0 accelerations for 3 joints (and 2 more'),
        'a NaN acceleration': (with_point(3, accelerations=[0.0, math.nan, 0.0]),
                               'accelerations of point 3 not finite'),
        'an infinite position': (with_point(1, positions=[math.inf, 0.0, 0.0]),
                                 'positions of point 1 not finite'),
        'overflowing efforts': (with_point(1, velocities=[0.0, 0.0, 1e200]),
                                'the efforts of point 1 are not finite'),
    }


@pytest.mark.parametrize('case', sorted(_trajectory_refusals()))
def test_trajectory_refusals_give_the_reason_and_no_partial_answer(pair, case):
    request, reason = _trajectory_refusals()[case]
    for ns in ('ppr', 'urdf'):
        answer = pair.efforts_of(ns, request)
        assert not answer.success, ns
        assert reason in answer.message, (ns, answer.message)
        assert answer.trajectory == JointTrajectory(), ns
        good = pair.efforts_of(ns, trajectory(NAMES, [((0.1, 0.2, 0.3), (0.0,) * 3,
                                                       (0.0,) * 3)]))
        assert good.success, ns                                # and it still answers


def test_continuous_joint_positions_are_unwrapped_across_pi(pair):
    """theta3 turns at 4 rad/s through ±pi, reported in (-pi, pi], no velocities."""
    def wrapped(angle):
        return math.remainder(angle, 2 * math.pi)
    w, n = 4.0, 300
    unwrapped, reported = [], []
    for k in range(n):
        angle = 2.5 + w * k * 1e-3
        q = (0.1, -0.1 + 0.001 * k, angle)
        unwrapped.append(joint_state(T0 + k * MS, q))
        reported.append(joint_state(T0 + k * MS, q[:2] + (wrapped(angle),)))
    assert any(b.position[2] < a.position[2] for a, b in zip(reported, reported[1:]))
    ends = pair.ends
    start = {ns: len(end.terms) for ns, end in ends.items()}

    def have(k):
        return all(len(end.terms) - start[ns] >= k for ns, end in ends.items())
    for k, (u, r) in enumerate(zip(unwrapped, reported)):
        ends['ppr'].pub.publish(u)                 # the closed forms, told the true angle
        ends['urdf'].pub.publish(r)
        assert spin_until(pair.executor, lambda: have(k - 3))
    assert spin_until(pair.executor, lambda: have(n))
    ppr_terms, urdf_terms = (ends[ns].terms[start[ns]:] for ns in ('ppr', 'urdf'))
    for k, (a, b) in enumerate(zip(ppr_terms, urdf_terms)):
        if k >= 1:
            assert b.velocity[2] == pytest.approx(w, rel=1e-6), k
        assert list(b.velocity) == pytest.approx(list(a.velocity), rel=1e-6, abs=1e-9)
        assert list(b.effort) == pytest.approx(list(a.effort), rel=1e-6, abs=1e-6), k


# --------------------------------------------------------------------------------------------
# The 6-joint arm: against Pinocchio called directly
# --------------------------------------------------------------------------------------------

class Arm6Motion:
    """q_j(t) = A_j sin(w_j t + phi_j) + c_j, every derivative in closed form."""

    A = np.array([1.5, 0.6, 0.1, 0.8, 2.0, 0.03])
    W = np.array([2.0, 3.0, 2.5, 4.0, 3.5, 5.0])
    PHI = np.array([0.1, -0.4, 1.2, 0.7, -2.0, 0.3])
    C = np.array([3.0, 0.2, 0.2, -0.5, 0.0, 0.0])

    @classmethod
    def at(cls, t, order=0):
        return (cls.A * cls.W**order * np.sin(cls.W * t + cls.PHI + order * math.pi / 2)
                + (cls.C if order == 0 else 0.0))


def test_arm6_stream_matches_pinocchio(executor, ros_context):
    order = ['wrist', 'turret', 'slide', 'shoulder', 'elbow', 'boom']
    rig = Rig(executor, ros_context, {
        'arm6': urdf_node(ros_context, 'arm6', ARM6, joint_names=order)})
    index = [ARM6_JOINTS.index(name) for name in order]
    n, h = 300, 1e-3
    msgs, exact = [], []
    for k in range(n):
        t = k * h
        q, qd = Arm6Motion.at(t)[index], Arm6Motion.at(t, 1)[index]
        exact.append((q, qd, Arm6Motion.at(t, 2)[index]))
        state = dict(zip(order, zip(q, qd)))          # sent in another order than joint_names
        msgs.append(joint_state(T0 + k * MS, [state[j][0] for j in ARM6_JOINTS],
                                [state[j][1] for j in ARM6_JOINTS], names=ARM6_JOINTS))
    efforts, terms, gravity = rig.send(msgs)['arm6']
    rig.settle()
    assert len(efforts) == len(terms) == len(gravity) == n
    model = pin.buildModelFromXML(ARM6)
    data = model.createData()
    a_bound = (h / 2) * (Arm6Motion.A * Arm6Motion.W**3)[index] + \
        (h * h / 6) * (Arm6Motion.A * Arm6Motion.W**4)[index]
    worst = 0.0
    for k, (eff, term, g, (q, qd, qdd)) in enumerate(zip(efforts, terms, gravity, exact)):
        assert list(eff.name) == order and list(term.joint_names) == order
        assert tuple(eff.position) == tuple(q) and tuple(eff.velocity) == tuple(qd)
        acceleration = np.array(term.acceleration)
        pq = configuration(model, order, q)
        pqd, pqdd = tangent(model, order, qd), tangent(model, order, acceleration)
        np.testing.assert_allclose(term.effort, in_order(model, order, pin.rnea(
            model, data, pq, pqd, pqdd)), rtol=1e-10, atol=1e-10)
        assert list(eff.effort) == list(term.effort)
        m = pin.crba(model, data, pq)
        m = (np.triu(m) + np.triu(m, 1).T)
        vi = [model.joints[model.getJointId(name)].idx_v for name in order]
        np.testing.assert_allclose(np.reshape(term.mass_matrix, (6, 6)), m[np.ix_(vi, vi)],
                                   rtol=1e-10, atol=1e-10)
        g_exact = in_order(model, order, pin.computeGeneralizedGravity(model, data, pq))
        np.testing.assert_allclose(g.data, g_exact, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(term.gravity_effort, g_exact, rtol=1e-10, atol=1e-10)
        assert term.kinetic_energy == pytest.approx(pin.computeKineticEnergy(model, data, pq,
                                                                             pqd), rel=1e-10)
        assert term.potential_energy == pytest.approx(pin.computePotentialEnergy(model, data,
                                                                                 pq), rel=1e-10)
        if k == 0:
            assert not term.acceleration_estimated
            continue
        assert term.acceleration_estimated
        error = np.abs(np.array(eff.effort) - in_order(model, order, pin.rnea(
            model, data, pq, pqd, tangent(model, order, qdd))))
        bound = np.abs(m[np.ix_(vi, vi)]) @ a_bound + 1e-9                # bound A
        assert np.all(error <= bound), (k, error, bound)
        worst = max(worst, float((error / bound).max()))
    assert worst > 0.3          # the bound is the leading error term, not a loose guess


# --------------------------------------------------------------------------------------------
# Parameters: start-up refusals, run-time changes
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize('case', sorted(REFUSALS))
def test_start_up_refusals_name_the_problem(ros_context, case):
    description, names, reason = REFUSALS[case]
    overrides = {'robot_description': description}
    if names:
        overrides['joint_names'] = list(names)
    if case == 'not strings':
        reason = 'joint_names'                    # rclpy refuses the type itself
    with pytest.raises(InvalidParameters) as refusal:
        URDFDynamicsNode(context=ros_context, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
    assert reason in str(refusal.value), str(refusal.value)


@pytest.mark.parametrize('overrides, reason', [
    ({}, 'robot_description: empty'),
    ({'robot_description': PPR_URDF, 'gravity': [0.0, 9.81]}, 'gravity must be 3 finite'),
    ({'robot_description': PPR_URDF, 'gravity': [0, 0, -10]}, 'gravity'),     # integers
    ({'robot_description': PPR_URDF, 'max_dt': 0.0}, 'max_dt'),
    ({'robot_description': PPR_URDF, 'joint_names': ['d1', 'd2']}, "lacks ['theta3']"),
], ids=lambda v: str(v)[:40])
def test_other_start_up_refusals(ros_context, overrides, reason):
    with pytest.raises(InvalidParameters) as refusal:
        URDFDynamicsNode(context=ros_context, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
    assert reason in str(refusal.value), str(refusal.value)


def test_declared_types_and_defaults(ros_context):
    node = urdf_node(ros_context)
    try:
        assert node.get_parameter('joint_names').value == []
        assert node.get_parameter('joint_names').type_ == Parameter.Type.STRING_ARRAY
        assert node.get_parameter('gravity').value == [0.0, 0.0, -9.81]
        assert node.describe_parameter('joint_names').type == \
            Parameter.Type.STRING_ARRAY.value
    finally:
        node.destroy_node()


def test_a_description_change_restarts_the_stream_and_a_bad_one_is_refused(executor,
                                                                           ros_context):
    from helpers import set_parameters
    rig = Rig(executor, ros_context, {'urdf': urdf_node(ros_context)})
    node = rig.ends['urdf'].node
    q, qd = (0.1, 0.2, 0.3), (0.5, -0.5, 1.0)
    _, terms, _ = rig.send([joint_state(T0, q, qd), joint_state(T0 + MS, q, qd)])['urdf']
    assert [t.acceleration_estimated for t in terms] == [False, True]

    # gravity changes the terms, not the stream
    (result,) = set_parameters(executor, 'urdf/urdf_dynamics', rig.peer,
                               {'gravity': [0.0, 0.0, -3.0]})
    assert result.successful
    _, (term,), _ = rig.send([joint_state(T0 + 2 * MS, q, qd)])['urdf']
    assert term.acceleration_estimated
    assert list(term.gravity_effort) == pytest.approx(
        [g * 3.0 / 9.81 for g in ppr.gravity_effort(PPR, q)], rel=1e-9, abs=1e-12)

    # a bad description is refused with the reason; the old arm stays
    floating = edit(PPR_URDF, lambda root: joint(root, 'theta3').set('type', 'floating'))
    (result,) = set_parameters(executor, 'urdf/urdf_dynamics', rig.peer,
                               {'robot_description': floating})
    assert not result.successful and "joint 'theta3': type floating" in result.reason
    assert node.get_parameter('robot_description').value == PPR_URDF
    _, (term,), _ = rig.send([joint_state(T0 + 3 * MS, q, qd)])['urdf']
    assert term.acceleration_estimated and list(term.joint_names) == NAMES

    # another arm (its joint names with it, atomically): a new stream of its joints
    order = list(reversed(ARM6_JOINTS))
    result = rig.set_atomically('urdf', robot_description=ARM6, joint_names=order,
                                gravity=[0.0, 0.0, -9.81])
    assert result.successful, result.reason
    rig.ends['urdf'].pub.publish(joint_state(T0 + 4 * MS, q, qd))      # PPR names: missing
    q6, qd6 = np.linspace(0.1, 0.6, 6), np.linspace(-0.3, 0.3, 6)
    efforts, (first, second), gravity = rig.send(
        [joint_state(T0 + 5 * MS, q6, qd6, names=order),
         joint_state(T0 + 6 * MS, q6, qd6 + 0.001, names=order)])['urdf']
    assert not first.acceleration_estimated and second.acceleration_estimated
    assert list(first.joint_names) == order and list(efforts[0].name) == order
    arm = rigid_body.RigidBodyArm(ARM6, order)
    assert list(first.effort) == pytest.approx(list(arm.inverse_dynamics(q6, qd6, np.zeros(6))),
                                               rel=1e-12, abs=1e-12)
    assert list(second.acceleration) == pytest.approx([1.0] * 6, rel=1e-6)
    assert node.counts['rejected: missing joint'] == 1
    dynamics = rig.compute('urdf', q6, qd6, np.zeros(6))
    assert dynamics.success and list(dynamics.terms.joint_names) == order

    # the description alone, with joint names of the old arm: refused (they are not its joints)
    (result,) = set_parameters(executor, 'urdf/urdf_dynamics', rig.peer,
                               {'robot_description': PPR_URDF})
    assert not result.successful and 'joint_names' in result.reason


# --------------------------------------------------------------------------------------------
# Properties: any input, never an exception, always an answer
# --------------------------------------------------------------------------------------------

def test_handlers_answer_any_input(ros_context):
    from hypothesis import given, HealthCheck, settings, strategies as st
    node = urdf_node(ros_context, description=ARM6)
    value = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                      st.sampled_from([0.0, 1e200, -1e308, math.pi]))
    names = st.lists(st.sampled_from(list(ARM6_JOINTS) + ['mount', 'x', '']), max_size=8)
    array = st.lists(value, max_size=8)

    @settings(max_examples=150, deadline=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(names=names, position=array, velocity=array, points=st.lists(
        st.tuples(array, array, array), max_size=4), sec=st.integers(0, 2**31 - 1))
    def check(names, position, velocity, points, sec):
        counts = dict(node.counts)
        msg = JointState(name=names, position=position, velocity=velocity)
        msg.header.stamp = Time(sec=sec)
        node._handle_joint_state(serialize_message(msg))
        new = {key: node.counts[key] - counts.get(key, 0) for key in node.counts}
        assert new.get('accepted', 0) + new.get('rejected', 0) == 1
        request = ComputeTrajectoryEfforts.Request(trajectory=JointTrajectory(
            joint_names=names, points=[JointTrajectoryPoint(positions=p, velocities=v,
                                                            accelerations=a)
                                       for p, v, a in points]))
        answer = node._compute_trajectory_efforts(request, ComputeTrajectoryEfforts.Response())
        assert answer.message
        if answer.success:
            assert all(math.isfinite(e) for p in answer.trajectory.points for e in p.effort)
            assert all(len(p.effort) == 6 for p in answer.trajectory.points)
        else:
            assert answer.trajectory.points == []
        answer = node._compute_dynamics(ComputeDynamics.Request(
            position=position, velocity=velocity, acceleration=velocity),
            ComputeDynamics.Response())
        assert answer.message and (not answer.success or all(map(math.isfinite,
                                                                 answer.terms.effort)))
    try:
        check()
    finally:
        node.destroy_node()


# --------------------------------------------------------------------------------------------
# The installed executable
# --------------------------------------------------------------------------------------------

def arm6_process(tmp_path, namespace: str):
    """Start the installed urdf_dynamics_node on the 6-joint arm, its description from a file."""
    import yaml
    from kinodyn.tools.processes import NodeProcess
    params = tmp_path / 'arm6.yaml'      # a block scalar: the fixture's comments hold ': '
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'robot_description': ARM6}}}))
    return NodeProcess(['urdf_dynamics_node'], params_file=str(params),
                       ros_args=['-r', f'__ns:={namespace}'], log_path=str(tmp_path / 'node.log'))


def test_node_process_serves_a_description_from_a_file(executor, ros_context, tmp_path):
    process = arm6_process(tmp_path, '/proc')
    try:
        peer = Node('urdf_process_test', context=ros_context)
        executor.add_node(peer)
        client = peer.create_client(ComputeDynamics, '/proc/compute_dynamics',
                                    qos_profile=SERVICE_CLIENT_QOS)
        q, qd, qdd = np.linspace(-1, 1, 6), np.linspace(0.5, -0.5, 6), np.linspace(1, 2, 6)
        answer = first_call(executor, client, ComputeDynamics.Request(
            position=list(q), velocity=list(qd), acceleration=list(qdd)), timeout=30.0)
        assert answer.success, answer.message
        assert list(answer.terms.joint_names) == list(ARM6_JOINTS)
        expected = rigid_body.RigidBodyArm(ARM6).inverse_dynamics(q, qd, qdd)
        assert list(answer.terms.effort) == pytest.approx(list(expected), rel=1e-12, abs=1e-12)
    finally:
        code = process.stop(timeout=10.0)
    output = process.output()
    assert code == 0, output
    assert 'Traceback' not in output and "ready: robot 'arm6', 6 joints" in output, output


@pytest.mark.timeout(90)
def test_node_process_stops_cleanly_on_sigint_while_it_streams(executor, ros_context, tmp_path):
    # (the outputs go through the publishers' own handle calls, rclpy_compat.publisher_calls)
    import signal
    import time
    process = arm6_process(tmp_path, '/streaming')
    try:
        peer = Node('urdf_streaming_test', context=ros_context)
        executor.add_node(peer)
        received = dict.fromkeys(('joint_efforts', 'dynamics_terms', 'gravity_efforts'), 0)
        for topic, kind in zip(received, (JointState, DynamicsTerms, Float64MultiArray)):
            peer.create_subscription(kind, f'/streaming/{topic}',
                                     lambda _, topic=topic: received.update(
                                         {topic: received[topic] + 1}), TOPIC_QOS, raw=True)
        states = peer.create_publisher(JointState, '/streaming/joint_states', TOPIC_QOS)
        assert spin_until(executor, lambda: states.get_subscription_count() == 1, timeout=30.0)
        k, signalled = 0, None
        deadline = time.monotonic() + 40.0
        while process.poll() is None and time.monotonic() < deadline:
            q = [0.1 * math.sin(0.01 * k + j) for j in range(len(ARM6_JOINTS))]
            states.publish(joint_state(T0 + k * MS, q, [0.2] * len(ARM6_JOINTS),
                                       names=ARM6_JOINTS))
            k += 1
            executor.spin_once(timeout_sec=0.0005)
            if signalled is None and min(received.values()) >= 200:
                process.signal_group(signal.SIGINT)      # while states keep coming
                signalled = k
        assert signalled is not None, f'outputs received: {received}'
        code = process.wait(10.0)
    finally:
        process.stop(timeout=5.0)
    output = process.output()
    assert code == 0, output
    assert 'Traceback' not in output, output


@pytest.mark.parametrize('ros_args, reason', [
    ([], 'robot_description: empty'),
    (['-p', 'robot_description:=' + edit(PPR_URDF, lambda root: joint(root, 'theta3').set(
        'type', 'floating'))], "joint 'theta3': type floating"),
    (['-p', f'robot_description:={PPR_URDF}', '-p', 'joint_names:=[d1, d2]'],
     "joint_names lacks ['theta3']"),
], ids=['no description', 'floating joint', 'a subset of the joints'])
def test_node_process_refuses_with_exit_code_2(tmp_path, ros_args, reason):
    from kinodyn.tools.processes import NodeProcess
    process = NodeProcess(['urdf_dynamics_node'], ros_args=ros_args,
                          log_path=str(tmp_path / 'node.log'))
    code, output = exit_of(process)
    assert code == 2, output
    assert 'invalid parameters' in output and reason in output, output
    assert 'Traceback' not in output, output
