# SPDX-License-Identifier: Apache-2.0
"""
Descriptions (core.urdf_writer, core.urdf): Pinocchio built from each, against closed forms.

Pinocchio (``pin.buildModelFromXML``, its default gravity (0, 0, -9.81) unless the parameters say
otherwise) is the oracle: the RRP ``tool`` frame against ``rrp.forward_kinematics`` and the joint
limits against the parameters; the PPR rnea, crba, generalised gravity and energies against
``kinodyn.core.ppr``, to 1e-9. Pinocchio's potential energy is -sum(m_i g . c_i) with c_i in the
root frame, so it equals ppr's P (zero at Y0 = 0, frame 0's origin) when frame 0 is at the root's
origin, and differs by (mA + mB + mC) g h when the arm is mounted h higher. The descriptions: the
shipped files, ones generated for random parameter sets, and edited ones that are the same arm (a
renamed joint, extra fixed joints, the masses on the moving links, a mount), which must read back
as that arm; then every refusal, with the element it names.
"""
import copy
import math
from pathlib import Path
import subprocess
import sys
from xml.etree import ElementTree

from ament_index_python.packages import get_package_share_directory
from helpers import (config_arm, config_ppr_params, configuration, DYNAMICS_CONFIG,
                     IK_CONFIG, in_order, tangent)
from hypothesis import example, given, settings, strategies as st
from kinodyn.core import ppr, rrp, urdf, urdf_writer
from kinodyn.ros.parameters import read_parameter_file
import numpy as np
import pinocchio as pin
import pytest
import rclpy

TOL = {'rtol': 1e-9, 'atol': 1e-9}
SOURCE_URDF = Path(__file__).resolve().parents[1] / 'urdf'
N_STATES = 100


def shipped(name: str) -> str:
    return (SOURCE_URDF / name).read_text()


def config_ppr_names():
    return read_parameter_file(DYNAMICS_CONFIG, 'ppr_dynamics')['joint_names']


# --------------------------------------------------------------------------------------------
# Editing descriptions (ElementTree), for the variants and the refusals
# --------------------------------------------------------------------------------------------

def edit(text: str, change) -> str:
    root = ElementTree.fromstring(text)
    change(root)
    return ElementTree.tostring(root, encoding='unicode')


def element(root, tag: str, name: str):
    (found,) = [e for e in root.findall(tag) if e.get('name') == name]
    return found


def origin_of(joint) -> pin.SE3:
    origin = joint.find('origin')
    if origin is None:
        return pin.SE3.Identity()
    xyz = [float(v) for v in origin.get('xyz', '0 0 0').split()]
    rpy = [float(v) for v in origin.get('rpy', '0 0 0').split()]
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))


def set_origin(parent, placement: pin.SE3, tag: str = 'origin') -> None:
    origin = parent.find(tag)
    if origin is None:
        origin = ElementTree.SubElement(parent, tag)
    origin.set('xyz', ' '.join(repr(float(v)) for v in placement.translation))
    origin.set('rpy', ' '.join(repr(float(v)) for v in pin.rpy.matrixToRpy(placement.rotation)))


def add_fixed(root, name: str, parent: str, child: str, placement=None, new_link=True):
    if new_link:
        ElementTree.SubElement(root, 'link', name=child)
    joint = ElementTree.SubElement(root, 'joint', name=name, type='fixed')
    ElementTree.SubElement(joint, 'parent', link=parent)
    ElementTree.SubElement(joint, 'child', link=child)
    set_origin(joint, placement if placement is not None else pin.SE3.Identity())
    return joint


def insert_fixed(root, joint_name: str, placement: pin.SE3) -> None:
    """Put a fixed joint with ``placement`` before a joint, keeping the geometry."""
    joint = element(root, 'joint', joint_name)
    parent = joint.find('parent')
    mount = f'{joint_name}_mount'
    add_fixed(root, f'{joint_name}_fixed', parent.get('link'), mount, placement)
    parent.set('link', mount)
    set_origin(joint, placement.inverse() * origin_of(joint))


def rename_joint(root, old: str, new: str) -> None:
    element(root, 'joint', old).set('name', new)


def rename_link(root, old: str, new: str) -> None:
    element(root, 'link', old).set('name', new)
    for joint in root.findall('joint'):
        for end in (joint.find('parent'), joint.find('child')):
            if end.get('link') == old:
                end.set('link', new)


def remove(root, tag: str, name: str) -> None:
    root.remove(element(root, tag, name))


