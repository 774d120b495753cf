# SPDX-License-Identifier: Apache-2.0
"""
Robot descriptions (URDF) read: the two spec arms recognised, and any arm's joints.

The two arms' files are written by :mod:`kinodyn.core.urdf_writer`. Frames (REP 103): the root link
(``base_link`` in the generated files) has z up, and gravity acts along its -z. Lengths are
in m, angles in rad, masses in kg.

- RRP: the arm moves in base_link's x-y plane. theta1 turns about base_link's z axis through
  its origin; the theta2 axis is parallel to it at a1 along link 1 (along base_link's +x at
  theta1 = 0); the frame after theta2 carries a fixed rotation of -pi/2 about z, so that d3
  slides along phi = theta1 + theta2 - pi/2; the link ``tool`` is at (Px, Py, 0) in base_link,
  its x axis along phi and its z axis base_link's z (docs/robots.md, section 1.1).
- PPR: the spec's frame 0 is base_link turned by +pi/2 about x, so Y0 is base_link's +z and
  gravity acts along -Y0. d1 slides along Z0 (base_link's -y), d2 along Y0, theta3 turns link 3
  about X0 (base_link's x) through B; the point masses are links with that mass and no
  rotational inertia at A, B and C, C at (0, 0, -a3) in theta3's frame, so that
  y_C = d2 + a3 sin(theta3), z_C = d1 - a3 cos(theta3) (docs/robots.md, section 2.1).

Reading a description (:func:`rrp_parameters_from_urdf`, :func:`ppr_parameters_from_urdf`)
recognises the arm by its structure, not by its names: the moving joints must form one serial
chain from the root link (whatever its name) with the arm's joint types, and the axes, the
lengths and the masses are read at q = 0 by composing the joints' transforms from the root,
through any fixed joints. Offsets the model does not have are refused, to a relative tolerance
of 1e-9. A refusal raises :class:`InvalidDescription`, whose message starts with the element
it is about: ``XML: ...``, ``robot 'NAME': ...``, ``link 'NAME': ...`` or ``joint 'NAME': ...``
(with the joint's role in the model in parentheses when its name differs, e.g.
``joint 'lift' (d2): ...``).

Pure Python (``xml.etree``, ``math``, ``numpy``): no ROS imports.

Examples
--------
>>> from kinodyn.core import rrp
>>> from kinodyn.core.urdf_writer import rrp_urdf
>>> values = rrp_parameters_from_urdf(rrp_urdf(rrp.RRPArm(a1=0.5)))
>>> values['a1'], values['joint_names'], values['d3_limits']
(0.5, ['theta1', 'theta2', 'd3'], [0.0, 2.0])

"""
from dataclasses import dataclass
import math
import re
from typing import Dict, List, Optional, Sequence, Tuple
from xml.etree import ElementTree

from kinodyn.core import ppr, rrp
import numpy as np

HALF_PI = 0.5 * math.pi

# Relative tolerance for the geometry read from a description (axes, offsets, lengths).
TOLERANCE = 1e-9

# The tool link of the RRP arm's description (its pose is the IK's (Px, Py, phi)).
TOOL_LINK = 'tool'

RRP_ROLES = ('theta1', 'theta2', 'd3')
PPR_ROLES = ppr.JOINT_NAMES


class InvalidDescription(ValueError):
    """The description is not the arm; the message names the element and says why."""


@dataclass
class _Inertial:
    mass: float              # [kg]
    centre: np.ndarray       # centre of mass in the root link's frame at q = 0 [m]
    inertia: np.ndarray      # 3x3 about the centre of mass, root link's axes [kg.m^2]


@dataclass(eq=False)     # compared by identity
class _Link:
    name: str
    element: ElementTree.Element
    inertial: Optional[_Inertial] = None
    pose: Optional[np.ndarray] = None     # 4x4 in the root link's frame at q = 0


@dataclass(eq=False)     # compared by identity
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray       # 4x4, parent link frame -> joint frame
    axis: np.ndarray         # unit, in the joint frame
    limit: Optional[ElementTree.Element]
    role: str = ''
    mimic: Optional[str] = None       # the joint a <mimic> element names

    def label(self) -> str:
        """Return ``joint 'NAME'``, with the role in the model when it is another name."""
        role = f' ({self.role})' if self.role and self.role != self.name else ''
        return f'joint {self.name!r}{role}'


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Return the rotation of URDF's rpy: Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


# A number as urdfdom reads it, which is how Pinocchio reads the description: C++'s
# istringstream >> double (white space before it, nothing after, no inf or nan, no overflow).
# Python's float() takes more (' 3.7 ', '1_0'), and urdfdom drops an <inertial> it cannot read
# without failing: kinodyn would check one arm and Pinocchio compute another.
_URDFDOM_NUMBER = re.compile(r'[ \t\n\v\f\r]*[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?')
_AS_URDFDOM = "(as urdfdom, Pinocchio's URDF reader, reads one: no space after it, no '_')"


