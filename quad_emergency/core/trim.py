"""Relaxed hover after a rotor failure: the 11 equations in 11 unknowns of paper sec. III-A.

In a relaxed hover the vehicle spins at a constant body rate ``omega_b`` about a unit vector
``n`` fixed in the body and in the world (eq. (ndot_zero): ``ṅ = -omega_b x n = 0``), while the
thrust projected on ``n`` carries the weight (eq. (weight_balance)). Unknowns: ``p, q, r,
n_x, n_y, n_z, sigma, omega_1..omega_4``; equations: rotational equilibrium of eq. (rot_motion)
(3), ``n = sigma omega_b`` (3, eq. (sigma)), ``|n| = 1``, eq. (weight_balance), the failed
rotor(s) at rest, and eq. (add_constraints) generalised to any failed rotor ``k``: the two rotors
adjacent to ``k`` turn at the same speed, and the rotor opposite ``k`` at
``omega_o^2 = rho omega_a^2``. With two opposing rotors failed the adjacent pair carries the
vehicle alone (the ``rho = 0`` case).

The solver eliminates ``n`` and ``sigma`` (``n = omega_b / |omega_b|``, the sign chosen so the
thrust points along ``n``) and runs MINPACK's hybrid Newton method on the remaining 4 equations
in ``(p, q, r, omega_a)``; it reports the residual of all 11. A solution is only reported as
feasible if every running rotor stays inside the rotor model's validity (see
:data:`DEFAULT_MAX_ADVANCE_RATIO`) and below ``max_rotor_speed``.
"""

from dataclasses import dataclass, field
import math

import numpy as np
from scipy import optimize

from .dynamics import QuadrotorModel

#: A running rotor's advance ratio mu = |u_xy| / (|omega + r| R_b) must stay below this.
#: Eq. (prop_f) integrates V^2 over the blade without reverse flow; on the retreating blade the
#: section speed |omega + r| rho_b - |u_xy| turns negative inboard of rho_b = mu R_b, where the
#: printed formula counts reversed flow as lift. Conventional blade-element theory is trusted up
#: to mu of about 0.5 (reverse flow over the inner half of the retreating blade); beyond it the
#: "free" thrust of a slowly turning rotor in the freestream is an artefact (conventions.md).
DEFAULT_MAX_ADVANCE_RATIO = 0.5


class TrimInputError(ValueError):
    """The trim was asked something malformed (rotor number, rho, tilt)."""


@dataclass(frozen=True)
class HoverSolution:
    """Result of a relaxed-hover solve; ``feasible`` is False with a ``reason`` otherwise.

    Attributes (SI; body FLU unless stated)
    ---------------------------------------
    n : unit vector the body spins about [-; body FLU]
    omega_body : (p, q, r) [rad/s]
    rotor_speeds : signed omega_i relative to the body [rad/s]
    thrusts : f_i [N]
    tau_p : asymmetric-lift moment of each rotor [N m], each in its motor frame M_i (as the
        paper prints it); ``tau_p_body`` has them in the body frame
    power : total motor power, eq. (motor_power) [W]
    residual_max : largest |residual| of the 11 equations (N m, N or dimensionless)
    """

    feasible: bool
    reason: str
    failed_rotors: tuple
    rho: float
    tilt: tuple
    n: tuple = (math.nan,) * 3
    omega_body: tuple = (math.nan,) * 3
    rotor_speeds: tuple = (math.nan,) * 4
    thrusts: tuple = (math.nan,) * 4
    tau_p: tuple = ((math.nan,) * 3,) * 4
    tau_p_body: tuple = field(default=((math.nan,) * 3,) * 4, repr=False)
    rotor_powers: tuple = (math.nan,) * 4
    power: float = math.nan
    sigma: float = math.nan
    residual_max: float = math.nan
    advance_ratio: tuple = (math.nan,) * 4

    def as_dict(self):
        """Return the CLI/JSON view (keys of the ``hover --json`` contract)."""
        keys = ('feasible', 'reason', 'failed_rotors', 'rho', 'tilt', 'n', 'omega_body',
                'rotor_speeds', 'thrusts', 'tau_p', 'power', 'residual_max')
        out = {k: getattr(self, k) for k in keys}
        out['failed_rotors'] = list(self.failed_rotors)
        return out


