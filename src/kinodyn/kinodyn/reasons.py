# SPDX-License-Identifier: Apache-2.0
"""
Bounded reasons: refusals name at most a few items, and say how many more there are.

A JointState can carry 10⁵ names; a warning that lists them all is a megabyte in the log and on
/rosout. Pure Python: no ROS imports.
"""
from typing import Iterable

MAX_LISTED = 5


def listed(items: Iterable, limit: int = MAX_LISTED) -> str:
    """
    Return the first ``limit`` items as ``[a, b, c]``, and how many more there are.

    Examples
    --------
    >>> listed(['a', 'b'])
    "['a', 'b']"
    >>> listed(range(100), limit=3)
    '[0, 1, 2, ... and 97 more]'

    """
    items = list(items)
    shown = ', '.join(repr(item) for item in items[:limit])
    if len(items) > limit:
        shown += f', ... and {len(items) - limit} more'
    return f'[{shown}]'
