"""Hostile input (issue 22): bounded time and memory, clear errors, nothing of the user's deleted.

Each case is built in the test. Each asserts an exact outcome: the exit code and the one line on
stderr, the files present or absent, and the peak memory where a bound is stated (measured in a
subprocess: :func:`peak_growth`).
"""
import json
import os
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest

import lines3d
from lines3d import diskcache, glb
from lines3d.errors import MeshFileError, OptionError
from test_batch import _env  # the environment of a child lines3d process


def cli(*args, cwd, timeout=120, **env):
    """``python -m lines3d ARGS`` in ``cwd``: (exit code, stderr lines)."""
    r = subprocess.run([sys.executable, "-m", "lines3d", *map(str, args)], cwd=cwd, capture_output=True, text=True,
                       env=_env(**env), timeout=timeout)
    return r.returncode, r.stderr.splitlines()


def peak_growth(code, timeout=120, setup=""):
    """Run ``code`` (which may use ``lines3d``) in a fresh interpreter: (its stdout, the peak RSS in MB
    while it ran less the RSS before it, after the imports). Read from /proc/self/status: VmHWM belongs
    to the process image (``ru_maxrss`` would carry over the forking parent's peak across exec), and is
    reset to the current RSS before ``code`` runs where the kernel allows (clear_refs 5). ``setup`` runs
    before that, unmeasured."""
    prog = ("import re, sys, lines3d, lines3d.glb, lines3d.stl, trimesh\n"
            "def status(key):\n"
            "    return int(re.search(key + r':\\s+(\\d+)', open('/proc/self/status').read()).group(1))\n"
            + setup + "\n"
            "try:\n"
            "    open('/proc/self/clear_refs', 'w').write('5')\n"
            "except OSError:\n"
            "    pass\n"
            "before = status('VmRSS')\n"
            + code +
            "\nprint('PEAK', (status('VmHWM') - before) / 1024)\n")
    r = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, env=_env(), timeout=timeout)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    return lines[:-1], float(lines[-1].split()[1])


# === 1. glb node trees ==============================================================================
TRIANGLE = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)


def write_glb(path, nodes, roots, triangle=TRIANGLE, json_text=None):
    """A self-contained .glb of one mesh (one triangle) placed by ``nodes`` (glTF node dicts)
    under the scene roots ``roots``; ``json_text`` replaces the JSON chunk."""
    blob = triangle.tobytes() + np.arange(3, dtype=np.uint32).tobytes()
    doc = {"asset": {"version": "2.0"}, "scenes": [{"nodes": roots}], "scene": 0, "nodes": nodes,
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
           "buffers": [{"byteLength": len(blob)}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                           {"buffer": 0, "byteOffset": 36, "byteLength": 12}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "max": [1, 1, 0], "min": [0, 0, 0]},
                         {"bufferView": 1, "componentType": 5125, "count": 3, "type": "SCALAR"}]}
    js = (json_text if json_text is not None else json.dumps(doc, separators=(",", ":"))).encode()
    js += b" " * (-len(js) % 4)
    chunks = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(blob), b"BIN\0") + blob
    with open(path, "wb") as fh:
        fh.write(struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks)
    return path


def chain(n, step=0.001):
    """Nodes 0 .. n-1, each the only child of the one before and shifted by ``step`` along x; the last holds the mesh."""
    return [{"children": [i + 1], "translation": [step, 0, 0]} for i in range(n - 1)] + [{"mesh": 0}]


def test_a_deep_node_chain_is_refused_at_once_naming_the_limit(tmp_path):
    """4000 nodes in one chain (131 KB in the issue) hung trimesh's scene flattening for over 100 s."""
    path = write_glb(tmp_path / "chain.glb", chain(4000), [0])
    assert os.path.getsize(path) < 200_000
    t = time.perf_counter()
    code, err = cli("draw", path.name, "-o", "chain.svg", cwd=tmp_path, timeout=60)
    took = time.perf_counter() - t
    assert code == 2 and len(err) == 1, err
    assert err[0] == ("lines3d: error: mesh file chain.glb: its glTF node tree is deeper than the limit of 256 "
                      "levels (glb limit 'depth')")
    assert not (tmp_path / "chain.svg").exists()
    print(f"refused in {took:.2f} s (the whole CLI run)")


def test_the_deep_chain_loads_in_one_pass_when_the_limit_allows_it(tmp_path):
    path = write_glb(tmp_path / "chain.glb", chain(4000, step=0.25), [0])
    t = time.perf_counter()
    mesh = lines3d.load(path, glb_limits=glb.Limits(depth=4000))
    took = time.perf_counter() - t
    # the triangle, shifted by the 3999 translations above it, composed exactly
    assert np.array_equal(mesh.vertices, TRIANGLE + [3999 * 0.25, 0, 0])
    with pytest.raises(MeshFileError, match=r"deeper than the limit of 3999 levels"):
        lines3d.load(path, glb_limits=glb.Limits(depth=3999))
    print(f"4000-node chain loaded in {took:.2f} s")


