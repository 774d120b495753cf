# SPDX-License-Identifier: Apache-2.0
"""The one ``main`` of every kinodyn node: init, spin until Ctrl-C, shut down."""
import sys
from typing import Callable, List, Optional

from kinodyn.parameters import InvalidParameters
from kinodyn.rclpy_compat import is_interrupted_conversion
import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node


def run_node(make_node: Callable[[], Node], args: Optional[List[str]] = None,
             make_executor: Optional[Callable[[], Executor]] = None) -> int:
    """
    Spin the node ``make_node()`` builds; return the process exit code.

    The nodes run on rclpy.spin (the default single-threaded executor); ``make_executor``
    lets the benchmarks try others. Exit code 0 after Ctrl-C (SIGINT) or an external shutdown,
    2 when the node refuses its parameters (the reason is printed).
    """
    rclpy.init(args=args)
    node = executor = None
    try:
        node = make_node()
        if make_executor is None:
            rclpy.spin(node)
        else:
            executor = make_executor()
            executor.add_node(node)
            executor.spin()
    except InvalidParameters as exc:
        print(f'invalid parameters: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError as exc:
        # Ctrl-C inside rclpy's message conversion, or a take after shutdown: a clean stop.
        if not is_interrupted_conversion(exc):
            raise
    finally:
        try:
            if executor is not None:
                executor.shutdown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        except KeyboardInterrupt:   # a second Ctrl-C while shutting down: we are exiting anyway
            pass
    return 0
