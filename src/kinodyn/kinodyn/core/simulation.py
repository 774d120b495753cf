# SPDX-License-Identifier: Apache-2.0
"""
Fixed-step simulation of an arm: q̈ = M⁻¹(τ − C q̇ − G), integrated with RK4.

One core for both simulators: :class:`Simulator` advances (q, q̇) of n joints under a held
effort, given the arm's forward dynamics as a function (q, q̇, τ) -> q̈; ``ppr_sim`` gives it
the PPR arm's closed form (:class:`PPRSimulator`), ``urdf_sim`` Pinocchio's (see
:mod:`kinodyn.core.rigid_body`). Hard stops, velocity and effort limits and the refusal of a step
whose state would not be finite are the same for both.

Why RK4 rather than semi-implicit Euler: the efforts change with the commands, the tests
compare against analytic motions, and RK4's fourth-order error keeps both the trajectory and
the energy drift (~1e-10 relative over 10 s at 1 ms for the PPR arm) far below what a
first-order symplectic scheme gives at the same step; four evaluations of the closed-form
forward dynamics cost a few microseconds, so a 500 Hz publisher with a 1 ms step spends well
under 1% of a core.

Pure Python: no ROS imports. Units: m, rad, s, N, N·m; joint order that of the dynamics
(PPR: d1, d2, θ3).
"""
import math
from typing import Callable, List, NamedTuple, Sequence, Tuple

from kinodyn.core import ppr, urdf

# The functions for a rigid_body.RigidBodyArm take it as it is (duck-typed): importing
# rigid_body here would load Pinocchio into ppr_sim too.

Vector = Tuple[float, ...]
Vec3 = Tuple[float, float, float]
Limits = Tuple[Tuple[float, float], ...]
# (q, q̇, τ) -> q̈, each n floats in joint order.
ForwardDynamics = Callable[[Sequence[float], Sequence[float], Sequence[float]], Sequence[float]]

# Generous bounds that keep RK4 finite for any command (issue of a 1e6 N command held 1.5 s:
# without them the velocities overflow), for a joint whose description gives none, by type:
# [N.m | rad/s] for a revolute or continuous joint, [N | m/s] for a prismatic one.
DEFAULT_EFFORT_LIMIT = {'revolute': 1.0e3, 'continuous': 1.0e3, 'prismatic': 1.0e4}
DEFAULT_VELOCITY_LIMIT = {'revolute': 100.0, 'continuous': 100.0, 'prismatic': 100.0}
PPR_JOINT_TYPES = ('prismatic', 'prismatic', 'revolute')
DEFAULT_EFFORT_LIMITS: Vec3 = tuple(DEFAULT_EFFORT_LIMIT[kind] for kind in PPR_JOINT_TYPES)
DEFAULT_VELOCITY_LIMITS: Vec3 = tuple(DEFAULT_VELOCITY_LIMIT[kind] for kind in PPR_JOINT_TYPES)


def check_position_limits(limits: Sequence[Sequence[float]], count: int = 3) -> Limits:
    """
    Per-joint (lower, upper) hard stops as floats; an infinite bound means no stop.

    Raises ValueError with the reason unless there are ``count`` pairs with lower <= upper, no
    NaN.
    """
    if len(limits) != count:
        raise ValueError(f'position limits are needed for {count} joints, got {len(limits)}')
    checked = []
    for joint, pair in enumerate(limits):
        if len(pair) != 2 or any(math.isnan(v) for v in pair) or pair[0] > pair[1]:
            raise ValueError(f'position limits of joint {joint + 1} must be [lower, upper] '
                             f'with lower <= upper and no NaN, got {list(pair)}')
        checked.append((float(pair[0]), float(pair[1])))
    return tuple(checked)


NO_LIMITS: Limits = ((-math.inf, math.inf),) * 3


def check_magnitude_limits(name: str, limits: Sequence[float], count: int = 3) -> Vector:
    """Return ``count`` per-joint bounds on |value| as floats; ValueError unless finite, > 0."""
    limits = tuple(limits)
    if len(limits) != count or not all(
            isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in limits):
        raise ValueError(f'{name} must be {count} finite values > 0, got {list(limits)}')
    return tuple(float(v) for v in limits)


