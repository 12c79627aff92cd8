"""The raw (CDR) path of the high-rate topics (ros/cdr.py, convert.encode/decode) against rclpy.

What a node publishes as bytes must deserialize (rclpy.serialization, Fast CDR) to exactly the
message convert.to_msg builds; what it takes as bytes must give the same sample, or the same
MessageError, as the message path does for the same message, whoever serialized it (rclpy
leaves padding bytes uninitialised, so these tests never compare buffers byte for byte).
"""

import math

from hypothesis import HealthCheck, given, settings, strategies as st
import numpy as np
import pytest

from quad_emergency.core import signals, topics
from quad_emergency.core.rotation import quat_from_axis_angle
from quad_emergency.ros import cdr, convert
from quad_emergency.ros.convert import MessageError

serialization = pytest.importorskip('rclpy.serialization')
RAW = (topics.IMU, topics.ODOM, topics.TRUTH, topics.ROTOR_SPEEDS, topics.ROTOR_COMMAND,
       topics.TRUTH_ROTORS)
FRAMES = (convert.DEFAULT_FRAMES, convert.Frames(map='world', base='quad/base_link_ü'))
SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
reals = st.floats(-1e6, 1e6, allow_nan=False)
stamps = st.integers(0, 2 ** 31 - 2).flatmap(
    lambda sec: st.integers(0, 10 ** 9 - 1).map(lambda ns: sec + ns * 1e-9))
vec3 = st.tuples(reals, reals, reals).map(np.array)


def sample_of(topic, t, a, b, angle):
    if topic == topics.IMU:
        return signals.ImuSample(t, a, b)
    if topic in (topics.ODOM, topics.TRUTH):
        q = quat_from_axis_angle(np.array([0.3, -0.5, 0.8]), angle)
        return signals.OdometrySample(t, a, b, q, a[::-1].copy())
    return signals.RotorSpeeds(t, np.concatenate([a, b[:1]]))


def serialize(topic, sample, frames):
    return serialization.serialize_message(convert.to_msg(topic, sample, frames))


def same(a, b):
    assert type(a) is type(b)
    for key, value in vars(a).items():
        other = getattr(b, key)
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(other, value, err_msg=key)
        else:
            assert other == value, key


@SETTINGS
@given(topic=st.sampled_from(RAW), t=stamps, a=vec3, b=vec3, angle=st.floats(-4.0, 4.0),
       frames=st.sampled_from(FRAMES))
def test_bytes_published_are_the_message_and_read_back_as_the_message_path(topic, t, a, b,
                                                                           angle, frames):
    sample = sample_of(topic, t, a, b, angle)
    conv = convert.converter(topic)
    data = convert.encode(topic, sample, frames)
    assert isinstance(data, bytes) and convert.takes_raw(topic)
    msg = convert.to_msg(topic, sample, frames)
    assert serialization.deserialize_message(data, conv.msg_type) == msg
    via_message = convert.from_msg(topic, msg, frames)
    same(convert.decode(topic, data, frames), via_message)
    same(convert.decode(topic, serialization.serialize_message(msg), frames), via_message)
    if hasattr(msg, 'header'):                   # the stamp alone, as Component.wants sees it
        assert convert.header_stamp(data) == convert.header_stamp(msg) == \
            convert.decode(topic, data, frames).t


def test_a_stamp_that_cannot_be_read_is_none_and_left_to_the_full_read():
    data = convert.encode(topics.ODOM, sample_of(topics.ODOM, 1.5, np.ones(3), np.zeros(3), 0.0),
                          convert.DEFAULT_FRAMES)
    assert convert.header_stamp(data) == 1.5
    assert convert.header_stamp(data[:11]) is None                    # truncated stamp
    assert convert.header_stamp(b'\x00\x00\x00\x00' + data[4:]) is None   # big endian


def rotor_message(names, velocity, position=(), effort=(), frame_id=''):
    from sensor_msgs.msg import JointState
    msg = JointState(name=list(names), velocity=list(velocity), position=list(position),
                     effort=list(effort))
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 7, 5, frame_id
    return msg


