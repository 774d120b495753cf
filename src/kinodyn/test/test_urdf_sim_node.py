# SPDX-License-Identifier: Apache-2.0
"""
The urdf_sim node in-process: what it publishes, the commands, the refusals, and the closed loop.

The closed loop is the one a user builds: urdf_dynamics turns urdf_sim's joint_states into
gravity_efforts, remapped onto urdf_sim's effort_commands. On the UR5 fixture (real geometry
and masses), started far from hanging down and at rest (initial_effort = G(q0), asked of
Pinocchio directly), the arm must hold still while the commands keep coming, and fall once
they are zero, so that the hold is the commands' doing.
"""
import math
from pathlib import Path
import re
from xml.etree import ElementTree

from helpers import set_parameters, spin_until, stamp_ns
from kinodyn.core import rigid_body
from kinodyn.nodes.urdf_dynamics_node import URDFDynamicsNode
from kinodyn.nodes.urdf_sim_node import URDFSimNode
from kinodyn.ros.parameters import InvalidParameters
from kinodyn.ros.qos import TOPIC_QOS
from kinodyn_interfaces.msg import DynamicsTerms
import numpy as np
import pinocchio as pin
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

FIXTURES = Path(__file__).resolve().parent / 'fixtures'
# the UR5 is the description kinodyn ships (make demo's arm); fixtures/ur5.urdf links to it
UR5 = (Path(__file__).resolve().parents[1] / 'urdf' / 'ur5.urdf').read_text()
PANDA = (FIXTURES / 'panda.urdf').read_text()
RRBOT = (FIXTURES / 'rrbot.urdf').read_text()
PANDA_Q0 = [0.0, -0.3, 0.0, -2.0, 0.0, 2.0, 0.8, 0.02]
# far from hanging down: upper arm raised, forearm and wrist reaching out
UR5_Q0 = [0.3, -0.6, 0.8, -1.0, -1.2, 0.5]


def sim_node(ros_context, description, **parameters):
    return URDFSimNode(context=ros_context, parameter_overrides=[
        Parameter('robot_description', value=description),
        *[Parameter(name, value=value) for name, value in parameters.items()]])


@pytest.fixture
def probe(executor, ros_context):
    """Return a node recording joint_states and publishing both kinds of command."""
    node = Node('urdf_sim_probe', context=ros_context)
    node.states = []
    node.create_subscription(JointState, 'joint_states', node.states.append, TOPIC_QOS)
    node.commands = node.create_publisher(Float64MultiArray, 'effort_commands', TOPIC_QOS)
    node.named = node.create_publisher(JointState, 'joint_effort_commands', TOPIC_QOS)
    executor.add_node(node)
    return node


def gravity_of(description, names, q):
    """G(q) by Pinocchio called directly (no mimic joint in these descriptions)."""
    model = pin.buildModelFromXML(description)
    config = pin.neutral(model)
    for name, value in zip(names, q):
        config[model.joints[model.getJointId(name)].idx_q] = value
    g = pin.computeGeneralizedGravity(model, model.createData(), config)
    return [float(g[model.joints[model.getJointId(name)].idx_v]) for name in names]


def test_panda_states_name_every_joint_and_the_mimic_follows(executor, ros_context, probe):
    sim = sim_node(ros_context, PANDA, initial_position=PANDA_Q0,
                   initial_velocity=[0.0] * 7 + [0.01])
    executor.add_node(sim)
    states = probe.states
    assert spin_until(executor, lambda: len(states) >= 60, timeout=20.0)
    names = list(states[0].name)
    assert names == [f'fer_joint{i}' for i in range(1, 8)] + ['fer_finger_joint1',
                                                              'fer_finger_joint2']
    stamps = [stamp_ns(m.header.stamp) for m in states]
    assert all(b - a == 2_000_000 for a, b in zip(stamps, stamps[1:]))       # 500 Hz, sim time
    for msg in states:
        assert len(msg.position) == len(msg.velocity) == len(msg.effort) == 9
        assert msg.position[8] == msg.position[7] and msg.velocity[8] == msg.velocity[7]
        assert msg.effort[8] == 0.0
    assert states[0].position[7] > 0.02     # the fingers open at 0.01 m/s, damped
    assert sim.counts['refused steps'] == 0


