"""Lazy numba compilation of a module's kernels, shared by every module that has some.

A kernel module defines its kernels as plain Python functions and calls :func:`compile_kernels`
on first use: each named global is replaced, in place, by its numba dispatcher (``cache=True``, so
later processes load the machine code from disk, see :func:`_load_without_refresh`;
``error_model="numpy"``, so ``x / 0`` gives inf or nan, never ZeroDivisionError). Calls between
kernels go through the module globals, which keeps them cacheable. ``import lines3d`` therefore never
imports numba.

Kernels that use ``prange`` read it from their module's globals: define ``prange = range`` at module
level (plain Python) and list the kernel under ``parallel``; ``prange`` is rebound to numba's. A
parallel kernel is called from Python only; it runs serially when its first argument (the array it
loops over, or the mesh's) has fewer than ``PARALLEL_MIN_SIZE`` elements, because waking the thread
pool (10-20 us here) costs more than so few elements take (each iteration writes only its own outputs,
so both give the same result). Kernels listed under ``always_parallel`` have no serial build: their
work is not measured by their first argument (the rasterizer's includes the whole image).
"""
from __future__ import annotations

import contextlib
import functools
import itertools
import logging
import os
import threading
import types

_LOCK = threading.Lock()
#: Parallel kernels run serially below this many elements in their first argument: about where a
#: light loop (a few flops per element) breaks even with waking the pool, measured on 2 cores.
PARALLEL_MIN_SIZE = 20_000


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


def compile_kernels(namespace: dict, names, parallel=(), inline=(), always_parallel=()) -> dict:
    """Replace ``namespace[name]`` for each name in ``names`` by its numba compilation, once.

    parallel : names compiled with ``parallel=True`` (and a serial build for small inputs, unless also
    in ``always_parallel``); inline : names inlined into their callers. Returns ``namespace``.
    """
    with _LOCK:
        if namespace.get("_COMPILED"):
            return namespace
        if parallel:
            namespace["prange"] = _numba().prange
        for name in names:
            func = namespace[name]
            if name in always_parallel:
                namespace[name] = jit(func, parallel=True)
            elif name in parallel:
                namespace[name] = _BySize(jit(func, parallel=True), jit(_renamed(func, "_serial")))
            else:
                namespace[name] = jit(func, inline=name in inline)
        namespace["_COMPILED"] = True
    return namespace


def prepare():
    """Import numba and set up what loading a cached kernel needs first: its CPU target, its runtime
    (NRT, compiled on first use) and its thread pool. Safe from any thread (numba's locks guard each)."""
    _numba()
    from numba.core.registry import cpu_target
    from numba.core.runtime import rtsys
    from numba.np.ufunc.parallel import _launch_threads

    rtsys.initialize(cpu_target.target_context)
    _launch_threads()


def _numba():
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a dependency, but say so clearly
        raise ImportError("lines3d needs numba: pip install numba") from None
    return numba


def jit(func, parallel=False, inline=False):
    """numba's dispatcher of ``func`` with lines3d's options (cached, nogil, numpy error model)."""
    opts = {"inline": "always"} if inline else {}
    dispatcher = _numba().njit(cache=True, nogil=True, error_model="numpy", parallel=parallel, **opts)(func)
    _load_without_refresh(dispatcher)
    return dispatcher


#: False: load cached kernels through numba's own path (the tests compare the two).
QUICK_LOAD = True
#: Called (no arguments) once per process, before the first kernel that numba's disk cache does not
#: hold compiles: the first run after installing compiles every kernel it uses (about 40 s for the
#: built-in example here, with lines3d._ahead's helper process compiling on the other core; 66-70 s
#: without). The CLI shows it on its progress bar; it is also logged (logger ``"lines3d"``, INFO).
on_first_compile = None
_announced = False


#: Set in a thread that only loads cached kernels (lines3d._ahead.preload): a miss raises NotCached there
#: instead of compiling.
loading_only = threading.local()
#: Held by that thread while it loads a kernel or imports a module (it takes numba's, this module's or
#: the import system's locks meanwhile); lines3d.libigl_fit forks under it, so that no child starts
#: with one of those locks taken.
LOADING = threading.Lock()


class NotCached(Exception):
    """A kernel signature numba's disk cache does not hold, asked for by a loading-only thread."""


