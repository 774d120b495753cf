# SPDX-License-Identifier: Apache-2.0
"""Section 7: urdf_ik, every IK branch of a URDF chain (the UR5 test fixture, tip tool0).

A. The core in this process (kinodyn.core.chain_ik.ChainIK): 10^4 poses of random configurations
   within the limits, one ``solve`` call each (EAIK, the FK check of every branch on
   Pinocchio's model, limits, order), µs per pose; the bar is <= 30 µs. Beside it EAIK's own call alone for the
   same poses, and ``solve_batch`` of all of them (EAIK's batched call on two threads). And
   one ``solve``'s CPU after a 2 ms pause, as between a node's requests, against the same
   call repeated at once (an info row: the machine's cost of cold caches).
B. The service, from a client in this process (bench/services.py's Client): the installed
   ``urdf_ik_node`` (/pik) and the baseline ``serve.py replay_pose_ik node`` (/pik_replay): the
   urdf_ik node answering each request from a table of its own answers made at start-up (the
   messages and the node's entities without the work), on the executor the installed node
   spins on. Calls interleaved one by one; the bar is p50(urdf_ik) <= 1.1 x p50(replay).
C. ``solve_ik_batch`` of the same 10^4 poses, round trip, interleaved call by call with the
   core's ``solve_batch`` of them in this process; the bar is <= 1.5 x the core.
"""
import time
from typing import List

import numpy as np
import yaml

from common import log_path, median, percentiles, RESULTS_DIR, ROOT, ScriptProcess, start_node
from kinodyn.core.chain_ik import ChainIK
from kinodyn_interfaces.srv import SolvePoseIK, SolvePoseIKBatch

import services

UR5 = ROOT / 'src' / 'kinodyn' / 'test' / 'fixtures' / 'ur5.urdf'
TIP = 'tool0'
POSES = 10**4
# The solve after a pause (a node's request after an idle gap) against back to back.
PAUSE = 0.002
PAUSED_POSES = 300


def chain() -> ChainIK:
    return ChainIK(UR5.read_text(), TIP)


def poses(n: int = POSES, seed: int = 18) -> np.ndarray:
    """(n, 7) poses x y z qx qy qz qw of random configurations within the limits."""
    ik = chain()
    rng = np.random.default_rng(seed)
    lower = np.array([max(lo, -np.pi) for lo, _ in ik.limits])
    upper = np.array([min(hi, np.pi) for _, hi in ik.limits])
    rows = []
    for q in rng.uniform(lower, upper, (n, ik.n)):
        position, quaternion = ik.forward_kinematics(q)
        rows.append(np.concatenate([position, quaternion]))
    return np.array(rows)


def pose_ik_requests(n: int = 64) -> List[SolvePoseIK.Request]:
    """The service bench's requests (the replay server makes its table of them)."""
    out = []
    for row in poses(n, seed=4):
        request = SolvePoseIK.Request()
        p, o = request.pose.position, request.pose.orientation
        p.x, p.y, p.z, o.x, o.y, o.z, o.w = (float(v) for v in row)
        out.append(request)
    return out


def description_file() -> str:
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    path = RESULTS_DIR / 'pose_ik_ur5.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'robot_description': UR5.read_text(), 'tip_link': TIP}}}))
    return str(path)


def core(rows: np.ndarray, quick: bool) -> dict:
    ik = chain()
    n = len(rows) // (10 if quick else 1)
    pairs = [(row[:3].copy(), row[3:].copy()) for row in rows[:n]]
    robot = ik._robot
    eaik, goals, valid = np.empty((n, 4, 4)), np.empty((n, 4, 4)), np.empty(n, bool)
    ik._chain.poses(np.ascontiguousarray(rows[:n]), eaik, goals, valid)   # EAIK's poses
    eaik_poses = list(eaik)
    solve_us, eaik_us, batch_us = [], [], []
    for _ in range(3):                 # interleaved repeats: the medians
        t = time.perf_counter()
        for p, q in pairs:
            ik.solve(p, q)
        solve_us.append((time.perf_counter() - t) / n * 1e6)
        t = time.perf_counter()
        for pose in eaik_poses:
            robot.IK(pose)
        eaik_us.append((time.perf_counter() - t) / n * 1e6)
        t = time.perf_counter()
        ik.solve_batch(rows[:n])
        batch_us.append((time.perf_counter() - t) / n * 1e6)
    cold = paused_solve(ik, pairs[:PAUSED_POSES])
    return {'poses': n, 'solve_us': median(solve_us), 'eaik_us': median(eaik_us),
            'batch_us': median(batch_us), 'solve_runs': solve_us, **cold}


