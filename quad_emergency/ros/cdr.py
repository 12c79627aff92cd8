"""The wire format (CDR) of the vehicle boundary's high-rate messages, read and written directly.

At 1 kHz (IMU, ESC telemetry) and 500 Hz (odometry, rotor commands) the Python message objects
cost more than everything else a node does with a sample: rclpy builds a nested object per
field on every take (an Odometry is 14 objects and two 36-element arrays) and converts it back
on every publish. A node subscribes to these topics with ``raw=True`` and publishes ``bytes``
instead; this module reads and writes those bytes, and :mod:`.convert` turns the field values
into core samples with the same checks as its message path (one set of rules for both).

The format is what rmw_fastrtps writes for these types (and any DDS reads): a 4-byte
encapsulation header ``00 01 00 00`` (plain CDR, little endian) and the fields in declaration
order, each primitive aligned to its size counted from the end of that header; strings are a
uint32 length (with the NUL) and the bytes; sequences a uint32 count and the elements; fixed
arrays (the covariances) just the elements. Padding is written as zeros (rmw_fastrtps leaves
whatever the buffer held; readers ignore it). Messages from other writers may carry
trailing bytes, which are ignored, and must be little endian: a big-endian header, a truncated
buffer or a string without its NUL raises :class:`CdrError`.

Each ``read_*`` returns the fields a core sample needs, each ``write_*`` the bytes of the
message :mod:`.convert`'s ``*_to_msg`` would build (test/test_ros_cdr.py holds both to
rclpy.serialization, field by field).
"""

import struct
from typing import NamedTuple

#: Encapsulation header: CDR (XCDR1), little endian, no options.
HEADER = b'\x00\x01\x00\x00'
_HEADER_LEN = len(HEADER)

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_IMU = struct.Struct('<4d9d3d9d3d9d')          # orientation .. linear_acceleration_covariance
_IMU_READ = struct.Struct('<104x3d72x3d72x')   # angular_velocity, linear_acceleration only
_ODOM = struct.Struct('<3d4d36d3d3d36d')       # pose.pose, pose.covariance, twist.twist, cov.
_CLOCK = struct.Struct('<iI')
#: The covariance blocks a writer leaves at zero (contract: no covariance is published).
_ZEROS9 = (0.0,) * 9
_ZEROS36 = (0.0,) * 36


class CdrError(ValueError):
    """A buffer is not a valid CDR message of the expected type (says where it broke)."""


# -- reading ---------------------------------------------------------------------------------

class _Cursor:
    """A read position in a CDR payload (offsets count from the end of the header)."""

    __slots__ = ('buf', 'pos', 'what')

    def __init__(self, data, what):
        if len(data) < _HEADER_LEN or data[:2] != HEADER[:2]:
            raise CdrError(f'{what}: not a little-endian CDR message (header '
                           f'{bytes(data[:_HEADER_LEN]).hex() or "missing"}, expected '
                           f'{HEADER.hex()})')
        self.buf = memoryview(data)[_HEADER_LEN:]
        self.pos = 0
        self.what = what

    def align(self, size):
        self.pos += -self.pos % size

    def need(self, n, field):
        if self.pos + n > len(self.buf):
            raise CdrError(f'{self.what}: truncated at {field} (needs {n} bytes at offset '
                           f'{self.pos}, {len(self.buf) - self.pos} left)')

    def unpack(self, st, alignment, field):
        self.align(alignment)
        self.need(st.size, field)
        values = st.unpack_from(self.buf, self.pos)
        self.pos += st.size
        return values

    def u32(self, field):
        self.align(4)
        self.need(4, field)
        (value,) = _U32.unpack_from(self.buf, self.pos)
        self.pos += 4
        return value

    def string(self, field):
        n = self.u32(field)
        if n == 0:                         # some writers send an empty string as length 0
            return ''
        self.need(n, field)
        raw = self.buf[self.pos:self.pos + n]
        if raw[-1] != 0:
            raise CdrError(f'{self.what}: {field} is not NUL-terminated')
        self.pos += n
        try:
            return bytes(raw[:-1]).decode('utf-8')
        except UnicodeDecodeError as exc:
            raise CdrError(f'{self.what}: {field} is not UTF-8 ({exc})') from None

    def doubles(self, field):
        n = self.u32(field)
        if n == 0:
            return ()
        self.align(8)
        self.need(8 * n, field)
        values = struct.unpack_from(f'<{n}d', self.buf, self.pos)
        self.pos += 8 * n
        return values

    def header(self):
        sec, nanosec = self.unpack(_STAMP, 4, 'header.stamp')
        return sec, nanosec, self.string('header.frame_id')


