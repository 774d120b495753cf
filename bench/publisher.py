# SPDX-License-Identifier: Apache-2.0
"""JointState publisher of the topic benchmarks, as its own process, driven over stdin.

``python bench/publisher.py`` reads commands, one a line, and answers each on stdout:

  TOPIC RATE COUNT TAG [ARM]
                         publish COUNT sensor_msgs/JointState on TOPIC at RATE Hz (0: as fast
                         as possible), header.frame_id = TAG, header.stamp = the wall-clock time
                         (CLOCK_REALTIME) just before each publish; answers
                         ``sent COUNT SECONDS LATE`` (SECONDS from the first to the last
                         publish; LATE [s] how far the publisher fell behind its schedule at
                         most, after which it sent the states due back to back),
                         or ``nosub TOPIC`` when no subscriber matched within 10 s. ARM: the
                         joints, ``ppr`` (default) or ``arm6`` (the 6-joint test fixture).
  quit                   exit.

The messages are a smooth trajectory of the arm's joints with velocities,
serialised once per command; each publish patches the stamp into the CDR bytes and publishes
them raw (``Publisher.publish(bytes)``), so that the publisher costs a few microseconds per
message and the node under test, not the Python message conversion of the publisher, sets the
maximum rate. Reliable, keep last 10: the QoS of the PPR dynamics node.
"""
import math
import struct
import sys
import time

import rclpy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from kinodyn.ros.qos import TOPIC_QOS

from common import die_with_parent

RING = 64          # distinct messages per command (a period of the trajectory)
ARMS = {'ppr': ['d1', 'd2', 'theta3'],
        'arm6': ['turret', 'shoulder', 'boom', 'elbow', 'wrist', 'slide']}


def ring(tag: str, rate: float, arm: str = 'ppr'):
    """RING serialised states of q_j(t) = a_j sin(w_j t) with their velocities.

    PPR: (0.1 sin t, 0.2 cos t, 0.5 sin 2t); arm6: 0.1 j sin((1 + j) t + j) for joint j.
    """
    dt = 1.0 / rate if rate > 0 else 1e-4
    names = ARMS[arm]
    out = []
    for k in range(RING):
        t = k * dt
        if arm == 'ppr':
            position = [0.1 * math.sin(t), 0.2 * math.cos(t), 0.5 * math.sin(2 * t)]
            velocity = [0.1 * math.cos(t), -0.2 * math.sin(t), math.cos(2 * t)]
        else:
            position = [0.1 * j * math.sin((1 + j) * t + j) for j in range(1, 7)]
            velocity = [0.1 * j * (1 + j) * math.cos((1 + j) * t + j) for j in range(1, 7)]
        msg = JointState(name=names, position=position, velocity=velocity)
        msg.header.frame_id = tag
        out.append(bytearray(serialize_message(msg)))
    return out


def publish(node, publishers, topic: str, rate: float, count: int, tag: str,
            arm: str = 'ppr') -> str:
    pub = publishers.get(topic)
    if pub is None:
        pub = publishers[topic] = node.create_publisher(JointState, topic, TOPIC_QOS)
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() < 1:
        if time.monotonic() > deadline:
            return f'nosub {topic}'
        time.sleep(0.01)
    buffers = ring(tag, rate, arm)
    pack_into, time_ns, sleep, perf = struct.pack_into, time.time_ns, time.sleep, time.perf_counter
    raw = pub.publish
    period = 1.0 / rate if rate > 0 else 0.0
    start = perf()
    late = 0.0
    for i in range(count):
        if period:
            ahead = start + i * period - perf()
            if ahead > 0.0:
                sleep(ahead)
            elif -ahead > late:
                late = -ahead
        buf = buffers[i % RING]
        now = time_ns()
        pack_into('<iI', buf, 4, now // 1_000_000_000, now % 1_000_000_000)
        raw(bytes(buf))
    return f'sent {count} {perf() - start:.6f} {late:.6f}'


def main() -> int:
    die_with_parent()
    rclpy.init()
    node = rclpy.create_node('bench_publisher')
    publishers = {}
    print('ready', flush=True)
    try:
        for line in sys.stdin:
            words = line.split()
            if not words:
                continue
            if words[0] == 'quit':
                break
            topic, rate, count, tag = words[0], float(words[1]), int(words[2]), words[3]
            arm = words[4] if len(words) > 4 else 'ppr'
            print(publish(node, publishers, topic, rate, count, tag, arm), flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
