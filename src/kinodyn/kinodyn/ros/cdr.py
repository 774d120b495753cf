# SPDX-License-Identifier: Apache-2.0
"""
The dynamics nodes' output messages written directly as serialized bytes.

``Publisher.publish(bytes)`` (public rclpy API) sends bytes as they are; a message object is
first converted by rclpy into its C message (every field, every string), ~30 µs per publish
here (BENCHMARKS.md, section 4). These writers keep each output as its CDR bytes: what is
constant — the layout, the joint names, the array counts — is written once, and each state
writes only its stamp and its values in place.

The bytes are the plain CDR that a ROS 2 publisher on this machine writes (rmw_fastrtps): the
encapsulation header ``CDR_LE`` (CDR, little-endian), then the fields in the message's order,
each aligned to its size counted from the end of that header (doubles to 8, counts, lengths and
int32 to 4), strings as a length (with the NUL) and their UTF-8 bytes with a NUL, sequences as a
count and their elements. rclpy's ``deserialize_message`` reads them back to the same message
(``test_cdr.py``). A string is cut at a NUL as a C string is.
"""
import struct
from typing import Sequence

# The CDR encapsulation kind: CDR, little-endian (with the two option bytes, zero).
CDR_LE = b'\x00\x01'
_OPTIONS = b'\x00\x00'
_HEADER = len(CDR_LE + _OPTIONS)     # alignment is counted from here
_UINT32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')        # builtin_interfaces/Time: int32 sec, uint32 nanosec
_ENERGIES = struct.Struct('<3d')    # kinetic, potential energy, Lagrangian


class _Layout:
    """Writes a message's fields in order; records where the variable ones are."""

    def __init__(self):
        self.data = bytearray(CDR_LE + _OPTIONS)

    def _align(self, size: int) -> None:
        self.data += bytes(-(len(self.data) - _HEADER) % size)

    def uint32(self, value: int) -> None:
        self._align(4)
        self.data += _UINT32.pack(value)

    def stamp(self) -> int:
        """Leave room for a stamp; return its offset."""
        self._align(4)
        at = len(self.data)
        self.data += bytes(_STAMP.size)
        return at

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
            self._align(8)
        at = len(self.data)
        self.data += bytes(8 * count)
        return at

    def boolean(self) -> int:
        at = len(self.data)
        self.data += b'\x00'
        return at


class _Output:
    """
    One output message as bytes, for the joint names given; a header written per state.

    A frame_id other than the last one lays the message out again (the offsets after it move):
    the values are written after the header.
    """

    def __init__(self, names: Sequence[str]):
        self.names = tuple(names)
        self.n = len(self.names)
        self._values = struct.Struct(f'<{self.n}d')
        self._frame_id = None
        self._lay_out('')

    def _lay_out(self, frame_id: str) -> None:
        layout = _Layout()
        self._stamp_at = layout.stamp()
        layout.string(frame_id)
        self._fields(layout)
        self._data = layout.data
        self._frame_id = frame_id

    def _fields(self, layout: _Layout) -> None:
        """Write the fields after the header, keeping the offsets of the variable ones."""
        raise NotImplementedError

    def _header(self, sec: int, nanosec: int, frame_id: str) -> None:
        if frame_id != self._frame_id:
            self._lay_out(frame_id)
        _STAMP.pack_into(self._data, self._stamp_at, sec, nanosec)

    def _pack(self, offsets: Sequence[int], arrays: Sequence[Sequence[float]]) -> None:
        """Write float64[n] arrays' values at their offsets."""
        data, pack = self._data, self._values.pack_into
        for at, values in zip(offsets, arrays):
            pack(data, at, *values)


class JointStateBytes(_Output):
    """sensor_msgs/JointState: header, name, position, velocity, effort (n values each)."""

    def _fields(self, layout: _Layout) -> None:
        layout.strings(self.names)
        self._arrays = tuple(layout.doubles(self.n) for _ in range(3))

    def write(self, sec: int, nanosec: int, frame_id: str, position: Sequence[float],
              velocity: Sequence[float], effort: Sequence[float]) -> bytes:
        """Return the serialized message (each sequence n floats)."""
        self._header(sec, nanosec, frame_id)
        self._pack(self._arrays, (position, velocity, effort))
        return bytes(self._data)


class DynamicsTermsBytes(_Output):
    """kinodyn_interfaces/DynamicsTerms (its fields in the .msg order)."""

    def _fields(self, layout: _Layout) -> None:
        n = self.n
        layout.strings(self.names)
        state = tuple(layout.doubles(n) for _ in range(3))    # position, velocity, acceleration
        self._estimated = layout.boolean()
        effort = layout.doubles(n)
        self._mass = layout.doubles(n * n)
        terms = tuple(layout.doubles(n) for _ in range(2))    # velocity_effort, gravity_effort
        self._energies = layout.double(3)
        self._arrays = (*state, effort, *terms)
        self._matrix = struct.Struct(f'<{n * n}d')

    def write(self, sec: int, nanosec: int, frame_id: str, position: Sequence[float],
              velocity: Sequence[float], acceleration: Sequence[float], estimated: bool,
              terms) -> bytes:
        """Return the serialized message; ``terms``: a ppr or rigid_body DynamicsTerms."""
        self._header(sec, nanosec, frame_id)
        data = self._data
        self._pack(self._arrays, (position, velocity, acceleration, terms.effort,
                                  terms.velocity_effort, terms.gravity_effort))
        data[self._estimated] = 1 if estimated else 0
        self._matrix.pack_into(data, self._mass, *terms.mass_matrix)
        _ENERGIES.pack_into(data, self._energies, terms.kinetic_energy, terms.potential_energy,
                            terms.lagrangian)
        return bytes(data)


class Float64ArrayBytes:
    """std_msgs/Float64MultiArray of n values, with an empty layout (no dim, data_offset 0)."""

    def __init__(self, n: int):
        layout = _Layout()
        layout.uint32(0)                # layout.dim: none
        layout.uint32(0)                # layout.data_offset
        self._at = layout.doubles(n)
        self._data = layout.data
        self._values = struct.Struct(f'<{n}d')

    def write(self, values: Sequence[float]) -> bytes:
        """Return the serialized message (n floats)."""
        self._values.pack_into(self._data, self._at, *values)
        return bytes(self._data)
