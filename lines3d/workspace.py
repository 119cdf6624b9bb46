"""Scratch arrays reused from one view to the next.

Each view of a 1M-face mesh fills tens of MB of per-vertex and per-face work arrays. Fresh
allocations that large come straight from the OS, and every page costs a fault when first written,
on every view (about a third of the per-view time at 1M faces, measured). :func:`scratch` hands out
the same uninitialized array again for the same owner (a mesh), name, shape and dtype. Arrays are
kept per thread, so concurrent extractions never share one, and are freed with their owner.

A scratch array is only valid until the next request of its name by the same thread: use it for
intermediate fields, never for anything returned to the user.
"""
from __future__ import annotations

import threading
import weakref

import numpy as np

_POOLS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
_LOCK = threading.Lock()


def scratch(owner, name, shape, dtype=np.float64) -> np.ndarray:
    """An uninitialized array of ``shape`` and ``dtype``, reused for the same (owner, name, thread)."""
    with _LOCK:
        pool = _POOLS.get(owner)
        if pool is None:
            pool = _POOLS[owner] = threading.local()
    arrays = pool.__dict__.setdefault("arrays", {})
    shape = tuple(int(s) for s in np.atleast_1d(shape))
    dtype = np.dtype(dtype)
    a = arrays.get(name)
    if a is None or a.shape != shape or a.dtype != dtype:
        a = arrays[name] = np.empty(shape, dtype)
    return a
