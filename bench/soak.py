# SPDX-License-Identifier: Apache-2.0
"""
``make soak``: 1 kHz joint states and mixed service calls for ``--minutes`` (default 10).

Not part of ``make test`` or ``make bench``. ppr_dynamics_node and rrp_ik_node run as installed
processes on config/; the bench publisher sends joint states at 1 kHz in 10-second phases while
client processes (src/kinodyn/test/hammer_client.py) call solve_ik, compute_fk and
compute_dynamics one call in flight, every answer checked. Printed and written to
bench/results/soak.md: states lost, output latency p50 / p99 / max, calls answered / wrong,
resident memory of both nodes at the start and the end, and the node's own lost count.
"""
import argparse
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402  (sys.path first)

DOMAIN = common.isolate_dds()      # before rclpy reads the environment

import numpy as np  # noqa: E402
import rclpy  # noqa: E402

import topics  # noqa: E402
from kinodyn.tools.processes import config_file

PHASE_S = 10.0
RATE = 1000.0
HAMMER = common.ROOT / 'src' / 'kinodyn' / 'test' / 'hammer_client.py'


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--minutes', type=float, default=10.0)
    parser.add_argument('--clients', type=int, default=2)
    options = parser.parse_args()
    common.RESULTS_DIR.mkdir(exist_ok=True)
    rclpy.init()
    node = rclpy.create_node('soak_receiver')
    receiver = topics.Receiver(node)
    procs = []
    try:
        dyn = common.start_node(['ppr_dynamics_node'],
                                params_file=config_file('ppr_dynamics.yaml'),
                                log_path=common.log_path('soak_ppr_dynamics_node'))
        ik = common.start_node(['rrp_ik_node'], params_file=config_file('rrp_ik.yaml'),
                               log_path=common.log_path('soak_rrp_ik_node'))
        publisher = common.ScriptProcess('publisher.py', log_path=common.log_path('soak_pub'),
                                         pipes=True)
        procs += [dyn, ik, publisher]
        if publisher.read_line(30.0) != 'ready':
            raise RuntimeError('publisher did not start')
        bench = topics.TopicBench(node, receiver, publisher)
        receiver.subscribe('/joint_efforts')
        common.wait_until(lambda: receiver.subs['/joint_efforts'].get_publisher_count() >= 1,
                          20.0)
        bench.warm_up('')
        rss_start = {'ppr_dynamics': common.rss_mib(dyn.pid), 'rrp_ik': common.rss_mib(ik.pid)}
        end = time.monotonic() + options.minutes * 60.0
        answers, phases, seed = [], [], 0
        while time.monotonic() < end:
            # clients for this phase only: each stops after PHASE_S, answers checked
            clients = []
            for _ in range(options.clients):
                seed += 1
                clients.append(subprocess.Popen(
                    [sys.executable, str(HAMMER), '1000000', str(seed), str(PHASE_S)],
                    stdout=subprocess.PIPE, text=True, start_new_session=True))
            try:
                phases.append(bench.phase('', RATE, int(RATE * PHASE_S), dyn))
                for client in clients:
                    out, _ = client.communicate(timeout=PHASE_S + 30.0)
                    answers.append(json.loads(out.strip().splitlines()[-1]))
            finally:
                for client in clients:
                    if client.poll() is None:
                        os.killpg(client.pid, signal.SIGKILL)    # its own session
                        client.wait()
        rss_end = {'ppr_dynamics': common.rss_mib(dyn.pid), 'rrp_ik': common.rss_mib(ik.pid)}
    finally:
        topics.close(procs, receiver, node)
        rclpy.try_shutdown()
    counted = topics.node_counted_lost(dyn.log_path)
    sent = sum(p['sent'] for p in phases)
    lost = sum(p['lost'] for p in phases)
    p50 = float(np.median([p['p50_us'] for p in phases]))
    p99 = float(max(p['p99_us'] for p in phases))
    worst = float(max(p['max_us'] for p in phases))
    calls = sum(a['calls'] for a in answers)
    answered = sum(a['answered'] for a in answers)
    wrong = sum(a['wrong'] for a in answers)
    lines = [
        f'Soak of {options.minutes:g} min ({len(phases)} phases of {PHASE_S:g} s at '
        f'{RATE:g} Hz, {options.clients} client processes), {time.strftime("%Y-%m-%d %H:%M")}:',
        f'- joint states: {lost:,} of {sent:,} lost (the node counted {counted:,})',
        f'- output latency p50 {p50:.0f} µs (median of phases), p99 {p99:.0f} µs (worst phase), '
        f'max {worst:.0f} µs',
        f'- service calls: {answered:,} of {calls:,} answered, {wrong} wrong',
        '- resident memory MiB, start → end: ' + ', '.join(
            f'{name} {rss_start[name]:.1f} → {rss_end[name]:.1f}' for name in rss_start)]
    text = '\n'.join(lines) + '\n'
    print(text)
    (common.RESULTS_DIR / 'soak.md').write_text(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
