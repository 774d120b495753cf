# SPDX-License-Identifier: Apache-2.0
"""Section 4 (and the topic half of 5): the PPR dynamics node's throughput, latency and memory.

Processes: the installed ``ppr_dynamics_node`` (namespace /dyn, config/ppr_dynamics.yaml), the
baseline echo node (``serve.py echo single``, namespace /echo: subscribes joint_states and
publishes every message back unchanged on joint_efforts, same QoS, same spin), ``echo3`` (the
echo node plus an idle second publisher and an idle service, the other entities the dynamics
node has: what the executor costs for that interface with no work), the relay (``serve.py
relay lean``, namespace /relay: the joint_states bytes published back unchanged on the lean
loop, the floor of any Python node here), the publisher
(``publisher.py``), and the receiver, which is this process: raw subscriptions (no Python
message conversion, a struct read of the CDR header) stamp each arrival with the wall clock.

Latency = arrival wall-clock time - input header stamp (set to the wall-clock send time), so
it is publisher -> node -> receiver, two DDS hops and the node's work. Phases are told apart
by header.frame_id, which both nodes copy from input to output.
"""
import os
from pathlib import Path
import re
import struct
import threading
import time
from typing import Dict, List

import numpy as np
import rclpy
from rclpy.qos import HistoryPolicy, QoSProfile
from sensor_msgs.msg import JointState

from common import (ScriptProcess, cpu_seconds, log_path, machine_cpu, median, percentiles,
                    rss_mib, start_node, wait_until)
from kinodyn.ros.qos import TOPIC_QOS
from kinodyn.tools.processes import config_file
from kinodyn_interfaces.msg import DynamicsTerms
from std_msgs.msg import Float64MultiArray


# The receiver's queue: reliable as the nodes' outputs, deep enough that the instrument loses
# nothing while its thread waits for a core (10 deep, it lost 60-120 states at 5 kHz).
RECEIVER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=TOPIC_QOS.reliability, durability=TOPIC_QOS.durability)


class Receiver:
    """Arrival times and stamps of joint_efforts outputs, by phase tag (header.frame_id).

    No executor: one thread waits on a wait set built once and drains every subscription with
    raw takes (bytes; the stamp and tag are read from the CDR header with struct), so that the
    receiver costs a few microseconds per message and never sets the rate it measures. (An
    rclpy executor spends ~0.2-0.3 ms of Python per message on this machine rebuilding its
    wait set, as much as the nodes under test.)
    """

    def __init__(self, node):
        self.node = node
        self.phases: Dict[bytes, List[int]] = {}
        self.counts: Dict[bytes, int] = {}
        self.totals: Dict[str, int] = {}     # messages taken per topic, all phases
        self.subs = {}
        self._modes = {}
        self._changed = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name='receiver', daemon=True)
        self._thread.start()

    def _loop(self):
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        context = self.node.context
        unpack, now = struct.unpack_from, time.time_ns
        wait_set, entries = None, []
        while not self._stop.is_set():
            if self._changed.is_set() or wait_set is None:
                self._changed.clear()
                entries = [(topic, sub.handle, sub.msg_type, self._modes[topic])
                           for topic, sub in list(self.subs.items())]
                wait_set = _rclpy.WaitSet(len(entries), 0, 0, 0, 0, 0, context.handle)
            if not entries:
                time.sleep(0.01)
                continue
            wait_set.clear_entities()
            for _, handle, _, _ in entries:
                wait_set.add_subscription(handle)
            wait_set.wait(50_000_000)    # ns; re-checks the stop flag and the topic list
            totals = self.totals
            for topic, handle, msg_type, mode in entries:
                while True:
                    try:
                        taken = handle.take_message(msg_type, True)
                    except Exception:    # noqa: BLE001 - destroyed while we were waiting
                        break
                    if taken is None:
                        break
                    t = now()
                    totals[topic] = totals.get(topic, 0) + 1
                    if mode == 'total':      # no header (Float64MultiArray): counted only
                        continue
                    data = taken[0]
                    sec, nsec, n = unpack('<iIi', data, 4)
                    tag = data[16:15 + n]
                    if mode == 'counted':
                        self.counts[tag] = self.counts.get(tag, 0) + 1
                        continue
                    stamps = self.phases.get(tag)
                    if stamps is not None:
                        stamps.append(sec * 1_000_000_000 + nsec)
                        stamps.append(t)

    def subscribe(self, topic: str, msg_type=JointState, mode: str = 'timed'):
        """Take ``topic``: 'timed' (stamp and arrival per phase tag), 'counted' (per phase tag:
        a header, not timed) or 'total' (the topic's total only: a message without header)."""
        sub = self.node.create_subscription(msg_type, topic, lambda _: None, RECEIVER_QOS,
                                            raw=True)
        self._modes[topic] = mode
        self.subs[topic] = sub
        self._changed.set()
        return sub

    def unsubscribe(self, topic: str):
        sub = self.subs.pop(topic)
        self._changed.set()
        time.sleep(0.2)                  # the loop drops it from its wait set first
        self.node.destroy_subscription(sub)

    def close(self):
        self._stop.set()
        self._thread.join(2.0)

    def start(self, tag: str) -> List[int]:
        stamps: List[int] = []
        self.phases[tag.encode()] = stamps
        return stamps

    def received(self, tag: str) -> int:
        return len(self.phases.get(tag.encode(), ())) // 2