def _urdfdom_number(text: str) -> Optional[float]:
    """Return the finite number ``text`` is as urdfdom reads it, or None."""
    if _URDFDOM_NUMBER.fullmatch(text) is None:
        return None
    value = float(text)
    return value if math.isfinite(value) else None


def _number(element: ElementTree.Element, attribute: str, where: str,
            default: Optional[float] = None) -> float:
    text = element.get(attribute)
    if text is None:
        if default is None:
            raise InvalidDescription(f'{where}: <{element.tag}> has no {attribute} attribute')
        return default
    value = _urdfdom_number(text)
    if value is None:
        raise InvalidDescription(f'{where}: <{element.tag} {attribute}="{text}">: not a finite '
                                 f'number {_AS_URDFDOM}')
    return value


def _vector(element: Optional[ElementTree.Element], attribute: str, where: str,
            default: Tuple[float, float, float]) -> np.ndarray:
    text = element.get(attribute) if element is not None else None
    if text is None:
        return np.array(default, dtype=float)
    values = [_urdfdom_number(piece) for piece in text.split(' ') if piece]
    if len(values) != 3 or None in values:
        raise InvalidDescription(
            f'{where}: <{element.tag} {attribute}="{text}">: not 3 finite numbers separated by '
            f'spaces {_AS_URDFDOM}')
    return np.array(values)


def _origin(element: Optional[ElementTree.Element], where: str) -> np.ndarray:
    """Return the 4x4 transform of an ``<origin xyz rpy>`` (identity when absent)."""
    transform = np.eye(4)
    transform[:3, :3] = _rpy_matrix(*_vector(element, 'rpy', where, (0.0, 0.0, 0.0)))
    transform[:3, 3] = _vector(element, 'xyz', where, (0.0, 0.0, 0.0))
    return transform


def _name(element: ElementTree.Element, robot: str) -> str:
    name = element.get('name')
    if not name:
        raise InvalidDescription(f'{robot}: a <{element.tag}> without a name')
    return name


