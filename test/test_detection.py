"""Rotor-failure detector: statistics, isolation and latency, robustness, ESC, config, runner."""

from dataclasses import replace
import math
import statistics
import warnings

import numpy as np
import pytest
from scipy import stats

from quad_emergency.benchmarks.detection import controller_for, make_run
from quad_emergency.core.control import load_controller_config
from quad_emergency.core.control import FlightController
from quad_emergency.core.detection import (IMU_IMPLAUSIBLE, IMU_STUCK, DetectionConfig,
                                           DetectionConfigError, DetectorInputWarning,
                                           ImuHealth, RotorFailureDetector, _MotorModel,
                                           detection_config_from_mapping,
                                           load_detection_config)
from quad_emergency.core.scenario import Scenario, initial_state, make_sim_config, run_scenario
from quad_emergency.core.signals import ImuSample, RotorSpeeds
from quad_emergency.core.sim import SimConfig, Simulator
from quad_emergency.core.trim import nominal_hover_speeds
from quad_emergency.core.dynamics import make_state

LATENCY_GOAL = 0.015     # [s] median goal of an instant stop (issue 5)
LATENCY_MAX = 0.030      # [s] max goal


@pytest.fixture(scope='module')
def controller_config():
    """Return the shipped controller config without precomputed gain schedules."""
    return replace(load_controller_config(), precompute_failures=())


class Feed:
    """Pass samples to a detector, optionally dropping, corrupting or blocking some."""

    def __init__(self, detector, drop=None, corrupt=None, esc=True, esc_override=None,
                 clip=None):
        self.detector = detector
        self.drop = drop                  # (t0, t1): no IMU samples in [t0, t1)
        self.clip = clip                  # (t0, t1): gyro z at the detector's full scale
        self.corrupt = corrupt            # every n-th sample: a NaN copy and an old duplicate
        self.esc = esc
        self.esc_override = esc_override  # function(RotorSpeeds) -> RotorSpeeds
        self.count = 0
        self.last = None

    def update_imu(self, sample):
        """Feed one IMU sample (with the configured faults)."""
        if self.drop and self.drop[0] <= sample.t < self.drop[1]:
            return False
        if self.clip and self.clip[0] <= sample.t < self.clip[1]:
            gyro = sample.gyro_b.copy()
            gyro[2] = self.detector.config.gyro_clip
            sample = ImuSample(sample.t, gyro, sample.accel_b)
        self.count += 1
        if self.corrupt and self.count % self.corrupt == 0:
            bad = ImuSample(sample.t, np.array([np.nan, 0.0, 0.0]), sample.accel_b)
            self.detector.update_imu(bad)
            self.detector.update_imu(ImuSample(sample.t, sample.gyro_b,
                                               np.array([0.0, np.inf, 9.8])))
            ok = self.detector.update_imu(sample)
            if self.last is not None:
                self.detector.update_imu(self.last)        # out of order
            self.last = sample
            return ok
        self.last = sample
        return self.detector.update_imu(sample)

    def update_command(self, rotor_speeds):
        """Feed the command."""
        return self.detector.update_command(rotor_speeds)

    def update_telemetry(self, rotor_speeds):
        """Feed telemetry (or drop it / replace it)."""
        if not self.esc:
            return True
        if self.esc_override is not None:
            rotor_speeds = self.esc_override(rotor_speeds)
        return self.detector.update_telemetry(rotor_speeds)

    def status(self):
        """Return the detector's status."""
        return self.detector.status()


def fly(vehicle, controller_config, condition='hover', failed=(), decay='instant', seed=0,
        failure_time=0.6, duration=None, feed=None, detection='none', screen=True,
        controller=None):
    """Run a closed-loop scenario with the detector observing; return (detector, result)."""
    scenario, manoeuvre = make_run(condition, seed, failed, failure_time, decay,
                                   duration if duration is not None else failure_time + 0.2,
                                   detection)
    controller = controller or controller_for(vehicle, controller_config, {}, manoeuvre, seed)
    det = RotorFailureDetector(vehicle, screen=screen)
    source = feed(det) if feed is not None else Feed(det, esc=False)
    res = run_scenario(scenario, vehicle, controller=controller, detector=source)
    assert res.error is None, res.error
    return det, res


def latency(det, res):
    """Return decision time minus injection time [s] (inf without a decision)."""
    if det.decision is None:
        return math.inf
    return det.decision.t - res.summary['fault_injected_at']


# -- statistics -----------------------------------------------------------------------------------
def test_thresholds_follow_from_the_false_alarm_budget(vehicle):
    det = RotorFailureDetector(vehicle)
    cfg, th = det.config, det.thresholds
    p = cfg.false_alarm_rate / 3600.0 / cfg.imu_rate
    n = det.bank.n_rows * len(det.hypotheses)
    assert th.tests_per_sample == n == 20 * 6
    assert th.detect == pytest.approx(stats.norm.isf(p / n) ** 2, rel=1e-12)
    assert th.isolation == pytest.approx(2.0 * math.log(5 / cfg.isolation_error))
    assert th.fit['lag'] == pytest.approx(stats.chi2.isf(cfg.fit_probability, 8))
    # a 10x stricter budget raises the threshold
    strict = RotorFailureDetector(vehicle, cfg.with_overrides(false_alarm_rate=1e-4))
    assert strict.thresholds.detect > th.detect + 3.0


