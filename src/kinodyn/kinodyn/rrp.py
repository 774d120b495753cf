# SPDX-License-Identifier: Apache-2.0
"""
Planar RRP arm: closed-form forward and inverse kinematics.

The derivation is in ``docs/robots.md``, section 1 (section numbers below refer to it).
Joints: theta1 (revolute, at the base) [rad], theta2 (revolute) [rad], d3 (prismatic) [m];
link 1 has length ``a1`` [m]. The tool pose (Px, Py, phi) is in the base frame: Px, Py [m],
phi [rad].

Pure Python (``math`` for one pose, ``numpy`` for many): no ROS imports, so it can be used and
tested without a middleware.

Examples
--------
>>> arm = RRPArm(a1=1.0, d3_limits=(0.0, 2.0))
>>> result = solve_ik(arm, 1.1, 0.6, 0.0)
>>> result.status.name, len(result.solutions)
('SOLVED', 2)
>>> [round(v, 3) for v in forward_kinematics(arm, *result.solutions[0])]
[1.1, 0.6, 0.0]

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

        solve_ik puts its angles in [-pi, pi]; there an angle within the clipped limits is
        its own equivalent closest to 0, and any other needs :func:`angle_within`.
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

    solutions: the valid branches as (theta1 [rad], theta2 [rad], d3 [m]) tuples, the
        d3 = P.u + sqrt(D) branch first.
    discriminant: Delta = 4 (a1^2 - h^2) [m^2] of the quadratic in d3; NaN for invalid input,
        MOST_NEGATIVE when it overflows (a pose more than 1e154 m from the base).
    singular: the two branches coincide (workspace boundary).
    detail: the facts behind ``message``, which is formatted only when read: the pose for
        invalid input, (h, a1) when unreachable, (arm, ((index, (theta1, theta2, d3)), ...))
        for each dropped branch (index 0: the + branch or the boundary one, 1: the - branch),
        else ().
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


def angle_within(angle: float, lower: float, upper: float) -> Optional[float]:
    """
    Return the 2*pi-equivalent of ``angle`` in [lower, upper] closest to 0 [rad], or None.

    With limits [-pi, pi] this is ``angle`` itself for any value atan2 returns.

    Examples
    --------
    >>> angle_within(3.0, 4.0, 10.0)      # 3 + 2 pi
    9.283185307179586

    """
    # Common case first: an angle in [-pi, pi] is the equivalent closest to 0 (ties at +-pi keep
    # the angle itself, as atan2 returned it).
    if lower <= angle <= upper and -math.pi <= angle <= math.pi:
        return angle
    if not math.isfinite(angle):               # overflowed arithmetic on a huge pose
        return None
    k_lower = math.ceil((lower - angle) / TWO_PI)
    k_upper = math.floor((upper - angle) / TWO_PI)
    if k_lower > k_upper:
        return None
    # |angle + 2 pi k| is convex in k: clamp its unconstrained minimiser into the allowed range.
    k = min(max(round(-angle / TWO_PI), k_lower), k_upper)
    # Clamp away the last-ulp rounding of angle + 2 pi k at an inclusive limit.
    return min(max(angle + k * TWO_PI, lower), upper)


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


def solve_ik(arm: RRPArm, px: float, py: float, phi: float) -> IKResult:
    """
    Return every joint-limit-valid (theta1, theta2, d3) that puts the tool at (px, py, phi).

    px, py [m] and phi [rad] in the base frame. Never raises for a float input.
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
    a1 = arm.a1
    tolerance = arm.singularity_tolerance * a1 * a1
    phi_given = phi
    if not phi * phi <= PI_SQUARED:
        # phi is not finite, or beyond [-pi, pi]: taken modulo 2 pi (exactly, as solve_ik_batch
        # does), so that every angle below is within [-pi, pi].
        if not math.isfinite(phi):
            return IKResult(status=IKStatus.INVALID_INPUT, solutions=(),
                            discriminant=math.nan, singular=False, detail=(px, py, phi))
        phi = math.remainder(phi, TWO_PI)
    cos_phi, sin_phi = math.cos(phi), math.sin(phi)
    p_dot_u = px * cos_phi + py * sin_phi      # projection of P on the tool axis
    # signed distance from the base to the tool-axis line
    h = px * sin_phi - py * cos_phi
    D = a1 * a1 - h * h                        # = Delta / 4
    if not D >= -tolerance:
        # Unreachable, or px or py is not finite (NaN or inf there makes D NaN or -inf).
        if math.isfinite(px) and math.isfinite(py):
            return IKResult(status=IKStatus.UNREACHABLE, solutions=(),
                            discriminant=max(4.0 * D, MOST_NEGATIVE), singular=False,
                            detail=(h, a1))
        return IKResult(status=IKStatus.INVALID_INPUT, solutions=(),
                        discriminant=math.nan, singular=False, detail=(px, py, phi_given))
    singular = D <= tolerance                  # a double root: the branches meet
    root = 0.0 if singular else math.sqrt(D)
    alpha = math.atan2(root, h)
    base = phi - HALF_PI
    # + branch: d3 = P.u + sqrt(D), theta1 = phi - pi/2 - alpha, theta2 = pi + alpha, wrapped
    # into [-pi, pi] (pi itself when alpha = 0).
    theta1 = base - alpha
    if theta1 < -math.pi:
        theta1 += TWO_PI
    theta2 = alpha - math.pi if alpha else math.pi
    raw_plus = (theta1, theta2, p_dot_u + root)
    plus = _within_limits(arm, raw_plus)
    if singular:
        if plus is not None:
            return IKResult(status=IKStatus.SOLVED, solutions=(plus,),
                            discriminant=4.0 * D, singular=True)
        return IKResult(status=IKStatus.OUT_OF_LIMITS, solutions=(), discriminant=4.0 * D,
                        singular=True, detail=(arm, ((0, raw_plus),)))
    # - branch: d3 = P.u - sqrt(D), theta1 = phi - pi/2 + alpha, theta2 = pi - alpha.
    theta1 = base + alpha
    if theta1 > math.pi:
        theta1 -= TWO_PI
    elif theta1 < -math.pi:
        theta1 += TWO_PI
    raw_minus = (theta1, math.pi - alpha, p_dot_u - root)
    minus = _within_limits(arm, raw_minus)
    dropped = tuple((index, raw) for index, (raw, valid)
                    in enumerate(((raw_plus, plus), (raw_minus, minus))) if valid is None)
    solutions = tuple(branch for branch in (plus, minus) if branch is not None)
    return IKResult(status=IKStatus.SOLVED if solutions else IKStatus.OUT_OF_LIMITS,
                    solutions=solutions, discriminant=4.0 * D, singular=False,
                    detail=(arm, dropped) if dropped else ())


