# SPDX-License-Identifier: Apache-2.0
"""
Mimic joints and the content of real descriptions in kinodyn.core.rigid_body and kinodyn.core.urdf.

Two oracles: Pinocchio called directly on the same text loaded *without* mimic joints (every
joint independent; the mimic joint's value set from its primary, and the chain rule: the
reduced model's M = Jᵀ M J, τ = Jᵀ τ(J q̇, J q̈), with J the constant map from the independent
joints to all of them), and a two-finger gripper derived by hand (test_gripper_...).
"""
import math
from pathlib import Path
from xml.etree import ElementTree

from helpers import configuration, in_order, tangent
from kinodyn.core import rigid_body, urdf
import numpy as np
import pinocchio as pin
import pytest

FIXTURES = Path(__file__).resolve().parent / 'fixtures'
PANDA = (FIXTURES / 'panda.urdf').read_text()
# the UR5 is the description kinodyn ships (make demo's arm); fixtures/ur5.urdf links to it
UR5 = (Path(__file__).resolve().parents[1] / 'urdf' / 'ur5.urdf').read_text()
RRBOT = (FIXTURES / 'rrbot.urdf').read_text()
PANDA_JOINTS = tuple(f'fer_joint{i}' for i in range(1, 8)) + ('fer_finger_joint1',)
TOL = {'rtol': 1e-10, 'atol': 1e-10}


def with_mimic(text, multiplier, offset):
    """Return the Panda with another multiplier and offset on finger_joint2's <mimic>."""
    root = ElementTree.fromstring(text)
    (mimic,) = root.iter('mimic')
    mimic.set('multiplier', repr(multiplier))
    mimic.set('offset', repr(offset))
    return ElementTree.tostring(root, encoding='unicode')


@pytest.mark.parametrize('multiplier, offset', [(1.0, 0.0), (-0.5, 0.01)])
def test_panda_matches_pinocchio_without_mimic_joints(multiplier, offset):
    edited = (multiplier, offset) != (1.0, 0.0)
    text = with_mimic(PANDA, multiplier, offset) if edited else PANDA
    arm = rigid_body.RigidBodyArm(text)
    assert arm.joint_names == PANDA_JOINTS
    assert arm.mimics == (('fer_finger_joint2', 7, multiplier, offset),)
    full = pin.buildModelFromXML(text)           # every joint independent, as in a JointState
    data = full.createData()
    names = PANDA_JOINTS + ('fer_finger_joint2',)
    jacobian = np.vstack([np.eye(8), np.eye(8)[7] * multiplier])      # all joints <- ours
    shift = np.zeros(9)
    shift[8] = offset
    rng = np.random.default_rng(19)
    for _ in range(40):
        q, qd, qdd = rng.uniform(-1.5, 1.5, (3, 8))
        q[7] = rng.uniform(0.0, 0.04)
        pq = configuration(full, names, jacobian @ q + shift)
        pqd, pqdd = tangent(full, names, jacobian @ qd), tangent(full, names, jacobian @ qdd)
        terms = arm.dynamics_terms(q, qd, qdd)
        assert terms.non_finite() == ()
        effort = jacobian.T @ in_order(full, names, pin.rnea(full, data, pq, pqd, pqdd))
        np.testing.assert_allclose(terms.effort, effort, **TOL)
        np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), effort, **TOL)
        upper = pin.crba(full, data, pq)
        m_full = np.triu(upper) + np.triu(upper, 1).T
        index = [full.joints[full.getJointId(n)].idx_v for n in names]
        mass = jacobian.T @ m_full[np.ix_(index, index)] @ jacobian
        np.testing.assert_allclose(np.reshape(terms.mass_matrix, (8, 8)), mass, **TOL)
        np.testing.assert_allclose(arm.mass_matrix(q), mass, **TOL)
        gravity = jacobian.T @ in_order(full, names, pin.computeGeneralizedGravity(full, data,
                                                                                   pq))
        np.testing.assert_allclose(terms.gravity_effort, gravity, **TOL)
        np.testing.assert_allclose(arm.gravity_effort(q), gravity, **TOL)
        assert terms.kinetic_energy == pytest.approx(
            pin.computeKineticEnergy(full, data, pq, pqd), rel=1e-10, abs=1e-12)
        assert terms.potential_energy == pytest.approx(
            pin.computePotentialEnergy(full, data, pq), rel=1e-10, abs=1e-12)
        assert arm.mimic_positions(q) == (pytest.approx(multiplier * q[7] + offset),)
        # the forward dynamics (crba, nle and a solve here) inverts the inverse dynamics
        np.testing.assert_allclose(arm.forward_dynamics(q, qd, terms.effort), qdd, rtol=1e-8,
                                   atol=1e-8)
    qs, qds, qdds = rng.uniform(-1.0, 1.0, (3, 5, 8))
    batch = arm.inverse_dynamics_batch(qs, qds, qdds)
    for k in range(5):
        np.testing.assert_allclose(batch[k], arm.inverse_dynamics(qs[k], qds[k], qdds[k]),
                                   **TOL)


