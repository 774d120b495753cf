# SPDX-License-Identifier: Apache-2.0
"""
kinodyn.core.rigid_body (urdf_dynamics' core) against Pinocchio called directly; its refusals.

The 6-joint fixture (``fixtures/arm6.urdf``: continuous and prismatic joints, fixed joints, full
inertia tensors, axes not aligned with their frames) is built by Pinocchio from the same text
and evaluated through the tests' own index maps (helpers.configuration, tangent, in_order),
not through rigid_body's; the PPR arm's URDF is checked against the closed forms of
kinodyn.core.ppr, an implementation that shares nothing with Pinocchio.
"""
import array
import math
from pathlib import Path
from xml.etree import ElementTree

from helpers import configuration, in_order, tangent
from kinodyn.core import ppr, rigid_body, urdf
import numpy as np
import pinocchio as pin
import pytest

FIXTURES = Path(__file__).resolve().parent / 'fixtures'
ARM6 = (FIXTURES / 'arm6.urdf').read_text()
ARM6_JOINTS = ('turret', 'shoulder', 'boom', 'elbow', 'wrist', 'slide')
PPR_URDF = (Path(__file__).resolve().parents[1] / 'urdf' / 'ppr_arm.urdf').read_text()
PPR = ppr.PPRParams(2.0, 1.5, 0.5, 0.4, 9.81)        # config/ppr_dynamics.yaml's arm
TOL = {'rtol': 1e-10, 'atol': 1e-10}


def edit(text: str, change) -> str:
    root = ElementTree.fromstring(text)
    change(root)
    return ElementTree.tostring(root, encoding='unicode')


def joint(root, name):
    (found,) = [e for e in root.findall('joint') if e.get('name') == name]
    return found


def states(rng, n, count):
    """Random (q, qd, qdd) of ``count`` states; continuous angles beyond ±pi too."""
    return (rng.uniform(-4.0, 4.0, (count, n)), rng.uniform(-3.0, 3.0, (count, n)),
            rng.uniform(-5.0, 5.0, (count, n)))


# --------------------------------------------------------------------------------------------
# The fixture
# --------------------------------------------------------------------------------------------

