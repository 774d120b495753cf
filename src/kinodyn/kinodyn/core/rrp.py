# SPDX-License-Identifier: Apache-2.0
"""
Planar RRP arm: closed-form forward and inverse kinematics.

The derivation is in ``docs/robots.md``, section 1 (section numbers below refer to it).
Joints: theta1 (revolute, at the base) [rad], theta2 (revolute) [rad], d3 (prismatic) [m];
link 1 has length ``a1`` [m]. The tool pose (Px, Py, phi) is in the base frame: Px, Py [m],
phi [rad].

Pure Python (``math``; many poses at once, vectorised: :mod:`kinodyn.core.rrp_batch`): no ROS
imports, so it can be used and tested without a middleware.

Examples
--------
>>> arm = RRPArm(a1=1.0, d3_limits=(0.0, 2.0))
>>> result = solve_ik(arm, 1.1, 0.6, 0.0)
>>> result.status.name, len(result.solutions)
('SOLVED', 2)
>>> [round(v, 3) for v in forward_kinematics(arm, *result.solutions[0])]
[1.1, 0.6, 0.0]
>>> [round(v, 3) for v in solve_ik(arm, 1.1, 0.6, 0.0, seed=(0.6, 0.9, 0.3)).solutions[0]]
[0.644, 0.927, 0.3]

"""
from dataclasses import dataclass, fields
from enum import IntEnum
from functools import cached_property
import math
import sys
from typing import Any, Mapping, NamedTuple, Optional, Sequence, Tuple

import numpy as np

TWO_PI = 2.0 * math.pi
HALF_PI = 0.5 * math.pi
PI = math.pi
PI_SQUARED = PI * PI
# The discriminant of a pose far beyond reach (|h| > 1e154 m) overflows; it is reported as the
# most negative float instead of -inf, so that every number in an answer is finite.
MOST_NEGATIVE = -sys.float_info.max

DEFAULT_JOINT_NAMES = ('theta1', 'theta2', 'd3')

# Every limit check accepts values this far outside the limit (and reports them unmoved), so
# that rounding cannot refuse a pose exactly on a limit (d3 = -6e-17 for a retracted arm):
# lengths by LIMIT_TOLERANCE times the arm's reach (a1 plus the largest |d3| limit) [m], angles
# by ANGLE_TOLERANCE [rad]. The scalar and the batch paths use the same widened limits.
LIMIT_TOLERANCE = 1e-12
ANGLE_TOLERANCE = 1e-12


class IKStatus(IntEnum):
    """Outcome of an IK query; the values are those of kinodyn_interfaces/srv/SolveIK."""

    SOLVED = 0
    UNREACHABLE = 1
    OUT_OF_LIMITS = 2
    INVALID_INPUT = 3


def check_limits(name: str, limits: Sequence[float]) -> Tuple[float, float]:
    """Return ``limits`` as a (lower, upper) pair of floats, or raise ValueError saying why."""
    if len(limits) != 2:
        raise ValueError(f'{name} must be [lower, upper], got {len(limits)} value(s)')
    lower, upper = float(limits[0]), float(limits[1])
    if not (math.isfinite(lower) and math.isfinite(upper)):
        raise ValueError(f'{name} must be finite, got [{lower}, {upper}]')
    if lower > upper:
        raise ValueError(f'{name}: lower limit {lower} is above upper limit {upper}')
    return lower, upper


