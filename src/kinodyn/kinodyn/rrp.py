"""Planar RRP arm: closed-form forward and inverse kinematics.

The equations are those of ``shared/spec/robots.md``, section 1. Joints: theta1 (revolute, at
the base) [rad], theta2 (revolute) [rad], d3 (prismatic) [m]; link 1 has length ``a1`` [m].
The end-effector pose (Px, Py, phi) is in the base frame: Px, Py [m], phi [rad].

Pure Python (``math`` for one pose, ``numpy`` for many): no ROS imports, so it can be used and
tested without a middleware.
"""
import math
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple, Optional, Sequence, Tuple

import numpy as np

TWO_PI = 2.0 * math.pi
HALF_PI = 0.5 * math.pi

DEFAULT_JOINT_NAMES = ('theta1', 'theta2', 'd3')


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
    """Geometry and joint limits of the RRP arm.

    a1: length of link 1 [m], > 0.
    theta1_limits, theta2_limits: inclusive [lower, upper] [rad]; an angle is within them when
        some 2*pi-equivalent of it is.
    d3_limits: inclusive [lower, upper] of the prismatic joint [m].
    singularity_tolerance: relative tolerance on D = a1^2 - h^2 (D is compared with tol * a1^2)
        under which the two IK branches are taken to coincide.
    joint_names: the names of (theta1, theta2, d3), used in messages.
    """

    a1: float
    theta1_limits: Tuple[float, float] = (-math.pi, math.pi)
    theta2_limits: Tuple[float, float] = (-math.pi, math.pi)
    d3_limits: Tuple[float, float] = (0.0, 2.0)
    singularity_tolerance: float = 1e-9
    joint_names: Tuple[str, str, str] = DEFAULT_JOINT_NAMES

    def __post_init__(self):
        a1 = float(self.a1)
        if not (math.isfinite(a1) and a1 > 0.0):
            raise ValueError(f'a1 must be a finite length > 0 m, got {self.a1}')
        tol = float(self.singularity_tolerance)
        if not (0.0 <= tol < 1.0):
            # (at 1 every reachable pose would count as the boundary, D <= a1^2 always)
            raise ValueError(f'singularity_tolerance must be in [0, 1), got {tol}')
        names = tuple(self.joint_names)
        if len(names) != 3 or len(set(names)) != 3 or not all(names):
            raise ValueError(
                f'joint_names must be 3 distinct non-empty names, got {list(names)}')
        # Normalise to floats and tuples (frozen, hence object.__setattr__).
        object.__setattr__(self, 'a1', a1)
        object.__setattr__(self, 'singularity_tolerance', tol)
        object.__setattr__(self, 'joint_names', names)
        for field in ('theta1_limits', 'theta2_limits', 'd3_limits'):
            object.__setattr__(self, field, check_limits(field, getattr(self, field)))
        # What solve_ik reads on every call, in one tuple (one attribute load). The angle
        # limits are clipped to [-pi, pi], where solve_ik puts its angles: an angle within the
        # clipped limits is its own equivalent closest to 0; any other takes angle_within.
        (t1_lower, t1_upper), (t2_lower, t2_upper) = self.theta1_limits, self.theta2_limits
        object.__setattr__(self, '_ik_constants', (
            a1, a1 * a1, tol * a1 * a1, max(t1_lower, -math.pi), min(t1_upper, math.pi),
            max(t2_lower, -math.pi), min(t2_upper, math.pi), *self.d3_limits))


class IKResult(NamedTuple):
    """Answer of :func:`solve_ik`.

    solutions: the valid branches as (theta1 [rad], theta2 [rad], d3 [m]) tuples, the
        d3 = P.u + sqrt(D) branch first.
    discriminant: Delta = 4 (a1^2 - h^2) [m^2] of the quadratic in d3; NaN for invalid input.
    singular: the two branches coincide (workspace boundary).
    detail: the facts behind ``message`` (which is formatted only when read: formatting
        numbers costs more than solving): the pose for invalid input, (h, a1) when
        unreachable, (arm, ((index, (theta1, theta2, d3)), ...)) for each dropped branch
        (index 0: the + branch or the boundary one, 1: the - branch), else ().
    """

    status: IKStatus
    solutions: Tuple[Tuple[float, float, float], ...]
    discriminant: float
    singular: bool
    detail: tuple

    @property
    def message(self) -> str:
        """Human-readable outcome: the branch count, or why there is no (or one fewer) branch."""
        return _describe(self)


