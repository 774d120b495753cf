# SPDX-License-Identifier: Apache-2.0
"""
Tests of kinodyn.core.ppr against checks that do not reuse its formulas.

- scalar path vs batch path over thousands of random states and random valid parameters;
- structure of M (symmetric, positive definite, det M = the spec's closed form);
- the closed-form efforts vs the matrix form M q̈ + C q̇² + G;
- M, C q̇², G vs what the energies imply (K = ½ q̇ᵀMq̇, Christoffel symbols of M, G = ∂P/∂q),
  by finite differences;
- forward dynamics as the inverse of inverse dynamics;
- power balance d(K + P)/dt = q̇ᵀτ along a smooth analytic trajectory;
- with τ = 0: conservation of K + P and of the momentum along the free, gravity-free d1
  direction, integrating the forward dynamics with RK4;
- parameter validation.
"""
import math

from kinodyn.core import ppr
import numpy as np
import pytest

N_STATES = 3000


def random_params(rng, mass_a=None):
    """Random valid parameters: masses 0.2–5 kg, a3 0.2–1.5 m, g 0–15 m/s²."""
    ma = rng.uniform(0.2, 5.0) if mass_a is None else mass_a
    return ppr.PPRParams(ma, rng.uniform(0.2, 5.0), rng.uniform(0.2, 5.0),
                         rng.uniform(0.2, 1.5), rng.uniform(0.0, 15.0))


def random_states(rng, n):
    """(q, qd, qdd), each (n, 3): d1, d2 in ±2 m, θ3 in ±2π, rates ±3, accelerations ±5."""
    q = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-2, 2, n),
                         rng.uniform(-2 * np.pi, 2 * np.pi, n)])
    return q, rng.uniform(-3, 3, (n, 3)), rng.uniform(-5, 5, (n, 3))


def params_list(seed, count=10):
    rng = np.random.default_rng(seed)
    # Include mA = 0, the edge of the valid range, and the default gravity.
    return ([ppr.PPRParams(0.0, 1.3, 0.7, 0.9), ppr.PPRParams(1.0, 2.0, 0.5, 0.7)]
            + [random_params(rng) for _ in range(count)])


def spec_det_m(p, th3):
    """Return det M as printed in the spec: mC a3² [(mA + mB + mC) mB + mA mC sin² θ3]."""
    mA, mB, mC, a3 = p.mass_a, p.mass_b, p.mass_c, p.a3
    return mC * a3**2 * ((mA + mB + mC) * mB + mA * mC * np.sin(th3)**2)


