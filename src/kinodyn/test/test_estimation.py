# SPDX-License-Identifier: Apache-2.0
"""
The stream estimator (kinodyn.core.estimation) against analytic derivatives, and its stream rules.

Backward differences on a smooth q(t), by Taylor expansion at t_k (h = Δt):
  (q̇_k − q̇_{k−1}) / h            = q̈(t_k) − (h/2) q⃛(t_k) + (h²/6) q⁗ …
  (q_k − q_{k−1}) / h              = q̇(t_k) − (h/2) q̈(t_k) + (h²/6) q⃛ …
  (q_k − 2 q_{k−1} + q_{k−2}) / h² = q̈(t_k) − h q⃛(t_k) + (7/12) h² q⁗ …
The tests check both the bound and the leading error term itself (so a forward or a central
difference, or a wrong Δt, would fail).
"""
import math

from helpers import Sinusoid
from kinodyn.core.estimation import check_max_dt, Estimate, StreamEstimator
import numpy as np
import pytest

MS = 1_000_000                       # one millisecond in nanoseconds
EPOCH = 1_700_000_000 * 10**9        # a wall-clock-like stamp: float seconds would lose ~0.24 µs


def run(estimator, dt_ns, n, with_velocity=True, t0_ns=EPOCH):
    """Feed n samples of the trajectory (times relative to t0_ns); (times [s], estimates)."""
    times, out = [], []
    for k in range(n):
        t = k * dt_ns * 1e-9
        q = tuple(Sinusoid.at(t))
        qd = tuple(Sinusoid.at(t, 1)) if with_velocity else None
        out.append(estimator.update(t0_ns + k * dt_ns, q, qd))
        times.append(t)
    return times, out


# --- accuracy against analytic derivatives --------------------------------------------------

@pytest.mark.parametrize('dt_ns', [MS, 5 * MS])
def test_acceleration_from_velocities_is_the_backward_difference(dt_ns):
    h = dt_ns * 1e-9
    times, out = run(StreamEstimator(0.1), dt_ns, 400)
    assert out[0] == Estimate(tuple(Sinusoid.at(0.0, 1)), (0.0, 0.0, 0.0), False)
    bound = (h / 2) * Sinusoid.bound(3) + (h * h / 6) * Sinusoid.bound(4) + 1e-9
    for t, est in zip(times[1:], out[1:]):
        assert est.acceleration_estimated
        assert est.velocity == pytest.approx(tuple(Sinusoid.at(t, 1)), abs=0)   # given, unchanged
        error = np.array(est.acceleration) - Sinusoid.at(t, 2)
        assert np.all(np.abs(error) <= bound), (t, error, bound)
        # the leading term is −(h/2) q⃛(t_k): what is left is O(h²)
        assert np.all(np.abs(error + (h / 2) * Sinusoid.at(t, 3))
                      <= (h * h / 6) * Sinusoid.bound(4) + 1e-9)


@pytest.mark.parametrize('dt_ns', [MS, 5 * MS])
def test_velocity_and_acceleration_from_positions(dt_ns):
    h = dt_ns * 1e-9
    times, out = run(StreamEstimator(0.1), dt_ns, 400, with_velocity=False)
    # first sample: nothing known; second: velocity known, acceleration not yet
    assert out[0] == Estimate((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), False)
    assert out[1].acceleration == (0.0, 0.0, 0.0) and not out[1].acceleration_estimated
    v_bound = (h / 2) * Sinusoid.bound(2) + (h * h / 6) * Sinusoid.bound(3) + 1e-9
    a_bound = h * Sinusoid.bound(3) + (7 / 12) * h * h * Sinusoid.bound(4) + 1e-6
    for k, (t, est) in enumerate(zip(times, out)):
        if k == 0:
            continue
        v_error = np.array(est.velocity) - Sinusoid.at(t, 1)
        assert np.all(np.abs(v_error) <= v_bound), (t, v_error)
        assert np.all(np.abs(v_error + (h / 2) * Sinusoid.at(t, 2))
                      <= (h * h / 6) * Sinusoid.bound(3) + 1e-9)
        if k == 1:
            continue
        assert est.acceleration_estimated
        a_error = np.array(est.acceleration) - Sinusoid.at(t, 2)
        assert np.all(np.abs(a_error) <= a_bound), (t, a_error)
        assert np.all(np.abs(a_error + h * Sinusoid.at(t, 3))
                      <= (7 / 12) * h * h * Sinusoid.bound(4) + 1e-6)