def test_the_fixture_has_what_the_ppr_arm_lacks():
    model = pin.buildModelFromXML(ARM6)
    kinds = {name: model.joints[model.getJointId(name)].shortname() for name in ARM6_JOINTS}
    assert kinds == {'turret': 'JointModelRUBZ', 'shoulder': 'JointModelRevoluteUnaligned',
                     'boom': 'JointModelPrismaticUnaligned', 'elbow': 'JointModelRX',
                     'wrist': 'JointModelRevoluteUnboundedUnaligned', 'slide': 'JointModelPY'}
    root = ElementTree.fromstring(ARM6)
    fixed = [j.get('name') for j in root.findall('joint') if j.get('type') == 'fixed']
    assert fixed == ['mount', 'camera_joint', 'flange', 'tool_joint']
    products = 0
    for link in root.findall('link'):
        inertia = link.find('inertial/inertia')
        if inertia is None:
            continue
        i = {k: float(inertia.get(k)) for k in ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')}
        tensor = np.array([[i['ixx'], i['ixy'], i['ixz']], [i['ixy'], i['iyy'], i['iyz']],
                           [i['ixz'], i['iyz'], i['izz']]])
        moments = np.linalg.eigvalsh(tensor)
        assert moments.min() > 0 and all(2 * m <= moments.sum() for m in moments), link
        products += any(i[k] != 0.0 for k in ('ixy', 'ixz', 'iyz'))
    assert products >= 8
    arm = rigid_body.RigidBodyArm(ARM6)
    assert arm.joint_names == ARM6_JOINTS                  # Pinocchio's model order
    assert arm.continuous == (True, False, False, False, True, False)
    assert arm.joint_types == ('continuous', 'revolute', 'prismatic', 'revolute', 'continuous',
                               'prismatic')


@pytest.mark.parametrize('order', [ARM6_JOINTS, ('slide', 'wrist', 'turret', 'boom', 'elbow',
                                                 'shoulder')], ids=['model order', 'permuted'])
def test_arm6_matches_pinocchio_called_directly(order):
    arm = rigid_body.RigidBodyArm(ARM6, order if order != ARM6_JOINTS else ())
    assert arm.joint_names == order
    model = pin.buildModelFromXML(ARM6)
    data = model.createData()
    rng = np.random.default_rng(6)
    qs, qds, qdds = states(rng, 6, 60)
    for q, qd, qdd in zip(qs, qds, qdds):
        pq, pqd, pqdd = (configuration(model, order, q), tangent(model, order, qd),
                         tangent(model, order, qdd))
        terms = arm.dynamics_terms(q, qd, qdd)
        assert terms.non_finite() == ()
        effort = in_order(model, order, pin.rnea(model, data, pq, pqd, pqdd))
        np.testing.assert_allclose(terms.effort, effort, **TOL)
        np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), effort, **TOL)
        m = pin.crba(model, data, pq)
        m = np.triu(m) + np.triu(m, 1).T
        index = [model.joints[model.getJointId(n)].idx_v for n in order]
        m = m[np.ix_(index, index)]
        np.testing.assert_allclose(terms.mass_matrix, m.ravel(), **TOL)
        np.testing.assert_allclose(arm.mass_matrix(q), m, **TOL)
        gravity = in_order(model, order, pin.computeGeneralizedGravity(model, data, pq))
        np.testing.assert_allclose(terms.gravity_effort, gravity, **TOL)
        np.testing.assert_allclose(arm.gravity_effort(q), gravity, **TOL)
        nle = in_order(model, order, pin.nonLinearEffects(model, data, pq, pqd))
        np.testing.assert_allclose(terms.velocity_effort, nle - gravity, **TOL)
        # the terms are one decomposition: tau = M qdd + C qd + G
        np.testing.assert_allclose(m @ qdd + terms.velocity_effort + terms.gravity_effort,
                                   terms.effort, **TOL)
        kinetic = pin.computeKineticEnergy(model, data, pq, pqd)
        potential = pin.computePotentialEnergy(model, data, pq)
        assert terms.kinetic_energy == pytest.approx(kinetic, rel=1e-12, abs=1e-12)
        assert terms.kinetic_energy == pytest.approx(0.5 * qd @ m @ qd, rel=1e-10)
        assert terms.potential_energy == pytest.approx(potential, rel=1e-12, abs=1e-12)
        assert terms.lagrangian == terms.kinetic_energy - terms.potential_energy
    batch = arm.inverse_dynamics_batch(qs, qds, qdds)
    for k in range(len(qs)):
        np.testing.assert_array_equal(batch[k], arm.inverse_dynamics(qs[k], qds[k], qdds[k]))


def test_continuous_angles_are_periodic_and_revolute_ones_are_not_converted():
    arm = rigid_body.RigidBodyArm(ARM6)
    rng = np.random.default_rng(7)
    q, qd, qdd = (x[0] for x in states(rng, 6, 1))
    turned = q + 2 * math.pi * np.array([3, 0, 0, 0, -2, 0])   # turret and wrist: continuous
    np.testing.assert_allclose(arm.inverse_dynamics(turned, qd, qdd),
                               arm.inverse_dynamics(q, qd, qdd), rtol=1e-9, atol=1e-9)
    config = arm.configuration(q)
    assert config.shape == (8,)                           # nq: two (cos, sin) pairs
    assert config[0:2] == pytest.approx([math.cos(q[0]), math.sin(q[0])])
    assert config[2] == q[1]                              # the revolute angle itself


