# SPDX-License-Identifier: Apache-2.0
"""
Throttled warnings that cost a clock read when they are not due.

rclpy's ``logger.warning(..., throttle_duration_sec=T)`` decides whether to log only after it
has built the call's caller information (``inspect``): 0.7 ms per call on the benchmark
machine, whether it logs or not. A node that warns per message spent more time deciding not to
warn about lost or rejected states than handling them, and fell further behind the more it
lost (BENCHMARKS.md, section 4). A :class:`Throttle` per call site decides first.
"""
import math
import time

WARNING_PERIOD = 1.0     # [s] between two warnings of one kind, unless a node says otherwise


class Throttle:
    """Says whether a message may be logged now: at most once per ``period`` [s]."""

    __slots__ = ('period', '_next', 'suppressed')

    def __init__(self, period: float = WARNING_PERIOD):
        """Make a throttle that lets the first message through."""
        self.period = period
        self._next = -math.inf          # [s, time.monotonic] when the next may be logged
        self.suppressed = 0             # messages held back since the last one logged

    def due(self) -> bool:
        """Return True (and start a new period) when a message may be logged now."""
        now = time.monotonic()
        if now < self._next:
            self.suppressed += 1
            return False
        self._next = now + self.period
        self.suppressed = 0
        return True
