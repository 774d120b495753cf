# SPDX-License-Identifier: Apache-2.0
"""
Answers of the kinodyn services and topics as text and as JSON-ready dicts.

Shared by the ``kinodyn`` command and ``make demo``. Works on the response messages (any
object with their fields); imports no ROS module.
"""
import csv
import io
import math
from typing import List, Sequence, Tuple

from kinodyn.core.rrp import IKStatus

IK_UNITS = ('rad', 'rad', 'm')           # theta1, theta2, d3
EFFORT_UNITS = ('N', 'N', 'N.m')         # F1, F2, tau3


def status_name(status: int) -> str:
    """Return the name of a SolveIK status value (``SOLVED``, ...)."""
    try:
        return IKStatus(int(status)).name
    except ValueError:
        return f'status {int(status)}'


def json_number(value: float):
    """Return a float for JSON; None (null) when not finite (NaN is not valid JSON)."""
    value = float(value)
    return value if math.isfinite(value) else None


def numbers(values) -> List:
    return [json_number(v) for v in values]


def format_ik_answer(pose: Sequence[float], answer) -> str:
    """Format a SolveIK answer as text: status, message, discriminant, singular, branch table."""
    x, y, phi = pose
    lines = [f'solve_ik  x = {x:.9g} m, y = {y:.9g} m, phi = {phi:.9g} rad',
             f'status         {status_name(answer.status)} (success: '
             f'{str(bool(answer.success)).lower()})',
             f'message        {answer.message}',
             f'discriminant   {answer.discriminant:.9g} m^2',
             f'singular       {str(bool(answer.singular)).lower()}']
    if not answer.solutions:
        lines.append('branches       none')
        return '\n'.join(lines)
    names = list(answer.solutions[0].name) or ['theta1', 'theta2', 'd3']
    headers = ['branch'] + [f'{n} [{u}]' for n, u in zip(names, IK_UNITS)]
    widths = [max(len(h), 14) for h in headers]
    widths[0] = len(headers[0])
    lines.append('  '.join(h.rjust(w) for h, w in zip(headers, widths)))
    for i, branch in enumerate(answer.solutions, 1):
        cells = [str(i)] + [f'{v:+.9f}' for v in branch.position]
        lines.append('  '.join(c.rjust(w) for c, w in zip(cells, widths)))
    return '\n'.join(lines)


def ik_answer_dict(pose: Sequence[float], answer) -> dict:
    return {
        'pose': dict(zip(('x', 'y', 'theta'), numbers(pose))),
        'status': int(answer.status),
        'status_name': status_name(answer.status),
        'success': bool(answer.success),
        'message': answer.message,
        'discriminant': json_number(answer.discriminant),
        'singular': bool(answer.singular),
        'solutions': [{'name': list(s.name), 'position': numbers(s.position)}
                      for s in answer.solutions],
    }


POSE_FIELDS = ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw')


def format_pose_ik_answer(pose: Sequence[float], answer) -> str:
    """Format a SolvePoseIK answer as text: status, message, a table of the solutions."""
    x, y, z, qx, qy, qz, qw = pose
    lines = [f'solve_ik  position ({x:.9g}, {y:.9g}, {z:.9g}) m, orientation (x y z w) '
             f'({qx:.9g}, {qy:.9g}, {qz:.9g}, {qw:.9g})',
             f'status         {status_name(answer.status)} (success: '
             f'{str(bool(answer.success)).lower()})',
             f'message        {answer.message}']
    if not answer.solutions:
        lines.append('solutions      none')
        return '\n'.join(lines)
    headers = (['branch'] + [f'{n} [rad]' for n in answer.joint_names]
               + ['position error [m]', 'orientation error [rad]'])
    widths = [max(len(h), 13) for h in headers]
    widths[0] = len(headers[0])
    lines.append('  '.join(h.rjust(w) for h, w in zip(headers, widths)))
    for i, (solution, position, orientation) in enumerate(zip(
            answer.solutions, answer.position_error, answer.orientation_error), 1):
        cells = ([str(i)] + [f'{v:+.9f}' for v in solution.position]
                 + [f'{position:.3g}', f'{orientation:.3g}'])
        lines.append('  '.join(c.rjust(w) for c, w in zip(cells, widths)))
    return '\n'.join(lines)