# ------------------------------------------------------------------------------------------
# Scalar vs batch
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize('p', params_list(1, count=3))
def test_scalar_matches_batch(p):
    rng = np.random.default_rng(2)
    n = N_STATES // 5
    q, qd, qdd = random_states(rng, n)
    tau = rng.uniform(-30, 30, (n, 3))
    batch = {
        'M': ppr.mass_matrix_batch(p, q),
        'V': ppr.velocity_effort_batch(p, q, qd),
        'G': ppr.gravity_effort_batch(p, q),
        'tau': ppr.inverse_dynamics_batch(p, q, qd, qdd),
        'K': ppr.kinetic_energy_batch(p, q, qd),
        'P': ppr.potential_energy_batch(p, q),
        'L': ppr.lagrangian_batch(p, q, qd),
        'qdd': ppr.forward_dynamics_batch(p, q, qd, tau),
    }
    assert batch['M'].shape == (n, 3, 3)
    for key in ('V', 'G', 'tau', 'qdd'):
        assert batch[key].shape == (n, 3)
    for key in ('K', 'P', 'L'):
        assert batch[key].shape == (n,)

    scalar = {key: [] for key in batch}
    terms = []
    for i in range(n):
        qi, qdi, qddi, taui = (tuple(float(x) for x in a[i]) for a in (q, qd, qdd, tau))
        scalar['M'].append(ppr.mass_matrix(p, qi))
        scalar['V'].append(ppr.velocity_effort(p, qi, qdi))
        scalar['G'].append(ppr.gravity_effort(p, qi))
        scalar['tau'].append(ppr.inverse_dynamics(p, qi, qdi, qddi))
        scalar['K'].append(ppr.kinetic_energy(p, qi, qdi))
        scalar['P'].append(ppr.potential_energy(p, qi))
        scalar['L'].append(ppr.lagrangian(p, qi, qdi))
        scalar['qdd'].append(ppr.forward_dynamics(p, qi, qdi, taui))
        terms.append(ppr.dynamics_terms(p, qi, qdi, qddi))
    # The scalar path returns plain tuples of floats.
    assert isinstance(scalar['tau'][0], tuple) and type(scalar['tau'][0][0]) is float
    assert isinstance(scalar['M'][0], tuple) and isinstance(scalar['M'][0][0], tuple)
    for key in batch:
        np.testing.assert_allclose(np.array(scalar[key]), batch[key], rtol=1e-12, atol=1e-12)

    # dynamics_terms (which assembles the effort from M, C q̇², G) agrees with the rest.
    np.testing.assert_allclose([t.effort for t in terms], batch['tau'], rtol=1e-12, atol=1e-11)
    np.testing.assert_allclose([t.mass_matrix for t in terms], batch['M'].reshape(n, 9),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose([t.velocity_effort for t in terms], batch['V'], rtol=1e-12,
                               atol=1e-12)
    np.testing.assert_allclose([t.gravity_effort for t in terms], batch['G'], rtol=1e-12,
                               atol=1e-12)
    for field, key in (('kinetic_energy', 'K'), ('potential_energy', 'P'), ('lagrangian', 'L')):
        np.testing.assert_allclose([getattr(t, field) for t in terms], batch[key],
                                   rtol=1e-12, atol=1e-12)


def test_batch_rejects_bad_shapes():
    p = ppr.PPRParams(1.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match='shape'):
        ppr.mass_matrix_batch(p, np.zeros(3))
    with pytest.raises(ValueError, match='shape'):
        ppr.inverse_dynamics_batch(p, np.zeros((4, 3)), np.zeros((4, 2)), np.zeros((4, 3)))


# ------------------------------------------------------------------------------------------
# Structure of M
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize('p', params_list(3))
def test_mass_matrix_symmetric_positive_definite_with_spec_det(p):
    rng = np.random.default_rng(4)
    q, _, _ = random_states(rng, N_STATES)
    # Also the configurations where sin θ3 or cos θ3 vanish.
    q[:4, 2] = (0.0, np.pi / 2, np.pi, -np.pi / 2)
    m = ppr.mass_matrix_batch(p, q)
    np.testing.assert_array_equal(m, np.swapaxes(m, 1, 2))
    assert np.all(np.linalg.eigvalsh(m) > 0.0)
    np.testing.assert_allclose(np.linalg.det(m), spec_det_m(p, q[:, 2]), rtol=1e-10)


def test_mass_matrix_positive_definite_with_mass_a_zero_and_small_mass_b():
    """The spec's edge: mA = 0 is fine as long as mB > 0, even with mB << mC."""
    p = ppr.PPRParams(0.0, 1e-3, 5.0, 1.0)
    th3 = np.linspace(-np.pi, np.pi, 721)
    q = np.column_stack([np.zeros_like(th3), np.zeros_like(th3), th3])
    m = ppr.mass_matrix_batch(p, q)
    assert np.all(np.linalg.eigvalsh(m) > 0.0)
    np.testing.assert_allclose(np.linalg.det(m), spec_det_m(p, th3), rtol=1e-6)
    # Forward dynamics stays accurate there: round trip through the inverse dynamics.
    rng = np.random.default_rng(5)
    qd, qdd = rng.uniform(-3, 3, q.shape), rng.uniform(-5, 5, q.shape)
    tau = ppr.inverse_dynamics_batch(p, q, qd, qdd)
    np.testing.assert_allclose(ppr.forward_dynamics_batch(p, q, qd, tau), qdd, atol=1e-9)


# ------------------------------------------------------------------------------------------
# Closed form vs matrix form, and matrix form vs the energies
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize('p', params_list(6))
def test_inverse_dynamics_equals_matrix_form(p):
    """inverse_dynamics (spec's printed F1, F2, τ3) = M q̈ + C q̇² + G (spec's matrix form)."""
    rng = np.random.default_rng(7)
    q, qd, qdd = random_states(rng, N_STATES)
    matrix_form = (np.einsum('nij,nj->ni', ppr.mass_matrix_batch(p, q), qdd)
                   + ppr.velocity_effort_batch(p, q, qd) + ppr.gravity_effort_batch(p, q))
    np.testing.assert_allclose(ppr.inverse_dynamics_batch(p, q, qd, qdd), matrix_form,
                               rtol=1e-12, atol=1e-11)


@pytest.mark.parametrize('p', params_list(8))
def test_matrix_terms_follow_from_energies(p):
    """K = ½ q̇ᵀMq̇; C q̇² = Christoffel terms of M; G = ∂P/∂q (central differences)."""
    rng = np.random.default_rng(9)
    n = N_STATES
    q, qd, _ = random_states(rng, n)
    m = ppr.mass_matrix_batch(p, q)
    np.testing.assert_allclose(ppr.kinetic_energy_batch(p, q, qd),
                               0.5 * np.einsum('ni,nij,nj->n', qd, m, qd), rtol=1e-12,
                               atol=1e-12)

    h = 1e-5
    dm = np.empty((n, 3, 3, 3))   # dm[:, i, j, k] = ∂M_ij/∂q_k
    dp = np.empty((n, 3))         # ∂P/∂q_k
    for k in range(3):
        step = np.zeros(3)
        step[k] = h
        dm[..., k] = (ppr.mass_matrix_batch(p, q + step)
                      - ppr.mass_matrix_batch(p, q - step)) / (2 * h)
        dp[:, k] = (ppr.potential_energy_batch(p, q + step)
                    - ppr.potential_energy_batch(p, q - step)) / (2 * h)
    # (C q̇²)_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k
    coriolis = (np.einsum('nijk,nj,nk->ni', dm, qd, qd)
                - 0.5 * np.einsum('njki,nj,nk->ni', dm, qd, qd))
    # Central-difference error ~ h² ~ 1e-10 relative, round-off ~ eps/h ~ 1e-11.
    np.testing.assert_allclose(ppr.velocity_effort_batch(p, q, qd), coriolis, atol=1e-7)
    np.testing.assert_allclose(ppr.gravity_effort_batch(p, q), dp, atol=1e-7)


# ------------------------------------------------------------------------------------------
# Forward dynamics
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize('p', params_list(10))
def test_forward_dynamics_inverts_inverse_dynamics(p):
    rng = np.random.default_rng(11)
    q, qd, qdd = random_states(rng, N_STATES)
    tau = ppr.inverse_dynamics_batch(p, q, qd, qdd)
    np.testing.assert_allclose(ppr.forward_dynamics_batch(p, q, qd, tau), qdd,
                               rtol=1e-9, atol=1e-9)
    # And the other way round, from arbitrary efforts.
    tau = rng.uniform(-50, 50, q.shape)
    acc = ppr.forward_dynamics_batch(p, q, qd, tau)
    np.testing.assert_allclose(ppr.inverse_dynamics_batch(p, q, qd, acc), tau,
                               rtol=1e-9, atol=1e-9)
    # Independent solver: numpy's LU on the assembled system.
    rhs = tau - ppr.velocity_effort_batch(p, q, qd) - ppr.gravity_effort_batch(p, q)
    np.testing.assert_allclose(
        acc, np.linalg.solve(ppr.mass_matrix_batch(p, q), rhs[..., None])[..., 0],
        rtol=1e-9, atol=1e-9)


# ------------------------------------------------------------------------------------------
# Energy
# ------------------------------------------------------------------------------------------

# First-derivative central stencil of order 8, offsets −4..4.
_D1_O8 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])


