# SPDX-License-Identifier: Apache-2.0
"""
kinodyn.core.ppr vs a symbolic Euler–Lagrange derivation done here with sympy.

Built only from the spec's point-mass positions (not from kinodyn's K or P):
    A = (0, d1), B = (d2, d1), C = (d2 + a3 sin θ3, d1 − a3 cos θ3)   in (y, z),
    velocities by differentiation in time, K = Σ ½ m v·v, P = Σ −m Gᵀp with G = (−g, 0),
    L = K − P, Qi = d/dt ∂L/∂q̇i − ∂L/∂qi.
Checked symbolically: Q equals the spec's printed F1, F2, τ3 (with the corrected θ̈3), and
det(∂²K/∂q̇²) equals the spec's printed det M. Checked numerically (lambdified, 1e-9) over
random states and parameters: inverse dynamics, K, P, L, M, G and C q̇².
"""
from kinodyn.core import ppr
import numpy as np
import pytest
import sympy as sp

t = sp.symbols('t', real=True)
mA, mB, mC, a3, g = sp.symbols('m_A m_B m_C a_3 g', real=True)
PARAMS = (mA, mB, mC, a3, g)
Q_FUNCS = [sp.Function(name, real=True)(t) for name in ('d1', 'd2', 'theta3')]
Q = sp.symbols('d1 d2 theta3', real=True)
QD = sp.symbols('d1d d2d theta3d', real=True)
QDD = sp.symbols('d1dd d2dd theta3dd', real=True)


def _to_symbols(expr):
    """Replace q(t), q̇(t), q̈(t) by plain symbols (highest derivatives first)."""
    subs = [(f.diff(t, 2), s) for f, s in zip(Q_FUNCS, QDD)]
    subs += [(f.diff(t), s) for f, s in zip(Q_FUNCS, QD)]
    subs += list(zip(Q_FUNCS, Q))
    return expr.subs(subs)


@pytest.fixture(scope='module')
def derivation():
    d1, d2, th3 = Q_FUNCS
    positions = {                      # (y, z)
        mA: sp.Matrix([0, d1]),
        mB: sp.Matrix([d2, d1]),
        mC: sp.Matrix([d2 + a3 * sp.sin(th3), d1 - a3 * sp.cos(th3)]),
    }
    gravity = sp.Matrix([-g, 0])       # along −Y0
    K = sum(sp.Rational(1, 2) * m * p.diff(t).dot(p.diff(t)) for m, p in positions.items())
    P = sum(-m * gravity.dot(p) for m, p in positions.items())
    L = K - P
    efforts = []
    for qi in Q_FUNCS:
        dL_dqd = L.diff(qi.diff(t))
        efforts.append(sp.expand(_to_symbols(dL_dqd.diff(t) - L.diff(qi))))
    K_s, P_s = sp.expand(_to_symbols(K)), sp.expand(_to_symbols(P))
    M_s = sp.hessian(K_s, QD)
    G_s = sp.Matrix([P_s.diff(qi) for qi in Q])
    qdd_vec = sp.Matrix(QDD)
    V_s = sp.Matrix(efforts) - M_s * qdd_vec - G_s   # what remains: C(q) q̇²
    return {'Q': efforts, 'K': K_s, 'P': P_s, 'M': M_s, 'G': G_s, 'V': sp.expand(V_s)}


def test_symbolic_equals_spec_printed_forms(derivation):
    s3, c3 = sp.sin(Q[2]), sp.cos(Q[2])
    d1dd, d2dd, th3dd = QDD
    th3d = QD[2]
    spec = [
        (mA + mB + mC) * d1dd + mC * a3 * th3dd * s3 + mC * a3 * th3d**2 * c3,
        (mB + mC) * d2dd + mC * a3 * th3dd * c3 - mC * a3 * th3d**2 * s3 + (mB + mC) * g,
        mC * a3**2 * th3dd + mC * a3 * d1dd * s3 + mC * a3 * d2dd * c3 + mC * g * a3 * c3,
    ]
    for derived, printed in zip(derivation['Q'], spec):
        assert sp.simplify(derived - printed) == 0
    spec_det = mC * a3**2 * ((mA + mB + mC) * mB + mA * mC * s3**2)
    assert sp.simplify(derivation['M'].det() - spec_det) == 0
    # The original solution's typo (θ̇3 instead of θ̈3 in F1) is really a typo.
    typo = (mA + mB + mC) * d1dd + mC * a3 * th3d * s3 + mC * a3 * th3d**2 * c3
    assert sp.simplify(derivation['Q'][0] - typo) != 0


def _lambdify(expr, args):
    f = sp.lambdify(args, expr, modules='numpy')

    def call(*values):
        # A constant expression lambdifies to a scalar: broadcast it to the batch.
        out = np.asarray(f(*values), dtype=float)
        return np.broadcast_to(out, np.broadcast(*values).shape) if out.ndim == 0 else out
    return call


def _random_params(rng):
    return ppr.PPRParams(rng.uniform(0.0, 5.0), rng.uniform(0.1, 5.0), rng.uniform(0.1, 5.0),
                         rng.uniform(0.1, 2.0), rng.uniform(-15.0, 15.0))


def test_numeric_agreement(derivation):
    args = PARAMS + Q + QD + QDD
    fq = [_lambdify(e, args) for e in derivation['Q']]
    fk, fp = _lambdify(derivation['K'], args), _lambdify(derivation['P'], args)
    fm = [[_lambdify(derivation['M'][i, j], args) for j in range(3)] for i in range(3)]
    fg = [_lambdify(e, args) for e in derivation['G']]
    fv = [_lambdify(e, args) for e in derivation['V']]

    rng = np.random.default_rng(7)
    n = 500
    for p in [ppr.PPRParams(0.0, 1.3, 0.7, 0.9)] + [_random_params(rng) for _ in range(7)]:
        q = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-2, 2, n),
                             rng.uniform(-2 * np.pi, 2 * np.pi, n)])
        qd, qdd = rng.uniform(-3, 3, (n, 3)), rng.uniform(-5, 5, (n, 3))
        values = ((p.mass_a, p.mass_b, p.mass_c, p.a3, p.gravity)
                  + tuple(q.T) + tuple(qd.T) + tuple(qdd.T))

        def column(fs):
            return np.column_stack([f(*values) for f in fs])

        tol = {'rtol': 1e-9, 'atol': 1e-9}
        expected_tau = column(fq)
        np.testing.assert_allclose(ppr.inverse_dynamics_batch(p, q, qd, qdd), expected_tau, **tol)
        np.testing.assert_allclose(ppr.kinetic_energy_batch(p, q, qd), fk(*values), **tol)
        np.testing.assert_allclose(ppr.potential_energy_batch(p, q), fp(*values), **tol)
        np.testing.assert_allclose(ppr.lagrangian_batch(p, q, qd), fk(*values) - fp(*values),
                                   **tol)
        m = np.stack([column(row) for row in fm], axis=1)
        np.testing.assert_allclose(ppr.mass_matrix_batch(p, q), m, **tol)
        np.testing.assert_allclose(ppr.gravity_effort_batch(p, q), column(fg), **tol)
        np.testing.assert_allclose(ppr.velocity_effort_batch(p, q, qd), column(fv), **tol)
        # Scalar path on a few of the states.
        for i in range(0, n, 100):
            got = ppr.inverse_dynamics(p, tuple(q[i]), tuple(qd[i]), tuple(qdd[i]))
            np.testing.assert_allclose(got, expected_tau[i], **tol)
