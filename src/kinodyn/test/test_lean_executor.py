# SPDX-License-Identifier: Apache-2.0
"""
kinodyn.ros.rclpy_compat.LeanExecutor: the nodes behave on the lean wait loop as on rclpy's.

The node tests elsewhere spin on rclpy's SingleThreadedExecutor (conftest's ``executor``, also
the lean loop's fallback). Here a selection of them runs again, unchanged, with ``executor`` a
LeanExecutor carrying the node and its peer nodes (their clients, subscriptions, parameter
calls): the stream, both dynamics services and the trajectory service, the parameter services
with run-time changes accepted and refused, the IK services, both simulators' timers and
commands, and the /diagnostics timers. Then what the loop itself does, on both executors where
both can: QoS events, entities that come and go while it spins, queued messages taken in one
wake-up, the outputs built only for subscribers (a subscriber that appears mid-stream), the
fallback.
The background group: test_executors.py; stop signals at any moment: test_stop_signals.py
(the installed nodes spin on this loop).
"""
import threading
import time

from helpers import call, configuration, declared_ppr_params, in_order, spin_until, tangent
from kinodyn.core import ppr
from kinodyn.nodes.dynamics_node import PUBLISHED
from kinodyn.nodes.ppr_dynamics_node import PPRDynamicsNode
from kinodyn.ros import rclpy_compat
from kinodyn.ros.executors import BackgroundGroupExecutor
from kinodyn.ros.qos import SERVICE_CLIENT_QOS, TOPIC_QOS
from kinodyn.ros.rclpy_compat import lean_executor, LeanExecutor
import numpy as np
import pinocchio as pin
import pytest
from rcl_interfaces.srv import (DescribeParameters, GetParameters, GetParameterTypes,
                                ListParameters, SetParameters, SetParametersAtomically)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
# The same tests as on rclpy's executor (their fixtures resolve ``executor`` to this module's).
from test_ppr_node import (make_rig, rig,  # noqa: F401 - fixtures
                           test_a_burst_is_answered_state_by_state_in_order,
                           test_bad_parameter_changes_are_refused_and_the_old_values_stay,
                           test_compute_dynamics_is_exact,
                           test_parameter_changes_at_run_time_are_applied)
from test_ppr_sim_node import test_gravity_compensation_holds_still  # noqa: F401
from test_rrp_node import (ik,  # noqa: F401 - a fixture
                           test_parameter_change_at_run_time_is_used,
                           test_two_branches_round_trip_through_compute_fk)
from test_stack import (diagnostics,  # noqa: F401 - a fixture
                        test_dynamics_node_reports_counts_and_warns_on_rejections)
from test_urdf_dynamics_node import (  # noqa: F401
    ARM6, pair, test_a_description_change_restarts_the_stream_and_a_bad_one_is_refused,
    test_arm6_stream_matches_pinocchio, test_trajectory_efforts_agree_with_ppr_dynamics,
    urdf_node)
from test_urdf_sim_node import (probe,  # noqa: F401 - a fixture
                                test_commands_by_name_saturation_and_bad_commands,
                                test_panda_states_name_every_joint_and_the_mimic_follows)

LOOPS = ('lean', 'rclpy')


def destroy(executor) -> None:
    for node in executor.get_nodes():
        executor.remove_node(node)
        node.destroy_node()
    executor.shutdown()


@pytest.fixture
def executor(ros_context):
    """Yield a LeanExecutor on ``ros_context``; its nodes are destroyed afterwards."""
    assert rclpy_compat.LEAN_SUPPORTED              # rclpy 7.1.6, as pinned
    lean = LeanExecutor(context=ros_context)
    yield lean
    destroy(lean)


@pytest.fixture(params=LOOPS)
def loop(request, ros_context):
    """Yield each executor in turn: the lean loop, then rclpy's SingleThreadedExecutor."""
    chosen = (LeanExecutor(context=ros_context) if request.param == 'lean'
              else SingleThreadedExecutor(context=ros_context))
    yield chosen
    destroy(chosen)


def state(k: int, names=('d1', 'd2', 'theta3')) -> JointState:
    msg = JointState(name=list(names), position=[0.1 * k, 0.2, 0.3], velocity=[0.0] * 3)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 100, k * 1_000_000
    return msg


