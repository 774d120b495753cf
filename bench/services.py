# SPDX-License-Identifier: Apache-2.0
"""Section 3 (and the service half of 5): IK service round trip and the IK node's memory.

Servers, each its own process: the installed ``rrp_ik_node`` (namespace /ik, config/rrp_ik.yaml,
on its own executor: the lean loop with solve_ik_batch on a worker thread) and the baseline
``serve.py trigger`` (std_srvs/Trigger, does nothing, namespace /base) on
kinodyn.ros.node_main.run_node's spin (rclpy.spin, SingleThreadedExecutor). For the executor
options, ``serve.py rrp_ik|trigger multi|events`` run the same node classes on the other
executors. The client is this process: a SingleThreadedExecutor spun in a background thread
and ``Client.call(request, timeout_sec)`` in the main thread (the recommended pattern;
spin_until_future_complete costs milliseconds per call here).

With the headline executor a third server runs, ``serve.py replay_ik single``: the IK node
answering each request from a table of its own answers made at start-up, on rclpy.spin (the
server a user would write). Its round trip is the interface's cost (Pose2D in, JointState[] out,
the node's entities) without the work, so IK / replay is what the installed node's solving,
message filling and executor (the lean loop) cost against it (the bar: p50 ratio <= 1.05), and
replay / Trigger what the contract itself costs. Calls are interleaved one by one across the servers (Trigger, IK, replay,
Trigger, ...), not in blocks: block-wise medians moved by +-15 % between runs here.

The batch figures (headline executor, the same installed node): solve_ik_batch with 10,000
poses per call against one solve_ik call, interleaved call by call; then one call of 10^6 poses
(follow_path off and on) with the node's peak RSS, and solve_ik calls made while it runs (the
node must not starve them).

Requests: 64 reachable poses from random joint values within the default limits, cycled
(19 two-branch and 45 one-branch answers with the default limits, as a control loop would
ask).
"""
import array
import json
import math
import threading
import time
from typing import Dict, List

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger

from common import (ScriptProcess, cpu_seconds, log_path, median, peak_rss_mib, percentiles,
                    rss_mib, start_node, wait_until)
from kinodyn.core import rrp
from kinodyn.ros.qos import SERVICE_CLIENT_QOS
from kinodyn.tools.processes import config_file
from kinodyn_interfaces.srv import SolveIK, SolveIKBatch

CALL_TIMEOUT = 2.0
# Seconds of probe calls alone before the first batch: the idle figures.
IDLE_PROBE = 1.0
# Calls of 10^5 poses (follow_path off and on alternately) while the probe calls solve_ik.
MEDIUM_CALLS = 10


def ik_requests(n: int = 64, seed: int = 4) -> List[SolveIK.Request]:
    rng = np.random.default_rng(seed)
    arm = rrp.RRPArm(1.0)
    out = []
    for _ in range(n):
        x, y, theta = rrp.forward_kinematics(arm, rng.uniform(-math.pi, math.pi),
                                             rng.uniform(-math.pi, math.pi), rng.uniform(0, 2))
        request = SolveIK.Request()
        request.pose.x, request.pose.y, request.pose.theta = x, y, theta
        out.append(request)
    return out


class Unreliable(RuntimeError):
    """A server did not come up or did not answer within the bound."""


