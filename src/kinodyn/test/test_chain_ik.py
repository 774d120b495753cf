# SPDX-License-Identifier: Apache-2.0
"""
kinodyn.core.chain_ik (the core of urdf_ik) on three real arms, against Pinocchio called directly.

The arms, from their makers' published figures: a UR5 (fixtures/ur5.urdf: three parallel axes,
limits of ±2π, wider than a turn), a KUKA KR 6 R900 (fixtures/kr6r900.urdf: a spherical wrist,
an rpy rounded to 1.5708 that the idealisation absorbs, limits narrower than a turn) and a
Franka Panda with its hand (fixtures/panda.urdf: seven joints, joint 7 free, mimic fingers
outside the chain). The oracles: the forward kinematics of Pinocchio's full model of the URDF,
built here (every other joint at 0), and for the solution counts a dense numerical search
(Newton steps on that model from hundreds of starts), independent of EAIK.
"""
import math
from pathlib import Path
import re

from kinodyn.core import chain_ik
from kinodyn.core.chain_ik import ChainIK
from kinodyn.core.rrp import IKStatus
from kinodyn.core.urdf import InvalidDescription
import numpy as np
import pinocchio as pin
import pytest

FIXTURES = Path(__file__).resolve().parent / 'fixtures'
UR5 = (FIXTURES / 'ur5.urdf').read_text()
KR6 = (FIXTURES / 'kr6r900.urdf').read_text()
PANDA = (FIXTURES / 'panda.urdf').read_text()
TWO_PI = 2.0 * math.pi
# Random configurations per arm, as the issue asks.
ROUND_TRIPS = 10**4


class Oracle:
    """Pinocchio's model of the whole URDF: FK of the tip in the base link, Newton IK."""

    def __init__(self, text, joints, tip, base=None):
        self.model = pin.buildModelFromXML(text)
        self.data = self.model.createData()
        self.joints = [self.model.getJointId(name) for name in joints]
        self.tip = self.model.getFrameId(tip)
        self.base = None if base is None else self.model.getFrameId(base)

    def config(self, q):
        config = pin.neutral(self.model)
        for joint, value in zip(self.joints, q):
            index = self.model.joints[joint].idx_q
            if self.model.joints[joint].nq == 2:
                config[index:index + 2] = math.cos(value), math.sin(value)
            else:
                config[index] = value
        return config

    def fk(self, q) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, self.config(q))
        tip = pin.SE3(self.data.oMf[self.tip])
        return tip if self.base is None else self.data.oMf[self.base].actInv(tip)

    def pose(self, q):
        placement = self.fk(q)
        # (the quaternion kept in a name: coeffs() is a view of it, not a copy)
        quaternion = pin.Quaternion(placement.rotation)
        return placement.translation.copy(), quaternion.coeffs().copy()

    def errors(self, q, target: pin.SE3):
        error = target.actInv(self.fk(q))
        return (float(np.linalg.norm(error.translation)),
                float(np.linalg.norm(pin.log3(error.rotation))))

    def jacobian(self, q, columns):
        config = self.config(q)
        full = pin.computeFrameJacobian(self.model, self.data, config, self.tip, pin.LOCAL)
        return full[:, [self.model.joints[j].idx_v for j in columns]]

    def search(self, target: pin.SE3, fixed, rng, starts=250, steps=40):
        """Every solution Newton's method finds from ``starts`` random starts (mod 2π)."""
        free = [k for k in range(len(self.joints)) if k not in fixed]
        found = []
        for _ in range(starts):
            q = rng.uniform(-math.pi, math.pi, len(self.joints))
            for k, value in fixed.items():
                q[k] = value
            for _ in range(steps):
                motion = pin.log6(self.fk(q).actInv(target))
                error = motion.vector.copy()
                if np.linalg.norm(error) < 1e-12:
                    break
                step = np.linalg.lstsq(self.jacobian(q, [self.joints[k] for k in free]), error,
                                       rcond=None)[0]
                q[free] += np.clip(step, -0.5, 0.5)
            if max(self.errors(q, target)) < 1e-10 and not any(same(q, s) for s in found):
                found.append(q.copy())
        return found


def same(a, b, tolerance=1e-6) -> bool:
    """Two configurations equal modulo 2π in every joint."""
    return bool(np.all(np.abs(np.remainder(np.subtract(a, b) + math.pi, TWO_PI) - math.pi)
                       <= tolerance))


def placement(position, quaternion) -> pin.SE3:
    x, y, z, w = quaternion
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().toRotationMatrix(),
                   np.asarray(position, dtype=float))


ARMS = {
    'ur5': (UR5, 'tool0', (), 'base_link'),
    'kr6': (KR6, 'tool0', (), None),
    'panda': (PANDA, 'fer_hand_tcp', ('fer_joint7',), None),
}


@pytest.fixture(scope='module', params=sorted(ARMS))
def arm(request):
    text, tip, free, base = ARMS[request.param]
    ik = ChainIK(text, tip, base or '', free)
    return request.param, ik, Oracle(text, ik.joint_names, tip, base)