def _read_inertial(element: ElementTree.Element, where: str):
    """Return (mass, origin 4x4, inertia 3x3 in the inertial frame) of an ``<inertial>``."""
    mass_element = element.find('mass')
    if mass_element is None:
        raise InvalidDescription(f'{where}: <inertial> has no <mass>')
    mass = _number(mass_element, 'value', where)
    if mass < 0.0:
        raise InvalidDescription(f'{where}: <mass value="{mass_element.get("value")}">: a mass '
                                 'must be >= 0 kg')
    inertia_element = element.find('inertia')
    if inertia_element is None:
        raise InvalidDescription(f'{where}: <inertial> has no <inertia>')
    i = {k: _number(inertia_element, k, where) for k in ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')}
    tensor = np.array([[i['ixx'], i['ixy'], i['ixz']],
                       [i['ixy'], i['iyy'], i['iyz']],
                       [i['ixz'], i['iyz'], i['izz']]])
    return mass, _origin(element.find('origin'), where), tensor


_JOINT_TYPES = ('revolute', 'continuous', 'prismatic', 'fixed', 'floating', 'planar')


class _Description:
    """A parsed URDF: its links and joints, and every link's pose at q = 0."""

    def __init__(self, text):
        try:
            robot = ElementTree.fromstring(text)
        except ElementTree.ParseError as exc:
            raise InvalidDescription(f'XML: {exc}') from None
        if robot.tag != 'robot':
            raise InvalidDescription(f'XML: the root element is <{robot.tag}>, a URDF has '
                                     '<robot>')
        self.name = robot.get('name', '')
        self.links: Dict[str, _Link] = {}
        for element in robot.findall('link'):
            name = _name(element, self.label())
            if name in self.links:
                raise InvalidDescription(f'link {name!r}: defined twice')
            self.links[name] = _Link(name, element)
        self.joints: Dict[str, _Joint] = {}
        self.joint_elements: Dict[str, ElementTree.Element] = {}
        self.parent_joint: Dict[str, _Joint] = {}
        self.child_joints: Dict[str, List[_Joint]] = {name: [] for name in self.links}
        for element in robot.findall('joint'):
            joint = self._read_joint(element)
            self.joints[joint.name] = joint
            self.joint_elements[joint.name] = element
            if joint.child in self.parent_joint:
                raise InvalidDescription(
                    f'link {joint.child!r}: child of two joints, '
                    f'{self.parent_joint[joint.child].name!r} and {joint.name!r}')
            self.parent_joint[joint.child] = joint
            self.child_joints[joint.parent].append(joint)
        roots = [name for name in self.links if name not in self.parent_joint]
        if len(roots) != 1:
            raise InvalidDescription(
                f'{self.label()}: {len(roots)} links without a parent joint '
                f'({", ".join(map(repr, roots))}); a URDF is one tree with one root link')
        self.root = roots[0]
        # Poses at q = 0, from the root down (the order also serves as the tree order).
        self.order: List[str] = []
        self.links[self.root].pose = np.eye(4)
        stack = [self.root]
        while stack:
            name = stack.pop()
            self.order.append(name)
            for joint in reversed(self.child_joints[name]):
                self.links[joint.child].pose = self.links[name].pose @ joint.origin
                stack.append(joint.child)
        unreached = [name for name in self.links if name not in self.order]
        if unreached:
            raise InvalidDescription(f'link {unreached[0]!r}: not connected to the root link '
                                     f'{self.root!r} (the joints form a cycle)')
        for link in self.links.values():
            element = link.element.find('inertial')
            if element is not None:
                mass, origin, tensor = _read_inertial(element, f'link {link.name!r}')
                frame = link.pose @ origin
                rotation = frame[:3, :3]
                link.inertial = _Inertial(mass, frame[:3, 3], rotation @ tensor @ rotation.T)
        poses = [link.pose[:3, 3] for link in self.links.values()]
        poses += [link.inertial.centre for link in self.links.values() if link.inertial]
        # The size of the description: the scale of the length tolerance.
        self.size = max([float(np.linalg.norm(p)) for p in poses] + [0.0]) or 1.0

    def label(self) -> str:
        """Return ``robot 'NAME'``."""
        return f'robot {self.name!r}'

    def _read_joint(self, element: ElementTree.Element) -> _Joint:
        name = _name(element, self.label())
        where = f'joint {name!r}'
        if name in self.joints:
            raise InvalidDescription(f'{where}: defined twice')
        kind = element.get('type')
        if kind not in _JOINT_TYPES:
            raise InvalidDescription(f'{where}: type {kind!r} is not a URDF joint type '
                                     f'({", ".join(_JOINT_TYPES)})')
        ends = []
        for tag in ('parent', 'child'):
            end = element.find(tag)
            link = end.get('link') if end is not None else None
            if not link:
                raise InvalidDescription(f'{where}: no <{tag} link="...">')
            if link not in self.links:
                raise InvalidDescription(f'{where}: <{tag} link="{link}">: no such link')
            ends.append(link)
        axis_element = element.find('axis')
        axis = _vector(axis_element, 'xyz', where, (1.0, 0.0, 0.0))
        norm = float(np.linalg.norm(axis))      # (0 also when its squares underflow)
        if kind != 'fixed' and norm == 0.0:
            raise InvalidDescription(f'{where}: <axis xyz="{axis_element.get("xyz")}">: no '
                                     'direction')
        mimic = element.find('mimic')
        return _Joint(name, kind, ends[0], ends[1], _origin(element.find('origin'), where),
                      axis / norm if norm else axis, element.find('limit'),
                      mimic=None if mimic is None else (mimic.get('joint') or '?'))

    # Structure --------------------------------------------------------------------------

    def _path_joints(self, link: str) -> List[_Joint]:
        """Return the joints from the root to ``link``, root first."""
        joints = []
        while link in self.parent_joint:
            joint = self.parent_joint[link]
            joints.append(joint)
            link = joint.parent
        return joints[::-1]

    def moving_chain(self, roles: Sequence[str], types: Sequence[Sequence[str]],
                     arm: str) -> List[_Joint]:
        """
        Return the arm's three moving joints, root first, each given its role.

        The moving joints (any type but fixed) must be one serial chain of three from the root,
        with the given types; InvalidDescription names the extra, missing or wrong one.
        """
        moving = [j for name in self.order for j in self.child_joints[name] if j.kind != 'fixed']
        # The main chain: the moving joints on the path to the deepest moving joint.
        chain = []
        for joint in moving:
            path = [j for j in self._path_joints(joint.child) if j.kind != 'fixed']
            if len(path) > len(chain):
                chain = path
        expected = ', '.join(f'{r} ({" or ".join(t)})' for r, t in zip(roles, types))
        if len(chain) > 3:
            raise InvalidDescription(
                f'joint {chain[3].name!r}: an extra moving joint ({chain[3].kind}) after '
                f'{chain[2].name!r}: the {arm} arm has 3, {expected}')
        for joint in moving:
            if joint not in chain:
                raise InvalidDescription(
                    f'joint {joint.name!r}: an extra moving joint ({joint.kind}), not in the '
                    f'chain {", ".join(repr(j.name) for j in chain)}: the {arm} arm has 3 in '
                    f'one chain, {expected}')
        if len(chain) < 3:
            found = ', '.join(f'{j.name!r} ({j.kind})' for j in chain) or 'none'
            raise InvalidDescription(
                f'{self.label()}: a moving joint is missing: found {len(chain)} ({found}), '
                f'the {arm} arm has 3, {expected}')
        for joint, role, allowed in zip(chain, roles, types):
            joint.role = role
            if joint.kind not in allowed:
                raise InvalidDescription(
                    f"{joint.label()}: type {joint.kind}, the {arm} arm's {role} is "
                    f'{" or ".join(allowed)}')
        return chain

    def body(self, joint: _Joint) -> List[_Link]:
        """Return the links that ``joint`` moves and no later joint: its child and fixed kin."""
        links, stack = [], [joint.child]
        while stack:
            link = self.links[stack.pop()]
            links.append(link)
            stack.extend(j.child for j in self.child_joints[link.name] if j.kind == 'fixed')
        return links

    def axis(self, joint: _Joint) -> Tuple[np.ndarray, np.ndarray]:
        """Return (a point of the joint's axis, its unit direction) in the root frame at q = 0."""
        frame = self.links[joint.parent].pose @ joint.origin
        return frame[:3, 3], frame[:3, :3] @ joint.axis

    # Tolerances -------------------------------------------------------------------------

    def is_zero_length(self, value: float) -> bool:
        return abs(value) <= TOLERANCE * self.size


def _same_direction(a: np.ndarray, b: Sequence[float]) -> bool:
    return float(np.linalg.norm(a - np.asarray(b, dtype=float))) <= TOLERANCE


def _fmt(vector) -> str:
    """Return a vector for a reason, without the round-off of cos(pi/2) and the like."""
    vector = np.asarray(vector, dtype=float)
    scale = float(np.max(np.abs(vector)))
    return '(' + ', '.join('0' if abs(v) <= 1e-12 * scale else f'{v:.9g}' for v in vector) + ')'


def _fmt_angle(angle: float) -> str:
    return f'{angle:.12g} rad ({math.degrees(angle):.9g} deg)'


def _limits(joint: _Joint, unbounded: Tuple[float, float]) -> Tuple[List[float], float, float]:
    """
    Return ([lower, upper], effort, velocity) of a chain joint's ``<limit>``.

    A continuous joint has the position range ``unbounded``, and infinite effort and velocity
    limits when it has no ``<limit>``.
    """
    where = joint.label()
    element = joint.limit
    if element is None:
        if joint.kind == 'continuous':
            return list(unbounded), math.inf, math.inf
        raise InvalidDescription(f'{where}: no <limit>; URDF requires one on a {joint.kind} '
                                 'joint')
    effort = _number(element, 'effort', where)
    velocity = _number(element, 'velocity', where)
    for attribute, value in (('effort', effort), ('velocity', velocity)):
        if value < 0.0:
            raise InvalidDescription(f'{where}: <limit {attribute}="{element.get(attribute)}">: '
                                     'must be >= 0')
    if joint.kind == 'continuous':
        return list(unbounded), effort, velocity
    lower = _number(element, 'lower', where, 0.0)     # URDF's defaults
    upper = _number(element, 'upper', where, 0.0)
    shown = ' '.join(f'{name}="{element.get(name)}"' if name in element.attrib
                     else f'(no {name}: 0)' for name in ('lower', 'upper'))
    if lower > upper:
        raise InvalidDescription(f'{where}: <limit {shown}>: not a range, lower > upper')
    return [lower, upper], effort, velocity


def _tool(description: _Description, d3: _Joint) -> _Link:
    """Return the tool link: the link ``tool`` when there is one, else d3's child link."""
    body = description.body(d3)
    if TOOL_LINK not in description.links:
        return body[0]
    tool = description.links[TOOL_LINK]
    if tool not in body:
        raise InvalidDescription(f'link {TOOL_LINK!r}: not moved by {d3.label()} alone (it must '
                                 f'be its child link {d3.child!r} or fixed to it)')
    return tool


MOVING_JOINT_TYPES = ('revolute', 'continuous', 'prismatic')


@dataclass(frozen=True)
class Mimic:
    """A ``<mimic>``: the joint follows ``joint`` as q = multiplier * q_joint + offset."""

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0      # [m or rad]


@dataclass(frozen=True)
class ArmJoint:
    """
    One moving joint of a fixed-base arm's URDF, as a simulator and the dynamics use it.

    lower, upper: the position limits [m or rad]; -inf, inf for a continuous joint and for a
        bound the ``<limit>`` does not give. effort [N or N.m], velocity [m/s or rad/s]: the
        ``<limit>`` values, inf where not given. damping [N.s/m or N.m.s/rad] and friction [N or
        N.m]: ``<dynamics>``, 0 where not given. mimic: the ``<mimic>``, or None.
    body_mass [kg], body_moments [kg.m^2]: the mass and principal moments (ascending, about
        their centre of mass) of the links the joint moves and no later joint, as Pinocchio
        merges them into its body.
    """

    name: str
    kind: str
    lower: float
    upper: float
    effort: float
    velocity: float
    damping: float
    friction: float
    mimic: Optional[Mimic] = None
    body_mass: float = 0.0
    body_moments: Tuple[float, float, float] = (0.0, 0.0, 0.0)


def _arm_limits(joint: _Joint) -> Tuple[float, float, float, float]:
    """Return (lower, upper, effort, velocity) of any moving joint: what its <limit> gives."""
    where = f'joint {joint.name!r}'
    lower, upper, effort, velocity = -math.inf, math.inf, math.inf, math.inf
    limit = joint.limit
    if limit is not None:
        effort = _number(limit, 'effort', where, math.inf)
        velocity = _number(limit, 'velocity', where, math.inf)
        for attribute, value in (('effort', effort), ('velocity', velocity)):
            if value < 0.0:
                raise InvalidDescription(f'{where}: <limit {attribute}="{limit.get(attribute)}">:'
                                         ' must be >= 0')
        if joint.kind != 'continuous':
            lower = _number(limit, 'lower', where, -math.inf)
            upper = _number(limit, 'upper', where, math.inf)
            if lower > upper:
                raise InvalidDescription(f'{where}: <limit lower="{limit.get("lower")}" '
                                         f'upper="{limit.get("upper")}">: not a range')
    return lower, upper, effort, velocity


def arm_joints(text) -> List[ArmJoint]:
    """
    Return the moving joints of a fixed-base arm's URDF, depth-first from the root link.

    For :mod:`kinodyn.core.rigid_body`, which models any such arm: the description is read as for
    the two arms here (XML, one tree of existing links, finite numbers, masses >= 0, ...), and
    besides refused with InvalidDescription, naming the joint, when a joint is floating or
    planar (not a fixed-base arm of one-axis joints), when a ``<mimic>`` names no moving joint,
    another mimic joint, or gives a multiplier or offset that is not a finite number, or when
    no joint moves. What else a description carries for other tools (``<ros2_control>``,
    ``<gazebo>``, ``<transmission>``, meshes, which are never opened, materials, comments,
    ``<safety_controller>``) is ignored; links without ``<inertial>`` have no mass.

    Examples
    --------
    >>> from kinodyn.core.urdf_writer import ppr_urdf
    >>> [(j.name, j.kind, j.upper) for j in arm_joints(ppr_urdf(ppr.PPRParams(2.0, 1.5, 0.5,
    ...                                                                       0.4)))]
    [('d1', 'prismatic', 10.0), ('d2', 'prismatic', 10.0), ('theta3', 'continuous', inf)]

    """
    description = _Description(text)
    joints = []
    for link in description.order:
        for joint in description.child_joints[link]:
            if joint.kind in ('floating', 'planar'):
                raise InvalidDescription(
                    f'joint {joint.name!r}: type {joint.kind}; only fixed-base arms are '
                    f'modelled, of {", ".join(MOVING_JOINT_TYPES)} and fixed joints')
            if joint.kind == 'fixed':
                continue
            element = description.joint_elements[joint.name]
            where = f'joint {joint.name!r}'
            dynamics = element.find('dynamics')
            damping = friction = 0.0
            if dynamics is not None:
                damping = _number(dynamics, 'damping', where, 0.0)
                friction = _number(dynamics, 'friction', where, 0.0)
            joints.append(ArmJoint(joint.name, joint.kind, *_arm_limits(joint),
                                   damping, friction, _read_mimic(description, joint, element),
                                   *_body(description, joint)))
    if not joints:
        raise InvalidDescription(f'{description.label()}: no moving joint (every joint is '
                                 'fixed): there are no dynamics to compute')
    return joints


def _read_mimic(description: _Description, joint: _Joint,
                element: ElementTree.Element) -> Optional[Mimic]:
    mimic = element.find('mimic')
    if mimic is None:
        return None
    where = f'joint {joint.name!r}'
    primary = description.joints.get(joint.mimic)
    if primary is None or primary.kind == 'fixed' or primary is joint:
        raise InvalidDescription(f'{where}: mimics joint {joint.mimic!r}, which is not '
                                 'another moving joint of the description')
    if primary.mimic is not None:
        raise InvalidDescription(f'{where}: mimics joint {primary.name!r}, itself a mimic '
                                 f'joint (of {primary.mimic!r}); a mimic joint must follow an '
                                 'independent one')
    values = [_number(mimic, name, where, default)
              for name, default in (('multiplier', 1.0), ('offset', 0.0))]
    return Mimic(primary.name, *values)


def moving_joints(text) -> List[Tuple[str, str]]:
    """
    Return the moving joints of a fixed-base arm's URDF as (name, type) (see arm_joints).

    Examples
    --------
    >>> from kinodyn.core.urdf_writer import ppr_urdf
    >>> moving_joints(ppr_urdf(ppr.PPRParams(2.0, 1.5, 0.5, 0.4)))
    [('d1', 'prismatic'), ('d2', 'prismatic'), ('theta3', 'continuous')]

    """
    return [(joint.name, joint.kind) for joint in arm_joints(text)]


def rrp_parameters_from_urdf(text) -> dict:
    """
    Return the RRP arm a URDF describes, as parameter values of rrp_ik.

    Keys: ``a1`` [m]; ``theta1_limits``, ``theta2_limits`` [rad] and ``d3_limits`` [m], each
    [lower, upper] from the joint's ``<limit>`` ([-pi, pi] for a continuous joint, which is
    every angle in the node's 2*pi-equivalent sense); ``joint_names``: the URDF names of the
    joints in the roles theta1, theta2, d3; and, which the node does not use,
    ``effort_limits`` and ``velocity_limits``: the three ``<limit effort velocity>`` values
    (inf for a continuous joint without ``<limit>``) and ``tool_link``: the link taken as the
    tool (``tool`` when there is one, else the child link of d3).

    The joints are found by their place in the chain, their types and their axes: theta1
    revolute (or continuous) about the root link's +z through its origin, theta2 revolute (or
    continuous) about +z at a1 > 0 along the root's +x at q = 0, d3 prismatic along the
    direction at -90 deg from link 1 (phi = theta1 + theta2 - pi/2); the tool's origin on the
    theta2 axis at d3 = 0 and at z = 0, its x axis along d3 and its z axis the root's z.
    Raises InvalidDescription, naming the element, for anything else.
    """
    description = _Description(text)
    theta1, theta2, d3 = description.moving_chain(
        RRP_ROLES, (('revolute', 'continuous'), ('revolute', 'continuous'), ('prismatic',)),
        'RRP')
    up = (0.0, 0.0, 1.0)
    point1, axis1 = description.axis(theta1)
    if not _same_direction(axis1, up):
        raise InvalidDescription(f'{theta1.label()}: axis {_fmt(axis1)} in {description.root}; '
                                 f"the model turns theta1 about {description.root}'s +z")
    if not description.is_zero_length(math.hypot(point1[0], point1[1])):
        raise InvalidDescription(
            f'{theta1.label()}: its axis passes through (x, y) = {_fmt(point1[:2])} m; the '
            f"model's theta1 axis is {description.root}'s z axis, through its origin")
    point2, axis2 = description.axis(theta2)
    if not _same_direction(axis2, up):
        raise InvalidDescription(f'{theta2.label()}: axis {_fmt(axis2)} in {description.root} '
                                 f'at q = 0; the model turns theta2 about +z')
    link1 = (point2 - point1)[:2]
    a1 = float(np.hypot(*link1))
    if description.is_zero_length(a1):
        raise InvalidDescription(f'{theta2.label()}: its axis is the theta1 axis (a1 = 0); the '
                                 'model needs a1 > 0')
    if not description.is_zero_length(link1[1]) or link1[0] < 0.0:
        raise InvalidDescription(
            f'{theta1.label()}: an offset of {_fmt_angle(math.atan2(link1[1], link1[0]))}: at '
            f"theta1 = 0 the theta2 axis must lie on {description.root}'s +x axis (model: "
            'Px = a1 cos(theta1) + d3 cos(phi))')
    point3, axis3 = description.axis(d3)
    if abs(axis3[2]) > TOLERANCE:
        raise InvalidDescription(f'{d3.label()}: axis {_fmt(axis3)} in {description.root} is '
                                 f"not in the x-y plane, where the model's d3 slides")
    offset = math.atan2(axis3[1], axis3[0])
    if abs(offset + HALF_PI) > TOLERANCE:
        raise InvalidDescription(
            f'{theta2.label()}: an offset of {_fmt_angle(offset)} from link 1 to the d3 axis '
            f'({d3.name!r}) at theta2 = 0; the model has -pi/2 = {-HALF_PI!r} (-90 deg): '
            'phi = theta1 + theta2 - pi/2')
    tool = _tool(description, d3)
    frame = tool.pose
    origin = frame[:3, 3]
    where = f'link {tool.name!r} (the tool)'
    if not description.is_zero_length(origin[2]):
        raise InvalidDescription(f"{where}: at z = {origin[2]:.9g} m; the model's tool is in "
                                 f"{description.root}'s x-y plane (z = 0)")
    along_tool = origin[:2] - point2[:2]
    across = axis3[0] * along_tool[1] - axis3[1] * along_tool[0]
    along = axis3[0] * along_tool[0] + axis3[1] * along_tool[1]
    if not description.is_zero_length(across):
        raise InvalidDescription(f'{where}: {across:.9g} m off the d3 axis ({d3.name!r}); the '
                                 "model's tool is on it")
    if not description.is_zero_length(along):
        raise InvalidDescription(
            f'{where}: {along:.9g} m along the d3 axis from the theta2 axis at d3 = 0; the '
            "model's d3 is the distance from the theta2 axis to the tool")
    if not (_same_direction(frame[:3, 0], axis3) and _same_direction(frame[:3, 2], up)):
        raise InvalidDescription(
            f'{where}: x axis {_fmt(frame[:3, 0])} and z axis {_fmt(frame[:3, 2])} at q = 0; '
            f"the model's tool has x along d3 (phi), {_fmt(axis3)}, and z up, (0, 0, 1)")
    half_turn = (-math.pi, math.pi)
    (lim1, eff1, vel1), (lim2, eff2, vel2), (lim3, eff3, vel3) = (
        _limits(theta1, half_turn), _limits(theta2, half_turn), _limits(d3, half_turn))
    values = {'a1': a1, 'theta1_limits': lim1, 'theta2_limits': lim2, 'd3_limits': lim3,
              'joint_names': [theta1.name, theta2.name, d3.name],
              'effort_limits': [eff1, eff2, eff3], 'velocity_limits': [vel1, vel2, vel3],
              'tool_link': tool.name}
    try:
        rrp.RRPArm.from_parameters(values)
    except ValueError as exc:       # e.g. an empty joint name
        raise InvalidDescription(f'{description.label()}: {exc}') from None
    return values


def _mass(description: _Description, joint: _Joint, symbol: str) -> Tuple[_Inertial, str]:
    """
    Return the mass a joint moves and no later joint, as one inertial, and which links hold it.

    The inertia is about the combined centre of mass (point masses apart add to it).
    """
    carriers = [link for link in description.body(joint) if link.inertial is not None]
    if not carriers:
        raise InvalidDescription(
            f'link {joint.child!r} (moved by {joint.label()}): no <inertial> on it or on a link '
            f'fixed to it, so the mass {symbol} is missing')
    names = ', '.join(repr(link.name) for link in carriers)
    label = f'link {names}' if len(carriers) == 1 else f'links {names}'
    return _combined(carriers), f'{label} (mass {symbol})'


def _combined(carriers: List[_Link]) -> _Inertial:
    """Return the links' inertials as one: about the combined centre (point masses add to it)."""
    total = sum(link.inertial.mass for link in carriers)
    if total > 0.0:
        centre = sum(link.inertial.mass * link.inertial.centre for link in carriers) / total
    else:
        centre = carriers[0].inertial.centre
    inertia = np.zeros((3, 3))
    for link in carriers:
        r = link.inertial.centre - centre
        inertia += link.inertial.inertia + link.inertial.mass * (r @ r * np.eye(3)
                                                                 - np.outer(r, r))
    return _Inertial(total, centre, inertia)


def _body(description: _Description, joint: _Joint) -> Tuple[float, Tuple[float, ...]]:
    """
    Return the mass [kg] and principal moments [kg.m^2] of the links ``joint`` moves.

    Its child and the links fixed to it, as Pinocchio merges them; the moments about their
    centre of mass, ascending (no inertial on them: 0 and zeros).
    """
    carriers = [link for link in description.body(joint) if link.inertial is not None]
    if not carriers:
        return 0.0, (0.0, 0.0, 0.0)
    inertial = _combined(carriers)
    return inertial.mass, tuple(np.linalg.eigvalsh(inertial.inertia).tolist())


def ppr_parameters_from_urdf(text) -> dict:
    """
    Return the PPR arm a URDF describes, as parameter values of ppr_dynamics and ppr_sim.

    Keys: ``mass_a``, ``mass_b``, ``mass_c`` [kg] (the masses that d1, d2 and theta3 move:
    each joint's child link and the links fixed to it); ``a3`` [m]; ``joint_names``: the URDF
    names of the joints in the roles d1, d2, theta3; ``position_lower_limits`` and
    ``position_upper_limits`` [m, m, rad] from the ``<limit>`` lower and upper values (-inf and
    inf for a continuous theta3), as ppr_sim's hard stops; ``effort_limits`` [N, N, N.m] and
    ``velocity_limits`` [m/s, m/s, rad/s], the ``<limit effort velocity>`` values (inf for a
    continuous theta3 without ``<limit>``). ``gravity`` is not in a URDF.

    The joints are found by their place in the chain, their types and their axes: d1
    prismatic along a horizontal Z0, d2 prismatic along the root link's +z (Y0), theta3
    revolute (or continuous) about X0 = Y0 x Z0. At q = 0, mass B is at mass A (frame 0's
    origin; where the arm is mounted on the root link only shifts the potential energy),
    the theta3 axis passes through B, and mass C is at a3 > 0 along -Z0 from B, with no
    rotational inertia. Raises InvalidDescription, naming the element, for anything else.
    """
    description = _Description(text)
    d1, d2, theta3 = description.moving_chain(
        PPR_ROLES, (('prismatic',), ('prismatic',), ('revolute', 'continuous')), 'PPR')
    root = description.root
    y0 = np.array([0.0, 0.0, 1.0])
    _, z0 = description.axis(d1)
    if abs(z0[2]) > TOLERANCE:
        raise InvalidDescription(
            f"{d1.label()}: axis {_fmt(z0)} in {root} is not horizontal; the model's d1 "
            f"slides along Z0, perpendicular to gravity ({root}'s -z)")
    _, axis2 = description.axis(d2)
    if not _same_direction(axis2, y0):
        raise InvalidDescription(
            f"{d2.label()}: axis {_fmt(axis2)} in {root}; the model's d2 slides along Y0 = "
            f"{root}'s +z, against gravity")
    x0 = np.cross(y0, z0)
    point3, axis3 = description.axis(theta3)
    if not _same_direction(axis3, x0):
        raise InvalidDescription(
            f"{theta3.label()}: axis {_fmt(axis3)} in {root}; the model's theta3 turns about "
            f'X0 = Y0 x Z0 = {_fmt(x0)} (y_C = d2 + a3 sin(theta3))')
    mass_a, label_a = _mass(description, d1, 'mA')
    mass_b, label_b = _mass(description, d2, 'mB')
    mass_c, label_c = _mass(description, theta3, 'mC')
    a_to_b = mass_b.centre - mass_a.centre
    if not description.is_zero_length(float(np.linalg.norm(a_to_b))):
        raise InvalidDescription(
            f'{label_b}: {_fmt(a_to_b)} m from {label_a} at d1 = d2 = 0 (in {root}); in the '
            'model B = (d2, d1) and A = (0, d1): they coincide at d2 = 0')
    b_from_axis = mass_b.centre - point3
    b_from_axis -= (b_from_axis @ x0) * x0
    if not description.is_zero_length(float(np.linalg.norm(b_from_axis))):
        raise InvalidDescription(
            f'{theta3.label()}: its axis passes {np.linalg.norm(b_from_axis):.9g} m from '
            f"{label_b}; the model's theta3 turns link 3 about B")
    b_to_c = mass_c.centre - mass_b.centre
    off_plane, up, along_z0 = float(b_to_c @ x0), float(b_to_c @ y0), float(b_to_c @ z0)
    if not description.is_zero_length(off_plane):
        raise InvalidDescription(
            f'{label_c}: {off_plane:.9g} m off the plane of motion (along X0, the theta3 '
            "axis); the model's C moves in the Y0-Z0 plane of A and B")
    a3 = -along_z0
    if not description.is_zero_length(up) or a3 <= 0.0 or description.is_zero_length(a3):
        raise InvalidDescription(
            f'{label_c}: at theta3 = 0 it is {_fmt((up, along_z0))} m from B in (Y0, Z0); the '
            f'model has C at (0, -a3), a3 > 0, hanging along -Z0 (an offset of '
            f'{_fmt_angle(math.atan2(up, -along_z0))} in theta3, z_C = d1 - a3 cos(theta3))')
    rotational = float(np.max(np.abs(mass_c.inertia)))
    if rotational > TOLERANCE * max(mass_c.mass * a3 * a3, 1e-300):
        raise InvalidDescription(
            f"{label_c}: rotational inertia about C up to {rotational:.9g} kg.m^2; the model's "
            'C is a point mass')
    for label, value, symbol in ((label_b, mass_b.mass, 'mB'), (label_c, mass_c.mass, 'mC')):
        if value <= 0.0:
            raise InvalidDescription(f'{label}: {value} kg; the model needs {symbol} > 0 (with '
                                     f'{symbol} = 0 the mass matrix is singular)')
    lower, upper, efforts, velocities = [], [], [], []
    for joint in (d1, d2, theta3):
        (low, high), effort, velocity = _limits(joint, (-math.inf, math.inf))
        lower.append(low)
        upper.append(high)
        efforts.append(effort)
        velocities.append(velocity)
    values = {'mass_a': mass_a.mass, 'mass_b': mass_b.mass, 'mass_c': mass_c.mass, 'a3': a3,
              'joint_names': [d1.name, d2.name, theta3.name],
              'position_lower_limits': lower, 'position_upper_limits': upper,
              'effort_limits': efforts, 'velocity_limits': velocities}
    try:
        ppr.check_params(mass_a.mass, mass_b.mass, mass_c.mass, a3, 0.0)
    except ValueError as exc:
        raise InvalidDescription(f'{description.label()}: {exc}') from None
    return values
