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
"""

import math

import numpy as np

from .aero import RotorModel

STATE_SIZE = 17
POS, VEL, QUAT, OMEGA, ROTOR = slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13), \
    slice(13, 17)


class QuadrotorModel:
    """Evaluate the equations of motion of a :class:`~quad_emergency.core.vehicle.Vehicle`.

    Parameters
    ----------
    vehicle : Vehicle
    """

    def __init__(self, vehicle):
        self.vehicle = vehicle
        self.rotors = RotorModel(vehicle)
        ip = vehicle.rotor_inertia_zz
        axes = vehicle.thrust_axis_b
        inertia = vehicle.inertia_b + sum(ip / 2.0 * (np.eye(3) + np.outer(a, a)) for a in axes)
        self.inertia_total_b = inertia                       # [kg m^2; body FLU]
        self._inertia = tuple(tuple(float(c) for c in row) for row in inertia)
        self._inertia_inv = tuple(tuple(float(c) for c in row) for row in np.linalg.inv(inertia))
        self._ip_axes = tuple(tuple(ip * float(c) for c in a) for a in axes)   # I_p a_i
        self._kd = tuple(float(c) for c in vehicle.rotational_drag)
        self._kD = tuple(float(c) for c in vehicle.translational_drag)
        self._mass = vehicle.mass
        self._g = vehicle.gravity
        self._tm = vehicle.motor_time_constant
        self._acc_max = vehicle.max_rotor_acceleration

    # -- pieces reused by the trim and the linearisation -----------------------------------
    def angular_acceleration(self, omega_b, rotor_speed, rotor_accel=(0.0, 0.0, 0.0, 0.0),
                             v_air_b=(0.0, 0.0, 0.0), efficiency=None):
        """Return (ω̇ [rad/s^2; body FLU], rotor thrusts [N]) from eq. (rot_motion).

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
        return self._omega_dot(omega_b, rotor_speed, rotor_accel, torque), thrust

    def _omega_dot(self, omega_b, rotor_speed, rotor_accel, torque):
        p, q, r = omega_b
        (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = self._inertia
        hx = i00 * p + i01 * q + i02 * r
        hy = i10 * p + i11 * q + i12 * r
        hz = i20 * p + i21 * q + i22 * r
        mx = torque[0] - self._kd[0] * p            # tau_d = -K_d omega
        my = torque[1] - self._kd[1] * q
        mz = torque[2] - self._kd[2] * r
        for (ax, ay, az), w, wd in zip(self._ip_axes, rotor_speed, rotor_accel):
            hx += ax * w
            hy += ay * w
            hz += az * w
            mx -= ax * wd                           # - I_p ω̇_i a_i
            my -= ay * wd
            mz -= az * wd
        mx -= q * hz - r * hy                       # - ω x H
        my -= r * hx - p * hz
        mz -= p * hy - q * hx
        (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = self._inertia_inv
        return (j00 * mx + j01 * my + j02 * mz,
                j10 * mx + j11 * my + j12 * mz,
                j20 * mx + j21 * my + j22 * mz)

    def motor_rate(self, rotor_speed, rotor_cmd):
        """Return ω̇_i [rad/s^2]: first-order lag towards ``rotor_cmd``, slew-rate limited."""
        tm, amax = self._tm, self._acc_max
        return tuple(max(-amax, min(amax, (c - w) / tm)) for w, c in zip(rotor_speed, rotor_cmd))

    # -- the full state derivative ------------------------------------------------------------
    def derivative(self, x, rotor_cmd, wind_w=(0.0, 0.0, 0.0), efficiency=None):
        """Return ẋ (ndarray of 17) for state ``x``, rotor commands and wind.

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
        (_, _, _, vx, vy, vz, qw, qx, qy, qz, p, q, r, w1, w2, w3, w4) = x.tolist()
        rotor_speed = (w1, w2, w3, w4)
        # ^I R_B from the quaternion
        r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
        r01 = 2.0 * (qx * qy - qw * qz)
        r02 = 2.0 * (qx * qz + qw * qy)
        r10 = 2.0 * (qx * qy + qw * qz)
        r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
        r12 = 2.0 * (qy * qz - qw * qx)
        r20 = 2.0 * (qx * qz - qw * qy)
        r21 = 2.0 * (qy * qz + qw * qx)
        r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
        ax_w, ay_w, az_w = vx - wind_w[0], vy - wind_w[1], vz - wind_w[2]
        ub = (r00 * ax_w + r10 * ay_w + r20 * az_w,      # ^B v_air = R^T ^I v_air
              r01 * ax_w + r11 * ay_w + r21 * az_w,
              r02 * ax_w + r12 * ay_w + r22 * az_w)
        omega = (p, q, r)
        force, torque, _ = self.rotors.wrench(rotor_speed, omega, ub, efficiency)
        kD = self._kD
        fbx = force[0] - kD[0] * ub[0]
        fby = force[1] - kD[1] * ub[1]
        fbz = force[2] - kD[2] * ub[2]
        m = self._mass
        wdot = self.motor_rate(rotor_speed, rotor_cmd)
        pd, qd, rd = self._omega_dot(omega, rotor_speed, wdot, torque)
        return np.array((
            vx, vy, vz,
            (r00 * fbx + r01 * fby + r02 * fbz) / m,
            (r10 * fbx + r11 * fby + r12 * fbz) / m,
            (r20 * fbx + r21 * fby + r22 * fbz) / m - self._g,
            0.5 * (-qx * p - qy * q - qz * r),          # q̇ = ½ q ⊗ (0, ω)
            0.5 * (qw * p + qy * r - qz * q),
            0.5 * (qw * q - qx * r + qz * p),
            0.5 * (qw * r + qx * q - qy * p),
            pd, qd, rd,
            wdot[0], wdot[1], wdot[2], wdot[3]))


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
    """Advance ``x`` by ``dt`` [s] with classical RK4 (inputs held) and renormalise q."""
    f = model.derivative
    k1 = f(x, rotor_cmd, wind_w, efficiency)
    k2 = f(x + (0.5 * dt) * k1, rotor_cmd, wind_w, efficiency)
    k3 = f(x + (0.5 * dt) * k2, rotor_cmd, wind_w, efficiency)
    k4 = f(x + dt * k3, rotor_cmd, wind_w, efficiency)
    out = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    out[QUAT] /= math.sqrt(float(np.dot(out[QUAT], out[QUAT])))
    return out
