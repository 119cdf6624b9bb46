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
