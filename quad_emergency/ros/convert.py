"""Convert core samples (core.signals) to ROS 2 messages and back, topic by topic.

:func:`to_msg` and :func:`from_msg` dispatch on the contract table (core.topics); the per-type
functions below do the work. Conventions at this boundary:

* quaternions: core (w, x, y, z), ROS (x, y, z, w);
* Odometry twist in the child (body) frame (REP-105): ``twist.linear = R^T vel_w``;
* Imu linear_acceleration is the specific force, +g on z at rest (REP-145), and the message
  carries no orientation (``orientation_covariance[0] = -1``);
* stamps are :class:`builtin_interfaces.msg.Time`, exact to the nanosecond
  (:func:`time_to_msg`, :func:`time_from_msg`);
* frame ids come from a :class:`Frames` (node parameters ``map_frame``, ``base_frame``);
* a sample time a message does not carry (GuidanceState, the answer time of a LandingSpot or
  Path) is the receive time ``t`` the caller passes (0 by default).

Every ``*_from_msg`` validates what it reads and raises :class:`MessageError` (a
:class:`~quad_emergency.core.signals.InvalidSample`, a ValueError) naming the topic, the field
and the value: NaN/inf, a non-unit quaternion, a wrong frame id, unknown, missing or duplicate
rotor names or a wrong number of speeds in a JointState, a malformed DiagnosticArray, an empty
path. :class:`StampCheck` adds the checks that need a clock and a history: stamps from the
past (older than the topic's newest) or the far future (ahead of the receiver's clock).
"""

import array
from dataclasses import dataclass
import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Transform, Twist, Vector3
from nav_msgs.msg import OccupancyGrid, Odometry, Path
import numpy as np
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import BatteryState, Imu, JointState
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from ..core import signals, topics
from ..core.rotation import quat_to_rotmat
from . import cdr

#: Joint names of the four rotors in sensor_msgs/JointState, rotor i at index i - 1.
ROTOR_NAMES = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')
_ROTOR_NAME_LIST = list(ROTOR_NAMES)
_ROTOR_LAYOUT = cdr.JointStateLayout('', ROTOR_NAMES)    # what the nodes publish: one unpack
#: Largest accepted | |q| - 1 | of a quaternion in a message.
QUAT_NORM_TOLERANCE = 1e-3
#: DiagnosticStatus names of the FaultStatus and TrimStatus arrays.
FAULT_STATUS_NAME = 'rotor_failure'
TRIM_STATUS_NAME = 'relaxed_hover'
#: OccupancyGrid values of the GVD grid.
GRID_BLOCKED, GRID_GVD, GRID_FREE = 100, 0, 50
SECONDS_PER_HOUR = 3600.0
_NS = 1_000_000_000


class MessageError(signals.InvalidSample):
    """A received message is invalid; ``topic``, ``field`` and ``value`` say where and what."""


@dataclass(frozen=True)
class Frames:
    """Frame ids of the messages: the world ENU frame and the body FLU frame."""

    map: str = 'map'
    base: str = 'base_link'

    def resolve(self, contract_frame):
        """Return the frame id used for a contract frame name ('map', 'base_link' or '')."""
        return {'map': self.map, 'base_link': self.base}.get(contract_frame, contract_frame)


DEFAULT_FRAMES = Frames()


# -- time ------------------------------------------------------------------------------------

def stamp_parts(t):
    """Return (sec, nanosec) of ``t`` [s], rounded to the nearest nanosecond."""
    t = float(t)
    if not math.isfinite(t):
        raise ValueError(f'cannot stamp a message with t = {t!r}')
    sec = math.floor(t)
    nanosec = round((t - sec) * _NS)   # t - floor(t) is exact
    if nanosec == _NS:
        sec, nanosec = sec + 1, 0
    return int(sec), int(nanosec)


def time_to_msg(t):
    """Return the builtin_interfaces/Time of ``t`` [s], rounded to the nearest nanosecond."""
    sec, nanosec = stamp_parts(t)
    return Time(sec=sec, nanosec=nanosec)


def seconds(sec, nanosec):
    """Return the seconds [s] of a stamp (the double nearest sec + ns)."""
    return (sec * _NS + nanosec) / _NS   # one rounding: exact int / 1e9


def time_from_msg(stamp):
    """Return the seconds [s] of a builtin_interfaces/Time (the double nearest sec + ns)."""
    return seconds(stamp.sec, stamp.nanosec)


def clock_to_msg(t):
    """Return the rosgraph_msgs/Clock of simulated time ``t`` [s]."""
    return Clock(clock=time_to_msg(t))


def clock_from_msg(msg, topic=topics.CLOCK):
    """Return the time [s] a rosgraph_msgs/Clock carries."""
    return _Reader(topic).stamp('clock', msg.clock)


def clock_to_wire(t):
    """Return the CDR bytes of the rosgraph_msgs/Clock of ``t`` [s] (see :mod:`.cdr`)."""
    return cdr.write_clock(*stamp_parts(t))


def clock_from_wire(data, topic=topics.CLOCK):
    """Return the time [s] of a rosgraph_msgs/Clock in CDR bytes."""
    return _Reader(topic).stamp_parts('clock', *_read(topic, cdr.read_clock, data))


# -- validation ------------------------------------------------------------------------------

