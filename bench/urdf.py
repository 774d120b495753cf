# SPDX-License-Identifier: Apache-2.0
"""Section 6: urdf_dynamics, on the PPR stream against ppr_dynamics, on a 6-joint arm, and the
trajectory service.

Processes (each its own, in its own namespace): the installed ``ppr_dynamics_node`` (/u_ppr,
config/ppr_dynamics.yaml); the installed ``urdf_dynamics_node`` on the installed PPR URDF
(/u_urdf) and on the 6-joint test fixture ``src/kinodyn/test/fixtures/arm6.urdf`` (/u_arm6),
each with config/urdf_dynamics.yaml and a parameter file that holds the description (a block
scalar: the fixture's comments hold ': ', which ``-p name:=value`` would read as YAML);
``serve.py trajectory_echo`` (/u_echo), a ComputeTrajectoryEfforts server that answers the
request unchanged; the publisher (``publisher.py``, the PPR or the arm6 joints) and the
receiver of section 4 (bench/topics.py).

A. The PPR stream at 1 kHz (2,000 states with velocities), ppr_dynamics and urdf_dynamics
   interleaved, ``reps`` times: each node's CPU time per message and latency p99; the ratios
   urdf / ppr are the bar (<= 1.2).
B. The 6-joint arm at 1 kHz, ``reps`` x 2,000 states: lost (sent - received) and latency p99.
C. Services, from a client in this process (bench/services.py's Client: a background
   executor, ``Client.call``): blocks of compute_dynamics calls and of compute_trajectory_efforts
   calls with a 1,000-point trajectory (positions, velocities and accelerations of a smooth
   motion), interleaved, on the arm6 node; the bar is p50(trajectory) <= 5 x p50(compute_dynamics).
   The same trajectory call on ppr_dynamics and on the echo server, for what the work and the
   messages cost.
"""
import math
import time
from pathlib import Path

import yaml

from common import (log_path, median, percentiles, RESULTS_DIR, ROOT, ScriptProcess,
                    start_node)
from kinodyn.tools.processes import config_file
from kinodyn_interfaces.srv import ComputeDynamics, ComputeTrajectoryEfforts
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

import services
import topics

ARM6 = ROOT / 'src' / 'kinodyn' / 'test' / 'fixtures' / 'arm6.urdf'
ARM6_JOINTS = ['turret', 'shoulder', 'boom', 'elbow', 'wrist', 'slide']
PPR_JOINTS = ['d1', 'd2', 'theta3']
POINTS = 1000


def description_file(name: str, text: str) -> str:
    """A parameter file giving urdf_dynamics ``text`` as robot_description; its path."""
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    path = RESULTS_DIR / f'{name}.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'robot_description': text}}}))
    return str(path)


def start_urdf_node(name: str, ns: str, description: str):
    return start_node(['urdf_dynamics_node'], params_file=config_file('urdf_dynamics.yaml'),
                      ros_args=['--params-file', description_file(name, description),
                                '-r', f'__ns:={ns}'], log_path=log_path(name))


def smooth_trajectory(names, n: int = POINTS, dt: float = 0.002) -> JointTrajectory:
    """n points of q_j = 0.3 sin(w_j t + j) with their velocities and accelerations."""
    out = JointTrajectory(joint_names=list(names))
    for k in range(n):
        t = k * dt
        w = [1.0 + 0.5 * j for j in range(len(names))]
        point = JointTrajectoryPoint(
            positions=[0.3 * math.sin(w[j] * t + j) for j in range(len(names))],
            velocities=[0.3 * w[j] * math.cos(w[j] * t + j) for j in range(len(names))],
            accelerations=[-0.3 * w[j] ** 2 * math.sin(w[j] * t + j) for j in range(len(names))])
        ns = round(t * 1e9)
        point.time_from_start.sec, point.time_from_start.nanosec = ns // 10**9, ns % 10**9
        out.points.append(point)
    return out


def timed(client, request, calls: int, check) -> list:
    """Round trips [µs] of ``calls`` sequential calls; each answer passes ``check``."""
    out = []
    for _ in range(calls):
        t = time.perf_counter()
        answer = client.call(request, timeout_sec=10.0)
        out.append((time.perf_counter() - t) * 1e6)
        if answer is None or not check(answer):
            raise RuntimeError(f'{client.srv_name}: a bad or missing answer: '
                               f'{getattr(answer, "message", None)!r}')
    return out