def read_stamp(data):
    """Return (sec, nanosec) of the std_msgs/Header a message begins with, or None.

    None for a buffer too short or not little endian: the full read then says why.
    """
    if len(data) < _HEADER_LEN + _STAMP.size or data[:2] != HEADER[:2]:
        return None
    return _STAMP.unpack_from(data, _HEADER_LEN)


def read_imu(data):
    """Return (sec, nanosec, frame_id, angular_velocity xyz, linear_acceleration xyz)."""
    c = _Cursor(data, 'sensor_msgs/Imu')
    sec, nanosec, frame_id = c.header()
    v = c.unpack(_IMU_READ, 8, 'orientation')
    return sec, nanosec, frame_id, v[0:3], v[3:6]


def read_odometry(data):
    """Return (sec, nanosec, frame_id, child_frame_id, position xyz, orientation xyzw,
    twist linear xyz, twist angular xyz) of a nav_msgs/Odometry."""
    c = _Cursor(data, 'nav_msgs/Odometry')
    sec, nanosec, frame_id = c.header()
    child = c.string('child_frame_id')
    v = c.unpack(_ODOM, 8, 'pose.pose.position')
    return sec, nanosec, frame_id, child, v[0:3], v[3:7], v[43:46], v[46:49]


class JointStateLayout:
    """One exact JointState layout (frame id, names, velocities only), read in one unpack.

    The common case of the rotor topics: a message that matches is read by one struct call
    and one tuple comparison; any other goes through the general reader.
    """

    def __init__(self, frame_id, names):
        fmt = '<iI' + _str_fmt(frame_id, 8)
        offset = 8 + _str_size(frame_id, 8)
        fmt, offset = fmt + f'{-offset % 4}xI', offset + -offset % 4 + 4     # name count
        for name in names:
            fmt += _str_fmt(name, offset)
            offset += _str_size(name, offset)
        fmt, offset = fmt + f'{-offset % 4}xII', offset + -offset % 4 + 8    # position, velocity
        n = len(names)
        fmt += f'{-offset % 8}x{n}dI' if n else 'I'
        self.struct = struct.Struct(fmt)
        expected = [len(frame_id.encode()) + 1, frame_id.encode() + b'\x00', n]
        for name in names:
            expected += [len(name.encode()) + 1, name.encode() + b'\x00']
        self.expected = tuple(expected) + (0, n)
        self.split = len(self.expected) + 2
        self.frame_id, self.names, self.n = frame_id, list(names), n

    def read(self, buf):
        """Return the fields, or None if ``buf`` (without the header) is another layout."""
        if len(buf) < self.struct.size:
            return None
        v = self.struct.unpack_from(buf, 0)
        if v[2:self.split] != self.expected or v[-1] != 0:
            return None
        return (v[0], v[1], self.frame_id, list(self.names), (), v[self.split:-1], ())


def _str_size(text, offset):
    """Bytes of a CDR string at payload ``offset``: alignment padding, length, bytes + NUL."""
    return -offset % 4 + 4 + len(text.encode()) + 1


def _str_fmt(text, offset):
    return f'{-offset % 4}xI{len(text.encode()) + 1}s'


def read_joint_state(data, layout=None):
    """Return (sec, nanosec, frame_id, names, position, velocity, effort) of a JointState.

    ``layout`` (a :class:`JointStateLayout`): the usual layout of the topic, tried first.
    """
    if layout is not None and data[:2] == HEADER[:2]:
        fields = layout.read(memoryview(data)[_HEADER_LEN:])
        if fields is not None:
            return fields
    c = _Cursor(data, 'sensor_msgs/JointState')
    sec, nanosec, frame_id = c.header()
    names = [c.string(f'name[{i}]') for i in range(c.u32('name'))]
    return (sec, nanosec, frame_id, names, c.doubles('position'), c.doubles('velocity'),
            c.doubles('effort'))


class Stamp(NamedTuple):
    """builtin_interfaces/Time as read from CDR (the message's attribute names)."""

    sec: int
    nanosec: int


class Header(NamedTuple):
    """std_msgs/Header as read from CDR."""

    stamp: Stamp
    frame_id: str


class KeyValue(NamedTuple):
    """diagnostic_msgs/KeyValue as read from CDR."""

    key: str
    value: str


class DiagnosticStatus(NamedTuple):
    """diagnostic_msgs/DiagnosticStatus as read from CDR (``level`` as one byte, as rclpy)."""

    level: bytes
    name: str
    message: str
    hardware_id: str
    values: list