def test_outputs_are_built_only_for_subscribers_and_a_new_one_gets_the_next_state(
        loop, ros_context):
    node = PPRDynamicsNode(context=ros_context)
    peer = Node('outputs_peer', context=ros_context)
    loop.add_node(node)
    loop.add_node(peer)
    states = peer.create_publisher(JointState, 'joint_states', TOPIC_QOS)
    gravity, efforts = [], []
    peer.create_subscription(Float64MultiArray, 'gravity_efforts', gravity.append, TOPIC_QOS)
    assert spin_until(loop, lambda: states.get_subscription_count() == 1
                      and node._gravity_pub.get_subscription_count() == 1)
    for k in range(5):
        states.publish(state(k))
        assert spin_until(loop, lambda: len(gravity) == k + 1)
    # G(q) alone was computed (the core's closed form, called here directly)
    for k, msg in enumerate(gravity):
        assert tuple(msg.data) == ppr.gravity_effort(declared_ppr_params(), state(k).position)
    counts = node.counts
    assert counts['accepted'] == 5 and counts[PUBLISHED['gravity_efforts']] == 5
    assert counts[PUBLISHED['joint_efforts']] == counts[PUBLISHED['dynamics_terms']] == 0
    # A subscriber appears mid-stream: once the node sees it, the next state's output reaches it.
    peer.create_subscription(JointState, 'joint_efforts', efforts.append, TOPIC_QOS)
    assert spin_until(loop, lambda: node._effort_pub.get_subscription_count() == 1)
    states.publish(state(5))
    assert spin_until(loop, lambda: len(efforts) == 1 and len(gravity) == 6)
    assert efforts[0].header.stamp.nanosec == 5_000_000
    assert list(efforts[0].position) == list(state(5).position)
    assert counts[PUBLISHED['joint_efforts']] == 1 and counts[PUBLISHED['gravity_efforts']] == 6
    report = dict(node._report(1.0)[2])
    assert {report[PUBLISHED[t]] for t in PUBLISHED} == {1, 0, 6}


ARM6_NAMES = ['wrist', 'turret', 'slide', 'shoulder', 'elbow', 'boom']


def urdf_with_one_output(executor, ros_context, namespace, topic, msg_type):
    """Return urdf_dynamics on ARM6, a joint_states publisher and what ``topic`` received."""
    node = urdf_node(ros_context, namespace, ARM6, joint_names=ARM6_NAMES)
    peer = Node(f'{namespace}_peer', context=ros_context)
    executor.add_node(node)
    executor.add_node(peer)
    states = peer.create_publisher(JointState, f'/{namespace}/joint_states', TOPIC_QOS)
    received = []
    peer.create_subscription(msg_type, f'/{namespace}/{topic}', received.append, TOPIC_QOS)
    output = next(p for p in node.publishers if p.topic_name == f'/{namespace}/{topic}')
    assert spin_until(executor, lambda: states.get_subscription_count() == 1
                      and output.get_subscription_count() == 1)
    return node, states, received


def test_urdf_dynamics_with_only_gravity_subscribed_gives_pinocchios_gravity(
        executor, ros_context):
    names = ARM6_NAMES
    node, states, gravity = urdf_with_one_output(executor, ros_context, 'arm6',
                                                 'gravity_efforts', Float64MultiArray)
    model = pin.buildModelFromXML(ARM6)
    data = model.createData()
    q = [0.3, -0.2, 0.1, 0.5, -0.4, 0.2]
    # a velocity that overflows the velocity terms: not built, so the state is accepted
    states.publish(JointState(name=names, position=q, velocity=[1e200] * 6))
    assert spin_until(executor, lambda: gravity)
    exact = in_order(model, names, pin.computeGeneralizedGravity(
        model, data, configuration(model, names, q)))
    assert list(gravity[0].data) == pytest.approx(exact, rel=1e-12, abs=1e-12)
    assert node.counts['accepted'] == 1 and node.counts[PUBLISHED['gravity_efforts']] == 1


def test_urdf_dynamics_with_only_efforts_subscribed_gives_pinocchios_rnea(executor, ros_context):
    names = ARM6_NAMES
    node, states, efforts = urdf_with_one_output(executor, ros_context, 'arm6e',
                                                 'joint_efforts', JointState)
    model = pin.buildModelFromXML(ARM6)
    data = model.createData()
    q, qd = [0.3, -0.2, 0.1, 0.5, -0.4, 0.2], [0.5, -1.0, 0.2, 0.3, 0.8, -0.6]
    states.publish(JointState(name=names, position=q, velocity=qd))
    assert spin_until(executor, lambda: efforts)
    # (the first state of a stream: q̈ = 0)
    exact = in_order(model, names, pin.rnea(model, data, configuration(model, names, q),
                                            tangent(model, names, qd), np.zeros(model.nv)))
    assert list(efforts[0].effort) == pytest.approx(exact, rel=1e-12, abs=1e-12)
    # a velocity that overflows τ: refused, nothing published
    states.publish(JointState(name=names, position=q, velocity=[1e200] * 6))
    assert spin_until(executor, lambda: node.counts['rejected'] == 1)
    assert len(efforts) == 1 and node.counts[PUBLISHED['joint_efforts']] == 1
    assert node.counts[PUBLISHED['dynamics_terms']] == node.counts[
        PUBLISHED['gravity_efforts']] == 0


