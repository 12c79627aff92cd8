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

Speed: the simulator takes four derivative evaluations per 1 ms step, so the hot path
(:meth:`QuadrotorModel.rates`, :meth:`QuadrotorModel.rk4`) works on plain lists of floats with the
constants unpacked once in ``__init__``: numpy's per-call overhead on 3- and 17-element arrays
costs more than the arithmetic (docs/simulator.md has the profile). :meth:`derivative` and
:func:`rk4_step` are the ndarray front-ends of the same code.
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
        rm = self.rotors
        # Per-rotor constants of the hot loop (the hub z is 0 for every rotor of the "+" layout):
        # spin, hub (x, y), thrust axis a_i, the moment arms of the thrust (p_i x a_i) with the
        # reaction moment folded into z, and I_p a_i.
        consts = []
        for i in range(4):
            px, py = rm.pos[i][0], rm.pos[i][1]
            ax, ay, az = rm.axis[i]
            arm = (py * az, px * az, px * ay - py * ax - rm.spin[i] * rm.k_tau)
            consts.append((rm.spin[i], px, py, ax, ay, az) + arm + self._ip_axes[i])
        self._rotor_consts = tuple(consts)
        self._k_r3 = rm.k * rm.r3            # K R^3 / 3
        self._k_rhalf = rm.k * rm.r_half     # K R / 2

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
        return self.omega_dot(omega_b, rotor_speed, rotor_accel, torque), thrust

    def omega_dot(self, omega_b, rotor_speed, rotor_accel, torque):
        """Return ω̇ [rad/s^2; body FLU] of eq. (rot_motion) for a given rotor ``torque``.

        ``torque`` is the rotors' moment [N m; body FLU] (RotorModel.wrench); the body drag,
        the rotor-acceleration reaction ``I_p ω̇_i a_i`` and ``ω x H`` are added here. The trim
        and the linearisation call it with ``rotor_accel = 0``.
        """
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
        s, cmd, wind, eff = _floats(x, rotor_cmd, wind_w, efficiency)
        return np.array(self.rates(s, cmd, wind, eff)[0])

    def rates(self, s, rotor_cmd, wind_w=(0.0, 0.0, 0.0), efficiency=None):
        """Return ẋ, the specific force and the motor power for a state given as floats.

        The same equations as :meth:`derivative` (eqs. (rot_motion), (trans_motion), (prop_f),
        (prop_tau), (motor_power)), written for speed on a list ``s`` of 17 floats. Pass
        Python floats: numpy scalars in ``s`` or the inputs work but make it about 2x slower.

        Returns
        -------
        xdot : list of 17 floats
        specific_force_b : tuple of 3 floats
            Non-gravitational force over mass, what an accelerometer reads [m/s^2; body FLU].
        power : float
            Total motor power, eq. (motor_power) [W].
        """
        return self._stage(s, _ZEROS, 0.0, rotor_cmd, wind_w,
                           _ONES if efficiency is None else efficiency)

    def _stage(self, s, k, h, rotor_cmd, wind_w, eff):
        """Return :meth:`rates` at the RK4 stage state ``s + h k`` (built here, not as a list)."""
        (_, _, _, vx, vy, vz, qw, qx, qy, qz, p, q, r, w1, w2, w3, w4) = s
        if h:
            (_, _, _, dvx, dvy, dvz, dqw, dqx, dqy, dqz, dp, dq, dr, dw1, dw2, dw3, dw4) = k
            vx, vy, vz = vx + h * dvx, vy + h * dvy, vz + h * dvz
            qw, qx, qy, qz = qw + h * dqw, qx + h * dqx, qy + h * dqy, qz + h * dqz
            p, q, r = p + h * dp, q + h * dq, r + h * dr
            w1, w2, w3, w4 = w1 + h * dw1, w2 + h * dw2, w3 + h * dw3, w4 + h * dw4
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = _rotmat(qw, qx, qy, qz)
        ax_w, ay_w, az_w = vx - wind_w[0], vy - wind_w[1], vz - wind_w[2]
        ubx = r00 * ax_w + r10 * ay_w + r20 * az_w      # ^B v_air = R^T ^I v_air
        uby = r01 * ax_w + r11 * ay_w + r21 * az_w
        ubz = r02 * ax_w + r12 * ay_w + r22 * az_w
        k_r3, k_rhalf, tm, amax = self._k_r3, self._k_rhalf, self._tm, self._acc_max
        (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = self._inertia
        hx = i00 * p + i01 * q + i02 * r                # H = I ω + Σ I_p ω_i a_i
        hy = i10 * p + i11 * q + i12 * r
        hz = i20 * p + i21 * q + i22 * r
        kd = self._kd
        mx, my, mz = -kd[0] * p, -kd[1] * q, -kd[2] * r  # τ_d = -K_d ω
        fx = fy = fz = power = 0.0
        wdot = []
        for (spin, px, py, ax, ay, az, arm_x, arm_y, arm_z, gx, gy, gz), w, cmd, e in zip(
                self._rotor_consts, (w1, w2, w3, w4), rotor_cmd, eff):
            d = (cmd - w) / tm                          # motor lag, slew-rate limited
            if d > amax:
                d = amax
            elif d < -amax:
                d = -amax
            wdot.append(d)
            hx += gx * w
            hy += gy * w
            hz += gz * w
            mx -= gx * d                                # - I_p ω̇_i a_i
            my -= gy * d
            mz -= gz * d
            big = w + r                                 # rotor speed relative to the air
            if spin * w <= 0.0 or spin * big <= 0.0:    # stopped, or backwards through the
                continue                                # air: no thrust (aero.py)
            ux = ubx - r * py                           # edgewise hub velocity
            uy = uby + r * px
            f = e * (k_r3 * big * big + k_rhalf * (ux * ux + uy * uy))   # eq. (prop_f)
            c = e * k_r3 * big                          # τ_p = -c u_xy, eq. (prop_tau)
            fx += f * ax
            fy += f * ay
            fz += f * az
            mx += arm_x * f - c * ux                    # p_i x f_i + τ_p + reaction
            my -= arm_y * f + c * uy
            mz += arm_z * f
            power += f * abs(w)
        mx -= q * hz - r * hy                           # - ω x H
        my -= r * hx - p * hz
        mz -= p * hy - q * hx
        (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = self._inertia_inv
        kD, m = self._kD, self._mass
        sx = (fx - kD[0] * ubx) / m                     # (f + f_d) / m in the body frame
        sy = (fy - kD[1] * uby) / m
        sz = (fz - kD[2] * ubz) / m
        xdot = [
            vx, vy, vz,
            r00 * sx + r01 * sy + r02 * sz,             # eq. (trans_motion)
            r10 * sx + r11 * sy + r12 * sz,
            r20 * sx + r21 * sy + r22 * sz - self._g,
            0.5 * (-qx * p - qy * q - qz * r),          # q̇ = ½ q ⊗ (0, ω)
            0.5 * (qw * p + qy * r - qz * q),
            0.5 * (qw * q - qx * r + qz * p),
            0.5 * (qw * r + qx * q - qy * p),
            j00 * mx + j01 * my + j02 * mz,             # eq. (rot_motion)
            j10 * mx + j11 * my + j12 * mz,
            j20 * mx + j21 * my + j22 * mz]
        xdot += wdot
        return xdot, (sx, sy, sz), self.rotors.k_tau * power

    def specific_force(self, s, wind_w=(0.0, 0.0, 0.0), efficiency=None):
        """Return the accelerometer's specific force at state ``s`` [m/s^2; body FLU].

        ``(f + f_d) / m``: what :meth:`rates` returns second, without the moment and motor
        terms (the IMU model evaluates it at every sample). ``s`` is a sequence of 17 floats.
        """
        vx, vy, vz, qw, qx, qy, qz, _, _, r = s[3:13]
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = _rotmat(qw, qx, qy, qz)
        ax_w, ay_w, az_w = vx - wind_w[0], vy - wind_w[1], vz - wind_w[2]
        ubx = r00 * ax_w + r10 * ay_w + r20 * az_w
        uby = r01 * ax_w + r11 * ay_w + r21 * az_w
        ubz = r02 * ax_w + r12 * ay_w + r22 * az_w
        k_r3, k_rhalf = self._k_r3, self._k_rhalf
        fx = fy = fz = 0.0
        for (spin, px, py, ax, ay, az, *_), w, e in zip(
                self._rotor_consts, s[13:17], _ONES if efficiency is None else efficiency):
            if spin * w <= 0.0 or spin * (w + r) <= 0.0:
                continue
            ux, uy, big = ubx - r * py, uby + r * px, w + r
            f = e * (k_r3 * big * big + k_rhalf * (ux * ux + uy * uy))   # eq. (prop_f)
            fx += f * ax
            fy += f * ay
            fz += f * az
        kD, m = self._kD, self._mass
        return ((fx - kD[0] * ubx) / m, (fy - kD[1] * uby) / m, (fz - kD[2] * ubz) / m)

    def rk4(self, s, dt, rotor_cmd, wind_w=(0.0, 0.0, 0.0), efficiency=None):
        """Advance the float state ``s`` by ``dt`` [s] with classical RK4 (inputs held).

        Returns
        -------
        s_next : list of 17 floats
            The new state, quaternion renormalised.
        specific_force_b : tuple of 3 floats
            Specific force at ``s`` (the first stage) [m/s^2; body FLU].
        energy : float
            Motor energy over the step, eq. (motor_power) integrated with the RK4 weights [J].
        """
        f = self._stage
        h = 0.5 * dt
        eff = _ONES if efficiency is None else efficiency
        k1, sf, p1 = f(s, _ZEROS, 0.0, rotor_cmd, wind_w, eff)
        k2, _, p2 = f(s, k1, h, rotor_cmd, wind_w, eff)
        k3, _, p3 = f(s, k2, h, rotor_cmd, wind_w, eff)
        k4, _, p4 = f(s, k3, dt, rotor_cmd, wind_w, eff)
        d6 = dt / 6.0
        out = [a + d6 * (b1 + 2.0 * (b2 + b3) + b4)
               for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4)]
        norm = 1.0 / math.sqrt(out[6] * out[6] + out[7] * out[7] + out[8] * out[8]
                               + out[9] * out[9])
        out[6] *= norm
        out[7] *= norm
        out[8] *= norm
        out[9] *= norm
        return out, sf, d6 * (p1 + 2.0 * (p2 + p3) + p4)


_ONES = (1.0, 1.0, 1.0, 1.0)
_ZEROS = (0.0,) * STATE_SIZE


def _rotmat(qw, qx, qy, qz):
    """Return ^I R_B of a unit quaternion as three row tuples (plain floats)."""
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    return ((1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)),
            (2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)),
            (2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)))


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

    The ndarray front-end of :meth:`QuadrotorModel.rk4`, which the simulator calls directly.
    """
    s, cmd, wind, eff = _floats(x, rotor_cmd, wind_w, efficiency)
    return np.array(model.rk4(s, float(dt), cmd, wind, eff)[0])


def _floats(x, rotor_cmd, wind_w, efficiency):
    """Return the state and inputs as lists of Python floats (the fast path's arguments)."""
    return (np.asarray(x, dtype=float).tolist(), np.asarray(rotor_cmd, dtype=float).tolist(),
            np.asarray(wind_w, dtype=float).tolist(),
            None if efficiency is None else np.asarray(efficiency, dtype=float).tolist())