def saturate(values: Sequence[float], limits: Sequence[float]) -> Tuple[Vector, bool]:
    """
    Return ``values`` clamped into [-limit, limit] per joint, and whether any was clamped.

    Examples
    --------
    >>> saturate((5.0, -20.0, 0.5), (10.0, 10.0, 1.0))
    ((5.0, -10.0, 0.5), True)

    """
    clamped = tuple(min(max(v, -limit), limit) for v, limit in zip(values, limits))
    return clamped, clamped != tuple(values)


MAX_TIME_STEP = 0.1   # [s]: a longer step would no longer resolve the arm's motion


def check_time_step(time_step: float) -> float:
    """Return ``time_step`` as a float, or ValueError unless it is in (0, MAX_TIME_STEP] s."""
    if not (math.isfinite(time_step) and 0.0 < time_step <= MAX_TIME_STEP):
        raise ValueError(f'time_step must be in (0, {MAX_TIME_STEP:g}] s, got {time_step}')
    return float(time_step)


def check_publish_rate(rate: float, time_step: float) -> float:
    """Return ``rate`` [Hz] as a float, or ValueError unless in (0, 1 / time_step]."""
    if not (math.isfinite(rate) and 0.0 < rate <= 1.0 / time_step + 1e-9):
        raise ValueError(f'publish_rate must be in (0, 1/time_step = '
                         f'{1.0 / time_step:g}] Hz, got {rate}')
    return float(rate)


def check_initial(name: str, values: Sequence[float], count: int) -> Vector:
    """Return ``count`` finite floats, or ValueError naming the parameter ``name``."""
    values = tuple(values)
    if len(values) != count or not all(map(math.isfinite, values)):
        raise ValueError(f'{name} must be {count} finite values, got {list(values)}')
    return tuple(float(v) for v in values)


def rk4_step(dynamics: ForwardDynamics, q: Vector, qd: Vector, tau: Vector, dt: float):
    """One classical Runge-Kutta step of length dt [s] with the effort tau held: (q, qd)."""
    n = len(q)
    joints = range(n)
    half = 0.5 * dt
    a1 = dynamics(q, qd, tau)
    q2 = tuple([q[i] + half * qd[i] for i in joints])
    v2 = tuple([qd[i] + half * a1[i] for i in joints])
    a2 = dynamics(q2, v2, tau)
    q3 = tuple([q[i] + half * v2[i] for i in joints])
    v3 = tuple([qd[i] + half * a2[i] for i in joints])
    a3 = dynamics(q3, v3, tau)
    q4 = tuple([q[i] + dt * v3[i] for i in joints])
    v4 = tuple([qd[i] + dt * a3[i] for i in joints])
    a4 = dynamics(q4, v4, tau)
    sixth = dt / 6.0
    q_next = tuple([q[i] + sixth * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]) for i in joints])
    qd_next = tuple([qd[i] + sixth * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
                     for i in joints])
    return q_next, qd_next


def apply_hard_stops(q: Vector, qd: Vector, limits: Limits):
    """Clamp positions into their limits and zero any velocity pointing further out."""
    q, qd = list(q), list(qd)
    for i, (lower, upper) in enumerate(limits):
        if q[i] <= lower:
            q[i] = lower
            qd[i] = max(qd[i], 0.0)
        elif q[i] >= upper:
            q[i] = upper
            qd[i] = min(qd[i], 0.0)
    return tuple(q), tuple(qd)