class TopicBench:
    def __init__(self, node, receiver: Receiver, publisher: ScriptProcess):
        self.node = node
        self.receiver = receiver
        self.publisher = publisher
        self._tag = 0
        self.sent_to: Dict[str, int] = {}     # states published per namespace, all phases

    def phase(self, ns: str, rate: float, count: int, proc=None, arm: str = 'ppr',
              total: str = '') -> dict:
        """Publish ``count`` states to ``ns``/joint_states at ``rate`` (0: max); the figures.

        ``proc``: the node's process, whose CPU time per output and per state sent is then
        reported too (less sensitive to the machine's noise than a rate measured at overload).
        ``total``: a topic the receiver only totals (gravity_efforts, no header): the outputs
        received are counted there, without latencies.
        """
        total0 = self.receiver.totals.get(total, 0)
        cpu0 = cpu_seconds(proc.pid) if proc is not None else None
        publisher0, machine0 = cpu_seconds(self.publisher.pid), machine_cpu()
        self._tag += 1
        tag = f'p{self._tag:05d}'
        stamps = self.receiver.start(tag)
        timeout = 30.0 + (count / rate if rate else count / 2000.0)
        answer = self.publisher.command(f'{ns}/joint_states {rate:g} {count} {tag} {arm}',
                                        timeout)
        if not answer or not answer.startswith('sent'):
            raise RuntimeError(f'publisher did not answer ({answer!r}) for {ns} at {rate} Hz'
                               + (f'; the node process exited with {proc.poll()}'
                                  if proc is not None and proc.poll() is not None else ''))
        sent, seconds, late = (int(answer.split()[1]), float(answer.split()[2]),
                               float(answer.split()[3]))
        self.sent_to[ns] = self.sent_to.get(ns, 0) + sent
        publisher_us = (cpu_seconds(self.publisher.pid) - publisher0) / sent * 1e6
        machine1 = machine_cpu()
        cores = os.cpu_count() or 1
        busy = ((machine1[0] - machine0[0]) / (machine1[1] - machine0[1]) * cores
                if machine1[1] > machine0[1] else float('nan'))
        # Wait for the stragglers: until all arrived or nothing new for 0.3 s (bounded).
        last, quiet_since = -1, time.monotonic()
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            got = (self.receiver.totals.get(total, 0) - total0 if total
                   else len(stamps) // 2)
            if got >= sent:
                break
            if got != last:
                last, quiet_since = got, time.monotonic()
            elif time.monotonic() - quiet_since > 0.3:
                break
            time.sleep(0.02)
        a = np.array(stamps[:len(stamps) // 2 * 2], dtype=np.int64).reshape(-1, 2)
        received = self.receiver.totals.get(total, 0) - total0 if total else a.shape[0]
        lat = (a[:, 1] - a[:, 0]) / 1e3                  # µs (none when only totalled)
        span = ((a[-1, 1] - a[0, 0]) / 1e9) if a.shape[0] > 1 else float('nan')
        p50, p99 = percentiles(lat)
        self.receiver.phases.pop(tag.encode(), None)
        cpu = cpu_seconds(proc.pid) - cpu0 if cpu0 is not None else float('nan')
        cpu_us = cpu / received * 1e6 if received else float('nan')
        return {'cpu_us_per_msg': cpu_us, 'cpu_us_per_state': cpu / sent * 1e6,
                'publisher_cpu_us_per_msg': publisher_us,
                'machine_busy_cores': busy, 'sent': sent, 'received': received,
                'lost': sent - received,
                'send_s': seconds, 'send_rate': sent / seconds if seconds else float('nan'),
                'publisher_late_ms': late * 1e3,
                'recv_rate': received / span if span == span and span > 0 else float('nan'),
                'p50_us': p50, 'p99_us': p99, 'max_us': float(lat.max()) if lat.size else
                float('nan')}

    def warm_up(self, ns: str, arm: str = 'ppr') -> dict:
        """Publish until outputs come back (discovery done both ways); the last phase's figures."""
        for _ in range(3):
            result = self.phase(ns, 1000.0, 300, arm=arm)
            if result['received'] >= 290:
                break
        if result['received'] == 0:
            raise RuntimeError(f'{ns}: no output after 3 warm-up phases: {result}')
        return result


# The subjects of the lean-loop figures: one process of the dynamics node per set of
# subscribed outputs (the node builds an output only while it has a subscriber), so that the
# phases of every set interleave without re-subscribing.
OUTPUTS = {'efforts': ('joint_efforts',), 'gravity': ('gravity_efforts',),
           'all': ('joint_efforts', 'dynamics_terms', 'gravity_efforts')}


def rate_plan(quick: bool) -> Dict[float, int]:
    """Input rate [Hz] (0: as fast as the publisher can) -> states per phase."""
    return ({1000.0: 1000, 2000.0: 2000, 5000.0: 4000, 10000.0: 5000, 0.0: 10000} if quick
            else {1000.0: 2000, 2000.0: 4000, 5000.0: 10000, 10000.0: 10000, 0.0: 20000})


def subscribe_outputs(receiver: Receiver, ns: str, outputs) -> None:
    """Subscribe the receiver to ``outputs`` of the node in ``ns`` (joint_efforts timed)."""
    for topic in outputs:
        if topic == 'joint_efforts':
            receiver.subscribe(f'{ns}/joint_efforts')
        elif topic == 'dynamics_terms':
            receiver.subscribe(f'{ns}/dynamics_terms', DynamicsTerms, mode='counted')
        else:
            receiver.subscribe(f'{ns}/{topic}', Float64MultiArray, mode='total')


def wait_up(receiver: Receiver, name: str, proc, ns: str, outputs) -> None:
    """Wait until every subscribed output of ``proc`` has matched; RuntimeError if it fails."""
    def matched():
        return all(receiver.subs[f'{ns}/{topic}'].get_publisher_count() >= 1
                   for topic in outputs) or proc.poll() is not None
    if not wait_until(matched, 20.0) or proc.poll() is not None:
        raise RuntimeError(f'{name} node did not come up: see {proc.log_path}')


def warm_up(bench: 'TopicBench', ns: str, outputs, arm: str) -> None:
    if 'joint_efforts' in outputs:
        bench.warm_up(ns, arm)
    else:                     # gravity_efforts only: until outputs are counted
        for _ in range(3):
            if bench.phase(ns, 1000.0, 300, arm=arm, total=f'{ns}/gravity_efforts')[
                    'received'] >= 290:
                return
        raise RuntimeError(f'{ns}: no gravity_efforts after 3 warm-up phases')


def stream_phases(bench: 'TopicBench', subjects: dict, plan: Dict[float, int], reps: int,
                  arm: str) -> Dict[str, list]:
    """Every subject's phases, interleaved subject by subject, rate by rate, ``reps`` times.

    ``subjects``: name -> (process, namespace, outputs, rates): the subscribed outputs and the
    input rates it is measured at (the others are measured at 1 kHz only). Raw runs by
    'name@rate'; a subject without joint_efforts is counted on gravity_efforts.
    """
    raw = {f'{name}@{rate:g}': [] for name, (_, _, _, rates) in subjects.items()
           for rate in rates}
    for _ in range(reps):
        for rate, count in plan.items():
            for name, (proc, ns, outputs, rates) in subjects.items():
                if rate not in rates:
                    continue
                total = '' if 'joint_efforts' in outputs else f'{ns}/gravity_efforts'
                before = sum(bench.receiver.counts.values())
                gravity = bench.receiver.totals.get(f'{ns}/gravity_efforts', 0)
                result = bench.phase(ns, rate, count, proc, arm, total)
                if 'dynamics_terms' in outputs:     # every output arrived, on each topic
                    result['terms_received'] = sum(bench.receiver.counts.values()) - before
                    result['gravity_received'] = (
                        bench.receiver.totals.get(f'{ns}/gravity_efforts', 0) - gravity)
                raw[f'{name}@{rate:g}'].append(result)
    return raw


def per_message_costs(count: int = 20000) -> dict:
    """µs per call, in this process (best of 3): the two per-message savings of the nodes.

    Reading the publisher's JointState: kinodyn's JointStateReader against rclpy's
    deserialize_message (what a typed take converts); a warning that is not due: a Throttle
    against rclpy's ``throttle_duration_sec`` (the first call logs, the rest are held back);
    the three outputs of one PPR state: kinodyn.ros.cdr's writers against filling the messages
    and rclpy's serialize_message (what ``publish(msg)`` converts before it writes).
    """
    from rclpy.serialization import deserialize_message, serialize_message
    from kinodyn.core.ppr import DynamicsTerms as Terms
    from kinodyn.nodes.dynamics_node import doubles, fill_terms
    from kinodyn.ros.cdr import DynamicsTermsBytes, Float64ArrayBytes, JointStateBytes
    from kinodyn.ros.joint_states import JointStateReader
    from kinodyn.ros.throttle import Throttle
    import publisher

    data = bytes(publisher.ring('p00001', 1000.0)[1])
    reader, throttle = JointStateReader(), Throttle(60.0)
    logger = rclpy.logging.get_logger('bench_throttle')

    names, state = ('d1', 'd2', 'theta3'), (0.1, 0.2, 0.3)
    terms = Terms(state, tuple(0.1 * k for k in range(9)), state, state, 1.0, 2.0, -1.0)
    writers = JointStateBytes(names), DynamicsTermsBytes(names), Float64ArrayBytes(3)
    messages = JointState(name=names), DynamicsTerms(joint_names=names), Float64MultiArray()

    def written():
        efforts, terms_out, gravity = writers
        efforts.write(1, 2, 'base', state, state, terms.effort)
        terms_out.write(1, 2, 'base', state, state, state, True, terms)
        gravity.write(terms.gravity_effort)

    def converted():
        efforts, terms_out, gravity = messages
        efforts.header.stamp.sec, efforts.header.frame_id = 1, 'base'
        efforts.position, efforts.velocity = doubles(state), doubles(state)
        efforts.effort = doubles(terms.effort)
        serialize_message(efforts)
        terms_out.header.stamp.sec, terms_out.header.frame_id = 1, 'base'
        fill_terms(terms_out, state, state, state, True, terms)
        serialize_message(terms_out)
        gravity.data = doubles(terms.gravity_effort)
        serialize_message(gravity)

    def best(call, n=count):
        times = []
        for _ in range(3):
            start = time.perf_counter()
            for _ in range(n):
                call()
            times.append((time.perf_counter() - start) / n * 1e6)
        return min(times)
    return {'reader_us': best(lambda: reader.read(data)),
            'deserialize_us': best(lambda: deserialize_message(data, JointState)),
            'throttle_us': best(throttle.due),
            'written_us': best(written, count // 4), 'converted_us': best(converted, count // 4),
            'rclpy_throttle_us': best(lambda: logger.warning('held back',
                                                             throttle_duration_sec=60.0),
                                      count // 20)}


def run(quick: bool = False) -> dict:
    """All the figures of section 4 and the dynamics node's memory; a dict for the runner."""
    reps = 2 if quick else 3
    plan = rate_plan(quick)
    mem_counts = (10**3, 10**4 if quick else 10**5)
    procs = []
    out = {'rates': {}, 'memory': {}, 'per_message': per_message_costs()}
    node = rclpy.create_node('bench_topic_receiver')
    receiver = Receiver(node)
    try:
        every, one = tuple(plan), (1000.0,)
        subjects = {}
        for name, outputs, rates in (('dyn', OUTPUTS['efforts'], every),
                                     ('dyn_gravity', OUTPUTS['gravity'], one),
                                     ('dyn_all', OUTPUTS['all'], one)):
            proc = start_node(['ppr_dynamics_node'],
                              params_file=config_file('ppr_dynamics.yaml'),
                              ros_args=['-r', f'__ns:=/{name}'], log_path=log_path(name))
            procs.append(proc)
            subjects[name] = (proc, f'/{name}', outputs, rates)
        # before: the same node class on rclpy.spin (serve.py ppr_dynamics single)
        rclpy_proc = ScriptProcess('serve.py', ['ppr_dynamics', 'single', '--ros-args',
                                                '--params-file', config_file('ppr_dynamics.yaml'),
                                                '-r', '__ns:=/dyn_rclpy'],
                                   log_path=log_path('dyn_rclpy'))
        procs.append(rclpy_proc)
        subjects['dyn_rclpy'] = (rclpy_proc, '/dyn_rclpy', OUTPUTS['efforts'], one)
        echo = ScriptProcess('serve.py', ['echo', 'single', '--ros-args', '-r', '__ns:=/echo'],
                             log_path=log_path('echo_node'))
        procs.append(echo)
        subjects['echo'] = (echo, '/echo', OUTPUTS['efforts'], every)
        # the floor: raw bytes relayed on the lean loop, no conversion, no work
        relay = ScriptProcess('serve.py', ['relay', 'lean', '--ros-args', '-r', '__ns:=/relay'],
                              log_path=log_path('relay_node'))
        procs.append(relay)
        subjects['relay'] = (relay, '/relay', OUTPUTS['efforts'],
                             tuple(rate for rate in every if rate))     # (no flood: time)
        publisher = ScriptProcess('publisher.py', log_path=log_path('publisher'), pipes=True)
        procs.append(publisher)
        if publisher.read_line(30.0) != 'ready':
            raise RuntimeError('publisher did not start')
        bench = TopicBench(node, receiver, publisher)
        for name, (proc, ns, outputs, _) in subjects.items():
            subscribe_outputs(receiver, ns, outputs)
        for name, (proc, ns, outputs, _) in subjects.items():
            wait_up(receiver, name, proc, ns, outputs)
            warm_up(bench, ns, outputs, 'ppr')
        targets = {'dyn': subjects['dyn'][:2], 'echo': subjects['echo'][:2]}

        # Memory, first mark: RSS after mem_counts[0] messages processed (outputs received).
        for name, (proc, ns) in targets.items():
            topic = f'{ns}/joint_efforts'
            missing = mem_counts[0] - receiver.totals.get(topic, 0)
            if missing > 0:
                bench.phase(ns, 1000.0, missing)
            time.sleep(0.2)
            out['memory'][name] = {receiver.totals.get(topic, 0): rss_mib(proc.pid)}

        out['rates'] = stream_phases(bench, subjects, plan, reps, 'ppr')
        out['_live'] = {'procs': procs, 'targets': targets, 'bench': bench,
                        'receiver': receiver, 'node': node, 'count': mem_counts[1]}
        return out
    except BaseException:
        close(procs, receiver, node)
        raise


def close(procs, receiver, node) -> None:
    for proc in reversed(procs):
        if isinstance(proc, ScriptProcess) and proc.process.stdin:
            try:
                proc.command('quit', 2.0)
            except (BrokenPipeError, OSError):
                pass
        proc.stop(3.0)
    receiver.close()
    node.destroy_node()


def node_counted_lost(log_path: str) -> int:
    """Return the lost count the dynamics node logged when it stopped (-1 when absent)."""
    found = re.findall(r'joint states since start: \d+ accepted, \d+ rejected, (\d+) lost',
                       Path(log_path).read_text(errors='replace'))
    return int(found[-1]) if found else -1


def finish_memory(out: dict) -> None:
    """Top the dynamics node up to the last memory mark (2 kHz, about what it sustains); RSS
    of every node then (the baselines' after the traffic they had anyway)."""
    live = out.pop('_live')
    bench, receiver, targets = live['bench'], live['receiver'], live['targets']
    try:
        started = time.monotonic()
        topic = '/dyn/joint_efforts'
        while receiver.totals.get(topic, 0) < live['count'] and time.monotonic() - started < 120:
            missing = live['count'] - receiver.totals.get(topic, 0)
            bench.phase('/dyn', 2000.0, min(20000, int(missing * 1.05) + 50))
        out['memory_dyn_seconds'] = time.monotonic() - started
        time.sleep(0.2)
        for name, (proc, ns) in targets.items():
            out['memory'][name][receiver.totals.get(f'{ns}/joint_efforts', 0)] = rss_mib(proc.pid)
            out.setdefault('alive', {})[name] = proc.poll() is None
    finally:
        close(live['procs'], receiver, live['node'])
        dyn = targets['dyn'][0]
        out['node_counted_lost'] = node_counted_lost(dyn.log_path)
        out['dyn_sent'] = bench.sent_to.get('/dyn', 0)
        out['dyn_received'] = receiver.totals.get('/dyn/joint_efforts', 0)


def summarise(out: dict) -> dict:
    """Medians over the repeats of each phase's figures (by 'name@rate'), loss totals."""
    summary = {}
    for key, runs in out['rates'].items():
        summary[key] = {field: median([r[field] for r in runs])
                        for field in runs[0] if isinstance(runs[0][field], (int, float))}
        for field in ('lost', 'sent', 'received', 'terms_received', 'gravity_received'):
            if field in runs[0]:
                summary[key][f'{field}_total'] = sum(r[field] for r in runs)
        summary[key]['lost_runs'] = [r['lost'] for r in runs]
        summary[key]['publisher_late_max_ms'] = max(r['publisher_late_ms'] for r in runs)
    return summary