class _Reader:
    """Read message fields for ``topic``, raising :class:`MessageError` on a bad value."""

    def __init__(self, topic):
        self.topic = topic

    def fail(self, field, value, problem):
        raise MessageError(self.topic, field, value, problem)

    def real(self, field, value, finite=True):
        value = float(value)
        if finite and not math.isfinite(value):
            self.fail(field, value, 'must be finite')
        return value

    def vector(self, field, values, finite=True):
        if finite and not all(map(math.isfinite, values)):   # Python floats: cheaper than numpy
            self.fail(field, [float(v) for v in values], 'must be finite')
        return np.array(values, dtype=float)

    def xyz(self, field, v):
        return self.vector(field, (v.x, v.y, v.z))

    def quat_wxyz(self, field, q):
        return self.quat_xyzw(field, (q.x, q.y, q.z, q.w))

    def quat_xyzw(self, field, xyzw):
        """Return the unit quaternion (w, x, y, z) of message components (x, y, z, w)."""
        x, y, z, w = xyzw
        out = self.vector(field, (w, x, y, z))
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
            self.fail(field, [x, y, z, w],
                      f'not a unit quaternion (|q| = {norm:.6g}, order x, y, z, w)')
        return out

    def stamp(self, field, stamp):
        return self.stamp_parts(field, stamp.sec, stamp.nanosec)

    def stamp_parts(self, field, sec, nanosec):
        if not 0 <= nanosec < _NS:
            self.fail(f'{field}.nanosec', nanosec, f'must be in [0, {_NS})')
        return seconds(sec, nanosec)

    def frame(self, field, got, expected):
        if got != expected:
            self.fail(field, got, f'expected frame {expected!r}, got {got!r}')

    def header(self, header, expected_frame):
        return self.header_parts(header.stamp.sec, header.stamp.nanosec, header.frame_id,
                                 expected_frame)

    def header_parts(self, sec, nanosec, frame_id, expected_frame):
        if expected_frame:
            self.frame('header.frame_id', frame_id, expected_frame)
        return self.stamp_parts('header.stamp', sec, nanosec)

    def count(self, field, items, expected):
        if len(items) != expected:
            self.fail(field, f'{len(items)} items', f'expected exactly {expected}')


def _read(topic, reader, data):
    """Return ``reader(data)`` (a :mod:`.cdr` reader); a malformed buffer is a MessageError."""
    try:
        return reader(data)
    except cdr.CdrError as exc:
        raise MessageError(topic, 'message', f'{len(data)} bytes', str(exc)) from None


def header_stamp(msg):
    """Return the header stamp [s] of a message or of its CDR bytes, or None if unreadable.

    For a message type that begins with a std_msgs/Header (on the wire: right after the
    encapsulation, :func:`.cdr.read_stamp`); a node asks a component whether it
    :meth:`~quad_emergency.core.graph.Component.wants` a sample before reading the rest.
    """
    if isinstance(msg, (bytes, bytearray, memoryview)):
        parts = cdr.read_stamp(msg)
        return None if parts is None else seconds(*parts)
    return StampCheck.stamp(msg)


class StampCheck:
    """Reject messages stamped too far in the past or the future; keep each topic's newest.

    * the past: a message of a sensor or command topic (best effort or reliable volatile
      streams) stamped more than ``max_age`` [s] before the newest accepted on its topic (a
      stale, replayed or reordered message). Latched and event topics are exempt: their stamp
      names the event (a plan request re-delivered to a restarted node is legitimately old).
    * the future: any stamped message more than ``max_lead`` [s] after the receiver's clock
      ``t`` (None: the clock does not run yet, as with ``use_sim_time`` before /clock).

    0 disables a check. Call :meth:`check` with the message's stamp (:meth:`stamp` of a
    message; the sample's ``t`` for CDR bytes of a raw topic, whose samples are stamped with
    their header) before acting on it, and :meth:`accepted` once it is taken.
    """

    max_age = 1.0       # [s] default
    max_lead = 1.0      # [s] default

    def __init__(self, max_age=max_age, max_lead=max_lead):
        self.max_age, self.max_lead = float(max_age), float(max_lead)
        self.newest = {}                 # topic -> newest accepted stamp [s]

    @staticmethod
    def stamp(msg):
        """Return the header stamp [s] of a message, or None for a message without one."""
        header = getattr(msg, 'header', None)
        return None if header is None else time_from_msg(header.stamp)

    def check(self, topic_name, stamp, t):
        """Raise :class:`MessageError` if ``stamp`` [s] (None: none) is stale or ahead of ``t``."""
        if stamp is None:
            return
        if self.max_lead and t is not None and stamp > t + self.max_lead:
            raise MessageError(topic_name, 'header.stamp', stamp,
                               f'{stamp - t:.3f} s after the receiver\'s clock ({t:.3f} s; '
                               f'max_stamp_lead {self.max_lead:g} s)')
        if self.stale(topic_name, stamp):
            newest = self.newest[topic_name]
            raise MessageError(topic_name, 'header.stamp', stamp,
                               f'{newest - stamp:.3f} s before the newest on the topic '
                               f'({newest:.3f} s; max_stamp_age {self.max_age:g} s)')

    def stale(self, topic_name, stamp):
        """Return True if ``stamp`` [s] is more than ``max_age`` before the topic's newest."""
        newest = self.newest.get(topic_name)
        return bool(self.max_age and newest is not None and stamp < newest - self.max_age
                    and topics.topic(topic_name).qos in (topics.SENSOR, topics.COMMAND))

    def accepted(self, topic_name, stamp):
        """Record the stamp [s] (None: none) of a message that was taken."""
        if stamp is not None and stamp > self.newest.get(topic_name, -math.inf):
            self.newest[topic_name] = stamp


def _floats(values, n):
    """Return ``values`` as a tuple of ``n`` Python floats (ValueError naming a wrong length)."""
    out = tuple(map(float, values))
    if len(out) != n:
        raise ValueError(f'expected {n} values, got {len(out)}')
    return out


def _vector3(values):
    x, y, z = (float(v) for v in values)
    return Vector3(x=x, y=y, z=z)


def _point(values):
    x, y, z = (float(v) for v in values)
    return Point(x=x, y=y, z=z)


