# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 node ``ppr_sim``: a simulated PPR arm that obeys its Lagrangian dynamics.

Topics (relative names), as every kinodyn simulator (:mod:`kinodyn.nodes.sim_node`):
  joint_states           sensor_msgs/JointState          out: q, q̇ and the applied effort,
                                                          stamped with the simulation clock
  effort_commands        std_msgs/Float64MultiArray      in: [F1 N, F2 N, tau3 N.m] (the
                                                          message of ros2_control's forward
                                                          command controller)
  joint_effort_commands  sensor_msgs/JointState          in: effort by joint name

The latest valid command holds until the next (at start, ``initial_effort``: zero by
default). A command of the wrong length or with a non-finite value is rejected with a
throttled warning; the simulation keeps running. A command beyond ``effort_limits`` is
saturated (counted; said once per episode, which ends with the first unsaturated command);
velocities stop at ``velocity_limits``; a step that would make the state non-finite is refused
and the state holds. ``counts`` holds what was accepted, rejected, saturated and refused. The
integration (RK4 with a fixed ``time_step``) lives in :mod:`kinodyn.core.simulation`, with the PPR
arm's closed-form forward dynamics (:mod:`kinodyn.core.ppr`).
"""
from kinodyn.core import simulation
from kinodyn.nodes.ppr_parameters import SIM_DESCRIPTION, SIM_NODE_NAME, SIM_PARAMETERS, SimConfig
from kinodyn.nodes.sim_node import SimNode
from kinodyn.ros.node_main import run_node
from kinodyn.ros.rclpy_compat import lean_executor


class PPRSimNode(SimNode):
    """Integrates the PPR arm under the latest effort command and publishes its joint states."""

    def __init__(self, **kwargs):
        super().__init__(SIM_NODE_NAME, SIM_PARAMETERS, SimConfig, SIM_DESCRIPTION, **kwargs)
        config = self._config.model
        position, velocity, _ = config.initial_state
        self.get_logger().info(
            f'ready: publishing joint_states at {config.publish_rate:g} Hz, RK4 step '
            f'{config.time_step:g} s, q0 = {list(position)}, qd0 = {list(velocity)}')

    def _simulator(self, config: SimConfig, q, qd, time: float) -> simulation.PPRSimulator:
        return simulation.PPRSimulator(config.arm.params, q, qd, config.time_step,
                                       config.position_limits, time=time,
                                       velocity_limits=config.velocity_limits)


def main(args=None):
    return run_node(PPRSimNode, args, lean_executor)


if __name__ == '__main__':
    raise SystemExit(main())