# Hot-path shortcuts (this is called once per service request and 10^6 times in benchmarks):
# a NamedTuple's generated __new__, an Enum attribute and a module attribute lookup each cost
# a sizeable part of a branch's arithmetic on CPython 3.11.
_new = tuple.__new__        # IKResult built as _new(IKResult, (fields...)), skipping __new__
_SOLVED, _UNREACHABLE = IKStatus.SOLVED, IKStatus.UNREACHABLE
_OUT_OF_LIMITS, _INVALID_INPUT = IKStatus.OUT_OF_LIMITS, IKStatus.INVALID_INPUT
_NO_DETAIL = ()
PI = math.pi
PI_SQUARED = PI * PI
_atan2, _sqrt, _cos, _sin, _isfinite = math.atan2, math.sqrt, math.cos, math.sin, math.isfinite


def angle_within(angle: float, lower: float, upper: float) -> Optional[float]:
    """The 2*pi-equivalent of ``angle`` in [lower, upper] closest to 0 [rad], or None.

    With limits [-pi, pi] this is ``angle`` itself for any value atan2 returns.
    """
    # Common case first: an angle in [-pi, pi] is the equivalent closest to 0 (ties at +-pi keep
    # the angle itself, as atan2 returned it). Plain comparisons: min/max/round are slow builtins.
    if lower <= angle <= upper and -math.pi <= angle <= math.pi:
        return angle
    if not math.isfinite(angle):               # overflowed arithmetic on a huge pose
        return None
    k_lower = math.ceil((lower - angle) / TWO_PI)
    k_upper = math.floor((upper - angle) / TWO_PI)
    if k_lower > k_upper:
        return None
    # |angle + 2 pi k| is convex in k: clamp its unconstrained minimiser into the allowed range.
    k = round(-angle / TWO_PI)
    k = k_lower if k < k_lower else k_upper if k > k_upper else k
    # Clamp away the last-ulp rounding of angle + 2 pi k at an inclusive limit.
    equivalent = angle + k * TWO_PI
    return lower if equivalent < lower else upper if equivalent > upper else equivalent


def wrap_to_pi(angle: float) -> float:
    """``angle`` wrapped to (-pi, pi] [rad]."""
    wrapped = math.remainder(angle, TWO_PI)
    return math.pi if wrapped == -math.pi else wrapped


def forward_kinematics(arm: RRPArm, theta1: float, theta2: float, d3: float):
    """End-effector pose (Px [m], Py [m], phi [rad] in (-pi, pi]) of joint values in rad, rad, m."""
    phi = theta1 + theta2 - HALF_PI
    px = arm.a1 * math.cos(theta1) + d3 * math.cos(phi)
    py = arm.a1 * math.sin(theta1) + d3 * math.sin(phi)
    return px, py, wrap_to_pi(phi)


