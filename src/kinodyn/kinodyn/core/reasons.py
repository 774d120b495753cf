# SPDX-License-Identifier: Apache-2.0
"""
Bounded reasons: refusals name at most a few items, and say how many more there are.

A JointState can carry 10⁵ names; a warning that lists them all is a megabyte in the log and on
/rosout. Pure Python: no ROS imports.
"""
from typing import Iterable, Optional, Sequence

MAX_LISTED = 5
MAX_ITEM_CHARS = 60      # an item longer than this is cut (a name can be megabytes)


def listed(items: Iterable, limit: int = MAX_LISTED) -> str:
    """
    Return the first ``limit`` items as ``[a, b, c]``, and how many more there are.

    Each item is shown as its repr, cut to MAX_ITEM_CHARS characters.

    Examples
    --------
    >>> listed(['a', 'b'])
    "['a', 'b']"
    >>> listed(range(100), limit=3)
    '[0, 1, 2, ... and 97 more]'
    >>> listed(['x' * 100])
    "['xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx... (102 characters)]"

    """
    items = list(items)
    shown = ', '.join(shown_item(item) for item in items[:limit])
    if len(items) > limit:
        shown += f', ... and {len(items) - limit} more'
    return f'[{shown}]'


def shown_item(item) -> str:
    """Return ``repr(item)``, cut to MAX_ITEM_CHARS characters with its length said."""
    text = repr(item)
    if len(text) <= MAX_ITEM_CHARS:
        return text
    return f'{text[:MAX_ITEM_CHARS - 3]}... ({len(text)} characters)'


def not_a_permutation(given: Sequence, names: Sequence, subject: str,
                      whole: str) -> Optional[str]:
    """
    Return why ``given`` does not name each of ``names`` exactly once, or None when it does.

    ``subject`` names ``given`` and ``whole`` names ``names`` in the reason.

    Examples
    --------
    >>> not_a_permutation(['b', 'a'], ['a', 'b'], 'joint_names', 'the joints') is None
    True
    >>> not_a_permutation(['a', 'c'], ['a', 'b'], 'joint_names', 'the joints')
    "joint_names names ['c'], not one of the joints ['a', 'b']"

    """
    given = list(given)
    repeated = sorted({name for name in given if given.count(name) > 1}, key=str)
    if repeated:
        return (f'{subject} lists {listed(repeated)} more than once: it must name each of '
                f'{whole} once')
    unknown = [name for name in given if name not in names]
    if unknown:
        return f'{subject} names {listed(unknown)}, not one of {whole} {listed(names)}'
    missing = [name for name in names if name not in given]
    if missing:
        return f'{subject} lacks {listed(missing)}: it must name each of {whole} once'
    return None
