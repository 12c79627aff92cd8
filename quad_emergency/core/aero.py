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

import numpy as np

from .kernels import rotor as _k
from .kernels.params import pack_vehicle

_ONES = np.ones(4)


class RotorModel:
    """Eqs. (prop_f), (prop_tau), reaction moment and eq. (motor_power) for the four rotors.

    A front-end over the compiled kernels of :mod:`.kernels.rotor` (the one implementation):
    it converts sequences to arrays and the results back to tuples.

    Parameters
    ----------
    vehicle : Vehicle
    """

    def __init__(self, vehicle):
        self.vehicle = vehicle
        self.vp = pack_vehicle(vehicle)                    # kernel parameter vector
        self.k = vehicle.bet_constant                      # rho_a c C_L [kg/m^2]
        self.r3 = vehicle.blade_radius ** 3 / 3.0          # R^3 / 3 [m^3]
        self.r_half = vehicle.blade_radius / 2.0           # R / 2 [m]
        self.k_tau = vehicle.reaction_torque_coefficient   # [m]
        self.spin = tuple(float(s) for s in vehicle.spin)
        self.pos = tuple(tuple(float(c) for c in p) for p in vehicle.rotor_pos_b)
        self.axis = tuple(tuple(float(c) for c in a) for a in vehicle.thrust_axis_b)
        self._out = np.zeros(10)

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
        out = self._out
        eff = _ONES if efficiency is None else np.asarray(efficiency, dtype=float)
        _k.wrench(self.vp, np.asarray(rotor_speed, dtype=float), float(omega_b[2]),
                  float(v_air_b[0]), float(v_air_b[1]), eff, out)
        values = out.tolist()
        return tuple(values[0:3]), tuple(values[3:6]), values[6:10]

    def moment_p(self, rotor_speed, omega_b, v_air_b=(0.0, 0.0, 0.0)):
        """Return each rotor's asymmetric-lift moment tau_p,i, shape (4, 3) [N m; body FLU]."""
        out = np.zeros((4, 3))
        _k.moment_p(self.vp, np.asarray(rotor_speed, dtype=float), float(omega_b[2]),
                    float(v_air_b[0]), float(v_air_b[1]), out)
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
        return _k.speed_for_thrust(self.vp, float(thrust), int(i), float(yaw_rate),
                                   float(uxy_sq))

    def max_thrust(self, i, max_speed, yaw_rate, uxy_sq):
        """Return rotor ``i``'s thrust [N] at ``|omega| = max_speed``, eq. (prop_f)."""
        return _k.max_thrust(self.vp, int(i), float(max_speed), float(yaw_rate),
                             float(uxy_sq))

    def hub_air_speed_sq(self, omega_b, v_air_b):
        """Return ``|u_i,xy|^2`` for the four hubs [m^2/s^2] (list of 4)."""
        out = np.zeros(4)
        _k.hub_air_speed_sq(self.vp, float(omega_b[2]), float(v_air_b[0]), float(v_air_b[1]),
                            out)
        return out.tolist()
