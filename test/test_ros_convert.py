"""Samples <-> ROS messages (quad_emergency.ros.convert): round trips, conventions, errors."""

import math

import numpy as np
import pytest

from quad_emergency.core import signals, topics
from quad_emergency.core.landing import LandingSiteMap
from quad_emergency.core.maps import map_from_mapping
from quad_emergency.core.rotation import quat_from_axis_angle
from quad_emergency.ros import convert, qos
from quad_emergency.ros.convert import MessageError, from_msg, to_msg

Q_YAW90 = quat_from_axis_angle([0.0, 0.0, 1.0], math.pi / 2)   # body x -> world y
T = 12.345678901


def odometry():
    return signals.OdometrySample(T, np.array([1.0, 2.0, 3.0]), np.array([0.5, -0.25, 0.125]),
                                  Q_YAW90, np.array([0.1, 0.2, 0.3]))


SAMPLES = {
    topics.IMU: signals.ImuSample(T, np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.5, 9.81])),
    topics.ROTOR_SPEEDS: signals.RotorSpeeds(T, np.array([-400.0, 401.5, -402.25, 0.0])),
    topics.ROTOR_COMMAND: signals.RotorSpeeds(T, np.array([-1.0, 2.0, -3.0, 4.0])),
    topics.SETPOINT: signals.Setpoint(T, np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.0, -0.5])),
    topics.FAULT: signals.FaultStatus(T, (2, 4), 0.987654321, detected_at=1.0 / 3.0,
                                      updated_at=2.0 / 3.0, imu_fault=''),
    topics.TRIM: signals.TrimStatus(T, (4,), True, 21.123456789, 42.0 / 7.1,
                                    np.array([0.1, -0.2, 0.97]),
                                    np.array([-400.1, 401.2, -402.3, 0.0])),
    topics.PLAN_REQUEST: signals.PlanRequest(T, np.array([500.0, 500.0, 550.0])),
    topics.PATH: signals.PathSample(T, 3.5, np.array([[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]])),
    topics.STATUS: signals.ComponentStatus(T, 'rrt_planner', signals.ERROR, 'NO_PATH',
                                           'no path found', request_t=3.5,
                                           values={'tries': '3'}),
    topics.STATE: signals.GuidanceState(T, 'follow'),
    topics.DIAGNOSTICS: signals.ComponentStatus(T, 'rrt_planner', signals.WARN,
                                                'rejected_input', 'rejected or superseded input',
                                                values={'rejected /emergency/path': '2'}),
    topics.TOUCHDOWN: signals.TouchdownSample(T, np.array([1.0, 2.0, 0.0]),
                                              np.array([0.3, -0.2, -0.5])),
}


def assert_same(a, b):
    assert type(a) is type(b)
    for key, value in vars(a).items():
        other = getattr(b, key)
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(np.asarray(other), value, err_msg=key)
        else:
            assert other == value or (value != value and other != other), key


@pytest.mark.parametrize('topic', sorted(SAMPLES))
def test_round_trip_is_exact(topic):
    sample = SAMPLES[topic]
    back = from_msg(topic, to_msg(topic, sample), t=sample.t)
    assert_same(sample, back)


def test_odometry_round_trip_and_rep105_twist_in_body_frame():
    sample = odometry()
    msg = to_msg(topics.ODOM, sample)
    # yawed 90 deg left: world velocity (0.5, -0.25) is body (-0.25, -0.5)
    v = msg.twist.twist.linear
    np.testing.assert_allclose([v.x, v.y, v.z], [-0.25, -0.5, 0.125], atol=1e-15)
    q = msg.pose.pose.orientation
    assert [q.x, q.y, q.z, q.w] == [Q_YAW90[1], Q_YAW90[2], Q_YAW90[3], Q_YAW90[0]]
    assert (msg.header.frame_id, msg.child_frame_id) == ('map', 'base_link')
    back = from_msg(topics.TRUTH, msg)
    np.testing.assert_allclose(back.vel_w, sample.vel_w, atol=1e-15)
    for key in ('pos_w', 'quat_wxyz', 'omega_b'):
        np.testing.assert_array_equal(getattr(back, key), getattr(sample, key))
    assert back.t == T


