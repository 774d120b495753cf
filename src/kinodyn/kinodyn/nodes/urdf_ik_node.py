# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 node ``urdf_ik``: every inverse-kinematics branch of a URDF chain, as services.

Services (relative names):
  solve_ik        kinodyn_interfaces/srv/SolvePoseIK       every branch that places tip_link
  solve_ik_batch  kinodyn_interfaces/srv/SolvePoseIKBatch  the same for many poses in one call
  compute_fk      kinodyn_interfaces/srv/ComputePoseFK     the pose of tip_link for a joint state

The chain is the moving joints from ``base_link`` to ``tip_link`` of ``robot_description``;
the mathematics lives in :mod:`kinodyn.core.chain_ik`; this node only converts messages.
"""
from array import array
import math

from geometry_msgs.msg import Point, Pose, Quaternion
from kinodyn.core.chain_ik import ChainIK
from kinodyn.core.rrp import IKStatus
from kinodyn.nodes.rrp_ik_node import batch_outcome, IKReporting, set_bools, STATUS_KEYS
from kinodyn.nodes.urdf_ik_parameters import build_config, NODE_NAME, PARAMETERS
from kinodyn.ros import stop_signals
from kinodyn.ros.executors import lock_parameter_services
from kinodyn.ros.joint_states import JointStateError, select_joints
from kinodyn.ros.node_main import run_node
from kinodyn.ros.parameters import MAX_BATCH_POSES, too_many_poses, ValidatedParameters
from kinodyn.ros.qos import SERVICE_QOS
from kinodyn.ros.rclpy_compat import lean_executor
from kinodyn_interfaces.srv import ComputePoseFK, SolvePoseIK, SolvePoseIKBatch
import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import Executor
from rclpy.node import Node
from sensor_msgs.msg import JointState

POSE_VALUES = 7          # x y z qx qy qz qw per pose in SolvePoseIKBatch.poses
# Poses solved by solve_ik_batch between two looks at whether the node is stopping (about
# 0.1 to 0.5 s of work): a stop signal does not wait for the whole batch.
BATCH_CHUNK = 500


class URDFIKNode(Node):
    """Answers SolvePoseIK, SolvePoseIKBatch and ComputePoseFK for its URDF's chain."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._config = ValidatedParameters(self, PARAMETERS, build_config)
        self._solutions, self._solutions_for = [], None
        reporting = IKReporting(self)
        self.counts, self._report = reporting.counts, reporting.report
        self._diagnostics = reporting.diagnostics
        self.create_service(SolvePoseIK, 'solve_ik', self._solve_ik, qos_profile=SERVICE_QOS)
        self.create_service(ComputePoseFK, 'compute_fk', self._compute_fk,
                            qos_profile=SERVICE_QOS)
        # solve_ik_batch in a group of its own, run on a worker thread (make_executor), with
        # Pinocchio data of its own (URDFIKConfig.batch_ik).
        self.batch_group = MutuallyExclusiveCallbackGroup()
        self.create_service(SolvePoseIKBatch, 'solve_ik_batch', self._solve_ik_batch,
                            callback_group=self.batch_group)
        self._config_lock = lock_parameter_services(self)
        ik = self._config.model.ik
        free = f', free {list(ik.free_joints)}' if ik.free_joints else ''
        idealised = (f', idealised by up to {ik.idealised:.3g} m or rad (each solution refined '
                     'on the real chain)' if ik.idealised else ', solved as it is')
        self.get_logger().info(
            f'ready: robot {ik.robot_name!r}, chain {ik.base_link} -> {ik.tip_link} of '
            f'{ik.n} joints {list(ik.joint_names)}{free}; EAIK family {ik.family}{idealised}')

    def _seed(self, seed: JointState, ik: ChainIK):
        """Return the seed's joint values (None for no name); JointStateError says why not."""
        if not seed.name:
            return None
        (values,) = select_joints(seed, ik.joint_names, ('position',))
        return values

    def _solution_messages(self, ik: ChainIK, count: int):
        """
        ``count`` JointStates named for ``ik``'s chain, made once and refilled for every answer.

        Safe as rrp_ik's (kinodyn.rrp_ik_node.RRPIKNode._solution_messages): solve_ik and
        compute_fk share the node's mutually exclusive default group, and a response is sent
        before the group takes the next callback; solve_ik_batch builds no JointState.
        """
        if self._solutions_for != ik.joint_names:
            self._solutions, self._solutions_for = [], ik.joint_names
        while len(self._solutions) < count:
            self._solutions.append(JointState(name=list(ik.joint_names)))
        return self._solutions[:count]

    def _solve_ik(self, request: SolvePoseIK.Request, response: SolvePoseIK.Response):
        ik = self._config.model.ik
        self.counts['requests'] += 1
        response.joint_names = list(ik.joint_names)
        try:
            seed = self._seed(request.seed, ik)
        except JointStateError as exc:
            return self._invalid(response, f'invalid seed: {exc}')
        position, orientation = request.pose.position, request.pose.orientation
        try:
            result = ik.solve((position.x, position.y, position.z),
                              (orientation.x, orientation.y, orientation.z, orientation.w),
                              seed)
        except Exception as exc:            # noqa: BLE001 - no request may stop the node
            return self._invalid(response, self._failed(exc))
        self.counts[STATUS_KEYS[result.status]] += 1
        response.status = int(result.status)
        response.success = result.status is IKStatus.SOLVED
        response.message = result.message
        if result.solutions:                   # (the response's list is empty by default)
            messages = self._solution_messages(ik, len(result.solutions))
            # array.array: rclpy takes it as it is (a tuple is checked element by element)
            for message, values in zip(messages, result.solutions):
                message.position = array('d', values)
            response.solutions = messages
        response.position_error = array('d', result.position_error)
        response.orientation_error = array('d', result.orientation_error)
        return response

    def _failed(self, exc: Exception) -> str:
        """Log a solver failure (a bug) and return what the answer says of it."""
        message = f'the solver failed on this request: {type(exc).__name__}: {exc}'
        self.get_logger().error(message)
        return message

    def _invalid(self, response, message: str):
        self.counts[STATUS_KEYS[IKStatus.INVALID_INPUT]] += 1
        response.status = int(IKStatus.INVALID_INPUT)
        response.success = False
        response.message = message
        return response

    def _solve_ik_batch(self, request: SolvePoseIKBatch.Request,
                        response: SolvePoseIKBatch.Response):
        """Answer every pose as solve_ik would (on the node's executor: a worker thread)."""
        with self._config_lock:
            ik = self._config.model.batch_ik
            most = self.get_parameter(MAX_BATCH_POSES).value
        self.counts['batch requests'] += 1
        poses = np.frombuffer(request.poses, float)
        reason = None
        if len(poses) % POSE_VALUES:
            reason = (f'poses must hold {POSE_VALUES} values per pose (x y z qx qy qz qw), got '
                      f'{len(poses)} values')
        else:
            reason = too_many_poses(len(poses) // POSE_VALUES, most)
        if not reason:
            try:
                seed = self._seed(request.seed, ik)
                reason = ik.invalid_seed(seed)
                if reason:
                    reason = f'invalid seed: {reason}'
            except JointStateError as exc:
                reason = f'invalid seed: {exc}'
        if reason:
            self.counts['batch refused'] += 1
            response.success = False
            response.message = reason
            return response
        # array.array: rclpy converts it with one copy (a list element by element)
        status, count, positions = array('B'), array('B'), array('d')
        position_error, orientation_error, singular = array('d'), array('d'), bytearray()
        try:
            for answer in ik.iter_solve_batch(poses.reshape(-1, POSE_VALUES), seed,
                                              request.follow_path, BATCH_CHUNK):
                if stop_signals.received() is not None or not self.context.ok():
                    # (the answer will not be sent: the node is on its way out)
                    self.counts['batch refused'] += 1
                    response.success = False
                    response.message = 'the node is shutting down'
                    return response
                status.frombytes(answer.status.tobytes())
                count.frombytes(answer.count.tobytes())
                singular += answer.singular.tobytes()
                positions.frombytes(answer.positions.tobytes())
                position_error.frombytes(answer.position_error.tobytes())
                orientation_error.frombytes(answer.orientation_error.tobytes())
        except Exception as exc:            # noqa: BLE001 - no request may stop the node
            self.counts['batch refused'] += 1
            response.success = False
            response.message = self._failed(exc)
            return response
        self.counts['batch poses'] += len(status)
        response.success, response.message = batch_outcome(np.frombuffer(status, np.uint8))
        response.joint_names = list(ik.joint_names)
        response.status, response.solution_count = status, count
        set_bools(response, 'singular', singular)
        response.positions = positions
        response.position_error, response.orientation_error = position_error, orientation_error
        return response

    def _compute_fk(self, request: ComputePoseFK.Request, response: ComputePoseFK.Response):
        ik = self._config.model.ik
        self.counts['fk requests'] += 1
        try:
            (joints,) = select_joints(request.joint_state, ik.joint_names, ('position',))
            position, quaternion = ik.forward_kinematics(joints)
        except (JointStateError, ValueError) as exc:
            return self._fk_refused(response, f'cannot compute FK: {exc}')
        values = [*position.tolist(), *quaternion.tolist()]
        if not all(math.isfinite(v) for v in values):
            return self._fk_refused(response, f'cannot compute FK: the pose of '
                                              f'{list(joints)!r:.200} is not finite')
        response.success = True
        response.message = 'ok'
        response.pose = Pose(position=Point(x=values[0], y=values[1], z=values[2]),
                             orientation=Quaternion(x=values[3], y=values[4], z=values[5],
                                                    w=values[6]))
        return response

    def _fk_refused(self, response, message: str):
        self.counts['fk refused'] += 1
        response.success = False
        response.message = message
        return response


def make_executor(node: URDFIKNode) -> Executor:
    """
    Return the node's executor: solve_ik_batch on a worker thread, the rest in the spinning one.

    kinodyn's lean wait loop, as rrp_ik's (:func:`kinodyn.nodes.rrp_ik_node.make_executor`).
    """
    return lean_executor(node, node.batch_group)


def main(args=None):
    return run_node(URDFIKNode, args, make_executor, fastdds_profile=True)


if __name__ == '__main__':
    raise SystemExit(main())
