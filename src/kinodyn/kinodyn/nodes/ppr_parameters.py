# SPDX-License-Identifier: Apache-2.0
"""
The parameters of the PPR arm's nodes ``ppr_dynamics`` and ``ppr_sim``, declared once.

The arm's own parameters are shared by both nodes, so that they read the same names from the
same YAML section; each node adds its own. Read by the nodes, the ``kinodyn`` command, the demo
and the generated documentation.
"""
import math
from typing import NamedTuple, Tuple

from kinodyn.core import ppr, simulation, urdf
from kinodyn.core.estimation import check_max_dt
from kinodyn.core.reasons import listed
from kinodyn.ros.diagnostics import PERIOD_PARAMETER
from kinodyn.ros.parameters import Description, ParameterSpec, robot_description_spec

DYNAMICS_NODE_NAME = 'ppr_dynamics'
SIM_NODE_NAME = 'ppr_sim'
INF = math.inf

ARM_PARAMETERS = (
    ParameterSpec('mass_a', 2.0, 'Point mass mA at A, carried by joint d1 only [kg].',
                  '>= 0, finite', value_range=(0.0, INF)),
    ParameterSpec('mass_b', 1.5, 'Point mass mB at B, carried by joints d1 and d2 [kg].',
                  '> 0, finite (mB = 0 makes the mass matrix singular at sin(theta3) = 0)',
                  value_range=(0.0, INF)),
    ParameterSpec('mass_c', 0.5, 'Point mass mC at C, the end of link 3 [kg].',
                  '> 0, finite (mC = 0 leaves theta3 without inertia)', value_range=(0.0, INF)),
    ParameterSpec('a3', 0.4, 'Length of link 3, from B to C [m].',
                  '> 0, finite (a3 = 0 leaves theta3 without inertia)', value_range=(0.0, INF)),
    ParameterSpec('gravity', 9.81, 'Gravitational acceleration g, acting along -Y0 [m/s^2].',
                  'finite'),
    ParameterSpec('joint_names', list(ppr.JOINT_NAMES),
                  'Names of the joints d1, d2 (prismatic) and theta3 (revolute), in that order, '
                  'as they appear in joint states and effort messages.',
                  '3 distinct non-empty names'),
)
# What robot_description sets (gravity stays a parameter: a URDF has no gravity). ppr_sim also
# takes its hard stops and its effort and velocity limits from the joints' <limit>.
DYNAMICS_DESCRIPTION = Description(read=urdf.ppr_parameters_from_urdf,
                                   names=('mass_a', 'mass_b', 'mass_c', 'a3', 'joint_names'))


def _sim_values_from_urdf(text: str) -> dict:
    """
    Return what ppr_sim reads from a URDF.

    A joint without an effort or velocity limit (a continuous one may have no <limit>) keeps
    the generous default bound.
    """
    values = urdf.ppr_parameters_from_urdf(text)
    for name, defaults in (('effort_limits', simulation.DEFAULT_EFFORT_LIMITS),
                           ('velocity_limits', simulation.DEFAULT_VELOCITY_LIMITS)):
        values[name] = [v if math.isfinite(v) else d for v, d in zip(values[name], defaults)]
    return values


SIM_DESCRIPTION = Description(read=_sim_values_from_urdf,
                              names=DYNAMICS_DESCRIPTION.names + (
                                  'position_lower_limits', 'position_upper_limits',
                                  'effort_limits', 'velocity_limits'))
ARM_PARAMETERS += (robot_description_spec(DYNAMICS_DESCRIPTION.names), PERIOD_PARAMETER)
ARM_PARAMETER_NAMES = tuple(spec.name for spec in ARM_PARAMETERS)

# The stream's own parameter, declared once for both dynamics nodes (urdf_dynamics too).
MAX_DT = ParameterSpec('max_dt', 0.1,
                       'Longest gap between the stamps of two joint states that still counts as '
                       'one stream [s]; after a longer gap (or a stamp that does not increase) '
                       'the next state starts a new stream and has no acceleration estimate.',
                       '> 0, finite', value_range=(0.0, INF))

DYNAMICS_PARAMETERS = ARM_PARAMETERS + (MAX_DT,)

# What every simulator declares (ppr_sim, urdf_sim), declared once.
PUBLISH_CLOCK = ParameterSpec(
    'publish_clock', True,
    'Publish the simulation time on /clock (rosgraph_msgs/Clock), as simulators do: nodes '
    'started with use_sim_time:=true then run on it.', '', read_only=True)
PUBLISH_RATE = ParameterSpec('publish_rate', 500.0,
                             'Rate of joint_states, in simulated time [Hz].',
                             '> 0, finite, at most 1 / time_step', value_range=(0.0, INF),
                             read_only=True)
