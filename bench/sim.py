# SPDX-License-Identifier: Apache-2.0
"""Section 8: the simulators: urdf_sim on a 7-joint arm against ppr_sim, and the closed loop.

Processes (each its own, in its own namespace): the installed ``urdf_sim_node`` on the Panda test
fixture (``src/kinodyn/test/fixtures/panda.urdf``: 7 joints and the hand's finger pair, one of
them a mimic joint: 8 independent joints, the M + nle + solve path), ``ppr_sim_node`` on
config/ppr_dynamics.yaml, both at a 1 ms step publishing at 500 Hz; then the closed loop of
``urdf_dynamics_node`` (gravity_efforts remapped onto effort_commands) and ``urdf_sim_node`` on
the installed UR5 description at 1 kHz.

A. Each simulator runs ``seconds`` of wall time from its 'ready' line, ``reps`` times
   interleaved: its CPU time (all threads, /proc) over that window and the simulated time
   it reached (its final log line). CPU per step = CPU / steps; the real-time factor it can
   reach is simulated time / CPU time (the node itself is paced by its timer to 1).
B. The closed loop at 1 kHz for ``seconds``: joint states urdf_sim published (its final log
   line) and the states urdf_dynamics counted lost (gaps in the publication sequence numbers,
   its final log line); the commands urdf_sim accepted.
"""
import re
import time
from pathlib import Path

from common import cpu_seconds, log_path, median, ROOT, start_node, wait_until
from kinodyn.core import ppr, rigid_body, simulation, urdf
from kinodyn.tools import demo_motion
from kinodyn.tools.processes import config_file, description_file as installed_description
import urdf as urdf_section

PANDA = ROOT / 'src' / 'kinodyn' / 'test' / 'fixtures' / 'panda.urdf'
SIMULATED = re.compile(r'simulated ([0-9.]+) s: (\d+) joint states published; effort commands '
                       r'(\d+) accepted')
DYNAMICS = re.compile(r'joint states since start: (\d+) accepted, \d+ rejected, (\d+) lost')


def _last(pattern, path: str):
    found = pattern.findall(Path(path).read_text(errors='replace'))
    return found[-1] if found else None


def _yaml(values) -> str:
    """A list of floats as YAML that reads back as doubles (with a '.' in every number)."""
    return '[' + ', '.join(f'{v:.17e}' for v in values) + ']'


def _run_sim(command, name: str, params_files, ros_args, seconds: float) -> dict:
    """Start a simulator, measure ``seconds`` of it from 'ready', stop it; its figures."""
    log = log_path(name)
    files = list(params_files)
    args = [arg for extra in files[1:] for arg in ('--params-file', extra)] + list(ros_args)
    proc = start_node(command, params_file=files[0], ros_args=args, log_path=log)
    try:
        if not wait_until(lambda: 'ready' in proc.output(), 30.0):
            raise RuntimeError(f'{name} not ready in 30 s: {proc.output()[-500:]}')
        cpu0, wall0 = cpu_seconds(proc.pid), time.monotonic()
        time.sleep(seconds)
        cpu1, wall1 = cpu_seconds(proc.pid), time.monotonic()
    finally:
        code = proc.stop(10.0)
    found = _last(SIMULATED, log)
    if found is None or code != 0:
        raise RuntimeError(f'{name} exit {code}, no final line: {proc.output()[-500:]}')
    simulated, published = float(found[0]), int(found[1])
    steps = simulated / 1e-3
    cpu = cpu1 - cpu0
    return {'simulated_s': simulated, 'wall_s': wall1 - wall0, 'cpu_s': cpu,
            'published': published, 'cpu_us_per_step': cpu / steps * 1e6,
            'paced_rtf': simulated / (wall1 - wall0), 'capacity_rtf': simulated / cpu}


PANDA_Q0 = [0.0, -0.3, 0.0, -2.0, 0.0, 2.0, 0.8, 0.02]


