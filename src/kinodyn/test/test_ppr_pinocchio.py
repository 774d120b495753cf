# SPDX-License-Identifier: Apache-2.0
"""
kinodyn.core.ppr vs Pinocchio's rigid-body algorithms on an independently built model.

The model, in Pinocchio's 3-D frame with the arm in the (y, z) plane at x = 0:
    joint 1: prismatic along Z (PZ), joint 2: prismatic along Y (PY), joint 3: revolute about
    X (RX), each placed at its parent's origin (identity placements);
    point masses (zero rotational inertia): A at body 1's origin, B at body 2's origin, C at
    lever (0, 0, −a3) in body 3: R_x(θ3)·(0, 0, −a3) = (0, a3 sin θ3, −a3 cos θ3), so C is at
    (y, z) = (d2 + a3 sin θ3, d1 − a3 cos θ3), as in the spec (checked below);
    gravity (0, −g, 0): along −Y0.
Compared to 1e-9 (relative and absolute) over thousands of random states and random valid
parameters: RNEA, CRBA, generalised gravity, non-linear effects, kinetic and potential energy,
ABA.

Potential energy: Pinocchio's computePotentialEnergy is −Σ_i m_i g·c_i, with c_i the centre of
mass of body i in the world frame and g = model.gravity.linear (algorithm/energy.hxx). With
g = (0, −g, 0) that is Σ m_i g y_i, zero at y = 0 — the spec's P exactly, so it is compared
exactly (to round-off), not only up to a constant.
"""
from kinodyn.core import ppr
import numpy as np
import pinocchio as pin
from ppr_pinocchio_model import build_model
import pytest

TOL = {'rtol': 1e-9, 'atol': 1e-9}
N_PARAMS = 20
N_STATES = 250      # per parameter set: 5000 states in all


def cases():
    rng = np.random.default_rng(20240601)
    out = [ppr.PPRParams(1.0, 2.0, 0.5, 0.7), ppr.PPRParams(0.0, 1.3, 0.7, 0.9)]
    while len(out) < N_PARAMS:
        out.append(ppr.PPRParams(rng.uniform(0.0, 5.0), rng.uniform(0.1, 5.0),
                                 rng.uniform(0.1, 5.0), rng.uniform(0.1, 2.0),
                                 rng.uniform(-15.0, 15.0)))
    return out


def states(seed, n):
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-2, 2, n),
                         rng.uniform(-2 * np.pi, 2 * np.pi, n)])
    return q, rng.uniform(-3, 3, (n, 3)), rng.uniform(-5, 5, (n, 3)), rng.uniform(-40, 40, (n, 3))


@pytest.mark.parametrize('index', range(N_PARAMS))
def test_matches_pinocchio(index):
    p = cases()[index]
    model = build_model(p)
    data = model.createData()
    q, qd, qdd, tau = states(index, N_STATES)

    pin_tau, pin_m, pin_g, pin_nle, pin_k, pin_p, pin_acc, pin_c = ([] for _ in range(8))
    for i in range(N_STATES):
        pin_tau.append(pin.rnea(model, data, q[i], qd[i], qdd[i]).copy())
        m = pin.crba(model, data, q[i]).copy()
        pin_m.append(np.triu(m) + np.triu(m, 1).T)   # crba fills the upper triangle only
        pin_g.append(pin.computeGeneralizedGravity(model, data, q[i]).copy())
        pin_nle.append(pin.nonLinearEffects(model, data, q[i], qd[i]).copy())
        pin_k.append(pin.computeKineticEnergy(model, data, q[i], qd[i]))
        pin_p.append(pin.computePotentialEnergy(model, data, q[i]))
        # Where the point mass C is, in the world frame (forward kinematics of the last call).
        pin_c.append(data.oMi[3].act(model.inertias[3].lever))
        pin_acc.append(pin.aba(model, data, q[i], qd[i], tau[i]).copy())

    np.testing.assert_allclose(ppr.inverse_dynamics_batch(p, q, qd, qdd), pin_tau, **TOL)
    np.testing.assert_allclose(ppr.mass_matrix_batch(p, q), pin_m, **TOL)
    np.testing.assert_allclose(ppr.gravity_effort_batch(p, q), pin_g, **TOL)
    np.testing.assert_allclose(
        ppr.velocity_effort_batch(p, q, qd) + ppr.gravity_effort_batch(p, q), pin_nle, **TOL)
    np.testing.assert_allclose(ppr.kinetic_energy_batch(p, q, qd), pin_k, **TOL)
    np.testing.assert_allclose(ppr.potential_energy_batch(p, q), pin_p, **TOL)
    np.testing.assert_allclose(ppr.forward_dynamics_batch(p, q, qd, tau), pin_acc, **TOL)

    # The model really is the spec's arm: C = (x, y, z) = (0, d2 + a3 sin θ3, d1 − a3 cos θ3).
    d1, d2, th3 = q.T
    spec_c = np.column_stack([np.zeros_like(d1), d2 + p.a3 * np.sin(th3),
                              d1 - p.a3 * np.cos(th3)])
    np.testing.assert_allclose(pin_c, spec_c, **TOL)

    # The scalar path too, on a subset.
    for i in range(0, N_STATES, 25):
        qi, qdi, qddi, taui = (tuple(float(x) for x in a[i]) for a in (q, qd, qdd, tau))
        np.testing.assert_allclose(ppr.inverse_dynamics(p, qi, qdi, qddi), pin_tau[i], **TOL)
        np.testing.assert_allclose(ppr.forward_dynamics(p, qi, qdi, taui), pin_acc[i], **TOL)
        terms = ppr.dynamics_terms(p, qi, qdi, qddi)
        np.testing.assert_allclose(terms.effort, pin_tau[i], **TOL)
        np.testing.assert_allclose(np.reshape(terms.mass_matrix, (3, 3)), pin_m[i], **TOL)
        np.testing.assert_allclose([terms.kinetic_energy, terms.potential_energy],
                                   [pin_k[i], pin_p[i]], **TOL)
