# SPDX-License-Identifier: Apache-2.0
"""
The ``kinodyn`` command line, run as a process against the installed nodes.

rrp_ik_node runs in namespace /arm1 with joint names that differ from the defaults (so the
tests see that the client reads them from the node and that ``--ros-args -r __ns:=/arm1``
reaches it); ppr_dynamics_node runs in the root namespace. Both are started once for the
module, with the YAML of config/, and stopped at the end.
"""
import json
import math
import re
import signal
import subprocess
import sys
import threading
import time

from helpers import config_arm, config_ppr_params, DYNAMICS_CONFIG, IK_CONFIG
from kinodyn.core import ppr, rrp
from kinodyn.core.chain_ik import ChainIK
from kinodyn.ros.parameters import read_parameter_file
from kinodyn.tools import cli
from kinodyn.tools.processes import NodeProcess
import pytest
from rclpy.node import Node
from sensor_msgs.msg import JointState
from test_chain_ik import UR5
import yaml

IK_JOINTS = ['shoulder', 'elbow', 'slide']
ARM1 = ['--ros-args', '-r', '__ns:=/arm1']
NOBODY = ['--ros-args', '-r', '__ns:=/nobody']
WAIT = ['--timeout', '15']          # generous: the nodes are up, discovery may be slow


def ik_arm() -> rrp.RRPArm:
    """Return the arm the test's rrp_ik node runs: config/rrp_ik.yaml with IK_JOINTS."""
    return config_arm(joint_names=IK_JOINTS)


def wait_ready(node: NodeProcess, timeout: float = 40.0) -> None:
    deadline = time.monotonic() + timeout
    while 'ready' not in node.output():
        assert node.poll() is None, f'{node.argv} exited early:\n{node.output()}'
        assert time.monotonic() < deadline, f'{node.argv} not ready:\n{node.output()}'
        time.sleep(0.1)


@pytest.fixture(scope='module')
def nodes(tmp_path_factory):
    folder = tmp_path_factory.mktemp('cli_nodes')
    document = yaml.safe_load(IK_CONFIG.read_text())
    document['/**']['ros__parameters']['joint_names'] = IK_JOINTS
    ik_config = folder / 'rrp_ik.yaml'
    ik_config.write_text(yaml.safe_dump(document))
    started = []
    try:
        started.append(NodeProcess(['rrp_ik_node'], params_file=str(ik_config),
                                   ros_args=['-r', '__ns:=/arm1'],
                                   log_path=str(folder / 'rrp_ik.log')))
        started.append(NodeProcess(['ppr_dynamics_node'], params_file=str(DYNAMICS_CONFIG),
                                   log_path=str(folder / 'ppr_dynamics.log')))
        for node in started:
            wait_ready(node)
        yield started
        for node in started:
            assert node.poll() is None, node.output()
    finally:
        for node in started:
            node.stop(timeout=15.0)


