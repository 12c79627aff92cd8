"""Controller parameters: dataclasses, defaults and the loader of ``config/controller.yaml``.

Every number has its unit in the YAML comment and in the dataclass field comment. A bad file
fails at start-up with :class:`ControllerConfigError` naming the file, key and value.
"""

from dataclasses import dataclass, field, replace
import os

from ..fileio import ConfigError, Fields, load_yaml_mapping
from ..sim import GYRO_RANGE_2000DPS
from ..vehicle import _find_data_file


class ControllerConfigError(ConfigError):
    """A controller file or mapping is invalid; the message names the key and value."""


@dataclass(frozen=True)
class NominalConfig:
    """Gains of the 4-rotor cascade (position PID -> thrust vector -> attitude -> rates)."""

    position_gain: tuple = (4.0, 4.0, 6.0)        # [1/s^2] per world axis
    velocity_gain: tuple = (3.2, 3.2, 4.5)        # [1/s]
    integral_gain: tuple = (1.0, 1.0, 2.0)        # [1/s^3]
    integral_limit: float = 2.0                   # [m/s^2] acceleration the integrators hold
    max_tilt: float = 0.6                         # [rad] commanded thrust-axis tilt
    max_vertical_acceleration: float = 5.0        # [m/s^2] |a_z,des|
    attitude_gain: tuple = (9.0, 9.0, 3.0)        # [1/s] roll, pitch, yaw
    rate_gain: tuple = (28.0, 28.0, 10.0)         # [1/s] body p, q, r
    max_rate: tuple = (8.0, 8.0, 3.0)             # [rad/s] commanded body rates
    min_thrust: float = 0.05                      # [N] per rotor (keeps motors turning)


@dataclass(frozen=True)
class LqrPreset:
    """Weights of the reduced-attitude LQR (paper sec. V for ``paper``).

    q : weights on (p, q, n_x, n_y), role frame (failed rotor on -y) [s^2, s^2, -, -]
    r : weights on (u1, u2) [1/N^2]
    thrust_lag : put the realised thrusts (motor lag T_m) into the design model as states
    q_lag : weights on the realised (u1, u2) when ``thrust_lag`` [1/N^2]
    design_lag : [s] T_m of that design model; 0: the vehicle file's. A slower motor than
        the file's buys delay margin (docs/control.md "Robustness")
    """

    name: str
    q: tuple
    r: tuple
    thrust_lag: bool = False
    q_lag: tuple = (0.0, 0.0)
    design_lag: float = 0.0


PAPER_PRESET = LqrPreset('paper', q=(10.0, 1.0, 20.0, 20.0), r=(5.0, 1.0), thrust_lag=False)
LAG_AWARE_PRESET = LqrPreset('lag_aware', q=(10.0, 1.0, 2.0e4, 2.0e4), r=(5.0, 1.0),
                             thrust_lag=True)
ROBUST_HOLD_PRESET = LqrPreset('robust_hold', q=(0.1, 0.01, 2.0e4, 2.0e4), r=(1.0, 1.0),
                               thrust_lag=True, design_lag=0.03)


@dataclass(frozen=True)
class FaultTolerantConfig:
    """Parameters of the fault-tolerant law (paper sec. III-B) and of the spin-up schedule."""

    preset: str = 'lag_aware'                     # name of the LQR preset in use
    hover_preset: str = 'robust_hold'             # preset at the hold (None: ``preset``)
    hover_blend_end: float = 0.9                  # [-] |r| / |r_bar| from which it is used
    presets: tuple = (PAPER_PRESET, LAG_AWARE_PRESET, ROBUST_HOLD_PRESET)
    rho: float = 0.0                              # [-] eq. (add_constraints) of the trim
    damping: float = 0.65                         # [-] xi of eq. (acc_des)
    natural_frequency: float = 0.8                # [rad/s] omega_n of eq. (acc_des)
    vertical_damping: float = 0.0                 # [-] xi on z (0: ``damping``)
    vertical_natural_frequency: float = 0.0       # [rad/s] omega_n on z (0: the same)
    max_horizontal_acceleration: float = 3.0      # [m/s^2] |a_xy,des| at the relaxed hover
    max_correction_speed: float = 2.5             # [m/s] way back to the setpoint (0: no limit)
    spin_up_horizontal_acceleration: float = 0.0  # [m/s^2] |a_xy,des| while |r| < fade_start
    max_vertical_acceleration: float = 4.0        # [m/s^2] |a_z,des|
    altitude_integral_gain: float = 0.2           # [1/s^3] added to eq. (acc_des) on z
    altitude_integral_limit: float = 1.0          # [m/s^2]
    position_integral_gain: float = 0.0           # [1/s^3] the same on x and y
    position_integral_limit: float = 1.0          # [m/s^2]
    integral_band: float = 1.0                    # [m] |error| within which integrals run
    odometry_latency: float = 0.0                 # [s] the law predicts the state over it
    max_tilt: float = 0.6                         # [rad] tilt beyond which thrust is not raised
    hold_attitude_in_spin_up: bool = True         # keep the take-over thrust direction
    second_input: bool = True                     # use the opposite rotor during spin-up
    second_input_weight: float = 1.0              # [1/N^2] R of u2 while |r| < fade_start
    split_on_realised_thrust: bool = True         # the pair's sum from the opposite's estimate
    fade_start: float = 20.0                      # [rad/s] |r| where u2 starts fading out
    fade_end: float = 50.0                        # [rad/s] |r| where u2 is gone
    schedule_points: int = 56                     # trims + gains between r_min and r_max
    schedule_span: tuple = (-0.1, 1.2)            # [-] r range as fractions of r_bar
    min_thrust: float = 0.05                      # [N] per running rotor

    def preset_named(self, name=None):
        """Return the :class:`LqrPreset` called ``name`` (default: the selected one)."""
        name = name or self.preset
        for p in self.presets:
            if p.name == name:
                return p
        raise ControllerConfigError(f'fault_tolerant: preset: unknown preset {name!r} '
                                    f'(known: {", ".join(p.name for p in self.presets)})')

    def with_preset(self, name):
        """Return a copy that flies preset ``name`` throughout (no other ``hover_preset``)."""
        self.preset_named(name)
        return replace(self, preset=name, hover_preset=None)