def random_placement(rng) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*rng.uniform(-1.2, 1.2, 3)), rng.uniform(-1.0, 1.0, 3))


# --------------------------------------------------------------------------------------------
# Pinocchio
# --------------------------------------------------------------------------------------------

def rotation_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# --------------------------------------------------------------------------------------------
# The shipped files
# --------------------------------------------------------------------------------------------

def test_shipped_files_are_the_generated_ones():
    assert shipped('rrp_arm.urdf') == urdf_writer.rrp_urdf(config_arm())
    assert shipped('ppr_arm.urdf') == urdf_writer.ppr_urdf(config_ppr_params(), config_ppr_names())


@pytest.mark.parametrize('name', ('rrp_arm.urdf', 'ppr_arm.urdf', 'ur5.urdf'))
def test_shipped_files_are_installed(name):
    installed = Path(get_package_share_directory('kinodyn')) / 'urdf' / name
    assert installed.read_text() == shipped(name)


@pytest.mark.parametrize('name', ('rrp_arm.urdf', 'ppr_arm.urdf'))
def test_shipped_files_pass_as_a_command_line_parameter(name):
    # docs/descriptions.md: -p robot_description:="$(cat FILE)"; rcl reads the value as YAML.
    text = shipped(name)
    context = rclpy.Context()
    rclpy.init(args=['rsp', '--ros-args', '-p', f'robot_description:={text}'], context=context)
    try:
        node = rclpy.create_node('rsp', context=context, start_parameter_services=False,
                                 automatically_declare_parameters_from_overrides=True)
        value = node.get_parameter('robot_description').value
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    read = (urdf.rrp_parameters_from_urdf if name.startswith('rrp')
            else urdf.ppr_parameters_from_urdf)
    assert isinstance(value, str) and read(value) == read(text)


def test_shipped_files_read_back_as_config():
    arm = config_arm()
    values = urdf.rrp_parameters_from_urdf(shipped('rrp_arm.urdf'))
    assert rrp.RRPArm.from_parameters(values) == arm
    values = urdf.ppr_parameters_from_urdf(shipped('ppr_arm.urdf'))
    assert ppr.PPRParams.from_parameters(values) == config_ppr_params()
    assert values['joint_names'] == config_ppr_names()
    assert values['position_lower_limits'] == [-10.0, -10.0, -math.inf]
    assert values['position_upper_limits'] == [10.0, 10.0, math.inf]


def test_generation_is_deterministic_and_full_precision():
    arm = rrp.RRPArm(a1=math.pi / 3, theta1_limits=(-0.1, 2 / 3), d3_limits=(0.1, 1 / 7))
    text = urdf_writer.rrp_urdf(arm)
    assert text == urdf_writer.rrp_urdf(arm)
    assert '1.5707963267948966' in text and repr(math.pi / 3) in text
    values = urdf.rrp_parameters_from_urdf(text)
    assert values['a1'] == arm.a1 and values['d3_limits'] == [0.1, 1 / 7]
    assert '1.5707963267948966' in urdf_writer.ppr_urdf(config_ppr_params())


# --------------------------------------------------------------------------------------------
# RRP
# --------------------------------------------------------------------------------------------

def rrp_arms():
    rng = np.random.default_rng(103)
    arms = [config_arm(), config_arm(joint_names=['shoulder', 'elbow', 'slide'])]
    while len(arms) < 8:
        arms.append(rrp.RRPArm(
            a1=float(rng.uniform(0.05, 3.0)),
            theta1_limits=tuple(sorted(map(float, rng.uniform(-4.0, 4.0, 2)))),
            theta2_limits=tuple(sorted(map(float, rng.uniform(-4.0, 4.0, 2)))),
            d3_limits=tuple(sorted(map(float, rng.uniform(-1.0, 3.0, 2)))),
            joint_names=('j1', f'j2_{len(arms)}', 'j3')))
    return arms


