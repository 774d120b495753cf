# SPDX-License-Identifier: Apache-2.0
"""
Pictures of what the numbers mean: IK branches, simulated motions, an arm held against gravity.

The RRP arm in its IK branches, a simulated PPR motion, and an arm from its URDF held by its
gravity effort (and falling without it).

Each plot is split in two steps so that tests can check what is drawn without looking at
pixels:

- ``ik_plot_data`` / ``dynamics_plot_data`` compute the data (geometry from the forward
  kinematics of the branches; a simulated trajectory with its efforts and energies);
- ``draw_ik`` / ``draw_dynamics`` draw that data into a PNG file of an exact pixel size.

Drawing uses matplotlib's object API with the Agg canvas (``Figure`` + ``FigureCanvasAgg``):
headless, no pyplot and no global backend state. matplotlib is imported only by the drawing
functions, so the data functions work without it.

Units: m, rad, s, N, N·m, J. No ROS imports.
"""
from dataclasses import dataclass
import math
import textwrap
from typing import Sequence, Tuple

from kinodyn.core import ppr, rrp, simulation
from kinodyn.tools import demo_motion
import numpy as np

Point = Tuple[float, float]

DPI = 100                # fixed: a figure of (W/DPI, H/DPI) inches is exactly W x H pixels
MIN_SIZE_PX = 100
MAX_SIZE_PX = 10000
IK_PLOT_SIZE = (1000, 900)           # default (width, height) [px] of kinodyn plot ik
DYNAMICS_PLOT_SIZE = (1200, 900)     # and of kinodyn plot dynamics
GRAVITY_PLOT_SIZE = (1200, 900)      # and of kinodyn plot gravity
IK_PATH_PLOT_SIZE = (1200, 900)      # and of kinodyn plot ik-path


# --------------------------------------------------------------------------------------------
# RRP inverse kinematics: the arm in each branch
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class BranchGeometry:
    """
    One IK branch drawn as the arm: base -> end of link 1 (elbow) -> tool tip.

    joints: (theta1 [rad], theta2 [rad], d3 [m]) as the IK returned it.
    elbow: end of link 1, (a1 cos theta1, a1 sin theta1) [m].
    tip: the tool pose (Px [m], Py [m], phi [rad]) of rrp.forward_kinematics of ``joints``;
        the tool is d3 along phi = theta1 + theta2 - pi/2 from the elbow.
    """

    joints: Tuple[float, float, float]
    elbow: Point
    tip: Tuple[float, float, float]

    @property
    def points(self) -> Tuple[Point, Point, Point]:
        """Return the polyline of the arm: base, elbow, tool tip [m]."""
        return ((0.0, 0.0), self.elbow, (self.tip[0], self.tip[1]))


@dataclass(frozen=True)
class ReachBand:
    """
    Where a pose of orientation phi is reachable: the strip |P . n| <= a1.

    normal n = (sin phi, -cos phi), direction u = (cos phi, sin phi) (the tool axis),
    half_width = a1 [m]. polygon: the strip cut to a length that covers the view, as four
    corners (the drawing clips it to the axes).
    """

    normal: Point
    direction: Point
    half_width: float
    polygon: Tuple[Point, Point, Point, Point]

    def contains(self, point: Sequence[float], tolerance: float = 1e-12) -> bool:
        """Whether ``point`` (x, y) [m] lies in the strip."""
        return abs(point[0] * self.normal[0] + point[1] * self.normal[1]) <= (
            self.half_width * (1.0 + tolerance))


