"""Process memory tuning for programs that draw many views or meshes."""
import sys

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


def avoid_huge_pages() -> bool:
    """Stop numpy asking the kernel to back its large arrays with transparent huge pages, for the rest
    of the process (what ``NUMPY_MADVISE_HUGEPAGE=0`` does at numpy's import, applied at run time).

    numpy advises huge pages for every array of 4 MB or more. Where the kernel then compacts memory to
    find a free 2 MB page at the first touch (transparent huge pages with ``defrag = madvise``, as on the
    benchmark VMs), that first touch stalls: 256 MB of fresh memory took 0.08 to 5.5 s between runs
    minutes apart, against 0.11 to 0.23 s with small pages. The ``lines3d`` command calls it (1M-face
    run, medians of alternating runs: cold 11.8 -> 9.7 s, cached 2.71 -> 2.27 s, system time 2.6 ->
    0.7 s). In the API, a cold 1M ``load`` took 3.97 -> 1.91 s and ``Mesh.curvature`` 12.4 -> 8.7 s with
    the advice off. A view drawn after the first ones did not change with :func:`keep_freed_memory`
    (180-188 against 177-185 ms at 1M); without it, a view's fresh arrays may fault in faster as huge
    pages, and whether the mesh's fields on small pages slow later views (TLB) was within this machine's
    noise (A/Bs of 1.05x). Like :func:`keep_freed_memory` it affects the whole process, so a library user
    opts in. Returns True if numpy's setting was changed (False on a numpy without it).
    """
    try:
        from numpy._core.multiarray import _set_madvise_hugepage  # numpy >= 2
    except ImportError:
        try:
            from numpy.core.multiarray import _set_madvise_hugepage  # numpy 1.x
        except ImportError:
            return False
    _set_madvise_hugepage(False)
    return True
