# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 node ``rrp_ik``: inverse and forward kinematics of the planar RRP arm as services.

Services (relative names):
  solve_ik        kinodyn_interfaces/srv/SolveIK       every joint-limit-valid branch for a pose
  solve_ik_batch  kinodyn_interfaces/srv/SolveIKBatch  the same for many poses in one call
  compute_fk      kinodyn_interfaces/srv/ComputeFK     the pose of a joint state

The mathematics lives in :mod:`kinodyn.core.rrp`; this node only converts messages.
"""
from array import array
from collections import Counter
import math

from geometry_msgs.msg import Pose2D
from kinodyn.core import rrp, rrp_batch
from kinodyn.nodes.rrp_parameters import build_arm, DESCRIPTION, NODE_NAME, PARAMETERS
from kinodyn.ros.diagnostics import DiagnosticsUpdater, OK, PeriodCounts, WARN
from kinodyn.ros.executors import lock_parameter_services
from kinodyn.ros.joint_states import JointStateError, select_joints
from kinodyn.ros.node_main import run_node
from kinodyn.ros.parameters import MAX_BATCH_POSES, too_many_poses, ValidatedParameters
from kinodyn.ros.qos import SERVICE_QOS
from kinodyn.ros.rclpy_compat import lean_executor
from kinodyn_interfaces.srv import ComputeFK, SolveIK, SolveIKBatch
import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import Executor
from rclpy.node import Node
from sensor_msgs.msg import JointState

SOLVED = rrp.IKStatus.SOLVED
# Poses solved by solve_ik_batch in one pass of the vectorised core (~10 ms of work here): its
# temporaries stay small for a batch of 10^6 poses.
BATCH_CHUNK = 65536
_SLOTS = np.arange(2)
# The counts of /diagnostics, by status: 'solved', 'unreachable', 'out of limits', ...
STATUS_KEYS = {status: status.name.lower().replace('_', ' ') for status in rrp.IKStatus}


class RRPIKNode(Node):
    """Answers SolveIK and ComputeFK for the arm its parameters describe."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._config = ValidatedParameters(self, PARAMETERS, build_arm, DESCRIPTION)
        self._solutions, self._solutions_for = [], None
        reporting = IKReporting(self)
        self.counts, self._report = reporting.counts, reporting.report
        self._diagnostics = reporting.diagnostics
        self.create_service(SolveIK, 'solve_ik', self._solve_ik, qos_profile=SERVICE_QOS)
        self.create_service(ComputeFK, 'compute_fk', self._compute_fk, qos_profile=SERVICE_QOS)
        # A callback group of its own, which the node's executor runs on a worker thread
        # (make_executor): while a batch runs (solving, and rclpy converting and sending its
        # answer), the default group (solve_ik, compute_fk, the parameter services,
        # /diagnostics) is served in the spinning thread.
        self.batch_group = MutuallyExclusiveCallbackGroup()
        self.create_service(SolveIKBatch, 'solve_ik_batch', self._solve_ik_batch,
                            callback_group=self.batch_group)
        # A SetParameters call sets its parameters one at a time (it is not atomic): the batch,
        # on the other thread, takes the arm only between two whole parameter calls, never an
        # arm that is half of one call's change.
        self._arm_lock = lock_parameter_services(self)
        arm = self._config.model
        self.get_logger().info(
            f'ready: a1={arm.a1} m, limits {arm.joint_names[0]} {list(arm.theta1_limits)} rad, '
            f'{arm.joint_names[1]} {list(arm.theta2_limits)} rad, '
            f'{arm.joint_names[2]} {list(arm.d3_limits)} m')

    def _solution_messages(self, arm: rrp.RRPArm):
        """
        Two JointStates named for ``arm``, made once and refilled for every answer.

        Reuse (measured in BENCHMARKS.md) is safe: both services are in the node's default,
        mutually exclusive callback group (no two of its callbacks run at once, whatever the
        executor), and rclpy sends a response before it releases the group for
        the next callback (Executor._make_handler); solve_ik_batch, in a group of its own,
        never touches these messages.
        """
        if self._solutions_for != arm.joint_names:
            self._solutions = [JointState(name=list(arm.joint_names)) for _ in range(2)]
            self._solutions_for = arm.joint_names
        return self._solutions

    def _solve_ik(self, request: SolveIK.Request, response: SolveIK.Response):
        arm = self._config.model
        pose = request.pose
        self.counts['requests'] += 1
        seed = None
        if request.seed.name:
            try:
                seed = _seed(request.seed, arm)
            except JointStateError as exc:
                self.counts[STATUS_KEYS[rrp.IKStatus.INVALID_INPUT]] += 1
                response.status = int(rrp.IKStatus.INVALID_INPUT)
                response.success = False
                response.message = f'invalid seed: {exc}'
                response.discriminant = math.nan
                return response
        result = rrp.solve_ik(arm, pose.x, pose.y, pose.theta, seed)
        self.counts[STATUS_KEYS[result.status]] += 1
        response.status = int(result.status)
        response.success = result.status is SOLVED
        response.message = result.message
        response.discriminant = result.discriminant
        response.singular = result.singular
        branches = result.solutions
        if branches:                           # (the response's list is empty by default)
            messages = self._solution_messages(arm)
            for message, branch in zip(messages, branches):
                message.position = branch
            response.solutions = messages[:len(branches)]
        return response

    def _solve_ik_batch(self, request: SolveIKBatch.Request, response: SolveIKBatch.Response):
        """
        Answer every pose as solve_ik would, BATCH_CHUNK poses at a time.

        The arm is the one of the call's start, for every chunk. On the node's executor this
        runs on a worker thread (make_executor).
        """
        with self._arm_lock:
            arm = self._config.model
            most = self.get_parameter(MAX_BATCH_POSES).value
        self.counts['batch requests'] += 1
        x, y, theta = request.x, request.y, request.theta
        if not len(x) == len(y) == len(theta):
            self.counts['batch refused'] += 1
            response.success = False
            response.message = (f'x, y and theta must have one value per pose, got {len(x)}, '
                                f'{len(y)} and {len(theta)} values')
            return response
        reason = too_many_poses(len(x), most)
        if reason:
            self.counts['batch refused'] += 1
            response.success = False
            response.message = reason
            return response
        seed = None
        if request.seed.name:
            try:
                seed = _seed(request.seed, arm)
            except JointStateError as exc:
                self.counts['batch refused'] += 1
                response.success = False
                response.message = f'invalid seed: {exc}'
                return response
        # The float64[] fields are array.array('d'): numpy reads them without a copy, and
        # the answer is built as array.array too, which rclpy converts with one memcpy (a list
        # would be converted element by element); bool[] from bytes (set_bools).
        status, count, positions, discriminant = array('B'), array('B'), array('d'), array('d')
        singular = bytearray()
        for _, answer in rrp_batch.iter_solve_ik_batch(
                arm, np.frombuffer(x, float), np.frombuffer(y, float),
                np.frombuffer(theta, float), seed, request.follow_path, BATCH_CHUNK):
            _append(status, answer.status)
            _append(count, answer.count.astype(np.uint8))
            # the valid slots of each pose, poses in order: (M, 3)
            _append(positions, answer.solutions[_SLOTS < answer.count[:, np.newaxis]])
            _append(discriminant, answer.discriminant)
            singular += answer.singular.tobytes()
        self.counts['batch poses'] += len(status)
        response.success, response.message = batch_outcome(np.frombuffer(status, np.uint8))
        response.joint_names = list(arm.joint_names)
        response.status, response.solution_count = status, count
        response.positions, response.discriminant = positions, discriminant
        set_bools(response, 'singular', singular)
        return response

    def _compute_fk(self, request: ComputeFK.Request, response: ComputeFK.Response):
        arm = self._config.model
        self.counts['fk requests'] += 1
        try:
            (joints,) = select_joints(request.joint_state, arm.joint_names, ('position',))
        except JointStateError as exc:
            self.counts['fk refused'] += 1
            response.success = False
            response.message = f'cannot compute FK: {exc}'
            return response
        x, y, theta = rrp.forward_kinematics(arm, *joints)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(theta)):
            self.counts['fk refused'] += 1
            response.success = False
            response.message = (f'cannot compute FK: the pose of {list(arm.joint_names)} = '
                                f'{list(joints)} is not finite (the joint values overflow)')
            return response
        response.success = True
        response.message = 'ok'
        response.pose = Pose2D(x=x, y=y, theta=theta)
        return response


