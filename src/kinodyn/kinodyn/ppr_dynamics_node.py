# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 node ``ppr_dynamics``: joint forces and torques of the planar PPR arm.

Topics and service (relative names):
  joint_states      sensor_msgs/JointState               in: the arm's state (joints by name)
  joint_efforts     sensor_msgs/JointState               out: effort = [F1 N, F2 N, tau3 N.m]
  dynamics_terms    kinodyn_interfaces/DynamicsTerms     out: M, C q̇², G, K, P, L of the state
  compute_dynamics  kinodyn_interfaces/srv/ComputeDynamics  exact terms for a given (q, q̇, q̈)

For every accepted joint state, one joint_efforts and one dynamics_terms message, both with
the input's header (stamp and frame_id); a zero stamp is replaced by the arrival time on the
node's clock, the time the estimate used. q̈ (and q̇ when the velocity array is empty) come
from backward differences over the stamps, see :mod:`kinodyn.estimation` for the stream rules
(``max_dt``). A message that lacks a configured joint, has position/velocity/effort arrays
whose lengths differ from ``name``, has no positions, or holds a non-finite position or
velocity of a configured joint is rejected: nothing is published, a throttled warning says
why, and the stream state is left as it was (the message neither restarts the stream nor takes
part in a difference).

The service uses the given acceleration, so its ``terms.acceleration_estimated`` is false;
``terms.header`` is zero (the request has no time), ``terms.joint_names`` the configured names.

