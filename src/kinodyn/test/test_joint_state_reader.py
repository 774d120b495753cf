# SPDX-License-Identifier: Apache-2.0
"""
kinodyn.ros.joint_states: JointStateReader against rclpy's own deserialization.

The oracle is ``rclpy.serialization.deserialize_message``: every JointState rclpy serializes
reads back field for field as rclpy reads it (values compared bit for bit, NaN included), with
one reader over a stream of messages (the names are decoded again only when their bytes
change); bytes that are not a JointState are refused with JointStateError (MALFORMED) or read as
rclpy reads them, never another exception. select_joints' shortcut (the joints named in their
order) is held to its lookup by name, DynamicsTerms.non_finite's to its definition.
"""
import math
import struct
from unittest import mock

from builtin_interfaces.msg import Time
from hypothesis import example, given, settings, strategies as st
from kinodyn.core.ppr import DynamicsTerms
from kinodyn.ros import joint_states
from kinodyn.ros.joint_states import (JointStateError, JointStateFields, JointStateReader,
                                      MALFORMED, select_joints)
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

VALUES = st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), max_size=9)
NAMES = st.lists(st.one_of(st.sampled_from(['d1', 'd2', 'theta3', 'shoulder_pan_joint']),
                           st.text(max_size=12)), max_size=9)


def bits(values):
    return [struct.pack('<d', v) for v in values]


def assert_reads_as_rclpy(fields, data):
    expected = deserialize_message(data, JointState)
    assert (fields.sec, fields.nanosec) == (expected.header.stamp.sec,
                                            expected.header.stamp.nanosec)
    assert fields.frame_id == expected.header.frame_id
    assert list(fields.name) == list(expected.name)
    for field in ('position', 'velocity', 'effort'):
        assert bits(getattr(fields, field)) == bits(getattr(expected, field)), field


def JointState_(**kwargs):      # noqa: N802 - a header given as a dict
    header = kwargs.pop('header')
    msg = JointState(**kwargs)
    msg.header.stamp = header['stamp']
    msg.header.frame_id = header['frame_id']
    return msg


MESSAGES = st.builds(
    lambda names, position, velocity, effort, sec, nanosec, frame_id: JointState_(
        name=names, position=position, velocity=velocity, effort=effort,
        header={'stamp': Time(sec=sec, nanosec=nanosec), 'frame_id': frame_id}),
    NAMES, VALUES, VALUES, VALUES, st.integers(-2**31, 2**31 - 1),
    st.integers(0, 2**32 - 1), st.text(max_size=20))


@settings(max_examples=300, deadline=None)
@given(st.lists(MESSAGES, min_size=1, max_size=6))
def test_reads_every_message_as_rclpy(messages):
    reader = JointStateReader()
    # (read by the reader itself: rclpy's deserialization, its fallback, is not called)
    with mock.patch.object(joint_states, '_deserialized', side_effect=AssertionError):
        for msg in messages + messages[::-1]:       # names that change and come back
            data = serialize_message(msg)
            assert_reads_as_rclpy(reader.read(data), data)


def test_the_stream_case():
    reader = JointStateReader()
    for k in range(3):
        msg = JointState_(name=['d1', 'd2', 'theta3'], position=[0.1 * k, 0.2, 0.3],
                          velocity=[1.0, 2.0, 3.0], effort=[],
                          header={'stamp': Time(sec=5, nanosec=k), 'frame_id': 'base'})
        fields = reader.read(serialize_message(msg))
        assert fields.name == ('d1', 'd2', 'theta3') and fields.nanosec == k
        assert list(fields.position) == [0.1 * k, 0.2, 0.3] and fields.effort == ()


def test_a_message_of_the_same_size_with_other_counts_is_read_anew():
    # the same names, frame_id and size, the four values in another array
    reader = JointStateReader()
    changed = [serialize_message(JointState_(
        name=['a', 'b'], position=p, velocity=v, effort=[],
        header={'stamp': Time(sec=1), 'frame_id': 'f'})) for p, v in (
            ([1.0, 2.0, 3.0, 4.0], []), ([], [1.0, 2.0, 3.0, 4.0]))]
    assert len(changed[0]) == len(changed[1])
    for data in changed + changed[::-1]:
        assert_reads_as_rclpy(reader.read(data), data)


def test_a_refused_message_leaves_neither_its_names_nor_its_layout():
    # (found by review: the names of a message refused after they were read came with the
    # next message of the last good layout)
    def serialized(names):
        return serialize_message(JointState_(name=names, position=[1.0, 2.0], velocity=[0.0, 0.0],
                                             effort=[], header={'stamp': Time(sec=1),
                                                                'frame_id': 'base'}))
    good = serialized(['j1', 'j2'])
    refused = bytearray(serialized(['j2', 'j1']))        # the same size, the names swapped
    at = (12 + 4 + 8 + 4 + 2 * (4 + 3) + 3) & ~3          # the position count, after the names
    assert struct.unpack_from('<I', refused, at)[0] == 2
    struct.pack_into('<I', refused, at, 1000)             # runs past the end
    reader = JointStateReader()
    assert reader.read(good).name == ('j1', 'j2')
    with pytest.raises(JointStateError, match='before the values it announces'):
        reader.read(bytes(refused))
    assert_reads_as_rclpy(reader.read(good), good)


