"""The disk cache of precomputed fields: hits skip the work, keys are never stale, the folder stays
bounded, bad files are ignored and replaced, concurrent writers leave one whole entry."""
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import lines3d
import meshes
from lines3d import diskcache
from lines3d.diskcache import DiskCache
from lines3d import mesh as mesh_module
from lines3d.mesh import Curvature

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def torus():
    V, F = meshes.torus(nu=40, nv=16)
    return meshes.perturb(V, F, jitter=0.02, seed=1)[0], F


def cached_mesh(V, F, cache):
    mesh = lines3d.Mesh(V, F)
    mesh.use_cache(cache)
    return mesh


@pytest.mark.parametrize("shape", ["cube", "unused vertex"])
def test_a_surface_that_splits_or_drops_vertices_round_trips(shape, tmp_path):
    """Creases split the smooth surface (cube); an unused vertex renumbers it: both come back whole."""
    V, F = meshes.cube() if shape == "cube" else meshes.torus(nu=24, nv=12)
    if shape == "unused vertex":
        V = np.vstack([V, [[9.0, 9.0, 9.0]]])
    cache = DiskCache(tmp_path)
    first = cached_mesh(V, F, cache).smooth_surface(45.0)
    hits = cache.hits
    again = cached_mesh(V, F, cache).smooth_surface(45.0)
    assert cache.hits > hits
    if shape == "cube":
        assert len(first.parent) > len(V)  # crease vertices split into one smooth vertex per side
    else:
        assert len(first.parent) == len(V) - 1  # the unused vertex has no smooth vertex
    for name in ("faces", "parent", "vertices", "normals", "edges", "face_edges", "edge_face_count"):
        assert np.array_equal(getattr(again, name), getattr(first, name)), name


def test_second_mesh_loads_instead_of_computing(torus, tmp_path):
    cache = DiskCache(tmp_path)
    first = cached_mesh(*torus, cache).curvature(45.0, 2.0)
    diskcache.flush()  # the entries are written in the background
    # smooth surface, unsmoothed curvature (the fit the smoothing starts from), curvature (no edge topology)
    assert (cache.hits, cache.misses, cache.writes) == (0, 3, 3)
    computed = Curvature.computed
    mesh = cached_mesh(*torus, cache)
    again = mesh.curvature(45.0, 2.0)
    assert Curvature.computed == computed, "a hit must not recompute curvature"
    assert (cache.hits, cache.misses, cache.writes) == (2, 3, 3)  # the surface holds what needs edges
    for name in ("k1", "k2", "e1", "e2", "C"):
        assert np.array_equal(getattr(again, name), getattr(first, name)), name
    assert again.feature_size == first.feature_size
    s, fresh = mesh.smooth_surface(45.0), lines3d.Mesh(*torus).smooth_surface(45.0)
    for name in ("faces", "parent", "vertices", "normals", "edges", "face_edges", "edge_face_count"):
        assert np.array_equal(getattr(s, name), getattr(fresh, name)), name
    assert not s.faces.flags.writeable and not again.k1.flags.writeable
    third, fresh = cached_mesh(*torus, cache), lines3d.Mesh(*torus)
    for name in ("edges", "face_edges", "edge_face_count", "edge_faces", "dihedral_angles"):
        a, b = getattr(third, name), getattr(fresh, name)
        assert a.dtype == b.dtype and np.array_equal(a, b) and not a.flags.writeable, name
    assert np.array_equal(third._topology[4], fresh._topology[4]) and cache.hits == 2  # computed, not read
    # the same drawing, byte for byte
    cam = lines3d.Camera.fit(mesh, direction=(0.3, 0.5, 1))
    kinds = ["contours", "suggestive_contours", "ridges", "apparent_ridges"]
    assert lines3d.extract(mesh, cam, lines=kinds).svg() == lines3d.extract(lines3d.Mesh(*torus), cam,
                                                                            lines=kinds).svg()


def test_no_cache_by_default(torus, tmp_path):
    mesh = lines3d.Mesh(*torus)
    assert mesh._disk_cache is None
    mesh.curvature(45.0, 0.0)
    assert diskcache.resolve(None) is None and diskcache.resolve(False) is None


