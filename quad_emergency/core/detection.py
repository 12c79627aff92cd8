"""Rotor-failure detection and isolation from the IMU, the rotor commands and ESC telemetry.

:class:`RotorFailureDetector` is step-driven (explicit state, time from the samples, no
globals). It predicts, from the *commanded* rotor speeds passed through the motor lag, what the
gyro and the accelerometer should read (eqs. (rot_motion), (trans_motion), (prop_f),
(prop_tau) of :class:`~quad_emergency.core.dynamics.QuadrotorModel`), and tests the residual for
the signature of a lost rotor (docs/detection.md has the derivation and the numbers):

* Residuals, per IMU sample ``k`` (body FLU):

  - angular, integrated so that no gyro is differentiated:
    ``D_k = D_{k-1} + (y_k - y_{k-1}) - (b_{k-1} + b_k) dt / 2 + J (w_k - w_{k-1})`` with ``y``
    the gyro, ``b`` the model's angular acceleration without the rotor-reaction term and ``J``
    the map from rotor speeds to the body-rate change of that term (``I^-1 I_p a_i``), applied
    exactly to the predicted speed change ``w``. White gyro noise stays white in ``D``.
  - linear: ``e_k = accel_k - sum_i f_i a_i / m`` (drag and wind are unknown to the detector
    and left to the baseline).

* Hypotheses ``H_h``: rotor set ``h`` (1, 2, 3, 4, and 1+3, 2+4) lost, with a spin-down
  ``mode``: ``instant`` (thrust gone at once) or ``lag`` (the rotor coasts down with the motor
  time constant: thrust ``~ exp(-2 t / T_m)``, and its angular momentum goes into the body).
  Each hypothesis's *template* -- the residual it would leave, sample by sample -- is built
  from the history of every rotor's predicted contribution (:class:`TemplateBank`), so it
  follows the commands a not-yet-informed controller keeps sending to the dead rotor.

* Test (:class:`TemplateBank`): for each onset window of ``N`` samples (``change_windows``),
  each channel's template amplitude is fitted on top of a baseline (offset + trend over the
  buffer), with its variance from the sensor noise plus a model-error floor; the channels
  combine into the generalised likelihood ratio ``g`` of a common amplitude ``A`` (the lost
  fraction, 1 for a full loss): chi^2 with one degree of freedom without a fault. A rotor set
  is declared when ``g`` passes the threshold derived from the false-alarm budget
  (:func:`derive_thresholds`), ``A`` is plausible, the channels agree (goodness of fit), and
  the set leads every rival in the data-space likelihood ratio by the isolation margin.
  ``level_windows`` (:class:`ShapeBank`) test the absolute residual (a fault that began during an
  IMU dropout has no "change" left to see); the same bank's fixed-shape chi^2 screens samples
  that are nowhere near a decision.

* ESC telemetry, when given, is a second independent channel: a rotor turning well below its
  predicted speed is *flagged*; a flag lowers the IMU threshold for that rotor set
  (``confirm_false_alarm``), but the IMU residual must still agree: telemetry alone never
  declares.

The first decision is latched until :meth:`RotorFailureDetector.reset`; after it the full bank
stops and a monitor tests only the single rotors still turning, with the lost ones removed from
the model, so that a further loss grows the reported set; with ESC telemetry that loss must be
flagged by the ESC (the fault-tolerant law's spin turns the unmodelled airspeed terms into a
residual no baseline absorbs), without it the IMU alone declares only while the body-frame
airspeed turns slowly (``monitor_turn_limit``). :class:`ImuHealth` marks a stuck or
implausible IMU stream (``FaultStatus.imu_fault``): nothing is declared from it. A rotor lost
inside an IMU dropout is found by comparing the absolute residual after the gap with the one
before it. Outside the operating envelope (``airspeed_limit``, estimated from the drag in the
specific-force residual) no declaration is made.

Bad input (NaN/inf, wrong length, a sample not newer than the last) is rejected: the call
returns False, :attr:`RotorFailureDetector.rejected` counts it by reason and a
:class:`DetectorInputWarning` is issued. An IMU interval longer than ``max_gap`` periods (a
dropout) restarts the residual windows (the detector re-arms after ``warmup``) instead of being
read as a rotor failure.
"""

from dataclasses import dataclass, fields, replace
import math
import os
import warnings

import numpy as np
from scipy import stats

from .dynamics import QuadrotorModel
from .kernels import detection as _k
from .kernels.motor import ring_clear
from .kernels.params import pack_vehicle
from .fileio import ConfigError, Fields, load_yaml_mapping, replace_from_mapping
from .memo import kept
from .signals import FaultStatus
from .sim import GYRO_RANGE_2000DPS

SINGLE_HYPOTHESES = ((1,), (2,), (3,), (4,))
PAIR_HYPOTHESES = ((1, 3), (2, 4))
DECAY_MODES = ('instant', 'lag')
LEVEL = 'level'
GAP = 'gap'
RESUMED = 'resumed'     # a declaration taken over at start-up (RotorFailureDetector.resume)
_EPS_T = _k.EPS_T      # [s] time tolerance
_SHAPE3 = (3,)
_FLOAT = np.dtype(float)
_TINY = 1e-12


class DetectionConfigError(ConfigError):
    """A detector configuration is invalid; the message names the key and the value."""


class DetectorInputWarning(UserWarning):
    """An input sample was rejected (NaN/inf, wrong shape, out of order) or the IMU dropped."""


