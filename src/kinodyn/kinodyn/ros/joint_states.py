# SPDX-License-Identifier: Apache-2.0
"""Looking joints up by name in a sensor_msgs/JointState, shared by the kinodyn nodes."""
import math
from typing import Optional, Sequence, Tuple

from kinodyn.core.reasons import listed

_ARRAYS = ('position', 'velocity', 'effort')


class JointStateError(ValueError):
    """The JointState cannot be used; the message says why, ``kind`` names the class of fault."""

    def __init__(self, message: str, kind: str):
        """Keep ``message`` (the reason) and ``kind`` (one of KINDS)."""
        super().__init__(message)
        self.kind = kind


# The classes of fault, for counting rejections (message text varies, these do not).
LENGTH_MISMATCH, MISSING_JOINT, DUPLICATE_JOINT, EMPTY_FIELD, NON_FINITE_VALUE = (
    'length mismatch', 'missing joint', 'duplicate joint', 'empty field', 'non-finite value')
KINDS = (LENGTH_MISMATCH, MISSING_JOINT, DUPLICATE_JOINT, EMPTY_FIELD, NON_FINITE_VALUE)


def select_joints(msg, names: Sequence[str], required: Sequence[str],
                  optional: Sequence[str] = ()) -> Tuple[Optional[Tuple[float, ...]], ...]:
    """
    Return the values of ``names`` (in that order) in each field of ``required`` then ``optional``.

    Fields are 'position', 'velocity' or 'effort'. An empty optional field gives None
    (JointState allows empty arrays). Raises JointStateError when any non-empty array's length
    differs from ``msg.name``, a required field is empty, a joint is missing or listed twice,
    or a selected value is not finite. Other joints in the message are ignored.
    """
    all_names = msg.name
    n = len(all_names)
    for field in _ARRAYS:
        length = len(getattr(msg, field))
        if length and length != n:
            raise JointStateError(f'{field} has {length} value(s) but name has {n}',
                                  LENGTH_MISMATCH)
    indices = []
    for name in names:
        count = all_names.count(name)
        if count != 1:
            raise JointStateError(
                f'joint {name!r} is ' + ('missing' if count == 0 else f'listed {count} times')
                + f' in {listed(all_names)}', MISSING_JOINT if count == 0 else DUPLICATE_JOINT)
        indices.append(all_names.index(name))
    selected = []
    for field in (*required, *optional):
        values = getattr(msg, field)
        if len(values) == 0:
            if field in required:
                raise JointStateError(f'{field} is empty', EMPTY_FIELD)
            selected.append(None)
            continue
        picked = tuple([float(values[i]) for i in indices])
        for name, value in zip(names, picked):
            if not math.isfinite(value):
                raise JointStateError(f'{field} of joint {name!r} is not finite ({value})',
                                      NON_FINITE_VALUE)
        selected.append(picked)
    return tuple(selected)
