# SPDX-License-Identifier: Apache-2.0
"""
The parameters of ``urdf_dynamics`` and ``urdf_sim``, declared once; the configurations they build.

Read by the nodes and the generated documentation (the tables of docs/urdf_dynamics.md and
docs/urdf_sim.md, config/urdf_dynamics.yaml, config/urdf_sim.yaml).
"""
from dataclasses import replace
from typing import NamedTuple

from kinodyn.core import rigid_body, simulation, urdf
from kinodyn.core.estimation import check_max_dt
from kinodyn.nodes.ppr_parameters import MAX_DT, PUBLISH_CLOCK, PUBLISH_RATE, TIME_STEP
from kinodyn.ros.diagnostics import PERIOD_PARAMETER
from kinodyn.ros.parameters import ParameterSpec, ROBOT_DESCRIPTION
import numpy as np
from rclpy.parameter import Parameter

NODE_NAME = 'urdf_dynamics'
SIM_NODE_NAME = 'urdf_sim'

DESCRIPTION_SPEC = ParameterSpec(
    ROBOT_DESCRIPTION, '',
    'The URDF of the arm, as text (what robot_state_publisher takes): its moving joints, their '
    "axes and limits, and the links' inertias; mimic joints follow their primary. A change at "
    'run time restarts the stream.',
    'a fixed-base arm of revolute, continuous, prismatic, fixed and mimic joints: no floating '
    'or planar joint', required=True)
JOINT_NAMES_SPEC = ParameterSpec(
    'joint_names', [],
    'Order of the joints in every output and in the service arrays: empty for every '
    "independent moving joint in Pinocchio's model order (depth-first from the root link), or "
    'else a permutation of them. Mimic joints are not among them.',
    'empty, or each independent moving joint exactly once', value_type=Parameter.Type.STRING_ARRAY)
GRAVITY_SPEC = ParameterSpec(
    'gravity', list(rigid_body.DEFAULT_GRAVITY),
    "Gravitational acceleration in the root link's frame [m/s^2] (REP 103: z up).",
    '3 finite values')

PARAMETERS = (DESCRIPTION_SPEC, JOINT_NAMES_SPEC, GRAVITY_SPEC, MAX_DT, PERIOD_PARAMETER)


def _initial(name: str, what: str) -> ParameterSpec:
    return ParameterSpec(name, [], f'Initial {what} in joint_names order; empty: all zero. '
                         'Applied at start-up.', 'empty, or one finite value per joint',
                         read_only=True, value_type=Parameter.Type.DOUBLE_ARRAY)


SIM_PARAMETERS = (
    replace(DESCRIPTION_SPEC, read_only=True, description=(
        'The URDF of the arm, as text (what robot_state_publisher takes): its moving joints, '
        "their axes, limits and <dynamics damping>, the links' inertias; mimic joints follow "
        'their primary. The <limit> position range of a joint is a hard stop, its effort and '
        'velocity the largest |effort| and |velocity| (where not given: 1000 N.m and 100 '
        'rad/s for a revolute joint, 10000 N and 100 m/s for a prismatic one).')),
    replace(JOINT_NAMES_SPEC, read_only=True, description=(
        'Order of the joints in effort_commands and the initial_* parameters: empty for every '
        "independent moving joint in Pinocchio's model order (depth-first from the root link), "
        'or else a permutation of them. joint_states lists them, then the mimic joints.')),
    GRAVITY_SPEC,
    ParameterSpec('damping', True,
                  "Apply the joints' viscous damping, -d q̇ with d from <dynamics damping> "
                  '(a mimic joint adds multiplier^2 d to its primary). <dynamics friction> is '
                  'not simulated.', ''),
    PUBLISH_CLOCK,
    PUBLISH_RATE,
    TIME_STEP,
    _initial('initial_position', 'positions [m or rad]'),
    _initial('initial_velocity', 'velocities [m/s or rad/s]'),
    _initial('initial_effort', 'efforts [N or N.m], held until the first command (e.g. the '
             'gravity effort G(q0) to start at rest)'),
    PERIOD_PARAMETER,
)


class URDFDynamicsConfig(NamedTuple):
    """What the parameters of urdf_dynamics describe."""

    description: str
    arm: rigid_body.RigidBodyArm
    max_dt: float


def _arm(values) -> rigid_body.RigidBodyArm:
    try:
        return rigid_body.RigidBodyArm(values[ROBOT_DESCRIPTION], values['joint_names'],
                                       values['gravity'])
    except urdf.InvalidDescription as exc:
        raise ValueError(f'robot_description: {exc}') from None


def build_config(values) -> URDFDynamicsConfig:
    """Return the configuration of urdf_dynamics; ValueError says why the values give none."""
    return URDFDynamicsConfig(values[ROBOT_DESCRIPTION], _arm(values),
                              check_max_dt(values['max_dt']))


class URDFSimConfig:
    """
    What the parameters of urdf_sim describe (validated on construction).

    The attributes of every simulator's configuration (see ppr_parameters.SimConfig), and
    ``damping``: per joint, the viscous damping applied (zeros when the parameter is false).
    """

    def __init__(self, values):
        """Check ``values``; ValueError says why they describe no simulation."""
        self.arm = arm = _arm(values)
        joints = urdf.arm_joints(values[ROBOT_DESCRIPTION])
        self.time_step = simulation.check_time_step(values['time_step'])
        self.publish_rate = simulation.check_publish_rate(values['publish_rate'], self.time_step)
        self.initial_state = [
            simulation.check_initial(name, values[name] if len(values[name]) else [0.0] * arm.n,
                                     arm.n)
            for name in ('initial_position', 'initial_velocity', 'initial_effort')]
        self.position_limits, self.effort_limits, self.velocity_limits = (
            simulation.rigid_body_limits(arm, joints))
        self.damping = (simulation.rigid_body_damping(arm, joints) if values['damping']
                        else (0.0,) * arm.n)
        self.dynamics = simulation.rigid_body_dynamics(arm, self.damping)
        # a joint that moves no mass has no acceleration: refused here, not as NaN later
        position = simulation.apply_hard_stops(self.initial_state[0], self.initial_state[1],
                                               self.position_limits)[0]
        mass = arm.mass_matrix(position)
        try:
            np.linalg.cholesky(mass)
        except np.linalg.LinAlgError:
            weakest = arm.joint_names[int(np.argmin(np.diag(mass)))]
            raise ValueError(f'robot_description: the mass matrix is singular at the initial '
                             f'position: joint {weakest!r} moves (almost) no mass or inertia, '
                             'so its acceleration is not defined') from None