def kinodyn(*args, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'kinodyn.tools.cli', *map(str, args)],
                          capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def start_kinodyn(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', 'kinodyn.tools.cli', *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL)


def kinodyn_all(*commands, timeout: float = 60.0):
    """Run several kinodyn commands at once (most of their time is DDS discovery)."""
    processes = [start_kinodyn(*args) for args in commands]
    runs = []
    try:
        for args, process in zip(commands, processes):
            out, err = process.communicate(timeout=timeout)
            runs.append(subprocess.CompletedProcess(args, process.returncode, out, err))
    finally:
        for process in processes:
            process.kill()
    return runs


def branch_rows(stdout: str):
    """Return the (theta1, theta2, d3) rows of the ik table."""
    number = r'([+-]\d+\.\d+)'
    return [tuple(float(v) for v in m.groups()[1:]) for m in re.finditer(
        rf'^\s*(\d+)\s+{number}\s+{number}\s+{number}\s*$', stdout, re.MULTILINE)]


# --------------------------------------------------------------------------------------------
# ik
# --------------------------------------------------------------------------------------------

def test_ik_prints_both_branches_as_a_table(nodes):
    pose = (1.1, 0.6, 0.0)
    run = kinodyn('ik', *pose, *WAIT, *ARM1)
    assert run.returncode == 0, run.stderr
    expected = rrp.solve_ik(ik_arm(), *pose)
    assert len(expected.solutions) == 2
    rows = branch_rows(run.stdout)
    assert len(rows) == 2, run.stdout
    for row, branch in zip(rows, expected.solutions):
        assert row == pytest.approx(branch, abs=2e-9)
    assert 'SOLVED' in run.stdout and expected.message in run.stdout
    # The column headers are the node's joint names (read from the answer), with units.
    assert 'shoulder [rad]' in run.stdout and 'slide [m]' in run.stdout
    assert f'{expected.discriminant:.9g}' in run.stdout
    assert re.search(r'^singular\s+false$', run.stdout, re.MULTILINE), run.stdout


def test_ik_json_matches_the_math_core(nodes):
    pose = (0.3, 1.4, 2.0)
    run = kinodyn('ik', *pose, '--json', *WAIT, *ARM1)
    assert run.returncode == 0, run.stderr
    answer = json.loads(run.stdout)
    expected = rrp.solve_ik(ik_arm(), *pose)
    assert answer['status'] == expected.status == rrp.IKStatus.SOLVED
    assert answer['status_name'] == 'SOLVED' and answer['success'] is True
    assert answer['message'] == expected.message
    assert answer['discriminant'] == pytest.approx(expected.discriminant, rel=1e-12)
    assert answer['singular'] is False
    assert [s['name'] for s in answer['solutions']] == [IK_JOINTS] * len(expected.solutions)
    assert [s['position'] for s in answer['solutions']] == [
        pytest.approx(b, abs=1e-12) for b in expected.solutions]
    assert answer['pose'] == {'x': 0.3, 'y': 1.4, 'theta': 2.0}


def test_ik_exit_code_says_whether_it_was_solved(nodes):
    arm = ik_arm()
    cases = {  # pose: (exit code, status, number of branches, singular)
        (0.5, -1.0, 0.0): (0, rrp.IKStatus.SOLVED, 1, True),          # workspace boundary
        (0.0, 3.0, 0.0): (1, rrp.IKStatus.UNREACHABLE, 0, False),
        (-2.0, 0.0, 0.0): (1, rrp.IKStatus.OUT_OF_LIMITS, 0, False),   # needs d3 < 0
    }
    runs = kinodyn_all(*[('ik', *pose, '--json', *WAIT, *ARM1) for pose in cases],
                       ('ik', 'nan', 0, 0, *WAIT, *ARM1))
    for pose, run in zip(cases, runs):
        code, status, count, singular = cases[pose]
        assert run.returncode == code, (pose, run.stdout, run.stderr)
        answer = json.loads(run.stdout)
        assert answer['status'] == status == rrp.solve_ik(arm, *pose).status, answer
        assert len(answer['solutions']) == count and answer['singular'] is singular
        assert answer['message'] == rrp.solve_ik(arm, *pose).message
    # Invalid input: NaN goes to the node, which says INVALID_INPUT.
    run = runs[-1]
    assert run.returncode == 1, run.stderr
    assert 'INVALID_INPUT' in run.stdout and 'branches       none' in run.stdout


# --------------------------------------------------------------------------------------------
# fk
# --------------------------------------------------------------------------------------------

def test_fk_reads_the_joint_names_from_the_node_and_matches_the_core(nodes):
    joints = (0.3, 1.2, 0.5)
    run, text = kinodyn_all(('fk', *joints, '--json', *WAIT, *ARM1),
                            ('fk', -2.0, 0.4, 1.5, *WAIT, *ARM1))
    assert run.returncode == 0, run.stderr
    answer = json.loads(run.stdout)
    assert answer['joint_state']['name'] == IK_JOINTS      # from rrp_ik's joint_names
    x, y, phi = rrp.forward_kinematics(ik_arm(), *joints)
    assert answer['pose'] == pytest.approx({'x': x, 'y': y, 'theta': phi}, abs=1e-12)
    assert answer['success'] is True

    assert text.returncode == 0, text.stderr
    x, y, phi = rrp.forward_kinematics(ik_arm(), -2.0, 0.4, 1.5)
    match = re.search(r'x = (\S+) m, y = (\S+) m, phi = (\S+) rad', text.stdout)
    assert match, text.stdout
    assert [float(v) for v in match.groups()] == pytest.approx([x, y, phi], abs=1e-8)


def test_fk_with_names_the_node_does_not_know_exits_1(nodes):
    run, ok = kinodyn_all(('fk', 0.3, 1.2, 0.5, '--names', 'theta1', 'theta2', 'd3', *WAIT, *ARM1),
                          ('fk', 0.3, 1.2, 0.5, '--names', *IK_JOINTS, '--json', *WAIT, *ARM1))
    assert run.returncode == 1, (run.stdout, run.stderr)
    assert "joint 'shoulder' is missing" in run.stdout
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)['pose']['x'] == pytest.approx(
        rrp.forward_kinematics(ik_arm(), 0.3, 1.2, 0.5)[0], abs=1e-12)