The mathematics lives in :mod:`kinodyn.ppr`; this node only converts messages. Per message
cost is kept low: the outgoing messages are allocated once and refilled in place (publishing
serialises them synchronously), an output topic without subscribers is neither built nor
published (with volatile durability nobody could receive it), and the joint states that arrive
while one is handled are taken in the same callback (see MAX_TAKES_PER_CALLBACK and
:mod:`kinodyn.rclpy_compat`).
"""
import math

from kinodyn import ppr
from kinodyn.estimation import StreamEstimator
from kinodyn.joint_states import JointStateError, select_joints
from kinodyn.node_main import run_node
from kinodyn.parameters import ValidatedParameters
from kinodyn.ppr_parameters import (build_dynamics_config, DYNAMICS_NODE_NAME, DYNAMICS_PARAMETERS,
                                    DynamicsConfig)
from kinodyn.qos import TOPIC_QOS
from kinodyn.rclpy_compat import QueuedTaker
from kinodyn_interfaces.msg import DynamicsTerms
from kinodyn_interfaces.srv import ComputeDynamics
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

# Joint states handled per callback at most: the ones that arrived while one was handled are
# taken in the same callback (BENCHMARKS.md), and the bound keeps the node's other callbacks
# (parameter changes, compute_dynamics) served under a flood.
MAX_TAKES_PER_CALLBACK = 64


def _fill_terms(out: DynamicsTerms, position, velocity, acceleration, estimated: bool,
                terms: ppr.DynamicsTerms) -> None:
    """Write a state and its terms into ``out``, the fixed-size arrays in place."""
    out.position[:] = position
    out.velocity[:] = velocity
    out.acceleration[:] = acceleration
    out.acceleration_estimated = estimated
    out.effort[:] = terms.effort
    out.mass_matrix[:] = terms.mass_matrix
    out.velocity_effort[:] = terms.velocity_effort
    out.gravity_effort[:] = terms.gravity_effort
    out.kinetic_energy = terms.kinetic_energy
    out.potential_energy = terms.potential_energy
    out.lagrangian = terms.lagrangian


class PPRDynamicsNode(Node):
    """Publishes the PPR arm's efforts for its joint states; answers ComputeDynamics."""

    def __init__(self, **kwargs):
        super().__init__(DYNAMICS_NODE_NAME, **kwargs)
        self._validated = ValidatedParameters(self, DYNAMICS_PARAMETERS,
                                              build_dynamics_config)
        config = self._validated.model
        self._estimator = StreamEstimator(config.max_dt)
        self._config = None
        self._efforts = JointState()
        self._terms = DynamicsTerms()
        self._use(config)
        self._clock = self.get_clock()
        self._effort_pub = self.create_publisher(JointState, 'joint_efforts', TOPIC_QOS)
        self._terms_pub = self.create_publisher(DynamicsTerms, 'dynamics_terms', TOPIC_QOS)
        self._joint_states = self.create_subscription(JointState, 'joint_states',
                                                      self._on_joint_state, TOPIC_QOS)
        self._taker = QueuedTaker(self._joint_states)
        self.create_service(ComputeDynamics, 'compute_dynamics', self._compute_dynamics)
        p = config.params
        self.get_logger().info(
            f'ready: mass_a={p.mass_a} kg, mass_b={p.mass_b} kg, mass_c={p.mass_c} kg, '
            f'a3={p.a3} m, gravity={p.gravity} m/s^2, joints {list(config.joint_names)}, '
            f'max_dt={config.max_dt} s')

    def _use(self, config: DynamicsConfig) -> None:
        """Take a new configuration (at start-up and after an accepted parameter change)."""
        if self._config is None or config.joint_names != self._config.joint_names:
            self._estimator.reset()      # the old samples were of other joints
            names = list(config.joint_names)
            self._efforts.name = names
            self._terms.joint_names = names
        self._estimator.max_dt = config.max_dt
        self._names = config.joint_names
        self._params = config.params
        self._config = config

    def _on_joint_state(self, msg: JointState) -> None:
        self._handle_joint_state(msg)
        for _ in range(MAX_TAKES_PER_CALLBACK - 1):
            taken = self._taker.take()
            if taken is None:                  # nothing more has arrived
                return
            self._handle_joint_state(taken)

    def _handle_joint_state(self, msg: JointState) -> None:
        config = self._validated.model
        if config is not self._config:
            self._use(config)
        names = self._names
        try:
            position, velocity = select_joints(msg, names, ('position',), ('velocity',))
        except JointStateError as exc:
            self.get_logger().warning(f'joint state rejected: {exc}',
                                      throttle_duration_sec=1.0)
            return
        header = msg.header
        stamp = header.stamp
        if stamp.sec == 0 and stamp.nanosec == 0:
            now = self._clock.now()
            t_ns = now.nanoseconds
            header = Header(stamp=now.to_msg(), frame_id=header.frame_id)
        else:
            t_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        velocity, acceleration, estimated = self._estimator.update(t_ns, position, velocity)
        # An output without subscribers is not built (publishing it would deliver nothing:
        # volatile durability); the estimator above has seen the state either way.
        effort_pub, terms_pub = self._effort_pub, self._terms_pub
        to_efforts = effort_pub.get_subscription_count()
        to_terms = terms_pub.get_subscription_count()
        if not (to_efforts or to_terms):
            return
        # All the terms only when someone takes them; the efforts alone are a third of the work.
        terms = (ppr.dynamics_terms(self._params, position, velocity, acceleration) if to_terms
                 else None)
        if to_efforts:
            efforts = self._efforts
            efforts.header = header
            efforts.position = position
            efforts.velocity = velocity
            efforts.effort = (terms.effort if terms is not None else
                              ppr.inverse_dynamics(self._params, position, velocity, acceleration))
            effort_pub.publish(efforts)
        if to_terms:
            out = self._terms
            out.header = header
            _fill_terms(out, position, velocity, acceleration, estimated, terms)
            terms_pub.publish(out)

    def _compute_dynamics(self, request: ComputeDynamics.Request,
                          response: ComputeDynamics.Response):
        config = self._validated.model
        state = []
        for field in ('position', 'velocity', 'acceleration'):
            values = tuple(float(v) for v in getattr(request, field))
            bad = [i for i, v in enumerate(values) if not math.isfinite(v)]
            if bad:
                response.success = False
                response.message = (
                    f'cannot compute dynamics: {field} of joint '
                    + ', '.join(f'{config.joint_names[i]!r} ({values[i]})' for i in bad)
                    + ' is not finite')
                return response
            state.append(values)
        position, velocity, acceleration = state
        terms = ppr.dynamics_terms(config.params, position, velocity, acceleration)
        response.terms.joint_names = list(config.joint_names)
        _fill_terms(response.terms, position, velocity, acceleration, False, terms)
        response.success = True
        response.message = 'ok'
        return response


def main(args=None):
    return run_node(PPRDynamicsNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