def linkage_joint(name, kind, parent, child, axis, origin='xyz="0.1 0 0.2" rpy="0.1 0.2 0.3"',
                  mimic=''):
    """Return a <joint> of the linkage below (limits of ±3, 10 N or N.m, 5 m/s or rad/s)."""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin {origin}/><axis xyz="{axis}"/>'
            f'<limit lower="-3" upper="3" effort="10" velocity="5"/>{mimic}</joint>')


def linkage(twist_parent: str) -> str:
    """Return joints swing, follower (mimics swing), slide on follower's link, twist on a link."""
    links = ''.join(
        f'<link name="{name}"><inertial><origin xyz="0.05 0.02 0.1"/><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0.001" ixz="0" iyz="0"/></inertial></link>'
        for name in 'abcd')
    joints = ''.join([
        linkage_joint('swing', 'revolute', 'base', 'a', '0 1 0'),
        linkage_joint('follower', 'revolute', 'a', 'b', '0 1 0',
                      mimic='<mimic joint="swing" multiplier="-0.8" offset="0.1"/>'),
        linkage_joint('slide', 'prismatic', 'b', 'c', '0 0 1'),
        linkage_joint('twist', 'revolute', twist_parent, 'd', '1 0 0',
                      origin='xyz="0 0.1 0.05" rpy="0.3 0 0.1"')])
    return f'<robot name="linkage"><link name="base"/>{links}{joints}</robot>'


@pytest.mark.parametrize('twist_parent', ['b', 'c'])
def test_a_mimic_joint_with_children_gives_the_same_dynamics_at_every_call(twist_parent):
    """
    Check a mimic joint that carries further joints (a gripper's linkage), call after call.

    Its child link carries two joints (twist on b), or a chain of them (twist on c).
    Pinocchio 4.1's crba adds such a tree's coupling terms to the previous call's M (its
    default convention), and misses some on a fresh model where the link carries two: M, K
    and τ were wrong, and drifted from call to call. The oracle: the chain rule on the model
    without mimic joints.
    """
    description = linkage(twist_parent)
    arm = rigid_body.RigidBodyArm(description)
    assert arm.joint_names == ('swing', 'slide', 'twist')
    full = pin.buildModelFromXML(description)
    names = ('swing', 'follower', 'slide', 'twist')
    jacobian = np.array([[1.0, 0.0, 0.0], [-0.8, 0.0, 0.0], [0.0, 1.0, 0.0],
                         [0.0, 0.0, 1.0]])                           # all joints <- ours
    shift = np.array([0.0, 0.1, 0.0, 0.0])
    rng = np.random.default_rng(7)
    for _ in range(30):
        q, qd, qdd = rng.uniform(-2.0, 2.0, (3, 3))
        data = full.createData()
        pq = configuration(full, names, jacobian @ q + shift)
        pqd, pqdd = tangent(full, names, jacobian @ qd), tangent(full, names, jacobian @ qdd)
        upper = pin.crba(full, data, pq)
        m_full = np.triu(upper) + np.triu(upper, 1).T
        index = [full.joints[full.getJointId(n)].idx_v for n in names]
        mass = jacobian.T @ m_full[np.ix_(index, index)] @ jacobian
        effort = jacobian.T @ in_order(full, names, pin.rnea(full, data, pq, pqd, pqdd))
        terms = arm.dynamics_terms(q, qd, qdd)
        np.testing.assert_allclose(np.reshape(terms.mass_matrix, (3, 3)), mass, **TOL)
        np.testing.assert_allclose(arm.mass_matrix(q), mass, **TOL)
        np.testing.assert_allclose(terms.effort, effort, **TOL)
        assert terms.kinetic_energy == pytest.approx(0.5 * qd @ mass @ qd, rel=1e-10,
                                                     abs=1e-12)
        np.testing.assert_allclose(arm.forward_dynamics(q, qd, effort), qdd, rtol=1e-8,
                                   atol=1e-8)


