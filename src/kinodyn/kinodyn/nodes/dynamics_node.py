# SPDX-License-Identifier: Apache-2.0
"""
The stream and the services that every kinodyn dynamics node shares: ppr_dynamics, urdf_dynamics.

Topics and services (relative names), n joints in the node's joint order:
  joint_states                sensor_msgs/JointState         in: the arm's state (joints by name)
  joint_efforts               sensor_msgs/JointState         out: the q and q̇ used, effort τ
  dynamics_terms              kinodyn_interfaces/DynamicsTerms   out: M, C q̇, G, K, P, L
  gravity_efforts             std_msgs/Float64MultiArray     out: G(q), n values (gravity
                                                              compensation for ros2_control's
                                                              forward command controller)
  compute_dynamics            kinodyn_interfaces/srv/ComputeDynamics  terms for a given state
  compute_trajectory_efforts  kinodyn_interfaces/srv/ComputeTrajectoryEfforts  feed-forward τ
                                                              of every point of a trajectory

For every accepted joint state, exactly one message on each output topic that has a subscriber
at that moment (the publisher's subscription count): an output nobody subscribes to is not
built, and a subscriber that appears gets the output of the next state; joint_efforts and
dynamics_terms carry the input's header (stamp and frame_id); a zero stamp is replaced by the
arrival time on the node's clock, the time the estimate used. q̈ (and q̇ when the velocity
array is empty) come from backward differences over the stamps, see :mod:`kinodyn.core.estimation`
for the stream rules (``max_dt``; continuous joints' differences unwrapped across ±π). A
message that lacks a configured joint, has position/velocity/effort arrays whose lengths differ
from ``name``, has no positions, or holds a non-finite position or velocity of a configured
joint, or whose dynamics are not finite (finite values can overflow: a velocity of 1e200 m/s
squares to inf; the terms the node builds for its subscribers: without dynamics_terms
subscribed, τ for joint_efforts and G(q) for gravity_efforts, with no output just G(q)), is
rejected: nothing is published, a throttled warning
says why, and the stream state is left as it was (the message neither restarts the stream nor
takes part in a difference). ``counts`` holds the accepted and rejected states (by reason), the
stream restarts and the states lost before the node could take them (gaps in the publishers'
sequence numbers: a reliable keep-last queue drops the oldest state when the node falls behind;
see :mod:`kinodyn.core.loss`), logged throttled.

compute_dynamics uses the given acceleration, so its ``terms.acceleration_estimated`` is
false; ``terms.header`` is zero (the request has no time), ``terms.joint_names`` the node's
joint names. It refuses (``success`` false, with the reason) arrays of another length than n
and non-finite values or terms. compute_trajectory_efforts answers the request's trajectory
with every point's effort filled, in the trajectory's own joint order; it refuses the whole
trajectory (no partial answer) when its joint names are not a permutation of the node's, a
point lacks a position, velocity or acceleration per joint, or a value or an effort is not
finite.

Every ``diagnostics_period`` the node publishes its counts, with the messages published per
output topic (``published: joint_efforts`` ...), on ``/diagnostics`` (a WARN level
while states were rejected or lost in the last period; :mod:`kinodyn.ros.diagnostics`), and its
endpoints take QoS overrides from parameters (:mod:`kinodyn.ros.qos`).

Per message cost is kept low: joint states are taken serialized and read by
:class:`kinodyn.ros.joint_states.JointStateReader` (a message that does not deserialize is
rejected as malformed), the outputs are published as bytes written in place
(:mod:`kinodyn.ros.cdr`: rclpy converts no message), an output without subscribers is not
built (with volatile durability nobody could receive it), and the joint states that arrive
while one is handled are taken in the same wake-up: by the lean wait loop the nodes spin on
(:func:`kinodyn.ros.rclpy_compat.lean_executor`, 64 or 10 ms at most), or on rclpy's executor
(the fallback) by the callback itself (MAX_TAKES_PER_CALLBACK).

A node class derives from :class:`DynamicsNode` and says how its configuration (the model its
parameters build) computes: :meth:`DynamicsNode._arm_of` returns an object with
``joint_names``, ``continuous`` (per joint: its position differences wrap; or None),
``dynamics_terms(q, qd, qdd)`` (fields of :class:`kinodyn.core.ppr.DynamicsTerms`, with
``non_finite()``), ``effort(q, qd, qdd)`` (τ, n floats), ``gravity_effort(q)``
(G(q), n floats) and ``inverse_dynamics_batch(q, qd, qdd)`` (arrays (N, n)).
"""
import array
from collections import Counter
import math
from typing import Any, Hashable, Optional, Sequence