def test_200k_instances_are_refused_quickly_with_bounded_memory(tmp_path):
    """The issue's 4 MB glb of 200k instances took 21.6 s and 1.5 GB."""
    nodes = [{"children": list(range(1, 200_001))}] + [{"mesh": 0, "translation": [i, 0, 0]} for i in range(200_000)]
    path = write_glb(tmp_path / "many.glb", nodes, [0])
    assert os.path.getsize(path) < 10_000_000
    code, err = cli("draw", path.name, "-o", "many.svg", cwd=tmp_path, timeout=60)
    assert code == 2 and err == [f"lines3d: error: mesh file many.glb has 200001 glTF nodes, more than the limit "
                                 f"of 100000 (glb limit 'nodes')"]
    # past the node limit too: the instance limit refuses it, before any geometry is decoded
    out, peak = peak_growth(f"""
import time
t = time.perf_counter()
try:
    lines3d.load({str(path)!r}, glb_limits=lines3d.glb.Limits(nodes=10**6))
except lines3d.errors.MeshFileError as exc:
    print(exc)
print(time.perf_counter() - t)""")
    assert out[0] == f"mesh file {path} places more than 10000 mesh instances (glb limit 'instances')"
    print(f"refused in {float(out[1]):.2f} s, peak growth {peak:.0f} MB")
    assert peak < 200


def test_instanced_triangles_are_bounded():
    nodes = [{"children": [1, 2, 3]}] + [{"mesh": 0, "translation": [2 * i, 0, 0]} for i in range(3)]
    with tempfile.TemporaryDirectory() as d:
        path = write_glb(os.path.join(d, "three.glb"), nodes, [0])
        assert len(lines3d.load(path, glb_limits=glb.Limits(triangles=3)).faces) == 3
        with pytest.raises(MeshFileError, match=r"three\.glb: its instanced meshes hold more than 2 triangles"):
            lines3d.load(path, glb_limits=glb.Limits(triangles=2))


@pytest.mark.parametrize("nodes,roots,words", [
    ([{"children": [1]}, {"children": [0], "mesh": 0}], [0], "node 0 has two parents or is its own ancestor"),
    ([{"children": [2]}, {"children": [2]}, {"mesh": 0}], [0, 1], "node 2 has two parents"),
    ([{"children": [1, 1]}, {"mesh": 0}], [0], "node 1 has two parents"),
    ([{"children": [7]}], [0], "a child of node 0 must be an index below 1, got 7"),
    ([{"children": "x"}], [0], "node 0's children must be a list"),
    ([{"mesh": 3}], [0], "node 0's mesh must be an index below 1, got 3"),
    ([[1]], [0], "node 0 is not an object"),
])
def test_node_graphs_that_are_not_trees_are_refused(tmp_path, nodes, roots, words):
    path = write_glb(tmp_path / "g.glb", nodes, roots)
    with pytest.raises(MeshFileError, match="not a valid GLB file") as e:
        lines3d.load(path)
    assert words in str(e.value)


def test_nested_glb_json_is_refused_as_invalid(tmp_path):
    path = write_glb(tmp_path / "deep.glb", [], [], json_text="[" * 100_000 + "]" * 100_000)
    code, err = cli("draw", path.name, "-o", "deep.svg", cwd=tmp_path)
    assert code == 2 and err == ["lines3d: error: cannot read mesh file deep.glb: not a valid GLB file (its JSON is "
                                 "nested too deeply)"]


def test_flattening_matches_trimesh_on_a_scene_of_transforms(tmp_path):
    """Rotations, scales, a mirror (which reverses the winding), nesting and a mesh of two
    primitives: the same triangles, corner for corner in order, as trimesh's own scene dump."""
    import trimesh

    rng = np.random.default_rng(3)
    scene = trimesh.Scene()
    box, ico = trimesh.creation.box(), trimesh.creation.icosphere(1)
    scene.add_geometry(box, node_name="a", transform=trimesh.transformations.random_rotation_matrix(rng.random(3)))
    T = trimesh.transformations.compose_matrix(scale=[1, 2, 0.5], translate=[3, 0, 0])
    scene.add_geometry(ico, node_name="b", parent_node_name="a", transform=T)
    scene.add_geometry(box, node_name="mirror", parent_node_name="b", transform=np.diag([-1.0, 1, 1, 1]))
    path = tmp_path / "scene.glb"
    path.write_bytes(trimesh.exchange.gltf.export_glb(scene))
    mesh = lines3d.load(path)
    ref = trimesh.load(path, process=False).to_mesh()

    def triangles(V, F):  # each triangle as its corners from its smallest one on (winding kept), sorted
        T = np.round(V[F], 6)
        first = np.array([min(range(3), key=lambda j: tuple(t[j])) for t in T])
        T = np.stack([np.roll(t, -s, axis=0) for t, s in zip(T, first)])
        return T[np.lexsort(T.reshape(len(T), 9).T[::-1])]

    assert len(mesh.faces) == len(ref.faces) == 12 + 80 + 12
    assert np.allclose(triangles(mesh.vertices, mesh.faces), triangles(ref.vertices, ref.faces), atol=1e-6)