def test_quadratic_positions_give_the_exact_acceleration_at_epoch_stamps():
    """
    Check that q = c t² has a constant second difference 2c, exact up to rounding.

    Exact even at stamps of 1.7e9 s, because times are integer nanoseconds (float seconds
    would resolve 0.24 µs only, an error of ~2e-4·|q̇|/h in q̈).
    """
    c = np.array([0.7, -1.3, 2.9])
    est = StreamEstimator(0.1)
    h = 1e-3
    for k in range(50):
        t = k * h
        out = est.update(EPOCH + k * MS, tuple(c * t * t))
        if k >= 1:
            assert out.velocity == pytest.approx(tuple(c * (2 * t - h)), rel=1e-9, abs=1e-9)
        if k >= 2:
            assert out.acceleration_estimated
            assert out.acceleration == pytest.approx(tuple(2 * c), rel=1e-6)


# --- stream rules ----------------------------------------------------------------------------

def _v(x):
    return (x, 2 * x, 3 * x)


def test_gap_longer_than_max_dt_starts_a_new_stream():
    est = StreamEstimator(0.1)
    assert not est.update(0, _v(0.0), _v(1.0)).acceleration_estimated
    assert est.update(100 * MS, _v(0.0), _v(2.0)) == Estimate(_v(2.0), _v(10.0), True)  # = max_dt
    gap = est.update(100 * MS + 100 * MS + 1, _v(0.0), _v(5.0))                        # > max_dt
    assert gap == Estimate(_v(5.0), (0.0, 0.0, 0.0), False)
    # the new stream differences against the sample that started it
    after = est.update(200 * MS + 1 + 2 * MS, _v(0.0), _v(5.5))
    assert after.acceleration_estimated
    assert after.acceleration == pytest.approx(_v(250.0))


@pytest.mark.parametrize('step_ns', [0, -MS, -10**12])
def test_time_that_does_not_increase_starts_a_new_stream(step_ns):
    est = StreamEstimator(0.1)
    est.update(EPOCH, _v(0.0), _v(1.0))
    est.update(EPOCH + MS, _v(0.0), _v(2.0))
    t = EPOCH + MS + step_ns
    assert est.update(t, _v(0.0), _v(3.0)) == Estimate(_v(3.0), (0.0, 0.0, 0.0), False)
    nxt = est.update(t + 2 * MS, _v(0.0), _v(4.0))
    assert nxt.acceleration_estimated and nxt.acceleration == pytest.approx(_v(500.0))


def test_position_stream_restarts_need_two_samples_again():
    est = StreamEstimator(0.1)
    for k in range(5):
        est.update(k * MS, _v(k * 1e-3))              # q̇ = (1, 2, 3), q̈ = 0
    restarted = est.update(4 * MS, _v(0.5))           # same stamp: new stream
    assert restarted == Estimate((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), False)
    second = est.update(5 * MS, _v(0.501))
    assert second.velocity == pytest.approx(_v(1.0)) and not second.acceleration_estimated
    third = est.update(6 * MS, _v(0.503))
    assert third.acceleration_estimated and third.acceleration == pytest.approx(_v(1000.0))


def test_mixed_streams_difference_only_known_velocities():
    est = StreamEstimator(0.1)
    est.update(0, _v(0.0), _v(1.0))                                  # given q̇
    out = est.update(MS, _v(0.002))                                  # differenced q̇ = 2·(1,2,3)
    assert out.velocity == pytest.approx(_v(2.0))
    assert out.acceleration_estimated and out.acceleration == pytest.approx(_v(1000.0))
    est.reset()
    est.update(0, _v(0.0))                                           # q̇ unknown (placeholder 0)
    out = est.update(MS, _v(0.0), _v(7.0))                           # given q̇ after unknown
    assert out.velocity == _v(7.0) and not out.acceleration_estimated
    out = est.update(2 * MS, _v(0.0), _v(8.0))
    assert out.acceleration_estimated and out.acceleration == pytest.approx(_v(1000.0))