@SETTINGS
@given(order=st.permutations(convert.ROTOR_NAMES),
       velocity=st.lists(reals, min_size=4, max_size=4),
       position=st.sampled_from([(), (0.0,) * 4]), effort=st.sampled_from([(), (1.5,)]))
def test_joint_states_of_other_writers_read_as_on_the_message_path(order, velocity, position,
                                                                   effort):
    msg = rotor_message(order, velocity, position, effort)
    data = serialization.serialize_message(msg)
    same(convert.decode(topics.ROTOR_SPEEDS, data), convert.from_msg(topics.ROTOR_SPEEDS, msg))


def error_of(call):
    with pytest.raises(MessageError) as info:
        call()
    return str(info.value)


BAD = {
    'nan gyro': (topics.IMU, lambda m: setattr(m.angular_velocity, 'y', math.nan)),
    'wrong imu frame': (topics.IMU, lambda m: setattr(m.header, 'frame_id', 'imu_link')),
    'nanosec out of range': (topics.IMU, lambda m: setattr(m.header.stamp, 'nanosec', 10 ** 9)),
    'odometry child frame': (topics.ODOM, lambda m: setattr(m, 'child_frame_id', 'x')),
    'not a unit quaternion': (topics.ODOM,
                              lambda m: setattr(m.pose.pose.orientation, 'w', 0.5)),
    'inf position': (topics.ODOM, lambda m: setattr(m.pose.pose.position, 'z', math.inf)),
    'unknown rotor': (topics.ROTOR_COMMAND, lambda m: m.name.__setitem__(2, 'rotor_9')),
    'duplicate rotor': (topics.ROTOR_COMMAND, lambda m: m.name.__setitem__(1, 'rotor_1')),
    'three speeds': (topics.ROTOR_COMMAND, lambda m: setattr(m, 'velocity', [1.0, 2.0, 3.0])),
}


@pytest.mark.parametrize('case', sorted(BAD))
def test_a_bad_message_gives_the_same_error_as_bytes_and_as_a_message(case):
    topic, spoil = BAD[case]
    sample = sample_of(topic, 3.25, np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.2, 0.3]), 0.7)
    msg = convert.to_msg(topic, sample)
    spoil(msg)
    data = serialization.serialize_message(msg)
    assert error_of(lambda: convert.decode(topic, data)) == \
        error_of(lambda: convert.from_msg(topic, msg))


