"""Calling the kinodyn nodes from a script: services and remote parameters, with timeouts.

Shared by the demo and the ``kinodyn`` command line. Every wait is bounded; a node that does
not answer raises NoAnswer with a message that says which service was waited for.
"""
from typing import Any, List, Sequence

import rclpy
from rcl_interfaces.srv import GetParameters
from rclpy.node import Node


class NoAnswer(RuntimeError):
    """The service did not appear, or did not answer, within the timeout."""


def wait_for_service(client, timeout: float = 5.0) -> None:
    """Return once a node offers the client's service; NoAnswer after ``timeout`` s."""
    if not client.wait_for_service(timeout_sec=timeout):
        raise NoAnswer(f'no node offers service {client.srv_name} '
                       f'(waited {timeout:g} s; is the node running, in this ROS_DOMAIN_ID?)')


def call_service(node: Node, client, request, timeout: float = 5.0):
    """Call a service, spinning ``node`` until the answer comes; NoAnswer after ``timeout`` s."""
    wait_for_service(client, timeout)
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        client.remove_pending_request(future)
        raise NoAnswer(f'service {client.srv_name} did not answer within {timeout:g} s')
    return future.result()


def get_parameters(node: Node, node_name: str, names: Sequence[str],
                   timeout: float = 5.0) -> List[Any]:
    """Values of another node's parameters (as ``ros2 param get`` reads them)."""
    client = node.create_client(GetParameters, f'{node_name}/get_parameters')
    try:
        response = call_service(node, client, GetParameters.Request(names=list(names)), timeout)
    finally:
        node.destroy_client(client)
    if len(response.values) != len(names):
        raise NoAnswer(f'{node_name} does not have the parameters {list(names)}')
    return [rclpy.parameter.parameter_value_to_python(v) for v in response.values]