def _quat_msg(q_wxyz):
    w, x, y, z = (float(v) for v in q_wxyz)
    return Quaternion(x=x, y=y, z=z, w=w)


def _header(msg, t, frame_id):
    msg.header.stamp = time_to_msg(t)
    msg.header.frame_id = frame_id
    return msg


def _pose_stamped(t, position_w, frame_id):
    """Return a PoseStamped at ``position_w`` [m] with the identity orientation."""
    return _header(PoseStamped(pose=Pose(position=_point(position_w))), t, frame_id)


# -- sensor streams --------------------------------------------------------------------------

def imu_to_msg(sample, frames=DEFAULT_FRAMES):
    """Return the sensor_msgs/Imu of an ImuSample (no orientation: covariance[0] = -1)."""
    msg = _header(Imu(angular_velocity=_vector3(sample.gyro_b),
                      linear_acceleration=_vector3(sample.accel_b)), sample.t, frames.base)
    msg.orientation_covariance[0] = -1.0
    return msg


def imu_to_wire(sample, frames=DEFAULT_FRAMES):
    """Return the CDR bytes of :func:`imu_to_msg` (see :mod:`.cdr`)."""
    return cdr.write_imu(*stamp_parts(sample.t), frames.base, _floats(sample.gyro_b, 3),
                         _floats(sample.accel_b, 3))


def _imu_sample(r, frames, sec, nanosec, frame_id, gyro, accel):
    t = r.header_parts(sec, nanosec, frame_id, frames.base)
    return signals.ImuSample(t=t, gyro_b=r.vector('angular_velocity', gyro),
                             accel_b=r.vector('linear_acceleration', accel))


def imu_from_msg(msg, frames=DEFAULT_FRAMES, topic=topics.IMU):
    """Return the ImuSample of a sensor_msgs/Imu in ``frames.base`` (REP-145 specific force)."""
    h, w, a = msg.header, msg.angular_velocity, msg.linear_acceleration
    return _imu_sample(_Reader(topic), frames, h.stamp.sec, h.stamp.nanosec, h.frame_id,
                       (w.x, w.y, w.z), (a.x, a.y, a.z))


def imu_from_wire(data, frames=DEFAULT_FRAMES, topic=topics.IMU):
    """Return the ImuSample of a sensor_msgs/Imu in CDR bytes (checks of :func:`imu_from_msg`)."""
    return _imu_sample(_Reader(topic), frames, *_read(topic, cdr.read_imu, data))


def _body_velocity(sample):
    """Return an OdometrySample's velocity in the body frame [m/s] (REP-105 twist.linear)."""
    return quat_to_rotmat(sample.quat_wxyz).T @ np.asarray(sample.vel_w, dtype=float)


def odometry_to_msg(sample, frames=DEFAULT_FRAMES):
    """Return the nav_msgs/Odometry of an OdometrySample; twist in the body frame (REP-105)."""
    vel_b = _body_velocity(sample)
    msg = _header(Odometry(child_frame_id=frames.base), sample.t, frames.map)
    msg.pose.pose = Pose(position=_point(sample.pos_w), orientation=_quat_msg(sample.quat_wxyz))
    msg.twist.twist = Twist(linear=_vector3(vel_b), angular=_vector3(sample.omega_b))
    return msg


def odometry_to_wire(sample, frames=DEFAULT_FRAMES):
    """Return the CDR bytes of :func:`odometry_to_msg` (see :mod:`.cdr`)."""
    w, x, y, z = _floats(sample.quat_wxyz, 4)
    return cdr.write_odometry(*stamp_parts(sample.t), frames.map, frames.base,
                              _floats(sample.pos_w, 3), (x, y, z, w),
                              _floats(_body_velocity(sample), 3),
                              _floats(sample.omega_b, 3))


def _odometry_sample(r, frames, sec, nanosec, frame_id, child, position, q_xyzw, linear,
                     angular):
    t = r.header_parts(sec, nanosec, frame_id, frames.map)
    r.frame('child_frame_id', child, frames.base)
    quat_wxyz = r.quat_xyzw('pose.pose.orientation', q_xyzw)
    vel_b = r.vector('twist.twist.linear', linear)
    return signals.OdometrySample(
        t=t, pos_w=r.vector('pose.pose.position', position),
        vel_w=quat_to_rotmat(quat_wxyz) @ vel_b, quat_wxyz=quat_wxyz,
        omega_b=r.vector('twist.twist.angular', angular))


def odometry_from_msg(msg, frames=DEFAULT_FRAMES, topic=topics.ODOM):
    """Return the OdometrySample of a nav_msgs/Odometry (vel_w = R twist.linear)."""
    h, pose, twist = msg.header, msg.pose.pose, msg.twist.twist
    p, q, v, w = pose.position, pose.orientation, twist.linear, twist.angular
    return _odometry_sample(_Reader(topic), frames, h.stamp.sec, h.stamp.nanosec, h.frame_id,
                            msg.child_frame_id, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w),
                            (v.x, v.y, v.z), (w.x, w.y, w.z))


def odometry_from_wire(data, frames=DEFAULT_FRAMES, topic=topics.ODOM):
    """Return the OdometrySample of a nav_msgs/Odometry in CDR bytes."""
    return _odometry_sample(_Reader(topic), frames, *_read(topic, cdr.read_odometry, data))


def _rotor_speed_values(sample):
    """Return the four speeds [rad/s] of RotorSpeeds as floats (ValueError for another count)."""
    speeds = tuple(map(float, sample.speeds))
    if len(speeds) != len(ROTOR_NAMES):
        raise ValueError(f'expected {len(ROTOR_NAMES)} rotor speeds, got {len(speeds)}')
    return speeds


