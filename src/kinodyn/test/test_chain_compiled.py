# SPDX-License-Identifier: Apache-2.0
"""
kinodyn.core._chain (urdf_ik's compiled FK check, Jacobian, log6 and refinement) against Pinocchio.

The chains are ChainIK's of the test arms (test_chain_ik's fixtures: a UR5, a KUKA KR 6, a Panda
with joint 7 free, and the UR5 with a continuous wrist); the oracle is Pinocchio's model of the
whole URDF (test_chain_ik.Oracle) and pin.log6. The answer's 2π rule is held to
kinodyn.core.rrp.angle_within; any value given to the module is answered, never a crash.
"""
import math
import re

from hypothesis import assume, example, given, HealthCheck, settings, strategies as st
from kinodyn.core import chain_ik
from kinodyn.core.chain_ik import ChainIK
from kinodyn.core.rrp import ANGLE_TOLERANCE, angle_within, IKStatus
import numpy as np
import pinocchio as pin
import pytest
from test_chain_ik import ARMS, conditioning, Oracle, TWO_PI, UR5

CONTINUOUS_UR5 = UR5.replace('<joint name="wrist_3_joint" type="revolute">',
                             '<joint name="wrist_3_joint" type="continuous">')
CHAINS = dict(ARMS, ur5_continuous=(CONTINUOUS_UR5, 'tool0', (), 'base_link'))
SETTINGS = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
ANGLES = st.floats(-2.0 * TWO_PI, 2.0 * TWO_PI, allow_nan=False)


@pytest.fixture(scope='module', params=sorted(CHAINS))
def chain(request):
    text, tip, free, base = CHAINS[request.param]
    ik = ChainIK(text, tip, base or '', free)
    return ik, Oracle(text, ik.joint_names, tip, base)


def configurations(n):
    return st.lists(ANGLES, min_size=n, max_size=n).map(np.array)


def homogeneous(placement: pin.SE3) -> np.ndarray:
    return np.ascontiguousarray(placement.homogeneous)


@SETTINGS
@given(data=st.data())
def test_the_tip_is_pinocchios_forward_kinematics(chain, data):
    ik, oracle = chain
    q = data.draw(configurations(ik.n))
    tip = np.array(ik._chain.tip(q))
    # the root frame's tip, and through base_link the full model's
    assert tip == pytest.approx(ik._tip_placement(q).homogeneous, abs=1e-12)
    in_base = ik._base.inverse().homogeneous @ tip
    assert in_base == pytest.approx(oracle.fk(q).homogeneous, abs=1e-12)


@SETTINGS
@given(data=st.data())
def test_the_jacobian_is_pinocchios_local_one(chain, data):
    ik, oracle = chain
    q = data.draw(configurations(ik.n))
    solved = [oracle.joints[k] for k in range(ik.n) if ik.joint_names[k] not in ik.free_joints]
    assert np.array(ik._chain.jacobian(q)) == pytest.approx(oracle.jacobian(q, solved),
                                                            abs=1e-12)


# Values of one joint at and near a singularity (a UR wrist at q5 = 0, an elbow stretched), so
# that the Jacobian's conditioning falls on both sides of SINGULAR_TOLERANCE.
NEAR_ZERO = st.sampled_from([0.0, 1e-9, 1e-8, 1e-7, 3e-7, 6e-7, 2e-6, 5e-6, 1e-5, 1e-4, 1e-2]
                            ).flatmap(lambda v: st.sampled_from([v, -v]))


@SETTINGS
@given(data=st.data())
def test_singular_is_the_jacobians_conditioning(chain, data):
    ik, oracle = chain
    q = data.draw(configurations(ik.n))
    solved = [k for k in range(ik.n) if ik.joint_names[k] not in ik.free_joints]
    # the joints at whose 0 the chain is singular (a UR's elbow and wrist 2, the KR 6's A5, the
    # Panda's joints 2 and 4), found at an unremarkable configuration
    probe = np.full(ik.n, 0.7)
    at_zero = [k for k in solved if conditioning(
        oracle, ik, np.where(np.arange(ik.n) == k, 0.0, probe)) < 1e-9] or solved
    if data.draw(st.booleans()):                    # one of them at or near 0
        q[data.draw(st.sampled_from(at_zero))] = data.draw(NEAR_ZERO)
    ratio = conditioning(oracle, ik, q)
    # (within 10 % of the tolerance either answer is the rounding's)
    assume(not 0.9 <= ratio / chain_ik.SINGULAR_TOLERANCE <= 1.1)
    assert ik._chain.singular(q[np.newaxis]) == (ratio <= chain_ik.SINGULAR_TOLERANCE)


