# SPDX-License-Identifier: Apache-2.0
"""
The plots: the data handed to the drawing (geometry, simulated motion) and the PNG files.

No pixel comparisons: the geometry is checked against the forward kinematics of the branches,
the motion against the simulator, and a file by its PNG signature and IHDR size.
"""
import json
import math
from pathlib import Path
import struct
import subprocess
import sys
import time

from helpers import config_arm, config_ppr_params, IK_CONFIG
from kinodyn.core import ppr, rigid_body, rrp, simulation
from kinodyn.tools import demo_motion, plot
from kinodyn.tools.processes import NodeProcess
from matplotlib.path import Path as PolygonPath
import numpy as np
import pytest


def png_size(path: Path):
    """(width, height) of a PNG file; fails unless it starts with a PNG signature and IHDR."""
    data = path.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n', 'not a PNG signature'
    length, chunk = struct.unpack('>I4s', data[8:16])
    assert (length, chunk) == (13, b'IHDR')
    width, height = struct.unpack('>II', data[16:24])
    assert data[-12:] == b'\x00\x00\x00\x00IEND\xaeB`\x82', 'PNG not complete'
    return width, height


def angle_difference(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2.0 * math.pi))


def check_branch_geometry(data: plot.IKPlotData, arm: rrp.RRPArm):
    """Every drawn arm is the FK of its joints and reaches the target."""
    x, y, phi = data.target
    for branch in data.branches:
        theta1, theta2, d3 = branch.joints
        base, elbow, tip = branch.points
        assert base == (0.0, 0.0)
        assert math.hypot(*elbow) == pytest.approx(arm.a1, rel=1e-12)
        assert math.atan2(elbow[1], elbow[0]) == pytest.approx(
            math.atan2(math.sin(theta1), math.cos(theta1)), abs=1e-12)
        # The tool is d3 along phi = theta1 + theta2 - pi/2 from the end of link 1.
        tool_phi = theta1 + theta2 - math.pi / 2
        assert tip[0] - elbow[0] == pytest.approx(d3 * math.cos(tool_phi), abs=1e-12)
        assert tip[1] - elbow[1] == pytest.approx(d3 * math.sin(tool_phi), abs=1e-12)
        assert tip == pytest.approx((x, y), abs=1e-9)            # reaches the target ...
        assert angle_difference(branch.tip[2], phi) < 1e-9       # ... with its orientation


def test_ik_plot_data_is_the_forward_kinematics_of_the_branches():
    arm = rrp.RRPArm(1.3, d3_limits=(-3.0, 3.0))
    rng = np.random.default_rng(5)
    counts = {0: 0, 1: 0, 2: 0}
    for x, y, phi in rng.uniform([-3, -3, -math.pi], [3, 3, math.pi], size=(300, 3)):
        result = rrp.solve_ik(arm, x, y, phi)
        data = plot.ik_plot_data(arm, (x, y, phi), result.solutions)
        counts[len(data.branches)] += 1
        assert [b.joints for b in data.branches] == [tuple(s) for s in result.solutions]
        check_branch_geometry(data, arm)
        # The band is exactly where a pose with this phi is reachable.
        assert data.band.contains((x, y)) == (result.status != rrp.IKStatus.UNREACHABLE)
        assert PolygonPath(data.band.polygon).contains_point((x, y)) == data.band.contains((x, y))
        assert data.band.normal == pytest.approx((math.sin(phi), -math.cos(phi)), abs=1e-15)
        assert data.band.half_width == arm.a1
        xmin, xmax, ymin, ymax = data.view
        for px, py in [(x, y), (arm.a1, arm.a1), (-arm.a1, -arm.a1)] + [
                p for b in data.branches for p in b.points]:
            assert xmin < px < xmax and ymin < py < ymax
    assert counts[2] > 50 and counts[0] > 50          # both cases were exercised


def test_ik_plot_data_draws_the_given_joints_not_the_target():
    """A branch that does not solve the pose is drawn where its FK puts it, off target."""
    arm = rrp.RRPArm(1.0)
    good = rrp.solve_ik(arm, 1.1, 0.6, 0.0).solutions[0]
    wrong = (good[0] + 0.1, good[1], good[2])
    data = plot.ik_plot_data(arm, (1.1, 0.6, 0.0), [wrong])
    (branch,) = data.branches
    assert branch.tip == pytest.approx(rrp.forward_kinematics(arm, *wrong), abs=1e-15)
    assert math.dist(branch.points[2], (1.1, 0.6)) > 0.05