def test_qos_events_reach_their_callbacks(loop, ros_context):
    """A best-effort publisher to a reliable subscription: the incompatible-QoS event."""
    node = Node('events_node', context=ros_context)
    loop.add_node(node)
    events = []
    node.create_subscription(
        JointState, 'qos_topic', lambda msg: None, TOPIC_QOS,
        event_callbacks=SubscriptionEventCallbacks(incompatible_qos=events.append))
    spin_until(loop, lambda: False, 0.2)
    peer = Node('events_peer', context=ros_context)
    peer.create_publisher(JointState, 'qos_topic', QoSProfile(
        depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    assert spin_until(loop, lambda: events, timeout=10.0)
    assert events[0].total_count >= 1
    peer.destroy_node()


def test_entities_that_come_and_go_while_spinning(loop, ros_context):
    node = Node('changing_node', context=ros_context)
    loop.add_node(node)
    publisher = node.create_publisher(JointState, 'changing', TOPIC_QOS)
    fired, received, guarded = [], [], []
    timer = node.create_timer(0.01, lambda: fired.append(time.monotonic()))
    assert spin_until(loop, lambda: len(fired) >= 3)
    subscription = node.create_subscription(JointState, 'changing', received.append, TOPIC_QOS)
    assert spin_until(loop, lambda: publisher.get_subscription_count() == 1)
    publisher.publish(state(1))
    assert spin_until(loop, lambda: len(received) == 1)
    guard = node.create_guard_condition(lambda: guarded.append(1))
    guard.trigger()
    assert spin_until(loop, lambda: guarded == [1])
    # gone: a cancelled timer and a destroyed subscription call nothing any more
    timer.cancel()
    node.destroy_subscription(subscription)
    spin_until(loop, lambda: False, 0.05)
    count = len(fired)
    publisher.publish(state(2))
    spin_until(loop, lambda: False, 0.3)
    assert len(fired) == count and len(received) == 1


def test_queued_messages_are_taken_in_one_wake_up(executor, ros_context):
    node = Node('queued_node', context=ros_context)
    executor.add_node(node)
    received = []
    node.create_subscription(JointState, 'queued', received.append, TOPIC_QOS)
    publisher = node.create_publisher(JointState, 'queued', TOPIC_QOS)
    assert spin_until(executor, lambda: publisher.get_subscription_count() == 1)
    for k in range(5):
        publisher.publish(state(k))
    time.sleep(0.5)                       # all five are queued before the wake-up
    executor.spin_once(timeout_sec=1.0)
    assert [m.header.stamp.nanosec for m in received] == [k * 1_000_000 for k in range(5)]


def test_a_wake_up_takes_at_most_its_bounds_whatever_the_callback_takes(executor,
                                                                        ros_context):
    """64 messages a wake-up (a QueuedTaker in the callback takes nothing more), or 10 ms."""
    node = Node('bounded_node', context=ros_context)
    executor.add_node(node)
    deep = QoSProfile(depth=300, reliability=ReliabilityPolicy.RELIABLE)
    received, slow = [], []
    takers = {}

    def callback(msg):          # as the dynamics nodes take on rclpy's executor
        received.append(msg)
        while takers['fast'].take() is not None:
            received.append(None)

    takers['fast'] = rclpy_compat.QueuedTaker(
        node.create_subscription(JointState, 'bounded', callback, deep))
    node.create_subscription(JointState, 'slow', lambda msg: (slow.append(msg),
                                                              time.sleep(0.004)), deep)
    publishers = [node.create_publisher(JointState, topic, deep) for topic in ('bounded', 'slow')]
    assert spin_until(executor, lambda: all(p.get_subscription_count() == 1
                                            for p in publishers))
    for k in range(200):
        publishers[0].publish(state(k))
    for k in range(10):
        publishers[1].publish(state(k))
    time.sleep(0.5)                       # all are queued before the wake-up
    executor.spin_once(timeout_sec=1.0)
    # (64 at most, fewer when 10 ms have passed first on a busy machine; none by the taker)
    assert 1 <= len(received) <= rclpy_compat.MAX_TAKES_PER_WAKE and None not in received
    assert 1 <= len(slow) <= 3            # 4 ms each, 10 ms per wake-up (TAKE_BUDGET_NS)
    assert rclpy_compat.TAKE_BUDGET_NS == 10_000_000
    # the next wake-ups take the rest, each within its bounds
    assert spin_until(executor, lambda: len(received) == 200 and len(slow) == 10)
    assert None not in received


def test_a_coroutine_callback_is_refused(executor, ros_context):
    node = Node('coroutine_node', context=ros_context)
    executor.add_node(node)

    async def callback():
        pass

    node.create_timer(0.01, callback)
    with pytest.raises(TypeError, match='plain callbacks'):
        executor.spin_once(timeout_sec=0.1)


def test_lean_executor_falls_back_to_rclpys_without_its_api(ros_context, monkeypatch):
    node = Node('fallback_node', context=ros_context)
    group = MutuallyExclusiveCallbackGroup()
    try:
        assert type(lean_executor(node)) is LeanExecutor
        monkeypatch.setattr(rclpy_compat, 'LEAN_SUPPORTED', False)
        plain, background = lean_executor(node), lean_executor(node, group)
        assert type(plain) is SingleThreadedExecutor
        assert type(background) is BackgroundGroupExecutor
        for each in (plain, background):
            each.shutdown()
    finally:
        node.destroy_node()


def test_a_parameter_override_reaches_the_node(executor, ros_context):
    """use_sim_time set at run time makes rclpy create a /clock subscription: it is served."""
    node = Node('sim_time_node', context=ros_context)
    executor.add_node(node)
    peer = Node('clock_peer', context=ros_context)
    from rosgraph_msgs.msg import Clock
    clock = peer.create_publisher(Clock, '/clock', 10)
    node.set_parameters([Parameter('use_sim_time', value=True)])
    assert spin_until(executor, lambda: clock.get_subscription_count() >= 1)

    def now():
        clock.publish(Clock(clock=state(0).header.stamp))
        return node.get_clock().now().nanoseconds == 100 * 10**9
    assert spin_until(executor, now)
    peer.destroy_node()


def test_a_shutdown_of_the_context_ends_spin(loop, ros_context):
    """The context's shutdown wakes the wait (rclpy: ExternalShutdownException, or a return)."""
    node = Node('shutdown_node', context=ros_context)
    loop.add_node(node)
    node.create_timer(10.0, lambda: None)          # nothing to do for a long while
    ended = []

    def spin():
        try:
            loop.spin()
        except ExternalShutdownException:
            pass
        ended.append(time.monotonic())

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    time.sleep(0.3)
    shut = time.monotonic()
    ros_context.try_shutdown()
    spinner.join(5.0)
    assert ended and ended[0] - shut < 2.0


def test_every_parameter_service_answers_as_the_node_itself(loop, ros_context):
    """The six parameter services, called from a peer node, against the node's own API."""
    node = PPRDynamicsNode(context=ros_context)
    peer = Node('parameters_peer', context=ros_context)
    loop.add_node(node)
    loop.add_node(peer)

    def ask(srv_type, name, request):
        client = peer.create_client(srv_type, f'/ppr_dynamics/{name}',
                                    qos_profile=SERVICE_CLIENT_QOS)
        try:
            return call(loop, client, request)
        finally:
            peer.destroy_client(client)

    names = ['mass_a', 'a3', 'joint_names', 'max_dt']
    listed = ask(ListParameters, 'list_parameters', ListParameters.Request()).result.names
    assert set(names) <= set(listed)
    values = ask(GetParameters, 'get_parameters', GetParameters.Request(names=names)).values
    assert [parameter_value_to_python(msg) for msg in values] == [
        node.get_parameter(name).value for name in names]
    types = ask(GetParameterTypes, 'get_parameter_types',
                GetParameterTypes.Request(names=names)).types
    assert list(types) == [node.get_parameter(name).type_.value for name in names]
    described = ask(DescribeParameters, 'describe_parameters',
                    DescribeParameters.Request(names=names)).descriptors
    assert [d.description for d in described] == [
        d.description for d in node.describe_parameters(names)]
    changed = ask(SetParameters, 'set_parameters', SetParameters.Request(
        parameters=[Parameter('a3', value=0.5).to_parameter_msg()])).results
    assert [r.successful for r in changed] == [True] and node.get_parameter('a3').value == 0.5
    atomic = ask(SetParametersAtomically, 'set_parameters_atomically',
                 SetParametersAtomically.Request(parameters=[
                     Parameter('mass_a', value=3.0).to_parameter_msg(),
                     Parameter('a3', value=-1.0).to_parameter_msg()])).result
    assert not atomic.successful                      # a3 <= 0: the whole change is refused
    assert node.get_parameter('mass_a').value == 2.0 and node.get_parameter('a3').value == 0.5
