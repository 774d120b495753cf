# SPDX-License-Identifier: Apache-2.0
"""kinodyn benchmarks: ``. tools/env.sh && timeout -s KILL 600 python bench/run.py``.

Runs the eight sections of BENCHMARKS.md, prints the table (figure, baseline, ratio, bar,
pass/fail) and writes it, with the machine and the raw figures, to bench/results/ (git-ignored):
``latest.md`` (the table), ``latest.json`` (everything), ``*.log`` (the nodes' output).
``--update-doc`` also replaces the results section of BENCHMARKS.md with the new table.

Options: ``--quick`` (smaller counts, ~1.5 min, for trying changes; not comparable with the
full run), ``--only cores,services,topics,urdf,pose_ik,sim`` (a subset). Exit code 0 whether or not bars pass
(this is a measurement, not a test); 1 when a section could not run.

Isolation: a random ROS_DOMAIN_ID (or KINODYN_BENCH_DOMAIN) and
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST for the whole run; every node is its own process in its
own session, stopped by SIGINT then SIGKILL to its group; a watchdog stops everything and exits
after --deadline seconds (default 1080), before the outer ``timeout -s KILL 1200``.
"""
import argparse
import json
import math
import os
import sys
import threading
import time
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402  (sys.path first)

DOMAIN = common.isolate_dds()      # before rclpy reads the environment

import rclpy  # noqa: E402

START_MARK = '<!-- bench:results:start -->'
END_MARK = '<!-- bench:results:end -->'


def fmt(v, digits=3):
    if v is None:
        return '—'
    if isinstance(v, str):
        return v
    if isinstance(v, float) and math.isnan(v):
        return 'n/a'
    if isinstance(v, int):
        return f'{v:,}'
    a = abs(v)
    if a >= 1000:
        return f'{v:,.0f}'
    if a >= 100:
        return f'{v:.0f}'
    return f'{v:.{digits}g}'


class Table:
    def __init__(self):
        self.rows = []

    def add(self, section, figure, value, baseline='—', ratio=None, bar='—', ok=None):
        verdict = '—' if ok is None else ('PASS' if ok else 'FAIL')
        self.rows.append((section, figure, value, baseline, fmt(ratio) if ratio is not None
                          else '—', bar, verdict))

    def markdown(self) -> str:
        head = ('| # | figure | value | baseline (same run) | ratio | bar | result |\n'
                '|---|---|---|---|---|---|---|\n')
        return head + '\n'.join('| ' + ' | '.join(str(c) for c in row) + ' |'
                                for row in self.rows) + '\n'


def cores_rows(t: Table, r: dict):
    ik, dyn = r['ik'], r['dynamics']
    n = ik['n']
    t.add('1', f'IK scalar `solve_ik`, µs/pose ({n:,} poses: ½ reachable, ½ box)',
          fmt(ik['scalar_us']), f'empty Python call {fmt(ik["noop_us"])} µs',
          ik['scalar_us'] / ik['noop_us'], '≤ 3 µs', ik['scalar_us'] <= 3.0)
    t.add('1', '… of which reachable half / box half, µs/pose',
          f'{fmt(ik["scalar_reach_us"])} / {fmt(ik["scalar_box_us"])}')
    t.add('1', f'IK batch `solve_ik_batch(out=)`, ns/pose ({n:,} poses)', fmt(ik['batch_ns']),
          f'`np.cos` {fmt(ik["cos_ns"])} ns/element', ik['batch_ns'] / ik['cos_ns'],
          '≤ 100 ns', ik['batch_ns'] <= 100.0)
    c = ik['compare']
    t.add('1', 'IK batch ≠ scalar, poses (status, count, singular, Δ; branches to 1e-9)',
          f'{c["mismatches"]:,} of {c["poses"]:,}', f'max |diff| {c["max_abs_diff"]:.1e}',
          None, '0', c['mismatches'] == 0)
    t.add('2', '`inverse_dynamics` scalar, µs/call', fmt(dyn['scalar_us']),
          f'`pin.rnea` {fmt(dyn["pin_us"])} µs', dyn['ratio'], 'ratio ≤ 2', dyn['ratio'] <= 2.0)
    t.add('2', '`inverse_dynamics_batch`, µs/state '
          f'({dyn["n_batch"]:,} states)', fmt(dyn['batch_us']),
          f'Python loop over `pin.rnea` {fmt(dyn["pin_us"])} µs/state',
          dyn['batch_speedup'], 'speed-up ≥ 20×', dyn['batch_speedup'] >= 20.0)
    t.add('2', '(info) `dynamics_terms` (the node\'s call) / scalar with numpy-row inputs, µs',
          f'{fmt(dyn["terms_us"])} / {fmt(dyn["ours_rows_us"])}',
          f'`pin.rnea` {fmt(dyn["pin_us"])} µs',
          dyn['terms_us'] / dyn['pin_us'])


