"""Compiled control kernels (core/kernels: motor, fault_tolerant, nominal, frames).

Properties and closed forms of the laws as the compiled code computes them: the schedule
lookup at and between its nodes, eq. (balance_constraint_hover), the motor estimate's exact
first-order step, hover commands whose model thrust equals the weight, the compiled law equal
to its own Python function, and a law called from another compiled function.
"""

import math

import numpy as np
import pytest

from quad_emergency.core.control import (FaultTolerantConfig, FaultTolerantController,
                                         GainSchedule, MotorEstimate, NominalController)
from quad_emergency.core.kernels import fault_tolerant as ft
from quad_emergency.core.kernels import frames
from quad_emergency.core.kernels import motor as mk
from quad_emergency.core.kernels import nominal as nk
from quad_emergency.core.kernels.jit import njit
from quad_emergency.core.rotation import quat_from_axis_angle, quat_from_two_vectors
from quad_emergency.core.rotation import quat_to_rotmat
from quad_emergency.core.signals import OdometrySample

HOVER_SPEEDS = (-455.8, 455.8, -455.8, 455.8)     # [rad/s] 4-rotor hover of the shipped vehicle


@pytest.fixture(scope='module')
def small_schedule(vehicle):
    """Return a two-node schedule for rotor 4 with the relaxed hover r_bar on a node."""
    cfg = FaultTolerantConfig(schedule_points=2, schedule_span=(0.0, 1.01))
    return cfg, GainSchedule(vehicle, (4,), cfg)


def _hover_trim(schedule):
    """Return the schedule's trim at the relaxed hover (a node)."""
    return schedule.trims[int(np.argmin(np.abs(schedule.r_grid - schedule.r_bar)))]


def _table(n_r=5, n=6, seed=3):
    rng = np.random.default_rng(seed)
    return ft.pack_schedule(rng.normal(size=(n_r, 2, n)), rng.normal(size=(n_r, 4)),
                            rng.normal(size=(n_r, 3)), rng.normal(size=n_r),
                            rng.normal(size=n_r), rng.normal(size=(n_r, 3)),
                            rng.uniform(size=n_r))


def test_schedule_lookup_returns_the_nodes_and_clamps():
    table = _table()
    r0, dr = -2.0, 0.5
    out = np.empty(ft.SCH_SIZE)
    for j in range(table.shape[0]):
        ft.lookup(table, r0, dr, r0 + j * dr, out)
        np.testing.assert_array_equal(out, table[j])
    ft.lookup(table, r0, dr, r0 + 1.5 * dr, out)                 # halfway: the mean
    np.testing.assert_allclose(out, 0.5 * (table[1] + table[2]), rtol=0, atol=1e-15)
    ft.lookup(table, r0, dr, r0 - 7.0, out)
    np.testing.assert_array_equal(out, table[0])
    ft.lookup(table, r0, dr, r0 + 99.0 * dr, out)
    np.testing.assert_array_equal(out, table[-1])


def test_pack_schedule_pads_a_four_state_gain():
    table = _table(n=4)
    k = table[:, ft.SCH_K:ft.SCH_K + 2 * ft.MAX_STATES].reshape(-1, 2, ft.MAX_STATES)
    assert np.all(k[:, :, 4:] == 0.0) and np.all(k[:, :, :4] != 0.0)


def test_gain_schedule_lookup_is_the_kernel(small_schedule):
    _, s = small_schedule
    point = s.lookup(float(s.r_grid[1]))
    np.testing.assert_array_equal(point.k, s.designs[1].k)
    np.testing.assert_array_equal(point.n_bar, s.trims[1].n)
    assert point.diff == s.trims[1].diff and point.k.shape == (2, s.n_states)


def test_split_thrust_is_the_balance_constraint():
    c = (0.93, 0.91, 0.8)
    f_a, f_b = ft.split_thrust(5.0, 0.4, 0.6, *c)
    assert f_b - f_a == pytest.approx(0.4, abs=1e-15)
    assert c[0] * f_a + c[1] * f_b + c[2] * 0.6 == pytest.approx(5.0, rel=1e-15)


def test_motor_estimate_exact_first_order_step(vehicle):
    m = MotorEstimate(vehicle, (100.0, -100.0, 100.0, 0.0))
    assert m.advance(1.0).tolist() == [100.0, -100.0, 100.0, 0.0] and m.t == 1.0
    m.set_command((110.0, -100.0, 90.0, 0.0))
    dt = 1e-3
    speeds = m.advance(1.0 + dt)
    decay = 1.0 - math.exp(-dt / vehicle.motor_time_constant)
    np.testing.assert_allclose(speeds, [100.0 + 10.0 * decay, -100.0, 100.0 - 10.0 * decay,
                                        0.0], rtol=1e-15)
    assert m.advance(1.0 + dt) is not speeds and m.t == 1.0 + dt   # no time: no change
    np.testing.assert_array_equal(m.speeds, speeds)


