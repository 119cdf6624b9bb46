"""Hostile input (issue 22): bounded time and memory, clear errors, nothing of the user's deleted.

Each case is built in the test. Each asserts an exact outcome: the exit code and the one line on
stderr, the files present or absent, and the peak memory where a bound is stated (measured in a
subprocess, as growth of its peak RSS over the peak after its imports).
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
from lines3d import glb
from lines3d.errors import MeshFileError, OptionError
from test_batch import _env  # the environment of a child lines3d process


def cli(*args, cwd, timeout=120, **env):
    """``python -m lines3d ARGS`` in ``cwd``: (exit code, stderr lines)."""
    r = subprocess.run([sys.executable, "-m", "lines3d", *map(str, args)], cwd=cwd, capture_output=True, text=True,
                       env=_env(**env), timeout=timeout)
    return r.returncode, r.stderr.splitlines()


def peak_growth(code, timeout=120):
    """Run ``code`` (which may use ``lines3d``) in a fresh interpreter: (its stdout, the growth of its
    peak RSS in MB while it ran, over the peak after the imports)."""
    prog = ("import resource, sys, lines3d, lines3d.glb, trimesh\n"
            "before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
            + code +
            "\nprint('PEAK', (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024)\n")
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
    assert peak < 400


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