def test_gravity_is_the_parameter_in_the_root_frame():
    up = rigid_body.RigidBodyArm(ARM6, gravity=(0.0, 0.0, 9.81))
    down = rigid_body.RigidBodyArm(ARM6)
    q = np.full(6, 0.3)
    np.testing.assert_allclose(up.gravity_effort(q), -down.gravity_effort(q), rtol=1e-12)
    none = rigid_body.RigidBodyArm(ARM6, gravity=array.array('d', [0.0] * 3))   # a ROS value
    assert np.all(none.gravity_effort(q) == 0.0)
    assert none.dynamics_terms(q, np.zeros(6), np.zeros(6)).potential_energy == 0.0


def test_ppr_urdf_agrees_with_the_closed_forms():
    """Two implementations that share nothing: Pinocchio on the URDF, kinodyn.core.ppr."""
    arm = rigid_body.RigidBodyArm(PPR_URDF, ('theta3', 'd1', 'd2'))
    order = [2, 0, 1]
    rng = np.random.default_rng(3)
    qs, qds, qdds = states(rng, 3, 100)
    for q, qd, qdd in zip(qs, qds, qdds):
        mine = arm.dynamics_terms(q[order], qd[order], qdd[order])
        closed = ppr.dynamics_terms(PPR, q, qd, qdd)
        for field in ('effort', 'velocity_effort', 'gravity_effort'):
            np.testing.assert_allclose(getattr(mine, field),
                                       np.array(getattr(closed, field))[order], **TOL)
        np.testing.assert_allclose(np.reshape(mine.mass_matrix, (3, 3)),
                                   np.reshape(closed.mass_matrix, (3, 3))[np.ix_(order, order)],
                                   **TOL)
        for field in ('kinetic_energy', 'potential_energy', 'lagrangian'):
            assert getattr(mine, field) == pytest.approx(getattr(closed, field), rel=1e-10,
                                                         abs=1e-10), field
    np.testing.assert_allclose(arm.inverse_dynamics_batch(qs[:, order], qds[:, order],
                                                          qdds[:, order]),
                               ppr.inverse_dynamics_batch(PPR, qs, qds, qdds)[:, order], **TOL)


def test_overflowing_states_are_named_not_raised():
    arm = rigid_body.RigidBodyArm(ARM6)
    terms = arm.dynamics_terms(np.zeros(6), np.full(6, 1e200), np.zeros(6))
    assert 'effort' in terms.non_finite() and 'kinetic_energy' in terms.non_finite()


# --------------------------------------------------------------------------------------------
# Refusals: each names the joint or the problem
# --------------------------------------------------------------------------------------------

def _set_type(name, kind):
    return lambda root: joint(root, name).set('type', kind)


def _mimic(name, primary, **attributes):
    return lambda root: ElementTree.SubElement(joint(root, name), 'mimic', joint=primary,
                                               **attributes)


def _mimic_of_mimic(root):
    _mimic('wrist', 'turret')(root)
    _mimic('slide', 'wrist')(root)


def _all_fixed(root):
    for element in root.findall('joint'):
        element.set('type', 'fixed')


def _mass(value):
    return lambda root: [link.find('inertial/mass').set('value', value)
                         for link in root.findall('link') if link.get('name') == 'forearm']


_LINK = ('<link name="{}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.02" izz="0.03" '
         'ixy="0" ixz="0" iyz="0"/></inertial></link>')
MIMIC_OF_CONTINUOUS = (
    '<robot name="r">' + ''.join(_LINK.format(name) for name in ('base', 'a', 'b'))
    + '<joint name="ja" type="continuous"><parent link="base"/><child link="a"/>'
    '<axis xyz="0 0 1"/></joint><joint name="jb" type="revolute"><parent link="base"/>'
    '<child link="b"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>'
    '<mimic joint="ja"/></joint></robot>')

