# SPDX-License-Identifier: Apache-2.0
"""Sections 1 and 2: the math cores, in this process (no ROS).

1. IK: kinodyn.core.rrp.solve_ik (scalar) and kinodyn.core.rrp_batch.solve_ik_batch (vectorised) over 10^6 random poses
   with the service's default arm (a1 = 1 m, theta limits [-pi, pi], d3 in [0, 2] m,
   tolerance 1e-9): half of them the forward kinematics of random joint values within the
   limits (reachable), half uniform in the box |x|, |y| <= 3 m, phi in [-pi, pi) (mostly
   unreachable or out of limits, the other answers of the service). The batch answers are
   compared with the scalar ones pose by pose.
2. Dynamics: kinodyn.core.ppr.inverse_dynamics (scalar, tuples of floats) against Pinocchio's
   rnea (numpy vectors) on the same PPR model and states, and ppr.inverse_dynamics_batch
   against a Python loop over rnea. The Pinocchio model is the test suite's oracle
   (src/kinodyn/test/ppr_pinocchio_model.py), the parameters those of config/ppr_dynamics.yaml.
"""
import gc
import math
import sys
import time
from pathlib import Path

import numpy as np

from common import median
from kinodyn.core import ppr, rrp, rrp_batch
from kinodyn.ros.parameters import read_parameter_file

CONFIG_DIR = Path(__file__).resolve().parents[1] / 'config'

# --------------------------------------------------------------------------------------------
# 1. IK
# --------------------------------------------------------------------------------------------


def ik_poses(n: int, seed: int = 1):
    """(px, py, phi) arrays: n//2 reachable (FK of random joints), n - n//2 uniform in a box."""
    rng = np.random.default_rng(seed)
    half = n // 2
    th1 = rng.uniform(-math.pi, math.pi, half)
    th2 = rng.uniform(-math.pi, math.pi, half)
    d3 = rng.uniform(0.0, 2.0, half)
    phi = th1 + th2 - 0.5 * math.pi
    px = np.cos(th1) + d3 * np.cos(phi)
    py = np.sin(th1) + d3 * np.sin(phi)
    phi = np.remainder(phi + math.pi, 2 * math.pi) - math.pi
    rest = n - half
    px = np.concatenate([px, rng.uniform(-3, 3, rest)])
    py = np.concatenate([py, rng.uniform(-3, 3, rest)])
    phi = np.concatenate([phi, rng.uniform(-math.pi, math.pi, rest)])
    return px, py, phi


def _noop(arm, x, y, phi):
    return None


def _scalar_pass(fn, arm, poses, keep=False):
    """Seconds for fn over the list of poses (and the results when ``keep``)."""
    gc.disable()
    try:
        if keep:
            t = time.perf_counter()
            results = [fn(arm, x, y, f) for x, y, f in poses]
            return time.perf_counter() - t, results
        t = time.perf_counter()
        for x, y, f in poses:
            fn(arm, x, y, f)
        return time.perf_counter() - t, None
    finally:
        gc.enable()


def compare_ik(results, batch: rrp_batch.IKBatch, tol: float = 1e-9) -> dict:
    """Pose-by-pose comparison of scalar IKResults with a batch answer."""
    n = len(results)
    status = np.fromiter((r.status for r in results), np.uint8, n)
    count = np.fromiter((len(r.solutions) for r in results), np.intp, n)
    singular = np.fromiter((r.singular for r in results), bool, n)
    disc = np.fromiter((r.discriminant for r in results), float, n)
    sols = np.full((n, 2, 3), np.nan)
    for i, r in enumerate(results):
        for j, branch in enumerate(r.solutions):
            sols[i, j] = branch
    bad_status = status != batch.status
    bad_count = count != batch.count
    bad_singular = singular != batch.singular
    both_nan = np.isnan(disc) & np.isnan(batch.discriminant)
    with np.errstate(invalid='ignore'):
        bad_disc = ~both_nan & ~(np.abs(disc - batch.discriminant)
                                 <= tol * np.maximum(1, np.abs(disc)))
    diff = sols - batch.solutions
    diff[..., :2] = np.remainder(diff[..., :2] + math.pi, 2 * math.pi) - math.pi   # angles
    nan_same = np.isnan(sols) == np.isnan(batch.solutions)
    close = np.where(np.isnan(sols), True, np.abs(diff) <= tol)
    bad_sol = ~(nan_same & close).all(axis=(1, 2))
    bad = bad_status | bad_count | bad_singular | bad_disc | bad_sol
    worst = np.nanmax(np.where(np.isnan(sols), 0.0, np.abs(diff)))
    return {'poses': n, 'mismatches': int(bad.sum()), 'status': int(bad_status.sum()),
            'count': int(bad_count.sum()), 'solutions': int(bad_sol.sum()),
            'max_abs_diff': float(worst),
            'statuses': {rrp.IKStatus(s).name: int((status == s).sum()) for s in range(4)}}


