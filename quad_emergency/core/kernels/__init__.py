"""Compiled kernels: the one implementation of the hot formulas (numba ``@njit``).

Every formula evaluated in the closed loop at the simulator or controller rate lives here, as
a function over plain float64 arrays and floats, compiled with numba and cached on disk:

* :mod:`.params`: the vehicle packed into one float64 vector (named offsets).
* :mod:`.rotor`: eqs. (prop_f), (prop_tau), the reaction moment, eq. (motor_power), the
  inversion of eq. (prop_f) and the hub air speed.
* :mod:`.rigid_body`: eqs. (rot_motion), (trans_motion) with the motor lag; the RK4 step.
* :mod:`.frames`: rotation matrix, cross product and quaternion helpers over float tuples.
* :mod:`.motor`: the controllers' open-loop rotor-speed estimate (first-order motor lag).
* :mod:`.fault_tolerant`: the fault-tolerant law, eqs. (acc_des), (n_des), (reduced_atti),
  (balance_constraint_hover), with the gain-schedule lookup.
* :mod:`.nominal`: the nominal cascade of the intact vehicle and its thrust allocation.

The classes of :mod:`quad_emergency.core` keep their public API and call these functions; the
kernels call each other, so a compiled loop can run many steps without returning to Python.
``NUMBA_DISABLE_JIT=1`` runs the same code as plain Python (slow; for debugging and coverage).
"""
