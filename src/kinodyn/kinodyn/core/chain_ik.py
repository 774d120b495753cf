# SPDX-License-Identifier: Apache-2.0
"""
Every inverse-kinematics branch of a serial chain of a URDF, in closed form, checked by FK.

:class:`ChainIK` reads the chain of moving joints from ``base_link`` to ``tip_link`` out of a
URDF and solves pose IK for it: every branch, each one verified by forward kinematics.

- The model: Pinocchio's (``pin.buildModelFromXML``), every joint outside the chain locked at
  0 (``pin.buildReducedModel``), so fingers, mimic pairs and other arms are ignored.
- The geometry the solver needs: each chain joint's axis ``H[i]`` (a unit vector) and the
  offsets ``P`` between points of consecutive axes (``P[0]`` from ``base_link``'s origin to
  the first axis, ``P[n]`` from the last axis to ``tip_link``'s origin), read at q = 0 in
  ``base_link``'s frame from Pinocchio's joint placements (docs/robots.md, section 4).
- The solver: EAIK (subproblem decomposition; Ostermeier et al., RA-L 2025), which recognises
  the chain's kinematic family from ``H`` and ``P`` and returns its closed-form branches. Axes
  that are parallel or that meet to within ``geometry_tolerance`` [rad, m] (real URDFs round
  their angles: ``rpy="1.5708 0 0"``) are first made exactly so, and EAIK is given this
  *idealised* chain (for the real axes it may find a slower, more general family, or none);
  only when the idealised chain has no family is the real one tried. An axis antiparallel to
  an earlier parallel one is given to EAIK turned, its angle negated. An idealisation of more
  than SELF_CHECK_IDEALISED is checked at construction (SELF_CHECK_SAMPLES configurations
  solved from their poses, each found again) and refused when refinement does not undo it.
- The check: every branch EAIK returns is put through the forward kinematics of the real (not
  idealised) chain: Pinocchio's model of it, its joint placements and axes as Pinocchio reads
  them, composed as Pinocchio's ``forwardKinematics`` does by the compiled
  :mod:`kinodyn.core._chain` (with the Jacobian, log6, the refinement and the answer's limits
  and order; BENCHMARKS.md says why; test_chain_compiled.py holds it to Pinocchio's FK,
  Jacobian and log6); one that misses the pose by more than POSITION_TOLERANCE
  [m] or ORIENTATION_TOLERANCE [rad] gets up to NEWTON_STEPS Levenberg-Marquardt /
  Gauss-Newton steps on the real chain, and is reported only if it then passes. EAIK's own
  flag of least-squares branches decides nothing (it flags exact solutions at singular
  poses). The pose is *singular* when the Jacobian of the solved joints at a solution is rank
  deficient (SINGULAR_TOLERANCE) or two solutions merge (MERGING_TOLERANCE); there may be a
  continuum of solutions there. Where EAIK met a degenerate subproblem (a branch it flags
  makes more axes parallel than the chain and the pose's other branches have: a UR wrist at
  q5 = 0, a Panda's shoulder at q2 = 0) or the pose is singular, and a branch was lost
  (flagged, or refined in vain), or where no branch is exact but EAIK's closest misses by no
  more than the idealisation moves (an idealised chain at a singular pose), the branches of
  the pose turned by ±PERTURBATION are refined too (the compiled nearby_needed decides).
- Chains of fewer than six joints (a pose over-determined, EAIK's branches solving a part of
  it): every branch refined, and a Newton search from the SEARCH_ANGLES grid (up to
  SEARCH_JOINTS joints); not proven complete.
- A value beyond a limit by at most LIMIT_SNAP (EAIK's rounding) is put on the limit, the
  branch kept if it still passes the check.
- The answer: as :func:`kinodyn.core.rrp.solve_ik`'s wherever it can be: each angle the
  2π-equivalent within its limits closest to the seed's (else to 0; of two equally close, the
  larger: :func:`kinodyn.core.rrp.angle_within`), a continuous joint unlimited (a ``<limit>`` on it
  is ignored, as URDF says); branches breaking a limit dropped (OUT_OF_LIMITS when all do);
  two branches within DUPLICATE_TOLERANCE (max over joints, modulo 2π) are one; the branches
  ordered by Σ|qᵢ − seedᵢ| (without a seed, Σ|qᵢ|), ties in EAIK's order.
- Chains of more than six joints: ``free_joints`` names joints whose values come from the
  seed (IKFast's free parameters); EAIK solves the rest with those locked.

Refused at construction (:class:`kinodyn.core.urdf.InvalidDescription`, the reason): a tip_link not
below base_link, a prismatic or mimic joint in the chain, fewer than one or more than six
joints left to solve, an axis that is not a unit vector, a lower limit above its upper, axes
of no family EAIK knows, even idealised, and an idealisation refinement does not undo.

Units: SI, angles in rad; quaternions (x, y, z, w). No ROS import: numpy, Pinocchio, EAIK and
the C module ``_chain`` (built with the package).
"""
import math
from typing import NamedTuple, Optional, Sequence, Tuple

from eaik.IK_HP import HPRobot
try:
    from kinodyn.core._chain import Chain
except ImportError as exc:          # (a source tree used without `colcon build`)
    raise ImportError('kinodyn.core._chain, the compiled part of urdf_ik, is not built: run '
                      '`colcon build` (or `make build`) and use the installed package') from exc
from kinodyn.core.chain_geometry import axis_signs, chain_from_xml, idealise
from kinodyn.core.reasons import listed
# rrp's ANGLE_TOLERANCE; the compiled answer follows rrp.angle_within's equivalents and tie rule
from kinodyn.core.rrp import ANGLE_TOLERANCE, HALF_PI, IKStatus, TWO_PI
from kinodyn.core.urdf import InvalidDescription
import numpy as np
import pinocchio as pin

# The FK check: a branch is a solution when its tip is this close to the pose [m] and turned
# from it by at most this angle [rad].
POSITION_TOLERANCE = 1e-9
ORIENTATION_TOLERANCE = 1e-9
# The limits: as rrp_ik's, widened by rrp.ANGLE_TOLERANCE (its answers are exact to
# rounding). EAIK's angles carry its rounding (about 1e-10 rad), so a solution on a limit can
# come out just beyond it: a value beyond a limit by at most LIMIT_SNAP [rad] is put on the
# limit, and the branch kept if it then passes the FK check.
LIMIT_SNAP = 1e-8
# An idealisation larger than this [m, rad] is checked at construction: the FK of
# SELF_CHECK_SAMPLES configurations solved, each found again within SELF_CHECK_TOLERANCE [rad].
SELF_CHECK_IDEALISED = 1e-6
SELF_CHECK_SAMPLES = 32
SELF_CHECK_TOLERANCE = 1e-6
# Two branches closer than this [rad] in every joint, modulo 2π, are one.
DUPLICATE_TOLERANCE = 1e-9
# A quaternion whose norm is off 1 by more than this is refused (INVALID_INPUT).
QUATERNION_TOLERANCE = 1e-6
# A seed value beyond this [rad] is refused (INVALID_INPUT): a continuous joint's answer is
# its value moved by turns to the seed's, which rounds by about 1e-10 rad at 1e6 rad and
# would miss the pose further out.
MAX_SEED = 1e6
# Newton steps on the real chain for a branch that misses the check: an idealised chain's
# branches miss by about the idealisation, which near a singularity (a wrist almost
# stretched) moves the solution by much more. While the miss |log6| is above UNDAMPED
# [m, rad], Levenberg-Marquardt steps: the damping starts at DAMPING, is divided by 10
# after a step that lowers the miss and multiplied by 10 after one that does not (which is
# not taken), within [MIN_DAMPING, MAX_DAMPING]; steps of at most MAX_STEP [rad]. Below it,
# Gauss-Newton steps, which square the error. A refinement that has not halved the miss in
# STALL_STEPS steps is given up.
NEWTON_STEPS = 60
DAMPING = 1e-2
MIN_DAMPING = 1e-6
MAX_DAMPING = 1e6
UNDAMPED = 1e-3
MAX_STEP = 0.5
STALL_STEPS = 20
# The Gauss-Newton step's least squares: singular values at most this fraction of the largest
# count as zero (the minimal step, as numpy.linalg.lstsq's rcond).
LSTSQ_RCOND = 1e-10
# Chains of fewer than six joints: EAIK's branches solve a part of the pose (they can miss
# it by centimetres), so the solutions are searched by the same Newton steps from each of
# them and from every combination of these angles [rad] of the joints (up to
# SEARCH_JOINTS joints; for more, from EAIK's branches only).
SEARCH_ANGLES = (-2.0, 0.0, 2.0)
SEARCH_JOINTS = 4
# Two refined solutions (or found by a search) closer than this [rad] in every joint, modulo
# 2π, are one.
SEARCH_DUPLICATE_TOLERANCE = 1e-6
# A pose is singular where the Jacobian of the solved joints at an exact solution has a
# singular value below this fraction of its largest: there the FK check (1e-9) admits
# solutions about 1e-3 rad apart along the weak direction, of which those reported are some.
SINGULAR_TOLERANCE = 1e-6
# Two distinct solutions closer than this [rad] in every joint are branches that merge there:
# the pose is singular.
MERGING_TOLERANCE = 1e-3
DEFAULT_GEOMETRY_TOLERANCE = 1e-3
MAX_JOINTS = 6
# A URDF axis whose norm is off 1 by more than this is refused (Pinocchio takes it as it is).
AXIS_TOLERANCE = 1e-6
# An angle within its limits and closer than this [rad] (less than pi) to its target is its
# own closest equivalent: angle_within would return it unchanged.
_NEAR = 3.0
# Values of a free joint at which the other joints' family is probed (two unremarkable
# angles, so that a family that holds only at a special value is not taken for one).
_PROBE_ANGLES = (0.4137, -1.1291)
# The nearby poses of a degenerate one: the pose turned about the tip's x and y axes by
# this angle [rad] either way (a UR wrist at q5 = 0 then has |q5| of about it).
PERTURBATION = 1e-3
# Times the chain's reach: how far a nearby pose's branch may miss the pose to be refined,
# and a flagged branch of a pose with no exact one to count as lost (an unreachable pose's
# approximations miss by more; a UR wrist's placeholder at q5 = 0 by its offsets, ~0.18 m).
PERTURB_RADIUS = 0.2
# A nearby pose's branch within this [rad] of a solution found (in every joint) is not refined.
NEAR_FOUND = 0.1
# How far [rad] either way along the Jacobian's most singular direction a double root of the
# idealised chain is refined from (ChainIK._fold_rows): the real chain's two roots there are
# about the square root of the idealisation apart (0.02 rad for 7e-6 on a Panda).
FOLD_STEPS = (0.003, 0.01, 0.03, 0.1)
# Two such stops at one root farther apart than this [rad]: the check's valley is that long,
# J there as near singular as SINGULAR_TOLERANCE says (1e-9 m over 1e-4 rad: ~1e-6 of the
# UR5's largest singular value); the pose is singular.
VALLEY_SINGULAR = 1e-4
_PERTURBATIONS = tuple(pin.SE3(pin.exp3(sign * PERTURBATION * np.eye(3)[axis]), np.zeros(3))
                       for axis in (0, 1) for sign in (1.0, -1.0))
_REVOLUTE = frozenset(f'JointModel{kind}{axis}' for kind in ('R', 'RUB') for axis in 'XYZ') | {
    'JointModelRevoluteUnaligned', 'JointModelRevoluteUnboundedUnaligned'}
FAMILIES_LOOKED_FOR = ('three consecutive axes that meet in one point (a spherical wrist or '
                       "shoulder) or three consecutive parallel axes (as a UR arm's), with the "
                       'other axes in any of the arrangements EAIK solves')