def test_draw_ik_writes_a_png_of_the_stated_size(tmp_path):
    arm = rrp.RRPArm(1.0)
    for pose, size in [((1.1, 0.6, 0.0), (640, 480)), ((0.0, 3.0, 0.0), (333, 777))]:
        result = rrp.solve_ik(arm, *pose)
        data = plot.ik_plot_data(arm, pose, result.solutions, title=result.message)
        path = tmp_path / f'ik_{size[0]}.png'
        plot.draw_ik(data, path, *size)
        assert png_size(path) == size


@pytest.fixture(scope='module')
def motion():
    return plot.dynamics_plot_data(config_ppr_params(), duration=1.5, time_step=1e-3)


def test_dynamics_plot_data_is_the_simulated_motion(motion):
    params = config_ppr_params()
    t = motion.time
    assert t.shape == (1501,) and t[0] == 0.0 and t[-1] == pytest.approx(1.5, abs=1e-12)
    assert np.all(np.diff(t) > 0)
    assert np.diff(t) == pytest.approx(1e-3, abs=1e-12)
    assert motion.position.shape == motion.velocity.shape == motion.effort.shape == (1501, 3)
    # L = K - P pointwise, and K, P are the scalar formulas of the math core.
    assert np.max(np.abs(motion.lagrangian - (motion.kinetic - motion.potential))) < 1e-12
    for k in (0, 700, 1500):
        q, qd = motion.position[k], motion.velocity[k]
        assert motion.kinetic[k] == pytest.approx(ppr.kinetic_energy(params, q, qd), abs=1e-12)
        assert motion.potential[k] == pytest.approx(ppr.potential_energy(params, q), abs=1e-12)
    # The sampled tau is what the simulator applied: replaying it step by step reproduces the
    # motion exactly, and it is the documented effort law at each sample.
    replay = simulation.PPRSimulator(params, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1e-3)
    law = demo_motion.tracking_effort(params)
    for k in range(len(t)):
        assert replay.q == tuple(motion.position[k]) and replay.qd == tuple(motion.velocity[k])
        assert replay.time == pytest.approx(t[k], abs=1e-12)
        assert tuple(motion.effort[k]) == law(t[k], replay.q, replay.qd)
        replay.step(tuple(motion.effort[k]))
    # Bounded and not trivial: the PD loop tracks the reference within a fraction of it.
    amplitude = np.array(demo_motion.REFERENCE_AMPLITUDE)
    assert np.all(np.max(np.abs(motion.position), axis=0) < 1.5 * amplitude)
    assert np.all(np.max(np.abs(motion.position), axis=0) > 0.5 * amplitude)


def test_draw_dynamics_writes_a_png_of_the_stated_size(motion, tmp_path):
    for size in [(1200, 900), (500, 700)]:
        path = tmp_path / f'dynamics_{size[0]}.png'
        plot.draw_dynamics(motion, path, *size)
        assert png_size(path) == size


def test_gravity_plot_data_holds_with_compensation_and_falls_without(tmp_path):
    """The closed loop offline: G(q) commanded every 2 ms holds the UR5; zero lets it fall."""
    description = (Path(__file__).resolve().parents[1] / 'urdf' / 'ur5.urdf').read_text()
    q0 = demo_motion.UR5_HOLD_POSITION
    data = plot.gravity_plot_data(description, q0, duration=1.0)
    assert data.time.shape == (501,) and data.time[-1] == pytest.approx(1.0, abs=1e-12)
    assert data.held.shape == data.fallen.shape == (501, 6)
    assert np.max(np.abs(data.held - np.array(q0))) < 1e-9
    assert np.max(np.abs(data.fallen[-1] - np.array(q0))) > 0.05
    # G(q0) held for the first command period (initial_effort), then zero: the fall starts
    # at t1 = 2 ms as q̈ = M⁻¹(−G) from rest, q ≈ q0 + ½ q̈ (t − t1)² over the next 8 ms
    arm = rigid_body.RigidBodyArm(description)
    start = np.linalg.solve(arm.mass_matrix(q0), -arm.gravity_effort(q0))
    np.testing.assert_array_equal(data.fallen[1], q0)
    np.testing.assert_allclose(data.fallen[5] - q0, 0.5 * start * (data.time[5] - 0.002) ** 2,
                               rtol=0.05, atol=1e-7)
    path = tmp_path / 'gravity.png'
    plot.draw_gravity(data, path, 800, 600)
    assert png_size(path) == (800, 600)