def _within_limits(arm: RRPArm, branch):
    """
    Return ``branch`` (theta1, theta2, d3) as reported, or None when it breaks a limit.

    Each angle (in [-pi, pi]) is replaced by its equivalent within the arm's limits closest
    to 0; within the limits clipped to [-pi, pi] that is the angle itself.
    """
    theta1, theta2, d3 = branch
    theta1_limits, theta2_limits, (d3_lower, d3_upper) = arm.checked_limits
    if not d3_lower <= d3 <= d3_upper:
        return None
    t1_lower, t1_upper, t2_lower, t2_upper = arm.angle_limits_within_pi
    if t1_lower <= theta1 <= t1_upper and t2_lower <= theta2 <= t2_upper:
        return branch
    theta1 = angle_within(theta1, *theta1_limits)
    theta2 = angle_within(theta2, *theta2_limits)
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
        px, py, phi = detail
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


class IKBatch(NamedTuple):
    """
    Answer of :func:`solve_ik_batch` for N poses.

    status: (N,) uint8 IKStatus values. count: (N,) number of valid branches (0, 1 or 2).
    solutions: (N, 2, 3) [theta1 rad, theta2 rad, d3 m], valid branches first in the order
        solve_ik gives them, NaN where there is none (a view of a (2, 3, N) array when
        solve_ik_batch allocated it: each joint of each slot is contiguous in memory).
    discriminant: (N,) Delta [m^2]. singular: (N,) bool.
    """

    status: np.ndarray
    count: np.ndarray
    solutions: np.ndarray
    discriminant: np.ndarray
    singular: np.ndarray


_CHUNK = 16384   # poses per pass: the temporaries stay in cache instead of streaming through RAM


def solve_ik_batch(arm: RRPArm, px, py, phi, out: Optional[IKBatch] = None) -> IKBatch:
    """
    Vectorised :func:`solve_ik` over arrays of N poses (same semantics, no messages).

    ``out``: an IKBatch of arrays for N poses to write into (as returned by an earlier call),
    so that a control loop does not allocate every cycle.
    """
    px, py, phi = (np.asarray(v, dtype=float).reshape(-1) for v in (px, py, phi))
    n = px.size
    if out is None:
        # solutions is (N, 2, 3) but laid out as (2, 3, N): each joint of each slot is one
        # contiguous row, which the computation writes at full speed.
        out = IKBatch(np.empty(n, np.uint8), np.empty(n, np.intp),
                      np.empty((2, 3, n)).transpose(2, 0, 1), np.empty(n), np.empty(n, bool))
    elif out.status.shape != (n,):
        raise ValueError(f'out holds {out.status.shape[0]} poses, not {n}')
    # NaN, inf and 0/0 are expected in the temporaries (unreachable poses, invalid input) and
    # are all accounted for in the answer.
    with np.errstate(invalid='ignore', over='ignore', divide='ignore'):
        for start in range(0, n, _CHUNK):
            chunk = slice(start, start + _CHUNK)
            _solve_chunk(arm, px[chunk], py[chunk], phi[chunk], out, chunk)
    return out