def rotor_speeds_to_msg(sample):
    """Return the sensor_msgs/JointState of RotorSpeeds (velocity [rad/s] of rotor_1..4)."""
    return _header(JointState(name=list(ROTOR_NAMES), velocity=list(_rotor_speed_values(sample))),
                   sample.t, '')


def rotor_speeds_to_wire(sample):
    """Return the CDR bytes of :func:`rotor_speeds_to_msg` (see :mod:`.cdr`)."""
    return cdr.write_joint_state(*stamp_parts(sample.t), '', ROTOR_NAMES,
                                 _rotor_speed_values(sample))


def _rotor_speeds_sample(r, sec, nanosec, frame_id, names, velocity):
    t = r.header_parts(sec, nanosec, frame_id, '')
    unknown = [n for n in names if n not in ROTOR_NAMES]
    if unknown:
        r.fail('name', unknown, f'unknown joint name(s); expected {", ".join(ROTOR_NAMES)}')
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        r.fail('name', duplicates, 'duplicate joint name(s)')
    r.count('name', names, len(ROTOR_NAMES))
    r.count('velocity', velocity, len(ROTOR_NAMES))
    velocity = r.vector('velocity', velocity)
    if names != _ROTOR_NAME_LIST:
        velocity = velocity[[names.index(n) for n in ROTOR_NAMES]]
    return signals.RotorSpeeds(t=t, speeds=velocity)


def rotor_speeds_from_msg(msg, topic=topics.ROTOR_SPEEDS):
    """Return the RotorSpeeds of a JointState naming rotor_1..rotor_4 once each, any order."""
    h = msg.header
    return _rotor_speeds_sample(_Reader(topic), h.stamp.sec, h.stamp.nanosec, h.frame_id,
                                list(msg.name), msg.velocity)


def rotor_speeds_from_wire(data, topic=topics.ROTOR_SPEEDS):
    """Return the RotorSpeeds of a sensor_msgs/JointState in CDR bytes."""
    sec, nanosec, frame_id, names, _, velocity, _ = _read(
        topic, lambda d: cdr.read_joint_state(d, _ROTOR_LAYOUT), data)
    return _rotor_speeds_sample(_Reader(topic), sec, nanosec, frame_id, names, velocity)


def battery_to_msg(sample):
    """Return the sensor_msgs/BatteryState of a BatterySample.

    charge and capacity [Ah] are energy / (3600 voltage); percentage = energy / capacity in
    [0, 1]; current = -power / voltage [A] (the message's sign: negative when discharging).
    BatteryState fields are float32: a round trip keeps about 7 significant digits.
    """
    voltage = float(sample.voltage)
    if not voltage > 0.0:
        raise ValueError(f'battery voltage must be > 0 V to convert energy to charge, '
                         f'got {voltage!r}')
    ah = SECONDS_PER_HOUR * voltage
    return _header(BatteryState(
        voltage=voltage, current=-float(sample.power) / voltage,
        charge=float(sample.energy) / ah, capacity=float(sample.capacity) / ah,
        design_capacity=float(sample.capacity) / ah,
        percentage=float(sample.energy) / float(sample.capacity), temperature=math.nan,
        present=True), sample.t, '')


def battery_from_msg(msg, topic=topics.BATTERY):
    """Return the BatterySample of a sensor_msgs/BatteryState (energy = 3600 V charge [J])."""
    r = _Reader(topic)
    t = r.header(msg.header, '')
    voltage = r.real('voltage', msg.voltage)
    if voltage <= 0.0:
        r.fail('voltage', voltage, 'must be > 0 V')
    ah = SECONDS_PER_HOUR * voltage
    return signals.BatterySample(t=t, energy=r.real('charge', msg.charge) * ah,
                                 capacity=r.real('capacity', msg.capacity) * ah,
                                 voltage=voltage, power=-r.real('current', msg.current) * voltage)


# -- guidance and planning -------------------------------------------------------------------

def setpoint_to_msg(sample, frames=DEFAULT_FRAMES):
    """Return the trajectory_msgs/MultiDOFJointTrajectory of a Setpoint.

    MultiDOFJointTrajectory is the standard message for a multi-DOF setpoint with a velocity
    feed-forward, and the one MAVROS (``setpoint_trajectory``) and the PX4-ROS bridges take
    for trajectory setpoints. One point, one joint (``frames.base``): transforms[0].translation
    = pos_w [m], velocities[0].linear = vel_w [m/s], both world ENU (header.frame_id =
    ``frames.map``); time_from_start 0 (the setpoint holds from the stamp).
    """
    point = MultiDOFJointTrajectoryPoint(
        transforms=[Transform(translation=_vector3(sample.pos_w), rotation=Quaternion())],
        velocities=[Twist(linear=_vector3(sample.vel_w))])
    msg = MultiDOFJointTrajectory(joint_names=[frames.base], points=[point])
    return _header(msg, sample.t, frames.map)


def setpoint_to_wire(sample, frames=DEFAULT_FRAMES):
    """Return the CDR bytes of :func:`setpoint_to_msg` (see :mod:`.cdr`)."""
    return cdr.write_setpoint_trajectory(*stamp_parts(sample.t), frames.map, frames.base,
                                         _floats(sample.pos_w, 3), _floats(sample.vel_w, 3))


def setpoint_from_wire(data, frames=DEFAULT_FRAMES, topic=topics.SETPOINT):
    """Return the Setpoint of a MultiDOFJointTrajectory in CDR bytes (the message's checks)."""
    return setpoint_from_msg(_read(topic, cdr.read_multi_dof_trajectory, data), frames, topic)


