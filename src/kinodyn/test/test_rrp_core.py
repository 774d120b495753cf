# SPDX-License-Identifier: Apache-2.0
"""
The RRP math core against the spec (docs/robots.md, section 1).

Also round trips and a numerical scan that knows nothing of the closed form.
"""
import math

from kinodyn.core.rrp import (angle_within, forward_kinematics, IKStatus, RRPArm, solve_ik,
                              wrap_to_pi)
from kinodyn.core.rrp_batch import solve_ik_batch
import numpy as np
import pytest

PI = math.pi
rng = np.random.default_rng(20261213)


def same_angle(a, b, tol=1e-9):
    return abs(math.remainder(a - b, 2 * PI)) <= tol


def spec_fk(a1, theta1, theta2, d3):
    """Forward kinematics written straight from the spec, independent of the module."""
    phi = theta1 + theta2 - PI / 2
    return (a1 * math.cos(theta1) + d3 * math.cos(phi),
            a1 * math.sin(theta1) + d3 * math.sin(phi), phi)


def spec_discriminant(a1, px, py, phi):
    """Delta = b^2 - 4ac of the spec's quadratic d3^2 - 2(P.u) d3 + (|P|^2 - a1^2) = 0."""
    a, b, c = 1.0, -2.0 * (px * math.cos(phi) + py * math.sin(phi)), px * px + py * py - a1 * a1
    return b * b - 4 * a * c


# --- forward kinematics ------------------------------------------------------------------------

def test_fk_matches_spec_and_wraps_phi():
    arm = RRPArm(0.7)
    for theta1, theta2, d3 in rng.uniform([-10, -10, -3], [10, 10, 3], (2000, 3)):
        px, py, phi = forward_kinematics(arm, theta1, theta2, d3)
        sx, sy, sphi = spec_fk(0.7, theta1, theta2, d3)
        assert (px, py) == pytest.approx((sx, sy), abs=1e-12)
        assert -PI < phi <= PI and same_angle(phi, sphi, 1e-12)


def test_wrap_to_pi_half_open_interval():
    assert wrap_to_pi(PI) == PI
    assert wrap_to_pi(-PI) == PI
    assert wrap_to_pi(3 * PI) == pytest.approx(PI)
    assert wrap_to_pi(0.25) == 0.25


# --- round trips --------------------------------------------------------------------------------

def test_ik_of_fk_recovers_the_configuration():
    """FK then IK: the original joints are among the branches, and every branch maps back."""
    arm = RRPArm(1.3, d3_limits=(0.0, 3.0))
    n_checked = 0
    for theta1, theta2, d3 in rng.uniform([-PI, -PI, 0.0], [PI, PI, 3.0], (5000, 3)):
        pose = forward_kinematics(arm, theta1, theta2, d3)
        result = solve_ik(arm, *pose)
        assert result.status == IKStatus.SOLVED, result.message
        assert any(same_angle(b[0], theta1) and same_angle(b[1], theta2) and
                   abs(b[2] - d3) < 1e-9 for b in result.solutions), (theta1, theta2, d3, result)
        for branch in result.solutions:
            back = forward_kinematics(arm, *branch)
            assert back[:2] == pytest.approx(pose[:2], abs=1e-9)
            assert same_angle(back[2], pose[2])
        n_checked += 1
    assert n_checked == 5000


def test_fk_of_ik_reproduces_the_pose():
    """IK then FK, over random poses: every returned branch reaches the pose within limits."""
    arm = RRPArm(1.0, theta1_limits=(-2.0, 2.5), theta2_limits=(-1.0, 4.0), d3_limits=(0.0, 2.5))
    statuses = set()
    for px, py, phi in rng.uniform([-3, -3, -PI], [3, 3, PI], (5000, 3)):
        result = solve_ik(arm, px, py, phi)
        statuses.add(result.status)
        assert len(result.solutions) <= 2
        for theta1, theta2, d3 in result.solutions:
            assert -2.0 <= theta1 <= 2.5 and -1.0 <= theta2 <= 4.0 and 0.0 <= d3 <= 2.5
            bx, by, bphi = forward_kinematics(arm, theta1, theta2, d3)
            assert (bx, by) == pytest.approx((px, py), abs=1e-9)
            assert same_angle(bphi, phi)
    # the sample exercised every outcome except invalid input
    assert statuses == {IKStatus.SOLVED, IKStatus.UNREACHABLE, IKStatus.OUT_OF_LIMITS}