def test_the_mass_matrix_of_a_mimic_linkage_does_not_depend_on_gravity():
    """M from rnea's columns without gravity: the same for any gravity given (not M + G − G)."""
    rng = np.random.default_rng(8)
    arms = [rigid_body.RigidBodyArm(linkage('b'), gravity=gravity)
            for gravity in ((0.0, 0.0, -9.81), (0.0, 0.0, 1e12), (3e200, 0.0, 0.0))]
    for q in rng.uniform(-2.0, 2.0, (10, 3)):
        reference = arms[0].mass_matrix(q)
        for arm in arms[1:]:
            np.testing.assert_allclose(arm.mass_matrix(q), reference, rtol=1e-13, atol=1e-15)


GRIPPER = """<?xml version="1.0"?>
<robot name="gripper">
  <link name="base"/>
  <link name="palm">
    <inertial><origin xyz="0 0 {minus_l}"/><mass value="{m0}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <link name="left"><inertial><mass value="{m1}"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <link name="right"><inertial><mass value="{m2}"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="hinge" type="continuous">
    <parent link="base"/><child link="palm"/><axis xyz="1 0 0"/>
  </joint>
  <joint name="left_finger" type="prismatic">
    <parent link="palm"/><child link="left"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.1" effort="20" velocity="0.2"/>
  </joint>
  <joint name="right_finger" type="prismatic">
    <parent link="palm"/><child link="right"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.1" effort="20" velocity="0.2"/>
    <mimic joint="left_finger" multiplier="{k}" offset="{o}"/>
  </joint>
</robot>
"""