def services_rows(t: Table, r: dict):
    for executor in ('single', 'multi', 'events'):
        res = r['rtt'].get(executor)
        if res is None:
            continue
        label = {'single': 'installed node (the lean loop, solve_ik_batch on its worker '
                           'thread; Trigger on rclpy.spin)',
                 'multi': 'MultiThreadedExecutor',
                 'events': 'experimental EventsExecutor'}[executor]
        if not res.get('reliable'):
            t.add('3', f'IK round trip, {label}', 'unreliable', res.get('error', '?'), None,
                  '—' if executor != 'single' else 'ratio to replay ≤ 1.05',
                  None if executor != 'single' else False)
            continue
        ik, tr = res['ik'], res['trigger']
        headline = executor == 'single'
        pooled = res.get('p50_ratio_pooled', ik['p50_us'] / tr['p50_us'])
        if headline and 'replay' in res:
            rp = res['replay']
            over = res['ik_over_replay_pooled']
            t.add('3', f'IK round trip p50, µs — {label} ({ik["calls"]:,} calls, interleaved '
                  'one by one with Trigger and replay)', fmt(ik['p50_us']),
                  f'replay on rclpy.spin (`serve.py replay_ik single`) {fmt(rp["p50_us"])} µs (median of the '
                  f'per-repeat ratios {fmt(res["ik_over_replay_median"])}); Trigger '
                  f'{fmt(tr["p50_us"])} µs, IK / Trigger {fmt(pooled)}', over,
                  'ratio to replay ≤ 1.05', over <= 1.05)
            t.add('3', '(info) the contract\'s own cost: replay / Trigger, p50',
                  f'{fmt(rp["p50_us"])} / {fmt(tr["p50_us"])}', 'Trigger',
                  rp['p50_us'] / tr['p50_us'])
        else:
            t.add('3', f'IK round trip p50, µs — {label} ({ik["calls"]:,} calls)',
                  fmt(ik['p50_us']), f'Trigger {fmt(tr["p50_us"])} µs (median of the '
                  f'per-repeat ratios {fmt(res["p50_ratio_median"])})', pooled, '(option)')
        t.add('3', f'IK round trip p99, µs — {label}', fmt(ik['p99_us']),
              f'Trigger {fmt(tr["p99_us"])} µs', res['p99_ratio'])
        batch = res.get('batch')
        if batch is None:
            continue
        if 'error' in batch:
            t.add('3', 'IK batch service', 'unreliable', batch['error'], None,
                  '≤ 5× one solve_ik', False)
            continue
        b = batch['small']
        t.add('3', f'`solve_ik_batch` round trip p50, µs, {b["poses"]:,} poses per call '
              f'({b["calls"]} calls interleaved with solve_ik)', fmt(b['batch_p50_us']),
              f'one solve_ik {fmt(b["ik_p50_us"])} µs ({fmt(b["ns_per_pose"])} ns per pose '
              'end to end)', b['ratio'], '≤ 5×', b['ratio'] <= 5.0)
        for key, label in (('large', ''), ('follow_path', ', follow_path')):
            big = batch[key]
            t.add('3', f'(info) `solve_ik_batch` of {big["poses"]:,} poses{label}: round trip s; '
                  'node peak RSS MiB (before); solve_ik calls from the same client node '
                  'meanwhile, p50 / max µs',
                  f'{big["seconds"]:.2f} s; {big["peak_rss_mib"]:.0f} ({big["peak_before_mib"]:.0f}); '
                  f'{big["ik_calls_during"]}, {fmt(big["ik_during_p50_us"])} / '
                  f'{fmt(big["ik_during_max_us"])}', '—')
        probe_rows(t, batch, 'installed node (lean loop, batch on a worker thread)', True)
        single = batch.get('single', {})
        if 'error' in single:
            t.add('3', '(info) 10⁶ batch, RRPIKNode on rclpy.spin (before)', 'unreliable',
                  single['error'])
        elif single:
            probe_rows(t, single, 'RRPIKNode on rclpy.spin\'s SingleThreadedExecutor (before)',
                       False)


