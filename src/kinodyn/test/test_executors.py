# SPDX-License-Identifier: Apache-2.0
"""
One callback group on a worker, the rest inline: both executors that do it.

kinodyn.ros.executors.BackgroundGroupExecutor and the lean loop with a background group
(kinodyn.ros.rclpy_compat.LeanExecutor), each test on both.

Checked through real service calls in one process: where each callback runs, that the rest is
served while a background callback is still running, and that exceptions surface as with
rclpy's executors. rrp_ik on its executor: test_rrp_batch_node.py.
"""
import threading

from kinodyn.ros.executors import BackgroundGroupExecutor
from kinodyn.ros.qos import SERVICE_CLIENT_QOS
from kinodyn.ros.rclpy_compat import LeanExecutor
import pytest
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from std_srvs.srv import Trigger

TIMEOUT = 20.0      # [s] for any one wait: a hung executor fails the test, never the run


@pytest.fixture(params=('worker', 'lean'))
def background(request, ros_context):
    """(executor, server node, its background group), everything destroyed afterwards."""
    node = Node('background_test_server', context=ros_context)
    group = MutuallyExclusiveCallbackGroup()
    executor = (BackgroundGroupExecutor(group, context=ros_context) if request.param == 'worker'
                else LeanExecutor(context=ros_context, background=group))
    executor.add_node(node)
    yield executor, node, group
    for each in executor.get_nodes():
        executor.remove_node(each)
        each.destroy_node()
    executor.shutdown()


def spin_until_done(executor, future):
    executor.spin_until_future_complete(future, timeout_sec=TIMEOUT)
    assert future.done(), 'no answer in time'
    return future.result()


def test_the_background_group_runs_on_the_worker_and_the_rest_meanwhile(background):
    executor, node, group = background
    release, threads = threading.Event(), {}

    def slow(request, response):
        threads['slow'] = threading.current_thread()
        response.success = release.wait(TIMEOUT)    # runs until the quick call was answered
        return response

    def quick(request, response):
        threads['quick'] = threading.current_thread()
        response.success = True
        return response

    node.create_service(Trigger, 'slow', slow, callback_group=group)
    node.create_service(Trigger, 'quick', quick)
    slow_client = node.create_client(Trigger, 'slow', qos_profile=SERVICE_CLIENT_QOS)
    quick_client = node.create_client(Trigger, 'quick', qos_profile=SERVICE_CLIENT_QOS)
    assert slow_client.wait_for_service(TIMEOUT) and quick_client.wait_for_service(TIMEOUT)
    slow_answer = slow_client.call_async(Trigger.Request())
    # the quick call is answered while the slow one still waits for it
    assert spin_until_done(executor, quick_client.call_async(Trigger.Request())).success
    assert not slow_answer.done()
    release.set()
    assert spin_until_done(executor, slow_answer).success
    assert threads['quick'] is threading.current_thread()
    assert threads['slow'] is not threading.current_thread()


def test_an_exception_in_a_callback_surfaces_from_spin_once(background):
    executor, node, group = background
    fired = threading.Event()

    def fail():
        fired.set()
        raise ValueError('from the callback')

    node.create_timer(0.01, fail)
    with pytest.raises(ValueError, match='from the callback'):
        for _ in range(100):
            executor.spin_once(timeout_sec=0.2)
    assert fired.is_set()


def test_an_exception_in_a_background_callback_surfaces_from_spin_once(background):
    executor, node, group = background

    def fail(request, response):
        raise ValueError('from the worker')

    node.create_service(Trigger, 'failing', fail, callback_group=group)
    client = node.create_client(Trigger, 'failing', qos_profile=SERVICE_CLIENT_QOS)
    assert client.wait_for_service(TIMEOUT)
    client.call_async(Trigger.Request())
    with pytest.raises(ValueError, match='from the worker'):
        for _ in range(100):
            executor.spin_once(timeout_sec=0.2)
