# SPDX-License-Identifier: Apache-2.0
"""
The physics end to end, open loop: ppr_sim driven by compute_trajectory_efforts' efforts.

urdf_dynamics (Pinocchio on the PPR arm's URDF) answers the feed-forward efforts τ_k = τ*(t_k)
of a smooth trajectory q*(t) sampled at the simulator's time step h; ppr_sim (the closed forms
of kinodyn.core.ppr, integrated by RK4) holds each command for one step, as a command topic would,
with no feedback at all. The simulated arm must follow q* within a bound derived from h:

The simulated motion obeys q̈ = f(q, q̇, τ_k) on [t_k, t_k + h), f = M⁻¹(τ − C q̇² − G), and
the trajectory q̈* = f(q*, q̇*, τ*(t)). The error δ = q − q* therefore obeys

    δ̈ = M⁻¹(q) (τ_k − τ*(t)) + [f(q, q̇, τ*) − f(q*, q̇*, τ*)],

where |M⁻¹ (τ_k − τ*(t))|∞ <= h · max |M⁻¹ τ̇*|∞ =: F (mean value theorem, t − t_k < h) and,
to first order in δ, |f(q, q̇, τ*) − f(q*, q̇*, τ*)|∞ <= K |δ|∞ + D |δ̇|∞ with K and D the
∞-norms of ∂f/∂q and ∂f/∂q̇ along q*. By comparison with the worst case, |δ(t)|∞ <= u(t),
where ü = F + D u̇ + K u and u(0) = u̇(0) = 0 (the simulator starts on the trajectory):

    u(t) = (F / K) · [(r2 e^(r1 t) − r1 e^(r2 t)) / (r2 − r1) − 1],   r1,2 = (D ± √(D² + 4K)) / 2,

which is F t²/2 = h · max |M⁻¹ τ̇*| · t²/2 for small t: first order in the time step. RK4's own
error (O(h⁴)) is far below it. The hold's error τ_k − τ*(t) averages half its maximum over a
step, so the real error reaches about half of u where the maxima coincide; the test also
checks that it reaches a tenth of u, so that the bound says how closely the arm follows.
"""
import math

from helpers import call
from kinodyn.core import ppr
from kinodyn.nodes.ppr_sim_node import PPRSimNode
from kinodyn.ros.qos import SERVICE_CLIENT_QOS
from kinodyn_interfaces.srv import ComputeTrajectoryEfforts
import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray
from test_rigid_body import PPR
from test_urdf_dynamics_node import trajectory, urdf_node

NAMES = ('d1', 'd2', 'theta3')
H = 1e-3                  # ppr_sim's default time_step [s]
DURATION = 0.3            # [s]: 300 commands


class Swing:
    """q*(t) = c + A sin(w t + phi): the sliders move, link 3 swings about hanging down."""

    A = np.array([0.1, 0.08, 0.4])
    W = np.array([2.0, 3.0, 4.0])
    PHI = np.array([0.3, -1.1, 2.0])
    C = np.array([0.2, -0.1, -math.pi / 2])

    @classmethod
    def at(cls, t, order=0):
        t = np.asarray(t, dtype=float)[..., None]
        return (cls.A * cls.W**order * np.sin(cls.W * t + cls.PHI + order * math.pi / 2)
                + (cls.C if order == 0 else 0.0))


def exact_efforts(t):
    return ppr.inverse_dynamics_batch(PPR, Swing.at(t), Swing.at(t, 1), Swing.at(t, 2))