_PLUS_MINUS = np.array([[1.0], [-1.0]])


def _solve_chunk(arm: RRPArm, px, py, phi, out: IKBatch, chunk: slice) -> None:
    """
    solve_ik_batch for one chunk, written into ``out[chunk]``.

    The quantities of solve_ik, in the same operations up to D and d3 (np.cos and np.sin give
    math's values, so statuses and d3 limits are decided exactly as there), with one
    arctangent for both branches, as solve_ik does: in the basis n = (sin phi, -cos phi),
    u = (cos phi, sin phi), the end of link 1 is P - d3 u = h n -+ sqrt(D) u, whose polar angle
    is phi - pi/2 -+ alpha with alpha = atan2(sqrt(D), h) in [0, pi]. Hence
    theta1 = phi - pi/2 -+ alpha and theta2 = pi/2 - (theta1 - phi) = pi +- alpha. Here
    alpha = beta for h >= 0 and pi - beta for h < 0, with the half angle
    beta = 2 atan(sqrt(D) / (a1 + |h|)) (as sqrt(D)^2 + h^2 = a1^2): np.arctan on [0, 1] costs a
    third of np.arctan2 and is well conditioned everywhere, but its last bits differ from
    atan2's, so an angle exactly on a narrower angle limit can be decided differently.
    Both branches are computed at once as rows of (2, n) arrays; an invalid branch is marked
    by NaN, which the comparisons with the limits then reject.
    """
    a1 = arm.a1
    tolerance = arm.singularity_tolerance * a1 * a1
    beyond = phi * phi > PI_SQUARED
    if beyond.any():                                    # phi modulo 2 pi, as solve_ik takes it
        phi = phi.copy()
        phi[beyond] = _remainder(phi[beyond])
    # One test for all three inputs (NaN and inf propagate through the sum); the exact test
    # only when it fails (the sum of huge finite values can overflow too).
    total = px + py
    total += phi
    all_finite = math.isfinite(total.sum())
    cos_phi, sin_phi = np.cos(phi), np.sin(phi)
    p_dot_u = px * cos_phi
    p_dot_u += py * sin_phi
    h = px * sin_phi
    h -= py * cos_phi
    D = np.multiply(h, h)
    np.subtract(a1 * a1, D, D)
    root = np.sqrt(D)                                    # NaN where unreachable (D < 0)
    singular = np.abs(D) <= tolerance
    any_singular = singular.any()
    if any_singular:
        root[singular] = 0.0
    # alpha = beta for h >= 0, pi - beta for h < 0: pi/2 - copysign(pi/2 - beta, h)
    alpha = np.abs(h)
    alpha += a1
    np.divide(root, alpha, alpha)
    np.arctan(alpha, alpha)
    alpha += alpha
    np.subtract(HALF_PI, alpha, alpha)
    np.copysign(alpha, h, alpha)
    np.subtract(HALF_PI, alpha, alpha)
    # d3 = P.u -+ sqrt(D), + branch in row 0
    d3 = np.multiply(_PLUS_MINUS, root)
    d3 += p_dot_u
    if any_singular:
        d3[1, singular] = np.nan                        # a double root is one branch
    theta1_limits, theta2_limits, (d3_lower, d3_upper) = arm.checked_limits
    valid = d3 >= d3_lower
    valid &= d3 <= d3_upper
    base = np.subtract(phi, HALF_PI)
    slots = out.solutions[chunk].transpose(1, 2, 0)     # (2 slots, 3 joints, n)
    if _wide(theta1_limits) and _wide(theta2_limits):
        # Every angle has an equivalent within the limits: only d3 decides, and the equivalent
        # closest to 0 is the wrap into [-pi, pi]. Slot 0 holds the + branch when it is valid,
        # else the - branch; slot 1 the - branch when both are. The slots' values are computed
        # with sign = +1 (+ branch), -1 (- branch) or NaN (empty slot: NaN then propagates to
        # its three values), not selected with masks: sign = num / den with (num, den) =
        # (2a - (a|b), a|b) in slot 0 and (-(a&b), a&b) in slot 1, a and b telling whether the
        # + and - branches are valid (an empty slot is 0/0).
        a, b = valid.view(np.uint8)
        den = np.empty_like(valid, dtype=np.uint8)
        np.bitwise_or(a, b, den[0])
        np.bitwise_and(a, b, den[1])
        count = den[0] + den[1]
        sign = np.negative(den, dtype=float)
        sign[0] += a
        sign[0] += a
        sign /= den
        np.multiply(sign, root, d3)                     # d3 = P.u -+ sqrt(D)
        np.add(d3, p_dot_u, slots[:, 2])
        np.multiply(sign, alpha, d3)                    # theta1 = phi - pi/2 -+ alpha
        np.subtract(base, d3, d3)
        _wrap(d3, slots[:, 0])
        alpha -= PI                                     # theta2 = pi +- alpha, wrapped
        np.multiply(sign, alpha, slots[:, 1])
        if any_singular:  # as solve_ik: pi itself where alpha = 0 (alpha is alpha - pi here)
            slots[0, 1, singular & (alpha == -PI) & valid[0]] = PI
    else:
        theta1, ok = _angles_within(base - _PLUS_MINUS * alpha, *theta1_limits)
        valid &= ok
        theta2, ok = _angles_within(PI + _PLUS_MINUS * alpha, *theta2_limits)
        valid &= ok
        valid_plus, valid_minus = valid
        both = valid_plus & valid_minus
        count = valid_plus.view(np.uint8) + valid_minus.view(np.uint8)
        for j, values in enumerate((theta1, theta2, d3)):
            slots[0, j] = np.where(valid_plus, values[0], np.where(valid_minus, values[1], np.nan))
            slots[1, j] = np.where(both, values[1], np.nan)
    out.count[chunk] = count
    # SOLVED 0, UNREACHABLE 1, OUT_OF_LIMITS 2, INVALID_INPUT 3; unreachable and invalid poses
    # have no branch: 2 (no branch) - 1 (unreachable).
    status = out.status[chunk]
    np.multiply(count == 0, np.uint8(2), status)
    status -= (D < -tolerance).view(np.uint8)
    np.multiply(D, 4.0, out.discriminant[chunk])
    np.maximum(out.discriminant[chunk], MOST_NEGATIVE, out=out.discriminant[chunk])
    out.singular[chunk] = singular
    if not all_finite:
        invalid = ~(np.isfinite(px) & np.isfinite(py) & np.isfinite(phi))
        status[invalid] = IKStatus.INVALID_INPUT
        out.discriminant[chunk][invalid] = np.nan