def test_whitened_residual_is_chi2_under_white_sensor_noise(vehicle):
    """With the model-error floors off, z' V^-1 z of pure sensor noise is chi^2 (dof = params)."""
    cfg = DetectionConfig(angular_model_error=(0.0, 0.0, 0.0), momentum_model_error=0.0,
                          linear_model_error=(0.0, 0.0, 0.0),
                          level_angular_model_error=(0.0, 0.0, 0.0),
                          level_linear_model_error=(0.0, 0.0, 0.0))
    bank = RotorFailureDetector(vehicle, cfg).bank
    rng = np.random.default_rng(5)
    sigma = np.array([cfg.gyro_noise] * 3 + [cfg.accel_noise] * 3)
    change = np.array([m != 'level' for m in bank.modes])
    chis = []
    for _ in range(3000):
        buf = rng.standard_normal((bank.size, 6)) * sigma
        buf[:, 0:3] += 7.0                  # a gyro bias: no effect on any row
        chi = bank.whitened(buf)[1]
        buf[:, 0:6] += np.linspace(0.0, 3.0, bank.size)[:, None]   # a trend: only level rows
        assert bank.whitened(buf)[1][change] == pytest.approx(chi[change])
        chis.append(chi)
    chis = np.array(chis)
    dof = np.array([bank.params_per_mode[m] for m in bank.modes])
    assert chis.mean(axis=0) == pytest.approx(dof, rel=0.06)
    assert chis.var(axis=0) == pytest.approx(2 * dof, rel=0.2)


def test_detectors_of_one_configuration_share_its_design_and_nothing_else(vehicle):
    """The filters and thresholds are built once per configuration (a campaign's runs)."""
    a, b = RotorFailureDetector(vehicle), RotorFailureDetector(vehicle)
    assert a.bank is b.bank and a.templates is b.templates and a.thresholds is b.thresholds
    assert a._fw is not b._fw                     # each detector's state is its own
    other = RotorFailureDetector(vehicle, load_detection_config().with_overrides(
        false_alarm_rate=1e-4))
    assert other.bank is not a.bank
    rng = np.random.default_rng(2)
    buf = rng.standard_normal((2 * a.bank.size, 6))
    first = a.bank.whitened(buf[:a.bank.size])
    b.bank.screen(buf, 3, a.bank.size)            # another user of the shared bank between
    np.testing.assert_array_equal(a.bank.whitened(buf[:a.bank.size])[1], first[1])


def test_hover_signatures_match_the_closed_form(vehicle):
    """Losing rotor i in hover removes f = m g / (4 cos a) at arm l: R1 +q, R2 -p, R3 -q, R4 +p."""
    det = RotorFailureDetector(vehicle)
    sig = det.signatures_at((0.0, 0.0, 0.0), nominal_hover_speeds(vehicle))
    a = abs(vehicle.rotor_tilt[0])
    f = vehicle.weight / (4.0 * math.cos(a))
    inertia = det.model.inertia_total_b
    roll = vehicle.arm_length * f * math.cos(a) / inertia[0, 0]
    yaw = f * (vehicle.arm_length * math.sin(a) - vehicle.reaction_torque_coefficient) \
        / inertia[2, 2]
    expect = {(1,): (0, roll, yaw), (2,): (-roll, 0, -yaw), (3,): (0, -roll, yaw),
              (4,): (roll, 0, -yaw), (1, 3): (0, 0, 2 * yaw), (2, 4): (0, 0, -2 * yaw)}
    for rotors, acc in expect.items():
        np.testing.assert_allclose(sig[rotors]['angular_acceleration'], acc, atol=1e-9)
        assert sig[rotors]['specific_force'][2] == pytest.approx(-len(rotors) * f * math.cos(a)
                                                                 / vehicle.mass)
    assert roll == pytest.approx(64.5, abs=0.1) and yaw == pytest.approx(11.8, abs=0.1)


def test_motor_model_matches_the_simulator(vehicle):
    sim = Simulator(vehicle, SimConfig(noise=False),
                    make_state((0, 0, 50), rotor_speed=nominal_hover_speeds(vehicle)))
    motor = _MotorModel(vehicle)
    rng = np.random.default_rng(2)
    worst = 0.0
    for k in range(600):
        if k % 2 == 0:       # 500 Hz commands, some saturating, some reversed (clipped to 0)
            cmd = np.array(nominal_hover_speeds(vehicle)) * rng.uniform(-0.2, 2.5, 4)
        motor.command(sim.t, cmd, sim.rotor_speeds if k == 0 else None)
        sim.step(cmd)
        motor.advance(sim.t)
        worst = max(worst, float(np.max(np.abs(np.subtract(motor.w, sim.rotor_speeds)))))
    assert worst < 1e-3


def test_motor_model_queues_commands_ahead_of_the_imu(vehicle):
    """Commands stamped ahead (an IMU dropout) queue up, beyond the initial queue rows."""
    hover = np.array(nominal_hover_speeds(vehicle))
    rng = np.random.default_rng(3)
    cmds = [(0.002 * k, hover * rng.uniform(0.3, 1.8, 4)) for k in range(60)]
    queued, stepped = _MotorModel(vehicle), _MotorModel(vehicle)
    for t, cmd in cmds:
        queued.command(t, cmd)
    assert queued.queue.shape[0] >= len(cmds) - 1
    for t, cmd in cmds:
        if stepped.t is not None:
            stepped.advance(t)
        stepped.command(t, cmd)
    assert queued.speeds_at(0.2) == stepped.speeds_at(0.2)     # no side effect
    queued.advance(0.2)
    stepped.advance(0.2)
    assert queued.w == stepped.w
    queued.kill((2,))
    assert queued.w[1] == 0.0 and queued.dead == (2,)


