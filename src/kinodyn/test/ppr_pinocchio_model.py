# SPDX-License-Identifier: Apache-2.0
"""
The spec's PPR arm as a Pinocchio model, built independently of kinodyn.core.ppr.

Used as an oracle by test_ppr_pinocchio.py and as the baseline of bench/cores.py. The plane of
motion is (y, z) with x = 0: joint 1 slides along Z, joint 2 along Y, joint 3 turns about X;
point masses A and B at the origins of bodies 1 and 2, C at (0, 0, -a3) in body 3
(R_x(theta3) (0, 0, -a3) = (0, a3 sin theta3, -a3 cos theta3), C of the spec); gravity -Y.
"""
import numpy as np
import pinocchio as pin


def build_model(p) -> pin.Model:
    """
    Build the model of the arm with parameters ``p``.

    ``p`` is a kinodyn.core.ppr.PPRParams, or anything with its mass_a, mass_b, mass_c, a3 and
    gravity.
    """
    model = pin.Model()
    identity = pin.SE3.Identity()
    zero_rot = np.zeros((3, 3))

    j1 = model.addJoint(0, pin.JointModelPZ(), identity, 'd1')
    model.appendBodyToJoint(j1, pin.Inertia(p.mass_a, np.zeros(3), zero_rot), identity)
    j2 = model.addJoint(j1, pin.JointModelPY(), identity, 'd2')
    model.appendBodyToJoint(j2, pin.Inertia(p.mass_b, np.zeros(3), zero_rot), identity)
    j3 = model.addJoint(j2, pin.JointModelRX(), identity, 'theta3')
    model.appendBodyToJoint(j3, pin.Inertia(p.mass_c, np.array([0.0, 0.0, -p.a3]), zero_rot),
                            identity)
    model.gravity = pin.Motion(np.array([0.0, -p.gravity, 0.0]), np.zeros(3))
    assert (model.nq, model.nv) == (3, 3)
    return model