def test_landing_spot_carries_the_request_stamp_only():
    sample = signals.LandingSpotSample(T, 3.5, np.array([500.0, 101.0, 0.0]), 25.0, 2.5, 900.0)
    msg = to_msg(topics.LANDING_SPOT, sample)
    assert convert.time_from_msg(msg.header.stamp) == 3.5
    back = from_msg(topics.LANDING_SPOT, msg, t=7.0)
    assert (back.t, back.request_t) == (7.0, 3.5)
    np.testing.assert_array_equal(back.spot_w, sample.spot_w)
    assert math.isnan(back.clearance) and math.isnan(back.cost) and back.horizon == math.inf


def test_battery_state_charge_current_and_percentage():
    sample = signals.BatterySample(T, energy=20000.0, capacity=40000.0, voltage=11.1,
                                   power=55.5)
    msg = to_msg(topics.BATTERY, sample)
    assert msg.charge == pytest.approx(20000.0 / (11.1 * 3600), rel=1e-7)
    assert msg.percentage == pytest.approx(0.5) and msg.present
    assert msg.current == pytest.approx(-5.0, rel=1e-6)   # negative when discharging
    back = from_msg(topics.BATTERY, msg)
    for key in ('energy', 'capacity', 'voltage', 'power'):   # float32 fields
        assert getattr(back, key) == pytest.approx(getattr(sample, key), rel=1e-6), key


def test_imu_is_rep145_at_rest_without_orientation():
    msg = to_msg(topics.IMU, signals.ImuSample(0.0, np.zeros(3), np.array([0.0, 0.0, 9.81])))
    assert msg.linear_acceleration.z == 9.81 and msg.orientation_covariance[0] == -1.0
    assert msg.header.frame_id == 'base_link'


@pytest.mark.parametrize('t', [0.0, 1e-9, 0.999999999, 2.001, T, 1.7e9 + 0.5, -1.25])
def test_stamps_are_exact_to_the_nanosecond(t):
    stamp = convert.time_to_msg(t)
    assert 0 <= stamp.nanosec < 10**9
    assert convert.time_from_msg(stamp) == t
    assert convert.time_to_msg(convert.time_from_msg(stamp)) == stamp
    assert convert.clock_from_msg(convert.clock_to_msg(t)) == t


def test_frames_come_from_the_frames_parameter():
    frames = convert.Frames(map='world', base='quad/base')
    msg = to_msg(topics.ODOM, odometry(), frames)
    assert (msg.header.frame_id, msg.child_frame_id) == ('world', 'quad/base')
    from_msg(topics.ODOM, msg, frames)
    with pytest.raises(MessageError, match=r"header.frame_id.*expected frame 'map', got 'world'"):
        from_msg(topics.ODOM, msg)


def test_fault_status_levels_and_values():
    msg = to_msg(topics.FAULT, SAMPLES[topics.FAULT])
    status = msg.status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert (status.name, status.level) == ('rotor_failure', b'\x02')
    assert values['failed_rotors'] == '2,4'
    ok = to_msg(topics.FAULT, signals.FaultStatus(1.0, (), 0.0))
    warn = to_msg(topics.FAULT, signals.FaultStatus(1.0, (), 0.0, imu_fault='stuck'))
    assert (ok.status[0].level, warn.status[0].level) == (b'\x00', b'\x01')
    assert from_msg(topics.FAULT, ok).detected_at is None


def test_infeasible_trim_may_carry_nan_a_feasible_one_may_not():
    nan4 = np.full(4, math.nan)
    bad = signals.TrimStatus(1.0, (1, 3), False, math.nan, math.nan, np.full(3, math.nan),
                             nan4, reason='advance ratio')
    back = from_msg(topics.TRIM, to_msg(topics.TRIM, bad))
    assert not back.feasible and math.isnan(back.power) and back.reason == 'advance ratio'
    msg = to_msg(topics.TRIM, SAMPLES[topics.TRIM])
    msg.status[0].values[3].value = 'nan'          # power
    with pytest.raises(MessageError, match=r"/emergency/trim: status\[0\].values\[power\]"):
        from_msg(topics.TRIM, msg)