@dataclass(frozen=True)
class DetectionConfig:
    """Detector settings (SI units); ``config/detection.yaml`` has every key with a comment."""

    imu_rate: float = 1000.0                        # [Hz]
    gyro_noise: float = 0.11                        # [rad/s] per sample
    accel_noise: float = 0.5                        # [m/s^2] per sample
    esc_noise: float = 2.0                          # [rad/s] per sample
    false_alarm_rate: float = 1.0e-3                # [1/h]
    isolation_error: float = 1.0e-6                 # [-]
    confirm_false_alarm: float = 1.0e-6             # [-] per sample
    confirm_isolation_error: float = 1.0e-3         # [-]
    fit_probability: float = 1.0e-6                 # [-]
    fit_allowance: float = 0.3                      # [-]
    reference_window: float = 0.064                 # [s]
    change_windows: tuple = (0.002, 0.003, 0.004, 0.006, 0.008, 0.011, 0.016, 0.022, 0.032)
    level_windows: tuple = (0.02, 0.04)             # [s]
    warmup: float = 0.1                             # [s]
    max_gap: float = 2.5                            # [IMU periods]
    angular_model_error: tuple = (2.0, 2.0, 4.0)    # [rad/s^2] p, q, r
    momentum_model_error: float = 0.03              # [rad/s]
    linear_model_error: tuple = (0.2, 0.2, 0.2)     # [m/s^2] x, y, z
    level_angular_model_error: tuple = (5.0, 5.0, 8.0)   # [rad/s^2]
    level_linear_model_error: tuple = (1.5, 1.5, 1.5)    # [m/s^2]
    min_loss_fraction: float = 0.5                  # [-]
    max_loss_fraction: float = 2.0                  # [-]
    detect_pairs: bool = True
    pair_prior: float = 1.0e-3                      # [-]
    decay_modes: tuple = DECAY_MODES
    esc_relative_tolerance: float = 0.1             # [-]
    esc_lag_uncertainty: float = 0.02               # [s] plant lag - model lag, either way
    esc_delay_uncertainty: float = 0.005            # [s] command / telemetry delay
    esc_samples: int = 2
    esc_timeout: float = 0.1                        # [s]
    stuck_samples: int = 4                          # [samples] identical vectors -> stuck
    noise_evidence: int = 32                        # [samples] changing before stuck arms
    gyro_range: float = 139.6                       # [rad/s] beyond: implausible (8000 deg/s)
    gyro_clip: float = GYRO_RANGE_2000DPS           # [rad/s] full scale: clipped (2000 deg/s)
    specific_force_margin: float = 15.0             # [m/s^2] beyond full thrust / mass
    implausible_samples: int = 2                    # [samples] in a row -> implausible
    gap_angular_model_error: tuple = (3.0, 3.0, 5.0)   # [rad/s^2]
    gap_linear_model_error: tuple = (0.4, 0.4, 0.4)    # [m/s^2]
    gap_test_span: float = 0.25                     # [s]
    airspeed_limit: float = 30.0                    # [m/s]
    monitor_turn_limit: float = 50.0                # [m/s^2] IMU-only monitor (no telemetry)
    airspeed_filter_time: float = 0.25              # [s] de-rotated drag residual filter

    def __post_init__(self):
        _validate(self)

    @property
    def period(self):
        """Return the nominal IMU period [s]."""
        return 1.0 / self.imu_rate

    def samples(self, duration):
        """Return ``duration`` [s] as a whole number of IMU samples (at least 1)."""
        return max(1, int(round(duration * self.imu_rate)))

    def as_dict(self):
        """Return the file keys and values."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def with_overrides(self, **changes):
        """Return a validated copy with some keys changed."""
        return replace(self, **changes)


_VECTOR3 = ('angular_model_error', 'linear_model_error', 'level_angular_model_error',
            'level_linear_model_error', 'gap_angular_model_error', 'gap_linear_model_error')
_INTEGERS = ('esc_samples', 'stuck_samples', 'noise_evidence', 'implausible_samples')
_PROBABILITIES = ('isolation_error', 'confirm_false_alarm', 'confirm_isolation_error',
                  'fit_probability')


def _validate(c):
    """Check a :class:`DetectionConfig` (raise DetectionConfigError naming key and value)."""
    f = Fields(c.as_dict(), 'detection', DetectionConfigError)
    for key in ('imu_rate', 'gyro_noise', 'accel_noise', 'esc_noise', 'false_alarm_rate',
                'reference_window', 'max_gap', 'max_loss_fraction', 'esc_timeout',
                'gyro_range', 'gap_test_span', 'airspeed_limit', 'monitor_turn_limit',
                'airspeed_filter_time'):
        f.real(key, positive=True)
    for key in ('fit_allowance', 'warmup', 'momentum_model_error', 'min_loss_fraction',
                'esc_relative_tolerance', 'esc_lag_uncertainty', 'esc_delay_uncertainty',
                'specific_force_margin',
                'gyro_clip'):
        f.real(key, nonnegative=True)
    for key in _PROBABILITIES + ('pair_prior',):
        p = f.real(key, positive=True)
        if p >= 1.0:
            f.fail(key, f'must be a probability in (0, 1), got {p!r}')
    for key in _VECTOR3:
        f.vector(key, 3, nonnegative=True)
    for key in ('change_windows', 'level_windows'):
        value = getattr(c, key)
        if not isinstance(value, (list, tuple)) or not value:
            f.fail(key, f'expected a non-empty list of durations [s], got {value!r}')
        f.vector(key, len(value), positive=True)
        n = [c.samples(w) for w in value]
        if len(set(n)) != len(n):
            f.fail(key, f'{list(value)!r} s give repeated sample counts {n} at '
                        f'{c.imu_rate:g} Hz')
        if any(abs(w * c.imu_rate - k) > 0.01 for w, k in zip(value, n)):
            f.fail(key, f'{list(value)!r} s must be whole IMU periods (1/{c.imu_rate:g} s)')
    if c.samples(c.reference_window) < 8:
        f.fail('reference_window', f'{c.reference_window!r} s is fewer than 8 IMU samples: '
                                   f'the baseline (offset + trend) needs more')
    if max(c.samples(w) for w in c.level_windows) > c.samples(c.reference_window) \
            + max(c.samples(w) for w in c.change_windows):
        f.fail('level_windows', f'{list(c.level_windows)!r} s: longer than the buffer '
                                f'(reference_window + the longest change window)')
    if c.max_gap < 1.5:
        f.fail('max_gap', f'must be >= 1.5 IMU periods (one lost sample is not a dropout), '
                          f'got {c.max_gap!r}')
    if c.min_loss_fraction >= c.max_loss_fraction:
        f.fail('min_loss_fraction', f'{c.min_loss_fraction!r} must be below '
                                    f'max_loss_fraction {c.max_loss_fraction!r}')
    f.boolean('detect_pairs')
    modes = c.decay_modes
    if not isinstance(modes, (list, tuple)) or not modes or len(set(modes)) != len(modes) \
            or any(m not in DECAY_MODES for m in modes):
        f.fail('decay_modes', f'expected a non-empty list of distinct entries of '
                              f'{", ".join(DECAY_MODES)}, got {modes!r}')
    f.integer('esc_samples', minimum=1)
    f.integer('implausible_samples', minimum=1)
    f.integer('stuck_samples', minimum=0)
    f.integer('noise_evidence', minimum=1)
    if c.stuck_samples == 1:
        f.fail('stuck_samples', 'must be 0 (check off) or >= 2 (a sample repeated once), got 1')


def detection_config_from_mapping(data, where='detection', base=None):
    """Build a :class:`DetectionConfig` from a mapping; keys left out keep ``base``'s values.

    Raises
    ------
    DetectionConfigError
        On an unknown key, a wrong type, NaN/inf or a value out of range; the message names
        ``where``, the key and the value.
    """
    return replace_from_mapping(
        base or DetectionConfig(), data, where, DetectionConfigError, 'detection',
        vectors=_VECTOR3, raw=('detect_pairs',) + _INTEGERS,
        readers={'change_windows': _durations, 'level_windows': _durations,
                 'decay_modes': lambda f, key: (tuple(f.data[key])
                                                if isinstance(f.data[key], (list, tuple))
                                                else f.data[key])})


def _durations(f, key):
    """Read a non-empty list of durations [s]."""
    value = f.data[key]
    if not isinstance(value, (list, tuple)) or not value:
        f.fail(key, f'expected a non-empty list of durations [s], got {value!r}')
    return f.vector(key, len(value))


def load_detection_config(path=None):
    """Load and validate a detector file (default: the shipped ``config/detection.yaml``)."""
    from .vehicle import _find_data_file
    path = os.path.normpath(path or _find_data_file('config', 'detection.yaml'))
    return detection_config_from_mapping(load_yaml_mapping(path, DetectionConfigError),
                                         where=path)


# -- thresholds -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Thresholds:
    """Decision thresholds derived from a :class:`DetectionConfig` (docs/detection.md).

    detect, confirm : float
        GLR thresholds ``h`` (chi^2_1 scale) of the IMU test alone and once ESC telemetry
        flags the hypothesis: ``Q(sqrt(h)) = p`` with ``p`` the per-test false-alarm
        probability (one-sided, ``A > 0``).
    isolation, confirm_isolation : float
        Required lead of the declared rotor set over every other one, ``2 ln((H-1) / p_iso)``:
        the likelihood ratio that leaves a posterior of at most ``p_iso`` to the others.
    fit : dict
        Per mode of the fixed-shape rows (the level test), the chi^2 tail ``fit_probability``
        of the residual the signature leaves over (dof = parameters - 1).
    fit_dof : tuple
        The same tail for the template tests, indexed by the degrees of freedom (channels - 1).
    screen : float
        Level of the fixed-shape chi^2 above which the template tests run (``detect / 2``).
    esc_z : float
        One-sided z-score of a rotor-speed deficit in ESC telemetry.
    tests_per_sample : int
        Number of (window, mode, hypothesis) tests behind the Bonferroni split.
    false_alarm_per_sample : float
        Budget per IMU sample, ``false_alarm_rate / (3600 imu_rate)``.
    """

    detect: float
    confirm: float
    isolation: float
    confirm_isolation: float
    fit: dict
    fit_dof: tuple
    screen: float
    esc_z: float
    tests_per_sample: int
    false_alarm_per_sample: float


def derive_thresholds(config, n_rows, n_hypotheses, params_per_mode):
    """Return :class:`Thresholds` for ``n_rows`` test windows x ``n_hypotheses`` rotor sets.

    Parameters
    ----------
    config : DetectionConfig
    n_rows : int
        Windows tested per IMU sample (all modes).
    n_hypotheses : int
        Rotor sets tested (4, or 6 with the opposing pairs).
    params_per_mode : dict
        Number of fitted fault parameters per mode (the chi^2 degrees of freedom of the full
        residual).
    """
    p_sample = config.false_alarm_rate / 3600.0 / config.imu_rate
    n_tests = n_rows * n_hypotheses
    detect = float(stats.norm.isf(p_sample / n_tests)) ** 2
    confirm = float(stats.norm.isf(config.confirm_false_alarm / n_rows)) ** 2
    others = max(1, n_hypotheses - 1)
    isolation = 2.0 * math.log(others / config.isolation_error)
    confirm_isolation = 2.0 * math.log(others / config.confirm_isolation_error)
    fit = {mode: float(stats.chi2.isf(config.fit_probability, max(1, k - 1)))
           for mode, k in params_per_mode.items()}
    fit_dof = tuple(float(stats.chi2.isf(config.fit_probability, max(1, k))) for k in range(8))
    esc_z = float(stats.norm.isf(p_sample / 4.0))
    return Thresholds(detect, confirm, isolation, confirm_isolation, fit, fit_dof,
                      0.5 * detect, esc_z, n_tests, p_sample)


# -- the fixed window estimators ------------------------------------------------------------------
def fault_shapes(mode, t, motor_time_constant):
    """Return the unit fault shapes of ``mode`` at times ``t`` [s] after the onset (t >= 0).

    Returns
    -------
    angular : list of arrays
        Shapes in the integrated angular residual ``D`` [rad/s per unit parameter]: instant:
        the ramp ``t`` (a step of angular acceleration); lag: the lift loss
        ``t - T/2 (1 - exp(-2t/T))`` and the rotor momentum ``1 - exp(-t/T)``.
    linear : list of arrays
        Shapes in the specific-force residual: instant ``1(t > 0)``; lag ``1 - exp(-2t/T)``.
    """
    t = np.asarray(t, dtype=float)
    if mode == 'instant':
        return [t.copy()], [(t > 0.0).astype(float)]
    if mode == 'lag':
        tm = motor_time_constant
        return ([t - 0.5 * tm * (1.0 - np.exp(-2.0 * t / tm)), 1.0 - np.exp(-t / tm)],
                [1.0 - np.exp(-2.0 * t / tm)])
    raise ValueError(f'unknown decay mode {mode!r}')


class ShapeBank:
    """Fixed-shape linear estimators over the residual buffer: the screen and the level test.

    The buffer holds ``size`` samples (oldest first) of the integrated angular residual ``D``
    and of the linear residual ``e``. Each *row* is one window of one mode: ``instant`` and
    ``lag`` rows fit the mode's fault shapes (:func:`fault_shapes`) starting ``N`` samples
    before the newest, together with an offset and a trend over the whole buffer (the
    baseline); ``level`` rows fit an offset and a slope of ``D`` (the absolute angular
    residual) and the mean of ``e`` over the newest ``M`` samples. A row's parameter vector
    ``z`` (padded to :attr:`n_params`) is, per body axis, the one or two angular shape
    amplitudes, then the three linear ones; :attr:`vinv` is the inverse of its covariance
    (sensor noise through the estimator, plus the model-error floor), block diagonal by axis.

    Parameters
    ----------
    config : DetectionConfig
    motor_time_constant : float
        T_m of the lag shapes [s].
    """

    def __init__(self, config, motor_time_constant):
        dt = config.period
        n_ref = config.samples(config.reference_window)
        change = sorted(config.samples(w) for w in config.change_windows)
        level = sorted(config.samples(w) for w in config.level_windows)
        size = n_ref + change[-1]
        self.size = size
        j = np.arange(size, dtype=float)
        trend = (j - 0.5 * (size - 1)) / size
        ones = np.ones(size)
        rows = []          # (mode, window, required, ang filters (k, B), ang cov, lin f, lin var)
        for mode in config.decay_modes:
            for n in change:
                t = np.maximum(0.0, j - (size - 1 - n)) * dt
                ang, lin = fault_shapes(mode, t, motor_time_constant)
                fa, ca = _ls_rows(np.column_stack([ones, trend] + ang), len(ang))
                fl, cl = _ls_rows(np.column_stack([ones, trend] + lin), 1)
                rows.append((mode, n, size, fa, ca, fl[0], cl[0, 0]))
        for m in level:
            sel = j >= size - m
            x = np.column_stack([np.ones(m), (j[sel] - (size - 1)) * dt])
            f, c = _ls_rows(x, 1)
            fa = np.zeros((1, size))
            fa[0, sel] = f[0]
            fl = np.zeros(size)
            fl[sel] = 1.0 / m
            rows.append((LEVEL, m, m, fa, c, fl, 1.0 / m))
        self.n_rows = len(rows)
        self.modes = tuple(r[0] for r in rows)
        self.windows = np.array([r[1] for r in rows])
        self.required = np.array([r[2] for r in rows])
        self.mode_names = tuple(dict.fromkeys(self.modes))
        self.mode_index = np.array([self.mode_names.index(m) for m in self.modes])
        self.k_ang = {m: (2 if m == 'lag' else 1) for m in self.mode_names}
        self.n_params = max(3 * k + 3 for k in self.k_ang.values())
        # Whitened estimators: with V^-1 = L L' (Cholesky, per axis block), w = L' z has unit
        # covariance, so chi^2 = |w|^2 and each w entry is one FIR filter on one channel
        # (D_p, D_q, D_r, e_x, e_y, e_z) of the buffer. Two metrics: ``chol`` with the
        # model-error floors (detection: thresholds hold despite model error) and
        # ``chol_noise`` with the sensor noise alone (isolation: there g is the exact
        # likelihood ratio of the template in data space, comparable across modes).
        p_max = self.n_params
        raw = np.zeros((self.n_rows, p_max, size))
        channel = np.zeros((self.n_rows, p_max), dtype=int)
        chol = np.zeros((self.n_rows, p_max, p_max))
        chol_noise = np.zeros((self.n_rows, p_max, p_max))
        chol_gap = np.zeros((self.n_rows, p_max, p_max))
        for r, (mode, _, _, fa, ca, fl, cl) in enumerate(rows):
            k = fa.shape[0]
            if mode == LEVEL:
                floors_ang = [[a] for a in config.level_angular_model_error]
                floors_lin = config.level_linear_model_error
            else:
                floors_ang = [[a] + [config.momentum_model_error] * (k - 1)
                              for a in config.angular_model_error]
                floors_lin = config.linear_model_error
            for axis in range(3):
                sl = slice(axis * k, (axis + 1) * k)
                raw[r, sl] = fa
                channel[r, sl] = axis
                v = config.gyro_noise ** 2 * ca
                chol_noise[r, sl, sl] = np.linalg.cholesky(np.linalg.inv(v))
                chol[r, sl, sl] = _inv_chol(v, floors_ang[axis])
                q = 3 * k + axis
                raw[r, q] = fl
                channel[r, q] = 3 + axis
                chol_noise[r, q, q] = 1.0 / (config.accel_noise * math.sqrt(cl))
                chol[r, q, q] = _inv_chol(config.accel_noise ** 2 * cl, floors_lin[axis])
                if mode == LEVEL:   # across a dropout: two windows' noise + the gap floors
                    chol_gap[r, sl, sl] = _inv_chol(2.0 * v, [config.gap_angular_model_error[
                        axis]])
                    chol_gap[r, q, q] = _inv_chol(2.0 * config.accel_noise ** 2 * cl,
                                                  config.gap_linear_model_error[axis])
        if LEVEL in self.modes:            # the absolute residual is all model error: floors
            lv = np.array(self.modes) == LEVEL
            chol_noise[lv] = chol[lv]
        self.chol = chol
        self.chol_noise = chol_noise
        self.chol_gap = chol_gap
        self.raw = raw.reshape(self.n_rows * p_max, size)
        self.white = np.einsum('rpq,rpb->rqb', chol, raw).reshape(self.n_rows * p_max, size)
        self.white_index = np.arange(self.n_rows * p_max) * 6 + channel.ravel()
        self.params_per_mode = {m: 3 * k + 3 for m, k in self.k_ang.items()}
        # each (row, parameter) is one FIR filter on one channel: only those are evaluated
        self._white_fir = _FilterSet(self.white, channel.ravel(), self.windows, p_max)
        self._raw_fir = _FilterSet(self.raw, channel.ravel(), self.windows, p_max)
        # the level rows alone, for the compiled level test (:func:`.kernels.detection.
        # level_tests`): their parameter filters and floored metric
        lv = np.array([m == LEVEL for m in self.modes])
        self.level_fir = _FilterSet(raw[lv].reshape(-1, size), channel[lv].ravel(),
                                    self.windows[lv], p_max)
        self.level_chol = chol[lv]
        self.level_required = self.required[lv]

    def whitened(self, buf):
        """Return (w (rows, n_params), chi^2 (rows,)) of the buffer (size, 6): [D, e].

        ``w = L' z`` in the floored metric; ``chi^2 = z' V^-1 z`` is an upper bound of every
        hypothesis's GLR on that row.
        """
        w = self._white_fir.apply(buf)
        return w, np.einsum('rp,rp->r', w, w)

    def parameters(self, buf, pos=0):
        """Return the fitted fault parameters z (rows, n_params) of ``buf[pos:pos + size]``.

        ``buf`` holds the residuals [D (3) [rad/s], e (3) [m/s^2]] per sample, oldest first.
        """
        return self._raw_fir.apply(buf, pos)

    def screen(self, buf, pos, fill):
        """Return the largest chi^2 of :meth:`whitened` over the rows ready at ``fill`` samples.

        ``buf[pos:pos + size]`` is the buffer (:meth:`whitened`); a row needing more than
        ``fill`` samples counts as 0.
        """
        f = self._white_fir
        sums = np.zeros(12)
        _k.baseline_sums(f.trend, buf, pos, sums)
        return _k.screen(f.base, f.group_taps, f.group_first, f.group_slot, f.slot,
                         self.required, sums, buf, pos, self.size, fill,
                         np.zeros(len(f.index)), np.zeros(self.n_rows))

    def signatures(self, lift_ang, mom_ang, lin):
        """Return the signatures (rows, H, n_params) in each row's parameter layout.

        ``lift_ang`` [rad/s^2], ``mom_ang`` [rad/s] and ``lin`` [m/s^2] are (H, 3).
        """
        n_h = lift_ang.shape[0]
        per_mode = []
        for m in self.mode_names:
            if self.k_ang[m] == 1:
                ang = lift_ang
            else:
                ang = np.stack([lift_ang, mom_ang], axis=2).reshape(n_h, -1)
            sig = np.concatenate([ang, lin], axis=1)
            per_mode.append(np.pad(sig, ((0, 0), (0, self.n_params - sig.shape[1]))))
        return np.stack(per_mode)[self.mode_index]

    def glr(self, z, sig, rows=slice(None)):
        """Return the hypothesis tests of parameters ``z`` (rows, n_params), signatures ``sig``.

        Returns (g, A, fit, g_noise), each (rows, H): the GLR
        ``g = (s' V^-1 z)^2 / (s' V^-1 s)`` (0 unless ``A = s' V^-1 z / s' V^-1 s > 0``) and
        the chi^2 it leaves unexplained, in the floored metric, and the GLR in the sensor-noise
        metric (for isolation). ``rows`` selects the bank rows ``z`` and ``sig`` belong to.
        """
        g, amp, fit = _glr_metric(self.chol[rows], z, sig)
        return g, amp, fit, _glr_metric(self.chol_noise[rows], z, sig)[0]

    def glr_gap(self, dz, sig, rows):
        """Return (g, A, fit) of the change ``dz`` of level-row parameters across a dropout.

        ``dz`` is the level rows' parameters after the dropout minus those before it, so its
        covariance is twice one window's sensor noise plus the gap floors
        (``gap_angular_model_error``, ``gap_linear_model_error``): what the unmodelled terms
        (drag, accelerometer bias, the freestream terms of eq. (prop_f)) may change by over
        ``gap_test_span``. One metric serves detection and isolation.
        """
        return _glr_metric(self.chol_gap[rows], dz, sig)


class _FilterSet:
    """The non-zero FIR filters of a bank as baseline + window taps, in lane groups.

    Every filter of a row is an offset and a trend over the whole buffer (the baseline the
    estimator projects out) plus taps on the row's window (the newest ``N`` samples, where the
    fault shapes are non-zero): evaluated so, a filter costs ``N`` taps instead of ``B``
    (:func:`.kernels.detection.channel_filters`). The filters of a row share the window, so
    up to six of them (one per channel) run side by side, one lane each.

    Parameters
    ----------
    filters : array (rows * n_params, size)
        One filter per (row, parameter) over the buffer, oldest sample first.
    channel : int array (rows * n_params,)
        The channel (0-5: D_p, D_q, D_r, e_x, e_y, e_z) each filter reads.
    windows : int array (rows,)
        Each row's window [samples].
    n_params : int
    """

    def __init__(self, filters, channel, windows, n_params):
        size = filters.shape[1]
        order = sorted((int(channel[i]), i) for i in range(len(filters)) if np.any(filters[i]))
        self.index = np.array([i for _, i in order], dtype=np.int64)
        self.trend = (np.arange(size) - 0.5 * (size - 1)) / size
        x0 = np.column_stack([np.ones(size), self.trend])
        n = windows[self.index // n_params]
        first = (size - n).astype(np.int64)
        self.base = np.zeros((len(order), 2))
        taps = np.zeros((len(order), int(n.max())))
        for k, i in enumerate(self.index):
            f, head = filters[i], first[k]
            if head:
                self.base[k] = np.linalg.lstsq(x0[:head], f[:head], rcond=None)[0]
            rest = f - x0 @ self.base[k]
            if np.max(np.abs(rest[:head]), initial=0.0) > 1e-9 * np.max(np.abs(f)):
                raise ValueError('a filter is not baseline + window taps')
            taps[k, :size - head] = rest[head:]
        # lane groups: filters of one row, at most one per channel (lane c reads channel c),
        # evaluated side by side; ``group_slot`` names each lane's filter (-1: none)
        lanes = {}
        for k, i in enumerate(self.index):
            row, c, j = int(i // n_params), int(channel[i]), 0
            while lanes.get((row, j), [-1] * 6)[c] >= 0:
                j += 1
            lanes.setdefault((row, j), [-1] * 6)[c] = k
        keys = list(lanes)
        self.group_slot = np.array([lanes[key] for key in keys], dtype=np.int64)
        self.group_first = np.array([size - windows[row] for row, _ in keys], dtype=np.int64)
        self.group_taps = np.zeros((len(keys), taps.shape[1], 6))
        for g, key in enumerate(keys):
            for c, k in enumerate(lanes[key]):
                if k >= 0:
                    self.group_taps[g, :, c] = taps[k]
        slot = -np.ones(len(windows) * n_params, dtype=np.int64)
        slot[self.index] = np.arange(len(order))
        self.slot = slot.reshape(len(windows), n_params)
        self.shape = (len(windows), n_params)

    def apply(self, buf, pos=0):
        """Return every filter's output on ``buf[pos:pos + size]`` as (rows, n_params)."""
        values = np.zeros(len(self.index))
        _k.channel_filters(self.base, self.group_taps, self.group_first, self.group_slot,
                           self.trend, buf, pos, values)
        out = np.zeros(self.shape[0] * self.shape[1])
        out[self.index] = values
        return out.reshape(self.shape)