#: None, or called as ``on_load(py_func, argument types)`` on every kernel's first load attempt in
#: this process, hit or miss (lines3d._ahead.recording).
on_load = None


def _compiling():
    global _announced
    if _announced:
        return
    _announced = True
    logging.getLogger("lines3d").info("compiling numba kernels (the first run after installing; later runs "
                                      "load them from numba's disk cache)")
    from . import _ahead

    _ahead.start()
    if on_first_compile is not None:
        on_first_compile()


def _load_without_refresh(dispatcher):
    """Make ``dispatcher`` load its cached machine code without refreshing numba's target first.

    numba's ``Cache.load_overload`` calls ``target_context.refresh()`` before it reads a cache entry.
    The first refresh in a process imports and installs every lowering registry: numba.np.arraymath
    (which imports scipy.linalg to look for BLAS), numba.typed, the random generators and the rest.
    That takes 0.35-0.6 s, a fifth of a cached 1M-face CLI run, and only compilation uses them. Loaded
    code needs only numba's runtime (NRT, the allocator its arrays use) set up, so that is all this
    loader does first. A signature that is not in the cache still compiles through numba's pipeline,
    which refreshes the target itself. If numba's classes are not the ones this was written against,
    the dispatcher is left as it is.
    """
    cls = _quick_cache_class()
    if cls is not None and type(getattr(dispatcher, "_cache", None)) is cls.__base__:
        dispatcher._cache.__class__ = cls
        if type(getattr(dispatcher._cache, "_cache_file", None)) is cls.file_class.__base__:
            dispatcher._cache._cache_file.__class__ = cls.file_class


@functools.cache
def _quick_cache_class():
    """numba's FunctionCache with a load_overload that skips the target refresh (None if numba differs)."""
    try:
        from numba.core.caching import FunctionCache, IndexDataCacheFile
        from numba.core.runtime import rtsys
    except ImportError:  # pragma: no cover - another numba layout
        return None
    if not all(hasattr(FunctionCache, a) for a in ("_load_overload", "_guard_against_spurious_io_errors")) or \
            not all(hasattr(IndexDataCacheFile, a) for a in ("_load_index", "_save_index", "_save_data",
                                                            "_data_name")):
        return None  # pragma: no cover

    class QuickLoadCache(FunctionCache):
        file_class = _locked_file_class(IndexDataCacheFile)

        def load_overload(self, sig, target_context):
            if on_load is not None:
                on_load(self._py_func, sig)
            out = self._load(sig, target_context)
            if out is None and getattr(loading_only, "active", False):
                raise NotCached(sig)
            if out is None:  # not in the cache: numba compiles it next, unless the helper has
                _compiling()
                from ._ahead import helper_compiled

                if helper_compiled(self._py_func, sig):
                    out = self._load(sig, target_context)
            return out

        def _load(self, sig, target_context):
            if not QUICK_LOAD:
                return super().load_overload(sig, target_context)
            rtsys.initialize(target_context)
            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context)

    return QuickLoadCache


def _locked_file_class(base):
    """numba's IndexDataCacheFile, saving under a lock on its folder (POSIX), data file first.

    numba's own save reads the index, picks the first free data-file number, writes the index and
    then the data: two processes compiling other signatures of one kernel at once (lines3d._ahead's
    helper and its parent, or two first runs) can lose an index entry or overwrite each other's data
    file under an entry that names another signature. Under the lock each save sees the others', and
    a reader never finds an index entry whose data is not yet written.
    """

    class LockedIndexDataCacheFile(base):
        def save(self, key, data):
            with _folder_lock(self._cache_path):
                overloads = self._load_index()
                name = overloads.get(key)
                if name is None:
                    used = set(overloads.values())
                    name = next(n for n in map(self._data_name, itertools.count(1)) if n not in used)
                self._save_data(name, data)
                overloads[key] = name
                self._save_index(overloads)

    return LockedIndexDataCacheFile


@contextlib.contextmanager
def _folder_lock(folder):
    """An exclusive lock on ``folder`` (a file in it, which exists: numba made it before saving), between
    processes; a no-op where fcntl is missing."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    fd = os.open(os.path.join(folder, "lines3d-cache.lock"), os.O_CREAT | os.O_RDWR, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock
