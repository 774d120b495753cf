# SPDX-License-Identifier: Apache-2.0
"""
Answers of the kinodyn services and topics as text and as JSON-ready dicts.

Shared by the ``kinodyn`` command and ``make demo``. Works on the response messages (any
object with their fields); imports no ROS module.
"""
import math
from typing import List, Sequence

from kinodyn.rrp import IKStatus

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
    stamp = msg.header.stamp
    units = EFFORT_UNITS + ('',) * max(0, len(msg.effort) - 3)
    values = '  '.join(f'{n} = {v:+.9g} {u}'.rstrip()
                       for n, v, u in zip(msg.name, msg.effort, units))
    return f'{stamp.sec}.{stamp.nanosec:09d}  {values}'


def efforts_dict(msg) -> dict:
    stamp = msg.header.stamp
    return {'stamp': {'sec': stamp.sec, 'nanosec': stamp.nanosec},
            'time': stamp.sec + 1e-9 * stamp.nanosec,
            'name': list(msg.name), 'position': numbers(msg.position),
            'velocity': numbers(msg.velocity), 'effort': numbers(msg.effort)}
