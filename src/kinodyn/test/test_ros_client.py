# SPDX-License-Identifier: Apache-2.0
"""
kinodyn.tools.ros_client.call_service: a request left unanswered is sent again, a batch is not.

The server is a node of this process on its own executor thread, whose callback answers each
request only after a pause longer than the resend period, so that the client sends again before
the first answer comes; the server counts what it received.
"""
import threading
import time

from kinodyn.ros.qos import SERVICE_CLIENT_QOS
from kinodyn.tools.ros_client import call_service, NoAnswer
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger


@pytest.fixture
def slow_server():
    """Yield (client node, client, requests received), the server answering after 0.6 s."""
    rclpy.init()
    received = []

    def answer(request, response):
        received.append(time.monotonic())
        time.sleep(0.6)
        response.success, response.message = True, f'answer {len(received)}'
        return response

    server = rclpy.create_node('ros_client_slow_server')
    server.create_service(Trigger, 'slow', answer)
    executor = SingleThreadedExecutor()
    executor.add_node(server)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    node = rclpy.create_node('ros_client_caller')
    client = node.create_client(Trigger, 'slow', qos_profile=SERVICE_CLIENT_QOS)
    try:
        yield node, client, received
    finally:
        executor.shutdown(timeout_sec=5.0)
        spinner.join(5.0)
        node.destroy_node()
        server.destroy_node()
        rclpy.try_shutdown()


def test_an_unanswered_request_is_sent_again_and_the_first_answer_taken(slow_server):
    node, client, received = slow_server
    answer = call_service(node, client, Trigger.Request(), timeout=10.0, resend=0.25)
    assert answer.success and answer.message == 'answer 1'
    time.sleep(1.5)                     # the server takes the requests sent meanwhile too
    assert len(received) >= 2           # sent again while the first was being answered


def test_a_request_sent_once_is_received_once(slow_server):
    node, client, received = slow_server
    answer = call_service(node, client, Trigger.Request(), timeout=10.0, resend=None)
    assert answer.success and answer.message == 'answer 1'
    time.sleep(1.0)
    assert len(received) == 1
    with pytest.raises(NoAnswer, match='did not answer within 0.3 s'):
        call_service(node, client, Trigger.Request(), timeout=0.3, resend=None)