def test_gripper_on_a_hinge_matches_the_hand_derivation():
    """
    Check a hinge and two fingers, the right one mimicking the left, against Lagrange's equations.

    The hinge θ turns the palm about the base's x axis; the palm is a point mass m0 at L along
    the turned −z, the fingers point masses m1, m2 sliding along the turned ±y. With
    u = (0, cos θ, sin θ) and w = (0, sin θ, −cos θ) the positions are
    r0 = L w, r1 = d u (d: the left finger), r2 = −s u with s = k d + o (the right finger
    mimics the left: multiplier k, offset o), so with u̇ = θ̇ w ⊥ u:
    |ṙ0|² = L² θ̇², |ṙ1|² = ḋ² + d² θ̇², |ṙ2|² = k² ḋ² + s² θ̇², hence
    K = ½ I(d) θ̇² + ½ μ ḋ², I(d) = m0 L² + m1 d² + m2 s², μ = m1 + k² m2:
    M = diag(I, μ), no coupling term. Gravity g along −z:
    P = g (−m0 L cos θ + m1 d sin θ − m2 s sin θ).
    Lagrange, with I' = dI/dd = 2 m1 d + 2 m2 k s:
    τ_θ = I θ̈ + I' θ̇ ḋ + G_θ, G_θ = g (m0 L sin θ + (m1 d − m2 s) cos θ);
    τ_d = μ d̈ − ½ I' θ̇² + G_d, G_d = g (m1 − k m2) sin θ.
    τ_d is the generalized force of the pair: the left finger's force plus k times the right's.
    """
    m0, m1, m2, length, k, o, g = 0.7, 0.11, 0.23, 0.15, -1.5, 0.02, 9.81
    arm = rigid_body.RigidBodyArm(GRIPPER.format(m0=m0, m1=m1, m2=m2, minus_l=-length, k=k,
                                                 o=o))
    assert arm.joint_names == ('hinge', 'left_finger')
    assert arm.joint_types == ('continuous', 'prismatic')
    assert arm.continuous == (True, False)
    rng = np.random.default_rng(2)
    for _ in range(50):
        (theta, d), (w, v), qdd = rng.uniform(-2.0, 2.0, (3, 2))
        s = k * d + o
        inertia, mu = m0 * length**2 + m1 * d**2 + m2 * s**2, m1 + k * k * m2
        slope = 2 * m1 * d + 2 * m2 * k * s
        g_theta = g * (m0 * length * math.sin(theta) + (m1 * d - m2 * s) * math.cos(theta))
        g_d = g * (m1 - k * m2) * math.sin(theta)
        terms = arm.dynamics_terms((theta, d), (w, v), qdd)
        np.testing.assert_allclose(terms.mass_matrix, (inertia, 0.0, 0.0, mu), **TOL)
        np.testing.assert_allclose(terms.gravity_effort, (g_theta, g_d), **TOL)
        np.testing.assert_allclose(terms.velocity_effort, (slope * w * v, -0.5 * slope * w * w),
                                   **TOL)
        np.testing.assert_allclose(
            terms.effort, (inertia * qdd[0] + slope * w * v + g_theta,
                           mu * qdd[1] - 0.5 * slope * w * w + g_d), **TOL)
        assert terms.kinetic_energy == pytest.approx(0.5 * inertia * w * w + 0.5 * mu * v * v,
                                                     rel=1e-10, abs=1e-12)
        assert terms.potential_energy == pytest.approx(
            g * (-m0 * length * math.cos(theta) + (m1 * d - m2 * s) * math.sin(theta)),
            rel=1e-10, abs=1e-12)
        np.testing.assert_allclose(arm.forward_dynamics((theta, d), (w, v), terms.effort), qdd,
                                   rtol=1e-9, atol=1e-9)
    assert arm.mimic_positions((0.3, 0.05)) == (pytest.approx(k * 0.05 + o),)


# --------------------------------------------------------------------------------------------
# What real descriptions carry
# --------------------------------------------------------------------------------------------

FOREIGN = ('ros2_control', 'gazebo', 'transmission')


def stripped(text: str) -> str:
    """Return ``text`` without what only other tools read: a bare kinematic and inertial tree."""
    root = ElementTree.fromstring(text)
    for element in [e for e in root if e.tag in FOREIGN + ('material',)]:
        root.remove(element)
    for link in root.findall('link'):
        for element in [e for e in link if e.tag in ('visual', 'collision')]:
            link.remove(element)
    for joint in root.findall('joint'):
        for element in [e for e in joint if e.tag in ('dynamics', 'safety_controller')]:
            joint.remove(element)
    return ElementTree.tostring(root, encoding='unicode')


@pytest.mark.parametrize('text', [UR5, PANDA, RRBOT], ids=['ur5', 'panda', 'rrbot'])
def test_real_descriptions_give_the_dynamics_of_their_bare_tree(text):
    """Check xacro output as robot_state_publisher gets it: the others' elements are ignored."""
    root = ElementTree.fromstring(text)
    tags = {element.tag for element in root.iter()}
    meshes = [m.get('filename') for m in root.iter('mesh')]
    assert any(m.startswith('package://') for m in meshes)      # never opened: no such paths
    assert FOREIGN[1] in tags and FOREIGN[2] in tags and 'dynamics' in tags
    assert any(link.find('inertial') is None for link in root.findall('link'))
    arm, bare = rigid_body.RigidBodyArm(text), rigid_body.RigidBodyArm(stripped(text))
    assert arm.joint_names == bare.joint_names and arm.mimics == bare.mimics
    rng = np.random.default_rng(5)
    q, qd, qdd = rng.uniform(-1.0, 1.0, (3, arm.n))
    mine, theirs = arm.dynamics_terms(q, qd, qdd), bare.dynamics_terms(q, qd, qdd)
    for field in mine._fields:
        np.testing.assert_array_equal(getattr(mine, field), getattr(theirs, field), field)