def pose_ik_answer_dict(pose: Sequence[float], answer) -> dict:
    """Return a SolvePoseIK answer as a JSON-ready dict (non-finite numbers as None)."""
    return {
        'pose': dict(zip(POSE_FIELDS, numbers(pose))),
        'status': int(answer.status),
        'status_name': status_name(answer.status),
        'success': bool(answer.success),
        'message': answer.message,
        'joint_names': list(answer.joint_names),
        'solutions': [{'name': list(s.name), 'position': numbers(s.position)}
                      for s in answer.solutions],
        'position_error': numbers(answer.position_error),
        'orientation_error': numbers(answer.orientation_error),
    }


IK_PATH_COLUMNS = ('pose', 'x', 'y', 'theta', 'status', 'branch')


def read_poses_csv(text: str) -> List[Tuple[float, float, float]]:
    """
    Return the (x [m], y [m], theta [rad]) rows of a CSV text; ValueError says which row is bad.

    Each row holds three numbers (further columns are ignored); a first row that is not
    numeric is a header and skipped, and so are empty rows and rows starting with ``#``.

    Examples
    --------
    >>> read_poses_csv(chr(10).join(['x,y,theta', '1.1,0.6,0', '', '0,3,0.5']))
    [(1.1, 0.6, 0.0), (0.0, 3.0, 0.5)]

    """
    poses = []
    for number, row in enumerate(csv.reader(io.StringIO(text)), 1):
        if not row or not ''.join(row).strip() or row[0].lstrip().startswith('#'):
            continue
        try:
            if len(row) < 3:
                raise ValueError(f'{len(row)} column(s)')
            poses.append(tuple(float(value) for value in row[:3]))
        except ValueError as exc:
            if number == 1:
                continue                       # a header
            raise ValueError(f'row {number}: expected x, y, theta as numbers, got '
                             f'{",".join(row)!r} ({exc})') from None
    return poses


def ik_path_rows(poses: Sequence[Sequence[float]], answer):
    """
    Yield the rows of ``kinodyn ik-path``'s CSV: one per solution, one for a pose without.

    ``answer``: a SolveIKBatch response for ``poses``. Columns: IK_PATH_COLUMNS, then the
    joint names (values [rad, rad, m]; empty for a pose without a solution).
    """
    positions = list(answer.positions)
    row = 0
    for index, (pose, status, count) in enumerate(zip(poses, answer.status,
                                                      answer.solution_count)):
        start = [index, *(repr(float(v)) for v in pose), status_name(status)]
        if not count:
            yield start + ['', '', '', '']
        for branch in range(count):
            yield start + [branch + 1] + [repr(v) for v in positions[row:row + 3]]
            row += 3


