# SPDX-License-Identifier: Apache-2.0
"""The one ``main`` of every kinodyn node: init, spin until SIGINT or SIGTERM, shut down."""
import sys
from typing import Callable, List, Optional

from kinodyn.ros import stop_signals
from kinodyn.ros.middleware import use_kinodyn_profile
from kinodyn.ros.parameters import InvalidParameters
from kinodyn.ros.rclpy_compat import is_interrupted_conversion
import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions


def run_node(make_node: Callable[[], Node], args: Optional[List[str]] = None,
             make_executor: Optional[Callable[[Node], Executor]] = None,
             fastdds_profile: bool = False) -> int:
    """
    Spin the node ``make_node()`` builds; return the process exit code.

    The nodes run on rclpy.spin (the default single-threaded executor) unless they pass
    ``make_executor``, which gets the node (rrp_ik: its batch service on a thread of its own;
    the benchmarks try others). Exit code 0 after SIGINT (Ctrl-C) or SIGTERM (what launch and
    systemd send) at any moment, start-up included, or after an external shutdown; 2 when the
    node refuses its parameters or rcl its ROS arguments (the reason is printed). The signal
    handlers are kinodyn's own (:mod:`kinodyn.ros.stop_signals`), not rclpy's: a signal during
    start-up stops the node before it spins, one while it spins interrupts the spin.
    ``fastdds_profile``: point Fast DDS at kinodyn's profile first, unless it is configured
    otherwise (:mod:`kinodyn.ros.middleware`; the IK nodes); the node logs what was done.
    """
    stop_signals.install()
    middleware = use_kinodyn_profile() if fastdds_profile else None
    try:
        return _init_and_spin(make_node, args, make_executor, middleware)
    finally:
        stop_signals.stopping()


def _init_and_spin(make_node, args, make_executor, middleware: Optional[str]) -> int:
    node = executor = None
    try:
        if stop_signals.received() is None:
            try:
                rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            except RuntimeError as exc:
                # rcl refuses the ROS arguments (e.g. a -p value YAML cannot read): not a stop
                print(f'cannot start: {exc}', file=sys.stderr)
                return 2
        if stop_signals.received() is None:
            node = make_node()
            if middleware:
                node.get_logger().info(middleware)
            executor = (rclpy.get_global_executor() if make_executor is None
                        else make_executor(node))
            with stop_signals.interruptible(executor.wake):
                if make_executor is None:
                    rclpy.spin(node, executor)
                else:
                    executor.add_node(node)
                    executor.spin()
    except InvalidParameters as exc:
        print(f'invalid parameters: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (RuntimeError, SystemError) as exc:
        # Ctrl-C inside rclpy's message conversion or C++ code, or a take after shutdown: a
        # clean stop
        if not is_interrupted_conversion(exc):
            raise
    finally:
        stop_signals.stopping()    # from here on signals are ignored: the clean-up runs whole
        if make_executor is not None and executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