def solve_ik(arm: RRPArm, px: float, py: float, phi: float) -> IKResult:
    """Every joint-limit-valid (theta1, theta2, d3) that puts the tool at (px, py, phi).

    px, py [m] and phi [rad] in the base frame. Never raises for a float input.

    The spec's theta1 = atan2((Py - d3 sin phi)/a1, (Px - d3 cos phi)/a1) is computed once for
    both roots d3 = P.u -+ sqrt(D): in the basis n = (sin phi, -cos phi), u = (cos phi, sin phi)
    the end of link 1 is P - d3 u = h n -+ sqrt(D) u, at the polar angle phi - pi/2 -+ alpha
    with alpha = atan2(sqrt(D), h) in [0, pi]; then theta2 = pi/2 - (theta1 - phi) = pi +- alpha.
    """
    # Written out for both branches, without loops or lists: this runs once per service request
    # and 10^6 times in the benchmarks, and on CPython 3.11 each call, list or loop costs as much
    # as several lines of arithmetic.
    (a1, a1_squared, tolerance, theta1_lower, theta1_upper, theta2_lower, theta2_upper,
     d3_lower, d3_upper) = arm._ik_constants
    phi_given = phi
    if not phi * phi <= PI_SQUARED:
        # phi is not finite, or beyond [-pi, pi]: taken modulo 2 pi (exactly, as solve_ik_batch
        # does), so that every angle below is within [-pi, pi].
        if not _isfinite(phi):
            return _new(IKResult, (_INVALID_INPUT, (), math.nan, False, (px, py, phi)))
        phi = math.remainder(phi, TWO_PI)
    cos_phi, sin_phi = _cos(phi), _sin(phi)
    p_dot_u = px * cos_phi + py * sin_phi      # projection of P on the tool axis
    h = px * sin_phi - py * cos_phi            # signed distance from the base to the tool-axis line
    D = a1_squared - h * h                     # = Delta / 4
    if not D >= -tolerance:
        # Unreachable, or px or py is not finite (NaN or inf there makes D NaN or -inf, so
        # the test costs nothing on the other paths).
        if _isfinite(px) and _isfinite(py):
            return _new(IKResult, (_UNREACHABLE, (), 4.0 * D, False, (h, a1)))
        return _new(IKResult, (_INVALID_INPUT, (), math.nan, False, (px, py, phi_given)))
    singular = D <= tolerance                  # a double root: the branches meet
    root = 0.0 if singular else _sqrt(D)
    alpha = _atan2(root, h)
    base = phi - HALF_PI
    # Each branch is valid when d3 is within its limits and each angle is within the clipped
    # limits (the angles are in [-pi, pi], so there they are their own equivalents closest to
    # 0); otherwise _angles_within_limits decides for the angles.
    # + branch: d3 = P.u + sqrt(D), theta1 = phi - pi/2 - alpha, theta2 = pi + alpha.
    theta1 = base - alpha
    if theta1 < -PI:
        theta1 += TWO_PI
    theta2 = alpha - PI if alpha else PI       # pi + alpha wrapped (pi itself when alpha = 0)
    d3 = p_dot_u + root
    raw_plus = (theta1, theta2, d3)
    plus = ((raw_plus if theta1_lower <= theta1 <= theta1_upper
             and theta2_lower <= theta2 <= theta2_upper
             else _angles_within_limits(arm, raw_plus))
            if d3_lower <= d3 <= d3_upper else None)
    if singular:
        if plus is not None:
            return _new(IKResult, (_SOLVED, (plus,), 4.0 * D, True, _NO_DETAIL))
        return _new(IKResult, (_OUT_OF_LIMITS, (), 4.0 * D, True, (arm, ((0, raw_plus),))))
    # - branch: d3 = P.u - sqrt(D), theta1 = phi - pi/2 + alpha, theta2 = pi - alpha.
    theta1 = base + alpha
    if theta1 > PI:
        theta1 -= TWO_PI
    elif theta1 < -PI:
        theta1 += TWO_PI
    theta2 = PI - alpha
    d3 = p_dot_u - root
    raw_minus = (theta1, theta2, d3)
    minus = ((raw_minus if theta1_lower <= theta1 <= theta1_upper
              and theta2_lower <= theta2 <= theta2_upper
              else _angles_within_limits(arm, raw_minus))
             if d3_lower <= d3 <= d3_upper else None)
    if plus is not None:
        if minus is not None:
            return _new(IKResult, (_SOLVED, (plus, minus), 4.0 * D, False, _NO_DETAIL))
        return _new(IKResult, (_SOLVED, (plus,), 4.0 * D, False, (arm, ((1, raw_minus),))))
    if minus is not None:
        return _new(IKResult, (_SOLVED, (minus,), 4.0 * D, False, (arm, ((0, raw_plus),))))
    return _new(IKResult, (_OUT_OF_LIMITS, (), 4.0 * D, False,
                           (arm, ((0, raw_plus), (1, raw_minus)))))


