"""Reduced-attitude model after a rotor failure: trim at a fixed yaw rate and its Jacobian.

Reduced attitude (paper sec. III-B, eq. (reduced_atti)): ``zeta = (p, q, n_x, n_y)`` where
``(p, q)`` are body rates [rad/s; body FLU] and ``n = (n_x, n_y, n_z)`` is defined here as

    n_B = ^B R_I n_w,des,

the *desired* thrust direction ``n_w,des`` (a unit vector fixed in the world, from the position
loop, eq. (n_des)) expressed in body axes. For a constant ``n_w,des`` it obeys
eq. (ndot_zero), ``n_B' = -omega_b x n_B``, and the attitude is right when ``n_B`` equals the
body-fixed spin axis ``n_bar`` of the trim (then the thrust axis points along ``n_w,des``). The
controller regulates ``zeta - zeta_bar`` to zero; ``n_z = sqrt(1 - n_x^2 - n_y^2)``.

Inputs, generalised from the paper's rotor 4 to any failed rotor ``k`` (``trim.rotor_roles``):
the adjacent pair ``(a, b)`` (0-based, ``a < b``) and the opposite rotor ``o``,

    u1 = (f_b - f_b,bar) - (f_a - f_a,bar)        differential thrust of the adjacent pair
    u2 = f_o - f_o,bar                              the opposite rotor's thrust deviation

while the thrust along ``n_bar`` stays at its trim value, eq. (balance_constraint_hover)
(:func:`split_thrust`). For rotor 4 failed, ``(a, b) = (R1, R3)`` and ``u1 = df_3 - df_1``
exactly as printed.

The trim is solved at a *fixed* yaw rate ``r`` (a quasi-trim: roll and pitch balanced, thrust
along ``n_bar`` equal to the weight, the yaw moment left free). At ``r = r_bar`` it is the relaxed
hover of :func:`~quad_emergency.core.trim.solve_relaxed_hover`; for ``|r| < |r_bar|`` it is the
operating point of the spin-up after a failure in ordinary flight. The Jacobian is taken
numerically (central differences) of :meth:`QuadrotorModel.angular_acceleration` and
eq. (ndot_zero), so every term of the model (rotor gyroscopics, eq. (prop_tau), tilted axes)
enters; ``E`` is the sensitivity to the thrust *rate* through the rotor reaction term
``sum I_p omega_i' a_i`` of eq. (rot_motion), which the paper drops.
"""

from dataclasses import dataclass
import math

import numpy as np

from ..dynamics import QuadrotorModel
from ..kernels.fault_tolerant import split_thrust as _split_thrust
from ..trim import TrimInputError, rotor_roles, solve_fixed_yaw_rate, solve_relaxed_hover

#: Reference thrust of a positive-only opposite rotor, as a fraction of the weight: its B and E
#: columns are taken there when the trim has it stopped.
SPIN_UP_THRUST_FRACTION = 0.1

#: Azimuth [rad] of rotor i (0-based) in the "+" layout, see vehicle.py.
ROTOR_AZIMUTH = tuple(i * math.pi / 2.0 for i in range(4))


class ControlDesignError(ValueError):
    """The fault-tolerant design cannot be built (no trim, uncontrollable, bad weights)."""


@dataclass(frozen=True)
class FailureRoles:
    """Who does what after a failure (0-based rotor indices).

    failed : 1-based failed rotor numbers
    adjacent : (a, b) with a < b; ``u1 = df_b - df_a``
    opposite : the rotor opposite the failed one, or None (two opposing rotors failed)
    role_angle : rotation [rad] about body z from body axes to the *role frame*, in which the
        failed rotor sits on the -y axis (as rotor 4 in the paper); LQR weights on (p, q) and
        (n_x, n_y) are given in that frame so that every rotor gets the paper's structure
    """

    failed: tuple
    adjacent: tuple
    opposite: object
    role_angle: float

    def role_rotation(self):
        """Return the 2x2 matrix taking body (x, y) components to role-frame components."""
        c, s = math.cos(self.role_angle), math.sin(self.role_angle)
        return np.array([[c, -s], [s, c]])


