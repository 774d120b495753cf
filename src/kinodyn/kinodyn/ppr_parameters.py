"""The PPR arm's ROS parameters and QoS, shared by ppr_dynamics and ppr_sim (one definition,
so the two nodes read the same names from the same YAML section)."""
from typing import NamedTuple, Tuple

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from kinodyn import ppr
from kinodyn.parameters import ParameterSpec

ARM_PARAMETERS = (
    ParameterSpec('mass_a', 2.0, 'Point mass mA at A, carried by joint d1 only [kg].',
                  '>= 0, finite'),
    ParameterSpec('mass_b', 1.5, 'Point mass mB at B, carried by joints d1 and d2 [kg].',
                  '> 0, finite (mB = 0 makes the mass matrix singular at sin(theta3) = 0)'),
    ParameterSpec('mass_c', 0.5, 'Point mass mC at C, the end of link 3 [kg].',
                  '> 0, finite (mC = 0 leaves theta3 without inertia)'),
    ParameterSpec('a3', 0.4, 'Length of link 3, from B to C [m].',
                  '> 0, finite (a3 = 0 leaves theta3 without inertia)'),
    ParameterSpec('gravity', 9.81, 'Gravitational acceleration g, acting along -Y0 [m/s^2].',
                  'finite'),
    ParameterSpec('joint_names', list(ppr.JOINT_NAMES),
                  'Names of the joints d1, d2 (prismatic) and theta3 (revolute), in that order, '
                  'as they appear in joint states and effort messages.',
                  '3 distinct non-empty names'),
)

# Joint states in, efforts and commands: reliable, keep last 10, volatile.
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                 reliability=ReliabilityPolicy.RELIABLE)


class ArmConfig(NamedTuple):
    params: ppr.PPRParams
    joint_names: Tuple[str, str, str]


def check_joint_names(names) -> Tuple[str, str, str]:
    """``names`` as a tuple, or ValueError unless they are 3 distinct non-empty strings."""
    names = tuple(names)
    if (len(names) != 3 or len(set(names)) != 3
            or not all(isinstance(n, str) and n.strip() for n in names)):
        raise ValueError(f'joint_names must be 3 distinct non-empty names, got {list(names)}')
    return names


def build_arm(values) -> ArmConfig:
    """The arm the parameter values describe; ValueError says why they do not."""
    return ArmConfig(ppr.PPRParams(values['mass_a'], values['mass_b'], values['mass_c'],
                                   values['a3'], values['gravity']),
                     check_joint_names(values['joint_names']))
