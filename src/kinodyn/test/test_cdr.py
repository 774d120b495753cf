# SPDX-License-Identifier: Apache-2.0
"""
kinodyn.ros.cdr's output writers against rclpy's own deserialization.

The oracle is ``rclpy.serialization.deserialize_message``: the bytes a writer returns read back
as the message with the fields written (values bit for bit, NaN included), message after
message from one writer while the frame_id changes (the layout moves) or stays; and
kinodyn's JointStateReader reads a written JointState as rclpy does.
"""
import struct

from hypothesis import given, settings, strategies as st
from kinodyn.core.rigid_body import DynamicsTerms as Terms
from kinodyn.ros.cdr import DynamicsTermsBytes, Float64ArrayBytes, JointStateBytes
from kinodyn.ros.joint_states import JointStateReader
from kinodyn_interfaces.msg import DynamicsTerms
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
NAMES = st.lists(st.one_of(st.sampled_from(['d1', 'theta3', 'shoulder_pan_joint']),
                           st.text(max_size=12)), max_size=7)
HEADERS = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1),
                    st.one_of(st.sampled_from(['', 'base_link']), st.text(max_size=20)))


def bits(values):
    return [struct.pack('<d', v) for v in values]


def as_c_string(text: str) -> str:
    """Return what a receiver reads of a string: up to its first NUL."""
    return text.partition('\x00')[0]


def assert_header(msg, sec, nanosec, frame_id):
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (sec, nanosec)
    assert msg.header.frame_id == as_c_string(frame_id)


def values(n, count):
    return st.lists(st.lists(FLOATS, min_size=n, max_size=n).map(tuple), min_size=count,
                    max_size=count)


@st.composite
def joint_state_stream(draw):
    names = draw(NAMES)
    n = len(names)
    states = draw(st.lists(st.tuples(HEADERS, values(n, 3)), min_size=1, max_size=5))
    return names, states


@settings(max_examples=200, deadline=None)
@given(joint_state_stream())
def test_joint_state_reads_back(stream):
    names, states = stream
    writer, reader = JointStateBytes(names), JointStateReader()
    for (sec, nanosec, frame_id), arrays in states:
        data = writer.write(sec, nanosec, frame_id, *arrays)
        msg = deserialize_message(data, JointState)
        assert_header(msg, sec, nanosec, frame_id)
        assert list(msg.name) == [as_c_string(name) for name in names]
        fields = reader.read(data)
        for field, written in zip(('position', 'velocity', 'effort'), arrays):
            assert bits(getattr(msg, field)) == bits(written), field
            assert bits(getattr(fields, field)) == bits(written), field
        assert (fields.sec, fields.nanosec, fields.frame_id, list(fields.name)) == (
            sec, nanosec, msg.header.frame_id, list(msg.name))


@st.composite
def terms_stream(draw):
    names = draw(NAMES)
    n = len(names)
    states = draw(st.lists(st.tuples(
        HEADERS, values(n, 3), st.booleans(), values(n, 3), values(n * n, 1), values(1, 3)),
        min_size=1, max_size=4))
    return names, states


@settings(max_examples=200, deadline=None)
@given(terms_stream())
def test_dynamics_terms_read_back(stream):
    names, states = stream
    writer = DynamicsTermsBytes(names)
    for (sec, nanosec, frame_id), state, estimated, (effort, velocity_effort, gravity), \
            (mass,), energies in states:
        terms = Terms(effort, mass, velocity_effort, gravity, *(e[0] for e in energies))
        msg = deserialize_message(
            writer.write(sec, nanosec, frame_id, *state, estimated, terms), DynamicsTerms)
        assert_header(msg, sec, nanosec, frame_id)
        assert list(msg.joint_names) == [as_c_string(name) for name in names]
        for field, written in zip(('position', 'velocity', 'acceleration'), state):
            assert bits(getattr(msg, field)) == bits(written), field
        assert msg.acceleration_estimated is estimated
        for field in ('effort', 'mass_matrix', 'velocity_effort', 'gravity_effort'):
            assert bits(getattr(msg, field)) == bits(getattr(terms, field)), field
        assert bits([msg.kinetic_energy, msg.potential_energy, msg.lagrangian]) == bits(
            [terms.kinetic_energy, terms.potential_energy, terms.lagrangian])


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 12).flatmap(lambda n: st.tuples(st.just(n), values(n, 3))))
def test_float64_array_reads_back(case):
    n, rows = case
    writer = Float64ArrayBytes(n)
    for row in rows:
        msg = deserialize_message(writer.write(row), Float64MultiArray)
        assert bits(msg.data) == bits(row)
        assert (list(msg.layout.dim), msg.layout.data_offset) == ([], 0)


def test_stamps_beyond_the_fields_wrap_as_rclpy_converts_them():
    writer = JointStateBytes(['j'])
    for sec, nanosec in ((2**31, 2**32), (-2**31 - 1, -1), (2**40 + 5, 2**33 + 7)):
        msg = deserialize_message(writer.write(sec, nanosec, 'f', (1.0,), (2.0,), (3.0,)),
                                  JointState)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (
            (sec + 2**31) % 2**32 - 2**31, nanosec % 2**32)
        assert list(msg.position) == [1.0]