def random_configurations(ik, oracle, rng, count):
    """``count`` configurations inside the limits, away from singular ones."""
    lower = np.array([max(lower, -TWO_PI) for lower, _ in ik.limits])
    upper = np.array([min(upper, TWO_PI) for _, upper in ik.limits])
    solved = [k for k, name in enumerate(ik.joint_names) if name not in ik.free_joints]
    out = []
    while len(out) < count:
        q = rng.uniform(lower, upper)
        values = np.linalg.svd(oracle.jacobian(q, [oracle.joints[k] for k in solved]),
                               compute_uv=False)
        if values[-1] > 1e-3 * values[0]:      # a branch is then an isolated point
            out.append(q)
    return np.array(out)


def test_round_trips_find_the_original_branch_and_only_exact_solutions(arm):
    name, ik, oracle = arm
    rng = np.random.default_rng(18)
    configurations = random_configurations(ik, oracle, rng, ROUND_TRIPS)
    poses = np.array([np.concatenate(oracle.pose(q)) for q in configurations])
    seed = configurations[0] if ik.free_joints else None
    if ik.free_joints:                 # the free joint at the seed's value in every pose
        k = ik.joint_names.index(ik.free_joints[0])
        configurations[:, k] = seed[k]
        poses = np.array([np.concatenate(oracle.pose(q)) for q in configurations])
    answer = ik.solve_batch(poses, seed)
    assert (answer.status == IKStatus.SOLVED).all()
    starts = np.concatenate([[0], np.cumsum(answer.count.astype(np.intp))])
    target_q = np.zeros(ik.n) if seed is None else seed
    for i, q in enumerate(configurations):
        solutions = answer.positions[starts[i]:starts[i + 1]]
        assert any(same(q, s) for s in solutions), (name, i, q)
        target = placement(poses[i, :3], poses[i, 3:])
        for s in solutions:
            position, orientation = oracle.errors(s, target)
            assert position <= 1e-9 and orientation <= 1e-9, (name, i, s)
        # one of each: a branch refined onto a solution EAIK also gives exactly agrees with
        # it only to about the check (1e-9), so distinct means further apart than that
        for a in range(len(solutions)):
            assert not any(same(solutions[a], solutions[b],
                                chain_ik.SEARCH_DUPLICATE_TOLERANCE) for b in range(a)), (name, i)
        distance = np.abs(solutions - target_q).sum(axis=1)
        assert (np.diff(distance) >= 0).all()
    # configurations away from singular ones have poses that are not
    assert not answer.singular.any(), (name, np.flatnonzero(answer.singular))
    # the reported errors are the FK check's
    assert (answer.position_error <= 1e-9).all() and (answer.orientation_error <= 1e-9).all()


@pytest.mark.parametrize('name', sorted(ARMS))
def test_counts_equal_a_dense_numerical_search(name):
    text, tip, free, base = ARMS[name]
    ik = ChainIK(text, tip, base or '', free)
    oracle = Oracle(text, ik.joint_names, tip, base)
    rng = np.random.default_rng(7)
    for q in random_configurations(ik, oracle, rng, 2):
        fixed = {ik.joint_names.index(j): q[ik.joint_names.index(j)] for j in ik.free_joints}
        position, quaternion = oracle.pose(q)
        target = placement(position, quaternion)
        found = oracle.search(target, fixed, rng)
        # the search's solutions that have an equivalent within the limits
        lower, upper = np.array(ik.limits).T
        within = [s for s in found if all(
            any(lo - 1e-12 <= v + k * TWO_PI <= hi + 1e-12 for k in range(-2, 3))
            for v, lo, hi in zip(s, lower, upper))]
        result = ik.solve(position, quaternion, seed=q if free else None)
        assert len(result.solutions) == len(within), (name, q, result.message)
        for s in within:
            assert any(same(s, mine) for mine in result.solutions)


def test_the_equivalent_closest_to_the_seed_within_limits_wider_than_a_turn():
    ik = ChainIK(UR5, 'tool0')
    oracle = Oracle(UR5, ik.joint_names, 'tool0')
    q = np.array([-1.0, -1.2, 1.1, -0.4, 0.8, 2.5])
    position, quaternion = oracle.pose(q)
    plain = ik.solve(position, quaternion)
    assert any(np.allclose(s, q, atol=1e-9) for s in plain.solutions)   # closest to 0
    seed = q + np.array([TWO_PI - 0.1, 0.0, 0.0, 0.0, 0.0, -TWO_PI + 0.2])
    seeded = ik.solve(position, quaternion, seed=seed)
    first = np.array(seeded.solutions[0])
    assert first == pytest.approx(q + np.array([TWO_PI, 0, 0, 0, 0, -TWO_PI]), abs=1e-9)
    # every reported angle: its 2π-equivalents within the limits are no closer to the seed
    for s in seeded.solutions:
        for value, target, (lower, upper) in zip(s, seed, ik.limits):
            others = [value + k * TWO_PI for k in range(-3, 4)
                      if lower <= value + k * TWO_PI <= upper]
            assert all(abs(value - target) <= abs(o - target) + 1e-12 for o in others)
    assert len(seeded.solutions) == len(plain.solutions)