def rrp_variants(arm: rrp.RRPArm):
    """(label, URDF text, joint names) of descriptions of ``arm``."""
    text = urdf_writer.rrp_urdf(arm)
    names = list(arm.joint_names)
    rng = np.random.default_rng(len(text))
    n1, n2, n3 = names

    def fixed_joints(root):
        for name in (n1, n2, n3):
            insert_fixed(root, name, random_placement(rng))
        add_fixed(root, 'camera_joint', 'link1', 'camera', random_placement(rng))
        # The tool fixed to the slider instead of being d3's child.
        rename_link(root, 'tool', 'slider')
        add_fixed(root, 'tool_joint', 'slider', 'tool')

    def offset_after_theta2(root):
        element(root, 'joint', n2).find('origin').set('rpy', '0.0 0.0 0.0')
        element(root, 'joint', n3).find('origin').set('rpy', '0.0 0.0 -1.5707963267948966')

    renamed = [n1, 'elbow', n3]
    return [('generated', text, names),
            ('renamed', edit(text, lambda r: rename_joint(r, n2, 'elbow')), renamed),
            ('fixed joints', edit(text, fixed_joints), names),
            ('offset after theta2', edit(text, offset_after_theta2), names)]


@pytest.mark.parametrize('index', range(8))
def test_rrp_round_trip(index):
    arm = rrp_arms()[index]
    values = urdf.rrp_parameters_from_urdf(urdf_writer.rrp_urdf(arm))
    assert values['a1'] == arm.a1
    for name in ('theta1_limits', 'theta2_limits', 'd3_limits'):
        assert values[name] == list(getattr(arm, name))
    assert values['joint_names'] == list(arm.joint_names)
    assert values['effort_limits'] == [urdf_writer.DEFAULT_EFFORT] * 3
    assert values['velocity_limits'] == [urdf_writer.DEFAULT_VELOCITY] * 3
    assert values['tool_link'] == 'tool'
    assert rrp.RRPArm.from_parameters(values) == arm


@pytest.mark.parametrize('index', range(8))
def test_rrp_matches_pinocchio(index):
    arm = rrp_arms()[index]
    rng = np.random.default_rng(index)
    for label, text, names in rrp_variants(arm):
        values = urdf.rrp_parameters_from_urdf(text)
        assert values['joint_names'] == names, label
        assert math.isclose(values['a1'], arm.a1, rel_tol=1e-12), label
        for name in ('theta1_limits', 'theta2_limits', 'd3_limits'):
            assert values[name] == list(getattr(arm, name)), (label, name)

        model = pin.buildModelFromXML(text)
        data = model.createData()
        assert model.nq == 3, label
        lower = [arm.theta1_limits[0], arm.theta2_limits[0], arm.d3_limits[0]]
        upper = [arm.theta1_limits[1], arm.theta2_limits[1], arm.d3_limits[1]]
        np.testing.assert_array_equal(in_order(model, names, model.lowerPositionLimit), lower)
        np.testing.assert_array_equal(in_order(model, names, model.upperPositionLimit), upper)
        tool = model.getFrameId('tool')
        for q in np.column_stack([rng.uniform(-7, 7, N_STATES), rng.uniform(-7, 7, N_STATES),
                                  rng.uniform(-3, 3, N_STATES)]):
            pin.framesForwardKinematics(model, data, configuration(model, names, q))
            placement = data.oMf[tool]
            px, py, phi = rrp.forward_kinematics(arm, *q)
            np.testing.assert_allclose(placement.translation, [px, py, 0.0], **TOL)
            np.testing.assert_allclose(placement.rotation, rotation_z(phi), **TOL)


def test_rrp_continuous_joints_have_every_angle():
    text = edit(urdf_writer.rrp_urdf(config_arm()),
                lambda r: element(r, 'joint', 'theta1').set('type', 'continuous'))
    values = urdf.rrp_parameters_from_urdf(text)
    assert values['theta1_limits'] == [-math.pi, math.pi]


# --------------------------------------------------------------------------------------------
# PPR
# --------------------------------------------------------------------------------------------

def ppr_cases():
    """(params, joint names, limits) for the shipped file and random ones."""
    rng = np.random.default_rng(2)
    cases = [(config_ppr_params(), config_ppr_names(), urdf_writer.PPR_DEFAULT_LIMITS),
             (ppr.PPRParams(0.0, 1.3, 0.7, 0.9, 9.81), ['x', 'y', 'rz'],
              urdf_writer.PPR_DEFAULT_LIMITS)]
    while len(cases) < 8:
        params = ppr.PPRParams(*map(float, (rng.uniform(0.0, 5.0), rng.uniform(0.1, 5.0),
                                            rng.uniform(0.1, 5.0), rng.uniform(0.05, 2.0),
                                            rng.uniform(-15.0, 15.0))))
        limits = [urdf_writer.JointLimit(*sorted(map(float, rng.uniform(-3, 3, 2))),
                                         float(rng.uniform(1, 50)), float(rng.uniform(1, 5)))
                  for _ in range(3)]
        if len(cases) % 2:
            limits[2] = urdf_writer.JointLimit(-math.inf, math.inf, 7.0, 3.0)
        cases.append((params, [f'd1_{len(cases)}', 'd2', 'theta3'], limits))
    return cases