class TemplateBank:
    """Exact fault templates for the change windows, built from the prediction history.

    Under "rotor set h lost with spin-down ``mode`` just before the newest ``N`` samples" the
    residual is the predicted contribution of those rotors that did not happen, less what the
    spinning-down rotor still gives, per sample and axis (body FLU):

    * integrated angular residual, instant: ``-(C(b) - C(o)) + (M(b) - M(o))``; lag:
      ``-(C(b) - C(o)) + c(o) T/2 (1 - e2) + (M(b) - M(o) e1)``
    * specific force residual, instant: ``-L(b)``; lag: ``-(L(b) - L(o) e2)``

    with ``c`` the rotors' predicted angular acceleration, ``C`` its time integral, ``L`` their
    specific force, ``M = J w`` the body-rate change their momentum stands for, ``o`` the last
    sample before the onset, ``e1 = exp(-t/T)``, ``e2 = exp(-2t/T)`` (speed and thrust of a
    rotor coasting down with the motor time constant T). The template follows the commands the
    dead rotor keeps receiving (a controller fighting the failure), which a fixed shape cannot.

    Each channel's template ``T`` gives, after the buffer's baseline (offset + trend) is
    projected out (``P``), an amplitude estimate ``a = T'P y / T'P T`` with variance
    ``sigma^2 / T'P T`` plus the model-error floor: an unknown acceleration step (std ``f``)
    or rate step from the onset, ``f^2 (T'P r / T'P T)^2`` with ``r`` that unit ramp/step.
    The channels' estimates combine into the GLR of a common amplitude ``A`` (the lost
    fraction) and a chi^2 of their disagreement (goodness of fit). Compiled:
    :func:`.kernels.detection.template_glr` forms each template entry in its window
    (:func:`.kernels.detection.template_value`) and tests it; this class holds its arrays.

    Parameters
    ----------
    config : DetectionConfig
    motor_time_constant : float
        T [s].
    size : int
        Buffer length B [samples].
    """

    FIELDS = 12      # per rotor and sample: C (3), c (3), L (3), M (3)

    def __init__(self, config, motor_time_constant, size):
        dt = config.period
        windows = np.array(sorted(config.samples(w) for w in config.change_windows))
        n_max = int(windows[-1])
        self.windows, self.n_max, self.size = windows, n_max, size
        self.modes = tuple(m for m in config.decay_modes)
        j = np.arange(size, dtype=float)
        x0 = np.column_stack([np.ones(size), (j - 0.5 * (size - 1)) / size])
        self.gram_inv = np.linalg.inv(x0.T @ x0)              # (2, 2)
        self.x0 = x0
        jj = np.arange(1, n_max + 1)                          # hist rows 1..n_max
        first = (n_max - windows)[:, None]                    # hist row of the onset sample o
        self.mask = (jj[None, :] > first).astype(float)       # (n, n_max)
        t = np.maximum(0.0, jj[None, :] - first) * dt
        tm = motor_time_constant
        self.e1 = np.exp(-t / tm) * self.mask
        self.e2 = np.exp(-2.0 * t / tm) * self.mask
        self.lift_lag = 0.5 * tm * (1.0 - self.e2) * self.mask
        # projected unit ramp and step of each window (for the floors), newest n_max rows
        tt = np.maximum(0.0, j[None, :] - (size - 1 - windows[:, None])) * dt   # (n, B)
        step = (tt > 0.0).astype(float)
        self.ramp_p = self._project(tt)[:, size - n_max:]
        self.step_p = self._project(step)[:, size - n_max:]
        g2, a2 = config.gyro_noise ** 2, config.accel_noise ** 2
        self.noise_var = np.array([g2, g2, g2, a2, a2, a2])
        self.floor_ramp = np.array(list(config.angular_model_error) + [0.0, 0.0, 0.0])
        self.floor_step = np.array([config.momentum_model_error] * 3
                                   + list(config.linear_model_error))

    def _project(self, rows):
        """Return ``rows`` (k, B) with the baseline (offset + trend) projected out."""
        return rows - (rows @ self.x0) @ self.gram_inv @ self.x0.T

    def kernel_blocks(self):
        """Return the arrays of :func:`.kernels.detection.template_glr` (workspace blocks)."""
        return dict(
            t_modes=np.array([_k.MODE_INSTANT if m == 'instant' else _k.MODE_LAG
                              for m in self.modes], dtype=np.int64),
            t_windows=self.windows.astype(np.int64), t_lift=self.lift_lag, t_e1=self.e1,
            t_e2=self.e2, t_x0=self.x0, t_gram=self.gram_inv, t_ramp=self.ramp_p,
            t_step=self.step_p, t_noise=self.noise_var, t_floor_ramp=self.floor_ramp,
            t_floor_step=self.floor_step)


