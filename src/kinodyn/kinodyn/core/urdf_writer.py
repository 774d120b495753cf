# SPDX-License-Identifier: Apache-2.0
"""
Robot descriptions (URDF) of the two spec arms, written from their models.

:func:`rrp_urdf` and :func:`ppr_urdf` give the files in ``src/kinodyn/urdf/`` (``kinodyn urdf
rrp|ppr``); :mod:`kinodyn.core.urdf` reads them back (and any arm's description), and its module
documentation has the frames of both arms (REP 103: the root link z up, gravity along its -z).
Lengths in m, angles in rad, masses in kg. Pure Python: no ROS imports.

Examples
--------
>>> from kinodyn.core import rrp, urdf
>>> text = rrp_urdf(rrp.RRPArm(a1=0.5))
>>> urdf.rrp_parameters_from_urdf(text)['a1']
0.5

"""
from dataclasses import dataclass
import math
from typing import List, Optional, Sequence, Tuple
from xml.sax.saxutils import quoteattr

from kinodyn.core import ppr, rrp
from kinodyn.core.urdf import HALF_PI, TOOL_LINK

# The generated files' links and fixed joints (the moving joints are named by the parameters).
BASE_LINK = 'base_link'
RRP_ROBOT_NAME = 'rrp_arm'
PPR_ROBOT_NAME = 'ppr_arm'
_PPR_FIXED_JOINTS = ('frame0_joint', 'mass_a_joint', 'mass_b_joint', 'mass_c_joint')


@dataclass(frozen=True)
class JointLimit:
    """
    The ``<limit>`` of one joint.

    lower, upper: position limits [m or rad]; infinite (a revolute joint only) writes the joint
        as ``continuous``, which URDF gives no position limits.
    effort: [N or N.m], velocity: [m/s or rad/s]; URDF requires them, kinodyn's models do not
        use them (they are passed on, e.g. to a simulator).
    """

    lower: float
    upper: float
    effort: float
    velocity: float


# URDF requires effort and velocity limits; the models do not limit either, so the generated
# files give values that no practical command reaches.
DEFAULT_EFFORT = 1000.0
DEFAULT_VELOCITY = 100.0
# The PPR nodes have no position limits (ppr_sim: no hard stops); URDF needs finite ones on
# the sliders, so the shipped file gives wide ones, and theta3 is continuous.
PPR_DEFAULT_LIMITS = (JointLimit(-10.0, 10.0, DEFAULT_EFFORT, DEFAULT_VELOCITY),
                      JointLimit(-10.0, 10.0, DEFAULT_EFFORT, DEFAULT_VELOCITY),
                      JointLimit(-math.inf, math.inf, DEFAULT_EFFORT, DEFAULT_VELOCITY))


def _num(value: float) -> str:
    """Return ``value`` as URDF text that reads back as the same double (repr)."""
    return repr(float(value))


def _nums(*values: float) -> str:
    return ' '.join(_num(v) for v in values)


def _limit_line(limit: JointLimit, with_position: bool) -> str:
    position = (f'lower={quoteattr(_num(limit.lower))} upper={quoteattr(_num(limit.upper))} '
                if with_position else '')
    return (f'    <limit {position}effort={quoteattr(_num(limit.effort))} '
            f'velocity={quoteattr(_num(limit.velocity))}/>')


def _joint(name: str, kind: str, parent: str, child: str, xyz=(0.0, 0.0, 0.0),
           rpy=(0.0, 0.0, 0.0), axis=None, limit: Optional[JointLimit] = None) -> List[str]:
    lines = [f'  <joint name={quoteattr(name)} type="{kind}">',
             f'    <parent link={quoteattr(parent)}/>',
             f'    <child link={quoteattr(child)}/>',
             f'    <origin xyz="{_nums(*xyz)}" rpy="{_nums(*rpy)}"/>']
    if axis is not None:
        lines.append(f'    <axis xyz="{_nums(*axis)}"/>')
    if limit is not None:
        lines.append(_limit_line(limit, kind != 'continuous'))
    return lines + ['  </joint>']


def _visual(geometry: str, material: str, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)):
    return ['    <visual>',
            f'      <origin xyz="{_nums(*xyz)}" rpy="{_nums(*rpy)}"/>',
            f'      <geometry>{geometry}</geometry>',
            f'      <material name="{material}"/>',
            '    </visual>']


def _sphere(radius: float) -> str:
    return f'<sphere radius="{_num(radius)}"/>'


def _cylinder(radius: float, length: float) -> str:
    return f'<cylinder radius="{_num(radius)}" length="{_num(length)}"/>'