def probe_rows(t: Table, batch: dict, label: str, bar: bool):
    """Rows of the separate solve_ik caller (bench/ik_probe.py) idle and during batches.

    The bar: its longest wait during the 10^5-pose batches (an unanswered call counts as its
    10 s time-out); the 10^6-pose ones are information.
    """
    probe = batch['probe']
    idle = probe['idle']
    idle_text = (f'idle {fmt(idle["p50_us"])} / {fmt(idle["p99_us"])} / {fmt(idle["max_us"])} '
                 f'({idle["calls"]} calls)')
    keys = [('medium', f'{batch["medium"]["calls"]} back-to-back 10⁵ batches (p50 '
                       f'{batch["medium"]["p50_s"]:.2f} s each)')] if 'medium' in probe else []
    keys += [(key, f'a 10⁶ batch{name} ({batch[key]["seconds"]:.2f} s)')
             for key, name in (('large', ''), ('follow_path', ', follow_path'))]
    for key, during in keys:
        p = probe[key]
        t.add('3', f'(info) {label}: solve_ik round trip from another client process during '
              f'{during}, p50 / p99 / max µs ({p["calls"]} calls)',
              f'{fmt(p["p50_us"])} / {fmt(p["p99_us"])} / {fmt(p["max_us"])}',
              f'{idle_text}; {probe["missing"]} unanswered in all', p['p99_us'] / idle['p99_us'])
    if bar and 'medium' in probe:
        worst = probe['medium']['max_us']
        t.add('3', f'solve_ik max wait during 10⁵-pose batches, ms — {label}, another client '
              'process', fmt(worst / 1e3), f'idle max {fmt(idle["max_us"] / 1e3)} ms', None,
              '≤ 50 ms', worst <= 50e3)
        large = max(probe[key]['max_us'] for key in ('large', 'follow_path'))
        t.add('3', f'(info) solve_ik max wait during the 10⁶-pose batches, ms — {label}',
              fmt(large / 1e3), f'idle max {fmt(idle["max_us"] / 1e3)} ms')