def test_limits_are_checked_and_parsed():
    assert glb.Limits.parse("instances=50000, depth=9") == glb.Limits(instances=50_000, depth=9)
    for text, words in [("nodes=0", "glb limit nodes must be an integer >= 1, got 0"),
                        ("depth=x", "glb limit depth must be an integer >= 1, got 'x'"),
                        ("width=3", "glb limits: unknown limit 'width' in 'width=3'; known: nodes, depth, instances, "
                                    "triangles")]:
        with pytest.raises(OptionError) as e:
            glb.Limits.parse(text)
        assert str(e.value) == words


# === 3. a mesh file rewritten while it is read ======================================================
def _ply(path, V, F):
    import trimesh

    trimesh.Trimesh(V, F, process=False).export(path)
    return open(path, "rb").read()


def test_a_file_rewritten_after_its_read_is_stored_under_its_own_bytes(tmp_path, monkeypatch):
    """An edit right after lines3d opened the file (which used to be between the hash and the read):
    the mesh read is the one the cache stores, under the key of the bytes read, never the new
    mesh under the old key (which made the old file later load silently wrong)."""
    from lines3d import mesh as mesh_module

    import meshes

    a, b = meshes.sphere(1.0, 2), meshes.torus(nu=24, nv=12)
    path = tmp_path / "m.ply"
    bytes_b = _ply(tmp_path / "b.ply", *b)
    bytes_a = _ply(path, *a)
    opened = []

    class Rewritten:  # the file as open() gives it, rewritten with mesh b when it is closed the first time
        def __init__(self, name, *args, **kw):
            self.fh = open(name, *args, **kw)
            self.name = os.fspath(name)

        def __getattr__(self, attr):
            return getattr(self.fh, attr)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()
            if self.name == str(path) and not opened:
                opened.append(self.name)
                with open(path, "wb") as fh:
                    fh.write(bytes_b)

    monkeypatch.setattr(mesh_module, "open", Rewritten, raising=False)
    cache = diskcache.DiskCache(tmp_path / "cache")
    got = lines3d.load(path, cache=cache)
    monkeypatch.undo()
    diskcache.flush()
    assert opened == [str(path)] and open(path, "rb").read() == bytes_b  # the edit happened
    assert len(got.faces) == len(a[1])  # the mesh of the bytes read
    # the cache holds the parsed file under a's bytes only; then b's file loads as b, and a's as a
    assert [n for n in os.listdir(cache.directory) if n.endswith(".npz")]
    assert len(lines3d.load(path, cache=cache).faces) == len(b[1])
    path.write_bytes(bytes_a)
    hits = cache.hits
    assert np.array_equal(lines3d.load(path, cache=cache).faces, got.faces)
    assert cache.hits > hits  # from the entry stored under a's bytes: it holds a


_TRUNCATING = r"""
import os, sys, threading, time, lines3d
from lines3d.errors import MeshFileError
path, a, b = sys.argv[1], open(sys.argv[2], 'rb').read(), open(sys.argv[3], 'rb').read()
stop = threading.Event()

def rewrite():  # truncate and rewrite the file in place, over and over
    while not stop.is_set():
        for data in (a, b):
            with open(path, 'r+b') as fh:
                fh.truncate(len(data) // 3)
                fh.seek(0)
                fh.write(data)
                fh.truncate(len(data))
            time.sleep(0.01)  # whole for a while: some loads read one version whole

t = threading.Thread(target=rewrite)
t.start()
sizes, errors = set(), 0
try:
    for i in range(int(sys.argv[5])):
        try:
            sizes.add(len(lines3d.load(path, cache=sys.argv[4]).faces))
        except MeshFileError:
            errors += 1
finally:
    stop.set()
    t.join()
print(sorted(sizes), errors)
"""


def test_a_file_truncated_and_rewritten_during_loads_never_kills_the_process(tmp_path):
    """The file was hashed through mmap: a truncation meanwhile killed the process with SIGBUS (3 of 6
    runs in the issue). Each load now gives one of the two meshes or a MeshFileError."""
    import meshes

    a, b = meshes.sphere(1.0, 5), meshes.torus(nu=200, nv=80)
    _ply(tmp_path / "a.ply", *a)
    _ply(tmp_path / "b.ply", *b)
    path = tmp_path / "m.ply"
    path.write_bytes((tmp_path / "a.ply").read_bytes())
    r = subprocess.run([sys.executable, "-c", _TRUNCATING, path, tmp_path / "a.ply", tmp_path / "b.ply",
                        tmp_path / "cache", "200"], capture_output=True, text=True, env=_env(), timeout=300)
    assert r.returncode == 0, (r.returncode, r.stderr[-2000:])
    sizes, errors = r.stdout.split("]")
    faces = {int(s) for s in sizes.strip("[ ").split(",") if s.strip()}
    assert faces <= {len(a[1]), len(b[1])} and faces, r.stdout
    print(f"loads: meshes of {sorted(faces)} faces, {errors.strip()} clean errors of 200")


# === 2. the disk cache and the user's files =========================================================
def _users_folder(d):
    """A folder of the user's own files, as the issue found them deleted: {name: bytes}."""
    os.makedirs(d, exist_ok=True)
    np.savez(os.path.join(d, "my_results.npz"), a=np.random.default_rng(0).random(300_000))  # 2.4 MB
    np.savez(os.path.join(d, "old.npz"), b=np.arange(10))
    with open(os.path.join(d, ".notes.tmp"), "w") as fh:
        fh.write("notes\n")
    for name in ("old.npz", ".notes.tmp"):
        os.utime(os.path.join(d, name), (0, 0))  # older than any stale-write bound
    return {name: open(os.path.join(d, name), "rb").read() for name in ("my_results.npz", "old.npz", ".notes.tmp")}


