# SPDX-License-Identifier: Apache-2.0
"""
The simulation core on arms from their URDF (urdf_sim's physics), in process.

Conservation laws as the oracles: without damping and command the energy K + P of a real arm
(the UR5 fixture) is conserved; with the joints' viscous damping it decreases by exactly the
power the damping takes, ∫ Σ d q̇² dt. Limits come from the description.
"""
import math
from pathlib import Path

from hypothesis import given, settings, strategies as st
from kinodyn.core import rigid_body, simulation, urdf
import numpy as np
import pytest

FIXTURES = Path(__file__).resolve().parent / 'fixtures'
# the UR5 is the description kinodyn ships (make demo's arm); fixtures/ur5.urdf links to it
UR5 = (Path(__file__).resolve().parents[1] / 'urdf' / 'ur5.urdf').read_text()
PANDA = (FIXTURES / 'panda.urdf').read_text()
RRBOT = (FIXTURES / 'rrbot.urdf').read_text()


def energy(arm, sim) -> float:
    terms = arm.dynamics_terms(sim.q, sim.qd, (0.0,) * arm.n)
    return terms.kinetic_energy + terms.potential_energy


def test_ur5_energy_is_conserved_over_ten_seconds():
    """Check zero command, no damping, near hanging down: drift < 1e-6 of the largest K."""
    arm = rigid_body.RigidBodyArm(UR5)
    limits = simulation.rigid_body_limits(arm, urdf.arm_joints(UR5))
    # hanging down: the minimum of P, where G = dP/dq vanishes (found by descending along -G)
    hanging = np.array((0.0, math.pi / 2, 0.0, -1.3, math.pi / 2, 0.0))
    for _ in range(5000):
        hanging -= 0.01 * arm.gravity_effort(hanging)
    assert np.abs(arm.gravity_effort(hanging)).max() < 1e-6
    # near it: the light wrists take up the swing of the arm, fast, so a small one
    q0 = tuple(hanging + (0.0, 0.02, -0.02, 0.02, 0.0, 0.0))
    qd0 = (0.08, 0.04, 0.0, 0.0, 0.0, 0.1)
    assert all(abs(v) < limit for v, limit in zip(qd0, limits.velocity))
    sim = simulation.Simulator(simulation.rigid_body_dynamics(arm), q0, qd0, 1e-3,
                               limits.position, velocity_limits=limits.velocity)
    energy0 = energy(arm, sim)
    worst, kinetic = 0.0, 0.0
    for _ in range(1000):
        for _ in range(10):
            sim.step((0.0,) * 6)
        terms = arm.dynamics_terms(sim.q, sim.qd, (0.0,) * 6)
        kinetic = max(kinetic, terms.kinetic_energy)
        worst = max(worst, abs(terms.kinetic_energy + terms.potential_energy - energy0))
        # inside the limits throughout: no hard stop or velocity limit took energy
        assert all(abs(v) < limit for v, limit in zip(sim.qd, limits.velocity))
        assert all(lower < v < upper for v, (lower, upper) in zip(sim.q, limits.position))
    assert sim.time == pytest.approx(10.0) and sim.refused_steps == 0
    assert kinetic > 0.005                     # it did swing
    assert worst < 1e-6 * kinetic, (worst, kinetic)


def test_damping_takes_exactly_its_power():
    """Check RRBot (damping 0.7 on both joints): E(t) − E(0) = −∫ Σ d q̇² dt."""
    arm = rigid_body.RigidBodyArm(RRBOT)
    damping = simulation.rigid_body_damping(arm, urdf.arm_joints(RRBOT))
    assert damping == (0.7, 0.7)
    sim = simulation.Simulator(simulation.rigid_body_dynamics(arm, damping), (2.5, -0.4),
                               (0.0, 1.0), 1e-3)
    energy0 = energy(arm, sim)
    power = [sum(d * v * v for d, v in zip(damping, sim.qd))]
    for _ in range(2000):
        sim.step((0.0, 0.0))
        power.append(sum(d * v * v for d, v in zip(damping, sim.qd)))
    # Simpson's rule over the 2000 steps of 1 ms
    dissipated = 1e-3 / 3 * (power[0] + power[-1] + 4 * sum(power[1:-1:2])
                             + 2 * sum(power[2:-1:2]))
    assert dissipated > 0.5
    assert energy(arm, sim) - energy0 == pytest.approx(-dissipated, rel=1e-6)