def rotor_msg(names, velocity):
    msg = to_msg(topics.ROTOR_SPEEDS, SAMPLES[topics.ROTOR_SPEEDS])
    msg.name, msg.velocity = names, velocity
    return msg


def test_joint_state_in_any_order():
    msg = rotor_msg(['rotor_3', 'rotor_1', 'rotor_4', 'rotor_2'], [3.0, 1.0, 4.0, 2.0])
    np.testing.assert_array_equal(from_msg(topics.ROTOR_SPEEDS, msg).speeds, [1, 2, 3, 4])


@pytest.mark.parametrize('names, velocity, match', [
    (['rotor_1', 'rotor_2', 'rotor_3', 'rotor_5'], [1.0] * 4, r"name = \['rotor_5'\].*unknown"),
    (['rotor_1', 'rotor_1', 'rotor_3', 'rotor_4'], [1.0] * 4, r"name = \['rotor_1'\]: duplicate"),
    (['rotor_1', 'rotor_2', 'rotor_3'], [1.0] * 3, r'name = .3 items.*exactly 4'),
    (['rotor_1', 'rotor_2', 'rotor_3', 'rotor_4'], [1.0] * 3, r'velocity = .3 items'),
    (['rotor_1', 'rotor_2', 'rotor_3', 'rotor_4'], [1.0, math.nan, 1.0, 1.0],
     r'velocity = \[1.0, nan, 1.0, 1.0\]: must be finite'),
    (['rotor_1', 'rotor_2', 'rotor_3', 'rotor_4'], [1.0, math.inf, 1.0, 1.0],
     r'velocity = .*inf.*finite'),
])
def test_joint_state_errors_name_topic_field_and_value(names, velocity, match):
    with pytest.raises(MessageError, match=r'^/quad/rotor_command: ' + match) as info:
        from_msg(topics.ROTOR_COMMAND, rotor_msg(names, velocity))
    assert info.value.topic == topics.ROTOR_COMMAND


def test_non_unit_quaternion_and_nan_position_are_rejected():
    msg = to_msg(topics.ODOM, odometry())
    msg.pose.pose.orientation.w *= 1.01
    with pytest.raises(MessageError, match=r'pose.pose.orientation.*not a unit quaternion'):
        from_msg(topics.ODOM, msg)
    msg = to_msg(topics.PLAN_REQUEST, SAMPLES[topics.PLAN_REQUEST])
    msg.pose.position.y = math.nan
    with pytest.raises(MessageError, match=r'/emergency/plan_request: pose.position'):
        from_msg(topics.PLAN_REQUEST, msg)


def test_empty_path_is_rejected():
    msg = to_msg(topics.PATH, SAMPLES[topics.PATH])
    msg.poses = []
    with pytest.raises(MessageError, match=r'/emergency/path: poses'):
        from_msg(topics.PATH, msg)


def test_gvd_grid_values_on_a_tiny_map():
    site = LandingSiteMap.from_map(map_from_mapping({
        'name': 'tiny', 'bounds': {'min': [0, 0, 0], 'max': [10, 6, 5]},
        'obstacles': [{'name': 'box', 'min': [4, 2, 0], 'max': [6, 4, 3]}]}))
    msg = to_msg(topics.GVD, site, t=2.5)
    grid = np.array(msg.data, dtype=np.int8).reshape(msg.info.height, msg.info.width)
    assert grid.shape == site.blocked.shape == (7, 11)
    assert np.all(grid[site.blocked] == 100) and np.all(grid[site.gvd] == 0)
    assert np.all(grid[~site.blocked & ~site.gvd] == 50) and np.any(grid == 50)
    assert grid[3, 5] == 100 and grid[0, 0] == 100          # box centre, map edge
    origin = msg.info.origin.position
    assert (origin.x, origin.y, msg.info.resolution) == (-0.5, -0.5, 1.0)
    assert convert.time_from_msg(msg.header.stamp) == 2.5 and msg.header.frame_id == 'map'
    with pytest.raises(NotImplementedError, match='publish-only'):
        from_msg(topics.GVD, msg)