def test_any_change_is_a_new_key(torus, tmp_path):
    V, F = torus
    cache = DiskCache(tmp_path)
    cached_mesh(V, F, cache).curvature(45.0, 2.0)
    computed = Curvature.computed

    def misses(V, F, angle=45.0, smoothing=2.0):
        before = cache.misses
        cached_mesh(V, F, cache).curvature(angle, smoothing)
        return cache.misses - before

    W = V.copy()
    W[7, 1] = np.nextafter(W[7, 1], np.inf)  # one ulp of one coordinate
    assert misses(W, F) == 3  # the smooth surface, the unsmoothed and the smoothed curvature
    G = F.copy()
    G[3] = G[3, [1, 2, 0]]  # the same triangle, its corners listed from another one
    assert misses(V, G) == 3
    assert misses(V, F, smoothing=1.5) == 1  # the smooth surface and the unsmoothed fit do not depend on it
    assert misses(V, F, angle=30.0) == 3
    assert misses(V, F) == 0
    assert Curvature.computed == computed + 7
    key = DiskCache.key("curvature", DiskCache.digest(V, F), crease_angle=45.0, smoothing=2.0)
    assert DiskCache.key("curvature", DiskCache.digest(V, F), crease_angle=45.0, smoothing=2.0) == key
    assert DiskCache.key("curvature", DiskCache.digest(V.astype(np.float32), F), crease_angle=45.0,
                         smoothing=2.0) != key  # the dtype counts too


def test_format_version_and_code_change_the_key(torus, monkeypatch):
    digest = DiskCache.digest(*torus)
    key = DiskCache.key("curvature", digest, smoothing=2.0)
    monkeypatch.setattr(diskcache, "FORMAT", diskcache.FORMAT + 1)
    assert DiskCache.key("curvature", digest, smoothing=2.0) != key
    monkeypatch.undo()
    version, igl, code = diskcache._versions()
    monkeypatch.setattr(diskcache, "_code_hash", (version, igl, code + "0"))  # an edited mesh.py or curvature.py
    assert DiskCache.key("curvature", digest, smoothing=2.0) != key
    monkeypatch.setattr(diskcache, "_code_hash", (version + ".1", igl, code))
    assert DiskCache.key("curvature", digest, smoothing=2.0) != key


def _entry(n, value=0.0):
    return {"a": np.full(n, value)}


def test_eviction_keeps_the_folder_under_its_limit_least_recently_used_first(tmp_path):
    one = 8 * 10_000
    cache = DiskCache(tmp_path, limit=int(3.5 * one))  # room for three entries (plus the zip headers)
    keys = [f"{i:040x}" for i in range(5)]
    for i, key in enumerate(keys[:3]):
        assert cache.put(key, _entry(10_000, i))
        os.utime(cache.path(key), (1000 + i, 1000 + i))  # distinct ages, oldest first
    assert cache.get(keys[0]) is not None  # used: now the most recent
    for key in keys[3:]:  # two more: the two least recently used go
        cache.put(key, _entry(10_000))
        assert cache.total_bytes() <= cache.limit
    left = {os.path.basename(p)[:-4] for p, _, _ in cache.entries()}
    assert len(left) == 3 and keys[0] in left and not {keys[1], keys[2]} & left
    assert not cache.put("f" * 40, _entry(100_000))  # larger than the whole limit: not stored
    assert cache.total_bytes() <= cache.limit