# --- the three discriminant cases --------------------------------------------------------------

def test_discriminant_is_the_spec_delta_and_decides_the_branch_count():
    arm = RRPArm(1.0, d3_limits=(-10.0, 10.0))
    counts = {0: 0, 2: 0}
    for px, py, phi in rng.uniform([-3, -3, -PI], [3, 3, PI], (3000, 3)):
        delta = spec_discriminant(1.0, px, py, phi)
        result = solve_ik(arm, px, py, phi)
        assert result.discriminant == pytest.approx(delta, abs=1e-9)
        expected = 0 if delta < 0 else 2
        assert len(result.solutions) == expected
        assert result.status == (IKStatus.UNREACHABLE if delta < 0 else IKStatus.SOLVED)
        counts[expected] += 1
    assert counts[0] > 100 and counts[2] > 100


def test_two_branches_plus_root_first():
    arm = RRPArm(1.0, d3_limits=(-10.0, 10.0))
    px, py, phi = 1.0, 0.5, 0.3
    result = solve_ik(arm, px, py, phi)
    proj = px * math.cos(phi) + py * math.sin(phi)
    root = math.sqrt(spec_discriminant(1.0, px, py, phi)) / 2
    assert [b[2] for b in result.solutions] == pytest.approx([proj + root, proj - root])
    assert not result.singular


@pytest.mark.parametrize('a1', [0.4, 1.0, 2.5])
def test_branch_angles_are_the_spec_atan2_formulas(a1):
    """
    Check the branch angles against the spec's atan2 formulas.

    theta1 = atan2((Py - d3 sin phi)/a1, (Px - d3 cos phi)/a1) and theta2 = pi/2 - (theta1
    - phi), for each root d3 of the spec's quadratic (solve_ik gets both from one atan2).
    """
    arm = RRPArm(a1, d3_limits=(-20.0, 20.0))
    checked = 0
    for px, py, phi in rng.uniform([-4, -4, -PI], [4, 4, PI], (3000, 3)):
        delta = spec_discriminant(a1, px, py, phi)
        result = solve_ik(arm, px, py, phi)
        if delta <= 1e-6:
            continue
        b = -2.0 * (px * math.cos(phi) + py * math.sin(phi))
        for branch, d3 in zip(result.solutions, ((-b + math.sqrt(delta)) / 2,
                                                 (-b - math.sqrt(delta)) / 2)):
            theta1 = math.atan2((py - d3 * math.sin(phi)) / a1, (px - d3 * math.cos(phi)) / a1)
            theta2 = PI / 2 - (theta1 - phi)
            assert branch[2] == pytest.approx(d3, abs=1e-9)
            assert same_angle(branch[0], theta1, 1e-9) and same_angle(branch[1], theta2, 1e-9)
            assert -PI <= branch[0] <= PI and -PI <= branch[1] <= PI
        assert len(result.solutions) == 2
        checked += 1
    assert checked > 200


@pytest.mark.parametrize('a1', [0.5, 1.0, 2.0])
@pytest.mark.parametrize('phi', [0.0, 0.4, -2.0, PI])
def test_pose_exactly_on_the_boundary_has_one_branch(a1, phi):
    """Check h = a1 exactly: the tool-axis line is tangent to the circle of radius a1."""
    t = 0.8                                      # any position along the tangent line
    # P = a1 * n + t * u with n = (sin phi, -cos phi): then h = P.n = a1 and D = 0.
    px = a1 * math.sin(phi) + t * math.cos(phi)
    py = -a1 * math.cos(phi) + t * math.sin(phi)
    arm = RRPArm(a1, d3_limits=(-5.0, 5.0))
    result = solve_ik(arm, px, py, phi)
    assert result.status == IKStatus.SOLVED and result.singular
    assert result.discriminant == pytest.approx(0.0, abs=1e-12)
    (branch,) = result.solutions
    assert branch[2] == pytest.approx(t, abs=1e-9)
    assert same_angle(branch[1], PI)             # theta2 = pi: link 1 perpendicular to the tool
    assert forward_kinematics(arm, *branch)[:2] == pytest.approx((px, py), abs=1e-9)