@kept(maxsize=8)
def _design(config, motor_time_constant, n_hypotheses):
    """Return (ShapeBank, Thresholds, TemplateBank) of a configuration and motor lag [s].

    Constants of their arguments (nothing changes them after construction): the last ones
    built are shared by the detectors of one process (a campaign builds one per run, about
    30 ms each); a configuration that cannot be hashed is built anew.
    """
    bank = ShapeBank(config, motor_time_constant)
    thresholds = derive_thresholds(config, bank.n_rows, n_hypotheses, bank.params_per_mode)
    return bank, thresholds, TemplateBank(config, motor_time_constant, bank.size)


def _inv_chol(v, floors):
    """Return the Cholesky factor of ``(v + diag(floors^2))^-1`` (a scalar or a matrix)."""
    v = np.atleast_2d(v) + np.diag(np.square(np.atleast_1d(floors)))
    out = np.linalg.cholesky(np.linalg.inv(v))
    return out if out.size > 1 else float(out[0, 0])


def _glr_metric(chol, z, sig):
    """Return (g, A, fit) of parameters z (rows, P) against signatures sig (rows, H, P).

    ``chol`` (rows, P, P) whitens each row's parameters (``V^-1 = L L'``); per row
    :func:`.kernels.detection.glr_metric`.
    """
    shape = sig.shape[:2]
    g, amp, fit = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    z, sig = np.ascontiguousarray(z, dtype=float), np.ascontiguousarray(sig, dtype=float)
    for r in range(shape[0]):
        _k.glr_metric(np.ascontiguousarray(chol[r]), z[r], sig[r], g[r], amp[r], fit[r])
    return g, amp, fit


def _ls_rows(x, n_fault):
    """Return (filters (n_fault, B), covariance (n_fault, n_fault)) of x's last columns."""
    xtx_inv = np.linalg.inv(x.T @ x)
    return (xtx_inv @ x.T)[-n_fault:], xtx_inv[-n_fault:, -n_fault:]


# -- the motor model ------------------------------------------------------------------------------
class _MotorModel:
    """Predicted rotor speeds from the commands: first-order lag with the slew-rate limit.

    The exact solution of the simulator's motor ODE for a held command (a ramp at the slew
    limit, then the exponential); commands are clipped like the motors clip them
    (``[0, max_rotor_speed]`` in each rotor's spin direction). The state is the vector
    :attr:`state` (``MS_*`` of :mod:`.kernels.detection`) and the pending commands
    :attr:`queue`; :func:`.kernels.detection.motor_advance` and
    :func:`.kernels.detection.motor_command` do the work.

    Parameters
    ----------
    vehicle : Vehicle
    vp : float64 array, optional
        Its kernel parameters (default: packed here).
    state : float64 array (MS_SIZE,), optional
        Where the state lives (a view into the detector's workspace).
    lag_uncertainty : float
        [s] how far the motors' lag may be from the vehicle file's: the envelope models run
        the same commands at that much faster and slower lags (:func:`.kernels.detection.
        envelope_lags`; 0: none).
    """

    def __init__(self, vehicle, vp=None, state=None, lag_uncertainty=0.0):
        self.vp = vp if vp is not None else pack_vehicle(vehicle)
        self.spin = tuple(float(s) for s in vehicle.spin)
        self.spin_a = np.array(self.spin)           # the same, for the kernels
        self.state = state if state is not None else np.zeros(_k.MS_SIZE)
        self.state[:] = 0.0
        self.state[_k.MS_T] = math.nan
        self.state[_k.MS_RUN:_k.MS_RUN + 4] = 1.0
        self.state[_k.MS_TAU_ENV:_k.MS_TAU_ENV + 2] = _k.envelope_lags(
            vehicle.motor_time_constant, lag_uncertainty)
        self.queue = np.zeros((16, 5))
        self._w0 = np.zeros(4)

    @property
    def t(self):
        """Return the model time [s], None before the first command."""
        t = self.state[_k.MS_T]
        return None if math.isnan(t) else float(t)

    @property
    def w(self):
        """Return the predicted signed speeds [rad/s] (list of 4), None before a command."""
        return None if self.t is None else self.state[_k.MS_W:_k.MS_W + 4].tolist()

    @property
    def dead(self):
        """Return the 1-based rotors known to be lost (they follow no command)."""
        return tuple(i + 1 for i in range(4) if self.state[_k.MS_RUN + i] == 0.0)

    def kill(self, rotors):
        """Mark ``rotors`` (1-based) as lost: speed 0 from now on, whatever the command."""
        for k in rotors:
            _k.motor_kill(self.state, self.queue, k - 1)

    def command(self, t, cmd, w0=None):
        """Take a command valid from time ``t`` [s]; return False if it came late.

        The first command starts the model at ``w0`` (measured speeds) or at the command.
        """
        cmd = self._start(cmd, w0)
        return bool(self._with_room(lambda queue: _k.motor_command(
            self.vp, self.state, queue, float(t), cmd, self._w0, w0 is not None)))

    def take_command(self, st, t, cmd, w0, warmup):
        """The detector's command (:func:`.kernels.detection.command_step`): its code.

        ``st`` is the detector's state vector (the order check, the arming ``warmup`` [s]
        after the first command); otherwise as :meth:`command`. Return 1 taken, 0 late,
        CMD_OUT_OF_ORDER (refused, nothing changed).
        """
        cmd = self._start(cmd, w0)
        return self._with_room(lambda queue: _k.command_step(
            self.vp, st, self.state, queue, float(t), cmd, self._w0, w0 is not None, warmup))

    def _start(self, cmd, w0):
        """Keep the measured start speeds ``w0`` (if given); return ``cmd`` as floats."""
        if w0 is not None:
            self._w0[:] = w0
        return np.asarray(cmd, dtype=float)

    def _with_room(self, take):
        """Return ``take(queue)`` (a kernel's code), doubling the queue while it is full."""
        while True:
            done = take(self.queue)
            if done != _k.QUEUE_FULL:
                return done
            self.queue = np.concatenate([self.queue, np.zeros_like(self.queue)])

    def advance(self, t):
        """Propagate the predicted speeds to time ``t`` [s] through the pending commands."""
        _k.motor_advance(self.vp, self.state, self.queue, float(t))

    def speeds_at(self, t):
        """Return the predicted speeds at ``t`` >= the model time without moving the model."""
        if self.t is None:
            return None
        state = self.state.copy()
        _k.motor_advance(self.vp, state, self.queue, max(float(t), self.t))
        return state[_k.MS_W:_k.MS_W + 4].tolist()


# -- IMU health ----------------------------------------------------------------------------------
IMU_STUCK = 'stuck'
IMU_IMPLAUSIBLE = 'implausible'