def test_motor_estimate_slew_limit_and_stop(vehicle):
    m = MotorEstimate(vehicle, (0.0, 800.0, 3.0, -800.0))
    m.advance(0.0)
    m.set_command((800.0, 0.0, 0.0, -800.0))
    dt = 1e-3
    speeds = m.advance(dt)
    limit = vehicle.max_rotor_acceleration * dt
    assert speeds[0] == pytest.approx(min(limit, 800.0 * (1.0 - math.exp(
        -dt / vehicle.motor_time_constant))), rel=1e-15)
    assert speeds[2] == 0.0 and speeds[3] == -800.0          # commanded stop below 5 rad/s
    m.speeds[1] = 1.0                                          # the views write the state
    assert m.state[mk.SPEEDS + 1] == 1.0


def test_frames_match_the_numpy_helpers():
    q = quat_from_axis_angle((0.3, -1.0, 0.4), 0.7)
    np.testing.assert_allclose(np.reshape(frames.rotmat(2.0 * q), (3, 3)), quat_to_rotmat(q),
                               rtol=0, atol=1e-15)
    back = np.array(frames.quat_from_rotmat(tuple(quat_to_rotmat(q).ravel())))
    np.testing.assert_allclose(back, q if q[0] >= 0 else -q, atol=1e-15)
    b3 = np.array([0.2, -0.1, 0.97])
    b3 /= np.linalg.norm(b3)
    qd = np.array(frames.quat_from_b3_yaw(*b3, 0.8))
    rot = quat_to_rotmat(qd)
    np.testing.assert_allclose(rot[:, 2], b3, atol=1e-15)
    assert math.atan2(-rot[0, 1], rot[1, 1]) == pytest.approx(0.8, abs=1e-12)   # b2 heading


def _hover_odom(quat=(1.0, 0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0)):
    return OdometrySample(0.0, np.array([1.0, 2.0, 10.0]), np.zeros(3), np.array(quat),
                          np.array(omega))


def test_nominal_hover_command_carries_the_weight(vehicle):
    ctl = NominalController(vehicle)
    ctl.motor.reset(0.0, HOVER_SPEEDS)
    cmd = ctl.update(0.0, _hover_odom(), np.array([1.0, 2.0, 10.0]))
    force, torque, thrust = ctl.rotors.wrench(cmd, (0.0, 0.0, 0.0))
    assert force[2] == pytest.approx(vehicle.weight, rel=1e-12)
    np.testing.assert_allclose(torque, 0.0, atol=1e-12)
    np.testing.assert_allclose(thrust, ctl.status['thrusts'], rtol=1e-12)
    assert ctl.status['collective'] == pytest.approx(vehicle.weight, rel=1e-12)
    np.testing.assert_array_equal(ctl.motor.command, cmd)
    assert ctl.yaw_w == 0.0 and ctl.t_last == 0.0


def test_fault_tolerant_trim_command_carries_the_weight(vehicle, small_schedule):
    cfg, s = small_schedule
    tr = _hover_trim(s)
    assert tr.r == s.r_bar
    ctl = FaultTolerantController(vehicle, (4,), cfg, schedule=s)
    ctl.reset(0.0, tr.rotor_speeds)
    quat = quat_from_two_vectors(tr.n, (0.0, 0.0, 1.0))        # n_bar along world z
    cmd = ctl.update(0.0, _hover_odom(quat, tr.omega_body), np.array([1.0, 2.0, 10.0]))
    st = ctl.status
    np.testing.assert_allclose(st['u'], 0.0, atol=1e-6 * vehicle.weight)
    np.testing.assert_allclose(st['thrusts'], tr.thrusts, rtol=1e-7, atol=1e-9)
    force, _, _ = ctl.rotors.wrench(cmd, tr.omega_body)
    assert float(np.dot(force, tr.n)) == pytest.approx(vehicle.weight, rel=1e-7)
    assert cmd[3] == 0.0 and st['tilt_n'] == pytest.approx(0.0, abs=1e-7)
    assert st['r'] == tr.omega_body[2] and ctl.hold_acc is not None


@pytest.mark.parametrize('realised', [True, False])
def test_the_pair_answers_the_opposite_rotor_as_its_motor_realised_it(vehicle, small_schedule,
                                                                      realised):
    """At r_bar the positive-only opposite rotor is commanded off, but its motor is still
    spinning down from a spin-up pulse (estimate 500 rad/s). With ``split_on_realised_thrust``
    the pair's sum leaves room for the thrust it still makes: eq. (balance_constraint_hover)
    holds with the realised opposite thrust. Without, the pair carries the whole weight and
    the vehicle gets the opposite rotor's thrust on top."""
    from dataclasses import replace
    cfg, s = small_schedule
    tr = _hover_trim(s)
    ctl = FaultTolerantController(vehicle, (4,), replace(cfg, split_on_realised_thrust=realised),
                                  schedule=s)
    o = s.roles.opposite
    speeds = list(tr.rotor_speeds)
    speeds[o] = 500.0 * vehicle.rotor_spin[o]
    ctl.reset(0.0, speeds)
    quat = quat_from_two_vectors(tr.n, (0.0, 0.0, 1.0))
    cmd = ctl.update(0.0, _hover_odom(quat, tr.omega_body), np.array([1.0, 2.0, 10.0]))
    assert cmd[o] == 0.0                                    # commanded off at the hold
    _, _, realised_thrust = ctl.rotors.wrench(speeds, tr.omega_body)
    assert realised_thrust[o] > 0.05 * vehicle.weight
    f = ctl.status['thrusts']
    a, b = s.roles.adjacent
    axis = s.lookup(tr.r).axis_dot
    pair = axis[0] * f[a] + axis[1] * f[b]
    opposite = axis[2] * realised_thrust[o]
    if realised:
        assert pair + opposite == pytest.approx(vehicle.weight, rel=1e-9)
    else:
        assert pair == pytest.approx(vehicle.weight, rel=1e-9)


