# SPDX-License-Identifier: Apache-2.0
"""
Inverse dynamics of any fixed-base arm from its URDF, computed with Pinocchio.

:class:`RigidBodyArm` builds Pinocchio's model of a URDF (``pin.buildModelFromXML``, no root
joint: the root link is fixed) and evaluates, for states given in the order of its
``joint_names``,

    τ = M(q) q̈ + C(q, q̇) q̇ + G(q),

with M from the composite-rigid-body algorithm (``crba``, its lower triangle filled from the
upper one; for mimic joints see below), C q̇ + G from ``nonLinearEffects`` (recursive
Newton-Euler with q̈ = 0), G from ``computeGeneralizedGravity``; τ of one state is assembled
as M q̈ + nle from these, τ of many states (:meth:`RigidBodyArm.inverse_dynamics_batch`) comes
from ``rnea``. Pinocchio's conventions where a user meets them:

- ``velocity_effort`` is C(q, q̇) q̇ = nle(q, q̇) − G(q), Pinocchio's non-linear effects
  without gravity (for the PPR arm, ``ppr.velocity_effort``'s C(q) q̇²);
- the potential energy is P = −Σ m_i g · c_i over the links, with c_i the centre of mass in
  the root link's frame: zero when every centre of mass is at the root link's origin
  (``computePotentialEnergy``); the kinetic energy is ½ q̇ᵀ M q̇;
- ``gravity`` is the acceleration of gravity in the root link's frame [m/s²], (0, 0, −9.81)
  by default (REP 103: z up).

Joints: revolute, continuous and prismatic, each one degree of freedom; fixed joints are folded
into their parent link (Pinocchio merges the inertias). A continuous joint's value is its
angle, as in a JointState; Pinocchio represents it as (cos θ, sin θ), which this module
converts. Floating and planar joints are refused (:func:`kinodyn.core.urdf.arm_joints`).
The default joint order is Pinocchio's model order: depth-first from the root (``model.names``
without ``universe``), without the mimic joints; ``joint_names`` may give any permutation of the
independent moving joints instead.

Mimic joints (``<mimic joint multiplier offset>``, e.g. the second finger of a parallel
gripper) are modelled as Pinocchio 4 does (``buildModelFromXML(..., mimic=True)``): a mimic
joint follows its primary, q = multiplier · q_primary + offset, so it is no degree of freedom:
it is not in ``joint_names`` (naming it there is refused) and a state gives only the independent
joints. M, C q̇, G and τ are those of the independent joints, the primary's effort being the
generalized force of the pair (Jᵀ τ of the joints it moves). Pinocchio 4.1 refuses ``aba``,
``computeMinverse`` and its energy functions on such a model, and its ``crba`` there is wrong on
some trees: M comes from ``crba`` where it agrees with the columns of ``rnea`` without
gravity (M e_j = rnea(q, 0, e_j)) at start-up, else from those columns; the kinetic
energy is ½ q̇ᵀ M q̇ (as for every arm here), the potential energy −m g · c from the arm's
centre of mass (``centerOfMass``), and the forward dynamics a solve of M q̈ = τ − nle.

Units: SI; angles in rad. No ROS import here: only numpy, Pinocchio and :mod:`kinodyn.core.urdf`.

Examples
--------
>>> from kinodyn.core import ppr, urdf_writer
>>> arm = RigidBodyArm(urdf_writer.ppr_urdf(ppr.PPRParams(2.0, 1.5, 0.5, 0.4)))
>>> arm.joint_names, arm.continuous
(('d1', 'd2', 'theta3'), (False, False, True))
>>> [round(float(v), 9) for v in arm.dynamics_terms([0.0] * 3, [0.0] * 3, [0.0] * 3).effort]
[0.0, 19.62, 1.962]

"""
import math
import operator
from typing import Dict, NamedTuple, Optional, Sequence, Tuple

from kinodyn.core import ppr, urdf
from kinodyn.core.reasons import listed, not_a_permutation
import numpy as np
import pinocchio as pin

DEFAULT_GRAVITY = (0.0, 0.0, -9.81)

