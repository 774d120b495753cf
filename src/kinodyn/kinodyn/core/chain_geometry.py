# SPDX-License-Identifier: Apache-2.0
"""
The serial chain of a URDF, and its geometry made exact where it nearly is (for chain_ik).

:func:`chain_from_xml` finds the moving joints from ``base_link`` to ``tip_link`` (refusing a
mimic or prismatic joint among them); the axes ``H`` and offsets ``P`` themselves are read
from Pinocchio's model (:class:`kinodyn.core.chain_ik.ChainIK`, docs/robots.md, section 4).
:func:`idealise` makes axes that are nearly parallel, or nearly meet, exactly so (real URDFs
round their angles), and :func:`axis_signs` turns an axis antiparallel to an earlier one, so
that EAIK recognises the chain's family. Units: m and rad. No ROS import: numpy only.
"""
import math
from typing import Tuple
from xml.etree import ElementTree

from kinodyn.core.reasons import listed
from kinodyn.core.urdf import InvalidDescription
import numpy as np


def chain_from_xml(text: str, base_link: str, tip_link: str):
    """
    Return (root link, base link, [(joint, type), ...] from base to tip) of the URDF ``text``.

    Only the tree structure and the mimic tags are read here (Pinocchio reads the rest).
    """
    try:
        robot = ElementTree.fromstring(text)
    except ElementTree.ParseError as exc:
        raise InvalidDescription(f'XML: {exc}') from None
    if robot.tag != 'robot':
        raise InvalidDescription(f'XML: the root element is <{robot.tag}>, a URDF has <robot>')
    links = [link.get('name') for link in robot.findall('link')]
    parent_joint = {}
    for joint in robot.findall('joint'):
        parent, child = joint.find('parent'), joint.find('child')
        if parent is None or child is None:
            raise InvalidDescription(f'joint {joint.get("name")!r}: no parent or child link')
        parent_joint[child.get('link')] = (joint.get('name'), joint.get('type'),
                                           parent.get('link'), joint.find('mimic') is not None)
    roots = [link for link in links if link not in parent_joint]
    if len(roots) != 1:
        raise InvalidDescription(f'robot {robot.get("name", "")!r}: {len(roots)} root links '
                                 f'{listed(roots)}; a URDF is one tree with one root link')
    base = base_link or roots[0]
    for name, role in ((base, 'base_link'), (tip_link, 'tip_link')):
        if name not in links:
            raise InvalidDescription(f'{role} {name!r}: no such link in the URDF')
    chain, link = [], tip_link
    while link != base:
        if link not in parent_joint:
            raise InvalidDescription(f'tip_link {tip_link!r} is not below base_link {base!r}: '
                                     f'the path from the root to it does not pass {base!r}')
        name, kind, parent, mimic = parent_joint[link]
        if kind != 'fixed':
            if mimic:
                raise InvalidDescription(
                    f'joint {name!r}: a mimic joint in the chain from {base!r} to '
                    f'{tip_link!r}; its motion is not free, so the chain has no IK here')
            if kind != 'revolute' and kind != 'continuous':
                raise InvalidDescription(
                    f'joint {name!r}: a {kind} joint in the chain from {base!r} to '
                    f'{tip_link!r}; only revolute and continuous joints are solved')
            chain.append((name, kind))
        link = parent
    return roots[0], base, chain[::-1]


def skew_distance(p1, h1, p2, h2) -> Tuple[float, np.ndarray]:
    """Return (distance, vector from line 1 to line 2 along the common normal) of two lines."""
    normal = np.cross(h1, h2)
    norm = float(np.linalg.norm(normal))
    d = p2 - p1
    if norm < 1e-12:                                   # parallel: the offset across them
        across = d - h1 * float(d @ h1)
        return float(np.linalg.norm(across)), across
    normal /= norm
    along = float(d @ normal)
    return abs(along), normal * along


def idealise(H: np.ndarray, P: np.ndarray, tolerance: float):
    """
    Return (H', P', largest change) with near relations made exact.

    An axis whose direction is within ``tolerance`` [rad] of an earlier axis's (or its
    opposite) takes that direction; one whose line passes within ``tolerance`` [m] of an
    earlier line's point where two earlier lines meet is moved through that point, else one
    that passes within ``tolerance`` of an earlier line (crossing or parallel) is moved onto
    it. Each axis is moved parallel to itself; the offsets P follow from the moved points.
    """
    n = len(H)
    points = np.cumsum(P[:n], axis=0)                  # a point of each axis (the joint origin)
    tip = points[-1] + P[n]
    ideal_h = H.copy()
    change = 0.0
    for i in range(n):
        for j in range(i):
            cosine = float(H[i] @ ideal_h[j])
            angle = line_angle(H[i], ideal_h[j])
            if angle <= tolerance:
                ideal_h[i] = ideal_h[j] if cosine > 0 else -ideal_h[j]
                change = max(change, angle)
                break
    ideal_p = points.copy()
    meets = []                                         # points where two ideal lines meet
    for i in range(n):
        moved = None
        for point in meets:
            offset = point - ideal_p[i]
            offset -= ideal_h[i] * float(offset @ ideal_h[i])
            distance = float(np.linalg.norm(offset))
            if 0.0 < distance <= tolerance:
                moved = offset
                break
        if moved is None:
            for j in range(i):
                distance, across = skew_distance(ideal_p[i], ideal_h[i], ideal_p[j],
                                                 ideal_h[j])
                if 0.0 < distance <= tolerance:
                    moved = across
                    break
        if moved is not None:
            change = max(change, float(np.linalg.norm(moved)))
            ideal_p[i] = ideal_p[i] + moved
        for j in range(i):
            if abs(float(ideal_h[i] @ ideal_h[j])) > 1.0 - 1e-15:
                continue
            distance, across = skew_distance(ideal_p[i], ideal_h[i], ideal_p[j], ideal_h[j])
            if distance <= 1e-12:                      # they meet: where
                h1, h2 = ideal_h[i], ideal_h[j]
                d = ideal_p[j] - ideal_p[i]
                c = float(h1 @ h2)
                t = (float(d @ h1) - c * float(d @ h2)) / (1.0 - c * c)
                meets.append(ideal_p[i] + t * h1)
    offsets = np.diff(np.vstack([np.zeros(3), ideal_p, tip]), axis=0)
    return ideal_h, offsets, change


def line_angle(h1: np.ndarray, h2: np.ndarray) -> float:
    """Return the angle [rad] in [0, π/2] between the lines of two unit vectors."""
    # (atan2 of sine and cosine: acos of a cosine near 1 loses half the digits, 2e-10 -> 0)
    (a, b, c), (d, e, f) = h1.tolist(), h2.tolist()       # (np.cross costs 10 µs a call)
    x, y, z = b * f - c * e, c * d - a * f, a * e - b * d
    return math.atan2(math.sqrt(x * x + y * y + z * z), abs(a * d + b * e + c * f))


def axis_signs(H: np.ndarray, tolerance: float) -> np.ndarray:
    """
    Return +1 or -1 per axis: -1 for one antiparallel to an earlier one, as given to EAIK.

    Antiparallel: within ``tolerance`` [rad]; an axis turned with its angle negated is the
    same joint.
    """
    signs = np.ones(len(H))
    for i in range(len(H)):
        for j in range(i):
            cosine = float(H[i] @ H[j]) * signs[j]
            if line_angle(H[i], H[j]) <= tolerance:
                signs[i] = 1.0 if cosine > 0 else -1.0
                break
    return signs
