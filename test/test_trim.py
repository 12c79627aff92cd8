"""Relaxed-hover trim: the paper's numbers, hand-derived balances, symmetry, infeasible cases."""

import math

import numpy as np
import pytest

from quad_emergency.core import trim
from quad_emergency.core.trim import (TrimInputError, best_relaxed_hover, max_advance_ratio,
                                      reverse_flow_error, solve_relaxed_hover)


@pytest.fixture(scope='module')
def paper(vehicle):
    return solve_relaxed_hover(vehicle, (4,), rho=0.0, tilt=0.4)


def test_paper_minimum_power_hover(paper):
    # eq. (min_power_hover_sol): each within 0.5 %.
    assert paper.feasible, paper.reason
    assert paper.power == pytest.approx(44.9, rel=5e-3)
    assert paper.omega_body[2] == pytest.approx(-95.47, rel=5e-3)
    assert paper.rotor_speeds[0] == pytest.approx(-499.2, rel=5e-3)
    assert paper.rotor_speeds[2] == pytest.approx(-499.2, rel=5e-3)
    assert paper.rotor_speeds[1] == 0.0 and paper.rotor_speeds[3] == 0.0
    assert paper.thrusts[0] == pytest.approx(2.66, rel=5e-3)
    assert paper.n == pytest.approx((0.0, 0.0, 1.0), abs=1e-9)
    assert paper.residual_max <= 1e-9


def test_weight_and_yaw_balance_by_hand(vehicle, paper):
    a, arm, g, m = 0.4, vehicle.arm_length, vehicle.gravity, vehicle.mass
    f = m * g / (2.0 * math.cos(a))                       # weight on n = z
    assert paper.thrusts[0] == pytest.approx(f, rel=1e-9)
    # yaw: tilt lever -2 l sin(a) f, reaction +2 k_tau f (R1/R3 spin negative), drag -beta r
    r = 2.0 * f * (vehicle.reaction_torque_coefficient - arm * math.sin(a)) / vehicle.yaw_drag
    assert paper.omega_body[2] == pytest.approx(r, rel=1e-9)
    # eq. (prop_f) as printed, solved for omega with this r
    k, rb = vehicle.bet_constant, vehicle.blade_radius
    w = paper.rotor_speeds[0]
    printed = k * (rb ** 3 * w ** 2 / 3 + rb ** 3 * r ** 2 / 3 + rb * r ** 2 * arm ** 2 / 2
                   + 2 * rb ** 3 * r * w / 3)
    assert printed == pytest.approx(f, rel=1e-9)
    # eq. (motor_power)
    assert paper.power == pytest.approx(2 * vehicle.reaction_torque_coefficient * f * abs(w))


def test_tau_p_is_eq_prop_tau_in_the_motor_frame(vehicle, paper):
    k, rb, arm = vehicle.bet_constant, vehicle.blade_radius, vehicle.arm_length
    r, w = paper.omega_body[2], paper.rotor_speeds[0]
    magnitude = k * (rb ** 3 * r * arm * w + rb ** 3 * r ** 2 * arm) / 3.0
    assert magnitude == pytest.approx(0.0619, abs=1e-4)
    for i in (0, 2):       # both along -y of their own motor frame, cancelling in the body
        assert paper.tau_p[i] == pytest.approx((0.0, -magnitude, 0.0), abs=1e-12)
    assert np.sum(paper.tau_p_body, axis=0) == pytest.approx([0, 0, 0], abs=1e-12)


@pytest.mark.parametrize('rho,tilt', [(0.0, 0.4), (0.3, 0.0), (0.7, 0.4), (0.0, 0.0)])
def test_symmetry_over_the_failed_rotor(vehicle, rho, tilt):
    ref = solve_relaxed_hover(vehicle, (4,), rho=rho, tilt=tilt)
    assert ref.residual_max <= 1e-9
    for k in (1, 2, 3):
        sol = solve_relaxed_hover(vehicle, (k,), rho=rho, tilt=tilt)
        assert sol.residual_max <= 1e-9
        assert sol.power == pytest.approx(ref.power, rel=1e-6)
        assert sol.rotor_speeds[k - 1] == 0.0
        # R1/R3 failures spin the body the other way (mirror image)
        assert abs(sol.omega_body[2]) == pytest.approx(abs(ref.omega_body[2]), rel=1e-6)


def test_two_opposing_rotors_is_the_rho_zero_case(vehicle, paper):
    both = solve_relaxed_hover(vehicle, (2, 4), rho=0.0)
    assert both.feasible and both.power == pytest.approx(paper.power, rel=1e-12)
    bad = solve_relaxed_hover(vehicle, (2, 4), rho=0.5)
    assert not bad.feasible and 'rho must be 0' in bad.reason


def test_infeasible_cases_say_why(vehicle):
    adjacent = solve_relaxed_hover(vehicle, (3, 4))
    assert not adjacent.feasible and 'two adjacent rotors' in adjacent.reason
    from dataclasses import replace
    weak = replace(vehicle, max_rotor_speed=450.0)      # the hover needs 499.2 rad/s
    sol = solve_relaxed_hover(weak, (4,))
    assert not sol.feasible and 'max_rotor_speed' in sol.reason
    heavy = replace(vehicle, mass=1.0)                   # spins so fast that mu > bound
    sol = solve_relaxed_hover(heavy, (4,))
    assert not sol.feasible and 'advance ratio' in sol.reason
    none = solve_relaxed_hover(vehicle, (4,), rho=4.0, tilt=0.4)
    assert not none.feasible and 'no convergence' in none.reason
    assert math.isnan(none.power)


