# SPDX-License-Identifier: Apache-2.0
"""
What a robot stack meets first: QoS overrides, parameter precedence, /diagnostics, sim time.

In-process nodes on one executor, and the installed ``kinodyn diagnostics`` command.
"""
import json
import math
import subprocess
import sys

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose2D
from helpers import DYNAMICS_CONFIG, IK_CONFIG, spin_until
from kinodyn.nodes.ppr_dynamics_node import PPRDynamicsNode
from kinodyn.nodes.ppr_sim_node import PPRSimNode
from kinodyn.nodes.rrp_ik_node import RRPIKNode
from kinodyn.ros.qos import TOPIC_QOS
from kinodyn.tools.formatting import level_of
from kinodyn.tools.processes import NodeProcess
from kinodyn_interfaces.srv import SolveIK
import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

NAMES = ['d1', 'd2', 'theta3']


def state(sec=0, nanosec=0, names=NAMES):
    msg = JointState(name=list(names), position=[0.0, 0.1, 0.2], velocity=[0.0] * 3)
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    return msg


DRIVER = """
import sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('best_effort_driver')
publisher = node.create_publisher(JointState, 'joint_states',
                                  QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end:
    msg = JointState(name=['d1', 'd2', 'theta3'], position=[0.0, 0.1, 0.2], velocity=[0.0] * 3)
    msg.header.stamp.sec = 1 + int(time.monotonic() * 10) % 1000
    publisher.publish(msg)
    time.sleep(0.01)
"""


@pytest.mark.timeout(60)
@pytest.mark.parametrize('override, received', [(True, True), (False, False)])
def test_a_best_effort_driver_needs_the_qos_override(executor, ros_context, override, received):
    """Check a best-effort publisher (another process, as a driver) reaches an overridden node."""
    overrides = ([Parameter('qos_overrides./joint_states.subscription.reliability',
                            value='best_effort')] if override else [])
    node = PPRDynamicsNode(context=ros_context, parameter_overrides=overrides)
    executor.add_node(node)
    driver = subprocess.Popen([sys.executable, '-c', DRIVER, '6'], start_new_session=True)
    try:
        spin_until(executor, lambda: node.counts['accepted'] > 0, timeout=5.0)
    finally:
        driver.kill()
        driver.wait()
    assert bool(node.counts['accepted']) == received
    if override:
        assert node.get_parameter(
            'qos_overrides./joint_states.subscription.reliability').value == 'best_effort'


def test_every_policy_the_docs_name_can_be_overridden(ros_context):
    """Reliability, history, depth and durability, on a publisher and on the subscription."""
    overrides = [Parameter('qos_overrides./joint_efforts.publisher.durability',
                           value='transient_local'),
                 Parameter('qos_overrides./joint_efforts.publisher.reliability',
                           value='best_effort'),
                 Parameter('qos_overrides./joint_states.subscription.history', value='keep_all'),
                 Parameter('qos_overrides./joint_states.subscription.depth', value=7)]
    node = PPRDynamicsNode(context=ros_context, parameter_overrides=overrides)
    try:
        (efforts,) = [p for p in node.publishers if p.topic_name == '/joint_efforts']
        (states,) = [s for s in node.subscriptions if s.topic_name == '/joint_states']
        assert efforts.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert efforts.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        assert states.qos_profile.history == HistoryPolicy.KEEP_ALL
        assert states.qos_profile.depth == 7
    finally:
        node.destroy_node()


def node_with_args(context_args, make):
    context = rclpy.Context()
    rclpy.init(context=context, args=['node', '--ros-args', *context_args])
    try:
        node = make(context)
        try:
            return {name: node.get_parameter(name).value
                    for name in node._parameters if not name.startswith('qos_overrides')}
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_command_line_values_win_over_the_shipped_files():
    sim = node_with_args(['--params-file', str(DYNAMICS_CONFIG),
                          '-p', 'initial_position:=[0.0, 0.5, 0.0]', '-p', 'mass_c:=0.8'],
                         lambda context: PPRSimNode(context=context))
    assert sim['initial_position'] == [0.0, 0.5, 0.0] and sim['mass_c'] == 0.8
    dynamics = node_with_args(['--params-file', str(DYNAMICS_CONFIG), '-p', 'max_dt:=0.3'],
                              lambda context: PPRDynamicsNode(context=context))
    assert dynamics['max_dt'] == 0.3
    ik = node_with_args(['--params-file', str(IK_CONFIG), '-p', 'a1:=1.5'],
                        lambda context: RRPIKNode(context=context))
    assert ik['a1'] == 1.5
    # and a later params file wins over an earlier one, as launch passes them
    assert node_with_args(['--params-file', str(IK_CONFIG), '-p', 'a1:=1.5', '--params-file',
                           str(IK_CONFIG)], lambda context: RRPIKNode(context=context))[
        'a1'] == 1.0


@pytest.fixture
def diagnostics(executor, ros_context):
    peer = Node('diagnostics_listener', context=ros_context)
    executor.add_node(peer)
    statuses = []
    peer.create_subscription(DiagnosticArray, '/diagnostics',
                             lambda msg: statuses.extend(msg.status), TOPIC_QOS)
    return peer, statuses


def wait_status(executor, statuses, name, predicate=lambda s: True, timeout=10.0):
    found = []

    def seen():
        found[:] = [s for s in statuses if s.name == name and predicate(s)]
        return bool(found)
    assert spin_until(executor, seen, timeout=timeout), [s.name for s in statuses]
    return found[-1]


def values(status):
    return {kv.key: kv.value for kv in status.values}


