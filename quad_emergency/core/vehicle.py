"""Vehicle parameters of the seed paper's quadcopter, loaded and validated from YAML.

Frames (see docs/model.md): body FLU with rotors in "+" configuration. Rotor i (1-based) sits
at azimuth psi_i = (i-1) * 90 deg, so R1 is at (+l, 0, 0), R2 at (0, +l, 0), R3 at (-l, 0, 0)
and R4 at (0, -l, 0). Motor frame M_i has z parallel to body z, x along the arm (radially out)
and y = z x x; it does not turn with the rotor. The tilt alpha_i rotates the thrust axis about
the motor x axis (right hand), so R1's thrust axis is (0, -sin a, cos a): a positive tilt on
R1/R3 makes a negative yaw moment (paper sec. III-C, Fig. 2).
"""

from dataclasses import dataclass, field, replace
import math
import os

import numpy as np

from .fileio import ConfigError, Fields, load_yaml_mapping

ROTOR_COUNT = 4

REQUIRED_KEYS = (
    'mass', 'gravity', 'arm_length', 'inertia', 'rotor_inertia_zz', 'yaw_drag',
    'reaction_torque_coefficient', 'blade_chord', 'lift_coefficient', 'blade_radius',
    'air_density', 'rotor_spin', 'rotor_tilt', 'max_rotor_speed', 'motor_time_constant',
    'translational_drag', 'rotational_drag',
)
OPTIONAL_KEYS = ('max_rotor_acceleration', 'center_of_mass', 'sensor_position')
#: the optional 3-vectors [m; body FLU] measured from the hub centre (where the arms meet)
_POINT_KEYS = ('center_of_mass', 'sensor_position')

#: Largest static thrust-to-weight ratio of the four rotors at max_rotor_speed [-]. Racing
#: quadrotors reach about 10-20; beyond this the mass or the rotor is not physical (a 1e-9 kg
#: vehicle made the simulation diverge). Below 1 the vehicle is valid but cannot hover: the
#: trims say so.
MAX_THRUST_TO_WEIGHT = 50.0


class VehicleFileError(ConfigError):
    """A vehicle file or parameter set is invalid; the message names the key and value."""