def lean_rows(t: Table, section: str, label: str, s: dict, subject: str, echo: str,
              before: str = ''):
    """The lean-loop bars of one dynamics node against the echo node on rclpy.spin.

    ``s``: the summaries by 'name@rate' (topics.stream_phases); ``subject``: the node with
    joint_efforts subscribed, ``subject``_gravity and ``subject``_all the same node with only
    gravity_efforts and with all three outputs subscribed; ``before``: the node on rclpy.spin.
    """
    e1 = s[f'{echo}@1000']
    for rate in ('1000', '2000', '5000'):
        d, e = s[f'{subject}@{rate}'], s[f'{echo}@{rate}']
        t.add(section, f'{label} lost at {int(rate) // 1000} kHz (all repeats)',
              f'{d["lost_total"]:,} of {d["sent_total"]:,}',
              f'echo lost {e["lost_total"]:,} of {e["sent_total"]:,}', None, '0',
              d['lost_total'] == 0)
    for key, outputs, bar in (('gravity', 'only gravity_efforts subscribed', 0.6),
                              ('all', 'all three outputs subscribed', 0.8)):
        d = s[f'{subject}_{key}@1000']
        ratio = d['cpu_us_per_state'] / e1['cpu_us_per_state']
        t.add(section, f'{label} CPU per state at 1 kHz, µs (all threads), {outputs}',
              fmt(d['cpu_us_per_state']), f'echo (rclpy.spin) {fmt(e1["cpu_us_per_state"])} µs',
              ratio, f'≤ {bar}× echo', ratio <= bar)
    d1 = s[f'{subject}@1000']
    t.add(section, f'(info) {label} CPU per state at 1 kHz, µs, joint_efforts subscribed',
          fmt(d1['cpu_us_per_state']), f'echo {fmt(e1["cpu_us_per_state"])} µs',
          d1['cpu_us_per_state'] / e1['cpu_us_per_state'])
    if before and f'{before}@1000' in s:
        b = s[f'{before}@1000']
        t.add(section, '(info) the same node on rclpy.spin (before): CPU per state at 1 kHz, '
              'µs; latency p99 µs', f'{fmt(b["cpu_us_per_state"])}; {fmt(b["p99_us"])}',
              f'lean loop {fmt(d1["cpu_us_per_state"])}; {fmt(d1["p99_us"])}',
              b['cpu_us_per_state'] / d1['cpu_us_per_state'])
    da = s[f'{subject}_all@1000']
    t.add(section, '(info) all three subscribed, 1 kHz: outputs received joint_efforts / '
          'dynamics_terms / gravity_efforts; latency p99 µs',
          f'{da["received_total"]:,} / {da["terms_received_total"]:,} / {da["gravity_received_total"]:,} of '
          f'{da["sent_total"]:,}; {fmt(da["p99_us"])}', '—')
    t.add(section, f'{label} latency p99 at 1 kHz, µs (stamp → receipt)', fmt(d1['p99_us']),
          f'echo {fmt(e1["p99_us"])} µs', d1['p99_us'] / e1['p99_us'], '≤ echo',
          d1['p99_us'] <= e1['p99_us'])
    t.add(section, f'(info) {label} latency p50 at 1 kHz; p50 / p99 at 5 kHz, µs',
          f'{fmt(d1["p50_us"])}; {fmt(s[f"{subject}@5000"]["p50_us"])} / '
          f'{fmt(s[f"{subject}@5000"]["p99_us"])}',
          f'echo {fmt(e1["p50_us"])}; {fmt(s[f"{echo}@5000"]["p50_us"])} / '
          f'{fmt(s[f"{echo}@5000"]["p99_us"])}')
    rates = [key.split('@')[1] for key in s if key.startswith(f'{subject}@')
             and key.split('@')[1] != '2000']
    # The capacity: the highest output rate over the input rates (flooding makes DDS drop
    # most samples, which costs the node CPU too, so the flood is not always the highest).
    dmax = max(s[f'{subject}@{r}']['recv_rate'] for r in rates)
    emax = max(s[f'{echo}@{r}']['recv_rate'] for r in rates)
    t.add(section, f'{label} max sustained rate: highest output rate over '
          + ', '.join('flood' if r == '0' else f'{int(r) // 1000} kHz' for r in rates)
          + '; outputs/s', fmt(dmax), f'echo {fmt(emax)}/s', dmax / emax, '≥ 2× echo',
          dmax / emax >= 2.0)
    t.add(section, '(info) output rate at ' + ', '.join(
        'flood' if r == '0' else f'{int(r) // 1000} kHz' for r in rates) + ' input, outputs/s',
        ' / '.join(fmt(s[f'{subject}@{r}']['recv_rate']) for r in rates),
        'echo ' + ' / '.join(fmt(s[f'{echo}@{r}']['recv_rate']) for r in rates))
    if 'relay@5000' in s and section == '4':
        floor_rows(t, section, s, rates, echo)
    d5, e5 = s[f'{subject}@5000'], s[f'{echo}@5000']
    t.add(section, '(info) at 5 kHz: node CPU per output received µs; publisher CPU per message '
          f'sent µs; machine busy, cores (of {os.cpu_count()}); lost per repeat; the '
          'publisher at most behind its schedule, ms',
          f'{fmt(d5["cpu_us_per_msg"])}; {fmt(d5["publisher_cpu_us_per_msg"])}; '
          f'{fmt(d5["machine_busy_cores"])}; {" / ".join(map(str, d5["lost_runs"]))}; '
          f'{fmt(d5["publisher_late_max_ms"])}',
          f'echo {fmt(e5["cpu_us_per_msg"])}; {fmt(e5["publisher_cpu_us_per_msg"])}; '
          f'{fmt(e5["machine_busy_cores"])}; {" / ".join(map(str, e5["lost_runs"]))}; '
          f'{fmt(e5["publisher_late_max_ms"])}')