def core_step_us(steps: int) -> dict:
    """µs per Simulator.step in this process (no ROS): the Panda as urdf_sim, the PPR arm."""
    text = PANDA.read_text()
    arm = rigid_body.RigidBodyArm(text)
    joints = urdf.arm_joints(text)
    limits = simulation.rigid_body_limits(arm, joints)
    dynamics = simulation.rigid_body_dynamics(arm, simulation.rigid_body_damping(arm, joints))
    sims = {'urdf': simulation.Simulator(dynamics, PANDA_Q0, (0.0,) * arm.n, 1e-3,
                                         limits.position, velocity_limits=limits.velocity),
            'ppr': simulation.PPRSimulator(ppr.PPRParams(2.0, 1.5, 0.5, 0.4), (0.0, 0.0, 0.3),
                                           (0.0, 0.0, 0.0), 1e-3)}
    out = {}
    for name, sim in sims.items():
        tau = (0.0,) * sim.n
        best = float('inf')
        for _ in range(3):
            t = time.perf_counter()
            for _ in range(steps):
                sim.step(tau)
            best = min(best, (time.perf_counter() - t) / steps * 1e6)
        out[name] = best
    return out


def run(quick: bool = False) -> dict:
    seconds, reps = (3.0, 1) if quick else (8.0, 3)
    panda = urdf_section.description_file('sim_panda', PANDA.read_text())
    out = {'seconds': seconds, 'reps': reps, 'urdf_sim': [], 'ppr_sim': [],
           'core_us': core_step_us(500 if quick else 2000)}
    for rep in range(reps):
        out['urdf_sim'].append(_run_sim(
            ['urdf_sim_node'], f'sim_urdf_{rep}', [config_file('urdf_sim.yaml'), panda],
            ['-r', '__ns:=/s_urdf', '-p', f'initial_position:={_yaml(PANDA_Q0)}'], seconds))
        out['ppr_sim'].append(_run_sim(
            ['ppr_sim_node'], f'sim_ppr_{rep}', [config_file('ppr_dynamics.yaml')],
            ['-r', '__ns:=/s_ppr'], seconds))
    # B. the closed loop at 1 kHz on the UR5
    description = Path(installed_description(demo_motion.UR5_DESCRIPTION)).read_text()
    q0 = list(demo_motion.UR5_HOLD_POSITION)
    hold = rigid_body.RigidBodyArm(description).gravity_effort(q0).tolist()
    ur5 = urdf_section.description_file('sim_ur5', description)
    dyn_log = log_path('sim_loop_dynamics')
    dynamics = start_node(['urdf_dynamics_node'], params_file=config_file('urdf_dynamics.yaml'),
                          ros_args=['--params-file', ur5, '-r', '__ns:=/s_loop',
                                    '-r', 'gravity_efforts:=effort_commands'], log_path=dyn_log)
    try:
        if not wait_until(lambda: 'ready' in dynamics.output(), 30.0):
            raise RuntimeError(f'urdf_dynamics not ready: {dynamics.output()[-500:]}')
        loop = _run_sim(['urdf_sim_node'], 'sim_loop', [config_file('urdf_sim.yaml'), ur5],
                        ['-r', '__ns:=/s_loop', '-p', 'publish_rate:=1000.0',
                         '-p', f'initial_position:={_yaml(q0)}',
                         '-p', f'initial_effort:={_yaml(hold)}'],
                        seconds * 2)
    finally:
        code = dynamics.stop(10.0)
    found = _last(DYNAMICS, dyn_log)
    if found is None or code != 0:
        raise RuntimeError(f'urdf_dynamics exit {code}: {dynamics.output()[-500:]}')
    accepted = int(_last(SIMULATED, log_path('sim_loop'))[2])
    loop.update({'dynamics_accepted': int(found[0]), 'dynamics_lost': int(found[1]),
                 'commands_accepted': accepted})
    out['loop'] = loop
    return out


def summarise(r: dict) -> dict:
    def med(runs, key):
        return median([run[key] for run in runs])

    return {name: {key: med(r[name], key) for key in ('cpu_us_per_step', 'paced_rtf',
                                                       'capacity_rtf', 'simulated_s')}
            for name in ('urdf_sim', 'ppr_sim')}
