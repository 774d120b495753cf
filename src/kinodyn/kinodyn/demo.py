"""``make demo``: start the installed nodes, query them, print the answers, stop them.

Run as ``python -m kinodyn.demo --ik-config config/rrp_ik.yaml
--dynamics-config config/ppr_dynamics.yaml`` in a shell with the workspace sourced.
"""
import argparse
import math
import sys
import time

import rclpy
from geometry_msgs.msg import Pose2D
from kinodyn_interfaces.srv import SolveIK
from rclpy.node import Node

from kinodyn.processes import NodeProcess, config_file
from kinodyn.ros_client import NoAnswer, call_service, get_parameters

STATUS_NAMES = {SolveIK.Response.SOLVED: 'SOLVED', SolveIK.Response.UNREACHABLE: 'UNREACHABLE',
                SolveIK.Response.OUT_OF_LIMITS: 'OUT_OF_LIMITS',
                SolveIK.Response.INVALID_INPUT: 'INVALID_INPUT'}


def ik_demo(node: Node) -> None:
    a1, d3_limits, names = get_parameters(node, 'rrp_ik', ['a1', 'd3_limits', 'joint_names'])
    print(f'RRP inverse kinematics: service solve_ik of node rrp_ik '
          f'(a1 = {a1:g} m, {names[2]} limits [{d3_limits[0]:g}, {d3_limits[1]:g}] m)\n')
    # Sample poses in units of a1: phi = 0 makes h = -Py, so Py sets the case.
    samples = [
        ('two branches', (1.1 * a1, 0.6 * a1, 0.0)),
        ('one branch, on the workspace boundary (|h| = a1)', (0.5 * a1, -a1, 0.0)),
        ('unreachable (|h| = 3 a1 > a1)', (0.0, 3.0 * a1, 0.0)),
        ('out of limits (both branches need d3 < 0)', (-2.0 * a1, 0.0, 0.0)),
        ('invalid input', (math.nan, 0.0, 0.0)),
    ]
    client = node.create_client(SolveIK, 'solve_ik')
    for title, (x, y, theta) in samples:
        started = time.perf_counter()
        answer = call_service(node, client, SolveIK.Request(pose=Pose2D(x=x, y=y, theta=theta)))
        elapsed_ms = (time.perf_counter() - started) * 1e3
        print(f'  {title}')
        print(f'    pose x = {x:.4g} m, y = {y:.4g} m, phi = {theta:.4g} rad   '
              f'({elapsed_ms:.1f} ms round trip)')
        print(f'    -> {STATUS_NAMES[answer.status]}: {answer.message}   '
              f'(discriminant {answer.discriminant:.4g} m^2'
              + (', singular' if answer.singular else '') + ')')
        for i, solution in enumerate(answer.solutions, 1):
            values = ', '.join(f'{n} = {p:+.6f} {"m" if j == 2 else "rad"}'
                               for j, (n, p) in enumerate(zip(solution.name, solution.position)))
            print(f'       branch {i}: {values}')
        print()
    node.destroy_client(client)


def main(args=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--ik-config', default=config_file('rrp_ik.yaml'),
                        help='parameter file of rrp_ik_node (default: the installed one)')
    parser.add_argument('--dynamics-config', default=config_file('ppr_dynamics.yaml'),
                        help='parameter file of ppr_dynamics_node (default: the installed one)')
    options = parser.parse_args(args)

    rclpy.init()
    node = rclpy.create_node('kinodyn_demo')
    try:
        with NodeProcess(['rrp_ik_node'], params_file=options.ik_config) as ik_node:
            ik_demo(node)
            code = ik_node.stop()
            print(f'rrp_ik_node stopped with SIGINT, exit code {code}\n')
        return 0 if code == 0 else 1
    except NoAnswer as exc:
        print(f'demo failed: {exc}', file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
