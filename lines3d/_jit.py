"""Lazy numba compilation of a module's kernels, shared by every module that has some.

A kernel module defines its kernels as plain Python functions and calls :func:`compile_kernels`
on first use: each named global is replaced, in place, by its numba dispatcher (``cache=True``, so
later processes load the machine code from disk; ``error_model="numpy"``, so ``x / 0`` gives inf or
nan, never ZeroDivisionError). Calls between kernels go through the module globals, which keeps
them cacheable. ``import lines3d`` therefore never imports numba.

Kernels that use ``prange`` read it from their module's globals: define ``prange = range`` at module
level (plain Python) and list the kernel under ``parallel``; ``prange`` is rebound to numba's.
"""
from __future__ import annotations

import threading

_LOCK = threading.Lock()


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
            if name in parallel:
                opts["parallel"] = True
            namespace[name] = numba.njit(cache=True, nogil=True, error_model="numpy", **opts)(namespace[name])
        namespace["_COMPILED"] = True
    return namespace