def paused_solve(ik: ChainIK, pairs) -> dict:
    """
    CPU [µs] of one ``solve`` after a pause of PAUSE s (as a node between requests) and back
    to back, the same poses in turn: the thread's CPU time around each call.
    """
    paused, back_to_back = [], []
    for p, q in pairs:
        time.sleep(PAUSE)
        t = time.thread_time_ns()
        ik.solve(p, q)
        paused.append((time.thread_time_ns() - t) / 1e3)
        t = time.thread_time_ns()
        ik.solve(p, q)
        back_to_back.append((time.thread_time_ns() - t) / 1e3)
    return {'paused_us': median(paused), 'back_to_back_us': median(back_to_back),
            'pause_ms': PAUSE * 1e3, 'paused_poses': len(pairs)}


def run(quick: bool = False) -> dict:
    rows = poses()
    out = {'core': core(rows, quick)}
    params = description_file()
    node = start_node(['urdf_ik_node'], params_file=params, ros_args=['-r', '__ns:=/pik'],
                      log_path=log_path('urdf_ik_node'))
    replay = ScriptProcess('serve.py', ['replay_pose_ik', 'node', '--ros-args', '--params-file',
                                        params, '-r', '__ns:=/pik_replay'],
                           log_path=log_path('replay_pose_ik'))
    caller = services.Client('bench_pose_ik_client')
    try:
        requests = pose_ik_requests()
        ik_client = caller.client(SolvePoseIK, '/pik/solve_ik')
        replay_client = caller.client(SolvePoseIK, '/pik_replay/solve_ik')
        for client in (ik_client, replay_client):
            services.first_answer(client, requests[0])
        clients = {'ik': (ik_client, requests, services.CALL_TIMEOUT),
                   'replay': (replay_client, requests, services.CALL_TIMEOUT)}
        services.interleaved_calls(clients, 100)            # warm-up
        calls = services.interleaved_calls(clients, 500 if quick else 2000)
        for name, values in calls.items():
            p50, p99 = percentiles(values)
            out[name] = {'calls': len(values), 'p50_us': p50, 'p99_us': p99}
        out['ratio'] = out['ik']['p50_us'] / out['replay']['p50_us']

        batch_client = caller.client(SolvePoseIKBatch, '/pik/solve_ik_batch')
        ik = chain()
        request = SolvePoseIKBatch.Request()
        request.poses = rows.ravel().tolist()
        rounds = 3 if quick else 5
        service_s, core_s = [], []
        for _ in range(rounds + 1):            # the first round warms up
            t = time.perf_counter()
            answer = batch_client.call(request, timeout_sec=120.0)
            service_s.append(time.perf_counter() - t)
            if answer is None or not answer.success:
                raise services.Unreliable('solve_ik_batch: no answer, or not every pose solved')
            t = time.perf_counter()
            ik.solve_batch(rows)
            core_s.append(time.perf_counter() - t)
        service_s, core_s = service_s[1:], core_s[1:]
        out['batch'] = {'poses': len(rows), 'rounds': rounds, 'service_s': median(service_s),
                        'core_s': median(core_s), 'ratio': median(service_s) / median(core_s),
                        'service_runs': service_s, 'core_runs': core_s}
        return out
    finally:
        caller.close()
        replay.stop(3.0)
        node.stop(3.0)