def test_panda_limits_defaults_and_the_mimic_pair():
    arm = rigid_body.RigidBodyArm(PANDA)
    joints = urdf.arm_joints(PANDA)
    limits = simulation.rigid_body_limits(arm, joints)
    assert limits.position[3] == (-3.0718, -0.0698)
    assert limits.position[7] == (0.0, 0.04)           # the finger pair, both 0 .. 0.04
    assert limits.effort[:2] == (87.0, 87.0) and limits.velocity[7] == 0.2
    # the finger pair's damping: 0.3 each, the mimic one through multiplier^2 = 1
    damping = simulation.rigid_body_damping(arm, joints)
    assert damping == (0.003,) * 7 + (0.6,)
    # RRBot's continuous joints give no limit: the defaults of their type
    rrbot = rigid_body.RigidBodyArm(RRBOT)
    defaults = simulation.rigid_body_limits(rrbot, urdf.arm_joints(RRBOT))
    assert defaults.effort == (1000.0, 1000.0) and defaults.velocity == (100.0, 100.0)
    assert defaults.position == ((-math.inf, math.inf),) * 2


def test_a_closing_gripper_stops_at_its_limit():
    arm = rigid_body.RigidBodyArm(PANDA)
    limits = simulation.rigid_body_limits(arm, urdf.arm_joints(PANDA))
    q0 = (0.0, -0.3, 0.0, -2.0, 0.0, 2.0, 0.8, 0.02)
    hold = list(arm.gravity_effort(q0))
    sim = simulation.Simulator(simulation.rigid_body_dynamics(arm), q0, (0.0,) * 8, 1e-3,
                               limits.position, velocity_limits=limits.velocity)
    squeeze = hold[:7] + [hold[7] - 20.0]      # close the fingers with 20 N
    for _ in range(300):
        sim.step(squeeze)
    assert sim.q[7] == 0.0 and sim.qd[7] == 0.0
    np.testing.assert_allclose(sim.q[:7], q0[:7], atol=1e-3)


PANDA_ARM = rigid_body.RigidBodyArm(PANDA)
PANDA_JOINTS = urdf.arm_joints(PANDA)
PANDA_LIMITS = simulation.rigid_body_limits(PANDA_ARM, PANDA_JOINTS)
PANDA_DYNAMICS = simulation.rigid_body_dynamics(
    PANDA_ARM, simulation.rigid_body_damping(PANDA_ARM, PANDA_JOINTS))
COMMAND = st.lists(st.floats(-1e12, 1e12), min_size=8, max_size=8)


@settings(max_examples=25, deadline=None)
@given(st.lists(COMMAND, min_size=1, max_size=4))
def test_any_commands_keep_the_panda_finite_and_inside_its_limits(commands):
    """As urdf_sim applies them: saturated to the URDF's effort limits, held 10 steps each."""
    sim = simulation.Simulator(PANDA_DYNAMICS, (0.0, -0.3, 0.0, -2.0, 0.0, 2.0, 0.8, 0.02),
                               (0.0,) * 8, 1e-3, PANDA_LIMITS.position,
                               velocity_limits=PANDA_LIMITS.velocity)
    for command in commands:
        effort, _ = simulation.saturate(command, PANDA_LIMITS.effort)
        for _ in range(10):
            sim.step(effort)
            assert all(map(math.isfinite, sim.q + sim.qd))
            assert all(lower <= v <= upper
                       for v, (lower, upper) in zip(sim.q, PANDA_LIMITS.position))
            assert all(abs(v) <= limit for v, limit in zip(sim.qd, PANDA_LIMITS.velocity))