def ppr_variants(params: ppr.PPRParams, names, limits):
    """(label, URDF text, joint names, height of frame 0 above the root [m])."""
    text = urdf_writer.ppr_urdf(params, names, limits)
    n1, n2, n3 = names
    rng = np.random.default_rng(len(text))

    def fixed_joints(root):
        for name in (n1, n2, n3, 'mass_c_joint', 'frame0_joint'):
            insert_fixed(root, name, random_placement(rng))
        add_fixed(root, 'sensor_joint', 'link3', 'sensor', random_placement(rng))

    def masses_on_moving_links(root):
        for link, mass in (('link1', 'mass_a'), ('link2', 'mass_b'), ('link3', 'mass_c')):
            inertial = element(root, 'link', mass).find('inertial')
            if mass == 'mass_c':
                inertial.find('origin').set('xyz', f'0.0 0.0 {-params.a3!r}')
            element(root, 'link', link).append(copy.deepcopy(inertial))
            remove(root, 'link', mass)
            remove(root, 'joint', f'{mass}_joint')

    def mounted(root):
        ElementTree.SubElement(root, 'link', name='world')
        add_fixed(root, 'mount', 'world', 'base_link',
                  pin.SE3(rotation_z(0.7), np.array([0.3, -0.2, 1.1])), new_link=False)

    return [('generated', text, list(names), 0.0),
            ('renamed', edit(text, lambda r: rename_joint(r, n2, 'lift')), [n1, 'lift', n3], 0.0),
            ('fixed joints', edit(text, fixed_joints), list(names), 0.0),
            ('masses on the moving links', edit(text, masses_on_moving_links), list(names), 0.0),
            ('mounted', edit(text, mounted), list(names), 1.1)]


@pytest.mark.parametrize('index', range(8))
def test_ppr_round_trip(index):
    params, names, limits = ppr_cases()[index]
    values = urdf.ppr_parameters_from_urdf(urdf_writer.ppr_urdf(params, names, limits))
    for name in ('mass_a', 'mass_b', 'mass_c', 'a3'):
        assert math.isclose(values[name], getattr(params, name), rel_tol=1e-12), name
    assert values['joint_names'] == list(names)
    assert values['position_lower_limits'] == [limit.lower for limit in limits]
    assert values['position_upper_limits'] == [limit.upper for limit in limits]
    assert values['effort_limits'] == [limit.effort for limit in limits]
    assert values['velocity_limits'] == [limit.velocity for limit in limits]


@pytest.mark.parametrize('index', range(8))
def test_ppr_matches_pinocchio(index):
    params, names, limits = ppr_cases()[index]
    rng = np.random.default_rng(100 + index)
    for label, text, joint_names, height in ppr_variants(params, names, limits):
        values = urdf.ppr_parameters_from_urdf(text)
        assert values['joint_names'] == joint_names, label
        for name in ('mass_a', 'mass_b', 'mass_c', 'a3'):
            assert math.isclose(values[name], getattr(params, name), rel_tol=1e-12), (label, name)

        model = pin.buildModelFromXML(text)
        model.gravity.linear = np.array([0.0, 0.0, -params.gravity])
        data = model.createData()
        for i in (0, 1):
            j = model.joints[model.getJointId(joint_names[i])]
            assert model.lowerPositionLimit[j.idx_q] == limits[i].lower, label
            assert model.upperPositionLimit[j.idx_q] == limits[i].upper, label
        total = params.mass_a + params.mass_b + params.mass_c
        for _ in range(N_STATES):
            q, qd, qdd = rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3), rng.uniform(-5, 5, 3)
            q[2] *= 3.0
            pq = configuration(model, joint_names, q)
            pqd, pqdd = tangent(model, joint_names, qd), tangent(model, joint_names, qdd)
            np.testing.assert_allclose(
                in_order(model, joint_names, pin.rnea(model, data, pq, pqd, pqdd)),
                ppr.inverse_dynamics(params, q, qd, qdd), **TOL, err_msg=label)
            m = pin.crba(model, data, pq)
            m = np.triu(m) + np.triu(m, 1).T        # crba fills the upper triangle only
            order = [model.joints[model.getJointId(n)].idx_v for n in joint_names]
            np.testing.assert_allclose(m[np.ix_(order, order)], ppr.mass_matrix(params, q),
                                       **TOL, err_msg=label)
            np.testing.assert_allclose(
                in_order(model, joint_names, pin.computeGeneralizedGravity(model, data, pq)),
                ppr.gravity_effort(params, q), **TOL, err_msg=label)
            assert math.isclose(pin.computeKineticEnergy(model, data, pq, pqd),
                                ppr.kinetic_energy(params, q, qd), rel_tol=1e-9, abs_tol=1e-9)
            assert math.isclose(pin.computePotentialEnergy(model, data, pq),
                                ppr.potential_energy(params, q) + total * params.gravity * height,
                                rel_tol=1e-9, abs_tol=1e-9), label


