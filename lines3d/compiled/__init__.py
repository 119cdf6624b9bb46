"""Compiled kernels, built at install (Cython, see docs/design.md): the bottom layer of lines3d, with
the array helpers their Python fronts share.

Each module here holds the loops of the Python module of the same name one layer up, which is the
front that validates, allocates and documents; the kernels take contiguous arrays and fill
preallocated outputs. Loops marked parallel run on OpenMP threads (``OMP_NUM_THREADS``); each
iteration writes only its own outputs, so results do not depend on the number of threads.
"""

import numpy as np


def float64(a):
    """``a`` as the C-contiguous float64 array the kernels take (a copy only where needed)."""
    return np.ascontiguousarray(a, dtype=np.float64)


def int64(a):
    """``a`` as the C-contiguous int64 array the kernels take (a copy only where needed)."""
    return np.ascontiguousarray(a, dtype=np.int64)


def flags(a):
    """A boolean array as the uint8 view the kernels take (numpy bools bind to no memoryview); a view
    of a contiguous bool array shares its memory, so a kernel's writes reach it."""
    return np.ascontiguousarray(a, dtype=np.bool_).view(np.uint8)


def column_box(P):
    """(lo, hi) per-column minima and maxima (d,) of the points P (k >= 1, d); one column at a time,
    as numpy's axis-0 reductions of a narrow array are about 8x slower (20 against 2.5 ms at 540k x 3)."""
    P = np.asarray(P)
    return (np.array([P[:, i].min() for i in range(P.shape[1])]),
            np.array([P[:, i].max() for i in range(P.shape[1])]))