class Client:
    """A client node spun in a background thread; blocking calls from the caller's thread."""

    def __init__(self, name: str):
        self.node = rclpy.create_node(name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def client(self, srv_type, service: str, wait: float = 20.0):
        client = self.node.create_client(srv_type, service, qos_profile=SERVICE_CLIENT_QOS)
        if not client.wait_for_service(timeout_sec=wait):
            raise Unreliable(f'{service} did not appear within {wait:g} s')
        return client

    def close(self):
        self.executor.shutdown(timeout_sec=2.0)
        self.thread.join(2.0)
        self.node.destroy_node()


def timed_call(client, request, timeout: float, where: str) -> float:
    """Return the round trip [µs] of one call; Unreliable when no answer comes in ``timeout``."""
    t = time.perf_counter()
    response = client.call(request, timeout_sec=timeout)
    dt = time.perf_counter() - t
    if response is None:
        raise Unreliable(f'{client.srv_name}: no answer within {timeout:g} s ({where})')
    return dt * 1e6


def timed_calls(client, requests, n: int) -> List[float]:
    """Round-trip times [µs] of ``n`` sequential calls, cycling through ``requests``."""
    return [timed_call(client, requests[i % len(requests)], CALL_TIMEOUT, f'call {i + 1} of {n}')
            for i in range(n)]


def interleaved_calls(clients: Dict[str, tuple], n: int) -> Dict[str, List[float]]:
    """Round trips [µs] of ``n`` rounds of one call to each server in turn.

    ``clients``: name -> (client, requests, timeout). Interleaving call by call puts every
    server under the same machine state: blocks of calls were each measured in a different
    one (±15 % between runs on this VM).
    """
    out = {name: [] for name in clients}
    for i in range(n):
        for name, (client, requests, timeout) in clients.items():
            out[name].append(timed_call(client, requests[i % len(requests)], timeout,
                                        f'round {i + 1} of {n}'))
    return out


def pipelined_calls(client, requests, n: int, window: int = 8, timeout: float = 120.0) -> int:
    """``n`` calls with up to ``window`` in flight (for the memory figures); answers counted."""
    slots = threading.Semaphore(window)
    done = [0]
    lock = threading.Lock()

    def finished(_future):
        with lock:
            done[0] += 1
        slots.release()

    deadline = time.monotonic() + timeout
    k = len(requests)
    for i in range(n):
        if not slots.acquire(timeout=max(0.0, deadline - time.monotonic())):
            raise Unreliable(f'{client.srv_name}: pipelined calls stalled at {done[0]} of {n}')
        client.call_async(requests[i % k]).add_done_callback(finished)
    if not wait_until(lambda: done[0] >= n, max(1.0, deadline - time.monotonic())):
        raise Unreliable(f'{client.srv_name}: {n - done[0]} of {n} answers missing')
    return done[0]


def start_servers(executor: str):
    """(baseline, subject) processes for one executor option, in namespaces of their own.

    Own namespaces per option: a killed server stays in the DDS graph for a while, and a client
    of the same name would see it, send requests nobody takes and wait for ever.
    """
    base, ns = f'/base_{executor}', f'/ik_{executor}'
    trigger = ScriptProcess('serve.py', ['trigger', executor, '--ros-args', '-r', f'__ns:={base}'],
                            log_path=log_path(f'trigger_{executor}'))
    if executor == 'single':    # the installed executable itself
        ik = start_node(['rrp_ik_node'], params_file=config_file('rrp_ik.yaml'),
                        ros_args=['-r', f'__ns:={ns}'], log_path=log_path('rrp_ik_node'))
    else:
        ik = ScriptProcess('serve.py', ['rrp_ik', executor, '--ros-args', '--params-file',
                                        config_file('rrp_ik.yaml'), '-r', f'__ns:={ns}'],
                           log_path=log_path(f'rrp_ik_{executor}'))
    return trigger, ik, f'{base}/trigger', f'{ns}/solve_ik'


def start_replay(executor: str):
    """The replay baseline (serve.py replay_ik: the IK node answering from a table)."""
    ns = f'/replay_{executor}'
    proc = ScriptProcess('serve.py', ['replay_ik', executor, '--ros-args', '--params-file',
                                      config_file('rrp_ik.yaml'), '-r', f'__ns:={ns}'],
                         log_path=log_path(f'replay_ik_{executor}'))
    return proc, f'{ns}/solve_ik'


def first_answer(client, request, tries: int = 10) -> None:
    """Call until the server answers (it may be discovered before it can answer)."""
    for _ in range(tries):
        if client.call(request, timeout_sec=1.0) is not None:
            return
    raise Unreliable(f'{client.srv_name}: no answer to {tries} calls of 1 s')


def rss_marks(proc, client, requests, marks: dict, count: int, done: int) -> int:
    """Pipelined calls up to ``count`` answered in all; RSS recorded at ``count``."""
    if count > done:
        done += pipelined_calls(client, requests, count - done)
    time.sleep(0.2)
    marks[count] = rss_mib(proc.pid)
    return done


def measure(caller: Client, executor: str, reps: int, block: int, warm: int,
            memory=None) -> dict:
    """Interleaved blocks of Trigger and SolveIK calls; figures per server and the ratios.

    ``memory`` = (first, last): RSS of each server after ``first`` and after ``last``
    answered requests (the timed calls count; pipelined calls make up the rest).
    """
    result: Dict = {'executor': executor}
    trigger, ik, trigger_name, ik_name = start_servers(executor)
    procs = (trigger, ik)
    replay = replay_name = None
    if memory:                                  # the headline option: with the replay baseline
        # on rclpy.spin, the server a user would write (serve.py replay_ik single)
        replay, replay_name = start_replay('single')
        procs = (trigger, ik, replay)
    try:
        time.sleep(1.0)
        idle = {}
        c0 = {p.pid: cpu_seconds(p.pid) for p in procs if p.poll() is None}
        time.sleep(1.0)
        for name, p in (('trigger', trigger), ('ik', ik), ('replay', replay)):
            if p is None:
                continue
            if p.poll() is not None:
                raise Unreliable(f'{name} server exited with {p.poll()}: see {p.log_path}')
            idle[name] = cpu_seconds(p.pid) - c0[p.pid]     # CPU s in 1 s with no traffic
        result['idle_cpu'] = idle
        if max(idle.values()) > 0.5:
            raise Unreliable(f'servers burn CPU while idle: {idle} (CPU seconds per second)')
        tc = caller.client(Trigger, trigger_name)
        ic = caller.client(SolveIK, ik_name)
        trigger_requests, requests = [Trigger.Request()], ik_requests()
        first_answer(tc, trigger_requests[0])
        first_answer(ic, requests[0])
        timed_calls(tc, trigger_requests, warm)
        timed_calls(ic, requests, warm)
        rc = None
        if replay is not None:
            rc = caller.client(SolveIK, replay_name)
            first_answer(rc, requests[0])
            timed_calls(rc, requests, warm)
        done = warm + 1
        mem = {'trigger': {}, 'ik': {}}
        if memory:
            done = rss_marks(trigger, tc, trigger_requests, mem['trigger'], memory[0], done)
            rss_marks(ik, ic, requests, mem['ik'], memory[0], done)
            done = max(done, memory[0])
        clients = {'trigger': (tc, trigger_requests, CALL_TIMEOUT),
                   'ik': (ic, requests, CALL_TIMEOUT)}
        if rc is not None:
            clients['replay'] = (rc, requests, CALL_TIMEOUT)
        samples = {name: [] for name in clients}
        ratios, replay_ratios, ik_replay_ratios = [], [], []
        for _ in range(reps):                  # the per-repeat ratios show the spread
            calls = interleaved_calls(clients, block)
            p50 = {name: percentiles(values, (50,))[0] for name, values in calls.items()}
            for name, values in calls.items():
                samples[name] += values
            ratios.append(p50['ik'] / p50['trigger'])
            if rc is not None:
                replay_ratios.append(p50['replay'] / p50['trigger'])
                ik_replay_ratios.append(p50['ik'] / p50['replay'])
        done += reps * block
        for name, values in samples.items():
            p50, p99 = percentiles(values)
            result[name] = {'calls': len(values), 'p50_us': p50, 'p99_us': p99}
        result['p50_ratio_median'] = median(ratios)
        result['p50_ratios'] = ratios
        result['p50_ratio_pooled'] = result['ik']['p50_us'] / result['trigger']['p50_us']
        if rc is not None:
            result['replay_ratio_median'] = median(replay_ratios)
            result['ik_over_replay_median'] = median(ik_replay_ratios)
            result['ik_over_replay_pooled'] = result['ik']['p50_us'] / result['replay']['p50_us']
            result['replay_ratios'], result['ik_over_replay_ratios'] = (replay_ratios,
                                                                        ik_replay_ratios)
            caller.node.destroy_client(rc)
            replay.stop(3.0)
            procs = (trigger, ik)
        result['p99_ratio'] = result['ik']['p99_us'] / result['trigger']['p99_us']
        result['reliable'] = True
        if memory:
            result['batch'] = measure_batch(caller, requests)
            # The last mark comes later (finish_memory), overlapped with the topic section's.
            result['_live'] = {'procs': procs, 'ik': ik, 'trigger': trigger, 'client': ic,
                               'requests': requests, 'mem': mem, 'done': done}
            return result
        caller.node.destroy_client(tc)
        caller.node.destroy_client(ic)
    except Unreliable as exc:
        result['reliable'] = False
        result['error'] = str(exc)
    finally:
        if '_live' not in result:
            for p in procs:
                p.stop(3.0)
    return result


def batch_poses(n: int, seed: int = 5):
    """(x, y, theta) arrays of n reachable poses (FK of random joints within the limits)."""
    rng = np.random.default_rng(seed)
    theta1, theta2, d3 = rng.uniform([-math.pi, -math.pi, 0.0], [math.pi, math.pi, 2.0], (n, 3)).T
    phi = theta1 + theta2 - 0.5 * math.pi
    x = np.cos(theta1) + d3 * np.cos(phi)
    y = np.sin(theta1) + d3 * np.sin(phi)
    return x, y, np.remainder(phi + math.pi, 2 * math.pi) - math.pi


def batch_request(n: int, follow_path: bool = False) -> SolveIKBatch.Request:
    """A SolveIKBatch request of n poses, its float64[] fields as array.array('d')."""
    request = SolveIKBatch.Request(follow_path=follow_path)
    for field, values in zip(('x', 'y', 'theta'), batch_poses(n)):
        setattr(request, field, array.array('d', values.tobytes()))
    return request


def measure_batch(caller: Client, requests, rounds: int = 200) -> dict:
    """solve_ik_batch: 10^4 poses per call against one solve_ik, interleaved; then 10^6 poses.

    On an installed rrp_ik_node of its own (namespace /batch), so that the 10^6-pose answers
    (whose buffers the middleware may keep) do not count in the memory figures of section 5.
    Then the 10^6-pose figures again on RRPIKNode under rclpy.spin's SingleThreadedExecutor
    (``serve.py rrp_ik single``, key 'single'): the executor the node spun on before.
    """
    ik = start_node(['rrp_ik_node'], params_file=config_file('rrp_ik.yaml'),
                    ros_args=['-r', '__ns:=/batch'], log_path=log_path('rrp_ik_batch'))
    try:
        out = _measure_batch(caller, ik, requests, rounds)
    except Unreliable as exc:
        return {'error': str(exc)}
    finally:
        ik.stop(3.0)
    single = ScriptProcess('serve.py', ['rrp_ik', 'single', '--ros-args', '--params-file',
                                        config_file('rrp_ik.yaml'), '-r', '__ns:=/batch_single'],
                           log_path=log_path('rrp_ik_batch_single'))
    try:
        out['single'] = _measure_batch(caller, single, requests, 0, '/batch_single', '_single')
    except Unreliable as exc:
        out['single'] = {'error': str(exc)}
    finally:
        single.stop(3.0)
    return out


def _probe_figures(seconds: List[float]) -> dict:
    """Calls, p50, p99 and max [µs] of the probe's round trips in one time window."""
    us = [v * 1e6 for v in seconds]
    p50, p99 = percentiles(us)
    return {'calls': len(us), 'p50_us': p50, 'p99_us': p99,
            'max_us': max(us) if us else math.nan}


def _medium_batches(bc, calls: int = MEDIUM_CALLS):
    """``calls`` calls of 10^5 poses back to back (follow_path off, then on, alternately): the
    batch size docs/rrp_ik.md recommends beside a control loop; figures and the window."""
    requests = [batch_request(10**5, follow_path) for follow_path in (False, True)]
    seconds = []
    start = time.monotonic()
    for k in range(calls):
        t = time.perf_counter()
        answer = bc.call(requests[k % 2], timeout_sec=30.0)
        seconds.append(time.perf_counter() - t)
        if answer is None or len(answer.status) != 10**5:
            raise Unreliable('solve_ik_batch of 10^5 poses: no full answer within 30 s')
    return ({'poses': 10**5, 'calls': calls, 'p50_s': median(seconds), 'max_s': max(seconds)},
            (start, time.monotonic()))


def _large_batch(ik, ic, bc, requests, follow_path: bool):
    """One call of 10^6 poses; its figures and its [sent, answered] window (time.monotonic).

    Meanwhile this client also calls solve_ik, one call in flight (the same client node and
    executor as the batch: the figure that shows client-side waiting too).
    """
    request = batch_request(10**6, follow_path)
    rss_before, peak_before = rss_mib(ik.pid), peak_rss_mib(ik.pid)
    start = time.monotonic()
    future = bc.call_async(request)
    during, unanswered = [], 0
    while not future.done() and time.monotonic() - start < 60.0:
        t0 = time.perf_counter()
        answered = ic.call(requests[len(during) % len(requests)], timeout_sec=5.0) is not None
        during.append((time.perf_counter() - t0) * 1e6)
        if not answered:                    # counted, and the figure's max is then >= 5 s
            unanswered += 1
            break
    if not wait_until(future.done, max(0.0, 60.0 - (time.monotonic() - start)), 0.001):
        raise Unreliable('solve_ik_batch of 10^6 poses: no answer within 60 s')
    end = time.monotonic()
    answer = future.result()
    if len(answer.status) != 10**6:
        raise Unreliable(f'solve_ik_batch of 10^6 poses answered {len(answer.status)}')
    return {'poses': 10**6, 'seconds': end - start, 'message': answer.message,
            'rss_before_mib': rss_before, 'peak_rss_mib': peak_rss_mib(ik.pid),
            'peak_before_mib': peak_before, 'ik_calls_during': len(during),
            'ik_unanswered_during': unanswered,
            'ik_during_p50_us': percentiles(during, (50,))[0] if during else math.nan,
            'ik_during_max_us': max(during) if during else math.nan}, (start, end)


def _measure_batch(caller: Client, ik, requests, rounds: int, ns: str = '/batch',
                   tag: str = '') -> dict:
    out = {}
    ik_service = f'{ns}/solve_ik'
    ic = caller.client(SolveIK, ik_service)
    bc = caller.client(SolveIKBatch, f'{ns}/solve_ik_batch')
    first_answer(ic, requests[0])
    small = [batch_request(10**4)]
    first_answer(bc, small[0])
    interleaved_calls({'batch': (bc, small, 10.0), 'ik': (ic, requests, CALL_TIMEOUT)}, 20)
    if rounds:
        calls = interleaved_calls(
            {'batch': (bc, small, 10.0), 'ik': (ic, requests, CALL_TIMEOUT)}, rounds)
        b50, s50 = percentiles(calls['batch'], (50,))[0], percentiles(calls['ik'], (50,))[0]
        out['small'] = {'poses': 10**4, 'calls': rounds, 'batch_p50_us': b50,
                        'ik_p50_us': s50, 'ratio': b50 / s50, 'ns_per_pose': b50 * 1e3 / 10**4,
                        'batch_p99_us': percentiles(calls['batch'], (99,))[0]}
    probe = ScriptProcess('ik_probe.py', [ik_service], log_path=log_path(f'ik_probe{tag}'),
                          pipes=True)
    try:
        if probe.read_line(30.0) != 'ready':
            raise Unreliable(f'ik_probe.py: no first answer from {ik_service} within 30 s')
        time.sleep(IDLE_PROBE)                  # the idle figures: the probe alone
        windows = {}
        out['medium'], windows['medium'] = _medium_batches(bc)
        time.sleep(0.3)
        for follow_path in (False, True):
            key = 'follow_path' if follow_path else 'large'
            out[key], windows[key] = _large_batch(ik, ic, bc, requests, follow_path)
            time.sleep(0.3)
        line = probe.command('stop', 30.0)
        if not line:
            raise Unreliable('ik_probe.py: no figures')
        probed = json.loads(line)
    finally:
        probe.stop(3.0)
    calls = probed['calls']
    first = min(w[0] for w in windows.values())
    out['probe'] = {'missing': probed['missing'],
                    'idle': _probe_figures([t1 - t0 for t0, t1 in calls if t1 < first])}
    for key, (start, end) in windows.items():
        out['probe'][key] = _probe_figures([t1 - t0 for t0, t1 in calls
                                            if t1 > start and t0 < end])
    caller.node.destroy_client(bc)
    caller.node.destroy_client(ic)
    return out


def finish_memory(live: dict, count: int) -> dict:
    """Pipelined calls until the IK node has answered ``count`` requests; both servers' RSS."""
    t = time.monotonic()
    mem = live['mem']
    try:
        rss_marks(live['ik'], live['client'], live['requests'], mem['ik'], count, live['done'])
        mem['trigger'][live['done']] = rss_mib(live['trigger'].pid)
    except Unreliable as exc:
        mem['error'] = str(exc)
    finally:
        for p in live['procs']:
            p.stop(3.0)
    mem['seconds'] = time.monotonic() - t
    return mem


def run(quick: bool = False, executors=('multi', 'events', 'single')):
    """Round trips on each executor option; (figures, pending memory work, client).

    The 'single' servers (the headline: the installed node) stay up, with their first RSS
    mark taken; ``finish_memory(pending, MEMORY[1])`` takes the last one.
    """
    caller = Client('bench_service_client')
    out = {'rtt': {}, 'memory': {}}
    pending = None
    for executor in executors:
        headline = executor == 'single'
        reps, block = (3, 300) if quick or not headline else (10, 250)
        memory = (10**3, memory_count(quick)) if headline else None
        result = measure(caller, executor, reps, block, 200, memory)
        pending = result.pop('_live', None) if headline else pending
        out['rtt'][executor] = result
    if pending is None:
        out['memory'] = {'error': out['rtt'].get('single', {}).get('error', 'not measured')}
    else:
        out['memory'] = pending['mem']
    return out, pending, caller


def memory_count(quick: bool) -> int:
    return 10**4 if quick else 10**5
