"""The first compile on both cores (lines3d._ahead): the helper's jobs, the claims that keep the two
processes from compiling one job twice, and numba cache files saved under a lock.

The protocol tests run in fresh processes with an empty numba cache (NUMBA_CACHE_DIR), on three small
kernels, so that they compile in a few seconds.
"""
import inspect
import json
import os
import subprocess
import sys

import pytest

from lines3d import _ahead, _jit

pytestmark = pytest.mark.skipif(os.name != "posix", reason="the helper runs on POSIX only")


def test_every_job_names_a_kernel_and_its_argument_types():
    jobs = _ahead.read_jobs()
    assert len(jobs) > 40
    assert {key.split(":")[0] for key in jobs} == set(_ahead.TRIGGERS)  # each numba kernel module has its jobs
    assert len(set(jobs)) == len(jobs)
    for key in jobs:
        dispatcher, args = _ahead.parse_job(key)
        assert len(args) == len(inspect.signature(dispatcher.py_func).parameters), key
        assert _ahead.job_key(dispatcher.py_func, args) == key  # reads back as the same types
    with pytest.raises(KeyError):
        _ahead.parse_job("lines3d.meshkernels:_no_such_kernel\t(int64,)")


_RECORD = r"""
import json, sys
import trimesh
from lines3d import _ahead, drawing
out, noisy, cache = sys.argv[1], sys.argv[2], sys.argv[3]
trimesh.Trimesh(*_ahead.noisy_torus(), process=False).export(noisy)
every = ",".join(drawing.kinds())
scan = ["draw", noisy, "-o", out, "--lines", _ahead.SCAN_LINES]
print(json.dumps(_ahead.record([["draw", "--example", "vase", "-o", out, "--no-cache"],
                                ["draw", "--example", "bolt", "-o", out, "--no-cache", "--lines", every, "--hidden"],
                                scan + ["--no-cache"], scan + ["--cache-dir", cache], scan + ["--cache-dir", cache]])))
"""