def test_boundary_poses_from_fk_are_singular():
    """theta2 = 0 or pi puts the tool axis tangent to the link-1 circle (boundary)."""
    arm = RRPArm(1.0, d3_limits=(0.0, 3.0))
    for theta1, d3 in rng.uniform([-PI, 0.1], [PI, 2.9], (500, 2)):
        for theta2 in (0.0, PI):
            result = solve_ik(arm, *forward_kinematics(arm, theta1, theta2, d3))
            assert result.status == IKStatus.SOLVED and result.singular
            assert len(result.solutions) == 1
            assert abs(result.solutions[0][2] - d3) < 1e-7


def test_singularity_tolerance_decides_the_boundary():
    arm = RRPArm(1.0, d3_limits=(-5.0, 5.0), singularity_tolerance=1e-6)
    phi = 0.0
    # phi = 0: h = -Py, D = 1 - Py^2
    assert solve_ik(arm, 0.3, -(1 - 4e-7), phi).singular             # D ~ 8e-7 <= 1e-6
    assert not solve_ik(arm, 0.3, -(1 - 1e-5), phi).singular         # D ~ 2e-5 > 1e-6
    assert solve_ik(arm, 0.3, -(1 + 4e-7), phi).status == IKStatus.SOLVED       # D ~ -8e-7
    assert solve_ik(arm, 0.3, -(1 + 1e-5), phi).status == IKStatus.UNREACHABLE  # D ~ -2e-5


def test_unreachable_says_why():
    result = solve_ik(RRPArm(1.0), 0.0, 3.0, 0.0)                   # h = -3, |h| > a1
    assert result.status == IKStatus.UNREACHABLE and result.solutions == ()
    assert result.discriminant == pytest.approx(4 * (1 - 9))
    assert 'unreachable' in result.message and '3 m' in result.message


# --- joint limits --------------------------------------------------------------------------------

def test_branch_below_d3_limit_is_dropped_and_named():
    arm = RRPArm(1.0, d3_limits=(0.0, 2.0), joint_names=('shoulder', 'elbow', 'slide'))
    # phi = 0, P = (0.2, 0.5): d3 = 0.2 +- sqrt(0.75) -> 1.066 (valid) and -0.666 (d3 < 0)
    result = solve_ik(arm, 0.2, 0.5, 0.0)
    assert result.status == IKStatus.SOLVED
    assert [b[2] for b in result.solutions] == pytest.approx([0.2 + math.sqrt(0.75)])
    assert 'slide = -0.666025 m is below the lower limit 0 m' in result.message


def test_messages_say_how_many_branches_and_why():
    arm = RRPArm(1.0, d3_limits=(0.0, 2.0))
    assert solve_ik(arm, 1.1, 0.6, 0.0).message == '2 branches'
    assert (solve_ik(arm, 0.2, 0.5, 0.0).message
            == '1 branch; dropped - branch: d3 = -0.666025 m is below the lower limit 0 m')
    assert (solve_ik(arm, 0.5, -1.0, 0.0).message
            == '1 branch (workspace boundary: the branches coincide)')
    assert (solve_ik(arm, -0.5, -1.0, 0.0).message
            == 'out of limits: boundary branch: d3 = -0.5 m is below the lower limit 0 m')


def test_all_branches_out_of_limits_names_each_violation():
    arm = RRPArm(1.0, d3_limits=(0.0, 2.0))
    result = solve_ik(arm, -2.0, 0.0, 0.0)                           # d3 = -1 and -3
    assert result.status == IKStatus.OUT_OF_LIMITS and result.solutions == ()
    assert result.message == ('out of limits: + branch: d3 = -1 m is below the lower limit 0 m; '
                              '- branch: d3 = -3 m is below the lower limit 0 m')
    far = solve_ik(arm, 5.0, 0.0, 0.0)                               # d3 = 6 and 4
    assert far.status == IKStatus.OUT_OF_LIMITS
    assert far.message.count('above the upper limit 2 m') == 2