@dataclass(frozen=True)
class IKPlotData:
    """
    Everything ``draw_ik`` draws.

    a1: link 1 length [m] (the circle the elbow moves on, centred on the base at (0, 0)).
    target: the requested pose (x [m], y [m], phi [rad]).
    branches: the arm in each branch, in the order given.
    band: the reachable strip for phi. tool_axis: two far points of the line through the
        target along phi (the line whose distance |h| to the base decides reachability).
    view: (xmin, xmax, ymin, ymax) [m], covering the base, the circle, the arms and the target.
    title: a caption (e.g. the service's status and message).
    """

    a1: float
    target: Tuple[float, float, float]
    branches: Tuple[BranchGeometry, ...]
    band: ReachBand
    tool_axis: Tuple[Point, Point]
    view: Tuple[float, float, float, float]
    title: str = ''

    def as_dict(self) -> dict:
        """Return a JSON-ready summary of the geometry (what the drawing shows)."""
        return {
            'a1': self.a1,
            'target': {'x': self.target[0], 'y': self.target[1], 'theta': self.target[2]},
            'branches': [{'joints': list(b.joints),
                          'points': [list(p) for p in b.points],
                          'tip_theta': b.tip[2]} for b in self.branches],
            'band': {'normal': list(self.band.normal), 'half_width': self.band.half_width},
            'view': list(self.view),
            'title': self.title,
        }


def ik_plot_data(arm: rrp.RRPArm, pose: Sequence[float],
                 solutions: Sequence[Sequence[float]], title: str = '') -> IKPlotData:
    """
    Return the geometry of the IK branches ``solutions`` [(theta1, theta2, d3), ...] for ``pose``.

    pose: the target (x [m], y [m], phi [rad]). Each branch is drawn from the forward
    kinematics of its own joint values (rrp.forward_kinematics), not from the target, so a
    wrong branch shows up as an arm that misses the target.
    """
    x, y, phi = (float(v) for v in pose)
    a1 = arm.a1
    branches = []
    for joints in solutions:
        theta1, theta2, d3 = (float(v) for v in joints)
        elbow = (a1 * math.cos(theta1), a1 * math.sin(theta1))
        tip = rrp.forward_kinematics(arm, theta1, theta2, d3)
        branches.append(BranchGeometry((theta1, theta2, d3), elbow, tip))

    xs = [0.0, -a1, a1, x]
    ys = [0.0, -a1, a1, y]
    for branch in branches:
        for px, py in branch.points:
            xs.append(px)
            ys.append(py)
    finite_x = [v for v in xs if math.isfinite(v)]
    finite_y = [v for v in ys if math.isfinite(v)]
    xmin, xmax, ymin, ymax = min(finite_x), max(finite_x), min(finite_y), max(finite_y)
    margin = 0.15 * max(xmax - xmin, ymax - ymin)
    view = (xmin - margin, xmax + margin, ymin - margin, ymax + margin)

    # The strip and the tool axis, long enough to cross the whole view and any widening of it
    # that keeps the aspect ratio equal (at most MAX_SIZE_PX / MIN_SIZE_PX): the drawing clips
    # them to the axes.
    reach = 2.0 * (MAX_SIZE_PX / MIN_SIZE_PX) * max(abs(v) for v in view)
    if math.isfinite(phi):
        u = (math.cos(phi), math.sin(phi))
    else:
        u = (1.0, 0.0)
    n = (u[1], -u[0])                      # (sin phi, -cos phi)
    polygon = tuple((s * a1 * n[0] + t * reach * u[0], s * a1 * n[1] + t * reach * u[1])
                    for s, t in ((1, -1), (1, 1), (-1, 1), (-1, -1)))
    band = ReachBand(n, u, a1, polygon)
    tool_axis = ((x - reach * u[0], y - reach * u[1]), (x + reach * u[0], y + reach * u[1]))
    return IKPlotData(a1, (x, y, phi), tuple(branches), band, tool_axis, view, title)


def _figure(width_px: int, height_px: int):
    """Return a matplotlib Figure of exactly width_px x height_px pixels on an Agg canvas."""
    for name, value in (('width', width_px), ('height', height_px)):
        if not (isinstance(value, int) and MIN_SIZE_PX <= value <= MAX_SIZE_PX):
            raise ValueError(f'{name} must be an integer number of pixels in '
                             f'[{MIN_SIZE_PX}, {MAX_SIZE_PX}], got {value!r}')
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    figure = Figure(figsize=(width_px / DPI, height_px / DPI), dpi=DPI, layout='constrained')
    FigureCanvasAgg(figure)
    return figure