def rotor_roles(failed_rotors):
    """Return (adjacent pair, opposite rotor or None) as 0-based indices.

    Parameters
    ----------
    failed_rotors : sequence of int
        1-based numbers of the failed rotors: one rotor, or two opposing rotors.

    Raises
    ------
    TrimInputError
        For numbers outside 1..4, duplicates, or more than two rotors.
    """
    failed = tuple(int(k) for k in failed_rotors)
    if not failed or len(failed) > 2 or len(set(failed)) != len(failed) \
            or any(k not in (1, 2, 3, 4) for k in failed):
        raise TrimInputError(f'failed_rotors must be one rotor or two distinct rotors in 1..4, '
                             f'got {list(failed_rotors)!r}')
    k = failed[0] - 1
    adjacent = ((k + 1) % 4, (k + 3) % 4)
    opposite = (k + 2) % 4
    if len(failed) == 2:
        if failed[1] - 1 != opposite:
            return None, None        # two adjacent rotors: no opposing pair left
        return tuple(sorted(adjacent)), None
    return tuple(sorted(adjacent)), opposite


def solve_relaxed_hover(vehicle, failed_rotors=(4,), rho=0.0, tilt=None, guess=None,
                        max_advance_ratio=DEFAULT_MAX_ADVANCE_RATIO):
    """Solve the relaxed hover (paper sec. III-A) for a failure of any rotor.

    Parameters
    ----------
    vehicle : Vehicle
    failed_rotors : sequence of int
        1-based failed rotor(s): one rotor, or two opposing rotors (then ``rho`` must be 0).
    rho : float
        eq. (add_constraints): ``(omega_opposite / omega_adjacent)^2 >= 0``.
    tilt : float or sequence of 4 floats, optional
        Overrides the vehicle's rotor tilts: a scalar ``a`` means ``[a, -a, a, -a]`` [rad].
    guess : sequence (p, q, r, omega_a), optional
        Initial point for Newton's method (e.g. a neighbouring solution).
    max_advance_ratio : float
        Validity bound of the rotor model for running rotors (see module docstring).

    Returns
    -------
    HoverSolution
        ``feasible=False`` with a reason when no relaxed hover exists or it violates a limit.
    """
    rho = float(rho)
    if not math.isfinite(rho) or rho < 0.0:
        raise TrimInputError(f'rho must be a finite number >= 0, got {rho!r}')
    if tilt is not None:
        vehicle = vehicle.with_tilt(tilt)
    failed = tuple(int(k) for k in failed_rotors)
    adjacent, opposite = rotor_roles(failed)
    base = dict(failed_rotors=failed, rho=rho, tilt=tuple(vehicle.rotor_tilt))
    if adjacent is None:
        return HoverSolution(False, 'two adjacent rotors failed: no opposing pair remains, and '
                                    'this relaxed-hover formulation needs one', **base)
    if opposite is None and rho != 0.0:
        return HoverSolution(False, f'two opposing rotors failed: rho must be 0 (rotor '
                                    f'{failed[1]} cannot run), got {rho}', **base)
    model = QuadrotorModel(vehicle)
    spin = vehicle.spin
    ratio = math.sqrt(rho)

    def speeds(w_a):
        out = [0.0, 0.0, 0.0, 0.0]
        for i in adjacent:
            out[i] = spin[i] * w_a
        if opposite is not None and ratio > 0.0:
            out[opposite] = spin[opposite] * ratio * w_a
        return out

    def residual(z):
        p, q, r, w_a = z
        omega = (p, q, r)
        rotor = speeds(w_a)
        force, torque, thrust = model.rotors.wrench(rotor, omega)
        wdot = model._omega_dot(omega, rotor, (0.0,) * 4, torque)
        moment = model.inertia_total_b @ np.asarray(wdot)          # N m
        norm = math.sqrt(p * p + q * q + r * r)
        n = np.array(omega) / norm if norm > 0 else np.array([0.0, 0.0, 1.0])
        along = float(np.dot(force, n))
        return [moment[0], moment[1], moment[2], abs(along) - vehicle.weight]

    starts = [guess] if guess is not None else []
    starts += _initial_guesses(vehicle, model, adjacent, opposite, rho)
    best = None
    for z0 in starts:
        sol = optimize.root(residual, np.asarray(z0, dtype=float), method='hybr',
                            options={'xtol': 1e-13})
        res = np.max(np.abs(residual(sol.x)))
        if sol.x[3] > 0 and (best is None or res < best[1]):
            best = (sol.x, res)
        if res < 1e-10 and sol.x[3] > 0:
            break
    if best is None or best[1] > 1e-9:
        res_text = 'none' if best is None else f'{best[1]:.2e}'
        return HoverSolution(False, f'no convergence: Newton found no relaxed hover from '
                                    f'{len(starts)} starts (best residual {res_text})', **base)
    z = best[0]
    return _describe(vehicle, model, failed, rho, z, speeds(z[3]), adjacent, opposite,
                     max_advance_ratio)