def test_a_string_ends_at_its_first_nul_as_rclpy_reads_it():
    msg = JointState_(name=['abcde', 'd2'], position=[1.0, 2.0], velocity=[], effort=[],
                      header={'stamp': Time(sec=1), 'frame_id': 'xyzw'})
    data = bytearray(serialize_message(msg))
    data[data.find(b'abcde') + 2] = 0           # (a C++ publisher can send such bytes)
    data[data.find(b'xyzw') + 1] = 0
    fields = JointStateReader().read(bytes(data))
    assert fields.name == ('ab', 'd2') and fields.frame_id == 'x'
    assert_reads_as_rclpy(fields, bytes(data))


def read_or_refuse(data, reader=None):
    """
    Return the fields, or None when refused as MALFORMED (any other error fails).

    What the reader refuses by itself (a count past the end), rclpy refuses too. ``reader``:
    one that has read other messages (its last layout kept), else a new one.
    """
    try:
        return (reader or JointStateReader()).read(data)
    except JointStateError as exc:
        assert exc.kind == MALFORMED, exc
        if 'before the values it announces' in str(exc):
            with pytest.raises(Exception):      # noqa: B017 - rclpy raises several kinds
                deserialize_message(data, JointState)
        else:
            assert 'does not deserialize' in str(exc)
        return None


@settings(max_examples=300, deadline=None)
@given(MESSAGES, st.data())
def test_broken_bytes_are_refused_or_read_as_rclpy(msg, data):
    good = serialize_message(msg)
    cut = data.draw(st.integers(0, len(good)))
    position = data.draw(st.integers(0, len(good) - 1))
    flipped = bytearray(good)
    flipped[position] ^= data.draw(st.integers(1, 255))
    primed = JointStateReader()
    for broken, reader in ((good[:cut], None), (bytes(flipped), None), (good[:cut], primed),
                           (bytes(flipped), primed)):
        if reader is not None:
            assert_reads_as_rclpy(reader.read(good), good)     # (its layout kept)
        fields = read_or_refuse(broken, reader)
        if reader is not None:                  # and the good one read right after it
            assert_reads_as_rclpy(reader.read(good), good)
        if fields is not None:
            try:
                expected = deserialize_message(broken, JointState)
            except Exception:       # noqa: BLE001 - the fast reader read what rclpy refuses
                expected = None
            if expected is not None:
                assert_reads_as_rclpy(fields, broken)


@example(b'')
@example(b'\x00\x01')
@example(b'\x00\x00' + bytes(60))        # big-endian CDR: rclpy's own reading
@given(st.binary(max_size=200))
def test_any_bytes(data):
    read_or_refuse(data)


HOSTILE = st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, 1.7976931348623157e308,
                                     -1.7976931348623157e308, 5e-324, -0.0]),
                    st.floats(allow_nan=True, allow_infinity=True, width=64))


def outcome(call):
    try:
        return 'ok', tuple(None if v is None else tuple(map(repr, v)) for v in call())
    except JointStateError as exc:
        return 'refused', exc.kind, str(exc)


@settings(max_examples=500, deadline=None)
@given(st.lists(st.sampled_from(['a', 'b', 'c', 'théta']), max_size=5), st.data())
def test_select_joints_takes_joints_named_in_order_as_the_general_lookup_does(wanted, data):
    """The shortcut (the message names exactly ``wanted``, a tuple) against the lookup by name."""
    present = wanted if data.draw(st.booleans()) else data.draw(
        st.lists(st.sampled_from(['a', 'b', 'c', 'théta']), max_size=6))
    arrays = [data.draw(st.lists(HOSTILE, min_size=size, max_size=size)) for size in
              (len(present), data.draw(st.sampled_from([0, len(present)])), len(present))]
    fields = JointStateFields(0, 0, '', tuple(present), *arrays)
    looked_up = fields._replace(name=list(present))     # a list: never the shortcut
    for required, optional in ((('position',), ('velocity',)), (('effort',), ())):
        assert outcome(lambda: select_joints(fields, tuple(wanted), required, optional)) == \
            outcome(lambda: select_joints(looked_up, tuple(wanted), required, optional))


@settings(max_examples=500, deadline=None)
@given(st.integers(0, 4).flatmap(lambda n: st.tuples(
    *[st.lists(HOSTILE, min_size=size, max_size=size).map(tuple) for size in (n, n * n, n, n)],
    HOSTILE, HOSTILE, HOSTILE)))
def test_non_finite_names_exactly_the_terms_with_a_value_not_finite(values):
    terms = DynamicsTerms(*values)
    assert terms.non_finite() == tuple(
        name for name, value in zip(terms._fields, values)
        if not all(map(math.isfinite, value if isinstance(value, tuple) else (value,))))