@SETTINGS
@given(data=st.data())
def test_the_check_is_pinocchios_error(chain, data):
    ik, oracle = chain
    q = data.draw(configurations(ik.n))
    # a target near the configuration's tip (from 1e-12 to 1 m and rad off) or anywhere
    scale = data.draw(st.sampled_from([0.0, 1e-12, 1e-9, 1e-6, 1e-3, 1.0]))
    offset = pin.exp6(pin.Motion(np.array(data.draw(st.lists(
        st.floats(-1.0, 1.0), min_size=6, max_size=6))) * scale))
    target_base = oracle.fk(q) * offset
    position, orientation = ik._chain.check(q[np.newaxis], homogeneous(ik._base * target_base))[0]
    expected = oracle.errors(q, target_base)
    assert position == pytest.approx(expected[0], abs=1e-12)
    assert orientation == pytest.approx(expected[1], abs=1e-12)


def rotations():
    """Rotations of any angle, 0, tiny ones and ones at and near π among them."""
    axis = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
        lambda v: np.linalg.norm(v) > 1e-3).map(lambda v: np.array(v) / np.linalg.norm(v))
    angle = st.one_of(st.floats(0.0, math.pi), st.sampled_from(
        [0.0, 1e-15, 1e-9, 1e-5, 1.0001e-4, 2e-4, 1e-3, 2e-2, math.pi - 1e-3, math.pi - 1e-7,
         math.pi - 1e-12]))
    return st.tuples(axis, angle).map(lambda pair: pin.exp3(pair[0] * pair[1]))


@settings(max_examples=400, deadline=None)
@given(rotation=rotations(), translation=st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3))
@example(rotation=np.diag([1.0, -1.0, -1.0]), translation=[0.3, -0.2, 0.5])   # exactly π
def test_log6_is_pinocchios(rotation, translation):
    from kinodyn.core._chain import log6
    placement = pin.SE3(rotation, np.array(translation))
    ours = np.array(log6(homogeneous(placement)))
    assert np.isfinite(ours).all()
    # exp6 of it is the placement again (at π both signs of the axis are a logarithm)
    assert pin.exp6(pin.Motion(ours)).homogeneous == pytest.approx(placement.homogeneous,
                                                                   abs=1e-9)
    angle = float(np.linalg.norm(pin.log3(rotation)))
    if angle < math.pi - 1e-6:
        # (the translation's part is ill-conditioned near π, as 1 / (π - angle): two roundings
        # of it differ by ~1e-14 |t| / (π - angle), 1.03e-12 at 3.109 rad and |t| = 4)
        rounding = 1e-14 * (1.0 + float(np.linalg.norm(translation))) / (math.pi - angle)
        assert ours == pytest.approx(pin.log6(placement).vector, abs=1e-12 + rounding)


@SETTINGS
@given(data=st.data())
def test_refinement_lands_on_an_exact_solution_or_gives_up(chain, data):
    ik, oracle = chain
    q = data.draw(configurations(ik.n))
    target_base = oracle.fk(q)
    goal = homogeneous(ik._base * target_base)
    nudge = np.array(data.draw(st.lists(st.floats(-1e-3, 1e-3), min_size=ik.n, max_size=ik.n)))
    for k, name in enumerate(ik.joint_names):
        if name in ik.free_joints:
            nudge[k] = 0.0
    found = ik._chain.refine(q + nudge, goal)
    if found is not None:
        values, errors = found
        assert max(oracle.errors(values, target_base)) <= 1e-9
        assert max(errors) <= 1e-9
    # a pose 10 m away has no solution: given up
    far = homogeneous(ik._base * pin.SE3(np.eye(3), np.array([10.0, 0.0, 0.0])))
    assert ik._chain.refine(q, far) is None


