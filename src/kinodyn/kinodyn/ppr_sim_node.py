# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 node ``ppr_sim``: a simulated PPR arm that obeys its Lagrangian dynamics.

Topics (relative names):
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
integration (RK4 with a fixed ``time_step``) lives in :mod:`kinodyn.simulation`.
"""
from collections import Counter
import math
import time

from kinodyn import qos, simulation
from kinodyn.diagnostics import DiagnosticsUpdater, OK, PeriodCounts, WARN
from kinodyn.joint_states import JointStateError, select_joints
from kinodyn.node_main import run_node
from kinodyn.parameters import ValidatedParameters
from kinodyn.ppr_parameters import SIM_DESCRIPTION, SIM_NODE_NAME, SIM_PARAMETERS, SimConfig
from kinodyn.rclpy_compat import lean_executor
from kinodyn.reasons import listed
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray


class PPRSimNode(Node):
    """Integrates the arm under the latest effort command and publishes its joint states."""

    def __init__(self, **kwargs):
        super().__init__(SIM_NODE_NAME, **kwargs)
        self._config = ValidatedParameters(self, SIM_PARAMETERS, SimConfig, SIM_DESCRIPTION)
        config = self._config.model
        position, velocity, effort = config.initial_state
        self._sim = simulation.PPRSimulator(config.arm.params, position, velocity,
                                            config.time_step, config.position_limits,
                                            velocity_limits=config.velocity_limits)
        self._start, self._ticks = 0.0, 0     # simulated time [s] and timer ticks since
        self._applied = config
        self.counts = Counter()
        self._saturating = False              # in an episode of saturated commands
        self._refused_reported = 0
        self._effort = simulation.saturate(effort, config.effort_limits)[0]
        self._state = JointState(name=list(config.arm.joint_names))
        self._publisher = qos.create_publisher(self, JointState, 'joint_states')
        qos.create_subscription(self, Float64MultiArray, 'effort_commands',
                                self._on_effort_array)
        qos.create_subscription(self, JointState, 'joint_effort_commands',
                                self._on_joint_efforts)
        self._clock_publisher = (qos.create_publisher(self, Clock, '/clock', qos.CLOCK_QOS)
                                 if self.get_parameter('publish_clock').value else None)
        self._timer = self.create_timer(1.0 / config.publish_rate, self._on_timer)
        self._period_counts = PeriodCounts()
        self._rate_mark = (time.monotonic(), self._sim.time)
        self._diagnostics = DiagnosticsUpdater(self, 'simulation', self._report,
                                               self.get_parameter('diagnostics_period').value)
        self.get_logger().info(
            f'ready: publishing joint_states at {config.publish_rate:g} Hz, RK4 step '
            f'{config.time_step:g} s, q0 = {list(position)}, qd0 = {list(velocity)}')

    @property
    def simulator(self) -> simulation.PPRSimulator:
        return self._sim

    def _on_effort_array(self, msg: Float64MultiArray) -> None:
        data = tuple(msg.data)
        if len(data) != 3 or not all(map(math.isfinite, data)):
            self._reject('need 3 finite values [F1, F2, tau3], got '
                         f'{len(data)}: {listed(data)}')
            return
        self._command(data)

    def _on_joint_efforts(self, msg: JointState) -> None:
        try:
            (effort,) = select_joints(msg, self._applied.arm.joint_names, ('effort',))
        except JointStateError as exc:
            self._reject(str(exc))
            return
        self._command(effort)

    def _reject(self, reason: str) -> None:
        self.counts['commands rejected'] += 1
        self.get_logger().warning(f'effort command rejected: {reason}',
                                  throttle_duration_sec=1.0)

    def _command(self, effort) -> None:
        """Apply a valid command from the next step on, saturated to the effort limits."""
        self.counts['commands accepted'] += 1
        limits = self._applied.effort_limits
        self._effort, saturated = simulation.saturate(effort, limits)
        if saturated:
            self.counts['saturated'] += 1
            if not self._saturating:
                self._saturating = True
                self.get_logger().warning(
                    f'effort command {list(effort)} saturated to {list(self._effort)} '
                    f'(effort_limits {list(limits)}); further saturated commands are counted, '
                    'not logged, until one is within the limits')
        elif self._saturating:
            self._saturating = False
            self.get_logger().info(f'effort commands within effort_limits again '
                                   f'({self.counts["saturated"]} saturated since start)')

    def _on_timer(self) -> None:
        config = self._config.model
        if config is not self._applied:
            self._apply(config)
        self._ticks += 1
        sim = self._sim
        sim.advance_to(self._start + self._ticks / self._applied.publish_rate, self._effort)
        if sim.refused_steps != self._refused_reported:
            self.counts['refused steps'] += sim.refused_steps - self._refused_reported
            self._refused_reported = sim.refused_steps
            self.get_logger().warning(
                f'{self.counts["refused steps"]} integration steps refused since start: the '
                f'state would not be finite; holding q = {list(sim.q)}',
                throttle_duration_sec=1.0)
        state = self._state
        seconds = math.floor(sim.time)
        state.header.stamp.sec = int(seconds)
        state.header.stamp.nanosec = min(int(round((sim.time - seconds) * 1e9)), 999_999_999)
        state.position = sim.q
        state.velocity = sim.qd
        state.effort = self._effort
        self._publisher.publish(state)
        if self._clock_publisher is not None:
            self._clock_publisher.publish(Clock(clock=state.header.stamp))

    def _report(self, period: float):
        """Return the /diagnostics status: counts since start, real-time factor, the level."""
        grown = self._period_counts.since_last(self.counts)
        (wall, simulated), now = self._rate_mark, (time.monotonic(), self._sim.time)
        self._rate_mark = now
        values = {key: self.counts[key] for key in ('commands accepted', 'commands rejected',
                                                    'saturated', 'refused steps')}
        values['real-time factor'] = ((now[1] - simulated) / (now[0] - wall)
                                      if now[0] > wall else float('nan'))
        values['simulated time [s]'] = now[1]
        if grown.get('commands rejected', 0) or grown.get('saturated', 0):
            return (WARN, f'{grown.get("commands rejected", 0)} commands rejected, '
                    f'{grown.get("saturated", 0)} saturated in the last period', values)
        return OK, 'ok', values

    def _apply(self, config: SimConfig) -> None:
        """
        Apply a run-time parameter change: new physics and stops from now on, state kept.

        time_step and publish_rate are read-only, so the timer and the step stay as they are.
        """
        sim = self._sim
        self._sim = simulation.PPRSimulator(config.arm.params, sim.q, sim.qd, config.time_step,
                                            config.position_limits, time=sim.time,
                                            velocity_limits=config.velocity_limits)
        self._start, self._ticks, self._refused_reported = sim.time, 0, 0
        self._state.name = list(config.arm.joint_names)
        self._applied = config


def main(args=None):
    return run_node(PPRSimNode, args, lean_executor)


if __name__ == '__main__':
    raise SystemExit(main())