def run(quick: bool = False) -> dict:
    reps = 2 if quick else 3
    count = 1000 if quick else 2000
    plan = topics.rate_plan(quick)
    out = {'stream': {}, 'arm6_rates': {}, 'services': {}}
    import rclpy
    node = rclpy.create_node('bench_urdf_receiver')
    receiver = topics.Receiver(node)
    procs, caller = [], None
    try:
        ppr_proc = start_node(['ppr_dynamics_node'], params_file=config_file('ppr_dynamics.yaml'),
                              ros_args=['-r', '__ns:=/u_ppr'], log_path=log_path('u_ppr_dynamics'))
        procs.append(ppr_proc)
        ppr_urdf = Path(config_file('ppr_dynamics.yaml')).parents[1] / 'urdf' / 'ppr_arm.urdf'
        urdf_proc = start_urdf_node('u_urdf_dynamics_ppr', '/u_urdf', ppr_urdf.read_text())
        procs.append(urdf_proc)
        arm6 = {}
        for name, outputs, rates in (('arm6', topics.OUTPUTS['efforts'], tuple(plan)),
                                     ('arm6_gravity', topics.OUTPUTS['gravity'], (1000.0,)),
                                     ('arm6_all', topics.OUTPUTS['all'], (1000.0,))):
            proc = start_urdf_node(f'u_urdf_dynamics_{name}', f'/u_{name}', ARM6.read_text())
            procs.append(proc)
            arm6[name] = (proc, f'/u_{name}', outputs, rates)
        echo6 = ScriptProcess('serve.py', ['echo', 'single', '--ros-args', '-r',
                                           '__ns:=/u_echo6'], log_path=log_path('u_echo6'))
        procs.append(echo6)
        arm6['echo6'] = (echo6, '/u_echo6', topics.OUTPUTS['efforts'], tuple(plan))
        echo = ScriptProcess('serve.py', ['trajectory_echo', 'single', '--ros-args', '-r',
                                          '__ns:=/u_echo'], log_path=log_path('u_echo'))
        procs.append(echo)
        publisher = ScriptProcess('publisher.py', log_path=log_path('u_publisher'), pipes=True)
        procs.append(publisher)
        if publisher.read_line(30.0) != 'ready':
            raise RuntimeError('publisher did not start')
        bench = topics.TopicBench(node, receiver, publisher)
        targets = {'ppr': (ppr_proc, '/u_ppr', 'ppr'), 'urdf': (urdf_proc, '/u_urdf', 'ppr')}
        for name, (proc, ns, _) in targets.items():
            receiver.subscribe(f'{ns}/joint_efforts')
        for name, (proc, ns, outputs, _) in arm6.items():
            topics.subscribe_outputs(receiver, ns, outputs)
        for name, (proc, ns, arm) in targets.items():
            topics.wait_up(receiver, name, proc, ns, ('joint_efforts',))
            bench.warm_up(ns, arm)
        for name, (proc, ns, outputs, _) in arm6.items():
            topics.wait_up(receiver, name, proc, ns, outputs)
            topics.warm_up(bench, ns, outputs, 'arm6')

        # A: the PPR stream, interleaved
        runs = {'ppr': [], 'urdf': []}
        for _ in range(reps):
            for name, (proc, ns, arm) in targets.items():
                runs[name].append(bench.phase(ns, 1000.0, count, proc, arm))
        out['stream'] = runs
        # B: the 6-joint arm's lean-loop figures against an echo node fed the same states
        out['arm6_rates'] = topics.stream_phases(bench, arm6, plan, reps, 'arm6')

        # C
        caller = services.Client('bench_urdf_client')
        dyn = caller.client(ComputeDynamics, '/u_arm6/compute_dynamics')
        trajectories = {name: caller.client(ComputeTrajectoryEfforts,
                                            f'{ns}/compute_trajectory_efforts')
                        for name, ns in (('arm6', '/u_arm6'), ('ppr', '/u_ppr'),
                                         ('echo', '/u_echo'))}
        dyn_request = ComputeDynamics.Request(position=[0.1] * 6, velocity=[0.2] * 6,
                                              acceleration=[0.3] * 6)
        requests = {'arm6': ComputeTrajectoryEfforts.Request(
            trajectory=smooth_trajectory(ARM6_JOINTS)),
            'ppr': ComputeTrajectoryEfforts.Request(trajectory=smooth_trajectory(PPR_JOINTS)),
            'echo': ComputeTrajectoryEfforts.Request(trajectory=smooth_trajectory(ARM6_JOINTS))}

        def full(answer):
            return (answer.success and len(answer.trajectory.points) == POINTS
                    and len(answer.trajectory.points[-1].effort) == len(
                        answer.trajectory.joint_names))

        def echoed(answer):
            return answer.success and len(answer.trajectory.points) == POINTS

        services.first_answer(dyn, dyn_request)
        timed(dyn, dyn_request, 100, lambda a: a.success)
        for name, client in trajectories.items():
            timed(client, requests[name], 3, echoed if name == 'echo' else full)
        samples = {'dynamics': [], 'arm6': [], 'ppr': [], 'echo': []}
        ratios, echo_ratios = [], []
        blocks = 3 if quick else 5
        for _ in range(blocks):
            d = timed(dyn, dyn_request, 200, lambda a: a.success)
            a, e = [], []
            for _ in range(10):           # call by call: the bar compares these two
                a += timed(trajectories['arm6'], requests['arm6'], 1, full)
                e += timed(trajectories['echo'], requests['echo'], 1, echoed)
            samples['dynamics'] += d
            samples['arm6'] += a
            samples['echo'] += e
            ratios.append(percentiles(a, (50,))[0] / percentiles(d, (50,))[0])
            echo_ratios.append(percentiles(a, (50,))[0] / percentiles(e, (50,))[0])
            samples['ppr'] += timed(trajectories['ppr'], requests['ppr'], 4, full)
        for name, values in samples.items():
            p50, p99 = percentiles(values)
            out['services'][name] = {'calls': len(values), 'p50_us': p50, 'p99_us': p99}
        out['services']['ratio_median'] = median(ratios)
        out['services']['ratios'] = ratios
        out['services']['echo_ratio_median'] = median(echo_ratios)
        out['services']['echo_ratios'] = echo_ratios
        return out
    finally:
        if caller is not None:
            caller.close()
        topics.close(procs, receiver, node)


def summarise(out: dict) -> dict:
    summary = topics.summarise({'rates': out['arm6_rates']})
    for name, runs in out['stream'].items():
        summary[name] = {field: median([r[field] for r in runs])
                         for field in ('cpu_us_per_msg', 'p50_us', 'p99_us')}
        summary[name]['lost_total'] = sum(r['lost'] for r in runs)
        summary[name]['sent_total'] = sum(r['sent'] for r in runs)
    return summary