def test_ppr_revolute_theta3_limits_are_hard_stops():
    limits = (list(urdf_writer.PPR_DEFAULT_LIMITS[:2])
              + [urdf_writer.JointLimit(-1.0, 2.5, 3.0, 4.0)])
    text = urdf_writer.ppr_urdf(config_ppr_params(), ppr.JOINT_NAMES, limits)
    assert '<joint name="theta3" type="revolute">' in text
    values = urdf.ppr_parameters_from_urdf(text)
    assert values['position_lower_limits'][2] == -1.0
    assert values['position_upper_limits'][2] == 2.5
    model = pin.buildModelFromXML(text)
    assert model.nq == 3 and model.upperPositionLimit[2] == 2.5


def test_ppr_generator_refuses_what_a_urdf_cannot_say():
    params = config_ppr_params()
    infinite = urdf_writer.JointLimit(-math.inf, math.inf, 1.0, 1.0)
    with pytest.raises(ValueError, match='finite range'):
        urdf_writer.ppr_urdf(params, ppr.JOINT_NAMES, [infinite] * 3)
    with pytest.raises(ValueError, match='fixed joints'):
        urdf_writer.ppr_urdf(params, ['d1', 'mass_a_joint', 'theta3'])
    with pytest.raises(ValueError, match='distinct'):
        urdf_writer.ppr_urdf(params, ['d1', 'd1', 'theta3'])


# --------------------------------------------------------------------------------------------
# Refusals
# --------------------------------------------------------------------------------------------

def _set(tag, name, path, **attributes):
    """Return a change that sets attributes of the sub-element ``path`` of an element."""
    def change(root):
        target = element(root, tag, name)
        if path:
            found = target.find(path)
            if found is None:
                found = ElementTree.SubElement(target, path)
            target = found
        for key, value in attributes.items():
            target.set(key, value)
    return change


def _drop(tag, name, path):
    """Return a change that removes the sub-element ``path`` of an element."""
    def change(root):
        parent, _, last = path.rpartition('/')
        target = element(root, tag, name)
        if parent:
            target = target.find(parent)
        target.remove(target.find(last))
    return change


def _extra_joint(name, parent, kind):
    def change(root):
        joint = add_fixed(root, name, parent, f'{name}_link')
        joint.set('type', kind)
        ElementTree.SubElement(joint, 'axis', xyz='0 0 1')
        ElementTree.SubElement(joint, 'limit', lower='-1', upper='1', effort='1', velocity='1')
    return change


def _tool_fixed_to(parent, placement):
    def change(root):
        rename_link(root, 'tool', 'slider')
        add_fixed(root, 'tool_joint', parent, 'tool', placement)
    return change


def _both(*changes):
    def change(root):
        for one in changes:
            one(root)
    return change


