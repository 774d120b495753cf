# SPDX-License-Identifier: Apache-2.0
"""
``kinodyn``: call the running kinodyn nodes from a terminal, and draw what the numbers mean.

Subcommands (service and topic names are relative, so ``--ros-args -r __ns:=/arm1`` talks to
the nodes in namespace /arm1):

  kinodyn ik X Y PHI [--seed T1 T2 D3] [--json]
                                       SolveIK on solve_ik: every branch (theta1, theta2, d3),
                                       with a seed the closest first
  kinodyn ik-pose X Y Z QX QY QZ QW [--seed Q1 Q2 ...] [--json]
                                       SolvePoseIK on solve_ik (urdf_ik): every branch of a
                                       URDF chain for a pose, with the FK check of each
  kinodyn ik-path FILE.csv [--follow-path] [--seed T1 T2 D3] [-o OUT.csv]
                                       SolveIKBatch on solve_ik_batch: the solutions of the
                                       x, y, theta rows of FILE.csv, as CSV
  kinodyn fk T1 T2 D3 [--names A B C]  ComputeFK on compute_fk: the tool pose of a joint state
  kinodyn dynamics D1 D2 TH3 [--velocity V V V] [--acceleration A A A] [--json]
                                       ComputeDynamics on compute_dynamics: effort, M, C qd^2,
                                       G, K, P, L
  kinodyn efforts [--count N] [--json] the joint_efforts topic, printed live until Ctrl-C
  kinodyn diagnostics [--count N] [--json]
                                       the nodes' status on /diagnostics, printed live
  kinodyn plot ik X Y PHI -o FILE.png  the RRP arm in each branch solve_ik returns
  kinodyn plot ik-path FILE.csv -o FILE.png
                                       theta1, theta2, d3 along the path, a line per branch
  kinodyn plot dynamics -o FILE.png    q, tau and K, P, L of a short simulated PPR motion
  kinodyn plot gravity -o FILE.png [--description FILE.urdf] [--position Q ...]
                                       an arm from its URDF (default: the UR5) simulated with
                                       its gravity effort commanded, and without
  kinodyn urdf rrp|ppr [--params-file FILE] [-o FILE]
                                       the URDF of the arm a parameter file describes

Common options: ``--timeout S`` (default 5 s): how long to wait for a service to appear, and
then for its answer (for ``efforts``: for a publisher of joint_efforts to appear). Anything
after ``--ros-args`` goes to ROS (remapping, namespace, ...).

Exit codes:
  0    the call succeeded: ik and ik-pose status SOLVED, ik-path every pose SOLVED, fk / dynamics
       success true, efforts got
       --count messages or was stopped with Ctrl-C, plot written (plot ik: and SOLVED),
       URDF written
  1    the node answered, but the call did not succeed: ik (ik-pose) UNREACHABLE, OUT_OF_LIMITS or
       INVALID_INPUT; ik-path a pose not SOLVED or the request refused; fk / dynamics
       success false (missing joint name, non-finite value)
  2    usage error: bad arguments or options (argparse), an unreadable path CSV, or
       invalid parameters for plot dynamics or urdf, or a description plot gravity cannot
       read or model
  3    no node answered within --timeout
  4    the plot could not be written (matplotlib missing, file not writable), or the
       URDF (urdf -o FILE), or the solutions (ik-path -o FILE)
  130  interrupted by Ctrl-C while waiting for an answer (efforts: Ctrl-C is the normal end, 0)
"""
import argparse
from dataclasses import fields
import json
import math
import os
from pathlib import Path
import re
import sys
import textwrap
from typing import List, Optional, Sequence

from kinodyn.core import ppr
from kinodyn.nodes import ppr_parameters, rrp_parameters
from kinodyn.ros.parameters import read_parameter_file
from kinodyn.ros.qos import SERVICE_CLIENT_QOS, TOPIC_QOS
from kinodyn.tools.formatting import (diagnostics_dict, dynamics_answer_dict, efforts_dict,
                                      format_diagnostics, format_dynamics_answer, format_efforts,
                                      format_ik_answer, format_ik_path_csv, format_pose_ik_answer,
                                      ik_answer_dict, IK_UNITS, json_number, numbers,
                                      pose_ik_answer_dict, read_poses_csv, status_name, vector)
