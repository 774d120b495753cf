# SPDX-License-Identifier: Apache-2.0
"""
The nodes configured from ``robot_description`` answer as the same nodes given parameters.

Also: the arm's parameters show the values read; changing one of them while a description is
set is refused; a new description is checked and applied; an empty one keeps the values in use
and makes them writable again; a description that is not the arm is refused at start-up (exit
code 2 for the installed node) and at run time.
"""
import math

from geometry_msgs.msg import Pose2D
from helpers import IK_CONFIG
from kinodyn.core import ppr, rrp, urdf_writer
from kinodyn.nodes.ppr_dynamics_node import PPRDynamicsNode
from kinodyn.nodes.ppr_sim_node import PPRSimNode
from kinodyn.nodes.rrp_ik_node import RRPIKNode
from kinodyn.ros.parameters import InvalidParameters
from kinodyn.tools.processes import NodeProcess
from kinodyn_interfaces.srv import ComputeDynamics, ComputeFK, SolveIK
import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

ARM = rrp.RRPArm(1.3, theta1_limits=(-2.0, 2.5), theta2_limits=(-1.0, 4.0),
                 d3_limits=(0.2, 2.5), joint_names=('shoulder', 'elbow', 'slide'))
PARAMS = ppr.PPRParams(1.0, 2.0, 0.7, 0.6)
PPR_NAMES = ('d1', 'lift', 'theta3')


def overrides(**values):
    return [Parameter(name, value=value) for name, value in values.items()]


def arm_parameters(arm):
    return overrides(a1=arm.a1, theta1_limits=list(arm.theta1_limits),
                     theta2_limits=list(arm.theta2_limits), d3_limits=list(arm.d3_limits),
                     joint_names=list(arm.joint_names))


def ik_answers(node, poses):
    answers = []
    for x, y, phi in poses:
        r = node._solve_ik(SolveIK.Request(pose=Pose2D(x=x, y=y, theta=phi)), SolveIK.Response())
        answers.append((r.status, r.message, [tuple(s.position) for s in r.solutions],
                        [tuple(s.name) for s in r.solutions]))
    return answers


@pytest.fixture
def nodes(ros_context):
    made = []

    def make(cls, **kwargs):
        node = cls(context=ros_context, **kwargs)
        made.append(node)
        return node
    yield make
    for node in made:
        node.destroy_node()


def test_rrp_from_a_description_answers_as_from_parameters(nodes):
    described = nodes(RRPIKNode, parameter_overrides=overrides(
        robot_description=urdf_writer.rrp_urdf(ARM)))
    given = nodes(RRPIKNode, parameter_overrides=arm_parameters(ARM))
    assert described.get_parameter('a1').value == pytest.approx(ARM.a1, abs=1e-12)
    assert described.get_parameter('joint_names').value == list(ARM.joint_names)
    assert described.get_parameter('d3_limits').value == pytest.approx(list(ARM.d3_limits))
    rng = np.random.default_rng(3)
    poses = [tuple(p) for p in rng.uniform([-3, -3, -math.pi], [3, 3, math.pi], (400, 3))]
    assert ik_answers(described, poses) == ik_answers(given, poses)
    joints = JointState(name=list(ARM.joint_names), position=[0.3, 1.9, 1.1])
    fk = [node._compute_fk(ComputeFK.Request(joint_state=joints), ComputeFK.Response())
          for node in (described, given)]
    assert fk[0].success and (fk[0].pose.x, fk[0].pose.y) == pytest.approx(
        (fk[1].pose.x, fk[1].pose.y), abs=1e-12)


def test_described_parameters_are_fixed_until_the_description_is_emptied(nodes):
    node = nodes(RRPIKNode,
                 parameter_overrides=overrides(robot_description=urdf_writer.rrp_urdf(ARM)))
    (refused,) = node.set_parameters([Parameter('a1', value=2.0)])
    assert not refused.successful and 'robot_description' in refused.reason
    assert node.get_parameter('a1').value == pytest.approx(ARM.a1)
    other = rrp.RRPArm(0.8, d3_limits=(0.0, 1.5))
    (accepted,) = node.set_parameters([Parameter('robot_description',
                                                 value=urdf_writer.rrp_urdf(other))])
    assert accepted.successful
    assert node.get_parameter('a1').value == pytest.approx(0.8)
    assert node.get_parameter('joint_names').value == list(rrp.DEFAULT_JOINT_NAMES)
    assert node._config.model.a1 == pytest.approx(0.8)
    (emptied,) = node.set_parameters([Parameter('robot_description', value='')])
    assert emptied.successful and node._config.model.a1 == pytest.approx(0.8)   # kept
    (writable,) = node.set_parameters([Parameter('a1', value=2.0)])
    assert writable.successful and node._config.model.a1 == 2.0