def _trajectory(t, a, b, w, phi):
    """Return q = a + b sin(ωt + φ) per joint, with its exact first and second derivatives."""
    arg = np.outer(t, w) + phi
    return a + b * np.sin(arg), b * w * np.cos(arg), -b * w**2 * np.sin(arg)


@pytest.mark.parametrize('p', params_list(12, count=4))
def test_power_balance_along_smooth_trajectory(p):
    """
    d(K + P)/dt = q̇ᵀτ with τ = inverse_dynamics along q(t) = a + b sin(ωt + φ).

    d/dt by the 8th-order central difference with h = 1e-3 s: truncation ~ h⁸ ω⁹ E / 630,
    negligible here; round-off ~ 1.5 eps |E| / h ~ 1e-12 |E|. Tolerance: 1e-10 × (1 + the
    largest |q̇ᵀτ| along the trajectory), i.e. relative 1e-10 on the power (observed ~1e-12).
    """
    rng = np.random.default_rng(13)
    a = rng.uniform(-1, 1, 3)
    b = rng.uniform(0.2, 1.5, 3)
    w = rng.uniform(0.5, 3.0, 3)
    phi = rng.uniform(0, 2 * np.pi, 3)
    t = np.linspace(0.0, 5.0, 501)
    h = 1e-3

    def energy(times):
        q, qd, _ = _trajectory(times, a, b, w, phi)
        return ppr.kinetic_energy_batch(p, q, qd) + ppr.potential_energy_batch(p, q)

    de_dt = sum(c * energy(t + k * h) for c, k in zip(_D1_O8, range(-4, 5))) / h
    q, qd, qdd = _trajectory(t, a, b, w, phi)
    power = np.einsum('ni,ni->n', qd, ppr.inverse_dynamics_batch(p, q, qd, qdd))
    scale = 1.0 + np.max(np.abs(power))
    assert np.max(np.abs(de_dt - power)) < 1e-10 * scale
    # The same with the scalar path at a few instants.
    for i in range(0, t.size, 50):
        tau = ppr.inverse_dynamics(p, tuple(q[i]), tuple(qd[i]), tuple(qdd[i]))
        assert abs(np.dot(qd[i], tau) - de_dt[i]) < 1e-10 * scale


