# SPDX-License-Identifier: Apache-2.0
"""
``make demo``: start the installed nodes, query them, print the answers, stop them.

Run as ``python -m kinodyn.demo --ik-config config/rrp_ik.yaml
--dynamics-config config/ppr_dynamics.yaml`` in a shell with the workspace sourced.
"""
import argparse
from dataclasses import fields
import math
from pathlib import Path
import sys
import time

from kinodyn import demo_motion, plot, ppr
from kinodyn.formatting import format_ik_answer, status_name
from kinodyn.plot import DYNAMICS_PLOT_SIZE, IK_PLOT_SIZE
from kinodyn.ppr_parameters import SIM_NODE_NAME
from kinodyn.processes import config_file, NodeProcess
from kinodyn.qos import SERVICE_CLIENT_QOS, TOPIC_QOS
from kinodyn.ros_client import call_service, fetch_ik_arm, get_parameters, NoAnswer, solve_ik
from kinodyn.rrp_parameters import NODE_NAME as IK_NODE_NAME
from kinodyn_interfaces.msg import DynamicsTerms
from kinodyn_interfaces.srv import ComputeDynamics, SolveIK
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray


def ik_demo(node: Node, plot_dir: Path) -> None:
    """Print the sample poses through solve_ik; draw the two-branch pose into plot_dir."""
    arm = fetch_ik_arm(node, IK_NODE_NAME, timeout=5.0)
    a1 = arm.a1
    print(f'RRP inverse kinematics: service solve_ik of node rrp_ik (a1 = {a1:g} m, '
          f'{arm.joint_names[2]} limits [{arm.d3_limits[0]:g}, {arm.d3_limits[1]:g}] m)\n')
    # Sample poses in units of a1: phi = 0 makes h = -Py, so Py sets the case.
    samples = [
        ('two branches', (1.1 * a1, 0.6 * a1, 0.0)),
        ('one branch, on the workspace boundary (|h| = a1)', (0.5 * a1, -a1, 0.0)),
        ('unreachable (|h| = 3 a1 > a1)', (0.0, 3.0 * a1, 0.0)),
        ('out of limits (both branches need d3 < 0)', (-2.0 * a1, 0.0, 0.0)),
        ('invalid input', (math.nan, 0.0, 0.0)),
    ]
    client = node.create_client(SolveIK, 'solve_ik', qos_profile=SERVICE_CLIENT_QOS)
    answers = []
    for title, pose in samples:
        started = time.perf_counter()
        answer = solve_ik(node, pose, 5.0, client)
        elapsed_ms = (time.perf_counter() - started) * 1e3
        print(f'== {title} ({elapsed_ms:.1f} ms round trip)')
        print(format_ik_answer(pose, answer) + '\n')
        answers.append((title, pose, answer))
    node.destroy_client(client)
    _, pose, answer = answers[0]
    data = plot.ik_plot_data(arm, pose, [tuple(s.position) for s in answer.solutions],
                             f'{status_name(answer.status)}: {answer.message}')
    path = plot_dir / 'ik.png'
    plot.draw_ik(data, path, *IK_PLOT_SIZE)
    print(f'wrote {path}: the arm in both branches for pose {pose}\n')


def holding_effort(node: Node, q0) -> list:
    """G(q0), the effort that holds the arm at rest at q0, asked of ppr_dynamics."""
    client = node.create_client(ComputeDynamics, 'compute_dynamics',
                                qos_profile=SERVICE_CLIENT_QOS)
    answer = call_service(node, client, ComputeDynamics.Request(
        position=list(q0), velocity=[0.0] * 3, acceleration=[0.0] * 3))
    node.destroy_client(client)
    if not answer.success:
        raise NoAnswer(f'compute_dynamics failed: {answer.message}')
    return [float(v) for v in answer.terms.gravity_effort]


