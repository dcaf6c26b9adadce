"""Compilation of the BOSS inner loops with numba, cached on disk when possible."""

import numba

__all__ = ["jit"]


def jit(function):
    """``numba.njit(cache=True, nogil=True)``; without the disk cache if none.

    The first call in a process compiles the function (about a second per
    kernel), unless numba's on-disk cache already holds its machine code: the
    ``__pycache__`` next to this package, else (read-only install) the user's
    cache directory, or ``NUMBA_CACHE_DIR``. When no such directory is
    writable numba refuses to cache at decoration time; the kernels are then
    compiled in every process instead of failing the import. ``nogil``: the
    ensemble's threads run the kernels in parallel.
    """
    try:
        return numba.njit(cache=True, nogil=True)(function)
    except RuntimeError:  # no writable cache directory
        return numba.njit(nogil=True)(function)