from kinodyn.tools.plot import (DYNAMICS_PLOT_SIZE, GRAVITY_PLOT_SIZE, IK_PATH_PLOT_SIZE,
                                IK_PLOT_SIZE)
from kinodyn.tools.ros_client import (BadAnswer, call_service, fetch_ik_arm, get_parameters,
                                      NoAnswer, seed_state, solve_ik, solve_ik_batch,
                                      solve_pose_ik, wait_for_service)
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.utilities import remove_ros_args

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_NO_ANSWER = 3
EXIT_NOT_WRITTEN = 4
EXIT_INTERRUPTED = 130

DEFAULT_TIMEOUT = 5.0
IK_NODE = rrp_parameters.NODE_NAME
DYNAMICS_NODE = ppr_parameters.DYNAMICS_NODE_NAME
# The physical parameters of the PPR arm, each a --option of plot dynamics.
PPR_PARAMETER_NAMES = tuple(field.name for field in fields(ppr.PPRParams))


class UsageError(Exception):
    """Bad input found after argument parsing (exit code 2)."""


class NotWritten(Exception):
    """The plot could not be written (exit code 4)."""


# --------------------------------------------------------------------------------------------
# Talking to the nodes
# --------------------------------------------------------------------------------------------

def _print_json(obj) -> None:
    print(json.dumps(obj, allow_nan=False), flush=True)


def _seed(node, options):
    """Return the --seed as a JointState named by the IK node's joint_names; None without."""
    if options.seed is None:
        return None
    (names,) = get_parameters(node, options.ik_node, ['joint_names'], options.timeout)
    return seed_state(list(names), options.seed)


def run_ik(node, options) -> int:
    pose = (options.x, options.y, options.phi)
    answer = solve_ik(node, pose, options.timeout, seed=_seed(node, options))
    if options.json:
        _print_json(ik_answer_dict(pose, answer))
    else:
        print(format_ik_answer(pose, answer), flush=True)
    return EXIT_OK if answer.success else EXIT_FAILED


def run_ik_pose(node, options) -> int:
    pose = (options.x, options.y, options.z, options.qx, options.qy, options.qz, options.qw)
    answer = solve_pose_ik(node, pose, options.timeout, seed=options.seed)
    if options.json:
        _print_json(pose_ik_answer_dict(pose, answer))
    else:
        print(format_pose_ik_answer(pose, answer), flush=True)
    return EXIT_OK if answer.success else EXIT_FAILED


def read_path(path: str):
    """Return the (x, y, theta) rows of a path CSV file; UsageError says why there are none."""
    try:
        return read_poses_csv(Path(path).read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f'cannot read {path}: {exc}') from exc
    except ValueError as exc:
        raise UsageError(f'{path}: {exc}') from exc


def run_ik_path(node, options) -> int:
    poses = read_path(options.file)
    answer = solve_ik_batch(node, poses, options.timeout, _seed(node, options),
                            options.follow_path)
    if not answer.joint_names:                 # refused as a whole
        _report(f'solve_ik_batch refused the request: {answer.message}')
        return EXIT_FAILED
    text = format_ik_path_csv(poses, answer)
    if options.output is None:
        sys.stdout.write(text)
        sys.stdout.flush()
    else:
        try:
            Path(options.output).write_text(text)
        except OSError as exc:
            raise NotWritten(f'cannot write {options.output}: {exc}') from exc
    print(f'solve_ik_batch: {answer.message}', file=sys.stderr, flush=True)
    return EXIT_OK if answer.success else EXIT_FAILED


def run_plot_ik_path(node, options) -> int:
    from kinodyn.tools import plot
    poses = read_path(options.file)
    answer = solve_ik_batch(node, poses, options.timeout, _seed(node, options),
                            options.follow_path)
    if not answer.joint_names:
        _report(f'solve_ik_batch refused the request: {answer.message}')
        return EXIT_FAILED
    title = (f'{options.file}{" (follow_path)" if options.follow_path else ""}: '
             f'{answer.message}')
    data = plot.ik_path_plot_data(answer.solution_count, answer.positions,
                                  list(answer.joint_names), title)
    width, height = options.size or IK_PATH_PLOT_SIZE
    _draw(plot.draw_ik_path, data, options.output, width, height)
    print(f'wrote {options.output} ({width}x{height} px): {title}', flush=True)
    return EXIT_OK if answer.success else EXIT_FAILED


