# SPDX-License-Identifier: Apache-2.0
"""
Seeds, exact +-pi and paths in the RRP core; the batch answers as the scalar pose by pose.

docs/robots.md, section 1.4: each reported angle is the 2*pi-equivalent within its limits
closest to the seed's angle (0 without a seed; of two equally close, the larger), and a seed
orders the branches by |theta1 - s1| + |theta2 - s2| + |d3 - s3| (a tie keeps + first).
"""
import math

from kinodyn.core import rrp_batch
from kinodyn.core.rrp import (angle_within, forward_kinematics, IKStatus, RRPArm, seed_distance,
                              solve_ik)
from kinodyn.core.rrp_batch import iter_solve_ik_batch, solve_ik_batch
import numpy as np
import pytest

PI = math.pi
rng = np.random.default_rng(20270101)

ARMS = [
    RRPArm(1.0),
    RRPArm(0.8, theta1_limits=(-2.0, 2.5), theta2_limits=(-1.0, 4.0), d3_limits=(0.0, 2.5)),
    RRPArm(1.2, theta1_limits=(-2 * PI, 2 * PI), theta2_limits=(-3 * PI, PI),
           d3_limits=(-1.0, 3.0)),
]


def brute_force_within(angle, lower, upper, target):
    """Apply the rule as written: the closest equivalent within the limits, ties larger."""
    candidates = [angle + 2 * PI * k for k in range(-12, 13)
                  if lower - 1e-12 <= angle + 2 * PI * k <= upper + 1e-12]
    if not candidates:
        return None
    return min(candidates, key=lambda c: (abs(c - target), -c))


def scalar_answers(arm, poses, seeds=None, seed=None, follow_path=False):
    """solve_ik pose by pose, as arrays shaped like an IKBatch; seeds: one row per pose."""
    n = len(poses)
    status, count = np.empty(n, np.uint8), np.empty(n, np.intp)
    solutions, discriminant = np.full((n, 2, 3), np.nan), np.empty(n)
    singular = np.empty(n, bool)
    current = seed
    for i, pose in enumerate(np.asarray(poses).tolist()):
        result = solve_ik(arm, *pose, seed=tuple(seeds[i]) if seeds is not None else current)
        status[i], count[i] = result.status, len(result.solutions)
        discriminant[i], singular[i] = result.discriminant, result.singular
        for slot, branch in enumerate(result.solutions):
            solutions[i, slot] = branch
        if follow_path and result.solutions:
            current = result.solutions[0]
    return rrp_batch.IKBatch(status, count, solutions, discriminant, singular)


