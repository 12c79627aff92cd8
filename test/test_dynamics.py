"""Equations of motion and rotor model checked against invariants and hand computations."""

from dataclasses import replace

import numpy as np
import pytest

from quad_emergency.core.aero import RotorModel
from quad_emergency.core.dynamics import QuadrotorModel, make_state, rk4_step
from quad_emergency.core.rotation import quat_to_rotmat
from quad_emergency.core.trim import solve_relaxed_hover


def test_stopped_or_reversed_rotor_makes_nothing(vehicle):
    rotors = RotorModel(vehicle)
    force, torque, thrust = rotors.wrench([0.0, -300.0, 0.0, 0.0], (0.0, 0.0, -95.0))
    assert thrust == [0.0, 0.0, 0.0, 0.0]
    assert force == (0.0, 0.0, 0.0) and torque == (0.0, 0.0, 0.0)


def test_speed_for_thrust_inverts_prop_f(vehicle):
    rotors = RotorModel(vehicle)
    for i, r, v in [(0, -95.0, (0.0, 0.0, 0.0)), (1, 20.0, (3.0, -1.0, 0.0)), (3, 0.0, (0, 0, 0))]:
        omega_b = (0.1, -0.2, r)
        uxy = rotors.pos[i]
        ux, uy = v[0] - r * uxy[1], v[1] + r * uxy[0]
        w = rotors.speed_for_thrust(1.7, i, r, ux * ux + uy * uy)
        assert vehicle.spin[i] * w > 0
        speeds = [0.0] * 4
        speeds[i] = w
        assert rotors.wrench(speeds, omega_b, v)[2][i] == pytest.approx(1.7, rel=1e-12)
    assert rotors.speed_for_thrust(-1.0, 0, 0.0) == 0.0


def test_relaxed_hover_is_an_equilibrium(vehicle):
    sol = solve_relaxed_hover(vehicle, (4,), 0.0)
    model = QuadrotorModel(vehicle)
    x = make_state(pos_w=(0, 0, 10), omega_b=sol.omega_body, rotor_speed=sol.rotor_speeds)
    xdot = model.derivative(x, sol.rotor_speeds)
    assert np.abs(xdot[10:]).max() < 1e-9          # body rates and rotors constant
    assert abs(xdot[5]) < 1e-9                      # vertical acceleration zero


def test_nominal_hover_speeds_hold_the_weight(vehicle):
    untilted = vehicle.with_tilt(0.0)
    model = QuadrotorModel(untilted)
    w = np.sqrt(untilted.weight / 4 / (untilted.bet_constant * untilted.blade_radius ** 3 / 3))
    speeds = untilted.spin * w
    xdot = model.derivative(make_state(rotor_speed=speeds), speeds)
    assert np.abs(xdot[3:6]).max() < 1e-12 and np.abs(xdot[10:]).max() < 1e-12


def test_free_rigid_body_conserves_momentum_and_energy(vehicle):
    # No rotors, no drag: world angular momentum and kinetic energy are invariants.
    free = replace(vehicle, rotational_drag=(0.0, 0.0, 0.0), yaw_drag=0.0,
                   translational_drag=(0.0, 0.0, 0.0))
    model = QuadrotorModel(free)
    x = make_state(omega_b=(3.0, -1.0, 8.0))
    inertia = model.inertia_total_b

    def invariants(state):
        omega = state[10:13]
        h_w = quat_to_rotmat(state[6:10]) @ (inertia @ omega)
        return h_w, 0.5 * omega @ inertia @ omega

    h0, e0 = invariants(x)
    for _ in range(2000):
        x = rk4_step(model, x, 1e-3, (0.0,) * 4)
    h1, e1 = invariants(x)
    assert np.allclose(h1, h0, rtol=1e-7, atol=1e-10)
    assert e1 == pytest.approx(e0, rel=1e-7)
    assert x[5] == pytest.approx(-free.gravity * 2.0, rel=1e-9)      # free fall


def test_rotor_acceleration_reacts_on_the_body(vehicle):
    # Spinning a rotor up pushes the body the other way about the rotor's (tilted) axis.
    model = QuadrotorModel(vehicle.with_tilt(0.0))
    wdot, _ = model.angular_acceleration((0, 0, 0), (0, 0, 0, 0), (-1000.0, 0, 0, 0))
    izz = model.inertia_total_b[2, 2]
    assert wdot[2] == pytest.approx(vehicle.rotor_inertia_zz * 1000.0 / izz, rel=1e-12)


def test_make_state_rejects_bad_input():
    with pytest.raises(ValueError, match='unit quaternion'):
        make_state(quat_wxyz=(1.0, 1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match='non-finite'):
        make_state(pos_w=(np.nan, 0.0, 0.0))
