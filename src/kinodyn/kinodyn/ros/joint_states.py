# SPDX-License-Identifier: Apache-2.0
"""Looking joints up by name in a sensor_msgs/JointState, shared by the kinodyn nodes."""
import functools
import math
import struct
from typing import NamedTuple, Optional, Sequence, Tuple

from kinodyn.core.reasons import listed
from kinodyn.ros.cdr import CDR_LE
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

_ARRAYS = ('position', 'velocity', 'effort')


class JointStateError(ValueError):
    """The JointState cannot be used; the message says why, ``kind`` names the class of fault."""

    def __init__(self, message: str, kind: str):
        """Keep ``message`` (the reason) and ``kind`` (one of KINDS)."""
        super().__init__(message)
        self.kind = kind


# The classes of fault, for counting rejections (message text varies, these do not).
LENGTH_MISMATCH, MISSING_JOINT, DUPLICATE_JOINT, EMPTY_FIELD, NON_FINITE_VALUE, MALFORMED = (
    'length mismatch', 'missing joint', 'duplicate joint', 'empty field', 'non-finite value',
    'malformed message')
KINDS = (LENGTH_MISMATCH, MISSING_JOINT, DUPLICATE_JOINT, EMPTY_FIELD, NON_FINITE_VALUE,
         MALFORMED)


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
    # (a stream usually names exactly the joints, in their order: JointStateReader's tuple)
    in_order = (isinstance(all_names, tuple) and all_names == tuple(names)
                and _distinct(all_names))
    indices = []
    for name in () if in_order else names:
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
        if not in_order:
            picked = tuple([float(values[i]) for i in indices])
        elif type(values) is tuple:             # (JointStateReader's: floats already)
            picked = values
        else:
            picked = tuple(map(float, values))
        if not math.isfinite(sum(picked)):      # (a finite sum: every value finite)
            for name, value in zip(names, picked):
                if not math.isfinite(value):
                    raise JointStateError(f'{field} of joint {name!r} is not finite ({value})',
                                          NON_FINITE_VALUE)
        selected.append(picked)
    return tuple(selected)


@functools.lru_cache(maxsize=64)
def _distinct(names: Tuple[str, ...]) -> bool:
    """Whether no name is listed twice (a stream's names, asked once per message)."""
    return len(set(names)) == len(names)


class JointStateFields(NamedTuple):
    """A JointState's fields as :class:`JointStateReader` reads them; select_joints takes it."""

    sec: int                    # header.stamp
    nanosec: int
    frame_id: str               # header.frame_id
    name: Tuple[str, ...]
    position: Sequence[float]   # tuples of the message's float64 values, or ()
    velocity: Sequence[float]
    effort: Sequence[float]


_STAMP_AND_FRAME = struct.Struct('<iII')      # sec, nanosec, length of frame_id (with its NUL)
_STAMP = struct.Struct('<iI').unpack_from
_UINT32 = struct.Struct('<I').unpack_from


@functools.lru_cache(maxsize=64)
def _doubles(count: int):
    """Return the reader of ``count`` little-endian float64 at an offset, as a tuple."""
    return struct.Struct(f'<{count}d').unpack_from


class _Layout(NamedTuple):
    """Where a JointState's fields lie in its bytes, for the next of the same layout."""

    size: int                   # len(data)
    head: bytes                 # data[12:names_end]: frame_id's length, frame_id, the names
    names_end: int
    counted: Tuple[Tuple[int, int], ...]    # (offset, count) of position, velocity, effort
    arrays: Tuple[tuple, ...]   # (reader of the values or None, their offset), each array
    frame_id: str
    names: Tuple[str, ...]