def test_limits_narrower_than_a_turn_drop_branches_and_name_them():
    ik = ChainIK(KR6, 'tool0')
    oracle = Oracle(KR6, ik.joint_names, 'tool0')
    q = np.array([0.2, -1.3, 1.0, 0.5, 0.9, -0.3])
    position, quaternion = oracle.pose(q)
    result = ik.solve(position, quaternion)
    assert result.status == IKStatus.SOLVED
    for s in result.solutions:
        assert all(lo - 1e-12 <= v <= hi + 1e-12 for v, (lo, hi) in zip(s, ik.limits))
    # joint a1 limited to [0.1, 0.3]: the other shoulder branches (a1 + π) break it; and
    # limited to [0.5, 0.6], every branch does
    for lower, upper, status in ((0.1, 0.3, IKStatus.SOLVED),
                                 (0.5, 0.6, IKStatus.OUT_OF_LIMITS)):
        narrow = KR6.replace('lower="-2.96705972839" upper="2.96705972839"',
                             f'lower="{lower}" upper="{upper}"')
        answer = ChainIK(narrow, 'tool0').solve(position, quaternion)
        assert answer.status == status
        assert all(lower <= s[0] <= upper for s in answer.solutions)
        assert re.search(r'joint_a1 = [-\d.]+ rad outside \[' + str(lower), answer.message)


def test_a_continuous_joint_has_no_limits_and_one_value_per_branch():
    text = UR5.replace('<joint name="wrist_3_joint" type="revolute">',
                       '<joint name="wrist_3_joint" type="continuous">')
    text = re.sub(r'(<joint name="wrist_3_joint".*?<limit[^>]*?)lower="[^"]*" upper="[^"]*"',
                  r'\1lower="-0.1" upper="0.1"', text, flags=re.DOTALL)
    ik = ChainIK(text, 'tool0')
    assert ik.continuous == (False,) * 5 + (True,)
    oracle = Oracle(text, ik.joint_names, 'tool0')
    q = np.array([0.3, -1.2, 1.1, -0.4, 0.8, 2.5])
    position, quaternion = oracle.pose(q)
    seed = q.copy()
    seed[5] = 2.5 + 3 * TWO_PI + 0.2
    result = ik.solve(position, quaternion, seed=seed)
    first = result.solutions[0]
    assert first[5] == pytest.approx(2.5 + 3 * TWO_PI, abs=1e-9)   # beyond the ignored limit
    assert all(abs(s[5] - seed[5]) <= math.pi for s in result.solutions)


def test_singular_poses_are_solved_and_said_singular():
    ik = ChainIK(UR5, 'tool0')
    oracle = Oracle(UR5, ik.joint_names, 'tool0')
    # the zero configuration (arm stretched out) and a wrist singularity (wrist 2 at 0)
    for q in (np.zeros(6), np.array([0.4, -1.0, 1.3, 0.2, 0.0, 0.7])):
        position, quaternion = oracle.pose(q)
        result = ik.solve(position, quaternion)
        assert result.status == IKStatus.SOLVED and result.singular
        assert 'singular' in result.message
        target = placement(position, quaternion)
        # the original's branch: the same shoulder and wrist 2 (the rest may be on the
        # continuum through the original)
        assert any(same(q[[0, 4]], np.array(s)[[0, 4]], 1e-9) for s in result.solutions)
        for s in result.solutions:
            assert max(oracle.errors(s, target)) <= 1e-9
    kr6 = ChainIK(KR6, 'tool0')
    oracle = Oracle(KR6, kr6.joint_names, 'tool0')
    q = np.array([0.2, -1.3, 1.0, 0.5, 0.0, -0.3])      # A5 = 0: A4 and A6 in line
    position, quaternion = oracle.pose(q)
    result = kr6.solve(position, quaternion)
    assert result.singular and result.solutions
    for s in result.solutions:
        assert max(oracle.errors(s, placement(position, quaternion))) <= 1e-9


def test_unreachable_and_invalid_poses():
    ik = ChainIK(UR5, 'tool0')
    far = ik.solve((3.0, 0.0, 0.5), (0.0, 0.0, 0.0, 1.0))
    assert far.status == IKStatus.UNREACHABLE and far.solutions == ()
    assert 'unreachable' in far.message
    for position, quaternion, reason in (
            ((0.3, 0.1, 0.2), (0.0, 0.0, 0.0, 1.1), 'norm'),
            ((math.nan, 0.1, 0.2), (0.0, 0.0, 0.0, 1.0), 'non-finite'),
            ((0.3, 0.1, 0.2), (0.0, math.inf, 0.0, 1.0), 'non-finite')):
        result = ik.solve(position, quaternion)
        assert result.status == IKStatus.INVALID_INPUT and reason in result.message
    assert ik.solve((0.3, 0.1, 0.2), (0, 0, 0, 1), seed=[0.0] * 5).status == \
        IKStatus.INVALID_INPUT
    assert ik.solve((0.3, 0.1, 0.2), (0, 0, 0, 1 + 5e-7)).status != IKStatus.INVALID_INPUT
    # a float16 quaternion's norm is off 1 by about 1e-3 (in float16 arithmetic it is 1): the
    # reason is said
    position, quaternion = ik.forward_kinematics([0.3, -1.0, 1.0, 0.2, 0.5, 0.1])
    half = ik.solve(position.astype(np.float16), quaternion.astype(np.float16))
    assert half.status == IKStatus.INVALID_INPUT and 'norm' in half.message, half.message


