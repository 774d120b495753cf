# SPDX-License-Identifier: Apache-2.0
"""
Counting the messages a subscription lost, from the publishers' sequence numbers.

A reliable keep-last subscription drops the oldest queued message when a new one arrives and
the node has not taken it yet; neither DDS nor rclpy reports that (Fast DDS raises no
message-lost event for it, measured). Every message carries its writer's
``publication_sequence_number`` (rclpy's MessageInfo), which increases by one per message
published, so a jump from s to s + k means k − 1 messages lost. MessageInfo does not say which
publisher sent a message and each publisher counts on its own, so the counter follows a few
streams at once: a number continues the stream whose last number is the largest below it (within
``MAX_JUMP``); any other starts a new stream. With one publisher (the usual joint_states) the
count is exact; with several it is exact while their numbers do not overtake one another.
Pure Python: no ROS imports.
"""
from typing import List, Optional

MAX_STREAMS = 8           # publishers followed at once (the least recently seen is forgotten)
MAX_JUMP = 1_000_000      # a larger jump is another publisher (or a restarted one), not a loss


class LossCounter:
    """Counts the messages missing between consecutive sequence numbers of each publisher."""

    def __init__(self):
        """Start with no stream and nothing lost."""
        self.lost = 0
        self._last: List[int] = []            # each stream's last number, most recent last

    def update(self, sequence_number: Optional[int]) -> int:
        """
        Add a received message's publication sequence number; return the newly lost count.

        None (a middleware that does not number messages) counts nothing.

        Examples
        --------
        >>> counter = LossCounter()
        >>> [counter.update(s) for s in (1, 2, 5, 6)], counter.lost
        ([0, 0, 2, 0], 2)

        """
        if sequence_number is None:
            return 0
        below = [last for last in self._last if last < sequence_number <= last + MAX_JUMP]
        newly_lost = 0
        if below:
            last = max(below)
            newly_lost = sequence_number - last - 1
            self._last.remove(last)
        elif len(self._last) >= MAX_STREAMS:
            self._last.pop(0)
        self._last.append(sequence_number)
        self.lost += newly_lost
        return newly_lost