RRP_REFUSALS = {
    'not XML': ('<robot name="x"><link name="a">', ['XML:']),
    'not a robot': ('<model/>', ['XML:', '<model>']),
    'missing moving joint': (_set('joint', 'd3', '', type='fixed'),
                             ["robot 'rrp_arm'", 'missing']),
    'extra moving joint after d3': (_extra_joint('wrist', 'tool', 'revolute'),
                                    ["joint 'wrist'", 'extra']),
    'extra moving joint in a branch': (_extra_joint('side', 'base_link', 'prismatic'),
                                       ["joint 'side'", 'extra']),
    'wrong type': (_set('joint', 'theta2', '', type='prismatic'),
                   ["joint 'theta2'", 'type prismatic']),
    'wrong type, renamed': (_both(_set('joint', 'theta2', '', type='prismatic'),
                                  lambda r: rename_joint(r, 'theta2', 'elbow')),
                            ["joint 'elbow' (theta2)", 'type prismatic']),
    'wrong axis': (_set('joint', 'theta1', 'axis', xyz='1 0 0'), ["joint 'theta1'", 'axis']),
    'reversed axis': (_set('joint', 'theta2', 'axis', xyz='0 0 -1'), ["joint 'theta2'", 'axis']),
    'zero axis': (_set('joint', 'd3', 'axis', xyz='0 0 0'), ["joint 'd3'", 'axis']),
    'an axis whose squares underflow': (_set('joint', 'd3', 'axis', xyz='0 0 1e-200'),
                                        ["joint 'd3'", '<axis xyz="0 0 1e-200">: no direction']),
    'd3 out of the plane': (_set('joint', 'd3', 'axis', xyz='1 0 1'),
                            ["joint 'd3'", 'x-y plane']),
    'theta1 off the origin': (_set('joint', 'theta1', 'origin', xyz='0.1 0 0'),
                              ["joint 'theta1'", 'through']),
    'theta1 offset': (_set('joint', 'theta1', 'origin', rpy='0 0 0.2'),
                      ["joint 'theta1'", 'offset']),
    'theta2 offset 0': (_set('joint', 'theta2', 'origin', rpy='0 0 0'),
                        ["joint 'theta2'", 'offset', '-pi/2']),
    'theta2 offset not to full precision': (
        _set('joint', 'theta2', 'origin', rpy='0 0 -1.5707963'), ["joint 'theta2'", 'offset']),
    'a1 = 0': (_set('joint', 'theta2', 'origin', xyz='0 0 0'), ["joint 'theta2'", 'a1 = 0']),
    'tool off the d3 axis': (_set('joint', 'd3', 'origin', xyz='0 0.1 0'),
                             ["link 'tool'", 'off the d3 axis']),
    'tool along the d3 axis': (_set('joint', 'd3', 'origin', xyz='0.1 0 0'),
                               ["link 'tool'", 'along the d3 axis']),
    'tool above the plane': (_set('joint', 'd3', 'origin', xyz='0 0 0.1'),
                             ["link 'tool'", 'z = 0.1']),
    'tool turned': (_tool_fixed_to('slider', pin.SE3(rotation_z(0.3), np.zeros(3))),
                    ["link 'tool'", 'x axis']),
    'tool not on the slider': (_tool_fixed_to('link1', pin.SE3.Identity()),
                               ["link 'tool'", 'not moved by']),
    'limits not a range': (_set('joint', 'd3', 'limit', lower='2.0', upper='0.0'),
                           ["joint 'd3'", 'not a range']),
    'infinite limit': (_set('joint', 'theta1', 'limit', lower='-inf'),
                       ["joint 'theta1'", 'not a finite number']),
    'overflowing limit': (_set('joint', 'theta1', 'limit', lower='-1e400'),
                          ["joint 'theta1'", 'lower="-1e400"', 'not a finite number']),
    'limit not a number': (_set('joint', 'theta2', 'limit', upper='abc'),
                           ["joint 'theta2'", 'upper="abc"', 'not a finite number']),
    # what Python's float() takes and urdfdom (Pinocchio's reader) does not
    'limit with a space after it': (_set('joint', 'theta2', 'limit', upper='1.5 '),
                                    ["joint 'theta2'", 'upper="1.5 "', 'no space after it']),
    'limit with an underscore': (_set('joint', 'theta2', 'limit', upper='1_5'),
                                 ["joint 'theta2'", 'upper="1_5"', 'not a finite number']),
    'no limit': (_drop('joint', 'theta1', 'limit'), ["joint 'theta1'", 'no <limit>']),
    'no effort limit': (lambda r: element(r, 'joint', 'd3').find('limit').attrib.pop('effort'),
                        ["joint 'd3'", 'effort']),
    'bad origin': (_set('joint', 'theta2', 'origin', xyz='1 0'), ["joint 'theta2'", 'xyz']),
    'link defined twice': (lambda r: r.append(copy.deepcopy(element(r, 'link', 'link1'))),
                           ["link 'link1'", 'twice']),
    'no such link': (_set('joint', 'd3', 'child', link='nowhere'),
                     ["joint 'd3'", 'no such link']),
    'two roots': (lambda r: ElementTree.SubElement(r, 'link', name='stray'),
                  ["robot 'rrp_arm'", 'without a parent', 'stray']),
    'unknown joint type': (_set('joint', 'theta1', '', type='hinge'),
                           ["joint 'theta1'", "'hinge'"]),
}