def _link(name: str, body: Sequence[str] = ()) -> List[str]:
    if not body:
        return [f'  <link name={quoteattr(name)}/>']
    return [f'  <link name={quoteattr(name)}>', *body, '  </link>']


def _point_mass(mass: float) -> List[str]:
    zero = _num(0.0)
    return ['    <inertial>',
            f'      <origin xyz="{_nums(0.0, 0.0, 0.0)}" rpy="{_nums(0.0, 0.0, 0.0)}"/>',
            f'      <mass value="{_num(mass)}"/>',
            f'      <inertia ixx="{zero}" ixy="{zero}" ixz="{zero}" iyy="{zero}" '
            f'iyz="{zero}" izz="{zero}"/>',
            '    </inertial>']


_MATERIALS = ['  <material name="link"><color rgba="0.6 0.6 0.65 1.0"/></material>',
              '  <material name="mass"><color rgba="0.9 0.45 0.1 1.0"/></material>']


def _document(robot: str, comment: Sequence[str], body: List[str]) -> str:
    # No ': ' or ' #' anywhere: `-p robot_description:="$(cat FILE)"` parses the text as YAML.
    comment = '\n     '.join(comment)
    return '\n'.join(['<?xml version="1.0"?>', f'<!-- {comment} -->',
                      f'<robot name="{robot}">', *_MATERIALS, *body, '</robot>', ''])


def _check_names(names: Sequence[str], reserved: Sequence[str]) -> Tuple[str, str, str]:
    names = tuple(names)
    if len(names) != 3 or len(set(names)) != 3 or not all(
            isinstance(n, str) and n.strip() for n in names):
        raise ValueError(f'joint_names must be 3 distinct non-empty names, got {list(names)}')
    taken = sorted(set(names) & set(reserved))
    if taken:
        raise ValueError(f'joint_names {taken} are names of fixed joints of the description')
    return names


def rrp_urdf(arm: rrp.RRPArm, effort_limits: Sequence[float] = (DEFAULT_EFFORT,) * 3,
             velocity_limits: Sequence[float] = (DEFAULT_VELOCITY,) * 3) -> str:
    """
    Return the URDF of the RRP arm ``arm``: its a1, joint names and joint limits.

    Links base_link, link1 (from the theta1 axis to the theta2 axis), link2 (the frame after
    theta2, x along phi) and tool (at (Px, Py, 0) in base_link, x along phi, z up); joints
    theta1, theta2 (revolute about z) and d3 (prismatic along link2's x), named by
    ``arm.joint_names``, with the arm's limits [rad, rad, m] and ``effort_limits`` [N.m, N.m,
    N] and ``velocity_limits`` [rad/s, rad/s, m/s], which the model does not use. The same
    arm always gives the same text, and every number reads back exactly.

    Examples
    --------
    >>> text = rrp_urdf(rrp.RRPArm(a1=1.0))
    >>> '<origin xyz="1.0 0.0 0.0" rpy="0.0 0.0 -1.5707963267948966"/>' in text
    True

    """
    names = _check_names(arm.joint_names, ())
    efforts, velocities = tuple(effort_limits), tuple(velocity_limits)
    if len(efforts) != 3 or len(velocities) != 3:
        raise ValueError('effort_limits and velocity_limits need 3 values each')
    limits = [JointLimit(lower, upper, effort, velocity) for (lower, upper), effort, velocity
              in zip((arm.theta1_limits, arm.theta2_limits, arm.d3_limits), efforts, velocities)]
    a1 = arm.a1
    radius = a1 / 50.0
    d3_lower, d3_upper = arm.d3_limits
    rail = []
    if d3_upper > d3_lower:
        rail = _visual(_cylinder(0.5 * radius, d3_upper - d3_lower), 'link',
                       xyz=(0.5 * (d3_lower + d3_upper), 0.0, 0.0), rpy=(0.0, HALF_PI, 0.0))
    body = [
        _link(BASE_LINK),
        _joint(names[0], 'revolute', BASE_LINK, 'link1', axis=(0.0, 0.0, 1.0),
               limit=limits[0]),
        _link('link1', _visual(_cylinder(radius, a1), 'link', xyz=(0.5 * a1, 0.0, 0.0),
                               rpy=(0.0, HALF_PI, 0.0))),
        _joint(names[1], 'revolute', 'link1', 'link2', xyz=(a1, 0.0, 0.0),
               rpy=(0.0, 0.0, -HALF_PI), axis=(0.0, 0.0, 1.0), limit=limits[1]),
        _link('link2', rail),
        _joint(names[2], 'prismatic', 'link2', TOOL_LINK, axis=(1.0, 0.0, 0.0),
               limit=limits[2]),
        _link(TOOL_LINK, _visual(_sphere(2.0 * radius), 'mass')),
    ]
    return _document(RRP_ROBOT_NAME,
                     ('Generated by kinodyn urdf rrp (kinodyn.core.urdf_writer.rrp_urdf) from the '
                      'parameters of rrp_ik;',
                      'regenerate it rather than edit it. REP 103, base_link z up.'),
                     [line for part in body for line in part])


