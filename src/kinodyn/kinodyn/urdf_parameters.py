# SPDX-License-Identifier: Apache-2.0
"""
The parameters of ``urdf_dynamics``, declared once; the configuration they build.

Read by the node and the generated documentation (the table of docs/urdf_dynamics.md,
config/urdf_dynamics.yaml).
"""
from typing import NamedTuple

from kinodyn import rigid_body, urdf
from kinodyn.diagnostics import PERIOD_PARAMETER
from kinodyn.estimation import check_max_dt
from kinodyn.parameters import ParameterSpec, ROBOT_DESCRIPTION
from kinodyn.ppr_parameters import MAX_DT
from rclpy.parameter import Parameter

NODE_NAME = 'urdf_dynamics'

PARAMETERS = (
    ParameterSpec(ROBOT_DESCRIPTION, '',
                  'The URDF of the arm, as text (what robot_state_publisher takes): its moving '
                  "joints, their axes and limits, and the links' inertias. A change at run "
                  'time restarts the stream.',
                  'a fixed-base arm of revolute, continuous, prismatic and fixed joints: no '
                  'floating, planar or mimic joint', required=True),
    ParameterSpec('joint_names', [],
                  'Order of the joints in every output and in the service arrays: empty for '
                  "every moving joint in Pinocchio's model order (depth-first from the root "
                  'link), or else a permutation of the moving joints.',
                  'empty, or each moving joint exactly once',
                  value_type=Parameter.Type.STRING_ARRAY),
    ParameterSpec('gravity', list(rigid_body.DEFAULT_GRAVITY),
                  "Gravitational acceleration in the root link's frame [m/s^2] (REP 103: z up).",
                  '3 finite values'),
    MAX_DT,
    PERIOD_PARAMETER,
)


class URDFDynamicsConfig(NamedTuple):
    """What the parameters of urdf_dynamics describe."""

    description: str
    arm: rigid_body.RigidBodyArm
    max_dt: float


def build_config(values) -> URDFDynamicsConfig:
    """Return the configuration of urdf_dynamics; ValueError says why the values give none."""
    description = values[ROBOT_DESCRIPTION]
    try:
        arm = rigid_body.RigidBodyArm(description, values['joint_names'], values['gravity'])
    except urdf.InvalidDescription as exc:
        raise ValueError(f'robot_description: {exc}') from None
    return URDFDynamicsConfig(description, arm, check_max_dt(values['max_dt']))