# -- isolation and latency ------------------------------------------------------------------------
@pytest.mark.parametrize('rotor', [1, 2, 3, 4])
def test_each_rotor_is_isolated_in_hover_within_the_latency_goal(vehicle, controller_config,
                                                                 rotor):
    lat = []
    for seed in (0, 1):
        det, res = fly(vehicle, controller_config, failed=(rotor,), seed=seed)
        assert det.decision is not None, f'rotor {rotor} seed {seed}: not detected'
        assert det.decision.rotors == (rotor,)
        assert det.decision.confidence > 0.999
        assert 0.5 <= det.decision.loss_fraction <= 2.0
        lat.append(latency(det, res))
    assert max(lat) <= LATENCY_GOAL, lat


@pytest.mark.parametrize('condition', ['cruise', 'manoeuvre', 'gusts'])
def test_isolation_in_cruise_manoeuvre_and_gusts(vehicle, controller_config, condition):
    lat = []
    for rotor in (1, 2, 3, 4):
        det, res = fly(vehicle, controller_config, condition, failed=(rotor,), seed=rotor,
                       failure_time=0.9)
        assert det.decision is not None and det.decision.rotors == (rotor,), \
            (condition, rotor, det.decision)
        lat.append(latency(det, res))
    assert statistics.median(lat) <= LATENCY_GOAL and max(lat) <= LATENCY_MAX, lat


@pytest.mark.parametrize('rotor', [1, 4])
def test_motor_lag_spin_down_is_isolated(vehicle, controller_config, rotor):
    det, res = fly(vehicle, controller_config, failed=(rotor,), decay='lag', seed=3)
    assert det.decision is not None and det.decision.rotors == (rotor,)
    assert latency(det, res) <= LATENCY_MAX


@pytest.mark.parametrize('pair', [(1, 3), (2, 4)])
@pytest.mark.parametrize('decay', ['instant', 'lag'])
def test_two_opposing_rotors(vehicle, controller_config, pair, decay):
    det, res = fly(vehicle, controller_config, failed=pair, decay=decay, seed=4)
    assert det.decision is not None, 'not detected'
    assert det.decision.rotors == pair
    assert det.status().failed_rotors == pair
    assert latency(det, res) <= LATENCY_MAX


def test_the_screen_does_not_change_decisions(vehicle, controller_config):
    for condition, rotor, decay in (('hover', 1, 'instant'), ('hover', 3, 'lag'),
                                    ('manoeuvre', 2, 'instant'), ('gusts', 4, 'lag')):
        runs = [fly(vehicle, controller_config, condition, failed=(rotor,), decay=decay,
                    seed=rotor, failure_time=0.9, screen=screen)[0].decision
                for screen in (True, False)]
        assert runs[0] is not None and runs[0] == runs[1], (condition, rotor, decay, runs)


# -- no false alarm -------------------------------------------------------------------------------
def test_no_alarm_in_a_noisy_aggressive_manoeuvre_with_gusts(vehicle, controller_config):
    det, res = fly(vehicle, controller_config, 'mixed', seed=11, duration=6.0, screen=False)
    assert det.decision is None
    rates = np.abs(res.log[:, 11:13])
    assert rates.max() > 4.0 and res.tilt.max() > 25.0, 'the manoeuvre was not aggressive'
    assert det.peak_statistic < 0.75 * det.thresholds.detect
    assert det.status().confidence > 0.99


# -- robustness -----------------------------------------------------------------------------------
def test_imu_dropout_of_50_ms_is_not_a_rotor_failure(vehicle, controller_config):
    with pytest.warns(DetectorInputWarning, match='dropout'):
        det, res = fly(vehicle, controller_config, duration=1.2,
                       feed=lambda d: Feed(d, drop=(0.5, 0.55)))
    assert det.decision is None
    assert det.gaps == 1
    assert det.armed


def test_a_clipped_span_is_not_a_dropout(vehicle, controller_config):
    """Clipped samples arrived: 'gyro clipped', counted apart from dropouts; a dropout inside
    a clipped span is still a dropout."""
    with pytest.warns(DetectorInputWarning, match='gyro clipped') as caught:
        det, _ = fly(vehicle, controller_config, duration=1.2,
                     feed=lambda d: Feed(d, clip=(0.5, 0.55)))
    assert not [w for w in caught if 'dropout' in str(w.message)]
    assert (det.gaps, det.clipped_spans) == (0, 1)
    assert det.decision is None and det.armed
    with pytest.warns(DetectorInputWarning, match='dropout.*clipped'):
        det, _ = fly(vehicle, controller_config, duration=1.2,
                     feed=lambda d: Feed(d, clip=(0.5, 0.55), drop=(0.52, 0.55)))
    assert (det.gaps, det.clipped_spans) == (1, 0)


@pytest.mark.parametrize('failure_time, limit', [(0.8, LATENCY_GOAL), (0.52, 0.2)])
def test_failure_after_or_during_a_dropout_is_still_isolated(vehicle, controller_config,
                                                             failure_time, limit):
    """After the re-arm the change test works; a loss inside the gap: the level test."""
    with pytest.warns(DetectorInputWarning, match='dropout'):
        det, res = fly(vehicle, controller_config, failed=(2,), failure_time=failure_time,
                       duration=failure_time + 0.3, feed=lambda d: Feed(d, drop=(0.5, 0.55)))
    assert det.decision is not None and det.decision.rotors == (2,)
    assert latency(det, res) <= limit