@dataclass(frozen=True)
class ControllerConfig:
    """All controller parameters; ``rate_hz`` is the inner-loop rate of both laws."""

    rate_hz: float = 500.0                        # [Hz]
    rotor_speed_gain: float = 0.3                 # [-] weight of an ESC sample (0: open loop)
    gyro_range: float = GYRO_RANGE_2000DPS        # [rad/s] where the gyro clips (0: never)
    nominal: NominalConfig = field(default_factory=NominalConfig)
    fault_tolerant: FaultTolerantConfig = field(default_factory=FaultTolerantConfig)
    precompute_failures: tuple = (1, 2, 3, 4)     # failed rotors whose gains are built first


_NOMINAL_VECTORS = ('position_gain', 'velocity_gain', 'integral_gain', 'attitude_gain',
                    'rate_gain', 'max_rate')
_NOMINAL_SCALARS = ('integral_limit', 'max_tilt', 'max_vertical_acceleration', 'min_thrust')
_FT_POSITIVE = ('damping', 'natural_frequency', 'max_horizontal_acceleration',
                'max_vertical_acceleration', 'max_tilt', 'second_input_weight', 'fade_end')
_FT_NONNEGATIVE = ('rho', 'vertical_damping', 'vertical_natural_frequency',
                   'max_correction_speed', 'spin_up_horizontal_acceleration',
                   'altitude_integral_gain', 'altitude_integral_limit', 'position_integral_gain',
                   'position_integral_limit', 'integral_band', 'odometry_latency',
                   'fade_start', 'min_thrust')


def _bool(f, key, default):
    value = f.data.get(key, default)
    if not isinstance(value, bool):
        f.fail(key, f'expected true or false, got {value!r}')
    return value


def _section(f, key):
    data = f.data.get(key, {})
    return Fields(data if data is not None else {}, f'{f.where}: {key}', f.error)


def _nominal(f):
    d = NominalConfig()
    f.check_keys((), _NOMINAL_VECTORS + _NOMINAL_SCALARS)
    kw = {k: f.vector(k, 3, getattr(d, k), nonnegative=True) for k in _NOMINAL_VECTORS}
    kw.update({k: f.real(k, getattr(d, k), positive=True) for k in _NOMINAL_SCALARS})
    for k in ('position_gain', 'velocity_gain', 'attitude_gain', 'rate_gain', 'max_rate'):
        if min(kw[k]) <= 0.0:
            f.fail(k, f'every entry must be > 0, got {list(kw[k])!r}')
    return NominalConfig(**kw)


def _preset(f, name):
    f.check_keys(('q', 'r'), ('thrust_lag', 'q_lag', 'design_lag'))
    q = f.vector('q', 4, nonnegative=True)
    r = f.vector('r', 2, positive=True)
    lag = _bool(f, 'thrust_lag', False)
    q_lag = f.vector('q_lag', 2, (0.0, 0.0), nonnegative=True)
    design_lag = f.real('design_lag', 0.0, nonnegative=True)
    return LqrPreset(name, q=q, r=r, thrust_lag=lag, q_lag=q_lag, design_lag=design_lag)


