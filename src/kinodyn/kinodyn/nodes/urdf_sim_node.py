# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 node ``urdf_sim``: any fixed-base arm, simulated from its URDF.

The parameter ``robot_description`` is the URDF; the forward dynamics are Pinocchio's
(articulated-body algorithm; for an arm with mimic joints, M and the non-linear effects
and a solve: :mod:`kinodyn.core.rigid_body`), integrated by the simulation core of ``ppr_sim``
(:mod:`kinodyn.core.simulation`: RK4 at ``time_step``). Topics are those of every kinodyn simulator
(:mod:`kinodyn.nodes.sim_node`): joint_states out at ``publish_rate`` (every moving joint: the
independent ones in ``joint_names`` order, then the mimic joints, which follow their primary
in position and velocity, with effort 0: the pair's effort is the primary's), effort_commands
(n values in ``joint_names`` order) and joint_effort_commands (by name) in, /clock.

The URDF's ``<limit>`` position range is each joint's hard stop, its effort and velocity the
simulator's limits (defaults by type where not given); ``<dynamics damping>`` is applied as a
viscous effort −d q̇ while ``damping`` is true; ``<dynamics friction>`` is not simulated.
robot_description and joint_names are read-only (they fix the simulated joints); gravity and
damping may change at run time, the state kept.
"""
from kinodyn.core import simulation
from kinodyn.nodes.sim_node import SimNode
from kinodyn.nodes.urdf_parameters import SIM_NODE_NAME, SIM_PARAMETERS, URDFSimConfig
from kinodyn.ros.node_main import run_node
from kinodyn.ros.rclpy_compat import lean_executor


class URDFSimNode(SimNode):
    """Integrates the arm its URDF describes and publishes its joint states."""

    def __init__(self, **kwargs):
        super().__init__(SIM_NODE_NAME, SIM_PARAMETERS, URDFSimConfig, **kwargs)
        config = self._config.model
        arm = config.arm
        mimics = ''.join(f', {name} (mimics {arm.joint_names[primary]})'
                         for name, primary, _, _ in arm.mimics)
        damped = ([f'{name} {d:g}' for name, d in zip(arm.joint_names, config.damping) if d]
                  or ['none'])
        self.get_logger().info(
            f'ready: robot {arm.robot_name!r}, joints {", ".join(arm.joint_names)}{mimics}; '
            f'publishing joint_states at {config.publish_rate:g} Hz, RK4 step '
            f'{config.time_step:g} s; damping: {", ".join(damped)}')

    def _simulator(self, config: URDFSimConfig, q, qd, time: float) -> simulation.Simulator:
        return simulation.Simulator(config.dynamics, q, qd, config.time_step,
                                    config.position_limits, time=time,
                                    velocity_limits=config.velocity_limits)

    def _state_names(self, config: URDFSimConfig) -> list:
        return list(config.arm.joint_names) + [name for name, _, _, _ in config.arm.mimics]

    def _state_values(self, sim: simulation.Simulator, effort) -> tuple:
        mimics = self._applied.arm.mimics
        if not mimics:
            return super()._state_values(sim, effort)
        q, qd = sim.q, sim.qd
        return (q + tuple([m * q[p] + o for _, p, m, o in mimics]),
                qd + tuple([m * qd[p] for _, p, m, _ in mimics]),
                tuple(effort) + (0.0,) * len(mimics))


def main(args=None):
    return run_node(URDFSimNode, args, lean_executor)


if __name__ == '__main__':
    raise SystemExit(main())
