# cython: language_level=3
"""Thread count for the compiled parallel loops: ``prange(n, num_threads=threads_for(n))``.

Below PARALLEL_MIN_SIZE iterations a loop runs on one thread: waking the OpenMP team (10-20 us on
2 cores) costs more than so few light iterations take. Each parallel iteration writes only its own
outputs, so the result is the same on any number of threads."""
from openmp cimport omp_get_max_threads

cdef enum:
    PARALLEL_MIN_SIZE = 20000

cdef inline int threads_for(Py_ssize_t n) noexcept nogil:
    return omp_get_max_threads() if n >= PARALLEL_MIN_SIZE else 1
