"""Nominal cascaded controller for the intact quadcopter (4 rotors).

Position PID -> desired thrust vector -> attitude (quaternion error) -> body rates -> moments
-> rotor thrusts (inverse of the geometric wrench matrix, :func:`wrench_matrix`) -> rotor
speeds (eq. (prop_f) inverted at the current yaw rate and hub air speed).

* Position: ``a_des = a_ff - K_p e - K_d e_v - K_i int(e)``, tilt and vertical limits;
  thrust vector ``F_w = m (a_des - g)``; collective ``T = F_w . b3`` (the current body z).
* Attitude: desired ``R_des`` from ``b3,des = F_w / |F_w|`` and the yaw setpoint; error
  quaternion ``q_e = q^-1 q_des`` (shortest way), rate command ``omega_des = 2 K_att vec(q_e)``.
* Rates: ``tau = I K_rate (omega_des - omega) + omega x (I omega + h_rotors)`` with the rotors'
  angular momentum ``h = sum I_p omega_i a_i`` from the motor estimate.
* Allocation: rows (F_z, tau_x, tau_y, tau_z) of the wrench matrix inverted; if a rotor would
  leave its thrust range the yaw moment is given up first, then thrust is clipped.

The law itself is compiled, :func:`quad_emergency.core.kernels.nominal.update` (the one
implementation); the class here packs the configuration, owns the state vector and calls it.
"""

import numpy as np

from ..dynamics import QuadrotorModel
from ..kernels import nominal as _law
from .allocation import MotorEstimate, wrench_matrix
from .config import NominalConfig
from .geometry import OptionalSlot, vec


class NominalController:
    """Cascaded position/attitude/rate controller of the intact vehicle.

    Parameters
    ----------
    vehicle : Vehicle
    config : NominalConfig, optional
    motor : MotorEstimate, optional
        Shared rotor-speed estimate (the supervisor's); a new one if None.
    yaw_w : float, optional
        Heading setpoint [rad; world ENU, about z]; None holds the heading at the first update.
    """

    def __init__(self, vehicle, config=None, motor=None, yaw_w=None):
        self.vehicle = vehicle
        self.config = config or NominalConfig()
        self.motor = motor or MotorEstimate(vehicle)
        model = QuadrotorModel(vehicle)
        self.rotors = model.rotors
        self.vp = self.rotors.vp                  # kernel parameter vector
        self.inertia = model.inertia_total_b
        w = wrench_matrix(vehicle)
        self.mix = w[2:, :]                       # rows F_z, tau_x, tau_y, tau_z
        self.mix_inv = np.linalg.inv(self.mix)
        self.ip_axes = vehicle.rotor_inertia_zz * vehicle.thrust_axis_b   # (4, 3)
        self.cfg = _law.pack_config(self.config, self.mix_inv)
        self.state = np.full(_law.STATE_SIZE, np.nan)   # layout in kernels.nominal
        self.integral[:] = 0.0
        self.yaw_w = yaw_w
        self._diag = np.zeros(_law.DIAG_SIZE)
        self._work = np.empty(_law.WORK_SIZE)        # the kernel's scratch
        self._has_status = False
        self._zero3 = np.zeros(3)

    @property
    def integral_acceleration(self):
        """Return what the integrators add to the demanded acceleration (3,) [m/s^2; world].

        ``-K_I * integral`` per axis: the thrust the vehicle needs beyond its model (a weaker
        rotor, a heavier payload), handed to the fault-tolerant law at a declaration.
        """
        return -self.cfg[_law.KI:_law.KI + 3] * self.integral

    @property
    def integral(self):
        """Position error integrals (3,) [m s; world ENU] (a view: writes go to the state)."""
        return self.state[_law.INTEGRAL:_law.INTEGRAL + 3]

    @integral.setter
    def integral(self, value):
        self.integral[:] = value

    yaw_w = OptionalSlot(_law.YAW, 'Heading setpoint [rad; world ENU], or None until the '
                                   'first update holds it.')
    t_last = OptionalSlot(_law.T_LAST, 'Time [s] of the last :meth:`update`, or None.')

    @property
    def status(self):
        """Return the diagnostics of the last :meth:`update` (dict; empty before the first).

        ``thrusts`` (4,) [N], ``torque`` (3,) [N m; body FLU], ``collective`` [N].
        """
        if not self._has_status:
            return {}
        d = self._diag
        return {'thrusts': d[_law.D_THRUSTS:_law.D_THRUSTS + 4].copy(),
                'torque': d[_law.D_TORQUE:_law.D_TORQUE + 3].copy(),
                'collective': float(d[_law.D_COLLECTIVE])}

    def reset(self, t=None):
        """Clear the integrators (the held heading stays)."""
        self.integral[:] = 0.0
        self.t_last = t

    def update(self, t, odom, setpoint_w, velocity_w=None, accel_w=None):
        """Return signed rotor-speed commands (4,) [rad/s].

        Runs :func:`quad_emergency.core.kernels.nominal.update`.

        Parameters
        ----------
        t : float
            Time [s].
        odom : OdometrySample
        setpoint_w : array (3,)
            Desired position [m; world ENU].
        velocity_w, accel_w : array (3,), optional
            Velocity [m/s] and acceleration [m/s^2] feed-forward (world ENU; default zero).
        """
        zero = self._zero3
        cmd = np.empty(4)
        _law.update(self.vp, self.cfg, self.state, self.motor.state, float(t),
                    vec(odom.pos_w), vec(odom.vel_w), vec(odom.quat_wxyz), vec(odom.omega_b),
                    vec(setpoint_w), zero if velocity_w is None else vec(velocity_w),
                    zero if accel_w is None else vec(accel_w), cmd, self._diag, self._work)
        self._has_status = True
        return cmd