# Pinocchio's joint models of one degree of freedom that a URDF's revolute, continuous
# (the RUB ones: revolute unbounded, nq = 2) and prismatic joints load as.
_ONE_AXIS_JOINTS = frozenset(
    [f'JointModel{kind}{axis}' for kind in ('R', 'RUB', 'P') for axis in 'XYZ']
    + ['JointModelRevoluteUnaligned', 'JointModelRevoluteUnboundedUnaligned',
       'JointModelPrismaticUnaligned'])

_MIMIC_JOINT = 'JointModelMimic'

# Configurations at which crba is compared with rnea on a model with mimic joints (_mass).
CRBA_SAMPLES = 3


# A reason quotes at most this much of another library's message.
_MAX_QUOTED = 300


class DynamicsTerms(NamedTuple):
    """
    Everything the dynamics gives at one state, in the arm's joint order, as tuples of floats.

    effort: τ = M q̈ + C q̇ + G, n values. mass_matrix: M(q), n·n values row-major.
    velocity_effort: C(q, q̇) q̇ = nle − G, n values. gravity_effort: G(q), n values.
    kinetic_energy K, potential_energy P (zero at the root link's origin), lagrangian L = K − P
    [J]. The fields are those of :class:`kinodyn.core.ppr.DynamicsTerms`.
    """

    effort: Tuple[float, ...]
    mass_matrix: Tuple[float, ...]
    velocity_effort: Tuple[float, ...]
    gravity_effort: Tuple[float, ...]
    kinetic_energy: float
    potential_energy: float
    lagrangian: float

    non_finite = ppr.DynamicsTerms.non_finite      # the names of the terms not finite, or ()


def check_gravity(gravity) -> np.ndarray:
    """Return ``gravity`` as a float array of 3, or ValueError unless it is 3 finite numbers."""
    try:        # a list, a tuple, a numpy array, the array.array of a ROS parameter
        values = None if isinstance(gravity, (str, bytes)) else list(gravity)
    except TypeError:
        values = None
    if (values is None or len(values) != 3
            or not all(isinstance(v, (int, float, np.integer, np.floating))
                       and not isinstance(v, bool) and math.isfinite(v) for v in values)):
        raise ValueError(f"gravity must be 3 finite numbers [m/s^2] in the root link's frame, "
                         f'got {gravity!r}')
    return np.array(values, dtype=float)


def _check_inertias(model, joints: Sequence[urdf.ArmJoint]) -> None:
    """
    Refuse a model whose bodies' inertias are not the description's as read here.

    urdfdom, Pinocchio's URDF reader, drops an <inertial> (or its tensor) that it cannot read
    without failing: a literal tab or line break in a number, which the XML parser here reads
    as a space, leaves the link with no mass in Pinocchio's model. Mass and principal moments
    per joint's body (frame-free: the same for any placement of its frame).
    """
    for joint in joints:
        name, mass, moments = joint.name, joint.body_mass, np.array(joint.body_moments)
        theirs = model.inertias[model.getJointId(name)]
        their_moments = np.linalg.eigvalsh(theirs.inertia)
        scale = max(1.0, mass, float(np.abs(moments).max()))
        if not (abs(float(theirs.mass) - mass) <= 1e-9 * scale
                and np.allclose(their_moments, moments, rtol=0.0, atol=1e-9 * scale)):
            raise urdf.InvalidDescription(
                f'joint {name!r}: the links it moves weigh {mass:.6g} kg (principal moments '
                f'{_moments(moments)} kg.m^2) as read here, {float(theirs.mass):.6g} kg '
                f"({_moments(their_moments)}) in Pinocchio's model: urdfdom, its URDF reader, "
                'could not read an <inertial> there (its message on stderr says which; a tab or '
                'line break inside a number is one)')


def _moments(values) -> str:
    return '[' + ', '.join(f'{float(v):.6g}' for v in values) + ']'


def _quoted(exc: Exception) -> str:
    text = str(exc)
    # Pinocchio's own checks say 'From file: ... in function: ... message: ... hint: ...':
    # the message and the hint are what the reader can act on.
    if 'message:' in text:
        text = text[text.index('message:') + len('message:'):]
    text = ' '.join(text.split())
    return text if len(text) <= _MAX_QUOTED else text[:_MAX_QUOTED] + '...'