def floor_rows(t: Table, section: str, s: dict, rates, echo: str):
    """Info rows of the relay: raw bytes in, the same bytes out on the lean loop, no work.

    What any Python node costs on this machine's rclpy and Fast DDS before it does anything:
    the floor under the lean-loop bars.
    """
    kilohertz = ('1000', '2000', '5000')
    lost = ' / '.join(f'{s[f"relay@{rate}"]["lost_total"]:,}' for rate in kilohertz)
    sent = ' / '.join(f'{s[f"relay@{rate}"]["sent_total"]:,}' for rate in kilohertz)
    t.add(section, '(info) the floor: raw bytes relayed on the lean loop (no conversion, no '
          'work), lost at 1 / 2 / 5 kHz; at 5 kHz per repeat; latency p99 at 5 kHz µs',
          f'{lost} of {sent}; {" / ".join(map(str, s["relay@5000"]["lost_runs"]))}; '
          f'{fmt(s["relay@5000"]["p99_us"])}', '—')
    rmax = max(s[f'relay@{r}']['recv_rate'] for r in rates if f'relay@{r}' in s)
    emax = max(s[f'{echo}@{r}']['recv_rate'] for r in rates)
    r1, r5 = s['relay@1000'], s['relay@5000']
    t.add(section, '(info) the floor: max sustained rate (1, 5, 10 kHz), outputs/s; CPU per '
          'state at 1 kHz, µs; at 5 kHz CPU per output µs, machine busy cores',
          f'{fmt(rmax)}; {fmt(r1["cpu_us_per_state"])}; {fmt(r5["cpu_us_per_msg"])}, '
          f'{fmt(r5["machine_busy_cores"])}',
          f'echo {fmt(emax)}/s; {fmt(s[f"{echo}@1000"]["cpu_us_per_state"])} µs',
          rmax / emax)


def topics_rows(t: Table, r: dict, s: dict):
    lean_rows(t, '4', 'ppr_dynamics', s, 'dyn', 'echo', 'dyn_rclpy')
    c = r.get('per_message')
    if c:
        t.add('4', '(info) reading one JointState in-process, µs: kinodyn JointStateReader',
              fmt(c['reader_us']), f"rclpy deserialize_message {fmt(c['deserialize_us'])} µs",
              c['reader_us'] / c['deserialize_us'])
        t.add('4', '(info) a warning that is not due, µs per call: kinodyn Throttle.due',
              fmt(c['throttle_us']), f"rclpy throttle_duration_sec {fmt(c['rclpy_throttle_us'])} µs",
              c['throttle_us'] / c['rclpy_throttle_us'])
        if 'written_us' in c:
            t.add('4', "(info) the three outputs of one state as bytes in-process, µs: "
                  'kinodyn.ros.cdr writers', fmt(c['written_us']),
                  f"messages filled + rclpy serialize_message {fmt(c['converted_us'])} µs",
                  c['written_us'] / c['converted_us'])
    if 'node_counted_lost' in r:
        t.add('4', '(info) states lost over the whole run, counted by the node itself (its '
              'final log line) / measured (published − received)',
              f'{r["node_counted_lost"]:,} / {r["dyn_sent"] - r["dyn_received"]:,}', '—')


def memory_rows(t: Table, services: dict, topics: dict):
    def growth(marks):
        (a, ra), (b, rb) = sorted(((int(k), v) for k, v in marks.items()))[::len(marks) - 1]
        return a, b, ra, rb, rb - ra

    for label, subject, baseline, mem in (('IK node, requests', 'ik', 'Trigger server', services),
                                          ('dynamics node, messages', 'dyn', 'echo node', topics)):
        if len(mem.get(subject, {})) < 2:
            t.add('5', f'RSS growth, {label}', 'not measured', mem.get('error', '?'), None,
                  '≤ 5 MiB', False)
            continue
        a, b, ra, rb, g = growth(mem[subject])
        base = '—'
        key = 'trigger' if subject == 'ik' else 'echo'
        if len(mem.get(key, {})) >= 2:
            ba, bb, _, _, gb = growth(mem[key])
            base = f'{baseline} {gb:+.2f} MiB ({ba:,} → {bb:,})'
        t.add('5', f'RSS growth {a:,} → {b:,} {label}, MiB ({ra:.1f} → {rb:.1f})', f'{g:+.2f}',
              base, None, '≤ 5 MiB', g <= 5.0 and b >= 10**5)