@pytest.mark.parametrize("how", ["--cache-dir", "LINES3D_CACHE_DIR"])
def test_a_cache_folder_of_the_users_files_is_refused_and_nothing_is_deleted(tmp_path, how):
    import meshes

    _ply(tmp_path / "t.ply", *meshes.torus(nu=40, nv=16))
    folder = tmp_path / "results"
    before = _users_folder(folder)
    assert os.path.getsize(folder / "my_results.npz") > 2_400_000
    args = ["--cache-dir", folder] if how == "--cache-dir" else []
    env = {"LINES3D_CACHE_SIZE": "1M"} | ({"LINES3D_CACHE_DIR": str(folder)} if how != "--cache-dir" else {})
    code, err = cli("draw", "t.ply", "-o", "t.svg", *args, cwd=tmp_path, **env)
    assert code == 2 and err == [f"lines3d: error: cache folder {folder} holds files lines3d did not write "
                                 "('.notes.tmp' and 2 more); give an empty folder, or one lines3d made, as the "
                                 "cache folder"]
    assert {name: (folder / name).read_bytes() for name in os.listdir(folder)} == before
    assert not (tmp_path / "t.svg").exists()
    # the same drawing with a folder of its own: it works, and marks it
    code, err = cli("draw", "t.ply", "-o", "t.svg", "--cache-dir", tmp_path / "cache", cwd=tmp_path,
                    LINES3D_CACHE_SIZE="1M")
    assert code == 0 and err == [] and (tmp_path / "cache" / diskcache.MARKER).is_file()
    assert any(n.endswith(".npz") for n in os.listdir(tmp_path / "cache"))


def test_eviction_deletes_only_the_caches_own_files(tmp_path):
    """Files the user put into the cache's own (marked) folder later are never evicted, stale or not."""
    from lines3d.diskcache import DiskCache

    cache = DiskCache(tmp_path / "cache", limit=200_000)
    assert cache.put("a" * 40, {"x": np.zeros(10_000)})  # creates and marks the folder
    before = _users_folder(cache.directory)  # 2.4 MB, far past the limit
    stale = tmp_path / "cache" / f".{'b' * 40}.k3j_x9.tmp"  # a write its process never finished
    stale.write_bytes(b"half")
    os.utime(stale, (0, 0))
    for i in range(5):
        assert cache.put(f"{i:040x}", {"x": np.zeros(10_000)})
    names = set(os.listdir(cache.directory))
    assert {n: (tmp_path / "cache" / n).read_bytes() for n in before} == before
    assert not stale.exists() and cache.total_bytes() <= cache.limit
    assert names - set(before) == {diskcache.MARKER} | {f"{i:040x}.npz" for i in range(5) if i >= 5 - 2}
    cache.clear()
    assert set(os.listdir(cache.directory)) == set(before) | {diskcache.MARKER}


def test_a_folder_of_cache_entries_alone_is_adopted(tmp_path):
    """A cache folder written before the marker existed holds only entries: it is taken as the cache's own."""
    from lines3d.diskcache import MARKER, DiskCache

    DiskCache(tmp_path / "old").put("c" * 40, {"x": np.zeros(3)})
    os.remove(tmp_path / "old" / MARKER)
    cache = DiskCache(tmp_path / "old")
    assert sorted(os.listdir(tmp_path / "old")) == [MARKER, "c" * 40 + ".npz"]
    assert np.array_equal(cache.get("c" * 40)["x"], np.zeros(3))
    (tmp_path / "old" / "mine.txt").write_text("the user's")  # later: still the cache's folder
    assert DiskCache(tmp_path / "old").get("c" * 40) is not None


# === 4. dashes / 7. style files nested or of the wrong type ==========================================
def _style_file(folder, name, text):
    path = os.path.join(folder, name)
    with open(path, "w") as fh:
        fh.write(text)
    return path


@pytest.mark.parametrize("name,text,message", [
    ("dash.json", '{"hidden": {"show": true, "dash": "0.001,0.001", "dashes": "split"}}',
     "hidden.dash lengths must be 0 or at least 0.1 px (0.026 mm), got '0.001,0.001'"),
    ("tiny.json", '{"hidden": {"show": true, "dash": [1e-7, 1]}}',
     "hidden.dash lengths must be 0 or at least 0.1 px (0.026 mm), got [1e-07, 1]"),
    ("kind.json", '{"kinds": {"contours": {"dash": "0.02mm,1mm"}}}',
     "kinds.contours.dash lengths must be 0 or at least 0.1 px (0.026 mm), got '0.02mm,1mm'"),
    ("deep.json", '{"kinds": ' * 100_000 + "1" + "}" * 100_000,
     "style file 'deep.json' is nested too deeply to be a style"),
    ("preset.json", '{"preset": {"x": 1}}',
     "unknown style preset {'x': 1}; presets: default, plotter, illustration, debug"),
    ("colour.json", '{"kinds": {"contours": {"color": ' + "[" * 500 + "]" * 500 + "}}}",
     "kinds.contours.color must be a colour ('#rrggbb', '#rgb' or a CSS name), got [[[...]]]"),
], ids=["dash", "tiny", "kind", "deep", "preset", "colour"])
def test_bad_style_files_exit_2_naming_the_field(tmp_path, name, text, message):
    _style_file(tmp_path, name, text)
    code, err = cli("draw", "--example", "torus", "-o", "t.svg", "--style", name, cwd=tmp_path)
    assert code == 2 and err == [f"lines3d: error: {message}"]
    assert not (tmp_path / "t.svg").exists()


