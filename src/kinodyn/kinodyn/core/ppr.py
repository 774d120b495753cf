# SPDX-License-Identifier: Apache-2.0
"""
Planar PPR arm in the vertical plane: closed-form Lagrangian dynamics.

The derivation is in ``docs/robots.md``, section 2, with the same symbols.
Joints, in this order everywhere: d1 (prismatic, along Z0) [m], d2 (prismatic, along Y0) [m],
θ3 (revolute) [rad]. Point masses mA, mB, mC [kg] sit at, in (y, z) coordinates [m],

    A = (0,                 d1)
    B = (d2,                d1)
    C = (d2 + a3 sin θ3,    d1 − a3 cos θ3)

and gravity g [m/s²] acts along −Y0. The dynamics are

    τ = M(q) q̈ + C(q) [ḋ1², ḋ2², θ̇3²]ᵀ + G(q),   τ = (F1 [N], F2 [N], τ3 [N·m]).

Names in the code: ``d1d`` is ḋ1 [m/s], ``d1dd`` is d̈1 [m/s²], ``th3`` is θ3, ``th3d`` is
θ̇3 [rad/s], ``th3dd`` is θ̈3 [rad/s²]; ``s3``, ``c3`` are sin θ3, cos θ3.

Two paths with the same results:
- scalar (one state, e.g. one ROS message): sequences of 3 floats in, tuples of floats out,
  plain ``math``, so that a call costs about a microsecond;
- batch (N states): numpy arrays of shape (N, 3), no Python loop over N.
Both evaluate the same private kernels (``_mass_entries`` ... ``_forward``). The kernels use
only + − × ÷, so they work unchanged on floats and on numpy arrays; only sin/cos (``math`` or
``numpy``) and the packing of the results differ between the two paths.

No ROS import here: the module can be used and tested without a middleware.
"""
from dataclasses import dataclass, fields
import functools
import math
from typing import Any, Mapping, NamedTuple, Sequence, Tuple

import numpy as np

Vec3 = Tuple[float, float, float]
Mat3 = Tuple[Vec3, Vec3, Vec3]

JOINT_NAMES = ('d1', 'd2', 'theta3')


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------

def _real(name: str, value) -> float:
    """Return ``value`` as a finite float, or raise ValueError saying why it is not one."""
    # bool is an int in Python, but a mass of True is a bug, not a number.
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f'{name} must be a real number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f'{name} must be finite, got {value}')
    return value


def check_params(mass_a, mass_b, mass_c, a3, gravity) -> None:
    """
    Raise ValueError, with the reason, unless the parameters define a well-posed arm.

    mass_a, mass_b, mass_c: point masses mA, mB, mC [kg]; a3: link length [m];
    gravity: g [m/s²], acting along −Y0 (any finite value; 0 and negative are allowed).

    Requirements (spec: det M = mC a3² [(mA + mB + mC) mB + mA mC sin² θ3]):
    mA >= 0 and mB, mC, a3 > 0. Then det M > 0 for every θ3 and M is positive definite, so the
    forward dynamics is always defined. mA = 0 is allowed: mB > 0 keeps det M > 0.
    """
    mass_a = _real('mass_a', mass_a)
    mass_b = _real('mass_b', mass_b)
    mass_c = _real('mass_c', mass_c)
    a3 = _real('a3', a3)
    _real('gravity', gravity)
    if mass_a < 0.0:
        raise ValueError(f'mass_a must be >= 0 kg, got {mass_a}')
    if mass_b <= 0.0:
        raise ValueError(
            f'mass_b must be > 0 kg, got {mass_b}: with mB = 0 the mass matrix is singular '
            'at sin(theta3) = 0 and the forward dynamics is undefined there')
    if mass_c <= 0.0:
        raise ValueError(
            f'mass_c must be > 0 kg, got {mass_c}: with mC = 0 joint theta3 carries no '
            'inertia and the mass matrix is singular')
    if a3 <= 0.0:
        raise ValueError(
            f'a3 must be > 0 m, got {a3}: with a3 = 0 joint theta3 carries no inertia and '
            'the mass matrix is singular')