def urdf_rows(t: Table, r: dict, s: dict):
    import urdf
    u, p = s['urdf'], s['ppr']
    cpu = u['cpu_us_per_msg'] / p['cpu_us_per_msg']
    t.add('6', 'urdf_dynamics on the PPR stream at 1 kHz: node CPU per message, µs',
          fmt(u['cpu_us_per_msg']), f'ppr_dynamics {fmt(p["cpu_us_per_msg"])} µs', cpu,
          '≤ 1.2×', cpu <= 1.2)
    p99 = u['p99_us'] / p['p99_us']
    t.add('6', 'urdf_dynamics on the PPR stream at 1 kHz: latency p99, µs', fmt(u['p99_us']),
          f'ppr_dynamics {fmt(p["p99_us"])} µs', p99, '≤ 1.2×', p99 <= 1.2)
    t.add('6', '(info) … latency p50, µs; lost', f'{fmt(u["p50_us"])}; {u["lost_total"]:,} of '
          f'{u["sent_total"]:,}', f'ppr_dynamics {fmt(p["p50_us"])}; {p["lost_total"]:,} of '
          f'{p["sent_total"]:,}', u['p50_us'] / p['p50_us'])
    lean_rows(t, '6', 'urdf_dynamics, 6-joint arm', s, 'arm6', 'echo6')
    sv = r['services']
    tr, dy = sv['arm6'], sv['dynamics']
    ec, pp = sv['echo'], sv['ppr']
    t.add('6', f'`compute_trajectory_efforts`, {urdf.POINTS:,} points of 6 joints, round trip '
          f'p50, µs ({tr["calls"]} calls, interleaved call by call with the echo)',
          fmt(tr['p50_us']), f'a server answering it unchanged (`serve.py trajectory_echo`) '
          f'{fmt(ec["p50_us"])} µs (ratio: median of the per-block ratios)',
          sv['echo_ratio_median'], '≤ 1.3× echo', sv['echo_ratio_median'] <= 1.3)
    t.add('6', f'(info) the same {urdf.POINTS:,}-point round trip against one '
          '`compute_dynamics` (the bar before); ppr_dynamics (3 joints), p50 µs',
          f'{fmt(sv["ratio_median"])}×; {fmt(pp["p50_us"])}',
          f'`compute_dynamics` p50 {fmt(dy["p50_us"])} µs ({dy["calls"]:,} calls)')


def pose_ik_rows(t: Table, r: dict):
    c = r['core']
    t.add('7', f'urdf_ik core `ChainIK.solve`, UR5, µs/pose ({c["poses"]:,} poses; EAIK, the '
          'FK check of every branch, limits, order)', fmt(c['solve_us']),
          f'EAIK\'s own call {fmt(c["eaik_us"])} µs', c['solve_us'] / c['eaik_us'], '≤ 30 µs',
          c['solve_us'] <= 30.0)
    t.add('7', '(info) urdf_ik core `ChainIK.solve_batch`, µs/pose', fmt(c['batch_us']),
          f'`solve` {fmt(c["solve_us"])} µs', c['batch_us'] / c['solve_us'])
    t.add('7', f'(info) one `solve` after a {c["pause_ms"]:g} ms pause (as between a node\'s '
          f'requests), thread CPU µs, median of {c["paused_poses"]} poses',
          fmt(c['paused_us']), f'the same call again at once {fmt(c["back_to_back_us"])} µs',
          c['paused_us'] / c['back_to_back_us'])
    ik, rp = r['ik'], r['replay']
    t.add('7', f'`solve_ik` (urdf_ik, UR5) round trip p50, µs ({ik["calls"]:,} calls interleaved '
          'one by one with the replay server)', fmt(ik['p50_us']),
          f'replay (`serve.py replay_pose_ik node`) {fmt(rp["p50_us"])} µs', r['ratio'],
          'ratio ≤ 1.1', r['ratio'] <= 1.1)
    b = r['batch']
    t.add('7', f'`solve_ik_batch` round trip of {b["poses"]:,} poses, s ({b["rounds"]} rounds '
          'interleaved with the core)', f'{b["service_s"]:.3f}',
          f'core `solve_batch` of the same poses in-process {b["core_s"]:.3f} s', b['ratio'],
          '≤ 1.5×', b['ratio'] <= 1.5)


