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
        if not (math.isfinite(tol) and tol >= 0.0):
            raise ValueError(f'singularity_tolerance must be finite and >= 0, got {tol}')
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


class IKResult(NamedTuple):
    """Answer of :func:`solve_ik`.

    solutions: the valid branches as (theta1 [rad], theta2 [rad], d3 [m]) tuples, the
        d3 = P.u + sqrt(D) branch first.
    discriminant: Delta = 4 (a1^2 - h^2) [m^2] of the quadratic in d3; NaN for invalid input.
    singular: the two branches coincide (workspace boundary).
    detail: the facts behind ``message`` (which is formatted only when read: formatting
        numbers costs more than solving).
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
    """
    if not (_isfinite(px) and _isfinite(py) and _isfinite(phi)):
        return _new(IKResult, (_INVALID_INPUT, (), math.nan, False, (px, py, phi)))
    a1 = arm.a1
    cos_phi, sin_phi = _cos(phi), _sin(phi)
    p_dot_u = px * cos_phi + py * sin_phi      # projection of P on the tool axis
    h = px * sin_phi - py * cos_phi            # signed distance from the base to the tool-axis line
    D = a1 * a1 - h * h                        # = Delta / 4
    tolerance = arm.singularity_tolerance * a1 * a1
    if D < -tolerance:
        return _new(IKResult, (_UNREACHABLE, (), 4.0 * D, False, (h, a1)))
    singular = D <= tolerance
    if singular:
        candidates = (p_dot_u,)                # double root: the branches meet
    else:
        root = _sqrt(D)
        candidates = (p_dot_u + root, p_dot_u - root)

    theta1_lower, theta1_upper = arm.theta1_limits
    theta2_lower, theta2_upper = arm.theta2_limits
    d3_lower, d3_upper = arm.d3_limits
    solutions = []
    violations = []
    for d3 in candidates:
        # theta1 = atan2((Py - d3 sin phi)/a1, (Px - d3 cos phi)/a1); a1 > 0 cancels in atan2.
        theta1 = _atan2(py - d3 * sin_phi, px - d3 * cos_phi)
        theta2 = HALF_PI - (theta1 - phi)
        # angle_within's first test inlined: a call costs more than the rest of the loop here.
        theta1_in = (theta1 if theta1_lower <= theta1 <= theta1_upper and -PI <= theta1 <= PI
                     else angle_within(theta1, theta1_lower, theta1_upper))
        theta2_in = (theta2 if theta2_lower <= theta2 <= theta2_upper and -PI <= theta2 <= PI
                     else angle_within(theta2, theta2_lower, theta2_upper))
        if theta1_in is not None and theta2_in is not None and d3_lower <= d3 <= d3_upper:
            solutions.append((theta1_in, theta2_in, d3))
        else:
            violations.append((len(solutions) + len(violations), theta1, theta2, d3,
                               theta1_in is not None, theta2_in is not None))
    status = _SOLVED if solutions else _OUT_OF_LIMITS
    detail = (arm, tuple(violations)) if violations else _NO_DETAIL
    return _new(IKResult, (status, tuple(solutions), 4.0 * D, singular, detail))


def _describe(result: IKResult) -> str:
    """IKResult.message: the facts in ``result.detail`` as a sentence."""
    status, detail = result.status, result.detail
    if status == IKStatus.INVALID_INPUT:
        px, py, phi = detail
        return f'pose must be finite, got x={px}, y={py}, theta={phi}'
    if status == IKStatus.UNREACHABLE:
        h, a1 = detail
        return (f'unreachable: the tool axis passes {abs(h):.6g} m from the base, '
                f'farther than a1 = {a1:.6g} m')
    violations = ()
    if detail:
        arm, broken = detail
        labels = ('boundary',) if result.singular else ('+', '-')
        violations = [_describe_violation(arm, labels[index], (theta1, theta2, d3), (ok1, ok2))
                      for index, theta1, theta2, d3, ok1, ok2 in broken]
    if status == IKStatus.OUT_OF_LIMITS:
        return 'out of limits: ' + '; '.join(violations)
    if violations:
        return '1 branch; dropped ' + '; '.join(violations)
    if result.singular:
        return '1 branch (workspace boundary: the branches coincide)'
    return f'{len(result.solutions)} branches'


def _describe_violation(arm: RRPArm, label: str, branch, angles_within) -> str:
    """Which joint limits the branch (theta1, theta2, d3) breaks, for a message."""
    broken = []
    for joint in (0, 1):
        if not angles_within[joint]:
            name = arm.joint_names[joint]
            lower, upper = (arm.theta1_limits, arm.theta2_limits)[joint]
            broken.append(f'{name} = {wrap_to_pi(branch[joint]):.6g} rad has no 2*pi-equivalent '
                          f'within [{lower:.6g}, {upper:.6g}] rad')
    d3, (lower, upper) = branch[2], arm.d3_limits
    if not lower <= d3 <= upper:
        side = (f'below the lower limit {lower:.6g}' if d3 < lower
                else f'above the upper limit {upper:.6g}')
        broken.append(f'{arm.joint_names[2]} = {d3:.6g} m is {side} m')
    return f'{label} branch: ' + ', '.join(broken)