def test_commands_by_name_saturation_and_bad_commands(executor, ros_context, probe):
    sim = sim_node(ros_context, PANDA, initial_position=PANDA_Q0)
    executor.add_node(sim)
    states = probe.states
    assert spin_until(executor, lambda: len(states) >= 5, timeout=20.0)
    # by name, in any order, other joints ignored; 200 N.m on joint 1 saturates at its 87
    order = [f'fer_joint{i}' for i in range(7, 0, -1)] + ['fer_finger_joint2', 'gripper',
                                                          'fer_finger_joint1']
    probe.named.publish(JointState(name=order, effort=[7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 200.0,
                                                       50.0, 9.0, 1.5]))
    expected = [87.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 1.5, 0.0]
    assert spin_until(executor, lambda: list(states[-1].effort) == expected, 10.0)
    assert sim.counts['saturated'] == 1
    for bad in ([1.0] * 7, [1.0] * 9, [math.nan] + [0.0] * 7):     # 9: the mimic is no joint
        probe.commands.publish(Float64MultiArray(data=bad))
    probe.named.publish(JointState(name=order[:7], effort=[0.0] * 7))      # fingers missing
    count = len(states)
    assert spin_until(executor, lambda: sim.counts['commands rejected'] == 4, 10.0)
    assert spin_until(executor, lambda: len(states) >= count + 20, timeout=10.0)
    assert all(list(m.effort) == expected for m in states[count:])         # still held
    probe.commands.publish(Float64MultiArray(data=[0.0] * 8))
    assert spin_until(executor, lambda: list(states[-1].effort) == [0.0] * 9, 10.0)


def test_run_time_changes_keep_the_state_or_are_refused(executor, ros_context, probe):
    sim = sim_node(ros_context, RRBOT, initial_position=[2.5, -0.4])
    executor.add_node(sim)
    states = probe.states
    assert spin_until(executor, lambda: len(states) >= 20, timeout=20.0)
    for changes, reason in [({'gravity': [0.0, -9.81]}, 'gravity must be 3 finite'),
                            ({'robot_description': UR5}, 'read-only'),
                            ({'initial_position': [0.0, 0.0]}, 'read-only')]:
        (result,) = set_parameters(executor, 'urdf_sim', probe, changes)
        assert not result.successful and reason in result.reason, (changes, result.reason)
    changes = {'damping': False, 'gravity': [0.0, 0.0, 0.0]}
    results = set_parameters(executor, 'urdf_sim', probe, changes)
    assert all(result.successful for result in results)
    count = len(states)
    assert spin_until(executor, lambda: len(states) >= count + 30, timeout=20.0)
    # no gravity, no damping: from here on the kinetic energy stays what it was
    arm = sim._applied.arm
    kinetic = [arm.dynamics_terms(m.position, m.velocity, (0.0, 0.0)).kinetic_energy
               for m in states[count + 2:]]
    assert kinetic[0] > 0.01 and max(kinetic) - min(kinetic) < 1e-9 * kinetic[0]


def test_urdf_dynamics_ignores_the_mimic_joint_of_a_state(executor, ros_context, probe):
    """Check a JointState with the mimic finger in it (as urdf_sim sends): its value is ignored."""
    dynamics = URDFDynamicsNode(context=ros_context, parameter_overrides=[
        Parameter('robot_description', value=PANDA)])
    executor.add_node(dynamics)
    terms = []
    probe.create_subscription(DynamicsTerms, 'dynamics_terms', terms.append, TOPIC_QOS)
    states = probe.create_publisher(JointState, 'joint_states', TOPIC_QOS)
    names = [f'fer_joint{i}' for i in range(1, 8)] + ['fer_finger_joint1', 'fer_finger_joint2']
    assert spin_until(executor, lambda: states.get_subscription_count() > 0, timeout=10.0)
    for k, finger2 in enumerate((0.02, 0.5, -3.0)):        # its own value: ignored
        msg = JointState(name=names, position=PANDA_Q0 + [finger2], velocity=[0.1] * 9)
        msg.header.stamp.sec = 1 + k
        states.publish(msg)
        assert spin_until(executor, lambda: len(terms) > k, timeout=10.0)
    arm = rigid_body.RigidBodyArm(PANDA)
    expected = arm.dynamics_terms(PANDA_Q0, [0.1] * 8, [0.0] * 8)
    for msg in terms:
        assert list(msg.joint_names) == names[:8]
        assert list(msg.gravity_effort) == pytest.approx(expected.gravity_effort, abs=1e-12)
        assert msg.potential_energy == pytest.approx(expected.potential_energy, abs=1e-12)
        assert msg.kinetic_energy == pytest.approx(expected.kinetic_energy, abs=1e-12)


def _massless_joint2(root):
    for link in root.findall('link'):
        if link.get('name') in ('link3', 'hokuyo_link', 'camera_link'):
            link.remove(link.find('inertial'))


@pytest.mark.parametrize('description, parameters, reason', [
    (PANDA, {'joint_names': [f'fer_joint{i}' for i in range(1, 8)] + ['fer_finger_joint2']},
     "joint_names names ['fer_finger_joint2']: a mimic joint"),
    (PANDA, {'initial_position': [0.0] * 9}, 'initial_position must be 8 finite values'),
    (RRBOT, {'initial_effort': [math.inf, 0.0]}, 'initial_effort must be 2 finite values'),
    (UR5.replace('type="revolute"', 'type="floating"', 1), {}, 'type floating'),
    ('', {}, 'robot_description: empty'),
], ids=['mimic joint named', 'initial_position length', 'initial_effort not finite',
        'floating joint', 'no description'])
