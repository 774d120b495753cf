# SPDX-License-Identifier: Apache-2.0
"""A solve_ik caller of its own, as its own process: round trips while another client works.

``python bench/ik_probe.py SERVICE``

One client node (kinodyn.ros.qos.SERVICE_CLIENT_QOS) on its own SingleThreadedExecutor, spun in a
background thread; the main thread calls SERVICE (kinodyn_interfaces/srv/SolveIK) continuously,
one call in flight, cycling through services.ik_requests(). It prints ``ready`` after the first
answer; on the line ``stop`` on stdin it stops calling and prints one JSON line: the calls'
[start, end] times (time.monotonic, CLOCK_MONOTONIC, comparable across processes on this host)
and the number of calls that were not answered within the time-out. The runner then sees which
calls overlapped another client's call (bench/services.py, the 10^6-pose batch).
"""
import json
import sys
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

from common import die_with_parent
from kinodyn.ros.qos import SERVICE_CLIENT_QOS
from kinodyn_interfaces.srv import SolveIK
from services import ik_requests

TIMEOUT = 10.0


def main() -> int:
    die_with_parent()
    service = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node('bench_ik_probe')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    client = node.create_client(SolveIK, service, qos_profile=SERVICE_CLIENT_QOS)
    stop = threading.Event()

    def read_commands():
        for line in sys.stdin:
            if line.strip() == 'stop':
                break
        stop.set()
    threading.Thread(target=read_commands, daemon=True).start()
    requests = ik_requests()
    if not client.wait_for_service(timeout_sec=20.0):
        print('no service', flush=True)
        return 1
    while client.call(requests[0], timeout_sec=1.0) is None:
        if stop.is_set():
            return 1
    print('ready', flush=True)
    calls, missing, i = [], 0, 0
    clock = time.monotonic
    while not stop.is_set():
        t0 = clock()
        answer = client.call(requests[i % len(requests)], timeout_sec=TIMEOUT)
        t1 = clock()
        i += 1
        if answer is None:
            missing += 1
        calls.append((t0, t1))
    print(json.dumps({'calls': calls, 'missing': missing}), flush=True)
    executor.shutdown(timeout_sec=2.0)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