class RigidBodyArm:
    """
    The dynamics of the fixed-base arm a URDF describes, joints in ``joint_names`` order.

    ``description``: the URDF text. ``joint_names``: empty for every moving joint in
    Pinocchio's model order, or a permutation of the moving joints (no subset, no duplicate).
    ``gravity``: [m/s²] in the root link's frame. Raises
    :class:`kinodyn.core.urdf.InvalidDescription` (a ValueError) naming the joint or the problem
    for a description it cannot model, and ValueError for joint names or gravity it refuses.

    States are sequences of n floats (one per joint, in ``joint_names`` order); a continuous
    joint's position is its angle. No validation of the values (speed): non-finite input gives
    non-finite output, which :meth:`DynamicsTerms.non_finite` names.
    """

    def __init__(self, description: str, joint_names: Sequence[str] = (),
                 gravity: Sequence[float] = DEFAULT_GRAVITY):
        """Build the model; see the class documentation for the refusals."""
        if not isinstance(description, str) or not description.strip():
            raise urdf.InvalidDescription('empty: the URDF of the arm is needed')
        joints = urdf.arm_joints(description)              # the checks with named reasons
        mimics = {joint.name: joint.mimic for joint in joints if joint.mimic is not None}
        kinds = {joint.name: joint.kind for joint in joints if joint.mimic is None}
        try:
            model = pin.buildModelFromXML(description, mimic=bool(mimics))
        except Exception as exc:        # noqa: BLE001 - Pinocchio raises several types
            raise urdf.InvalidDescription(
                f'Pinocchio cannot build a model of the description: {_quoted(exc)}') from None
        model.gravity.linear = check_gravity(gravity)
        loaded = tuple(model.names)[1:]                    # without 'universe'
        names = tuple(name for name in loaded if name not in mimics)
        if set(loaded) != set(kinds) | set(mimics) or len(loaded) != len(kinds) + len(mimics):
            raise urdf.InvalidDescription(
                f'Pinocchio loads the moving joints {listed(loaded)}, the description has '
                f'{listed(list(kinds) + list(mimics))}')
        for name in loaded:
            joint = model.joints[model.getJointId(name)]
            mimic = joint.shortname() == _MIMIC_JOINT
            if mimic != (name in mimics) or not mimic and (
                    joint.shortname() not in _ONE_AXIS_JOINTS or joint.nv != 1):
                raise urdf.InvalidDescription(
                    f'joint {name!r}: Pinocchio loads it as {joint.shortname()}, not a joint of '
                    'one axis (revolute, continuous or prismatic)'
                    + (' that mimics another' if name in mimics else ''))
        _check_inertias(model, joints)
        self.model = model
        self.data = model.createData()
        self.robot_name = model.name
        self.joint_names = self._order(names, joint_names, mimics)
        self.n = len(self.joint_names)
        self.joint_types = tuple(kinds[name] for name in self.joint_names)
        joints = [model.joints[model.getJointId(name)] for name in self.joint_names]
        self.continuous = tuple(joint.nq == 2 for joint in joints)
        self.gravity = tuple(float(v) for v in model.gravity.linear)
        # Index maps between joint_names order and Pinocchio's vectors: entry i in joint order
        # is Pinocchio's entry _v_index[i]; Pinocchio's entry k is ours _from_v[k].
        self._v_index = np.array([joint.idx_v for joint in joints], dtype=np.intp)
        self._from_v = np.argsort(self._v_index)
        # M in joint order, row-major, read from the upper triangle that crba fills.
        rows = np.minimum.outer(self._v_index, self._v_index)
        columns = np.maximum.outer(self._v_index, self._v_index)
        self._m_index = (rows * self.n + columns).ravel()
        # The same maps as Python sequences, for one state (cheaper than numpy indexing there).
        self._v_list = tuple(self._v_index.tolist())
        self._from_v_list = tuple(self._from_v.tolist())
        self._m_pairs = tuple(zip(rows.ravel().tolist(), columns.ravel().tolist()))
        # Pinocchio's configuration, in its order: (joint index, continuous) per joint.
        self._q_layout = tuple((i, self.continuous[i])
                               for i in sorted(range(self.n), key=lambda i: joints[i].idx_q))
        plain = [i for i, c in enumerate(self.continuous) if not c]
        turning = [i for i, c in enumerate(self.continuous) if c]
        self._plain = np.array(plain, dtype=np.intp)
        self._plain_q = np.array([joints[i].idx_q for i in plain], dtype=np.intp)
        self._turning = np.array(turning, dtype=np.intp)
        self._cos_q = np.array([joints[i].idx_q for i in turning], dtype=np.intp)
        self._sin_q = self._cos_q + 1
        # Joint order that is Pinocchio's, without continuous joints (the usual arm): the
        # vectors are the values as they come.
        self._v_identity = model.nv == self.n and self._v_list == tuple(range(self.n))
        self._q_identity = (self._v_identity and model.nq == self.n
                            and [joint.idx_q for joint in joints] == list(range(self.n)))
        # The mimic joints, in model order: (name, index of the primary in joint order,
        # multiplier, offset). Pinocchio 4.1 has no aba, computeMinverse or energy functions
        # for a model with mimic joints: see forward_dynamics and _potential_energy.
        self.mimics = tuple((name, self.joint_names.index(mimics[name].joint),
                             mimics[name].multiplier, mimics[name].offset)
                            for name in loaded if name in mimics)
        self._lower = np.tril_indices(self.n, -1)
        self._potential = (self._mimic_potential_energy if self.mimics
                           else self._pinocchio_potential_energy)
        if self.mimics:
            weightless = pin.Model(model)       # (M without G's cancellation, any gravity)
            weightless.gravity = pin.Motion.Zero()
            self._weightless = (weightless, weightless.createData())
            self._crba_convention = self._crba_convention_for_mimics()
        else:
            self._crba_convention = pin.Convention.LOCAL

    @staticmethod
    def _order(names: Tuple[str, ...], joint_names: Sequence[str],
               mimics: Dict[str, urdf.Mimic]) -> Tuple[str, ...]:
        """Return the joint order: ``names`` when ``joint_names`` is empty, else checked."""
        given = tuple(joint_names)
        if not given:
            return names
        if not all(isinstance(name, str) for name in given):
            raise ValueError(f'joint_names must be strings, got {listed(given)}')
        following = [name for name in given if name in mimics]
        if following:
            raise ValueError(
                f'joint_names names {listed(following)}: a mimic joint (it follows '
                f'{mimics[following[0]].joint!r}) is not an independent joint; its effort is '
                "its primary's")
        refusal = not_a_permutation(given, names, 'joint_names', 'the moving joints')
        if refusal:
            raise ValueError(f'{refusal} (or be empty, for the model order)')
        return given

    # ----------------------------------------------------------------------------------------
    # Conversions between joint_names order and Pinocchio's vectors
    # ----------------------------------------------------------------------------------------

    def configuration(self, q: Sequence[float]) -> np.ndarray:
        """Return Pinocchio's configuration vector (nq) for positions in joint order."""
        if self._q_identity and len(q) == self.n:       # (else as before: by index)
            return np.array(q, dtype=float)
        # A Python loop: for one state it costs a third of the numpy indexing.
        out = []
        cos, sin = math.cos, math.sin
        for i, turning in self._q_layout:
            value = q[i]
            if turning:
                out += (cos(value), sin(value))
            else:
                out.append(value)
        return np.array(out, dtype=float)

    def configurations(self, q) -> np.ndarray:
        """Return Pinocchio's configuration vectors, shape (N, nq), for positions (N, n)."""
        q = np.asarray(q, dtype=float)
        out = np.empty((q.shape[0], self.model.nq))
        out[:, self._plain_q] = q[:, self._plain]
        if self._turning.size:
            angles = q[:, self._turning]
            out[:, self._cos_q] = np.cos(angles)
            out[:, self._sin_q] = np.sin(angles)
        return out

    def _tangent(self, values: Sequence[float]) -> np.ndarray:
        """Return a velocity-like vector (nv) in Pinocchio's order for values in joint order."""
        if self._v_identity and len(values) == self.n:
            return np.array(values, dtype=float)
        return np.array([values[i] for i in self._from_v_list], dtype=float)

    # ----------------------------------------------------------------------------------------
    # Dynamics
    # ----------------------------------------------------------------------------------------

    def dynamics_terms(self, q: Sequence[float], qd: Sequence[float],
                       qdd: Sequence[float]) -> DynamicsTerms:
        """
        All the terms at one state, in joint order.

        Pinocchio gives M (crba), nle and G and P; K = ½ q̇ᵀ M q̇ and τ = M q̈ + nle follow in
        plain Python, which for one state costs less than more calls into Pinocchio and numpy.
        """
        model, data, n = self.model, self.data, self.n
        config = self.configuration(q)
        upper = self._mass(config).tolist()
        nle = pin.nonLinearEffects(model, data, config, self._tangent(qd)).tolist()
        g = pin.computeGeneralizedGravity(model, data, config).tolist()
        potential = self._potential(config)
        mass = tuple([upper[r][c] for r, c in self._m_pairs])
        rows = [mass[i * n:(i + 1) * n] for i in range(n)]
        index = self._v_list
        qd, qdd = tuple(map(float, qd)), tuple(map(float, qdd))     # an overflow gives inf
        effort = tuple([sum(map(operator.mul, row, qdd)) + nle[k]
                        for row, k in zip(rows, index)])
        kinetic = 0.5 * sum(map(operator.mul, qd, [sum(map(operator.mul, row, qd))
                                                   for row in rows]))
        return DynamicsTerms(effort, mass, tuple([nle[k] - g[k] for k in index]),
                             tuple([g[k] for k in index]), kinetic, potential,
                             kinetic - potential)

    def _pinocchio_potential_energy(self, config: np.ndarray) -> float:
        return float(pin.computePotentialEnergy(self.model, self.data, config))

    def _mimic_potential_energy(self, config: np.ndarray) -> float:
        """Return P = −m g · c of the whole arm (centerOfMass), Pinocchio's convention."""
        com = pin.centerOfMass(self.model, self.data, config)
        return -float(self.data.mass[0]) * float(self.model.gravity.linear @ com)

    def _mass(self, config: np.ndarray) -> np.ndarray:
        """
        Return Pinocchio's M at ``config``, its order: the upper triangle at least.

        ``crba``. On a model with mimic joints Pinocchio 4.1's crba adds the terms of a mimic
        joint's child to the previous call's M in its default convention, and misses some in
        both where that child's link carries two joints; its rnea is right. There: crba in the
        world convention where it gives rnea's M at sample configurations (as for a gripper's
        finger pair), else the columns of rnea (:meth:`_rnea_mass`, 3x the time).
        """
        if self._crba_convention is None:
            return self._rnea_mass(config)
        return pin.crba(self.model, self.data, config, self._crba_convention)

    def _rnea_mass(self, config: np.ndarray) -> np.ndarray:
        """Return M at ``config`` from the columns of rnea without gravity (rnea(q, 0, e_j))."""
        model, data = self._weightless
        zero = np.zeros(model.nv)
        return np.column_stack([pin.rnea(model, data, config, zero, unit)
                                for unit in np.eye(model.nv)])

    def _crba_convention_for_mimics(self) -> Optional[object]:
        """Return the world convention if crba gives rnea's M for this mimic model, else None."""
        configs = [self.configuration(q) for q in
                   np.random.default_rng(0).uniform(-1.0, 1.0, (CRBA_SAMPLES, self.n))]
        for config in configs + configs[:1]:          # (again: no term kept from the last)
            upper = np.triu(pin.crba(self.model, self.data, config, pin.Convention.WORLD))
            reference = np.triu(self._rnea_mass(config))
            if not np.allclose(upper, reference, rtol=1e-9,
                               atol=1e-9 * max(1.0, float(np.abs(reference).max()))):
                return None
        return pin.Convention.WORLD

    def mimic_positions(self, q: Sequence[float]) -> Tuple[float, ...]:
        """Return the mimic joints' positions (multiplier · q_primary + offset), model order."""
        return tuple(multiplier * q[primary] + offset
                     for _, primary, multiplier, offset in self.mimics)

    def forward_dynamics(self, q: Sequence[float], qd: Sequence[float],
                         tau: Sequence[float]) -> np.ndarray:
        """
        Return q̈ = M⁻¹ (τ − C q̇ − G), in joint order.

        Pinocchio's articulated-body algorithm (``aba``), or, for a model with mimic joints
        (which Pinocchio 4.1's aba refuses), ``crba`` and ``nonLinearEffects`` and a linear
        solve. A singular M (a joint that moves no mass) gives non-finite values.
        """
        model, data, config = self.model, self.data, self.configuration(q)
        if not self.mimics:
            return pin.aba(model, data, config, self._tangent(qd),
                           self._tangent(tau))[self._v_index]
        mass = self._mass(config).copy()
        mass[self._lower] = mass.T[self._lower]          # crba's upper triangle mirrored
        rhs = self._tangent(tau) - pin.nonLinearEffects(model, data, config, self._tangent(qd))
        try:
            return np.linalg.solve(mass, rhs)[self._v_index]
        except np.linalg.LinAlgError:
            return np.full(self.n, math.nan)

    def effort(self, q: Sequence[float], qd: Sequence[float],
               qdd: Sequence[float]) -> Tuple[float, ...]:
        """Return τ = M q̈ + C q̇ + G (rnea), in joint order, as dynamics_terms' effort."""
        tau = pin.rnea(self.model, self.data, self.configuration(q), self._tangent(qd),
                       self._tangent(qdd)).tolist()
        return tuple(tau) if self._v_identity else tuple([tau[k] for k in self._v_list])

    def inverse_dynamics(self, q: Sequence[float], qd: Sequence[float],
                         qdd: Sequence[float]) -> np.ndarray:
        """Return τ = M q̈ + C q̇ + G (rnea), in joint order."""
        return np.array(self.effort(q, qd, qdd))

    def mass_matrix(self, q: Sequence[float]) -> np.ndarray:
        """Return M(q), shape (n, n), in joint order (crba's upper triangle mirrored)."""
        upper = self._mass(self.configuration(q))
        return upper.take(self._m_index).reshape(self.n, self.n)

    def gravity_effort(self, q: Sequence[float]) -> np.ndarray:
        """Return G(q), in joint order."""
        gravity = pin.computeGeneralizedGravity(self.model, self.data, self.configuration(q))
        # (a copy either way: Pinocchio returns its data's vector, which the next call changes)
        return gravity.copy() if self._v_identity else gravity[self._v_index]

    def inverse_dynamics_batch(self, q, qd, qdd, out: Optional[np.ndarray] = None) -> np.ndarray:
        """
        Return τ for N states, shape (N, n); q, qd, qdd of shape (N, n), in joint order.

        The conversions to Pinocchio's vectors are vectorised; rnea is called once per state
        (Pinocchio has no batch rnea), about 1 µs each for a small arm.
        """
        q = np.asarray(q, dtype=float)
        qd, qdd = np.asarray(qd, dtype=float), np.asarray(qdd, dtype=float)
        if q.ndim != 2 or q.shape[1] != self.n or qd.shape != q.shape or qdd.shape != q.shape:
            raise ValueError(f'q, qd and qdd must have shape (N, {self.n}), got {q.shape}, '
                             f'{qd.shape}, {qdd.shape}')
        configs = self.configurations(q)
        velocities = np.ascontiguousarray(qd[:, self._from_v])
        accelerations = np.ascontiguousarray(qdd[:, self._from_v])
        efforts = np.empty_like(qd)
        model, data, rnea = self.model, self.data, pin.rnea
        for i in range(len(q)):
            efforts[i] = rnea(model, data, configs[i], velocities[i], accelerations[i])
        if out is None:
            out = np.empty_like(efforts)
        out[:] = efforts[:, self._v_index]
        return out