def test_nan_and_out_of_order_samples_are_rejected_and_do_not_trip(vehicle, controller_config):
    with pytest.warns(DetectorInputWarning, match='rejected'):
        det, res = fly(vehicle, controller_config, duration=1.0,
                       feed=lambda d: Feed(d, corrupt=7))
    assert det.decision is None
    assert det.rejected['nonfinite'] >= 2 * 100
    assert det.rejected['out_of_order'] >= 100
    assert det.gaps == 0
    with pytest.warns(DetectorInputWarning):
        det, res = fly(vehicle, controller_config, failed=(3,),
                       feed=lambda d: Feed(d, corrupt=7))
    assert det.decision.rotors == (3,) and latency(det, res) <= LATENCY_GOAL


def test_bad_commands_and_telemetry_are_rejected(vehicle):
    det = RotorFailureDetector(vehicle)
    with pytest.warns(DetectorInputWarning):
        assert not det.update_command(RotorSpeeds(0.0, np.array([1.0, np.nan, 1.0, 1.0])))
        assert not det.update_command(RotorSpeeds(0.0, np.ones(3)))
        assert not det.update_telemetry(RotorSpeeds(float('nan'), np.ones(4)))
        assert not det.update_imu(ImuSample('x', np.zeros(3), np.zeros(3)))
    assert det.rejected == {'nonfinite': 2, 'shape': 2, 'out_of_order': 0, 'late_command': 0}
    assert not det.status().fault


def test_latched_until_reset(vehicle, controller_config):
    det, res = fly(vehicle, controller_config, failed=(1,), duration=1.2)
    first = det.decision
    assert first is not None and first.rotors == (1,)
    st = det.status()
    assert st.fault and st.detected_at == first.t and st.t > first.t + 0.5
    det.reset()
    assert not det.status().fault and det.status().detected_at is None
    assert not det.armed and det.samples == 0
    # a ground test after the reset: nominal flight, nothing declared
    _, _ = fly(vehicle, controller_config, duration=0.8, feed=lambda d: Feed(det, esc=False))
    assert det.decision is None and det.armed


# -- ESC telemetry --------------------------------------------------------------------------------
def test_esc_telemetry_agrees_and_is_never_slower(vehicle, controller_config):
    for rotor in (2, 3):
        imu, res_imu = fly(vehicle, controller_config, failed=(rotor,), seed=rotor)
        both, res_both = fly(vehicle, controller_config, failed=(rotor,), seed=rotor,
                             feed=lambda d: Feed(d, esc=True))
        assert both.decision.rotors == (rotor,)
        assert both.decision.esc_agrees is True
        assert imu.decision.esc_agrees is None
        assert latency(both, res_both) <= latency(imu, res_imu)


def test_esc_telemetry_alone_never_declares(vehicle, controller_config):
    def rotor3_reads_zero(rs):
        speeds = np.array(rs.speeds)
        speeds[2] = 0.0
        return RotorSpeeds(rs.t, speeds)

    with pytest.warns(DetectorInputWarning, match='telemetry fault'):
        det, _ = fly(vehicle, controller_config, duration=0.8,
                     feed=lambda d: Feed(d, esc_override=rotor3_reads_zero))
    assert det.esc_flagged == (3,)
    assert det.decision is None
    assert det.esc_disagreements >= 1


# -- configuration --------------------------------------------------------------------------------
def test_shipped_config_is_the_default():
    assert load_detection_config() == DetectionConfig()


@pytest.mark.parametrize('data, words', [
    ({'gyro_nois': 0.1}, ['gyro_nois', 'unknown']),
    ({'gyro_noise': -0.1}, ['gyro_noise', '-0.1']),
    ({'accel_noise': float('nan')}, ['accel_noise', 'nan']),
    ({'change_windows': [0.002, 0.0025]}, ['change_windows', '0.0025']),
    ({'change_windows': []}, ['change_windows']),
    ({'decay_modes': ['instant', 'slow']}, ['decay_modes', 'slow']),
    ({'false_alarm_rate': 'often'}, ['false_alarm_rate', 'often']),
    ({'isolation_error': 1.5}, ['isolation_error', '1.5']),
    ({'linear_model_error': [0.1, 0.2]}, ['linear_model_error', '2']),
    ({'esc_samples': 0}, ['esc_samples', '0']),
    ({'min_loss_fraction': 3.0}, ['min_loss_fraction', '3.0']),
    ({'stuck_samples': 1}, ['stuck_samples', '1']),
    ({'gyro_range': 0.0}, ['gyro_range', '0.0']),
    ({'gap_linear_model_error': [0.4, -0.1, 0.4]}, ['gap_linear_model_error', '-0.1']),
])
def test_bad_config_names_key_and_value(data, words):
    with pytest.raises(DetectionConfigError) as err:
        detection_config_from_mapping(data, where='detection.yaml')
    for w in words:
        assert w in str(err.value)
    assert 'detection.yaml' in str(err.value)


# -- the scenario runner --------------------------------------------------------------------------
def test_runner_switches_the_controller_on_the_detector_decision(vehicle):
    from quad_emergency.core.control import FlightController
    controller = FlightController(vehicle, replace(load_controller_config(),
                                                   precompute_failures=()))
    with warnings.catch_warnings():
        warnings.simplefilter('error', DetectorInputWarning)
        det, res = fly(vehicle, None, failed=(4,), failure_time=0.6, duration=1.0,
                       detection='detector', controller=controller,
                       feed=lambda d: Feed(d, esc=True))
    s = res.summary
    assert s['isolated_rotor'] == 4
    assert s['fault_detected_at'] == pytest.approx(det.decision.t)
    assert 0.0 < s['fault_detected_at'] - s['fault_injected_at'] <= LATENCY_GOAL
    assert controller.failed_rotors == (4,) and controller.mode == 'fault_tolerant'
    assert controller.failure_declared_at == pytest.approx(det.decision.t)


