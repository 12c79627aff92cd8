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
feasible if every running rotor stays inside the rotor model's validity (advance ratio below
:func:`max_advance_ratio`) and below ``max_rotor_speed``.

:func:`best_relaxed_hover` chooses rho online: the minimum of eq. (motor_power) over rho = 0
(opposite rotor off) and the rho > 0 for which the opposite rotor is valid.
"""

from dataclasses import dataclass, field
import math

import numpy as np
from scipy import optimize

from .dynamics import QuadrotorModel
from .memo import kept
from .vehicle import static_thrust_to_weight

#: Tolerated thrust error of eq. (prop_f) from reverse flow, see :func:`max_advance_ratio`.
DEFAULT_REVERSE_FLOW_TOLERANCE = 0.02


def reverse_flow_error(mu):
    """Return the relative thrust error of eq. (prop_f) at advance ratio ``mu`` [-].

    Eq. (prop_f) integrates the squared section speed ``(Omega rho_b + V sin psi)^2`` over the
    whole disc. On the retreating side the section speed is negative inboard of
    ``rho_b = mu R_b |sin psi|`` (reverse flow), where a real blade makes lift of the opposite
    sign but the formula counts it as positive. Averaged over the azimuth, the wrongly signed
    part is ``2 mu^3 / (9 pi)`` (in units of ``Omega^2 R^3``), counted once instead of minus
    once, against the total ``1/3 + mu^2 / 2``; so the error is
    ``(4 mu^3 / (9 pi)) / (1/3 + mu^2 / 2)``: 1.0 % at mu = 0.30, 3.9 % at 0.5, 17 % at 1.
    Valid for mu <= 1 (the reverse-flow circle inside the disc); beyond, the error only grows.
    """
    mu = abs(float(mu))
    return (4.0 * mu ** 3 / (9.0 * math.pi)) / (1.0 / 3.0 + mu * mu / 2.0)


def max_advance_ratio(tolerance=DEFAULT_REVERSE_FLOW_TOLERANCE):
    """Return the advance ratio at which :func:`reverse_flow_error` reaches ``tolerance``.

    This is the validity bound for running rotors in the trim: a rotor turning slowly in the
    freestream of the spinning body (the omega -> 0 artefact of conventions.md, where a rotor
    turning *backwards* relative to the air still "makes" thrust by eq. (prop_f)) has a large
    advance ratio and is rejected. The paper's own optimum (rho = 0, alpha = 0.4) runs R1/R3 at
    mu = 0.34, a 1.5 % error; the default tolerance of 2 % gives mu <= 0.385 and admits it.
    docs/model.md shows how the online choice of rho moves with the tolerance.
    """
    if not 0.0 < tolerance < 1.0:
        raise TrimInputError(f'reverse-flow tolerance must lie in (0, 1), got {tolerance!r}')
    return optimize.brentq(lambda mu: reverse_flow_error(mu) - tolerance, 1e-6, 1e3,
                           xtol=1e-12)


DEFAULT_MAX_ADVANCE_RATIO = max_advance_ratio()


class TrimInputError(ValueError):
    """The trim was asked something malformed (rotor number, rho, tilt)."""


class InfeasibleVehicle(ValueError):
    """The vehicle cannot hover on four rotors, or has no relaxed hover it must be ready for."""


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

    A solution is a frozen value of its arguments: the last ones asked for are kept (a
    campaign's runs, a scenario's start and the controller ask for the same hover of the same
    vehicle: about 1.2 ms a solve). Arguments that cannot be hashed (an unfrozen vehicle, list
    arguments) are solved each time; errors are never kept.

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
    return _solve_relaxed_hover(
        vehicle, tuple(failed_rotors), rho,
        tilt if tilt is None or isinstance(tilt, (int, float)) else tuple(tilt),
        guess if guess is None else tuple(guess), max_advance_ratio)


@kept()
def _solve_relaxed_hover(vehicle, failed_rotors, rho, tilt, guess, max_advance_ratio):
    """Solve :func:`solve_relaxed_hover` anew (its arguments, in order)."""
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
    eqs = _HoverEquations(model, adjacent, opposite, rho)
    speeds = eqs.speeds

    def residual(z):
        moment, weight_residual, _, _, _ = eqs.evaluate(*z)
        return [moment[0], moment[1], moment[2], weight_residual]

    starts = _initial_guesses(vehicle, model, adjacent, opposite, rho)
    if guess is not None:       # continuation: the neighbour's solution and two fallbacks
        starts = [guess] + starts[:2]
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


class _HoverEquations:
    """Eq. (rot_motion) at rest and eq. (weight_balance) for the rotor pattern of a failure.

    Rotor speeds follow eq. (add_constraints): the adjacent pair at ``omega_a`` (each in its
    spin direction), the opposite rotor at ``sqrt(rho) omega_a``, failed rotors at rest.
    """

    def __init__(self, model, adjacent, opposite, rho):
        self.model = model
        self.adjacent = adjacent
        self.opposite = opposite
        self.ratio = math.sqrt(rho) if opposite is not None else 0.0
        self.spin = model.vehicle.spin
        self.weight = model.vehicle.weight

    def speeds(self, w_a):
        """Return the four signed rotor speeds [rad/s] for adjacent-pair speed ``w_a``."""
        out = [0.0, 0.0, 0.0, 0.0]
        for i in self.adjacent:
            out[i] = self.spin[i] * w_a
        if self.opposite is not None and self.ratio > 0.0:
            out[self.opposite] = self.spin[self.opposite] * self.ratio * w_a
        return out

    def evaluate(self, p, q, r, w_a):
        """Return (I omega_dot [N m], thrust along n - m g [N], n, rotor speeds, thrusts).

        ``n = omega_b / |omega_b|`` (eq. (sigma)) with the sign that makes the thrust point
        along it; at rest (``omega_b = 0``) the thrust direction.
        """
        omega = (p, q, r)
        rotor = self.speeds(w_a)
        force, torque, thrust = self.model.rotors.wrench(rotor, omega)
        wdot = self.model.omega_dot(omega, rotor, (0.0,) * 4, torque)
        moment = self.model.inertia_total_b @ np.asarray(wdot)
        norm = math.sqrt(p * p + q * q + r * r)
        if norm < 1e-9:
            n = np.asarray(force) / max(float(np.linalg.norm(force)), 1e-300)
        else:
            n = np.array(omega) / norm
            if np.dot(force, n) < 0.0:
                n = -n
        return moment, float(np.dot(force, n)) - self.weight, n, rotor, thrust


@dataclass(frozen=True)
class FixedYawRatePoint:
    """Roll/pitch and weight balance at an imposed yaw rate (the yaw moment left free).

    The operating points of the spin-up from ordinary flight to the relaxed hover
    (``yaw_accel`` [rad/s^2] is what the unbalanced yaw moment does there); at the relaxed
    hover's own yaw rate ``yaw_accel = 0``.
    """

    omega_body: tuple      # (p, q, r) [rad/s]
    rotor_speeds: tuple    # [rad/s]
    thrusts: tuple         # [N]
    n: tuple               # spin axis [-; body FLU]
    yaw_accel: float       # r' [rad/s^2]
    residual_max: float    # of the three balanced equations [N m, N]


def solve_fixed_yaw_rate(vehicle, failed_rotors, yaw_rate, rho=0.0, guess=None, model=None):
    """Solve roll, pitch and weight balance with ``r = yaw_rate`` [rad/s] imposed.

    Unknowns ``(p, q, omega_a)``; the yaw moment is not balanced (its effect is returned as
    ``yaw_accel``). Used by the gain schedule of the spin-up (``control.linearize``).

    Parameters
    ----------
    guess : (p, q, omega_a), optional
        Newton start; default: level thrust shared by the running rotors.

    Returns
    -------
    FixedYawRatePoint or None
        None if Newton's method does not converge (residual > 1e-8).
    """
    adjacent, opposite = rotor_roles(failed_rotors)
    if adjacent is None:
        raise TrimInputError(f'rotors {list(failed_rotors)}: two adjacent rotors failed')
    model = model or QuadrotorModel(vehicle)
    eqs = _HoverEquations(model, adjacent, opposite, rho)
    r = float(yaw_rate)

    def residual(z):
        moment, weight_residual, _, _, _ = eqs.evaluate(z[0], z[1], r, z[2])
        return [moment[0], moment[1], weight_residual]

    if guess is None:
        a = adjacent[0]
        f_a = vehicle.weight / ((2.0 + eqs.ratio ** 2) * abs(vehicle.thrust_axis_b[a][2]))
        w0 = abs(model.rotors.speed_for_thrust(f_a, a, r, (r * vehicle.arm_length) ** 2))
        guess = (0.0, 0.0, w0 or 0.5 * vehicle.max_rotor_speed)
    sol = optimize.root(residual, np.asarray(guess, float), method='hybr',
                        options={'xtol': 1e-13})
    res = float(np.max(np.abs(residual(sol.x))))
    if res > 1e-8 or sol.x[2] <= 0.0:
        return None
    p, q, w_a = (float(v) for v in sol.x)
    moment, _, n, rotor, thrust = eqs.evaluate(p, q, r, w_a)
    yaw_accel = float(np.linalg.solve(model.inertia_total_b, moment)[2])
    return FixedYawRatePoint((p, q, r), tuple(float(w) for w in rotor),
                             tuple(float(f) for f in thrust), tuple(float(c) for c in n),
                             yaw_accel, res)


def _initial_guesses(vehicle, model, adjacent, opposite, rho):
    """Return starting points (p, q, r, omega_a) from the symmetric small-angle hover."""
    a = adjacent[0]
    tilt = abs(vehicle.rotor_tilt[a])
    share = 2.0 + (rho if opposite is not None else 0.0)
    f_a = vehicle.weight / (share * math.cos(tilt))
    # Yaw moment of the adjacent pair per unit thrust: tilt lever arm plus reaction moment.
    s_a = vehicle.spin[a]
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
    wdot = model.omega_dot(omega, rotor, (0.0,) * 4, torque)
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


def best_relaxed_hover(vehicle, failed_rotors=(4,), tilt=None, rho_max=2.0, grid=41,
                       max_advance_ratio=DEFAULT_MAX_ADVANCE_RATIO):
    """Return the minimum-power relaxed hover over rho for the given hardware tilt.

    Candidates are rho = 0 (the opposite rotor switched off) and every rho in (0, rho_max] at
    which the solution is feasible (all running rotors within the advance-ratio bound and the
    speed limit). A grid scan with continuation brackets the minimum, bounded Brent refines it.

    Parameters
    ----------
    vehicle : Vehicle
    failed_rotors : sequence of int
        1-based failed rotor(s). With two opposing rotors failed only rho = 0 exists.
    tilt : float or sequence of 4, optional
        Overrides the vehicle's rotor tilts [rad].
    rho_max : float
        Upper end of the search.
    grid : int
        Number of grid points in (0, rho_max].

    Returns
    -------
    HoverSolution
        The feasible solution of least power, or the rho = 0 result if nothing is feasible.
    """
    if tilt is not None:
        vehicle = vehicle.with_tilt(tilt)
    zero = solve_relaxed_hover(vehicle, failed_rotors, 0.0, max_advance_ratio=max_advance_ratio)
    _, opposite = rotor_roles(failed_rotors)
    if opposite is None:
        return zero
    solutions = []
    guess = None
    for rho in np.linspace(rho_max / grid, rho_max, grid):
        sol = solve_relaxed_hover(vehicle, failed_rotors, rho, guess=guess,
                                  max_advance_ratio=max_advance_ratio)
        if _continuable(vehicle, sol):
            guess = _guess_of(sol)
        elif guess is not None:
            break               # past the end of the solution branch
        solutions.append(sol)
    feasible = [s for s in solutions if s.feasible]
    if not feasible:
        return zero
    best = min(feasible, key=lambda s: s.power)
    step = rho_max / grid
    cache = {}

    def power(rho):
        sol = solve_relaxed_hover(vehicle, failed_rotors, rho, guess=_guess_of(best),
                                  max_advance_ratio=max_advance_ratio)
        cache[rho] = sol
        return sol.power if sol.feasible else best.power + 1e3

    res = optimize.minimize_scalar(power, bounds=(max(best.rho - step, 1e-9), best.rho + step),
                                   method='bounded', options={'xatol': 1e-6})
    refined = cache.get(res.x) or solve_relaxed_hover(vehicle, failed_rotors, res.x)
    if refined.feasible and refined.power < best.power:
        best = refined
    if zero.feasible and zero.power <= best.power:
        return zero
    return best


def _continuable(vehicle, sol):
    """Return True if ``sol`` converged within the speed limit (a safe continuation start)."""
    return bool(np.isfinite(sol.residual_max) and sol.residual_max <= 1e-9
                and max(abs(w) for w in sol.rotor_speeds) <= vehicle.max_rotor_speed)


def _guess_of(sol):
    """Return the Newton start (p, q, r, |omega_a|) of a solved hover."""
    w_a = max(abs(w) for w in sol.rotor_speeds)
    return (*sol.omega_body, w_a)


#: The paper's printed relaxed-hover cases (sec. III-C), rotor 4 failed.
PAPER_CASES = (
    dict(label='rho = 0, alpha = 0.4', tilt=0.4, rho=0.0, power=44.9,
         printed='P = 44.9 W, r = -95.47 rad/s, omega_1,3 = -499.2 rad/s, f_1,3 = 2.66 N'),
    dict(label='alpha = 0, best rho', tilt=0.0, rho=None, power=46.25,
         printed='P = 46.25 W'),
    dict(label='alpha = 0, rho = 0', tilt=0.0, rho=0.0, power=54.0, printed='P = 54 W'),
)


def power_sweep(vehicle, failed_rotors, tilts, rhos, max_advance_ratio=DEFAULT_MAX_ADVANCE_RATIO):
    """Return total hover power [W] over a (tilt, rho) grid, NaN where no valid hover exists.

    Parameters
    ----------
    tilts : sequence of float
        Tilt magnitudes alpha [rad] (pattern [a, -a, a, -a]).
    rhos : sequence of float
        Values of rho (eq. (add_constraints)); continuation runs along rho for each tilt.

    Returns
    -------
    power : ndarray (len(tilts), len(rhos))
        Power of the feasible solutions, NaN elsewhere.
    raw : ndarray (len(tilts), len(rhos))
        Power of every converged solution, also those outside the rotor-model bound
        (to show the omega -> 0 artefact), NaN where Newton found none.
    """
    power = np.full((len(tilts), len(rhos)), np.nan)
    raw = np.full_like(power, np.nan)
    for i, tilt in enumerate(tilts):
        tilted = vehicle.with_tilt(float(tilt))
        guess = None
        for j, rho in enumerate(rhos):
            sol = solve_relaxed_hover(tilted, failed_rotors, float(rho), guess=guess,
                                      max_advance_ratio=max_advance_ratio)
            if np.isfinite(sol.residual_max) and sol.residual_max <= 1e-9:
                raw[i, j] = sol.power
            guess = _guess_of(sol) if rho > 0 and _continuable(tilted, sol) else None
            if np.isfinite(raw[i, j]) and sol.feasible:
                power[i, j] = sol.power
    return power, raw


#: Scalar vehicle parameters the sensitivity analysis perturbs.
SENSITIVITY_PARAMETERS = ('mass', 'arm_length', 'yaw_drag', 'reaction_torque_coefficient',
                          'blade_chord', 'lift_coefficient', 'blade_radius', 'air_density')


def sensitivity(vehicle, failed_rotors=(4,), rho=0.0, parameters=SENSITIVITY_PARAMETERS,
                rel_step=0.01):
    """Return the elasticities d ln(y) / d ln(parameter) of the hover's power and yaw rate.

    The paper names sensitivity analysis as future work. Each parameter is scaled by
    ``1 +/- rel_step`` (central differences); ``yaw_drag`` moves ``rotational_drag[2]`` with it.

    Returns
    -------
    dict
        ``{parameter: {'power': e_P, 'yaw_rate': e_r, 'rotor_speed': e_w}}``; an elasticity of
        0.5 means +1 % in the parameter gives +0.5 % in the quantity.
    """
    from dataclasses import replace
    base = solve_relaxed_hover(vehicle, failed_rotors, rho)
    if not np.isfinite(base.power):
        raise TrimInputError(f'no relaxed hover to differentiate: {base.reason}')
    guess = _guess_of(base)
    out = {}
    for name in parameters:
        values = []
        for sign in (1.0, -1.0):
            scaled = getattr(vehicle, name) * (1.0 + sign * rel_step)
            changes = {name: scaled}
            if name == 'yaw_drag':
                kd = vehicle.rotational_drag
                changes['rotational_drag'] = (kd[0], kd[1], scaled)
            sol = solve_relaxed_hover(replace(vehicle, **changes), failed_rotors, rho,
                                      guess=guess)
            values.append((sol.power, sol.omega_body[2], max(abs(w) for w in sol.rotor_speeds)))
        (p_hi, r_hi, w_hi), (p_lo, r_lo, w_lo) = values
        span = math.log((1.0 + rel_step) / (1.0 - rel_step))
        out[name] = {'power': math.log(p_hi / p_lo) / span,
                     'yaw_rate': math.log(r_hi / r_lo) / span,
                     'rotor_speed': math.log(w_hi / w_lo) / span}
    return out


@kept()
def nominal_hover_speeds(vehicle):
    """Return the signed rotor speeds [rad/s] of the level 4-rotor hover (r = 0, no wind).

    Solves ``f_z = m g`` and zero body moments (eq. (rot_motion) at rest) for the four speeds
    with MINPACK, starting from equal thrusts (the last vehicles' speeds are kept: a tuple).

    Raises
    ------
    InfeasibleVehicle
        If no hover is found or the horizontal force does not vanish (asymmetric tilts).
    """
    rotors = QuadrotorModel(vehicle).rotors
    f0 = vehicle.weight / float(np.sum(vehicle.thrust_axis_b[:, 2]))
    w0 = [rotors.speed_for_thrust(f0, i, 0.0) for i in range(4)]
    spin = vehicle.spin

    def residual(z):
        speeds = [spin[i] * abs(z[i]) for i in range(4)]
        force, torque, _ = rotors.wrench(speeds, (0.0, 0.0, 0.0))
        return [force[2] - vehicle.weight, torque[0], torque[1], torque[2]]

    sol = optimize.root(residual, np.abs(w0), method='hybr', options={'xtol': 1e-13})
    speeds = tuple(float(spin[i] * abs(sol.x[i])) for i in range(4))
    force, torque, _ = rotors.wrench(speeds, (0.0, 0.0, 0.0))
    res = max(abs(force[0]), abs(force[1]), abs(force[2] - vehicle.weight), *map(abs, torque))
    if not sol.success or res > 1e-8 * vehicle.weight:
        raise InfeasibleVehicle(f'no level 4-rotor hover for this vehicle (residual {res:.2e} N '
                                f'or N m; asymmetric rotor tilts leave a horizontal force)')
    return speeds


def check_hover_capability(vehicle, failures=(), rho=0.0, where='vehicle'):
    """Check that ``vehicle`` hovers on four rotors and after each failure in ``failures``.

    Parameters
    ----------
    vehicle : Vehicle
    failures : iterable of sequences of int
        1-based failed rotor sets (e.g. ``[(1,), (2,), (3,), (4,)]``, what a controller builds
        gain schedules for) whose relaxed hover must be feasible.
    rho : float
        eq. (add_constraints) of those relaxed hovers (the controller's trim).
    where : str
        Prefix of the message (e.g. the vehicle file).

    Raises
    ------
    InfeasibleVehicle
        Naming the first failure without a feasible relaxed hover and why (speed limit,
        advance ratio of the tilted rotors, no convergence), or the four-rotor hover's speed.
    TrimInputError
        For a malformed rotor set or rho.
    """
    speeds = nominal_hover_speeds(vehicle)
    needed = max(abs(w) for w in speeds)
    if needed > vehicle.max_rotor_speed:
        raise InfeasibleVehicle(
            f'{where}: no hover even on four rotors: mass {vehicle.mass:g} kg needs '
            f'{needed:.1f} rad/s > max_rotor_speed {vehicle.max_rotor_speed:g} rad/s (static '
            f'thrust-to-weight {static_thrust_to_weight(vehicle):.2f})')
    for failed in failures:
        sol = solve_relaxed_hover(vehicle, failed, rho)
        if not sol.feasible:
            raise InfeasibleVehicle(
                f'{where}: no relaxed hover with rotor(s) {list(failed)} failed (mass '
                f'{vehicle.mass:g} kg, tilt {list(sol.tilt)} rad, rho = {rho:g}): {sol.reason}')