@dataclass(frozen=True)
class PPRParams:
    """
    Physical parameters of the PPR arm.

    mass_a, mass_b, mass_c: point masses mA, mB, mC at A, B, C [kg] (mA >= 0; mB, mC > 0).
    a3: distance from B to C, the length of link 3 [m] (> 0).
    gravity: g [m/s²], gravity acts along −Y0 (default 9.81).
    Validated by ``check_params`` on construction; stored as floats.
    """

    mass_a: float
    mass_b: float
    mass_c: float
    a3: float
    gravity: float = 9.81

    def __post_init__(self):
        check_params(self.mass_a, self.mass_b, self.mass_c, self.a3, self.gravity)
        # Stored as floats; a frozen dataclass sets its fields through object.__setattr__.
        for name in ('mass_a', 'mass_b', 'mass_c', 'a3', 'gravity'):
            object.__setattr__(self, name, float(getattr(self, name)))

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> 'PPRParams':
        """
        Return the parameters that node parameter values describe, as floats.

        ``values`` maps mass_a, mass_b, mass_c, a3 and (optionally) gravity, the node's
        parameter names (config/ppr_dynamics.yaml), to numbers; other names are ignored.
        Raises ValueError, saying why, when they describe no arm.

        Examples
        --------
        >>> PPRParams.from_parameters({'mass_a': 2, 'mass_b': 1.5, 'mass_c': 0.5, 'a3': 0.4})
        PPRParams(mass_a=2.0, mass_b=1.5, mass_c=0.5, a3=0.4, gravity=9.81)

        """
        names = [f.name for f in fields(cls) if f.name in values or f.name != 'gravity']
        missing = [name for name in names if name not in values]
        if missing:
            raise ValueError(f'no value for {", ".join(missing)}')
        return cls(**{name: values[name] for name in names})


# --------------------------------------------------------------------------------------------
# Kernels: each formula of the spec written once; inputs are floats or numpy arrays alike.
# --------------------------------------------------------------------------------------------

def _mass_entries(p: PPRParams, s3, c3):
    """
    Distinct entries (M11, M22, M33, M13, M23) of M(q); M12 = M21 = 0, M is symmetric.

    M11, M22 [kg], M33 [kg·m²], M13, M23 [kg·m].
    """
    mA, mB, mC, a3 = p.mass_a, p.mass_b, p.mass_c, p.a3
    return (mA + mB + mC,        # M11: d1 carries all three masses
            mB + mC,             # M22: d2 carries B and C
            mC * a3 * a3,        # M33
            mC * a3 * s3,        # M13 = M31
            mC * a3 * c3)        # M23 = M32


def _velocity_entries(p: PPRParams, s3, c3, th3d):
    """
    First two entries of C(q) [ḋ1², ḋ2², θ̇3²]ᵀ [N]; the third is 0.

    Only column 3 of C is non-zero: C13 = mC a3 cos θ3, C23 = −mC a3 sin θ3 (centrifugal
    force of C on the two sliders), so only θ̇3² appears.
    """
    mC, a3 = p.mass_c, p.a3
    w2 = th3d * th3d
    return (mC * a3 * c3 * w2,
            -mC * a3 * s3 * w2)


def _gravity_entries(p: PPRParams, c3):
    """
    Entries 2 and 3 of G(q): ((mB + mC) g [N], mC g a3 cos θ3 [N·m]); entry 1 is 0.

    G1 = 0 because joint 1 slides along Z0, perpendicular to gravity.
    """
    mB, mC, a3, g = p.mass_b, p.mass_c, p.a3, p.gravity
    return ((mB + mC) * g,
            mC * g * a3 * c3)


def _effort(p: PPRParams, s3, c3, th3d, d1dd, d2dd, th3dd):
    """
    (F1 [N], F2 [N], τ3 [N·m]) as printed in the spec (θ̈3 in F1, F2: the corrected typo).

    Written in the spec's closed form, not assembled from M, C, G, so that the tests comparing
    inverse dynamics with M q̈ + C q̇² + G compare the spec's two forms with each other.
    """
    mA, mB, mC, a3, g = p.mass_a, p.mass_b, p.mass_c, p.a3, p.gravity
    w2 = th3d * th3d
    F1 = (mA + mB + mC) * d1dd + mC * a3 * th3dd * s3 + mC * a3 * w2 * c3
    F2 = (mB + mC) * d2dd + mC * a3 * th3dd * c3 - mC * a3 * w2 * s3 + (mB + mC) * g
    tau3 = mC * a3 * a3 * th3dd + mC * a3 * d1dd * s3 + mC * a3 * d2dd * c3 + mC * g * a3 * c3
    return F1, F2, tau3


def _kinetic(p: PPRParams, s3, c3, d1d, d2d, th3d):
    """Kinetic energy K [J], the spec's expression (sum of ½ m v² of A, B and C)."""
    mA, mB, mC, a3 = p.mass_a, p.mass_b, p.mass_c, p.a3
    return (0.5 * (mA + mB + mC) * d1d * d1d + 0.5 * (mB + mC) * d2d * d2d
            + 0.5 * mC * a3 * a3 * th3d * th3d
            + mC * a3 * (d1d * th3d * s3 + d2d * th3d * c3))