def test_the_panda_with_joint_7_free_takes_its_value_from_the_seed():
    ik = ChainIK(PANDA, 'fer_hand_tcp', free_joints=['fer_joint7'])
    assert ik.n == 7 and ik.free_joints == ('fer_joint7',)
    oracle = Oracle(PANDA, ik.joint_names, 'fer_hand_tcp')
    q = np.array([0.3, -0.4, 0.2, -2.0, 0.3, 1.8, 0.6])
    position, quaternion = oracle.pose(q)
    result = ik.solve(position, quaternion, seed=q)
    assert any(same(q, s, 1e-9) for s in result.solutions)
    assert all(s[6] == q[6] for s in result.solutions)
    no_seed = ik.solve(position, quaternion)
    assert no_seed.status == IKStatus.INVALID_INPUT and 'fer_joint7' in no_seed.message


@pytest.mark.parametrize('free, values, tolerance', [
    ('fer_joint6', (1e-12, -3e-9, 1e-7, 2e-5, -1e-5), chain_ik.DEFAULT_GEOMETRY_TOLERANCE),
    ('fer_joint6', (1e-12, 3e-6, -9e-6), 1e-5),
    ('fer_joint5', (1e-12, -1e-10, 2e-9), chain_ik.DEFAULT_GEOMETRY_TOLERANCE)])
def test_a_free_joint_just_off_a_degenerate_value_is_solved(free, values, tolerance):
    """
    Lock a Panda's fer_joint6 (fer_joint5) a hair from 0, where axes 5 and 7 (4 and 6) align.

    There EAIK could not build the locked chain ("Intersection point can't be calculated for
    two parallel axes!") and the solve raised; now the chain is locked at 0, the degenerate
    geometry idealised as the axes are (within geometry_tolerance), and the branches refined
    back to the seed's value, pose by pose and in a batch. Locked geometry_tolerance away
    instead, a review found the original missed near a fold (the last configuration, to 1e-4
    rad: 7e-6 from a solution found, the Jacobian's conditioning 5e-6).
    """
    ik = ChainIK(PANDA, 'fer_hand_tcp', free_joints=[free], geometry_tolerance=tolerance)
    oracle = Oracle(PANDA, ik.joint_names, 'fer_hand_tcp')
    k = ik.joint_names.index(free)
    configurations = random_configurations(ik, oracle, np.random.default_rng(11),
                                           len(values))
    configurations[:, k] = values
    round_trip(ik, oracle, configurations)
    for q in configurations:
        position, quaternion = oracle.pose(q)
        assert all(s[k] == q[k] for s in ik.solve(position, quaternion, list(q)).solutions)
        batch = ik.solve_batch([list(position) + list(quaternion)], list(q))
        assert batch.status[0] == IKStatus.SOLVED and batch.count[0] >= 1
        assert np.all(batch.positions[:, k] == q[k])
        assert any(same(q, s) for s in batch.positions)
    if free == 'fer_joint6' and tolerance == chain_ik.DEFAULT_GEOMETRY_TOLERANCE:
        q = [2.746997808486604, 1.626229717636822, -1.0610466096150852, -0.25520757657316073,
             -1.6719202078255524, -1e-06, 0.5700512018930866]
        position, quaternion = oracle.pose(np.array(q))
        result = ik.solve(position, quaternion, q)
        assert result.status == IKStatus.SOLVED and any(same(q, s, 1e-4)
                                                        for s in result.solutions)
        target = placement(position, quaternion)
        assert all(max(oracle.errors(s, target)) <= 1e-9 for s in result.solutions)


def test_a_locked_chain_eaik_cannot_build_is_answered_not_raised(monkeypatch):
    """Where EAIK fails at the seed's value and geometry_tolerance away, the answer says so."""
    ik = ChainIK(PANDA, 'fer_hand_tcp', free_joints=['fer_joint6'])
    oracle = Oracle(PANDA, ik.joint_names, 'fer_hand_tcp')
    q = [0.3, -0.4, 0.2, -2.0, 0.3, 1e-6, 0.6]
    position, quaternion = oracle.pose(np.array(q))

    def failing(H, P, values):
        raise RuntimeError("Intersection point can't be calculated for two parallel axes!")
    monkeypatch.setattr(ik, '_solver', failing)
    result = ik.solve(position, quaternion, q)
    assert result.status == IKStatus.INVALID_INPUT and result.solutions == ()
    assert "['fer_joint6'] at [1e-06] rad" in result.message and 'parallel' in result.message
    batch = ik.solve_batch([list(position) + list(quaternion)] * 2, q)
    assert list(batch.status) == [IKStatus.INVALID_INPUT] * 2 and len(batch.positions) == 0