def _odom_arrays(odom):
    return (np.asarray(odom.pos_w, float), np.asarray(odom.vel_w, float),
            np.asarray(odom.quat_wxyz, float), np.asarray(odom.omega_b, float))


def test_compiled_laws_equal_their_python_functions(vehicle, small_schedule):
    cfg, s = small_schedule
    tilt = quat_from_axis_angle((1.0, 0.4, 0.0), 0.2)
    odom = OdometrySample(0.0, np.array([0.3, -0.4, 9.0]), np.array([0.5, -0.2, 0.3]), tilt,
                          np.array([0.8, -1.1, 0.6 * s.r_bar]))
    sp, vff, aff = np.array([0.0, 0.0, 10.0]), np.array([0.1, 0.0, 0.0]), np.zeros(3)
    nom = NominalController(vehicle)
    law = FaultTolerantController(vehicle, (4,), cfg, schedule=s)
    runs = {}
    for name, fn in (('jit', lambda f: f), ('python', lambda f: getattr(f, 'py_func', f))):
        for ctl, speeds in ((nom, HOVER_SPEEDS), (law, (-600.0, 500.0, -300.0, 0.0))):
            ctl.reset(0.0)
            ctl.motor.reset(0.0, speeds)
            ctl.yaw_w = None if ctl is law else 0.3
            if ctl is law:
                ctl.hold_acc = None
        out = []
        for k in range(3):
            t = 0.002 * k
            cmd_n, diag_n = np.empty(4), np.empty(nk.DIAG_SIZE)
            fn(nk.update)(nom.vp, nom.cfg, nom.state, nom.motor.state, t, *_odom_arrays(odom),
                          sp, vff, aff, cmd_n, diag_n, np.empty(nk.WORK_SIZE))
            cmd_f, diag_f = np.empty(4), np.empty(ft.DIAG_SIZE)
            fn(ft.update)(law.vp, law.cfg, s.table, law.state, law.motor.state, t,
                          *_odom_arrays(odom), sp, vff, cmd_f, diag_f,
                          np.empty(ft.WORK_SIZE))
            out.append(np.concatenate([cmd_n, diag_n, cmd_f, diag_f, nom.state, law.state]))
        runs[name] = np.array(out)
    np.testing.assert_allclose(runs['jit'], runs['python'], rtol=1e-12, atol=1e-12)


@njit
def _run_law_in_a_compiled_loop(vp, cfg, table, state, motor, steps, pos_w, vel_w, quat_wxyz,
                                omega_b, setpoint_w, velocity_w, cmd, diag):
    """Call the fault-tolerant law ``steps`` times at 500 Hz without returning to Python."""
    work = np.empty(ft.WORK_SIZE)
    for k in range(steps):
        ft.update(vp, cfg, table, state, motor, 0.002 * k, pos_w, vel_w, quat_wxyz, omega_b,
                  setpoint_w, velocity_w, cmd, diag, work)


def test_law_is_callable_from_compiled_code(vehicle, small_schedule):
    cfg, s = small_schedule
    tr = _hover_trim(s)
    odom = _hover_odom(quat_from_two_vectors(tr.n, (0.0, 0.0, 1.0)), tr.omega_body)
    ctl = FaultTolerantController(vehicle, (4,), cfg, schedule=s)
    ctl.reset(0.0, tr.rotor_speeds)
    cmd, diag = np.empty(4), np.empty(ft.DIAG_SIZE)
    _run_law_in_a_compiled_loop(ctl.vp, ctl.cfg, s.table, ctl.state, ctl.motor.state, 50,
                                *_odom_arrays(odom), np.array([1.0, 2.0, 10.0]), np.zeros(3),
                                cmd, diag)
    assert ctl.t_last == pytest.approx(0.098) and ctl.motor.t == pytest.approx(0.098)
    np.testing.assert_array_equal(ctl.motor.command, cmd)
    assert np.all(np.isfinite(cmd)) and cmd[3] == 0.0


def test_status_before_and_after_an_update(vehicle):
    ctl = NominalController(vehicle)
    assert ctl.status == {}
    ctl.update(0.0, _hover_odom(), (1.0, 2.0, 10.0))
    st = ctl.status
    assert set(st) == {'thrusts', 'torque', 'collective'}
    st['thrusts'][0] = -1.0                                 # a copy: the next read is intact
    assert ctl.status['thrusts'][0] > 0.0