# -- long runs ------------------------------------------------------------------------------------
@pytest.mark.slow
def test_latency_goal_over_conditions_and_seeds(vehicle, controller_config):
    lat, wrong = [], []
    for condition in ('hover', 'cruise', 'manoeuvre', 'gusts'):
        for rotor in (1, 2, 3, 4):
            for seed in (5, 6, 7):
                det, res = fly(vehicle, controller_config, condition, failed=(rotor,),
                               seed=seed, failure_time=1.0 + 0.07 * seed)
                if det.decision is not None and det.decision.rotors != (rotor,):
                    wrong.append((condition, rotor, seed, det.decision.rotors))
                lat.append(latency(det, res))
    assert not wrong
    assert statistics.median(lat) <= LATENCY_GOAL and max(lat) <= LATENCY_MAX, lat


@pytest.mark.slow
def test_no_alarm_in_a_minute_of_aggressive_flight(vehicle, controller_config):
    det, _ = fly(vehicle, controller_config, 'mixed', seed=21, duration=60.0)
    assert det.decision is None and det.gaps == 0


# -- IMU health -----------------------------------------------------------------------------------
class Tamper(Feed):
    """Feed IMU samples rewritten by ``edit(sample) -> sample``; record the status after each."""

    def __init__(self, detector, edit, **kw):
        super().__init__(detector, esc=False, **kw)
        self.edit = edit
        self.trace = []                   # (t, FaultStatus) after every IMU sample

    def update_imu(self, sample):
        """Feed the edited sample and record the status."""
        ok = super().update_imu(self.edit(sample))
        self.trace.append((sample.t, self.detector.status()))
        return ok

    def first(self, predicate):
        """Return the first time [s] the status satisfies ``predicate`` (inf if never)."""
        return next((t for t, st in self.trace if predicate(st)), math.inf)


def tamper(found, edit):
    """Return a ``fly`` feed factory that appends its :class:`Tamper` to ``found``."""
    return lambda det: found.append(Tamper(det, edit)) or found[-1]


def freeze(t0, t1):
    """Return an IMU edit that repeats the sample at ``t0`` [s] (fresh stamps) until ``t1``."""
    held = {}

    def edit(sample):
        if not t0 <= sample.t < t1:
            return sample
        first = held.setdefault('s', sample)
        return ImuSample(sample.t, first.gyro_b.copy(), first.accel_b.copy())
    return edit


def test_imu_health_flags_a_frozen_noisy_stream_but_not_a_noise_free_one():
    cfg = DetectionConfig()
    health = ImuHealth(cfg, accel_limit=50.0)
    rest = ([0.0, 0.0, 0.0], [0.0, 0.0, 9.81])
    for k in range(200):          # a noise-free stream at rest repeats: no evidence of noise
        assert health.check(k * 1e-3, *rest) == ''
    assert not health.noisy
    rng = np.random.default_rng(1)
    k0 = 200
    for k in range(k0, k0 + cfg.noise_evidence):
        noisy = (list(0.11 * rng.standard_normal(3)), list(9.81 + 0.5 * rng.standard_normal(3)))
        assert health.check(k * 1e-3, *noisy) == ''
    assert health.noisy
    codes = [health.check((k0 + cfg.noise_evidence + j) * 1e-3, noisy[0], noisy[1])
             for j in range(cfg.stuck_samples)]
    # the last noisy sample and stuck_samples - 1 repeats: stuck on the stuck_samples-th
    assert codes[:cfg.stuck_samples - 2] == [''] * (cfg.stuck_samples - 2)
    assert codes[cfg.stuck_samples - 2] == IMU_STUCK and 'gyro' in health.reason
    assert health.check(1.0, [0.1, 0.0, 0.0], noisy[1]) == IMU_STUCK       # accel still frozen
    assert 'accelerometer' in health.reason


@pytest.mark.parametrize('gyro, accel', [
    ([0.0, 0.0, 140.0], [0.0, 0.0, 9.81]),       # at the 8000 deg/s range
    ([0.0, 0.0, 0.0], [30.0, 0.0, 45.0]),        # beyond full thrust / m + margin
    ([0.0, 0.0, 0.0], [0.0, 0.0, -20.0]),        # the rotors cannot pull the body down
])
def test_imu_health_flags_implausible_data_held_for_more_than_one_sample(vehicle, gyro, accel):
    health = RotorFailureDetector(vehicle).health
    assert health.accel_limit == pytest.approx(4 * 4.1 / vehicle.mass + 15.0, abs=0.5)
    assert health.check(0.0, [0.0, 0.0, 0.0], [0.0, 0.0, 9.81]) == ''
    assert health.check(0.001, gyro, accel) == '' and health.bad_sample   # one: skipped
    assert health.check(0.002, gyro, accel) == IMU_IMPLAUSIBLE
    assert health.check(0.003, [0.0, 0.0, 95.5], [0.1, 0.0, 9.81]) == ''   # relaxed hover spin