class PoseIKResult(NamedTuple):
    """
    Answer of :meth:`ChainIK.solve`.

    status: SOLVED (at least one solution), UNREACHABLE (no exact solution), OUT_OF_LIMITS
        (exact solutions, each breaking a limit) or INVALID_INPUT.
    solutions: the solutions' joint values, in ``joint_names`` order, ordered by distance to
        the seed. position_error [m], orientation_error [rad]: each one's FK check.
    singular: the pose is singular (e.g. a wrist singularity, or the arm stretched out); there
        may be a continuum of solutions, of which these are some.
    message: the outcome, in words.
    """

    status: IKStatus
    solutions: Tuple[Tuple[float, ...], ...]
    position_error: Tuple[float, ...]
    orientation_error: Tuple[float, ...]
    singular: bool
    message: str


class PoseIKBatch(NamedTuple):
    """
    Answer of :meth:`ChainIK.solve_batch` for N poses, compressed rows.

    status (N,) uint8, count (N,) uint8, singular (N,) bool per pose; positions (M, n),
    position_error (M,), orientation_error (M,) for the M = Σ count solutions, the poses in
    order, each pose's solutions as :meth:`ChainIK.solve` orders them.
    """

    status: np.ndarray
    count: np.ndarray
    singular: np.ndarray
    positions: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray


class ChainIK:
    """
    Pose IK of the chain from ``base_link`` (empty: the URDF's root link) to ``tip_link``.

    ``free_joints``: chain joints whose values the seed gives (for chains of more than six).
    ``geometry_tolerance``: [m, rad], how far axes may be from a family's geometry (see the
    module documentation). Raises :class:`kinodyn.core.urdf.InvalidDescription` (a ValueError)
    saying why a chain is refused, ValueError for a bad free_joints or tolerance.

    Attributes: ``joint_names`` (the chain's joints, base first), ``free_joints``,
    ``continuous`` (per joint), ``limits`` ((lower, upper) per joint; ±inf for a continuous
    one), ``family`` (EAIK's name of the kinematic family), ``idealised`` (the largest change
    the idealisation made, 0.0 when the chain was solved as it is), ``base_link``,
    ``tip_link``, ``robot_name``.
    """

    def __init__(self, description: str, tip_link: str, base_link: str = '',
                 free_joints: Sequence[str] = (),
                 geometry_tolerance: float = DEFAULT_GEOMETRY_TOLERANCE):
        """Build the model and the solver; see the class documentation for the refusals."""
        if not isinstance(description, str) or not description.strip():
            raise InvalidDescription('empty: the URDF of the arm is needed')
        if not tip_link:
            raise InvalidDescription('tip_link is empty: name the link to place')
        if not (math.isfinite(geometry_tolerance) and 0.0 <= geometry_tolerance < 0.1):
            raise ValueError(f'geometry_tolerance must be in [0, 0.1) m or rad, got '
                             f'{geometry_tolerance}')
        root, base, chain = chain_from_xml(description, base_link, tip_link)
        self.base_link, self.tip_link = base, tip_link
        self.joint_names = tuple(name for name, _ in chain)
        free = tuple(free_joints)
        unknown = [name for name in free if name not in self.joint_names]
        if unknown or len(set(free)) != len(free):
            raise ValueError(f'free_joints {listed(free)} must name joints of the chain '
                             f'{listed(self.joint_names)}, each once')
        self.free_joints = tuple(name for name in self.joint_names if name in free)
        solved = len(chain) - len(free)
        if solved < 1 or solved > MAX_JOINTS:
            reason = (f'the chain from {base!r} to {tip_link!r} has {len(chain)} moving '
                      f'joint(s) {listed(self.joint_names, 8)}')
            if free:
                reason += f', {len(free)} of them free'
            # (for more than six, the advice which to free needs the geometry: below)
            count_refusal = (f'{reason}: {solved} to solve, EAIK solves 1 to {MAX_JOINTS}')
            if solved < 1:
                raise InvalidDescription(count_refusal)
        else:
            count_refusal = None
        try:
            full = pin.buildModelFromXML(description)
        except Exception as exc:        # noqa: BLE001 - Pinocchio raises several types
            text = ' '.join(str(exc).split())[:300]
            raise InvalidDescription(f'Pinocchio cannot build a model of the description: '
                                     f'{text}') from None
        self.robot_name = full.name
        locked = [i for i in range(1, full.njoints) if full.names[i] not in self.joint_names]
        model = pin.buildReducedModel(full, locked, pin.neutral(full))
        if tuple(model.names)[1:] != self.joint_names:
            raise InvalidDescription(f'Pinocchio loads the chain as {listed(model.names[1:])}'
                                     f', the URDF has {listed(self.joint_names)}')
        self._model, self._data = model, model.createData()
        joints = [model.joints[i] for i in range(1, model.njoints)]
        for name, joint in zip(self.joint_names, joints):
            if joint.shortname() not in _REVOLUTE:
                raise InvalidDescription(f'joint {name!r}: Pinocchio loads it as '
                                         f'{joint.shortname()}, not a revolute joint')
        self.continuous = tuple(joint.nq == 2 for joint in joints)
        self.n = len(joints)
        self._all_revolute = not any(self.continuous)
        self._idx_q = [joint.idx_q for joint in joints]
        self.limits = tuple(
            (-math.inf, math.inf) if turning else
            (float(model.lowerPositionLimit[j.idx_q]), float(model.upperPositionLimit[j.idx_q]))
            for turning, j in zip(self.continuous, joints))
        for name, (lower, upper) in zip(self.joint_names, self.limits):
            if not lower <= upper:       # (also a NaN limit)
                raise InvalidDescription(f'joint {name!r}: its limits lower {lower:g} > upper '
                                         f'{upper:g} rad leave no angle to it')
        self._free_index = tuple(self.joint_names.index(name) for name in self.free_joints)
        self._solved_index = [k for k in range(self.n) if k not in self._free_index]
        self._tip = model.getFrameId(tip_link)
        data = self._data
        q0 = pin.neutral(model)
        pin.framesForwardKinematics(model, data, q0)
        base_frame = (pin.SE3(data.oMf[model.getFrameId(base)]) if base != root
                      else pin.SE3.Identity())
        self._base = base_frame
        tip0 = base_frame.actInv(data.oMf[self._tip])
        # EAIK's tool frame is the tip's at q = 0: its pose is the tip's turned by this
        self._eaik_tool = pin.SE3(tip0.rotation.T, np.zeros(3))
        # H and P at q = 0 in base_link's frame (docs/robots.md, section 4)
        H, points, self._local_axes = [], [], []
        for i in range(1, model.njoints):
            placement = base_frame.actInv(data.oMi[i])
            axis = model.joints[i].shortname()[-1]
            local = (np.asarray(model.joints[i].extract().axis, dtype=float)
                     if 'Unaligned' in model.joints[i].shortname()
                     else np.eye(3)['XYZ'.index(axis)])
            if not abs(float(np.linalg.norm(local)) - 1.0) <= AXIS_TOLERANCE:
                raise InvalidDescription(
                    f'joint {model.names[i]!r}: its axis {local.tolist()} is not a direction '
                    '(a URDF axis is a unit vector; Pinocchio does not normalise it)')
            H.append(placement.rotation @ local)
            self._local_axes.append(local)
            points.append(placement.translation.copy())
        H = np.array(H)
        points.append(tip0.translation.copy())
        P = np.diff(np.vstack([np.zeros(3), points]), axis=0)
        self.H, self.P = H, P
        self.geometry_tolerance = float(geometry_tolerance)
        self.idealised = 0.0
        # The idealised chain first: a family EAIK finds for the real axes through their
        # near relations can be a slower, more general one (a spherical wrist after three
        # general axes, solved by a one-dimensional search, where two axes are parallel to
        # within 4e-6 rad and a closed form applies).
        # EAIK misses the branches of parallel axes that point opposite ways (a UR arm's
        # elbow written with xyz="0 0 -1"): such an axis is given to it turned, with its
        # angle negated (the same joint), SIGNS per joint.
        self._signs = axis_signs(H, geometry_tolerance)
        solver_h, solver_p, self.idealised = idealise(H * self._signs[:, np.newaxis], P,
                                                      geometry_tolerance)
        if count_refusal is not None:
            raise InvalidDescription(count_refusal + self._free_joint_advice(solver_h, solver_p))
        probe = self._solver(solver_h, solver_p, self._probe_values())
        if not probe.hasKnownDecomposition() and self.idealised > 0.0:
            solver_h, solver_p, self.idealised = H * self._signs[:, np.newaxis], P, 0.0
            probe = self._solver(H, P, self._probe_values())
        if not probe.hasKnownDecomposition():
            reason = (f'no known decomposition for the {solved} axes from {base!r} to '
                      f'{tip_link!r}: EAIK looked for {FAMILIES_LOOKED_FOR}, within '
                      f'geometry_tolerance {geometry_tolerance:g} m, rad '
                      f'({probe.getKinematicFamily()})')
            if free:
                reason += (f', with free_joints {listed(self.free_joints)}'
                           + self._free_joint_advice(H, P))
            raise InvalidDescription(reason)
        self.family = probe.getKinematicFamily()
        # How far [m, rad] a branch may miss for a change of the axes by ``moved`` [rad, m]:
        # EAIK's rounding, plus what the change may move over the chain's reach.
        reach = float(np.linalg.norm(P, axis=1).sum())
        self._reach = reach
        missed_by = self._missed_by
        # A branch is refined within what the idealisation may move (EAIK's own family tests
        # are looser than exact, so at least geometry_tolerance's)
        self._refine_radius = missed_by(max(self.idealised, geometry_tolerance))
        self._solver_h, self._solver_p = solver_h, solver_p
        # Chains of fewer than six solved joints: every branch refined, and a search
        # (SEARCH_ANGLES); rows of the solved joints' starting values.
        # EAIK's branches at a singular pose can miss by centimetres (_perturbed)
        self._perturb_radius = PERTURB_RADIUS * reach
        # How far [m] EAIK's closest branch may miss for nearby poses to be tried when none is
        # exact: what the idealisation moves (a pose just out of reach misses by more)
        self._idealised_radius = missed_by(self.idealised)
        self._search_starts = None
        self._nudge = np.zeros(self.n)
        self._nudge[self._solved_index] = PERTURBATION * (-1.0) ** np.arange(solved)
        if solved < MAX_JOINTS:
            self._refine_radius = math.inf
            if solved <= SEARCH_JOINTS:
                grid = np.meshgrid(*[SEARCH_ANGLES] * solved, indexing='ij')
                self._search_starts = np.stack([axis.ravel() for axis in grid], axis=1)
        self._chain = self._compiled_chain()
        self._pose_buffers = (np.empty((4, 4)), np.empty((4, 4)))    # (EAIK's pose, the goal)
        # Pairs of parallel axes at two unremarkable configurations: the chain's own (a UR's
        # three, a spherical wrist's none); a branch with more has met a degenerate subproblem.
        self._parallel_pairs = min(self._chain.parallel_axes(np.full(self.n, angle))
                                   for angle in _PROBE_ANGLES)
        self._robot = probe if not self.free_joints else None
        if self.idealised > SELF_CHECK_IDEALISED:
            self._self_check()

    # ----------------------------------------------------------------------------------------

    def _self_check(self) -> None:
        """
        Refuse an idealisation that refinement does not undo (InvalidDescription).

        The chain's FK at SELF_CHECK_SAMPLES configurations (fixed, within the limits) is
        solved; each configuration must be among the answers (within SELF_CHECK_TOLERANCE,
        modulo 2π) unless its pose is singular.
        """
        rng = np.random.default_rng(0)
        lower = np.maximum([lower for lower, _ in self.limits], -math.pi)
        upper = np.minimum([upper for _, upper in self.limits], math.pi)
        missed = 0
        for _ in range(SELF_CHECK_SAMPLES):
            q = lower + (upper - lower) * rng.random(self.n)
            result = self.solve(*self.forward_kinematics(q), q.tolist())
            if not result.singular and not any(
                    _same(solution, q, SELF_CHECK_TOLERANCE) for solution in result.solutions):
                missed += 1
        if missed:
            raise InvalidDescription(
                f'geometry_tolerance {self.geometry_tolerance:g} m, rad idealises the chain by '
                f'{self.idealised:.3g}, more than the refinement on the real chain recovers: '
                f'{missed} of {SELF_CHECK_SAMPLES} sample configurations are not found from '
                'their poses; a smaller geometry_tolerance solves the real chain more closely')

    def _compiled_chain(self) -> Chain:
        """
        Return the chain's compiled FK check, refinement and answer (:mod:`kinodyn.core._chain`).

        Pinocchio's model of the chain as it is (each joint's parent the one before it): each
        joint's placement and axis, the tip frame's placement; the limits and constants here.
        """
        model = self._model
        if any(model.parents[i] != i - 1 for i in range(1, model.njoints)) or (
                model.frames[self._tip].parentJoint != model.njoints - 1):
            raise InvalidDescription('Pinocchio loads the chain with a branch in it: the joints '
                                     f'{listed(model.names[1:])} do not follow one another')
        placements = np.array([model.jointPlacements[i].homogeneous
                               for i in range(1, model.njoints)])
        constants = {name: float(globals()[name]) for name in (
            'QUATERNION_TOLERANCE', 'POSITION_TOLERANCE', 'ORIENTATION_TOLERANCE',
            'NEWTON_STEPS', 'DAMPING', 'MIN_DAMPING', 'MAX_DAMPING', 'UNDAMPED', 'MAX_STEP',
            'STALL_STEPS', 'LSTSQ_RCOND', 'SINGULAR_TOLERANCE', 'SEARCH_DUPLICATE_TOLERANCE',
            'DUPLICATE_TOLERANCE', 'MERGING_TOLERANCE', 'LIMIT_SNAP')}
        constants.update(refine_radius=self._refine_radius, perturb_radius=self._perturb_radius,
                         idealised_radius=self._idealised_radius,
                         NEAR=_NEAR)
        return Chain(placements, np.array(self._local_axes, dtype=float),
                     model.frames[self._tip].placement.homogeneous, self._base.homogeneous,
                     self._eaik_tool.homogeneous, list(self._solved_index),
                     self._signs.tolist(), [float(c) for c in self.continuous],
                     [value for pair in self.limits for value in pair],
                     # the limits the checks use, widened as rrp_ik's (a value on a limit
                     # stays within)
                     [value for lower, upper in self.limits
                      for value in (lower - ANGLE_TOLERANCE, upper + ANGLE_TOLERANCE)],
                     list(self._free_index), constants)

    def with_own_data(self) -> 'ChainIK':
        """Return this solver with Pinocchio data of its own (for another thread)."""
        twin = object.__new__(ChainIK)
        twin.__dict__.update(self.__dict__)
        twin._data = self._model.createData()
        twin._pose_buffers = (np.empty((4, 4)), np.empty((4, 4)))
        return twin

    def _probe_values(self) -> Sequence[float]:
        return [_PROBE_ANGLES[k % 2] for k in range(len(self._free_index))]

    def _solver(self, H, P, free_values: Sequence[float]) -> HPRobot:
        """Return EAIK's robot for ``H``, ``P``, the free joints locked at ``free_values``."""
        return HPRobot(H, P, fixed_axes=[(k, float(self._signs[k]) * float(value))
                                         for k, value in zip(self._free_index, free_values)])

    def _free_joint_advice(self, H, P) -> str:
        """Say which single joints, given as free, would leave a chain EAIK solves."""
        if len(self.joint_names) != MAX_JOINTS + 1:
            return (f'; name {len(self.joint_names) - MAX_JOINTS} of them in free_joints, '
                    'so that at most six are solved')
        good = _single_free_joints(self.joint_names, H * self._signs[:, np.newaxis], P)
        if not good:
            return '; and no single free joint of the chain leaves six that EAIK solves'
        return (f'; a closed form: name one of {listed(good, 7)} in free_joints (its value '
                'then comes from the seed)')

    # ----------------------------------------------------------------------------------------
    # Forward kinematics and the check
    # ----------------------------------------------------------------------------------------

    def _configuration(self, q) -> np.ndarray:
        """Pinocchio's configuration of the joint angles ``q`` (chain order)."""
        if self._all_revolute:
            return np.asarray(q, dtype=float)
        out = np.empty(self._model.nq)
        for value, turning, index in zip(q, self.continuous, self._idx_q):
            if turning:
                out[index] = math.cos(value)
                out[index + 1] = math.sin(value)
            else:
                out[index] = value
        return out

    def _tip_placement(self, q) -> pin.SE3:
        """Return the tip's placement in the root link's frame at joint angles ``q``."""
        config = self._configuration(q)
        pin.forwardKinematics(self._model, self._data, config)
        return pin.updateFramePlacement(self._model, self._data, self._tip)

    def forward_kinematics(self, q: Sequence[float]):
        """
        Return (position (3,) [m], quaternion (x, y, z, w)) of tip_link in base_link's frame.

        ``q``: the chain's joint angles [rad] in ``joint_names`` order (ValueError unless n
        finite values).
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,) or not np.isfinite(q).all():
            raise ValueError(f'forward kinematics needs {self.n} finite joint angles '
                             f'{listed(self.joint_names, 7)}, got {q.tolist()!r:.200}')
        placement = self._base.actInv(self._tip_placement(q))
        # (the quaternion kept in a name: coeffs() is a view of it, not a copy)
        quaternion = pin.Quaternion(placement.rotation)
        return placement.translation.copy(), quaternion.coeffs().copy()

    # ----------------------------------------------------------------------------------------
    # Inverse kinematics
    # ----------------------------------------------------------------------------------------

    def invalid_pose(self, position, quaternion) -> Optional[str]:
        """Return why a pose is refused (non-finite, quaternion norm off 1), or None."""
        # (as float64, as the compiled check: a float16 quaternion's norm rounds to 1 in float16)
        values = [float(v) for v in (*position, *quaternion)]
        if not all(math.isfinite(v) for v in values):
            return f'the pose holds a non-finite value: {values!r:.200}'
        norm = math.sqrt(sum(v * v for v in values[3:]))
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            return (f'the orientation quaternion has norm {norm:.9g}, not 1 (within '
                    f'{QUATERNION_TOLERANCE:g})')
        return None

    def invalid_seed(self, seed) -> Optional[str]:
        """Return why a seed (None or n joint values) is refused, or None."""
        if seed is None:
            if self.free_joints:
                return (f'a seed is required: it gives the free joints '
                        f'{listed(self.free_joints)} their values')
            return None
        if len(seed) != self.n or not all(math.isfinite(v) for v in seed):
            return (f'the seed must be {self.n} finite joint values, got '
                    f'{list(seed)!r:.200}')
        if not all(abs(v) <= MAX_SEED for v in seed):
            return (f'the seed must be within ±{MAX_SEED:g} rad in every joint, got '
                    f'{list(seed)!r:.200}')
        return None

    def _eaik_pose(self, target_base: pin.SE3) -> np.ndarray:
        """Return EAIK's pose for a tip pose in base_link (its tool frame: the tip's at q = 0)."""
        return (target_base * self._eaik_tool).homogeneous

    def _missed_by(self, moved: float) -> float:
        """
        How far [m, rad] a branch may miss for a change of the axes by ``moved`` [rad, m].

        EAIK's rounding, plus what the change may move over the chain's reach.
        """
        return 1e-6 + 10.0 * moved * (1.0 + self._reach)

    def _robot_for(self, seed) -> Tuple[HPRobot, float]:
        """
        Return EAIK's robot for ``seed``'s free joint values, and how far [rad] it locks them off.

        EAIK cannot build a locked chain within its own tolerances of a degenerate one (a
        Panda's fer_joint6 at 1e-13 to 3e-5 rad, where axes 5 and 7 are all but parallel:
        "Intersection point can't be calculated for two parallel axes!"). The free joints are
        then locked at the degenerate geometry itself, idealised as the axes are: each at its
        multiple of π/2 when within geometry_tolerance of it; else geometry_tolerance away. The
        branches are refined back to the seed's values (:meth:`_at_seed`). RuntimeError when
        EAIK fails at each.
        """
        if self._robot is not None:
            return self._robot, 0.0
        values = [seed[k] for k in self._free_index]
        tolerance = self.geometry_tolerance
        right_angles = [HALF_PI * round(value / HALF_PI) for value in values]
        candidates = [values]
        if tolerance:
            if all(abs(value - ideal) <= tolerance for value, ideal in zip(values, right_angles)):
                candidates.append(right_angles)
            candidates += [[value + tolerance for value in values],
                           [value - tolerance for value in values]]
        for locked in candidates:
            try:
                return self._solver(self._solver_h, self._solver_p, locked), max(
                    abs(a - b) for a, b in zip(locked, values))
            except RuntimeError as exc:
                failure = exc
        raise RuntimeError(f'EAIK cannot solve the chain with {listed(self.free_joints)} at '
                           f'{values} rad (nor idealised within geometry_tolerance): {failure}')

    def _at_seed(self, branches: np.ndarray, seed) -> np.ndarray:
        """Return EAIK's ``branches`` (its signs) with the free joints at the seed's values."""
        branches = np.array(branches)
        for k in self._free_index:
            branches[:, k] = self._signs[k] * seed[k]
        return branches

    def solve(self, position: Sequence[float], quaternion: Sequence[float],
              seed: Optional[Sequence[float]] = None) -> PoseIKResult:
        """
        Return every solution that puts tip_link at the pose, in base_link's frame.

        ``position`` [m], ``quaternion`` (x, y, z, w) of unit norm; ``seed``: None or the
        chain's n joint values [rad] (required with free joints). Never raises for float input.
        """
        eaik, goal = self._pose_buffers
        reason = ((None if self._chain.pose(position, quaternion, eaik, goal) else
                   self.invalid_pose(position, quaternion) or 'the pose is refused')
                  or self.invalid_seed(seed))
        if reason:
            return PoseIKResult(IKStatus.INVALID_INPUT, (), (), (), False, reason)
        try:
            robot, moved = self._robot_for(seed)
        except RuntimeError as exc:
            return PoseIKResult(IKStatus.INVALID_INPUT, (), (), (), False, str(exc))
        solution = robot.IK(eaik)
        branches = self._at_seed(solution.Q, seed) if moved else solution.Q
        return self._answer(branches, solution.is_LS, goal, seed, moved)

    def _answer(self, branches, flagged, goal: np.ndarray, seed,
                moved: float = 0.0) -> PoseIKResult:
        """
        Return the checked, limited, ordered answer for EAIK's ``branches`` at ``goal``.

        ``branches``: EAIK's (B, n) angles (before the axis signs), ``flagged`` its B
        least-squares flags; ``goal``: the pose in the root link's frame (4x4 homogeneous).
        Each branch is checked; one that misses is refined only when its tip is near (at a
        singular pose EAIK can return branches with the position exact and the orientation far
        off, e.g. a UR wrist's q6 = 0 where only q4 + q6 is fixed); the singularity test runs
        on every pose (EAIK does not flag every branch near a singularity, |q5| = 1e-6).
        """
        folds = self._fold_rows(branches, flagged, goal, seed, max(self.idealised, moved))
        if self._search_starts is None and not folds:
            # the whole answer in one compiled call, unless nearby poses are needed (below)
            answer = self._chain.answer(branches, flagged, goal, seed, self._parallel_pairs)
            if answer is not None:
                return self._unreachable(answer[0]) if len(answer) == 1 else self._result(
                    *answer)
        exact, errors, closest, nearby, singular = self._chain.first(branches, flagged, goal,
                                                                     self._parallel_pairs)
        if self._search_starts is not None:
            self._search(exact, errors, goal, seed)
        elif nearby or folds:
            if nearby:
                # A branch lost at a singular pose, or where EAIK met a degenerate subproblem:
                # two axes made parallel (a UR wrist at q5 = 0, also at a regular pose nearby:
                # its branches there can miss by centimetres; a Panda's shoulder at q2 = 0,
                # where EAIK gives a placeholder); or no exact branch, EAIK's closest within
                # what the idealisation moves (its branches at a singular pose): the branches
                # of nearby poses, refined here.
                # (An elbow out of reach is singular too, but makes no axes parallel.)
                self._perturbed(exact, errors, goal, seed)
            for q in folds:
                singular = self._split_fold(exact, errors, q, goal) or singular
            singular = singular or (bool(exact) and self._chain.singular(np.array(exact)))
        if not exact:
            return self._unreachable(closest)
        # limits (a value beyond one by LIMIT_SNAP put on it), free joints, duplicates, merging
        # branches (the arm stretched out: the elbow's two a few 1e-5 rad apart) singular too,
        # 2π-equivalents, order
        return self._result(*self._chain.finish(exact, errors, goal, seed, singular))

    @staticmethod
    def _unreachable(closest) -> PoseIKResult:
        if closest is None:
            message = 'unreachable: EAIK finds no branch for the pose'
        else:
            message = (f"unreachable: no exact solution (the closest of EAIK's "
                       f'approximations misses by {closest[0]:.3g} m, {closest[1]:.3g} rad)')
        return PoseIKResult(IKStatus.UNREACHABLE, (), (), (), False, message)

    def _result(self, solutions, position_error, orientation_error, singular, broken,
                count) -> PoseIKResult:
        """Return the answer of the compiled last stage (``count``: branches after duplicates)."""
        status = IKStatus.SOLVED if solutions else IKStatus.OUT_OF_LIMITS
        message = f'{len(solutions)} solution(s)' if solutions else 'out of limits'
        if broken:
            message += (f'; {len(broken)} of {count} branch(es) break a joint limit: '
                        + self._broken(broken))
        if singular:
            message += ('; the pose is singular: there may be a continuum of solutions, of '
                        'which these are some')
        return PoseIKResult(status, solutions, position_error, orientation_error, singular,
                            message)

    def _perturbed(self, exact, errors, goal: np.ndarray, seed) -> None:
        """Add to ``exact`` the solutions Newton finds from EAIK's branches of nearby poses."""
        robot = self._robot_for(seed)[0]        # (the free joints set to the seed's below)
        target_base = self._base.actInv(pin.SE3(goal))
        for turn in _PERTURBATIONS:
            nearby = robot.IK(self._eaik_pose(target_base * turn))
            for q in np.ascontiguousarray(nearby.Q * self._signs):
                if self.free_joints:
                    q[list(self._free_index)] = [seed[k] for k in self._free_index]
                # (one near a solution found would be refined onto it)
                if not self._chain.check(q, goal)[0][0] <= self._perturb_radius or any(
                        _same(q, other, NEAR_FOUND) for other in exact):
                    continue
                # (a branch on another singularity, e.g. the elbow stretched, cannot leave it
                # by Newton steps: then from a point PERTURBATION away in every joint)
                found = self._chain.refine(q, goal)
                if found is None:
                    found = self._chain.refine(q + self._nudge, goal)
                self._add_found(exact, errors, found)

    def _fold_rows(self, branches, flagged, goal: np.ndarray, seed, idealised: float) -> list:
        """
        Return EAIK's flagged branches that miss by no more than the idealisation moves.

        ``idealised`` [m, rad]: how far the chain EAIK solved is from the real one (its axes,
        and free joints locked off the seed's values).

        Such a branch is a double root of the idealised chain: two of its branches meeting at
        a fold of its workspace, where EAIK gives their least-squares point. The real chain's
        two roots lie on either side of it (:meth:`_split_fold`); Newton from the double root
        reaches one of them or neither. None for a chain solved as it is (an idealisation
        within the FK check moves no solution out of it) or with a search (short chains).
        """
        if idealised < POSITION_TOLERANCE or self._search_starts is not None or not any(
                flagged):
            return []
        rows = np.ascontiguousarray(np.asarray(branches)[np.asarray(flagged, bool)]
                                    * self._signs)
        if self.free_joints:
            rows[:, list(self._free_index)] = [seed[k] for k in self._free_index]
        radius = self._missed_by(idealised)
        return [q for q in rows if max(self._chain.check(q, goal)[0]) <= radius]

    def _split_fold(self, exact, errors, q: np.ndarray, goal: np.ndarray) -> bool:
        """
        Add the solutions Newton finds from FOLD_STEPS either way along J's null direction.

        Near a fold J is nearly singular, and Newton stops anywhere in a thin valley of the
        check around a root (1e-6 to 1e-4 rad apart from two starts): a solution within
        NEAR_FOUND of one found is that one when the point halfway between them passes the
        check too (between the fold's two roots it misses by about the idealisation). Returns
        whether such a stop, not kept, is singular itself (the arm within the check of a
        singularity there, e.g. the elbow 1e-6 rad from stretched): the pose is then singular.
        """
        direction = np.zeros(self.n)
        direction[self._solved_index] = np.linalg.svd(np.array(self._chain.jacobian(q)))[2][-1]
        singular = False
        for step in FOLD_STEPS:
            for start in (q + step * direction, q - step * direction):
                found = self._chain.refine(start, goal)
                if found is None:
                    continue
                same = [other for other in exact if _same(found[0], other, NEAR_FOUND)
                        and self._passes(other + _wrapped(np.subtract(found[0], other)) / 2.0,
                                         goal)]
                if same:
                    singular = singular or not _same(found[0], same[0], VALLEY_SINGULAR) or (
                        self._chain.singular(np.array([found[0]])))
                else:
                    exact.append(found[0])
                    errors.append(found[1])
        return singular

    def _passes(self, q: np.ndarray, goal: np.ndarray) -> bool:
        """Whether ``q`` puts the tip on ``goal`` within the FK check."""
        position, orientation = self._chain.check(np.ascontiguousarray(q, dtype=float), goal)[0]
        return position <= POSITION_TOLERANCE and orientation <= ORIENTATION_TOLERANCE

    def _add_found(self, exact, errors, found) -> None:
        """Add a refined solution (or None) unless it is one of ``exact`` already."""
        # (Newton's solutions from two starts agree to about the check, not to the bit)
        if found is not None and not any(
                _same(found[0], other, SEARCH_DUPLICATE_TOLERANCE) for other in exact):
            exact.append(found[0])
            errors.append(found[1])

    def _search(self, exact, errors, goal: np.ndarray, seed) -> None:
        """Add to ``exact`` the solutions Newton finds from the search starts (a short chain)."""
        start = np.zeros(self.n)
        if self.free_joints:
            start[list(self._free_index)] = [seed[k] for k in self._free_index]
        for values in self._search_starts:
            start[self._solved_index] = values
            self._add_found(exact, errors, self._chain.refine(start, goal))

    def _broken(self, broken) -> str:
        # (digits enough to show how far beyond a limit a value is)
        parts = [f'branch {index + 1}: {self.joint_names[j]} = {value:.12g} rad outside '
                 f'[{self.limits[j][0]:.12g}, {self.limits[j][1]:.12g}]'
                 for index, j, value in broken]
        shown = '; '.join(parts[:5])
        return shown + (f'; ... and {len(parts) - 5} more' if len(parts) > 5 else '')

    def solve_batch(self, poses, seed: Optional[Sequence[float]] = None,
                    follow_path: bool = False, threads: int = 2) -> PoseIKBatch:
        """
        Solve N poses: ``poses`` (N, 7) rows x y z qx qy qz qw; as :meth:`solve` each.

        ``seed``: None or n joint values for every pose (ValueError when invalid); with
        ``follow_path`` pose i is seeded by the first solution of the last earlier pose that
        has one (the poses before any by ``seed``). EAIK solves the valid poses in one call
        on ``threads`` threads; the checks run here.
        """
        poses = np.asarray(poses, dtype=float).reshape(-1, 7)
        reason = self.invalid_seed(seed)
        if reason:
            raise ValueError(reason)
        count = len(poses)
        status = np.zeros(count, np.uint8)
        counts = np.zeros(count, np.uint8)
        singular = np.zeros(count, bool)
        valid = np.empty(count, bool)
        eaik, goals = np.empty((count, 4, 4)), np.empty((count, 4, 4))
        self._chain.poses(np.ascontiguousarray(poses), eaik, goals, valid)
        status[~valid] = IKStatus.INVALID_INPUT
        eaik_poses = list(eaik[valid])
        answers, moved = [], 0.0
        if eaik_poses:
            try:
                robot, moved = self._robot_for(seed)
                answers = robot.IK_batched(eaik_poses, threads)
            except RuntimeError:                # (solve says why, pose by pose)
                status[valid] = IKStatus.INVALID_INPUT
        positions, position_error, orientation_error = [], [], []
        current = None if seed is None else list(seed)
        for index, goal, answer in zip(np.flatnonzero(valid), goals[valid], answers):
            branches = self._at_seed(answer.Q, seed) if moved else answer.Q
            result = self._answer(branches, answer.is_LS, goal, current, moved)
            status[index] = result.status
            counts[index] = len(result.solutions)
            singular[index] = result.singular
            positions += result.solutions
            position_error += result.position_error
            orientation_error += result.orientation_error
            if follow_path and result.solutions:
                current = result.solutions[0]
        return PoseIKBatch(status, counts, singular,
                           np.array(positions, dtype=float).reshape(-1, self.n),
                           np.array(position_error, dtype=float),
                           np.array(orientation_error, dtype=float))

    def iter_solve_batch(self, poses, seed: Optional[Sequence[float]] = None,
                         follow_path: bool = False, chunk: int = 500, threads: int = 2):
        """
        Yield the :class:`PoseIKBatch` of each ``chunk`` poses of ``poses`` in turn.

        The same answers as :meth:`solve_batch` of all of them (with ``follow_path`` each
        chunk is seeded by the last solution of the ones before), so that a caller can stop
        between two chunks.
        """
        poses = np.asarray(poses, dtype=float).reshape(-1, 7)
        current = seed
        for start in range(0, len(poses), chunk):
            answer = self.solve_batch(poses[start:start + chunk], current, follow_path, threads)
            if follow_path and len(answer.positions):
                # the first solution of the chunk's last pose with one
                last = int(np.flatnonzero(answer.count)[-1])
                current = answer.positions[int(answer.count[:last].sum())].tolist()
            yield answer


def _single_free_joints(names, H, P) -> Tuple[str, ...]:
    """Return the joints of a 7-joint chain that, locked alone, leave six EAIK solves."""
    return tuple(name for k, name in enumerate(names)
                 if all(HPRobot(H, P, fixed_axes=[(k, angle)]).hasKnownDecomposition()
                        for angle in _PROBE_ANGLES))


def _wrapped(difference: np.ndarray) -> np.ndarray:
    """Return each angle difference [rad] as its equivalent in [-π, π)."""
    return np.remainder(difference + math.pi, TWO_PI) - math.pi


def _same(a, b, tolerance: float = DUPLICATE_TOLERANCE) -> bool:
    """Whether two branches are within ``tolerance`` [rad] in every joint, modulo 2π."""
    for u, v in zip(a, b):
        if not abs((u - v + math.pi) % TWO_PI - math.pi) <= tolerance:     # (NaN: not)
            return False
    return True