@pytest.mark.parametrize('topic', [topics.IMU, topics.ODOM, topics.ROTOR_SPEEDS])
def test_malformed_buffers_are_a_message_error_naming_the_topic(topic):
    sample = sample_of(topic, 1.5, np.ones(3), np.ones(3), 0.1)
    data = convert.encode(topic, sample)
    for bad, what in ((data[:len(data) // 2], 'truncated'), (b'', 'not a little-endian'),
                      (b'\x00\x00\x00\x00' + data[4:], 'not a little-endian')):
        text = error_of(lambda: convert.decode(topic, bad))
        assert text.startswith(f'{topic}: message = ') and what in text, text
    with pytest.raises(MessageError, match='not taken raw'):
        convert.decode(topics.PATH, b'\x00\x01\x00\x00')


def test_strings_must_end_in_nul_and_be_utf8():
    good = cdr.write_imu(1, 2, 'ab', (0.0,) * 3, (0.0,) * 3)
    assert good[12:19] == b'\x03\x00\x00\x00ab\x00'      # length 3 (with the NUL), 'ab'
    no_nul = good[:18] + b'c' + good[19:]              # 'ab\0' -> 'abc'
    with pytest.raises(cdr.CdrError, match='header.frame_id is not NUL-terminated'):
        cdr.read_imu(no_nul)
    not_utf8 = good[:16] + b'\xff' + good[17:]
    with pytest.raises(cdr.CdrError, match='not UTF-8'):
        cdr.read_imu(not_utf8)


def test_clock_bytes_are_the_clock_message():
    from rosgraph_msgs.msg import Clock
    for t in (0.0, 1.5, 12.345678901, 2.0 ** 31 - 1.0):
        data = convert.clock_to_wire(t)
        assert serialization.deserialize_message(data, Clock) == convert.clock_to_msg(t)
        assert convert.clock_from_wire(data) == convert.clock_from_msg(convert.clock_to_msg(t))


FAULTS = [signals.FaultStatus(0.01, (), 0.0, detected_at=None, updated_at=None, imu_fault=''),
          signals.FaultStatus(5.007, (4,), 0.987654321, detected_at=5.005, updated_at=5.005,
                              imu_fault=''),
          signals.FaultStatus(7.5, (2, 4), 1.0, detected_at=1.0 / 3.0, updated_at=2.0 / 3.0,
                              imu_fault='stuck: ü')]


@pytest.mark.parametrize('sample', FAULTS, ids=['healthy', 'rotor 4', 'pair, imu fault'])
def test_fault_status_bytes_are_the_message_and_read_back(sample):
    from diagnostic_msgs.msg import DiagnosticArray
    data = convert.encode(topics.FAULT, sample)
    msg = convert.to_msg(topics.FAULT, sample)
    assert serialization.deserialize_message(data, DiagnosticArray) == msg
    via_message = convert.from_msg(topics.FAULT, msg)
    same(convert.decode(topics.FAULT, data), via_message)
    same(convert.decode(topics.FAULT, serialization.serialize_message(msg)), via_message)


def _no_confidence(m):
    m.status[0].values = [kv for kv in m.status[0].values if kv.key != 'confidence']


FAULT_BAD = {
    'no status': lambda m: setattr(m, 'status', []),
    'two statuses': lambda m: m.status.append(m.status[0]),
    'another status name': lambda m: setattr(m.status[0], 'name', 'battery'),
    'a missing key': _no_confidence,
    'a duplicate key': lambda m: m.status[0].values.append(m.status[0].values[0]),
    'rotor 7': lambda m: setattr(m.status[0].values[0], 'value', '7'),
    'confidence not a number': lambda m: setattr(m.status[0].values[3], 'value', 'high'),
}


@pytest.mark.parametrize('case', sorted(FAULT_BAD))
def test_a_bad_fault_status_gives_the_same_error_as_bytes(case):
    msg = convert.to_msg(topics.FAULT, FAULTS[1])
    FAULT_BAD[case](msg)
    data = serialization.serialize_message(msg)
    assert error_of(lambda: convert.decode(topics.FAULT, data)) == \
        error_of(lambda: convert.from_msg(topics.FAULT, msg))


@SETTINGS
@given(t=stamps, a=vec3, b=vec3, frames=st.sampled_from(FRAMES))
def test_setpoint_bytes_are_the_message_and_read_back(t, a, b, frames):
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    sample = signals.Setpoint(t, a, b)
    data = convert.encode(topics.SETPOINT, sample, frames)
    msg = convert.to_msg(topics.SETPOINT, sample, frames)
    assert serialization.deserialize_message(data, MultiDOFJointTrajectory) == msg
    via_message = convert.from_msg(topics.SETPOINT, msg, frames)
    same(convert.decode(topics.SETPOINT, data, frames), via_message)
    same(convert.decode(topics.SETPOINT, serialization.serialize_message(msg), frames),
         via_message)


def _second_point(m):
    m.points.append(m.points[0])


SETPOINT_BAD = {
    'two points': _second_point,
    'no velocity': lambda m: setattr(m.points[0], 'velocities', []),
    'another joint': lambda m: setattr(m, 'joint_names', ['rotor_1']),
    'wrong frame': lambda m: setattr(m.header, 'frame_id', 'odom'),
    'nan position': lambda m: setattr(m.points[0].transforms[0].translation, 'x', math.nan),
    'not a rotation': lambda m: setattr(m.points[0].transforms[0].rotation, 'w', 3.0),
}


@pytest.mark.parametrize('case', sorted(SETPOINT_BAD))
def test_a_bad_setpoint_gives_the_same_error_as_bytes(case):
    from geometry_msgs.msg import Twist
    msg = convert.to_msg(topics.SETPOINT, signals.Setpoint(2.0, np.ones(3), np.zeros(3)))
    msg.points[0].accelerations = [Twist()]          # another writer's field, ignored
    SETPOINT_BAD[case](msg)
    data = serialization.serialize_message(msg)
    assert error_of(lambda: convert.decode(topics.SETPOINT, data)) == \
        error_of(lambda: convert.from_msg(topics.SETPOINT, msg))
