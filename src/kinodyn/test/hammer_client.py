# SPDX-License-Identifier: Apache-2.0
"""
A client process for test_concurrency.py: mixed calls as fast as answers come, all checked.

Usage: python hammer_client.py CALLS SEED [SECONDS]. Calls solve_ik, compute_fk and
compute_dynamics in turn, one call in flight, each with a bounded wait, until CALLS calls or
SECONDS have passed, and checks every answer against the math cores (the nodes run config/'s
defaults). Prints one JSON line: calls, answered, wrong.
"""
import json
import math
import sys
import time

from geometry_msgs.msg import Pose2D
from kinodyn.core import ppr, rrp
from kinodyn.ros.qos import SERVICE_CLIENT_QOS
from kinodyn_interfaces.srv import ComputeDynamics, ComputeFK, SolveIK
import numpy as np
import rclpy
from sensor_msgs.msg import JointState

ARM = rrp.RRPArm(1.0)
PARAMS = ppr.PPRParams(2.0, 1.5, 0.5, 0.4)
TIMEOUT = 10.0


def right_ik(pose, answer) -> bool:
    expected = rrp.solve_ik(ARM, *pose)
    return (answer.status == expected.status
            and [tuple(s.position) for s in answer.solutions] == list(expected.solutions))


def right_fk(joints, answer) -> bool:
    expected = rrp.forward_kinematics(ARM, *joints)
    return answer.success and all(math.isclose(a, b, abs_tol=1e-12) for a, b in zip(
        (answer.pose.x, answer.pose.y, answer.pose.theta), expected))


def right_dynamics(state, answer) -> bool:
    expected = ppr.dynamics_terms(PARAMS, *state)
    return answer.success and list(answer.terms.effort) == list(expected.effort)


def main(calls: int, seed: int, seconds: float = float('inf')) -> int:
    rng = np.random.default_rng(seed)
    end = time.monotonic() + seconds
    rclpy.init()
    node = rclpy.create_node(f'hammer_{seed}')
    services = (('ik', SolveIK, 'solve_ik'), ('fk', ComputeFK, 'compute_fk'),
                ('dyn', ComputeDynamics, 'compute_dynamics'))
    clients = {kind: node.create_client(srv, name, qos_profile=SERVICE_CLIENT_QOS)
               for kind, srv, name in services}
    if not all(client.wait_for_service(timeout_sec=TIMEOUT) for client in clients.values()):
        print(json.dumps({'calls': 0, 'answered': 0, 'wrong': 0, 'error': 'no service'}))
        return 1
    answered = wrong = made = 0
    for k in range(calls):
        if time.monotonic() > end:
            break
        made += 1
        kind = ('ik', 'fk', 'dyn')[k % 3]
        if kind == 'ik':
            pose = tuple(rng.uniform(-2.5, 2.5, 3))
            request = SolveIK.Request(pose=Pose2D(x=pose[0], y=pose[1], theta=pose[2]))
            check = (lambda answer, pose=pose: right_ik(pose, answer))
        elif kind == 'fk':
            joints = tuple(rng.uniform(-3.0, 3.0, 3))
            request = ComputeFK.Request(joint_state=JointState(
                name=['theta1', 'theta2', 'd3'], position=list(joints)))
            check = (lambda answer, joints=joints: right_fk(joints, answer))
        else:
            state = tuple(tuple(rng.uniform(-2.0, 2.0, 3)) for _ in range(3))
            request = ComputeDynamics.Request(position=list(state[0]), velocity=list(state[1]),
                                              acceleration=list(state[2]))
            check = (lambda answer, state=state: right_dynamics(state, answer))
        future = clients[kind].call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=TIMEOUT)
        if future.done():
            answered += 1
            wrong += not check(future.result())
        else:
            clients[kind].remove_pending_request(future)
    print(json.dumps({'calls': made, 'answered': answered, 'wrong': wrong}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main(int(sys.argv[1]), int(sys.argv[2]), *map(float, sys.argv[3:4])))