def test_a_stuck_imu_is_reported_at_once_and_blocks_declarations(vehicle, controller_config):
    """Frozen (fresh stamps) 0.5-0.6 s while rotor 4 fails at 0.55 s: reported, not declared."""
    found = []
    with pytest.warns(DetectorInputWarning, match='stuck'):
        det, res = fly(vehicle, controller_config, failed=(4,), failure_time=0.55, duration=0.8,
                       feed=tamper(found, freeze(0.5, 0.6)))
    feed = found[0]
    n = det.config.stuck_samples
    t_stuck = feed.first(lambda st: st.imu_fault == IMU_STUCK)
    assert t_stuck == pytest.approx(0.5 + (n - 1) * det.config.period)
    assert all(not st.fault for t, st in feed.trace if t < 0.6)
    assert all(st.confidence == 0.0 for t, st in feed.trace if t_stuck <= t < 0.6)
    # trusted again after a warm-up of fresh samples; the loss is then found by the level test
    assert feed.first(lambda st: st.imu_fault == '' and st.t > 0.6) \
        <= 0.6 + det.config.warmup + 0.002
    assert det.decision is not None and det.decision.rotors == (4,) and det.decision.t > 0.69


def test_implausible_imu_samples_are_not_a_rotor_failure(vehicle, controller_config):
    def saturate(sample):
        if 0.5 <= sample.t < 0.503:
            return ImuSample(sample.t, np.array([0.0, 0.0, 150.0]), sample.accel_b)
        if abs(sample.t - 0.55) < 1e-6:      # one spike: skipped, no fault
            return ImuSample(sample.t, sample.gyro_b, np.array([0.0, 0.0, 80.0]))
        return sample

    found = []
    with pytest.warns(DetectorInputWarning, match='implausible'):
        det, res = fly(vehicle, controller_config, duration=0.9, feed=tamper(found, saturate))
    feed = found[0]
    assert feed.first(lambda st: st.imu_fault == IMU_IMPLAUSIBLE) == pytest.approx(0.501)
    assert det.imu_faults == 1 and det.decision is None and det.armed
    assert det.status().imu_fault == '' and det.imu_fault_reason == ''


# -- a second failure after the latch -------------------------------------------------------------
#: the tests of the second-failure monitor fly a gyro of +-8000 deg/s (the simulator's and the
#: detector's full scale): the shipped +-2000 deg/s clips about 0.5 s into the spin-up, and
#: the monitor then pauses (test_a_clipped_gyro_pauses_the_monitor_without_a_declaration)
HIGH_RANGE_GYRO = 139.6


def fly_direct(vehicle, controller_config, failures, duration, seed=0, informed=True,
               detector=None, esc=False, gyro_range=HIGH_RANGE_GYRO):
    """Simulate with several failures ``[(rotors, t), ...]``; return (detector, simulator).

    The runner declares once; here every change of ``status().failed_rotors`` is passed to
    the controller if ``informed`` (else the nominal law flies on, as in the benchmark).
    ``esc`` feeds the ESC telemetry too. The gyro (the simulator's and the default
    detector's) clips at ``gyro_range`` [rad/s].
    """
    scenario = Scenario(start=(0.0, 0.0, 50.0), noise=True, seed=seed, duration=duration,
                        sim={'gyro_range': gyro_range})
    state, cmd, _ = initial_state(scenario, vehicle)
    sim = Simulator(vehicle, make_sim_config(scenario), state)
    for rotors, t in failures:
        sim.schedule_failure(rotors, t, decay='instant')
    controller = FlightController(vehicle, controller_config)
    if detector is None:
        from quad_emergency.core.detection import load_detection_config
        detector = RotorFailureDetector(vehicle, replace(load_detection_config(),
                                                         gyro_clip=gyro_range))
    det = detector
    declared, next_tick, imu_t, esc_t = (), 0.0, None, None
    setpoint = np.array(scenario.start)
    while sim.t < duration - 1e-9:
        t = sim.t
        if esc and sim.esc_time != esc_t:
            esc_t = sim.esc_time
            det.update_telemetry(sim.esc_telemetry())
        if sim.imu_time != imu_t:
            imu_t = sim.imu_time
            det.update_imu(sim.imu())
            rotors = det.status().failed_rotors
            if informed and rotors != declared and len(declared) == 0:
                declared = rotors
                controller.declare_failure(rotors, t)
                next_tick = t
        if t >= next_tick - 1e-9:
            cmd = controller.update(t, sim.odometry(), setpoint, np.zeros(3))
            next_tick = t + controller.period
            det.update_command(RotorSpeeds(t, np.asarray(cmd)))
        sim.step(cmd)
    return det, sim


@pytest.mark.parametrize('informed, second, limit', [
    # nominal law flying on: it holds rotor 2 at ~220 rad/s (a quarter of the hover thrust),
    # so the second loss is a quarter of the first's signature: the latency goal's max
    (False, 2, LATENCY_MAX),
    # the fault-tolerant law informed: rotor 3 carries half the weight, an ordinary loss (the
    # law holds rotor 2 at 0 in the relaxed hover, so its failure would change nothing)
    (True, 3, LATENCY_GOAL),
])
@pytest.mark.parametrize('esc', [False, True])
def test_a_second_failure_after_the_latch_is_reported(vehicle, controller_config, informed,
                                                      second, limit, esc):
    """IMU alone (hovering: below monitor_turn_limit) and ESC-flagged, IMU-confirmed."""
    det, sim = fly_direct(vehicle, controller_config, [((4,), 0.6), ((second,), 2.6)], 2.65,
                          informed=informed, esc=esc)
    assert [d.rotors for d in det.decisions] == [(4,), (second,)]
    assert det.decisions[1].channel == ('imu+esc' if esc else 'imu')
    st = det.status()
    assert st.failed_rotors == tuple(sorted((4, second)))
    assert st.detected_at == det.decision.t < 0.62
    assert 0.0 < st.updated_at - 2.6 <= limit
    assert det.decisions[1].confidence > 0.999