def test_refusals_at_start_up(ros_context, description, parameters, reason):
    with pytest.raises(InvalidParameters, match=re.escape(reason)):
        sim_node(ros_context, description, **parameters)


def test_a_joint_that_moves_no_mass_is_refused(ros_context):
    root = ElementTree.fromstring(RRBOT)
    _massless_joint2(root)
    with pytest.raises(InvalidParameters, match="joint 'joint2' moves .almost. no mass"):
        sim_node(ros_context, ElementTree.tostring(root, encoding='unicode'))


def test_gravity_compensation_closes_the_loop_and_holds_the_ur5(executor, ros_context, probe):
    """
    Check urdf_dynamics' gravity_efforts remapped onto urdf_sim's effort_commands hold a UR5.

    From the first command on: at least one command per two states, and for 5 s of simulated
    time the arm stays within 1 mrad per joint and its flange (tool0) within 1 mm. Then the
    commands stop (urdf_dynamics leaves) and zero is commanded: within 1 s it falls > 0.05 rad.
    """
    names = ['shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
             'wrist_2_joint', 'wrist_3_joint']
    hold = gravity_of(UR5, names, UR5_Q0)
    assert max(abs(v) for v in hold) > 10.0           # a pose that needs holding
    sim = sim_node(ros_context, UR5, initial_position=UR5_Q0, initial_effort=hold)
    dynamics = URDFDynamicsNode(context=ros_context, cli_args=[
        '--ros-args', '-r', 'gravity_efforts:=effort_commands'],
        parameter_overrides=[Parameter('robot_description', value=UR5)])
    states, accepted = [], []      # and the commands the simulator had accepted by each

    def record(msg):
        states.append(msg)
        accepted.append(sim.counts['commands accepted'])

    probe.create_subscription(JointState, 'joint_states', record, TOPIC_QOS)
    for node in (sim, dynamics):
        executor.add_node(node)
    assert spin_until(executor, lambda: accepted and accepted[-1] > 0, timeout=20.0)
    first = len(states) - 1
    start = stamp_ns(states[first].header.stamp)
    assert spin_until(executor, lambda: stamp_ns(states[-1].header.stamp) - start >= 5e9,
                      timeout=60.0)
    window = list(zip(states[first:], accepted[first:]))
    counts = [count for _, count in window]
    assert len(window) >= 2501
    # at least one command per two states, from the first command on
    assert all(b - a >= 1 for a, b in zip(counts, counts[2:])), min(
        b - a for a, b in zip(counts, counts[2:]))
    assert counts[-1] - counts[0] >= (len(counts) - 1) // 2
    model = pin.buildModelFromXML(UR5)
    data = model.createData()
    tool = model.getFrameId('tool0')

    def flange(q):
        config = pin.neutral(model)
        for name, value in zip(names, q):
            config[model.joints[model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(model, data, config)
        return data.oMf[tool].translation.copy()

    target = flange(UR5_Q0)
    for msg, _ in window[::50]:
        assert list(msg.name[:6]) == names
        assert max(abs(a - b) for a, b in zip(msg.position, UR5_Q0)) <= 1e-3
        assert np.linalg.norm(flange(msg.position) - target) <= 1e-3
    # without compensation: zero commanded, the arm falls
    executor.remove_node(dynamics)
    dynamics.destroy_node()
    probe.commands.publish(Float64MultiArray(data=[0.0] * 6))
    assert spin_until(executor, lambda: list(states[-1].effort) == [0.0] * 6, timeout=10.0)
    released = stamp_ns(states[-1].header.stamp)
    assert spin_until(executor, lambda: stamp_ns(states[-1].header.stamp) - released >= 1e9,
                      timeout=20.0)
    fallen = max(abs(a - b) for a, b in zip(states[-1].position, UR5_Q0))
    assert fallen > 0.05, fallen


@pytest.mark.timeout(60)
def test_the_executable_on_the_shipped_config_stops_on_sigterm(executor, probe, tmp_path):
    import signal
    import yaml
    from helpers import CONFIG_DIR
    from kinodyn.tools.processes import NodeProcess
    params = tmp_path / 'panda.yaml'      # a block scalar: the fixture's comments hold ': '
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'robot_description': PANDA}}}))
    process = NodeProcess(['urdf_sim_node'], params_file=str(CONFIG_DIR / 'urdf_sim.yaml'),
                          ros_args=['--params-file', str(params)],
                          log_path=str(tmp_path / 'node.log'))
    try:
        assert spin_until(executor, lambda: len(probe.states) >= 20, timeout=30.0)
        assert len(probe.states[-1].name) == 9
    finally:
        code = process.stop(timeout=10.0, sig=signal.SIGTERM)
    output = process.output()
    assert code == 0, output
    assert 'Traceback' not in output and "ready: robot 'fer'" in output, output
    assert 'joint states published' in output, output
