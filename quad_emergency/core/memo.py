"""Keep the results of pure functions of frozen values (trims, detector designs).

A campaign builds the same vehicle's simulator, controller and detector for every run; their
set-up solves the same trims and designs the same filters each time. :func:`kept` keeps the
last results of a function whose result depends on its arguments alone and is never changed
by a caller (frozen dataclasses, tuples, arrays nobody writes).
"""

import functools


def kept(maxsize=64):
    """Decorate a pure function: keep its last ``maxsize`` results, keyed on the arguments.

    Arguments that cannot be hashed (an unfrozen object, a list) are computed each call;
    exceptions are never kept. Keyword arguments are not accepted (one key per call).
    """
    def decorate(function):
        cached = functools.lru_cache(maxsize=maxsize)(function)

        @functools.wraps(function)
        def call(*args):
            try:
                hash(args)
            except TypeError:
                return function(*args)
            return cached(*args)
        call.cache_clear = cached.cache_clear
        return call
    return decorate