def test_dynamics_node_reports_counts_and_warns_on_rejections(executor, ros_context,
                                                              diagnostics):
    peer, statuses = diagnostics
    node = PPRDynamicsNode(context=ros_context, namespace='arm1', parameter_overrides=[
        Parameter('diagnostics_period', value=0.2)])
    executor.add_node(node)
    name = '/arm1/ppr_dynamics: joint states'
    first = wait_status(executor, statuses, name)
    keys = {'accepted', 'rejected', 'lost', 'stream restarts', 'input rate [Hz]',
            'last rejection', 'rejected: missing joint'}
    assert level_of(first) == 0 and keys <= set(values(first))
    states = peer.create_publisher(JointState, '/arm1/joint_states', TOPIC_QOS)
    assert spin_until(executor, lambda: states.get_subscription_count() == 1)
    states.publish(state(1, 0, names=['d1', 'd2', 'elbow']))     # theta3 is missing
    warned = wait_status(executor, statuses, name, lambda s: level_of(s) == 1)
    assert values(warned)['rejected: missing joint'] == '1'
    assert "joint 'theta3' is missing" in values(warned)['last rejection']
    statuses.clear()
    ok = wait_status(executor, statuses, name, lambda s: level_of(s) == 0)   # next period
    assert values(ok)['rejected'] == '1'


def test_ik_node_reports_requests_by_status(executor, ros_context, diagnostics):
    _, statuses = diagnostics
    node = RRPIKNode(context=ros_context, parameter_overrides=[
        Parameter('diagnostics_period', value=0.2)])
    executor.add_node(node)
    for pose in [(1.1, 0.6, 0.0), (0.0, 3.0, 0.0), (math.nan, 0.0, 0.0)]:
        node._solve_ik(SolveIK.Request(pose=Pose2D(x=pose[0], y=pose[1], theta=pose[2])),
                       SolveIK.Response())
    warned = wait_status(executor, statuses, '/rrp_ik: inverse kinematics',
                         lambda s: level_of(s) == 1)
    assert {k: values(warned)[k] for k in ('requests', 'solved', 'unreachable',
                                           'invalid input')} == {
        'requests': '3', 'solved': '1', 'unreachable': '1', 'invalid input': '1'}


def test_sim_reports_saturation_and_real_time_factor(executor, ros_context, diagnostics):
    peer, statuses = diagnostics
    sim = PPRSimNode(context=ros_context, parameter_overrides=[
        Parameter('diagnostics_period', value=0.3)])
    executor.add_node(sim)
    name = '/ppr_sim: simulation'
    ok = wait_status(executor, statuses, name, lambda s: 'real-time factor' in values(s))
    sim._on_effort_array(Float64MultiArray(data=[1e9, 0.0, 0.0]))
    warned = wait_status(executor, statuses, name, lambda s: level_of(s) == 1)
    assert values(warned)['saturated'] == '1'
    statuses.clear()
    later = wait_status(executor, statuses, name)
    assert 0.1 < float(values(later)['real-time factor']) < 2.0, values(later)
    assert level_of(ok) == 0


def test_diagnostics_can_be_switched_off(ros_context):
    node = RRPIKNode(context=ros_context, parameter_overrides=[
        Parameter('diagnostics_period', value=0.0)])
    try:
        assert not [p for p in node.publishers if p.topic_name == '/diagnostics']
    finally:
        node.destroy_node()


def test_the_dynamics_node_runs_on_the_simulation_clock(executor, ros_context):
    sim = PPRSimNode(context=ros_context)
    dynamics = PPRDynamicsNode(context=ros_context, parameter_overrides=[
        Parameter('use_sim_time', value=True)])
    peer = Node('sim_time_peer', context=ros_context)
    for node in (sim, dynamics, peer):
        executor.add_node(node)
    clocks, efforts = [], []
    peer.create_subscription(Clock, '/clock', clocks.append, TOPIC_QOS)
    peer.create_subscription(JointState, 'joint_efforts', efforts.append, TOPIC_QOS)
    states = peer.create_publisher(JointState, 'joint_states', TOPIC_QOS)
    assert spin_until(executor, lambda: len(clocks) > 20
                      and dynamics.get_clock().now().nanoseconds)
    # a zero stamp is replaced by the node's clock: the simulation's, not the wall's
    states.publish(state())
    assert spin_until(executor, lambda: any(m.name == NAMES and m.header.stamp.sec < 1000
                                            and (m.header.stamp.sec or m.header.stamp.nanosec)
                                            for m in efforts))
    stamp = next(m.header.stamp for m in efforts if m.header.stamp.sec < 1000)
    sim_now = clocks[-1].clock
    assert abs((stamp.sec + stamp.nanosec * 1e-9) - (sim_now.sec + sim_now.nanosec * 1e-9)) < 1.0


def test_the_command_prints_live_diagnostics(tmp_path):
    with NodeProcess(['rrp_ik_node'], params_file=str(IK_CONFIG),
                     ros_args=['-p', 'diagnostics_period:=0.2'],
                     log_path=str(tmp_path / 'ik.log')):
        run = subprocess.run([sys.executable, '-m', 'kinodyn.tools.cli', 'diagnostics',
                              '--count', '2', '--json', '--timeout', '20'],
                             capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    lines = [json.loads(line) for line in run.stdout.splitlines()]
    assert len(lines) == 2 and lines[0]['name'] == '/rrp_ik: inverse kinematics'
    assert lines[0]['level_name'] == 'OK' and 'requests' in lines[0]['values']
