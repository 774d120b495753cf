# SPDX-License-Identifier: Apache-2.0
"""kinodyn.ros.rclpy_compat: what it relies on in rclpy, and its fallbacks when that is missing."""
import time

from helpers import spin_until
from kinodyn.ros.qos import TOPIC_QOS
from kinodyn.ros.rclpy_compat import is_interrupted_conversion, publisher_calls, QueuedTaker
import pytest
from rclpy.node import Node
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState


def test_taker_takes_every_queued_message_in_order(executor, ros_context):
    node = Node('compat_taker', context=ros_context)
    executor.add_node(node)
    received, callbacks, infos = [], [], []

    def on_message(msg):
        callbacks.append(msg)
        received.append(msg.position[0])
        while (taken := taker.take()) is not None:
            message, info = taken
            received.append(message.position[0])
            infos.append(info)

    subscription = node.create_subscription(JointState, 'compat_states', on_message, TOPIC_QOS)
    taker = QueuedTaker(subscription)
    assert taker.supported                     # rclpy 7.1.6, as pinned
    publisher = node.create_publisher(JointState, 'compat_states', TOPIC_QOS)
    assert spin_until(executor, lambda: publisher.get_subscription_count() == 1)
    for i in range(5):
        publisher.publish(JointState(name=['j'], position=[float(i)]))
    time.sleep(0.5)                            # all five are queued before the first callback
    assert spin_until(executor, lambda: len(received) == 5, timeout=10.0)
    assert received == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert len(callbacks) == 1                 # the other four were taken in that callback
    assert taker.take() is None                # nothing left
    # with the info a two-argument callback gets: the publisher's numbering, one per message
    numbers = [info['publication_sequence_number'] for info in infos]
    assert numbers == list(range(numbers[0], numbers[0] + 4))


class _Handle:
    """A subscription handle as a future rclpy might have it."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


class _ChangedHandle(_Handle):
    def take_message(self, *args):
        raise TypeError('take_message() takes 1 positional argument')


class _Subscription:
    msg_type = JointState
    raw = False

    def __init__(self, handle):
        self.handle = handle


def test_taker_falls_back_when_take_message_is_missing():
    taker = QueuedTaker(_Subscription(_Handle()))
    assert not taker.supported
    assert taker.take() is None


def test_taker_switches_off_when_take_message_changed():
    taker = QueuedTaker(_Subscription(_ChangedHandle()))
    assert taker.supported
    assert taker.take() is None
    assert not taker.supported


def test_publisher_calls_publish_and_count_as_the_public_methods(executor, ros_context):
    node = Node('compat_publisher', context=ros_context)
    executor.add_node(node)
    publisher = node.create_publisher(JointState, 'compat_calls', TOPIC_QOS)
    calls = publisher_calls(publisher)
    assert calls.publish == publisher.handle.publish_raw    # the handle's own (rclpy 7.1.6)
    assert calls.subscription_count() == publisher.get_subscription_count() == 0
    received = []
    subscription = node.create_subscription(JointState, 'compat_calls', received.append,
                                            TOPIC_QOS)
    assert spin_until(executor, lambda: publisher.get_subscription_count() == 1)
    assert calls.subscription_count() == 1
    sent = JointState(name=['a', 'b'], position=[1.5, -2.0])
    sent.header.frame_id = 'base'
    calls.publish(serialize_message(sent))
    assert spin_until(executor, lambda: received, timeout=10.0)
    assert received == [sent]
    node.destroy_subscription(subscription)
    assert spin_until(executor, lambda: calls.subscription_count() == 0)
    assert publisher.get_subscription_count() == 0
    # after the publisher is gone: an error, as the public methods raise one, no crash
    node.destroy_publisher(publisher)
    for call in (calls.subscription_count, lambda: calls.publish(serialize_message(sent))):
        with pytest.raises(Exception, match='publisher pointer is invalid'):
            call()


class _Publisher:
    """A publisher whose handle lacks the raw calls (another rclpy)."""

    handle = _Handle()

    def publish(self, msg):
        pass

    def get_subscription_count(self):
        return 3


def test_publisher_calls_fall_back_to_the_public_methods():
    publisher = _Publisher()
    calls = publisher_calls(publisher)
    assert calls.publish == publisher.publish
    assert calls.subscription_count() == 3


def test_interrupted_conversion_is_recognised(ros_context):
    conversion = RuntimeError('Unable to convert call argument to Python object')
    assert is_interrupted_conversion(conversion, ros_context)
    assert not is_interrupted_conversion(RuntimeError('a real fault'), ros_context)
    ros_context.try_shutdown()
    assert is_interrupted_conversion(RuntimeError('a real fault'), ros_context)


def _error_caused_by_interrupt():
    """Return the SystemError CPython raises when a C function returns with an interrupt set."""
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as interrupt:
            raise SystemError('<built-in method service_take_request of PyCapsule object> '
                              'returned a result with an exception set') from interrupt
    except SystemError as exc:
        return exc


def test_an_interrupt_inside_rclpys_cpp_code_is_recognised(ros_context):
    assert is_interrupted_conversion(_error_caused_by_interrupt(), ros_context)
    assert not is_interrupted_conversion(SystemError('a real fault'), ros_context)