def sim_rows(t: Table, r: dict, s: dict):
    u, p, loop = s['urdf_sim'], s['ppr_sim'], r['loop']
    t.add('8', 'urdf_sim, 7-joint arm (Panda + mimic finger pair), 1 ms step: real-time factor '
          'it can reach (simulated time / node CPU time; median of '
          f'{r["reps"]} runs of {r["seconds"]:g} s)', fmt(u['capacity_rtf']),
          f'ppr_sim {fmt(p["capacity_rtf"])}', u['capacity_rtf'] / p['capacity_rtf'], '≥ 1',
          u['capacity_rtf'] >= 1.0)
    t.add('8', 'urdf_sim, the same: node CPU per simulated step, µs (all threads; joint_states '
          'at 500 Hz included)', fmt(u['cpu_us_per_step']),
          f'ppr_sim {fmt(p["cpu_us_per_step"])} µs', u['cpu_us_per_step'] / p['cpu_us_per_step'])
    t.add('8', '(info) real-time factor paced by the timer (simulated / wall time)',
          fmt(u['paced_rtf']), f'ppr_sim {fmt(p["paced_rtf"])}')
    core = r['core_us']
    t.add('8', '(info) the simulation core alone, in process: µs per RK4 step (Panda, M + '
          'nle + solve ×4)', fmt(core['urdf']), f'PPR closed form {fmt(core["ppr"])} µs',
          core['urdf'] / core['ppr'])
    t.add('8', 'closed loop urdf_dynamics → urdf_sim (UR5) at 1 kHz, '
          f'{loop["wall_s"]:.0f} s: states lost (counted by urdf_dynamics)',
          f'{loop["dynamics_lost"]:,} of {loop["published"]:,} published',
          f'{loop["dynamics_accepted"]:,} accepted from the first received on; '
          f'{loop["commands_accepted"]:,} commands accepted by urdf_sim', None, '0',
          loop['dynamics_lost'] == 0)


def update_doc(table_md: str, header: str) -> None:
    path = common.ROOT / 'BENCHMARKS.md'
    text = path.read_text()
    if START_MARK not in text or END_MARK not in text:
        raise SystemExit(f'{path} has no {START_MARK} ... {END_MARK} section')
    before, rest = text.split(START_MARK, 1)
    _, after = rest.split(END_MARK, 1)
    path.write_text(before + START_MARK + '\n' + header + '\n' + table_md + END_MARK + after)