PPR_REFUSALS = {
    'missing mass': (_drop('link', 'mass_b', 'inertial'), ["link 'link2'", 'mB is missing']),
    'negative mass': (_set('link', 'mass_a', 'inertial/mass', value='-1.0'),
                      ["link 'mass_a'", 'mass']),
    'zero mass B': (_set('link', 'mass_b', 'inertial/mass', value='0.0'),
                    ["link 'mass_b'", 'mB > 0']),
    'no inertia': (_drop('link', 'mass_c', 'inertial/inertia'), ["link 'mass_c'", '<inertia>']),
    'mass C off the plane': (_set('joint', 'mass_c_joint', 'origin', xyz='0.05 0 -0.4'),
                             ["link 'mass_c'", 'plane of motion']),
    'mass C turned': (_set('joint', 'mass_c_joint', 'origin', xyz='0 0.4 0'),
                      ["link 'mass_c'", 'offset', 'theta3']),
    'mass C above B': (_set('joint', 'mass_c_joint', 'origin', xyz='0 0 0.4'),
                       ["link 'mass_c'", '-Z0']),
    'mass C not a point': (_set('link', 'mass_c', 'inertial/inertia', ixx='0.01'),
                           ["link 'mass_c'", 'point mass']),
    'mass B away from A': (_set('joint', 'mass_b_joint', 'origin', xyz='0 0.1 0'),
                           ["link 'mass_b'", 'coincide']),
    'theta3 axis away from B': (_set('joint', 'theta3', 'origin', xyz='0 0.1 0'),
                                ["joint 'theta3'", 'from link']),
    'd1 not horizontal': (_set('joint', 'frame0_joint', 'origin', rpy='0 0 0'),
                          ["joint 'd1'", 'horizontal']),
    'd2 axis': (_set('joint', 'd2', 'axis', xyz='0 -1 0'), ["joint 'd2'", 'axis']),
    'd2 axis, renamed': (_both(_set('joint', 'd2', 'axis', xyz='0 -1 0'),
                               lambda r: rename_joint(r, 'd2', 'lift')),
                         ["joint 'lift' (d2)", 'axis']),
    'theta3 axis reversed': (_set('joint', 'theta3', 'axis', xyz='-1 0 0'),
                             ["joint 'theta3'", 'axis']),
    'theta3 prismatic': (_set('joint', 'theta3', '', type='prismatic'),
                         ["joint 'theta3'", 'type prismatic']),
    'd1 revolute': (_set('joint', 'd1', '', type='revolute'), ["joint 'd1'", 'type revolute']),
    'extra moving joint': (_both(_set('joint', 'mass_c_joint', '', type='revolute'),
                                 _set('joint', 'mass_c_joint', 'limit', effort='1',
                                      velocity='1')),
                           ["joint 'mass_c_joint'", 'extra']),
    'missing moving joint': (_set('joint', 'd1', '', type='fixed'),
                             ["robot 'ppr_arm'", 'missing']),
    'limits not a range': (_set('joint', 'd2', 'limit', lower='1.0', upper='-1.0'),
                           ["joint 'd2'", 'not a range']),
    'revolute theta3 without limit': (_both(_set('joint', 'theta3', '', type='revolute'),
                                            _drop('joint', 'theta3', 'limit')),
                                      ["joint 'theta3'", 'no <limit>']),
}


def _refused(text: str, change) -> str:
    """Return the description ``change`` makes of ``text`` (a string: the description)."""
    return change if isinstance(change, str) else edit(text, change)


@pytest.mark.parametrize('case', sorted(RRP_REFUSALS))
def test_rrp_refusals_name_the_element(case):
    change, expected = RRP_REFUSALS[case]
    bad = _refused(urdf_writer.rrp_urdf(config_arm()), change)
    with pytest.raises(urdf.InvalidDescription) as refusal:
        urdf.rrp_parameters_from_urdf(bad)
    reason = str(refusal.value)
    assert reason.startswith(expected[0]), reason
    for part in expected[1:]:
        assert part in reason, reason


@pytest.mark.parametrize('case', sorted(PPR_REFUSALS))
def test_ppr_refusals_name_the_element(case):
    change, expected = PPR_REFUSALS[case]
    bad = _refused(urdf_writer.ppr_urdf(config_ppr_params(), config_ppr_names()), change)
    with pytest.raises(urdf.InvalidDescription) as refusal:
        urdf.ppr_parameters_from_urdf(bad)
    reason = str(refusal.value)
    assert reason.startswith(expected[0]), reason
    for part in expected[1:]:
        assert part in reason, reason