def assert_same_answers(expected, got, tol=1e-9):
    """Statuses, counts and singular identical; Delta to 1e-12 relative; values to ``tol``."""
    np.testing.assert_array_equal(got.status, expected.status)
    np.testing.assert_array_equal(got.count, expected.count)
    np.testing.assert_array_equal(got.singular, expected.singular)
    np.testing.assert_allclose(got.discriminant, expected.discriminant, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(np.isnan(got.solutions), np.isnan(expected.solutions))
    np.testing.assert_allclose(got.solutions, expected.solutions, rtol=0, atol=tol)


def random_poses(arm, n):
    """Half FK of random joints (reachable), half uniform in a box (every outcome)."""
    half = n // 2
    joints = rng.uniform([-PI, -PI, 0.0], [PI, PI, 2.0], (half, 3))
    reachable = np.array([forward_kinematics(arm, *q) for q in joints.tolist()])
    box = rng.uniform([-3, -3, -PI], [3, 3, PI], (n - half, 3))
    return np.concatenate([reachable, box])


# --- the rule for one angle -------------------------------------------------------------------

@pytest.mark.parametrize('limits', [(-PI, PI), (0.0, 2 * PI), (-4.0, -1.0), (-20.0, 20.0),
                                    (-2 * PI, 2 * PI), (3.0, 3.0)])
def test_angle_within_is_the_equivalent_closest_to_the_target(limits):
    lower, upper = limits
    for angle, target in rng.uniform(-12, 12, (3000, 2)).tolist():
        expected = brute_force_within(angle, lower, upper, target)
        got = angle_within(angle, lower, upper, target)
        if expected is None:
            assert got is None
        else:
            assert lower <= got <= upper and got == pytest.approx(expected, abs=1e-12)


def test_of_two_equally_close_equivalents_the_larger():
    assert angle_within(-PI, -PI, PI) == PI                  # target 0: pi and -pi
    assert angle_within(PI, -PI, PI) == PI
    assert angle_within(0.0, -10.0, 10.0, target=PI) == 2 * PI      # 0 and 2 pi
    assert angle_within(0.0, -10.0, 10.0, target=-PI) == 0.0        # -2 pi and 0
    assert angle_within(-PI, -PI, PI, target=-3.0) == -PI
    assert angle_within(PI, -PI, PI, target=-3.0) == -PI


# --- exactly +-pi --------------------------------------------------------------------------

PI_ARM = RRPArm(1.0, d3_limits=(-5.0, 5.0))
# theta1 = -pi/2 - pi/2 = -pi exactly in the + branch: the elbow-to-tool line along -x, phi = 0
THETA1_SEAM = (0.5, 0.0, 0.0)
# theta1 = 0 - pi exactly: the boundary (h = -a1, alpha = pi) at phi = pi/2
THETA1_SEAM_BOUNDARY = (-1.0, 0.0, PI / 2)
# theta2 = pi exactly: the boundary (h = +a1), alpha = 0
THETA2_SEAM = (0.5, -1.0, 0.0)


def both_paths(arm, pose, seed=None):
    """Return the scalar solutions, checked to equal the batch's valid rows for one pose."""
    scalar = solve_ik(arm, *pose, seed=seed).solutions
    batch = solve_ik_batch(arm, *([v] for v in pose), seed=seed)
    rows = batch.solutions[0, :batch.count[0]].tolist()
    assert len(rows) == len(scalar)
    for got, expected in zip(rows, scalar):
        assert got == pytest.approx(expected, abs=1e-12)
        # values at +-pi exactly (the seam) are the same double in both paths
        assert [v for v in got if abs(v) == PI] == [v for v in expected if abs(v) == PI]
    return scalar


def test_exactly_pi_is_reported_as_plus_pi_without_a_seed():
    for pose, joint in ((THETA1_SEAM, 0), (THETA1_SEAM_BOUNDARY, 0), (THETA2_SEAM, 1)):
        scalar = both_paths(PI_ARM, pose)
        assert scalar[0][joint] == PI, (pose, scalar)
        # the arm reaches the pose
        assert forward_kinematics(PI_ARM, *scalar[0])[:2] == pytest.approx(pose[:2], abs=1e-12)


@pytest.mark.parametrize('pose, joint', [(THETA1_SEAM, 0), (THETA1_SEAM_BOUNDARY, 0),
                                         (THETA2_SEAM, 1)])
def test_exactly_pi_with_a_seed_is_the_equivalent_closest_to_it(pose, joint):
    plus = solve_ik(PI_ARM, *pose).solutions[0]
    for seed_angle, expected in ((-3.0, -PI), (3.0, PI), (0.0, PI), (-PI, -PI), (10.0, PI)):
        seed = list(plus)
        seed[joint] = seed_angle
        scalar = both_paths(PI_ARM, pose, tuple(seed))
        assert scalar[0][joint] == expected, (seed, scalar)


def test_limits_without_plus_pi_report_minus_pi():
    arm = RRPArm(1.0, theta1_limits=(-PI, 0.0), d3_limits=(-5.0, 5.0))
    assert both_paths(arm, THETA1_SEAM)[0][0] == -PI


# --- seeded branches -----------------------------------------------------------------------

@pytest.mark.parametrize('arm', ARMS)
def test_seeded_answers_follow_the_rule(arm):
    """Against the rule written out: the equivalents, then the order by seed distance."""
    checked = RRPArm.checked_limits.func(arm)
    for pose, seed in zip(random_poses(arm, 3000).tolist(),
                          rng.uniform([-7, -7, -1], [7, 7, 3], (3000, 3)).tolist()):
        unseeded = solve_ik(arm, *pose)
        seeded = solve_ik(arm, *pose, seed=seed)
        assert seeded.status == unseeded.status
        assert len(seeded.solutions) == len(unseeded.solutions)
        expected = [(brute_force_within(t1, *checked[0], seed[0]),
                     brute_force_within(t2, *checked[1], seed[1]), d3)
                    for t1, t2, d3 in unseeded.solutions]
        if len(expected) == 2 and (seed_distance(expected[1], seed)
                                   < seed_distance(expected[0], seed) - 1e-12):
            expected.reverse()
        for got, want in zip(seeded.solutions, expected):
            assert got == pytest.approx(want, abs=1e-9), (pose, seed, seeded, expected)


def test_a_seed_picks_the_branch_closest_to_it():
    arm = RRPArm(1.0)
    plus, minus = solve_ik(arm, 1.1, 0.6, 0.0).solutions
    assert plus[2] == pytest.approx(1.9) and minus[2] == pytest.approx(0.3)
    assert solve_ik(arm, 1.1, 0.6, 0.0, seed=minus).solutions == (minus, plus)
    assert solve_ik(arm, 1.1, 0.6, 0.0, seed=plus).solutions == (plus, minus)
    assert solve_ik(arm, 1.1, 0.6, 0.0, seed=(0.0, 0.0, 0.0)).solutions[0] == minus


def test_a_tie_keeps_the_plus_branch_first():
    arm = RRPArm(1.0)
    plus, minus = solve_ik(arm, 1.1, 0.6, 0.0).solutions
    middle = tuple((a + b) / 2 for a, b in zip(plus, minus))
    assert seed_distance(plus, middle) == seed_distance(minus, middle)
    assert solve_ik(arm, 1.1, 0.6, 0.0, seed=middle).solutions == (plus, minus)
    batch = solve_ik_batch(arm, [1.1], [0.6], [0.0], seed=middle)
    assert batch.solutions[0, 0, 2] == pytest.approx(1.9)


@pytest.mark.parametrize('seed', [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0),
                                  (0.0, 0.0, 0.0, 0.0), 'abc'])