# --------------------------------------------------------------------------------------------
# dynamics
# --------------------------------------------------------------------------------------------

def test_dynamics_json_matches_inverse_dynamics(nodes):
    q, qd, qdd = (0.1, -0.2, 0.7), (0.4, -0.5, 0.6), (1.0, -2.0, 3.0)
    run = kinodyn('dynamics', *q, '--velocity', *qd, '--acceleration', *qdd, '--json', *WAIT)
    assert run.returncode == 0, run.stderr
    answer = json.loads(run.stdout)
    p = config_ppr_params()
    assert answer['success'] is True
    assert answer['joint_names'] == read_parameter_file(DYNAMICS_CONFIG,
                                                        'ppr_dynamics')['joint_names']
    assert answer['position'] == list(q) and answer['velocity'] == list(qd)
    assert answer['acceleration'] == list(qdd)
    assert answer['effort'] == pytest.approx(ppr.inverse_dynamics(p, q, qd, qdd), abs=1e-12)
    assert answer['mass_matrix'] == [pytest.approx(row, abs=1e-12)
                                     for row in ppr.mass_matrix(p, q)]
    assert answer['velocity_effort'] == pytest.approx(ppr.velocity_effort(p, q, qd), abs=1e-12)
    assert answer['gravity_effort'] == pytest.approx(ppr.gravity_effort(p, q), abs=1e-12)
    assert answer['kinetic_energy'] == pytest.approx(ppr.kinetic_energy(p, q, qd), abs=1e-12)
    assert answer['potential_energy'] == pytest.approx(ppr.potential_energy(p, q), abs=1e-12)
    assert answer['lagrangian'] == pytest.approx(ppr.lagrangian(p, q, qd), abs=1e-12)


def test_dynamics_table_defaults_to_rest_and_bad_state_exits_1(nodes):
    q = (0.1, -0.2, 0.7)
    run, bad = kinodyn_all(('dynamics', *q, *WAIT),   # velocity and acceleration default to 0
                           ('dynamics', 0, 0, 'nan', '--json', *WAIT))
    assert run.returncode == 0, run.stderr
    match = re.search(r'^effort\s+F1 = (\S+) N, F2 = (\S+) N, tau3 = (\S+) N\.m$', run.stdout,
                      re.MULTILINE)
    assert match, run.stdout
    assert [float(v) for v in match.groups()] == pytest.approx(
        ppr.gravity_effort(config_ppr_params(), q), abs=1e-8)
    assert bad.returncode == 1, bad.stderr
    answer = json.loads(bad.stdout)
    assert answer['success'] is False and 'not finite' in answer['message']
    assert answer['effort'] is None


# --------------------------------------------------------------------------------------------
# efforts
# --------------------------------------------------------------------------------------------

class Lines:
    """Collects a process's stdout lines in a thread (so the test can publish meanwhile)."""

    def __init__(self, process: subprocess.Popen):
        self.lines = []
        self._thread = threading.Thread(target=self._read, args=(process.stdout,), daemon=True)
        self._thread.start()

    def _read(self, stream):
        for line in stream:
            self.lines.append(line)


def publish_states_until(ros_context, done, q, timeout: float = 45.0):
    """Publish the arm at rest at q on joint_states (20 Hz) until done(); the stamps sent."""
    node = Node('cli_test_joint_states', context=ros_context)
    publisher = node.create_publisher(JointState, 'joint_states', 10)
    sent = []
    deadline = time.monotonic() + timeout
    try:
        k = 0
        while not done():
            assert time.monotonic() < deadline, 'kinodyn efforts printed too little'
            msg = JointState(name=['theta3', 'd1', 'd2'], position=[q[2], q[0], q[1]],
                             velocity=[0.0, 0.0, 0.0])
            msg.header.stamp.sec, msg.header.stamp.nanosec = 1000 + k // 20, (k % 20) * 50_000_000
            publisher.publish(msg)
            sent.append((msg.header.stamp.sec, msg.header.stamp.nanosec))
            k += 1
            time.sleep(0.05)
    finally:
        node.destroy_node()
    return sent


