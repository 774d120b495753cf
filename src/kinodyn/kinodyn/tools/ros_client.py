# SPDX-License-Identifier: Apache-2.0
"""
Calling the kinodyn nodes from a script: services and remote parameters, with timeouts.

Shared by the demo and the ``kinodyn`` command line. Every wait is bounded; a node that does
not answer raises NoAnswer with a message that says which service was waited for.
"""
from array import array
import time
from typing import Any, List, Optional, Sequence

from geometry_msgs.msg import Point, Pose, Pose2D, Quaternion
from kinodyn.core import rrp
from kinodyn.nodes import rrp_parameters
from kinodyn.ros.qos import SERVICE_CLIENT_QOS
from kinodyn_interfaces.srv import SolveIK, SolveIKBatch, SolvePoseIK
from rcl_interfaces.srv import GetParameters
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState


class NoAnswer(RuntimeError):
    """The service did not appear, or did not answer, within the timeout."""


class BadAnswer(RuntimeError):
    """A node answered, but with something that cannot be used."""


def wait_for_service(client, timeout: float = 5.0) -> None:
    """Return once a node offers the client's service; NoAnswer after ``timeout`` s."""
    if not client.wait_for_service(timeout_sec=timeout):
        raise NoAnswer(f'no node offers service {client.srv_name} '
                       f'(waited {timeout:g} s; is the node running, in this ROS_DOMAIN_ID?)')


# [s] A request unanswered this long is sent again (call_service): a node's first answer to a new
# client can be lost, as rmw_fastrtps drops a response whose reader it has not matched within
# 100 ms (a slow discovery on a loaded machine).
RESEND = 1.0


def call_service(node: Node, client, request, timeout: float = 5.0,
                 resend: Optional[float] = RESEND):
    """
    Call a service, spinning ``node`` until the answer comes; NoAnswer after ``timeout`` s.

    The request is sent again every ``resend`` s until one is answered; None sends it once
    (a batch, which costs the node each time and may take longer).
    """
    wait_for_service(client, timeout)
    deadline = time.monotonic() + timeout
    futures = []
    try:
        while True:
            futures.append(client.call_async(request))
            until = deadline if resend is None else min(deadline, time.monotonic() + resend)
            while True:
                answered = next((future for future in futures if future.done()), None)
                if answered is not None:
                    return answered.result()
                left = until - time.monotonic()
                if left <= 0.0:
                    break
                rclpy.spin_once(node, timeout_sec=min(0.05, left))
            if time.monotonic() >= deadline:
                raise NoAnswer(f'service {client.srv_name} did not answer within {timeout:g} s')
    finally:
        for future in futures:
            if not future.done():
                client.remove_pending_request(future)


def get_parameters(node: Node, node_name: str, names: Sequence[str],
                   timeout: float = 5.0) -> List[Any]:
    """Values of another node's parameters (as ``ros2 param get`` reads them)."""
    client = node.create_client(GetParameters, f'{node_name}/get_parameters',
                                qos_profile=SERVICE_CLIENT_QOS)
    try:
        response = call_service(node, client, GetParameters.Request(names=list(names)), timeout)
    finally:
        node.destroy_client(client)
    if len(response.values) != len(names):
        raise NoAnswer(f'{node_name} does not have the parameters {list(names)}')
    return [rclpy.parameter.parameter_value_to_python(v) for v in response.values]


def fetch_ik_arm(node: Node, ik_node: str, timeout: float = 5.0) -> rrp.RRPArm:
    """Return the RRPArm the running IK node ``ik_node`` uses, from its parameters."""
    names = [spec.name for spec in rrp_parameters.PARAMETERS]
    values = get_parameters(node, ik_node, names, timeout)
    try:
        return rrp_parameters.build_arm(dict(zip(names, values)))
    except (TypeError, ValueError) as exc:
        raise BadAnswer(f'{ik_node} answered with parameters that describe no arm: '
                        f'{exc}') from exc


def seed_state(names: Sequence[str], values: Optional[Sequence[float]]) -> JointState:
    """Return a seed JointState (names, positions); an empty one (no seed) for None."""
    if values is None:
        return JointState()
    return JointState(name=list(names), position=[float(v) for v in values])


def solve_ik(node: Node, pose: Sequence[float], timeout: float = 5.0, client=None,
             seed: Optional[JointState] = None):
    """Call SolveIK on ``solve_ik`` for pose (x [m], y [m], phi [rad]); the response."""
    client = client or node.create_client(SolveIK, 'solve_ik', qos_profile=SERVICE_CLIENT_QOS)
    x, y, phi = pose
    request = SolveIK.Request(pose=Pose2D(x=float(x), y=float(y), theta=float(phi)))
    if seed is not None:
        request.seed = seed
    return call_service(node, client, request, timeout)


def solve_pose_ik(node: Node, pose: Sequence[float], timeout: float = 5.0,
                  seed: Optional[Sequence[float]] = None):
    """
    Call SolvePoseIK on ``solve_ik`` for pose (x, y, z [m], qx, qy, qz, qw); the response.

    ``seed``: None, or the chain's joint values in the node's joint order, which a first call
    without a seed reads from the answer's joint_names.
    """
    client = node.create_client(SolvePoseIK, 'solve_ik', qos_profile=SERVICE_CLIENT_QOS)
    x, y, z, qx, qy, qz, qw = (float(v) for v in pose)
    request = SolvePoseIK.Request(pose=Pose(position=Point(x=x, y=y, z=z),
                                            orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)))
    try:
        if seed is not None:
            names = list(call_service(node, client, request, timeout).joint_names)
            if len(names) != len(seed):
                raise BadAnswer(f"--seed gives {len(seed)} value(s), the node's chain has "
                                f'{len(names)} joints {names}')
            request.seed = seed_state(names, seed)
        return call_service(node, client, request, timeout)
    finally:
        node.destroy_client(client)


def solve_ik_batch(node: Node, poses: Sequence[Sequence[float]], timeout: float = 5.0,
                   seed: Optional[JointState] = None, follow_path: bool = False):
    """Call SolveIKBatch on ``solve_ik_batch`` for (x, y, phi) poses; the response."""
    client = node.create_client(SolveIKBatch, 'solve_ik_batch', qos_profile=SERVICE_CLIENT_QOS)
    request = SolveIKBatch.Request(follow_path=follow_path)
    request.x = array('d', [float(p[0]) for p in poses])
    request.y = array('d', [float(p[1]) for p in poses])
    request.theta = array('d', [float(p[2]) for p in poses])
    if seed is not None:
        request.seed = seed
    try:
        return call_service(node, client, request, timeout, resend=None)
    finally:
        node.destroy_client(client)
