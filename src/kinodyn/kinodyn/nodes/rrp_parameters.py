# SPDX-License-Identifier: Apache-2.0
"""
The parameters of the RRP inverse-kinematics node ``rrp_ik``, declared once.

Read by the node, by the ``kinodyn`` command (to rebuild the node's arm from its parameters)
and by the generated documentation.
"""
import math

from kinodyn.core import rrp, urdf
from kinodyn.ros.diagnostics import PERIOD_PARAMETER
from kinodyn.ros.parameters import (Description, MAX_BATCH_POSES_PARAMETER, ParameterSpec,
                                    robot_description_spec)

NODE_NAME = 'rrp_ik'

PARAMETERS = (
    ParameterSpec('a1', 1.0, 'Length of link 1 [m].', '> 0, finite',
                  value_range=(0.0, math.inf)),
    ParameterSpec('joint_names', list(rrp.DEFAULT_JOINT_NAMES),
                  'Names of the joints theta1, theta2 (revolute) and d3 (prismatic), in that '
                  'order, used in answers and looked up in joint states.',
                  '3 distinct non-empty names'),
    ParameterSpec('theta1_limits', [-math.pi, math.pi],
                  'Inclusive [lower, upper] limits of theta1 [rad]; an angle is within them when '
                  'some 2*pi-equivalent of it is.', 'finite, lower <= upper'),
    ParameterSpec('theta2_limits', [-math.pi, math.pi],
                  'Inclusive [lower, upper] limits of theta2 [rad], as for theta1.',
                  'finite, lower <= upper'),
    ParameterSpec('d3_limits', [0.0, 2.0],
                  'Inclusive [lower, upper] limits of the prismatic joint d3 [m].',
                  'finite, lower <= upper'),
    ParameterSpec('singularity_tolerance', 1e-9,
                  'Relative tolerance: the two branches coincide (workspace boundary) when '
                  '|a1^2 - h^2| <= tolerance * a1^2.', 'in [0, 1)', value_range=(0.0, 1.0)),
)
# What robot_description sets: the geometry, the limits and the joint names (the URDF's).
DESCRIPTION = Description(read=urdf.rrp_parameters_from_urdf,
                          names=('a1', 'theta1_limits', 'theta2_limits', 'd3_limits',
                                 'joint_names'))
# The largest solve_ik_batch: a batch of 10^6 poses takes ~1.3 s and ~230 MB of the node's
# memory (BENCHMARKS.md).
PARAMETERS += (robot_description_spec(DESCRIPTION.names), PERIOD_PARAMETER,
               MAX_BATCH_POSES_PARAMETER)


def build_arm(values) -> rrp.RRPArm:
    """Return the arm the parameter values describe; ValueError says why they do not."""
    return rrp.RRPArm.from_parameters(values)