def setpoint_from_msg(msg, frames=DEFAULT_FRAMES, topic=topics.SETPOINT):
    """Return the Setpoint of a one-point, one-joint MultiDOFJointTrajectory."""
    r = _Reader(topic)
    t = r.header(msg.header, frames.map)
    if list(msg.joint_names) != [frames.base]:
        r.fail('joint_names', list(msg.joint_names), f'expected [{frames.base!r}]')
    r.count('points', msg.points, 1)
    point = msg.points[0]
    r.count('points[0].transforms', point.transforms, 1)
    r.count('points[0].velocities', point.velocities, 1)
    r.quat_wxyz('points[0].transforms[0].rotation', point.transforms[0].rotation)
    return signals.Setpoint(
        t=t, pos_w=r.xyz('points[0].transforms[0].translation', point.transforms[0].translation),
        vel_w=r.xyz('points[0].velocities[0].linear', point.velocities[0].linear))


def plan_request_to_msg(sample, frames=DEFAULT_FRAMES):
    """Return the geometry_msgs/PoseStamped of a PlanRequest (stamp = request time t)."""
    return _pose_stamped(sample.t, sample.start_w, frames.map)


def plan_request_from_msg(msg, frames=DEFAULT_FRAMES, topic=topics.PLAN_REQUEST):
    """Return the PlanRequest of a geometry_msgs/PoseStamped."""
    t, position_w = _pose_from_msg(_Reader(topic), msg, frames, '')
    return signals.PlanRequest(t=t, start_w=position_w)


def landing_spot_to_msg(sample, frames=DEFAULT_FRAMES):
    """Return the PoseStamped of a LandingSpotSample (stamp = request_t).

    clearance, cost and horizon are not carried (the ComponentStatus answering the same
    request carries them as values if a subscriber needs them).
    """
    return _pose_stamped(sample.request_t, sample.spot_w, frames.map)


def landing_spot_from_msg(msg, frames=DEFAULT_FRAMES, topic=topics.LANDING_SPOT, t=0.0):
    """Return the LandingSpotSample of a PoseStamped received at ``t`` [s].

    clearance and cost are NaN and horizon inf (not carried).
    """
    request_t, spot_w = _pose_from_msg(_Reader(topic), msg, frames, '')
    return signals.LandingSpotSample(t=float(t), request_t=request_t, spot_w=spot_w)


def _pose_from_msg(r, msg, frames, prefix):
    """Return (stamp [s], position [m]) of a PoseStamped in ``frames.map``."""
    stamp = r.stamp(f'{prefix}header.stamp', msg.header.stamp)
    r.frame(f'{prefix}header.frame_id', msg.header.frame_id, frames.map)
    r.quat_wxyz(f'{prefix}pose.orientation', msg.pose.orientation)
    return stamp, r.xyz(f'{prefix}pose.position', msg.pose.position)


def path_to_msg(sample, frames=DEFAULT_FRAMES):
    """Return the nav_msgs/Path of a PathSample; header and every pose stamped request_t."""
    msg = _header(Path(), sample.request_t, frames.map)
    msg.poses = [_pose_stamped(sample.request_t, p, frames.map)
                 for p in np.asarray(sample.points, dtype=float).reshape(-1, 3)]
    return msg


def path_from_msg(msg, frames=DEFAULT_FRAMES, topic=topics.PATH, t=0.0):
    """Return the PathSample (points (N, 3) [m]) of a non-empty nav_msgs/Path received at t."""
    r = _Reader(topic)
    request_t = r.header(msg.header, frames.map)
    if not msg.poses:
        r.fail('poses', '0 poses', 'a path needs at least one pose')
    points = np.array([_pose_from_msg(r, pose, frames, f'poses[{i}].')[1]
                       for i, pose in enumerate(msg.poses)])
    return signals.PathSample(t=float(t), request_t=request_t, points=points)


def guidance_state_to_msg(sample):
    """Return the std_msgs/String of a GuidanceState (data = phase; t is not carried)."""
    return String(data=str(sample.phase))


def guidance_state_from_msg(msg, topic=topics.STATE, t=0.0):
    """Return the GuidanceState of a std_msgs/String received at ``t`` [s]."""
    if not msg.data.strip():
        _Reader(topic).fail('data', msg.data, 'expected a guidance phase')
    return signals.GuidanceState(t=float(t), phase=msg.data)


def touchdown_to_msg(sample, frames=DEFAULT_FRAMES):
    """Return the nav_msgs/Odometry of a TouchdownSample.

    Unlike /quad/odom, twist.linear is the velocity in the WORLD frame (child_frame_id =
    ``frames.map``): the contact velocity is scored in world axes and the body attitude at
    contact is not part of the sample. Orientation identity.
    """
    msg = _header(Odometry(child_frame_id=frames.map), sample.t, frames.map)
    msg.pose.pose = Pose(position=_point(sample.pos_w))
    msg.twist.twist = Twist(linear=_vector3(sample.vel_w))
    return msg


def touchdown_from_msg(msg, frames=DEFAULT_FRAMES, topic=topics.TOUCHDOWN):
    """Return the TouchdownSample of a nav_msgs/Odometry with world-frame twist."""
    r = _Reader(topic)
    t = r.header(msg.header, frames.map)
    r.frame('child_frame_id', msg.child_frame_id, frames.map)
    r.quat_wxyz('pose.pose.orientation', msg.pose.pose.orientation)
    return signals.TouchdownSample(t=t, pos_w=r.xyz('pose.pose.position', msg.pose.pose.position),
                                   vel_w=r.xyz('twist.twist.linear', msg.twist.twist.linear))


# -- diagnostics -----------------------------------------------------------------------------

def _real_text(value):
    """Return a float as text that parses back to the same float ('' for None)."""
    return '' if value is None else repr(float(value))


def _rotors_text(rotors):
    return ','.join(str(int(i)) for i in rotors)


def _diagnostic_array(t, name, level, message, values):
    """Return a DiagnosticArray of one DiagnosticStatus with KeyValue ``values``."""
    status = DiagnosticStatus(level=bytes([int(level)]), name=name, message=message,
                              values=[KeyValue(key=str(k), value=str(v))
                                      for k, v in values.items()])
    return _header(DiagnosticArray(status=[status]), t, '')


class _Values:
    """The KeyValue pairs of one DiagnosticStatus, read by key with MessageError on failure."""

    def __init__(self, r, msg, name=None):
        self.r = r
        self.t = r.header(msg.header, '')
        r.count('status', msg.status, 1)
        self.status = msg.status[0]
        if name is not None and self.status.name != name:
            r.fail('status[0].name', self.status.name, f'expected {name!r}')
        level = self.status.level
        self.level = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
        self.items = {}
        for kv in self.status.values:
            if kv.key in self.items:
                r.fail('status[0].values', kv.key, 'duplicate key')
            self.items[kv.key] = kv.value

    def text(self, key):
        if key not in self.items:
            self.r.fail(f'status[0].values[{key}]', None, 'missing key')
        return self.items[key]

    def real(self, key, finite=True, optional=False):
        text = self.text(key)
        if optional and text == '':
            return None
        try:
            value = float(text)
        except ValueError:
            self.r.fail(f'status[0].values[{key}]', text, 'expected a number')
        return self.r.real(f'status[0].values[{key}]', value, finite)

    def reals(self, key, length, finite=True):
        text = self.text(key)
        try:
            values = [float(v) for v in text.split(',')]
        except ValueError:
            self.r.fail(f'status[0].values[{key}]', text, 'expected comma-separated numbers')
        if len(values) != length:
            self.r.fail(f'status[0].values[{key}]', text, f'expected {length} numbers')
        return self.r.vector(f'status[0].values[{key}]', values, finite)

    def rotors(self, key):
        text = self.text(key)
        try:
            rotors = tuple(int(v) for v in text.split(',')) if text else ()
        except ValueError:
            self.r.fail(f'status[0].values[{key}]', text, 'expected rotor numbers like "2,4"')
        if any(not 1 <= i <= len(ROTOR_NAMES) for i in rotors) or len(set(rotors)) < len(rotors):
            self.r.fail(f'status[0].values[{key}]', text, 'expected distinct rotors in 1..4')
        return rotors

    def boolean(self, key):
        text = self.text(key)
        if text not in ('true', 'false'):
            self.r.fail(f'status[0].values[{key}]', text, "expected 'true' or 'false'")
        return text == 'true'


def fault_status_to_msg(sample):
    """Return the DiagnosticArray of a FaultStatus (status 'rotor_failure').

    Level ERROR with a declared failure, else WARN while the IMU is not trusted, else OK.
    """
    return _diagnostic_array(*_fault_parts(sample))


def fault_status_to_wire(sample):
    """Return the CDR bytes of :func:`fault_status_to_msg` (see :mod:`.cdr`)."""
    t, name, level, message, values = _fault_parts(sample)
    return cdr.write_diagnostic_array(*stamp_parts(t), '',
                                      [(level, name, message, '', list(values.items()))])


def fault_status_from_wire(data, topic=topics.FAULT):
    """Return the FaultStatus of a DiagnosticArray in CDR bytes (checks of the message path)."""
    return fault_status_from_msg(_read(topic, cdr.read_diagnostic_array, data), topic)


def _fault_parts(sample):
    """Return (t, status name, level, message, values) of a FaultStatus's DiagnosticArray."""
    if sample.failed_rotors:
        level = signals.ERROR
        message = (f'rotor(s) {_rotors_text(sample.failed_rotors)} failed '
                   f'(confidence {sample.confidence:.3g})')
    elif sample.imu_fault:
        level, message = signals.WARN, f'IMU not trusted: {sample.imu_fault}'
    else:
        level, message = signals.OK, 'no rotor failure'
    return sample.t, FAULT_STATUS_NAME, level, message, {
        'failed_rotors': _rotors_text(sample.failed_rotors),
        'detected_at': _real_text(sample.detected_at),
        'updated_at': _real_text(sample.updated_at),
        'confidence': _real_text(sample.confidence),
        'imu_fault': sample.imu_fault}


def fault_status_from_msg(msg, topic=topics.FAULT):
    """Return the FaultStatus of a DiagnosticArray from :func:`fault_status_to_msg`."""
    v = _Values(_Reader(topic), msg, FAULT_STATUS_NAME)
    return signals.FaultStatus(
        t=v.t, failed_rotors=v.rotors('failed_rotors'), confidence=v.real('confidence'),
        detected_at=v.real('detected_at', optional=True),
        updated_at=v.real('updated_at', optional=True), imu_fault=v.text('imu_fault'))


def trim_status_to_msg(sample):
    """Return the DiagnosticArray of a TrimStatus (status 'relaxed_hover', ERROR if infeasible).

    spin_axis is 'x,y,z' and rotor_speeds 'a,b,c,d', each number as repr (exact round trip).
    """
    if sample.feasible:
        level = signals.OK
        message = (f'relaxed hover without rotor(s) {_rotors_text(sample.failed_rotors)}: '
                   f'yaw rate {sample.yaw_rate:.4g} rad/s, power {sample.power:.4g} W')
    else:
        level, message = signals.ERROR, f'no relaxed hover: {sample.reason}'
    return _diagnostic_array(sample.t, TRIM_STATUS_NAME, level, message, {
        'failed_rotors': _rotors_text(sample.failed_rotors),
        'feasible': 'true' if sample.feasible else 'false',
        'yaw_rate': _real_text(sample.yaw_rate), 'power': _real_text(sample.power),
        'spin_axis': ','.join(_real_text(v) for v in sample.spin_axis_b),
        'rotor_speeds': ','.join(_real_text(v) for v in sample.rotor_speeds),
        'reason': sample.reason})


