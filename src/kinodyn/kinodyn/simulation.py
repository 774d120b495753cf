# SPDX-License-Identifier: Apache-2.0
"""
Fixed-step simulation of the PPR arm: q̈ = M⁻¹(τ − C q̇² − G), integrated with RK4.

Why RK4 rather than semi-implicit Euler: the efforts change with the commands, the tests
compare against analytic motions, and RK4's fourth-order error keeps both the trajectory and
the energy drift (~1e-10 relative over 10 s at 1 ms here) far below what a first-order
symplectic scheme gives at the same step; four evaluations of the closed-form forward dynamics
cost a few microseconds, so a 500 Hz publisher with a 1 ms step spends well under 1% of a core.

Pure Python: no ROS imports. Units: m, rad, s, N, N·m; joint order (d1, d2, θ3).
"""
from dataclasses import dataclass, field
import math
from typing import Callable, List, NamedTuple, Sequence, Tuple

from kinodyn import ppr

Vec3 = Tuple[float, float, float]
Limits = Tuple[Tuple[float, float], ...]


def check_position_limits(limits: Sequence[Sequence[float]]) -> Limits:
    """
    Per-joint (lower, upper) hard stops as floats; an infinite bound means no stop.

    Raises ValueError with the reason unless there are 3 pairs with lower <= upper, no NaN.
    """
    if len(limits) != 3:
        raise ValueError(f'position limits are needed for 3 joints, got {len(limits)}')
    checked = []
    for joint, pair in enumerate(limits):
        if len(pair) != 2 or any(math.isnan(v) for v in pair) or pair[0] > pair[1]:
            raise ValueError(f'position limits of joint {joint + 1} must be [lower, upper] '
                             f'with lower <= upper and no NaN, got {list(pair)}')
        checked.append((float(pair[0]), float(pair[1])))
    return tuple(checked)


NO_LIMITS: Limits = ((-math.inf, math.inf),) * 3
# Generous bounds that keep RK4 finite for any command (issue of a 1e6 N command held 1.5 s:
# without them the velocities overflow). Per joint: d1, d2 [N | m/s], theta3 [N.m | rad/s].
DEFAULT_EFFORT_LIMITS: Vec3 = (1.0e4, 1.0e4, 1.0e3)
DEFAULT_VELOCITY_LIMITS: Vec3 = (100.0, 100.0, 100.0)


def check_magnitude_limits(name: str, limits: Sequence[float]) -> Vec3:
    """Return 3 per-joint bounds on |value| as floats; ValueError unless finite and > 0."""
    limits = tuple(limits)
    if len(limits) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0
                                   for v in limits):
        raise ValueError(f'{name} must be 3 finite values > 0, got {list(limits)}')
    return tuple(float(v) for v in limits)


def saturate(values: Sequence[float], limits: Sequence[float]) -> Tuple[Vec3, bool]:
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


def rk4_step(params: ppr.PPRParams, q: Vec3, qd: Vec3, tau: Vec3, dt: float):
    """One classical Runge-Kutta step of length dt [s] with the effort tau held: (q, qd)."""
    fd = ppr.forward_dynamics
    a1 = fd(params, q, qd, tau)
    q2 = tuple(q[i] + 0.5 * dt * qd[i] for i in range(3))
    v2 = tuple(qd[i] + 0.5 * dt * a1[i] for i in range(3))
    a2 = fd(params, q2, v2, tau)
    q3 = tuple(q[i] + 0.5 * dt * v2[i] for i in range(3))
    v3 = tuple(qd[i] + 0.5 * dt * a2[i] for i in range(3))
    a3 = fd(params, q3, v3, tau)
    q4 = tuple(q[i] + dt * v3[i] for i in range(3))
    v4 = tuple(qd[i] + dt * a3[i] for i in range(3))
    a4 = fd(params, q4, v4, tau)
    q_next = tuple(q[i] + dt / 6.0 * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
                   for i in range(3))
    qd_next = tuple(qd[i] + dt / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
                    for i in range(3))
    return q_next, qd_next


def apply_hard_stops(q: Vec3, qd: Vec3, limits: Limits):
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


@dataclass
class PPRSimulator:
    """The arm's state (time [s], q, q̇) advanced in fixed steps under a held effort."""

    params: ppr.PPRParams
    q: Vec3
    qd: Vec3
    time_step: float
    position_limits: Limits = NO_LIMITS
    time: float = 0.0
    velocity_limits: Vec3 = (math.inf, math.inf, math.inf)
    steps: int = field(default=0, init=False)
    refused_steps: int = field(default=0, init=False)

    def __post_init__(self):
        self.q = tuple(float(v) for v in self.q)
        self.qd = tuple(float(v) for v in self.qd)
        if len(self.q) != 3 or len(self.qd) != 3 or not all(map(math.isfinite, self.q + self.qd)):
            raise ValueError(
                f'initial q and qd must be 3 finite values each, got {self.q}, {self.qd}')
        self.time_step = check_time_step(self.time_step)
        self.position_limits = check_position_limits(self.position_limits)
        self.q, self.qd = apply_hard_stops(self.q, self.qd, self.position_limits)
        self.qd, _ = saturate(self.qd, self.velocity_limits)
        self._start_time = float(self.time)

    def step(self, tau: Vec3) -> bool:
        """
        Advance one time_step with the effort tau (F1 [N], F2 [N], τ3 [N·m]) held.

        Positions stop at the hard stops, velocities at the velocity limits. A step whose
        state would not be finite is refused (counted in ``refused_steps``): the state holds
        while the time advances, and a later step with another effort moves the arm again.
        Return whether the step was taken.
        """
        try:
            q, qd = rk4_step(self.params, self.q, self.qd, tau, self.time_step)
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

    def advance_to(self, time: float, tau: Vec3) -> int:
        """Step until the next step would pass ``time`` [s]; the number of steps taken."""
        taken = 0
        while self._start_time + (self.steps + 1) * self.time_step <= time + 1e-12:
            self.step(tau)
            taken += 1
        return taken


class Trajectory(NamedTuple):
    """A simulated motion: lists over time of t [s], q, q̇, q̈ and the applied τ."""

    time: List[float]
    position: List[Vec3]
    velocity: List[Vec3]
    acceleration: List[Vec3]
    effort: List[Vec3]


def simulate(simulator: PPRSimulator, duration: float,
             effort: Callable[[float, Vec3, Vec3], Vec3]) -> Trajectory:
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
        out.acceleration.append(ppr.forward_dynamics(simulator.params, simulator.q,
                                                     simulator.qd, tau))
        out.effort.append(tuple(tau))
        if k < n_steps:
            simulator.step(tau)
    return out
