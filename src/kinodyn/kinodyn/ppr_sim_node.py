"""ROS 2 node ``ppr_sim``: a simulated PPR arm that obeys its Lagrangian dynamics.

Topics (relative names):
  joint_states           sensor_msgs/JointState          out: q, q̇ and the applied effort,
                                                          stamped with the simulation clock
  effort_commands        std_msgs/Float64MultiArray      in: [F1 N, F2 N, tau3 N.m] (the
                                                          message of ros2_control's forward
                                                          command controller)
  joint_effort_commands  sensor_msgs/JointState          in: effort by joint name

The latest valid command holds until the next (at start, ``initial_effort``: zero by
default). A command of the wrong length
or with a non-finite value is rejected with a throttled warning; the simulation keeps running.
The integration (RK4 with a fixed ``time_step``) lives in :mod:`kinodyn.simulation`.
"""
import math

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from kinodyn import simulation
from kinodyn.joint_states import JointStateError, select_joints
from kinodyn.node_main import run_node
from kinodyn.parameters import ParameterSpec, ValidatedParameters
from kinodyn.ppr_parameters import ARM_PARAMETERS, QOS, build_arm

INF = math.inf

PARAMETERS = ARM_PARAMETERS + (
    ParameterSpec('publish_rate', 500.0, 'Rate of joint_states, in simulated time [Hz].',
                  '> 0, finite, at most 1 / time_step'),
    ParameterSpec('time_step', 0.001, 'Fixed integration step of RK4 [s].', '(0, 0.1]'),
    ParameterSpec('initial_position', [0.0, 0.0, 0.0],
                  'Initial [d1 m, d2 m, theta3 rad]; applied at start-up.', '3 finite values'),
    ParameterSpec('initial_velocity', [0.0, 0.0, 0.0],
                  'Initial [d1 m/s, d2 m/s, theta3 rad/s]; applied at start-up.',
                  '3 finite values'),
    ParameterSpec('initial_effort', [0.0, 0.0, 0.0],
                  'Effort [F1 N, F2 N, tau3 N.m] held from start-up until the first command '
                  '(e.g. the gravity effort G(q0) to start at rest).', '3 finite values'),
    ParameterSpec('position_lower_limits', [-INF, -INF, -INF],
                  'Hard stops [d1 m, d2 m, theta3 rad]: a joint reaching one stops there, its '
                  'velocity into the limit zeroed. -.inf: no limit.', 'not NaN, <= upper'),
    ParameterSpec('position_upper_limits', [INF, INF, INF],
                  'Upper hard stops, as position_lower_limits. .inf: no limit.',
                  'not NaN, >= lower'),
)


class SimConfig:
    """What the node's parameters describe (validated on construction)."""

    def __init__(self, values):
        self.arm = build_arm(values)
        self.time_step = simulation.check_time_step(values['time_step'])
        rate = values['publish_rate']
        if not (math.isfinite(rate) and 0.0 < rate <= 1.0 / self.time_step + 1e-9):
            raise ValueError(f'publish_rate must be in (0, 1/time_step = '
                             f'{1.0 / self.time_step:g}] Hz, got {rate}')
        self.publish_rate = float(rate)
        self.initial_state = []
        for name in ('initial_position', 'initial_velocity', 'initial_effort'):
            value = tuple(values[name])
            if len(value) != 3 or not all(map(math.isfinite, value)):
                raise ValueError(f'{name} must be 3 finite values, got {list(value)}')
            self.initial_state.append(value)
        lower, upper = values['position_lower_limits'], values['position_upper_limits']
        if len(lower) != 3 or len(upper) != 3:
            raise ValueError('position_lower_limits and position_upper_limits need 3 values each')
        self.position_limits = simulation.check_position_limits(list(zip(lower, upper)))


class PPRSimNode(Node):
    """Integrates the arm under the latest effort command and publishes its joint states."""

    def __init__(self, **kwargs):
        super().__init__('ppr_sim', **kwargs)
        self._config = ValidatedParameters(self, PARAMETERS, SimConfig)
        config = self._config.model
        position, velocity, effort = config.initial_state
        self._sim = simulation.PPRSimulator(config.arm.params, position, velocity,
                                            config.time_step, config.position_limits)
        self._effort = effort
        self._start, self._ticks = 0.0, 0     # simulated time [s] and timer ticks since
        self._applied = config
        self._state = JointState(name=list(config.arm.joint_names))
        self._publisher = self.create_publisher(JointState, 'joint_states', QOS)
        self.create_subscription(Float64MultiArray, 'effort_commands', self._on_effort_array, QOS)
        self.create_subscription(JointState, 'joint_effort_commands', self._on_joint_efforts, QOS)
        self._timer = self.create_timer(1.0 / config.publish_rate, self._on_timer)
        self.get_logger().info(
            f'ready: publishing joint_states at {config.publish_rate:g} Hz, RK4 step '
            f'{config.time_step:g} s, q0 = {list(position)}, qd0 = {list(velocity)}')

    @property
    def simulator(self) -> simulation.PPRSimulator:
        return self._sim

    def _on_effort_array(self, msg: Float64MultiArray) -> None:
        data = tuple(msg.data)
        if len(data) != 3 or not all(map(math.isfinite, data)):
            self.get_logger().warning(
                f'effort command rejected: need 3 finite values [F1, F2, tau3], got {list(data)}',
                throttle_duration_sec=1.0)
            return
        self._effort = data

    def _on_joint_efforts(self, msg: JointState) -> None:
        try:
            (effort,) = select_joints(msg, self._applied.arm.joint_names, ('effort',))
        except JointStateError as exc:
            self.get_logger().warning(f'effort command rejected: {exc}',
                                      throttle_duration_sec=1.0)
            return
        self._effort = effort

    def _on_timer(self) -> None:
        config = self._config.model
        if config is not self._applied:
            self._apply(config)
        self._ticks += 1
        sim = self._sim
        sim.advance_to(self._start + self._ticks / self._applied.publish_rate, self._effort)
        state = self._state
        seconds = math.floor(sim.time)
        state.header.stamp.sec = int(seconds)
        state.header.stamp.nanosec = min(int(round((sim.time - seconds) * 1e9)), 999_999_999)
        state.position = sim.q
        state.velocity = sim.qd
        state.effort = self._effort
        self._publisher.publish(state)

    def _apply(self, config: SimConfig) -> None:
        """A run-time parameter change: new physics and stops from now on, state kept."""
        sim = self._sim
        self._sim = simulation.PPRSimulator(config.arm.params, sim.q, sim.qd, config.time_step,
                                            config.position_limits, time=sim.time)
        self._start, self._ticks = sim.time, 0
        self._state.name = list(config.arm.joint_names)
        if config.publish_rate != self._applied.publish_rate:
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(1.0 / config.publish_rate, self._on_timer)
        self._applied = config


def main(args=None):
    return run_node(PPRSimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