def test_revolute_limit_violation_names_the_joint():
    arm = RRPArm(1.0, theta1_limits=(0.0, 0.5), d3_limits=(-5.0, 5.0))
    result = solve_ik(arm, -0.5, -0.5, 0.0)      # both theta1 solutions are negative angles
    assert result.status == IKStatus.OUT_OF_LIMITS
    assert 'theta1' in result.message and '[0, 0.5]' in result.message
    for theta1, *_ in (b for b in solve_ik(RRPArm(1.0, d3_limits=(-5, 5)), -0.5, -0.5, 0.0)
                       .solutions):
        assert angle_within(theta1, 0.0, 0.5) is None


@pytest.mark.parametrize('limits', [(-PI, PI), (0.0, 2 * PI), (-4.0, -1.0), (2.0, 9.0),
                                    (-0.1, 0.1), (-20.0, 20.0), (3.0, 3.0)])
def test_angle_within_is_the_equivalent_closest_to_zero(limits):
    lower, upper = limits
    for angle in np.concatenate([rng.uniform(-12, 12, 3000), [PI, -PI, 0.0, 3.0]]):
        candidates = [angle + 2 * PI * k for k in range(-6, 7)
                      if lower - 1e-12 <= angle + 2 * PI * k <= upper + 1e-12]
        got = angle_within(angle, lower, upper)
        if not candidates:
            assert got is None
        else:
            best = min(candidates, key=abs)
            assert lower <= got <= upper and abs(got) == pytest.approx(abs(best), abs=1e-12)
            assert any(got == pytest.approx(c, abs=1e-12) for c in candidates)


def test_atan2_values_are_kept_with_pi_limits():
    """Within (-pi, pi] an angle is kept; -pi becomes +pi (of two equally close, the larger)."""
    for angle in np.concatenate([rng.uniform(-PI, PI, 1000), [PI]]):
        assert angle_within(angle, -PI, PI) == angle
    assert angle_within(-PI, -PI, PI) == PI
    assert angle_within(-PI, -PI, 0.0) == -PI            # +pi is not within the limits


# --- bad input and bad parameters -----------------------------------------------------------

@pytest.mark.parametrize('pose', [(math.nan, 0, 0), (0, math.inf, 0), (0, 0, -math.inf),
                                  (math.nan, math.nan, math.nan), (math.inf, 0, 0),
                                  (math.inf, math.inf, 1.0), (-math.inf, 0.5, PI),
                                  (0.5, 0.5, math.nan), (1e300, math.nan, 0.0)])
def test_non_finite_pose_is_invalid_input(pose):
    result = solve_ik(RRPArm(1.0), *pose)
    assert result.status == IKStatus.INVALID_INPUT
    assert math.isnan(result.discriminant) and result.solutions == ()
    assert 'finite' in result.message


def test_invalid_input_message_shows_the_pose_as_given():
    assert solve_ik(RRPArm(1.0), math.nan, 0.0, 10.0).message == (
        'pose must be finite, got x=nan, y=0.0, theta=10.0')


def test_extreme_finite_poses_never_raise():
    arm = RRPArm(1.0, theta1_limits=(0.0, 7.0))
    values = [0.0, 5e-324, -5e-324, 1e-300, 1e300, -1e300, 1.7e308, -1.7e308, 1.0, PI]
    for px in values:
        for py in values:
            for phi in values:
                result = solve_ik(arm, px, py, phi)
                assert result.status in (IKStatus.SOLVED, IKStatus.UNREACHABLE,
                                         IKStatus.OUT_OF_LIMITS)