def test_a_dash_at_the_floor_draws_and_zero_dots_stay_allowed():
    from lines3d.style import MIN_DASH, get_style

    st = get_style({"hidden": {"show": True, "dash": [MIN_DASH, 0, MIN_DASH], "dashes": "split"}})
    assert st.hidden.dash == (MIN_DASH, 0.0, MIN_DASH)
    assert get_style({"dash": "0,2"}).default.dash == (0.0, 2.0)  # dots (round caps) are not pieces


def test_split_dashes_are_bounded_in_pieces():
    from lines3d.plot import Strokes
    from lines3d.style import MAX_DASH_PIECES, _dash_split

    S = Strokes.from_list([np.array([[0.0, 0.0], [1000.0, 0.0]])])
    assert len(_dash_split(S, (1.0, 1.0))) == 500  # exactly the dashes of 1000 px
    long = Strokes.from_list([np.array([[0.0, 0.0], [0.5 * MAX_DASH_PIECES, 0.0]])])
    with pytest.raises(OptionError, match=rf"^hidden.dash 0.1,0.1 px would cut 1000000 px of hidden lines into "
                                          rf"more than {MAX_DASH_PIECES} dashes"):
        _dash_split(long, (0.1, 0.1))


def test_a_style_dict_nested_deeply_names_the_field_in_a_short_message():
    from lines3d.style import Style

    deep = "#000"
    for _ in range(100_000):
        deep = {"color": deep}
    with pytest.raises(OptionError) as e:
        Style.from_dict({"kinds": {"contours": deep}})
    assert str(e.value) == ("kinds.contours.color must be a colour ('#rrggbb', '#rgb' or a CSS name), got "
                            "{'color': {'color': {...}}}")


# === fuzz: style files and glb JSON =================================================================
LONG = bool(os.environ.get("LINES3D_LONG"))


def _fuzz_settings(n):
    from hypothesis import HealthCheck, settings

    return settings(max_examples=2000 if LONG else n, deadline=None, database=None, derandomize=not LONG,
                    suppress_health_check=list(HealthCheck))


def _json_values(keys):
    """Strategy: JSON values whose object keys are mostly from ``keys`` (the names the reader knows)."""
    from hypothesis import strategies as st

    scalars = (st.none() | st.booleans() | st.integers(-10**20, 10**20)
               | st.floats(allow_nan=True, allow_infinity=True)
               | st.sampled_from(["", "0.3mm", "1.5mm,1mm", "0,2", "#abc", "#123456", "red", "nan", "1e400px",
                                  "-1", "split", "svg", "plotter", "round", "1e-9in"])
               | st.text(max_size=12))
    key = st.sampled_from(keys) | st.text(max_size=8)
    return st.recursive(scalars, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(key, inner, max_size=5),
                        max_leaves=25)


_STYLE_KEYS = ["preset", "name", "color", "colour", "width", "opacity", "dash", "kinds", "hidden", "min_strength",
               "width_by_strength", "width_by_depth", "opacity_by_strength", "taper", "levels", "linecap",
               "linejoin", "show", "width_scale", "dashes", "contours", "creases", "ridges", "merged"]


def _style_docs():
    """Strategy: style documents whose keys each hold a plausible value (so that many are valid) or,
    now and then, any JSON value."""
    from hypothesis import strategies as st

    junk = _json_values(_STYLE_KEYS)
    length = st.floats(0.05, 20) | st.sampled_from(["0.3mm", "1px", "0.1in", "2cm", "0", "-1", "1e-3mm"])
    fraction = st.floats(-0.5, 1.5) | st.booleans()
    dash = st.none() | st.sampled_from(["1.5mm,1mm", "0,2", "0.1,0.1", "", "4 3 2"]) | st.lists(length, max_size=4)
    colour = st.sampled_from(["#000", "#1a2b3c", "red", "Blue", "#12345", "none"])
    line = st.fixed_dictionaries({}, optional={"color": colour, "width": length, "opacity": fraction, "dash": dash})
    hidden = st.booleans() | st.fixed_dictionaries({}, optional={
        "show": st.booleans(), "color": colour | st.none(), "width_scale": length, "opacity": fraction, "dash": dash,
        "dashes": st.sampled_from(["svg", "split", "dots"])})
    kinds = st.dictionaries(st.sampled_from(["contours", "creases", "ridges", "suggestive_contours", "merged", "x"]),
                            line | junk, max_size=3)
    values = {"preset": st.sampled_from(["default", "plotter", "illustration", "debug", "nope"]),
              "name": st.text(max_size=10), "color": colour, "width": length, "opacity": fraction, "dash": dash,
              "kinds": kinds, "hidden": hidden, "min_strength": fraction, "width_by_strength": fraction,
              "width_by_depth": fraction, "opacity_by_strength": fraction, "taper": length,
              "levels": st.integers(-1, 70), "linecap": st.sampled_from(["round", "butt", "square", "x"]),
              "linejoin": st.sampled_from(["round", "miter", "bevel", "x"])}
    return st.fixed_dictionaries({}, optional={k: v | junk if k in ("kinds", "hidden") else st.one_of(v, v, v, junk)
                                               for k, v in values.items()})