class JointStateReader:
    """
    Reads a serialized sensor_msgs/JointState (what a raw subscription takes) into its fields.

    rclpy's conversion of a taken JointState into Python objects (the C message, then the
    message classes' constructors and setters) was 35-40 µs of a dynamics node's ~200 µs per
    state at 5 kHz; this reads the CDR bytes directly (BENCHMARKS.md, section 4): the stamp,
    the frame_id, the names (decoded again only when their bytes change: a stream names the
    same joints every time) and the three arrays' values as tuples. A message laid out as the
    last one (its size, frame_id, names and array counts the same: a stream) is read at the
    last one's offsets. A count or a length that runs past the end is a JointStateError
    (MALFORMED) at once; anything else it does not read — another encapsulation, a string
    without its NUL — goes through rclpy's own ``deserialize_message``, and what that refuses
    is a JointStateError (MALFORMED) too.
    """

    def __init__(self):
        """Start with no names read."""
        self._names_bytes = None
        self._names: Tuple[str, ...] = ()
        # The last message's layout (_Layout): the next of the same size, frame_id, names and
        # array counts is read at its offsets.
        self._layout: Optional[_Layout] = None

    def read(self, data: bytes) -> JointStateFields:
        """Return the fields of the serialized JointState ``data``; JointStateError if none."""
        if data[:2] == CDR_LE:
            try:
                fields = self._parse(data)
            except struct.error:
                # a count or a length past the end: rclpy fails as surely, and prints why to
                # stderr once per message
                raise JointStateError(f'the message ends ({len(data)} bytes) before the '
                                      'values it announces', MALFORMED) from None
            except (UnicodeDecodeError, ValueError, TypeError):
                fields = None
            if fields is not None:
                return fields
        return _deserialized(data)

    def _parse(self, data: bytes) -> Optional[JointStateFields]:
        """Read CDR (offsets from the start of ``data``; alignment from the 4 bytes after)."""
        size = len(data)
        layout = self._layout
        if (layout is not None and size == layout.size
                and data[12:layout.names_end] == layout.head
                and _UINT32(data, layout.counted[0][0])[0] == layout.counted[0][1]
                and _UINT32(data, layout.counted[1][0])[0] == layout.counted[1][1]
                and _UINT32(data, layout.counted[2][0])[0] == layout.counted[2][1]):
            # (a stream: the layout of the last message; the stamp and the values change)
            sec, nanosec = _STAMP(data, 4)
            return JointStateFields(sec, nanosec, layout.frame_id, layout.names,
                                    *[values(data, at) if values else ()
                                      for values, at in layout.arrays])
        self._layout = None         # (until this message is read to its end)
        sec, nanosec, length = _STAMP_AND_FRAME.unpack_from(data, 4)
        offset = 16 + length
        if offset > size:
            raise struct.error('past the end')
        if length == 0 or data[offset - 1] != 0:
            return None
        # (a string ends at its first NUL, as rclpy reads it)
        frame_id = data[16:offset - 1].partition(b'\x00')[0].decode()
        offset = (offset + 3) & ~3
        (count,) = _UINT32(data, offset)
        offset += 4
        if count * 4 > size - offset:             # each name takes 4 bytes at least
            raise struct.error('past the end')
        start = offset
        for _ in range(count):
            offset = (offset + 3) & ~3
            (length,) = _UINT32(data, offset)
            offset += 4 + length
            if offset > size:
                raise struct.error('past the end')
            if length == 0 or data[offset - 1] != 0:
                return None
        names_bytes = data[start:offset]
        if names_bytes == self._names_bytes:
            names = self._names
        else:
            decoded, at = [], start
            for _ in range(count):
                at = (at + 3) & ~3
                (length,) = _UINT32(data, at)
                decoded.append(data[at + 4:at + 3 + length].partition(b'\x00')[0].decode())
                at += 4 + length
            names = tuple(decoded)
        names_end = offset
        counted, placed = [], []
        for _ in range(3):
            offset = (offset + 3) & ~3
            (count,) = _UINT32(data, offset)
            counted.append((offset, count))
            offset += 4
            if count:
                offset = ((offset + 3) & ~7) + 4  # 8-aligned counted from byte 4
                end = offset + 8 * count
                if end > size:
                    raise struct.error('past the end')
                placed.append((_doubles(count), offset))
                offset = end
            else:
                placed.append((None, 0))
        # (kept only now: a message refused above leaves neither its names nor its layout)
        self._names, self._names_bytes = names, names_bytes
        self._layout = _Layout(size, data[12:names_end], names_end, tuple(counted),
                               tuple(placed), frame_id, names)
        return JointStateFields(sec, nanosec, frame_id, names,
                                *[values(data, at) if values else () for values, at in placed])


def _deserialized(data: bytes) -> JointStateFields:
    """Return the fields of ``data`` through rclpy's deserialization; JointStateError if none."""
    try:
        msg = deserialize_message(data, JointState)
    except Exception as exc:      # noqa: BLE001 - rclpy raises several kinds for bad bytes
        raise JointStateError(f'the message does not deserialize as a JointState ({exc})',
                              MALFORMED) from None
    stamp = msg.header.stamp
    return JointStateFields(stamp.sec, stamp.nanosec, msg.header.frame_id, tuple(msg.name),
                            msg.position, msg.velocity, msg.effort)
