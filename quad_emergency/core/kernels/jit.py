"""The one numba decorator of the package: compiled, cached on disk, IEEE arithmetic.

``fastmath`` stays off so that a compiled function gives the same floats as the same code run
by Python (``NUMBA_DISABLE_JIT=1``): no reassociation, no fused multiply-add contraction.
``error_model='numpy'``: a division by zero gives inf/nan as numpy does instead of raising.

:func:`c_view` is the kernels' ``reshape`` of a contiguous vector without the runtime helper
that compiled ``reshape`` calls; :func:`borrow` is an argument array without its reference
count (the hot loops' views and inlined calls otherwise pay an atomic count per use).

The disk cache is keyed on the source of every kernel module (:func:`cache_dir`): numba keys
each function's cache on its own file only, so a caller that inlines or calls a kernel of
another file would otherwise keep its old compiled code after that file changed.
"""

import glob
import hashlib
import os
import shutil

import numba
from numba.core import cgutils, types
from numba.core.imputils import impl_ret_borrowed, impl_ret_untracked
from numba.extending import intrinsic, overload
from numba.np.arrayobj import make_array, populate_array

_KERNELS = os.path.dirname(os.path.abspath(__file__))
_PREFIX = 'numba-'


def source_key(folder=_KERNELS):
    """Return a short hex digest of the numba version and every ``*.py`` file in ``folder``."""
    digest = hashlib.sha256(numba.__version__.encode())
    for path in sorted(glob.glob(os.path.join(folder, '*.py'))):
        digest.update(os.path.basename(path).encode())
        with open(path, 'rb') as f:
            digest.update(f.read())
    return digest.hexdigest()[:16]


def cache_dir(folder=_KERNELS, base=None):
    """Return the numba cache folder of the kernels in ``folder`` as they are now.

    ``base``: the user's ``NUMBA_CACHE_DIR`` if set, else ``folder/__pycache__``; below it one
    folder per :func:`source_key`, so any change of any kernel file compiles everything anew.
    """
    base = base or os.environ.get('NUMBA_CACHE_DIR') or os.path.join(folder, '__pycache__')
    return os.path.join(base, _PREFIX + source_key(folder))


def _use_source_keyed_cache():
    """Point numba's cache at :func:`cache_dir`; drop the in-tree caches of older sources
    (and numba's own per-file cache files there, from before this keying).

    If the folder cannot be written, numba falls back to its own locators (in-tree, then the
    user-wide cache).
    """
    current = cache_dir()
    numba.config.CACHE_DIR = current
    if os.environ.get('NUMBA_CACHE_DIR'):
        return
    pycache = os.path.dirname(current)
    for stale in glob.glob(os.path.join(pycache, _PREFIX + '*')):
        if stale != current:
            shutil.rmtree(stale, ignore_errors=True)
    for stale in glob.glob(os.path.join(pycache, '*.nb[ci]')):   # numba's own in-tree files
        try:
            os.remove(stale)
        except OSError:
            pass


_use_source_keyed_cache()

#: decorator for every kernel (``@njit``)
njit = numba.njit(cache=True, fastmath=False, error_model='numpy', nogil=True)
#: the same, inlined into its callers in numba's IR (small kernels called in hot loops)
njit_inline = numba.njit(cache=True, fastmath=False, error_model='numpy', nogil=True,
                         inline='always')


def c_view(flat, shape):
    """Return the C-ordered view of shape ``shape`` (tuple of ints) of the 1-d array ``flat``.

    ``flat`` must be contiguous with exactly ``prod(shape)`` elements (not checked when
    compiled). Python: ``flat.reshape(shape)``; compiled: a view built in place (compiled
    ``reshape`` calls a runtime helper, about 50 ns, where this costs about 1 ns).
    """
    return flat.reshape(shape)


@intrinsic
def _c_view(typingctx, flat, shape):
    """Build the view of :func:`c_view` (``flat``: 1-d C array, ``shape``: UniTuple of intp)."""
    if not (isinstance(flat, types.Array) and flat.ndim == 1 and flat.layout == 'C'
            and isinstance(shape, types.UniTuple) and shape.dtype == types.intp):
        return None
    ret = flat.copy(ndim=len(shape), layout='C')

    def codegen(context, builder, sig, args):
        src = make_array(sig.args[0])(context, builder, args[0])
        dst = make_array(sig.return_type)(context, builder)
        dims = cgutils.unpack_tuple(builder, args[1])
        strides = []
        step = src.itemsize
        for d in reversed(dims):
            strides.insert(0, step)
            step = builder.mul(step, d)
        populate_array(dst, data=src.data, shape=dims, strides=strides, itemsize=src.itemsize,
                       meminfo=src.meminfo, parent=src.parent)
        return impl_ret_borrowed(context, builder, sig.return_type, dst._getvalue())
    return ret(flat, shape), codegen


@overload(c_view, jit_options={'cache': True})
def _c_view_overload(flat, shape):
    if isinstance(flat, types.Array) and flat.layout == 'C' and flat.ndim == 1:
        return lambda flat, shape: _c_view(flat, shape)
    return None


def borrow(array):
    """Return ``array`` itself; compiled: the same view with no reference count.

    Numba counts references to an array's memory on every view it makes (a slice, an
    argument of an inlined kernel) and prunes the counting only in straight-line code: in
    the closed loop's branches it was 39 % of the compiled time (perf, 2026-12-22), an atomic
    add and subtract per view. A borrowed array carries no owner (its meminfo is NULL, as
    for memory numba did not allocate), so the counts compile away. Only for arrays that
    outlive every use of the borrowed view: a kernel's arguments (the caller holds them for
    the call); never a view that is returned or stored.
    """
    return array


@intrinsic
def _borrow(typingctx, array):
    """Build :func:`borrow`'s view: the same data, shape and strides, meminfo and parent NULL."""
    if not isinstance(array, types.Array):
        return None

    def codegen(context, builder, sig, args):
        src = make_array(sig.args[0])(context, builder, args[0])
        dst = make_array(sig.return_type)(context, builder)
        populate_array(dst, data=src.data, shape=src.shape, strides=src.strides,
                       itemsize=src.itemsize, meminfo=None, parent=None)
        return impl_ret_untracked(context, builder, sig.return_type, dst._getvalue())
    return array(array), codegen


@overload(borrow, jit_options={'cache': True})
def _borrow_overload(array):
    if isinstance(array, types.Array):
        return lambda array: _borrow(array)
    return None