class Simulator:
    """
    An arm's state (time [s], q, q̇ of n joints) advanced in fixed steps under a held effort.

    ``dynamics``: the forward dynamics (q, q̇, τ) -> q̈ in joint order. ``position_limits``:
    (lower, upper) per joint, hard stops (default: none); ``velocity_limits``: the largest
    |q̇| per joint (default: none). Raises ValueError with the reason for a state, a step or
    limits it refuses.
    """

    def __init__(self, dynamics: ForwardDynamics, q: Sequence[float], qd: Sequence[float],
                 time_step: float, position_limits=None, time: float = 0.0,
                 velocity_limits=None):
        """Check the settings and start at (q, qd) at ``time``; see the class documentation."""
        self.dynamics = dynamics
        self.q = tuple(float(v) for v in q)
        self.qd = tuple(float(v) for v in qd)
        n = len(self.q)
        if n == 0 or len(self.qd) != n or not all(map(math.isfinite, self.q + self.qd)):
            raise ValueError(f'initial q and qd must be {n or "n > 0"} finite values each, got '
                             f'{list(self.q)}, {list(self.qd)}')
        self.n = n
        self.time_step = check_time_step(time_step)
        self.position_limits = check_position_limits(
            ((-math.inf, math.inf),) * n if position_limits is None else position_limits, n)
        self.velocity_limits = ((math.inf,) * n if velocity_limits is None
                                else tuple(velocity_limits))
        if len(self.velocity_limits) != n:
            raise ValueError(f'velocity limits are needed for {n} joints, got '
                             f'{len(self.velocity_limits)}')
        self.q, self.qd = apply_hard_stops(self.q, self.qd, self.position_limits)
        self.qd, _ = saturate(self.qd, self.velocity_limits)
        self.time = float(time)
        self._start_time = self.time
        self.steps = 0
        self.refused_steps = 0

    def acceleration(self, tau: Sequence[float]) -> Vector:
        """Return q̈ of the current state under the effort tau."""
        return tuple(self.dynamics(self.q, self.qd, tau))

    def step(self, tau: Sequence[float]) -> bool:
        """
        Advance one time_step with the effort tau (n values in joint order) held.

        Positions stop at the hard stops, velocities at the velocity limits. A step whose
        state would not be finite is refused (counted in ``refused_steps``): the state holds
        while the time advances, and a later step with another effort moves the arm again.
        Return whether the step was taken.
        """
        try:
            q, qd = rk4_step(self.dynamics, self.q, self.qd, tau, self.time_step)
            taken = all(map(math.isfinite, q + qd))
        except (ValueError, OverflowError):      # math.sin of an overflowed angle
            taken = False
        if taken:
            q, qd = apply_hard_stops(q, qd, self.position_limits)
            self.q, (self.qd, _) = q, saturate(qd, self.velocity_limits)
        else:
            self.refused_steps += 1
        self.steps += 1
        # time from the step count: no drift from adding time_step 10^6 times
        self.time = self._start_time + self.steps * self.time_step
        return taken

    def advance_to(self, time: float, tau: Sequence[float]) -> int:
        """Step until the next step would pass ``time`` [s]; the number of steps taken."""
        taken = 0
        while self._start_time + (self.steps + 1) * self.time_step <= time + 1e-12:
            self.step(tau)
            taken += 1
        return taken


class PPRSimulator(Simulator):
    """The PPR arm (parameters ``params``, joints d1, d2, θ3) in :class:`Simulator`."""

    def __init__(self, params: ppr.PPRParams, q: Vec3, qd: Vec3, time_step: float,
                 position_limits: Limits = NO_LIMITS, time: float = 0.0,
                 velocity_limits: Vec3 = (math.inf, math.inf, math.inf)):
        """Simulate the PPR arm by its closed-form forward dynamics (kinodyn.core.ppr)."""
        self.params = params
        if len(tuple(q)) != 3 or len(tuple(qd)) != 3:
            raise ValueError(f'initial q and qd must be 3 finite values each, got {q}, {qd}')

        def dynamics(q, qd, tau, params=params, forward=ppr.forward_dynamics):
            return forward(params, q, qd, tau)

        super().__init__(dynamics, q, qd, time_step, position_limits, time, velocity_limits)


class RigidBodyLimits(NamedTuple):
    """The limits of a simulated arm, per independent joint in joint order."""

    position: Limits
    effort: Vector
    velocity: Vector