def dynamics_demo(node: Node, duration: float = 1.0) -> ppr.PPRParams:
    """
    Drive the simulated arm with a PD + gravity-compensation controller, print a few rows.

    ppr_sim integrates the motion; ppr_dynamics sees only its joint_states and recovers the
    efforts from the motion (q̈ by backward differences). The effort a state's q̈ comes from
    is the command held over the step before it: the 'applied' column.
    """
    names = [field.name for field in fields(ppr.PPRParams)]
    params = ppr.PPRParams.from_parameters(
        dict(zip(names, get_parameters(node, SIM_NODE_NAME, names))))
    print(f'PPR dynamics: ppr_sim publishes joint_states, ppr_dynamics turns them into efforts '
          f'(mA = {params.mass_a:g}, mB = {params.mass_b:g}, mC = {params.mass_c:g} kg, '
          f'a3 = {params.a3:g} m, g = {params.gravity:g} m/s^2)\n')
    law = demo_motion.tracking_effort(params)     # G(q) + PD tracking of a smooth reference
    commands = node.create_publisher(Float64MultiArray, 'effort_commands', TOPIC_QOS)
    applied, recovered, start = {}, [], []

    def control(msg: JointState) -> None:
        # the sim lists the joints in its configured order: d1, d2, theta3
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        applied[t] = tuple(msg.effort)
        start or start.append(t)
        tau = law(t - start[0], tuple(msg.position), tuple(msg.velocity))
        commands.publish(Float64MultiArray(data=list(tau)))

    states = node.create_subscription(JointState, 'joint_states', control, TOPIC_QOS)
    terms = node.create_subscription(DynamicsTerms, 'dynamics_terms', recovered.append, TOPIC_QOS)
    # wait until the loop is closed (discovery is not symmetric: seeing a publisher does not
    # mean it sees us yet), then run it for `duration` of wall time
    deadline = time.monotonic() + 15.0
    while not recovered:
        if time.monotonic() > deadline:
            raise NoAnswer('no dynamics_terms from ppr_dynamics within 15 s '
                           f'({len(applied)} joint_states seen from ppr_sim)')
        rclpy.spin_once(node, timeout_sec=0.05)
    end = time.monotonic() + duration
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_subscription(states)
    node.destroy_subscription(terms)
    node.destroy_publisher(commands)

    stamps = sorted(applied)
    previous = dict(zip(stamps[1:], stamps))
    print('   t [s]   d1 [m]   d2 [m] th3 [rad] |  applied: F1 [N]  F2 [N] tau3 [Nm] |'
          ' ppr_dynamics: F1 [N]  F2 [N] tau3 [Nm] |   L [J]')
    shown, next_t = 0, None
    for msg in recovered:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if not msg.acceleration_estimated or t not in previous:
            continue
        if next_t is None:
            next_t = t
        if t + 1e-9 < next_t:
            continue
        next_t = t + 0.1
        shown += 1
        tau = applied[previous[t]]
        print(f'{t:8.3f} {msg.position[0]:+8.4f} {msg.position[1]:+8.4f} {msg.position[2]:+9.4f} |'
              f'         {tau[0]:+7.3f} {tau[1]:+7.3f} {tau[2]:+9.4f} |'
              f'              {msg.effort[0]:+7.3f} {msg.effort[1]:+7.3f} {msg.effort[2]:+9.4f} |'
              f' {msg.lagrangian:+8.4f}')
    print(f'\n{len(recovered)} dynamics_terms received in the {duration:g} s after the loop '
          f'closed ({len(applied)} joint_states seen in all, the wait for discovery included; '
          f'{shown} rows shown, one every 0.1 s)\n')
    return params


def main(args=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--ik-config', default=config_file('rrp_ik.yaml'),
                        help='parameter file of rrp_ik_node (default: the installed one)')
    parser.add_argument('--dynamics-config', default=config_file('ppr_dynamics.yaml'),
                        help='parameter file of ppr_dynamics_node and ppr_sim_node '
                             '(default: the installed one)')
    parser.add_argument('--plot-dir', default='demo', type=Path,
                        help='where the two plots are written (default: demo/)')
    options = parser.parse_args(args)

    options.plot_dir.mkdir(parents=True, exist_ok=True)
    rclpy.init()
    node = rclpy.create_node('kinodyn_demo')
    codes = {}
    try:
        with NodeProcess(['rrp_ik_node'], params_file=options.ik_config) as ik_node:
            ik_demo(node, options.plot_dir)
            codes['rrp_ik_node'] = ik_node.stop()
        with NodeProcess(['ppr_dynamics_node'], params_file=options.dynamics_config) as dyn:
            # the simulated arm starts at rest at q = 0, held there by G(0) until commanded
            hold = holding_effort(node, (0.0, 0.0, 0.0))
            with NodeProcess(['ppr_sim_node'], params_file=options.dynamics_config, ros_args=[
                    '-p', 'initial_position:=[0.0, 0.0, 0.0]',
                    '-p', f'initial_effort:=[{hold[0]!r}, {hold[1]!r}, {hold[2]!r}]']) as sim_node:
                params = dynamics_demo(node)
                codes['ppr_sim_node'] = sim_node.stop()
            codes['ppr_dynamics_node'] = dyn.stop()
    except NoAnswer as exc:
        print(f'demo failed: {exc}', file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print('nodes stopped with SIGINT: ' + ', '.join(f'{k} exit {v}' for k, v in codes.items()))
    path = options.plot_dir / 'dynamics.png'
    plot.draw_dynamics(plot.dynamics_plot_data(params), path, *DYNAMICS_PLOT_SIZE)
    print(f'wrote {path}: q, tau and K, P, L of 2.5 s of the same motion law, simulated')
    return 0 if all(code == 0 for code in codes.values()) else 1


if __name__ == '__main__':
    sys.exit(main())