def _potential(p: PPRParams, d2, s3):
    """
    Potential energy P [J] = (mB + mC) g d2 + mC g a3 sin θ3; zero at y = 0.

    P = Σ m g y: only the heights y of B and C (both depend on d2) matter; A stays at y = 0.
    """
    mB, mC, a3, g = p.mass_b, p.mass_c, p.a3, p.gravity
    return (mB + mC) * g * d2 + mC * g * a3 * s3


def _forward(p: PPRParams, s3, c3, b1, b2, b3):
    """
    Solve M(q) q̈ = b for q̈ = (d̈1, d̈2, θ̈3), with b = τ − C q̇² − G.

    M has the arrow shape [[M11, 0, M13], [0, M22, M23], [M13, M23, M33]], so rows 1 and 2
    give d̈1 = (b1 − M13 θ̈3)/M11, d̈2 = (b2 − M23 θ̈3)/M22; putting them in row 3 leaves
    (det M / (M11 M22)) θ̈3 = b3 − M13 b1/M11 − M23 b2/M22.
    det M is taken from the spec's closed form, a sum of non-negative terms: computing it as
    M33 − M13²/M11 − M23²/M22 would cancel badly when mB is small compared with mC.
    """
    mA, mB, mC, a3 = p.mass_a, p.mass_b, p.mass_c, p.a3
    M11, M22, M33, M13, M23 = _mass_entries(p, s3, c3)
    det_m = mC * a3 * a3 * ((mA + mB + mC) * mB + mA * mC * s3 * s3)
    th3dd = (M11 * M22 * b3 - M22 * M13 * b1 - M11 * M23 * b2) / det_m
    d1dd = (b1 - M13 * th3dd) / M11
    d2dd = (b2 - M23 * th3dd) / M22
    return d1dd, d2dd, th3dd


# --------------------------------------------------------------------------------------------
# Scalar path: one state; q = (d1, d2, θ3), qd = (ḋ1, ḋ2, θ̇3), qdd = (d̈1, d̈2, θ̈3),
# tau = (F1, F2, τ3). No validation of the state (speed); non-finite input gives non-finite
# output.
# --------------------------------------------------------------------------------------------

def mass_matrix(p: PPRParams, q: Sequence[float]) -> Mat3:
    """Mass matrix M(q) as 3 row tuples; units kg, kg·m, kg·m² by entry."""
    th3 = q[2]
    M11, M22, M33, M13, M23 = _mass_entries(p, math.sin(th3), math.cos(th3))
    return ((M11, 0.0, M13),
            (0.0, M22, M23),
            (M13, M23, M33))


def velocity_effort(p: PPRParams, q: Sequence[float], qd: Sequence[float]) -> Vec3:
    """Velocity term C(q) [ḋ1², ḋ2², θ̇3²]ᵀ as (N, N, N·m)."""
    th3 = q[2]
    v1, v2 = _velocity_entries(p, math.sin(th3), math.cos(th3), qd[2])
    return (v1, v2, 0.0)


def gravity_effort(p: PPRParams, q: Sequence[float]) -> Vec3:
    """Gravity term G(q) as (N, N, N·m): the effort that holds the arm still."""
    g2, g3 = _gravity_entries(p, math.cos(q[2]))
    return (0.0, g2, g3)


def inverse_dynamics(p: PPRParams, q: Sequence[float], qd: Sequence[float],
                     qdd: Sequence[float]) -> Vec3:
    """Joint efforts (F1 [N], F2 [N], τ3 [N·m]) that produce acceleration qdd at (q, qd)."""
    th3 = q[2]
    d1dd, d2dd, th3dd = qdd
    return _effort(p, math.sin(th3), math.cos(th3), qd[2], d1dd, d2dd, th3dd)


def kinetic_energy(p: PPRParams, q: Sequence[float], qd: Sequence[float]) -> float:
    """Kinetic energy K [J]."""
    th3 = q[2]
    d1d, d2d, th3d = qd
    return _kinetic(p, math.sin(th3), math.cos(th3), d1d, d2d, th3d)


def potential_energy(p: PPRParams, q: Sequence[float]) -> float:
    """Gravitational potential energy P [J], zero when B and C are at y = 0."""
    return _potential(p, q[1], math.sin(q[2]))