from kinodyn.core.estimation import StreamEstimator
from kinodyn.core.loss import LossCounter
from kinodyn.core.reasons import listed, not_a_permutation
from kinodyn.ros import qos
from kinodyn.ros.cdr import DynamicsTermsBytes, Float64ArrayBytes, JointStateBytes
from kinodyn.ros.diagnostics import DiagnosticsUpdater, OK, PeriodCounts, WARN
from kinodyn.ros.joint_states import JointStateError, JointStateReader, KINDS, select_joints
from kinodyn.ros.parameters import Description, ParameterSpec, ValidatedParameters
from kinodyn.ros.rclpy_compat import publisher_calls, QueuedTaker
from kinodyn.ros.throttle import Throttle
from kinodyn_interfaces.msg import DynamicsTerms
from kinodyn_interfaces.srv import ComputeDynamics, ComputeTrajectoryEfforts
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

# Joint states handled per callback at most on rclpy's executor (on the lean loop the loop takes
# them): the ones that arrived while one was handled are taken in the same callback
# (BENCHMARKS.md), and the bound keeps the node's other callbacks (parameter changes, the
# services) served under a flood.
MAX_TAKES_PER_CALLBACK = 64
NON_FINITE_OUTPUT = 'non-finite output'     # a rejection reason besides JointStateError's
OUTPUT_TOPICS = ('joint_efforts', 'dynamics_terms', 'gravity_efforts')
# The /diagnostics count of the messages published on each output topic.
PUBLISHED = {topic: f'published: {topic}' for topic in OUTPUT_TOPICS}
_PUBLISHED_EFFORTS, _PUBLISHED_TERMS, _PUBLISHED_GRAVITY = PUBLISHED.values()
LOSS_LOG_PERIOD = 5.0                       # [s] between two warnings about lost states


def doubles(values) -> array.array:
    """
    Return ``values`` (floats, or a float64 numpy array) as the array a float64[] field keeps.

    Assigning an array.array('d') skips the per-element checks of the message's setter.
    """
    if isinstance(values, np.ndarray):
        return array.array('d', np.ascontiguousarray(values, dtype=float).tobytes())
    return array.array('d', values)


def fill_terms(out: DynamicsTerms, position, velocity, acceleration, estimated: bool,
               terms) -> None:
    """Write a state and its terms (a ppr or rigid_body DynamicsTerms) into ``out``."""
    out.position = doubles(position)
    out.velocity = doubles(velocity)
    out.acceleration = doubles(acceleration)
    out.acceleration_estimated = estimated
    out.effort = doubles(terms.effort)
    out.mass_matrix = doubles(terms.mass_matrix)
    out.velocity_effort = doubles(terms.velocity_effort)
    out.gravity_effort = doubles(terms.gravity_effort)
    out.kinetic_energy = float(terms.kinetic_energy)
    out.potential_energy = float(terms.potential_energy)
    out.lagrangian = float(terms.lagrangian)