def test_the_joints_of_a_real_description_keep_their_limits_and_dynamics():
    joints = {joint.name: joint for joint in urdf.arm_joints(PANDA)}
    assert len(joints) == 9
    four = joints['fer_joint4']
    assert (four.kind, four.lower, four.upper, four.effort, four.velocity) == (
        'revolute', -3.0718, -0.0698, 87.0, 2.175)
    assert (four.damping, four.friction, four.mimic) == (0.003, 0.2, None)
    assert joints['fer_finger_joint2'].mimic == urdf.Mimic('fer_finger_joint1', 1.0, 0.0)
    # rrbot's continuous joints have no <limit>: no position, effort or velocity limit given
    hinge = {joint.name: joint for joint in urdf.arm_joints(RRBOT)}['joint1']
    assert (hinge.kind, hinge.lower, hinge.upper, hinge.effort, hinge.velocity,
            hinge.damping) == ('continuous', -math.inf, math.inf, math.inf, math.inf, 0.7)
    assert [name for name, _ in urdf.moving_joints(UR5)] == list(
        rigid_body.RigidBodyArm(UR5).joint_names)


def dressed(text: str) -> str:
    """Return an arm's URDF with what xacro output adds for other tools, as in real files."""
    root = ElementTree.fromstring(text)
    for joint in root.findall('joint'):
        if joint.get('type') != 'fixed':
            ElementTree.SubElement(joint, 'dynamics', damping='0.5', friction='0.1')
            ElementTree.SubElement(joint, 'safety_controller', k_position='20',
                                   k_velocity='0', soft_lower_limit='-1', soft_upper_limit='1')
    link = root.findall('link')[-1]
    visual = ElementTree.SubElement(link, 'visual')
    ElementTree.SubElement(ElementTree.SubElement(visual, 'geometry'), 'mesh',
                           filename='package://no_such_package/meshes/link.dae')
    collision = ElementTree.SubElement(link, 'collision')
    ElementTree.SubElement(ElementTree.SubElement(collision, 'geometry'), 'mesh',
                           filename='file:///no/such/file.stl')
    ElementTree.SubElement(root, 'link', name='camera_optical_frame')     # no <inertial>
    frame = ElementTree.SubElement(root, 'joint', name='camera_optical_joint', type='fixed')
    ElementTree.SubElement(frame, 'parent', link=link.get('name'))
    ElementTree.SubElement(frame, 'child', link='camera_optical_frame')
    control = ElementTree.SubElement(root, 'ros2_control', name='System', type='system')
    ElementTree.SubElement(ElementTree.SubElement(control, 'hardware'), 'plugin').text = 'mock'
    for name in [j.get('name') for j in root.findall('joint') if j.get('type') != 'fixed']:
        ElementTree.SubElement(ElementTree.SubElement(control, 'joint', name=name),
                               'command_interface', name='effort')
        transmission = ElementTree.SubElement(root, 'transmission', name=f'{name}_tran')
        ElementTree.SubElement(transmission, 'joint', name=name)
    ElementTree.SubElement(ElementTree.SubElement(root, 'gazebo'), 'plugin', name='gz',
                           filename='libgz_ros2_control-system.so')
    body = ElementTree.tostring(root, encoding='unicode')
    return ('<?xml version="1.0" encoding="utf-8"?>\n<!-- autogenerated by xacro: comment -->\n'
            + body.replace('<robot ', '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" ', 1))


def test_the_arms_readers_accept_a_dressed_description():
    """Check kinodyn.core.urdf reads the RRP and PPR arms from xacro-shaped files as bare ones."""
    shipped_dir = Path(__file__).resolve().parents[1] / 'urdf'
    for name, read in (('rrp_arm.urdf', urdf.rrp_parameters_from_urdf),
                       ('ppr_arm.urdf', urdf.ppr_parameters_from_urdf)):
        text = (shipped_dir / name).read_text()
        assert 'ros2_control' in dressed(text) and 'camera_optical_frame' in dressed(text)
        assert read(dressed(text)) == read(text), name
        assert urdf.moving_joints(dressed(text)) == urdf.moving_joints(text)