@pytest.mark.parametrize('text, element', [
    ('<robot name="x"><link', 'XML'),
    (urdf_writer.rrp_urdf(ARM).replace('type="prismatic"', 'type="revolute"'), 'slide'),
    (urdf_writer.ppr_urdf(PARAMS), "joint 'd1'"),             # the other arm
])
def test_a_description_that_is_not_the_arm_is_refused(nodes, text, element):
    with pytest.raises(InvalidParameters, match=element):
        nodes(RRPIKNode, parameter_overrides=overrides(robot_description=text))
    node = nodes(RRPIKNode)
    (refused,) = node.set_parameters([Parameter('robot_description', value=text)])
    assert not refused.successful and element in refused.reason
    assert node.get_parameter('robot_description').value == ''
    assert node._config.model.a1 == 1.0


def test_the_installed_node_exits_2_on_a_bad_description(tmp_path):
    log = tmp_path / 'rrp_ik.log'
    bad = urdf_writer.rrp_urdf(ARM).replace('type="prismatic"', 'type="revolute"')
    path = tmp_path / 'bad.yaml'
    path.write_text('/**:\n  ros__parameters:\n    robot_description: |\n'
                    + ''.join(f'      {line}\n' for line in bad.splitlines()))
    with NodeProcess(['rrp_ik_node'], params_file=str(IK_CONFIG),
                     ros_args=['--params-file', str(path)], log_path=str(log)) as node:
        code = node.wait(timeout=30.0)
    assert code == 2, log.read_text()
    assert "joint 'slide'" in log.read_text()


def dynamics_answer(node, q, qd, qdd):
    r = node._compute_dynamics(ComputeDynamics.Request(position=q, velocity=qd, acceleration=qdd),
                               ComputeDynamics.Response())
    t = r.terms
    return (r.success, list(t.joint_names), list(t.effort), list(t.mass_matrix),
            list(t.gravity_effort), t.kinetic_energy, t.potential_energy)


def test_ppr_dynamics_from_a_description_answers_as_from_parameters(nodes):
    text = urdf_writer.ppr_urdf(PARAMS, joint_names=PPR_NAMES)
    described = nodes(PPRDynamicsNode, parameter_overrides=overrides(robot_description=text))
    given = nodes(PPRDynamicsNode, parameter_overrides=overrides(
        mass_a=1.0, mass_b=2.0, mass_c=0.7, a3=0.6, joint_names=list(PPR_NAMES)))
    assert described.get_parameter('joint_names').value == list(PPR_NAMES)
    assert described.get_parameter('mass_c').value == pytest.approx(0.7)
    rng = np.random.default_rng(5)
    for q, qd, qdd in rng.uniform(-2, 2, (50, 3, 3)):
        a = dynamics_answer(described, list(q), list(qd), list(qdd))
        b = dynamics_answer(given, list(q), list(qd), list(qdd))
        assert a[:2] == b[:2]
        assert np.allclose(np.hstack([*a[2:5], a[5:]]), np.hstack([*b[2:5], b[5:]]),
                           rtol=1e-12, atol=1e-12)


def test_ppr_sim_from_a_description_moves_as_from_parameters(nodes):
    limits = (urdf_writer.JointLimit(-0.5, 0.5, 500.0, 20.0),
              urdf_writer.JointLimit(-1.0, 0.05, 500.0, 20.0),
              urdf_writer.JointLimit(-math.inf, math.inf, 50.0, 20.0))
    described = nodes(PPRSimNode, parameter_overrides=overrides(
        robot_description=urdf_writer.ppr_urdf(PARAMS, limits=limits)))
    given = nodes(PPRSimNode, parameter_overrides=overrides(
        mass_a=1.0, mass_b=2.0, mass_c=0.7, a3=0.6, position_lower_limits=[-0.5, -1.0, -math.inf],
        position_upper_limits=[0.5, 0.05, math.inf], effort_limits=[500.0, 500.0, 50.0],
        velocity_limits=[20.0, 20.0, 20.0]))
    assert described.get_parameter('position_upper_limits').value == pytest.approx(
        [0.5, 0.05, math.inf])
    for node in (described, given):
        node._on_effort_array(Float64MultiArray(data=[5.0, 60.0, 0.3]))   # up into the stop
        for _ in range(300):
            node._on_timer()
    assert described.simulator.q == pytest.approx(given.simulator.q, abs=1e-12)
    assert described.simulator.qd == pytest.approx(given.simulator.qd, abs=1e-12)
    assert described.simulator.q[1] == pytest.approx(0.05)            # the URDF's hard stop
