# SPDX-License-Identifier: Apache-2.0
"""
A small diagnostic updater: one DiagnosticStatus per node per period on ``/diagnostics``.

What diagnostic_updater does for C++ and Python nodes on a full ROS install (no wheel of it
exists): every ``diagnostics_period`` seconds the node's ``report()`` gives the level, a
message and the values (counts since start, rates over the last period), published as a
``diagnostic_msgs/DiagnosticArray`` on the absolute topic ``/diagnostics`` with the status
name ``<fully qualified node name>: <title>`` (``/arm1/ppr_dynamics: joint states``).
``diagnostics_period`` 0 switches it off.
"""
import math
from typing import Callable, Dict, Mapping, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from kinodyn.ros.parameters import ParameterSpec
from kinodyn.ros.qos import create_publisher
from rclpy.node import Node

TOPIC = '/diagnostics'
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

PERIOD_PARAMETER = ParameterSpec(
    'diagnostics_period', 1.0,
    "Period of the node's status on /diagnostics (diagnostic_msgs/DiagnosticArray) [s]; 0 "
    'switches it off.', '>= 0, finite', value_range=(0.0, 3600.0), read_only=True)

# report(period [s]) -> (level, message, values)
Report = Callable[[float], Tuple[int, str, Mapping[str, object]]]


def format_value(value) -> str:
    """Return a value as DiagnosticStatus shows it (floats to 4 significant digits)."""
    if isinstance(value, float):
        return f'{value:.4g}' if math.isfinite(value) else str(value)
    return str(value)


class DiagnosticsUpdater:
    """Publishes ``report()`` of ``node`` every period; the period is read once at start-up."""

    def __init__(self, node: Node, title: str, report: Report, period: float):
        """Start the timer (none for ``period`` 0) and the publisher."""
        self._node = node
        self._name = f'{node.get_fully_qualified_name()}: {title}'
        self._report = report
        self._period = float(period)
        self.published = 0
        if self._period > 0.0:
            self._publisher = create_publisher(node, DiagnosticArray, TOPIC)
            self._timer = node.create_timer(self._period, self.update)

    def status(self) -> DiagnosticStatus:
        """Return the node's status now (what the next update publishes)."""
        level, message, values = self._report(self._period)
        return DiagnosticStatus(
            level=level, name=self._name, message=message, hardware_id='',
            values=[KeyValue(key=key, value=format_value(value)) for key, value in values.items()])

    def update(self) -> None:
        """Publish the status, stamped with the node's clock."""
        array = DiagnosticArray(status=[self.status()])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._publisher.publish(array)
        self.published += 1


class PeriodCounts:
    """Counts since start and their increase over the last period, for a report."""

    def __init__(self):
        """Start with nothing seen."""
        self._last: Dict[str, int] = {}

    def since_last(self, counts: Mapping[str, int]) -> Dict[str, int]:
        """Return how much each count grew since the previous call (all of it the first time)."""
        grown = {key: value - self._last.get(key, 0) for key, value in counts.items()}
        self._last = dict(counts)
        return grown