class DynamicsNode(Node):
    """Efforts of an arm for its joint states, on topics and as services (module docstring)."""

    def __init__(self, node_name: str, specs: Sequence[ParameterSpec], build,
                 description: Optional[Description] = None, **kwargs):
        """
        Declare ``specs`` (``build`` makes the configuration), create the entities.

        ``description``: how a ``robot_description`` sets other parameters (see
        :class:`kinodyn.ros.parameters.ValidatedParameters`); ``specs`` must include
        ``diagnostics_period``.
        """
        super().__init__(node_name, **kwargs)
        self._validated = ValidatedParameters(self, specs, build, description)
        config = self._validated.model
        self._estimator = StreamEstimator(config.max_dt)
        self._config = None
        self._use(config)
        self._clock = self.get_clock()
        # The keys of every count exist from the start (the published ones are read by name on
        # every state).
        self.counts = Counter(dict.fromkeys(PUBLISHED.values(), 0))
        self._loss = LossCounter()
        self._last_rejection = ''
        self._loss_log = Throttle(LOSS_LOG_PERIOD)
        self._rejection_log = Throttle()
        self._period_counts = PeriodCounts()
        self._effort_pub, self._terms_pub, self._gravity_pub = (
            qos.create_publisher(self, msg_type, topic) for msg_type, topic in zip(
                (JointState, DynamicsTerms, Float64MultiArray), OUTPUT_TOPICS))
        # (per state: the handles' own calls, rclpy_compat.publisher_calls says why)
        self._outputs = tuple(publisher_calls(publisher) for publisher in (
            self._effort_pub, self._terms_pub, self._gravity_pub))
        # (taken as bytes: JointStateReader reads them faster than rclpy converts a message)
        self._reader = JointStateReader()
        self._joint_states = qos.create_subscription(self, JointState, 'joint_states',
                                                     self._on_joint_state, qos.JOINT_STATES_QOS,
                                                     raw=True)
        self._taker = QueuedTaker(self._joint_states)
        self.create_service(ComputeDynamics, 'compute_dynamics', self._compute_dynamics)
        self.create_service(ComputeTrajectoryEfforts, 'compute_trajectory_efforts',
                            self._compute_trajectory_efforts)
        self._diagnostics = DiagnosticsUpdater(self, 'joint states', self._report,
                                               self.get_parameter('diagnostics_period').value)

    # What a node class says ------------------------------------------------------------------

    def _arm_of(self, config) -> Any:
        """Return what computes the dynamics of ``config`` (module docstring)."""
        raise NotImplementedError

    def _stream_key(self, config, arm) -> Hashable:
        """Return what, when it changes, restarts the stream (default: the joint names)."""
        return arm.joint_names

    # Configuration -----------------------------------------------------------------------

    def destroy_node(self):
        """Say what the node accepted, refused and lost, then destroy it."""
        counts = self.counts
        self.get_logger().info(
            f'joint states since start: {counts["accepted"]} accepted, {counts["rejected"]} '
            f'rejected, {counts["lost"]} lost')
        super().destroy_node()

    def _use(self, config) -> None:
        """Take a new configuration (at start-up and after an accepted parameter change)."""
        arm = self._arm_of(config)
        key = self._stream_key(config, arm)
        if self._config is None or key != self._stream:
            # the old samples were of other joints, or of another arm
            self._estimator.reset(len(arm.joint_names), arm.continuous)
            # the outputs' bytes, laid out for these joints
            self._efforts = JointStateBytes(arm.joint_names)
            self._terms = DynamicsTermsBytes(arm.joint_names)
            self._gravity = Float64ArrayBytes(len(arm.joint_names))
        self._estimator.max_dt = config.max_dt
        self._names = arm.joint_names
        self._arm = arm
        self._stream = key
        self._config = config

    def _current_arm(self):
        config = self._validated.model
        if config is not self._config:
            self._use(config)
        return self._arm

    # The stream --------------------------------------------------------------------------

    def _on_joint_state(self, data: bytes, info) -> None:
        self._count_lost(info)
        self._handle_joint_state(data)
        for _ in range(MAX_TAKES_PER_CALLBACK - 1):
            taken = self._taker.take()
            if taken is None:                  # nothing more has arrived
                return
            data, info = taken
            self._count_lost(info)
            self._handle_joint_state(data)

    def _count_lost(self, info) -> None:
        lost = self._loss.update(info.get('publication_sequence_number'))
        if lost:
            self.counts['lost'] += lost
            if self._loss_log.due():
                self.get_logger().warning(
                    f'{self.counts["lost"]} joint states lost since start: they arrived faster '
                    'than the node took them and the keep-last queue dropped the oldest')

    def _reject(self, kind: str, reason: str) -> None:
        self.counts['rejected'] += 1
        self.counts[f'rejected: {kind}'] += 1
        self._last_rejection = reason
        if self._rejection_log.due():
            self.get_logger().warning(f'joint state rejected: {reason}')

    def _report(self, period: float):
        """Return the /diagnostics status: counts since start, the input rate, the level."""
        counts = self.counts
        grown = self._period_counts.since_last(counts)
        values = {'accepted': counts['accepted'], 'rejected': counts['rejected'],
                  **{f'rejected: {kind}': counts[f'rejected: {kind}']
                     for kind in (*KINDS, NON_FINITE_OUTPUT)},
                  'lost': counts['lost'], 'stream restarts': counts['stream restarts'],
                  **{key: counts[key] for key in PUBLISHED.values()},
                  'input rate [Hz]': (grown.get('accepted', 0) + grown.get('rejected', 0))
                  / period,
                  'last rejection': self._last_rejection}
        if grown.get('rejected', 0) or grown.get('lost', 0):
            return (WARN, f'{grown.get("rejected", 0)} rejected, {grown.get("lost", 0)} lost '
                    'in the last period', values)
        return OK, 'ok', values

    def _handle_joint_state(self, data: bytes) -> None:
        """Handle one serialized JointState (module docstring)."""
        arm = self._current_arm()
        try:
            state = self._reader.read(data)
            position, velocity = select_joints(state, self._names, ('position',), ('velocity',))
        except JointStateError as exc:
            self._reject(exc.kind, str(exc))
            return
        sec, nanosec = state.sec, state.nanosec
        if sec == 0 and nanosec == 0:
            now = self._clock.now()
            t_ns = now.nanoseconds
            sec, nanosec = now.seconds_nanoseconds()
        else:
            t_ns = sec * 1_000_000_000 + nanosec
        streams = self._estimator.streams
        velocity, acceleration, estimated = self._estimator.update(t_ns, position, velocity)
        # An output without subscribers is not built (publishing it would deliver nothing:
        # volatile durability): without dynamics_terms, τ by inverse dynamics and G(q) alone,
        # each for its topic (with no output subscribed, G(q) decides the state's acceptance).
        efforts_out, terms_out, gravity_out = self._outputs
        to_efforts = efforts_out.subscription_count()
        to_terms = terms_out.subscription_count()
        to_gravity = gravity_out.subscription_count()
        if to_terms:
            terms = arm.dynamics_terms(position, velocity, acceleration)
            non_finite = terms.non_finite()
            effort, gravity_effort = terms.effort, terms.gravity_effort
        else:
            effort = arm.effort(position, velocity, acceleration) if to_efforts else ()
            gravity_effort = arm.gravity_effort(position) if to_gravity or not to_efforts else ()
            # (a finite sum: every value finite; else the values are looked at one by one)
            non_finite = [] if math.isfinite(sum(effort) + sum(gravity_effort)) else [
                name for name, values in (('effort', effort), ('gravity_effort', gravity_effort))
                if not all(map(math.isfinite, values))]
        if non_finite or not (math.isfinite(sum(velocity) + sum(acceleration))
                              or all(map(math.isfinite, velocity + acceleration))):
            self._estimator.undo()
            what = ', '.join(non_finite) or 'velocity or acceleration'
            self._reject(NON_FINITE_OUTPUT, f'its dynamics are not finite ({what}; position '
                         f'{listed(position)}, velocity {listed(velocity)}, acceleration '
                         f'{listed(acceleration)})')
            return
        counts = self.counts
        counts['accepted'] += 1
        counts['stream restarts'] += self._estimator.streams - streams
        frame_id = state.frame_id
        if to_efforts:
            efforts_out.publish(self._efforts.write(sec, nanosec, frame_id, position, velocity,
                                                    effort))
            counts[_PUBLISHED_EFFORTS] += 1
        if to_terms:
            terms_out.publish(self._terms.write(sec, nanosec, frame_id, position, velocity,
                                                acceleration, estimated, terms))
            counts[_PUBLISHED_TERMS] += 1
        if to_gravity:
            gravity_out.publish(self._gravity.write(gravity_effort))
            counts[_PUBLISHED_GRAVITY] += 1

    # The services ------------------------------------------------------------------------

    def _compute_dynamics(self, request: ComputeDynamics.Request,
                          response: ComputeDynamics.Response):
        arm = self._current_arm()
        names = arm.joint_names
        state = []
        for field in ('position', 'velocity', 'acceleration'):
            values = tuple(float(v) for v in getattr(request, field))
            if len(values) != len(names):
                response.success = False
                response.message = (f'cannot compute dynamics: {field} has {len(values)} '
                                    f'value(s), the arm has {len(names)} joints {listed(names)}')
                return response
            bad = [i for i, v in enumerate(values) if not math.isfinite(v)]
            if bad:
                response.success = False
                response.message = (
                    f'cannot compute dynamics: {field} of joint '
                    + ', '.join(f'{names[i]!r} ({values[i]})' for i in bad[:5])
                    + (f' and {len(bad) - 5} more' if len(bad) > 5 else '')
                    + ' is not finite')
                return response
            state.append(values)
        position, velocity, acceleration = state
        terms = arm.dynamics_terms(position, velocity, acceleration)
        non_finite = terms.non_finite()
        if non_finite:
            response.success = False
            response.message = (f'cannot compute dynamics: {", ".join(non_finite)} not finite '
                                'for this state (its values are too large)')
            return response
        response.terms.joint_names = list(names)
        fill_terms(response.terms, position, velocity, acceleration, False, terms)
        response.success = True
        response.message = 'ok'
        return response

    def _compute_trajectory_efforts(self, request: ComputeTrajectoryEfforts.Request,
                                    response: ComputeTrajectoryEfforts.Response):
        arm = self._current_arm()
        trajectory = request.trajectory
        try:
            efforts = self._trajectory_efforts(arm, trajectory)
        except ValueError as exc:
            response.success = False
            response.message = f'cannot compute trajectory efforts: {exc}'
            response.trajectory = JointTrajectory()
            return response
        # The request's own points, with the effort filled: everything else comes back as it was.
        for point, effort in zip(trajectory.points, efforts):
            point.effort = effort
        response.trajectory = trajectory
        response.success = True
        response.message = f'ok: {len(trajectory.points)} points'
        return response

    def _trajectory_efforts(self, arm, trajectory: JointTrajectory) -> list:
        """Return each point's efforts (array.array) in the trajectory's order; ValueError why."""
        given = list(trajectory.joint_names)
        names = arm.joint_names
        n = len(names)
        refusal = not_a_permutation(given, names, 'joint_names', "the arm's joints")
        if refusal:
            raise ValueError(refusal)
        order = [given.index(name) for name in names]     # trajectory column of each joint
        points = trajectory.points
        states = []
        for field in ('positions', 'velocities', 'accelerations'):
            rows = [getattr(point, field) for point in points]
            wrong = [k for k, row in enumerate(rows) if len(row) != n]
            if wrong:
                raise ValueError(
                    f'point {wrong[0]} has {len(rows[wrong[0]])} {field} for {n} joints'
                    + (f' (and {len(wrong) - 1} more points)' if len(wrong) > 1 else '')
                    + ': the feed-forward needs positions, velocities and accelerations, one '
                    'per joint')
            # Each row is an array.array('d') (the message's own storage): one join, no loop.
            values = np.frombuffer(b''.join(rows), dtype=float).reshape(len(rows), n)
            bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
            if bad.size:
                raise ValueError(f'{field} of point {int(bad[0])} not finite '
                                 f'({listed(values[bad[0]].tolist())})'
                                 + (f', and of {bad.size - 1} more points' if bad.size > 1
                                    else ''))
            states.append(values[:, order])
        efforts = np.empty((len(points), n))
        if len(points):
            with np.errstate(all='ignore'):      # an overflow is refused below, not warned
                efforts[:, order] = arm.inverse_dynamics_batch(*states)
        bad = np.flatnonzero(~np.isfinite(efforts).all(axis=1))
        if bad.size:
            raise ValueError(f'the efforts of point {int(bad[0])} are not finite (its values '
                             'are too large)'
                             + (f', and of {bad.size - 1} more points' if bad.size > 1 else ''))
        flat = array.array('d', efforts.tobytes())
        return [flat[k * n:(k + 1) * n] for k in range(len(points))]