def run_fk(node, options) -> int:
    from kinodyn_interfaces.srv import ComputeFK
    from sensor_msgs.msg import JointState
    client = node.create_client(ComputeFK, 'compute_fk', qos_profile=SERVICE_CLIENT_QOS)
    wait_for_service(client, options.timeout)
    if options.names:
        names = list(options.names)
    else:
        (names,) = get_parameters(node, options.ik_node, ['joint_names'], options.timeout)
        names = list(names)
    positions = [options.t1, options.t2, options.d3]
    request = ComputeFK.Request(joint_state=JointState(name=names, position=positions))
    answer = call_service(node, client, request, options.timeout)
    if options.json:
        _print_json({'joint_state': {'name': names, 'position': numbers(positions)},
                     'success': bool(answer.success), 'message': answer.message,
                     'pose': {'x': json_number(answer.pose.x), 'y': json_number(answer.pose.y),
                              'theta': json_number(answer.pose.theta)}})
    else:
        joints = vector(positions, IK_UNITS, names)
        print(f'compute_fk  {joints}', flush=True)
        if answer.success:
            p = answer.pose
            print(f'success     x = {p.x:+.9g} m, y = {p.y:+.9g} m, phi = {p.theta:+.9g} rad',
                  flush=True)
        else:
            print(f'failed      {answer.message}', flush=True)
    return EXIT_OK if answer.success else EXIT_FAILED


def run_dynamics(node, options) -> int:
    from kinodyn_interfaces.srv import ComputeDynamics
    client = node.create_client(ComputeDynamics, 'compute_dynamics',
                                qos_profile=SERVICE_CLIENT_QOS)
    request = ComputeDynamics.Request(position=[options.d1, options.d2, options.th3],
                                      velocity=list(options.velocity),
                                      acceleration=list(options.acceleration))
    answer = call_service(node, client, request, options.timeout)
    if options.json:
        _print_json(dynamics_answer_dict(request, answer))
    else:
        print(format_dynamics_answer(request, answer), flush=True)
    return EXIT_OK if answer.success else EXIT_FAILED


def _listen(node, options, msg_type, topic: str, show, publisher: str) -> int:
    """Print what ``show(msg)`` returns (lines or dicts) until Ctrl-C or --count of them."""
    import time
    shown = []

    def on_message(msg):
        for item in show(msg):
            shown.append(None)
            if options.json:
                _print_json(item)
            else:
                print(item, flush=True)

    subscription = node.create_subscription(msg_type, topic, on_message, TOPIC_QOS)
    topic = subscription.topic_name
    deadline = time.monotonic() + options.timeout
    while node.count_publishers(topic) == 0:
        if time.monotonic() > deadline:
            raise NoAnswer(f'no node publishes {topic} (waited {options.timeout:g} s; is '
                           f'{publisher} running, in this ROS_DOMAIN_ID?)')
        rclpy.spin_once(node, timeout_sec=0.05)
    print(f'listening on {topic}' + (f' for {options.count} message(s)' if options.count
                                     else ' (Ctrl-C to stop)'), file=sys.stderr, flush=True)
    while not options.count or len(shown) < options.count:
        rclpy.spin_once(node, timeout_sec=0.1)
    return EXIT_OK


def run_efforts(node, options) -> int:
    from sensor_msgs.msg import JointState
    return _listen(node, options, JointState, 'joint_efforts',
                   lambda msg: [efforts_dict(msg) if options.json else format_efforts(msg)],
                   DYNAMICS_NODE)


def run_diagnostics(node, options) -> int:
    from diagnostic_msgs.msg import DiagnosticArray
    from kinodyn.ros.diagnostics import TOPIC
    return _listen(node, options, DiagnosticArray, TOPIC,
                   lambda msg: [diagnostics_dict(s) if options.json else format_diagnostics(s)
                                for s in msg.status], 'a kinodyn node')


