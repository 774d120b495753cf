"""Helpers for tests that talk to nodes through real ROS 2 services and topics."""
import time

import rclpy


def call(executor, client, request, timeout: float = 10.0):
    """Call a service through ``executor`` and return the response (fails after ``timeout`` s)."""
    assert client.wait_for_service(timeout_sec=timeout), f'{client.srv_name} not available'
    future = client.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    assert future.done(), f'no response from {client.srv_name} within {timeout} s'
    return future.result()


def spin_until(executor, predicate, timeout: float = 10.0) -> bool:
    """Spin ``executor`` until ``predicate()`` holds or ``timeout`` s pass; the last value."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.01)
    return True


def set_parameters(executor, node_name: str, client_node, parameters, timeout: float = 10.0):
    """Set parameters through the node's parameter service, as ``ros2 param set`` does."""
    from rcl_interfaces.srv import SetParameters
    client = client_node.create_client(SetParameters, f'/{node_name}/set_parameters')
    try:
        request = SetParameters.Request(
            parameters=[rclpy.parameter.Parameter(n, value=v).to_parameter_msg()
                        for n, v in parameters.items()])
        return call(executor, client, request, timeout).results
    finally:
        client_node.destroy_client(client)