def failure_roles(failed_rotors):
    """Return the :class:`FailureRoles` for one failed rotor or two opposing ones.

    Raises
    ------
    ControlDesignError
        For two adjacent rotors (no opposing pair remains) or invalid numbers.
    """
    try:
        adjacent, opposite = rotor_roles(failed_rotors)
    except TrimInputError as exc:
        raise ControlDesignError(str(exc)) from None
    if adjacent is None:
        raise ControlDesignError(f'rotors {list(failed_rotors)} are adjacent: no opposing '
                                 f'pair remains to carry the vehicle')
    k = int(failed_rotors[0]) - 1
    angle = 1.5 * math.pi - ROTOR_AZIMUTH[k]     # failed rotor's azimuth -> 270 deg
    angle = math.atan2(math.sin(angle), math.cos(angle))
    return FailureRoles(tuple(int(f) for f in failed_rotors), tuple(adjacent), opposite, angle)


def split_thrust(total, diff, f_opp, axis_dot):
    """Return (f_a, f_b) with ``f_b - f_a = diff`` and the thrust along n_bar equal to ``total``.

    Eq. (balance_constraint_hover) generalised: ``c_a f_a + c_b f_b + c_o f_opp = total`` where
    ``axis_dot = (c_a, c_b, c_o)`` are the thrust axes' components along ``n_bar``. A front-end
    of :func:`quad_emergency.core.kernels.fault_tolerant.split_thrust`.
    """
    c_a, c_b, c_o = axis_dot
    return _split_thrust(float(total), float(diff), float(f_opp), float(c_a), float(c_b),
                         float(c_o))


@dataclass(frozen=True)
class QuasiTrim:
    """Operating point at a fixed yaw rate ``r`` (roll/pitch balanced, weight carried along n).

    omega_body : (p_bar, q_bar, r) [rad/s; body FLU]
    n : body-fixed spin axis n_bar (unit) [-; body FLU]
    thrusts : f_i,bar [N]; rotor_speeds : omega_i,bar [rad/s]
    diff : f_b,bar - f_a,bar [N]; opposite_thrust : f_o,bar [N] (0 without an opposite rotor)
    axis_dot : thrust axes of (a, b, o) dotted with n_bar [-]
    yaw_accel : r' at this point [rad/s^2] (0 at the relaxed hover)
    """

    r: float
    omega_body: tuple
    n: tuple
    thrusts: tuple
    rotor_speeds: tuple
    diff: float
    opposite_thrust: float
    axis_dot: tuple
    yaw_accel: float


def _rotor_speeds(model, roles, thrusts, omega_b, v_air_b=(0.0, 0.0, 0.0)):
    """Invert eq. (prop_f) per rotor at the current rates (edgewise hub speed included)."""
    rotors = model.rotors
    out = [0.0, 0.0, 0.0, 0.0]
    r = omega_b[2]
    for i in _running(roles):
        uxy_sq = hub_speed_sq(rotors, i, omega_b, v_air_b)
        out[i] = rotors.speed_for_thrust(thrusts[i], i, r, uxy_sq)
    return out


def hub_speed_sq(rotors, i, omega_b, v_air_b=(0.0, 0.0, 0.0)):
    """Return |u_i,xy|^2 [m^2/s^2], the edgewise air speed of rotor i's hub (see aero.py)."""
    px, py, _ = rotors.pos[i]
    r = omega_b[2]
    ux = v_air_b[0] - r * py
    uy = v_air_b[1] + r * px
    return ux * ux + uy * uy


def _running(roles):
    out = list(roles.adjacent)
    if roles.opposite is not None:
        out.append(roles.opposite)
    return out


