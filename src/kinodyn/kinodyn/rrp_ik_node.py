# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 node ``rrp_ik``: inverse and forward kinematics of the planar RRP arm as services.

Services (relative names):
  solve_ik    kinodyn_interfaces/srv/SolveIK    every joint-limit-valid branch for a pose
  compute_fk  kinodyn_interfaces/srv/ComputeFK  the pose of a joint state

The mathematics lives in :mod:`kinodyn.rrp`; this node only converts messages.
"""
from collections import Counter
import math

from geometry_msgs.msg import Pose2D
from kinodyn import rrp
from kinodyn.diagnostics import DiagnosticsUpdater, OK, PeriodCounts, WARN
from kinodyn.joint_states import JointStateError, select_joints
from kinodyn.node_main import run_node
from kinodyn.parameters import ValidatedParameters
from kinodyn.rrp_parameters import build_arm, DESCRIPTION, NODE_NAME, PARAMETERS
from kinodyn_interfaces.srv import ComputeFK, SolveIK
from rclpy.node import Node
from sensor_msgs.msg import JointState

SOLVED = rrp.IKStatus.SOLVED
# The counts of /diagnostics, by status: 'solved', 'unreachable', 'out of limits', ...
STATUS_KEYS = {status: status.name.lower().replace('_', ' ') for status in rrp.IKStatus}


class RRPIKNode(Node):
    """Answers SolveIK and ComputeFK for the arm its parameters describe."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._config = ValidatedParameters(self, PARAMETERS, build_arm, DESCRIPTION)
        self._solutions, self._solutions_for = [], None
        self.counts = Counter()
        self._period_counts = PeriodCounts()
        self._diagnostics = DiagnosticsUpdater(
            self, 'inverse kinematics', self._report,
            self.get_parameter('diagnostics_period').value)
        self.create_service(SolveIK, 'solve_ik', self._solve_ik)
        self.create_service(ComputeFK, 'compute_fk', self._compute_fk)
        arm = self._config.model
        self.get_logger().info(
            f'ready: a1={arm.a1} m, limits {arm.joint_names[0]} {list(arm.theta1_limits)} rad, '
            f'{arm.joint_names[1]} {list(arm.theta2_limits)} rad, '
            f'{arm.joint_names[2]} {list(arm.d3_limits)} m')

    def _solution_messages(self, arm: rrp.RRPArm):
        """
        Two JointStates named for ``arm``, made once and refilled for every answer.

        Reuse (measured in BENCHMARKS.md) is safe: both services are in the node's default,
        mutually exclusive callback group (even under a multi-threaded executor no two of its
        callbacks run at once), and a response is serialised before the next callback starts.
        """
        if self._solutions_for != arm.joint_names:
            self._solutions = [JointState(name=list(arm.joint_names)) for _ in range(2)]
            self._solutions_for = arm.joint_names
        return self._solutions

    def _solve_ik(self, request: SolveIK.Request, response: SolveIK.Response):
        arm = self._config.model
        pose = request.pose
        result = rrp.solve_ik(arm, pose.x, pose.y, pose.theta)
        self.counts['requests'] += 1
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

    def _report(self, period: float):
        """Return the /diagnostics status: counts since start, the request rate, the level."""
        grown = self._period_counts.since_last(self.counts)
        values = {'requests': self.counts['requests'],
                  **{key: self.counts[key] for key in STATUS_KEYS.values()},
                  'fk requests': self.counts['fk requests'],
                  'fk refused': self.counts['fk refused'],
                  'request rate [Hz]': grown.get('requests', 0) / period}
        if grown.get('invalid input', 0) or grown.get('fk refused', 0):
            return WARN, 'invalid input in the last period', values
        return OK, 'ok', values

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


def main(args=None):
    return run_node(RRPIKNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