class ImuHealth:
    """Stuck and implausible IMU streams: the checks behind ``FaultStatus.imu_fault``.

    * **Stuck**: the gyro (or the accelerometer) vector repeats bit for bit for
      ``stuck_samples`` samples in a row although the stamps advance. A MEMS reading is the
      true value plus white noise of std ``sigma`` quantised by the ADC: two independent
      readings of one axis fall in the same quantum ``q`` with probability about
      ``q / (2 sqrt(pi) sigma)``, 0.07 for a quantum as coarse as ``sigma / 4`` (the shipped
      gyro's 0.11 rad/s noise against a 16-bit 2000 deg/s quantum of 1.1e-3 rad/s gives
      0.003). A whole 3-axis vector repeats with 3.5e-4 and three repeats in a row (4 samples)
      with 4e-11 per sample: 1.6e-4 per hour at 1 kHz, below the detector's 1e-3 /h budget.
      A noise-free stream (a simulation with the noise off, resting exactly at its trim)
      repeats legitimately, so the check arms only once ``noise_evidence`` samples in a row
      have changed every vector.
    * **Implausible**: ``implausible_samples`` samples in a row with a gyro axis at or beyond
      ``gyro_range`` (saturated), or a specific force no thrust of the rotors can explain
      (eq. (trans_motion): ``m a_sf = sum f_i a_i + f_drag``, every ``f_i`` in ``[0, f_max]``
      along its tilted axis ``a_i``): ``|accel_b|`` beyond ``4 f_max / m`` plus
      ``specific_force_margin`` (drag, vibration), or a body-z component below minus the
      margin (the rotors only push along +z). A single such sample is skipped like a lost
      one.
    * **Clipped**: a gyro axis at 98 % of ``gyro_clip`` (the sensor's full scale, +-2000 deg/s)
      or beyond. The sample is skipped like a lost one, without counting as implausible: the
      relaxed hover spins at 95 rad/s, so after the spin-up every sample clips, and a clipped
      rate would make the monitor see a second failure that is not there. While the gyro
      clips there is no second-failure monitor (docs/detection.md).

    Parameters
    ----------
    config : DetectionConfig
    accel_limit : float
        Largest plausible ``|accel_b|`` [m/s^2].
    """

    def __init__(self, config, accel_limit, params=None, state=None):
        self.config = config
        self.accel_limit = accel_limit
        self.bind(params if params is not None else np.zeros(_k.HP_SIZE),
                  state if state is not None else np.zeros(_k.HS_SIZE))

    def bind(self, params, state):
        """Keep the parameters and the state in ``params`` (HP_SIZE,), ``state`` (HS_SIZE,).

        (Views into the detector's workspace.) The stream is forgotten.
        """
        c = self.config
        self.params, self.state = params, state
        params[[_k.HP_GYRO_RANGE, _k.HP_ACCEL_LIMIT, _k.HP_MARGIN, _k.HP_IMPLAUSIBLE,
                _k.HP_STUCK, _k.HP_EVIDENCE, _k.HP_CLIP]] = (
            c.gyro_range, self.accel_limit, c.specific_force_margin, c.implausible_samples,
            c.stuck_samples, c.noise_evidence, c.gyro_clip)
        self.reset()

    def reset(self):
        """Forget the stream (a ground test)."""
        self.state[:] = 0.0
        self.reason = ''

    @property
    def noisy(self):
        """Return True once the stream has shown its noise (the stuck check is armed)."""
        return bool(self.state[_k.HS_NOISY])

    @property
    def bad_sample(self):
        """Return True if the latest sample is implausible or clipped (it is not used)."""
        return bool(self.state[_k.HS_WHY])

    @property
    def repeating(self):
        """Return True if the latest sample repeats the one before (gyro or accel)."""
        return max(self.state[_k.HS_REPEATS:_k.HS_REPEATS + 2]) > 0

    def check(self, t, gyro, accel):
        """Return '' (trusted), IMU_STUCK or IMU_IMPLAUSIBLE after the sample at ``t`` [s].

        ``gyro`` [rad/s] and ``accel`` [m/s^2] are 3 floats (body FLU), compared bit for bit
        with the previous sample's (:func:`.kernels.detection.health_check`).
        :attr:`reason` then says why in words.
        """
        code = _k.health_check(self.params, self.state, np.asarray(gyro, dtype=float),
                               np.asarray(accel, dtype=float))
        return self.explain(t, code)

    def explain(self, t, code):
        """Return the code's name ('' for trusted) and set :attr:`reason` for a fault."""
        if code == _k.IMU_OK:
            return ''
        c, st = self.config, self.state
        gyro = st[_k.HS_LAST:_k.HS_LAST + 3].tolist()
        accel = st[_k.HS_LAST + 3:_k.HS_LAST + 6].tolist()
        if code == _k.IMU_IMPLAUSIBLE_CODE:
            if st[_k.HS_WHY] == 1.0:
                why = (f'gyro {[round(x, 2) for x in gyro]} rad/s at or beyond its range '
                       f'{c.gyro_range:g} rad/s')
            else:
                why = (f'specific force {[round(x, 2) for x in accel]} m/s^2: no rotor thrust '
                       f'explains it (|a| <= {self.accel_limit:.1f}, a_z >= '
                       f'-{c.specific_force_margin:g} m/s^2)')
            self.reason = (f'implausible for {int(st[_k.HS_BAD])} samples at t = {t:.4f} s: '
                           f'{why}')
            return IMU_IMPLAUSIBLE
        rep = st[_k.HS_REPEATS:_k.HS_REPEATS + 2]
        which = 'gyro' if rep[0] >= rep[1] else 'accelerometer'
        self.reason = (f'stuck: the {which} repeated the same values for {int(max(rep)) + 1} '
                       f'samples up to t = {t:.4f} s with advancing stamps')
        return IMU_STUCK


# -- the detector ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Decision:
    """A latched failure declaration.

    rotors : tuple of 1-based rotors; t : decision time [s]; onset : estimated failure time
    (start of the deciding window; for 'gap' the last sample before the dropout) [s]; mode :
    the spin-down shape that fitted best ('instant', 'lag', 'level' or 'gap'; 'resumed' for
    a declaration taken over by :meth:`RotorFailureDetector.resume`); window : its
    length [s]; statistic : its GLR g; margin : g minus the best other rotor set's g;
    loss_fraction : estimated A; confidence : posterior
    in [0, 1]; channel : 'imu' or 'imu+esc' (ESC flag lowered the threshold); esc_agrees :
    True/False when ESC telemetry flagged rotors at the decision (the same / others), None
    without telemetry or before it flags anything.
    """

    rotors: tuple
    t: float
    onset: float
    mode: str
    window: float
    statistic: float
    margin: float
    loss_fraction: float
    confidence: float
    channel: str
    esc_agrees: object = None


class _StateField:
    """A detector attribute kept in the kernels' state vector ``st`` (NaN for None)."""

    def __init__(self, index, kind, doc, optional=False):
        self.index, self.kind, self.optional = index, kind, optional
        self.__doc__ = doc

    def __get__(self, det, owner=None):
        if det is None:
            return self
        value = det._st[self.index]
        return None if self.optional and math.isnan(value) else self.kind(value)

    def __set__(self, det, value):
        det._st[self.index] = math.nan if value is None else value