REFUSALS = {
    'empty': ('', (), 'empty'),
    'blank': ('  \n ', (), 'empty'),
    'not XML': ('<robot name="x"><link name="a">', (), 'XML'),
    'not a robot': ('<sdf version="1.6"/>', (), '<robot>'),
    'floating joint': (edit(ARM6, _set_type('turret', 'floating')), (),
                       "joint 'turret': type floating"),
    'planar joint': (edit(ARM6, _set_type('slide', 'planar')), (), "joint 'slide': type planar"),
    'unknown joint type': (edit(ARM6, _set_type('elbow', 'ball')), (), "joint 'elbow'"),
    'mimic of no joint': (edit(ARM6, _mimic('wrist', 'gripper')), (),
                          "joint 'wrist': mimics joint 'gripper', which is not another moving"),
    'mimic of a fixed joint': (edit(ARM6, _mimic('wrist', 'mount')), (),
                               "joint 'wrist': mimics joint 'mount', which is not another"),
    'mimic of a mimic joint': (edit(ARM6, _mimic_of_mimic), (),
                               "joint 'slide': mimics joint 'wrist', itself a mimic joint"),
    # Pinocchio's reason without its file and function (its message and hint)
    'mimic of a continuous joint': (MIMIC_OF_CONTINUOUS, (),
                                    'Pinocchio cannot build a model of the description: wrong '
                                    'argument size: expected 2, got 1 hint: Mimicking and '
                                    'mimicked configuration spaces have different sizes'),
    'mimic multiplier not finite': (edit(ARM6, _mimic('wrist', 'turret', multiplier='inf')), (),
                                    "joint 'wrist': <mimic multiplier=\"inf\">: not a finite"),
    'a mimic joint in joint_names': (edit(ARM6, _mimic('wrist', 'turret')),
                                     ('turret', 'shoulder', 'boom', 'elbow', 'wrist', 'slide'),
                                     "joint_names names ['wrist']: a mimic joint (it follows "
                                     "'turret')"),
    'no moving joint': (edit(ARM6, _all_fixed), (), 'no moving joint'),
    'mass not a number': (edit(ARM6, _mass('heavy')), (), "link 'forearm'"),
    'negative mass': (edit(ARM6, _mass('-1.0')), (), "link 'forearm'"),
    # Python's float() reads 3.7; urdfdom does not, and Pinocchio's model had no mass there
    'mass with a space after it': (edit(ARM6, _mass('3.7 ')), (),
                                   "link 'forearm': <mass value=\"3.7 \">: not a finite number"),
    'a fixed joint in joint_names': (ARM6, ('turret', 'shoulder', 'boom', 'mount', 'wrist',
                                            'slide'),
                                     "names ['mount'], not one of the moving joints"),
    'an unknown name': (ARM6, ARM6_JOINTS[:5] + ('gripper',), "names ['gripper'], not one of"),
    'a name twice': (ARM6, ARM6_JOINTS + ('boom',), "lists ['boom'] more than once"),
    'a subset': (ARM6, ARM6_JOINTS[1:], "joint_names lacks ['turret']"),
    'not strings': (ARM6, (1, 2, 3, 4, 5, 6), 'must be strings'),
}


@pytest.mark.parametrize('case', sorted(REFUSALS))
def test_refusals_name_the_joint_or_the_problem(case):
    description, names, reason = REFUSALS[case]
    with pytest.raises(ValueError) as refusal:
        rigid_body.RigidBodyArm(description, names)
    assert reason in str(refusal.value), str(refusal.value)
    assert len(str(refusal.value)) < 500
    if not names:
        assert isinstance(refusal.value, urdf.InvalidDescription)


@pytest.mark.parametrize('gravity', [(0.0, -9.81), (0.0, 0.0, math.nan), (0.0, 0.0, math.inf),
                                     'down', (True, 0.0, 0.0)], ids=str)
def test_gravity_must_be_three_finite_numbers(gravity):
    with pytest.raises(ValueError, match='gravity must be 3 finite numbers'):
        rigid_body.RigidBodyArm(ARM6, gravity=gravity)