class DiagnosticArray(NamedTuple):
    """diagnostic_msgs/DiagnosticArray as read from CDR: reads like the message object."""

    header: Header
    status: list


def read_diagnostic_array(data):
    """Return a :class:`DiagnosticArray` view (the message's fields, read only)."""
    c = _Cursor(data, 'diagnostic_msgs/DiagnosticArray')
    sec, nanosec, frame_id = c.header()
    statuses = []
    for i in range(c.u32('status')):
        c.need(1, f'status[{i}].level')
        level = bytes(c.buf[c.pos:c.pos + 1])
        c.pos += 1
        name, message, hardware = (c.string(f'status[{i}].{f}')
                                   for f in ('name', 'message', 'hardware_id'))
        values = [KeyValue(c.string(f'status[{i}].values[{k}].key'),
                           c.string(f'status[{i}].values[{k}].value'))
                  for k in range(c.u32(f'status[{i}].values'))]
        statuses.append(DiagnosticStatus(level, name, message, hardware, values))
    return DiagnosticArray(Header(Stamp(sec, nanosec), frame_id), statuses)


class Vector3(NamedTuple):
    """geometry_msgs/Vector3 as read from CDR."""

    x: float
    y: float
    z: float


class Quaternion(NamedTuple):
    """geometry_msgs/Quaternion as read from CDR."""

    x: float
    y: float
    z: float
    w: float


class Transform(NamedTuple):
    """geometry_msgs/Transform as read from CDR."""

    translation: Vector3
    rotation: Quaternion


class Twist(NamedTuple):
    """geometry_msgs/Twist as read from CDR."""

    linear: Vector3
    angular: Vector3


class TrajectoryPoint(NamedTuple):
    """trajectory_msgs/MultiDOFJointTrajectoryPoint as read from CDR."""

    transforms: list
    velocities: list
    accelerations: list
    time_from_start: Stamp


class MultiDOFJointTrajectory(NamedTuple):
    """trajectory_msgs/MultiDOFJointTrajectory as read from CDR: reads like the message."""

    header: Header
    joint_names: list
    points: list


_D7 = struct.Struct('<7d')
_D6 = struct.Struct('<6d')


def read_multi_dof_trajectory(data):
    """Return a :class:`MultiDOFJointTrajectory` view (the message's fields, read only)."""
    c = _Cursor(data, 'trajectory_msgs/MultiDOFJointTrajectory')
    sec, nanosec, frame_id = c.header()
    names = [c.string(f'joint_names[{i}]') for i in range(c.u32('joint_names'))]
    points = []
    for i in range(c.u32('points')):
        transforms = []
        for k in range(c.u32(f'points[{i}].transforms')):
            v = c.unpack(_D7, 8, f'points[{i}].transforms[{k}]')
            transforms.append(Transform(Vector3(*v[:3]), Quaternion(*v[3:])))
        twists = []
        for what in ('velocities', 'accelerations'):
            items = []
            for k in range(c.u32(f'points[{i}].{what}')):
                v = c.unpack(_D6, 8, f'points[{i}].{what}[{k}]')
                items.append(Twist(Vector3(*v[:3]), Vector3(*v[3:])))
            twists.append(items)
        points.append(TrajectoryPoint(transforms, twists[0], twists[1],
                                      Stamp(*c.unpack(_STAMP, 4, f'points[{i}].time_from_start'))))
    return MultiDOFJointTrajectory(Header(Stamp(sec, nanosec), frame_id), names, points)


def read_clock(data):
    """Return (sec, nanosec) of a rosgraph_msgs/Clock."""
    return _Cursor(data, 'rosgraph_msgs/Clock').unpack(_CLOCK, 4, 'clock')


# -- writing ---------------------------------------------------------------------------------

def _string(text):
    raw = text.encode('utf-8') + b'\x00'
    return _U32.pack(len(raw)) + raw


def _pad(out, size):
    """Zero bytes that align ``len(out)`` (payload offset: without the header) to ``size``."""
    return b'\x00' * (-(len(out) - _HEADER_LEN) % size)


class _Prefix:
    """The bytes of a stamped header with a fixed frame id (and child frame id), cached."""

    def __init__(self, *frame_ids):
        self.tail = b''.join(_string(f) for f in frame_ids[:1])
        self.frames = frame_ids[1:]

    def bytes(self, sec, nanosec):
        out = HEADER + _STAMP.pack(sec, nanosec) + self.tail
        for frame in self.frames:
            out += _pad(out, 4) + _string(frame)
        return out


_PREFIXES = {}