def test_max_dt_changes_at_run_time_and_refuses_bad_values():
    est = StreamEstimator(0.1)
    est.update(0, _v(0.0), _v(1.0))
    assert not est.update(200 * MS, _v(0.0), _v(1.0)).acceleration_estimated
    est.max_dt = 0.5
    assert est.max_dt == 0.5
    out = est.update(400 * MS, _v(0.0), _v(2.0))
    assert out.acceleration_estimated and out.acceleration == pytest.approx(_v(5.0))
    for bad in (0.0, -0.1, math.nan, math.inf, True, '0.1', None):
        with pytest.raises(ValueError, match='max_dt'):
            est.max_dt = bad
        assert est.max_dt == 0.5
    with pytest.raises(ValueError, match='max_dt'):
        StreamEstimator(0.0)
    assert check_max_dt(2) == 2.0 and isinstance(check_max_dt(2), float)


def test_reset_and_inputs_are_not_kept_by_reference():
    est = StreamEstimator(0.1)
    q, qd = [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]
    est.update(0, q, qd)
    q[0], qd[0] = 99.0, 99.0                      # the caller reuses its buffers
    out = est.update(MS, [0.0, 0.0, 0.0], [2.0, 2.0, 2.0])
    assert out.acceleration == pytest.approx((1000.0, 1000.0, 1000.0))
    est.reset()
    assert not est.update(2 * MS, _v(0.0), _v(3.0)).acceleration_estimated


def test_wrong_number_of_joints_is_an_error_and_leaves_the_stream():
    est = StreamEstimator(0.1)
    est.update(0, _v(0.0), _v(1.0))
    with pytest.raises(ValueError):
        est.update(MS, (0.0, 0.0), None)
    with pytest.raises(ValueError):
        est.update(MS, _v(0.0), (1.0, 2.0, 3.0, 4.0))
    out = est.update(MS, _v(0.0), _v(2.0))
    assert out.acceleration_estimated and out.acceleration == pytest.approx(_v(1000.0))


# --- continuous joints: position differences unwrapped across ±pi ------------------------

def wrapped(angle: float) -> float:
    """Return ``angle`` in (-pi, pi], as a JointState publisher of a continuous joint may."""
    return angle - 2 * math.pi * math.ceil((angle - math.pi) / (2 * math.pi))


def test_wrapped_angles_of_continuous_joints_difference_as_the_joint_turns():
    """A joint turning at 3 rad/s through ±pi: the unwrapped joint sees 3 rad/s throughout."""
    h_ns, w = MS, 3.0
    wrap_joint = StreamEstimator(0.1, size=2, wrap=(True, False))
    plain = StreamEstimator(0.1, size=2)
    crossed = False
    for k in range(2000):                                   # 2 s: 6 rad, across pi once
        angle = 2.0 + w * k * h_ns * 1e-9
        q = (wrapped(angle), wrapped(angle))
        estimate = wrap_joint.update(EPOCH + k * h_ns, q)
        naive = plain.update(EPOCH + k * h_ns, q)
        if k == 0:
            continue
        assert estimate.velocity[0] == pytest.approx(w, rel=1e-9)
        if k >= 2:
            assert estimate.acceleration[0] == pytest.approx(0.0, abs=1e-6)
        if abs(naive.velocity[1] - w) > 1.0:                # the unwrapped column jumps
            crossed = True
            assert naive.velocity[1] == pytest.approx(w - 2 * math.pi / (h_ns * 1e-9), rel=1e-6)
            assert estimate.velocity[1] == naive.velocity[1]    # wrap is per joint
    assert crossed


def test_reset_with_other_joints_takes_their_number_and_wraps():
    estimator = StreamEstimator(0.1, size=1, wrap=(True,))
    estimator.update(0, [3.1])
    estimator.reset(2, (False, True))
    assert estimator.update(MS, [0.0, 3.1]).velocity == (0.0, 0.0)        # a new stream
    estimate = estimator.update(2 * MS, [0.001, -3.1])
    assert estimate.velocity == pytest.approx((1.0, (2 * math.pi - 6.2) * 1e3), rel=1e-9)
    with pytest.raises(ValueError):
        estimator.update(3 * MS, [0.0])
    with pytest.raises(ValueError, match='wrap'):
        estimator.reset(2, (True,))
    estimator.reset()                                       # same joints, same wrap
    estimator.update(4 * MS, [0.0, 3.1])
    assert estimator.update(5 * MS, [0.0, -3.1]).velocity[1] == pytest.approx(
        (2 * math.pi - 6.2) * 1e3, rel=1e-9)