TIME_STEP = ParameterSpec('time_step', 0.001, 'Fixed integration step of RK4 [s].', '(0, 0.1]',
                          value_range=(0.0, simulation.MAX_TIME_STEP), read_only=True)

SIM_PARAMETERS = ARM_PARAMETERS + (
    PUBLISH_CLOCK,
    PUBLISH_RATE,
    TIME_STEP,
    ParameterSpec('initial_position', [0.0, 0.0, 0.0],
                  'Initial [d1 m, d2 m, theta3 rad]; applied at start-up.', '3 finite values',
                  read_only=True),
    ParameterSpec('initial_velocity', [0.0, 0.0, 0.0],
                  'Initial [d1 m/s, d2 m/s, theta3 rad/s]; applied at start-up.',
                  '3 finite values', read_only=True),
    ParameterSpec('initial_effort', [0.0, 0.0, 0.0],
                  'Effort [F1 N, F2 N, tau3 N.m] held from start-up until the first command '
                  '(e.g. the gravity effort G(q0) to start at rest).', '3 finite values',
                  read_only=True),
    ParameterSpec('position_lower_limits', [-INF, -INF, -INF],
                  'Hard stops [d1 m, d2 m, theta3 rad]: a joint reaching one stops there, its '
                  'velocity into the limit zeroed. -.inf: no limit.', 'not NaN, <= upper'),
    ParameterSpec('position_upper_limits', [INF, INF, INF],
                  'Upper hard stops, as position_lower_limits. .inf: no limit.',
                  'not NaN, >= lower'),
    ParameterSpec('effort_limits', list(simulation.DEFAULT_EFFORT_LIMITS),
                  'Largest |effort| per joint [F1 N, F2 N, tau3 N.m]: a command beyond it is '
                  'saturated (counted, and logged once per episode of saturated commands).',
                  '3 finite values > 0'),
    ParameterSpec('velocity_limits', list(simulation.DEFAULT_VELOCITY_LIMITS),
                  'Largest |velocity| per joint [d1 m/s, d2 m/s, theta3 rad/s]: the simulated '
                  'velocity stops there, as at a hard stop.', '3 finite values > 0'),
)


class ArmConfig(NamedTuple):
    """The PPR arm the parameters describe."""

    params: ppr.PPRParams
    joint_names: Tuple[str, str, str]


def check_joint_names(names) -> Tuple[str, str, str]:
    """Return ``names`` as a tuple, or ValueError unless they are 3 distinct non-empty strings."""
    names = tuple(names)
    if (len(names) != 3 or len(set(names)) != 3
            or not all(isinstance(n, str) and n.strip() for n in names)):
        raise ValueError(f'joint_names must be 3 distinct non-empty names, got {listed(names)}')
    return names


def build_arm(values) -> ArmConfig:
    """Return the arm the parameter values describe; ValueError says why they do not."""
    return ArmConfig(ppr.PPRParams.from_parameters(values),
                     check_joint_names(values['joint_names']))


class DynamicsConfig(NamedTuple):
    """What the parameters of ppr_dynamics describe."""

    params: ppr.PPRParams
    joint_names: Tuple[str, str, str]
    max_dt: float


def build_dynamics_config(values) -> DynamicsConfig:
    """Return the configuration of ppr_dynamics; ValueError says why the values give none."""
    arm = build_arm(values)
    return DynamicsConfig(arm.params, arm.joint_names, check_max_dt(values['max_dt']))


class SimConfig:
    """
    What the parameters of ppr_sim describe (validated on construction).

    The attributes every simulator's configuration has (:mod:`kinodyn.nodes.sim_node`): ``arm``
    (with ``joint_names``), ``time_step``, ``publish_rate``, ``initial_state`` (position,
    velocity, effort), ``position_limits``, ``effort_limits``, ``velocity_limits``.
    """

    def __init__(self, values):
        """Check ``values``; ValueError says why they describe no simulation."""
        self.arm = build_arm(values)
        self.time_step = simulation.check_time_step(values['time_step'])
        self.publish_rate = simulation.check_publish_rate(values['publish_rate'], self.time_step)
        self.initial_state = [simulation.check_initial(name, values[name], 3)
                              for name in ('initial_position', 'initial_velocity',
                                           'initial_effort')]
        lower, upper = values['position_lower_limits'], values['position_upper_limits']
        if len(lower) != 3 or len(upper) != 3:
            raise ValueError('position_lower_limits and position_upper_limits need 3 values each')
        self.position_limits = simulation.check_position_limits(list(zip(lower, upper)))
        self.effort_limits = simulation.check_magnitude_limits('effort_limits',
                                                               values['effort_limits'])
        self.velocity_limits = simulation.check_magnitude_limits('velocity_limits',
                                                                 values['velocity_limits'])
