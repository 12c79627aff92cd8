"""Control design: allocation, trim, numerical Jacobian, LQR, schedule and config.

Every expected number here is derived by hand (docs/control.md, "Linearisation") from the
vehicle parameters, not taken from the code under test.
"""

import math
import re

import numpy as np
import pytest
import scipy.linalg

from quad_emergency.core.aero import RotorModel
from quad_emergency.core.control import (
    ControlDesignError, ControllerConfig, ControllerConfigError, FaultTolerantConfig,
    GainSchedule, LAG_AWARE_PRESET, PAPER_PRESET, controller_config_from_mapping, design,
    failure_roles, fade_weight, linearize, load_controller_config, quasi_trim,
    relaxed_hover_trim, riccati_residual, sampled_poles, speeds_for_thrusts, split_thrust,
    wrench_matrix)
from quad_emergency.core.control.lqr import closed_loop_poles
from quad_emergency.core.dynamics import QuadrotorModel
from quad_emergency.core.vehicle import load_vehicle

OMEGA_N = 0.8          # [rad/s] paper sec. V


@pytest.fixture(scope='module')
def vehicle():
    return load_vehicle()


@pytest.fixture(scope='module')
def hover4(vehicle):
    roles = failure_roles((4,))
    trim = relaxed_hover_trim(vehicle, roles)
    return roles, trim, linearize(vehicle, roles, trim)


@pytest.fixture(scope='module')
def schedule4(vehicle):
    return GainSchedule(vehicle, (4,))


def _pbh_margin(a, b):
    """Return min over eigenvalues l of A of sigma_min([A - l I, B]) (PBH test; 0: uncontrollable).

    Divided by the norm of [A, B] so that it compares across yaw rates.
    """
    n = a.shape[0]
    worst = min(np.linalg.svd(np.hstack([a - lam * np.eye(n), b]), compute_uv=False)[-1]
                for lam in np.linalg.eigvals(a))
    return worst / np.linalg.norm(np.hstack([a, b]), 2)


# -- allocation --------------------------------------------------------------------------------

def test_wrench_matrix_matches_rotor_model(vehicle):
    rotors = RotorModel(vehicle)
    mix = wrench_matrix(vehicle)
    for i in range(4):
        speeds = [0.0] * 4
        speeds[i] = vehicle.spin[i] * 450.0
        force, torque, thrust = rotors.wrench(speeds, (0.0, 0.0, 0.0))
        np.testing.assert_allclose(mix[:3, i] * thrust[i], force, atol=1e-12)
        np.testing.assert_allclose(mix[3:, i] * thrust[i], torque, atol=1e-12)
    # yaw column by hand: +-(l sin(0.4) - k_tau), R1/R3 negative
    yaw = 0.17 * math.sin(0.4) - 1.69e-2
    np.testing.assert_allclose(mix[5], [-yaw, yaw, -yaw, yaw], rtol=1e-12)