def _wide(limits) -> bool:
    """Angle limits that contain [-pi, pi]: every angle has an equivalent within them."""
    return limits[0] <= -math.pi and limits[1] >= math.pi


def _remainder(angle: np.ndarray) -> np.ndarray:
    """math.remainder(angle, 2 pi) elementwise: exact, in [-pi, pi] (NaN for +-inf)."""
    rest = np.fmod(angle, TWO_PI)                       # exact, in (-2 pi, 2 pi)
    rest -= TWO_PI * (rest > PI)                        # exact too (Sterbenz)
    rest += TWO_PI * (rest < -PI)
    # A tie (rest = +-pi) goes, as in math.remainder, to the even multiple of 2 pi: flip the
    # sign where the truncated multiple is odd, i.e. where fmod(angle, 4 pi) is beyond 2 pi.
    tie = np.abs(rest) == PI
    if tie.any():
        odd = np.abs(np.fmod(angle[tie], 2.0 * TWO_PI)) > TWO_PI
        rest[tie] = np.where(odd, -rest[tie], rest[tie])
    return rest


def _wrap(angle: np.ndarray, out: np.ndarray) -> None:
    """``angle`` moved into [-pi, pi] by a multiple of 2 pi, written to ``out``."""
    turns = np.multiply(angle, 1.0 / TWO_PI)
    np.rint(turns, turns)
    turns *= TWO_PI
    np.subtract(angle, turns, out)


def _angles_within(angle: np.ndarray, lower: float, upper: float):
    """Vectorised :func:`angle_within`: (angles moved into [lower, upper], mask of success)."""
    k_lower = np.ceil((lower - angle) / TWO_PI)
    k_upper = np.floor((upper - angle) / TWO_PI)
    ok = k_lower <= k_upper
    # np.minimum/np.maximum: np.clip does the same but costs several times more per call.
    k = np.minimum(np.maximum(np.rint(-angle / TWO_PI), k_lower), k_upper)
    return np.minimum(np.maximum(angle + k * TWO_PI, lower), upper), ok