@pytest.mark.parametrize('text, tip, base, free, reason', [
    (PANDA, 'fer_hand_tcp', '', (),
     r"7 to solve.*one of \['fer_joint4', 'fer_joint5', 'fer_joint6', 'fer_joint7'\]"),
    (PANDA, 'fer_rightfinger', '', ('fer_joint7',), r"fer_finger_joint2'.*mimic"),
    (PANDA, 'fer_leftfinger', '', ('fer_joint7',), r"fer_finger_joint1'.*prismatic"),
    (UR5, 'base_link', 'tool0', (), 'not below'),
    (UR5, 'no_such_link', '', (), 'no such link'),
    (UR5, 'tool0', '', ('nope',), 'free_joints'),
    ('<robot name="r"><link name="a"/></robot>', 'a', '', (), '0 to solve'),
    ('not xml', 'a', '', (), 'XML'),
])
def test_refusals_say_why(text, tip, base, free, reason):
    with pytest.raises(ValueError, match=reason):
        ChainIK(text, tip, base, free)


def test_a_chain_of_no_known_family_is_refused_naming_the_families():
    # the UR5 with its elbow axis turned by 0.3 rad: no two of its axes parallel any more
    text = UR5.replace('<origin rpy="0 0 0" xyz="-0.425 0 0"/>',
                       '<origin rpy="0.3 0.2 0" xyz="-0.425 0 0"/>')
    with pytest.raises(InvalidDescription, match='no known decomposition.*EAIK looked for'):
        ChainIK(text, 'tool0')


def test_rounded_angles_are_idealised_and_the_solutions_refined():
    ik = ChainIK(KR6, 'tool0')
    assert 1e-6 < ik.idealised < 1e-5               # axis 2's 3.7e-6 rad
    assert ik.family == '6R-SPHERICAL_SECOND_TWO_PARALLEL'
    # a UR5 rounded harder (rpy 1.5708 for pi/2): still within the default tolerance
    rounded = UR5.replace('1.570796327 0 0', '1.5708 0 0')
    ik = ChainIK(rounded, 'tool0')
    assert ik.idealised > 1e-6
    oracle = Oracle(rounded, ik.joint_names, 'tool0')
    q = np.array([0.3, -1.2, 1.1, -0.4, 0.8, 2.5])
    position, quaternion = oracle.pose(q)
    result = ik.solve(position, quaternion)
    assert any(same(q, s, 1e-9) for s in result.solutions) and len(result.solutions) == 8
    # not idealised (EAIK's own family test is looser): still exact, refined
    ik = ChainIK(rounded, 'tool0', geometry_tolerance=0.0)
    assert ik.idealised == 0.0
    again = ik.solve(position, quaternion)
    assert len(again.solutions) == 8 and max(again.position_error) <= 1e-9


def test_forward_kinematics_is_pinocchios():
    ik = ChainIK(UR5, 'tool0', 'base_link')
    oracle = Oracle(UR5, ik.joint_names, 'tool0', 'base_link')
    q = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6]
    position, quaternion = ik.forward_kinematics(q)
    expected = oracle.fk(q)
    assert position == pytest.approx(expected.translation, abs=1e-12)
    assert placement(position, quaternion).rotation == pytest.approx(expected.rotation, abs=1e-12)
    with pytest.raises(ValueError):
        ik.forward_kinematics([0.0] * 5)
    assert chain_ik.POSITION_TOLERANCE == 1e-9


# --------------------------------------------------------------------------------------------
# Chains and poses that once broke the contract: short chains, an axis written the other way,
# angles rounded to 1.57, a large geometry_tolerance, the wrist singularity, a limit reached
# exactly, degenerate URDFs.
# --------------------------------------------------------------------------------------------

def joint_block_replaced(text: str, joint: str, old: str, new: str) -> str:
    """Return ``text`` with ``old`` replaced by ``new`` inside the <joint name=joint> element."""
    block = re.search(r'<joint name="%s".*?</joint>' % joint, text, re.S).group(0)
    assert old in block
    return text.replace(block, block.replace(old, new, 1))


def round_trip(ik, oracle, configurations, seeded=True):
    """Solve the FK of each configuration; assert it is among the solutions, each exact."""
    for q in configurations:
        position, quaternion = oracle.pose(q)
        result = ik.solve(position, quaternion, list(q) if seeded else None)
        assert result.status == IKStatus.SOLVED, (list(q), result.message)
        assert any(same(q, s) for s in result.solutions), (list(q), result.message)
        target = placement(position, quaternion)
        for s in result.solutions:
            assert max(oracle.errors(s, target)) <= 1e-9
            assert all(lower - chain_ik.ANGLE_TOLERANCE <= v <= upper + chain_ik.ANGLE_TOLERANCE
                       for v, (lower, upper) in zip(s, ik.limits))


@pytest.mark.parametrize('base, tip', [('', 'shoulder_link'), ('', 'upper_arm_link'),
                                       ('upper_arm_link', 'tool0')])
def test_chains_of_one_two_and_four_joints_find_every_solution_of_a_search(base, tip):
    ik = ChainIK(UR5, tip, base)
    oracle = Oracle(UR5, ik.joint_names, tip, base or None)
    rng = np.random.default_rng(5)
    configurations = rng.uniform(-math.pi, math.pi, (12, ik.n))
    round_trip(ik, oracle, configurations, seeded=False)
    # the solutions of one pose: those a dense Newton search finds (limits of ±2π, ±π: none
    # lost to them)
    position, quaternion = oracle.pose(configurations[0])
    found = oracle.search(placement(position, quaternion), {}, rng, starts=120)
    result = ik.solve(position, quaternion)
    assert len(result.solutions) == len(found)
    assert all(any(same(f, s) for s in result.solutions) for f in found)