def test_allocation_inverts_prop_f_exactly(vehicle):
    rotors = RotorModel(vehicle)
    wanted = np.array([2.1, 0.7, 2.9, 1.3])
    for omega_b, v_b in (((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
                         ((0.3, -0.2, -95.47), (0.0, 0.0, 0.0)),
                         ((0.0, 0.0, 20.0), (4.0, -1.5, 0.3))):
        speeds = speeds_for_thrusts(rotors, wanted, omega_b, v_b, vehicle.max_rotor_speed)
        assert np.all(np.sign(speeds) == vehicle.spin)
        _, _, thrust = rotors.wrench(speeds, omega_b, v_b)
        np.testing.assert_allclose(thrust, wanted, rtol=1e-12)


def test_split_thrust_keeps_difference_and_total():
    f_a, f_b = split_thrust(5.0, 0.4, 0.6, (0.9, 0.9, 0.8))
    assert f_b - f_a == pytest.approx(0.4)
    assert 0.9 * f_a + 0.9 * f_b + 0.8 * 0.6 == pytest.approx(5.0)


# -- trims ------------------------------------------------------------------------------------

def test_relaxed_hover_trim_is_the_papers(hover4):
    _, trim, _ = hover4
    assert trim.r == pytest.approx(-95.47, abs=0.01)            # paper eq. (min_power_hover_sol)
    assert trim.rotor_speeds[0] == pytest.approx(-499.2, abs=0.05)
    assert trim.thrusts[0] == pytest.approx(2.66, abs=0.005)
    np.testing.assert_allclose(trim.n, (0.0, 0.0, 1.0), atol=1e-9)
    assert abs(trim.yaw_accel) < 1e-6


def test_quasi_trim_at_fixed_yaw_rate(vehicle):
    roles = failure_roles((4,))
    tr = quasi_trim(vehicle, roles, -30.0)
    assert tr.omega_body[:2] == pytest.approx((0.0, 0.0), abs=1e-9)    # symmetric pair
    # weight carried along n: 2 f cos(0.4) = m g
    assert tr.thrusts[0] == pytest.approx(0.5 * 9.81 / (2 * math.cos(0.4)), rel=1e-9)
    # still spinning up: the pair's yaw moment exceeds the drag -beta r
    yaw = -2 * tr.thrusts[0] * (0.17 * math.sin(0.4) - 1.69e-2) + 2.75e-3 * 30.0
    assert tr.yaw_accel < 0.0
    assert tr.yaw_accel * QuadrotorModel(vehicle).inertia_total_b[2, 2] == pytest.approx(
        yaw, rel=1e-3)


def test_two_adjacent_failures_rejected():
    with pytest.raises(ControlDesignError):
        failure_roles((1, 2))


# -- linearisation ------------------------------------------------------------------------------

def test_b_matches_the_papers_structure(vehicle, hover4):
    _, trim, lin = hover4
    model = QuadrotorModel(vehicle)
    i_xx, i_yy = model.inertia_total_b[0, 0], model.inertia_total_b[1, 1]
    l, s, c = 0.17, math.sin(0.4), math.cos(0.4)
    k_bet = 1.225 * 0.03 * 1.022 * 0.08 ** 3 / 3.0       # rho_a c C_L R^3 / 3
    r = trim.r
    big = trim.rotor_speeds[0] + r                       # Omega = omega + r
    # pitch per newton of u1 = df3 - df1: lever arm l cos(a) plus d(tau_p)/df = r l / (2 Omega)
    b_q = (l * c + r * l / (2 * big)) / i_yy
    # roll per newton: the tilted rotors' angular momentum, r I_p sin(a) / (2 K Omega)
    b_p = r * 1.5e-5 * s / (2 * k_bet * big) / i_xx
    np.testing.assert_allclose(lin.b[:, 0], [b_p, b_q, 0.0, 0.0], rtol=1e-6, atol=1e-6)
    # the paper's B = l / I_xx [[0, 1], [1, 0], 0, 0]: same pitch entry within 1 %
    assert lin.b[1, 0] == pytest.approx(0.17 / 3.2e-3, rel=0.01)
    # reaction of the rotor acceleration (the term the paper drops), eq. (rot_motion)
    e_q = -1.5e-5 * s / (2 * k_bet * big) / i_yy
    assert lin.e[1, 0] == pytest.approx(e_q, rel=1e-5)


def test_a_gyroscopic_and_kinematic_entries(vehicle, hover4):
    _, trim, lin = hover4
    model = QuadrotorModel(vehicle)
    i_xx, i_yy, i_zz = np.diag(model.inertia_total_b)
    r = trim.r
    h_z = 1.5e-5 * math.cos(0.4) * (trim.rotor_speeds[0] + trim.rotor_speeds[2])
    expected = np.array([
        [0.0, -((i_zz - i_yy) * r + h_z) / i_xx, 0.0, 0.0],
        [((i_zz - i_xx) * r + h_z) / i_yy, 0.0, 0.0, 0.0],
        [0.0, -1.0, 0.0, r],                 # n_x' = r n_y - q n_z
        [1.0, 0.0, -r, 0.0],                 # n_y' = p n_z - r n_x
    ])
    np.testing.assert_allclose(lin.a, expected, rtol=1e-6, atol=1e-5)
    # the paper's (I_zz - I_xx) / I_xx r_bar without rotors is 68.6: the rotors add 6 %
    assert lin.a[0, 1] == pytest.approx(72.89, abs=0.01)


def test_controllability_along_the_spin_up(vehicle):
    roles = failure_roles((4,))
    at_hover = linearize(vehicle, roles, quasi_trim(vehicle, roles, -95.47))
    at_rest = linearize(vehicle, roles, quasi_trim(vehicle, roles, -1e-4))
    assert _pbh_margin(at_hover.a, at_hover.b[:, :1]) > 5e-4          # u1 alone suffices
    assert _pbh_margin(at_rest.a, at_rest.b[:, :1]) < 1e-5            # u1 alone does not
    assert _pbh_margin(at_rest.a, at_rest.b) > 1e-2                   # rotor 2 as u2 does


def test_u1_alone_loses_controllability_near_wobble_resonance(vehicle):
    roles = failure_roles((4,))
    margins = {}
    for r in np.arange(-25.0, -14.0, 0.25):
        lin = linearize(vehicle, roles, quasi_trim(vehicle, roles, float(r)))
        margins[float(r)] = _pbh_margin(lin.a, lin.b[:, :1])
    worst = min(margins, key=margins.get)
    # wobble frequency |(I_zz - I_xx) r + h_z| / I_xx equals |r| at r = h_z / (2 I_xx - I_zz)
    tr = quasi_trim(vehicle, roles, worst)
    i_xx, _, i_zz = np.diag(QuadrotorModel(vehicle).inertia_total_b)
    h_z = 1.5e-5 * math.cos(0.4) * (tr.rotor_speeds[0] + tr.rotor_speeds[2])
    assert worst == pytest.approx(h_z / (2 * i_xx - i_zz), abs=0.3)
    assert -20.0 < worst < -18.5                 # conventions.md: near r = -19.7 rad/s
    assert margins[worst] < 0.01 * max(margins.values())


# -- LQR ----------------------------------------------------------------------------------------

@pytest.mark.parametrize('preset', [PAPER_PRESET, LAG_AWARE_PRESET])
def test_lqr_gain_solves_the_riccati_equation(vehicle, hover4, preset):
    roles, _, lin = hover4
    dsg = design(lin, roles, preset, vehicle.motor_time_constant)
    assert riccati_residual(dsg) < 1e-8 * np.max(np.abs(dsg.riccati))
    s = scipy.linalg.solve_continuous_are(dsg.a, dsg.b, dsg.q, dsg.r)
    np.testing.assert_allclose(dsg.riccati, s, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(dsg.k[:1], np.linalg.solve(dsg.r, dsg.b.T @ s), rtol=1e-6,
                               atol=1e-9)
    np.testing.assert_allclose(np.sort_complex(closed_loop_poles(dsg.a, dsg.b, dsg.k)),
                               np.sort_complex(dsg.poles), rtol=1e-6)


def test_paper_preset_poles_are_stable_but_too_slow(vehicle, hover4):
    roles, _, lin = hover4
    dsg = design(lin, roles, PAPER_PRESET, vehicle.motor_time_constant)
    assert dsg.inputs == 1 and dsg.r[0, 0] == 5.0                   # rho = 0: R = 5
    slow = dsg.poles[np.argmax(dsg.poles.real)]
    assert slow.real == pytest.approx(-0.24, abs=0.01)              # conventions.md
    assert abs(slow.imag) == pytest.approx(95.5, abs=0.2)
    # on the plant with the 20 ms thrust lag, sampled at 500 Hz, still stable, still slow
    a6, b6 = lin.with_thrust_lag(vehicle.motor_time_constant)
    k6 = np.hstack([dsg.k, np.zeros((2, 2))])
    true = sampled_poles(a6, b6[:, :1], k6, 1.0 / 500.0)
    assert np.all(true.real < 0.0)
    assert -true.real.max() < OMEGA_N               # slower than the position loop


def test_lag_aware_preset_meets_the_time_scale_rule(vehicle, hover4):
    roles, _, lin = hover4
    dsg = design(lin, roles, LAG_AWARE_PRESET, vehicle.motor_time_constant)
    assert dsg.a.shape == (6, 6)
    slowest = -dsg.poles.real.max()
    assert 4.0 * OMEGA_N <= slowest <= 6.0 * OMEGA_N             # conventions.md rule
    true = sampled_poles(dsg.a, dsg.b, dsg.k, 1.0 / 500.0)
    assert np.all(true.real < -4.0 * OMEGA_N)


# -- gain schedule -----------------------------------------------------------------------------

def test_fade_weight():
    assert fade_weight(0.0, 20, 50) == 1.0
    assert fade_weight(20.0, 20, 50) == 1.0
    assert fade_weight(35.0, 20, 50) == pytest.approx(0.5)
    assert fade_weight(50.0, 20, 50) == 0.0
    assert fade_weight(95.0, 20, 50) == 0.0


def test_schedule_covers_the_spin_up(schedule4):
    s = schedule4
    assert s.r_grid.min() < s.r_bar < 0.0 < s.r_grid.max()
    assert s.positive_only
    at_rest = s.lookup(0.0)
    assert at_rest.weight == 1.0 and np.any(at_rest.k[1] != 0.0)
    spun = s.lookup(s.r_bar)
    assert spun.weight == 0.0 and np.all(spun.k[1] == 0.0)
    for d in s.designs:
        assert np.all(d.poles.real < 0.0)
    # interpolation returns the stored gain at a grid point
    i = len(s.r_grid) // 3
    np.testing.assert_allclose(s.lookup(float(s.r_grid[i])).k, s.designs[i].k, atol=1e-12)


def test_every_rotor_gets_the_same_closed_loop(vehicle):
    small = FaultTolerantConfig(schedule_points=2, schedule_span=(0.0, 1.01))
    poles = {}
    for k in (1, 2, 3, 4):
        _, dk = GainSchedule(vehicle, (k,), small).design_at_hover()
        poles[k] = np.sort(np.abs(dk.poles))
        assert np.all(dk.poles.real < 0.0)
    for k in (1, 2, 3):
        np.testing.assert_allclose(poles[k], poles[4], rtol=1e-6)


# -- configuration -------------------------------------------------------------------------------

def test_shipped_config_equals_the_defaults():
    assert load_controller_config() == ControllerConfig()


@pytest.mark.parametrize('mapping, key', [
    ({'rate_hz': 200.0}, 'rate_hz'),
    ({'nominal': {'rate_gain': [1.0, 2.0]}}, 'rate_gain'),
    ({'fault_tolerant': {'damping': -0.65}}, 'damping'),
    ({'fault_tolerant': {'preset': 'nope'}}, 'preset'),
    ({'fault_tolerant': {'second_input': 'yes'}}, 'second_input'),
    ({'fault_tolerant': {'fade_start': 60.0}}, 'fade_start'),
    ({'fault_tolerant': {'presets': {'x': {'q': [1, 1, 1, 1], 'r': [0.0, 1.0]}},
                         'preset': 'x'}}, 'r[0]'),
    ({'fault_tolerant': {'lqr': 1}}, 'lqr'),
])
def test_bad_config_names_the_key(mapping, key):
    with pytest.raises(ControllerConfigError, match=re.escape(key)):
        controller_config_from_mapping(mapping)
