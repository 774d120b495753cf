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
velocity of a configured joint, or whose dynamics are not finite (finite values can overflow:
a velocity of 1e200 m/s squares to inf), is rejected: nothing is published, a throttled
warning says why, and the stream state is left as it was (the message neither restarts the
stream nor takes part in a difference). ``counts`` holds the accepted and rejected states (by
reason), the stream restarts and the states lost before the node could take them (gaps in the
publishers' sequence numbers: a reliable keep-last queue drops the oldest state when the node
falls behind; see :mod:`kinodyn.loss`), logged throttled.

The service uses the given acceleration, so its ``terms.acceleration_estimated`` is false;
``terms.header`` is zero (the request has no time), ``terms.joint_names`` the configured names.

The mathematics lives in :mod:`kinodyn.ppr`; this node only converts messages. Per message
cost is kept low: the outgoing messages are allocated once and refilled in place (publishing
serialises them synchronously), an output message without subscribers is not built (with
volatile durability nobody could receive it), and the joint states that arrive
while one is handled are taken in the same callback (see MAX_TAKES_PER_CALLBACK and
:mod:`kinodyn.rclpy_compat`).
"""
from collections import Counter
import math

from kinodyn import ppr, qos
from kinodyn.diagnostics import DiagnosticsUpdater, OK, PeriodCounts, WARN
from kinodyn.estimation import StreamEstimator
from kinodyn.joint_states import JointStateError, KINDS, select_joints
from kinodyn.loss import LossCounter
from kinodyn.node_main import run_node
from kinodyn.parameters import ValidatedParameters
from kinodyn.ppr_parameters import (build_dynamics_config, DYNAMICS_DESCRIPTION,
                                    DYNAMICS_NODE_NAME, DYNAMICS_PARAMETERS, DynamicsConfig)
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
NON_FINITE_OUTPUT = 'non-finite output'     # a rejection reason besides JointStateError's
LOSS_LOG_PERIOD = 5.0                       # [s] between two warnings about lost states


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
                                              build_dynamics_config, DYNAMICS_DESCRIPTION)
        config = self._validated.model
        self._estimator = StreamEstimator(config.max_dt)
        self._config = None
        self._efforts = JointState()
        self._terms = DynamicsTerms()
        self._use(config)
        self._clock = self.get_clock()
        self.counts = Counter()
        self._loss = LossCounter()
        self._last_rejection = ''
        self._period_counts = PeriodCounts()
        self._effort_pub = qos.create_publisher(self, JointState, 'joint_efforts')
        self._terms_pub = qos.create_publisher(self, DynamicsTerms, 'dynamics_terms')
        self._joint_states = qos.create_subscription(self, JointState, 'joint_states',
                                                     self._on_joint_state)
        self._taker = QueuedTaker(self._joint_states)
        self.create_service(ComputeDynamics, 'compute_dynamics', self._compute_dynamics)
        self._diagnostics = DiagnosticsUpdater(self, 'joint states', self._report,
                                               self.get_parameter('diagnostics_period').value)
        p = config.params
        self.get_logger().info(
            f'ready: mass_a={p.mass_a} kg, mass_b={p.mass_b} kg, mass_c={p.mass_c} kg, '
            f'a3={p.a3} m, gravity={p.gravity} m/s^2, joints {list(config.joint_names)}, '
            f'max_dt={config.max_dt} s')

    def destroy_node(self):
        """Say what the node accepted, refused and lost, then destroy it."""
        counts = self.counts
        self.get_logger().info(
            f'joint states since start: {counts["accepted"]} accepted, {counts["rejected"]} '
            f'rejected, {counts["lost"]} lost')
        super().destroy_node()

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

    def _on_joint_state(self, msg: JointState, info) -> None:
        self._count_lost(info)
        self._handle_joint_state(msg)
        for _ in range(MAX_TAKES_PER_CALLBACK - 1):
            taken = self._taker.take()
            if taken is None:                  # nothing more has arrived
                return
            msg, info = taken
            self._count_lost(info)
            self._handle_joint_state(msg)

    def _count_lost(self, info) -> None:
        lost = self._loss.update(info.get('publication_sequence_number'))
        if lost:
            self.counts['lost'] += lost
            self.get_logger().warning(
                f'{self.counts["lost"]} joint states lost since start: they arrived faster than '
                'the node took them and the keep-last queue dropped the oldest',
                throttle_duration_sec=LOSS_LOG_PERIOD)

    def _reject(self, kind: str, reason: str) -> None:
        self.counts['rejected'] += 1
        self.counts[f'rejected: {kind}'] += 1
        self._last_rejection = reason
        self.get_logger().warning(f'joint state rejected: {reason}', throttle_duration_sec=1.0)

    def _report(self, period: float):
        """Return the /diagnostics status: counts since start, the input rate, the level."""
        counts = self.counts
        grown = self._period_counts.since_last(counts)
        values = {'accepted': counts['accepted'], 'rejected': counts['rejected'],
                  **{f'rejected: {kind}': counts[f'rejected: {kind}']
                     for kind in (*KINDS, NON_FINITE_OUTPUT)},
                  'lost': counts['lost'], 'stream restarts': counts['stream restarts'],
                  'input rate [Hz]': (grown.get('accepted', 0) + grown.get('rejected', 0))
                  / period,
                  'last rejection': self._last_rejection}
        if grown.get('rejected', 0) or grown.get('lost', 0):
            return (WARN, f'{grown.get("rejected", 0)} rejected, {grown.get("lost", 0)} lost '
                    'in the last period', values)
        return OK, 'ok', values

    def _handle_joint_state(self, msg: JointState) -> None:
        config = self._validated.model
        if config is not self._config:
            self._use(config)
        names = self._names
        try:
            position, velocity = select_joints(msg, names, ('position',), ('velocity',))
        except JointStateError as exc:
            self._reject(exc.kind, str(exc))
            return
        header = msg.header
        stamp = header.stamp
        if stamp.sec == 0 and stamp.nanosec == 0:
            now = self._clock.now()
            t_ns = now.nanoseconds
            header = Header(stamp=now.to_msg(), frame_id=header.frame_id)
        else:
            t_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        streams = self._estimator.streams
        velocity, acceleration, estimated = self._estimator.update(t_ns, position, velocity)
        terms = ppr.dynamics_terms(self._params, position, velocity, acceleration)
        non_finite = terms.non_finite()
        if non_finite or not all(map(math.isfinite, velocity + acceleration)):
            self._estimator.undo()
            what = ', '.join(non_finite) or 'velocity or acceleration'
            self._reject(NON_FINITE_OUTPUT, f'its dynamics are not finite ({what}; position '
                         f'{list(position)}, velocity {list(velocity)}, acceleration '
                         f'{list(acceleration)})')
            return
        self.counts['accepted'] += 1
        self.counts['stream restarts'] += self._estimator.streams - streams
        # An output without subscribers is not built (publishing it would deliver nothing:
        # volatile durability).
        effort_pub, terms_pub = self._effort_pub, self._terms_pub
        if effort_pub.get_subscription_count():
            efforts = self._efforts
            efforts.header = header
            efforts.position = position
            efforts.velocity = velocity
            efforts.effort = terms.effort
            effort_pub.publish(efforts)
        if terms_pub.get_subscription_count():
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
        non_finite = terms.non_finite()
        if non_finite:
            response.success = False
            response.message = (f'cannot compute dynamics: {", ".join(non_finite)} not finite '
                                'for this state (its values are too large)')
            return response
        response.terms.joint_names = list(config.joint_names)
        _fill_terms(response.terms, position, velocity, acceleration, False, terms)
        response.success = True
        response.message = 'ok'
        return response


def main(args=None):
    return run_node(PPRDynamicsNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