def test_each_arm_refuses_the_other():
    with pytest.raises(urdf.InvalidDescription, match="joint 'd1' \\(theta1\\): type prismatic"):
        urdf.rrp_parameters_from_urdf(urdf_writer.ppr_urdf(config_ppr_params()))
    with pytest.raises(urdf.InvalidDescription, match="joint 'theta1' \\(d1\\): type revolute"):
        urdf.ppr_parameters_from_urdf(urdf_writer.rrp_urdf(config_arm()))


def test_refusals_are_value_errors():
    assert issubclass(urdf.InvalidDescription, ValueError)


# --------------------------------------------------------------------------------------------
# kinodyn urdf
# --------------------------------------------------------------------------------------------

def kinodyn(*args, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'kinodyn.tools.cli', *map(str, args)],
                          capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


@pytest.mark.parametrize('arm', ('rrp', 'ppr'))
def test_cli_writes_the_shipped_file_for_the_installed_config(arm):
    run = kinodyn('urdf', arm)
    assert run.returncode == 0, run.stderr
    assert run.stdout == shipped(f'{arm}_arm.urdf')


def test_cli_reads_the_given_parameter_file_and_writes_output(tmp_path):
    params = tmp_path / 'arm.yaml'
    params.write_text('/**/rrp_ik:\n  ros__parameters:\n    a1: 1.5\n'
                      '    joint_names: [shoulder, elbow, slide]\n    d3_limits: [0.5, 3.0]\n')
    output = tmp_path / 'arm.urdf'
    run = kinodyn('urdf', 'rrp', '--params-file', params, '-o', output)
    assert run.returncode == 0, run.stderr
    assert run.stdout == ''
    arm = config_arm(a1=1.5, joint_names=['shoulder', 'elbow', 'slide'], d3_limits=[0.5, 3.0])
    assert output.read_text() == urdf_writer.rrp_urdf(arm)
    run = kinodyn('urdf', 'ppr', '--params-file', DYNAMICS_CONFIG, '-o', output)
    assert run.returncode == 0, run.stderr
    assert output.read_text() == shipped('ppr_arm.urdf')
    run = kinodyn('urdf', 'rrp', '--params-file', IK_CONFIG)
    assert run.stdout == shipped('rrp_arm.urdf')


def test_cli_refuses_bad_parameters_with_exit_code_2(tmp_path):
    params = tmp_path / 'bad.yaml'
    params.write_text('/**:\n  ros__parameters:\n    a1: -1.0\n    a3: -1.0\n')
    for arm, word in (('rrp', 'a1'), ('ppr', 'mass_a')):
        run = kinodyn('urdf', arm, '--params-file', params)
        assert run.returncode == 2, (run.stdout, run.stderr)
        assert word in run.stderr and run.stdout == ''
    run = kinodyn('urdf', 'rrp', '--params-file', tmp_path / 'missing.yaml')
    assert run.returncode == 2 and 'does not exist' in run.stderr
    run = kinodyn('urdf', 'scara')
    assert run.returncode == 2
    run = kinodyn('urdf', 'rrp', '-o', tmp_path)          # a directory: not writable as a file
    assert run.returncode == 4, run.stderr


ONE_LINK = """<robot name="one"><link name="base"/>
  <link name="arm"><inertial><mass value="{mass}"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <joint name="hinge" type="continuous"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/></joint>
</robot>"""


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet=' \t\n+-.0123456789eE_xinfa', max_size=8))
@example(' 3.7 ')
@example('3.7 ')
@example('1_0')
@example('1e400')
@example('\t2')
def test_a_number_is_read_as_pinocchio_reads_it(text):
    """
    Check the number rule against Pinocchio's own reading of a <mass> (urdfdom, its reader).

    Pinocchio drops an <inertial> whose mass urdfdom cannot read (the link then has no inertia)
    without failing: every text kinodyn reads must be read alike, every other refused.
    """
    description = ONE_LINK.format(mass=text.replace('\n', '&#10;').replace('\t', '&#9;'))
    try:
        inertia = pin.buildModelFromXML(description).inertias[1]
        read = float(inertia.mass) if inertia.inertia[2, 2] > 0.0 else None
    except ValueError:                      # (a URDF Pinocchio refuses as a whole)
        read = None
    ours = urdf._urdfdom_number(text)
    assert ours == read