class IKReporting:
    """
    An IK node's counts and its /diagnostics status (rrp_ik, urdf_ik: 'inverse kinematics').

    ``counts`` by key: STATUS_KEYS' values, 'requests', 'fk requests', 'fk refused', 'batch
    requests', 'batch refused', 'batch poses'. The batch keys exist from the start: the batch
    group writes them from its own thread, and /diagnostics iterates the counts (a new key
    would change its size).
    """

    def __init__(self, node: Node):
        """Start the counts and the node's /diagnostics (its diagnostics_period)."""
        self.counts = Counter({'batch requests': 0, 'batch refused': 0, 'batch poses': 0})
        self._period_counts = PeriodCounts()
        self.diagnostics = DiagnosticsUpdater(node, 'inverse kinematics', self.report,
                                              node.get_parameter('diagnostics_period').value)

    def report(self, period: float):
        """Return the /diagnostics status: counts since start, the request rate, the level."""
        counts = self.counts
        grown = self._period_counts.since_last(counts)
        values = {'requests': counts['requests'],
                  **{key: counts[key] for key in STATUS_KEYS.values()},
                  'fk requests': counts['fk requests'],
                  'fk refused': counts['fk refused'],
                  'batch requests': counts['batch requests'],
                  'batch refused': counts['batch refused'],
                  'batch poses': counts['batch poses'],
                  'request rate [Hz]': grown.get('requests', 0) / period}
        if grown.get('invalid input', 0) or grown.get('fk refused', 0) or grown.get(
                'batch refused', 0):
            return WARN, 'invalid input in the last period', values
        return OK, 'ok', values


