# SPDX-License-Identifier: Apache-2.0
"""
The ppr_dynamics node in-process, talking to a peer through real topics and services.

The node and the peer (publisher, subscribers, clients) run on one SingleThreadedExecutor.

Accuracy of the efforts on a smooth trajectory. The efforts are linear in q̈ at fixed (q, q̇):
τ(q, q̇, q̈ + e) − τ(q, q̇, q̈) = M(q) e. With given velocities the node's q̈ is the backward
difference of q̇ over the stamps, h = Δt:  e = −(h/2) q⃛ + O(h²), so per joint i

    |Δτ_i| <= Σ_j |M_ij(q)| · ((h/2)·max|q⃛_j| + (h²/6)·max|q⁗_j|)            (bound A)

Without velocities q̇ is also differenced: |Δq̇_j| <= (h/2) max|q̈_j| + (h²/6) max|q⃛_j| and
q̈ is the second difference, |e_j| <= h max|q⃛_j| + (7/12) h² max|q⁗_j|; the velocity term
mC a3 (cos θ3, −sin θ3) θ̇3² adds mC a3 (2|θ̇3| + |Δθ̇3|)·|Δθ̇3| to F1 and F2     (bound B)

At 1 kHz (h = 1 ms) on the trajectory below that is about 5e-3 N·m for τ3 and 2e-2 N for F1.
"""
import math
import random
import time

from builtin_interfaces.msg import Time
from helpers import call, declared_ppr_params, set_parameters, Sinusoid, spin_until, stamp_ns
from kinodyn.core import ppr
from kinodyn.nodes.ppr_dynamics_node import PPRDynamicsNode
from kinodyn.ros.parameters import InvalidParameters
from kinodyn.ros.qos import SERVICE_CLIENT_QOS, TOPIC_QOS
from kinodyn.ros.rclpy_compat import LeanExecutor
from kinodyn_interfaces.msg import DynamicsTerms
from kinodyn_interfaces.srv import ComputeDynamics
import numpy as np
import pytest
from rcl_interfaces.msg import Log
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

NAMES = ['d1', 'd2', 'theta3']
MS = 1_000_000
T0 = 1000 * 10**9                                  # the trajectory clock starts at 1000 s
DEFAULT = declared_ppr_params()
ZERO3 = (0.0, 0.0, 0.0)


def joint_state(t_ns, q, qd=None, names=NAMES, frame_id='', effort=()):
    msg = JointState(name=list(names), position=[float(x) for x in q],
                     velocity=[] if qd is None else [float(x) for x in qd],
                     effort=list(effort))
    msg.header.stamp = Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    msg.header.frame_id = frame_id
    return msg


def v3(x):
    return (x, 2.0 * x, 3.0 * x)