def test_fuzz_style_files_give_a_style_or_an_option_error(tmp_path):
    """Any JSON document as a style file: a Style, which writes an SVG and reads back from its to_dict()
    to write the same SVG, or an OptionError; never another exception."""
    from hypothesis import given

    from lines3d.style import Style, render_svg

    path = tmp_path / "fuzz.json"
    strokes = {"contours": [np.array([[0.0, 0.0], [30.0, 10.0], [60.0, 0.0]])]}

    @_fuzz_settings(300)
    @given(_style_docs() | _json_values(_STYLE_KEYS))
    def run(doc):
        path.write_text(json.dumps(doc))
        try:
            style = Style.load(path)
        except OptionError:
            return
        assert isinstance(style, Style)
        svg = render_svg(strokes, style=style)
        assert svg.startswith("<svg") and svg == render_svg(strokes, style=Style.from_dict(style.to_dict()))

    run()


_GLB_KEYS = ["nodes", "children", "mesh", "scene", "scenes", "matrix", "translation", "rotation", "scale", "meshes",
             "primitives", "attributes", "POSITION", "indices", "mode", "accessors", "count", "buffers", "uri"]


def test_fuzz_glb_node_trees_load_or_give_a_mesh_file_error(tmp_path):
    """Random node lists (children, meshes, transforms of any JSON type) around the one-triangle mesh:
    a Mesh, or a MeshFileError naming the file; never another exception."""
    from hypothesis import given, strategies as st

    path = tmp_path / "fuzz.glb"
    index = st.integers(-1, 6)
    node = st.fixed_dictionaries({}, optional={
        "children": st.lists(index, max_size=4) | _json_values(_GLB_KEYS),
        "mesh": index | _json_values(_GLB_KEYS),
        "translation": st.lists(st.floats(-1e300, 1e300), min_size=3, max_size=3) | _json_values(_GLB_KEYS),
        "scale": st.lists(st.floats(-4, 4), min_size=3, max_size=3),
        "rotation": st.lists(st.floats(-1, 1), min_size=4, max_size=4),
        "matrix": st.lists(st.floats(-2, 2), min_size=16, max_size=16) | _json_values(_GLB_KEYS)})

    @_fuzz_settings(200)
    @given(st.lists(node, max_size=6), st.lists(index, max_size=3))
    def run(nodes, roots):
        write_glb(path, nodes, roots)
        try:
            mesh = lines3d.load(path, glb_limits=glb.Limits(depth=4, instances=5))
        except MeshFileError as exc:
            assert str(path) in str(exc) and "\n" not in str(exc)
            return
        assert np.isfinite(mesh.vertices).all() and len(mesh.faces) >= 1

    run()


# === 10. the mode of a replaced output file =========================================================
def test_an_overwritten_output_keeps_its_mode(tmp_path):
    out = tmp_path / "t.svg"
    out.write_bytes(b"<svg>old</svg>")
    os.chmod(out, 0o600)
    code, err = cli("draw", "--example", "torus", "-o", out.name, cwd=tmp_path)
    assert code == 0 and err == []
    assert out.read_bytes().startswith(b"<svg") and out.stat().st_mode & 0o777 == 0o600


