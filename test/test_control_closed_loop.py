"""Closed-loop runs of the controllers on the simulator (core.sim, RK4 at 1 kHz, no noise).

The helper below drives :class:`~quad_emergency.core.sim.Simulator` with perfect sensors: the
controller's commands are held between its samples, a failed rotor stops at ``t_fail``
(spinning down with the motor lag), and the controller learns of it ``delay`` seconds later.
"""

import math

import numpy as np
import pytest

from quad_emergency.core.control import (
    FAULT_TOLERANT, NOMINAL, ControlDesignError, ControllerConfig, FaultTolerantConfig,
    FlightController)
from quad_emergency.core.dynamics import make_state
from quad_emergency.core.rotation import quat_from_axis_angle
from quad_emergency.core.signals import OdometrySample
from quad_emergency.core.sim import Simulator, load_sim_config
from quad_emergency.core.trim import solve_relaxed_hover
from quad_emergency.core.vehicle import load_vehicle

HOVER_SPEEDS = (-455.8, 455.8, -455.8, 455.8)     # [rad/s] 4-rotor hover of the shipped vehicle


def closed_loop(vehicle, ctl, x0, duration, setpoint, failed=None, t_fail=None, delay=0.02,
                velocity=None, hold_after_failure=None, dt=1e-3):
    """Run ``ctl`` on the model; return the log (t, 17 states) as an array (n, 18).

    ``setpoint`` and ``velocity`` are callables of t; after the declaration the setpoint is
    ``hold_after_failure`` (if given) and the velocity feed-forward stops.
    """
    still = dict(noise=False, dt=dt, wind=(0.0, 0.0, 0.0), turbulence_std=(0.0, 0.0, 0.0),
                 gust_amplitude=(0.0, 0.0, 0.0))
    sim = Simulator(vehicle, load_sim_config().with_overrides(**still), x0)
    if failed is not None:
        sim.schedule_failure((failed,), t_fail, decay='lag')
    steps = int(round(duration / dt))
    log = np.zeros((steps + 1, 18))
    declared = False
    for k in range(steps + 1):
        t = sim.t
        log[k, 0], log[k, 1:] = t, sim.state
        if k == steps:
            break
        if failed is not None and not declared and t >= t_fail + delay - 1e-9:
            ctl.declare_failure((failed,), t)
            declared = True
        sp = setpoint(t)
        vff = velocity(t) if velocity is not None and not declared else None
        if declared and hold_after_failure is not None:
            sp = hold_after_failure
        sim.step(ctl.update(t, sim.odometry(), sp, vff))
        assert np.all(np.isfinite(sim.state)), f'state diverged at t = {t}'
    return log


FIG5_GOAL = np.array([-5.0, 2.0, 16.0])      # [m] paper Fig. 5: d_des from d0 = (0, 0, 10)


def fig5_step(vehicle, fc, duration):
    """Run the paper's Fig. 5 step with ``fc`` (rotor 4 failed from the start, at the trim)."""
    hover = solve_relaxed_hover(vehicle, (4,), 0.0)
    fc.set_rotor_speeds(0.0, hover.rotor_speeds)
    fc.declare_failure((4,), 0.0)
    x0 = make_state(pos_w=(0.0, 0.0, 10.0), omega_b=hover.omega_body,
                    rotor_speed=hover.rotor_speeds)
    return closed_loop(vehicle, fc, x0, duration, lambda t: FIG5_GOAL)


def failure_run(vehicle, rotor, cruise, t_fail=3.0, delay=0.02, duration=20.0):
    """Fail ``rotor`` in hover at (0, 0, 50) m or in 5 m/s cruise along +x; return (log, hold).

    The controller learns of it ``delay`` later and is asked to hold the position it had then.
    """
    fc = FlightController(vehicle, ControllerConfig(precompute_failures=(rotor,)))
    speed = 5.0 if cruise else 0.0
    start = np.array([0.0, 0.0, 50.0])
    direction = np.array([1.0, 0.0, 0.0])
    hold = start + speed * (t_fail + delay) * direction
    x0 = make_state(pos_w=start, vel_w=speed * direction, rotor_speed=HOVER_SPEEDS)
    log = closed_loop(vehicle, fc, x0, duration, lambda t: start + speed * t * direction,
                      failed=rotor, t_fail=t_fail, delay=delay,
                      velocity=lambda t: speed * direction, hold_after_failure=hold)
    return log, hold