@dataclass(frozen=True)
class RRPArm:
    """
    Geometry and joint limits of the RRP arm (validated on construction).

    a1: length of link 1 [m], > 0.
    theta1_limits, theta2_limits: inclusive (lower, upper) [rad]; an angle is within them when
        some 2*pi-equivalent of it is (docs/robots.md, section 1.4).
    d3_limits: inclusive (lower, upper) of the prismatic joint [m].
    singularity_tolerance: relative tolerance on D = a1^2 - h^2 (D is compared with tol * a1^2)
        under which the two IK branches are taken to coincide; in [0, 1).
    joint_names: the names of (theta1, theta2, d3), used in messages.

    Examples
    --------
    >>> RRPArm(a1=0.5).d3_limits
    (0.0, 2.0)

    """

    a1: float
    theta1_limits: Tuple[float, float] = (-math.pi, math.pi)
    theta2_limits: Tuple[float, float] = (-math.pi, math.pi)
    d3_limits: Tuple[float, float] = (0.0, 2.0)
    singularity_tolerance: float = 1e-9
    joint_names: Tuple[str, str, str] = DEFAULT_JOINT_NAMES

    def __post_init__(self):
        if not (math.isfinite(self.a1) and self.a1 > 0.0):
            raise ValueError(f'a1 must be a finite length > 0 m, got {self.a1}')
        if not (0.0 <= self.singularity_tolerance < 1.0):
            # (at 1 every reachable pose would count as the boundary, D <= a1^2 always)
            raise ValueError(
                f'singularity_tolerance must be in [0, 1), got {self.singularity_tolerance}')
        names = tuple(self.joint_names)
        if len(names) != 3 or len(set(names)) != 3 or not all(names):
            raise ValueError(
                f'joint_names must be 3 distinct non-empty names, got {list(names)}')
        for name in ('theta1_limits', 'theta2_limits', 'd3_limits'):
            check_limits(name, getattr(self, name))

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> 'RRPArm':
        """
        Return the arm that parameter values describe, as floats and tuples.

        ``values`` maps the names of the fields (the node's parameter names, see
        config/rrp_ik.yaml) to values; a missing name takes the field's default.
        Raises ValueError, saying why, when the values describe no arm.

        Examples
        --------
        >>> RRPArm.from_parameters({'a1': 2, 'd3_limits': [0, 3]}).d3_limits
        (0.0, 3.0)

        """
        given = {f.name: values[f.name] for f in fields(cls) if f.name in values}
        for name in ('theta1_limits', 'theta2_limits', 'd3_limits'):
            if name in given:
                given[name] = check_limits(name, given[name])
        for name in ('a1', 'singularity_tolerance'):
            if name in given:
                given[name] = _real(name, given[name])
        if 'joint_names' in given:
            given['joint_names'] = tuple(given['joint_names'])
        return cls(**given)

    @cached_property
    def checked_limits(self) -> Tuple[Tuple[float, float], ...]:
        """
        Return the limits of (theta1, theta2, d3) that the checks use: widened by the tolerances.

        Angles by ANGLE_TOLERANCE [rad]; d3 by LIMIT_TOLERANCE times the reach, a1 plus the
        largest |d3| limit [m].
        """
        reach = self.a1 + max(abs(self.d3_limits[0]), abs(self.d3_limits[1]))
        widened = []
        for (lower, upper), tolerance in ((self.theta1_limits, ANGLE_TOLERANCE),
                                          (self.theta2_limits, ANGLE_TOLERANCE),
                                          (self.d3_limits, LIMIT_TOLERANCE * reach)):
            widened.append((lower - tolerance, upper + tolerance))
        return tuple(widened)

    @cached_property
    def angle_limits_within_pi(self) -> Tuple[float, float, float, float]:
        """
        (theta1 lower, upper, theta2 lower, upper) [rad], checked limits clipped to [-pi, pi].

        solve_ik puts its angles in (-pi, pi]; there an angle within the clipped limits is
        its own equivalent closest to 0 (pi included: of pi and -pi, the larger), and any
        other needs :func:`angle_within`.
        """
        (t1_lower, t1_upper), (t2_lower, t2_upper), _ = self.checked_limits
        return (max(t1_lower, -math.pi), min(t1_upper, math.pi),
                max(t2_lower, -math.pi), min(t2_upper, math.pi))