def watchdog(seconds: float):
    def fire():
        print(f'\nbench: deadline of {seconds:g} s reached, stopping everything', flush=True)
        common.stop_all(1.0)
        os._exit(3)
    timer = threading.Timer(seconds, fire)
    timer.daemon = True
    timer.start()
    return timer


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true')
    parser.add_argument('--only', default='cores,services,topics,urdf,pose_ik,sim')
    parser.add_argument('--update-doc', action='store_true')
    parser.add_argument('--deadline', type=float, default=1080.0)
    args = parser.parse_args()
    sections = set(args.only.split(','))
    watchdog(args.deadline)
    started = time.time()
    info = common.machine_info()
    info['ros_domain_id'] = str(DOMAIN)
    print('bench: ' + ', '.join(f'{k}={v}' for k, v in info.items()), flush=True)
    results, failed = {'machine': info, 'quick': args.quick}, []
    table = Table()

    def section(name, fn):
        t = time.time()
        print(f'bench: {name} ...', flush=True)
        try:
            results[name] = fn()
        except Exception:      # noqa: BLE001 - report and go on with the other sections
            failed.append(name)
            results[name] = {'error': traceback.format_exc()}
            print(results[name]['error'], file=sys.stderr, flush=True)
        print(f'bench: {name} done in {time.time() - t:.0f} s', flush=True)

    if 'cores' in sections:
        import cores
        section('cores', lambda: cores.run(args.quick))
    rclpy.init()
    pending, caller = None, None
    try:
        if 'services' in sections:
            import services

            def run_services():
                nonlocal pending, caller
                out, pending, caller = services.run(args.quick)
                return out
            section('services', run_services)
        if 'topics' in sections:
            import topics
            section('topics', lambda: topics.run(args.quick))
        # Memory, last marks: the IK node's 10^5 requests and the dynamics node's 10^5
        # messages overlapped (each is CPU-bound on one core; sequentially they take ~2 min).
        t = time.time()
        print(f'bench: memory (to {10**4 if args.quick else 10**5:,} requests and messages) ...',
              flush=True)
        worker = None
        if pending is not None:
            worker = threading.Thread(target=lambda: services.finish_memory(
                pending, services.memory_count(args.quick)), daemon=True)
            worker.start()
        if 'topics' in results and '_live' in results['topics']:
            try:
                topics.finish_memory(results['topics'])
            except Exception:      # noqa: BLE001
                failed.append('topics')
                print(traceback.format_exc(), file=sys.stderr, flush=True)
        if worker is not None:
            worker.join(240.0)
        print(f'bench: memory done in {time.time() - t:.0f} s', flush=True)
        if 'urdf' in sections:
            import urdf
            section('urdf', lambda: urdf.run(args.quick))
        if 'pose_ik' in sections:
            import pose_ik
            section('pose_ik', lambda: pose_ik.run(args.quick))
        if 'sim' in sections:
            import sim
            section('sim', lambda: sim.run(args.quick))
    finally:
        if caller is not None:
            caller.close()
        common.stop_all()
        rclpy.try_shutdown()

    for name, rows in (('cores', lambda: cores_rows(table, results['cores'])),
                       ('services', lambda: services_rows(table, results['services'])),
                       ('topics', lambda: topics_rows(
                           table, results['topics'], topics.summarise(results['topics'])))):
        if name in results and name not in failed:
            try:
                rows()
            except Exception:      # noqa: BLE001
                failed.append(name)
                print(traceback.format_exc(), file=sys.stderr)
    if 'services' in results and 'topics' in results and not failed:
        memory_rows(table, results['services'].get('memory', {}),
                    results['topics'].get('memory', {}))
    for name, rows in (('urdf', urdf_rows), ('sim', sim_rows)):
        if name in results and name not in failed:
            try:
                rows(table, results[name], sys.modules[name].summarise(results[name]))
            except Exception:      # noqa: BLE001
                failed.append(name)
                print(traceback.format_exc(), file=sys.stderr)
    if 'pose_ik' in results and 'pose_ik' not in failed:
        try:
            pose_ik_rows(table, results['pose_ik'])
        except Exception:      # noqa: BLE001
            failed.append('pose_ik')
            print(traceback.format_exc(), file=sys.stderr)
    if 'topics' in results and 'topics' not in failed:
        results['topics_summary'] = topics.summarise(results['topics'])
    if 'urdf' in results and 'urdf' not in failed:
        results['urdf_summary'] = urdf.summarise(results['urdf'])

    elapsed = time.time() - started
    header = (f'Run of {time.strftime("%Y-%m-%d %H:%M %Z")}{" (--quick)" if args.quick else ""}, '
              f'{elapsed:.0f} s: {info.get("cpu", "?")}, {info["cores"]} cores, '
              f'Python {info["python"]}, rclpy {info.get("rclpy", "?")}, numpy {info["numpy"]}, '
              f'Pinocchio {info.get("pinocchio", "?")}, {info["rmw"]}; load average at start '
              f'{info["load"]}.\n')
    table_md = table.markdown()
    print('\n' + header + '\n' + table_md, flush=True)
    common.RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    (common.RESULTS_DIR / 'latest.md').write_text(header + '\n' + table_md)
    (common.RESULTS_DIR / 'latest.json').write_text(json.dumps(results, indent=1, default=str))
    if args.update_doc and not failed:
        update_doc(table_md, header)
        print('bench: BENCHMARKS.md updated', flush=True)
    print(f'bench: results in {common.RESULTS_DIR}/latest.md, latest.json ({elapsed:.0f} s)',
          flush=True)
    if failed:
        print(f'bench: sections that could not run: {", ".join(failed)}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