def test_a_nearby_start_converges(chain):
    ik, oracle = chain
    solved = [k for k, name in enumerate(ik.joint_names) if name not in ik.free_joints]
    rng = np.random.default_rng(7)
    converged = 0
    for _ in range(200):
        q = rng.uniform(-math.pi, math.pi, ik.n)
        values = np.linalg.svd(oracle.jacobian(q, [oracle.joints[k] for k in solved]),
                               compute_uv=False)
        if values[-1] < 1e-2 * values[0]:
            continue                                    # (near a singularity: may not)
        start = q.copy()
        start[solved] += rng.uniform(-1e-3, 1e-3, len(solved))
        found = ik._chain.refine(start, homogeneous(ik._base * oracle.fk(q)))
        assert found is not None
        assert max(oracle.errors(found[0], oracle.fk(q))) <= 1e-9
        assert np.allclose(found[0], q, atol=1e-6)
        converged += 1
    assert converged > 100


@SETTINGS
@given(data=st.data())
def test_each_value_is_the_equivalent_closest_to_the_seed_within_its_limits(chain, data):
    ik, oracle = chain
    lower = np.array([max(lo, -math.pi) for lo, _ in ik.limits])
    upper = np.array([min(hi, math.pi) for _, hi in ik.limits])
    q = lower + (upper - lower) * np.array(data.draw(st.lists(
        st.floats(0.0, 1.0), min_size=ik.n, max_size=ik.n)))
    turns = np.array(data.draw(st.lists(st.integers(-2, 2), min_size=ik.n, max_size=ik.n)))
    seed = q + TWO_PI * turns + np.array(data.draw(st.lists(
        st.floats(-3.5, 3.5), min_size=ik.n, max_size=ik.n)))
    for k, name in enumerate(ik.joint_names):
        if name in ik.free_joints:
            seed[k] = q[k]
    result = ik.solve(*oracle.pose(q), seed=seed.tolist())
    assert result.status in (IKStatus.SOLVED, IKStatus.OUT_OF_LIMITS)
    distances = []
    for solution in result.solutions:
        for value, target, (lo, hi), turning in zip(solution, seed, ik.limits, ik.continuous):
            if turning:
                assert abs(value - target) <= math.pi + 1e-12
                continue
            lo, hi = lo - ANGLE_TOLERANCE, hi + ANGLE_TOLERANCE
            assert lo <= value <= hi
            # no 2π-equivalent within the limits is closer to the seed (rrp.angle_within's
            # choice, to the rounding of a tie: a value a rounding off an equivalent at π)
            best = angle_within(value, lo, hi, target)
            assert abs(value - target) <= abs(best - target) + 1e-12
            assert abs(math.remainder(value - best, TWO_PI)) <= 1e-12
        distances.append(sum(abs(v - s) for v, s in zip(solution, seed)))
    assert distances == sorted(distances)


VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0.0, 1e300, -1e300, math.nan, math.inf]))


@SETTINGS
@given(data=st.data())
def test_any_value_is_answered_never_a_crash(chain, data):
    ik, _ = chain
    q = np.array(data.draw(st.lists(VALUES, min_size=ik.n, max_size=ik.n)))
    goal = np.array(data.draw(st.lists(VALUES, min_size=16, max_size=16))).reshape(4, 4)
    errors = ik._chain.check(q[np.newaxis], goal)
    assert len(errors) == 1
    found = ik._chain.refine(q, goal)
    assert found is None or (np.isfinite(found[0]).all() and max(found[1]) <= 1e-9)
    assert ik._chain.singular(q[np.newaxis]) in (True, False)
    assert ik._chain.parallel_axes(q) >= 0
    position = data.draw(st.lists(VALUES, min_size=3, max_size=3))
    quaternion = data.draw(st.lists(VALUES, min_size=4, max_size=4))
    result = ik.solve(position, quaternion, seed=q.tolist() if ik.free_joints else None)
    for solution in result.solutions:
        assert all(math.isfinite(v) for v in solution)
    finite = all(math.isfinite(v) for v in position + quaternion)
    if not finite or abs(math.sqrt(sum(v * v for v in quaternion)) - 1.0) > 1e-6:
        assert result.status == IKStatus.INVALID_INPUT


def test_a_chain_is_made_once_and_used_only_when_made():
    ik = ChainIK(UR5, 'tool0')
    made = ik._chain
    unmade = type(made).__new__(type(made))
    with pytest.raises(ValueError, match='not made'):
        unmade.check(np.zeros((1, 6)), np.eye(4))
    with pytest.raises(TypeError, match='made once'):
        made.__init__(*[None] * 12)
    assert made.check(np.zeros((1, 6)), np.eye(4))[0][0] > 0.0       # (unchanged)