def bound(duration: float) -> float:
    """Return u(duration) of the module docstring for Swing on the PPR arm, time step H."""
    t = np.linspace(0.0, duration, 3001)
    dt = 1e-6
    tau_dot = (exact_efforts(t + dt) - exact_efforts(t - dt)) / (2 * dt)
    m_inv = np.linalg.inv(ppr.mass_matrix_batch(PPR, Swing.at(t)))
    # 1.05: tau-dot and M^-1 vary by O(h) within a step
    f = 1.05 * H * np.abs(np.einsum('kij,kj->ki', m_inv, tau_dot)).max()
    k = d = 0.0
    eps = 1e-6
    for q, qd, tau in zip(Swing.at(t[::30]), Swing.at(t[::30], 1), exact_efforts(t[::30])):
        def accel(q_, qd_):
            return np.array(ppr.forward_dynamics(PPR, q_, qd_, tau))
        dq = np.array([(accel(q + e, qd) - accel(q - e, qd)) / (2 * eps)
                       for e in np.eye(3) * eps]).T
        dqd = np.array([(accel(q, qd + e) - accel(q, qd - e)) / (2 * eps)
                        for e in np.eye(3) * eps]).T
        k = max(k, np.abs(dq).sum(axis=1).max())
        d = max(d, np.abs(dqd).sum(axis=1).max())
    k, d = 1.1 * k, 1.1 * d        # margins: sampled maxima, first order in delta
    root = math.sqrt(d * d + 4 * k)
    r1, r2 = (d + root) / 2, (d - root) / 2
    return f / k * ((r2 * math.exp(r1 * duration) - r1 * math.exp(r2 * duration)) / (r2 - r1)
                    - 1.0)


def test_ppr_sim_follows_the_trajectory_open_loop(executor, ros_context):
    dynamics = urdf_node(ros_context, ns='ff')
    executor.add_node(dynamics)
    peer = Node('feed_forward_peer', context=ros_context)
    executor.add_node(peer)
    client = peer.create_client(ComputeTrajectoryEfforts, '/ff/compute_trajectory_efforts',
                                qos_profile=SERVICE_CLIENT_QOS)
    n = int(round(DURATION / H))
    times = np.arange(n + 1) * H
    q, qd, qdd = Swing.at(times), Swing.at(times, 1), Swing.at(times, 2)
    order = [1, 2, 0]                                 # the trajectory's own joint order
    request = trajectory([NAMES[i] for i in order],
                         [(q[k, order], qd[k, order], qdd[k, order]) for k in range(n)], H)
    answer = call(executor, client, ComputeTrajectoryEfforts.Request(trajectory=request))
    assert answer.success, answer.message
    back = [order.index(i) for i in range(3)]         # into the simulator's order d1, d2, theta3
    efforts = np.array([list(point.effort) for point in answer.trajectory.points])[:, back]
    np.testing.assert_allclose(efforts, exact_efforts(times[:n]), rtol=1e-9, atol=1e-9)

    sim = PPRSimNode(context=ros_context, parameter_overrides=[
        Parameter('publish_rate', value=1.0 / H),       # one RK4 step per tick
        Parameter('initial_position', value=[float(v) for v in q[0]]),
        Parameter('initial_velocity', value=[float(v) for v in qd[0]]),
        Parameter('initial_effort', value=[float(v) for v in efforts[0]])])
    try:
        assert sim.simulator.time_step == H
        # Not spun: its timer is ticked here, once per command, as the executor would at rate.
        error = [0.0]
        for k in range(n):
            sim._on_effort_array(Float64MultiArray(data=[float(v) for v in efforts[k]]))
            sim._on_timer()
            assert math.isclose(sim.simulator.time, (k + 1) * H)
            error.append(float(np.abs(np.array(sim.simulator.q) - q[k + 1]).max()))
        assert sim.counts['commands accepted'] == n and sim.counts['saturated'] == 0
    finally:
        sim.destroy_node()
    error = np.array(error)
    # u is increasing in t, so the bound at every sample is u(t_k)
    limits = np.array([bound(t) if t > 0 else 0.0 for t in times[::50]])
    assert np.all(error[::50] <= limits + 1e-12), (error[::50], limits)
    assert error.max() <= limits[-1]
    assert error.max() >= 0.1 * limits[-1], (error.max(), limits[-1])