def test_efforts_prints_count_messages_then_exits_0(nodes, ros_context):
    q = (0.05, 0.3, -0.4)
    process = start_kinodyn('efforts', '--count', 3, '--json', '--timeout', 20)
    try:
        sent = publish_states_until(ros_context, lambda: process.poll() is not None, q)
        out, err = process.communicate(timeout=30)
    finally:
        process.kill()
    assert process.returncode == 0, err
    messages = [json.loads(line) for line in out.splitlines()]
    assert len(messages) == 3, out
    gravity = ppr.gravity_effort(config_ppr_params(), q)   # at rest: q̈ = 0, effort = G(q)
    for msg in messages:
        assert msg['name'] == ['d1', 'd2', 'theta3']
        assert msg['effort'] == pytest.approx(gravity, abs=1e-12)
        assert msg['position'] == pytest.approx(q, abs=1e-15)
        assert (msg['stamp']['sec'], msg['stamp']['nanosec']) in sent
    assert 'listening on /joint_efforts' in err


def test_efforts_stops_cleanly_on_ctrl_c(nodes, ros_context):
    q = (0.0, 0.1, 0.2)
    process = start_kinodyn('efforts', '--timeout', 20)
    try:
        lines = Lines(process)
        publish_states_until(ros_context, lambda: lines.lines or process.poll() is not None, q)
        assert process.poll() is None, process.stderr.read()
        process.send_signal(signal.SIGINT)
        code = process.wait(timeout=20)
        err = process.stderr.read()
    finally:
        process.kill()
    assert code == 0, err
    assert 'Traceback' not in err and 'KeyboardInterrupt' not in err
    fields = re.match(r'^(\d+)\.(\d{9})  d1 = (\S+)  d2 = (\S+)  theta3 = (\S+)$',
                      lines.lines[0].rstrip('\n'))
    assert fields, lines.lines[0]
    assert [float(v) for v in fields.groups()[2:]] == pytest.approx(
        ppr.gravity_effort(config_ppr_params(), q), abs=1e-8)


# --------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------

def test_no_node_answering_exits_3_with_a_clear_message(tmp_path):
    png = tmp_path / 'never.png'
    commands = {
        'solve_ik': ['ik', 1, 0, 0],
        'compute_fk': ['fk', 0, 0, 0],
        'compute_dynamics': ['dynamics', 0, 0, 0],
        'joint_efforts': ['efforts'],
        'plot ik': ['plot', 'ik', 1, 0, 0, '-o', png],
    }
    processes = {name: start_kinodyn(*args, '--timeout', 1, *NOBODY)
                 for name, args in commands.items()}
    for name, process in processes.items():
        out, err = process.communicate(timeout=60)
        assert process.returncode == 3, (name, out, err)
        assert out == ''
        assert 'Traceback' not in err
        topic = 'solve_ik' if name == 'plot ik' else name
        if name == 'joint_efforts':
            assert f'no node publishes /nobody/{topic}' in err, err
        else:
            assert f'no node offers service {topic}' in err, err
        assert 'waited 1 s' in err and 'namespace /nobody' in err, err
    assert not png.exists()


def test_usage_errors_exit_2():
    run = kinodyn('ik', 1, 2)
    assert run.returncode == 2
    assert 'usage: kinodyn ik' in run.stderr and 'PHI' in run.stderr
    assert 'Traceback' not in run.stderr


