# SPDX-License-Identifier: Apache-2.0
"""One node of the benchmarks, as its own process.

``python bench/serve.py KIND EXECUTOR [--ros-args ...]``

KIND:
  trigger       baseline: a std_srvs/Trigger server (service ``trigger``) that does nothing
  trigger2      the same with a second, idle Trigger service (``idle``), as the IK node has
                compute_fk beside solve_ik: the executor's cost of one more service
  echo          baseline: subscribes ``joint_states`` (sensor_msgs/JointState) and publishes
                each message back unchanged on ``joint_efforts``, with the QoS of the PPR
                dynamics node (reliable, keep last 10)
  relay         the floor of any Python node: a raw subscription of ``joint_states`` whose bytes
                are published unchanged on ``joint_efforts`` (``Publisher.publish(bytes)``), no
                conversion and no work; run on ``lean`` it is the lean loop's own cost
  echo3         the echo node plus an idle second publisher and an idle service, the
                entities the dynamics node has besides its subscription and effort publisher
  rrp_ik        kinodyn's RRPIKNode (for the executor options; the headline figures use the
                installed ``rrp_ik_node`` executable)
  replay_ik     baseline: RRPIKNode with solve_ik answering from a table of its own answers
                to the benchmark's requests, made at start-up: the interface's cost (the
                messages, the node's entities) without the solving and the message filling
  ppr_dynamics  kinodyn's PPRDynamicsNode (idem, installed ``ppr_dynamics_node``)
  replay_pose_ik  baseline: URDFIKNode (urdf_ik) with solve_ik answering from a table of its own
                answers to bench/pose_ik.py's requests, made at start-up (parameters as the
                installed urdf_ik_node's: robot_description, tip_link)
  trajectory_echo  baseline: a kinodyn_interfaces/srv/ComputeTrajectoryEfforts server
                (``compute_trajectory_efforts``) that answers the request's trajectory
                unchanged, success true: what the messages of 1,000 points cost without the work
EXECUTOR:
  single        exactly kinodyn.ros.node_main.run_node: rclpy.spin() on the default
                SingleThreadedExecutor, as every installed kinodyn node spins
  multi         rclpy.executors.MultiThreadedExecutor() (default thread count)
  events        rclpy.experimental.EventsExecutor()
  node          the executor the installed node's main spins on (rrp_ik and replay_ik:
                kinodyn.nodes.rrp_ik_node.make_executor, the lean loop with solve_ik_batch on a
                worker thread; replay_pose_ik: urdf_ik_node.make_executor; ppr_dynamics: the
                lean loop; the baselines: rclpy.spin)
  lean          kinodyn's lean wait loop (kinodyn.ros.rclpy_compat.lean_executor) for any KIND

rrp_ik, replay_ik and replay_pose_ik get the IK nodes' Fast DDS profile, as the installed IK
nodes do (kinodyn.ros.middleware), on every executor: their comparisons are of executors and work.

The runner starts this script in its own session and stops it with SIGINT, then SIGKILL to the
group (see common.ScriptProcess); the experimental events executor is known to hang.
"""
from functools import partial
import sys

from rclpy.node import Node

from kinodyn.ros.node_main import run_node

from common import die_with_parent


def make_trigger() -> Node:
    from std_srvs.srv import Trigger

    node = Node('bench_trigger')
    node.create_service(Trigger, 'trigger', lambda request, response: response)
    return node


def make_trigger2() -> Node:
    """The Trigger server plus a second, idle service (the IK node also offers compute_fk)."""
    from std_srvs.srv import Trigger

    node = make_trigger()
    node.create_service(Trigger, 'idle', lambda request, response: response)
    return node


def make_echo() -> Node:
    from sensor_msgs.msg import JointState

    from kinodyn.ros.qos import TOPIC_QOS

    node = Node('bench_echo')
    publisher = node.create_publisher(JointState, 'joint_efforts', TOPIC_QOS)
    node.create_subscription(JointState, 'joint_states', publisher.publish, TOPIC_QOS)
    return node


def make_relay() -> Node:
    from sensor_msgs.msg import JointState

    from kinodyn.ros.qos import JOINT_STATES_QOS, TOPIC_QOS

    node = Node('bench_relay')        # (the dynamics nodes' QoS, in and out)
    publisher = node.create_publisher(JointState, 'joint_efforts', TOPIC_QOS)
    node.create_subscription(JointState, 'joint_states', publisher.publish, JOINT_STATES_QOS,
                             raw=True)
    return node


def make_echo3() -> Node:
    """The echo node plus the other entities of the dynamics node: a second publisher
    (dynamics_terms, nobody subscribed, nothing published) and a second service: what the
    executor costs for the dynamics node's interface, with no work in the callback."""
    from kinodyn_interfaces.msg import DynamicsTerms
    from std_srvs.srv import Trigger

    from kinodyn.ros.qos import TOPIC_QOS

    node = make_echo()
    node.create_publisher(DynamicsTerms, 'dynamics_terms', TOPIC_QOS)
    node.create_service(Trigger, 'idle', lambda request, response: response)
    return node