def _initial_guesses(vehicle, model, adjacent, opposite, rho):
    """Return starting points (p, q, r, omega_a) from the symmetric small-angle hover."""
    a = adjacent[0]
    tilt = abs(vehicle.rotor_tilt[a])
    share = 2.0 + (rho if opposite is not None else 0.0)
    f_a = vehicle.weight / (share * math.cos(tilt))
    # Yaw moment of the adjacent pair per unit thrust: tilt lever arm plus reaction moment.
    s_a = vehicle.spin[a]
    yaw_per_f = -2.0 * vehicle.arm_length * math.sin(vehicle.rotor_tilt[a]) \
        * (1.0 if a in (0, 2) else -1.0) * 0.0
    axis = vehicle.thrust_axis_b
    yaw_per_f = sum(float(np.cross(vehicle.rotor_pos_b[i], axis[i])[2]) for i in adjacent)
    yaw_per_f += -2.0 * s_a * vehicle.reaction_torque_coefficient
    if opposite is not None and rho > 0.0:
        o = opposite
        yaw_per_f += rho * (float(np.cross(vehicle.rotor_pos_b[o], axis[o])[2])
                            - vehicle.spin[o] * vehicle.reaction_torque_coefficient)
    beta = max(vehicle.yaw_drag, 1e-6)
    r0 = yaw_per_f * f_a / beta
    guesses = []
    for scale in (1.0, 0.7, 1.4, 0.4):
        r = r0 * scale
        uxy_sq = (r * vehicle.arm_length) ** 2
        w = abs(model.rotors.speed_for_thrust(f_a, a, r, uxy_sq)) or vehicle.max_rotor_speed / 2
        for pq in (0.0, 0.05 * abs(r) + 0.5):
            guesses.append((pq, -pq, r, w))
    return guesses


def _describe(vehicle, model, failed, rho, z, rotor, adjacent, opposite, max_mu):
    """Build the HoverSolution for a converged point, checking limits and validity."""
    p, q, r = (float(c) for c in z[:3])
    omega = (p, q, r)
    force, torque, thrust = model.rotors.wrench(rotor, omega)
    norm = math.sqrt(p * p + q * q + r * r)
    sigma = (1.0 if np.dot(force, omega) > 0 else -1.0) / norm
    n = tuple(sigma * c for c in omega)
    wdot = model._omega_dot(omega, rotor, (0.0,) * 4, torque)
    moment = model.inertia_total_b @ np.asarray(wdot)
    w_a = rotor[adjacent[0]]
    residuals = list(moment) + [n[i] - sigma * omega[i] for i in range(3)] + [
        math.sqrt(sum(c * c for c in n)) - 1.0,
        float(np.dot(force, n)) - vehicle.weight,
        sum(abs(rotor[k - 1]) for k in failed),
        rotor[adjacent[0]] - rotor[adjacent[1]],
        (rho - (rotor[opposite] / w_a) ** 2) if opposite is not None else 0.0,
    ]
    tau_b = model.rotors.moment_p(rotor, omega)
    tau_m = np.array([[np.dot(tau_b[i], vehicle.arm_axis_b[i]),
                       np.dot(tau_b[i], np.cross([0.0, 0.0, 1.0], vehicle.arm_axis_b[i])),
                       tau_b[i][2]] for i in range(4)])
    powers = model.rotors.power(rotor, thrust)
    mu = []
    for i in range(4):
        big = abs(rotor[i] + r)
        mu.append(abs(r) * vehicle.arm_length / (big * vehicle.blade_radius)
                  if thrust[i] > 0 and big > 0 else math.nan)
    reasons = []
    worst = max(abs(w) for w in rotor)
    if worst > vehicle.max_rotor_speed:
        reasons.append(f'needs |omega| = {worst:.1f} rad/s > max_rotor_speed '
                       f'{vehicle.max_rotor_speed:.1f} rad/s (weight beyond the motors)')
    for i in range(4):
        if thrust[i] > 0 and mu[i] > max_mu:
            reasons.append(f'rotor {i + 1} turns at {rotor[i]:.1f} rad/s with advance ratio '
                           f'{mu[i]:.2f} > {max_mu}: outside the rotor model')
    return HoverSolution(
        feasible=not reasons, reason='; '.join(reasons) if reasons else 'ok',
        failed_rotors=failed, rho=rho, tilt=tuple(vehicle.rotor_tilt), n=n,
        omega_body=omega, rotor_speeds=tuple(rotor), thrusts=tuple(thrust),
        tau_p=tuple(map(tuple, tau_m)), tau_p_body=tuple(map(tuple, tau_b)),
        rotor_powers=tuple(powers), power=float(sum(powers)), sigma=sigma,
        residual_max=float(np.max(np.abs(residuals))), advance_ratio=tuple(mu))
