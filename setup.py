"""Build the compiled kernels (lines3d/compiled/*.pyx) with Cython and OpenMP at install time.

Everything else about the package is in pyproject.toml; see docs/design.md for why Cython and
setuptools.
"""
import glob
import os
import sys

from Cython.Build import cythonize
from setuptools import Extension, setup

# OpenMP for the parallel loops; -O3 without -ffast-math or -march=native, and no fused multiply-adds,
# so every machine computes the same floating-point results as every other. Neither errno nor traps
# are read from the kernels: saying so lets GCC vectorize sqrt and selects without changing a value.
if sys.platform == "win32":
    compile_args, link_args = ["/O2", "/openmp"], []
elif sys.platform == "darwin":
    compile_args, link_args = ["-O3", "-Xpreprocessor", "-fopenmp", "-ffp-contract=off", "-fno-math-errno"], ["-lomp"]
else:
    compile_args = ["-O3", "-fopenmp", "-ffp-contract=off", "-fno-math-errno", "-fno-trapping-math"]
    link_args = ["-fopenmp"]

extensions = [
    Extension("lines3d.compiled." + os.path.splitext(os.path.basename(path))[0], [path],
              extra_compile_args=compile_args, extra_link_args=link_args)
    for path in sorted(glob.glob(os.path.join("lines3d", "compiled", "*.pyx")))
]

setup(ext_modules=cythonize(extensions, language_level=3, nthreads=os.cpu_count() or 1,
                            compiler_directives={"boundscheck": False, "wraparound": False,
                                                 "cdivision": True, "initializedcheck": False}))
