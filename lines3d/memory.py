"""Process memory tuning for programs that draw many views or meshes."""
import functools
import sys
import threading

#: glibc mallopt parameters
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3


def keep_freed_memory() -> bool:
    """Keep freed memory in this process instead of returning it to the kernel (glibc only).

    A drawing allocates and frees hundreds of MB of temporary arrays. By default glibc hands every
    block over 128 kB (up to 32 MB, adaptively) straight back to the kernel, so each new array faults
    in fresh pages. After this call blocks up to 32 MB (glibc's limit) come from the heap, which is no
    longer trimmed, so later views and meshes reuse pages the process already has. Where a page's first
    touch is slow (virtual machines that back guest memory lazily, like the benchmark machines) this
    cut the 1M-face CLI run's system time from 2.2-6.9 s to 1.6-1.8 s, and a 1M-face view from 234 to
    206 ms (268k: 76 to 64 ms). The cost: the process keeps its peak heap (about 3% more peak RSS at
    1M faces). The ``lines3d`` command calls it; it affects the whole process, so a library user
    opts in. Returns True if the settings were applied (False off Linux or without glibc).
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return False
    ok = mallopt(_M_MMAP_THRESHOLD, 32 * 1024 * 1024)
    ok &= mallopt(_M_TRIM_THRESHOLD, 2 ** 31 - 1)
    ok &= mallopt(_M_TOP_PAD, 64 * 1024 * 1024)
    return bool(ok)


@functools.cache
def _madvise_setter():
    """numpy's switch of its huge-page advice (returns the setting it replaces), or None."""
    try:
        from numpy._core.multiarray import _set_madvise_hugepage  # numpy >= 2
    except ImportError:
        try:
            from numpy.core.multiarray import _set_madvise_hugepage  # numpy 1.x
        except ImportError:
            return None
    return _set_madvise_hugepage


_LOCK = threading.Lock()
_depth = 0  # lines3d calls running with the advice off (any thread)
_saved = None  # the setting to restore when the last of them returns


def avoid_huge_pages() -> bool:
    """Stop numpy asking the kernel to back its large arrays with transparent huge pages, for the rest
    of the process (what ``NUMPY_MADVISE_HUGEPAGE=0`` does at numpy's import, applied at run time).

    numpy advises huge pages for every array of 4 MB or more. Where the kernel then compacts memory to
    find a free 2 MB page at the first touch (transparent huge pages with ``defrag = madvise``, as on the
    benchmark VMs), that first touch stalls: 256 MB of fresh memory took 0.08 to 5.5 s between runs
    minutes apart, against 0.12 to 0.23 s with small pages. lines3d's own entry points already run with
    the advice off (:func:`small_pages`); this turns it off for the caller's arrays too. The ``lines3d``
    command calls it. Like :func:`keep_freed_memory` it affects the whole process, so a library user
    opts in. Returns True if numpy's setting was changed (False on a numpy without it).
    """
    global _saved
    setter = _madvise_setter()
    if setter is None:
        return False
    with _LOCK:
        if _depth:
            _saved = False  # what the running calls restore
        else:
            setter(False)
    return True


def small_pages(fn):
    """Decorator: ``fn`` runs with numpy's huge-page advice off, then the caller's setting is restored
    (nested and concurrent calls included: the last to return restores it).

    lines3d's entry points (``load``, ``repair``, ``Mesh.curvature``, ``extract``) use it. Measured on
    the benchmark VM, 1M-face mesh: ``repair`` 5.2 s with numpy's advice, 0.94 s without (one process
    each); the CLI with the advice off for its whole run: cold 11.8 -> 9.7 s, cached 2.7 -> 2.3 s
    (medians of alternating runs). A view drawn after the first ones does not change (it touches no
    fresh pages: 180-188 against 177-185 ms at 1M). Only numpy's advice for the arrays allocated during
    the call changes."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        global _depth, _saved
        setter = _madvise_setter()
        if setter is None:
            return fn(*args, **kwargs)
        with _LOCK:
            if _depth == 0:
                _saved = setter(False)
            _depth += 1
        try:
            return fn(*args, **kwargs)
        finally:
            with _LOCK:
                _depth -= 1
                if _depth == 0:
                    setter(_saved)

    return wrapper