def quasi_trim(vehicle, roles, r, rho=0.0, guess=None, model=None):
    """Solve the operating point at fixed yaw rate ``r`` [rad/s].

    Unknowns ``(p, q, omega_a)``: adjacent rotors at equal speed ``omega_a`` (eq.
    (add_constraints)), the opposite rotor at ``sqrt(rho) omega_a``; equations: roll and pitch
    moments of eq. (rot_motion) balanced and eq. (weight_balance), with
    ``n_bar = omega_b / |omega_b|`` (eq. (sigma); sign such that the thrust points along it).
    Solved by :func:`~quad_emergency.core.trim.solve_fixed_yaw_rate`.

    Raises
    ------
    ControlDesignError
        If Newton's method does not converge.
    """
    point = solve_fixed_yaw_rate(vehicle, roles.failed, r, rho, guess=guess, model=model)
    if point is None:
        raise ControlDesignError(f'no quasi-trim at r = {float(r):.3f} rad/s')
    a, b = roles.adjacent
    o = roles.opposite
    n = np.asarray(point.n)
    axes = vehicle.thrust_axis_b
    c_o = float(np.dot(axes[o], n)) if o is not None else 0.0
    axis_dot = (float(np.dot(axes[a], n)), float(np.dot(axes[b], n)), c_o)
    thrust = point.thrusts
    return QuasiTrim(r=float(r), omega_body=point.omega_body, n=point.n, thrusts=thrust,
                     rotor_speeds=point.rotor_speeds, diff=float(thrust[b] - thrust[a]),
                     opposite_thrust=float(thrust[o]) if o is not None else 0.0,
                     axis_dot=axis_dot, yaw_accel=point.yaw_accel)


def relaxed_hover_trim(vehicle, roles, rho=0.0, model=None):
    """Return the :class:`QuasiTrim` of the relaxed hover (``r' = 0``), paper sec. III-A.

    Raises
    ------
    ControlDesignError
        If :func:`~quad_emergency.core.trim.solve_relaxed_hover` finds no feasible hover.
    """
    hover = solve_relaxed_hover(vehicle, roles.failed, rho)
    if not hover.feasible:
        raise ControlDesignError(f'no relaxed hover for rotors {list(roles.failed)} at '
                                 f'rho = {rho}: {hover.reason}')
    p, q, r = hover.omega_body
    w_a = abs(hover.rotor_speeds[roles.adjacent[0]])
    return quasi_trim(vehicle, roles, r, rho, guess=(p, q, w_a), model=model)


@dataclass(frozen=True)
class ReducedAttitudeModel:
    """Linearisation of zeta' about a :class:`QuasiTrim`, eq. (reduced_atti).

    ``zeta' = A zeta + B u + E u'`` with ``zeta = (p, q, n_x, n_y) - zeta_bar``,
    ``u = (u1, u2)`` [N]. Units: A [1/s and rad/s], B [rad/s^2/N and 0], E [rad/s/N].
    """

    trim: QuasiTrim
    a: np.ndarray
    b: np.ndarray
    e: np.ndarray

    def with_thrust_lag(self, time_constant):
        """Return (A6, B6) with the actual thrust deviations as states (motor lag ``T_m``).

        State ``(zeta, phi)`` where ``phi`` are the realised (u1, u2) and
        ``phi' = (u - phi) / T_m`` (first-order motor: thrust follows the command with the
        motor's time constant to first order). The reaction term gives
        ``zeta' = A zeta + (B - E / T_m) phi + (E / T_m) u``.
        """
        tm = float(time_constant)
        a6 = np.zeros((6, 6))
        a6[:4, :4] = self.a
        a6[:4, 4:] = self.b - self.e / tm
        a6[4:, 4:] = -np.eye(2) / tm
        b6 = np.zeros((6, 2))
        b6[:4, :] = self.e / tm
        b6[4:, :] = np.eye(2) / tm
        return a6, b6