def trim_status_from_msg(msg, topic=topics.TRIM):
    """Return the TrimStatus of a DiagnosticArray; NaN values are accepted only if infeasible."""
    v = _Values(_Reader(topic), msg, TRIM_STATUS_NAME)
    feasible = v.boolean('feasible')
    return signals.TrimStatus(
        t=v.t, failed_rotors=v.rotors('failed_rotors'), feasible=feasible,
        yaw_rate=v.real('yaw_rate', finite=feasible), power=v.real('power', finite=feasible),
        spin_axis_b=v.reals('spin_axis', 3, finite=feasible),
        rotor_speeds=v.reals('rotor_speeds', len(ROTOR_NAMES), finite=feasible),
        reason=v.text('reason'))


_STATUS_KEYS = ('code', 'request_t')


def component_status_to_msg(sample):
    """Return the DiagnosticArray of a ComponentStatus (status name = source).

    values: code, request_t ('' if None), then the sample's own ``values``.
    """
    clash = sorted(set(sample.values) & set(_STATUS_KEYS))
    if clash:
        raise ValueError(f'ComponentStatus.values must not use the reserved key(s) {clash}')
    return _diagnostic_array(sample.t, sample.source, sample.level, sample.message, {
        'code': sample.code, 'request_t': _real_text(sample.request_t), **sample.values})


def component_status_from_msg(msg, topic=topics.STATUS):
    """Return the ComponentStatus of a DiagnosticArray from :func:`component_status_to_msg`."""
    v = _Values(_Reader(topic), msg)
    if v.level not in (signals.OK, signals.WARN, signals.ERROR):
        v.r.fail('status[0].level', v.level, 'expected OK (0), WARN (1) or ERROR (2)')
    extra = {k: text for k, text in v.items.items() if k not in _STATUS_KEYS}
    return signals.ComponentStatus(
        t=v.t, source=v.status.name, level=v.level, code=v.text('code'),
        message=v.status.message, request_t=v.real('request_t', optional=True), values=extra)


# -- maps (publish only) ---------------------------------------------------------------------

def gvd_to_msg(site_map, frames=DEFAULT_FRAMES, t=0.0):
    """Return the nav_msgs/OccupancyGrid of a core.landing.LandingSiteMap's ground grid.

    Cell (i, j) is node (x[i], y[j]) (row-major from y[0]): 100 blocked, 0 on the GVD, 50
    other landable nodes. ``info.origin`` is the corner of cell (0, 0), half a cell below
    (x[0], y[0]) so that cell centres fall on the nodes, at z = ground_z. The grid has one
    resolution, the x spacing; the y spacing differs from it only by the rounding of the map
    extent to whole cells (at most half a cell over the map).
    """
    hx, hy = site_map.spacing
    grid = np.full(site_map.blocked.shape, GRID_FREE, dtype=np.int8)
    grid[site_map.gvd] = GRID_GVD
    grid[site_map.blocked] = GRID_BLOCKED
    msg = _header(OccupancyGrid(), t, frames.map)
    msg.info.map_load_time = msg.header.stamp
    msg.info.resolution = float(hx)
    msg.info.height, msg.info.width = (int(n) for n in grid.shape)
    msg.info.origin = Pose(position=_point((site_map.x[0] - hx / 2, site_map.y[0] - hy / 2,
                                            site_map.ground_z)))
    msg.data = array.array('b', grid.tobytes())
    return msg


def obstacles_to_msg(obstacle_map, frames=DEFAULT_FRAMES, t=0.0):
    """Return the visualization_msgs/MarkerArray of a core.maps.ObstacleMap.

    A DELETEALL marker first (clears a previous map in RViz), then one CUBE per box (namespace
    'obstacles', id = index, centred, scale = max_w - min_w [m]).
    """
    stamp = time_to_msg(t)
    markers = [Marker(action=Marker.DELETEALL, ns='obstacles')]
    for index, box in enumerate(obstacle_map.obstacles):
        marker = Marker(ns='obstacles', id=index, type=Marker.CUBE, action=Marker.ADD,
                        pose=Pose(position=_point((box.min_w + box.max_w) / 2)),
                        scale=_vector3(box.max_w - box.min_w))
        marker.color.r = marker.color.g = marker.color.b = 0.6
        marker.color.a = 0.8
        markers.append(marker)
    for marker in markers:
        marker.header.stamp, marker.header.frame_id = stamp, frames.map
    return MarkerArray(markers=markers)


def _publish_only(topic):
    def from_msg(msg, frames, t):
        raise NotImplementedError(f'{topic} is publish-only (a visualisation of the map); '
                                  'read the message fields directly')
    return from_msg


# -- dispatch on the contract ----------------------------------------------------------------

@dataclass(frozen=True)
class Converter:
    """How one contract topic converts: message class and the two directions.

    ``to_msg(sample, frames, t)`` and ``from_msg(msg, frames, t)``; ``t`` [s] stamps samples
    without a time (maps) and is the receive time of messages that carry none. The high-rate
    topics also have ``to_wire(sample, frames, t)`` -> CDR bytes and ``from_wire(data, frames,
    t)`` (:mod:`.cdr`): the nodes publish and subscribe those raw (:func:`encode`,
    :func:`decode`, :func:`takes_raw`); the message path stays for everyone else.
    """

    msg_type: type
    to_msg: object
    from_msg: object
    to_wire: object = None
    from_wire: object = None