def test_an_axis_written_the_other_way_is_the_same_arm():
    flipped = joint_block_replaced(UR5, 'elbow_joint', '<axis xyz="0 0 1"/>',
                                   '<axis xyz="0 0 -1"/>')
    for tolerance in (chain_ik.DEFAULT_GEOMETRY_TOLERANCE, 0.0):
        ik = ChainIK(flipped, 'tool0', geometry_tolerance=tolerance)
        oracle = Oracle(flipped, ik.joint_names, 'tool0')
        plain, plain_oracle = ChainIK(UR5, 'tool0'), Oracle(UR5, ik.joint_names, 'tool0')
        rng = np.random.default_rng(6)
        configurations = random_configurations(ik, oracle, rng, 10)
        round_trip(ik, oracle, configurations)
        # each solution is the plain arm's with the elbow's angle negated, and back
        negate = np.array([1, 1, -1, 1, 1, 1])
        for q in configurations:
            mine = ik.solve(*oracle.pose(q)).solutions
            theirs = plain.solve(*plain_oracle.pose(q * negate)).solutions
            assert len(mine) == len(theirs)
            assert all(any(same(np.array(s) * negate, t) for t in theirs) for s in mine)


ROUNDED = {
    # rpy 1.57 for pi/2 (0.8 mrad off; a KR 6 then idealised by 8e-4, a Panda by 2.5e-4)
    'kr6': (KR6.replace('1.5708', '1.57'), 'tool0', ()),
    'panda': (PANDA.replace('1.570796326794897', '1.57'), 'fer_hand_tcp', ('fer_joint7',)),
}


@pytest.mark.parametrize('name', sorted(ROUNDED))
def test_angles_rounded_to_1_57_are_refined_from_the_idealised_arm(name):
    text, tip, free = ROUNDED[name]
    ik = ChainIK(text, tip, '', free)
    assert 1e-4 < ik.idealised < chain_ik.DEFAULT_GEOMETRY_TOLERANCE
    oracle = Oracle(text, ik.joint_names, tip)
    rng = np.random.default_rng(9)
    round_trip(ik, oracle, random_configurations(ik, oracle, rng, 25))
    q = random_configurations(ik, oracle, rng, 1)[0]
    position, quaternion = oracle.pose(q)
    fixed = {ik.joint_names.index(j): q[ik.joint_names.index(j)] for j in free}
    found = oracle.search(placement(position, quaternion), fixed, rng, starts=150)
    lower, upper = np.array(ik.limits).T
    within = [s for s in found if all(
        any(lo <= v + k * TWO_PI <= hi for k in range(-2, 3))
        for v, lo, hi in zip(s, lower, upper))]
    assert len(ik.solve(position, quaternion, q).solutions) == len(within)


FOLDS = [
    # (description, tip, free joints, a configuration whose pose is near a fold of the
    # idealised chain: EAIK's double root there, refined, reached neither real root)
    (UR5.replace('1.570796327 0 0', '1.57 0 0'), 'tool0', (),
     (2.405852207981492, -1.282747817224088, -0.7770489836961687, 1.3488261849684866,
      1.835607300836342, 0.7149882375338947)),
    (PANDA.replace('1.570796326794897', '1.57'), 'fer_hand_tcp', ('fer_joint7',),
     (1.657923715150727, -1.6996006168817204, -2.739235769953335, -1.2749065271095112,
      -1.5863316752790666, 0.1949978737288091, -2.1570423560276155)),
    (PANDA.replace('1.570796326794897', '1.5708'), 'fer_hand_tcp', ('fer_joint4',),
     (-2.727367570753179, -0.8003668734216937, -1.934150981184245, -0.1650194522866375,
      1.5937875708076379, 2.9497820462291457, 0.4627060357472965)),
]


@pytest.mark.parametrize('case', range(len(FOLDS)))
def test_a_double_root_of_the_idealised_arm_gives_both_real_solutions(case):
    """
    Find the original near a fold of the idealised chain, where two of its branches meet.

    The real chain's two roots lie a few 0.01 rad either side of EAIK's least-squares point;
    Newton from that point reached one or neither (the original was missing, the pose not said
    singular). Then 2,000 configurations of the rounded UR5: the original is found (to 1e-4
    rad: near a singular configuration a solution within the FK check can be 1e-6 from it) or
    the pose said singular for all but one (10 were missed before; the one left is 2e-3 rad
    from a wrist singularity, where the idealised chain's branch is refined elsewhere).
    """
    text, tip, free, q = FOLDS[case]
    ik = ChainIK(text, tip, '', free)
    assert ik.idealised > 1e-6
    oracle = Oracle(text, ik.joint_names, tip)
    round_trip(ik, oracle, [np.array(q)])
    if case:
        return
    # Newton's stops 1e-6 to 1e-5 apart at one root near a fold were reported as two, and the
    # pose said singular for it (a review's poses, the Jacobian's conditioning above 1e-6)
    for q in ([2.809, -0.7655, 3.1408, 0.78, -0.1987, 0.6416],
              [0.0312, -1.7874, 3.1398, -0.1161, -0.3679, -0.9267]):
        result = ik.solve(*oracle.pose(np.array(q)))
        assert not result.singular, result.message
        assert not any(same(a, b, 1e-4) for i, a in enumerate(result.solutions)
                       for b in result.solutions[:i])
    rng = np.random.default_rng(12)
    lower, upper = np.array(ik.limits).clip(-math.pi, math.pi).T
    missed = []
    for q in rng.uniform(lower, upper, (2000, ik.n)):
        result = ik.solve(*oracle.pose(q))
        if not (result.singular or any(same(q, s, 1e-4) for s in result.solutions)):
            missed.append(list(q))
    assert len(missed) <= 1, missed


