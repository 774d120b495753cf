# SPDX-License-Identifier: Apache-2.0
"""
The dynamics nodes' outputs and the simulators' joint states written directly as serialized bytes.

``Publisher.publish(bytes)`` (public rclpy API; the dynamics nodes call its handle's own
``publish_raw``, :func:`kinodyn.ros.rclpy_compat.publisher_calls`) sends bytes as they are; a
message object is first converted by rclpy into its C message (every field, every string),
~30 µs per publish here (BENCHMARKS.md, section "4 and 6"). These writers keep each output as its
CDR bytes: what is constant — the layout, the joint names, the array counts — is written once,
and each state writes only its stamp and its values in place.

The bytes are the plain CDR that a ROS 2 publisher on this machine writes (rmw_fastrtps): the
encapsulation header ``CDR_LE`` (CDR, little-endian), then the fields in the message's order,
each aligned to its size counted from the end of that header (doubles to 8, counts, lengths and
int32 to 4), strings as a length (with the NUL) and their UTF-8 bytes with a NUL, sequences as a
count and their elements. rclpy's ``deserialize_message`` reads them back to the same message
(``test_cdr.py``). A string is cut at a NUL as a C string is; a stamp's sec and nanosec wrap to
int32 and uint32 as rclpy's conversion wraps them.

A message with a header is kept in two parts: the head (encapsulation, stamp, frame_id, padded
to 4) and the fields after it, laid out once for each of the two alignments (mod 8) the head's
length can give them, so that a new frame_id costs a new head only.
"""
import struct
from typing import Sequence, Tuple

# The CDR encapsulation kind: CDR, little-endian (with the two option bytes, zero).
CDR_LE = b'\x00\x01'
_ENCAPSULATION = CDR_LE + b'\x00\x00'
_ORIGIN = len(_ENCAPSULATION)       # alignment is counted from here
_UINT32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')        # builtin_interfaces/Time: int32 sec, uint32 nanosec
_ENERGIES = struct.Struct('<3d')    # kinetic, potential energy, Lagrangian


class _Layout:
    """Writes fields in order from byte ``start`` of a message; says where variable ones are."""

    def __init__(self, start: int = 0):
        self.data = bytearray()
        self._start = start

    def align(self, size: int) -> None:
        self.data += bytes(-(self._start + len(self.data) - _ORIGIN) % size)

    def raw(self, data: bytes) -> None:
        self.data += data

    def uint32(self, value: int) -> None:
        self.align(4)
        self.data += _UINT32.pack(value)

    def string(self, text: str) -> None:
        encoded = text.encode().partition(b'\x00')[0] + b'\x00'
        self.uint32(len(encoded))
        self.data += encoded

    def strings(self, texts: Sequence[str]) -> None:
        self.uint32(len(texts))
        for text in texts:
            self.string(text)

    def doubles(self, count: int) -> int:
        """Leave room for a float64[] of ``count`` values; return the offset of the first."""
        self.uint32(count)
        return self.double(count)

    def double(self, count: int = 1) -> int:
        """Leave room for ``count`` float64 fields; return the offset of the first."""
        if count:
            self.align(8)
        at = len(self.data)
        self.data += bytes(8 * count)
        return at

    def boolean(self) -> int:
        at = len(self.data)
        self.data += b'\x00'
        return at


def _head(frame_id: str) -> bytearray:
    """Return the encapsulation, room for the stamp (at _ORIGIN) and frame_id, padded to 4."""
    layout = _Layout()
    layout.raw(_ENCAPSULATION)
    layout.raw(bytes(_STAMP.size))
    layout.string(frame_id)
    layout.align(4)             # (the field after a header is a count or a string: 4-aligned)
    return layout.data