def run_plot_ik(node, options) -> int:
    from kinodyn.tools import plot
    from kinodyn_interfaces.srv import SolveIK
    pose = (options.x, options.y, options.phi)
    client = node.create_client(SolveIK, 'solve_ik', qos_profile=SERVICE_CLIENT_QOS)
    wait_for_service(client, options.timeout)      # a missing node is reported by its service name
    arm = fetch_ik_arm(node, options.ik_node, options.timeout)
    answer = solve_ik(node, pose, options.timeout, client)
    title = f'{status_name(answer.status)}: {answer.message}'
    data = plot.ik_plot_data(arm, pose, [tuple(s.position) for s in answer.solutions], title)
    width, height = options.size or IK_PLOT_SIZE
    _draw(plot.draw_ik, data, options.output, width, height)
    if options.json:
        _print_json(data.as_dict())
    print(f'wrote {options.output} ({width}x{height} px): {title}',
          file=sys.stderr if options.json else sys.stdout, flush=True)
    return EXIT_OK if answer.success else EXIT_FAILED


def read_ppr_params(path: str, node_name: str = DYNAMICS_NODE) -> dict:
    """Return the PPR parameters (mass_a, ..., gravity) a node gets from a parameter file."""
    try:
        values = read_parameter_file(path, node_name)
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    return {k: v for k, v in values.items() if k in PPR_PARAMETER_NAMES}


def ppr_params_from_options(options):
    """Return the PPRParams from --params-file (default: the installed config) and --mass-a etc."""
    given = {name: getattr(options, name) for name in PPR_PARAMETER_NAMES
             if getattr(options, name) is not None}
    values = {}
    path = options.params_file
    if path is None and len(given) < len(PPR_PARAMETER_NAMES):
        from kinodyn.tools.processes import config_file
        try:
            path = config_file('ppr_dynamics.yaml')
        except Exception:    # package not installed / no share directory
            path = None
    if path is not None:
        if Path(path).is_file():
            values = read_ppr_params(path)
        elif options.params_file is not None:
            raise UsageError(f'parameter file {path} does not exist')
    values.update(given)
    missing = [n for n in PPR_PARAMETER_NAMES if n not in values and n != 'gravity']
    if missing:
        raise UsageError(f'no value for {", ".join(missing)}: give --params-file FILE or '
                         + ' '.join(f'--{n.replace("_", "-")}' for n in missing))
    try:
        return ppr.PPRParams.from_parameters(values)
    except ValueError as exc:
        raise UsageError(f'invalid PPR parameters: {exc}') from exc


def run_plot_dynamics(node, options) -> int:
    from kinodyn.tools import plot
    params = ppr_params_from_options(options)
    _, (width, height) = _plot(lambda: plot.dynamics_plot_data(params, options.duration,
                                                               options.time_step),
                               plot.draw_dynamics, DYNAMICS_PLOT_SIZE, options)
    print(f'wrote {options.output} ({width}x{height} px): {options.duration:g} s simulated '
          f'with mass_a={params.mass_a:g} kg, mass_b={params.mass_b:g} kg, '
          f'mass_c={params.mass_c:g} kg, a3={params.a3:g} m, gravity={params.gravity:g} m/s^2',
          flush=True)
    return EXIT_OK


def run_plot_gravity(node, options) -> int:
    from kinodyn.tools import demo_motion, plot
    from kinodyn.tools.processes import description_file
    path = options.description or description_file(demo_motion.UR5_DESCRIPTION)
    try:
        description = Path(path).read_text()
    except OSError as exc:
        raise UsageError(f'cannot read {path}: {exc}') from exc
    position = options.position
    if position is None:
        position = demo_motion.UR5_HOLD_POSITION if options.description is None else ()

    def data():
        from kinodyn.core import rigid_body
        start = position or (0.0,) * rigid_body.RigidBodyArm(description).n
        return plot.gravity_plot_data(description, start, options.duration, options.time_step)

    data, (width, height) = _plot(data, plot.draw_gravity, GRAVITY_PLOT_SIZE, options)
    print(f'wrote {options.output} ({width}x{height} px): {data.robot!r} from {path}, '
          f'{options.duration:g} s from q0 = {list(data.q0)} with and without its gravity '
          'effort commanded', flush=True)
    return EXIT_OK


