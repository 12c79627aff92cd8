"""The one numba decorator of the package: compiled, cached on disk, IEEE arithmetic.

``fastmath`` stays off so that a compiled function gives the same floats as the same code run
by Python (``NUMBA_DISABLE_JIT=1``): no reassociation, no fused multiply-add contraction.
``error_model='numpy'``: a division by zero gives inf/nan as numpy does instead of raising.
"""

import numba

#: decorator for every kernel (``@njit``)
njit = numba.njit(cache=True, fastmath=False, error_model='numpy', nogil=True)