class _Output:
    """One message with a header, for the joint names given (module docstring)."""

    def __init__(self, names: Sequence[str]):
        self.names = tuple(names)
        self.n = len(self.names)
        self._values = struct.Struct(f'<{self.n}d')
        self._tails = {}            # the head's length mod 8 -> (fields bytes, their offsets)
        self._frame_id = None
        self._header(0, 0, '')

    def _fields(self, layout: _Layout) -> Tuple[int, ...]:
        """Write the fields after the header; return the offsets of the variable ones."""
        raise NotImplementedError

    def _header(self, sec: int, nanosec: int, frame_id: str) -> None:
        if frame_id != self._frame_id:
            head = _head(frame_id)
            residue = len(head) % 8
            if residue not in self._tails:
                layout = _Layout(len(head))
                offsets = self._fields(layout)
                self._tails[residue] = (layout.data, offsets)
            self._head, self._frame_id = head, frame_id
            self._tail, self._offsets = self._tails[residue]
        _STAMP.pack_into(self._head, _ORIGIN, (sec + 2**31) % 2**32 - 2**31, nanosec % 2**32)

    def _pack(self, offsets: Sequence[int], arrays: Sequence[Sequence[float]]) -> None:
        """Write float64[n] arrays' values at their offsets in the fields."""
        data, pack = self._tail, self._values.pack_into
        for at, values in zip(offsets, arrays):
            pack(data, at, *values)

    def _bytes(self) -> bytes:
        return b''.join((self._head, self._tail))


class JointStateBytes(_Output):
    """sensor_msgs/JointState: header, name, position, velocity, effort (n values each)."""

    def _fields(self, layout: _Layout) -> Tuple[int, ...]:
        layout.strings(self.names)
        return tuple(layout.doubles(self.n) for _ in range(3))

    def write(self, sec: int, nanosec: int, frame_id: str, position: Sequence[float],
              velocity: Sequence[float], effort: Sequence[float]) -> bytes:
        """Return the serialized message (each sequence n floats)."""
        self._header(sec, nanosec, frame_id)
        self._pack(self._offsets, (position, velocity, effort))
        return self._bytes()


class DynamicsTermsBytes(_Output):
    """kinodyn_interfaces/DynamicsTerms (its fields in the .msg order)."""

    def __init__(self, names: Sequence[str]):
        """Lay the message out for ``names``."""
        self._matrix = struct.Struct(f'<{len(names) ** 2}d')
        super().__init__(names)

    def _fields(self, layout: _Layout) -> Tuple[int, ...]:
        n = self.n
        layout.strings(self.names)
        state = tuple(layout.doubles(n) for _ in range(3))    # position, velocity, acceleration
        estimated = layout.boolean()
        effort = layout.doubles(n)
        mass = layout.doubles(n * n)
        terms = tuple(layout.doubles(n) for _ in range(2))    # velocity_effort, gravity_effort
        return (*state, effort, *terms, estimated, mass, layout.double(3))

    def write(self, sec: int, nanosec: int, frame_id: str, position: Sequence[float],
              velocity: Sequence[float], acceleration: Sequence[float], estimated: bool,
              terms) -> bytes:
        """Return the serialized message; ``terms``: a ppr or rigid_body DynamicsTerms."""
        self._header(sec, nanosec, frame_id)
        *arrays, at_estimated, at_mass, at_energies = self._offsets
        self._pack(arrays, (position, velocity, acceleration, terms.effort,
                            terms.velocity_effort, terms.gravity_effort))
        data = self._tail
        data[at_estimated] = 1 if estimated else 0
        self._matrix.pack_into(data, at_mass, *terms.mass_matrix)
        _ENERGIES.pack_into(data, at_energies, terms.kinetic_energy, terms.potential_energy,
                            terms.lagrangian)
        return self._bytes()


class Float64ArrayBytes:
    """std_msgs/Float64MultiArray of n values, with an empty layout (no dim, data_offset 0)."""

    def __init__(self, n: int):
        """Lay the message out for ``n`` values."""
        layout = _Layout()
        layout.raw(_ENCAPSULATION)
        layout.uint32(0)                # layout.dim: none
        layout.uint32(0)                # layout.data_offset
        self._at = layout.doubles(n)
        self._data = layout.data
        self._values = struct.Struct(f'<{n}d')

    def write(self, values: Sequence[float]) -> bytes:
        """Return the serialized message (n floats)."""
        self._values.pack_into(self._data, self._at, *values)
        return bytes(self._data)