def tilt_deg(log):
    """Return the angle [deg] between body z (the spin axis n_bar here) and world z."""
    _, qx, qy, _ = log[:, 7:11].T
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (qx * qx + qy * qy), -1.0, 1.0)))


def failure_metrics(log, t_fail, goal, radius=1.0):
    """Return altitude loss [m], peak tilt [deg], time after failure until held in radius [s]."""
    t = log[:, 0]
    after = t >= t_fail
    z0 = np.interp(t_fail, t, log[:, 3])
    err = np.linalg.norm(log[:, 1:4] - goal, axis=1)
    out = np.where(after & (err > radius))[0]
    settle = 0.0 if not len(out) else (math.inf if out[-1] == len(t) - 1
                                       else t[out[-1]] - t_fail)
    return z0 - log[after, 3].min(), tilt_deg(log)[after].max(), settle


@pytest.fixture(scope='module')
def vehicle():
    return load_vehicle()


@pytest.fixture(scope='module')
def schedules(vehicle):
    """Gain schedules shared by the tests (building one takes about 0.5 s)."""
    return FlightController(vehicle, ControllerConfig(precompute_failures=(4,))).schedules


def _controller(vehicle, schedules, **ft):
    cfg = ControllerConfig(precompute_failures=(),
                           fault_tolerant=FaultTolerantConfig(**ft))
    return FlightController(vehicle, cfg, schedules=schedules if not ft else None)


def test_supervisor_runs_at_its_own_rate(vehicle):
    fc = FlightController(vehicle, ControllerConfig(precompute_failures=()))
    odom = OdometrySample(0.0, np.array([0.0, 0.0, 10.0]), np.zeros(3),
                          np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3))
    goal = np.array([0.3, 0.0, 10.0])
    first = fc.update(0.000, odom, goal).copy()
    fc.nominal.integral[:] = 0.5                       # would change a recomputed command
    held = fc.update(0.001, odom, goal)
    np.testing.assert_array_equal(held, first)         # 1 kHz caller, 500 Hz law
    new = fc.update(0.002, odom, goal)
    assert not np.array_equal(new, first)
    assert fc.mode == NOMINAL


def test_declare_failure_switches_law(vehicle, schedules):
    fc = _controller(vehicle, schedules)
    fc.declare_failure((4,), 1.0)
    assert fc.mode == FAULT_TOLERANT and fc.failed_rotors == (4,)
    odom = OdometrySample(1.0, np.array([0.0, 0.0, 10.0]), np.zeros(3),
                          np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3))
    cmd = fc.update(1.0, odom, np.array([0.0, 0.0, 10.0]))
    assert cmd[3] == 0.0                                # the failed rotor is not used
    assert cmd[0] < 0.0 and cmd[2] < 0.0                # the pair turns its own way
    with pytest.raises(ControlDesignError):
        fc.declare_failure((3, 4), 1.1)                 # two adjacent rotors: no design


def test_nominal_hover_converges(vehicle):
    fc = FlightController(vehicle, ControllerConfig(precompute_failures=()))
    x0 = make_state(pos_w=(0.3, -0.2, 49.5), quat_wxyz=quat_from_axis_angle((1, 1, 0), 0.2),
                    rotor_speed=HOVER_SPEEDS)
    goal = np.array([0.0, 0.0, 50.0])
    log = closed_loop(vehicle, fc, x0, 6.0, lambda t: goal)
    err = np.linalg.norm(log[:, 1:4] - goal, axis=1)
    assert err[-1] < 0.05
    assert err[log[:, 0] > 3.0].max() < 0.15
    assert np.abs(log[-1, 11:14]).max() < 0.05          # rates settled
    assert tilt_deg(log)[-1] < 0.5