def _write_png(figure, path) -> None:
    # print_png, not savefig: savefig would honour a user's matplotlibrc (savefig.bbox: tight,
    # savefig.dpi), which changes the pixel size; print_png uses the figure's own size and dpi.
    figure.canvas.print_png(str(path))


BRANCH_COLOURS = ('tab:blue', 'tab:orange')


def draw_ik(data: IKPlotData, path, width_px: int = 1000, height_px: int = 1000) -> None:
    """Draw the arm in each branch, the target, the reachable band and the link-1 circle."""
    from matplotlib.patches import Circle, Polygon
    figure = _figure(width_px, height_px)
    ax = figure.add_subplot()
    # The band and the tool axis reach far beyond the view: added without updating the data
    # limits (add_artist, axline) and clipped to the axes, so the view is set by the rest.
    ax.add_artist(Polygon(data.band.polygon, closed=True, facecolor='tab:green', alpha=0.12,
                          edgecolor='tab:green', linewidth=0.8,
                          label=f'reachable band for phi: |P·n| ≤ a1 = {data.a1:g} m'))
    ax.add_patch(Circle((0.0, 0.0), data.a1, fill=False, linestyle='--', color='0.45',
                        label=f'link 1 circle, radius a1 = {data.a1:g} m'))
    # axline adds its two points to the data limits: give it two points near the target.
    x, y, phi = data.target
    (x0, y0), (x1, y1) = data.tool_axis
    length = math.hypot(x1 - x0, y1 - y0)
    if length > 0.0 and math.isfinite(x) and math.isfinite(y):
        step = 1e-3 * data.a1 / length
        ax.axline((x, y), (x + step * (x1 - x0), y + step * (y1 - y0)), linestyle=':',
                  color='0.3', linewidth=1.0, label='tool axis through the target')
    for i, branch in enumerate(data.branches):
        colour = BRANCH_COLOURS[i % len(BRANCH_COLOURS)]
        (bx, by), (ex, ey), (tx, ty) = branch.points
        theta1, theta2, d3 = branch.joints
        ax.plot([bx, ex], [by, ey], color=colour, linewidth=5, solid_capstyle='round',
                label=f'branch {i + 1}: θ1 = {theta1:+.4f} rad, θ2 = {theta2:+.4f} rad, '
                      f'd3 = {d3:.4f} m')
        # The prismatic joint: d3 along phi from the end of link 1 (branches share that line,
        # so the later one is drawn thinner on top of the earlier one).
        ax.plot([ex, tx], [ey, ty], color=colour, linewidth=max(6.0 - 3.0 * i, 1.5),
                alpha=0.7, solid_capstyle='butt')
        ax.plot([ex], [ey], marker='o', markersize=10, markerfacecolor='white',
                markeredgecolor=colour, markeredgewidth=2, linestyle='none')   # joint 2
    ax.plot([0.0], [0.0], marker='o', markersize=12, markerfacecolor='white',
            markeredgecolor='black', markeredgewidth=2, linestyle='none',
            label='base (joint 1)')
    if all(math.isfinite(v) for v in data.target):
        arrow = 0.35 * data.a1
        ax.annotate('', xy=(x + arrow * math.cos(phi), y + arrow * math.sin(phi)), xytext=(x, y),
                    arrowprops={'arrowstyle': '->', 'color': 'tab:red', 'linewidth': 2})
        ax.plot([x], [y], marker='x', markersize=14, markeredgewidth=3, color='tab:red',
                linestyle='none',
                label=f'target x = {x:.4g} m, y = {y:.4g} m, phi = {phi:.4g} rad')
    xmin, xmax, ymin, ymax = data.view
    ax.update_datalim([(xmin, ymin), (xmax, ymax)])
    ax.margins(0.0)
    ax.autoscale_view()
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, linewidth=0.5, alpha=0.5)
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    title = data.title or 'RRP arm: inverse-kinematics branches'
    ax.set_title(textwrap.fill(title, max(40, width_px // 9)))
    figure.legend(loc='outside lower center', ncols=2, fontsize='small')
    _write_png(figure, path)


# --------------------------------------------------------------------------------------------
# RRP inverse kinematics along a path
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class IKPathPlotData:
    """
    The IK answers of N poses along a path, as ``draw_ik_path`` draws them.

    index: (N,) the poses' numbers. branches: (N, 2, 3) [theta1 rad, theta2 rad, d3 m] of
    each pose's first and second solution, NaN where the pose has no such solution (a gap in
    its line). joint_names: the names of theta1, theta2, d3. title: a caption.
    """

    index: np.ndarray
    branches: np.ndarray
    joint_names: Tuple[str, str, str] = rrp.DEFAULT_JOINT_NAMES
    title: str = ''


def ik_path_plot_data(solution_count: Sequence[int], positions: Sequence[float],
                      joint_names: Sequence[str] = rrp.DEFAULT_JOINT_NAMES,
                      title: str = '') -> IKPathPlotData:
    """
    Return the plot data of a SolveIKBatch answer: its solution_count and positions fields.

    positions: theta1 [rad], theta2 [rad], d3 [m] of each solution, the poses in order.
    """
    counts = np.asarray(solution_count, dtype=np.intp).reshape(-1)
    values = np.asarray(positions, dtype=float).reshape(-1, 3)
    if counts.sum() != len(values) or (counts > 2).any() or (counts < 0).any():
        raise ValueError(f'{len(values)} solutions do not match the counts (total '
                         f'{int(counts.sum())}, each 0, 1 or 2)')
    branches = np.full((counts.size, 2, 3), np.nan)
    branches[np.arange(2) < counts[:, np.newaxis]] = values
    return IKPathPlotData(np.arange(counts.size), branches, tuple(joint_names), title)


def draw_ik_path(data: IKPathPlotData, path, width_px: int = 1200, height_px: int = 900) -> None:
    """Three stacked axes against the pose number: theta1, theta2, d3; a line per branch."""
    figure = _figure(width_px, height_px)
    axes = figure.subplots(3, 1, sharex=True)
    title = data.title or 'RRP arm: IK along a path'
    figure.suptitle(textwrap.fill(title, max(40, width_px // 9)), fontsize='medium')
    for joint, (ax, name, unit) in enumerate(zip(axes, data.joint_names, ('rad', 'rad', 'm'))):
        for slot, label in enumerate(('first solution', 'second solution')):
            ax.plot(data.index, data.branches[:, slot, joint], color=BRANCH_COLOURS[slot],
                    linewidth=2.0 - slot, label=label, marker='.' if data.index.size < 200
                    else None)
        ax.set_ylabel(f'{name} [{unit}]')
        ax.grid(True, linewidth=0.5, alpha=0.5)
    axes[0].legend(loc='upper right', fontsize='small')
    axes[-1].set_xlabel('pose (row of the path; gaps: no such solution)')
    _write_png(figure, path)


# --------------------------------------------------------------------------------------------
# PPR dynamics: a short simulated motion
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class DynamicsPlotData:
    """
    A simulated PPR motion, sampled at every step (N samples).

    time (N,) [s]; position, velocity, effort (N, 3) in joint order (d1, d2, theta3): m, rad;
    m/s, rad/s; N, N·m. effort[k] is the effort held over the step from time[k] to
    time[k + 1]. kinetic, potential, lagrangian (N,) [J].
    """

    params: ppr.PPRParams
    time_step: float
    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    lagrangian: np.ndarray
    joint_names: Tuple[str, str, str] = ppr.JOINT_NAMES
    description: str = ''


def dynamics_plot_data(params: ppr.PPRParams, duration: float = 2.5, time_step: float = 1e-3,
                       q0: Sequence[float] = (0.0, 0.0, 0.0),
                       qd0: Sequence[float] = (0.0, 0.0, 0.0),
                       joint_names: Sequence[str] = ppr.JOINT_NAMES) -> DynamicsPlotData:
    """Simulate ``duration`` s of the demo motion (:mod:`kinodyn.tools.demo_motion`) with RK4."""
    if not (math.isfinite(duration) and 0.0 < duration <= 60.0):
        raise ValueError(f'duration must be in (0, 60] s, got {duration}')
    simulator = simulation.PPRSimulator(params, tuple(q0), tuple(qd0), time_step)
    trajectory = simulation.simulate(simulator, duration,
                                     demo_motion.tracking_effort(params, q0))
    q = np.array(trajectory.position)
    qd = np.array(trajectory.velocity)
    description = (f'gravity compensation + PD tracking of q0 + A sin(2π f t), '
                   f'A = {demo_motion.REFERENCE_AMPLITUDE}, '
                   f'f = {demo_motion.REFERENCE_FREQUENCY} Hz; '
                   f'RK4, step {time_step:g} s')
    return DynamicsPlotData(
        params, simulator.time_step, np.array(trajectory.time), q, qd,
        np.array(trajectory.effort), ppr.kinetic_energy_batch(params, q, qd),
        ppr.potential_energy_batch(params, q), ppr.lagrangian_batch(params, q, qd),
        tuple(joint_names), description)


def draw_dynamics(data: DynamicsPlotData, path, width_px: int = 1200,
                  height_px: int = 900) -> None:
    """Three stacked axes against time: q (d1, d2 [m]; theta3 [rad]), tau, and K, P, L."""
    figure = _figure(width_px, height_px)
    axes = figure.subplots(3, 1, sharex=True)
    t = data.time
    n1, n2, n3 = data.joint_names
    p = data.params
    figure.suptitle(f'PPR arm, simulated: mA = {p.mass_a:g} kg, mB = {p.mass_b:g} kg, '
                    f'mC = {p.mass_c:g} kg, a3 = {p.a3:g} m, g = {p.gravity:g} m/s²\n'
                    f'{data.description}', fontsize='medium')

    def two_scales(ax, left, right, left_unit, right_unit, title):
        lines = [ax.plot(t, values, color=colour, label=label)[0]
                 for values, colour, label in left]
        ax.set_ylabel(left_unit)
        twin = ax.twinx()
        values, colour, label = right
        lines.append(twin.plot(t, values, color=colour, label=label)[0])
        twin.set_ylabel(right_unit, color=colour)
        twin.tick_params(axis='y', colors=colour)
        ax.legend(lines, [line.get_label() for line in lines], loc='upper right',
                  fontsize='small')
        ax.set_title(title, fontsize='medium')
        ax.grid(True, linewidth=0.5, alpha=0.5)

    q, tau = data.position, data.effort
    two_scales(axes[0], [(q[:, 0], 'tab:blue', f'{n1} [m]'), (q[:, 1], 'tab:orange', f'{n2} [m]')],
               (q[:, 2], 'tab:green', f'{n3} [rad]'), 'position [m]', f'{n3} [rad]',
               'joint positions q')
    two_scales(axes[1], [(tau[:, 0], 'tab:blue', f'F1 ({n1}) [N]'),
                         (tau[:, 1], 'tab:orange', f'F2 ({n2}) [N]')],
               (tau[:, 2], 'tab:green', f'τ3 ({n3}) [N·m]'), 'force [N]', 'τ3 [N·m]',
               'applied efforts τ')
    ax = axes[2]
    ax.plot(t, data.kinetic, color='tab:red', label='K (kinetic)')
    ax.plot(t, data.potential, color='tab:purple', label='P (potential)')
    ax.plot(t, data.lagrangian, color='black', label='L = K − P')
    ax.set_ylabel('energy [J]')
    ax.set_xlabel('time [s]')
    ax.set_title('energies', fontsize='medium')
    ax.legend(loc='upper right', fontsize='small')
    ax.grid(True, linewidth=0.5, alpha=0.5)
    _write_png(figure, path)


# --------------------------------------------------------------------------------------------
# Any arm from its URDF: holding it against gravity, and letting it fall
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class GravityPlotData:
    """
    An arm simulated from q0 at rest twice: with its gravity effort commanded, and with zero.

    time (N,) [s], one sample per command period; held, fallen (N, n): the joint positions
    [m or rad] in joint order with the command G(q) of the last sample, and with zero command.
    """

    robot: str
    joint_names: Tuple[str, ...]
    q0: Tuple[float, ...]
    time: np.ndarray
    held: np.ndarray
    fallen: np.ndarray
    description: str = ''


def gravity_plot_data(description: str, q0: Sequence[float], duration: float = 2.0,
                      time_step: float = 1e-3, command_rate: float = 500.0) -> GravityPlotData:
    """
    Simulate the closed loop of urdf_dynamics' gravity_efforts onto urdf_sim, and its absence.

    As the nodes run it: RK4 at ``time_step`` with the URDF's limits and damping; every
    1 / command_rate s the command becomes G(q) of the state just reached (or stays zero).
    The simulator starts holding G(q0), as with initial_effort.
    """
    from kinodyn.core import rigid_body, urdf
    if not (math.isfinite(duration) and 0.0 < duration <= 60.0):
        raise ValueError(f'duration must be in (0, 60] s, got {duration}')
    arm = rigid_body.RigidBodyArm(description)
    joints = urdf.arm_joints(description)
    limits = simulation.rigid_body_limits(arm, joints)
    dynamics = simulation.rigid_body_dynamics(arm, simulation.rigid_body_damping(arm, joints))
    q0 = simulation.check_initial('q0', q0, arm.n)
    rate = simulation.check_publish_rate(command_rate, simulation.check_time_step(time_step))
    runs = []
    for compensated in (True, False):
        sim = simulation.Simulator(dynamics, q0, (0.0,) * arm.n, time_step, limits.position,
                                   velocity_limits=limits.velocity)
        command = tuple(arm.gravity_effort(q0))
        times, positions = [0.0], [sim.q]
        for k in range(1, int(round(duration * rate)) + 1):
            sim.advance_to(k / rate, command)
            command = tuple(arm.gravity_effort(sim.q)) if compensated else (0.0,) * arm.n
            times.append(sim.time)
            positions.append(sim.q)
        runs.append(np.array(positions))
    return GravityPlotData(arm.robot_name, arm.joint_names, q0, np.array(times), runs[0],
                           runs[1], f'RK4, step {time_step:g} s; a command every '
                           f'{1.0 / rate:g} s')


def draw_gravity(data: GravityPlotData, path, width_px: int = 1200,
                 height_px: int = 900) -> None:
    """Two stacked axes against time: the joint positions held by G(q), and falling."""
    figure = _figure(width_px, height_px)
    axes = figure.subplots(2, 1, sharex=True)
    figure.suptitle(f'{data.robot}: gravity compensation closes the loop ({data.description})',
                    fontsize='medium')
    for ax, values, title in ((axes[0], data.held, 'with compensation: command G(q)'),
                              (axes[1], data.fallen, 'without: command zero')):
        for j, name in enumerate(data.joint_names):
            ax.plot(data.time, values[:, j], label=name)
        ax.set_ylabel('joint position [rad or m]')
        ax.set_title(title, fontsize='medium')
        ax.grid(True, linewidth=0.5, alpha=0.5)
    axes[0].legend(loc='upper right', fontsize='small')
    axes[-1].set_xlabel('time [s]')
    _write_png(figure, path)


def parse_size(text: str) -> Tuple[int, int]:
    """Parse 'WxH' -> (W, H) pixels; ValueError unless both are integers in the allowed range."""
    parts = text.lower().split('x')
    if len(parts) != 2 or not all(part.strip().isdigit() for part in parts):
        raise ValueError(f'size must be WIDTHxHEIGHT in pixels, e.g. 1200x900, got {text!r}')
    width, height = int(parts[0]), int(parts[1])
    for name, value in (('width', width), ('height', height)):
        if not MIN_SIZE_PX <= value <= MAX_SIZE_PX:
            raise ValueError(f'{name} must be in [{MIN_SIZE_PX}, {MAX_SIZE_PX}] pixels, '
                             f'got {value}')
    return width, height