@pytest.mark.slow
def test_no_second_declaration_in_20_s_of_relaxed_hover(vehicle, controller_config):
    det, sim = fly_direct(vehicle, controller_config, [((4,), 0.6)], 20.0, seed=3)
    assert [d.rotors for d in det.decisions] == [(4,)]
    assert abs(sim.state_floats[12]) > 80.0, 'the relaxed hover did not spin up'
    assert det.armed and det.status().imu_fault == ''


def test_a_clipped_gyro_pauses_the_monitor_without_a_declaration(vehicle, controller_config):
    """The shipped +-2000 deg/s gyro: after the spin-up every sample clips. The monitor skips
    them (no second declaration, no IMU fault); a second failure then goes unseen by the
    IMU (a limit of the sensor, docs/detection.md)."""
    from quad_emergency.core.sim import GYRO_RANGE_2000DPS
    det, sim = fly_direct(vehicle, controller_config, [((4,), 0.6)], 4.0, seed=3,
                          gyro_range=GYRO_RANGE_2000DPS)
    assert [d.rotors for d in det.decisions] == [(4,)]
    assert abs(sim.state_floats[12]) > 60.0 and abs(sim.imu().gyro_b[2]) == GYRO_RANGE_2000DPS
    assert det.status().imu_fault == ''
    assert det.health.bad_sample                   # the clipped sample is not used
    # the commands are still taken by the motor model: skipping them let its queue grow
    # without end, and the compiled loop fell from 500x to 4x real time in 30 s
    assert det._motor.queue.shape[0] <= 16
    # still clipping at the end; a span may have ended where r crossed the clip threshold
    # in the noise (0.98 of the range, about 20 ms of samples on either side of it)
    assert det.clipped_spans <= 1 and det.gaps == 0


@pytest.mark.parametrize('plant, changes, declared', [
    (dict(motor_time_constant=0.04), {}, [(4,)]),
    (dict(motor_time_constant=0.01), {}, [(4,)]),
    (dict(motor_time_constant=0.04), dict(esc_lag_uncertainty=0.0), None),
    (dict(odometry_latency=0.005), {}, [(4,)]),
    (dict(odometry_latency=0.005), dict(esc_delay_uncertainty=0.0), None)])
def test_a_motor_off_the_file_is_not_read_as_a_second_failure(vehicle, plant, changes,
                                                              declared):
    """Cruise, rotor 4 lost. In the spin-up the opposite rotor is pulsed (2 ms bursts); its
    ESC telemetry against the 20 ms motor model alone read as a deficit, and further rotors
    were declared. With plant motors at 40 ms (the file: 20): rotors 2, 1 and 3 (without
    ``esc_lag_uncertainty``). With 5 ms odometry latency the pulses reach the motor a sample
    or two after the model expects them: 2 and 3 (without ``esc_delay_uncertainty``). The
    envelope of models and the delay window keep such a motor inside."""
    from quad_emergency.core import robustness as rb
    from quad_emergency.core.detection import load_detection_config
    from quad_emergency.core.scenario import load_scenario, run_scenario
    from quad_emergency.core.sim import load_sim_config
    mismatch = rb.Mismatch('plant', **plant)
    base = load_scenario('failure_in_cruise')
    sc = base.with_overrides(failed_rotor=(4,), detection='detector', noise=True, seed=0,
                             duration=base.failure_time + 3.0)
    res = run_scenario(sc, vehicle=vehicle, sim_config=mismatch.sim(load_sim_config()),
                       detector=RotorFailureDetector(
                           vehicle, replace(load_detection_config(), **changes)),
                       plant_vehicle=mismatch.plant(vehicle, 4))
    det = next(c.detector for c in res.bus.components if hasattr(c, 'detector'))
    rotors = [d.rotors for d in det.decisions]
    assert rotors[0] == (4,) and res.fault_declared_at - base.failure_time < 0.02
    if declared is None:
        assert len(rotors) > 1, rotors           # the defect, without the allowance
    else:
        assert rotors == declared


def fly_path(start_w, seed, duration, esc=True):
    """Fly the emergency path on maps/single_box.yaml (rotor 4 lost at 1 s); return the detector.

    The fault-tolerant law accelerates along the path in the relaxed hover (~95 rad/s spin,
    ~4 m/s after 10 s): the airspeed terms the detector's model leaves out turn with the body.
    ``esc=False`` withholds the ESC telemetry from the detector.
    """
    from quad_emergency.core.mission import run_mission
    from quad_emergency.core.vehicle import _find_data_file
    saved = RotorFailureDetector.update_telemetry
    if not esc:
        RotorFailureDetector.update_telemetry = lambda self, rotor_speeds: True
    try:
        from quad_emergency.core.detection import load_detection_config
        from quad_emergency.core.sim import load_sim_config
        res, _ = run_mission(_find_data_file('maps', 'single_box.yaml'), start_w=start_w,
                             failure_time=1.0, duration=duration, noise=True, seed=seed,
                             sim_config=load_sim_config().with_overrides(
                                 gyro_range=HIGH_RANGE_GYRO),
                             detection_config=replace(load_detection_config(),
                                                      gyro_clip=HIGH_RANGE_GYRO))
    finally:
        RotorFailureDetector.update_telemetry = saved
    det = next(c.detector for c in res.bus.components if hasattr(c, 'detector'))
    assert det.decision is not None and det.decision.rotors == (4,)
    return det