def test_the_elbow_a_hair_from_stretched_on_a_rounded_arm_is_said_singular():
    """
    Say singular a pose whose elbow is 1e-6 rad from stretched, on the UR5 with 1.57 for π/2.

    Newton's stops at the root lie along a valley of the check 1e-4 rad long there; when they
    were merged into one, the one kept could be just regular and the pose said regular.
    """
    text = UR5.replace('1.570796327', '1.57').replace('1.570796326794897', '1.57')
    ik = ChainIK(text, 'tool0')
    oracle = Oracle(text, ik.joint_names, 'tool0')
    for q in ([-3.1085098, 2.0183377, 3.1415911, -0.2014706, -1.2375838, -1.3921929],
              [-0.6126213, -2.5339829, 3.1415906, -1.7906824, 1.0792323, -1.2539976]):
        position, quaternion = oracle.pose(np.array(q))
        result = ik.solve(position, quaternion, q)
        assert result.status == IKStatus.SOLVED and result.singular, result.message
        target = placement(position, quaternion)
        assert all(max(oracle.errors(s, target)) <= 1e-9 for s in result.solutions)


def test_a_large_geometry_tolerance_is_refined_or_refused():
    # 0.03 idealises the KR 6's 25 mm offset of axis 4 away: the refinement recovers it
    ik = ChainIK(KR6, 'tool0', geometry_tolerance=0.03)
    assert ik.idealised == pytest.approx(0.025)
    oracle = Oracle(KR6, ik.joint_names, 'tool0')
    round_trip(ik, oracle, random_configurations(ik, oracle, np.random.default_rng(10), 25))
    # more than the refinement recovers: refused, saying why
    with pytest.raises(InvalidDescription, match='more than the refinement'):
        ChainIK(PANDA, 'fer_hand_tcp', free_joints=['fer_joint7'], geometry_tolerance=0.01)


@pytest.mark.parametrize('wrist, elbow', [(0.0, None), (1e-6, None), (-1e-7, None),
                                          (0.0, 0.4), (1e-9, 0.4), (-1e-7, 0.4)])
def test_at_and_near_the_wrist_singularity_solutions_are_found_and_said_singular(wrist, elbow):
    # elbow: |q3| drawn below it, the elbow near stretched (EAIK's flagged branch there can
    # miss by more than a sixth of the reach, and the nearby poses' branches by centimetres:
    # such poses came out UNREACHABLE or said regular)
    ik = ChainIK(UR5, 'tool0')
    oracle = Oracle(UR5, ik.joint_names, 'tool0')
    rng = np.random.default_rng(12 if elbow is None else 21)
    for _ in range(15 if elbow is None else 60):
        q = rng.uniform(-3.0, 3.0, 6)
        if elbow is not None:
            q[2] = rng.uniform(-elbow, elbow)
        q[4] = wrist
        position, quaternion = oracle.pose(q)
        result = ik.solve(position, quaternion)
        assert result.status == IKStatus.SOLVED and result.singular, (list(q), result.message)
        target = placement(position, quaternion)
        for s in result.solutions:
            assert max(oracle.errors(s, target)) <= 1e-9
        # the original's shoulder and wrist 2 (at q5 = 0 axes 2, 3, 4 and 6 are parallel: the
        # continuum through the original moves the others)
        assert any(same(q[[0, 4]], np.array(s)[[0, 4]], 1e-3) for s in result.solutions)


def conditioning(oracle, ik, q) -> float:
    """sigma_min / sigma_max of the oracle's Jacobian of the solved joints at ``q``."""
    solved = [oracle.joints[k] for k, name in enumerate(ik.joint_names)
              if name not in ik.free_joints]
    values = np.linalg.svd(oracle.jacobian(q, solved), compute_uv=False)
    return values[-1] / values[0]


