"""The first compile of the kernels, on both cores: a helper process compiles ahead of this one.

numba compiles under one lock, so the first run after installing spent about a minute compiling on
one core while the other idled. On its first cache miss (:func:`lines3d._jit._compiling`) a process
starts one helper process (this module's ``_serve``, on this process's copy of lines3d). The helper
compiles the jobs of ``kernel_jobs.txt`` (a kernel and its argument types, in the order lines3d's
drawings first call them) from the last backwards, while this process compiles what it needs in its
own order, from the first.

A job is claimed by creating the file named by its index in a folder both processes share
(``O_EXCL``), so each job is compiled by one of them. When this process needs a job the helper has
claimed, it waits for the helper's ``done`` line and loads the result from numba's disk cache. numba's
cache files are written under a lock (:func:`lines3d._jit._locked_file_class`), so a kernel that two
jobs call is safely compiled by both. The jobs only save time: a job missing from the list, or one the
helper fails or dies in, is compiled here as before. kernel_jobs.txt is recorded from drawings
(``python -m lines3d._ahead --record``); tests/test_ahead.py fails when a drawing calls a kernel with
types it does not list.

The same list serves later runs: :func:`preload` loads its jobs from numba's cache in a background
thread (the lines3d command does so while it reads and repairs a large mesh), compiling none.

The helper exits when every job is claimed, when :func:`stop` is called (at exit) and when its
parent is gone, and removes the claims folder (a job claimed after that is compiled by its
claimant). It runs on POSIX only; ``LINES3D_COMPILE_AHEAD=0`` turns it off, and with
``LINES3D_DEBUG`` set its errors go to this process's stderr.
"""
from __future__ import annotations

import atexit
import contextlib
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time

#: Each kernel module's function that replaces its kernels by numba dispatchers.
TRIGGERS = {"lines3d.meshkernels": "compiled", "lines3d.curvature": "_compile",
            "lines3d.visibility": "_kernels", "lines3d.plot": "_compiled"}
JOBS_FILE = os.path.join(os.path.dirname(__file__), "kernel_jobs.txt")
#: A claimed job not done after this long (s) is compiled here: the helper is stuck.
JOB_TIMEOUT = 300.0

_helper = None  # the running helper: a _Helper, or None
_in_helper = False  # True in the helper process itself


def job_key(py_func, sig) -> str:
    """A job's line in kernel_jobs.txt: ``module:qualname<TAB>repr(argument types)``."""
    return f"{py_func.__module__}:{py_func.__qualname__}\t{tuple(sig)!r}"


def read_jobs(path=JOBS_FILE) -> list:
    try:
        with open(path, encoding="utf-8") as f:
            return [line.rstrip("\n") for line in f if line.strip() and not line.startswith("#")]
    except OSError:
        return []


class _Helper:
    """The helper process and the claims folder this process shares with it."""

    def __init__(self, jobs, jobs_file):
        self.index = {key: i for i, key in enumerate(jobs)}
        self.folder = tempfile.mkdtemp(prefix="lines3d-compile-")
        self.done, self.failed = set(), set()
        self.owner = os.getpid()  # a forked child must not read the helper's answers
        # this process's lines3d, whatever the helper's working directory and sys.path would find first
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        code = f"import sys; sys.path.insert(0, {root!r}); from lines3d import _ahead; _ahead._main(sys.argv[1:])"
        self.proc = subprocess.Popen([sys.executable, "-c", code, self.folder, str(os.getpid()), jobs_file],
                                     stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=None if os.environ.get("LINES3D_DEBUG") else subprocess.DEVNULL,
                                     env={**os.environ, "PYTHONWARNINGS": "ignore"})
        self._buffer = b""

    def wait(self, i) -> bool:
        """Wait for the helper to finish job ``i``: True if it did, False if it failed, died or stalled."""
        deadline = time.monotonic() + JOB_TIMEOUT
        while i not in self.done:
            left = deadline - time.monotonic()
            if i in self.failed or left <= 0 or not self._read(left):
                return False
        return True

    def _read(self, timeout) -> bool:
        """Read the helper's next lines into ``done``; False at its end or on timeout."""
        out = self.proc.stdout
        if not select.select([out], [], [], timeout)[0]:
            return False
        chunk = os.read(out.fileno(), 65536)
        if not chunk:
            return False
        self._buffer += chunk
        *lines, self._buffer = self._buffer.split(b"\n")
        for line in lines:
            word, _, i = line.partition(b" ")
            if word in (b"done", b"failed"):
                (self.done if word == b"done" else self.failed).add(int(i))
        return True

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:  # pragma: no cover - it ignores SIGTERM
                self.proc.kill()
                self.proc.wait()
        self.proc.stdout.close()
        shutil.rmtree(self.folder, ignore_errors=True)