def _fault_tolerant(f):
    d = FaultTolerantConfig()
    known = _FT_POSITIVE + _FT_NONNEGATIVE + ('preset', 'hover_preset', 'hover_blend_end',
                                              'presets', 'second_input',
                                              'hold_attitude_in_spin_up',
                                              'split_on_realised_thrust',
                                              'schedule_points', 'schedule_span')
    f.check_keys((), known)
    kw = {k: f.real(k, getattr(d, k), positive=True) for k in _FT_POSITIVE}
    kw.update({k: f.real(k, getattr(d, k), nonnegative=True) for k in _FT_NONNEGATIVE})
    kw['second_input'] = _bool(f, 'second_input', d.second_input)
    kw['hold_attitude_in_spin_up'] = _bool(f, 'hold_attitude_in_spin_up',
                                           d.hold_attitude_in_spin_up)
    kw['split_on_realised_thrust'] = _bool(f, 'split_on_realised_thrust',
                                           d.split_on_realised_thrust)
    points = f.real('schedule_points', d.schedule_points)
    if points != int(points) or points < 2:
        f.fail('schedule_points', f'expected an integer >= 2, got {points!r}')
    kw['schedule_points'] = int(points)
    span = f.vector('schedule_span', 2, d.schedule_span)
    if not span[0] < 1.0 < span[1] or span[0] > 0.0:
        f.fail('schedule_span', f'expected [lo, hi] with lo <= 0 < 1 < hi, got {list(span)!r}')
    kw['schedule_span'] = span
    if kw['fade_start'] >= kw['fade_end']:
        f.fail('fade_start', f'{kw["fade_start"]} must be < fade_end {kw["fade_end"]}')
    if 'presets' in f.data:
        raw = f.data['presets']
        if not isinstance(raw, dict) or not raw:
            f.fail('presets', f'expected a mapping of preset names, got {raw!r}')
        kw['presets'] = tuple(_preset(Fields(v, f'{f.where}: presets: {k}', f.error), str(k))
                              for k, v in raw.items())
    kw['hover_blend_end'] = f.real('hover_blend_end', d.hover_blend_end, positive=True)
    cfg = FaultTolerantConfig(**kw)
    cfg = replace(cfg, preset=f.text('preset', d.preset))
    names = [p.name for p in cfg.presets]
    if 'hover_preset' not in f.data:         # the default, where it exists and fits
        fits = d.hover_preset in names and \
            cfg.preset_named(d.hover_preset).thrust_lag == cfg.preset_named().thrust_lag
        cfg = replace(cfg, hover_preset=d.hover_preset if fits else None)
    elif f.data['hover_preset'] is None:     # null: the spin-up preset throughout
        cfg = replace(cfg, hover_preset=None)
    else:
        cfg = replace(cfg, hover_preset=f.text('hover_preset'))
        if cfg.hover_preset not in names:
            f.fail('hover_preset', f'unknown preset {cfg.hover_preset!r} (known: '
                                   f'{", ".join(names)})')
    cfg.preset_named()
    return cfg


def controller_config_from_mapping(data, where='controller'):
    """Build a :class:`ControllerConfig` from a mapping with the controller-file keys.

    Raises
    ------
    ControllerConfigError
        On an unknown key, a wrong type, NaN/inf or an out-of-range value.
    """
    f = Fields(data, where, ControllerConfigError)
    f.check_keys((), ('rate_hz', 'rotor_speed_gain', 'gyro_range', 'nominal', 'fault_tolerant',
                      'precompute_failures'))
    rate = f.real('rate_hz', ControllerConfig.rate_hz, positive=True)
    gain = f.real('rotor_speed_gain', ControllerConfig.rotor_speed_gain, nonnegative=True)
    if gain > 1.0:
        f.fail('rotor_speed_gain', f'expected a weight in [0, 1], got {gain!r}')
    gyro_range = f.real('gyro_range', ControllerConfig.gyro_range, nonnegative=True)
    if rate < 500.0:
        f.fail('rate_hz', f'the inner loop must run at >= 500 Hz, got {rate!r}')
    pre = f.data.get('precompute_failures', [1, 2, 3, 4])
    if not isinstance(pre, (list, tuple)) or any(
            isinstance(k, bool) or k not in (1, 2, 3, 4) for k in pre):
        f.fail('precompute_failures', f'expected a list of rotor numbers 1..4, got {pre!r}')
    return ControllerConfig(rate_hz=rate, rotor_speed_gain=gain, gyro_range=gyro_range,
                            nominal=_nominal(_section(f, 'nominal')),
                            fault_tolerant=_fault_tolerant(_section(f, 'fault_tolerant')),
                            precompute_failures=tuple(int(k) for k in pre))


def default_controller_path():
    """Return the shipped ``config/controller.yaml`` (source tree or share/ directory)."""
    return _find_data_file('config', 'controller.yaml')


def load_controller_config(path=None):
    """Load and validate a controller file (default: the shipped ``config/controller.yaml``)."""
    path = os.path.normpath(path or default_controller_path())
    return controller_config_from_mapping(load_yaml_mapping(path, ControllerConfigError),
                                          where=path)
