# SPDX-License-Identifier: Apache-2.0
"""
The nodes' executables: the stop signals first, then the (slow) imports of the node.

``rrp_ik_node``, ``ppr_dynamics_node``, ``urdf_dynamics_node``, ``urdf_ik_node``,
``ppr_sim_node`` and ``urdf_sim_node`` start here
rather than in the node modules, because importing a node module (rclpy, the message types,
numpy) takes a few hundred milliseconds: installing the handlers of :mod:`kinodyn.ros.stop_signals`
before that makes a SIGINT or SIGTERM during those imports a clean exit 0 too (the node stops
right after them), instead of the kernel's default action (exit -15). What remains is the
interpreter's own start-up and the console script's entry-point lookup: some 50 ms after exec
in which no program has its handlers yet. This module imports nothing slow.
"""
import importlib

from kinodyn.ros import stop_signals


def run(module: str) -> int:
    """Install the stop signals, import ``kinodyn.nodes.<module>``, return its ``main()``."""
    stop_signals.install()
    try:
        main = importlib.import_module(f'kinodyn.nodes.{module}').main
        if stop_signals.received() is not None:     # a signal during the imports
            return 0
        return main()
    finally:
        stop_signals.stopping()


def rrp_ik_node() -> int:
    """Run the ``rrp_ik`` node (see :mod:`kinodyn.nodes.rrp_ik_node`)."""
    return run('rrp_ik_node')


def ppr_dynamics_node() -> int:
    """Run the ``ppr_dynamics`` node (see :mod:`kinodyn.nodes.ppr_dynamics_node`)."""
    return run('ppr_dynamics_node')


def ppr_sim_node() -> int:
    """Run the ``ppr_sim`` node (see :mod:`kinodyn.nodes.ppr_sim_node`)."""
    return run('ppr_sim_node')


def urdf_dynamics_node() -> int:
    """Run the ``urdf_dynamics`` node (see :mod:`kinodyn.nodes.urdf_dynamics_node`)."""
    return run('urdf_dynamics_node')


def urdf_ik_node() -> int:
    """Run the ``urdf_ik`` node (see :mod:`kinodyn.nodes.urdf_ik_node`)."""
    return run('urdf_ik_node')


def urdf_sim_node() -> int:
    """Run the ``urdf_sim`` node (see :mod:`kinodyn.nodes.urdf_sim_node`)."""
    return run('urdf_sim_node')
