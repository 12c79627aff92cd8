"""Rigid-body equations of motion, eqs. (rot_motion) and (trans_motion), with motor lag.

State vector ``x`` (17 floats), all SI:

======  ==========================================================
x[0:3]   pos_w      position of the centre of mass [m; world ENU]
x[3:6]   vel_w      velocity [m/s; world ENU]
x[6:10]  quat_wxyz  attitude, body FLU -> world ENU, scalar first
x[10:13] omega_b    body rates (p, q, r) [rad/s; body FLU]
x[13:17] rotor      signed rotor speeds omega_i relative to the body [rad/s]
======  ==========================================================

Rotational motion (eq. (rot_motion)), with the rotor spin axes along the thrust axes ``a_i``::

    I ω̇ + Σ I_p ω̇_i a_i + ω × (I ω + Σ I_p ω_i a_i) = τ_lift + τ_d + τ_reaction + τ_p

``I = I_B + Σ I_p,i`` where ``I_p,i = (I_p,zz / 2) (E + a_i a_iᵀ)`` is the disc inertia of rotor
i (conventions.md) expressed in the body frame; the paper's ``sk(ω) Σ I_p ω`` term is this
``I_p,i`` part of ``I ω``. The paper's trim drops ``Σ I_p ω̇_i`` ("I_p << I_B"); the simulator
keeps it (conventions.md: about 45 % of the control torque at the spin rate).
``τ_d = -K_d ω`` (K_d,z = beta, paper sec. III-A).

Translational motion (eq. (trans_motion))::

    m d̈ = ^I R_B f + m g + f_d,    f_d = -^I R_B K_D ^B v_air

Motors: first-order lag ``ω̇_i = (ω_cmd,i - ω_i) / T_m``, clipped to the slew-rate limit.

The equations are implemented once, compiled, in :mod:`.kernels.rigid_body` (over a packed
vehicle vector, :func:`.kernels.params.pack_vehicle`); :class:`QuadrotorModel` is their
front-end for callers with sequences (trim, linearisation, tests) and :class:`.sim.Simulator`
calls the kernels directly.
"""

import math

import numpy as np

from .aero import RotorModel
from .kernels import rigid_body as _rb

STATE_SIZE = _rb.STATE_SIZE
POS, VEL, QUAT, OMEGA, ROTOR = slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13), \
    slice(13, 17)
_ONES = np.ones(4)


def _array(values, size):
    """Return ``values`` as a float64 array (no copy when it already is one)."""
    out = np.asarray(values, dtype=float)
    if out.shape != (size,):
        raise ValueError(f'expected {size} values, got shape {out.shape}')
    return out