def format_ik_path_csv(poses: Sequence[Sequence[float]], answer) -> str:
    """Return the CSV text of ``kinodyn ik-path``: a header, then :func:`ik_path_rows`."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator='\n')
    writer.writerow([*IK_PATH_COLUMNS, *answer.joint_names])
    writer.writerows(ik_path_rows(poses, answer))
    return out.getvalue()


def vector(values, units=EFFORT_UNITS, names=None) -> str:
    names = names or [''] * len(values)
    return ', '.join(f'{(n + " = ") if n else ""}{v:+.9g} {u}'
                     for n, v, u in zip(names, values, units))


def dynamics_answer_dict(request, answer) -> dict:
    """Return a ComputeDynamics answer for JSON; the computed terms are null when it failed."""
    t = answer.terms
    m = list(t.mass_matrix)
    n = len(t.effort)                   # the mass matrix is n x n, row-major
    state = {'position': numbers(request.position), 'velocity': numbers(request.velocity),
             'acceleration': numbers(request.acceleration)}
    if not answer.success:
        return {'success': False, 'message': answer.message, 'joint_names': list(t.joint_names),
                **state, **dict.fromkeys((
                    'effort', 'mass_matrix', 'velocity_effort', 'gravity_effort',
                    'kinetic_energy', 'potential_energy', 'lagrangian'))}
    return {
        'success': True,
        'message': answer.message,
        'joint_names': list(t.joint_names),
        **state,
        'effort': numbers(t.effort),
        'mass_matrix': [numbers(m[r:r + n]) for r in range(0, n * n, n)],
        'velocity_effort': numbers(t.velocity_effort),
        'gravity_effort': numbers(t.gravity_effort),
        'kinetic_energy': json_number(t.kinetic_energy),
        'potential_energy': json_number(t.potential_energy),
        'lagrangian': json_number(t.lagrangian),
    }


def format_dynamics_answer(request, answer) -> str:
    t = answer.terms
    names = list(t.joint_names) or ['d1', 'd2', 'theta3']
    lines = [f'compute_dynamics  joints {", ".join(names)}',
             f'  q      {vector(request.position, ("m", "m", "rad"))}',
             f'  qd     {vector(request.velocity, ("m/s", "m/s", "rad/s"))}',
             f'  qdd    {vector(request.acceleration, ("m/s^2", "m/s^2", "rad/s^2"))}',
             f'success  {str(bool(answer.success)).lower()}: {answer.message}']
    if not answer.success:
        return '\n'.join(lines)
    m = list(t.mass_matrix)
    n = len(t.effort)
    lines += [f'effort   {vector(t.effort, names=("F1", "F2", "tau3"))}',
              'M(q)     ' + '\n         '.join(
                  '[' + ' '.join(f'{v:+.9g}'.rjust(16) for v in m[r:r + n]) + ' ]'
                  for r in range(0, n * n, n)),
              f'C qd^2   {vector(t.velocity_effort)}',
              f'G(q)     {vector(t.gravity_effort)}',
              f'K = {t.kinetic_energy:+.9g} J, P = {t.potential_energy:+.9g} J, '
              f'L = K - P = {t.lagrangian:+.9g} J']
    return '\n'.join(lines)


def format_efforts(msg) -> str:
    """Return a joint_efforts message as one line: the stamp, then each joint's effort."""
    # no units: a JointState does not say which joints are prismatic [N] and which turn [N.m]
    stamp = msg.header.stamp
    values = '  '.join(f'{n} = {v:+.9g}' for n, v in zip(msg.name, msg.effort))
    return f'{stamp.sec}.{stamp.nanosec:09d}  {values}'


def efforts_dict(msg) -> dict:
    stamp = msg.header.stamp
    return {'stamp': {'sec': stamp.sec, 'nanosec': stamp.nanosec},
            'time': stamp.sec + 1e-9 * stamp.nanosec,
            'name': list(msg.name), 'position': numbers(msg.position),
            'velocity': numbers(msg.velocity), 'effort': numbers(msg.effort)}


LEVELS = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}


def level_of(status) -> int:
    """Return a DiagnosticStatus level (a byte field: bytes of length 1 in rclpy) as an int."""
    level = status.level
    return level[0] if isinstance(level, (bytes, bytearray)) else int(level)


def format_diagnostics(status) -> str:
    """Return a DiagnosticStatus as one line: level, name, message, then key=value pairs."""
    level = LEVELS.get(level_of(status), 'level ?')
    values = ', '.join(f'{kv.key}={kv.value}' for kv in status.values)
    return f'[{level}] {status.name}: {status.message}' + (f' | {values}' if values else '')


def diagnostics_dict(status) -> dict:
    """Return a DiagnosticStatus for JSON."""
    level = level_of(status)
    return {'level': level, 'level_name': LEVELS.get(level, '?'), 'name': status.name,
            'message': status.message, 'values': {kv.key: kv.value for kv in status.values}}