def _converters():
    T = topics
    table = {
        T.CLOCK: Converter(Clock, lambda s, f, t: clock_to_msg(s),
                           lambda m, f, t: clock_from_msg(m),
                           lambda s, f, t: clock_to_wire(s), lambda d, f, t: clock_from_wire(d)),
        T.IMU: Converter(Imu, lambda s, f, t: imu_to_msg(s, f),
                         lambda m, f, t: imu_from_msg(m, f),
                         lambda s, f, t: imu_to_wire(s, f), lambda d, f, t: imu_from_wire(d, f)),
        T.BATTERY: Converter(BatteryState, lambda s, f, t: battery_to_msg(s),
                             lambda m, f, t: battery_from_msg(m)),
        T.SETPOINT: Converter(MultiDOFJointTrajectory, lambda s, f, t: setpoint_to_msg(s, f),
                              lambda m, f, t: setpoint_from_msg(m, f),
                              lambda s, f, t: setpoint_to_wire(s, f),
                              lambda d, f, t: setpoint_from_wire(d, f)),
        T.FAULT: Converter(DiagnosticArray, lambda s, f, t: fault_status_to_msg(s),
                           lambda m, f, t: fault_status_from_msg(m),
                           lambda s, f, t: fault_status_to_wire(s),
                           lambda d, f, t: fault_status_from_wire(d)),
        T.TRIM: Converter(DiagnosticArray, lambda s, f, t: trim_status_to_msg(s),
                          lambda m, f, t: trim_status_from_msg(m)),
        T.STATUS: Converter(DiagnosticArray, lambda s, f, t: component_status_to_msg(s),
                            lambda m, f, t: component_status_from_msg(m)),
        T.DIAGNOSTICS: Converter(DiagnosticArray, lambda s, f, t: component_status_to_msg(s),
                                 lambda m, f, t: component_status_from_msg(m, T.DIAGNOSTICS)),
        T.PLAN_REQUEST: Converter(PoseStamped, lambda s, f, t: plan_request_to_msg(s, f),
                                  lambda m, f, t: plan_request_from_msg(m, f)),
        T.LANDING_SPOT: Converter(PoseStamped, lambda s, f, t: landing_spot_to_msg(s, f),
                                  lambda m, f, t: landing_spot_from_msg(m, f, t=t)),
        T.PATH: Converter(Path, lambda s, f, t: path_to_msg(s, f),
                          lambda m, f, t: path_from_msg(m, f, t=t)),
        T.STATE: Converter(String, lambda s, f, t: guidance_state_to_msg(s),
                           lambda m, f, t: guidance_state_from_msg(m, t=t)),
        T.TOUCHDOWN: Converter(Odometry, lambda s, f, t: touchdown_to_msg(s, f),
                               lambda m, f, t: touchdown_from_msg(m, f)),
        T.GVD: Converter(OccupancyGrid, gvd_to_msg, _publish_only(T.GVD)),
        T.OBSTACLES: Converter(MarkerArray, obstacles_to_msg, _publish_only(T.OBSTACLES)),
    }
    # Topics sharing a type differ in the topic their errors name.
    for name in (T.ODOM, T.TRUTH):
        table[name] = Converter(Odometry, lambda s, f, t: odometry_to_msg(s, f),
                                lambda m, f, t, n=name: odometry_from_msg(m, f, topic=n),
                                lambda s, f, t: odometry_to_wire(s, f),
                                lambda d, f, t, n=name: odometry_from_wire(d, f, topic=n))
    for name in (T.ROTOR_SPEEDS, T.ROTOR_COMMAND, T.TRUTH_ROTORS):
        table[name] = Converter(JointState, lambda s, f, t: rotor_speeds_to_msg(s),
                                lambda m, f, t, n=name: rotor_speeds_from_msg(m, topic=n),
                                lambda s, f, t: rotor_speeds_to_wire(s),
                                lambda d, f, t, n=name: rotor_speeds_from_wire(d, topic=n))
    return table


#: Converter of every contract topic, by name.
CONVERTERS = _converters()


def converter(topic_name):
    """Return the :class:`Converter` of a contract topic (KeyError naming it if unknown)."""
    topics.topic(topic_name)
    try:
        return CONVERTERS[topic_name]
    except KeyError:
        raise KeyError(f'{topic_name}: no converter') from None


def msg_type_name(msg_class):
    """Return 'package/Message' of a ROS message class (as in the contract table)."""
    return f'{msg_class.__module__.split(".")[0]}/{msg_class.__name__}'


def to_msg(topic_name, sample, frames=DEFAULT_FRAMES, t=0.0):
    """Return the ROS message of ``sample`` on contract topic ``topic_name``.

    ``t`` [s] stamps the map topics, whose samples carry no time.
    """
    return converter(topic_name).to_msg(sample, frames, t)


def from_msg(topic_name, msg, frames=DEFAULT_FRAMES, t=0.0):
    """Return the core sample of ``msg`` received on ``topic_name`` at ``t`` [s].

    Raises
    ------
    MessageError
        If the message is invalid (the error names the topic, field and value).
    NotImplementedError
        For the publish-only map topics.
    """
    return converter(topic_name).from_msg(msg, frames, t)


def takes_raw(topic_name):
    """True if the nodes publish and subscribe ``topic_name`` as CDR bytes (``raw=True``)."""
    return converter(topic_name).from_wire is not None


def encode(topic_name, sample, frames=DEFAULT_FRAMES, t=0.0):
    """Return what a node publishes for ``sample``: CDR bytes on a raw topic, else a message."""
    c = converter(topic_name)
    return (c.to_wire or c.to_msg)(sample, frames, t)


def decode(topic_name, data, frames=DEFAULT_FRAMES, t=0.0):
    """Return the sample of what a node takes: CDR bytes (raw topic) or a message object.

    Raises
    ------
    MessageError
        If it is invalid, with the same texts for bytes and for a message.
    """
    c = converter(topic_name)
    if isinstance(data, (bytes, bytearray, memoryview)):
        if c.from_wire is None:
            raise MessageError(topic_name, 'message', f'{len(data)} bytes',
                               'this topic is not taken raw')
        return c.from_wire(data, frames, t)
    return c.from_msg(data, frames, t)
