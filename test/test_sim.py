"""Simulator core: equilibria, closed-form responses, failures, ground, noise, determinism."""

from dataclasses import replace
import math

import numpy as np
import pytest

from quad_emergency.core.dynamics import QuadrotorModel, make_state, rk4_step
from quad_emergency.core.rotation import quat_from_two_vectors, quat_to_rotmat
from quad_emergency.core.sim import (SimConfig, SimConfigError, Simulator, load_sim_config,
                                     sim_config_from_mapping)
from quad_emergency.core.trim import nominal_hover_speeds, solve_relaxed_hover

QUIET = SimConfig(noise=False)


def _drag_free(vehicle):
    return replace(vehicle, translational_drag=(0.0, 0.0, 0.0))


def _relaxed_hover_state(vehicle, z=10.0):
    sol = solve_relaxed_hover(vehicle, (4,), 0.0)
    quat = quat_from_two_vectors(sol.n, (0.0, 0.0, 1.0))
    return sol, make_state((0.0, 0.0, z), quat_wxyz=quat, omega_b=sol.omega_body,
                           rotor_speed=sol.rotor_speeds)


# -- the fast path agrees with the pieces the trim uses -------------------------------------------
def test_rates_match_wrench_and_omega_dot(vehicle):
    model = QuadrotorModel(vehicle)
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        x = make_state(rng.normal(size=3), rng.normal(size=3) * 4, q, rng.normal(size=3) * 20,
                       rng.uniform(-800, 800, 4))
        cmd = rng.uniform(-800, 800, 4)
        wind = rng.normal(size=3)
        eff = rng.uniform(0.2, 1.0, 4)
        xdot, sf, power = model.rates(x.tolist(), cmd, wind, eff)
        rot = quat_to_rotmat(x[6:10])
        v_air_b = rot.T @ (x[3:6] - wind)
        force, torque, thrust = model.rotors.wrench(x[13:17], x[10:13], v_air_b, eff)
        wdot = model.motor_rate(x[13:17], cmd)
        omega_dot = model.omega_dot(x[10:13], x[13:17], wdot, torque)
        f_b = np.array(force) - np.array(vehicle.translational_drag) * v_air_b
        acc = rot @ f_b / vehicle.mass + np.array([0.0, 0.0, -vehicle.gravity])
        np.testing.assert_allclose(xdot[3:6], acc, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(xdot[10:13], omega_dot, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(xdot[13:17], wdot, rtol=1e-12)
        np.testing.assert_allclose(sf, f_b / vehicle.mass, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(model.specific_force(x.tolist(), wind, eff), sf, rtol=1e-12,
                                   atol=1e-12)
        assert power == pytest.approx(sum(model.rotors.power(x[13:17], thrust)), rel=1e-12)
        np.testing.assert_allclose(model.derivative(x, cmd, wind, eff), xdot, rtol=0, atol=0)
        np.testing.assert_allclose(rk4_step(model, x, 1e-3, cmd, wind, eff),
                                   model.rk4(x.tolist(), 1e-3, cmd, wind, eff)[0], atol=0)


# -- equilibria -----------------------------------------------------------------------------------
def test_four_rotor_hover_stays_put_open_loop(vehicle):
    speeds = nominal_hover_speeds(vehicle)
    assert all(s * w > 0 for s, w in zip(vehicle.spin, speeds))
    sim = Simulator(vehicle, QUIET, make_state((1.0, 2.0, 10.0), rotor_speed=speeds))
    sim.advance_to(1.0, speeds)
    x = sim.state
    assert sim.t == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(x[0:3], (1.0, 2.0, 10.0), atol=1e-9)
    np.testing.assert_allclose(x[3:6], 0.0, atol=1e-9)
    np.testing.assert_allclose(x[10:13], 0.0, atol=1e-9)
    np.testing.assert_allclose(x[13:17], speeds, atol=1e-9)


def test_relaxed_hover_is_a_simulator_equilibrium(vehicle):
    sol, x0 = _relaxed_hover_state(vehicle)
    sim = Simulator(vehicle, QUIET, x0)
    sim.schedule_failure((4,), 0.0)
    n_bar = np.array(sol.n)
    for _ in range(200):                            # 0.2 s open loop
        sim.step(sol.rotor_speeds)
        x = sim.state
        n_w = quat_to_rotmat(x[6:10]) @ n_bar
        assert abs(x[12] - sol.omega_body[2]) < 1e-7          # yaw rate constant
        assert math.degrees(math.acos(min(1.0, n_w[2]))) < 1e-5   # n stays vertical
    np.testing.assert_allclose(x[10:13], sol.omega_body, atol=1e-7)
    np.testing.assert_allclose(x[0:6], x0[0:6], atol=1e-8)        # no drift in 0.2 s


# -- closed-form responses ----------------------------------------------------------------------
def test_free_fall_matches_g_and_the_drag_solution(vehicle):
    sim = Simulator(_drag_free(vehicle), QUIET, make_state((0.0, 0.0, 100.0)))
    sim.advance_to(2.0, (0.0,) * 4)
    g = vehicle.gravity
    assert sim.state[5] == pytest.approx(-g * 2.0, rel=1e-12)
    assert sim.state[2] == pytest.approx(100.0 - 0.5 * g * 4.0, rel=1e-12)
    # with K_D: m v' = -m g - K v  =>  v = -(m g / K)(1 - exp(-K t / m))
    sim = Simulator(vehicle, QUIET, make_state((0.0, 0.0, 100.0)))
    sim.advance_to(2.0, (0.0,) * 4)
    k, m = vehicle.translational_drag[2], vehicle.mass
    assert sim.state[5] == pytest.approx(-(m * g / k) * (1 - math.exp(-k * 2.0 / m)), rel=1e-9)
    # the accelerometer of a falling body reads (almost) nothing: only the drag
    assert np.linalg.norm(sim.imu().accel_b) == pytest.approx(-k * sim.state[5] / m, rel=1e-9)


def test_motor_lag_reaches_63_percent_at_the_time_constant(vehicle):
    fast = replace(vehicle, max_rotor_acceleration=1e9)
    sim = Simulator(fast, QUIET, make_state((0.0, 0.0, 100.0)))
    cmd = [s * 500.0 for s in vehicle.spin]
    sim.advance_to(vehicle.motor_time_constant, cmd)
    frac = np.abs(sim.state[13:17]) / 500.0
    np.testing.assert_allclose(frac, 1.0 - math.exp(-1.0), rtol=1e-6)


def test_slew_rate_limit(vehicle):
    slow = replace(vehicle, max_rotor_acceleration=1.0e4)
    sim = Simulator(slow, QUIET, make_state((0.0, 0.0, 100.0)))
    cmd = [s * 800.0 for s in vehicle.spin]
    sim.advance_to(0.02, cmd)                   # (800 - w) / T_m > 1e4 until w = 600
    np.testing.assert_allclose(np.abs(sim.state[13:17]), 200.0, rtol=1e-9)


def test_commands_are_clipped_to_the_speed_limit_and_spin_direction(vehicle):
    sim = Simulator(vehicle, QUIET, make_state((0.0, 0.0, 100.0)))
    cmd = sim.limit_command([-2000.0, -100.0, np.nan, 900.0])
    assert cmd == (-vehicle.max_rotor_speed, 0.0, 0.0, vehicle.max_rotor_speed)
    assert all(type(c) is float for c in sim.limit_command(np.array([-1.0, 1.0, -1.0, 1.0])))


# -- failures -------------------------------------------------------------------------------------
@pytest.mark.parametrize('decay', ['lag', 'instant'])
def test_failed_rotor_stops_and_ignores_commands(vehicle, decay):
    speeds = nominal_hover_speeds(vehicle)
    sim = Simulator(vehicle, replace(QUIET, failure_decay=decay),
                    make_state((0.0, 0.0, 50.0), rotor_speed=speeds))
    sim.schedule_failure((4,), 0.1)
    cmd = list(speeds)
    cmd[3] = vehicle.max_rotor_speed            # the failed rotor is told to speed up
    sim.advance_to(0.1, speeds)
    assert sim.failed_rotors == ()
    sim.step(cmd)
    assert sim.failed_rotors == (4,) and sim.failures[0].t == pytest.approx(0.1)
    assert sim.rotor_command[3] == 0.0
    sim.advance_to(0.1 + vehicle.motor_time_constant, cmd)
    w4 = sim.rotor_speeds[3]
    if decay == 'instant':
        assert w4 == 0.0
    else:
        assert w4 == pytest.approx(speeds[3] * math.exp(-1.0), rel=1e-6)
    assert sim.rotor_speeds[0] == pytest.approx(speeds[0], rel=1e-9)  # the others carry on


def test_two_opposing_rotors_and_partial_loss(vehicle):
    speeds = nominal_hover_speeds(vehicle)
    sim = Simulator(vehicle, replace(QUIET, failure_decay='instant'),
                    make_state((0.0, 0.0, 50.0), rotor_speed=speeds))
    sim.schedule_failure((2, 4), 0.0)
    sim.step(speeds)
    assert sim.failed_rotors == (2, 4) and sim.rotor_speeds[1] == sim.rotor_speeds[3] == 0.0
    # partial loss: all four at 60 % efficiency -> 60 % of the thrust at the same speeds
    sim = Simulator(vehicle, QUIET, make_state((0.0, 0.0, 50.0), rotor_speed=speeds))
    sim.schedule_failure((1, 3), 0.0, efficiency=0.6)
    sim.schedule_failure((2, 4), 0.0, efficiency=0.6)
    sim.step(speeds)
    assert sim.efficiency == pytest.approx((0.6,) * 4)
    assert sim.failed_rotors == ()
    assert sim.imu().accel_b[2] == pytest.approx(0.6 * vehicle.gravity, rel=1e-3)
    assert sim.rotor_speeds == pytest.approx(speeds, rel=1e-9)


def test_bad_failure_requests_are_rejected(vehicle):
    sim = Simulator(vehicle, QUIET)
    for rotors, eff in (((5,), 0.0), ((1, 1), 0.0), ((1, 2, 3), 0.0), ((1,), 1.0)):
        with pytest.raises(ValueError):
            sim.schedule_failure(rotors, 1.0, efficiency=eff)


# -- ground contact -------------------------------------------------------------------------------
def test_ground_contact_records_touchdown_speed_and_stops(vehicle):
    free = _drag_free(vehicle)
    sim = Simulator(free, QUIET, make_state((3.0, -1.0, 1.0), vel_w=(0.5, 0.0, 0.0)))
    while not sim.on_ground:
        sim.step((0.0,) * 4)
    td = sim.touchdown
    g = vehicle.gravity
    assert td.t == pytest.approx(math.sqrt(2.0 / g), abs=1e-9)
    assert td.vertical_speed == pytest.approx(math.sqrt(2.0 * g), rel=1e-9)
    assert td.speed == pytest.approx(math.hypot(0.5, math.sqrt(2.0 * g)), rel=1e-9)
    assert td.pos_w[2] == 0.0
    assert td.pos_w[0] == pytest.approx(3.0 + 0.5 * td.t, rel=1e-9)
    sim.advance_to(td.t + 0.5, (0.0,) * 4)
    x = sim.state
    assert x[2] == 0.0 and np.all(x[3:6] == 0.0) and np.all(x[10:13] == 0.0)
    np.testing.assert_allclose(sim.imu().accel_b, (0.0, 0.0, g), atol=1e-12)   # at rest


# -- sensors, noise, determinism ------------------------------------------------------------------
def test_perfect_sensors_read_the_truth(vehicle):
    speeds = nominal_hover_speeds(vehicle)
    sim = Simulator(vehicle, QUIET, make_state((0.0, 0.0, 10.0), rotor_speed=speeds))
    sim.advance_to(0.05, speeds)
    odom, truth = sim.odometry(), sim.truth()
    assert odom.t == truth.t == sim.t
    for a, b in ((odom.pos_w, truth.pos_w), (odom.vel_w, truth.vel_w),
                 (odom.quat_wxyz, truth.quat_wxyz), (odom.omega_b, truth.omega_b)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(sim.imu().accel_b, (0.0, 0.0, vehicle.gravity), atol=1e-9)
    np.testing.assert_array_equal(sim.esc_telemetry().speeds, sim.rotor_speeds)


def test_sensor_rates_sample_on_their_own_ticks(vehicle):
    cfg = replace(QUIET, imu_rate=250.0, odometry_rate=100.0)
    sim = Simulator(vehicle, cfg, make_state((0.0, 0.0, 100.0)))
    imu_times, odom_times = set(), set()
    for _ in range(40):
        sim.step((0.0,) * 4)
        imu_times.add(round(sim.imu().t, 9))
        odom_times.add(round(sim.odometry().t, 9))
    assert sorted(imu_times) == pytest.approx([0.004 * k for k in range(11)])
    assert sorted(odom_times) == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04])


def test_noise_statistics_match_the_config(vehicle):
    cfg = SimConfig(noise=True, seed=7)
    speeds = nominal_hover_speeds(vehicle)
    sim = Simulator(vehicle, cfg, make_state((0.0, 0.0, 10.0), rotor_speed=speeds))
    gyro, accel, pos, esc = [], [], [], []
    for _ in range(4000):
        sim.step(speeds)
        gyro.append(sim.imu().gyro_b)
        accel.append(sim.imu().accel_b - (0.0, 0.0, vehicle.gravity))
        pos.append(sim.odometry().pos_w - (0.0, 0.0, 10.0))
        esc.append(sim.esc_telemetry().speeds - speeds)
    n = 4000
    for data, std, bias in ((gyro, cfg.gyro_noise, cfg.gyro_bias),
                            (accel, cfg.accel_noise, cfg.accel_bias),
                            (pos, cfg.position_noise, (0.0,) * 3),
                            (esc, cfg.esc_noise, (0.0,) * 4)):
        data = np.array(data)
        np.testing.assert_allclose(data.std(axis=0), std, rtol=0.06)     # ~4 sigma of std
        np.testing.assert_allclose(data.mean(axis=0), bias, atol=4 * std / math.sqrt(n))


def test_runs_are_deterministic_for_a_seed(vehicle):
    def run(seed):
        cfg = SimConfig(noise=True, seed=seed, turbulence_std=(1.0, 1.0, 0.5))
        speeds = nominal_hover_speeds(vehicle)
        sim = Simulator(vehicle, cfg, make_state((0.0, 0.0, 10.0), rotor_speed=speeds))
        out = []
        for _ in range(300):
            sim.step(speeds)
            out.append(np.concatenate([sim.imu().gyro_b, sim.odometry().pos_w, sim.state]))
        return np.array(out)
    a, b, c = run(5), run(5), run(6)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-3
    # a Generator passed in is the only source of randomness
    sims = [Simulator(vehicle, SimConfig(), rng=np.random.default_rng(11)) for _ in range(2)]
    np.testing.assert_array_equal(sims[0].imu().gyro_b, sims[1].imu().gyro_b)


# -- wind -----------------------------------------------------------------------------------------
def test_constant_wind_drags_the_vehicle(vehicle):
    cfg = replace(QUIET, wind=(3.0, 0.0, 0.0))
    sim = Simulator(vehicle, cfg, make_state((0.0, 0.0, 100.0)))
    xdot = sim.model.derivative(sim.state, (0.0,) * 4, sim.wind_w)
    assert xdot[3] == pytest.approx(vehicle.translational_drag[0] * 3.0 / vehicle.mass)


def test_turbulence_and_gust_statistics(vehicle):
    cfg = replace(QUIET, turbulence_std=(1.5, 0.0, 0.0), turbulence_time_constant=(0.05,) * 3,
                  seed=2)
    sim = Simulator(vehicle, cfg, make_state((0.0, 0.0, 1e4)))
    winds = []
    for _ in range(20000):
        sim.step((0.0,) * 4)
        winds.append(sim.wind_w)
    winds = np.array(winds)
    assert winds[:, 0].std() == pytest.approx(1.5, rel=0.1)
    assert np.all(winds[:, 1:] == 0.0)
    lag = int(0.05 / cfg.dt)                   # correlation exp(-1) one time constant apart
    u = winds[:, 0] - winds[:, 0].mean()
    assert np.mean(u[lag:] * u[:-lag]) / u.var() == pytest.approx(math.exp(-1.0), abs=0.1)
    gust = replace(QUIET, gust_amplitude=(0.0, 4.0, 0.0), gust_start=1.0, gust_duration=2.0)
    sim = Simulator(vehicle, gust, make_state((0.0, 0.0, 1e4)))
    sim.advance_to(2.0, (0.0,) * 4)            # middle of the 1-cosine: the peak
    assert sim.wind_w == pytest.approx((0.0, 4.0, 0.0))


# -- energy ---------------------------------------------------------------------------------------
def test_energy_is_the_motor_power_integral_of_the_trim(vehicle):
    sol, x0 = _relaxed_hover_state(vehicle)
    # hand computation, eqs. (prop_f) and (motor_power): P = 2 k_tau f |omega|
    r, w = sol.omega_body[2], sol.rotor_speeds[0]
    f = vehicle.bet_constant * (vehicle.blade_radius ** 3 * (w + r) ** 2 / 3
                                + vehicle.blade_radius * (r * vehicle.arm_length) ** 2 / 2)
    power = 2.0 * vehicle.reaction_torque_coefficient * f * abs(w)
    assert power == pytest.approx(44.93, abs=0.005)
    sim = Simulator(vehicle, QUIET, x0)
    sim.schedule_failure((4,), 0.0)
    sim.advance_to(0.5, sol.rotor_speeds)
    assert sim.energy == pytest.approx(power * 0.5, rel=1e-7)


# -- configuration --------------------------------------------------------------------------------
def test_shipped_sim_config_loads():
    cfg = load_sim_config()
    assert cfg.dt == 0.001 and cfg.imu_rate == 1000.0


@pytest.mark.parametrize('data, words', [
    ({'dtt': 0.001}, ['unknown key', 'dtt']),
    ({'dt': -1.0}, ['dt', '-1.0']),
    ({'dt': 0.05}, ['dt', 'too coarse']),
    ({'imu_rate': 5000.0}, ['imu_rate', '5000']),
    ({'gyro_noise': 'high'}, ['gyro_noise', 'high']),
    ({'wind': [1.0, 2.0]}, ['wind', '3 numbers']),
    ({'failure_decay': 'slow'}, ['failure_decay', 'slow']),
    ({'noise': 'yes'}, ['noise', 'yes']),
    ({'seed': 1.5}, ['seed', '1.5']),
    ({'turbulence_time_constant': [1.0, 0.0, 1.0]}, ['turbulence_time_constant[1]', '> 0']),
])
def test_bad_sim_config_names_key_and_value(data, words):
    with pytest.raises(SimConfigError) as err:
        sim_config_from_mapping(data, where='sim.yaml')
    for w in words:
        assert w in str(err.value)
    assert str(err.value).startswith('sim.yaml')
