# SPDX-License-Identifier: Apache-2.0
"""The PPR simulator core against analytic motions and conservation laws."""
import math

from kinodyn.core import ppr, simulation
import pytest

PARAMS = ppr.PPRParams(2.0, 1.5, 0.5, 0.4)
G = 9.81


def y_com_bc(p, q):
    """Height y of the centre of mass of B and C, from the spec's positions of B and C."""
    return (p.mass_b * q[1] + p.mass_c * (q[1] + p.a3 * math.sin(q[2]))) / (p.mass_b + p.mass_c)


def z_com(p, q):
    """Return z of the centre of mass of A, B and C."""
    m = p.mass_a + p.mass_b + p.mass_c
    return ((p.mass_a + p.mass_b) * q[0] + p.mass_c * (q[0] - p.a3 * math.cos(q[2]))) / m


def zero_effort(t, q, qd):
    return (0.0, 0.0, 0.0)


def test_free_fall_follows_the_analytic_solution():
    """
    Check free fall: only gravity acts, along the sliders' direction y.

    With no effort only gravity acts on the sliders' direction y: the centre of mass of B
    and C falls as y0 + v0 t - g t^2 / 2, and nothing acts along z: z_com moves uniformly.
    """
    sim = simulation.PPRSimulator(PARAMS, (0.1, 1.0, 0.3), (0.2, 0.5, 2.0), time_step=1e-3)
    trajectory = simulation.simulate(sim, 2.0, zero_effort)
    q0 = trajectory.position[0]
    h = 1e-7
    v_y = (y_com_bc(PARAMS, [a + h * b for a, b in zip(q0, trajectory.velocity[0])])
           - y_com_bc(PARAMS, [a - h * b for a, b in zip(q0, trajectory.velocity[0])])) / (2 * h)
    v_z = (z_com(PARAMS, [a + h * b for a, b in zip(q0, trajectory.velocity[0])])
           - z_com(PARAMS, [a - h * b for a, b in zip(q0, trajectory.velocity[0])])) / (2 * h)
    for t, q in zip(trajectory.time[::100], trajectory.position[::100]):
        assert y_com_bc(PARAMS, q) == pytest.approx(
            y_com_bc(PARAMS, q0) + v_y * t - 0.5 * G * t * t, abs=1e-7)
        assert z_com(PARAMS, q) == pytest.approx(z_com(PARAMS, q0) + v_z * t, abs=1e-7)
    assert trajectory.time[-1] == pytest.approx(2.0)
    assert trajectory.position[-1][2] != pytest.approx(q0[2])    # the arm did swing


def test_gravity_compensation_holds_the_arm_still():
    q0 = (0.2, -0.3, 0.7)
    tau = ppr.gravity_effort(PARAMS, q0)
    sim = simulation.PPRSimulator(PARAMS, q0, (0.0, 0.0, 0.0), time_step=1e-3)
    for _ in range(3000):
        sim.step(tau)
    assert sim.q == pytest.approx(q0, abs=1e-12)
    assert sim.qd == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    # and without it the same arm falls
    sim = simulation.PPRSimulator(PARAMS, q0, (0.0, 0.0, 0.0), time_step=1e-3)
    for _ in range(100):
        sim.step((0.0, 0.0, 0.0))
    assert sim.q[1] < q0[1] - 0.04


def test_energy_drift_without_gravity_over_ten_seconds():
    """Check g = 0 and no effort: K + P is conserved; RK4 at 1 ms drifts < 1e-9 relative."""
    params = ppr.PPRParams(2.0, 1.5, 0.5, 0.4, gravity=0.0)
    sim = simulation.PPRSimulator(params, (0.0, 0.0, 0.3), (0.4, -0.2, 3.0), time_step=1e-3)
    energy0 = ppr.kinetic_energy(params, sim.q, sim.qd) + ppr.potential_energy(params, sim.q)
    worst = 0.0
    for _ in range(10):
        for _ in range(1000):
            sim.step((0.0, 0.0, 0.0))
        energy = ppr.kinetic_energy(params, sim.q, sim.qd) + ppr.potential_energy(params, sim.q)
        worst = max(worst, abs(energy - energy0) / energy0)
    assert sim.time == pytest.approx(10.0)
    assert worst < 1e-9


def test_hard_stop_zeroes_the_velocity_into_the_limit():
    limits = ((-math.inf, math.inf), (-0.05, 1.0), (-math.inf, math.inf))
    sim = simulation.PPRSimulator(PARAMS, (0.0, 0.0, -math.pi / 2), (0.0, 0.0, 0.0),
                                  time_step=1e-3, position_limits=limits)
    for _ in range(500):
        sim.step((0.0, 0.0, 0.0))
    assert sim.q[1] == -0.05 and sim.qd[1] == 0.0
    sim.step((0.0, 100.0, 0.0))                     # pushed away from the stop, it moves
    assert sim.q[1] > -0.05 and sim.qd[1] > 0.0


def test_advance_to_takes_whole_steps_and_keeps_time_exact():
    sim = simulation.PPRSimulator(PARAMS, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), time_step=1e-3)
    assert sim.advance_to(0.002, (0.0, 0.0, 0.0)) == 2
    assert sim.advance_to(0.0025, (0.0, 0.0, 0.0)) == 0
    assert sim.advance_to(1.0, (0.0, 0.0, 0.0)) == 998
    assert sim.time == 1.0


@pytest.mark.parametrize('kwargs, reason', [
    ({'time_step': 0.0}, 'time_step'), ({'time_step': math.nan}, 'time_step'),
    ({'time_step': 0.5}, 'time_step'),
    ({'position_limits': ((0.0, -1.0),) * 3}, 'lower <= upper'),
    ({'position_limits': ((math.nan, 1.0),) * 3}, 'NaN'),
    ({'position_limits': ((0.0, 1.0),) * 2}, '3 joints'),
    ({'q': (0.0, math.nan, 0.0)}, 'finite'),
])
def test_invalid_simulator_settings_are_refused(kwargs, reason):
    settings = {'params': PARAMS, 'q': (0.0, 0.0, 0.0), 'qd': (0.0, 0.0, 0.0), 'time_step': 1e-3}
    settings.update(kwargs)
    with pytest.raises(ValueError, match=reason):
        simulation.PPRSimulator(**settings)


def test_trajectory_records_the_applied_effort_and_its_acceleration():
    sim = simulation.PPRSimulator(PARAMS, (0.0, 0.0, 0.2), (0.0, 0.0, 0.0), time_step=1e-3)
    trajectory = simulation.simulate(sim, 0.1, lambda t, q, qd: (math.sin(t), 20.0, 0.1))
    assert len(trajectory.time) == 101
    for t, q, qd, qdd, tau in zip(*trajectory):
        assert tau == (math.sin(t), 20.0, 0.1)
        assert ppr.inverse_dynamics(PARAMS, q, qd, qdd) == pytest.approx(tau, abs=1e-9)