@pytest.mark.slow
@pytest.mark.parametrize('start_z, seed, duration', [(45.0, 3, 15.5), (40.0, 1, 14.5)])
@pytest.mark.parametrize('esc', [True, False])
def test_no_false_second_failure_on_the_path_in_the_relaxed_hover(start_z, seed, duration,
                                                                  esc):
    """Before the fix: rotor 3 (seed 3, 14.7 s) and rotor 1 (seed 1, 13.8 s) declared lost."""
    det = fly_path((50.0, 50.0, start_z), seed, duration, esc)
    assert det.failed_rotors == (4,), det.decisions
    # the IMU alone passed after the latch: the ESC flag (or the airspeed gate) refused it
    assert det.monitor_refusals > 0
    if not esc:
        assert det.monitor_turn > det.config.monitor_turn_limit


# -- a pair lost inside a dropout ----------------------------------------------------------------
@pytest.mark.parametrize('pair', [(1, 3), (2, 4)])
def test_a_pair_lost_during_a_dropout_is_isolated_after_it(vehicle, controller_config, pair):
    """The across-gap test compares the absolute residual after the dropout with before it."""
    with pytest.warns(DetectorInputWarning, match='dropout'):
        det, res = fly(vehicle, controller_config, failed=pair, failure_time=0.52, duration=0.8,
                       feed=lambda d: Feed(d, drop=(0.5, 0.55), esc=False))
    assert det.decision is not None and det.decision.rotors == pair
    assert det.decision.mode == 'gap' and det.decision.onset < 0.52
    assert latency(det, res) <= 0.2          # as the single rotor lost inside a dropout


# -- operating envelope ---------------------------------------------------------------------------
def fly_in_wind(vehicle, controller_config, wind_w, failed=(), duration=1.5, config=None):
    """Hold position in a constant wind [m/s; world ENU]; return (detector, result)."""
    kw = dict(failed_rotor=failed, failure_time=1.0, failure_decay='instant') if failed else {}
    scenario = Scenario(name='wind', start=(0.0, 0.0, 50.0), noise=True, seed=2,
                        detection='none', duration=duration, sim=dict(wind=list(wind_w)), **kw)
    det = RotorFailureDetector(vehicle, config)
    res = run_scenario(scenario, vehicle, controller=controller_for(
        vehicle, controller_config, {}, False, 2), detector=Feed(det, esc=False))
    assert res.error is None, res.error
    return det, res


def test_inside_the_envelope_wind_at_the_airspeed_limit_declares_nothing(vehicle,
                                                                         controller_config):
    det, _ = fly_in_wind(vehicle, controller_config, (30.0, 0.0, 0.0))
    assert det.decision is None and det.imu_faults == 0 and det.envelope_refusals == 0
    # and a loss in strong wind inside the envelope is still found
    det, res = fly_in_wind(vehicle, controller_config, (20.0, 0.0, 0.0), failed=(4,),
                           duration=1.1)
    assert det.decision.rotors == (4,) and latency(det, res) <= LATENCY_GOAL
    assert det.airspeed_estimate == pytest.approx(20.0, abs=5.0)


def test_an_absurd_100_m_s_wind_declares_no_rotor(vehicle, controller_config):
    with pytest.warns(DetectorInputWarning, match='implausible'):
        det, _ = fly_in_wind(vehicle, controller_config, (100.0, 0.0, 0.0), duration=0.5)
    assert det.decision is None and det.imu_fault == IMU_IMPLAUSIBLE
    # with the IMU plausibility check off, the envelope check refuses the declaration
    lax = DetectionConfig(specific_force_margin=1e3)
    with pytest.warns(DetectorInputWarning, match='operating envelope'):
        det, _ = fly_in_wind(vehicle, controller_config, (100.0, 0.0, 0.0), duration=0.5,
                             config=lax)
    assert det.decision is None and det.imu_faults == 0
    assert det.envelope_refusals > 0 and det.airspeed_estimate > lax.airspeed_limit


def test_a_restarted_detector_takes_the_declaration_over_from_the_trim(vehicle):
    """A fresh detector told by the latched trim that rotor 4 is lost declares it (mode
    'resumed', at the trim's time) once, then monitors the others; a re-sent IMU sample is
    dropped without a rejection."""
    from quad_emergency.core.components import DetectorComponent
    from quad_emergency.core.signals import TrimStatus
    from quad_emergency.core.topics import FAULT, IMU, TRIM
    comp = DetectorComponent(RotorFailureDetector(vehicle))
    imu = ImuSample(7.0, np.zeros(3), np.array([0.0, 0.0, 9.81]))
    assert [topic for topic, _ in comp.handle(IMU, imu, 7.0)] == [FAULT]
    assert comp.handle(IMU, imu, 7.0) == []                   # re-sent: dropped
    assert comp.detector.rejected['out_of_order'] == 0
    trim = TrimStatus(5.0, (4,), True, -95.0, 45.0, np.array([0.0, 0.0, 1.0]),
                      np.array([-900.0, 900.0, -900.0, 0.0]))
    [(topic, status)] = comp.handle(TRIM, trim, 7.0)
    assert topic == FAULT and status.failed_rotors == (4,) and status.detected_at == 5.0
    assert comp.detector.decision.mode == 'resumed' and status.confidence == 1.0
    assert comp.handle(TRIM, trim, 7.1) == []                 # nothing new
    assert sorted(comp.detector.hypotheses[i] for i in comp.detector._active) == \
        [(1,), (2,), (3,)]