def ppr_urdf(params: ppr.PPRParams, joint_names: Sequence[str] = ppr.JOINT_NAMES,
             limits: Sequence[JointLimit] = PPR_DEFAULT_LIMITS) -> str:
    """
    Return the URDF of the PPR arm with parameters ``params`` and joints ``joint_names``.

    Links base_link, frame0 (the spec's frame 0: +pi/2 about base_link's x), link1, link2,
    link3 (moved by d1, d2, theta3) and the point masses mass_a, mass_b, mass_c (that mass [kg],
    no rotational inertia) at A, B and C; joints d1 (prismatic along Z0), d2 (prismatic along
    Y0) and theta3 (about X0), named by ``joint_names``, with ``limits`` ([m, m, rad]; an
    infinite theta3 range makes theta3 ``continuous``). ``params.gravity`` is not part of a
    URDF: gravity is base_link's -z. The same arguments always give the same text, and every
    number reads back exactly.

    Examples
    --------
    >>> text = ppr_urdf(ppr.PPRParams(2.0, 1.5, 0.5, 0.4))
    >>> '<origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>' in text
    True

    """
    names = _check_names(joint_names, _PPR_FIXED_JOINTS)
    limits = tuple(limits)
    if len(limits) != 3:
        raise ValueError(f'limits needs 3 JointLimit values, got {len(limits)}')
    kinds = ['prismatic', 'prismatic', 'revolute']
    for i, limit in enumerate(limits):
        lower, upper = limit.lower, limit.upper
        if i == 2 and lower == -math.inf and upper == math.inf:
            kinds[2] = 'continuous'
        elif not (math.isfinite(lower) and math.isfinite(upper) and lower <= upper):
            raise ValueError(f'limits of {names[i]} must be a finite range (theta3: or '
                             f'(-inf, inf), continuous), got [{lower}, {upper}]')
        if not (limit.effort >= 0.0 and limit.velocity >= 0.0):
            raise ValueError(f'effort and velocity limits of {names[i]} must be >= 0')
    a3 = params.a3
    radius = a3 / 10.0
    body = [
        _link(BASE_LINK),
        _joint('frame0_joint', 'fixed', BASE_LINK, 'frame0', rpy=(HALF_PI, 0.0, 0.0)),
        _link('frame0'),
        _joint(names[0], kinds[0], 'frame0', 'link1', axis=(0.0, 0.0, 1.0), limit=limits[0]),
        _link('link1'),
        _joint('mass_a_joint', 'fixed', 'link1', 'mass_a'),
        _link('mass_a', _point_mass(params.mass_a) + _visual(_sphere(radius), 'mass')),
        _joint(names[1], kinds[1], 'link1', 'link2', axis=(0.0, 1.0, 0.0), limit=limits[1]),
        _link('link2'),
        _joint('mass_b_joint', 'fixed', 'link2', 'mass_b'),
        _link('mass_b', _point_mass(params.mass_b) + _visual(_sphere(radius), 'mass')),
        _joint(names[2], kinds[2], 'link2', 'link3', axis=(1.0, 0.0, 0.0), limit=limits[2]),
        _link('link3', _visual(_cylinder(a3 / 40.0, a3), 'link', xyz=(0.0, 0.0, -0.5 * a3))),
        _joint('mass_c_joint', 'fixed', 'link3', 'mass_c', xyz=(0.0, 0.0, -a3)),
        _link('mass_c', _point_mass(params.mass_c) + _visual(_sphere(radius), 'mass')),
    ]
    return _document(PPR_ROBOT_NAME,
                     ('Generated by kinodyn urdf ppr (kinodyn.core.urdf_writer.ppr_urdf) from the '
                      'parameters of ppr_dynamics;',
                      'regenerate it rather than edit it. REP 103, base_link z up and gravity '
                      'along -z; frame0 is',
                      "the spec's frame 0 (Y0 = base_link's +z). The value of g is the parameter "
                      'gravity, not in the URDF.'),
                     [line for part in body for line in part])
