"""Compiled kernels, built at install (Cython, see docs/design.md): the bottom layer of lines3d.

Each module here holds the loops of the Python module of the same name one layer up, which is the
front that validates, allocates and documents; the kernels take contiguous arrays and fill
preallocated outputs. Loops marked parallel run on OpenMP threads (``OMP_NUM_THREADS``); each
iteration writes only its own outputs, so results do not depend on the number of threads.
"""
