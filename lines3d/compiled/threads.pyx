# cython: language_level=3
"""How many threads the compiled parallel loops use (OpenMP: ``OMP_NUM_THREADS``, else the cores)."""
from openmp cimport omp_get_max_threads


def max_threads():
    """The number of OpenMP threads a parallel loop of :mod:`lines3d.compiled` runs on."""
    return omp_get_max_threads()
