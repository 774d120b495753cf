"""The one ``main`` of every kinodyn node: init, spin until Ctrl-C, shut down."""
import sys
from typing import Callable, List, Optional

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from kinodyn.parameters import InvalidParameters


def run_node(make_node: Callable[[], Node], args: Optional[List[str]] = None) -> int:
    """Spin the node ``make_node()`` builds; return the process exit code.

    Exit code 0 after Ctrl-C (SIGINT) or an external shutdown, 2 when the node refuses its
    parameters (the reason is printed).
    """
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except InvalidParameters as exc:
        print(f'invalid parameters: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        try:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        except KeyboardInterrupt:   # a second Ctrl-C while shutting down: we are exiting anyway
            pass
    return 0