def lagrangian(p: PPRParams, q: Sequence[float], qd: Sequence[float]) -> float:
    """Lagrangian L = K − P [J]."""
    return kinetic_energy(p, q, qd) - potential_energy(p, q)


def forward_dynamics(p: PPRParams, q: Sequence[float], qd: Sequence[float],
                     tau: Sequence[float]) -> Vec3:
    """Acceleration q̈ = M⁻¹(τ − C q̇² − G) as (m/s², m/s², rad/s²), for efforts tau."""
    th3 = q[2]
    s3, c3 = math.sin(th3), math.cos(th3)
    v1, v2 = _velocity_entries(p, s3, c3, qd[2])
    g2, g3 = _gravity_entries(p, c3)
    F1, F2, tau3 = tau
    return _forward(p, s3, c3, F1 - v1, F2 - v2 - g2, tau3 - g3)


class DynamicsTerms(NamedTuple):
    """
    Everything the dynamics gives at one state (q, qd, qdd).

    effort: (F1 [N], F2 [N], τ3 [N·m]) = M q̈ + C q̇² + G.
    mass_matrix: M(q), 9 floats row-major (kg, kg·m, kg·m² by entry).
    velocity_effort: C(q) q̇² (N, N, N·m).  gravity_effort: G(q) (N, N, N·m).
    kinetic_energy K, potential_energy P, lagrangian L = K − P [J].
    A NamedTuple: built once per ROS message, and a frozen dataclass costs microseconds here.
    """

    effort: Vec3
    mass_matrix: Tuple[float, ...]
    velocity_effort: Vec3
    gravity_effort: Vec3
    kinetic_energy: float
    potential_energy: float
    lagrangian: float

    def non_finite(self) -> Tuple[str, ...]:
        """
        Return the names of the terms that hold a value that is not finite (none: ()).

        Finite states can overflow: a velocity of 1e200 m/s squares to inf.
        """
        if math.isfinite(sum(self.effort) + sum(self.mass_matrix) + sum(self.velocity_effort)
                         + sum(self.gravity_effort) + self.kinetic_energy
                         + self.potential_energy + self.lagrangian):
            return ()       # (a finite sum: every value finite)
        return tuple(name for name, value in zip(self._fields, self)
                     if not all(map(math.isfinite, value if isinstance(value, tuple)
                                    else (value,))))


def dynamics_terms(p: PPRParams, q: Sequence[float], qd: Sequence[float],
                   qdd: Sequence[float]) -> DynamicsTerms:
    """
    All the terms at once (one call per message), sin θ3 and cos θ3 computed a single time.

    The effort is assembled as M q̈ + C q̇² + G from the entries computed anyway, rather than
    by re-evaluating the closed form of ``inverse_dynamics``; the two agree (tested).
    """
    _, d2, th3 = q
    d1d, d2d, th3d = qd
    d1dd, d2dd, th3dd = qdd
    s3, c3 = math.sin(th3), math.cos(th3)
    M11, M22, M33, M13, M23 = _mass_entries(p, s3, c3)
    v1, v2 = _velocity_entries(p, s3, c3, th3d)
    g2, g3 = _gravity_entries(p, c3)
    K = _kinetic(p, s3, c3, d1d, d2d, th3d)
    P = _potential(p, d2, s3)
    effort = (M11 * d1dd + M13 * th3dd + v1,
              M22 * d2dd + M23 * th3dd + v2 + g2,
              M13 * d1dd + M23 * d2dd + M33 * th3dd + g3)
    return DynamicsTerms(effort, (M11, 0.0, M13, 0.0, M22, M23, M13, M23, M33),
                         (v1, v2, 0.0), (0.0, g2, g3), K, P, K - P)


# --------------------------------------------------------------------------------------------
# Batch path: N states; q, qd, qdd, tau are arrays of shape (N, 3), columns in joint order.
# --------------------------------------------------------------------------------------------

def _states(x, name: str) -> np.ndarray:
    """Return ``x`` as a float array of shape (N, 3), or raise ValueError."""
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f'{name} must have shape (N, 3), got {a.shape}')
    return a


_CHUNK = 8192   # states per pass: the temporaries stay in cache (1.5x faster at N = 10^6 here)