class RotorFailureDetector:
    """Model-based detector and isolator of lost rotors (see the module docstring).

    Parameters
    ----------
    vehicle : Vehicle
    config : DetectionConfig, mapping or path, optional
        Default: the shipped ``config/detection.yaml``.
    screen : bool
        Skip the hypothesis tests of a sample whose fixed-shape statistic ``chi^2 = z' V^-1 z``
        is below half the threshold (no template comes near a decision then; docs/detection.md).
        False evaluates every g (diagnostics: :attr:`peak_statistic` is then the largest g).
    record : bool
        Keep ``(t, best g per rotor set, best g_noise per rotor set)`` of every evaluated sample
        in :attr:`history` (diagnostics and figures).

    Feed it, in time order: :meth:`update_imu` for every IMU sample, :meth:`update_command`
    whenever the rotor command changes (stamped with the time from which it holds; give it
    before the IMU samples after that time), and :meth:`update_telemetry` with ESC telemetry
    if there is any. :meth:`status` returns the :class:`FaultStatus`; :attr:`decision` the
    details of a declaration.
    """

    def __init__(self, vehicle, config=None, screen=True, record=False):
        self._record = bool(record)
        if config is None:
            config = load_detection_config()
        elif isinstance(config, dict):
            config = detection_config_from_mapping(config)
        elif not isinstance(config, DetectionConfig):
            config = load_detection_config(config)
        self.vehicle = vehicle
        self.config = config
        self.model = QuadrotorModel(vehicle)
        inv = np.linalg.inv(self.model.inertia_total_b)
        axes = vehicle.rotor_inertia_zz * np.asarray(vehicle.thrust_axis_b)     # (4, 3)
        self._jrot = np.ascontiguousarray(inv @ axes.T)   # (3, 4): body-rate change per rad/s
        self._vp = self.model.rotors.vp                # kernel vehicle parameters
        self._mass = float(vehicle.mass)
        self.hypotheses = SINGLE_HYPOTHESES + (PAIR_HYPOTHESES if config.detect_pairs else ())
        self._hmat = np.array([[1.0 if (i + 1) in h else 0.0 for i in range(4)]
                               for h in self.hypotheses])               # (H, 4)
        sets = [set(h) for h in self.hypotheses]
        self._rivals = np.array([[j != i and not sets[j] >= sets[i] for j in range(len(sets))]
                                 for i in range(len(sets))])
        # prior odds of rotor set j against the declared i (confidence): a superset pair is
        # pair_prior as likely, every other set equally likely
        self._prior_odds = np.array([[0.0 if j == i else (config.pair_prior if not self._rivals[
            i, j] else 1.0) for j in range(len(sets))] for i in range(len(sets))])
        self.bank, self.thresholds, self.templates = _design(
            config, float(vehicle.motor_time_constant), len(self.hypotheses))
        self.buffer_size = self.bank.size
        self._level_rows = np.array([m == LEVEL for m in self.bank.modes])
        self._fit_level = self.thresholds.fit[LEVEL] if LEVEL in self.thresholds.fit else 0.0
        self._fit_dof = np.array(self.thresholds.fit_dof)
        self._hist_len = self.templates.n_max + 1
        full = self.model.rotors.wrench([s * vehicle.max_rotor_speed for s in vehicle.spin],
                                        (0.0, 0.0, 0.0))[2]     # f_max per rotor [N]
        self._accel_limit = sum(full) / vehicle.mass + config.specific_force_margin
        self._drag_per_mass = tuple(k / vehicle.mass for k in vehicle.translational_drag[:2])
        self._screen = bool(screen)
        self.reset()

    # -- state --------------------------------------------------------------------------------
    def _workspace(self):
        """Return the blocks of the compiled state (:func:`.kernels.detection.pack_workspace`).

        Constants (the filters, the metrics, the template arrays) and the state, zeroed: the
        residual buffer ``buf`` (2 B, 6) [D (3) [rad/s], e (3) [m/s^2]] and the per-rotor
        prediction history ``hist`` (2 n, 4, FIELDS), both written twice (ring buffers).
        """
        bank, tb, c = self.bank, self.templates, self.config
        b, n, n_h = self.buffer_size, self._hist_len, len(self.hypotheses)
        dp = np.zeros(_k.DP_SIZE)
        dp[_k.DP_MASS] = self._mass
        dp[_k.DP_DRAG:_k.DP_DRAG + 3] = (c.airspeed_filter_time,) + self._drag_per_mass
        dp[_k.DP_PERIOD], dp[_k.DP_MAX_GAP], dp[_k.DP_WARMUP] = c.period, c.max_gap, c.warmup
        dp[_k.DP_SCREEN] = self._screen
        dp[_k.DP_FIT_LEVEL], dp[_k.DP_FIT_ALLOW] = self._fit_level, c.fit_allowance
        dp[_k.DP_MIN_LOSS], dp[_k.DP_MAX_LOSS] = c.min_loss_fraction, c.max_loss_fraction
        sf, lf = bank._white_fir, bank.level_fir
        n_rows = int(np.sum(self._level_rows)) + len(tb.modes) * len(tb.windows)
        blocks = dict(
            st=np.zeros(_k.ST_SIZE), dp=dp, hp=np.zeros(_k.HP_SIZE), hs=np.zeros(_k.HS_SIZE),
            ms=np.zeros(_k.MS_SIZE), buf=np.zeros((2 * b, 6)),
            hist=np.zeros((2 * n, 4, TemplateBank.FIELDS)),
            contrib=np.zeros((4, TemplateBank.FIELDS)),
            contrib_prev=np.zeros((4, TemplateBank.FIELDS)), w=np.zeros((2, 4)),
            jrot=self._jrot, trend=sf.trend, s_base=sf.base, s_taps=sf.group_taps,
            s_vals=np.zeros(len(sf.index)), chi=np.zeros(bank.n_rows), l_base=lf.base,
            l_taps=lf.group_taps, l_vals=np.zeros(len(lf.index)),
            l_chol=bank.level_chol, fit_dof=self._fit_dof, hyp=self._hmat,
            hh=np.zeros((n, n_h, TemplateBank.FIELDS)), z=np.zeros(bank.n_params),
            sig=np.zeros((n_h, bank.n_params)), g=np.zeros((n_rows, n_h)),
            amp=np.zeros((n_rows, n_h)), fit_ok=np.zeros((n_rows, n_h)),
            g_iso=np.zeros((n_rows, n_h)), ring=np.zeros(_k.RING_SIZE, dtype=np.int64),
            s_first=sf.group_first, s_lanes=sf.group_slot, s_slot=sf.slot,
            required=bank.required.astype(np.int64), l_first=lf.group_first,
            l_lanes=lf.group_slot,
            l_slot=lf.slot, l_required=bank.level_required.astype(np.int64),
            **tb.kernel_blocks())
        return blocks

    def reset(self):
        """Forget everything (decision, residuals, motor model, counters): a ground test."""
        self._fw, self._iw, ws = _k.pack_workspace(self._workspace())
        self._ws = ws
        self._st, self._buf, self._hist, self._ring = ws['st'], ws['buf'], ws['hist'], ws['ring']
        self._motor = _MotorModel(self.vehicle, self._vp, ws['ms'],
                                  self.config.esc_lag_uncertainty)
        if getattr(self, 'health', None) is None:
            self.health = ImuHealth(self.config, self._accel_limit, ws['hp'], ws['hs'])
        else:
            self.health.bind(ws['hp'], ws['hs'])
        st = self._st
        st[[_k.ST_T_IMU, _k.ST_PREV, _k.ST_ARMED_AT]] = math.nan
        st[_k.ST_PY_EVAL] = self._record
        st[[_k.ST_T_ESC, _k.ST_T_CMD]] = math.nan
        st[_k.ST_ESC_NEXT:_k.ST_ESC_NEXT + 4] = math.nan   # the ESC check's delay ring: empty
        ring_clear(st, _k.ST_ESC_RING, _k.ESC_SLOTS, _k.ST_ESC_POS)
        self._esc_since = None
        self._esc_flag = ()
        self._esc_seen = False
        self._esc_col = None           # column of the open set ESC telemetry flags, or None
        self._esc_key = None           # what _sync_esc last computed from
        self._w_measured = None
        self._active = np.arange(len(self.hypotheses))   # rotor sets still tested
        self._gap_ref = None           # (t before the dropout, level rows, their parameters)
        self.decision = None           # the first (latched) decision
        self.decisions = []            # every decision: the first, then further failures
        self.imu_fault = ''            # FaultStatus.imu_fault: '' or IMU_STUCK/IMU_IMPLAUSIBLE
        self.imu_fault_reason = ''     # why, in words ('' while trusted)
        self.imu_faults = 0            # episodes of an untrusted IMU stream
        self.clipped_spans = 0         # restarts after clipped gyro samples (not dropouts)
        self.envelope_refusals = 0     # decisions refused: estimated airspeed > airspeed_limit
        self.airspeed_estimate = None  # [m/s] at the last decision attempt (drag residual)
        self.history = []              # with record=True: (t, g per set, g_noise per set)
        self.rejected = {'nonfinite': 0, 'shape': 0, 'out_of_order': 0, 'late_command': 0}
        self.esc_disagreements = 0     # ESC flags the IMU did not confirm within esc_timeout
        self._sync_esc()

    # the state the kernels keep in ``st`` (counters, times; NaN for None)
    samples = _StateField(_k.ST_SAMPLES, int, 'accepted IMU samples')
    gaps = _StateField(_k.ST_GAPS, int, 'IMU dropouts (intervals > max_gap periods)')
    filled_samples = _StateField(_k.ST_FILLED, int,
                                 'samples interpolated across single lost samples')
    max_statistic = _StateField(_k.ST_MAX, float,
                                'largest g (or its chi^2 bound) of the last sample')
    peak_statistic = _StateField(_k.ST_PEAK, float, 'largest max_statistic since the reset')
    monitor_refusals = _StateField(
        _k.ST_MON_REF, int, 'post-latch samples the IMU alone passed, refused (above '
        'monitor_turn_limit), or whose screen statistic reached the threshold with telemetry '
        'but no ESC flag (the bank is then not run)')
    _t_imu = _StateField(_k.ST_T_IMU, float, 'time of the last accepted IMU sample [s]', True)
    _prev = _StateField(_k.ST_PREV, float, 'time [s] of the last IMU sample in the windows',
                        True)
    _armed_at = _StateField(_k.ST_ARMED_AT, float, 'the tests run from this time [s]', True)
    _t_esc = _StateField(_k.ST_T_ESC, float, 'time of the last ESC telemetry [s]', True)
    _t_cmd = _StateField(_k.ST_T_CMD, float, 'time of the last command [s]', True)

    @property
    def _esc_count(self):
        """Return each rotor's run of consecutive ESC deficit samples (4 ints)."""
        return [int(k) for k in self._st[_k.ST_ESC_COUNT:_k.ST_ESC_COUNT + 4]]

    @property
    def screen(self):
        """Return True if a sample the fixed-shape screen clears skips the tests."""
        return self._screen

    @screen.setter
    def screen(self, value):
        self._screen = bool(value)
        self._ws['dp'][_k.DP_SCREEN] = self._screen

    @property
    def record(self):
        """Return True if every evaluated sample is kept in :attr:`history`."""
        return self._record

    @record.setter
    def record(self, value):
        self._record = bool(value)
        self._st[_k.ST_PY_EVAL] = self._record

    @property
    def imu_fault(self):
        """Return '' while the IMU is trusted, else IMU_STUCK or IMU_IMPLAUSIBLE."""
        return self._imu_fault

    @imu_fault.setter
    def imu_fault(self, code):
        self._imu_fault = code
        self._st[_k.ST_IMU_FAULT] = bool(code)

    @property
    def _gap(self):
        """Return the across-dropout test's reference (:meth:`_gap_reference`) or None."""
        return self._gap_ref if self._st[_k.ST_GAP] else None

    @_gap.setter
    def _gap(self, ref):
        self._gap_ref = ref
        self._st[_k.ST_GAP] = ref is not None

    @property
    def _active(self):
        """Return the indices of the rotor sets still tested."""
        return self._act

    @_active.setter
    def _active(self, act):
        self._act = np.asarray(act, dtype=int)
        self._ws['hyp'][:len(self._act)] = self._hmat[self._act]
        self._st[_k.ST_NACT] = len(self._act)

    def _sync_esc(self):
        """Give the kernels the threshold and the post-latch mode of the ESC state.

        Called at every telemetry sample; recomputed only when what it depends on changed
        (the flagged rotors, the sets still tested, the decisions, the thresholds).
        """
        th = self.thresholds
        key = (self._esc_flag, self._act.tobytes(), len(self.decisions), self._esc_seen,
               th.confirm, th.detect)
        if key == self._esc_key:
            return
        self._esc_key = key
        esc_h = self._esc_hypothesis()
        act = self._active
        self._esc_col = int(np.flatnonzero(act == esc_h)[0]) if esc_h in act else None
        self._st[_k.ST_FLOOR] = th.confirm if self._esc_col is not None else th.detect
        self._st[_k.ST_SCREEN_ONLY] = bool(self.decisions and self._esc_seen
                                           and self._esc_col is None)

    @property
    def armed(self):
        """Return True when the tests run (commands known, warm-up after start/gap over)."""
        st = self._st
        return bool(st[_k.ST_T_IMU] >= st[_k.ST_ARMED_AT] - _EPS_T)     # False if NaN

    @property
    def residual(self):
        """Return the latest residuals: D [rad/s] and e [m/s^2] (body FLU), 6 floats."""
        return self._st[_k.ST_D:_k.ST_E + 3].tolist()

    @property
    def monitor_airspeed(self):
        """Return the de-rotated, filtered drag airspeed [m/s] (the post-latch monitor's gate).

        The drag ``-K_D v_air / m`` is what the lateral residual holds; in the relaxed hover the
        body spins (~95 rad/s), so a steady airspeed turns in the body frame and a plain mean
        over the buffer (:meth:`_inside_envelope`) cancels it. Rotated by the integrated yaw
        into a frame that does not spin, it is steady and a first-order filter
        (``airspeed_filter_time``) averages the noise (0.11 m/s std) and, in the spin, a
        body-fixed accelerometer bias out (:func:`.kernels.detection.track_airspeed`).
        """
        return float(self._st[_k.ST_AIRSPEED])

    @property
    def monitor_turn(self):
        """Return :attr:`monitor_airspeed` x ``|yaw rate|`` [m/s^2] (the monitor's gate).

        The rate at which the body-frame airspeed turns: what the buffer's offset + trend
        baseline cannot follow.
        """
        return float(self._st[_k.ST_TURN])

    @property
    def _pos(self):
        """Return the residual buffer's window start (``_buf[_pos:_pos + B]``)."""
        return int(self._ring[_k.RING_POS])

    @property
    def _hpos(self):
        """Return the contribution history's window start."""
        return int(self._ring[_k.RING_HPOS])

    @property
    def _fill(self):
        """Return the samples in the windows since they restarted."""
        return int(self._ring[_k.RING_FILL])

    @property
    def esc_flagged(self):
        """Return the rotors ESC telemetry currently flags as too slow (tuple, 1-based)."""
        return self._esc_flag

    @property
    def failed_rotors(self):
        """Return every rotor declared lost so far (tuple, 1-based, sorted)."""
        return tuple(sorted({k for d in self.decisions for k in d.rotors}))

    def status(self):
        """Return the current :class:`FaultStatus` (confidence in the reported state).

        After a decision: every rotor lost so far, the least confidence of the decisions,
        ``detected_at`` of the first and ``updated_at`` of the latest. Without one: 0 while
        the tests are not armed (start, dropout, untrusted IMU), else P(no fault).
        ``imu_fault`` is set while the IMU stream is not trusted (:class:`ImuHealth`).
        """
        t = self._t_imu if self._t_imu is not None else 0.0
        return self._status_at(t, self.armed, self.max_statistic)

    def _status_at(self, t, armed, max_statistic):
        """Return :meth:`status` as it was at ``t`` [s] with ``armed`` and ``max_statistic``."""
        if self.decisions:
            return FaultStatus(t, self.failed_rotors, min(d.confidence for d in self.decisions),
                               self.decision.t, self.decisions[-1].t, self.imu_fault)
        if not armed:
            return FaultStatus(t, (), 0.0, None, None, self.imu_fault)
        # P(no fault) with prior odds that put the detection threshold at 50 %
        x = 0.5 * (max_statistic - self.thresholds.detect)
        return FaultStatus(t, (), 1.0 / (1.0 + math.exp(min(50.0, x))), None, None,
                           self.imu_fault)

    def signatures_at(self, omega_b, rotor_speeds):
        """Return each hypothesis's loss signature at a state (docs/detection.md table).

        Parameters
        ----------
        omega_b : sequence of 3 floats
            Body rates [rad/s; body FLU].
        rotor_speeds : sequence of 4 floats
            Signed rotor speeds [rad/s].

        Returns
        -------
        dict
            Rotor set -> dict with ``angular_acceleration`` (the change of the predicted body
            angular acceleration when the rotors make nothing) [rad/s^2; body FLU],
            ``momentum`` (the body-rate change their angular momentum stands for, handed over
            in a spin-down) [rad/s] and ``specific_force`` [m/s^2; body FLU].
        """
        rows = self._contributions(omega_b, rotor_speeds)
        out = {}
        for h, sel in zip(self.hypotheses, self._hmat):
            tot = sel @ rows
            out[h] = dict(angular_acceleration=-tot[3:6], momentum=tot[9:12],
                          specific_force=-tot[6:9])
        return out

    # -- inputs -------------------------------------------------------------------------------
    def update(self, imu=None, command=None, telemetry=None):
        """Feed any of an IMU sample, a command and telemetry (in that order); return status."""
        if imu is not None:
            self.update_imu(imu)
        if telemetry is not None:
            self.update_telemetry(telemetry)
        if command is not None:
            self.update_command(command)
        return self.status()

    def update_command(self, rotor_speeds):
        """Take the commanded signed rotor speeds (RotorSpeeds) valid from ``rotor_speeds.t``.

        Returns False (and warns) if the sample is rejected; a command older than the motor
        model's time is applied from now and counted as ``late_command``.
        """
        t, speeds = self._check('command', rotor_speeds, 'speeds', 4)
        if speeds is None:
            return False
        last = self._t_cmd
        done = self._motor.take_command(self._st, t, speeds, self._w_measured,
                                        self.config.warmup)
        if done == _k.CMD_OUT_OF_ORDER:
            return self._reject('out_of_order', f'command at t = {t!r} s is older than the '
                                                f'last one ({last!r} s)')
        if not done:
            self.rejected['late_command'] += 1
        return True

    def update_telemetry(self, rotor_speeds):
        """Take measured signed rotor speeds (ESC telemetry, RotorSpeeds); return accepted."""
        t, speeds = self._check('telemetry', rotor_speeds, 'speeds', 4)
        if speeds is None:
            return False
        c, motor = self.config, self._motor
        counts = np.zeros(4, dtype=np.int64)
        top = _k.telemetry_step(self._vp, self._st, motor.state, motor.queue, t,
                                np.asarray(speeds, dtype=float), motor.spin_a,
                                self.thresholds.esc_z * c.esc_noise, c.esc_relative_tolerance,
                                c.esc_delay_uncertainty, counts)
        if top == _k.TEL_OUT_OF_ORDER:
            return self._reject('out_of_order', f'telemetry at t = {t!r} s is not newer than '
                                                f'the last one ({self._t_esc!r} s)')
        _k.take_telemetry(self._st, t, None if top == _k.TEL_NO_MODEL else counts)
        self._esc_seen = True
        self._sync_esc()
        if motor.t is None:
            self._w_measured = speeds          # starts the motor model at the first command
        if top == _k.TEL_NO_MODEL:
            return True
        flagged = tuple(i + 1 for i in range(4) if counts[i] >= c.esc_samples)
        if flagged and (not self._esc_flag or not self.armed):
            self._esc_since = t                        # the IMU can only confirm when armed
        if not flagged:
            self._esc_since = None
        elif self._esc_since is not None and t - self._esc_since > c.esc_timeout:
            self.esc_disagreements += 1
            warnings.warn(DetectorInputWarning(
                f'ESC telemetry flags rotor(s) {list(flagged)} since t = {self._esc_since:.4f} '
                f's but the IMU residual does not confirm a loss: telemetry fault?'),
                stacklevel=2)
            self._esc_since = None                     # warn once per timeout
        self._esc_flag = flagged
        self._sync_esc()
        return True

    def update_imu(self, sample):
        """Process one IMU sample (ImuSample); return False (and warn) if it is rejected.

        A sample of float arrays goes straight to :func:`.kernels.detection.imu_step` (the
        checks, the health, the motor model, the residuals, the screen and the tests in one
        call); Python only handles what its code asks for (:meth:`_after_step`).
        """
        t = getattr(sample, 't', None)
        gyro = getattr(sample, 'gyro_b', None)
        accel = getattr(sample, 'accel_b', None)
        if isinstance(t, float) and type(gyro) is np.ndarray and type(accel) is np.ndarray \
                and gyro.shape == _SHAPE3 and accel.shape == _SHAPE3 \
                and gyro.dtype == _FLOAT and accel.dtype == _FLOAT:
            code = _k.imu_step(self._vp, self._fw, self._iw, self._motor.queue, t, gyro, accel)
            return self._finish_imu(code, sample)
        return self._update_imu_checked(sample)

    def _finish_imu(self, code, sample):
        """Finish ``sample`` after :func:`.kernels.detection.imu_step` returned ``code``.

        What :meth:`update_imu` does after the kernel (the compiled closed loop calls the
        kernel itself, then this); return False if the sample is rejected.
        """
        if not code:
            return True
        if not code & _k.STEP_REJECT:
            return self._after_step(code, float(sample.t))
        return self._update_imu_checked(sample)

    def _update_imu_checked(self, sample):
        """Check an IMU sample in Python (reasons, warnings), then take it like update_imu."""
        t, gyro = self._check('IMU', sample, 'gyro_b', 3)
        if gyro is None:
            return False
        accel = self._vector(getattr(sample, 'accel_b', None), 3)
        if accel is None:
            reason = 'shape' if self._vector(getattr(sample, 'accel_b', None), 3, False) \
                is None else 'nonfinite'
            return self._reject(reason, f'IMU sample at t = {t!r} s: accel_b must be 3 finite '
                                        f'numbers, got {getattr(sample, "accel_b", None)!r}')
        if self._t_imu is not None and t <= self._t_imu + _EPS_T:
            return self._reject('out_of_order', f'IMU sample at t = {t!r} s is not newer than '
                                                f'the last one ({self._t_imu!r} s)')
        gyro, accel = np.array(gyro), np.array(accel)
        code = _k.imu_step(self._vp, self._fw, self._iw, self._motor.queue, t, gyro, accel)
        return self._after_step(code, t) if code else True

    def _after_step(self, code, t):
        """Do what the code of :func:`.kernels.detection.imu_step` asks for; return True."""
        if code & _k.STEP_IMU_FAULT:
            self._distrust_imu(t, self.health.explain(t, int(self._ws['hs'][_k.HS_CODE])))
            return True
        if code & _k.STEP_DROPOUT:
            prev_t = self._prev
            self._gap_warning(t, prev_t)
            self._gap = self._gap_reference(prev_t)
            hs = self._ws['hs']
            code = _k.imu_resume(self._vp, self._fw, self._iw, t, hs[_k.HS_LAST:_k.HS_LAST + 3],
                                 hs[_k.HS_LAST + 3:_k.HS_LAST + 6])
        if code & _k.STEP_TRUSTED:          # a warm-up of trusted samples since the fault
            self.imu_fault = self.imu_fault_reason = ''
        if code & _k.STEP_EVALUATE:
            self._evaluate(t, bool(code & _k.STEP_RUN_BANK))
        elif code & _k.STEP_CANDIDATE:
            self._decide(t, *self._kernel_tests())
        return True

    # -- internals ----------------------------------------------------------------------------
    def _gap_warning(self, t, prev_t):
        """Count and explain the samples missing from the windows between ``prev_t`` and ``t``.

        Samples that arrived clipped (:class:`ImuHealth`) are received, not lost: a span of
        them is a clipped span (``clipped_spans``), a dropout (``gaps``) only if samples are
        also missing beyond ``max_gap``. A clipped span after a declaration is expected (the
        relaxed hover spins beyond +-2000 deg/s, and the gyro comes back in range as the
        vehicle spins down at touchdown): counted, not warned about.
        """
        st = self._st
        clips = int(st[_k.ST_CLIPS])
        lost = (t - prev_t) / self._ws['dp'][_k.DP_PERIOD] - clips
        clipped = f' ({clips} clipped)' if clips else ''
        if lost > self._ws['dp'][_k.DP_MAX_GAP]:
            self.gaps += 1
            warnings.warn(DetectorInputWarning(
                f'IMU dropout: {t - prev_t:.4f} s without usable samples{clipped} before '
                f't = {t:.4f} s; residual windows restarted, tests re-arm after '
                f'{self.config.warmup} s'), stacklevel=4)
            return
        self.clipped_spans += 1
        if self.decision is None:
            warnings.warn(DetectorInputWarning(
                f'gyro clipped at its full scale (gyro_clip = {self.config.gyro_clip:.4g} '
                f'rad/s) for {clips} samples before t = {t:.4f} s: no tests meanwhile; '
                f'residual windows restarted, tests re-arm after {self.config.warmup} s'),
                stacklevel=4)

    def _distrust_imu(self, t, code):
        """Stop using the IMU stream (stuck or implausible) until a warm-up of trusted data."""
        if self.imu_fault != code:
            self.imu_faults += 1
            warnings.warn(DetectorInputWarning(
                f'IMU not trusted ({code}): {self.health.reason}; no rotor is declared from it '
                f'until {self.config.warmup} s of trusted samples'), stacklevel=3)
        self.imu_fault = code
        self.imu_fault_reason = self.health.reason
        self._prev = None                      # the windows restart with trusted data
        self._gap = None
        self._armed_at = t + self.config.warmup

    def _gap_reference(self, t_before):
        """Return what the across-dropout test compares with, or None.

        (``t_before`` [s], the level rows ready before the dropout, their parameters: the
        slope of ``D`` and the mean of ``e`` over the newest samples before it).
        """
        bank = self.bank
        ready = self._level_rows & (bank.required <= self._fill)
        if not ready.any():
            return None
        p = self._pos
        return t_before, ready, bank.parameters(self._buf[p:p + bank.size])

    def _contributions(self, gyro, w):
        """Return each rotor's predicted part [C = 0, c, L, M] (4, 12) at body rates ``gyro``.

        ``gyro`` [rad/s; body FLU] and the signed rotor speeds ``w`` [rad/s] are sequences;
        :func:`.kernels.detection.contributions` has the quantities and units.
        """
        out = np.zeros((4, TemplateBank.FIELDS))
        _k.contributions(self._vp, self._jrot, self._mass, np.asarray(gyro, dtype=float),
                         np.asarray(w, dtype=float), out)
        return out

    def _evaluate(self, t, run_bank):
        """Run the across-dropout test and (``run_bank``) the bank; declare what passes.

        The screen ran in :func:`.kernels.detection.imu_step`; Python runs the tests of the
        samples it hands over (an across-dropout test open, or ``record``).
        """
        p = self._pos
        buf = self._buf[p:p + self.bank.size]
        parts = self._gap_tests(t, buf)
        if run_bank:
            parts.append(self._kernel_tests(run=True))
        parts = [x for x in parts if x[4]]
        if not parts:
            return
        g, amp, fit_ok, g_iso = (np.concatenate([x[k] for x in parts]) for k in range(4))
        rows = [r for x in parts for r in x[4]]
        self.max_statistic = float(g.max())
        self.peak_statistic = max(self.peak_statistic, self.max_statistic)
        if self.record:
            self.history.append((t, g.max(axis=0), g_iso.max(axis=0)))
        self._decide(t, g, amp, fit_ok, g_iso, rows)

    def _kernel_tests(self, run=False):
        """Return the bank's tests of the open sets (g, A, fit passes, g for isolation, rows).

        The arrays are (rows, H), from :func:`.kernels.detection.bank_tests` (``run``: now,
        else :func:`.kernels.detection.imu_step` just ran them); rows are (mode, window)
        labels.
        """
        ws = self._ws
        if run:
            self._st[_k.ST_ROWS] = _k.bank_tests(self._fw, self._iw)
        n, n_h = int(self._st[_k.ST_ROWS]), len(self._active)
        bank, tb = self.bank, self.templates
        lv = self._level_rows & (bank.required <= self._fill)
        labels = [(LEVEL, int(m)) for m in bank.windows[lv]]
        if n > len(labels):
            labels += [(m, int(nw)) for m in tb.modes for nw in tb.windows]
        return (ws['g'][:n, :n_h].copy(), ws['amp'][:n, :n_h].copy(),
                ws['fit_ok'][:n, :n_h] != 0.0, ws['g_iso'][:n, :n_h].copy(), labels)

    def _decide(self, t, g, amp, fit_ok, g_iso, rows):
        """Declare the rotor set whose test (rows, H) passes, if any (threshold, isolation).

        ``g``, ``amp``, ``fit_ok``, ``g_iso`` are the tests of the open sets, ``rows`` their
        (mode, window) labels.
        """
        th, c = self.thresholds, self.config
        act = self._active
        esc_col = self._esc_col
        floor = float(self._st[_k.ST_FLOOR])
        plausible = (amp >= c.min_loss_fraction) & (amp <= c.max_loss_fraction) & fit_ok \
            & (g >= floor)
        if not plausible.any():
            return
        best_any = g_iso.max(axis=0)      # best evidence per rotor set, any window and mode
        # rivals of h: every other rotor set except those containing h (Occam: a pair must
        # earn its second rotor with its own lead over the single one)
        rivals = self._rivals[np.ix_(act, act)]
        rival = np.where(rivals, best_any[None, :], -np.inf).max(axis=1)   # (H,)
        margin = g_iso - rival[None, :]
        imu = self._monitor_allows(plausible & (g >= th.detect) & (margin >= th.isolation))
        confirmed = np.zeros_like(imu)
        if esc_col is not None:
            confirmed[:, esc_col] = plausible[:, esc_col] \
                & (margin[:, esc_col] >= th.confirm_isolation)
        passing = imu | confirmed
        p = self._pos
        if not passing.any() or not self._inside_envelope(t, self._buf[p:p + self.bank.size]):
            return
        r, h = np.unravel_index(np.argmax(np.where(passing, g_iso, -1.0)), g.shape)
        channel = 'imu' if imu[r, h] else 'imu+esc'
        lead = np.clip(g_iso[r, h] - best_any, 0.0, 1400.0)
        odds = float(np.sum(np.exp(-0.5 * lead) * self._prior_odds[act[h], act]))
        odds += math.exp(-0.5 * min(g[r, h], 1400.0))
        esc_agrees = None                 # no telemetry, or it flags nothing (yet)
        rotors = self.hypotheses[act[h]]
        if self._esc_seen and self._esc_flag:
            esc_agrees = self._esc_flag == rotors
            odds *= c.confirm_isolation_error if esc_agrees else 1.0 / c.confirm_isolation_error
        mode, window = rows[r]
        onset = self._gap[0] if mode == GAP else t - window * c.period
        self._declare(Decision(
            rotors=rotors, t=t, onset=onset, mode=mode, window=window * c.period,
            statistic=float(g[r, h]), margin=float(margin[r, h]),
            loss_fraction=float(amp[r, h]), confidence=1.0 / (1.0 + odds), channel=channel,
            esc_agrees=esc_agrees))

    def _gap_tests(self, t, buf):
        """Return the across-dropout test part ([] unless a dropout ended recently).

        The level rows' parameters now minus those just before the dropout, against the level
        signature of each open rotor set (:meth:`ShapeBank.glr_gap`): a loss inside the
        dropout left no change in the re-armed windows, but it did change the absolute
        residual across the gap, by more than the slowly varying model error can.
        """
        if self._gap is None:
            return []
        t0, ready0, z0 = self._gap
        if t - t0 > self.config.gap_test_span:
            self._gap = None
            return []
        bank = self.bank
        ready = ready0 & (bank.required <= self._fill)
        if not ready.any():
            return []
        cur = self._hist[self._hpos + self._hist_len - 1]         # (4, 12) now
        hyp = self._hmat[self._active]
        # level signature: minus the open sets' current contribution
        lift, lin = -(hyp @ cur[:, 3:6]), -(hyp @ cur[:, 6:9])
        dz = (bank.parameters(buf) - z0)[ready]
        sig = bank.signatures(lift, 0 * lift, lin)[ready]
        g, amp, fit = bank.glr_gap(dz, sig, ready)
        fit_ok = fit <= self._fit_level + self.config.fit_allowance * g
        return [(g, amp, fit_ok, g, [(GAP, int(m)) for m in bank.windows[ready]])]

    def _monitor_allows(self, imu):
        """Return ``imu`` (rows, H) with the IMU-alone passes the post-latch monitor refuses.

        After the first decision the vehicle flies on a fault-tolerant law that manoeuvres in a
        spin; the airspeed terms of eqs. (prop_f), (prop_tau), which the model leaves out, then
        turn with the body at the spin rate (~7 rad/s^2 per m/s of airspeed at 95 rad/s, over
        3x the ``angular_model_error`` floor per m/s) and no baseline absorbs them
        (docs/detection.md). So with ESC telemetry a further loss needs the ESC flag on that
        rotor (a stopped rotor reads ~0 while commanded > 0: decisive), the IMU confirming it;
        without telemetry the IMU alone may declare only while the body-frame airspeed turns
        slower than ``monitor_turn_limit`` (:attr:`monitor_turn`).
        """
        if self.decision is None or not imu.any():
            return imu
        if self._esc_seen or self.monitor_turn > self.config.monitor_turn_limit:
            self.monitor_refusals += 1
            return np.zeros_like(imu)
        return imu

    def _inside_envelope(self, t, buf):
        """Return False (and count, warn once) if the airspeed is outside the model's range.

        The detector's model has no airspeed: the freestream thrust and moment of eqs.
        (prop_f), (prop_tau) grow with its square. The drag of eq. (trans_motion),
        ``f_d = -K_D v_air``, is what the lateral specific-force residual holds, so
        ``|v_air,xy| ~ |e_xy| m / K_D`` over the buffer's older part (before the change
        windows: the rotor loss itself adds ~1 m/s^2 per rotor laterally).
        """
        valid = buf[self.bank.size - min(self._fill, self.bank.size):]
        older = valid[:max(1, len(valid) - self.templates.n_max)]
        parts = [older[:, 3 + k].mean() / kd for k, kd in enumerate(self._drag_per_mass)
                 if kd > 0.0]
        speed = math.sqrt(sum(x * x for x in parts))
        self.airspeed_estimate = speed
        if speed <= self.config.airspeed_limit:
            return True
        if not self.envelope_refusals:
            warnings.warn(DetectorInputWarning(
                f'outside the operating envelope at t = {t:.4f} s: estimated airspeed '
                f'{speed:.1f} m/s > airspeed_limit {self.config.airspeed_limit:g} m/s; '
                f'no rotor declared'), stacklevel=4)
        self.envelope_refusals += 1
        return False

    def _declare(self, decision):
        """Record a decision; the monitor then tests the rotors still turning.

        The lost rotors follow no command in the motor model from now on, the windows restart
        (they hold the failure and the pre-failure model) and only single rotors not yet lost
        stay open: a cheap monitor (3 of 6 rotor sets, or 2 after a pair) instead of the
        full bank.
        """
        self.decisions.append(decision)
        if self.decision is None:
            self.decision = decision
        self._motor.kill(decision.rotors)
        dead = set(self.failed_rotors)
        self._active = np.array([i for i, h in enumerate(self.hypotheses)
                                 if len(h) == 1 and h[0] not in dead], dtype=int)
        self._prev = None
        self._gap = None
        self._sync_esc()

    def resume(self, rotors, t):
        """Take over a declaration this detector did not make: ``rotors`` lost at ``t`` [s].

        For a detector started after the declaration (a restarted node): a rotor that stopped
        and is no longer commanded leaves nothing to detect (its command and its speed agree
        at zero), so the declaration must be taken from the controller that acts on it. The
        rotors are recorded as a :class:`Decision` of mode 'resumed' (confidence 1: the law
        in use flies without them) and the monitor then watches the others, as after a
        detection (:meth:`_declare`). Rotors declared already are ignored.

        Returns
        -------
        bool
            True if a rotor was added.
        """
        new = tuple(sorted({int(k) for k in rotors} - set(self.failed_rotors)))
        if not new:
            return False
        t = float(t)
        self._declare(Decision(new, t, t, RESUMED, 0.0, math.nan, math.nan, 1.0, 1.0,
                               RESUMED))
        return True

    def _esc_hypothesis(self):
        """Return the index of the hypothesis ESC telemetry names, or None."""
        if not self._esc_flag:
            return None
        try:
            return self.hypotheses.index(self._esc_flag)
        except ValueError:
            return None

    def _check(self, what, sample, attr, n):
        """Return (t, values list) of a sample, or (None, None) after rejecting it."""
        t = getattr(sample, 't', None)
        values = getattr(sample, attr, None)
        if isinstance(t, bool) or not isinstance(t, (int, float, np.floating, np.integer)):
            self._reject('shape', f'{what} sample: t must be a number, got {t!r}')
            return None, None
        t = float(t)
        if not math.isfinite(t):
            self._reject('nonfinite', f'{what} sample: t = {t!r} is not finite')
            return None, None
        vec = self._vector(values, n)
        if vec is None:
            reason = 'shape' if self._vector(values, n, False) is None else 'nonfinite'
            self._reject(reason, f'{what} sample at t = {t!r} s: {attr} must be {n} finite '
                                 f'numbers, got {values!r}')
            return None, None
        return t, vec

    @staticmethod
    def _vector(values, n, finite=True):
        """Return ``values`` as a list of ``n`` floats (finite if asked), or None."""
        if isinstance(values, np.ndarray) and values.shape == (n,) and values.dtype.kind == 'f':
            out = values.tolist()
        else:
            try:
                arr = np.asarray(values, dtype=float)
            except (TypeError, ValueError):
                return None
            if arr.shape != (n,):
                return None
            out = arr.tolist()
        if finite:
            for v in out:
                if not math.isfinite(v):
                    return None
        return out

    def _reject(self, reason, message):
        self.rejected[reason] += 1
        warnings.warn(DetectorInputWarning(f'rejected ({reason}): {message}'), stacklevel=3)
        return False


__all__ = [
    'DECAY_MODES', 'Decision', 'DetectionConfig', 'DetectionConfigError',
    'DetectorInputWarning', 'PAIR_HYPOTHESES', 'RotorFailureDetector', 'SINGLE_HYPOTHESES',
    'ShapeBank', 'Thresholds', 'derive_thresholds', 'detection_config_from_mapping',
    'fault_shapes', 'load_detection_config',
]
