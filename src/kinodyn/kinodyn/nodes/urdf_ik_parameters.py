# SPDX-License-Identifier: Apache-2.0
"""
The parameters of ``urdf_ik``, declared once; the configuration they build.

Read by the node, the ``kinodyn`` command and the generated documentation (the table of
docs/urdf_ik.md, config/urdf_ik.yaml).
"""
from typing import NamedTuple

from kinodyn.core import chain_ik
from kinodyn.ros.diagnostics import PERIOD_PARAMETER
from kinodyn.ros.parameters import MAX_BATCH_POSES_PARAMETER, ParameterSpec, ROBOT_DESCRIPTION
from rclpy.parameter import Parameter

NODE_NAME = 'urdf_ik'

PARAMETERS = (
    ParameterSpec(ROBOT_DESCRIPTION, '',
                  'The URDF of the robot, as text (what robot_state_publisher takes): the '
                  'chain from base_link to tip_link, its joint axes and limits. A change at '
                  'run time rebuilds the solver (refused, with the reason, when the new chain '
                  'is).',
                  'a URDF whose chain from base_link to tip_link has 1 to 6 revolute or '
                  'continuous joints besides the free ones, no prismatic or mimic joint, and '
                  'axes of a family EAIK solves', required=True),
    ParameterSpec('base_link', '',
                  "The frame of the requested pose; empty: the URDF's root link.",
                  'empty, or a link of the URDF above tip_link'),
    ParameterSpec('tip_link', '',
                  "The frame to place, as in MoveIt's kinematics group (e.g. tool0); the chain "
                  'is the moving joints from base_link to it; joints outside the chain '
                  '(fingers, mimic pairs, other arms) are ignored.',
                  'a link of the URDF below base_link', required=True),
    ParameterSpec('free_joints', [],
                  "For chains of more than six joints: the joints whose value the request's "
                  "seed gives (IKFast's free parameters); they stay in joint_names and in "
                  "every solution with the seed's value. A 7-joint chain with none named is "
                  'refused, naming the joints that would give a closed form.',
                  'joints of the chain, each once', value_type=Parameter.Type.STRING_ARRAY),
    ParameterSpec('geometry_tolerance', chain_ik.DEFAULT_GEOMETRY_TOLERANCE,
                  "How far [m, rad] an axis may be from a family's ideal geometry (parallel or "
                  'meeting axes) and still be solved through it; each solution is then refined '
                  'on the real chain until it passes the FK check (1e-9 m, 1e-9 rad). Refused '
                  '(with the reason) when the idealisation is more than the refinement undoes: '
                  'the poses of 32 sample configurations are solved at start-up and each must '
                  'be found again.',
                  'in [0, 0.1)', value_range=(0.0, 0.1)),
    PERIOD_PARAMETER,
    MAX_BATCH_POSES_PARAMETER,
)


class URDFIKConfig(NamedTuple):
    """
    What the parameters of urdf_ik describe.

    ik: the solver of the default callback group; batch_ik: the same chain with Pinocchio data
    of its own, for solve_ik_batch on its worker thread.
    """

    ik: chain_ik.ChainIK
    batch_ik: chain_ik.ChainIK


def build_config(values) -> URDFIKConfig:
    """Return the configuration of urdf_ik; ValueError says why the values give none."""
    ik = chain_ik.ChainIK(values[ROBOT_DESCRIPTION], values['tip_link'], values['base_link'],
                          list(values['free_joints']), values['geometry_tolerance'])
    return URDFIKConfig(ik, ik.with_own_data())