def test_parse_size():
    assert plot.parse_size('1200x900') == (1200, 900)
    assert plot.parse_size('640X480') == (640, 480)
    for bad in ('1200', '12x', 'axb', '99x500', '500x10001', '-5x5'):
        with pytest.raises(ValueError):
            plot.parse_size(bad)


def kinodyn(*args, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'kinodyn.tools.cli', *map(str, args)],
                          capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


@pytest.mark.timeout(90)
def test_kinodyn_plot_ik_draws_what_the_running_node_returns(tmp_path):
    arm = config_arm()
    with NodeProcess(['rrp_ik_node'], params_file=str(IK_CONFIG),
                     log_path=str(tmp_path / 'rrp_ik.log')) as node:
        deadline = time.monotonic() + 40.0
        while 'ready' not in node.output():
            assert node.poll() is None and time.monotonic() < deadline, node.output()
            time.sleep(0.1)
        solved, unreachable = tmp_path / 'ik.png', tmp_path / 'unreachable.png'
        commands = [('plot', 'ik', 1.1, 0.6, 0.0, '-o', solved, '--size', '640x480', '--json'),
                    ('plot', 'ik', 0.0, 3.0, 0.0, '-o', unreachable)]
        processes = [subprocess.Popen([sys.executable, '-m', 'kinodyn.tools.cli', *map(str, args),
                                       '--timeout', '15'], stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True,
                                      stdin=subprocess.DEVNULL) for args in commands]
        try:
            (out, err), (out2, err2) = [p.communicate(timeout=60) for p in processes]
        finally:
            for p in processes:
                p.kill()
        assert node.poll() is None, node.output()
    assert processes[0].returncode == 0, err
    assert png_size(solved) == (640, 480)
    drawn = json.loads(out)
    expected = rrp.solve_ik(arm, 1.1, 0.6, 0.0)
    assert [b['joints'] for b in drawn['branches']] == [
        pytest.approx(s, abs=1e-12) for s in expected.solutions]
    assert len(drawn['branches']) == 2 and drawn['a1'] == arm.a1
    for branch in drawn['branches']:
        base, elbow, tip = branch['points']
        assert base == [0.0, 0.0] and math.hypot(*elbow) == pytest.approx(arm.a1)
        assert tip == pytest.approx([1.1, 0.6], abs=1e-9)
    assert f'wrote {solved} (640x480 px): SOLVED' in err
    # Unreachable: the plot is still written (target outside the band), exit code 1.
    assert processes[1].returncode == 1, err2
    assert png_size(unreachable) == (1000, 900)
    assert 'UNREACHABLE' in out2


def test_kinodyn_plot_dynamics_writes_the_png(tmp_path):
    path = tmp_path / 'dynamics.png'
    run = kinodyn('plot', 'dynamics', '-o', path, '--duration', 0.5)
    assert run.returncode == 0, run.stderr
    assert png_size(path) == (1200, 900)
    p = config_ppr_params()
    assert f'mass_a={p.mass_a:g} kg' in run.stdout and '0.5 s simulated' in run.stdout
    unwritable = kinodyn('plot', 'dynamics', '-o', tmp_path / 'no' / 'such' / 'dir.png',
                         '--duration', 0.1)
    assert unwritable.returncode == 4
    assert 'cannot write' in unwritable.stderr and 'Traceback' not in unwritable.stderr


def test_ik_path_plot_data_has_a_gap_where_a_branch_is_missing(tmp_path):
    data = plot.ik_path_plot_data([2, 0, 1], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9],
                                  ['a', 'b', 'c'], 'path')
    assert data.index.tolist() == [0, 1, 2]
    assert data.branches[0].tolist() == [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]
    assert np.isnan(data.branches[1]).all() and np.isnan(data.branches[2, 1]).all()
    assert data.branches[2, 0].tolist() == [0.7, 0.8, 0.9]
    with pytest.raises(ValueError, match='do not match'):
        plot.ik_path_plot_data([2], [0.1, 0.2, 0.3])
    path = tmp_path / 'path.png'
    plot.draw_ik_path(data, path, 500, 400)
    assert png_size(path) == (500, 400)