def run_urdf(node, options) -> int:
    """Write the URDF of the arm that the parameter file describes (kinodyn.core.urdf)."""
    import yaml
    from kinodyn.core import rrp, urdf_writer
    node_name, config = ((IK_NODE, 'rrp_ik.yaml') if options.arm == 'rrp'
                         else (DYNAMICS_NODE, 'ppr_dynamics.yaml'))
    path = options.params_file
    if path is None:
        from kinodyn.tools.processes import config_file
        path = config_file(config)
    if not Path(path).is_file():
        raise UsageError(f'parameter file {path} does not exist')
    try:
        values = read_parameter_file(path, node_name)
        if options.arm == 'rrp':
            text = urdf_writer.rrp_urdf(rrp.RRPArm.from_parameters(values))
        else:
            text = urdf_writer.ppr_urdf(ppr.PPRParams.from_parameters(values),
                                        ppr_parameters.check_joint_names(
                                            values.get('joint_names', ppr.JOINT_NAMES)))
    except (ValueError, TypeError, yaml.YAMLError) as exc:
        raise UsageError(f'{path}: invalid {node_name} parameters: {exc}') from exc
    if options.output is None:
        sys.stdout.write(text)
        sys.stdout.flush()
        return EXIT_OK
    try:
        Path(options.output).write_text(text)
    except OSError as exc:
        raise NotWritten(f'cannot write {options.output}: {exc}') from exc
    return EXIT_OK


def _plot(make_data, draw, default_size, options):
    """Compute a plot's data (ValueError: a usage error) and draw it; (data, (width, height))."""
    try:
        data = make_data()
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    size = options.size or default_size
    _draw(draw, data, options.output, *size)
    return data, size


def _draw(draw, data, path, width, height) -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError as exc:
        raise NotWritten(f'plots need matplotlib, which is not installed ({exc}); '
                         'pip install matplotlib') from exc
    try:
        draw(data, path, width, height)
    except OSError as exc:
        raise NotWritten(f'cannot write {path}: {exc}') from exc


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------

