"""Build the compiled kernels (lines3d/compiled/*.pyx) with Cython and OpenMP at install time.

Everything else about the package is in pyproject.toml; see docs/design.md for why Cython and
setuptools.
"""
import glob
import os
import sys

from Cython.Build import cythonize
from setuptools import Extension, setup

# OpenMP for the parallel loops; -O3 without -ffast-math or -march=native, so every machine computes
# the same floating-point results as every other, and as the tests' closed-form gates expect
if sys.platform == "win32":
    compile_args, link_args = ["/O2", "/openmp"], []
elif sys.platform == "darwin":
    compile_args, link_args = ["-O3", "-Xpreprocessor", "-fopenmp"], ["-lomp"]
else:
    compile_args, link_args = ["-O3", "-fopenmp"], ["-fopenmp"]

extensions = [
    Extension("lines3d.compiled." + os.path.splitext(os.path.basename(path))[0], [path],
              extra_compile_args=compile_args, extra_link_args=link_args)
    for path in sorted(glob.glob(os.path.join("lines3d", "compiled", "*.pyx")))
]

setup(ext_modules=cythonize(extensions, language_level=3, nthreads=os.cpu_count() or 1,
                            compiler_directives={"boundscheck": False, "wraparound": False,
                                                 "cdivision": True, "initializedcheck": False}))
