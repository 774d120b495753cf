# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 node ``ppr_dynamics``: joint forces and torques of the planar PPR arm.

Topics and services (relative names), joints d1, d2, theta3 (n = 3):
  joint_states      sensor_msgs/JointState               in: the arm's state (joints by name)
  joint_efforts     sensor_msgs/JointState               out: effort = [F1 N, F2 N, tau3 N.m]
  dynamics_terms    kinodyn_interfaces/DynamicsTerms     out: M, C q̇², G, K, P, L of the state
  gravity_efforts   std_msgs/Float64MultiArray           out: G(q) = [0, (mB + mC) g, ...]
  compute_dynamics  kinodyn_interfaces/srv/ComputeDynamics  exact terms for a given (q, q̇, q̈)
  compute_trajectory_efforts  kinodyn_interfaces/srv/ComputeTrajectoryEfforts  feed-forward

The stream (one output per accepted state on each topic, the input's header, q̈ by backward
differences, the rejections, the counts, /diagnostics) and the services are those of every kinodyn
dynamics node: :mod:`kinodyn.nodes.dynamics_node`. With ``robot_description`` set, the arm's
parameters come from the URDF (:mod:`kinodyn.nodes.ppr_parameters`). The mathematics lives in
:mod:`kinodyn.core.ppr` (scalar for the stream, batch for trajectories); this node only converts
messages. theta3's position differences are not unwrapped: the model's theta3 is an angle of
any value.
"""
from kinodyn.core import ppr
from kinodyn.nodes.dynamics_node import DynamicsNode
from kinodyn.nodes.ppr_parameters import (build_dynamics_config, DYNAMICS_DESCRIPTION,
                                          DYNAMICS_NODE_NAME, DYNAMICS_PARAMETERS, DynamicsConfig)
from kinodyn.ros.node_main import run_node
from kinodyn.ros.rclpy_compat import lean_executor


class PPRArmDynamics:
    """The PPR closed forms (:mod:`kinodyn.core.ppr`) of one arm, as DynamicsNode uses them."""

    __slots__ = ('params', 'joint_names')
    continuous = None            # no position differences wrap

    def __init__(self, params: ppr.PPRParams, joint_names):
        """Keep the arm's parameters and its joint names (d1, d2, theta3 in that order)."""
        self.params = params
        self.joint_names = tuple(joint_names)

    def dynamics_terms(self, q, qd, qdd) -> ppr.DynamicsTerms:
        """Return ppr.dynamics_terms of the state."""
        return ppr.dynamics_terms(self.params, q, qd, qdd)

    def effort(self, q, qd, qdd) -> ppr.Vec3:
        """Return ppr.inverse_dynamics of the state."""
        return ppr.inverse_dynamics(self.params, q, qd, qdd)

    def gravity_effort(self, q) -> ppr.Vec3:
        """Return ppr.gravity_effort of the configuration."""
        return ppr.gravity_effort(self.params, q)

    def inverse_dynamics_batch(self, q, qd, qdd):
        """Return ppr.inverse_dynamics_batch of the states, shape (N, 3)."""
        return ppr.inverse_dynamics_batch(self.params, q, qd, qdd)


class PPRDynamicsNode(DynamicsNode):
    """Publishes the PPR arm's efforts for its joint states; answers the dynamics services."""

    def __init__(self, **kwargs):
        super().__init__(DYNAMICS_NODE_NAME, DYNAMICS_PARAMETERS, build_dynamics_config,
                         DYNAMICS_DESCRIPTION, **kwargs)
        config = self._validated.model
        p = config.params
        self.get_logger().info(
            f'ready: mass_a={p.mass_a} kg, mass_b={p.mass_b} kg, mass_c={p.mass_c} kg, '
            f'a3={p.a3} m, gravity={p.gravity} m/s^2, joints {list(config.joint_names)}, '
            f'max_dt={config.max_dt} s')

    def _arm_of(self, config: DynamicsConfig) -> PPRArmDynamics:
        return PPRArmDynamics(config.params, config.joint_names)


def main(args=None):
    return run_node(PPRDynamicsNode, args, lean_executor)


if __name__ == '__main__':
    raise SystemExit(main())