def _in_chunks(batch):
    """
    Evaluate ``batch(p, *states)`` chunk by chunk.

    Rows are independent, so the result is the same as one pass over all N states, without
    N-sized temporaries.
    """
    @functools.wraps(batch)
    def chunked(p: PPRParams, *states):
        states = [np.asarray(x, dtype=float) for x in states]
        n = len(states[0])
        if n <= _CHUNK or any(len(x) != n for x in states):
            return batch(p, *states)          # (and let it report mismatched shapes)
        first = batch(p, *(x[:_CHUNK] for x in states))
        out = np.empty((n,) + first.shape[1:])
        out[:_CHUNK] = first
        for start in range(_CHUNK, n, _CHUNK):
            out[start:start + _CHUNK] = batch(p, *(x[start:start + _CHUNK] for x in states))
        return out
    return chunked


def _sin_cos(q: np.ndarray):
    """
    Return sin θ3 and cos θ3 from one transcendental, t = tan(θ3/2).

    sin = 2t/(1 + t²), cos = (1 − t²)/(1 + t²), a few ulps from np.sin/np.cos.
    """
    t = np.tan(0.5 * q[:, 2])
    t2 = t * t
    inverse = 1.0 / (1.0 + t2)
    return (t + t) * inverse, (1.0 - t2) * inverse


@_in_chunks
def mass_matrix_batch(p: PPRParams, q) -> np.ndarray:
    """Mass matrices M(q), shape (N, 3, 3)."""
    q = _states(q, 'q')
    s3, c3 = _sin_cos(q)
    M11, M22, M33, M13, M23 = _mass_entries(p, s3, c3)
    m = np.zeros((q.shape[0], 3, 3))
    m[:, 0, 0] = M11
    m[:, 1, 1] = M22
    m[:, 2, 2] = M33
    m[:, 0, 2] = m[:, 2, 0] = M13
    m[:, 1, 2] = m[:, 2, 1] = M23
    return m


@_in_chunks
def velocity_effort_batch(p: PPRParams, q, qd) -> np.ndarray:
    """Velocity terms C(q) q̇², shape (N, 3)."""
    q, qd = _states(q, 'q'), _states(qd, 'qd')
    s3, c3 = _sin_cos(q)
    v = np.zeros(np.broadcast_shapes(q.shape, qd.shape))
    v[:, 0], v[:, 1] = _velocity_entries(p, s3, c3, qd[:, 2])
    return v


@_in_chunks
def gravity_effort_batch(p: PPRParams, q) -> np.ndarray:
    """Gravity terms G(q), shape (N, 3)."""
    q = _states(q, 'q')
    gv = np.zeros(q.shape)
    gv[:, 1], gv[:, 2] = _gravity_entries(p, np.cos(q[:, 2]))
    return gv


@_in_chunks
def inverse_dynamics_batch(p: PPRParams, q, qd, qdd) -> np.ndarray:
    """Efforts (F1, F2, τ3) for each state, shape (N, 3)."""
    q, qd, qdd = _states(q, 'q'), _states(qd, 'qd'), _states(qdd, 'qdd')
    s3, c3 = _sin_cos(q)
    return np.stack(_effort(p, s3, c3, qd[:, 2], qdd[:, 0], qdd[:, 1], qdd[:, 2]), axis=-1)


@_in_chunks
def kinetic_energy_batch(p: PPRParams, q, qd) -> np.ndarray:
    """Kinetic energies K [J], shape (N,)."""
    q, qd = _states(q, 'q'), _states(qd, 'qd')
    s3, c3 = _sin_cos(q)
    return _kinetic(p, s3, c3, qd[:, 0], qd[:, 1], qd[:, 2])


@_in_chunks
def potential_energy_batch(p: PPRParams, q) -> np.ndarray:
    """Potential energies P [J], shape (N,)."""
    q = _states(q, 'q')
    return _potential(p, q[:, 1], np.sin(q[:, 2]))


def lagrangian_batch(p: PPRParams, q, qd) -> np.ndarray:
    """Lagrangians L = K − P [J], shape (N,)."""
    return kinetic_energy_batch(p, q, qd) - potential_energy_batch(p, q)


@_in_chunks
def forward_dynamics_batch(p: PPRParams, q, qd, tau) -> np.ndarray:
    """Accelerations q̈ = M⁻¹(τ − C q̇² − G) for each state, shape (N, 3)."""
    q, qd, tau = _states(q, 'q'), _states(qd, 'qd'), _states(tau, 'tau')
    s3, c3 = _sin_cos(q)
    v1, v2 = _velocity_entries(p, s3, c3, qd[:, 2])
    g2, g3 = _gravity_entries(p, c3)
    b = (tau[:, 0] - v1, tau[:, 1] - v2 - g2, tau[:, 2] - g3)
    return np.stack(_forward(p, s3, c3, *b), axis=-1)
