# SPDX-License-Identifier: Apache-2.0
"""
What every kinodyn simulator node shares: ppr_sim, urdf_sim.

Topics (relative names), n joints in the node's joint order:
  joint_states           sensor_msgs/JointState          out: q, q̇ and the applied effort,
                                                          stamped with the simulation clock
  effort_commands        std_msgs/Float64MultiArray      in: n efforts in joint order (the
                                                          message of ros2_control's forward
                                                          command controller)
  joint_effort_commands  sensor_msgs/JointState          in: effort by joint name
  /clock                 rosgraph_msgs/Clock             out (publish_clock): the simulation time

The latest valid command holds until the next (at start, ``initial_effort``). A command of the
wrong length or with a non-finite value is rejected with a throttled warning; the simulation
keeps running. A command beyond the effort limits is saturated (counted; said once per
episode, which ends with the first unsaturated command, at most once a second); velocities
stop at the velocity limits; a step that would make the state non-finite is refused and the
state holds. ``counts``
holds what was accepted, rejected, saturated and refused; ``/diagnostics`` reports them with the
real-time factor. The integration (RK4 with a fixed ``time_step``, simulated time advanced by
whole steps per tick of the publish timer) lives in :mod:`kinodyn.core.simulation`.

A node class derives from :class:`SimNode` and says how its configuration (see
:class:`kinodyn.nodes.ppr_parameters.SimConfig` for the attributes) simulates: :meth:`_simulator`;
and, when it publishes more joints than it simulates, :meth:`_state_names` and
:meth:`_state_values`. joint_states is published as bytes written in place
(:mod:`kinodyn.ros.cdr`).
"""
from collections import Counter
import math
import time
from typing import Optional, Sequence

from builtin_interfaces.msg import Time
from kinodyn.core import simulation
from kinodyn.core.reasons import listed
from kinodyn.ros import qos
from kinodyn.ros.cdr import JointStateBytes
from kinodyn.ros.diagnostics import DiagnosticsUpdater, OK, PeriodCounts, WARN
from kinodyn.ros.joint_states import JointStateError, select_joints
from kinodyn.ros.parameters import Description, ParameterSpec, ValidatedParameters
from kinodyn.ros.throttle import Throttle
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray


class SimNode(Node):
    """Integrates an arm under the latest effort command and publishes its joint states."""

    def __init__(self, node_name: str, specs: Sequence[ParameterSpec], build,
                 description: Optional[Description] = None, **kwargs):
        """Declare ``specs`` (``build`` makes the configuration), create the entities."""
        super().__init__(node_name, **kwargs)
        self._config = ValidatedParameters(self, specs, build, description)
        config = self._config.model
        position, velocity, effort = config.initial_state
        self._sim = self._simulator(config, position, velocity, 0.0)
        self._start, self._ticks = 0.0, 0     # simulated time [s] and timer ticks since
        self._applied = config
        self.counts = Counter()
        # one warning a second at most of each kind (commands that alternate around the limits
        # would start and end an episode of saturation each time)
        self._rejection_log, self._refusal_log, self._saturation_log = (
            Throttle(), Throttle(), Throttle())
        self._saturating = False              # in an episode of saturated commands
        self._saturation_said = False         # ... and it was logged
        self._refused_reported = 0
        self._effort = simulation.saturate(effort, config.effort_limits)[0]
        self._state = JointStateBytes(self._state_names(config))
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

    # What a node class says ------------------------------------------------------------------

    def _simulator(self, config, q, qd, time: float) -> simulation.Simulator:
        """Return the simulator of ``config`` at (q, qd) at ``time`` [s]."""
        raise NotImplementedError

    def _state_names(self, config) -> list:
        """Return the names of the published joint states (default: the simulated joints)."""
        return list(config.arm.joint_names)

    def _state_values(self, sim: simulation.Simulator, effort) -> tuple:
        """Return the published position, velocity and effort: the state and the applied effort."""
        return sim.q, sim.qd, effort

    # ---------------------------------------------------------------------------------------

    @property
    def simulator(self) -> simulation.Simulator:
        return self._sim

    def destroy_node(self):
        """Say how far the simulation ran and what it was commanded, then destroy the node."""
        counts = self.counts
        self.get_logger().info(
            f'simulated {self._sim.time:.3f} s: {counts["states published"]} joint states '
            f'published; effort commands {counts["commands accepted"]} accepted, '
            f'{counts["commands rejected"]} rejected, {counts["saturated"]} saturated; '
            f'{counts["refused steps"]} steps refused')
        super().destroy_node()

    def _on_effort_array(self, msg: Float64MultiArray) -> None:
        data = tuple(msg.data)
        names = self._applied.arm.joint_names
        if len(data) != len(names) or not all(map(math.isfinite, data)):
            self._reject(f'need {len(names)} finite values, the efforts of {listed(names)} in '
                         f'that order, got {len(data)}: {listed(data)}')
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
        if self._rejection_log.due():
            self.get_logger().warning(f'effort command rejected: {reason}')

    def _command(self, effort) -> None:
        """Apply a valid command from the next step on, saturated to the effort limits."""
        self.counts['commands accepted'] += 1
        limits = self._applied.effort_limits
        self._effort, saturated = simulation.saturate(effort, limits)
        if saturated:
            self.counts['saturated'] += 1
            if not self._saturating:
                self._saturating, self._saturation_said = True, False
            # (said once per episode, at most once a second: an episode that starts within a
            # second of the last one said is said when it has lasted until then)
            if not self._saturation_said and self._saturation_log.due():
                self._saturation_said = True
                self.get_logger().warning(
                    f'effort command {listed(effort, 10)} saturated to '
                    f'{listed(self._effort, 10)} (effort limits {listed(limits, 10)}); further '
                    'saturated commands are counted, not logged, until one is within the limits')
        elif self._saturating:
            self._saturating = False
            if self._saturation_said:
                self.get_logger().info(f'effort commands within the effort limits again '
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
            if self._refusal_log.due():
                self.get_logger().warning(
                    f'{self.counts["refused steps"]} integration steps refused since start: the '
                    f'state would not be finite; holding q = {listed(sim.q, 10)}')
        seconds = math.floor(sim.time)
        sec = int(seconds)
        nanosec = min(int(round((sim.time - seconds) * 1e9)), 999_999_999)
        self._publisher.publish(self._state.write(sec, nanosec, '',
                                                  *self._state_values(sim, self._effort)))
        self.counts['states published'] += 1
        if self._clock_publisher is not None:
            self._clock_publisher.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))

    def _report(self, period: float):
        """Return the /diagnostics status: counts since start, real-time factor, the level."""
        grown = self._period_counts.since_last(self.counts)
        (wall, simulated), now = self._rate_mark, (time.monotonic(), self._sim.time)
        self._rate_mark = now
        values = {key: self.counts[key] for key in ('states published', 'commands accepted',
                                                    'commands rejected', 'saturated',
                                                    'refused steps')}
        values['real-time factor'] = ((now[1] - simulated) / (now[0] - wall)
                                      if now[0] > wall else float('nan'))
        values['simulated time [s]'] = now[1]
        if grown.get('commands rejected', 0) or grown.get('saturated', 0):
            return (WARN, f'{grown.get("commands rejected", 0)} commands rejected, '
                    f'{grown.get("saturated", 0)} saturated in the last period', values)
        return OK, 'ok', values

    def _apply(self, config) -> None:
        """
        Apply a run-time parameter change: new physics and stops from now on, state kept.

        time_step and publish_rate are read-only, so the timer and the step stay as they are.
        """
        sim = self._sim
        self._sim = self._simulator(config, sim.q, sim.qd, sim.time)
        self._start, self._ticks, self._refused_reported = sim.time, 0, 0
        self._state = JointStateBytes(self._state_names(config))
        self._applied = config
