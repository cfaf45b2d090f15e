"""The one numba configuration of every compiled kernel (the time loops, the modal coefficients,
the terms beyond first order of both solvers).

:func:`jit` is ``njit(cache=True, nogil=True)`` with a kernel's own options: ``cache=True`` keeps
the machine code beside the kernel's module in ``__pycache__`` (or, where that is read-only, in
numba's user cache dir, ``~/.cache/numba``; ``NUMBA_CACHE_DIR`` overrides both), so that a new
process (a sweep's worker too) loads it instead of compiling. Where no cache folder is writable
numba refuses to cache, and the kernel is compiled in every process instead. Each kernel keeps
its options: fastmath flags change the order of floating-point operations, so its round-off.
"""

from numba import njit

#: Fastmath flags that let numba reassociate sums and contract a * b + c to a fused multiply-add
#: (so that dot products vectorize); NaN and infinities keep their meaning.
REASSOCIATE = frozenset({"reassoc", "contract"})


def jit(f=None, *, fastmath=None, inline=None):
    """``f`` compiled by numba (``nopython``, ``nogil``), cached on disk where a cache folder is
    writable.

    Parameters
    ----------
    f : callable, optional
        The function; without it, a decorator with these options.
    fastmath : set of str, optional
        numba's fastmath flags (e.g. :data:`REASSOCIATE`); default none (IEEE semantics).
    inline : {'always'}, optional
        Inline the function's numba IR where it is called (so that a constant argument there
        reaches every loop); default a call.

    Returns
    -------
    numba dispatcher (``.py_func`` is ``f``), or a decorator.
    """
    options = {"nogil": True}
    if fastmath:
        options["fastmath"] = set(fastmath)
    if inline is not None:
        options["inline"] = inline

    def compiled(f):
        try:
            return njit(cache=True, **options)(f)
        except RuntimeError:                # "cannot cache function ...: no locator available"
            return njit(**options)(f)

    return compiled if f is None else compiled(f)