@pytest.mark.parametrize('kwargs, reason', [
    ({'a1': 0.0}, 'a1'), ({'a1': -1.0}, 'a1'), ({'a1': math.nan}, 'a1'),
    ({'a1': 1.0, 'd3_limits': (2.0, 1.0)}, 'd3_limits'),
    ({'a1': 1.0, 'theta1_limits': (-math.inf, 0.0)}, 'theta1_limits'),
    ({'a1': 1.0, 'theta2_limits': (0.0,)}, 'theta2_limits'),
    ({'a1': 1.0, 'singularity_tolerance': -1e-9}, 'singularity_tolerance'),
    ({'a1': 1.0, 'singularity_tolerance': 1.0}, 'singularity_tolerance'),
    ({'a1': 1.0, 'joint_names': ('a', 'b')}, 'joint_names'),
    ({'a1': 1.0, 'joint_names': ('a', 'a', 'b')}, 'joint_names'),
])
def test_invalid_arm_is_refused_with_a_reason(kwargs, reason):
    with pytest.raises(ValueError, match=reason):
        RRPArm(**kwargs)


# --- an independent check that no branch is missed -------------------------------------------

def test_dense_scan_finds_as_many_roots_as_the_closed_form():
    """
    Sample f(d3) = |P - d3 u|^2 - a1^2 on a fine grid and count its sign changes.

    Every root satisfies |d3| <= |P| + a1, so the scan covers all of them. Poses whose two
    roots are closer than a few grid steps cannot be resolved by a scan and are skipped.
    """
    a1 = 1.0
    wide = RRPArm(a1, theta1_limits=(-PI, PI), theta2_limits=(-PI, PI), d3_limits=(-50, 50))
    checked = {0: 0, 2: 0}
    for px, py, phi in rng.uniform([-4, -4, -PI], [4, 4, PI], (600, 3)):
        reach = math.hypot(px, py) + a1
        grid = np.linspace(-reach - 1, reach + 1, 20001)
        step = grid[1] - grid[0]
        f = (px - grid * math.cos(phi)) ** 2 + (py - grid * math.sin(phi)) ** 2 - a1 ** 2
        result = solve_ik(wide, px, py, phi)
        roots = [b[2] for b in result.solutions]
        if len(roots) == 2 and abs(roots[0] - roots[1]) < 4 * step:
            continue
        if len(roots) == 0 and f.min() < 1e-3:
            continue                                       # near-tangent miss: unresolvable
        changes = np.nonzero(np.signbit(f[:-1]) != np.signbit(f[1:]))[0]
        assert len(changes) == len(roots), (px, py, phi, result)
        for i, root in zip(changes, sorted(roots)):
            assert grid[i] - step <= root <= grid[i + 1] + step
        checked[len(roots)] += 1
    assert checked[0] > 100 and checked[2] > 100


# --- the vectorised solver ----------------------------------------------------------------

@pytest.mark.parametrize('arm', [
    RRPArm(1.0),
    RRPArm(0.8, theta1_limits=(-2.0, 2.5), theta2_limits=(-1.0, 4.0), d3_limits=(0.0, 2.5)),
    RRPArm(1.5, theta1_limits=(0.0, 2 * PI), theta2_limits=(-7.0, -3.0), d3_limits=(-1.0, 1.0)),
])
def test_batch_equals_scalar_pose_by_pose(arm):
    n = 20000
    poses = rng.uniform([-3, -3, -PI], [3, 3, PI], (n, 3))
    poses[:50] = [math.nan, 1.0, 0.0]
    # exact boundary poses P = +-a1 n + t u (h = +-a1), with d3 = t inside and outside limits
    for rows, side, t in ((slice(50, 300), 1.0, 0.5), (slice(300, 400), 1.0, -0.5),
                          (slice(400, 500), -1.0, 0.5), (slice(500, 600), -1.0, 3.0)):
        phi = poses[rows, 2]
        poses[rows, 0] = side * arm.a1 * np.sin(phi) + t * np.cos(phi)
        poses[rows, 1] = -side * arm.a1 * np.cos(phi) + t * np.sin(phi)
    batch = solve_ik_batch(arm, poses[:, 0], poses[:, 1], poses[:, 2])
    assert_batch_matches_scalar(arm, poses, batch)
    assert batch.singular[50:600].all()
    # the sample exercised solved, unreachable and invalid poses
    assert {0, 1, 3} <= set(np.unique(batch.status).tolist())