def batch_outcome(status: np.ndarray):
    """Return (success, message) of a batch answer from its per-pose statuses (uint8)."""
    counts = np.bincount(status, minlength=len(rrp.IKStatus))
    parts = [f'{n} {rrp.IKStatus(k).name}' for k, n in enumerate(counts.tolist()) if n]
    return (bool(counts[SOLVED] == len(status)),
            f'{len(status)} poses' + (': ' + ', '.join(parts) if parts else ''))


def set_bools(message, field: str, values: bytearray) -> None:
    """
    Set the bool[] ``field`` of ``message`` to ``values``, bytes of 0 and 1.

    rclpy converts a buffer into a bool[] with one memcpy and a list of bools element by
    element (0.18 ms per 10⁴ values here, BENCHMARKS.md); a message that checks its fields
    (``ROS_PYTHON_CHECK_FIELDS=1``) takes only the list.
    """
    try:
        setattr(message, field, values)
    except AssertionError:
        setattr(message, field, [bool(v) for v in values])


def _seed(seed: JointState, arm: rrp.RRPArm):
    """Return the (s1, s2, s3) a non-empty seed gives; JointStateError says why it gives none."""
    (values,) = select_joints(seed, arm.joint_names, ('position',))
    return values


def _append(values: array, numbers: np.ndarray) -> None:
    """Append ``numbers`` (of the array's item type) to ``values``: one copy of the bytes."""
    values.frombytes(memoryview(np.ascontiguousarray(numbers)).cast('B'))


def make_executor(node: RRPIKNode) -> Executor:
    """
    Return the node's executor: solve_ik_batch on a worker thread, the rest in the spinning one.

    kinodyn's lean wait loop (:func:`kinodyn.ros.rclpy_compat.lean_executor`; without its rclpy
    API, :class:`kinodyn.ros.executors.BackgroundGroupExecutor`). On rclpy's single-threaded
    executor, solve_ik calls made while a batch of 10^6 poses was converted and sent waited
    for the whole answer (2.6 s, BENCHMARKS.md); rclpy's MultiThreadedExecutor serves them
    meanwhile but costs every call a hand-over to its pool. On a single-threaded executor the
    node works, but a batch holds up its other callbacks.
    """
    return lean_executor(node, node.batch_group)


def main(args=None):
    return run_node(RRPIKNode, args, make_executor, fastdds_profile=True)


if __name__ == '__main__':
    raise SystemExit(main())