def test_obstacle_markers_delete_all_then_one_cube_per_box():
    obstacle_map = map_from_mapping({
        'name': 'two', 'bounds': {'min': [0, 0, 0], 'max': [10, 10, 5]},
        'obstacles': [{'name': 'a', 'min': [1, 1, 0], 'max': [2, 3, 4]},
                      {'name': 'b', 'min': [5, 5, 0], 'max': [6, 6, 1]}]})
    markers = to_msg(topics.OBSTACLES, obstacle_map).markers
    assert [m.action for m in markers] == [3, 0, 0] and len(markers) == 3
    cube = markers[1]
    assert cube.type == cube.CUBE and (cube.pose.position.y, cube.scale.y) == (2.0, 2.0)


def test_every_contract_topic_has_a_converter_and_a_qos_profile():
    for row in topics.TOPICS:
        c = convert.converter(row.name)
        assert convert.msg_type_name(c.msg_type) == row.msg_type, row.name
        profile = qos.profile(row.name)
        assert profile.depth == row.depth, row.name
        reliable = profile.reliability == qos.ReliabilityPolicy.RELIABLE
        latched = profile.durability == qos.DurabilityPolicy.TRANSIENT_LOCAL
        assert reliable == (row.qos != topics.SENSOR), row.name
        assert latched == (row.qos in (topics.LATCHED, topics.EVENTS)), row.name
    assert set(convert.CONVERTERS) == set(topics.BY_NAME)
    assert {row.name for row in topics.TOPICS if row.signal} <= set(SAMPLES) | {
        topics.ODOM, topics.TRUTH, topics.TRUTH_ROTORS, topics.BATTERY, topics.LANDING_SPOT}


def test_stamp_check_rejects_stale_streams_and_the_far_future_only():
    check = convert.StampCheck(max_age=1.0, max_lead=0.5)

    def stamp(topic, sample):
        return convert.StampCheck.stamp(to_msg(topic, sample))

    check.check(topics.ODOM, stamp(topics.ODOM, odometry_at(10.0)), None)
    check.accepted(topics.ODOM, stamp(topics.ODOM, odometry_at(10.0)))
    check.check(topics.ODOM, stamp(topics.ODOM, odometry_at(9.0)), 10.0)     # 1 s: still ok
    with pytest.raises(convert.MessageError, match=r'/quad/odom: header.stamp = 8.99.*before '
                                                   r'the newest'):
        check.check(topics.ODOM, stamp(topics.ODOM, odometry_at(8.99)), 10.0)
    with pytest.raises(convert.MessageError, match=r"after the receiver's clock"):
        check.check(topics.ODOM, stamp(topics.ODOM, odometry_at(10.6)), 10.0)
    check.check(topics.ODOM, stamp(topics.ODOM, odometry_at(10.6)), None)    # no clock yet
    check.accepted(topics.PLAN_REQUEST,
                   stamp(topics.PLAN_REQUEST, signals.PlanRequest(20.0, np.zeros(3))))
    old = stamp(topics.PLAN_REQUEST, signals.PlanRequest(1.0, np.zeros(3)))
    check.check(topics.PLAN_REQUEST, old, 30.0)          # latched: the stamp names the event
    assert stamp(topics.STATE, SAMPLES[topics.STATE]) is None                # no header
    check.check(topics.STATE, None, 0.0)
    assert isinstance(convert.MessageError('t', 'f', 1, 'p'), signals.InvalidSample)


def odometry_at(t):
    return signals.OdometrySample(t, np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]),
                                  np.zeros(3))
