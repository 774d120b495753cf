# SPDX-License-Identifier: Apache-2.0
"""
The installed ppr_dynamics_node as its own process, on config/ppr_dynamics.yaml.

Service and topics from a client in the test process, a clean Ctrl-C, and refusal of bad
parameters.
"""
import threading
import time

from builtin_interfaces.msg import Time
from helpers import DYNAMICS_CONFIG, exit_of, first_call, spin_until, stamp_ns
from kinodyn.core import ppr
from kinodyn.nodes.ppr_parameters import DYNAMICS_PARAMETERS as PARAMETERS
from kinodyn.nodes.ppr_parameters import SIM_PARAMETERS
from kinodyn.ros.parameters import read_parameter_file
from kinodyn.ros.qos import SERVICE_CLIENT_QOS, TOPIC_QOS
from kinodyn.tools.processes import NodeProcess
from kinodyn_interfaces.srv import ComputeDynamics
import pytest
from rclpy.node import Node
from sensor_msgs.msg import JointState
import yaml

CONFIG = DYNAMICS_CONFIG
NAMES = ['d1', 'd2', 'theta3']


def yaml_parameters(node='ppr_dynamics', path=DYNAMICS_CONFIG):
    """Return what the YAML gives ``node``: the shared arm section, then the node's own one."""
    return read_parameter_file(path, node)


def joint_state(t_ns, q, qd):
    msg = JointState(name=list(NAMES), position=list(q), velocity=list(qd))
    msg.header.stamp = Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    return msg


@pytest.mark.parametrize('node, parameters', [('ppr_dynamics', PARAMETERS),
                                              ('ppr_sim', SIM_PARAMETERS)])
def test_yaml_declares_every_parameter_with_its_type(node, parameters):
    values = yaml_parameters(node)
    # one "/**" section for both nodes: each node's parameters, and only the two nodes'
    assert {spec.name for spec in parameters} <= set(values)
    assert set(values) == {spec.name for spec in (*PARAMETERS, *SIM_PARAMETERS)}
    for spec in parameters:   # 1 for a double would be refused at start-up
        assert type(values[spec.name]) is type(spec.default), spec.name
    ppr.check_params(values['mass_a'], values['mass_b'], values['mass_c'], values['a3'],
                     values['gravity'])


def test_node_process_serves_and_publishes_and_stops_cleanly(executor, ros_context, tmp_path):
    values = yaml_parameters()
    params = ppr.PPRParams.from_parameters(values)
    process = NodeProcess(['ppr_dynamics_node'], params_file=str(CONFIG),
                          log_path=str(tmp_path / 'ppr_dynamics.log'))
    try:
        peer = Node('ppr_process_test', context=ros_context)
        executor.add_node(peer)
        client = peer.create_client(ComputeDynamics, 'compute_dynamics',
                                    qos_profile=SERVICE_CLIENT_QOS)
        q, qd, qdd = (0.3, -0.1, 0.8), (0.5, -0.2, 1.1), (1.0, 2.0, -3.0)
        response = first_call(executor, client, ComputeDynamics.Request(
            position=list(q), velocity=list(qd), acceleration=list(qdd)), timeout=30.0)
        assert response.success, response.message
        assert list(response.terms.effort) == pytest.approx(
            ppr.inverse_dynamics(params, q, qd, qdd), rel=1e-12, abs=1e-12)
        assert list(response.terms.joint_names) == values['joint_names']
        assert response.terms.lagrangian == pytest.approx(ppr.lagrangian(params, q, qd),
                                                          rel=1e-12)

        efforts = []
        peer.create_subscription(JointState, 'joint_efforts', efforts.append, TOPIC_QOS)
        pub = peer.create_publisher(JointState, 'joint_states', TOPIC_QOS)
        # Handshake: the node only publishes to subscriptions it has matched; probe (at 1 s)
        # until an answer comes back, then send a stream of its own far later (a new stream).
        probe_t = 10**9
        deadline = time.monotonic() + 20.0
        while not efforts and time.monotonic() < deadline:
            pub.publish(joint_state(probe_t, q, qd))
            probe_t += 10**6
            spin_until(executor, lambda: efforts, 0.2)
        assert efforts, 'no joint_efforts from the node process'

        t0, n = 100 * 10**9, 5
        stream = [(t0 + k * 10**6, (0.1 * k, 0.2, 0.3), (1.0 * k, 0.5, -0.5)) for k in range(n)]
        stamps = {t for t, _, _ in stream}
        mine = lambda: [m for m in efforts if stamp_ns(m.header.stamp) in stamps]  # noqa: E731
        for k, (t, pos, vel) in enumerate(stream):
            pub.publish(joint_state(t, pos, vel))
            assert spin_until(executor, lambda: len(mine()) >= k + 1, 10.0)
        spin_until(executor, lambda: False, 0.3)
        received = mine()
        assert [stamp_ns(m.header.stamp) for m in received] == [t for t, _, _ in stream]
        for k, (msg, (t, pos, vel)) in enumerate(zip(received, stream)):
            qdd_k = (0.0, 0.0, 0.0) if k == 0 else (1000.0, 0.0, 0.0)   # Δv1 = 1 per 1 ms
            assert list(msg.name) == values['joint_names']
            assert tuple(msg.position) == pos and tuple(msg.velocity) == vel
            assert list(msg.effort) == pytest.approx(
                ppr.inverse_dynamics(params, pos, vel, qdd_k), rel=1e-9, abs=1e-9)
    finally:
        code = process.stop(timeout=10.0)
    output = process.output()
    assert code == 0, output
    assert 'Traceback' not in output, output
    assert 'ready' in output, output