def _angles_within_limits(arm: RRPArm, branch):
    """``branch`` (theta1, theta2, d3) with each angle replaced by its equivalent within the
    arm's limits closest to 0, or None when an angle has none."""
    theta1 = angle_within(branch[0], *arm.theta1_limits)
    theta2 = angle_within(branch[1], *arm.theta2_limits)
    if theta1 is None or theta2 is None:
        return None
    return theta1, theta2, branch[2]


def _describe(result: IKResult) -> str:
    """IKResult.message: the facts in ``result.detail`` as a sentence."""
    status, detail = result.status, result.detail
    if not detail:                             # solved, no branch dropped: the common answer
        return ('1 branch (workspace boundary: the branches coincide)' if result.singular
                else '2 branches')
    if status is _INVALID_INPUT:
        px, py, phi = detail
        return f'pose must be finite, got x={px}, y={py}, theta={phi}'
    if status is _UNREACHABLE:
        h, a1 = detail
        return (f'unreachable: the tool axis passes {abs(h):.6g} m from the base, '
                f'farther than a1 = {a1:.6g} m')
    arm, dropped = detail
    labels = ('boundary',) if result.singular else ('+', '-')
    violations = '; '.join(_describe_violation(arm, labels[index], branch)
                           for index, branch in dropped)
    if status is _OUT_OF_LIMITS:
        return 'out of limits: ' + violations
    return '1 branch; dropped ' + violations


def _describe_violation(arm: RRPArm, label: str, branch) -> str:
    """Which joint limits the branch (theta1, theta2, d3) breaks, for a message."""
    broken = []
    for joint, (lower, upper) in ((0, arm.theta1_limits), (1, arm.theta2_limits)):
        angle = branch[joint]
        if not lower <= angle <= upper and angle_within(angle, lower, upper) is None:
            broken.append(f'{arm.joint_names[joint]} = {wrap_to_pi(angle):.6g} rad has no '
                          f'2*pi-equivalent within [{lower:.6g}, {upper:.6g}] rad')
    d3, (lower, upper) = branch[2], arm.d3_limits
    if d3 < lower:
        broken.append(f'{arm.joint_names[2]} = {d3:.6g} m is below the lower limit {lower:.6g} m')
    elif d3 > upper:
        broken.append(f'{arm.joint_names[2]} = {d3:.6g} m is above the upper limit {upper:.6g} m')
    return f'{label} branch: ' + ', '.join(broken)


class IKBatch(NamedTuple):
    """Answer of :func:`solve_ik_batch` for N poses.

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
    """Vectorised :func:`solve_ik` over arrays of N poses (same semantics, no messages).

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
    """solve_ik_batch for one chunk, written into ``out[chunk]``.

    The quantities of solve_ik, in the same operations up to D and d3 (np.cos and np.sin give
    math's values, so statuses and d3 limits are decided exactly as there), with one
    arctangent for both branches, as solve_ik does: in the basis n = (sin phi, -cos phi), u = (cos phi,
      sin phi), the end of link 1 is P - d3 u = h n -+ sqrt(D) u, whose polar angle is
      phi - pi/2 -+ alpha with alpha = atan2(sqrt(D), h) in [0, pi]. Hence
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
    d3_lower, d3_upper = arm.d3_limits
    valid = d3 >= d3_lower
    valid &= d3 <= d3_upper
    base = np.subtract(phi, HALF_PI)
    slots = out.solutions[chunk].transpose(1, 2, 0)     # (2 slots, 3 joints, n)
    if _wide(arm.theta1_limits) and _wide(arm.theta2_limits):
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
        if any_singular:         # as solve_ik: pi itself where alpha = 0 (alpha is alpha - pi here)
            slots[0, 1, singular & (alpha == -PI) & valid[0]] = PI
    else:
        theta1, ok = _angles_within(base - _PLUS_MINUS * alpha, *arm.theta1_limits)
        valid &= ok
        theta2, ok = _angles_within(PI + _PLUS_MINUS * alpha, *arm.theta2_limits)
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