@pytest.mark.parametrize('argv', [
    [],
    ['frobnicate'],
    ['ik', 'one', '2', '3'],
    ['ik', '1', '2', '3', '--timeout', '0'],
    ['fk', '1', '2', '3', '--names', 'a', 'b'],
    ['dynamics', '1', '2', '3', '--velocity', '1', '2'],
    ['efforts', '--count', '0'],
    ['plot'],
    ['plot', 'ik', '1', '2', '3'],                                  # no -o
    ['plot', 'dynamics', '-o', 'x.png', '--size', '10x'],
    ['plot', 'dynamics', '-o', 'x.png', '--size', '50x50'],
    ['plot', 'dynamics', '-o', 'x.png', '--mass-b', '0'],          # invalid PPR parameters
    ['plot', 'dynamics', '-o', 'x.png', '--params-file', '/nonexistent.yaml'],
    ['plot', 'gravity', '-o', 'x.png', '--position', '1', '2'],      # the UR5 has 6 joints
    ['plot', 'gravity', '-o', 'x.png', '--description', '/nonexistent.urdf'],
])
def test_usage_errors_in_process(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert 'error' in err or 'kinodyn:' in err, err
    assert not (tmp_path / 'x.png').exists()


def test_help_documents_the_exit_codes(capsys):
    assert cli.main(['--help']) == 0
    out = capsys.readouterr().out
    for line in ('0    the call succeeded', '1    the node answered, but the call did not',
                 '2    usage error', '3    no node answered within --timeout'):
        assert line in out
    assert cli.main(['ik', '--help']) == 0
    assert '3    no node answered within --timeout' in capsys.readouterr().out


def test_negative_numbers_are_values():
    options = cli.build_parser().parse_args(['ik', '-1e-3', '-.5', '-2', '--json'])
    assert (options.x, options.y, options.phi, options.json) == (-1e-3, -0.5, -2.0, True)
    options = cli.build_parser().parse_args(['dynamics', '0', '0', '-inf', '--velocity',
                                             '-1', '-2.5e+1', '3'])
    assert options.th3 == -math.inf and options.velocity == [-1.0, -25.0, 3.0]


def test_plot_dynamics_parameters_default_to_the_shipped_yaml(tmp_path):
    assert cli.read_ppr_params(str(DYNAMICS_CONFIG)) == {
        k: v for k, v in read_parameter_file(DYNAMICS_CONFIG, 'ppr_dynamics').items()
        if k in cli.PPR_PARAMETER_NAMES}
    options = cli.build_parser().parse_args(['plot', 'dynamics', '-o', 'x.png'])
    assert cli.ppr_params_from_options(options) == config_ppr_params()    # the installed copy
    custom = tmp_path / 'custom.yaml'
    custom.write_text('/**:\n  ros__parameters:\n    gravity: 1.0\n'
                      '/**/ppr_dynamics:\n  ros__parameters:\n    mass_a: 1.0\n    mass_b: 2.0\n'
                      '    mass_c: 3.0\n    a3: 0.5\n    max_dt: 0.2\n'
                      '/**/other_node:\n  ros__parameters:\n    mass_a: 99.0\n')
    options = cli.build_parser().parse_args(['plot', 'dynamics', '-o', 'x.png', '--params-file',
                                             str(custom), '--mass-c', '4'])
    assert cli.ppr_params_from_options(options) == ppr.PPRParams(1.0, 2.0, 4.0, 0.5, 1.0)


# --------------------------------------------------------------------------------------------
# ik --seed, ik-path, plot ik-path
# --------------------------------------------------------------------------------------------

def test_ik_seed_puts_the_closest_branch_first(nodes):
    arm = ik_arm()
    plus, minus = rrp.solve_ik(arm, 1.1, 0.6, 0.0).solutions
    run, bad = kinodyn_all(('ik', 1.1, 0.6, 0.0, '--seed', *minus, '--json', *WAIT, *ARM1),
                           ('ik', 1.1, 0.6, 0.0, '--seed', 0, 'nan', 0, *WAIT, *ARM1))
    assert run.returncode == 0, run.stderr
    answer = json.loads(run.stdout)
    assert [s['position'] for s in answer['solutions']] == [pytest.approx(minus, abs=1e-12),
                                                            pytest.approx(plus, abs=1e-12)]
    assert bad.returncode == 1 and 'invalid seed' in bad.stdout, bad.stdout


def test_ik_path_writes_the_solutions_of_every_row(nodes, tmp_path):
    arm = ik_arm()
    path = tmp_path / 'path.csv'
    poses = [(1.1, 0.6, 0.0), (0.0, 3.0, 0.0), (1.0, 0.6, 0.1)]
    path.write_text('x,y,theta\n' + ''.join(f'{x},{y},{t}\n' for x, y, t in poses))
    out = tmp_path / 'out.csv'
    bad_file = tmp_path / 'bad.csv'
    bad_file.write_text('1,2,3\n1,two,3\n')
    seed = rrp.solve_ik(arm, *poses[0]).solutions[1]
    run, to_stdout, bad, plotted = kinodyn_all(
        ('ik-path', path, '--follow-path', '--seed', *seed, '-o', out, *WAIT, *ARM1),
        ('ik-path', path, *WAIT, *ARM1),
        ('ik-path', bad_file, *WAIT, *ARM1),
        ('plot', 'ik-path', path, '-o', tmp_path / 'path.png', '--size', '400x300', *WAIT,
         *ARM1))
    assert run.returncode == 1, run.stderr                   # one pose is unreachable
    assert '3 poses: 2 SOLVED, 1 UNREACHABLE' in run.stderr
    rows = [line.split(',') for line in out.read_text().splitlines()]
    assert rows[0] == ['pose', 'x', 'y', 'theta', 'status', 'branch', *IK_JOINTS]
    current, expected = seed, []
    for index, pose in enumerate(poses):
        result = rrp.solve_ik(arm, *pose, seed=current)
        current = result.solutions[0] if result.solutions else current
        expected += [(index, result.status.name, k + 1, branch)
                     for k, branch in enumerate(result.solutions)] or [
            (index, result.status.name, '', None)]
    assert len(rows) - 1 == len(expected) == 5
    for row, (index, status, branch, joints) in zip(rows[1:], expected):
        assert row[0] == str(index) and row[4] == status and row[5] == str(branch)
        if joints is not None:
            assert [float(v) for v in row[6:]] == pytest.approx(joints, abs=1e-12)
    assert to_stdout.returncode == 1 and to_stdout.stdout.splitlines()[0].startswith('pose,')
    assert bad.returncode == 2 and 'row 2' in bad.stderr
    assert plotted.returncode == 1, plotted.stderr
    assert 'wrote' in plotted.stdout and (tmp_path / 'path.png').stat().st_size > 0


# --------------------------------------------------------------------------------------------
# ik-pose (urdf_ik)
# --------------------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def pose_node(tmp_path_factory):
    """urdf_ik_node on the UR5 fixture, in namespace /arm2."""
    from test_urdf_ik_node import params_file
    folder = tmp_path_factory.mktemp('cli_pose_node')
    node = NodeProcess(['urdf_ik_node'], params_file=params_file(folder, UR5, 'tool0'),
                       ros_args=['-r', '__ns:=/arm2'], log_path=str(folder / 'urdf_ik.log'))
    try:
        wait_ready(node)
        yield node
        assert node.poll() is None, node.output()
    finally:
        node.stop(timeout=15.0)


def test_ik_pose_prints_every_branch_and_takes_a_seed(pose_node):
    q = [0.3, -1.2, 1.1, -0.4, 0.8, 2.5]
    ik = ChainIK(UR5, 'tool0')
    position, quaternion = ik.forward_kinematics(q)
    pose = [*position.tolist(), *quaternion.tolist()]
    seed = [v + 0.01 for v in q]
    table, as_json, far = kinodyn_all(
        ('ik-pose', *pose, *WAIT, '--ros-args', '-r', '__ns:=/arm2'),
        ('ik-pose', *pose, '--seed', *seed, '--json', *WAIT, '--ros-args', '-r', '__ns:=/arm2'),
        ('ik-pose', 3, 0, 0, 0, 0, 0, 1, *WAIT, '--ros-args', '-r', '__ns:=/arm2'))
    assert table.returncode == 0, table.stderr
    expected = ik.solve(position, quaternion)
    number = r'[+-]\d+\.\d+'
    rows = [[float(v) for v in re.findall(number, line)[:6]] for line in table.stdout.splitlines()
            if re.match(rf'^\s*\d+\s+{number}', line)]
    assert rows == [pytest.approx(s, abs=2e-9) for s in expected.solutions]
    assert 'shoulder_pan_joint [rad]' in table.stdout and 'SOLVED' in table.stdout
    assert as_json.returncode == 0, as_json.stderr
    answer = json.loads(as_json.stdout)
    seeded = ik.solve(position, quaternion, seed=seed)
    assert [s['position'] for s in answer['solutions']] == [
        pytest.approx(s, abs=1e-12) for s in seeded.solutions]
    assert answer['solutions'][0]['position'] == pytest.approx(q, abs=1e-9)
    assert max(answer['position_error']) <= 1e-9
    assert far.returncode == 1 and 'UNREACHABLE' in far.stdout