@pytest.mark.parametrize('how', ['ros_args', 'params_file'])
def test_node_process_refuses_bad_parameters(tmp_path, how):
    if how == 'ros_args':
        kwargs = {'params_file': str(CONFIG), 'ros_args': ['-p', 'mass_b:=0.0']}
    else:
        bad = yaml.safe_load(CONFIG.read_text())
        bad['/**']['ros__parameters']['mass_b'] = 0.0
        path = tmp_path / 'bad.yaml'
        path.write_text(yaml.safe_dump(bad))
        kwargs = {'params_file': str(path)}
    process = NodeProcess(['ppr_dynamics_node'], log_path=str(tmp_path / 'node.log'), **kwargs)
    code, output = exit_of(process)
    assert code is not None, 'the node kept running with mass_b = 0'
    assert code == 2, output
    assert 'invalid parameters' in output and 'mass_b must be > 0' in output, output
    assert 'Traceback' not in output, output


@pytest.mark.parametrize('override', ['depth:=-1', 'depth:=99999999999999', 'depth:=1.5',
                                      'history:=bogus'])
def test_node_process_refuses_a_qos_override_rclpy_cannot_apply(tmp_path, override):
    process = NodeProcess(['ppr_dynamics_node'], log_path=str(tmp_path / 'node.log'),
                          params_file=str(CONFIG),
                          ros_args=['-p', f'qos_overrides./joint_states.subscription.{override}'])
    code, output = exit_of(process)
    assert code == 2, output
    assert 'invalid parameters' in output and "'joint_states'" in output, output
    assert 'qos_overrides' in output and 'Traceback' not in output, output


def test_ctrl_c_while_flooded_stops_cleanly(executor, ros_context, tmp_path):
    """
    Check SIGINT while joint states pour in gives exit 0 and no traceback.

    The callback is then mostly inside a take. Repeated, as the interrupt lands somewhere
    else each time.
    """
    peer = Node('ppr_flood_test', context=ros_context)
    executor.add_node(peer)
    efforts = []
    peer.create_subscription(JointState, 'joint_efforts', efforts.append, TOPIC_QOS)
    pub = peer.create_publisher(JointState, 'joint_states', TOPIC_QOS)
    for trial in range(4):
        process = NodeProcess(['ppr_dynamics_node'], params_file=str(CONFIG),
                              log_path=str(tmp_path / f'flood{trial}.log'))
        stop = threading.Event()

        def flood():
            k = 0
            while not stop.is_set():
                pub.publish(joint_state(10**9 + k * 10**5, (0.1, 0.2, 1e-6 * k), (0.0, 0.0, 1.0)))
                k += 1

        publisher = threading.Thread(target=flood, daemon=True)
        publisher.start()
        try:
            start = len(efforts)
            assert spin_until(executor, lambda: len(efforts) - start >= 300, 30.0), \
                'no joint_efforts from the node process'
            time.sleep(0.05 * trial)
        finally:
            code = process.stop(timeout=10.0)
            stop.set()
            publisher.join(5.0)
        output = process.output()
        assert code == 0, output
        assert 'Traceback' not in output, output