def _prefix(*frame_ids):
    prefix = _PREFIXES.get(frame_ids)
    if prefix is None:
        prefix = _PREFIXES[frame_ids] = _Prefix(*frame_ids)
    return prefix


def write_imu(sec, nanosec, frame_id, gyro_xyz, accel_xyz):
    """Return the CDR bytes of a sensor_msgs/Imu with no orientation (covariance[0] = -1).

    Orientation (0, 0, 0, 1), every other covariance 0, as ``convert.imu_to_msg`` builds it.
    """
    out = _prefix(frame_id).bytes(sec, nanosec)
    out += _pad(out, 8)
    return out + _IMU.pack(0.0, 0.0, 0.0, 1.0, -1.0, *_ZEROS9[1:], *gyro_xyz, *_ZEROS9,
                           *accel_xyz, *_ZEROS9)


def write_odometry(sec, nanosec, frame_id, child_frame_id, position_xyz, orientation_xyzw,
                   linear_xyz, angular_xyz):
    """Return the CDR bytes of a nav_msgs/Odometry with zero covariances."""
    out = _prefix(frame_id, child_frame_id).bytes(sec, nanosec)
    out += _pad(out, 8)
    return out + _ODOM.pack(*position_xyz, *orientation_xyzw, *_ZEROS36, *linear_xyz,
                            *angular_xyz, *_ZEROS36)


def write_joint_state(sec, nanosec, frame_id, names, velocity):
    """Return the CDR bytes of a sensor_msgs/JointState with names and velocities only."""
    out = _prefix(frame_id).bytes(sec, nanosec)
    out += _pad(out, 4) + _U32.pack(len(names))
    for name in names:
        out += _pad(out, 4) + _string(name)
    out += _pad(out, 4) + _U32.pack(0)                   # position: empty
    out += _U32.pack(len(velocity))
    if velocity:
        out += _pad(out, 8) + struct.pack(f'<{len(velocity)}d', *velocity)
    out += _pad(out, 4) + _U32.pack(0)                   # effort: empty
    return out


def write_diagnostic_array(sec, nanosec, frame_id, statuses):
    """Return the CDR bytes of a DiagnosticArray.

    ``statuses``: (level int 0-255, name, message, hardware_id, [(key, value), ...]) each.
    """
    out = _prefix(frame_id).bytes(sec, nanosec)
    out += _pad(out, 4) + _U32.pack(len(statuses))
    for level, name, message, hardware, values in statuses:
        out += _pad(out, 4) + bytes([int(level)])
        for text in (name, message, hardware):
            out += _pad(out, 4) + _string(text)
        out += _pad(out, 4) + _U32.pack(len(values))
        for key, value in values:
            out += _pad(out, 4) + _string(key)
            out += _pad(out, 4) + _string(value)
    return out


def write_setpoint_trajectory(sec, nanosec, frame_id, joint_name, position_xyz, velocity_xyz):
    """Return the CDR bytes of a one-point, one-joint MultiDOFJointTrajectory.

    transforms[0] = (position, identity rotation), velocities[0].linear = velocity (angular
    0), no accelerations, time_from_start 0: what ``convert.setpoint_to_msg`` builds.
    """
    out = _prefix(frame_id).bytes(sec, nanosec)
    out += _pad(out, 4) + _U32.pack(1)
    out += _pad(out, 4) + _string(joint_name)
    out += _pad(out, 4) + _U32.pack(1) + _U32.pack(1)        # one point, one transform
    out += _pad(out, 8) + _D7.pack(*position_xyz, 0.0, 0.0, 0.0, 1.0)
    out += _U32.pack(1)                                      # one velocity
    out += _pad(out, 8) + _D6.pack(*velocity_xyz, 0.0, 0.0, 0.0)
    return out + _U32.pack(0) + _STAMP.pack(0, 0)            # no acceleration, t = 0


def write_clock(sec, nanosec):
    """Return the CDR bytes of a rosgraph_msgs/Clock."""
    return HEADER + _CLOCK.pack(sec, nanosec)


__all__ = ['CdrError', 'DiagnosticArray', 'DiagnosticStatus', 'HEADER', 'Header', 'KeyValue',
           'MultiDOFJointTrajectory', 'Quaternion', 'Stamp', 'Transform', 'TrajectoryPoint',
           'Twist', 'Vector3', 'JointStateLayout', 'read_clock', 'read_diagnostic_array',
           'read_imu', 'read_joint_state', 'read_multi_dof_trajectory', 'read_odometry',
           'write_clock', 'write_diagnostic_array', 'write_imu', 'write_joint_state',
           'write_odometry', 'write_setpoint_trajectory']
