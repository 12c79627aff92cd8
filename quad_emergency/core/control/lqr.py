"""LQR design of the reduced-attitude loop (paper sec. III-B, V) with python-control.

Two design models (see docs/control.md):

* ``thrust_lag = False`` (the paper's): ``zeta' = A zeta + B u``, u = commanded thrust
  deviations, motors assumed instantaneous and the rotor reaction ``I_p omega_i'`` dropped.
* ``thrust_lag = True``: the realised thrust deviations ``phi`` are states,
  ``phi' = (u - phi) / T_m``, and the reaction term enters through ``E``
  (:meth:`ReducedAttitudeModel.with_thrust_lag`).

Weights on (p, q) and (n_x, n_y) are given in the role frame (failed rotor on -y, as rotor 4 in
the paper) and rotated into body axes, so ``Q = diag(10, 1, 20, 20)`` means for every failed
rotor what the paper means for rotor 4.
"""

from dataclasses import dataclass

import control
import numpy as np
from scipy.linalg import expm

from .linearize import ControlDesignError

#: Below this weight fraction the second input is dropped from the design.
MIN_INPUT_FRACTION = 1e-3


@dataclass(frozen=True)
class LqrDesign:
    """Gain and closed loop of one design.

    k : (2, n) gain, ``u = -k x`` (second row zero when u2 is not used) [N per state unit]
    poles : closed-loop eigenvalues of the design model [1/s]
    riccati : solution S of the algebraic Riccati equation
    a, b, q, r : the design model and weights actually used (b, r restricted to the inputs used)
    inputs : number of inputs used (1 or 2)
    """

    k: np.ndarray
    poles: np.ndarray
    riccati: np.ndarray
    a: np.ndarray
    b: np.ndarray
    q: np.ndarray
    r: np.ndarray
    inputs: int


def weight_matrix(preset, roles, thrust_lag=None):
    """Return Q in body axes: ``preset.q`` (role frame) rotated, plus the lag weights."""
    lag = preset.thrust_lag if thrust_lag is None else thrust_lag
    t = roles.role_rotation()
    q = np.zeros((6, 6) if lag else (4, 4))
    q[:2, :2] = t.T @ np.diag(preset.q[:2]) @ t
    q[2:4, 2:4] = t.T @ np.diag(preset.q[2:4]) @ t
    if lag:
        q[4:, 4:] = np.diag(preset.q_lag)
    return q


def design(model, roles, preset, motor_time_constant, u2_weight=None):
    """Return the :class:`LqrDesign` for a linearisation and a preset.

    Parameters
    ----------
    model : ReducedAttitudeModel
    roles : FailureRoles
    preset : LqrPreset
    motor_time_constant : float
        T_m [s] for the thrust-lag design model.
    u2_weight : float or None
        R weight of u2 [1/N^2]; None or ``inf`` drops u2 (single input u1, R = r[0]).

    Raises
    ------
    ControlDesignError
        If the pair (A, B) is not stabilisable or the Riccati solver fails.
    """
    if preset.thrust_lag:
        a, b = model.with_thrust_lag(motor_time_constant)
    else:
        a, b = model.a, model.b
    q = weight_matrix(preset, roles)
    two = u2_weight is not None and np.isfinite(u2_weight) and roles.opposite is not None
    if two:
        b_used = b
        r = np.diag([preset.r[0], float(u2_weight)])
    else:
        b_used = b[:, :1]
        r = np.array([[preset.r[0]]])
    try:
        k, s, poles = control.lqr(a, b_used, q, r)
    except Exception as exc:  # noqa: BLE001 - python-control raises several types
        raise ControlDesignError(f'LQR failed at r = {model.trim.r:.2f} rad/s: {exc}') from None
    k_full = np.zeros((2, a.shape[0]))
    k_full[:k.shape[0], :] = np.asarray(k)
    return LqrDesign(k=k_full, poles=np.asarray(poles), riccati=np.asarray(s), a=a,
                     b=b_used, q=q, r=r, inputs=2 if two else 1)


def riccati_residual(dsg):
    """Return max |A^T S + S A - S B R^-1 B^T S + Q| of a design (0 for an exact solution)."""
    a, b, q, r, s = dsg.a, dsg.b, dsg.q, dsg.r, dsg.riccati
    res = a.T @ s + s @ a - s @ b @ np.linalg.solve(r, b.T @ s) + q
    return float(np.max(np.abs(res)))


def closed_loop_poles(a, b, k):
    """Return the eigenvalues of ``a - b k`` (``k`` may have more rows than ``b`` columns)."""
    return np.linalg.eigvals(a - b @ k[:b.shape[1], :])


def sampled_poles(a, b, k, dt):
    """Return the equivalent continuous poles ``log(z) / dt`` of the loop sampled with ZOH.

    The plant ``(a, b)`` is discretised exactly over ``dt`` [s] with the input held, and the
    state feedback ``u[n] = -k x[n]`` is applied at the samples.
    """
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a
    big[:n, n:] = b
    phi = expm(big * dt)
    ad, bd = phi[:n, :n], phi[:n, n:]
    z = np.linalg.eigvals(ad - bd @ k[:m, :])
    return np.log(z.astype(complex)) / dt