def _claim(folder, i) -> bool:
    """Claim job ``i``: True if this process got it (or the folder is gone: nobody else will)."""
    try:
        os.close(os.open(os.path.join(folder, str(i)), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        return True
    except FileExistsError:
        return False
    except FileNotFoundError:
        return True


def start():
    """Start the helper, once per process (called on the first compile; see the module docstring)."""
    global _helper
    if (_helper is not None or _in_helper or os.name != "posix" or os.environ.get("LINES3D_COMPILE_AHEAD") == "0"
            or not sys.executable):
        return
    jobs_file = JOBS_FILE
    jobs = read_jobs(jobs_file)
    if not jobs:
        return
    try:
        _helper = _Helper(jobs, jobs_file)
    except OSError:  # no process or temporary folder to be had: compile here alone
        return
    atexit.register(stop)


def stop():
    """Stop the helper (its finished jobs stay in numba's cache) and remove the claims folder."""
    global _helper
    helper, _helper = _helper, None
    if helper is not None and helper.owner == os.getpid():
        helper.stop()


def helper_compiled(py_func, sig) -> bool:
    """Called on a cache miss: True if the helper has compiled this job (load it from the cache now).

    False: compile it here. Claims the job first, so that the helper does not compile it too.
    """
    helper = _helper
    if helper is None or helper.owner != os.getpid():
        return False
    i = helper.index.get(job_key(py_func, sig))
    if i is None or _claim(helper.folder, i):
        return False
    return helper.wait(i)


def _dispatchers(module_name):
    """{qualname: dispatcher} of a kernel module, its kernels compiled (or loaded) on first call."""
    import importlib

    from ._jit import _BySize

    module = importlib.import_module(module_name)
    getattr(module, TRIGGERS[module_name])()
    out = {}
    for value in vars(module).values():
        for d in (value.parallel, value.serial) if isinstance(value, _BySize) else (value,):
            py_func = getattr(d, "py_func", None)
            if py_func is not None and hasattr(d, "compile"):
                out[py_func.__qualname__] = d
    return out


def parse_job(key):
    """(dispatcher, argument types) of a job line; raises KeyError or ValueError if it names none."""
    from numba.core import types

    name, sig = key.split("\t")
    module_name, qualname = name.split(":")
    dispatcher = _dispatchers(module_name)[qualname]
    namespace = {**vars(types), "bool": types.boolean, "none": types.none}
    args = eval(sig, {"__builtins__": {}}, namespace)  # noqa: S307 - our own file, numba type names only
    if not isinstance(args, tuple):
        raise ValueError(f"not a tuple of numba types: {sig}")
    return dispatcher, args


#: The order :func:`preload` loads the modules' kernels in: a drawing's view and SVG first (a run with
#: cached curvature needs only those), then the mesh and curvature kernels.
PRELOAD_ORDER = ("lines3d.visibility", "lines3d.plot", "lines3d.meshkernels", "lines3d.curvature")


def preload(jobs_file=JOBS_FILE):
    """Load the jobs' machine code from numba's disk cache, in this thread; compile none of them.

    The lines3d command runs this in its background thread while the main thread reads and repairs a
    large mesh, mostly in numpy and nogil kernels, so that the drawing finds its kernels loaded (about
    0.4 s of loads at 1M faces). A job the cache lacks is skipped: the first run compiles as before.
    """
    from . import _jit

    if _jit.on_load is not None:  # recording which kernels a drawing calls: load nothing else
        return
    rank = {m: r for r, m in enumerate(PRELOAD_ORDER)}
    jobs = sorted(read_jobs(jobs_file), key=lambda k: rank.get(k.split(":", 1)[0], len(rank)))  # stable
    _jit.loading_only.active = True
    try:
        for key in jobs:
            with _jit.LOADING:
                try:
                    dispatcher, args = parse_job(key)
                    dispatcher.compile(args)
                except Exception:  # not in the cache (_jit.NotCached), or a stale line: the drawing will see
                    pass
    finally:
        _jit.loading_only.active = False
    with _jit.LOADING:  # an import holds its module's lock too
        try:
            import svgwrite  # noqa: F401 - the SVG writer's import, 0.05 s at the end of the drawing
        except ImportError:  # pragma: no cover - a dependency
            pass


def _serve(folder, parent, jobs_file):
    """The helper's loop: claim and compile the jobs from the last, printing ``done i`` after each."""
    global _in_helper
    _in_helper = True
    jobs = read_jobs(jobs_file)
    for i in range(len(jobs) - 1, -1, -1):
        if os.getppid() != parent:  # the parent died without stopping us: tidy up its claims folder
            shutil.rmtree(folder, ignore_errors=True)
            return
        if not os.path.isdir(folder):  # stopped
            return
        if not _claim(folder, i):
            continue
        try:
            dispatcher, args = parse_job(jobs[i])
            dispatcher.compile(args)
        except Exception:  # a stale job line: the parent compiles what it needs itself
            print(f"failed {i}", flush=True)
            continue
        print(f"done {i}", flush=True)
    shutil.rmtree(folder, ignore_errors=True)  # every job claimed: the parent compiles any other itself


@contextlib.contextmanager
def recording():
    """Collect, in a list it yields, the jobs of the kernels first called from Python meanwhile: not
    those numba compiles inside another kernel's compile (a numba event listener counts those)."""
    from numba.core import event

    from . import _jit

    jobs, depth = [], [0]

    class CompileDepth(event.Listener):
        def on_start(self, ev):
            depth[0] += 1

        def on_end(self, ev):
            depth[0] -= 1

    def on_load(py_func, sig):
        if depth[0] == 0:
            jobs.append(job_key(py_func, sig))

    listener = CompileDepth()
    _jit.on_load = on_load
    event.register("numba:compile", listener)
    try:
        yield jobs
    finally:
        _jit.on_load = None
        event.unregister("numba:compile", listener)


def record(argv_list):
    """Run ``lines3d`` once per argument list; the jobs their kernels were first called with.

    For ``python -m lines3d._ahead --record``, which rewrites kernel_jobs.txt. The first command's
    jobs come last, in the order it called them, so that the helper starts with the ones a first
    drawing needs last; the jobs that only the later commands call come before them.
    """
    from . import cli

    firsts, known = [], set()
    with recording() as jobs:
        for argv in argv_list:
            before = len(jobs)
            if cli.main(argv) not in (0, None):
                raise RuntimeError(f"lines3d {' '.join(argv)} failed")
            new = [k for k in jobs[before:] if k not in known]
            known.update(new)
            firsts.append(new)
    return [k for new in reversed(firsts[1:]) for k in new] + (firsts[0] if firsts else [])


def _record_main():
    from . import examples
    from .drawing import kinds

    folder = tempfile.mkdtemp(prefix="lines3d-record-")
    try:
        import trimesh

        big = []  # meshes above _jit.PARALLEL_MIN_SIZE, for the parallel builds
        for name, (V, F) in (("vase", examples.vase(400)), ("torus", examples.torus(nu=400, nv=160))):
            big.append(os.path.join(folder, name + ".ply"))
            trimesh.Trimesh(V, F, process=False).export(big[-1])
        noisy = os.path.join(folder, "noisy.ply")
        trimesh.Trimesh(*noisy_torus(), process=False).export(noisy)
        every = ",".join(kinds())
        out = os.path.join(folder, "out.svg")
        argvs = [["draw", "--example", "vase", "-o", out, "--no-cache"]]  # the README's first drawing
        argvs += [["draw", "--example", name, "-o", out, "--no-cache"] for name in ("bolt", "torus")]
        argvs += [["draw", "--example", name, "-o", out, "--no-cache", "--lines", every, "--hidden"]
                  for name in ("vase", "bolt")]
        argvs += [["draw", path, "-o", out, "--no-cache", "--lines", every, "--hidden"] for path in big]
        argvs += [["draw", path, "-o", out, "--no-cache"] for path in big]
        argvs += [["draw", noisy, "-o", out, "--no-cache", "--lines", SCAN_LINES]]
        cached = ["draw", noisy, "-o", out, "--cache-dir", os.path.join(folder, "cache"), "--lines", SCAN_LINES]
        argvs += [cached, cached]  # the second reads the fields back from the disk cache: read-only arrays
        jobs = [k for k in record(argvs) if _round_trips(k)]
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    with open(JOBS_FILE, "w", encoding="utf-8") as f:
        f.write("# numba jobs for the first compile (lines3d._ahead); rewrite: python -m lines3d._ahead --record\n")
        f.writelines(k + "\n" for k in jobs)
    print(f"{len(jobs)} jobs written to {JOBS_FILE}")


#: The six classes the benchmarks draw on scans.
SCAN_LINES = "contours,suggestive_contours,ridges,valleys,apparent_ridges,boundaries"


def noisy_torus():
    """(V, F): a 128k-face torus with radial noise of 0.3 edge lengths, for the recording. Like a scan,
    it has lines of thousands of points (the parallel builds of the per-view kernels) and normals
    that turn sharply between neighbours (the 2-ring check of libigl's input)."""
    import numpy as np

    from . import examples

    V, F = examples.torus(nu=400, nv=160)
    centre = V * [1.0, 1.0, 0.0]
    centre /= np.linalg.norm(centre, axis=1, keepdims=True)  # the tube's circle, R = 1
    normal = (V - centre) / np.linalg.norm(V - centre, axis=1, keepdims=True)
    h = 2 * np.pi * 0.4 / 160  # the edge length around the tube
    return V + normal * np.random.default_rng(0).normal(0.0, 0.3 * h, (len(V), 1)), F


def _round_trips(key):
    """True if the job's argument types read back as the same types (parse_job can rebuild it)."""
    try:
        dispatcher, args = parse_job(key)
    except Exception:
        return False
    return job_key(dispatcher.py_func, args) == key


def _main(argv):
    if argv == ["--record"]:
        _record_main()
    else:
        _serve(argv[0], int(argv[1]), argv[2])


if __name__ == "__main__":
    # this file runs as __main__: use the package's module, whose flags lines3d._jit reads
    from lines3d import _ahead

    _ahead._main(sys.argv[1:])
