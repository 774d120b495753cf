"""Looking joints up by name in a sensor_msgs/JointState, shared by the kinodyn nodes."""
import math
from typing import Optional, Sequence, Tuple


class JointStateError(ValueError):
    """The JointState cannot be used; the message says why."""


def select_joints(msg, names: Sequence[str], field: str) -> Optional[Tuple[float, ...]]:
    """The values of ``field`` ('position', 'velocity' or 'effort') for ``names``, in that order.

    Returns None when the field is empty (JointState allows that); raises JointStateError when
    the field's length differs from ``msg.name``, a joint is missing or listed twice, or a
    selected value is not finite. Other joints in the message are ignored.
    """
    values = getattr(msg, field)
    if len(values) == 0:
        return None
    all_names = list(msg.name)
    if len(values) != len(all_names):
        raise JointStateError(
            f'{field} has {len(values)} value(s) but name has {len(all_names)}')
    selected = []
    for name in names:
        count = all_names.count(name)
        if count != 1:
            raise JointStateError(f'joint {name!r} is ' + (
                'missing' if count == 0 else f'listed {count} times') + f' in {all_names}')
        value = float(values[all_names.index(name)])
        if not math.isfinite(value):
            raise JointStateError(f'{field} of joint {name!r} is not finite ({value})')
        selected.append(value)
    return tuple(selected)
