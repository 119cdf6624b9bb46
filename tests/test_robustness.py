"""Bad input is refused with a clear error; ugly meshes still draw, finitely and without warnings.

Also: the mesh repair (weld, degenerate and duplicated faces, coherent winding), safe loading,
safe output, SVG escaping, and a property-based test over random triangle soups and randomly
damaged analytic meshes.

The default run takes about 20 s. A longer property run (3000 examples per strategy) and the
2M-face size test are selected by an environment variable::

    LINES3D_LONG=1 python -m pytest tests/test_robustness.py -q

Known bugs in files this test does not own can be listed in ``KNOWN_BUGS`` while a fix is
pending: the property test then tolerates exactly those (none at present).
Each bug it found has a regression test with a minimal repro at the end of the property section.
"""
import errno
import logging
import os
import re
import time
import traceback
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import lines3d
import meshes
from lines3d.mesh import RepairReport, repair

LONG = bool(os.environ.get("LINES3D_LONG"))
ALL = list(lines3d.kinds())
SVG = "{http://www.w3.org/2000/svg}"
W, H = 160, 120


def cam(eye=(0.6, 1.1, 4.0), target=(0, 0, 0), **kw):
    return lines3d.Camera(eye, target, width=kw.pop("width", W), height=kw.pop("height", H), **kw)


def strict_extract(mesh, camera, lines=ALL, visibility=True, **options):
    """extract() with every warning an error; checks that everything drawn is finite and the
    SVG parses. Returns (Drawing, svg text with hidden layers)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d = lines3d.extract(mesh, camera, lines=lines, visibility=visibility, **options)
        svg = d.svg(hidden=True)
    for kind in d.kinds:
        for hidden in (False, True):
            P = d.lines(kind, hidden)
            assert np.isfinite(P.points).all(), f"{kind}: non-finite points"
            for name, v in P.attrs.items():
                assert np.isfinite(v).all(), f"{kind}.{name}: non-finite values"
    assert not re.search(r"nan|inf", svg, re.I), "NaN or inf in the SVG"
    root = ET.fromstring(svg)
    for el in root.iter():
        if el.tag in (SVG + "polyline", SVG + "polygon"):
            xy = np.array([float(x) for x in re.split(r"[\s,]+", el.get("points").strip())])
            assert np.isfinite(xy).all()
            assert np.all(xy >= -max(W, H) * 1.01) and np.all(xy <= 3 * max(W, H)), "outside the clip box"
    return d, svg


@pytest.fixture(scope="module")
def sphere():
    V, F = meshes.sphere(1.0, 3)
    Vp, _ = meshes.perturb(V, F, jitter=0.02, seed=5)
    return Vp, F


@pytest.fixture(scope="module")
def reference(sphere):
    """The clean sphere's drawing: (Drawing, svg)."""
    return strict_extract(sphere, cam())


# === must be rejected ===============================================================================
V4 = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
F4 = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


@pytest.mark.parametrize("vertices,faces,words", [
    (np.zeros((0, 3)), np.zeros((0, 3), int), ["no faces"]),
    (V4, np.zeros((0, 3), int), ["no faces"]),
    (V4, np.array([[0, 1, 2, 3]]), ["(m, 3)", "(1, 4)"]),
    (V4, np.array([[True, False, True]]), ["integers", "bool"]),
    (V4, np.array([[0, 1, 2.5]]), ["integers"]),
    (V4, np.array([[0, 1, 4]]), ["[0, 3]", "4"]),
    (V4, np.array([[0, -2, 1]]), ["[0, 3]", "-2"]),
    (V4, np.array([[0, 1, 2**40]]), ["[0, 3]", str(2**40)]),
    (np.array([[0, 0, 0], [1, 0, 0], [0, np.inf, 0]]), [[0, 1, 2]], ["finite", "vertex 2", "inf"]),
    (np.array([[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]]), [[0, 1, 2]], ["finite", "vertex 1", "nan"]),
])
def test_mesh_is_rejected_naming_the_value(vertices, faces, words):
    with pytest.raises(lines3d.MeshError) as err:
        lines3d.Mesh(vertices, faces)
    for w in words:
        assert w in str(err.value), f"{w!r} not in {str(err.value)!r}"


def test_mesh_of_only_degenerate_faces_is_rejected():
    """Every face repeats a vertex (after welding): nothing is left to draw."""
    with pytest.raises(lines3d.MeshError, match="no usable faces: all 2 faces"):
        repair(lines3d.Mesh(np.zeros((4, 3)), [[0, 1, 2], [1, 2, 3]]))
    with pytest.raises(lines3d.MeshError, match="no usable faces"):
        lines3d.extract((V4, [[0, 0, 1]]), cam())


@pytest.mark.parametrize("opt", ["sc_threshold", "ridge_threshold", "ar_threshold", "min_strength", "smoothing",
                                 "min_length"])
@pytest.mark.parametrize("value", [-0.5, float("nan"), float("inf"), -float("inf")])
def test_negative_or_non_finite_thresholds_are_rejected(sphere, opt, value):
    with pytest.raises(lines3d.OptionError, match=opt) as err:
        lines3d.extract(sphere, cam(), **{opt: value})
    assert str(value) in str(err.value)


def test_unknown_kind_lists_the_known_ones(sphere):
    with pytest.raises(lines3d.OptionError) as err:
        lines3d.extract(sphere, cam(), lines="contours,ridgez")
    assert "'ridgez'" in str(err.value) and all(k in str(err.value) for k in ALL)


@pytest.mark.parametrize("call,word", [
    (lambda: lines3d.Camera((0, 0, 5), width=100000, height=100000), "too large"),
    (lambda: lines3d.Camera((0, 0, 5), width=True), "width"),
    (lambda: lines3d.Camera((0, 0, 5), fov="wide"), "fov"),
    (lambda: lines3d.Camera.fit((V4, F4), fov=None), "fov"),
    (lambda: lines3d.Camera.fit((V4, F4), projection="fisheye"), "projection"),
    (lambda: lines3d.Camera.fit((V4, F4), margin=0.5), "margin"),
    (lambda: lines3d.Camera.fit((V4, F4), margin=-0.1), "margin"),
    (lambda: lines3d.Camera.fit((V4, F4), direction=(0, np.nan, 1)), "direction"),
    (lambda: lines3d.Camera((0, 0, 5), projection="orthographic", view_height=-2.0), "view_height"),
])
def test_camera_is_rejected(call, word):
    """(eye == target, up along the view, fov <= 0 or >= 180, width/height <= 0 and orthographic
    view_height <= 0 are covered value by value in test_api.py.)"""
    with pytest.raises(lines3d.CameraError, match=word):
        call()