class ShrinkingFloat:
    """A number whose conversion empties the list it is in (the list may not be read after)."""

    def __init__(self, value, victim):
        self.value, self.victim = value, victim

    def __float__(self):
        self.victim.clear()
        return float(self.value)


def test_a_sequence_changed_while_it_is_read_is_read_as_it_was():
    ik = ChainIK(UR5, 'tool0')
    oracle = Oracle(UR5, ik.joint_names, 'tool0', 'base_link')
    q = np.array([0.3, -1.2, 1.1, -0.4, 0.8, 2.5])
    position, quaternion = (list(v) for v in oracle.pose(q))
    position[0] = ShrinkingFloat(position[0], position)
    assert ik.solve(position, quaternion).status == IKStatus.SOLVED
    seed = [0.0] * 6
    seed[0] = ShrinkingFloat(0.0, seed)
    assert ik._chain.finish([], [], np.eye(4), seed, False)[5] == 0


def test_a_broadcast_branch_array_of_any_length_is_refused():
    ik = ChainIK(UR5, 'tool0')
    count = -(-2**64 // (8 * 20))               # (sizes that would wrap a size_t)
    branches = np.broadcast_to(np.zeros(6), (count, 6))
    flags = np.broadcast_to(np.zeros(1, bool), (count,))
    with pytest.raises(ValueError, match='at most'):
        ik._chain.first(branches, flags, np.eye(4), 0)


def test_a_seed_beyond_a_million_radians_is_refused():
    text = CONTINUOUS_UR5
    ik = ChainIK(text, 'tool0', 'base_link')
    oracle = Oracle(text, ik.joint_names, 'tool0', 'base_link')
    position, quaternion = oracle.pose(np.array([0.3, -1.2, 1.1, -0.4, 0.8, 2.5]))
    inside = ik.solve(position, quaternion, seed=[0.0] * 5 + [1e6])
    assert inside.status == IKStatus.SOLVED
    for solution in inside.solutions:        # moved by turns, still on the pose
        assert abs(solution[5] - 1e6) <= math.pi
        assert max(oracle.errors(solution, pin.XYZQUATToSE3(np.concatenate(
            [position, quaternion])))) <= 1e-9
    for big in (1e6 * 1.01, 1e12, 1.7e308):
        result = ik.solve(position, quaternion, seed=[0.0] * 5 + [big])
        assert result.status == IKStatus.INVALID_INPUT and '1e+06' in result.message


def test_a_nan_row_is_no_duplicate_of_another():
    ik = ChainIK(UR5, 'tool0')
    q = [0.1, -1.0, 1.2, 0.3, 0.5, 0.2]
    answer = ik._chain.finish([[math.nan] * 6, q], [(0.0, 0.0)] * 2, np.eye(4), None, False)
    assert answer[0] == (tuple(q),)


def test_wrong_shapes_are_refused_with_a_value_error():
    ik = ChainIK(UR5, 'tool0')
    goal = np.eye(4)
    for call in (lambda: ik._chain.check(np.zeros((2, 5)), goal),
                 lambda: ik._chain.check(np.zeros((2, 6)), np.eye(3)),
                 lambda: ik._chain.check(np.zeros((2, 6), np.float32), goal),
                 lambda: ik._chain.refine(np.zeros(7), goal),
                 lambda: ik._chain.first(np.zeros((2, 6)), np.zeros(3, bool), goal, 0),
                 lambda: ik._chain.finish([[0.0] * 5], [(0.0, 0.0)], goal, None, False),
                 lambda: ik._chain.pose([0.0] * 3, [0.0] * 3, np.empty((4, 4)), np.empty((4, 4))),
                 lambda: ik._chain.poses(np.zeros((2, 7)), np.empty((1, 4, 4)),
                                         np.empty((2, 4, 4)), np.empty(2, bool)),
                 lambda: ik._chain.check(np.zeros((3, 4)), goal),
                 lambda: ik._chain.check(np.zeros((1, 6)), np.zeros((2, 8))),
                 lambda: ik._chain.tip(np.zeros((2, 3))),
                 lambda: ik._chain.singular(np.zeros((1, 2, 3)))):
        with pytest.raises(ValueError, match=re.compile('.')):
            call()