def make_rrp_ik() -> Node:
    from kinodyn.nodes.rrp_ik_node import RRPIKNode
    return RRPIKNode()


def make_replay_ik() -> Node:
    from kinodyn_interfaces.srv import SolveIK
    from sensor_msgs.msg import JointState

    from kinodyn.nodes.rrp_ik_node import RRPIKNode
    from services import ik_requests

    class ReplayIKNode(RRPIKNode):
        def __init__(self):
            super().__init__()
            self._answers = {}
            for request in ik_requests():
                response = RRPIKNode._solve_ik(self, request, SolveIK.Response())
                # own copies: the node refills the same two JointStates for every answer
                response.solutions = [JointState(name=list(m.name), position=m.position)
                                      for m in response.solutions]
                pose = request.pose
                self._answers[pose.x, pose.y, pose.theta] = response

        def _solve_ik(self, request, response):
            pose = request.pose
            # A pose not in the table is a benchmark bug: fail loudly (the server process then
            # dies and the section reports it) rather than answer an empty, cheaper response.
            return self._answers[pose.x, pose.y, pose.theta]

    return ReplayIKNode()


def make_replay_pose_ik() -> Node:
    from kinodyn_interfaces.srv import SolvePoseIK
    from sensor_msgs.msg import JointState

    from kinodyn.nodes.urdf_ik_node import URDFIKNode
    from pose_ik import pose_ik_requests

    class ReplayPoseIKNode(URDFIKNode):
        def __init__(self):
            super().__init__()
            self._answers = {}
            for request in pose_ik_requests():
                response = URDFIKNode._solve_ik(self, request, SolvePoseIK.Response())
                # own copies: the node refills the same JointStates for every answer
                response.solutions = [JointState(name=list(m.name), position=m.position)
                                      for m in response.solutions]
                self._answers[_pose_key(request.pose)] = response

        def _solve_ik(self, request, response):
            # A pose not in the table is a benchmark bug: fail loudly.
            return self._answers[_pose_key(request.pose)]

    return ReplayPoseIKNode()


def _pose_key(pose):
    p, o = pose.position, pose.orientation
    return p.x, p.y, p.z, o.x, o.y, o.z, o.w


def make_ppr_dynamics() -> Node:
    from kinodyn.nodes.ppr_dynamics_node import PPRDynamicsNode
    return PPRDynamicsNode()


def make_trajectory_echo() -> Node:
    from kinodyn_interfaces.srv import ComputeTrajectoryEfforts

    def answer(request, response):
        response.trajectory = request.trajectory
        response.success = True
        response.message = 'echo'
        return response

    node = Node('bench_trajectory_echo')
    node.create_service(ComputeTrajectoryEfforts, 'compute_trajectory_efforts', answer)
    return node


KINDS = {'trigger': make_trigger, 'trigger2': make_trigger2, 'echo': make_echo,
         'relay': make_relay,
         'echo3': make_echo3, 'rrp_ik': make_rrp_ik, 'replay_ik': make_replay_ik,
         'ppr_dynamics': make_ppr_dynamics, 'trajectory_echo': make_trajectory_echo,
         'replay_pose_ik': make_replay_pose_ik}


# The servers that stand for an IK node get its Fast DDS profile too (kinodyn.ros.middleware).
IK_KINDS = ('rrp_ik', 'replay_ik', 'replay_pose_ik')


def main() -> int:
    die_with_parent()
    kind, executor = sys.argv[1], sys.argv[2]
    make_node = KINDS[kind]
    run = partial(run_node, fastdds_profile=kind in IK_KINDS)
    print(f'serve: {kind} on {executor}', flush=True)
    if executor == 'single':
        return run(make_node)
    if executor == 'multi':
        from rclpy.executors import MultiThreadedExecutor
        return run(make_node, make_executor=lambda node: MultiThreadedExecutor())
    if executor == 'node':
        if kind in ('rrp_ik', 'replay_ik'):
            from kinodyn.nodes.rrp_ik_node import make_executor
            return run(make_node, make_executor=make_executor)
        if kind == 'replay_pose_ik':
            from kinodyn.nodes.urdf_ik_node import make_executor
            return run(make_node, make_executor=make_executor)
        if kind == 'ppr_dynamics':
            from kinodyn.ros.rclpy_compat import lean_executor
            return run(make_node, make_executor=lean_executor)
        return run(make_node)
    if executor == 'lean':
        from kinodyn.ros.rclpy_compat import lean_executor
        return run(make_node, make_executor=lean_executor)
    if executor == 'events':
        from rclpy.experimental import EventsExecutor
        return run(make_node, make_executor=lambda node: EventsExecutor())
    raise SystemExit(f'unknown executor {executor!r}')


if __name__ == '__main__':
    raise SystemExit(main())