def reduced_attitude_rates(model, roles, trim, zeta, u, u_dot=(0.0, 0.0)):
    """Return zeta' = (p', q', n_x', n_y') of the nonlinear model at a perturbed point.

    ``zeta`` is absolute (not a deviation); ``u`` and ``u_dot`` are (u1, u2) deviations [N],
    [N/s] from the trim. The yaw rate stays at ``trim.r``.
    """
    p, q, nx, ny = zeta
    r = trim.r
    nz = math.sqrt(max(0.0, 1.0 - nx * nx - ny * ny)) * math.copysign(1.0, trim.n[2])
    omega = (p, q, r)
    total = trim.axis_dot[0] * trim.thrusts[roles.adjacent[0]] \
        + trim.axis_dot[1] * trim.thrusts[roles.adjacent[1]] \
        + trim.axis_dot[2] * trim.opposite_thrust
    thrusts = _thrusts(roles, trim, total, trim.diff + u[0], trim.opposite_thrust + u[1])
    thrusts_dot = _thrusts(roles, trim, 0.0, u_dot[0], u_dot[1])
    speeds = _rotor_speeds(model, roles, thrusts, omega)
    accel = [0.0] * 4
    for i in _running(roles):
        h = 1e-4 * max(thrusts[i], 1e-3)
        up = model.rotors.speed_for_thrust(thrusts[i] + h, i, r,
                                           hub_speed_sq(model.rotors, i, omega))
        dn = model.rotors.speed_for_thrust(thrusts[i] - h, i, r,
                                           hub_speed_sq(model.rotors, i, omega))
        accel[i] = (up - dn) / (2.0 * h) * thrusts_dot[i]
    wdot, _ = model.angular_acceleration(omega, speeds, accel)
    return np.array([wdot[0], wdot[1], r * ny - q * nz, p * nz - r * nx])


def _thrusts(roles, trim, total, diff, f_opp):
    """Return the four thrusts of a (total, diff, opposite) split; failed rotors at 0."""
    f_a, f_b = split_thrust(total, diff, f_opp, trim.axis_dot)
    out = [0.0] * 4
    out[roles.adjacent[0]] = f_a
    out[roles.adjacent[1]] = f_b
    if roles.opposite is not None:
        out[roles.opposite] = f_opp
    return out


def linearize(vehicle, roles, trim, model=None, step=1e-5):
    """Return the :class:`ReducedAttitudeModel` at ``trim`` by central differences.

    ``step`` is relative: states and inputs move by ``step`` times a natural scale
    (``|r| + 1`` rad/s for rates, 1 for n, the weight for thrusts).
    """
    model = model or QuadrotorModel(vehicle)
    zeta0 = np.array([trim.omega_body[0], trim.omega_body[1], trim.n[0], trim.n[1]])
    scales = np.array([abs(trim.r) + 1.0, abs(trim.r) + 1.0, 1.0, 1.0]) * step
    zero = np.zeros(2)

    def f(z, u, ud):
        return reduced_attitude_rates(model, roles, trim, z, u, ud)

    a = np.zeros((4, 4))
    for j in range(4):
        dz = np.zeros(4)
        dz[j] = scales[j]
        a[:, j] = (f(zeta0 + dz, zero, zero) - f(zeta0 - dz, zero, zero)) / (2.0 * scales[j])
    b = np.zeros((4, 2))
    e = np.zeros((4, 2))
    hu = step * vehicle.weight
    n_inputs = 2 if roles.opposite is not None else 1
    for j in range(n_inputs):
        base = np.zeros(2)
        if j == 1 and trim.opposite_thrust < SPIN_UP_THRUST_FRACTION * vehicle.weight:
            # The opposite rotor is off in this trim (rho = 0): a positive-only input whose
            # effect is taken at a reference thrust, since at f_o = 0 the rotor is stopped.
            base[1] = SPIN_UP_THRUST_FRACTION * vehicle.weight
        du = np.zeros(2)
        du[j] = hu
        b[:, j] = (f(zeta0, base + du, zero) - f(zeta0, base - du, zero)) / (2.0 * hu)
        e[:, j] = (f(zeta0, base, du) - f(zeta0, base, -du)) / (2.0 * hu)
    return ReducedAttitudeModel(trim=trim, a=a, b=b, e=e)