def test_an_invalid_seed_is_invalid_input_with_the_reason(seed):
    result = solve_ik(RRPArm(1.0), 1.1, 0.6, 0.0, seed=seed)
    assert result.status == IKStatus.INVALID_INPUT and result.solutions == ()
    assert math.isnan(result.discriminant)
    assert result.message.startswith('seed must be 3 finite joint values')


def test_the_batch_refuses_an_invalid_seed():
    arm = RRPArm(1.0)
    with pytest.raises(ValueError, match='finite'):
        solve_ik_batch(arm, [1.0], [0.0], [0.0], seed=(0.0, math.nan, 0.0))
    with pytest.raises(ValueError, match='shape'):
        solve_ik_batch(arm, [1.0], [0.0], [0.0], seed=(0.0, 0.0))
    with pytest.raises(ValueError, match='one seed'):
        solve_ik_batch(arm, [1.0, 2.0], [0.0, 0.0], [0.0, 0.0], seed=np.zeros((2, 3)),
                       follow_path=True)
    with pytest.raises(ValueError, match='one value per pose'):
        solve_ik_batch(arm, [1.0, 2.0], [0.0], [0.0])


# --- the batch answers as the scalar, pose by pose --------------------------------------------

@pytest.mark.parametrize('arm', ARMS)
def test_batch_equals_scalar_on_random_poses_with_and_without_seeds(arm):
    n = 10**5
    poses = random_poses(arm, n)
    poses[:20] = [math.nan, 0.0, 0.0]
    seeds = rng.uniform([-7, -7, -1], [7, 7, 3], (n, 3))
    one_seed = (2.0, -1.0, 0.5)
    assert_same_answers(scalar_answers(arm, poses), solve_ik_batch(arm, *poses.T))
    assert_same_answers(scalar_answers(arm, poses, seed=one_seed),
                        solve_ik_batch(arm, *poses.T, seed=one_seed))
    assert_same_answers(scalar_answers(arm, poses, seeds=seeds),
                        solve_ik_batch(arm, *poses.T, seed=seeds))


