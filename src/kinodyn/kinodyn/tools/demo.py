# SPDX-License-Identifier: Apache-2.0
"""
``make demo``: start the installed nodes, query them, print the answers, stop them.

Three parts: rrp_ik's sample poses; ppr_sim driven by a controller while ppr_dynamics recovers
the efforts; and the closed loop of urdf_dynamics' gravity_efforts onto urdf_sim's
effort_commands holding the UR5 (the installed ur5.urdf) still.

Run as ``python -m kinodyn.tools.demo --ik-config config/rrp_ik.yaml
--dynamics-config config/ppr_dynamics.yaml`` in a shell with the workspace sourced.
"""
import argparse
from dataclasses import fields
import math
from pathlib import Path
import sys
import tempfile
import time

from kinodyn.core import ppr
from kinodyn.nodes.ppr_parameters import SIM_NODE_NAME
from kinodyn.nodes.rrp_parameters import NODE_NAME as IK_NODE_NAME
from kinodyn.ros.qos import SERVICE_CLIENT_QOS, TOPIC_QOS
from kinodyn.tools import demo_motion, plot
from kinodyn.tools.formatting import format_ik_answer, status_name
from kinodyn.tools.plot import DYNAMICS_PLOT_SIZE, GRAVITY_PLOT_SIZE, IK_PLOT_SIZE
from kinodyn.tools.processes import config_file, description_file, NodeProcess
from kinodyn.tools.ros_client import call_service, fetch_ik_arm, get_parameters, NoAnswer, solve_ik
from kinodyn_interfaces.msg import DynamicsTerms
from kinodyn_interfaces.srv import ComputeDynamics, SolveIK
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
import yaml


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
    """G(q0), the effort that holds the arm at rest at q0, asked of the dynamics node."""
    client = node.create_client(ComputeDynamics, 'compute_dynamics',
                                qos_profile=SERVICE_CLIENT_QOS)
    zero = [0.0] * len(q0)
    answer = call_service(node, client, ComputeDynamics.Request(
        position=list(q0), velocity=zero, acceleration=zero))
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


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def gravity_demo(node: Node, q0, duration: float = 5.0) -> None:
    """
    Watch urdf_sim hold the UR5 at q0 on urdf_dynamics' gravity_efforts, for ``duration`` s.

    Simulated time, from the first command on: how many commands per state arrived, and how
    far the arm moved from q0.
    """
    states, commands = [], []
    sub = node.create_subscription(JointState, 'joint_states', states.append, TOPIC_QOS)
    cmd = node.create_subscription(Float64MultiArray, 'effort_commands',
                                   lambda msg: commands.append(len(states)), TOPIC_QOS)
    deadline = time.monotonic() + 15.0
    while not commands or not states:
        if time.monotonic() > deadline:
            raise NoAnswer(f'no command on effort_commands within 15 s ({len(states)} '
                           'joint_states seen from urdf_sim)')
        rclpy.spin_once(node, timeout_sec=0.05)
    first = len(states) - 1
    start = _stamp(states[first])
    deadline = time.monotonic() + 4 * duration + 10.0
    while _stamp(states[-1]) - start < duration:
        if time.monotonic() > deadline:
            raise NoAnswer(f'urdf_sim simulated {_stamp(states[-1]) - start:.2f} s of '
                           f'{duration:g} s in {4 * duration + 10.0:g} s of wall time')
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_subscription(sub)
    node.destroy_subscription(cmd)
    window = states[first:]
    received = sum(1 for index in commands if index > first)
    moved = max(abs(a - b) for msg in window for a, b in zip(msg.position, q0))
    names = ', '.join(window[0].name)
    print(f'{len(window)} joint_states of {names} seen here in {duration:g} s of simulated '
          f'time from the first command; {received} gravity_efforts commands seen '
          f'({received / max(len(window) - 1, 1):.2f} per state seen); the arm moved at most '
          f'{moved * 1e3:.3g} mrad from q0\n')


def urdf_demo(node: Node, plot_dir: Path, codes: dict) -> None:
    """Close the loop urdf_dynamics -> urdf_sim on the UR5; then plot it held and falling."""
    path = description_file(demo_motion.UR5_DESCRIPTION)
    description = Path(path).read_text()
    q0 = list(demo_motion.UR5_HOLD_POSITION)
    print('Any arm from its URDF: urdf_dynamics publishes gravity_efforts, remapped onto '
          f"urdf_sim's effort_commands ({path}, q0 = {q0} rad)\n")
    with tempfile.TemporaryDirectory() as tmp:
        # a parameter file: the description's comments hold ': ', which -p would parse as YAML
        dynamics_file = Path(tmp) / 'urdf_dynamics.yaml'
        dynamics_file.write_text(yaml.safe_dump(
            {'/**': {'ros__parameters': {'robot_description': description}}}))
        with NodeProcess(['urdf_dynamics_node'], params_file=str(dynamics_file),
                         ros_args=['-r', 'gravity_efforts:=effort_commands']) as dynamics:
            hold = holding_effort(node, q0)     # at rest at q0 until the loop closes
            sim_file = Path(tmp) / 'urdf_sim.yaml'
            sim_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
                'robot_description': description, 'initial_position': q0,
                'initial_effort': hold}}}))
            with NodeProcess(['urdf_sim_node'], params_file=str(sim_file)) as sim:
                gravity_demo(node, q0)
                codes['urdf_sim_node'] = sim.stop()
            codes['urdf_dynamics_node'] = dynamics.stop()
    out = plot_dir / 'gravity.png'
    plot.draw_gravity(plot.gravity_plot_data(description, q0), out, *GRAVITY_PLOT_SIZE)
    print(f'wrote {out}: the UR5 from q0, simulated offline as urdf_sim does, with its gravity '
          'effort commanded and without\n')


def main(args=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--ik-config', default=config_file('rrp_ik.yaml'),
                        help='parameter file of rrp_ik_node (default: the installed one)')
    parser.add_argument('--dynamics-config', default=config_file('ppr_dynamics.yaml'),
                        help='parameter file of ppr_dynamics_node and ppr_sim_node '
                             '(default: the installed one)')
    parser.add_argument('--plot-dir', default='demo', type=Path,
                        help='where the plots are written (default: demo/)')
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
        urdf_demo(node, options.plot_dir, codes)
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
