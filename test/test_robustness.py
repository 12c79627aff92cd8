"""A vehicle's sensors and the controller that copes with them (issue 13).

Sensors: the gyro clips at its range, the IMU and the odometry sit at a lever arm, the
odometry arrives late. Controller: the yaw rate from the model beyond the gyro's range, the
rotor speeds from ESC telemetry, the altitude integral with its anti-windup and its take-over
from the nominal law. Each closed-loop test here fails if its feature is removed (the
comparison run with the feature off shows the failure it prevents).
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from quad_emergency.core import robustness as rb
from quad_emergency.core.control import (ControllerConfigError, FlightController,
                                         controller_config_from_mapping, load_controller_config)
from quad_emergency.core.control.allocation import MotorEstimate
from quad_emergency.core.dynamics import make_state
from quad_emergency.core.sim import GYRO_RANGE_2000DPS, SimConfig, SimConfigError, Simulator, \
    load_sim_config
from quad_emergency.core.vehicle import VehicleFileError, load_vehicle, vehicle_from_mapping

VEHICLE = load_vehicle()


def _spinning(r=-95.0, vel=(1.0, 0.0, 0.0)):
    """A state spinning at ``r`` [rad/s] about body z, level, moving at ``vel``."""
    s = make_state((0.0, 0.0, 20.0))
    s[3:6] = vel
    s[12] = r
    return s


# -- sensors -------------------------------------------------------------------------------------
def test_the_gyro_and_the_odometry_rates_clip_at_the_gyro_range():
    sim = Simulator(VEHICLE, SimConfig(noise=False), _spinning())
    assert sim.imu().gyro_b[2] == -GYRO_RANGE_2000DPS
    assert sim.odometry().omega_b[2] == -GYRO_RANGE_2000DPS
    ideal = Simulator(VEHICLE, SimConfig(noise=False, gyro_range=0.0), _spinning())
    assert ideal.imu().gyro_b[2] == -95.0 and ideal.odometry().omega_b[2] == -95.0
    noisy = Simulator(VEHICLE, SimConfig(seed=3), _spinning())
    for _ in range(50):
        noisy.step(noisy.rotor_speeds)
        assert abs(noisy.imu().gyro_b[2]) <= GYRO_RANGE_2000DPS


def test_a_sensor_off_the_centre_of_mass_reads_the_lever_arm():
    d = 0.01
    plant = replace(VEHICLE, sensor_position=(d, 0.0, 0.0))
    assert np.allclose(plant.sensor_pos_b, (d, 0.0, 0.0))
    sim = Simulator(plant, SimConfig(noise=False, gyro_range=0.0), _spinning(r=-95.0))
    odom, imu = sim.odometry(), sim.imu()
    assert odom.pos_w[0] == pytest.approx(d)                       # pos + R d, level
    # vel + R (w x d): w = (0, 0, -95), d = (0.01, 0, 0) -> (0, -0.95, 0)
    assert odom.vel_w[1] == pytest.approx(-0.95)
    at_cm = Simulator(VEHICLE, SimConfig(noise=False, gyro_range=0.0), _spinning(r=-95.0))
    centripetal = imu.accel_b - at_cm.imu().accel_b
    assert centripetal == pytest.approx((-95.0 ** 2 * d, 0.0, 0.0))   # w x (w x d)
    # a centre of mass moved the other way is the same lever arm; the hubs move about it
    shifted = replace(VEHICLE, center_of_mass=(-d, 0.0, 0.0))
    assert np.allclose(shifted.sensor_pos_b, (d, 0.0, 0.0))
    assert np.allclose(shifted.rotor_pos_b[0], (VEHICLE.arm_length + d, 0.0, 0.0))


def test_odometry_latency_delivers_each_sample_late_with_its_measurement_stamp():
    cfg = load_sim_config().with_overrides(odometry_latency=0.005, noise=False)
    sim = Simulator(VEHICLE, cfg, make_state((0.0, 0.0, 10.0)))
    cmd = sim.rotor_speeds
    for _ in range(20):
        sim.step(cmd)
    assert sim.odometry_time == pytest.approx(sim.t - 0.005)
    assert sim.imu_time == pytest.approx(sim.t)


def test_the_compiled_loop_flies_the_latency_and_the_clipped_gyro_as_the_bus_does():
    """Same seeds, same flight: a failure with 5 ms odometry latency, the gyro clipping, a
    lever arm and noise, advanced by the bus step by step and by the compiled loop."""
    from quad_emergency.core.scenario import load_scenario, run_scenario
    sc = load_scenario('failure_at_hover').with_overrides(
        duration=4.0, noise=True, seed=2, detection='detector',
        sim={'odometry_latency': 0.005})
    plant = replace(VEHICLE, center_of_mass=(0.0, -0.005, 0.0))
    bus = run_scenario(sc, engine='bus', plant_vehicle=plant, slow_latency=0.05)
    fast = run_scenario(sc, engine='compiled', plant_vehicle=plant, slow_latency=0.05)
    assert fast.engine == 'compiled' and bus.engine == 'bus'
    assert bus.fault_declared_at == fast.fault_declared_at
    assert np.max(np.abs(bus.log[:, 1:4] - fast.log[:, 1:4])) <= 1e-9


@pytest.mark.parametrize('key, value, words', [
    ('gyro_range', -1.0, 'gyro_range'), ('odometry_latency', 2.0, 'odometry_latency')])
def test_bad_sensor_settings_are_refused_by_name(key, value, words):
    with pytest.raises(SimConfigError, match=words):
        SimConfig(**{key: value})


@pytest.mark.parametrize('key, value, words', [
    ('center_of_mass', [0.0, 0.0, 0.01], 'z = 0'),
    ('sensor_position', [0.2, 0.0, 0.0], 'half the arm length'),
    ('center_of_mass', [0.01, 0.0], 'expected 3 numbers')])
def test_bad_vehicle_points_are_refused_by_name(key, value, words):
    data = {**VEHICLE.as_dict(), key: value}
    with pytest.raises(VehicleFileError, match=words):
        vehicle_from_mapping(data)


@pytest.mark.parametrize('data, words', [
    ({'rotor_speed_gain': 1.5}, 'rotor_speed_gain'),
    ({'gyro_range': -2.0}, 'gyro_range'),
    ({'fault_tolerant': {'hover_preset': 'nope'}}, 'nope'),
    ({'fault_tolerant': {'integral_band': -1.0}}, 'integral_band')])
def test_bad_controller_settings_are_refused_by_name(data, words):
    with pytest.raises(ControllerConfigError, match=words):
        controller_config_from_mapping(data)


# -- the rotor-speed estimate --------------------------------------------------------------------
def test_esc_telemetry_pulls_the_rotor_speed_estimate_onto_a_motor_the_model_gets_wrong():
    """The plant's motor is twice as slow as the vehicle file's: the open-loop estimate runs
    ahead of it, the fused one follows the telemetry."""
    slow = replace(VEHICLE, motor_time_constant=0.04)
    cmd = np.array([-600.0, 600.0, -600.0, 600.0])
    out = {}
    for gain in (0.0, 0.3):
        est = MotorEstimate(VEHICLE, speeds=(-450.0, 450.0, -450.0, 450.0), gain=gain)
        sim = Simulator(slow, SimConfig(seed=1), make_state((0.0, 0.0, 10.0)))
        est.reset(0.0, sim.rotor_speeds)
        est.set_command(cmd)
        errors = []
        for _ in range(40):                      # 40 ms of a step in the command
            sim.step(cmd)
            est.measure(sim.esc_time, sim.esc_telemetry().speeds)
            est.advance(sim.t)
            errors.append(np.max(np.abs(est.speeds - np.array(sim.rotor_speeds))))
        out[gain] = max(errors[10:])
    assert out[0.0] > 25.0          # the lag model alone: tens of rad/s ahead of the motor
    assert out[0.3] < 0.4 * out[0.0]


def test_a_failed_rotor_telemetry_is_not_fused():
    fc = FlightController(VEHICLE, {'precompute_failures': [4]})
    fc.set_rotor_speeds(0.0, (-450.0, 450.0, -450.0, 450.0))
    fc.declare_failure((4,), 0.0)
    from quad_emergency.core.signals import RotorSpeeds
    fc.measure_rotor_speeds(RotorSpeeds(0.001, np.array([-450.0, 450.0, -450.0, 300.0])))
    fc.motor.advance(0.001)
    assert fc.motor.speeds[3] == 0.0


# -- closed loop: each feature against the same flight without it --------------------------------
@pytest.fixture(scope='module')
def flights():
    return rb.Flights()


def _without(**changes):
    """The shipped controller file with some top-level or fault_tolerant keys changed."""
    cfg = load_controller_config()
    ft = {k: v for k, v in changes.items() if hasattr(cfg.fault_tolerant, k)}
    top = {k: v for k, v in changes.items() if k not in ft}
    return replace(cfg, fault_tolerant=replace(cfg.fault_tolerant, **ft), **top)


def test_the_hold_survives_a_gyro_clipped_at_2000_deg_s(flights):
    """The relaxed hover spins at 95 rad/s, the gyro reads 34.9: the law carries r on with
    its yaw model. Trusting the clipped gyro (controller gyro_range 0) the law believes it is
    still spinning up: the opposite rotor stays on as a spin-up aid, the vehicle settles
    7 rad/s short of r_bar and holds 3.8 m off (0.4 m with a stiffer vertical loop)."""
    _, good = rb.flight(rb.Mismatch('nominal'), 4, 'hover', flights, after=20.0)
    r_bar = flights.schedules[(4,)].r_bar
    trusting = rb.Flights(controller_config=_without(gyro_range=0.0))
    _, bad = rb.flight(rb.Mismatch('nominal'), 4, 'hover', trusting, after=20.0)
    opposite = flights.schedules[(4,)].roles.opposite
    for res, r_off, w_opp, error in ((good, 1.0, 1.0, 0.05), (bad, 5.0, 50.0, 0.3)):
        last = res.log[-1]
        assert (abs(last[13] - r_bar) < r_off) == (res is good), (last[13], r_bar)
        assert (abs(last[14 + opposite]) < w_opp) == (res is good), last[14:18]
        e = np.linalg.norm(last[1:4] - res.setpoints[-1])
        assert (e < error) == (res is good), e


def test_the_altitude_integral_removes_a_thrust_deficit(flights):
    """Rotors 5 % weak: the integral (taken over from the nominal law) holds the altitude;
    without it the vehicle sags by metres (2.2 m)."""
    weak = rb.Mismatch('thrust -5%', thrust_scale=0.95)
    good = rb.fly(weak, 4, 'hover', flights)
    assert good.ok and good.final_error < 0.1, good
    bad = rb.fly(weak, 4, 'hover', rb.Flights(
        controller_config=_without(altitude_integral_gain=0.0)))
    assert bad.final_error > 1.0, bad


def test_the_integral_does_not_wind_up_in_the_fig5_step():
    """Paper Fig. 5 (a 6 m climb): the band keeps the integral out of the transient."""
    from quad_emergency.core.scenario import load_scenario, run_scenario
    res = run_scenario(load_scenario('step').with_overrides(noise=True))
    assert res.log[:, 3].max() < 16.5
    assert abs(res.log[-1, 3] - 16.0) < 0.1


def test_the_hold_preset_keeps_the_hold_with_the_inertia_ratio_up(flights):
    """Ixx, Iyy 10 % below the file (Izz/Ixx +11 %): the lag-aware gains alone lose the
    hold (linearised slowest decay 0.57 1/s); the hold preset keeps it."""
    plant = rb.Mismatch('I_xy -10%', inertia_scale=(0.9, 0.9, 1.0))
    good = rb.fly(plant, 4, 'hover', flights)
    assert good.ok, good
    bad = rb.fly(plant, 4, 'hover', rb.Flights(controller_config=_without(hover_preset=None)))
    assert bad.final_error > 1.0, bad


LAG_40 = rb.Mismatch('motor lag 40 ms', motor_time_constant=0.04)


def _loss(scenario, res):
    """Return the largest altitude loss [m] below the setpoint after the failure."""
    after = res.log[:, 0] >= scenario.failure_time
    return float(np.max(res.setpoints[after, 2] - res.log[after, 3]))


def _speed_after(scenario, res, t0):
    """Return the largest horizontal speed [m/s] from ``t0`` s after the failure on."""
    after = res.log[:, 0] >= scenario.failure_time + t0
    return float(np.max(np.hypot(res.log[after, 4], res.log[after, 5])))


@pytest.fixture(scope='module')
def cruise_lag_40(flights):
    """Rotor 4 fails at 5 m/s on a plant with 40 ms motors, 10 s flown, shipped controller."""
    return rb.flight(LAG_40, 4, 'cruise', flights, after=10.0)


def test_the_pair_answers_the_opposite_rotors_lagging_thrust(flights):
    """In the spin-up the positive-only opposite rotor is pulsed; a 40 ms motor realises the
    pulses late. The pair's sum, split on the realised (ESC-fused) opposite thrust, makes up
    the difference: 0.12 m lost in the first 3 s against 0.69 m when it is split on the
    command."""
    good = _loss(*rb.flight(LAG_40, 4, 'cruise', flights, after=3.0))
    bad = _loss(*rb.flight(LAG_40, 4, 'cruise', rb.Flights(
        controller_config=_without(split_on_realised_thrust=False)), after=3.0))
    assert good < 0.2 < 0.4 < bad, (good, bad)


def test_a_stiffer_vertical_loop_holds_the_altitude_through_the_way_back(cruise_lag_40):
    """The option (not shipped: it lands fewer campaign missions, docs/control.md): with the
    paper's omega_n = 0.8 rad/s on z the thrust dips of slow motors cost 0.27 m; with
    omega_n,z = 2 rad/s, xi 0.8 and the integral at 1 1/s^3 the loss is 0.10 m."""
    bad = _loss(*cruise_lag_40)
    good = _loss(*rb.flight(LAG_40, 4, 'cruise', rb.Flights(controller_config=_without(
        vertical_damping=0.8, vertical_natural_frequency=2.0, altitude_integral_gain=1.0)),
        after=10.0))
    assert good < 0.2 and bad > 2.0 * good, (good, bad)


def test_the_way_back_is_flown_at_the_correction_speed(flights, cruise_lag_40):
    """The vehicle overshoots the failure point by 8-10 m. Unlimited, eq. (acc_des) flies back
    at 3.6 m/s and the 40 ms motors cannot follow the tilt changes of the braking at full
    spin (0.66 m lost); at most 2.5 m/s it loses 0.27 m."""
    scenario, res = cruise_lag_40
    limit = flights.controller_config.fault_tolerant.max_correction_speed
    assert _speed_after(scenario, res, 3.0) <= limit
    bad = rb.flight(LAG_40, 4, 'cruise', rb.Flights(
        controller_config=_without(max_correction_speed=0.0)), after=10.0)
    assert _speed_after(*bad, 3.0) > limit + 0.5
    assert _loss(*bad) > 2.0 * _loss(scenario, res), (_loss(*bad), _loss(scenario, res))


def test_the_take_over_carries_the_nominal_integral():
    fc = FlightController(VEHICLE, {'precompute_failures': [4]})
    fc.nominal.integral = (0.0, 0.0, 0.5)                  # the nominal law had found a deficit
    need = fc.nominal.integral_acceleration[2]
    assert need != 0.0
    fc.declare_failure((4,), 1.0)
    ft = fc.fault_tolerant
    gain = fc.config.fault_tolerant.altitude_integral_gain
    assert -gain * ft.z_integral == pytest.approx(max(-1.0, min(1.0, need)))


# -- the robustness study -----------------------------------------------------------------------
def test_a_mismatch_moves_the_centre_of_mass_towards_the_failed_rotor():
    m = rb.Mismatch('com', com_to_failed=0.01)
    assert m.plant(VEHICLE, 4).center_of_mass == pytest.approx((0.0, -0.01, 0.0))
    assert m.plant(VEHICLE, 1).center_of_mass == pytest.approx((0.01, 0.0, 0.0))
    assert rb.Mismatch('lag', motor_time_constant=0.04).plant(VEHICLE, 2).motor_time_constant \
        == 0.04
    cfg = rb.Mismatch('t', thrust_scale=0.95, odometry_latency=0.002).sim(SimConfig())
    assert cfg.rotor_thrust_scale == (0.95,) * 4 and cfg.odometry_latency == 0.002


def test_a_vehicle_file_with_the_centre_of_mass_off_the_hub_centre_flies_the_failure():
    """The controller that knows a 1 cm offset towards the failed rotor designs on the
    hub-centred model: on the quasi-trims of the offset vehicle (n_bar 87 deg from body z at
    r = 0) the spin-up flipped the vehicle (tilt 113 deg, 22 m lost in 2 s)."""
    from quad_emergency.core.control.fault_tolerant import GainSchedule, hub_centred
    from quad_emergency.core.scenario import load_scenario, run_scenario
    offset = rb.Mismatch('CoM +1 cm', com_to_failed=0.01)
    plant = offset.plant(VEHICLE, 4)
    assert plant.center_of_mass[1] == pytest.approx(-0.01)
    centred = hub_centred(plant)
    assert np.allclose(centred.rotor_pos_b, VEHICLE.rotor_pos_b)
    assert np.allclose(centred.sensor_pos_b, plant.sensor_pos_b)
    assert GainSchedule(plant, (4,)).r_bar == GainSchedule(VEHICLE, (4,)).r_bar
    base = load_scenario('failure_at_hover')
    sc = base.with_overrides(failed_rotor=(4,), detection='detector', noise=True, seed=0,
                             duration=base.failure_time + 4.0)
    res = run_scenario(sc, vehicle=VEHICLE, controller=FlightController(plant),
                       plant_vehicle=plant)
    assert res.summary['max_altitude_loss'] < 0.5 and res.summary['peak_tilt'] < 45.0


def test_the_goals_of_a_case():
    ok = rb.CaseResult('m', 4, 'hover', 0.2, 10.0, 1.0, 0.5, 0.0, 0.005)
    assert ok.ok and ok.held
    late = replace(ok, settle=rb.AFTER_FAILURE - rb.HOLD + 0.5)
    assert late.goals == {'loss': True, 'tilt': True, 'hold': False}
    never = replace(ok, settle=math.nan)
    assert not never.held
    diverged = replace(ok, error='SimulationDiverged: ...')
    assert not any(diverged.goals.values())
    rows = rb.band_rows()
    assert rows[0].name == 'nominal' and len({r.name for r in rows}) == len(rows)
    assert len(rb.corner_rows()) == 16
    with pytest.raises(ValueError, match='noise on'):
        rb.Flights(sim_config=SimConfig(noise=False))


def test_the_linear_multi_model_check_of_the_shipped_gains():
    """Every perturbed plant of the band is stable along the whole r schedule, and the
    nominal hold decays at least 4 omega_n (the position loop stays the slow one). At the
    hold every plant stays stable with 8 ms of dead time on the inputs (the design for a
    30 ms motor; the 20 ms design was unstable there with Ixx, Iyy +10 % and a 40 ms motor)."""
    rows = {name: (worst, hover, delayed) for name, worst, _, hover, delayed in
            rb.linear_check()}
    assert rows['nominal'][1] >= 4 * 0.8
    for name, (worst, hover, delayed) in rows.items():
        if math.isnan(worst):
            assert 'I -10% -10% +10%' in name          # Ixx + Iyy < Izz: no rigid body
            continue
        assert worst > 0.0 and hover > 0.5, (name, worst, hover)
        assert min(delayed) > 0.3, (name, delayed)


@pytest.mark.parametrize('engine', ['bus', 'compiled'])
def test_the_controller_node_takes_the_esc_telemetry(engine):
    """The graph delivers /quad/rotor_speeds to the controller (the contract), on the bus and
    in the compiled loop: its estimate has fused the newest sample one control period old."""
    from quad_emergency.core.scenario import load_scenario, run_scenario
    from quad_emergency.core.topics import CONTROLLER, ROTOR_SPEEDS, subscribed_by
    assert ROTOR_SPEEDS in subscribed_by(CONTROLLER)
    sc = load_scenario('failure_at_hover').with_overrides(duration=2.3, noise=True)
    res = run_scenario(sc, engine=engine)
    fc = next(c.controller for c in res.bus.components if hasattr(c, 'controller'))
    assert fc.motor.measured_t == pytest.approx(2.3, abs=1.5e-3)
    assert fc.motor.measured_t - 2.5e-3 - fc.period <= fc.motor.fused_t \
        <= fc.motor.measured_t - fc.period + 1e-9


def test_the_law_predicts_over_a_known_odometry_latency():
    """13 ms old odometry at 95 rad/s is 71 deg behind in yaw: the hover is lost (a crash;
    10 ms is held since the hold's design lag of 30 ms). Predicting over 6.5 ms of it (the
    controller's odometry_latency) holds the hover."""
    plant = rb.Mismatch('latency 13 ms', odometry_latency=0.013)
    good = rb.fly(plant, 4, 'hover', rb.Flights(controller_config=_without(
        odometry_latency=0.0065)))
    assert good.ok, good
    bad = rb.fly(plant, 4, 'hover', rb.Flights())
    assert bad.loss > 5.0, bad