@pytest.mark.parametrize('failed,rho', [((5,), 0.0), ((1, 1), 0.0), ((1, 2, 3), 0.0),
                                        ((4,), -0.1), ((4,), float('nan'))])
def test_bad_input_is_an_error(vehicle, failed, rho):
    with pytest.raises(TrimInputError):
        solve_relaxed_hover(vehicle, failed, rho=rho)


def test_reverse_flow_error_against_numerical_integration():
    # Signed lift (sign(U) U^2) vs eq. (prop_f)'s U^2 over the disc, U = x + mu sin(psi).
    for mu in (0.2, 0.39, 0.8):
        x = (np.arange(2000) + 0.5) / 2000
        psi = (np.arange(720) + 0.5) / 720 * 2 * np.pi
        u = x[None, :] + mu * np.sin(psi)[:, None]
        model = np.mean(u * u)
        signed = np.mean(np.sign(u) * u * u)
        assert reverse_flow_error(mu) == pytest.approx((model - signed) / model, rel=2e-3)
    assert max_advance_ratio(0.01) == pytest.approx(0.299, abs=1e-3)
    assert trim.DEFAULT_MAX_ADVANCE_RATIO == pytest.approx(0.386, abs=1e-3)


def test_best_rho_alpha_zero_is_near_the_paper(vehicle):
    best = best_relaxed_hover(vehicle, (4,), tilt=0.0)
    assert best.feasible
    assert best.power == pytest.approx(46.25, rel=5e-3)
    assert 0.25 < best.rho < 0.4
    zero = solve_relaxed_hover(vehicle, (4,), 0.0, tilt=0.0)
    assert zero.power == pytest.approx(54.0, rel=0.015)        # 53.36 W: see docs/model.md


def test_best_rho_stays_inside_the_rotor_model(vehicle, paper):
    best = best_relaxed_hover(vehicle, (4,), tilt=0.4)
    assert best.feasible and best.power <= paper.power
    assert np.nanmax(best.advance_ratio) <= trim.DEFAULT_MAX_ADVANCE_RATIO + 1e-6
    # A rotor turning backwards through the air (R2 at 5 rad/s, body at -95 rad/s) makes no
    # thrust: rho -> 0 is the rho = 0 hover, not a cheaper artefact.
    idle = solve_relaxed_hover(vehicle, (4,), rho=1e-4, tilt=0.4)
    # equal up to the idling rotor's own angular momentum (I_p * 5 rad/s): 1e-8 relative
    assert idle.thrusts[1] == 0.0 and idle.power == pytest.approx(paper.power, rel=1e-7)
    # Turning slowly forwards (112 rad/s against 84 rad/s of body spin) it would look cheaper
    # than the best valid hover; the advance-ratio bound rejects it.
    artefact = solve_relaxed_hover(vehicle, (4,), rho=0.05, tilt=0.4)
    assert artefact.residual_max <= 1e-9 and not artefact.feasible
    assert artefact.thrusts[1] > 0.0 and artefact.advance_ratio[1] > 5.0
    assert artefact.power < best.power and 'advance ratio' in artefact.reason


def test_fixed_yaw_rate_points(vehicle, paper):
    from quad_emergency.core.dynamics import QuadrotorModel
    from quad_emergency.core.trim import solve_fixed_yaw_rate
    at_hover = solve_fixed_yaw_rate(vehicle, (4,), paper.omega_body[2])
    assert abs(at_hover.yaw_accel) < 1e-9
    assert at_hover.rotor_speeds == pytest.approx(paper.rotor_speeds, rel=1e-9)
    # at r = 0 the yaw moment of R1/R3 is unbalanced: 2 f (k_tau - l sin a) / I_zz
    still = solve_fixed_yaw_rate(vehicle, (4,), 0.0)
    f = still.thrusts[0]
    izz = QuadrotorModel(vehicle).inertia_total_b[2, 2]
    expected = 2 * f * (vehicle.reaction_torque_coefficient
                        - vehicle.arm_length * math.sin(0.4)) / izz
    assert still.yaw_accel == pytest.approx(expected, rel=1e-6)
    assert still.omega_body[:2] == pytest.approx((0.0, 0.0), abs=1e-9)
    assert 2 * f * math.cos(0.4) == pytest.approx(vehicle.weight, rel=1e-9)


def test_a_relaxed_hover_is_solved_once_per_vehicle_and_arguments(vehicle):
    sol = solve_relaxed_hover(vehicle, (4,), rho=0.0, tilt=0.4)
    assert solve_relaxed_hover(vehicle, [4], 0.0, 0.4) is sol        # kept: a frozen value
    other = solve_relaxed_hover(vehicle, (4,), rho=0.1, tilt=0.4)
    assert other is not sol and other.rho == 0.1
    listed = solve_relaxed_hover(vehicle, (4,), 0.0, [0.4, -0.4, 0.4, -0.4])
    assert listed.rotor_speeds == sol.rotor_speeds                  # a list tilt: the same hover
    with pytest.raises(TrimInputError):                             # errors are not kept
        solve_relaxed_hover(vehicle, (4,), rho=-1.0)
    with pytest.raises(TrimInputError):
        solve_relaxed_hover(vehicle, (4,), rho=-1.0)