def assert_batch_matches_scalar(arm, poses, batch, tol=1e-10):
    """Each pose's batch answer is solve_ik's: status, count, singular, Delta, branches."""
    for i, pose in enumerate(poses.tolist()):
        scalar = solve_ik(arm, *pose)
        assert batch.status[i] == scalar.status, (i, pose, scalar)
        assert batch.count[i] == len(scalar.solutions)
        assert bool(batch.singular[i]) == scalar.singular
        if scalar.status == IKStatus.INVALID_INPUT:
            assert math.isnan(batch.discriminant[i])
            assert np.isnan(batch.solutions[i]).all()
            continue
        assert batch.discriminant[i] == pytest.approx(scalar.discriminant, rel=1e-12, abs=1e-12)
        got = batch.solutions[i, :len(scalar.solutions)]
        expected = np.array(scalar.solutions).reshape(-1, 3)
        # the same equivalents too (pi, not -pi, for theta2 on the boundary)
        assert np.allclose(got, expected, rtol=0, atol=tol), (i, pose, got, expected)
        assert np.isnan(batch.solutions[i, len(scalar.solutions):]).all()


@pytest.mark.parametrize('arm', [
    RRPArm(1.0),
    RRPArm(0.8, theta1_limits=(-2.0, 2.5), theta2_limits=(-1.0, 4.0), d3_limits=(0.0, 2.5)),
])
def test_batch_equals_scalar_beyond_pi_and_at_extremes(arm):
    """
    Check the batch still answers as solve_ik does beyond pi and at extreme inputs.

    phi outside [-pi, pi] (the angles need more than one wrap), inf and NaN in any input,
    huge finite values (overflowing arithmetic): the batch still answers as solve_ik does.
    """
    n = 4000
    poses = rng.uniform([-3, -3, -20], [3, 3, 20], (n, 3))
    special = [math.inf, -math.inf, math.nan, 1e300, -1.7e308, 5e-324]
    for k, value in enumerate(special):
        for column in range(3):
            poses[10 * (3 * k + column):10 * (3 * k + column) + 10, column] = value
    # the - branch of a reachable pose in the default limits, with phi moved by 2 pi k
    base = rng.uniform([-PI, -PI, 0.0], [PI, PI, 2.0], (500, 3))
    for i, (theta1, theta2, d3) in enumerate(base):
        px, py, phi = forward_kinematics(arm, theta1, theta2, d3)
        poses[1000 + i] = px, py, phi + 2 * PI * rng.integers(-3, 4)
    batch = solve_ik_batch(arm, poses[:, 0], poses[:, 1], poses[:, 2])
    assert_batch_matches_scalar(arm, poses, batch)
    assert {0, 1, 2, 3} <= set(np.unique(batch.status).tolist())


@pytest.mark.parametrize('arm', [RRPArm(1.0), RRPArm(0.7, d3_limits=(-0.5, 1.5))])
def test_batch_decides_exactly_as_scalar_on_the_d3_limits(arm):
    """
    Check the batch keeps or drops the same branches as the scalar at the d3 limits.

    Joint states with d3 exactly at a limit (a retracted arm, say): the batch computes d3 with
    the scalar's operations and math's cos/sin, so both keep or drop the same branches.
    """
    lower, upper = arm.d3_limits
    poses = np.array([forward_kinematics(arm, theta1, theta2, (lower, upper)[k % 2])
                      for k, (theta1, theta2) in enumerate(rng.uniform(-PI, PI, (3000, 2)))])
    batch = solve_ik_batch(arm, *poses.T)
    assert_batch_matches_scalar(arm, poses, batch)


def test_batch_out_is_reused_and_may_have_any_layout():
    arm = RRPArm(1.0)
    poses = rng.uniform([-3, -3, -PI], [3, 3, PI], (3000, 3))
    first = solve_ik_batch(arm, *poses.T)
    fresh = {name: value.copy() for name, value in first._asdict().items()}
    again = solve_ik_batch(arm, *poses.T, out=first)
    assert again is first
    c_order = first._replace(solutions=np.full((3000, 2, 3), 7.0))   # a caller's own array
    solve_ik_batch(arm, *poses.T, out=c_order)
    for answer in (again, c_order):
        for name, value in fresh.items():
            np.testing.assert_array_equal(getattr(answer, name), value)
    with pytest.raises(ValueError, match='3000 poses'):
        solve_ik_batch(arm, *poses[:10].T, out=first)
