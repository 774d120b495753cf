# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 node ``urdf_dynamics``: inverse dynamics of any fixed-base arm from its URDF.

The parameter ``robot_description`` is the URDF; :mod:`kinodyn.core.rigid_body` computes with
Pinocchio. Topics and services are those of every kinodyn dynamics node
(:mod:`kinodyn.nodes.dynamics_node`), in the order of ``joint_names`` (empty: Pinocchio's model
order): joint_states in; joint_efforts, dynamics_terms and gravity_efforts out;
compute_dynamics and compute_trajectory_efforts. Positions of continuous joints are angles,
and their differences are unwrapped across ±π when q̇ is estimated. An accepted run-time
change of robot_description or joint_names restarts the stream.
"""
from kinodyn.nodes.dynamics_node import DynamicsNode
from kinodyn.nodes.urdf_parameters import build_config, NODE_NAME, PARAMETERS, URDFDynamicsConfig
from kinodyn.ros.node_main import run_node
from kinodyn.ros.rclpy_compat import lean_executor


class URDFDynamicsNode(DynamicsNode):
    """Publishes the efforts of the arm its URDF describes; answers the dynamics services."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, PARAMETERS, build_config, **kwargs)
        config = self._validated.model
        arm = config.arm
        joints = ', '.join(f'{name} ({kind})' for name, kind in zip(arm.joint_names,
                                                                    arm.joint_types))
        self.get_logger().info(
            f'ready: robot {arm.robot_name!r}, {arm.n} joints: {joints}; gravity '
            f'{list(arm.gravity)} m/s^2, max_dt={config.max_dt} s')

    def _arm_of(self, config: URDFDynamicsConfig):
        return config.arm

    def _stream_key(self, config: URDFDynamicsConfig, arm):
        return config.description, arm.joint_names


def main(args=None):
    return run_node(URDFDynamicsNode, args, lean_executor)


if __name__ == '__main__':
    raise SystemExit(main())