def test_relaxed_hover_converges_from_a_tilt_error(vehicle, schedules):
    hover = solve_relaxed_hover(vehicle, (4,), 0.0)
    fc = _controller(vehicle, schedules)
    fc.set_rotor_speeds(0.0, hover.rotor_speeds)
    fc.declare_failure((4,), 0.0)
    x0 = make_state(pos_w=(0.0, 0.0, 10.0), quat_wxyz=quat_from_axis_angle((1, 0, 0), 0.05),
                    omega_b=hover.omega_body, rotor_speed=hover.rotor_speeds)
    goal = np.array([0.0, 0.0, 10.0])
    log = closed_loop(vehicle, fc, x0, 4.0, lambda t: goal)
    tilt = tilt_deg(log)
    assert tilt[0] == pytest.approx(math.degrees(0.05), rel=1e-6)
    t = log[:, 0]
    # robust_hold at r_bar: 3 deg -> below 1.3 deg in 0.2 s, then a slower mode (about 1 s)
    assert tilt[t > 0.2].max() < 1.5
    assert tilt[t > 2.0].max() < 0.3                     # then only the position loop's tilt
    assert abs(log[-1, 3] - 10.0) < 0.05
    assert np.linalg.norm(log[-1, 1:3]) < 0.1
    assert log[-1, 13] == pytest.approx(hover.omega_body[2], abs=2.0)


def test_failure_at_hover_rotor4_spin_up(vehicle, schedules):
    fc = _controller(vehicle, schedules)
    goal = np.array([0.0, 0.0, 50.0])
    x0 = make_state(pos_w=goal, rotor_speed=HOVER_SPEEDS)
    log = closed_loop(vehicle, fc, x0, 6.0, lambda t: goal, failed=4, t_fail=1.0, delay=0.02)
    loss, peak, _ = failure_metrics(log, 1.0, goal)
    assert loss < 0.5
    assert peak < 30.0
    assert np.linalg.norm(log[-1, 1:4] - goal) < 1.0
    assert log[-1, 13] < -0.8 * 95.47                 # spinning up towards r_bar


def test_paper_step_lag_aware_preset(vehicle, schedules):
    """Paper Fig. 5: d0 = (0, 0, 10) -> d_des = (-5, 2, 16), rotor 4 failed, near r_bar."""
    log = fig5_step(vehicle, _controller(vehicle, schedules), 8.0)
    err = np.linalg.norm(log[:, 1:4] - FIG5_GOAL, axis=1)
    assert err[log[:, 0] >= 6.0].max() < 0.5


@pytest.mark.slow
def test_paper_step_paper_preset_does_not_settle(vehicle):
    """The paper's weights leave a 4 s tilt mode under the 0.8 rad/s position loop."""
    cfg = ControllerConfig(precompute_failures=(4,),
                           fault_tolerant=FaultTolerantConfig(preset='paper', hover_preset=None))
    log = fig5_step(vehicle, FlightController(vehicle, cfg), 20.0)
    err = np.linalg.norm(log[:, 1:4] - FIG5_GOAL, axis=1)
    assert err[log[:, 0] >= 15.0].max() > 1.0


@pytest.mark.slow
@pytest.mark.parametrize('cruise', [False, True], ids=['hover', 'cruise'])
@pytest.mark.parametrize('rotor', [1, 2, 3, 4])
def test_failure_goals_every_rotor(vehicle, rotor, cruise):
    """Issue 3 goal: loss <= 0.5 m, tilt <= 30 deg, then held within 1 m (20 ms delay)."""
    t_fail = 3.0
    log, hold = failure_run(vehicle, rotor, cruise, t_fail=t_fail)
    loss, peak, settle = failure_metrics(log, t_fail, hold)
    assert loss <= 0.5
    assert peak <= 30.0
    assert settle < 10.0
    err = np.linalg.norm(log[:, 1:4] - hold, axis=1)
    assert err[log[:, 0] > t_fail + settle].max() <= 1.0