@pytest.mark.parametrize('arm', ARMS)
def test_batch_equals_scalar_at_the_edges(arm):
    """Boundary poses, d3 on its limits, phi beyond pi, non-finite and huge inputs, +-pi."""
    edges = []
    for t in (0.5, -0.5, 3.0):
        for side in (1.0, -1.0):
            for phi in np.linspace(-PI, PI, 9).tolist():
                edges.append((side * arm.a1 * math.sin(phi) + t * math.cos(phi),
                              -side * arm.a1 * math.cos(phi) + t * math.sin(phi), phi))
    lower, upper = arm.d3_limits
    for k, (theta1, theta2) in enumerate(rng.uniform(-PI, PI, (200, 2)).tolist()):
        edges.append(forward_kinematics(arm, theta1, theta2, (lower, upper)[k % 2]))
    for value in (math.inf, -math.inf, math.nan, 1e300, -1.7e308, 5e-324):
        edges += [(value, 0.5, 0.1), (0.5, value, 0.1), (0.5, 0.5, value)]
    edges += [(x, y, phi + 2 * PI * k) for (x, y, phi), k in
              zip(random_poses(arm, 200).tolist(), rng.integers(-3, 4, 200).tolist())]
    edges += [THETA1_SEAM, THETA1_SEAM_BOUNDARY, THETA2_SEAM]
    poses = np.array(edges)
    for seed in (None, (PI, -PI, 0.0), (-PI, PI, 1.0), (0.0, 0.0, 0.0)):
        assert_same_answers(scalar_answers(arm, poses, seed=seed),
                            solve_ik_batch(arm, *poses.T, seed=seed))
        assert_same_answers(scalar_answers(arm, poses, seed=seed, follow_path=True),
                            solve_ik_batch(arm, *poses.T, seed=seed, follow_path=True))


# --- paths --------------------------------------------------------------------------------

def smooth_path(arm, n):
    """Return poses along a circle with a turning phi, through unreachable stretches."""
    s = np.linspace(0.0, 4 * PI, n)
    return np.column_stack([1.4 * np.cos(s), 1.4 * np.sin(0.5 * s), np.remainder(1.5 * s, 2 * PI)
                            - PI])


@pytest.mark.parametrize('arm', ARMS)
@pytest.mark.parametrize('seed', [None, (0.5, -0.5, 1.0)])
def test_follow_path_equals_the_scalar_chain(arm, seed):
    for poses in (smooth_path(arm, 20000), random_poses(arm, 20000)):
        expected = scalar_answers(arm, poses, seed=seed, follow_path=True)
        assert_same_answers(expected, solve_ik_batch(arm, *poses.T, seed=seed, follow_path=True))


def test_follow_path_seeds_each_pose_by_the_last_solved_one():
    arm = RRPArm(1.0)
    plus, minus = solve_ik(arm, 1.1, 0.6, 0.0).solutions
    # the - branch first at pose 0 (seeded near it), then kept through an unreachable pose
    poses = np.array([(1.1, 0.6, 0.0), (0.0, 3.0, 0.0), (1.1, 0.6, 0.0)])
    batch = solve_ik_batch(arm, *poses.T, seed=minus, follow_path=True)
    assert batch.status.tolist() == [0, 1, 0]
    assert batch.solutions[0, 0].tolist() == list(minus)
    assert batch.solutions[2, 0].tolist() == list(minus)
    # without follow_path the seed (plus) decides every pose
    batch = solve_ik_batch(arm, *poses.T, seed=plus)
    assert batch.solutions[2, 0].tolist() == list(plus)


def test_follow_path_after_the_vectorised_passes_is_solved_pose_by_pose(monkeypatch):
    arm = ARMS[2]
    poses = random_poses(arm, 5000)
    expected = scalar_answers(arm, poses, seed=(1.0, 1.0, 1.0), follow_path=True)
    monkeypatch.setattr(rrp_batch, '_PATH_PASSES', 1)
    assert_same_answers(expected, solve_ik_batch(arm, *poses.T, seed=(1.0, 1.0, 1.0),
                                                 follow_path=True))


@pytest.mark.parametrize('follow_path', [False, True])
def test_chunks_answer_as_one_call(follow_path):
    arm = ARMS[1]
    poses = smooth_path(arm, 10000)
    poses[5000:5500] = (0.0, 5.0, 0.0)                 # unreachable: the path seed carries over
    seed = (0.3, 0.2, 0.1)
    whole = solve_ik_batch(arm, *poses.T, seed=seed, follow_path=follow_path)
    parts = list(iter_solve_ik_batch(arm, *poses.T, seed=seed, follow_path=follow_path,
                                     chunk=999))
    assert [start for start, _ in parts] == list(range(0, 10000, 999))
    joined = rrp_batch.IKBatch(*(np.concatenate([getattr(part, name) for _, part in parts])
                                 for name in rrp_batch.IKBatch._fields))
    assert_same_answers(whole, joined, tol=1e-12)


def test_no_poses_no_chunks():
    assert list(iter_solve_ik_batch(RRPArm(1.0), [], [], [], follow_path=True)) == []
    assert solve_ik_batch(RRPArm(1.0), [], [], [], seed=(0, 0, 0)).count.shape == (0,)