def most_singular(oracle, ik, q, joint):
    """``q`` with ``joint`` where the Jacobian is least well conditioned (grid, golden section)."""
    def ratio(value):
        return conditioning(oracle, ik, np.r_[q[:joint], value, q[joint + 1:]])
    lower, upper = max(ik.limits[joint][0], -math.pi), min(ik.limits[joint][1], math.pi)
    grid = np.linspace(lower, upper, 400)
    best = grid[int(np.argmin([ratio(v) for v in grid]))]
    low, high, golden = best - 0.02, best + 0.02, (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(60):
        a, b = high - golden * (high - low), low + golden * (high - low)
        low, high = (low, b) if ratio(a) < ratio(b) else (a, high)
    return np.r_[q[:joint], 0.5 * (low + high), q[joint + 1:]]


@pytest.mark.parametrize('name, offset', [('panda', 0.0), ('panda', 1e-7), ('kr6', 0.0),
                                          ('kr6', 1e-7)])
def test_shoulder_singularities_are_solved_and_said_singular(name, offset):
    # The Panda at fer_joint2 = 0 (axes 1 and 3 in line; EAIK gives a placeholder branch), the
    # KR 6 with its wrist centre on axis 1 (joint_a2 where the Jacobian is least well
    # conditioned; its idealised chain's branches miss the real one's there): poses of
    # configurations within the limits came out OUT_OF_LIMITS or UNREACHABLE, said regular.
    text, tip, free, base = ARMS[name]
    ik = ChainIK(text, tip, base or '', free)
    oracle = Oracle(text, ik.joint_names, tip, base)
    rng = np.random.default_rng(22)
    lower = np.array([max(lower, -math.pi) for lower, _ in ik.limits])
    upper = np.array([min(upper, math.pi) for _, upper in ik.limits])
    tried = 0
    while tried < 20:
        q = rng.uniform(lower, upper)
        if name == 'panda':
            q[1] = 0.0
        else:
            q = most_singular(oracle, ik, q, 1)
            if conditioning(oracle, ik, q) > 1e-8:
                continue
        q[1] += offset
        if not ((lower <= q) & (q <= upper)).all():
            continue
        tried += 1
        position, quaternion = oracle.pose(q)
        result = ik.solve(position, quaternion, q if free else None)
        assert result.status == IKStatus.SOLVED, (list(q), result.message)
        assert result.singular or conditioning(oracle, ik, q) >= chain_ik.SINGULAR_TOLERANCE
        target = placement(position, quaternion)
        for s in result.solutions:
            assert max(oracle.errors(s, target)) <= 1e-9
        # the original's family: the joints the continuum through it leaves as they are (the
        # Panda's q1 + q3 is fixed there, the KR 6's q1 free with the wrist following it)
        kept = [1, 3, 4, 5] if name == 'panda' else [1, 2]
        assert any(same(q[kept], np.array(s)[kept], 1e-3) for s in result.solutions), list(q)


def test_the_stretched_arm_is_said_singular():
    ik = ChainIK(UR5, 'tool0')
    oracle = Oracle(UR5, ik.joint_names, 'tool0')
    rng = np.random.default_rng(13)
    for _ in range(15):
        q = rng.uniform(-3.0, 3.0, 6)
        q[2] = 0.0
        result = ik.solve(*oracle.pose(q))
        assert result.status == IKStatus.SOLVED and result.singular, list(q)
        # the Jacobian at the original is rank deficient (the oracle's)
        values = np.linalg.svd(oracle.jacobian(q, oracle.joints), compute_uv=False)
        assert values[-1] <= chain_ik.SINGULAR_TOLERANCE * values[0]


@pytest.mark.parametrize('name', ['kr6', 'panda'])
def test_a_configuration_exactly_on_a_limit_is_found_on_it(name):
    text, tip, free, base = ARMS[name]
    ik = ChainIK(text, tip, base or '', free)
    oracle = Oracle(text, ik.joint_names, tip, base)
    rng = np.random.default_rng(14)
    configurations = []
    for k, joint in enumerate(ik.joint_names):
        if joint in free:
            continue
        for end in (0, 1):
            for q in random_configurations(ik, oracle, rng, 2):
                q[k] = ik.limits[k][end]
                configurations.append(q)
    round_trip(ik, oracle, configurations)


@pytest.mark.parametrize('old, new, reason', [
    ('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', r"'elbow_joint'.*not a direction"),
    ('lower="-3.141592653589793" upper="3.141592653589793"', 'lower="1.0" upper="-1.0"',
     r"'elbow_joint'.*lower 1 > upper -1"),
])
def test_a_degenerate_joint_is_refused(old, new, reason):
    with pytest.raises(InvalidDescription, match=reason):
        ChainIK(joint_block_replaced(UR5, 'elbow_joint', old, new), 'tool0')


def test_a_batch_in_chunks_answers_as_one_call():
    ik = ChainIK(UR5, 'tool0')
    oracle = Oracle(UR5, ik.joint_names, 'tool0')
    rng = np.random.default_rng(15)
    poses = np.array([np.concatenate(oracle.pose(q)) for q in rng.uniform(-3, 3, (10, 6))])
    poses[4] = [3.0, 0, 0, 0, 0, 0, 1]                  # none: the next seeded as before it
    whole = ik.solve_batch(poses, [0.1] * 6, follow_path=True)
    chunks = list(ik.iter_solve_batch(poses, [0.1] * 6, follow_path=True, chunk=3))
    assert len(chunks) == 4
    for field in whole._fields:
        assert np.array_equal(np.concatenate([getattr(c, field) for c in chunks]),
                              getattr(whole, field))