def bench_ik(n: int, reps: int) -> dict:
    arm = rrp.RRPArm(1.0)
    px, py, phi = ik_poses(n)
    poses = list(zip(px.tolist(), py.tolist(), phi.tolist()))
    half = n // 2
    reach, box = poses[:half], poses[half:]
    out = {'n': n}
    # Pass 0 keeps the results for the comparison (and warms up).
    _, results = _scalar_pass(rrp.solve_ik, arm, poses, keep=True)
    batch = rrp_batch.solve_ik_batch(arm, px, py, phi)
    out['compare'] = compare_ik(results, batch)
    del results
    scalar, scalar_reach, scalar_box, noop, batch_t, cos_t = [], [], [], [], [], []
    for _ in range(reps):
        tr, _ = _scalar_pass(rrp.solve_ik, arm, reach)
        tb, _ = _scalar_pass(rrp.solve_ik, arm, box)
        scalar_reach.append(tr / len(reach) * 1e6)
        scalar_box.append(tb / len(box) * 1e6)
        scalar.append((tr + tb) / n * 1e6)
        tn, _ = _scalar_pass(_noop, arm, poses)
        noop.append(tn / n * 1e6)
        t = time.perf_counter()
        rrp_batch.solve_ik_batch(arm, px, py, phi, out=batch)
        batch_t.append((time.perf_counter() - t) / n * 1e9)
        t = time.perf_counter()
        np.cos(phi)
        cos_t.append((time.perf_counter() - t) / n * 1e9)
    out.update(scalar_us=median(scalar), scalar_reach_us=median(scalar_reach),
               scalar_box_us=median(scalar_box), noop_us=median(noop),
               batch_ns=median(batch_t), cos_ns=median(cos_t),
               raw={'scalar_us': scalar, 'batch_ns': batch_t, 'noop_us': noop,
                    'cos_ns': cos_t})
    return out


# --------------------------------------------------------------------------------------------
# 2. Dynamics against Pinocchio
# --------------------------------------------------------------------------------------------

def build_model(p: ppr.PPRParams):
    """Build the PPR arm in Pinocchio: the test suite's oracle (ppr_pinocchio_model.py)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src' / 'kinodyn' / 'test'))
    from ppr_pinocchio_model import build_model as build
    return build(p)


def dyn_states(n: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-2, 2, n),
                         rng.uniform(-2 * np.pi, 2 * np.pi, n)])
    return q, rng.uniform(-3, 3, (n, 3)), rng.uniform(-5, 5, (n, 3))


def bench_dynamics(n_scalar: int, n_batch: int, reps: int) -> dict:
    import pinocchio as pin

    p = ppr.PPRParams.from_parameters(read_parameter_file(CONFIG_DIR / 'ppr_dynamics.yaml',
                                                          'ppr_dynamics'))
    model = build_model(p)
    data = model.createData()
    rnea = pin.rnea
    q, qd, qdd = dyn_states(max(n_scalar, n_batch))
    # Each library's own calling convention: tuples of floats for ours, numpy vectors for rnea.
    tuples = [(tuple(a), tuple(b), tuple(c)) for a, b, c in
              zip(q[:n_scalar].tolist(), qd[:n_scalar].tolist(), qdd[:n_scalar].tolist())]
    rows = [(q[i].copy(), qd[i].copy(), qdd[i].copy()) for i in range(n_scalar)]
    inv = ppr.inverse_dynamics
    terms = ppr.dynamics_terms

    def per_call_us(function, *first, states):
        """Mean µs of function(*first, a, b, c) over the states, in one timed loop."""
        t = time.perf_counter()
        for a, b, c in states:
            function(*first, a, b, c)
        return (time.perf_counter() - t) / len(states) * 1e6

    def loop_ours():
        return per_call_us(inv, p, states=tuples)

    def loop_terms():
        return per_call_us(terms, p, states=tuples)

    def loop_ours_rows():
        return per_call_us(inv, p, states=rows)

    def loop_pin():
        return per_call_us(rnea, model, data, states=rows)

    qb, qdb, qddb = q[:n_batch], qd[:n_batch], qdd[:n_batch]

    def batch_ours():
        t = time.perf_counter()
        ppr.inverse_dynamics_batch(p, qb, qdb, qddb)
        return (time.perf_counter() - t) / n_batch * 1e6

    # Same answers (a sanity check of the set-up; the test suite does the real one).
    ours = ppr.inverse_dynamics_batch(p, qb[:2000], qdb[:2000], qddb[:2000])
    theirs = np.array([rnea(model, data, *r).copy() for r in rows[:2000]])
    agree = float(np.max(np.abs(ours - theirs)))

    figures = {k: [] for k in ('ours', 'terms', 'ours_rows', 'pin', 'batch')}
    gc.disable()
    try:
        for _ in range(reps):
            figures['ours'].append(loop_ours())
            figures['pin'].append(loop_pin())
            figures['terms'].append(loop_terms())
            figures['ours_rows'].append(loop_ours_rows())
            figures['batch'].append(batch_ours())
    finally:
        gc.enable()
    ratio = median([a / b for a, b in zip(figures['ours'], figures['pin'])])
    speedup = median([b / a for a, b in zip(figures['batch'], figures['pin'])])
    return {'scalar_us': median(figures['ours']), 'pin_us': median(figures['pin']),
            'terms_us': median(figures['terms']), 'ours_rows_us': median(figures['ours_rows']),
            'batch_us': median(figures['batch']), 'ratio': ratio, 'batch_speedup': speedup,
            'max_abs_diff_vs_pin': agree, 'raw': figures, 'n_scalar': n_scalar,
            'n_batch': n_batch}


def run(quick: bool = False) -> dict:
    return {'ik': bench_ik(10**5 if quick else 10**6, 2 if quick else 3),
            'dynamics': bench_dynamics(10**4 if quick else 5 * 10**4,
                                       10**5 if quick else 10**6, 3 if quick else 5)}
