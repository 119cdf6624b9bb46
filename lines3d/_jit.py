"""Lazy numba compilation of a module's kernels, shared by every module that has some.

A kernel module defines its kernels as plain Python functions and calls :func:`compile_kernels`
on first use: each named global is replaced, in place, by its numba dispatcher (``cache=True``, so
later processes load the machine code from disk; ``error_model="numpy"``, so ``x / 0`` gives inf or
nan, never ZeroDivisionError). Calls between kernels go through the module globals, which keeps
them cacheable. ``import lines3d`` therefore never imports numba.

Kernels that use ``prange`` read it from their module's globals: define ``prange = range`` at module
level (plain Python) and list the kernel under ``parallel``; ``prange`` is rebound to numba's. A
parallel kernel is called from Python only; it runs serially when its first argument (the array it
loops over, or the mesh's) has fewer than ``PARALLEL_MIN_SIZE`` elements, because waking the thread pool costs more than small meshes
take (each iteration writes only its own outputs, so both give the same result).
"""
from __future__ import annotations

import threading
import types

_LOCK = threading.Lock()
#: Parallel kernels run serially below this many elements in their first argument.
PARALLEL_MIN_SIZE = 200_000


class _BySize:
    """Calls the parallel or the serial compilation of one kernel, by the size of its first argument."""

    def __init__(self, parallel, serial):
        self.parallel, self.serial = parallel, serial

    def __call__(self, *args):
        return (self.parallel if args[0].size >= PARALLEL_MIN_SIZE else self.serial)(*args)


def _renamed(func, suffix):
    """A copy of ``func`` under another qualified name: numba's disk cache is keyed by the name and
    the signature, not the compile flags, so the serial and parallel builds need their own."""
    copy = types.FunctionType(func.__code__, func.__globals__, func.__name__ + suffix, func.__defaults__,
                              func.__closure__)
    copy.__qualname__ = func.__qualname__ + suffix
    copy.__module__ = func.__module__
    return copy


def compile_kernels(namespace: dict, names, parallel=(), inline=()) -> dict:
    """Replace ``namespace[name]`` for each name in ``names`` by its numba compilation, once.

    parallel : names compiled with ``parallel=True``; inline : names inlined into their callers.
    Returns ``namespace``.
    """
    with _LOCK:
        if namespace.get("_COMPILED"):
            return namespace
        try:
            import numba
        except ImportError:  # pragma: no cover - numba is a dependency, but say so clearly
            raise ImportError("lines3d needs numba: pip install numba") from None
        if parallel:
            namespace["prange"] = numba.prange
        for name in names:
            opts = {"inline": "always"} if name in inline else {}
            jit = numba.njit(cache=True, nogil=True, error_model="numpy", **opts)
            if name in parallel:
                par = numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)
                namespace[name] = _BySize(par(namespace[name]), jit(_renamed(namespace[name], "_serial")))
            else:
                namespace[name] = jit(namespace[name])
        namespace["_COMPILED"] = True
    return namespace