def rigid_body_limits(arm, joints: Sequence[urdf.ArmJoint]) -> RigidBodyLimits:
    """
    Return the hard stops and the effort and velocity limits of ``arm`` from its URDF joints.

    A joint's ``<limit>`` values; where one gives no effort or velocity limit (or 0, which
    urdfdom reads for a missing one), the default of its type (DEFAULT_EFFORT_LIMIT,
    DEFAULT_VELOCITY_LIMIT). A mimic joint's limits bound its primary: its position range,
    mapped through q = multiplier · q_primary + offset, narrows the primary's, and its velocity
    limit over |multiplier| too.
    """
    by_name = {joint.name: joint for joint in joints}
    position, effort, velocity = [], [], []
    for name in arm.joint_names:
        joint = by_name[name]
        position.append([joint.lower, joint.upper])
        effort.append(joint.effort if 0.0 < joint.effort < math.inf
                      else DEFAULT_EFFORT_LIMIT[joint.kind])
        velocity.append(joint.velocity if 0.0 < joint.velocity < math.inf
                        else DEFAULT_VELOCITY_LIMIT[joint.kind])
    for name, primary, multiplier, offset in arm.mimics:
        joint = by_name[name]
        if multiplier == 0.0:
            continue                    # it does not move: nothing to bound
        ends = sorted(((joint.lower - offset) / multiplier, (joint.upper - offset) / multiplier))
        lower, upper = position[primary]
        position[primary] = [max(lower, ends[0]), min(upper, ends[1])]
        if 0.0 < joint.velocity < math.inf:
            velocity[primary] = min(velocity[primary], joint.velocity / abs(multiplier))
        if position[primary][0] > position[primary][1]:
            raise ValueError(f'joint {name!r}: its position limits, as mimic of '
                             f'{arm.joint_names[primary]!r}, leave no range')
    return RigidBodyLimits(tuple(tuple(pair) for pair in position), tuple(effort),
                           tuple(velocity))


def rigid_body_damping(arm, joints: Sequence[urdf.ArmJoint]) -> Vector:
    """
    Return the viscous damping per independent joint [N.s/m or N.m.s/rad], from ``<dynamics>``.

    A mimic joint's damping d acts on its velocity multiplier · q̇_primary: it adds
    multiplier² · d to its primary's. Friction is not simulated.
    """
    by_name = {joint.name: joint for joint in joints}
    damping = [by_name[name].damping for name in arm.joint_names]
    for name, primary, multiplier, _ in arm.mimics:
        damping[primary] += multiplier * multiplier * by_name[name].damping
    return tuple(damping)


def rigid_body_dynamics(arm, damping: Sequence[float] = ()) -> ForwardDynamics:
    """Return the forward dynamics of ``arm`` with viscous ``damping`` (empty: none)."""
    forward = arm.forward_dynamics
    if not any(damping):
        return lambda q, qd, tau: forward(q, qd, tau).tolist()
    damping = tuple(damping)

    def damped(q, qd, tau):
        return forward(q, qd, [t - d * v for t, d, v in zip(tau, damping, qd)]).tolist()

    return damped


class Trajectory(NamedTuple):
    """A simulated motion: lists over time of t [s], q, q̇, q̈ and the applied τ."""

    time: List[float]
    position: List[Vector]
    velocity: List[Vector]
    acceleration: List[Vector]
    effort: List[Vector]


def simulate(simulator: Simulator, duration: float,
             effort: Callable[[float, Vector, Vector], Vector]) -> Trajectory:
    """
    Run ``simulator`` for ``duration`` [s]; effort(t, q, q̇) is evaluated once per step.

    Samples are taken at the start of each step, plus the final state.
    """
    out = Trajectory([], [], [], [], [])
    n_steps = int(round(duration / simulator.time_step))
    for k in range(n_steps + 1):
        tau = effort(simulator.time, simulator.q, simulator.qd)
        out.time.append(simulator.time)
        out.position.append(simulator.q)
        out.velocity.append(simulator.qd)
        out.acceleration.append(simulator.acceleration(tau))
        out.effort.append(tuple(tau))
        if k < n_steps:
            simulator.step(tau)
    return out