class QuadrotorModel:
    """Evaluate the equations of motion of a :class:`~quad_emergency.core.vehicle.Vehicle`.

    Parameters
    ----------
    vehicle : Vehicle
    """

    def __init__(self, vehicle):
        self.vehicle = vehicle
        self.rotors = RotorModel(vehicle)
        self.vp = self.rotors.vp                               # kernel parameter vector
        self.inertia_total_b = self.vp[_rb.INERTIA:_rb.INERTIA + 9].reshape(3, 3).copy()
        self._work = np.empty(_rb.RK4_WORK)                   # kernel scratch

    # -- pieces reused by the trim and the linearisation -----------------------------------
    def angular_acceleration(self, omega_b, rotor_speed, rotor_accel=(0.0, 0.0, 0.0, 0.0),
                             v_air_b=(0.0, 0.0, 0.0), efficiency=None):
        """Return (w' [rad/s^2; body FLU], rotor thrusts [N]) from eq. (rot_motion).

        Parameters
        ----------
        omega_b : sequence of 3 floats
            Body rates [rad/s; body FLU].
        rotor_speed, rotor_accel : sequences of 4 floats
            Signed rotor speeds [rad/s] and their rates [rad/s^2], relative to the body.
        v_air_b : sequence of 3 floats
            Air-relative velocity [m/s; body FLU].
        efficiency : sequence of 4 floats, optional
            Partial-loss factor per rotor.
        """
        _, torque, thrust = self.rotors.wrench(rotor_speed, omega_b, v_air_b, efficiency)
        return self.omega_dot(omega_b, rotor_speed, rotor_accel, torque), thrust

    def omega_dot(self, omega_b, rotor_speed, rotor_accel, torque):
        """Return w' [rad/s^2; body FLU] of eq. (rot_motion) for a given rotor ``torque``.

        ``torque`` is the rotors' moment [N m; body FLU] (RotorModel.wrench); the body drag,
        the rotor-acceleration reaction ``I_p w_i' a_i`` and ``w x H`` are added
        (:func:`.kernels.rigid_body.angular_acceleration`).
        """
        out = np.empty(3)
        p, q, r = (float(c) for c in omega_b)
        _rb.angular_acceleration(self.vp, p, q, r, _array(rotor_speed, 4),
                                 _array(rotor_accel, 4), _array(torque, 3), out)
        return tuple(out.tolist())

    def motor_rate(self, rotor_speed, rotor_cmd):
        """Return w_i' [rad/s^2]: first-order lag towards ``rotor_cmd``, slew-rate limited."""
        return tuple(_rb.motor_rate(self.vp, float(w), float(c))
                     for w, c in zip(rotor_speed, rotor_cmd))

    # -- the full state derivative ------------------------------------------------------------
    def derivative(self, x, rotor_cmd, wind_w=(0.0, 0.0, 0.0), efficiency=None):
        """Return x' (ndarray of 17) for state ``x``, rotor commands and wind.

        Parameters
        ----------
        x : array (17,)
            State vector, see the module docstring.
        rotor_cmd : sequence of 4 floats
            Commanded signed rotor speeds [rad/s] (already limited by the caller).
        wind_w : sequence of 3 floats
            Wind velocity [m/s; world ENU].
        efficiency : sequence of 4 floats, optional
            Partial-loss factor per rotor.
        """
        return np.array(self.rates(x, rotor_cmd, wind_w, efficiency)[0])

    def rates(self, s, rotor_cmd, wind_w=(0.0, 0.0, 0.0), efficiency=None):
        """Return x', the specific force and the motor power at state ``s``.

        Eqs. (rot_motion), (trans_motion), (prop_f), (prop_tau), (motor_power)
        (:func:`.kernels.rigid_body.derivative`).

        Returns
        -------
        xdot : list of 17 floats
        specific_force_b : tuple of 3 floats
            Non-gravitational force over mass, what an accelerometer reads [m/s^2; body FLU].
        power : float
            Total motor power, eq. (motor_power) [W].
        """
        xdot, sf = np.empty(STATE_SIZE), np.empty(3)
        power = _rb.derivative(self.vp, _array(s, STATE_SIZE), _array(rotor_cmd, 4),
                               _array(wind_w, 3), self._eff(efficiency), xdot, sf, self._work)
        return xdot.tolist(), tuple(sf.tolist()), power

    def specific_force(self, s, wind_w=(0.0, 0.0, 0.0), efficiency=None):
        """Return the accelerometer's specific force at state ``s`` [m/s^2; body FLU].

        ``(f + f_d) / m``: what :meth:`rates` returns second, without the moment and motor
        terms. ``s`` is a sequence of 17 floats.
        """
        out = np.empty(3)
        _rb.specific_force(self.vp, _array(s, STATE_SIZE), _array(wind_w, 3),
                           self._eff(efficiency), out, self._work)
        return tuple(out.tolist())

    def rk4(self, s, dt, rotor_cmd, wind_w=(0.0, 0.0, 0.0), efficiency=None):
        """Advance the state ``s`` by ``dt`` [s] with classical RK4 (inputs held).

        Returns
        -------
        s_next : list of 17 floats
            The new state, quaternion renormalised.
        specific_force_b : tuple of 3 floats
            Specific force at ``s`` (the first stage) [m/s^2; body FLU].
        energy : float
            Motor energy over the step, eq. (motor_power) integrated with the RK4 weights [J].
        """
        out, sf = np.empty(STATE_SIZE), np.empty(3)
        energy = _rb.rk4(self.vp, _array(s, STATE_SIZE), float(dt), _array(rotor_cmd, 4),
                         _array(wind_w, 3), self._eff(efficiency), out, sf, self._work)
        return out.tolist(), tuple(sf.tolist()), energy

    @staticmethod
    def _eff(efficiency):
        return _ONES if efficiency is None else _array(efficiency, 4)


def make_state(pos_w=(0.0, 0.0, 0.0), vel_w=(0.0, 0.0, 0.0), quat_wxyz=(1.0, 0.0, 0.0, 0.0),
               omega_b=(0.0, 0.0, 0.0), rotor_speed=(0.0, 0.0, 0.0, 0.0)):
    """Return a state vector (17,) from its named parts (units as in the module docstring)."""
    x = np.concatenate([np.asarray(pos_w, float), np.asarray(vel_w, float),
                        np.asarray(quat_wxyz, float), np.asarray(omega_b, float),
                        np.asarray(rotor_speed, float)])
    if x.shape != (STATE_SIZE,):
        raise ValueError(f'state parts give {x.shape[0]} values, expected {STATE_SIZE}')
    if not np.all(np.isfinite(x)):
        raise ValueError(f'state contains non-finite values: {x.tolist()}')
    n = math.sqrt(float(np.dot(x[QUAT], x[QUAT])))
    if abs(n - 1.0) > 1e-6:
        raise ValueError(f'quat_wxyz must be a unit quaternion, |q| = {n}')
    return x


def rk4_step(model, x, dt, rotor_cmd, wind_w=(0.0, 0.0, 0.0), efficiency=None):
    """Advance ``x`` by ``dt`` [s] with classical RK4 (inputs held) and renormalise q.

    The ndarray front-end of :meth:`QuadrotorModel.rk4`.
    """
    return np.array(model.rk4(x, dt, rotor_cmd, wind_w, efficiency)[0])