def test_the_jobs_cover_the_readme_drawing_every_kind_and_a_scan_like_mesh(tmp_path):
    """A drawing calls no kernel with types missing from kernel_jobs.txt (else: python -m lines3d._ahead --record).

    The noisy torus stands for a large scan: its lines need the parallel builds of the per-view kernels,
    which the 1M-face scan's drawing called while the file lacked them (so the helper never compiled
    them, and the preload never loaded them); drawn again from the disk cache, some arrays are read-only,
    another type."""
    r = subprocess.run([sys.executable, "-c", _RECORD, str(tmp_path / "out.svg"), str(tmp_path / "noisy.ply"),
                        str(tmp_path / "cache")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    called = json.loads(r.stdout.strip().splitlines()[-1])
    assert len(called) > 40
    missing = sorted(set(called) - set(_ahead.read_jobs()))
    assert not missing, f"rewrite kernel_jobs.txt (python -m lines3d._ahead --record): {missing[:3]}"


_NESTED = r"""
import json
from lines3d import _ahead
key = next(k for k in _ahead.read_jobs() if k.startswith("lines3d.curvature:_face_cross_kernel\t"))
dispatcher, args = _ahead.parse_job(key)
with _ahead.recording() as jobs:
    dispatcher.compile(args)  # compiles _row, _axpy and _cross inside it: the cache is empty
print(json.dumps({"key": key, "jobs": jobs, "misses": sum(dispatcher._cache_misses.values())}))
"""


def test_a_recording_lists_the_kernels_called_from_python_not_those_they_call(tmp_path):
    """Recorded into an empty cache, as on a clean checkout, the jobs are the same as from a warm one."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path), "LINES3D_COMPILE_AHEAD": "0"}
    r = subprocess.run([sys.executable, "-c", _NESTED], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["misses"] == 1  # it compiled, with its callees
    assert out["jobs"] == [out["key"]]


def _save_many(cache_file, keys):
    for key in keys:
        cache_file.save(key, f"data of {key}")


def test_cache_files_saved_by_two_processes_at_once_keep_every_signature(tmp_path):
    """numba's save (read the index, pick a free data file, write) loses entries when two processes save
    other signatures of one kernel at once; under the folder lock every entry and its data survive."""
    cls = _jit._quick_cache_class().file_class
    make = lambda: cls(cache_path=str(tmp_path), filename_base="kernel-1.py311", source_stamp=("stamp", 1))
    pids = []
    for p in range(2):
        pid = os.fork()
        if pid == 0:
            try:
                _save_many(make(), [f"p{p} key{i}" for i in range(40)])
            finally:
                os._exit(0)
        pids.append(pid)
    for pid in pids:
        assert os.waitpid(pid, 0)[1] == 0
    reader = make()
    for p in range(2):
        for i in range(40):
            assert reader.load(f"p{p} key{i}") == f"data of p{p} key{i}"
    assert not [f for f in os.listdir(tmp_path) if ".tmp." in f]


_PROTOCOL = r"""
import json, os, sys, time
from lines3d import _ahead, _jit

jobs_file, mode = sys.argv[1], sys.argv[2]
_ahead.JOBS_FILE = jobs_file
jobs = _ahead.read_jobs(jobs_file)
parsed = [_ahead.parse_job(k) for k in jobs]
compiled_here = []
for i, (dispatcher, args) in enumerate(parsed):
    if i == 1:  # the helper was started by job 0's miss: let it claim the last job, then go on
        deadline = time.monotonic() + 120
        while not os.path.exists(os.path.join(_ahead._helper.folder, str(len(jobs) - 1))):
            assert time.monotonic() < deadline, "the helper never claimed the last job"
            time.sleep(0.01)
        if mode == "kill":
            _ahead._helper.proc.kill()
    dispatcher.compile(args)
    compiled_here.append(dispatcher._cache_misses[args])
helper = _ahead._helper
folder, done, alive = helper.folder, sorted(helper.done), helper.proc.poll() is None
_ahead.stop()
print(json.dumps({"compiled_here": compiled_here, "helper_done": done, "folder_left": os.path.exists(folder),
                  "helper_alive_before_stop": alive, "helper_exit": helper.proc.returncode}))
"""


def _protocol(tmp_path, mode):
    jobs = [k for k in _ahead.read_jobs() if k.split("\t")[0] in (
        "lines3d.meshkernels:_edge_lengths", "lines3d.meshkernels:_unit_rows", "lines3d.meshkernels:_dihedral")]
    assert len(jobs) >= 3
    jobs_file = tmp_path / "jobs.txt"
    jobs_file.write_text("\n".join(jobs) + "\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}  # empty: every job compiles
    env.pop("LINES3D_COMPILE_AHEAD", None)
    r = subprocess.run([sys.executable, "-c", _PROTOCOL, str(jobs_file), mode], capture_output=True, text=True,
                       env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return len(jobs), json.loads(r.stdout.strip().splitlines()[-1])


def test_the_helper_compiles_from_the_last_job_and_this_process_loads_it(tmp_path):
    n, out = _protocol(tmp_path, "normal")
    last = n - 1
    assert last in out["helper_done"]  # it claimed the last job first and finished it
    assert out["compiled_here"][last] == 0  # so this process loaded it from the cache: no compile
    assert out["compiled_here"][0] == 1  # job 0 missed here (and started the helper)
    for i in range(n):  # every job compiled exactly once, here or there
        assert out["compiled_here"][i] + (i in out["helper_done"]) == 1, i
    assert not out["folder_left"]


def test_a_helper_that_dies_leaves_its_jobs_to_this_process(tmp_path):
    n, out = _protocol(tmp_path, "kill")
    assert out["helper_done"] == [] and out["helper_exit"] is not None and out["helper_exit"] != 0
    assert out["compiled_here"] == [1] * n  # the claimed last job too, after the helper's end
    assert not out["folder_left"]


def test_the_helper_can_be_turned_off(monkeypatch):
    monkeypatch.setenv("LINES3D_COMPILE_AHEAD", "0")
    monkeypatch.setattr(_ahead, "_helper", None)
    _ahead.start()
    assert _ahead._helper is None


_CLI_EXIT = r"""
import sys
from lines3d import _ahead, cli
_ahead.JOBS_FILE = sys.argv[1]
_ahead.start()  # as a first compile would
print(_ahead._helper.proc.pid, flush=True)
sys.argv = ["lines3d", "kinds"]
cli.run()  # ends in os._exit: no atexit hooks
"""


def test_the_command_stops_the_helper_before_it_exits(tmp_path):
    jobs_file = tmp_path / "jobs.txt"
    jobs_file.write_text("\n".join(_ahead.read_jobs()) + "\n")  # a minute of compiles into an empty cache
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    env.pop("LINES3D_COMPILE_AHEAD", None)
    r = subprocess.run([sys.executable, "-c", _CLI_EXIT, str(jobs_file)], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    pid = int(r.stdout.splitlines()[0])
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)  # stopped and reaped, not left compiling


_ORPHAN = r"""
import os, sys
from lines3d import _ahead
_ahead.JOBS_FILE = sys.argv[1]
_ahead.start()
print(_ahead._helper.folder, flush=True)
os._exit(0)  # killed, in effect: no stop(), no atexit
"""


def test_a_helper_whose_parent_died_removes_the_claims_folder_and_ends(tmp_path):
    import time

    jobs = [k for k in _ahead.read_jobs() if k.startswith("lines3d.meshkernels:")][:3]
    jobs_file = tmp_path / "jobs.txt"
    jobs_file.write_text("\n".join(jobs) + "\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    env.pop("LINES3D_COMPILE_AHEAD", None)
    r = subprocess.run([sys.executable, "-c", _ORPHAN, str(jobs_file)], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    folder = r.stdout.splitlines()[0]
    deadline = time.monotonic() + 300
    while os.path.exists(folder):  # the helper notices before its next job
        assert time.monotonic() < deadline, "the orphaned helper left its claims folder"
        time.sleep(0.1)


_WARM = r"""
import sys
from lines3d import _ahead
for key in _ahead.read_jobs(sys.argv[1])[:2]:
    dispatcher, args = _ahead.parse_job(key)
    dispatcher.compile(args)
"""

_PRELOAD = r"""
import json, sys, threading, time
from numba.core import event
from lines3d import _ahead, _jit
jobs_file = sys.argv[1]
compiles = []

class Compiles(event.Listener):
    def on_start(self, ev):
        compiles.append(ev)

    def on_end(self, ev):
        pass

event.register("numba:compile", Compiles())
parsed = [_ahead.parse_job(k) for k in _ahead.read_jobs(jobs_file)]
_jit.LOADING.acquire()  # as lines3d.libigl_fit does around its fork: the preload must wait
thread = threading.Thread(target=_ahead.preload, args=(jobs_file,))
thread.start()
time.sleep(0.5)
while_held = sum(len(d.overloads) for d, _ in parsed)
_jit.LOADING.release()
thread.join(120)
print(json.dumps({"while_held": while_held, "loaded": [tuple(a) in d.overloads for d, a in parsed],
                  "compiles": len(compiles), "helper": _ahead._helper is not None,
                  "loading_only_left": getattr(_jit.loading_only, "active", False), "alive": thread.is_alive()}))
"""


def test_preload_loads_the_cached_jobs_compiles_none_and_waits_for_the_fork_lock(tmp_path):
    jobs = [k for k in _ahead.read_jobs() if k.split("\t")[0] in (
        "lines3d.meshkernels:_edge_lengths", "lines3d.meshkernels:_unit_rows", "lines3d.meshkernels:_dihedral")]
    jobs_file = tmp_path / "jobs.txt"
    jobs_file.write_text("\n".join(jobs) + "\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "LINES3D_COMPILE_AHEAD": "0"}
    for script in (_WARM, _PRELOAD):  # the first two jobs into the empty cache, then a fresh process
        r = subprocess.run([sys.executable, "-c", script, str(jobs_file)], capture_output=True, text=True, env=env,
                           timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["while_held"] == 0  # nothing loaded while the lock was taken
    assert out["loaded"] == [True, True, False]  # the cached two; the third is left to the drawing
    assert out["compiles"] == 0 and not out["helper"]  # a miss neither compiles nor starts the helper
    assert not out["loading_only_left"] and not out["alive"]


def test_the_command_preloads_kernels_for_large_files_not_in_the_disk_cache(tmp_path, monkeypatch):
    import trimesh

    import lines3d
    from lines3d import cli, diskcache, examples

    small, vase = tmp_path / "small.ply", tmp_path / "vase.ply"
    small.write_bytes(b"ply\n")
    trimesh.Trimesh(*examples.vase(), process=False).export(vase)
    monkeypatch.setattr(cli, "PRELOAD_MIN_BYTES", os.path.getsize(vase))  # the vase counts as large
    out, cache = str(tmp_path / "a.svg"), str(tmp_path / "cache")
    parse = cli.build_parser().parse_args
    assert cli._preload_wanted(parse(["draw", str(small), str(vase), "-o", str(tmp_path), "--no-cache"]))()
    assert cli._preload_wanted(parse(["draw", str(vase), "-o", out, "--cache-dir", cache]))()
    assert cli._preload_wanted(parse(["draw", str(small), "-o", out])) is None
    assert cli._preload_wanted(parse(["draw", str(tmp_path / "missing.ply"), "-o", out])) is None
    assert cli._preload_wanted(parse(["draw", "--example", "vase", "-o", out])) is None
    lines3d.load(vase, cache=cache)  # stores the parsed file: a drawing now reads it back, no preload
    diskcache.flush()
    assert not cli._preload_wanted(parse(["draw", str(vase), "-o", out, "--cache-dir", cache]))()
    assert cli._preload_wanted(parse(["draw", str(vase), "-o", out, "--no-cache"]))()


def test_the_preload_check_reuses_the_digest_load_computed_unless_the_file_changed(tmp_path, monkeypatch):
    import trimesh

    import lines3d
    from lines3d import examples, mesh

    path = tmp_path / "vase.ply"
    trimesh.Trimesh(*examples.vase(), process=False).export(path)
    cache = str(tmp_path / "cache")
    lines3d.load(path, cache=cache)
    hashed = []
    monkeypatch.setattr(mesh, "_file_digest", lambda p: hashed.append(p) or "0" * 40)
    mesh._in_disk_cache(str(path), cache)
    assert hashed == []  # load() hashed it: no second pass over the file
    os.utime(path, ns=(0, 0))  # another file now, as far as anyone can tell
    mesh._in_disk_cache(str(path), cache)
    assert hashed == [str(path)]