# --- files -------------------------------------------------------------------------------------------
def _glb(path, external=True):
    """A binary glTF triangle whose buffer is in ``data.bin`` beside it (or embedded)."""
    import json
    import struct

    blob = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes() + np.arange(3, dtype=np.uint32).tobytes()
    doc = {"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "scene": 0, "nodes": [{"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
           "buffers": [{"byteLength": len(blob)}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                           {"buffer": 0, "byteOffset": 36, "byteLength": 12}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "max": [1, 1, 0],
                          "min": [0, 0, 0]}, {"bufferView": 1, "componentType": 5125, "count": 3, "type": "SCALAR"}]}
    if external:
        doc["buffers"][0]["uri"] = "data.bin"
        (path.parent / "data.bin").write_bytes(blob)
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    chunks = struct.pack("<I4s", len(js), b"JSON") + js
    if not external:
        blob += b"\0" * (-len(blob) % 4)
        chunks += struct.pack("<I4s", len(blob), b"BIN\0") + blob
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks)


def bad_files(d):
    """Write the bad mesh files into folder ``d``: {file name: words its error must contain}."""
    import trimesh

    rng = np.random.default_rng(0)
    ico = trimesh.creation.icosphere(subdivisions=1)
    cases = {}
    for ext in ("ply", "obj", "stl", "off", "glb"):
        (d / f"noise.{ext}").write_bytes(rng.integers(0, 256, 3000, dtype=np.uint8).tobytes())
        cases[f"noise.{ext}"] = ["noise." + ext]
    ico.export(d / "bin.ply")
    (d / "trunc-bin.ply").write_bytes((d / "bin.ply").read_bytes()[:700])
    ico.export(d / "asc.ply", encoding="ascii")
    (d / "trunc-asc.ply").write_bytes((d / "asc.ply").read_bytes()[:900])
    ico.export(d / "ok.obj")
    (d / "trunc.obj").write_bytes((d / "ok.obj").read_bytes()[:-7])
    for name in ("bin.ply", "asc.ply", "ok.obj"):
        (d / name).unlink()
    cases.update({"trunc-bin.ply": ["trunc-bin.ply"], "trunc-asc.ply": ["trunc-asc.ply"], "trunc.obj": ["trunc.obj"]})
    (d / "empty.off").write_bytes(b"")
    cases["empty.off"] = ["empty"]
    (d / "folder.obj").mkdir()
    cases["folder.obj"] = ["directory"]
    cases["missing.ply"] = ["not found"]
    for ext in ("gltf", "dae", "3mf", "zip", "py"):
        (d / f"scene.{ext}").write_text("v 0 0 0\n")
        cases[f"scene.{ext}"] = ["unsupported", f".{ext}", ".obj"]
    (d / "noext").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    cases["noext"] = ["unsupported", "no extension"]
    (d / "zero-index.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n")
    cases["zero-index.obj"] = ["index 0", "line 4"]
    (d / "out-of-range.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    cases["out-of-range.obj"] = ["out-of-range.obj"]
    (d / "nan.obj").write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    cases["nan.obj"] = ["finite", "vertex 1"]
    (d / "huge-count.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000000\n"
                                       b"property float x\nproperty float y\nproperty float z\nelement face 1\n"
                                       b"property list uchar int vertex_indices\nend_header\n" + b"\0" * 64)
    cases["huge-count.ply"] = ["huge-count.ply"]
    (d / "points.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                   b"property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n")
    cases["points.ply"] = ["points.ply"]
    _glb(d / "external.glb")
    cases["external.glb"] = ["another file", "data.bin"]
    return cases


@pytest.fixture(scope="module")
def bad_folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad-meshes")
    return d, bad_files(d)


def test_bad_files_raise_mesh_file_error_naming_the_file(bad_folder):
    d, cases = bad_folder
    for name, words in cases.items():
        path = d / name
        with pytest.raises(lines3d.MeshFileError) as err:
            lines3d.load(path)
        msg = str(err.value)
        assert name in msg, f"{name}: {msg!r} does not name the file"
        assert "\n" not in msg, msg
        for w in words:
            assert w in msg, f"{name}: {w!r} not in {msg!r}"


def test_load_reads_only_the_file_itself(tmp_path):
    """trimesh given the path would follow the glTF buffer URI (it loads this file); load() must not.
    An OBJ's mtllib is not opened either."""
    import trimesh

    _glb(tmp_path / "external.glb")
    assert len(trimesh.load(tmp_path / "external.glb", force="mesh").faces) == 1  # the risk is real
    with pytest.raises(lines3d.MeshFileError, match="another file"):
        lines3d.load(tmp_path / "external.glb")
    _glb(tmp_path / "inside.glb", external=False)
    assert len(lines3d.load(tmp_path / "inside.glb").faces) == 1
    (tmp_path / "m.obj").write_text("mtllib /dev/zero\nusemtl x\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert len(lines3d.load(tmp_path / "m.obj").faces) == 1  # /dev/zero is never read (it would never end)


# --- output ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small_drawing(sphere):
    return lines3d.extract(sphere, cam(), lines=["contours"])


def test_missing_output_directory(tmp_path, small_drawing):
    with pytest.raises(lines3d.OutputError, match="does not exist"):
        small_drawing.to_svg(tmp_path / "nope" / "x.svg")
    assert os.listdir(tmp_path) == []


def test_unwritable_output_directory_is_detected_by_trying(tmp_path, small_drawing, monkeypatch):
    """As root os.access() says yes to any folder: the check must attempt the write."""
    import tempfile

    old = tmp_path / "old.svg"
    old.write_bytes(b"previous")

    def refuse(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    with pytest.raises(lines3d.OutputError, match="not writable.*Permission denied"):
        small_drawing.to_svg(old)
    with pytest.raises(lines3d.OutputError, match="not writable"):
        lines3d.io.check_writable(tmp_path / "new.svg")
    assert old.read_bytes() == b"previous" and sorted(os.listdir(tmp_path)) == ["old.svg"]


@pytest.mark.parametrize("where", ["write", "fsync", "replace"])
def test_a_failure_mid_write_leaves_the_old_file(tmp_path, small_drawing, monkeypatch, where):
    import lines3d.io as lio

    old = tmp_path / "d.svg"
    old.write_bytes(b"previous drawing")

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    if where == "write":
        real = os.fdopen

        class Half:
            def __init__(self, fh):
                self.fh = fh

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                self.fh.close()

            def write(self, data):
                self.fh.write(data[: len(data) // 2])
                self.fh.flush()
                full()

        monkeypatch.setattr(lio.os, "fdopen", lambda fd, mode: Half(real(fd, mode)))
    else:
        monkeypatch.setattr(lio.os, where, full)
    with pytest.raises(lines3d.OutputError, match="No space left"):
        small_drawing.to_svg(old)
    assert old.read_bytes() == b"previous drawing"
    assert sorted(os.listdir(tmp_path)) == ["d.svg"], "the temporary file is removed"


def test_an_interrupt_mid_write_leaves_the_old_file(tmp_path, small_drawing, monkeypatch):
    import lines3d.io as lio

    old = tmp_path / "d.svg"
    old.write_bytes(b"previous drawing")

    def interrupt(*a):
        raise KeyboardInterrupt

    monkeypatch.setattr(lio.os, "replace", interrupt)
    with pytest.raises(KeyboardInterrupt):
        small_drawing.to_svg(old)
    assert old.read_bytes() == b"previous drawing" and sorted(os.listdir(tmp_path)) == ["d.svg"]


# === must still draw =================================================================================
def _faces_equal_up_to_rotation(A, B):
    """Same triangles with the same winding (each row may start at another corner)."""
    rot = [np.roll(B, -k, axis=1) for k in range(3)]
    return all(any(np.array_equal(a, r[i]) for r in rot) for i, a in enumerate(A))


def test_inconsistent_winding_is_oriented_and_logged(sphere, reference, caplog):
    V, F = sphere
    G, flip = meshes.flip_faces(F, 0.35, seed=1)
    with caplog.at_level(logging.INFO, logger="lines3d"):
        mesh = lines3d.Mesh(V, G)
        d, svg = strict_extract(mesh, cam())
    assert np.array_equal(mesh.cleaned().faces, F)
    assert mesh.repair_report.flipped_faces == flip.sum()
    assert svg == reference[1], "the repaired mesh draws exactly like the clean one"
    assert any(f"flipped {flip.sum()} faces" in r.getMessage() for r in caplog.records), caplog.text
    assert all(r.levelno < logging.WARNING for r in caplog.records), "a repair is not an error"


def test_inside_out_closed_mesh_is_turned_outward(sphere, reference):
    V, F = sphere
    mesh = lines3d.Mesh(V, F[:, [0, 2, 1]])
    d, svg = strict_extract(mesh, cam())
    assert np.array_equal(mesh.cleaned().faces, F) and mesh.repair_report.reversed_components == 1
    assert svg == reference[1]
    assert len(d.polylines("contours")) == 1, "inside out, kr < 0 trimmed the whole contour away"


def test_orientation_per_component_with_mixed_shapes():
    """Twelve components, closed and open, 40% of faces flipped: each closed one ends outward
    (positive volume), open ones keep their majority winding; no inconsistent edge is left."""
    parts = [meshes.sphere(1, 2), meshes.torus(nu=30, nv=12), meshes.cylinder(nu=20, nz=6), meshes.cube(1, 2)]
    Vs, Fs, off = [], [], 0
    for k, (v, f) in enumerate(parts * 3):
        Vs.append(v + 4.0 * k)
        Fs.append(f + off)
        off += len(v)
    V, F = np.vstack(Vs), np.vstack(Fs)
    G, _ = meshes.flip_faces(F, 0.4, seed=3)
    fixed, report = repair(lines3d.Mesh(V, G))
    assert report.components == 12 and report.non_orientable_edges == 0
    assert _faces_equal_up_to_rotation(fixed.faces, F)
    assert ((fixed.edge_face_count == 2) & ~fixed._topology[4]).sum() == 0


def test_repair_options_opt_out_and_the_result_counts_as_clean(sphere):
    V, F = sphere
    G, flip = meshes.flip_faces(F, 0.2, seed=9)
    kept, report = repair((V, G), orient=False)
    assert report.flipped_faces == 0 and np.array_equal(kept.faces, G)
    assert kept.cleaned() is kept, "extract() draws a repair() result as it is"
    fixed, report = repair((V, G))
    assert report.flipped_faces == flip.sum() and fixed.cleaned() is fixed
    assert isinstance(report, RepairReport) and report.changed and report.messages()
    clean = lines3d.Mesh(V, F)
    assert clean.cleaned() is clean and not clean.repair_report.changed


def test_non_orientable_strip_draws_and_says_so(caplog):
    V, F = meshes.mobius()
    with caplog.at_level(logging.INFO, logger="lines3d"):
        mesh = lines3d.Mesh(V, F)
        d, _ = strict_extract(mesh, lines3d.Camera.fit(mesh, direction=(0.2, 0.5, 1), width=W, height=H),
                              visibility=False)
    assert mesh.repair_report.non_orientable_edges == 1
    assert "non-orientable" in caplog.text
    assert len(d.polylines("boundaries")) == 1, "a Moebius strip has one boundary loop"


@pytest.mark.parametrize("damage", ["duplicated faces", "reversed duplicates", "unreferenced vertices",
                                    "repeated-vertex faces", "all of them"])
def test_damage_that_repair_undoes_exactly(sphere, reference, damage):
    V, F = sphere
    rng = np.random.default_rng(7)
    G, U = F, V
    if damage in ("duplicated faces", "all of them"):
        G = np.vstack([G, F[rng.integers(0, len(F), 40)]])
    if damage in ("reversed duplicates", "all of them"):
        G = np.vstack([G, F[rng.integers(0, len(F), 40)][:, ::-1]])
    if damage in ("repeated-vertex faces", "all of them"):
        G = np.vstack([G, [[3, 3, 4], [5, 6, 5], [7, 7, 7]]])
    if damage in ("unreferenced vertices", "all of them"):
        U = np.vstack([V, rng.normal(size=(30, 3)) * 50])  # far away: Camera.fit would see them
    mesh = lines3d.Mesh(U, G)
    assert np.array_equal(mesh.cleaned().faces, F)
    d, svg = strict_extract(mesh, cam())
    assert svg == reference[1]


def test_soup_is_welded(sphere, reference):
    from scipy.spatial import cKDTree

    V, F = sphere
    Vs, Fs = meshes.soup(V, F)
    mesh = lines3d.Mesh(Vs, Fs)
    assert mesh.repair_report.welded_vertices == len(Vs) - len(V)
    d, _ = strict_extract(mesh, cam())
    ref = reference[0]
    for kind in ("contours", "boundaries", "creases"):
        a, b = d.lines(kind).points, ref.lines(kind).points
        assert len(d.polylines(kind)) == len(ref.polylines(kind)), kind
        if len(b):  # the same points (edge crossings may be evaluated from the other end: 1e-12)
            assert cKDTree(b).query(a)[0].max() < 1e-9 and cKDTree(a).query(b)[0].max() < 1e-9, kind


def test_zero_area_and_sliver_faces(sphere):
    """A T-junction closed by a zero-area face, or by a needle of area 1e-12: the surface stays
    closed, the contour one loop, and the needle does not draw its edge as a crease."""
    V, F = sphere
    for lift in (0.0, 1e-9):
        V2, F2 = meshes.split_with_zero_area_face(V, F, face=10)
        V2[-1] *= 1 + lift
        mesh = lines3d.Mesh(V2, F2)
        assert mesh.boundary_edges().sum() == 0
        d, _ = strict_extract(mesh, cam(eye=V2[-1] * 4 + 0.3))
        assert len(d.polylines("contours")) == 1
        assert d.polylines("creases") == [] and d.polylines("boundaries") == []


def test_non_manifold_fin(sphere):
    V, F = sphere
    V2, F2 = meshes.with_fin(V, F, face=0)
    mesh = lines3d.Mesh(V2, F2)
    assert (mesh.edge_face_count == 3).sum() == 1
    d, _ = strict_extract(mesh, lines3d.Camera.fit(mesh, direction=(0.3, 0.2, 1), width=W, height=H),
                          visibility=False)
    assert len(d.polylines("boundaries")) == 1  # the fin's two free edges, one path
    assert len(d.polylines("contours")) >= 1


def test_holes_and_open_boundaries(sphere):
    V, F = meshes.with_holes(*sphere, centres=[[0, 0, 1], [1, 0, 0]], radius=0.3)
    d, _ = strict_extract((V, F), cam(eye=(3, 0.5, 3)), visibility=False)
    b = d.lines("boundaries")
    assert len(b) == 2 and b.closed.all(), "two holes, two closed boundary loops"


def test_several_components_and_a_single_triangle(sphere):
    V, F = sphere
    two = (np.vstack([V - (1.5, 0, 0), V + (1.5, 0, 0)]), np.vstack([F, F + len(V)]))
    d, _ = strict_extract(two, cam(eye=(0, 0, 9)), visibility=False)
    assert len(d.polylines("contours")) == 2
    tri = (np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    d, _ = strict_extract(tri, cam(eye=(0.3, 0.3, 3), target=(0.3, 0.3, 0)))
    b = d.lines("boundaries")
    assert len(b) == 1 and b.closed[0]
    assert d.polylines("contours") == [] and d.polylines("creases") == []
    (loop,) = d.polylines("boundaries")  # the triangle's three edges, no more, no less
    assert abs(_length([loop]) - (2 + np.sqrt(2))) < 1e-9 and np.allclose(loop[:, 2], 0)
    assert np.all((loop[:, 0] > -1e-12) & (loop[:, 1] > -1e-12) & (loop[:, 0] + loop[:, 1] < 1 + 1e-12))
    assert np.all(np.min(np.abs([loop[:, 0], loop[:, 1], loop[:, 0] + loop[:, 1] - 1]), axis=0) < 1e-12)


@pytest.mark.parametrize("direction", [(0.3, 0.4, 1.0), (0.0, 0.0, 1.0), (1.0, 0.1, 0.05)])
def test_flat_sheet_where_curvature_fields_are_zero_over_zero(direction):
    """A flat square (jittered within its plane, turned off the axes): k1 = k2 = 0 and kr = 0
    everywhere, so suggestive contours (kr = 0), ridges and apparent ridges are all 0/0 cases and
    n.v is constant. Nothing may be drawn but the boundary, one closed loop of length 8, and the
    outline of the sheet's footprint (silhouette), one closed loop."""
    V, F = meshes.height_field(lambda x, y: 0 * x, -1, 1, -1, 1, 12, 12)
    rng = np.random.default_rng(4)
    inner = np.all(np.abs(V[:, :2]) < 1 - 1e-9, axis=1)
    V[inner, :2] += rng.uniform(-0.03, 0.03, (inner.sum(), 2))
    R = meshes.rotation(seed=2)
    U = V @ R.T
    d, _ = strict_extract((U, F), lines3d.Camera.fit((U, F), direction=np.array(direction) @ R.T, width=W, height=H))
    for kind in d.kinds:
        if kind not in ("boundaries", "silhouette"):
            assert d.polylines(kind) == [] and d.polylines(kind, hidden=True) == [], kind
    s = d.lines("silhouette")
    assert len(s) == 1 and s.closed[0] and not len(d.lines("silhouette", hidden=True))
    b = d.lines("boundaries")
    assert len(b) == 1 and b.closed[0] and abs(_length(d.polylines("boundaries")) - 8.0) < 1e-9


def test_camera_inside_a_closed_mesh(sphere):
    """Inside a sphere everything faces away: no contour. Inside a box room the walls' creases
    are drawn, clipped at the near plane and at the image margin."""
    d, _ = strict_extract(sphere, cam(eye=(0.1, 0.2, 0.3), target=(1, 0.3, 0.2)))
    assert d.polylines("contours") == []
    room = meshes.cube(2.0, 4)
    for vis in (True, False):
        d, svg = strict_extract(room, cam(eye=(0.1, 0.2, 0.3), target=(1, 0.3, 0.2)), lines=["creases", "contours"],
                                visibility=vis)
        assert len(d.polylines("creases")) >= 4 and "<polyline" in svg


@pytest.mark.parametrize("fov", [30.0, 100.0])
def test_inside_a_room_every_wall_edge_in_front_of_the_eye_is_visible(fov):
    """In a convex room nothing hides anything: the creases are the cube's 12 edges whole; the
    visible ones are the parts in front of the eye plane (closed-form lengths), the hidden ones the
    parts behind it. Where an edge crosses the eye plane it projects to infinity, so the split there
    is only as fine as the samples (measured 1e-4 of the length), far outside the image: inside the
    image nothing is hidden."""
    eye, target = np.array([0.1, 0.2, 0.3]), np.array([1.0, 0.3, 0.2])
    camera = lines3d.Camera(eye, target, fov=fov, width=W, height=H)
    d, _ = strict_extract(meshes.cube(2.0, 4), camera, lines=["creases", "contours"])
    assert d.polylines("contours") == [] and d.polylines("contours", hidden=True) == []
    forward = (target - eye) / np.linalg.norm(target - eye)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    edges = [(i, j) for i in range(8) for j in range(i + 1, 8) if np.abs(corners[i] - corners[j]).sum() == 2]
    front = 0.0
    for i, j in edges:  # depth is linear along an edge: the share in front of the eye is exact
        zi, zj = (corners[[i, j]] - eye) @ forward
        t = np.clip(zi / (zi - zj), 0, 1) if zi != zj else float(zi > 0)
        front += 2 * (t if zi > 0 else 1 - t)
    vis, hid = d.polylines("creases"), d.polylines("creases", hidden=True)
    assert len(vis) == len(hid) == 8  # 4 far-wall edges + 4 receding ones in front, 8 pieces behind
    assert abs(_length(vis) + _length(hid) - 24.0) < 1e-9, "the 12 edges, each drawn once"
    assert abs(_length(vis) - front) < 3e-4 * front, (_length(vis), front)
    for P, hidden in ((vis, False), (hid, True)):
        pts = np.vstack(P)
        assert np.all((np.abs(np.abs(pts) - 1) < 1e-9).sum(axis=1) >= 2), "every point on a cube edge"
        z = (pts - eye) @ forward
        assert np.all(z < 1e-3) if hidden else np.all(z > 0)
    h = np.vstack(hid)
    px = camera.project(h[(h - eye) @ forward > 0])
    assert not np.any((px[:, 0] >= 0) & (px[:, 0] <= W) & (px[:, 1] >= 0) & (px[:, 1] <= H)), "hidden in the image"


@pytest.mark.parametrize("scale,shift", [(1e-6, 0.0), (1e6, 0.0), (1e-2, 1e5)])
def test_scale_and_position_do_not_matter(sphere, scale, shift):
    """The fitted view of a scaled or far-away sphere is the same picture (to 1e-3 px)."""
    from scipy.spatial import cKDTree

    V, F = sphere
    kinds = ["contours", "boundaries", "creases"]
    base = lines3d.extract((V, F), lines3d.Camera.fit((V, F), direction=(0.3, 0.4, 1), width=W, height=H),
                           lines=kinds)
    moved = (V * scale + shift, F)
    d, _ = strict_extract(moved, lines3d.Camera.fit(moved, direction=(0.3, 0.4, 1), width=W, height=H), lines=kinds)
    a, b = d.pixels("contours"), base.pixels("contours")
    assert len(a) == len(b) == 1
    assert cKDTree(b[0]).query(a[0])[0].max() < 1e-3


def _length(polylines):
    return sum(float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) for p in polylines)


@pytest.fixture(scope="module")
def torus_view():
    """A jittered torus seen from low down, so its contour is part visible, part hidden: the
    hidden/visible split tests the depth buffer. Returns (V, F, draw) with draw(V) -> Drawing."""
    V, F = meshes.torus(nu=120, nv=48)
    V, _ = meshes.perturb(V, F, jitter=0.02, seed=3)

    def draw(U):
        camera = lines3d.Camera.fit((U, F), direction=(1, 0.2, 0.35), width=W, height=H)
        return strict_extract((U, F), camera, lines=["contours"])[0]

    return V, F, draw


@pytest.mark.parametrize("scale,shift", [(1.0, 1e5), (1e-2, 1e5), (1e-3, 1e5), (1.0, 1e6), (1e-6, 0.0), (1e6, 0.0)])
def test_hidden_lines_do_not_depend_on_scale_or_position(torus_view, scale, shift):
    """Far from the origin (a torus 2.8 across at 1e5, or 2.8e-3 across: 1e-8 of its coordinates)
    the depth buffer still splits the contour where it does at the origin: the same visible and
    hidden pieces, to 1e-3 px (measured: 3e-5 px at the 1e-3 scale, 2e-7 px at 1e5)."""
    from scipy.spatial import cKDTree

    V, F, draw = torus_view
    base, moved = draw(V), draw(V * scale + shift)
    for hidden in (False, True):
        a, b = moved.pixels("contours", hidden), base.pixels("contours", hidden)
        assert len(a) == len(b) and len(b) >= 1, (hidden, len(a), len(b))
        assert abs(_length(a) - _length(b)) < 1e-3, hidden
        A, B = np.vstack(a), np.vstack(b)
        assert max(cKDTree(B).query(A)[0].max(), cKDTree(A).query(B)[0].max()) < 1e-3, hidden
    assert _length(base.pixels("contours", True)) > 0.1 * _length(base.pixels("contours")), "a real split"


@pytest.mark.parametrize("scale", [1e-40, 1e40])
def test_extreme_but_supported_scales_draw_the_same_contour(sphere, scale):
    """Curvature is computed on a unit-size copy (libigl alone draws no contour below ~1e-15 and
    crashes at 1e-150); sizes from 1e-50 to 1e50 are supported, others refused."""
    from scipy.spatial import cKDTree

    V, F = sphere
    view = dict(direction=(0.3, 0.4, 1), width=W, height=H)
    base = lines3d.extract((V, F), lines3d.Camera.fit((V, F), **view), lines=["contours"]).pixels("contours")
    d, _ = strict_extract((V * scale, F), lines3d.Camera.fit((V * scale, F), **view), lines=["contours"])
    (a,) = d.pixels("contours")
    assert cKDTree(base[0]).query(a)[0].max() < 1e-3


def test_sizes_outside_the_supported_range_are_refused(sphere):
    V, F = sphere
    with pytest.raises(lines3d.MeshError, match="at most 1e\\+50.*vertex 0"):
        lines3d.Mesh(V * 1e60, F)
    with pytest.raises(lines3d.MeshError, match="across, below the smallest size"):
        lines3d.Mesh(V * 1e-60, F)
    lines3d.Mesh(np.vstack([V * 1e-49, [[7.0, 0, 0]]]), F)  # the extent counts referenced vertices only


def test_scale_1e_minus_6_all_kinds_without_warnings(sphere):
    V, F = sphere
    small = (V * 1e-6, F)
    strict_extract(small, lines3d.Camera.fit(small, direction=(0.3, 0.4, 1), width=W, height=H))


def test_svg_clips_lines_behind_the_eye_and_far_outside():
    """A line through the eye plane, a loop in view, a line far off-screen, a line across."""
    from lines3d.chain import Polylines
    from lines3d.drawing import Drawing, Layer

    c = lines3d.Camera((0, 0, 0), (0, 0, -1), width=200, height=100)
    pts = np.array([[0.1, 0, -1], [0.1, 0, 1], [0.2, 0.1, 2],
                    [-0.1, -0.1, -3], [0.1, -0.1, -3], [0.1, 0.1, -3], [-0.1, -0.1, -3],
                    [1e3, 0, -1], [2e3, 0, -1],
                    [-5, 0, -1], [5, 0, -1]])
    P = Polylines(pts, np.array([0, 3, 7, 9, 11]), {"strength": np.ones(len(pts))}, np.array([0, 1, 0, 0], bool))
    d = Drawing(c, {"contours": Layer(P, Polylines.empty(["strength"]))}, True, {})
    raw = dict(dedupe_tolerance=None, doubles_tolerance=None, merge_tolerance=None, min_length=0, simplify_tolerance=None,
               order_strokes=False)  # the clipped polylines as they are (no plotter processing)
    root = ET.fromstring(d.svg(**raw))
    els = [(e.tag[len(SVG):], e.get("points")) for e in root.iter() if e.tag in (SVG + "polyline", SVG + "polygon")]
    assert els == [("polyline", "118.66,50 400,50"), ("polygon", "93.78,56.22 106.22,56.22 106.22,43.78"),
                   ("polyline", "-200,50 400,50")]


# --- SVG escaping ------------------------------------------------------------------------------------
def test_svg_escapes_titles_and_labels(small_drawing):
    from lines3d.drawing import Drawing

    title = 'a<b> & "c" \'d\' ]]> <!-- --> \x00\x1b\ud800 end'
    root = ET.fromstring(small_drawing.svg(title=title))
    got = root.find(SVG + "title").text
    assert got == 'a<b> & "c" \'d\' ]]> <!-- --> \ufffd\ufffd\ufffd end'
    weird = Drawing(small_drawing.camera, {'k"<&>\x01': small_drawing.layers["contours"]}, True, {})
    root = ET.fromstring(weird.svg(hidden=True))
    labels = [g.get("{http://www.inkscape.org/namespaces/inkscape}label") for g in root.iter(SVG + "g")]
    assert labels == ['k"<&>\ufffd (hidden)', 'k"<&>\ufffd']
    assert all(re.fullmatch(r"[A-Za-z0-9_.-]+", g.get("id")) for g in root.iter(SVG + "g"))


# === property-based ==================================================================================
#: Failures from files this test does not own, tolerated by the property test until fixed:
#: (exception or warning class, file of the innermost lines3d frame) -> the fix needed.
KNOWN_BUGS = {
    # e.g. ("ZeroDivisionError", "visibility.py"): "the fix needed", while a fix is pending. Fixed so far:
    # ZeroDivisionError in visibility.py (a vertex in the eye plane), MemoryError and a cast warning in
    # strokes.densify (segments next to the eye plane), overflow warnings in lines/curvature_lines.py
    # (small scales), an inf - inf warning in chain.Polylines.lengths, and a segfault in libigl (see
    # test_libigl_crash_on_axis_aligned_flat_patches_is_avoided).
}


def _lines3d_frame(tb):
    """File name of the innermost lines3d frame of a traceback (where a numpy warning was caused)."""
    frames = [f for f in traceback.extract_tb(tb) if os.sep + "lines3d" + os.sep in f.filename]
    return os.path.basename(frames[-1].filename) if frames else "?"


def _known(kind, where):
    return (kind, where) in KNOWN_BUGS


BASES = {
    "sphere": meshes.sphere(1.0, 1), "torus": meshes.torus(nu=14, nv=7), "cube": meshes.cube(1.0, 2),
    "prism": meshes.prism(n=6, nz=3), "cylinder": meshes.cylinder(nu=10, nz=4),
    "height field": meshes.height_field(lambda x, y: 0.3 * np.sin(2 * x) * np.cos(3 * y), -1, 1, -1, 1, 6, 6),
    "triangle": (np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]])),
    "mobius": meshes.mobius(12),
}
#: Real meshes from ../shared/meshes the property test damages (when the folder is there):
#: suzanne (968 faces, open: eyes); in the long run also fandisk (12,946 faces, CAD creases) and
#: cow (5,804 faces, closed), which cost ~1 s an example.
SHARED_BASES = ("suzanne.obj",) + (("fandisk.obj", "cow.obj") if LONG else ())
_SHARED = {}


def _shared_bases():
    """{name: (V, F)} of the SHARED_BASES found in ../shared/meshes (empty when absent)."""
    if not _SHARED:
        from conftest import SHARED_MESHES

        for name in SHARED_BASES:
            path = os.path.join(SHARED_MESHES, name)
            if os.path.exists(path):
                m = lines3d.load(path)
                _SHARED[name] = (np.array(m.vertices), np.array(m.faces))
        _SHARED.setdefault(None, None)  # looked once
    return {k: v for k, v in _SHARED.items() if k is not None}


def _damage(V, F, ops, rng, jitter):
    V, F = V.astype(float).copy(), F.copy()
    for op in ops:
        m = len(F)
        if op == "jitter":
            V += rng.normal(size=V.shape) * jitter
        elif op == "flip":
            F, _ = meshes.flip_faces(F, rng.random(), seed=int(rng.integers(1 << 30)))
        elif op == "duplicate":
            F = np.vstack([F, F[rng.integers(0, m, max(1, m // 5))]])
        elif op == "holes":
            keep = rng.random(m) > 0.2
            F = F[keep] if keep.any() else F
        elif op == "collapse":  # vertices moved onto others: slivers, zero-area and repeated faces
            i = rng.integers(0, len(V), max(1, len(V) // 6))
            V[i] = V[rng.integers(0, len(V), len(i))]
        elif op == "unreferenced":
            V = np.vstack([V, rng.normal(size=(5, 3)) * 10])
        elif op == "soup":
            V, F = meshes.soup(V, F)
        elif op == "fin":
            e = F[0, :2]
            V = np.vstack([V, V[e].mean(0) + 0.5])
            F = np.vstack([F, [[e[0], e[1], len(V) - 1], [e[1], e[0], len(V) - 1]]])
        elif op == "degenerate":
            F = np.vstack([F, [[F[0, 0], F[0, 0], F[0, 1]]]])
        elif op == "reverse":
            F = F[:, ::-1].copy()
    return V, F


def _strategies():
    from hypothesis import strategies as st

    @st.composite
    def soups(draw):
        n = draw(st.integers(3, 20))
        if draw(st.booleans()):  # on a small integer grid: coincident, collinear, coplanar
            V = np.array(draw(st.lists(st.tuples(*[st.integers(-2, 2)] * 3), min_size=n, max_size=n)), float)
        else:
            V = np.array(draw(st.lists(st.tuples(*[st.floats(-100, 100)] * 3), min_size=n, max_size=n)))
        m = draw(st.integers(1, 24))
        F = np.array(draw(st.lists(st.tuples(*[st.integers(0, n - 1)] * 3), min_size=m, max_size=m)))
        return V, F

    @st.composite
    def damaged(draw):
        real = _shared_bases()
        name = draw(st.sampled_from(sorted(BASES) + sorted(real)))
        V, F = real[name] if name in real else BASES[name]
        ops = draw(st.lists(st.sampled_from(["jitter", "flip", "duplicate", "holes", "collapse", "unreferenced",
                                             "soup", "fin", "degenerate", "reverse"]), max_size=4))
        rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
        V, F = _damage(V, F, ops, rng, draw(st.sampled_from([1e-9, 1e-3, 0.05, 0.3])))
        scale = 10.0 ** draw(st.sampled_from([-6, -3, 0, 0, 0, 3, 6]))
        shift = draw(st.sampled_from([0.0, 0.0, 1e3, 1e5]))
        return V * scale + shift, F

    @st.composite
    def views(draw, V, F):
        used = V[np.unique(F)]
        lo, hi = used.min(0), used.max(0)
        w, h = draw(st.sampled_from([(48, 36), (64, 48), (31, 77)]))
        d = np.array(draw(st.tuples(*[st.floats(-1, 1)] * 3)))
        if not np.linalg.norm(d) > 1e-3:
            d = np.array([0.3, 0.4, 1.0])
        mode = draw(st.sampled_from(["fit", "fit", "ortho", "inside"]))
        if mode == "inside":
            eye = lo + np.array(draw(st.tuples(*[st.floats(0, 1)] * 3))) * (hi - lo)
            return lines3d.Camera(eye, eye - d, width=w, height=h)
        return lines3d.Camera.fit((V, F), direction=d, width=w, height=h,
                                  projection="orthographic" if mode == "ortho" else "perspective")

    # smoothing is mostly off: on tiny meshes its parallel diffusion costs ~80 ms a call
    options = st.fixed_dictionaries({"smoothing": st.sampled_from([0.0, 0.0, 0.0, 0.5, 2.0])}, optional={
        "crease_angle": st.floats(1e-3, 180),
        "sc_threshold": st.floats(0, 10), "ridge_threshold": st.floats(0, 10), "ar_threshold": st.floats(0, 10),
        "min_strength": st.floats(0, 1), "min_length": st.floats(0, 20), "sample_step": st.floats(0.2, 20)})
    return soups(), damaged(), views, options


def _property_case(V, F, data):
    """The contract: extract either raises a Lines3dError or draws finite polylines; the SVG parses."""
    from hypothesis import strategies as st

    soups, damaged, views, options = _strategies()
    try:
        camera = data.draw(views(V, F))
    except lines3d.Lines3dError:
        return  # a documented refusal (no usable face, a degenerate view)
    kinds = data.draw(st.lists(st.sampled_from(ALL), min_size=1, max_size=len(ALL), unique=True))
    visibility = data.draw(st.sampled_from([True, True, False]))
    opts = data.draw(options)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning stops the run where it arises, so it can be placed
        try:
            d = lines3d.extract((V, F), camera, lines=kinds, visibility=visibility, **opts)
            svg = d.svg(hidden=True)
        except lines3d.Lines3dError:
            return
        except (ZeroDivisionError, MemoryError, Warning) as exc:
            kind = type(exc).__name__
            where = _lines3d_frame(exc.__traceback__)
            if _known(kind, where):
                return
            raise AssertionError(f"{kind} from {where}: {exc}") from exc
    for kind in d.kinds:
        for hidden in (False, True):
            P = d.lines(kind, hidden)
            assert np.isfinite(P.points).all(), kind
            assert all(np.isfinite(v).all() for v in P.attrs.values()), kind
    assert not re.search(r"nan|inf", svg, re.I)
    ET.fromstring(svg)


def _settings(n):
    from hypothesis import HealthCheck, settings

    return settings(max_examples=3000 if LONG else n, deadline=None, database=None, derandomize=not LONG,
                    suppress_health_check=list(HealthCheck))


def test_libigl_crash_on_axis_aligned_flat_patches_is_avoided():
    """libigl's principal_curvature segfaults within a few calls on this soup (three coplanar
    triangles touching at vertices, normal and edges axis-aligned), as the soup property test found,
    and on the FUZZ_LIBIGL_CRASHES below. lines3d only hands libigl a sanitized copy
    (curvature.libigl_input). In a subprocess: a regression would kill it, not the test session."""
    import subprocess
    import sys

    code = ("import numpy as np, lines3d\n"
            "V = np.array([[1, 3, 15], [-8, 3, 6], [19, 3, 15], [-17, 3, -12], [10, 3, 6], [1, 3, 6], [10, 3, -21.]])\n"
            "F = [[3, 0, 4], [5, 1, 2], [6, 0, 1]]\n"
            "for _ in range(40):\n"
            "    c = lines3d.Mesh(V, F).curvature(45.0, 0.0)\n"
            "    assert np.isfinite(c.k1).all() and np.isfinite(c.e1).all()\n"
            "lines3d.extract((V, F), lines3d.Camera((0, 30, 0), (0, 0, 0), (0, 0, 1), width=40, height=30))\n"
            f"for V, F in {FUZZ_LIBIGL_CRASHES!r}:\n"
            "    for _ in range(10):\n"
            "        out = lines3d.curvature.principal_curvature(V, F, np.tile([0, 0, 1.0], (len(V), 1)))\n"
            "        assert all(np.isfinite(a).all() for a in out)\n"
            "        lines3d.extract((V, F), lines3d.Camera((5, 30, 7), (0, 0, 0), width=40, height=30))\n"
            "print('ok')\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "ok", (r.returncode, r.stderr[-500:])


#: Soups on which raw ``igl.principal_curvature`` segfaulted at its first call (3 of 3 runs when the
#: arrays came from an .npz; not always otherwise: libigl reads memory it should not, so the outcome
#: depends on the heap). Found by fuzzing the public wrapper in subprocesses (6000 calls, no crash).
FUZZ_LIBIGL_CRASHES = [
    ([[0, 3, -7], [0, 3, -7], [-14, 3, -7], [-7, 3, -14], [-14, 3, 0], [7, 3, 0], [14, 3, -7], [7, 3, -14]],
     [[2, 2, 7], [4, 6, 2], [4, 4, 4], [6, 3, 7], [5, 5, 6], [3, 3, 6], [6, 2, 7], [1, 5, 1]]),
    ([[2, 3, -2], [-2, 3, -2], [2, 3, -2], [2, 3, 2], [-1, 3, -2], [0, 3, -2]],
     [[5, 0, 2], [1, 0, 4], [4, 3, 5], [4, 1, 3]]),
    ([[1, 2, -1], [2, 0, -1], [0, -1, 2], [2, 1, 0], [-1, 2, -1], [-1, 0, -1], [-2, -1, 0], [2, 2, 2], [2, 1, 0],
      [-1, 0, -2], [-1, 1, 0]], [[5, 3, 10], [5, 8, 7], [1, 7, 1], [2, 7, 7], [10, 2, 6], [9, 9, 1]]),
]


def test_property_random_triangle_soups():
    """Random soups: coincident, collinear, repeated and far-flung vertices, any faces."""
    from hypothesis import given, strategies as st

    soups = _strategies()[0]

    @_settings(150)
    @given(soups, st.data())
    def run(mesh, data):
        _property_case(*mesh, data)

    run()


def test_property_damaged_analytic_meshes():
    """Small analytic meshes and real ones (SHARED_BASES, when ../shared/meshes is present), damaged
    at random: jitter, flips, duplicates, holes, collapsed vertices, soups, fins, scales 1e-6..1e6,
    shifts to 1e5."""
    from hypothesis import given, strategies as st

    damaged = _strategies()[1]

    @_settings(150)
    @given(damaged, st.data())
    def run(mesh, data):
        _property_case(*mesh, data)

    run()


# --- bugs found by the property test, one minimal repro each -----------------------------------------------
def test_a_vertex_in_the_eye_plane():
    """Was a ZeroDivisionError in the rasterizer (a division by a zero-area triangle's determinant)."""
    tri = ([[1.0, 0, 0], [0, 1, -1], [-1, 0, -1]], [[0, 1, 2]])
    strict_extract(tri, lines3d.Camera((0, 0, 0), (0, 0, -1), width=W, height=H), lines=["boundaries"])


def test_a_segment_next_to_the_eye_plane():
    """Was a MemoryError (8 TiB): densify sampled a 1e12 px segment every 2 px."""
    tri = ([[1e-3, 0, -1e-12], [1, 0, -1], [0, 1, -1]], [[0, 1, 2]])
    strict_extract(tri, lines3d.Camera((0, 0, 0), (0, 0, -1), width=W, height=H), lines=["boundaries"],
                   visibility=False)


def test_two_points_in_the_eye_plane():
    tri = ([[1.0, 0, 0], [2, 0.5, 0], [0, 0, -1]], [[0, 1, 2]])
    strict_extract(tri, lines3d.Camera((0, 0, 0), (0, 0, -1), width=W, height=H), lines=["boundaries"])


# === size: no quadratic step ==========================================================================
@pytest.mark.skipif(not LONG, reason="2M faces: set LINES3D_LONG=1")
def test_two_million_faces_draw_in_linear_time():
    """Repair, curvature and contours of a 2M-face torus (from a soup, so the weld runs too) against
    a 500k-face one in the same process: 4x the faces must cost well under 16x the CPU time (a
    quadratic step). CPU time (all threads), not wall time: on the shared 2-core machine other jobs
    made the wall ratio anything from 5x to 17x, the CPU ratio 4.7x to 8.2x (benchmarks/RESULTS.md,
    "Load, repair and extract", which also shows where the excess over 4x goes: fresh-allocation page faults)."""
    def draw(nu):
        V, F = meshes.soup(*meshes.torus(1.0, 0.4, nu, nu))
        mesh = lines3d.Mesh(V, F)
        d = lines3d.extract(mesh, lines3d.Camera.fit(mesh, direction=(0.3, 0.8, 0.5)), lines=["contours", "boundaries"])
        assert mesh.repair_report.welded_vertices == len(V) - nu * nu
        assert len(d.polylines("contours")) >= 2 and d.polylines("boundaries") == []

    draw(20)  # the first call's imports and per-mesh caches are not part of the measurement
    cpu, wall = {}, {}
    for nu in (500, 1000):
        t, c = time.perf_counter(), time.process_time()
        draw(nu)
        cpu[nu], wall[nu] = time.process_time() - c, time.perf_counter() - t
    ratio = cpu[1000] / cpu[500]
    print(f"500k faces {cpu[500]:.1f} s CPU ({wall[500]:.1f} s wall), 2M {cpu[1000]:.1f} s CPU "
          f"({wall[1000]:.1f} s wall): CPU ratio {ratio:.2f} (linear 4, quadratic 16)")
    assert ratio < 10.0, (cpu, wall)


# --- open components that enclose their centroid are turned outward ------------------------------


def _contour_length(mesh, cam):
    P = lines3d.extract(mesh, cam, lines=["contours"], visibility=False).lines("contours")
    return float(P.lengths(cam.project(P.points)).sum())


def test_inside_out_sphere_with_holes_is_turned_outward():
    """A scan with holes, wound inside out (a game asset exported flipped): repair turns it outward.

    Inside out, every normal points inward, kr changes sign and the kr >= 0 trim drops nearly the whole
    contour (the flipped Stanford bunny kept 5% of its contour length before this was handled)."""
    V, F = meshes.sphere(1.0, 4)
    c = V[F].mean(axis=1)
    F = F[(c[:, 2] < 0.8) & (np.abs(c[:, 0]) < 0.9)]  # a cap and two side holes cut away
    cam = lines3d.Camera.fit(lines3d.Mesh(V, F), direction=(0.3, 0.4, 1.0))
    outward = _contour_length(lines3d.Mesh(V, F), cam)
    assert outward > 500  # px: the sphere's outline, less what the holes remove
    fixed, report = repair(lines3d.Mesh(V, F[:, ::-1]))
    np.testing.assert_allclose(fixed.face_normals, lines3d.Mesh(V, F).face_normals, atol=1e-12)  # all turned back
    assert report.reversed_components == 1 and report.components == 1
    assert _contour_length(fixed, cam) == pytest.approx(outward, rel=1e-9)


def test_open_sheets_keep_their_winding():
    """A height field (a wavy sheet) encloses nothing: its given winding is kept, either way round."""
    n = 30
    x, y = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n), indexing="ij")
    V = np.stack([x.ravel(), y.ravel(), 0.2 * np.sin(3 * x.ravel()) * np.cos(2 * y.ravel())], 1)
    F = meshes.grid_faces(n, n, False, False)
    for faces in (F, F[:, ::-1]):
        fixed, report = repair(lines3d.Mesh(V, faces))
        np.testing.assert_allclose(fixed.face_normals, lines3d.Mesh(V, faces).face_normals, atol=1e-12)
        assert report.reversed_components == 0