def _rk4_free_motion(p, q0, qd0, dt, steps):
    """Integrate q̈ = forward_dynamics(q, q̇, τ = 0) with classical RK4; yield each state."""
    zero = np.zeros_like(q0)

    def f(q, qd):
        return qd, ppr.forward_dynamics_batch(p, q, qd, zero)

    q, qd = q0.copy(), qd0.copy()
    for _ in range(steps):
        k1q, k1v = f(q, qd)
        k2q, k2v = f(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
        k3q, k3v = f(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)
        k4q, k4v = f(q + dt * k3q, qd + dt * k3v)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        yield q, qd


@pytest.mark.parametrize('p', params_list(14, count=2))
def test_free_motion_conserves_energy_and_d1_momentum(p):
    """
    τ = 0, RK4 with dt = 1 ms for 3 s, 16 initial states at once.

    K + P is conserved: drift bound 1e-11 relative to the energy scale (max K plus the range
    of P over the run; P's zero is arbitrary, so |E| itself is not a meaningful scale). RK4's
    error is O(dt⁴); the observed drift is 1e-15 – 1e-13 relative, i.e. round-off level.
    d1 is cyclic and F1 = 0, so ∂L/∂ḋ1 = (mA + mB + mC) ḋ1 + mC a3 θ̇3 sin θ3 (spec) is
    conserved too; ∂L/∂ḋ2 = (mB + mC) ḋ2 + mC a3 θ̇3 cos θ3 decreases at the rate
    (mB + mC) g (the arm falls freely along −Y0). Bound 1e-11 relative to 1 + max |∂L/∂ḋ2|
    (observed ≤ 3e-13).
    """
    mA, mB, mC, a3, g = p.mass_a, p.mass_b, p.mass_c, p.a3, p.gravity
    rng = np.random.default_rng(15)
    n, dt, steps = 16, 1e-3, 3000
    q, qd, _ = random_states(rng, n)

    def momenta(q, qd):
        s3, c3 = np.sin(q[:, 2]), np.cos(q[:, 2])
        return ((mA + mB + mC) * qd[:, 0] + mC * a3 * qd[:, 2] * s3,
                (mB + mC) * qd[:, 1] + mC * a3 * qd[:, 2] * c3)

    energies, kinetic, p1s, p2s = [], [], [], []
    for qk, qdk in _rk4_free_motion(p, q, qd, dt, steps):
        k = ppr.kinetic_energy_batch(p, qk, qdk)
        energies.append(k + ppr.potential_energy_batch(p, qk))
        kinetic.append(k)
        p1, p2 = momenta(qk, qdk)
        p1s.append(p1)
        p2s.append(p2)
    e0 = ppr.kinetic_energy_batch(p, q, qd) + ppr.potential_energy_batch(p, q)
    energies, kinetic = np.array(energies), np.array(kinetic)
    pot = energies - kinetic
    scale = kinetic.max(axis=0) + (pot.max(axis=0) - pot.min(axis=0))
    drift = np.max(np.abs(energies - e0), axis=0) / scale
    assert np.all(drift < 1e-11), drift.max()

    p1_0, p2_0 = momenta(q, qd)
    t = dt * np.arange(1, steps + 1)[:, None]
    p_scale = 1.0 + np.abs(np.array(p2s)).max()
    assert np.max(np.abs(np.array(p1s) - p1_0)) < 1e-11 * p_scale
    assert np.max(np.abs(np.array(p2s) - (p2_0 - (mB + mC) * g * t))) < 1e-11 * p_scale


# ------------------------------------------------------------------------------------------
# Parameter validation
# ------------------------------------------------------------------------------------------

VALID = {'mass_a': 1.0, 'mass_b': 2.0, 'mass_c': 0.5, 'a3': 0.7, 'gravity': 9.81}
INVALID = [
    ('mass_a', -1.0), ('mass_a', -1e-12), ('mass_a', math.nan), ('mass_a', math.inf),
    ('mass_b', 0.0), ('mass_b', -2.0), ('mass_b', math.nan), ('mass_b', math.inf),
    ('mass_c', 0.0), ('mass_c', -0.5), ('mass_c', math.nan), ('mass_c', -math.inf),
    ('a3', 0.0), ('a3', -0.7), ('a3', math.nan), ('a3', math.inf),
    ('gravity', math.nan), ('gravity', math.inf), ('gravity', -math.inf),
    ('mass_a', '1.0'), ('mass_b', None), ('mass_c', True),
]


@pytest.mark.parametrize('name, value', INVALID)
def test_check_params_rejects(name, value):
    kwargs = dict(VALID, **{name: value})
    with pytest.raises(ValueError, match=name):
        ppr.check_params(**kwargs)
    with pytest.raises(ValueError, match=name):
        ppr.PPRParams(**kwargs)


@pytest.mark.parametrize('name, value', [('mass_a', 0.0), ('gravity', 0.0),
                                         ('gravity', -9.81), ('mass_b', 1e-9), ('a3', 3)])
def test_check_params_accepts(name, value):
    kwargs = dict(VALID, **{name: value})
    ppr.check_params(**kwargs)
    p = ppr.PPRParams(**kwargs)
    assert type(getattr(p, name)) is float and getattr(p, name) == value
    assert ppr.PPRParams(1, 2, 3, 4).gravity == 9.81


def test_params_frozen():
    p = ppr.PPRParams(**VALID)
    with pytest.raises(AttributeError):
        p.mass_a = 2.0
