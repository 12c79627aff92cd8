"""Blade-element rotor model of the seed paper: thrust, moments and motor power per rotor.

Eq. (prop_f) and eq. (prop_tau) generalised from the relaxed hover to any flight state:

* The rotor turns at ``omega_i`` [rad/s] relative to the body about body z (signed; the paper's
  omega^{p_i}); relative to the air it turns at ``Omega_i = omega_i + r`` where ``r`` is the body
  yaw rate. Expanding ``Omega_i**2`` gives the paper's terms ``R^3 omega^2 / 3``,
  ``2 R^3 r omega / 3`` and ``R^3 r^2 / 3``.
* The hub moves through the air with ``u_i = v_air_b + omega_b x p_i`` (body FLU); only its
  component in the body x-y plane, ``u_i,xy``, is edgewise freestream. In the relaxed hover
  ``|u_i,xy| = |r| l``, which is the paper's ``V_inf = r l`` and gives its ``R r^2 l^2 / 2``.
  The axial component (climb/descent through the disc) is neglected, as in the paper: there is
  no induced-inflow model.

Then, with ``K = rho_a c C_L`` (two blades; see docs/model.md for the integration)::

    f_i     = K (R^3 Omega_i^2 / 3 + R |u_i,xy|^2 / 2)              eq. (prop_f)
    tau_p,i = -K R^3 Omega_i u_i,xy / 3                              eq. (prop_tau)

``tau_p`` is the rolling moment of the advancing/retreating asymmetry. Its magnitude in the
relaxed hover is the paper's ``K (R^3 r l omega + R^3 r^2 l) / 3``; its direction is derived here
(docs/model.md): it lies along the hub velocity, with the sign of ``-Omega``. The paper printed
(0, -0.04, 0) N m in the motor frame for R1/R3; our formula gives (0, -0.062, 0) N m, the value of
eq. (prop_tau) as printed (conventions.md notes the discrepancy). In the symmetric hover of R1/R3
the two moments cancel.

The thrust acts along the tilted thrust axis ``a_i``; the reaction moment is
``-sign(omega_i) k_tau f_i`` along body z (conventions.md: not along the tilted axis); the motor
power is eq. (motor_power), ``P_i = k_tau |f_i| |omega_i|``.

A rotor that is stopped or turns against its design direction (``spin_i * omega_i <= 0``) makes
no thrust and no moment: eq. (prop_f) would give thrust from the freestream terms alone, which
is outside the model (conventions.md). The same holds for a rotor that runs but turns
*backwards relative to the air* because the body spins faster the other way
(``spin_i * (omega_i + r) <= 0``): eq. (prop_f) squares that speed and would credit it with
thrust (the omega -> 0 artefact); a real propeller there makes little or negative thrust.
"""

import math

import numpy as np