def test_size_limit_from_environment(monkeypatch, tmp_path):
    assert diskcache.parse_size("500M") == 500 * 2**20 and diskcache.parse_size("2G") == 2 * 2**30
    assert diskcache.parse_size("4096") == 4096 and diskcache.parse_size("64k") == 65536
    with pytest.raises(lines3d.OptionError, match="cache size"):
        diskcache.parse_size("lots")
    monkeypatch.setenv("LINES3D_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("LINES3D_CACHE_SIZE", "0")
    assert diskcache.resolve(True) is None  # 0 turns it off
    monkeypatch.setenv("LINES3D_CACHE_SIZE", "3M")
    c = diskcache.resolve(True)
    assert c.limit == 3 * 2**20 and c.directory == str(tmp_path)
    monkeypatch.delenv("LINES3D_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert diskcache.default_dir() == str(tmp_path / "xdg" / "lines3d")


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty", "other key", "pickle", "misfit"])
def test_a_bad_entry_is_ignored_and_replaced(torus, tmp_path, damage):
    V, F = torus
    cache = DiskCache(tmp_path)
    good = cached_mesh(V, F, cache).curvature(45.0, 0.0)
    diskcache.flush()
    key = DiskCache.key("curvature", DiskCache.digest(V, F), crease_angle=45.0, smoothing=0.0)
    path = cache.path(key)
    data = open(path, "rb").read()
    if damage == "truncate":
        open(path, "wb").write(data[: len(data) // 2])
    elif damage == "garbage":
        open(path, "wb").write(os.urandom(len(data)))
    elif damage == "empty":
        open(path, "wb").close()
    elif damage == "other key":
        np.savez(path, __key__=np.array("0" * 40), **good.arrays())
    elif damage == "pickle":  # an object array would need pickle to load: refused, never run
        np.savez(path, __key__=np.array(key), k1=np.array([print], dtype=object))
    else:  # readable, right key, but arrays that do not fit the mesh
        np.savez(path, __key__=np.array(key), **dict(good.arrays(), k1=good.k1[:-1]))
    computed = Curvature.computed
    again = cached_mesh(V, F, cache).curvature(45.0, 0.0)
    assert Curvature.computed == computed + 1 and cache.rejected == 1
    assert np.array_equal(again.k1, good.k1)
    diskcache.flush()
    hits = cache.hits
    cached_mesh(V, F, cache).curvature(45.0, 0.0)  # replaced by a good entry
    assert cache.hits == hits + 2 and Curvature.computed == computed + 1


def test_load_caches_the_repair_too(tmp_path, monkeypatch):
    V, F = meshes.torus(nu=30, nv=12)
    F = meshes.flip_faces(F, 0.3, seed=2)[0]  # repair flips these back
    path = tmp_path / "t.obj"
    import trimesh

    trimesh.Trimesh(V, F, process=False).export(path)
    cache = DiskCache(tmp_path / "cache")
    first = lines3d.load(path, cache=cache)
    diskcache.flush()
    # flipped back; stored: the repair, the parsed file (not the repair's edge topology)
    assert not np.array_equal(first.faces, F) and cache.writes == 2

    def no_repair(*a, **k):
        raise AssertionError("repair or parse ran on a cache hit")

    monkeypatch.setattr(mesh_module, "repair", no_repair)
    monkeypatch.setattr(mesh_module, "_parse", no_repair)
    second = lines3d.load(path, cache=cache)
    assert cache.hits == 2 and second.repair_report == first.repair_report  # the file, the repair
    assert np.array_equal(second.faces, first.faces) and second.cleaned() is second
    second.curvature(45.0, 0.0)
    computed = Curvature.computed
    third = lines3d.load(path, cache=cache)
    third.curvature(45.0, 0.0)
    assert Curvature.computed == computed and cache.hits == 6  # file, repair, smooth surface, curvature


def test_load_parses_a_changed_file_again(tmp_path):
    """The parsed-file entry is keyed by the file's bytes: a file rewritten in place (same name, same
    size) is parsed again, never served from the entry of its old content."""
    V, F = meshes.torus(nu=30, nv=12)
    path = tmp_path / "t.obj"
    import trimesh

    trimesh.Trimesh(V, F, process=False).export(path)
    cache = DiskCache(tmp_path / "cache")
    first = lines3d.load(path, cache=cache)
    size = path.stat().st_size
    trimesh.Trimesh(V * 2.0, F, process=False).export(path)
    assert abs(path.stat().st_size - size) < 0.2 * size
    second = lines3d.load(path, cache=cache)
    np.testing.assert_allclose(second.vertices, 2.0 * first.vertices, rtol=1e-6)


def test_a_foreign_file_entry_is_a_miss(tmp_path):
    """A file entry whose arrays do not make a mesh (faces past the vertices) is deleted and the file parsed."""
    V, F = meshes.torus(nu=30, nv=12)
    path = tmp_path / "t.obj"
    import trimesh

    trimesh.Trimesh(V, F, process=False).export(path)
    cache = DiskCache(tmp_path / "cache")
    first = lines3d.load(path, cache=cache)
    diskcache.flush()
    files = [p for p, _, _ in cache.entries() if np.load(p)["__key__"].item() and "digest" in np.load(p).files]
    assert len(files) == 1
    with np.load(files[0]) as z:
        key, d = z["__key__"].item(), {k: z[k] for k in z.files if k != "__key__"}
    d["faces"] = d["faces"] + len(d["vertices"])
    cache.put(key, d)
    second = lines3d.load(path, cache=cache)
    assert cache.rejected == 1 and np.array_equal(second.faces, first.faces)


def test_put_later_writes_in_the_background_and_serves_the_queue(tmp_path, monkeypatch):
    """put_later returns before the file exists; until it does, get (from any DiskCache of the folder)
    returns the queued arrays, as they were when queued; flush waits until the file is in place."""
    import threading

    gate = threading.Event()
    put = DiskCache.put
    monkeypatch.setattr(DiskCache, "put", lambda self, key, arrays: gate.wait(30) and put(self, key, arrays))
    cache, key = DiskCache(tmp_path), "a" * 40
    a, frozen = np.arange(10.0), np.arange(5)
    frozen.flags.writeable = False
    assert cache.put_later(key, {"a": a, "f": frozen})
    a[:] = -1  # changed after queueing: the entry keeps what it held then
    assert not os.path.exists(cache.path(key)), "written before the writer was let go"
    queued = DiskCache(tmp_path).get(key)
    assert np.array_equal(queued["a"], np.arange(10.0)) and queued["f"] is frozen  # read-only: not copied
    assert not queued["a"].flags.writeable, "read-only, as an entry read from disk is"
    gate.set()
    diskcache.flush()
    assert os.path.exists(cache.path(key)) and cache.writes == 1
    on_disk = DiskCache(tmp_path).get(key)
    assert np.array_equal(on_disk["a"], np.arange(10.0)) and np.array_equal(on_disk["f"], np.arange(5))
    assert not cache.put_later("b" * 40, {"big": np.zeros(cache.limit // 8 + 1)})  # over the limit: not queued
    with pytest.raises(TypeError):
        cache.put_later("c" * 40, {"o": np.array([print], dtype=object)})


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_forked_child_neither_waits_for_nor_serves_the_parents_queue(tmp_path, monkeypatch):
    """A child forked while an entry is queued starts with an empty queue: its flush returns at once
    and its get reads the folder (the parent's writer, which it does not have, writes the entry)."""
    import signal
    import threading

    gate = threading.Event()
    put = DiskCache.put
    monkeypatch.setattr(DiskCache, "put", lambda self, key, arrays: gate.wait(30) and put(self, key, arrays))
    cache, key = DiskCache(tmp_path), "a" * 40
    cache.put_later(key, {"a": np.arange(3)})
    pid = os.fork()
    if pid == 0:  # the child: report through the exit status, never return into pytest
        code = 1
        try:
            signal.alarm(20)
            diskcache.flush()
            code = 0 if DiskCache(tmp_path).get(key) is None else 3
        finally:
            os._exit(code)
    status = os.waitpid(pid, 0)[1]
    gate.set()
    diskcache.flush()
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0, status
    assert os.path.exists(cache.path(key))


def test_eviction_deletes_the_temporary_files_of_unfinished_writes(tmp_path):
    cache = DiskCache(tmp_path)
    old, new = tmp_path / f".{'d' * 40}.x.tmp", tmp_path / f".{'e' * 40}.y.tmp"
    old.write_bytes(b"half an entry")
    new.write_bytes(b"a write in progress")
    os.utime(old, (0, 0))
    cache.evict()
    assert not old.exists() and new.exists()


_WRITER = textwrap.dedent("""
    import sys, numpy as np
    from lines3d.diskcache import DiskCache
    cache = DiskCache(sys.argv[1])
    a = np.arange(2_000_000, dtype=np.float64) * float(sys.argv[2])
    for _ in range(6):
        cache.put("e" * 40, {"a": a, "b": a[:10]})
""")


def test_concurrent_writers_leave_one_whole_entry(tmp_path):
    """Writers of one key race (temporary file + atomic rename); a reader meanwhile sees a whole
    entry of one writer or none, never a torn file, and no temporary file is left over."""
    env = dict(os.environ, PYTHONPATH=ROOT)
    procs = [subprocess.Popen([sys.executable, "-c", _WRITER, str(tmp_path), str(s)], env=env) for s in (1, 2, 3)]
    cache = DiskCache(tmp_path)
    seen = set()
    while any(p.poll() is None for p in procs):
        d = cache.get("e" * 40)
        if d is not None:
            s = d["a"][1]
            assert np.array_equal(d["a"], np.arange(2_000_000) * s) and np.array_equal(d["b"], d["a"][:10])
            seen.add(float(s))
    assert all(p.wait() == 0 for p in procs)
    assert cache.rejected == 0 and seen <= {1.0, 2.0, 3.0}
    assert sorted(os.listdir(tmp_path)) == [diskcache.MARKER, "e" * 40 + ".npz"]
    assert cache.get("e" * 40) is not None


def test_cli_uses_the_cache_unless_told_not_to(tmp_path):
    V, F = meshes.torus(nu=30, nv=12)
    import trimesh

    trimesh.Trimesh(V, F, process=False).export(tmp_path / "t.ply")
    env = dict(os.environ, LINES3D_CACHE_DIR=str(tmp_path / "default"))

    def draw(*extra):
        r = subprocess.run([sys.executable, "-m", "lines3d", "draw", "t.ply", "-o", "t.svg", "--lines",
                            "contours,ridges", "--smoothing", "2", *extra], cwd=tmp_path, env=env, capture_output=True, text=True,
                           timeout=300)
        assert r.returncode == 0, r.stderr
        return open(tmp_path / "t.svg").read().replace(" ".join(["", *map(str, extra)]), "")  # the command is noted

    def entries(folder):
        return sorted(set(os.listdir(folder)) - {diskcache.MARKER}) if os.path.isdir(folder) else []

    plain = draw("--no-cache")
    assert entries(tmp_path / "default") == []
    assert draw() == plain
    # the parsed file, repair, smooth surface, unsmoothed and smoothed curvature (a width > 0 is given:
    # auto would choose 0 for this clean torus, one entry), feature edges, solid, the ridges' polylines
    assert len(entries(tmp_path / "default")) == 8
    assert draw() == plain  # from the cache: the same bytes
    assert draw("--cache-dir", tmp_path / "mine") == plain and len(entries(tmp_path / "mine")) == 8


def test_edge_lines_from_the_cache_need_no_edge_topology(tmp_path):
    """Creases, boundaries and the contours along creases come from the small feature-edge entry:
    a cached mesh draws them without reading its edge topology, and draws the same."""
    V, F = meshes.prism(n=6, nz=5, capped=False)  # 60-degree creases along its 6 sides, two boundary loops
    cache = DiskCache(tmp_path)
    kinds = ["contours", "creases", "boundaries"]
    first = cached_mesh(V, F, cache)
    cam = lines3d.Camera.fit(first, direction=(0.3, 0.5, 1))
    fe = first.feature_edges(45.0)
    np.testing.assert_array_equal(fe.crease, np.flatnonzero(first.crease_edges(45.0)))
    np.testing.assert_array_equal(fe.boundary, np.flatnonzero(first.boundary_edges()))
    np.testing.assert_array_equal(fe.crease_vertices, first.edges[fe.crease])
    np.testing.assert_array_equal(fe.crease_faces, first.edge_faces[fe.crease])
    assert len(fe.crease) == 6 * 4 and len(fe.boundary) == 12 and fe.mean_edge_length == first.mean_edge_length
    length, count, closed = first.edge_networks(first.crease_edges(45.0))
    np.testing.assert_array_equal(fe.network_length, length[fe.crease])
    assert (fe.network_count == count[fe.crease]).all() and (fe.network_count == 4).all()  # each side's crease
    assert (fe.network_closed == closed[fe.crease]).all() and not fe.network_closed.any()
    d = lines3d.extract(first, cam, lines=kinds, crease_min_length=1.0)  # each side's crease is 4 edges long
    assert all(len(d.lines(k).points) > 20 for k in kinds)
    svg = d.svg()
    second = cached_mesh(V, F, cache)
    assert lines3d.extract(second, cam, lines=kinds, crease_min_length=1.0).svg() == svg
    assert "_topology" not in second.__dict__ and "dihedral_angles" not in second.__dict__
    # an entry that does not fit the mesh is a miss, deleted, and computed again
    key = DiskCache.key("feature_edges", DiskCache.digest(V, F), crease_angle=45.0)
    np.savez(cache.path(key), __key__=np.array(key), **dict(fe.arrays(), crease_vertices=fe.crease_vertices + len(V)))
    third = cached_mesh(V, F, cache)
    assert lines3d.extract(third, cam, lines=kinds, crease_min_length=1.0).svg() == svg and cache.rejected == 1


def test_package_stamp_changes_with_a_reinstall_and_never_imports(tmp_path, monkeypatch):
    """Keys hold the install stamps of libigl, numpy and trimesh (where, size, write time of their
    __init__): a reinstall or upgrade changes them, and reading them imports nothing."""
    pkg = tmp_path / "fakepkg_l3d"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("raise RuntimeError('imported')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    first = diskcache.package_stamp("fakepkg_l3d")
    assert first.startswith(str(pkg / "__init__.py")) and "fakepkg_l3d" not in sys.modules
    os.utime(pkg / "__init__.py", ns=(0, 10 ** 18))  # rewritten by an upgrade
    assert diskcache.package_stamp("fakepkg_l3d") != first
    assert diskcache.package_stamp("no_such_package_l3d") == "no_such_package_l3d:?"
    assert diskcache.package_stamp("igl") in diskcache._versions()


def test_view_independent_lines_come_from_the_cache(torus, tmp_path, monkeypatch):
    """Ridges and valleys do not depend on the view: a cached mesh in a new process (a new Mesh here)
    reads their polylines instead of extracting them, and draws the same bytes. Another value of an
    option they depend on is another entry, one of the view's options is not; an entry whose arrays do
    not fit together is a miss, deleted, and computed again."""
    from lines3d import drawing

    cache = DiskCache(tmp_path)
    kinds = ["contours", "ridges", "valleys"]
    first = cached_mesh(*torus, cache)
    cam = lines3d.Camera.fit(first, direction=(0.3, 0.5, 1))
    d = lines3d.extract(first, cam, lines=kinds)
    svg = d.svg()
    assert len(d.lines("ridges").points) > 20  # (no valleys on this torus: an empty entry round-trips too)
    chained = []  # one chain() per kind extracted; contours are view-dependent, always extracted
    monkeypatch.setattr(drawing, "chain", lambda segments, _chain=drawing.chain: chained.append(1) or _chain(segments))

    def extract(**options):
        before = len(chained)
        svg = lines3d.extract(cached_mesh(*torus, cache), cam, lines=kinds, **options).svg()
        return svg, len(chained) - before

    assert extract() == (svg, 1)
    assert extract(ridge_threshold=0.5)[1] == 3, "another option, another entry"
    assert extract(sample_step=3.0, min_length=2.0)[1] == 1, "options of the view only: the same entries"
    key = DiskCache.key("polylines ridges", DiskCache.digest(*torus), code=diskcache.sources_hash(drawing._LINE_SOURCES),
                        **{k: d.options[k] for k in ("crease_angle", "smoothing", "ridge_threshold")})
    entry = cache.get(key)
    assert entry is not None and len(entry["offsets"]) > 2
    entry = {k: np.array(v) for k, v in entry.items()}  # in memory: large arrays map the file rewritten below
    np.savez(cache.path(key), __key__=np.array(key), **dict(entry, offsets=entry["offsets"][::-1].copy()))
    rejected = cache.rejected
    assert extract() == (svg, 2) and cache.rejected == rejected + 1  # ridges again, valleys from the cache
    assert extract() == (svg, 1)