def _real(name: str, value) -> float:
    """Return ``value`` as a float, or raise ValueError unless it is a real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f'{name} must be a real number, got {value!r}')
    return float(value)


class IKResult(NamedTuple):
    """
    Answer of :func:`solve_ik`.

    solutions: the valid branches as (theta1 [rad], theta2 [rad], d3 [m]) tuples: without a
        seed the d3 = P.u + sqrt(D) branch first; with one, the branch closer to the seed
        first (|theta1 - s1| + |theta2 - s2| + |d3 - s3|; a tie keeps the + branch first).
    discriminant: Delta = 4 (a1^2 - h^2) [m^2] of the quadratic in d3; NaN for invalid input,
        MOST_NEGATIVE when it overflows (a pose more than 1e154 m from the base).
    singular: the two branches coincide (workspace boundary).
    detail: the facts behind ``message``, which is formatted only when read: (px, py, phi,
        seed) for invalid input, (h, a1) when unreachable,
        (arm, ((index, (theta1, theta2, d3)), ...)) for each dropped branch (index 0: the
        + branch or the boundary one, 1: the - branch), else ().
    """

    status: IKStatus
    solutions: Tuple[Tuple[float, float, float], ...]
    discriminant: float
    singular: bool
    detail: tuple = ()

    @property
    def message(self) -> str:
        """Human-readable outcome: the branch count, or why there is no (or one fewer) branch."""
        return _describe(self)


def angle_within(angle: float, lower: float, upper: float,
                 target: float = 0.0) -> Optional[float]:
    """
    Return the 2*pi-equivalent of ``angle`` in [lower, upper] closest to ``target``, or None.

    All in rad. Of two equivalents equally close to ``target``, the larger (so with limits
    [-pi, pi] and target 0, an angle of exactly -pi is reported as +pi). The reported value is
    clamped into [lower, upper] against the last-ulp rounding of ``angle + 2 pi k``.

    Examples
    --------
    >>> angle_within(3.0, 4.0, 10.0)      # 3 + 2 pi
    9.283185307179586
    >>> angle_within(3.0, -10.0, 10.0, target=-3.0)      # 3 - 2 pi
    -3.2831853071795862
    >>> angle_within(-math.pi, -math.pi, math.pi)
    3.141592653589793

    """
    if not math.isfinite(angle):               # overflowed arithmetic on a huge pose
        return None
    k_lower = math.ceil((lower - angle) / TWO_PI)
    k_upper = math.floor((upper - angle) / TWO_PI)
    if k_lower > k_upper:
        return None
    # |angle + 2 pi k - target| is convex in k: the best k is one of the two next to
    # (target - angle) / 2 pi, or the nearest end of the allowed range of k.
    k_near = math.floor((target - angle) / TWO_PI)
    below = angle + min(max(k_near, k_lower), k_upper) * TWO_PI
    above = angle + min(max(k_near + 1, k_lower), k_upper) * TWO_PI
    best = above if abs(above - target) <= abs(below - target) else below
    return min(max(best, lower), upper)


def wrap_to_pi(angle: float) -> float:
    """Return ``angle`` [rad] wrapped to (-pi, pi]."""
    wrapped = math.remainder(angle, TWO_PI)
    return math.pi if wrapped == -math.pi else wrapped


def forward_kinematics(arm: RRPArm, theta1: float, theta2: float, d3: float):
    """
    Return the tool pose (Px [m], Py [m], phi [rad] in (-pi, pi]) of joint values.

    theta1, theta2 [rad], d3 [m]; docs/robots.md, section 1.1. Never raises: joint values whose
    arithmetic overflows (theta1 + theta2 beyond the largest float) give NaN or inf, which the
    caller refuses.

    Examples
    --------
    >>> forward_kinematics(RRPArm(a1=1.0), 0.0, math.pi / 2, 0.5)
    (1.5, 0.0, 0.0)

    """
    phi = theta1 + theta2 - HALF_PI
    if not (math.isfinite(phi) and math.isfinite(d3)):
        return math.nan, math.nan, math.nan    # math.cos(inf) would raise
    px = arm.a1 * math.cos(theta1) + d3 * math.cos(phi)
    py = arm.a1 * math.sin(theta1) + d3 * math.sin(phi)
    return px, py, wrap_to_pi(phi)


def solve_ik(arm: RRPArm, px: float, py: float, phi: float,
             seed: Optional[Sequence[float]] = None) -> IKResult:
    """
    Return every joint-limit-valid (theta1, theta2, d3) that puts the tool at (px, py, phi).

    px, py [m] and phi [rad] in the base frame. Never raises for a float input.
    ``seed``: None, or joint values (s1 [rad], s2 [rad], s3 [m]) to stay close to (MoveIt's
    ik_seed_state): each reported angle is then the 2*pi-equivalent within its limits closest
    to the seed's angle (without a seed: closest to 0), and the branches are ordered by
    |theta1 - s1| + |theta2 - s2| + |d3 - s3| on the reported values (a tie keeps the + branch
    first). A seed that is not three finite values is INVALID_INPUT.
    docs/robots.md, sections 1.2-1.4: with u = (cos phi, sin phi) and n = (sin phi, -cos phi),
    d3 = P.u -+ sqrt(D), D = a1^2 - h^2, h = P.n; the end of link 1, P - d3 u = h n -+ sqrt(D) u,
    is at the polar angle phi - pi/2 -+ alpha with alpha = atan2(sqrt(D), h) in [0, pi], so
    theta1 = phi - pi/2 -+ alpha and theta2 = pi +- alpha (one arctangent for both branches).

    Examples
    --------
    >>> result = solve_ik(RRPArm(a1=1.0), 0.0, 3.0, 0.0)
    >>> result.status.name, result.message
    ('UNREACHABLE', 'unreachable: the tool axis passes 3 m from the base, farther than a1 = 1 m')

    """
    if seed is not None and not _finite_seed(seed):
        return IKResult(IKStatus.INVALID_INPUT, (), math.nan, False, (px, py, phi, seed))
    a1 = arm.a1
    tolerance = arm.singularity_tolerance * a1 * a1
    phi_given = phi
    if not phi * phi <= PI_SQUARED:
        # phi is not finite, or beyond [-pi, pi]: taken modulo 2 pi (exactly, as solve_ik_batch
        # does), so that every angle below is within [-pi, pi].
        if not math.isfinite(phi):
            return IKResult(IKStatus.INVALID_INPUT, (), math.nan, False, (px, py, phi, seed))
        phi = math.remainder(phi, TWO_PI)
    cos_phi, sin_phi = math.cos(phi), math.sin(phi)
    p_dot_u = px * cos_phi + py * sin_phi      # projection of P on the tool axis
    # signed distance from the base to the tool-axis line
    h = px * sin_phi - py * cos_phi
    D = a1 * a1 - h * h                        # = Delta / 4
    if not D >= -tolerance:
        # Unreachable, or px or py is not finite (NaN or inf there makes D NaN or -inf).
        if math.isfinite(px) and math.isfinite(py):
            return IKResult(IKStatus.UNREACHABLE, (), max(4.0 * D, MOST_NEGATIVE), False,
                            (h, a1))
        return IKResult(IKStatus.INVALID_INPUT, (), math.nan, False, (px, py, phi_given, seed))
    singular = D <= tolerance                  # a double root: the branches meet
    root = 0.0 if singular else math.sqrt(D)
    alpha = math.atan2(root, h)
    base = phi - HALF_PI
    # + branch: d3 = P.u + sqrt(D), theta1 = phi - pi/2 - alpha, theta2 = pi + alpha, each
    # wrapped into (-pi, pi], atan2's range (pi, not -pi, on the seam).
    theta1 = base - alpha
    if theta1 <= -math.pi:
        theta1 += TWO_PI
    theta2 = alpha - math.pi
    if theta2 <= -math.pi:
        theta2 += TWO_PI
    raw_plus = (theta1, theta2, p_dot_u + root)
    plus = _within_limits(arm, raw_plus, seed)
    if singular:
        if plus is not None:
            return IKResult(IKStatus.SOLVED, (plus,), 4.0 * D, True)
        return IKResult(IKStatus.OUT_OF_LIMITS, (), 4.0 * D, True, (arm, ((0, raw_plus),)))
    # - branch: d3 = P.u - sqrt(D), theta1 = phi - pi/2 + alpha, theta2 = pi - alpha.
    theta1 = base + alpha
    if theta1 > math.pi:
        theta1 -= TWO_PI
    elif theta1 <= -math.pi:
        theta1 += TWO_PI
    raw_minus = (theta1, math.pi - alpha, p_dot_u - root)
    minus = _within_limits(arm, raw_minus, seed)
    if plus is not None and minus is not None:   # the common answer: both branches
        if seed is not None and seed_distance(minus, seed) < seed_distance(plus, seed):
            plus, minus = minus, plus          # the branch closer to the seed first
        return IKResult(IKStatus.SOLVED, (plus, minus), 4.0 * D, False)
    dropped = tuple((index, raw) for index, (raw, valid)
                    in enumerate(((raw_plus, plus), (raw_minus, minus))) if valid is None)
    solutions = tuple(branch for branch in (plus, minus) if branch is not None)
    return IKResult(IKStatus.SOLVED if solutions else IKStatus.OUT_OF_LIMITS, solutions,
                    4.0 * D, False, (arm, dropped))


def seed_distance(branch: Sequence[float], seed: Sequence[float]) -> float:
    """
    Return |theta1 - s1| + |theta2 - s2| + |d3 - s3| (rad and m, unweighted).

    The distance by which the branches of a seeded answer are ordered.

    Examples
    --------
    >>> seed_distance((1.0, -1.0, 0.5), (0.5, 0.0, 0.0))
    2.0

    """
    return abs(branch[0] - seed[0]) + abs(branch[1] - seed[1]) + abs(branch[2] - seed[2])


def _finite_seed(seed) -> bool:
    """Tell whether ``seed`` is three finite numbers."""
    try:
        return len(seed) == 3 and all(math.isfinite(value) for value in seed)
    except TypeError:
        return False


def _within_limits(arm: RRPArm, branch, seed=None):
    """
    Return ``branch`` (theta1, theta2, d3) as reported, or None when it breaks a limit.

    Each angle (in (-pi, pi]) is replaced by its equivalent within the arm's limits closest
    to the seed's angle, or to 0 without a seed; without a seed and within the limits
    clipped to [-pi, pi] that is the angle itself.
    """
    theta1, theta2, d3 = branch
    theta1_limits, theta2_limits, (d3_lower, d3_upper) = arm.checked_limits
    if not d3_lower <= d3 <= d3_upper:
        return None
    if seed is None:
        t1_lower, t1_upper, t2_lower, t2_upper = arm.angle_limits_within_pi
        if t1_lower <= theta1 <= t1_upper and t2_lower <= theta2 <= t2_upper:
            return branch
        theta1 = angle_within(theta1, *theta1_limits)
        theta2 = angle_within(theta2, *theta2_limits)
    else:
        theta1 = angle_within(theta1, *theta1_limits, target=seed[0])
        theta2 = angle_within(theta2, *theta2_limits, target=seed[1])
    if theta1 is None or theta2 is None:
        return None
    return theta1, theta2, d3


def _describe(result: IKResult) -> str:
    """Return IKResult.message: the facts in ``result.detail`` as a sentence."""
    status, detail = result.status, result.detail
    if not detail:                             # solved, no branch dropped: the common answer
        return ('1 branch (workspace boundary: the branches coincide)' if result.singular
                else '2 branches')
    if status is IKStatus.INVALID_INPUT:
        px, py, phi, seed = detail
        if seed is not None and not _finite_seed(seed):
            return f'seed must be 3 finite joint values, got {_short(seed)}'
        return f'pose must be finite, got x={px}, y={py}, theta={phi}'
    if status is IKStatus.UNREACHABLE:
        h, a1 = detail
        return (f'unreachable: the tool axis passes {abs(h):.6g} m from the base, '
                f'farther than a1 = {a1:.6g} m')
    arm, dropped = detail
    labels = ('boundary',) if result.singular else ('+', '-')
    violations = '; '.join(_describe_violation(arm, labels[index], branch)
                           for index, branch in dropped)
    if status is IKStatus.OUT_OF_LIMITS:
        return 'out of limits: ' + violations
    return '1 branch; dropped ' + violations


def _short(values) -> str:
    """Return ``values`` for a message: a list of at most 5 items, or its repr (bounded)."""
    try:
        items = list(values)
    except TypeError:
        return repr(values)[:80]
    shown = ', '.join(repr(item) for item in items[:5])
    return f'[{shown}{", ..." if len(items) > 5 else ""}]'


def _describe_violation(arm: RRPArm, label: str, branch) -> str:
    """Say which joint limits the branch (theta1, theta2, d3) breaks, for a message."""
    broken = []
    checked = arm.checked_limits
    for joint, (lower, upper) in ((0, arm.theta1_limits), (1, arm.theta2_limits)):
        angle = branch[joint]
        if angle_within(angle, *checked[joint]) is None:
            broken.append(f'{arm.joint_names[joint]} = {wrap_to_pi(angle):.6g} rad has no '
                          f'2*pi-equivalent within [{lower:.6g}, {upper:.6g}] rad')
    d3, (lower, upper), (checked_lower, checked_upper) = branch[2], arm.d3_limits, checked[2]
    if d3 < checked_lower:
        broken.append(f'{arm.joint_names[2]} = {d3:.6g} m is below the lower limit {lower:.6g} m')
    elif d3 > checked_upper:
        broken.append(f'{arm.joint_names[2]} = {d3:.6g} m is above the upper limit {upper:.6g} m')
    return f'{label} branch: ' + ', '.join(broken)