class RotorModel:
    """Eqs. (prop_f), (prop_tau), reaction moment and eq. (motor_power) for the four rotors.

    Written with plain floats, not numpy: the simulator evaluates it four times per RK4 step and
    numpy's per-call overhead on 4-element arrays made it 17x slower (docs/benchmarks.md).

    Parameters
    ----------
    vehicle : Vehicle
    """

    def __init__(self, vehicle):
        self.vehicle = vehicle
        self.k = vehicle.bet_constant                      # rho_a c C_L [kg/m^2]
        self.r3 = vehicle.blade_radius ** 3 / 3.0          # R^3 / 3 [m^3]
        self.r_half = vehicle.blade_radius / 2.0           # R / 2 [m]
        self.k_tau = vehicle.reaction_torque_coefficient   # [m]
        self.spin = tuple(float(s) for s in vehicle.spin)
        self.pos = tuple(tuple(float(c) for c in p) for p in vehicle.rotor_pos_b)
        self.axis = tuple(tuple(float(c) for c in a) for a in vehicle.thrust_axis_b)

    def wrench(self, rotor_speed, omega_b, v_air_b=(0.0, 0.0, 0.0), efficiency=None):
        """Return the rotors' force and moment on the body and each rotor's thrust.

        Parameters
        ----------
        rotor_speed : sequence of 4 floats
            Signed rotor speeds omega_i relative to the body, about body z [rad/s].
        omega_b : sequence of 3 floats
            Body rates (p, q, r) [rad/s; body FLU].
        v_air_b : sequence of 3 floats
            Velocity of the centre of mass relative to the air [m/s; body FLU].
        efficiency : sequence of 4 floats, optional
            Thrust-and-moment factor per rotor in [0, 1] (partial loss); default all 1.

        Returns
        -------
        force_b : tuple (fx, fy, fz)
            Sum of the thrust vectors [N; body FLU].
        torque_b : tuple (tx, ty, tz)
            tau_lift + tau_reaction + tau_p [N m; body FLU], eq. (rot_motion) right-hand side
            without the body drag tau_d.
        thrust : list of 4 floats
            Thrust magnitudes f_i [N].
        """
        p, q, r = omega_b
        vx, vy = v_air_b[0], v_air_b[1]
        k, r3, r_half, k_tau = self.k, self.r3, self.r_half, self.k_tau
        fx = fy = fz = tx = ty = tz = 0.0
        thrust = [0.0, 0.0, 0.0, 0.0]
        for i in range(4):
            w = rotor_speed[i]
            s = self.spin[i]
            if s * w <= 0.0 or s * (w + r) <= 0.0:   # stopped, or not turning forward
                continue                             # through the air: no thrust, no moment
            px, py, _ = self.pos[i]
            ux = vx - r * py         # edgewise hub velocity (v_air + omega x p)_xy, p_z = 0
            uy = vy + r * px
            big = w + r              # rotor speed relative to the air
            f = k * (r3 * big * big + r_half * (ux * ux + uy * uy))     # eq. (prop_f)
            c = k * r3 * big         # tau_p = -c u_xy                    eq. (prop_tau)
            if efficiency is not None:
                f *= efficiency[i]
                c *= efficiency[i]
            thrust[i] = f
            ax, ay, az = self.axis[i]
            fxi, fyi, fzi = f * ax, f * ay, f * az
            fx += fxi
            fy += fyi
            fz += fzi
            tx += py * fzi - c * ux                       # (p x f)_x + tau_p,x
            ty += -px * fzi - c * uy                      # (p x f)_y + tau_p,y
            tz += px * fyi - py * fxi - s * k_tau * f     # (p x f)_z + reaction
        return (fx, fy, fz), (tx, ty, tz), thrust

    def moment_p(self, rotor_speed, omega_b, v_air_b=(0.0, 0.0, 0.0)):
        """Return each rotor's asymmetric-lift moment tau_p,i, shape (4, 3) [N m; body FLU]."""
        r = omega_b[2]
        out = np.zeros((4, 3))
        for i in range(4):
            w = rotor_speed[i]
            if self.spin[i] * w <= 0.0 or self.spin[i] * (w + r) <= 0.0:
                continue
            px, py, _ = self.pos[i]
            c = self.k * self.r3 * (w + r)
            out[i, 0] = -c * (v_air_b[0] - r * py)
            out[i, 1] = -c * (v_air_b[1] + r * px)
        return out

    def power(self, rotor_speed, thrust):
        """Return the motor powers P_i = k_tau |f_i| |omega_i| [W], eq. (motor_power)."""
        return [self.k_tau * abs(f) * abs(w) for f, w in zip(thrust, rotor_speed)]

    def speed_for_thrust(self, thrust, i, yaw_rate, uxy_sq=0.0):
        """Invert eq. (prop_f) for rotor ``i`` (0-based): the speed [rad/s] giving ``thrust``.

        Solves ``f = K (R^3 (omega + r)^2 / 3 + R |u_xy|^2 / 2)`` for the root that turns in
        the rotor's design direction (``spin * omega > 0``). Returns 0.0 where no running speed
        makes that little thrust (the freestream terms alone exceed it) or ``thrust <= 0``.
        """
        rest = thrust / self.k - self.r_half * uxy_sq
        if thrust <= 0.0 or rest <= 0.0:
            return 0.0
        s = self.spin[i]
        omega = s * math.sqrt(rest / self.r3) - yaw_rate
        return omega if s * omega > 0.0 else 0.0
