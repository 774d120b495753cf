# SPDX-License-Identifier: Apache-2.0
"""
The demo motions: of the PPR arm (``make demo``, ``kinodyn plot dynamics``), and the UR5's pose.

Gravity compensation plus a PD controller that tracks a sinusoid in each joint,
  tau = G(q) + Kp (q_ref(t) - q) + Kd (qd_ref(t) - qd),  q_ref = q0 + A sin(2 pi f t).
A pure sinusoidal force would make the prismatic joints drift (nothing pulls them back); the
PD terms keep the motion bounded and smooth. Gains: a 2 Hz, 0.7-damped loop on the diagonal
of M at theta3 = 0. Pure Python: no ROS imports.
"""
import math
from typing import Callable, Sequence, Tuple

from kinodyn.core import ppr

# The UR5 held against gravity (make demo, kinodyn plot gravity): upper arm raised, forearm
# and wrist reaching out, far from hanging down [rad].
UR5_HOLD_POSITION = (0.3, -0.6, 0.8, -1.0, -1.2, 0.5)
UR5_DESCRIPTION = 'ur5.urdf'                  # installed in share/kinodyn/urdf/

REFERENCE_AMPLITUDE = (0.10, 0.05, 0.6)      # m, m, rad
REFERENCE_FREQUENCY = (0.5, 0.8, 0.6)        # Hz
LOOP_FREQUENCY = 2.0                          # Hz
LOOP_DAMPING = 0.7


def tracking_effort(params: ppr.PPRParams, q0: Sequence[float] = (0.0, 0.0, 0.0)
                    ) -> Callable[[float, Sequence[float], Sequence[float]], Tuple[float, ...]]:
    """Return the demo motion's effort law: effort(t, q, qd) -> (F1 [N], F2 [N], tau3 [N·m])."""
    inertia = (params.mass_a + params.mass_b + params.mass_c, params.mass_b + params.mass_c,
               params.mass_c * params.a3 ** 2)
    wn = 2.0 * math.pi * LOOP_FREQUENCY
    kp = tuple(m * wn * wn for m in inertia)
    kd = tuple(2.0 * LOOP_DAMPING * wn * m for m in inertia)
    omega = tuple(2.0 * math.pi * f for f in REFERENCE_FREQUENCY)
    q0 = tuple(float(v) for v in q0)

    def effort(t, q, qd):
        gravity = ppr.gravity_effort(params, q)
        return tuple(
            gravity[i]
            + kp[i] * (q0[i] + REFERENCE_AMPLITUDE[i] * math.sin(omega[i] * t) - q[i])
            + kd[i] * (REFERENCE_AMPLITUDE[i] * omega[i] * math.cos(omega[i] * t) - qd[i])
            for i in range(3))
    return effort