@dataclass(frozen=True)
class Vehicle:
    """Physical parameters of the quadcopter (SI units, body frame FLU).

    The derived arrays (``rotor_pos_b``, ``thrust_axis_b``, ...) are computed once at
    construction so that the dynamics can use them in a hot loop.

    Positions are about the centre of mass: ``center_of_mass`` (from the hub centre, where
    the arms meet; in the body x-y plane) moves every hub by ``-center_of_mass``, and the
    sensor lever arm ``sensor_pos_b = sensor_position - center_of_mass`` is where the IMU and
    the odometry's reference point sit (the simulator measures there, the controller
    compensates with its vehicle file's value). The inertia is about the centre of mass.
    """

    mass: float                          # [kg]
    gravity: float                       # [m/s^2] magnitude; g_w = (0, 0, -gravity)
    arm_length: float                    # [m] l
    inertia: tuple                       # [kg m^2] (Ixx, Iyy, Izz), body FLU
    rotor_inertia_zz: float              # [kg m^2] I_p,zz
    yaw_drag: float                      # [N m s] beta
    reaction_torque_coefficient: float   # [m] k_tau
    blade_chord: float                   # [m] c
    lift_coefficient: float              # [-] C_L
    blade_radius: float                  # [m] R_b
    air_density: float                   # [kg/m^3] rho_a
    rotor_spin: tuple                    # [-] +1/-1 per rotor, about body z
    rotor_tilt: tuple                    # [rad] alpha_i about motor x
    max_rotor_speed: float               # [rad/s]
    motor_time_constant: float           # [s]
    translational_drag: tuple            # [N s/m] K_D diagonal, body axes
    rotational_drag: tuple               # [N m s] K_d diagonal, body axes
    max_rotor_acceleration: float = 4.0e4  # [rad/s^2] motor slew-rate limit
    center_of_mass: tuple = (0.0, 0.0, 0.0)   # [m; body FLU] from the hub centre, z = 0
    sensor_position: tuple = (0.0, 0.0, 0.0)  # [m; body FLU] IMU / odometry point, ditto

    rotor_pos_b: np.ndarray = field(init=False, repr=False, compare=False)
    sensor_pos_b: np.ndarray = field(init=False, repr=False, compare=False)
    arm_axis_b: np.ndarray = field(init=False, repr=False, compare=False)
    thrust_axis_b: np.ndarray = field(init=False, repr=False, compare=False)
    spin: np.ndarray = field(init=False, repr=False, compare=False)
    inertia_b: np.ndarray = field(init=False, repr=False, compare=False)
    rotor_inertia_b: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        _validate(self)
        # Azimuths (i-1) * 90 deg, written exactly (no 1e-17 residue from cos(pi/2)).
        cos_psi = np.array([1.0, 0.0, -1.0, 0.0])
        sin_psi = np.array([0.0, 1.0, 0.0, -1.0])
        x_m = np.stack([cos_psi, sin_psi, np.zeros(ROTOR_COUNT)], axis=1)
        y_m = np.stack([-sin_psi, cos_psi, np.zeros(ROTOR_COUNT)], axis=1)
        z = np.array([0.0, 0.0, 1.0])
        alpha = np.asarray(self.rotor_tilt, dtype=float)[:, None]
        thrust_axis = np.cos(alpha) * z[None, :] - np.sin(alpha) * y_m
        ip = self.rotor_inertia_zz
        com = np.asarray(self.center_of_mass, dtype=float)
        for name, value in (
                ('rotor_pos_b', self.arm_length * x_m - com),     # hubs about the CoM
                ('sensor_pos_b', np.asarray(self.sensor_position, dtype=float) - com),
                ('arm_axis_b', x_m),
                ('thrust_axis_b', thrust_axis),
                ('spin', np.asarray(self.rotor_spin, dtype=float)),
                ('inertia_b', np.diag(self.inertia)),
                ('rotor_inertia_b', np.diag([ip / 2.0, ip / 2.0, ip]))):
            value = np.array(value, dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def weight(self):
        """Return m g [N]."""
        return self.mass * self.gravity

    @property
    def bet_constant(self):
        """Return rho_a c C_L [kg/m^2], the factor in front of eqs. (prop_f), (prop_tau)."""
        return self.air_density * self.blade_chord * self.lift_coefficient

    def with_tilt(self, tilt):
        """Return a copy whose rotor tilts are [a, -a, a, -a] (scalar) or the given four."""
        if np.ndim(tilt) == 0:
            a = float(tilt)
            tilt = (a, -a, a, -a)
        return replace(self, rotor_tilt=tuple(float(t) for t in tilt))

    def as_dict(self):
        """Return the file keys and values (the inverse of :func:`vehicle_from_mapping`)."""
        return {k: getattr(self, k) for k in REQUIRED_KEYS + OPTIONAL_KEYS}


def _validate(v):
    """Check the physical consistency of a :class:`Vehicle` (raise VehicleFileError)."""
    f = Fields(v.as_dict(), 'vehicle', VehicleFileError)
    for key in ('mass', 'gravity', 'arm_length', 'rotor_inertia_zz', 'blade_chord',
                'lift_coefficient', 'blade_radius', 'air_density', 'max_rotor_speed',
                'motor_time_constant', 'max_rotor_acceleration'):
        f.real(key, positive=True)
    for key in ('yaw_drag', 'reaction_torque_coefficient'):
        f.real(key, nonnegative=True)
    f.vector('inertia', 3, positive=True)
    f.vector('translational_drag', 3, nonnegative=True)
    f.vector('rotational_drag', 3, nonnegative=True)
    spin = f.vector('rotor_spin', ROTOR_COUNT)
    if any(s not in (-1.0, 1.0) for s in spin):
        f.fail('rotor_spin', f'each entry must be -1 or 1, got {list(v.rotor_spin)!r}')
    if sum(spin) != 0.0:
        f.fail('rotor_spin', f'two rotors must spin each way, got {list(v.rotor_spin)!r}')
    tilt = f.vector('rotor_tilt', ROTOR_COUNT)
    if any(abs(a) >= math.pi / 2.0 for a in tilt):
        f.fail('rotor_tilt', f'each tilt must lie in (-pi/2, pi/2) rad, got {list(tilt)!r}')
    ixx, iyy, izz = v.inertia
    if ixx + iyy < izz or iyy + izz < ixx or izz + ixx < iyy:
        f.fail('inertia', f'violates the triangle inequality of a rigid body: {v.inertia!r}')
    if v.blade_radius >= v.arm_length * math.sqrt(2.0):
        f.fail('blade_radius', f'{v.blade_radius} m: adjacent propellers would overlap '
                               f'(arm_length {v.arm_length} m)')
    _check_scales(v, f)
    for key in _POINT_KEYS:
        point = f.vector(key, 3)
        if math.hypot(*point) > 0.5 * v.arm_length:
            f.fail(key, f'{list(point)!r} m lies more than half the arm length '
                        f'({v.arm_length} m) from the hub centre')
    if v.center_of_mass[2] != 0.0:
        f.fail('center_of_mass', f'z = {v.center_of_mass[2]!r} m: the model keeps the hubs in '
                                 f'the body x-y plane through the centre of mass (z = 0)')
    if not math.isclose(v.rotational_drag[2], v.yaw_drag, rel_tol=1e-9, abs_tol=1e-15):
        f.fail('rotational_drag', f'rotational_drag[2] (K_d,z = {v.rotational_drag[2]!r}) '
                                  f'must equal yaw_drag (beta = {v.yaw_drag!r}): they are '
                                  f'the same coefficient')


def static_thrust_to_weight(v):
    """Return the four rotors' vertical thrust at ``max_rotor_speed`` over the weight [-].

    Eq. (prop_f) at rest, ``f = rho_a c C_L R^3 omega_max^2 / 3`` per rotor, times the cosine
    of each rotor's tilt, summed and divided by ``m g``.
    """
    f_max = v.air_density * v.blade_chord * v.lift_coefficient * v.blade_radius ** 3 \
        * v.max_rotor_speed ** 2 / 3.0
    return sum(f_max * math.cos(a) for a in v.rotor_tilt) / (v.mass * v.gravity)


def _check_scales(v, f):
    """Fail on a thrust-to-weight ratio or moments of inertia no rigid quadrotor has."""
    ratio = static_thrust_to_weight(v)
    if ratio > MAX_THRUST_TO_WEIGHT:
        f.fail('mass', f'{v.mass!r} kg gives a static thrust-to-weight ratio of {ratio:.3g} at '
                       f'max_rotor_speed {v.max_rotor_speed!r} rad/s, more than '
                       f'{MAX_THRUST_TO_WEIGHT:g}')
    # No mass lies farther from the centre of mass than a blade tip, l + R_b, so no moment of
    # inertia exceeds m (l + R_b)^2.
    reach = v.arm_length + v.blade_radius
    limit = v.mass * reach * reach
    if max(v.inertia) > limit:
        f.fail('inertia', f'{list(v.inertia)!r} kg m^2 exceeds m (l + R_b)^2 = {limit:.3g} kg m^2 '
                          f'(mass {v.mass!r} kg, arm_length + blade_radius {reach:g} m)')


def vehicle_from_mapping(data, where='vehicle'):
    """Build a :class:`Vehicle` from a mapping with the vehicle-file keys.

    Raises
    ------
    VehicleFileError
        On a missing or unknown key, a wrong type, NaN/inf, or a non-physical value; the
        message names the key and the value.
    """
    f = Fields(data, where, VehicleFileError)
    f.check_keys(REQUIRED_KEYS, OPTIONAL_KEYS)
    kwargs = {}
    for key in REQUIRED_KEYS + OPTIONAL_KEYS:
        if key not in data:
            continue
        if key in ('inertia', 'translational_drag', 'rotational_drag') + _POINT_KEYS:
            kwargs[key] = f.vector(key, 3)
        elif key in ('rotor_spin', 'rotor_tilt'):
            kwargs[key] = f.vector(key, ROTOR_COUNT)
        else:
            kwargs[key] = f.real(key)
    try:
        return Vehicle(**kwargs)
    except VehicleFileError as exc:
        raise VehicleFileError(str(exc).replace('vehicle:', f'{where}:', 1)) from None


def load_vehicle(path=None):
    """Load and validate a vehicle file (default: the shipped ``config/vehicle.yaml``)."""
    path = os.path.normpath(path or default_vehicle_path())
    return vehicle_from_mapping(load_yaml_mapping(path, VehicleFileError), where=path)


def default_vehicle_path():
    """Return the shipped vehicle file (source tree or installed share/ directory)."""
    return _find_data_file('config', 'vehicle.yaml')


def _find_data_file(*parts):
    """Locate a data file in the source tree or under share/quad_emergency/."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, '..', '..', *parts)]
    try:  # installed by colcon: <prefix>/share/quad_emergency/<parts>
        from ament_index_python.packages import get_package_share_directory
        candidates.append(os.path.join(get_package_share_directory('quad_emergency'), *parts))
    except Exception:  # noqa: BLE001 - ament_index is optional outside ROS
        pass
    for path in candidates:
        if os.path.exists(path):
            return os.path.normpath(path)
    raise FileNotFoundError(f'{os.path.join(*parts)} not found in {candidates}')