class IKBatch(NamedTuple):
    """Answer of :func:`solve_ik_batch` for N poses.

    status: (N,) uint8 IKStatus values. count: (N,) number of valid branches (0, 1 or 2).
    solutions: (N, 2, 3) [theta1, theta2, d3], valid branches first in the order solve_ik gives
        them, NaN where there is none. discriminant: (N,) Delta [m^2]. singular: (N,) bool.
    """

    status: np.ndarray
    count: np.ndarray
    solutions: np.ndarray
    discriminant: np.ndarray
    singular: np.ndarray


_CHUNK = 8192   # poses per pass: the temporaries stay in cache instead of streaming through RAM


def solve_ik_batch(arm: RRPArm, px, py, phi, out: Optional[IKBatch] = None) -> IKBatch:
    """Vectorised :func:`solve_ik` over arrays of N poses (same semantics, no messages).

    ``out``: an IKBatch of arrays for N poses to write into (as returned by an earlier call),
    so that a control loop does not allocate every cycle.
    """
    px, py, phi = (np.asarray(v, dtype=float).reshape(-1) for v in (px, py, phi))
    n = px.size
    if out is None:
        out = IKBatch(np.empty(n, np.uint8), np.empty(n, np.intp), np.empty((n, 2, 3)),
                      np.empty(n), np.empty(n, bool))
    elif out.status.shape != (n,):
        raise ValueError(f'out holds {out.status.shape[0]} poses, not {n}')
    for start in range(0, n, _CHUNK):
        chunk = slice(start, start + _CHUNK)
        _solve_chunk(arm, px[chunk], py[chunk], phi[chunk], out, chunk)
    return out


def _solve_chunk(arm: RRPArm, px, py, phi, out: IKBatch, chunk: slice) -> None:
    """solve_ik_batch for one chunk, written into ``out[chunk]``.

    The same quantities as solve_ik, with two shortcuts that save transcendental calls:
    - cos phi and sin phi from t = tan(phi/2): cos = (1 - t^2)/(1 + t^2), sin = 2t/(1 + t^2);
    - one arctan2 per pose instead of one per branch: in the basis n = (sin phi, -cos phi),
      u = (cos phi, sin phi), the end of link 1 is P - d3 u = h n -+ sqrt(D) u, whose polar
      angle is phi - pi/2 -+ alpha with alpha = atan2(sqrt(D), h). Hence
      theta1 = phi - pi/2 -+ alpha and theta2 = pi/2 - (theta1 - phi) = pi +- alpha.
    """
    finite = np.isfinite(px) & np.isfinite(py) & np.isfinite(phi)
    with np.errstate(invalid='ignore', over='ignore'):
        t = np.tan(0.5 * phi)
        t2 = t * t
        cos_phi = (1.0 - t2) / (1.0 + t2)
        sin_phi = 2.0 * t / (1.0 + t2)
        p_dot_u = px * cos_phi + py * sin_phi
        h = px * sin_phi - py * cos_phi
        a1 = arm.a1
        D = a1 * a1 - h * h
        tolerance = arm.singularity_tolerance * a1 * a1
        reachable = finite & (D >= -tolerance)
        singular = reachable & (D <= tolerance)
        root = np.sqrt(np.where(singular, 0.0, D))
        alpha = np.arctan2(root, h)
        sign = np.array([1.0, -1.0])                         # the + branch first
        d3 = p_dot_u[:, None] + sign * root[:, None]         # (n, 2)
        theta1 = (phi - HALF_PI)[:, None] - sign * alpha[:, None]
        theta2 = math.pi + sign * alpha[:, None]
        theta1, ok1 = _angles_within(theta1, *arm.theta1_limits)
        theta2, ok2 = _angles_within(theta2, *arm.theta2_limits)
        lower, upper = arm.d3_limits
        valid = ok1 & ok2 & (d3 >= lower) & (d3 <= upper) & reachable[:, None]
        valid[:, 1] &= ~singular                             # a double root is one branch
    branches = out.solutions[chunk]                          # (n, 2, 3), written in place
    branches[..., 0], branches[..., 1], branches[..., 2] = theta1, theta2, d3
    # Move a lone valid second branch into the first slot, as solve_ik lists only valid ones.
    swap = ~valid[:, 0] & valid[:, 1]
    branches[swap, 0] = branches[swap, 1]
    count = valid.sum(axis=1)
    branches[count < 2, 1] = np.nan
    branches[count < 1, 0] = np.nan
    status = np.where(count > 0, IKStatus.SOLVED, IKStatus.OUT_OF_LIMITS).astype(np.uint8)
    status[finite & ~reachable] = IKStatus.UNREACHABLE
    status[~finite] = IKStatus.INVALID_INPUT
    out.status[chunk] = status
    out.count[chunk] = count
    out.discriminant[chunk] = np.where(finite, 4.0 * D, np.nan)
    out.singular[chunk] = singular


def _angles_within(angle: np.ndarray, lower: float, upper: float):
    """Vectorised :func:`angle_within`: (angles moved into [lower, upper], mask of success)."""
    k_lower = np.ceil((lower - angle) / TWO_PI)
    k_upper = np.floor((upper - angle) / TWO_PI)
    ok = k_lower <= k_upper
    # np.minimum/np.maximum: np.clip does the same but costs several times more per call.
    k = np.minimum(np.maximum(np.rint(-angle / TWO_PI), k_lower), k_upper)
    return np.minimum(np.maximum(angle + k * TWO_PI, lower), upper), ok