# Negative numbers, including exponents, inf and nan, are positional values, not options.
_NEGATIVE_NUMBER = re.compile(r'^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$',
                              re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """argparse that reads ``-1e-3`` and ``-inf`` as numbers (plain argparse: as options)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault('formatter_class', argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f'must be a finite number of seconds > 0, got {text}')
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not an integer: {text!r}') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'must be >= 1, got {value}')
    return value


def _size(text: str):
    from kinodyn.tools.plot import parse_size
    try:
        return parse_size(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _simulation_options(parser, duration: float) -> None:
    """Add --duration (default ``duration`` s) and --time-step to a plot that simulates."""
    parser.add_argument('--duration', type=_positive_seconds, default=duration, metavar='S',
                        help=f'simulated time [s] (default {duration:g})')
    parser.add_argument('--time-step', type=_positive_seconds, default=1e-3, metavar='S',
                        help='integration step [s] (default 0.001)')


def _epilog() -> str:
    return __doc__[__doc__.index('Exit codes:'):]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog='kinodyn',
        description=textwrap.fill(
            'Call the running kinodyn nodes (rrp_ik, urdf_ik, ppr_dynamics) and draw plots. '
            'Names are relative: --ros-args -r __ns:=/arm1 talks to the nodes in /arm1. ROS '
            'arguments go after --ros-args.', 79),
        epilog=_epilog())
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument('--timeout', type=_positive_seconds, default=DEFAULT_TIMEOUT,
                        metavar='S', help='seconds to wait for the node to appear, and then for '
                                          f'its answer (default {DEFAULT_TIMEOUT:g})')
    as_json = argparse.ArgumentParser(add_help=False)
    as_json.add_argument('--json', action='store_true', help='print one JSON object '
                         '(non-finite numbers as null)')
    ik_node = argparse.ArgumentParser(add_help=False)
    ik_node.add_argument('--ik-node', default=IK_NODE, metavar='NAME',
                         help=f'name of the IK node whose parameters are read (default {IK_NODE})')
    commands = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')

    def add(subparsers, name, help_text, parents, run, needs_ros=True, interrupted=None):
        sub = subparsers.add_parser(name, parents=parents, help=help_text,
                                    description=textwrap.fill(help_text, 79), epilog=_epilog())
        sub.set_defaults(run=run, needs_ros=needs_ros,
                         interrupted=EXIT_INTERRUPTED if interrupted is None else interrupted)
        return sub

    seed = argparse.ArgumentParser(add_help=False)
    seed.add_argument('--seed', type=float, nargs=3, metavar=('T1', 'T2', 'D3'),
                      help="seed joint values theta1 [rad], theta2 [rad], d3 [m] (as MoveIt's "
                           'ik_seed_state): the angles closest to them, the closest branch '
                           "first; named by the IK node's joint_names parameter")
    ik = add(commands, 'ik', 'Solve the RRP inverse kinematics (service solve_ik, '
             'kinodyn_interfaces/srv/SolveIK) and print every branch as a table.',
             [common, as_json, seed, ik_node], run_ik)
    ik.add_argument('x', type=float, metavar='X', help='target Px [m]')
    ik.add_argument('y', type=float, metavar='Y', help='target Py [m]')
    ik.add_argument('phi', type=float, metavar='PHI', help='target orientation phi [rad]')

    ikpose = add(commands, 'ik-pose', 'Solve the inverse kinematics of a URDF chain (the urdf_ik '
                 'node: service solve_ik, kinodyn_interfaces/srv/SolvePoseIK) for a pose of '
                 'tip_link in base_link and print every branch as a table, with the FK check '
                 'of each.', [common, as_json], run_ik_pose)
    for name, text in (('x', 'position x [m]'), ('y', 'position y [m]'),
                       ('z', 'position z [m]'), ('qx', 'orientation quaternion x'),
                       ('qy', 'orientation quaternion y'), ('qz', 'orientation quaternion z'),
                       ('qw', 'orientation quaternion w (the quaternion of unit norm)')):
        ikpose.add_argument(name, type=float, metavar=name.upper(), help=text)
    ikpose.add_argument('--seed', type=float, nargs='+', metavar='Q',
                        help='seed joint values [rad], one per joint of the chain in the '
                             "node's joint order (as MoveIt's ik_seed_state): the angles "
                             'closest to them, the closest branch first')

    path_options = argparse.ArgumentParser(add_help=False)
    path_options.add_argument('file', metavar='FILE.csv',
                              help='the poses: x [m], y [m], theta [rad] per row (a header row '
                                   'and further columns are ignored)')
    path_options.add_argument('--follow-path', action='store_true',
                              help='seed each pose by the first solution of the last earlier '
                                   'pose that has one (the first poses by --seed)')
    ikp = add(commands, 'ik-path', 'Solve the RRP inverse kinematics of every pose of a CSV '
              'file in one call (service solve_ik_batch, kinodyn_interfaces/srv/SolveIKBatch) '
              'and write the solutions as CSV: one row per solution (pose, x, y, theta, '
              'status, branch, then the joints), one row without joints for a pose without a '
              'solution.', [common, seed, ik_node, path_options], run_ik_path)
    ikp.add_argument('-o', '--output', metavar='OUT.csv',
                     help='write the CSV to OUT.csv (default: standard output)')

    fk = add(commands, 'fk', 'Compute the RRP forward kinematics (service compute_fk, '
             'kinodyn_interfaces/srv/ComputeFK) of a joint state. The joint names are read '
             "from the IK node's joint_names parameter unless --names is given.",
             [common, as_json, ik_node], run_fk)
    fk.add_argument('t1', type=float, metavar='T1', help='theta1 [rad]')
    fk.add_argument('t2', type=float, metavar='T2', help='theta2 [rad]')
    fk.add_argument('d3', type=float, metavar='D3', help='d3 [m]')
    fk.add_argument('--names', nargs=3, metavar=('A', 'B', 'C'),
                    help='joint names of theta1, theta2, d3 in the joint state')

    dyn = add(commands, 'dynamics', 'Compute the PPR dynamics terms at one state (service '
              'compute_dynamics, kinodyn_interfaces/srv/ComputeDynamics): effort, M, C qd^2, '
              'G, K, P, L.', [common, as_json], run_dynamics)
    dyn.add_argument('d1', type=float, metavar='D1', help='d1 [m]')
    dyn.add_argument('d2', type=float, metavar='D2', help='d2 [m]')
    dyn.add_argument('th3', type=float, metavar='TH3', help='theta3 [rad]')
    dyn.add_argument('--velocity', type=float, nargs=3, default=[0.0, 0.0, 0.0],
                     metavar='V', help='joint velocities [m/s, m/s, rad/s] (default 0)')
    dyn.add_argument('--acceleration', type=float, nargs=3, default=[0.0, 0.0, 0.0],
                     metavar='A', help='joint accelerations [m/s^2, m/s^2, rad/s^2] (default 0)')

    eff = add(commands, 'efforts', 'Print the joint_efforts topic (sensor_msgs/JointState: '
              'stamp, names, efforts F1 N, F2 N, tau3 N.m) live, until Ctrl-C or --count '
              'messages. --timeout bounds the wait for a publisher to appear.',
              [common, as_json], run_efforts, interrupted=EXIT_OK)
    eff.add_argument('--count', type=_count, metavar='N',
                     help='stop after N messages (default: until Ctrl-C)')
    diag = add(commands, 'diagnostics', "Print the kinodyn nodes' status on /diagnostics "
               '(diagnostic_msgs/DiagnosticArray: level, name, message, values) live, one line '
               'per status, until Ctrl-C or --count statuses.', [common, as_json],
               run_diagnostics, interrupted=EXIT_OK)
    diag.add_argument('--count', type=_count, metavar='N',
                      help='stop after N statuses (default: until Ctrl-C)')

    plot_parser = add(commands, 'plot', 'Draw a PNG plot (matplotlib, headless).', [], None)
    plots = plot_parser.add_subparsers(dest='plot', required=True, metavar='PLOT')
    output = argparse.ArgumentParser(add_help=False)
    output.add_argument('-o', '--output', required=True, metavar='FILE.png',
                        help='the PNG file to write')
    output.add_argument('--size', type=_size, metavar='WxH',
                        help='image size in pixels (default ik '
                             f'{IK_PLOT_SIZE[0]}x{IK_PLOT_SIZE[1]}, ik-path '
                             f'{IK_PATH_PLOT_SIZE[0]}x{IK_PATH_PLOT_SIZE[1]}, dynamics '
                             f'{DYNAMICS_PLOT_SIZE[0]}x{DYNAMICS_PLOT_SIZE[1]}, gravity '
                             f'{GRAVITY_PLOT_SIZE[0]}x{GRAVITY_PLOT_SIZE[1]})')
    pik = add(plots, 'ik', 'Draw the RRP arm in each IK branch for a pose: links, joints, the '
              'target, the reachable band for phi and the link-1 circle. The branches are what '
              "the running node's solve_ik service returns, and a1 is read from its "
              "parameters, so the plot shows the service's answer. Exit code as for "
              '"kinodyn ik" (the plot is written for an unsolved pose too).',
              [common, ik_node, output], run_plot_ik)
    pik.add_argument('x', type=float, metavar='X', help='target Px [m]')
    pik.add_argument('y', type=float, metavar='Y', help='target Py [m]')
    pik.add_argument('phi', type=float, metavar='PHI', help='target orientation phi [rad]')
    pik.add_argument('--json', action='store_true',
                     help='also print the drawn geometry as one JSON object')
    add(plots, 'ik-path', 'Draw theta1, theta2 and d3 along a path (the x, y, theta rows of '
        "a CSV file, solved in one call of the running node's solve_ik_batch): one line per "
        'branch, gaps where a pose has no such branch. Exit code as for "kinodyn ik-path".',
        [common, seed, ik_node, path_options, output], run_plot_ik_path)
    pdyn = add(plots, 'dynamics', 'Simulate a short PPR motion offline (RK4; gravity '
               'compensation plus PD tracking of a sinusoid in each joint) and draw q, tau and '
               'K, P, L against time. Talks to no node: the parameters come from --params-file '
               '(default: the installed config/ppr_dynamics.yaml, section ppr_dynamics), each '
               'overridable by its option.', [output], run_plot_dynamics, needs_ros=False)
    pdyn.add_argument('--params-file', metavar='FILE',
                      help='ROS parameter YAML with a ppr_dynamics section (default: the '
                           'installed config/ppr_dynamics.yaml)')
    for name, unit in (('mass_a', 'kg'), ('mass_b', 'kg'), ('mass_c', 'kg'), ('a3', 'm'),
                       ('gravity', 'm/s^2')):
        pdyn.add_argument(f'--{name.replace("_", "-")}', dest=name, type=float, metavar='V',
                          help=f'{name} [{unit}] (default: from the parameter file)')
    _simulation_options(pdyn, 2.5)

    pgrav = add(plots, 'gravity', 'Simulate an arm from its URDF offline, as urdf_sim does '
                '(RK4, its limits and damping), from rest at a pose: with its gravity effort '
                "G(q) commanded every 2 ms (urdf_dynamics' gravity_efforts closing the loop) and "
                'with zero command, and draw the joint positions of both against time. Talks to '
                'no node.', [output], run_plot_gravity, needs_ros=False)
    pgrav.add_argument('--description', metavar='FILE.urdf',
                       help='the URDF (default: the installed ur5.urdf)')
    pgrav.add_argument('--position', type=float, nargs='+', metavar='Q',
                       help='the start pose, one value per joint in the model order (default: '
                            'the UR5 demo pose, or zero for another --description)')
    _simulation_options(pgrav, 2.0)

    urdf = add(commands, 'urdf', 'Write the URDF (robot description) of the RRP or PPR arm '
               'that a parameter file describes: its rrp_ik or ppr_dynamics section, found as '
               'the node finds it. Talks to no node.', [], run_urdf, needs_ros=False)
    urdf.add_argument('arm', choices=('rrp', 'ppr'), help='which arm')
    urdf.add_argument('--params-file', metavar='FILE',
                      help='ROS parameter YAML (default: the installed config/rrp_ik.yaml or '
                           'config/ppr_dynamics.yaml)')
    urdf.add_argument('-o', '--output', metavar='FILE',
                      help='write the URDF to FILE (default: standard output)')
    return parser


def _report(message: str) -> None:
    print(f'kinodyn: {message}', file=sys.stderr, flush=True)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the ``kinodyn`` command; the exit code (see the module docstring)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        try:
            cli_args = remove_ros_args(['kinodyn', *argv])[1:]
        except Exception as exc:           # malformed --ros-args
            _report(f'invalid ROS arguments: {exc}')
            return EXIT_USAGE
        parser = build_parser()
        try:
            options = parser.parse_args(cli_args)
        except SystemExit as exc:          # --help (0) or a usage error (2)
            return exc.code if isinstance(exc.code, int) else EXIT_USAGE
        return _run(options, argv)
    except KeyboardInterrupt:              # Ctrl-C outside the ROS part (e.g. while drawing)
        return EXIT_INTERRUPTED


def _run(options, argv: List[str]) -> int:
    node = None
    try:
        if options.needs_ros:
            try:
                rclpy.init(args=['kinodyn', *argv])
            except Exception as exc:
                _report(f'cannot start ROS: {exc}')
                return EXIT_USAGE
            node = rclpy.create_node(f'kinodyn_cli_{os.getpid()}', enable_rosout=False,
                                     start_parameter_services=False)
        return options.run(node, options)
    except NoAnswer as exc:
        if node is not None and not rclpy.ok():     # SIGINT shut the context down
            return options.interrupted
        namespace = node.get_namespace() if node is not None else '/'
        _report(f'{exc} [namespace {namespace}, ROS_DOMAIN_ID '
                f'{os.environ.get("ROS_DOMAIN_ID", "0 (unset)")}]')
        return EXIT_NO_ANSWER
    except (KeyboardInterrupt, ExternalShutdownException):
        return options.interrupted
    except BrokenPipeError:                # e.g. kinodyn efforts | head -3: the reader is done
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())   # so that flushing at exit does not fail again
        return EXIT_OK if options.command in ('efforts', 'diagnostics') else EXIT_FAILED
    except UsageError as exc:
        _report(str(exc))
        return EXIT_USAGE
    except BadAnswer as exc:
        _report(str(exc))
        return EXIT_FAILED
    except NotWritten as exc:
        _report(str(exc))
        return EXIT_NOT_WRITTEN
    finally:
        try:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        except KeyboardInterrupt:          # a second Ctrl-C while shutting down
            pass


if __name__ == '__main__':
    sys.exit(main())