@pytest.mark.parametrize("umask,mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_a_new_output_follows_the_umask_and_a_replaced_one_keeps_its_mode(tmp_path, umask, mode):
    from lines3d.io import write_atomic

    old = os.umask(umask)
    try:
        write_atomic(tmp_path / "new.svg", b"new")
        (tmp_path / "kept.svg").write_bytes(b"old")
        os.chmod(tmp_path / "kept.svg", 0o640)
        write_atomic(tmp_path / "kept.svg", b"new")
    finally:
        os.umask(old)
    assert (tmp_path / "new.svg").stat().st_mode & 0o777 == mode
    assert (tmp_path / "kept.svg").stat().st_mode & 0o777 == 0o640 and (tmp_path / "kept.svg").read_bytes() == b"new"
    assert sorted(os.listdir(tmp_path)) == ["kept.svg", "new.svg"]


# === 6. an all-degenerate binary STL / 8, 9. STL encodings and absurd counts ========================
_STL = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attributes", "<u2")])


def _binary_stl(path, corners, count=None):
    t = np.zeros(len(corners), _STL)
    t["vertices"] = corners
    with open(path, "wb") as fh:
        fh.write(b"\0" * 80 + np.uint32(len(corners) if count is None else count).tobytes() + t.tobytes())
    return path


def test_an_all_degenerate_binary_stl_is_refused_early_in_bounded_memory(tmp_path):
    """1M triangles whose corners coincide (48 MB): refused with repair's own message, the peak growing by
    less than twice the file's size (the bytes read, and a chunk's comparisons). The issue's 200 MB file
    peaked at 3.2 GB; here its CLI run peaks at 355 MB of RSS in 2.1 s, against 3.1 GB and 21 s before."""
    m = 1_000_000
    corners = np.zeros((m, 3, 3), np.float32)
    corners[:, :, 0] = np.arange(m)[:, None]
    path = _binary_stl(tmp_path / "flat.stl", corners)
    size = os.path.getsize(path)
    out, peak = peak_growth(f"""
try:
    lines3d.load({str(path)!r})
except lines3d.errors.MeshFileError as exc:
    print(exc)""")
    assert out == [f"cannot read mesh file {path}: the mesh has no usable faces: all {m} faces repeat a vertex "
                   "(after welding identical positions)"]
    print(f"peak growth {peak:.0f} MB for a {size / 2**20:.0f} MB file")
    assert peak < 2 * size / 2**20


def test_a_binary_stl_reads_as_trimesh_reads_it(tmp_path):
    import trimesh

    import meshes

    V, F = meshes.sphere(1.0, 2)
    path = tmp_path / "s.stl"
    trimesh.Trimesh(V, F, process=False).export(path)
    ref = trimesh.load(path, process=False, force="mesh")
    from lines3d import stl

    got = stl.read_binary(path.read_bytes(), str(path))
    assert np.array_equal(got[0], ref.vertices) and np.array_equal(got[1], ref.faces)


_ASCII_STL = ("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
              "endsolid t\n")


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-le", "utf-16-be"])
def test_a_utf16_ascii_stl_is_read(tmp_path, encoding):
    (tmp_path / "a.stl").write_bytes(_ASCII_STL.encode("ascii"))
    (tmp_path / "u.stl").write_bytes(_ASCII_STL.encode(encoding))
    assert np.array_equal(lines3d.load(tmp_path / "u.stl").vertices, lines3d.load(tmp_path / "a.stl").vertices)


def test_utf16_text_outside_ascii_is_named(tmp_path):
    (tmp_path / "u.stl").write_bytes(_ASCII_STL.replace("solid t", "solid \u00e9t\u00e9").encode("utf-16"))
    with pytest.raises(MeshFileError) as e:
        lines3d.load(tmp_path / "u.stl")
    assert str(e.value) == (f"cannot read mesh file {tmp_path / 'u.stl'}: it is UTF-16 text with characters outside "
                            "ASCII (an ASCII STL must be plain ASCII)")


def test_absurd_header_counts_are_named(tmp_path):
    _binary_stl(tmp_path / "huge.stl", np.eye(3, dtype=np.float32)[None], count=2**32 - 1)
    (tmp_path / "short.stl").write_bytes(b"\x01\x02 not an stl!")
    (tmp_path / "big.ply").write_text("ply\nformat ascii 1.0\nelement vertex 2147483648\nproperty float x\n"
                                      "property float y\nproperty float z\nelement face 1\n"
                                      "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
                                      "3 0 1 2\n")
    os.makedirs(tmp_path / "out")
    code, err = cli("draw", "huge.stl", "short.stl", "big.ply", "-o", "out/", "--keep-going", cwd=tmp_path, timeout=60)
    assert code == 2 and err == [
        "lines3d: error: cannot read mesh file huge.stl: not a valid STL file (its binary header declares 4294967295 "
        "triangles, 214748364834 bytes, but the file has 134 bytes; nor is it ASCII STL text)",
        "lines3d: error: cannot read mesh file short.stl: not an STL file (14 bytes: shorter than a binary STL's "
        "84-byte header, and not ASCII STL text)",
        "lines3d: error: mesh file big.ply is truncated: its header declares 2147483648 vertex, 1 face elements, "
        "more than the 13 values the file holds"]
    assert os.listdir(tmp_path / "out") == []


# === 5. the image-size memory budget ================================================================
_DRAW_AT = """
import lines3d
mesh = lines3d.examples.mesh("torus")
def draw(w, h):
    cam = lines3d.Camera((0.6, 1.1, 4.0), (0, 0, 0), width=w, height=h)
    d = lines3d.extract(mesh, cam, lines=["contours", "creases", "suggestive_contours"], visibility=True)
    return len(d.svg(hidden=True))
draw(64, 48)  # kernels loaded, fields computed: what is left to measure is the image's
"""


@pytest.mark.parametrize("w,h", [(2048, 1024)] + ([(8192, 4096)] if LONG else []))
def test_the_per_pixel_buffers_fit_the_budget_at_the_largest_image(w, h):
    """The peak a drawing adds for its image, per pixel, times the largest image, is within the
    budget (at the limit itself with LINES3D_LONG=1: about 9 s and 2.3 GB)."""
    from lines3d.camera import MAX_PIXELS, PIXEL_BUDGET

    out, peak = peak_growth(f"print(draw({w}, {h}))", setup=_DRAW_AT, timeout=300)
    per_pixel = peak * 2**20 / (w * h)
    print(f"{w}x{h}: peak growth {peak:.0f} MB, {per_pixel:.0f} bytes a pixel, "
          f"{per_pixel * MAX_PIXELS / 1e9:.2f} GB at {MAX_PIXELS} pixels")
    assert int(out[0]) > 1000 and per_pixel * MAX_PIXELS <= PIXEL_BUDGET


def test_images_past_the_limit_are_refused_naming_it():
    from lines3d.camera import MAX_PIXELS

    assert MAX_PIXELS == 2**25
    lines3d.Camera((0, 0, 4), (0, 0, 0), width=8192, height=4096)
    with pytest.raises(lines3d.CameraError) as e:
        lines3d.Camera((0, 0, 4), (0, 0, 0), width=5793, height=5793)
    assert str(e.value) == ("image size 5793x5793 is too large: at most 33554432 pixels (e.g. 5792x5792 or "
                            "8192x4096)")


# === 11. far eyes, and well-formed but wrong cache entries ==========================================
def test_an_eye_too_far_for_floats_is_named_and_a_far_one_draws(tmp_path):
    code, err = cli("draw", "--example", "torus", "-o", "t.svg", "--eye=1e308,0,0", "--target=-1e308,0,0",
                    cwd=tmp_path)
    assert code == 2 and err == ["lines3d: error: eye (1e+308, 0, 0) and target (-1e+308, 0, 0) are too far apart: "
                                 "their distance is past the largest float"]
    cam = lines3d.Camera((1e300, 1e300, 1e300), (0, 0, 0))  # was: 'parallel to the view direction (-0, -0, -0)'
    assert np.allclose(cam.forward, -np.ones(3) / np.sqrt(3), rtol=0, atol=1e-15)
    assert cam.distance == pytest.approx(np.sqrt(3) * 1e300, rel=1e-15)


def _tamper(folder, member, value):
    """Rewrite every entry in ``folder`` that holds a non-empty ``member``, under its own key, with
    ``value(old)`` in its place: well-formed, right key, wrong content. Returns how many."""
    n = 0
    for name in os.listdir(folder):
        if not name.endswith(".npz"):
            continue
        with np.load(os.path.join(folder, name)) as z:
            d = {k: z[k] for k in z.files}
        if member in d and d[member].size:
            d[member] = value(d[member])
            np.savez(os.path.join(folder, name), **d)
            n += 1
    return n


def _nan_first(a):
    a = a.copy()
    a.reshape(-1)[0] = np.nan
    return a


@pytest.mark.parametrize("member,value", [
    ("points", _nan_first),                               # the polylines of the view-independent lines
    ("feature_size", lambda a: np.float64(1e300)),        # curvature: ended in an OverflowError
    ("feature_size", lambda a: np.float64(-1.0)),
    ("mean_edge_length", lambda a: np.float64(1e300)),    # the smooth surface
    ("mean_edge_length", lambda a: np.float64(np.nan)),
    ("attr:strength", _nan_first),
], ids=["nan-points", "huge-fs", "negative-fs", "huge-edge", "nan-edge", "nan-strength"])
def test_wrong_cache_entries_are_rejected_and_recomputed(tmp_path, member, value):
    """Each tampered entry counts as a miss, is recomputed, and the drawing is the one of a cold run."""
    from lines3d.diskcache import DiskCache, flush

    import meshes

    path = tmp_path / "t.ply"
    _ply(path, *meshes.torus(nu=40, nv=16))
    cam = lines3d.Camera((0.6, 1.1, 4.0), (0, 0, 0), width=200, height=150)
    kinds = ["contours", "creases", "boundaries", "ridges", "suggestive_contours"]

    def svg(cache):
        mesh = lines3d.load(path, cache=cache)
        return lines3d.extract(mesh, cam, lines=kinds, ridge_threshold=0.01).svg(hidden=True)

    cold = svg(None)
    cache = DiskCache(tmp_path / "cache")
    assert svg(cache) == cold
    flush()
    assert _tamper(cache.directory, member, value) >= 1
    again = DiskCache(tmp_path / "cache")
    assert svg(again) == cold and again.rejected >= 1


def test_fuzz_glb_documents_load_or_give_a_mesh_file_error(tmp_path):
    """The one-triangle glb with any of its top-level members (scenes, scene, nodes, meshes, accessors,
    buffer views, buffers) replaced by any JSON value: a Mesh, or a MeshFileError naming the file."""
    from hypothesis import given, strategies as st

    path = tmp_path / "fuzz.glb"
    write_glb(path, [{"mesh": 0}], [0])
    base = json.loads(path.read_bytes()[20:20 + struct.unpack_from("<I", path.read_bytes(), 12)[0]])
    members = ["scenes", "scene", "nodes", "meshes", "accessors", "bufferViews", "buffers"]

    @_fuzz_settings(200)
    @given(st.dictionaries(st.sampled_from(members), _json_values(_GLB_KEYS), max_size=3))
    def run(changes):
        write_glb(path, [], [], json_text=json.dumps(dict(base, **changes)))
        try:
            mesh = lines3d.load(path)
        except MeshFileError as exc:
            assert str(path) in str(exc) and "\n" not in str(exc)
            return
        assert np.isfinite(mesh.vertices).all() and len(mesh.faces) >= 1

    run()