def test_batch_refuses_wrong_shapes():
    arm = rigid_body.RigidBodyArm(ARM6)
    with pytest.raises(ValueError, match=r'shape \(N, 6\)'):
        arm.inverse_dynamics_batch(np.zeros((4, 5)), np.zeros((4, 5)), np.zeros((4, 5)))


UR5 = (Path(__file__).resolve().parents[1] / 'urdf' / 'ur5.urdf').read_text()
INERTIAL_ORIGIN = '<origin rpy="0 1.570796326794897 0" xyz="-0.2125 0.0 0.11336"/>'


@pytest.mark.parametrize('edit', [
    # a literal tab or line break in the upper arm's <inertial> numbers
    lambda text: text.replace(INERTIAL_ORIGIN, '<origin rpy="0 1.570796326794897 0" '
                                               'xyz="-0.2125 0.0\n 0.11336"/>'),
    lambda text: text.replace(INERTIAL_ORIGIN, '<origin rpy="0 1.570796326794897 0" '
                                               'xyz="-0.2125\t0.0\t0.11336"/>'),
    lambda text: text.replace(INERTIAL_ORIGIN, '<origin rpy="0\n 1.570796326794897 0" '
                                               'xyz="-0.2125 0.0 0.11336"/>'),
    lambda text: text.replace(INERTIAL_ORIGIN, '<origin rpy="0 1.570796326794897 0" '
                                               'xyz="-0.2125\t0.0 0.11336]]&gt;"/>'),
    # white space before a number, which urdfdom reads
    lambda text: text.replace(INERTIAL_ORIGIN, '<origin rpy="0 1.570796326794897 0" '
                                               'xyz="-0.2125 \t0.0 0.11336"/>'),
    # such an <inertial> where urdfdom reads none: in a <gazebo> block, a link's second one
    lambda text: text.replace('</robot>', '<gazebo reference="upper_arm_link"><inertial>'
                              '<origin xyz="0\t0 0"/><mass value="1"/></inertial></gazebo>'
                              '</robot>'),
    lambda text: text.replace(INERTIAL_ORIGIN, INERTIAL_ORIGIN + '</inertial><inertial>'
                              '<origin xyz="0\t0 0"/><mass value="1"/>'
                              '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'),
], ids=['newline', 'tabs', 'rpy', 'tab and ]]>', 'leading tab', 'gazebo', 'second inertial'])
def test_a_model_is_refused_when_pinocchio_reads_other_inertias(edit):
    """
    Refuse a description whose bodies Pinocchio's model weighs otherwise than read here.

    The XML parser here reads a literal tab or line break in an attribute as a space;
    urdfdom, Pinocchio's reader, keeps it, splits a vector at spaces only, and drops the
    <inertial> it cannot read without failing (the upper arm then has no mass in Pinocchio's
    model). The oracle: Pinocchio's own model of the text, against the unedited UR5's.
    """
    text = edit(UR5)
    assert text != UR5
    model = pin.buildModelFromXML(text)
    joint = model.getJointId('shoulder_lift_joint')
    if model.inertias[joint].isApprox(pin.buildModelFromXML(UR5).inertias[joint]):
        arm = rigid_body.RigidBodyArm(text)
        assert arm.gravity_effort([0.3, -1.0, 1.2, -0.5, 0.7, 0.1]) == pytest.approx(
            rigid_body.RigidBodyArm(UR5).gravity_effort([0.3, -1.0, 1.2, -0.5, 0.7, 0.1]))
    else:
        # (refused by the reading here, or for the model's inertias)
        with pytest.raises(urdf.InvalidDescription,
                           match="link 'upper_arm_link'|joint 'shoulder_lift_joint': the links "
                                 'it moves weigh 8.393'):
            rigid_body.RigidBodyArm(text)