class Rig:
    """The node under test and a peer node on one executor, with every endpoint matched."""

    def __init__(self, executor, context, overrides):
        self.executor = executor
        self.node = PPRDynamicsNode(
            context=context,
            parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
        self.peer = Node('ppr_dynamics_peer', context=context)
        self.pub = self.peer.create_publisher(JointState, 'joint_states', TOPIC_QOS)
        self.efforts, self.terms, self.warnings = [], [], []
        subs = [self.peer.create_subscription(JointState, 'joint_efforts',
                                              self.efforts.append, TOPIC_QOS),
                self.peer.create_subscription(DynamicsTerms, 'dynamics_terms',
                                              self.terms.append, TOPIC_QOS)]
        self.peer.create_subscription(
            Log, '/rosout', self._on_log,
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.client = self.peer.create_client(ComputeDynamics, 'compute_dynamics',
                                              qos_profile=SERVICE_CLIENT_QOS)
        executor.add_node(self.node)
        executor.add_node(self.peer)
        outputs = [p for p in self.node.publishers
                   if p.topic_name in ('/joint_efforts', '/dynamics_terms')]
        assert len(outputs) == 2
        assert spin_until(executor, lambda: (
            self.pub.get_subscription_count() >= 1
            and all(s.get_publisher_count() >= 1 for s in subs)
            and all(p.get_subscription_count() >= 1 for p in outputs))), 'endpoints not matched'

    def _on_log(self, msg: Log):
        if msg.name == 'ppr_dynamics' and msg.level == Log.WARN:
            self.warnings.append(msg.msg)

    def send(self, msgs, window: int = 5):
        """
        Publish valid states and return the new outputs.

        Never more than ``window`` states ahead of their outputs (so no queue exceeds depth
        10); wait for one output per state on each topic; return the new outputs.
        """
        e0, t0 = len(self.efforts), len(self.terms)
        for i, msg in enumerate(msgs):
            self.pub.publish(msg)
            ahead = i + 1 - window
            assert spin_until(self.executor, lambda: (len(self.efforts) - e0 >= ahead
                                                      and len(self.terms) - t0 >= ahead))
        n = len(msgs)
        assert spin_until(self.executor, lambda: (len(self.efforts) - e0 >= n
                                                  and len(self.terms) - t0 >= n)), \
            f'{len(self.efforts) - e0} efforts, {len(self.terms) - t0} terms for {n} states'
        return self.efforts[e0:], self.terms[t0:]

    def settle(self, seconds: float = 0.3):
        """Spin a while, so that any extra (wrong) output would arrive."""
        spin_until(self.executor, lambda: False, seconds)

    def compute(self, position, velocity, acceleration):
        request = ComputeDynamics.Request(position=list(position), velocity=list(velocity),
                                          acceleration=list(acceleration))
        return call(self.executor, self.client, request)

    def set_params(self, **values):
        return set_parameters(self.executor, 'ppr_dynamics', self.peer, values)


@pytest.fixture
def make_rig(executor, ros_context):
    return lambda **overrides: Rig(executor, ros_context, overrides)


@pytest.fixture
def rig(make_rig):
    return make_rig()


def check_terms_match_core(p, terms: DynamicsTerms, q, qd, qdd):
    """Every field of a DynamicsTerms equals the math core at the state it reports."""
    assert list(terms.position) == list(q) and list(terms.velocity) == pytest.approx(qd, abs=0)
    assert list(terms.acceleration) == pytest.approx(qdd, abs=0)
    assert list(terms.effort) == pytest.approx(ppr.inverse_dynamics(p, q, qd, qdd),
                                               rel=1e-12, abs=1e-12)
    assert list(terms.mass_matrix) == pytest.approx(
        [x for row in ppr.mass_matrix(p, q) for x in row], rel=1e-15, abs=0)
    assert list(terms.velocity_effort) == pytest.approx(ppr.velocity_effort(p, q, qd), abs=1e-15)
    assert list(terms.gravity_effort) == pytest.approx(ppr.gravity_effort(p, q), abs=1e-15)
    k, pe = ppr.kinetic_energy(p, q, qd), ppr.potential_energy(p, q)
    assert terms.kinetic_energy == pytest.approx(k, rel=1e-12, abs=1e-15)
    assert terms.potential_energy == pytest.approx(pe, rel=1e-12, abs=1e-15)
    assert terms.lagrangian == pytest.approx(k - pe, rel=1e-12, abs=1e-12)
    assert terms.lagrangian == pytest.approx(terms.kinetic_energy - terms.potential_energy,
                                             rel=1e-15, abs=1e-15)


# --- a 1 kHz trajectory ----------------------------------------------------------------------

def test_trajectory_with_velocities_matches_inverse_dynamics(rig):
    """
    Check the efforts are within bound A of the exact inverse dynamics.

    Shuffled joint order, extra joints (one with a NaN, ignored), frame_id copied, one
    output per state on each topic, efforts within bound A of the exact inverse dynamics.
    """
    shuffle = random.Random(7)
    n, h = 500, 1e-3
    states, msgs = [], []
    for k in range(n):
        t = k * h
        q, qd, qdd = Sinusoid.at(t), Sinusoid.at(t, 1), Sinusoid.at(t, 2)
        states.append((T0 + k * MS, tuple(q), tuple(qd), tuple(qdd)))
        order = NAMES + ['gripper', 'wrist']
        shuffle.shuffle(order)
        pos = dict(zip(NAMES, q), gripper=0.01, wrist=-0.5)
        vel = dict(zip(NAMES, qd), gripper=0.0, wrist=math.nan if k % 50 == 3 else 0.2)
        msgs.append(joint_state(T0 + k * MS, [pos[j] for j in order], [vel[j] for j in order],
                                names=order, frame_id='base_link'))
    efforts, terms = rig.send(msgs)
    rig.settle()
    assert len(rig.efforts) == n and len(rig.terms) == n          # exactly one each, no extra
    assert [stamp_ns(m.header.stamp) for m in efforts] == [s[0] for s in states]
    assert [stamp_ns(m.header.stamp) for m in terms] == [s[0] for s in states]

    a_bound = (h / 2) * Sinusoid.bound(3) + (h * h / 6) * Sinusoid.bound(4)
    worst = 0.0
    for k, ((_, q, qd, qdd), eff, term) in enumerate(zip(states, efforts, terms)):
        assert list(eff.name) == NAMES and list(term.joint_names) == NAMES
        assert eff.header.frame_id == 'base_link' and term.header.frame_id == 'base_link'
        assert tuple(eff.position) == q and tuple(eff.velocity) == qd   # used as given
        assert list(eff.effort) == list(term.effort)
        check_terms_match_core(DEFAULT, term, q, qd, tuple(term.acceleration))
        exact = np.array(ppr.inverse_dynamics(DEFAULT, q, qd, qdd))
        if k == 0:
            assert not term.acceleration_estimated and tuple(term.acceleration) == ZERO3
            assert list(eff.effort) == pytest.approx(ppr.inverse_dynamics(DEFAULT, q, qd, ZERO3),
                                                     abs=1e-12)
            continue
        assert term.acceleration_estimated
        assert np.all(np.abs(np.array(term.acceleration) - qdd) <= a_bound + 1e-9)
        bound = np.abs(np.array(ppr.mass_matrix(DEFAULT, q))) @ a_bound + 1e-9   # bound A
        error = np.abs(np.array(eff.effort) - exact)
        assert np.all(error <= bound), (k, error, bound)
        worst = max(worst, float((error / bound).max()))
    # the bound is the leading error term, not a loose guess: it is nearly reached
    assert worst > 0.5


def test_a_burst_is_answered_state_by_state_in_order(rig):
    """
    Check states published back to back each get their own outputs, in order.

    States published back to back (9, within the queue depth) are taken in one wake-up: each
    gets its own outputs, in order, with the stream's estimates.
    """
    msgs = [joint_state(T0 + k * MS, Sinusoid.at(k * 1e-3), Sinusoid.at(k * 1e-3, 1))
            for k in range(9)]
    subscription = rig.node._joint_states
    callbacks, callback = [], subscription.callback
    subscription.callback = lambda msg, info: (callbacks.append(msg), callback(msg, info))
    for msg in msgs:
        rig.pub.publish(msg)
    assert spin_until(rig.executor, lambda: len(rig.efforts) >= 9 and len(rig.terms) >= 9)
    rig.settle()
    if isinstance(rig.executor, LeanExecutor):
        assert len(callbacks) == 9       # the lean loop takes the queued states, a callback each
    else:
        assert len(callbacks) < 9        # the callback took the queued states itself
    assert [stamp_ns(m.header.stamp) for m in rig.efforts] == [T0 + k * MS for k in range(9)]
    assert [m.acceleration_estimated for m in rig.terms] == [False] + [True] * 8
    for msg, eff, term in zip(msgs, rig.efforts, rig.terms):
        assert tuple(eff.position) == tuple(msg.position)
        check_terms_match_core(DEFAULT, term, tuple(msg.position), tuple(msg.velocity),
                               tuple(term.acceleration))


def test_trajectory_without_velocities_differences_positions(rig):
    """Velocities omitted: q̇ from positions, q̈ from two previous samples (bound B)."""
    n, h = 300, 1e-3
    states = [(T0 + k * MS, tuple(Sinusoid.at(k * h)), tuple(Sinusoid.at(k * h, 1)),
               tuple(Sinusoid.at(k * h, 2)))
              for k in range(n)]
    efforts, terms = rig.send([joint_state(t, q) for t, q, _, _ in states])
    rig.settle()
    assert len(rig.efforts) == n and len(rig.terms) == n
    assert [stamp_ns(m.header.stamp) for m in efforts] == [s[0] for s in states]

    v_bound = (h / 2) * Sinusoid.bound(2) + (h * h / 6) * Sinusoid.bound(3) + 1e-9
    a_bound = h * Sinusoid.bound(3) + (7 / 12) * h * h * Sinusoid.bound(4) + 1e-6
    mc_a3 = DEFAULT.mass_c * DEFAULT.a3
    for k, ((_, q, qd, qdd), eff, term) in enumerate(zip(states, efforts, terms)):
        v = np.array(eff.velocity)
        assert tuple(eff.position) == q and list(term.velocity) == list(eff.velocity)
        check_terms_match_core(DEFAULT, term, q, tuple(v), tuple(term.acceleration))
        if k == 0:
            assert tuple(v) == ZERO3 and tuple(term.acceleration) == ZERO3
            assert not term.acceleration_estimated
            continue
        assert np.all(np.abs(v - qd) <= v_bound), (k, v - qd)
        if k == 1:
            assert tuple(term.acceleration) == ZERO3 and not term.acceleration_estimated
            continue
        assert term.acceleration_estimated
        assert np.all(np.abs(np.array(term.acceleration) - qdd) <= a_bound)
        dv3 = v_bound[2]
        velocity_part = mc_a3 * (2 * abs(qd[2]) + dv3) * dv3
        bound = np.abs(np.array(ppr.mass_matrix(DEFAULT, q))) @ a_bound + \
            np.array([velocity_part, velocity_part, 0.0]) + 1e-9
        error = np.abs(np.array(eff.effort) - ppr.inverse_dynamics(DEFAULT, q, qd, qdd))
        assert np.all(error <= bound), (k, error, bound)


# --- stream rules ----------------------------------------------------------------------------

def test_gaps_and_non_increasing_stamps_restart_the_stream(rig):
    q = (0.1, -0.2, 0.3)
    t = [T0, T0 + MS, T0 + MS + 200 * MS, T0 + 2 * MS + 200 * MS]
    t += [t[-1], t[-1] - 5 * MS, t[-1] - 4 * MS]
    v = [v3(x) for x in (1.0, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5)]
    expected = [None, 1000.0, None, 500.0, None, None, 500.0]   # q̈ / (1, 2, 3) or new stream
    _, terms = rig.send([joint_state(ti, q, vi) for ti, vi in zip(t, v)], window=0)
    for term, a in zip(terms, expected):
        if a is None:
            assert not term.acceleration_estimated and tuple(term.acceleration) == ZERO3
        else:
            assert term.acceleration_estimated
            assert list(term.acceleration) == pytest.approx(v3(a), rel=1e-9)
    # max_dt changed at run time: a 200 ms gap now continues the stream
    assert [r.successful for r in rig.set_params(max_dt=0.5)] == [True]
    _, (term,) = rig.send([joint_state(t[-1] + 200 * MS, q, v3(5.5))], window=0)
    assert term.acceleration_estimated
    assert list(term.acceleration) == pytest.approx(v3(1.0 / 0.2), rel=1e-9)
    rig.settle()
    assert len(rig.efforts) == len(rig.terms) == len(t) + 1


def test_zero_stamp_uses_the_arrival_time(make_rig):
    rig = make_rig(max_dt=10.0)
    clock = rig.node.get_clock()
    q = (0.0, 0.0, 0.0)
    before = clock.now().nanoseconds
    _, (first,) = rig.send([joint_state(0, q, v3(1.0), frame_id='f')], window=0)
    spin_until(rig.executor, lambda: False, 0.05)
    _, (second,) = rig.send([joint_state(0, q, v3(2.0), frame_id='f')], window=0)
    after = clock.now().nanoseconds
    t1, t2 = stamp_ns(first.header.stamp), stamp_ns(second.header.stamp)
    assert before <= t1 < t2 <= after
    assert t2 - t1 >= 40 * MS
    assert first.header.frame_id == 'f' and second.header.frame_id == 'f'
    assert stamp_ns(rig.efforts[1].header.stamp) == t2
    assert not first.acceleration_estimated
    assert second.acceleration_estimated
    assert list(second.acceleration) == pytest.approx(v3(1e9 / (t2 - t1)), rel=1e-9)


# --- bad input -------------------------------------------------------------------------------

def bad_states(t_ns):
    """
    Return every kind of message the node must reject, stamped ``t_ns``.

    Their values would change the next estimate if they were used.
    """
    q, v = (0.1, 0.2, 0.3), v3(50.0)
    nan, inf = math.nan, math.inf
    msgs = {
        'missing joint': joint_state(t_ns, q, v, names=['d1', 'd2', 'gripper']),
        'joint listed twice': joint_state(t_ns, q + (0.4,), v + (1.0,), names=NAMES + ['d1']),
        'position length': joint_state(t_ns, q[:2], v),
        'velocity length': joint_state(t_ns, q, v + (1.0,)),
        'effort length': joint_state(t_ns, q, v, effort=[1.0]),
        'no positions': joint_state(t_ns, (), None, names=NAMES),
        'NaN position': joint_state(t_ns, (0.1, nan, 0.3), v),
        'inf position': joint_state(t_ns, (0.1, 0.2, inf), v),
        'NaN velocity': joint_state(t_ns, q, (nan, 1.0, 1.0)),
        '-inf velocity': joint_state(t_ns, q, (1.0, 1.0, -inf)),
    }
    # velocities present but empty positions: JointState allows empty arrays, we need q
    msgs['no positions'].velocity = [1.0, 2.0, 3.0]
    return msgs


def test_bad_messages_are_rejected_without_touching_the_stream(rig):
    q = (0.1, 0.2, 0.3)
    kinds = list(bad_states(0))
    started = time.monotonic()
    rig.send([joint_state(T0, q, v3(0.0))], window=0)
    # valid, bad, valid, bad, ...: each valid output proves the bad one before it was taken
    # (one publisher, reliable: in order) and rejected without a restart or a difference.
    offsets = [MS // 2, -50 * MS, 300 * MS]      # would shift Δt, go backwards, open a gap
    for k, kind in enumerate(kinds, start=1):
        previous = T0 + (k - 1) * MS
        rig.pub.publish(bad_states(previous + offsets[k % 3])[kind])
        (_, (term,)) = rig.send([joint_state(T0 + k * MS, q, v3(float(k)))], window=0)
        assert term.acceleration_estimated, kind
        assert list(term.acceleration) == pytest.approx(v3(1000.0), rel=1e-9), kind
        assert stamp_ns(term.header.stamp) == T0 + k * MS
    elapsed = time.monotonic() - started
    rig.settle()
    assert len(rig.efforts) == len(rig.terms) == len(kinds) + 1    # nothing for the bad ones
    # the node still answers
    response = rig.compute(q, ZERO3, ZERO3)
    assert response.success
    # a throttled warning (at most one a second) says why
    assert spin_until(rig.executor, lambda: rig.warnings)
    assert 'rejected' in rig.warnings[0] and 'missing' in rig.warnings[0], rig.warnings
    assert len(rig.warnings) <= math.ceil(elapsed) + 1 < len(kinds), (elapsed, rig.warnings)


# --- the service -----------------------------------------------------------------------------

def test_compute_dynamics_is_exact(rig):
    rng = np.random.default_rng(3)
    for q, qd, qdd in rng.uniform(-3, 3, (40, 3, 3)):
        q, qd, qdd = tuple(q), tuple(qd), tuple(qdd)
        response = rig.compute(q, qd, qdd)
        assert response.success and response.message == 'ok'
        terms = response.terms
        assert not terms.acceleration_estimated
        assert list(terms.joint_names) == NAMES
        assert stamp_ns(terms.header.stamp) == 0
        check_terms_match_core(DEFAULT, terms, q, qd, qdd)
        assert tuple(terms.effort) == ppr.dynamics_terms(DEFAULT, q, qd, qdd).effort


@pytest.mark.parametrize('field', ['position', 'velocity', 'acceleration'])
@pytest.mark.parametrize('value', [math.nan, math.inf, -math.inf])
def test_compute_dynamics_refuses_non_finite_input(rig, field, value):
    state = {'position': [0.1, 0.2, 0.3], 'velocity': [0.0] * 3, 'acceleration': [0.0] * 3}
    state[field][2] = value
    response = rig.compute(state['position'], state['velocity'], state['acceleration'])
    assert not response.success
    assert field in response.message and 'theta3' in response.message
    assert 'not finite' in response.message
    assert rig.compute((0.1, 0.2, 0.3), ZERO3, ZERO3).success     # still answers


# --- parameters ------------------------------------------------------------------------------

def test_parameter_changes_at_run_time_are_applied(rig):
    q, qd = (0.1, 0.2, 0.7), (0.3, -0.4, 1.5)
    old = rig.compute(q, qd, ZERO3).terms.effort
    results = rig.set_params(mass_c=1.0, a3=0.5, gravity=3.0)
    assert [r.successful for r in results] == [True, True, True]
    new = ppr.PPRParams(2.0, 1.5, 1.0, 0.5, 3.0)
    assert rig.node.get_parameter('a3').value == 0.5
    terms = rig.compute(q, qd, ZERO3).terms
    check_terms_match_core(new, terms, q, qd, ZERO3)
    assert not np.allclose(terms.effort, old)
    (eff,), _ = rig.send([joint_state(T0, q, qd)], window=0)
    assert list(eff.effort) == pytest.approx(ppr.inverse_dynamics(new, q, qd, ZERO3), abs=1e-12)

    # new joint names: old names are now missing joints; the stream starts again
    assert [r.successful for r in rig.set_params(joint_names=['j1', 'j2', 'j3'])] == [True]
    rig.pub.publish(joint_state(T0 + MS, q, qd))                      # rejected
    (eff,), (term,) = rig.send([joint_state(T0 + 2 * MS, q, qd, names=['j3', 'j1', 'j2'])],
                               window=0)
    assert list(eff.name) == ['j1', 'j2', 'j3'] and list(term.joint_names) == ['j1', 'j2', 'j3']
    assert tuple(eff.position) == (q[1], q[2], q[0])
    assert not term.acceleration_estimated                            # a new stream
    rig.settle()
    assert len(rig.efforts) == 2


@pytest.mark.parametrize('values', [
    {'mass_b': 0.0}, {'mass_a': -1.0}, {'mass_c': -0.5}, {'mass_c': math.nan},
    {'a3': 0.0}, {'a3': math.inf}, {'gravity': math.nan},
    {'mass_a': 3},                                   # an integer for a double: wrong type
    {'joint_names': ['d1', 'd2']}, {'joint_names': ['d1', 'd1', 'd2']},
    {'joint_names': ['d1', '', 'd2']}, {'joint_names': ['a', 'b', 'c', 'd']},
    {'max_dt': 0.0}, {'max_dt': -0.1}, {'max_dt': math.nan},
], ids=lambda v: ','.join(f'{k}={v[k]}' for k in v))
def test_bad_parameter_changes_are_refused_and_the_old_values_stay(rig, values):
    before = {name: rig.node.get_parameter(name).value for name in
              ('mass_a', 'mass_b', 'mass_c', 'a3', 'gravity', 'joint_names', 'max_dt')}
    (result,) = rig.set_params(**values)
    assert not result.successful and result.reason
    after = {name: rig.node.get_parameter(name).value for name in before}
    assert after == before
    q, qd, qdd = (0.1, 0.2, 0.3), (0.4, 0.5, 0.6), (0.7, 0.8, 0.9)
    check_terms_match_core(DEFAULT, rig.compute(q, qd, qdd).terms, q, qd, qdd)
    # the stream rules and names still work as before: 1 ms then a 200 ms gap (max_dt 0.1 s)
    _, terms = rig.send([joint_state(T0, q, qd), joint_state(T0 + MS, q, qd),
                         joint_state(T0 + 201 * MS, q, qd)], window=0)
    assert [t.acceleration_estimated for t in terms] == [False, True, False]


@pytest.mark.parametrize('values, reason', [
    ({'mass_b': 0.0}, 'mass_b'), ({'mass_a': -1.0}, 'mass_a'), ({'a3': -0.1}, 'a3'),
    ({'mass_c': math.nan}, 'mass_c'), ({'joint_names': ['d1', 'd2']}, 'joint_names'),
    ({'max_dt': 0.0}, 'max_dt'), ({'mass_c': 1}, 'mass_c'),
], ids=lambda v: str(v))
def test_bad_parameters_at_start_up_raise(ros_context, values, reason):
    with pytest.raises(InvalidParameters, match=reason):
        PPRDynamicsNode(context=ros_context,
                        parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
