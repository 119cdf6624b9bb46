"""The public API: validation at the boundary, read-only arrays, trimesh interop, Camera.fit."""
import numpy as np
import pytest

import lines3d
import meshes

TETRA_V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
TETRA_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def cam(**kw):
    args = dict(eye=(0, 0, 5), target=(0, 0, 0), up=(0, 1, 0), fov=30.0, width=800, height=600)
    args.update(kw)
    return lines3d.Camera(**args)


def test_public_names():
    """Everything in __all__ exists; repair and its report are the mesh module's, FORMATS what load() reads."""
    assert all(hasattr(lines3d, name) for name in lines3d.__all__)
    assert lines3d.repair is lines3d.mesh.repair and lines3d.RepairReport is lines3d.mesh.RepairReport
    assert lines3d.FORMATS == ("obj", "ply", "off", "stl", "glb")
    fixed, report = lines3d.repair((TETRA_V, TETRA_F[:, ::-1]))
    assert isinstance(report, lines3d.RepairReport) and report.flipped_faces == 4 and report.reversed_components == 1
    def canonical(F):  # each row rotated to start at its smallest index: equal iff same winding
        return np.array([np.roll(f, -int(np.argmin(f))) for f in F])

    assert np.array_equal(canonical(fixed.faces), canonical(TETRA_F))


def test_errors_are_value_errors():
    for e in (lines3d.MeshError, lines3d.MeshFileError, lines3d.CameraError, lines3d.OptionError,
              lines3d.OutputError):
        assert issubclass(e, ValueError)


# --- Mesh ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("faces,words", [
    (np.zeros((0, 3), int), ["face"]),
    ([], ["face"]),
    (np.array([[0, 1, 2, 3]]), ["faces", "(m, 3)"]),
    (np.array([0, 1, 2]), ["faces", "(m, 3)"]),
    (np.array([[0, 1]]), ["faces", "(m, 3)"]),
    (np.array([[0.0, 1.5, 2.0]]), ["faces", "integer"]),
    (np.array([[0.0, np.nan, 2.0]]), ["faces", "integer"]),
    (np.array([[0, 1, 4]]), ["indices", "3"]),
    (np.array([[0, 1, -1]]), ["indices", "-1"]),
    (np.array([["a", "b", "c"]]), ["faces"]),
])
def test_mesh_rejects_bad_faces(faces, words):
    with pytest.raises(lines3d.MeshError) as err:
        lines3d.Mesh(TETRA_V, faces)
    for w in words:
        assert w in str(err.value), f"{w!r} not in {str(err.value)!r}"


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_mesh_rejects_non_finite_coordinates(bad):
    V = TETRA_V.copy()
    V[2, 1] = bad
    with pytest.raises(lines3d.MeshError, match="finite") as err:
        lines3d.Mesh(V, TETRA_F)
    assert "vertex 2" in str(err.value)


@pytest.mark.parametrize("vertices", [np.zeros((4, 2)), np.zeros(12), [[0, 0, 0], [1, 0]], [["a", "b", "c"]] * 4])
def test_mesh_rejects_bad_vertices(vertices):
    with pytest.raises(lines3d.MeshError, match="vertices"):
        lines3d.Mesh(vertices, TETRA_F)


def test_mesh_accepts_integer_valued_float_faces_and_lists():
    m = lines3d.Mesh(TETRA_V.tolist(), TETRA_F.astype(float))
    assert m.faces.dtype.kind == "i" and np.array_equal(m.faces, TETRA_F)
    assert m.vertices.dtype == np.float64


def test_mesh_arrays_are_read_only_copies():
    V, F = TETRA_V.copy(), TETRA_F.copy()
    m = lines3d.Mesh(V, F)
    with pytest.raises(ValueError):
        m.vertices[0, 0] = 7.0
    with pytest.raises(ValueError):
        m.faces[0, 0] = 3
    for name in ("face_normals", "face_areas", "vertex_normals", "edges", "face_edges", "edge_faces",
                 "dihedral_angles"):
        a = getattr(m, name)
        assert not a.flags.writeable, f"mesh.{name} is writeable"
    # the caller's arrays are neither frozen nor shared
    assert V.flags.writeable and F.flags.writeable
    V[0, 0], F[0, 0] = 9.0, 1
    assert m.vertices[0, 0] == 0.0 and m.faces[0, 0] == 0


def test_load_errors(tmp_path):
    with pytest.raises(lines3d.MeshFileError, match="not found"):
        lines3d.load(tmp_path / "nope.obj")
    with pytest.raises(lines3d.MeshFileError):
        lines3d.load(tmp_path)
    (tmp_path / "e.ply").write_bytes(b"")
    with pytest.raises(lines3d.MeshFileError, match="empty"):
        lines3d.load(tmp_path / "e.ply")


def test_load_round_trip_keeps_vertex_order(tmp_path):
    import trimesh

    V, F = meshes.sphere(1.0, 2)
    V = V[::-1].copy()
    F = (len(V) - 1 - F)
    trimesh.Trimesh(V, F, process=False).export(tmp_path / "s.ply")
    m = lines3d.load(tmp_path / "s.ply")
    assert np.allclose(m.vertices, V, atol=1e-6) and np.array_equal(m.faces, F)


# --- Camera ------------------------------------------------------------------------------------
@pytest.mark.parametrize("kw,word", [
    (dict(eye=(1, 2, 3), target=(1, 2, 3)), "eye"),
    (dict(eye=(0, 0, 5), up=(0, 0, 1)), "up"),
    (dict(eye=(0, 0, 5), up=(0, 0, -3)), "up"),
    (dict(up=(0, 0, 0)), "up"),
    (dict(fov=0), "fov"),
    (dict(fov=-10), "fov"),
    (dict(fov=180), "fov"),
    (dict(fov=200), "fov"),
    (dict(fov=float("nan")), "fov"),
    (dict(width=0), "width"),
    (dict(width=-5), "width"),
    (dict(height=0), "height"),
    (dict(width=10.5), "width"),
    (dict(eye=(0, np.nan, 5)), "eye"),
    (dict(eye=(0, 5)), "eye"),
    (dict(projection="fisheye"), "projection"),
])
def test_camera_rejects(kw, word):
    with pytest.raises(lines3d.CameraError, match=word):
        cam(**kw)


def test_camera_messages_show_the_vectors_plainly():
    with pytest.raises(lines3d.CameraError) as err:
        cam(eye=(1, 2.5, 3), target=(1, 2.5, 3))
    assert str(err.value) == "eye and target must differ, both are (1, 2.5, 3)"
    with pytest.raises(lines3d.CameraError) as err:
        cam(eye=(0, 0, 5), up=(0, 0, 2))
    assert str(err.value) == "up (0, 0, 2) must not be parallel to the view direction (0, 0, -1)"


@pytest.mark.parametrize("vh", [0.0, -1.0, float("nan"), float("inf"), None])
def test_orthographic_camera_needs_positive_view_height(vh):
    with pytest.raises(lines3d.CameraError, match="view_height"):
        cam(projection="orthographic", view_height=vh)


def test_camera_projection_conventions():
    c = cam()
    px = c.project([[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    assert np.allclose(px[0], [400, 300])
    assert px[1, 0] > 400 and np.isclose(px[1, 1], 300)  # x right
    assert px[2, 1] < 300 and np.isclose(px[2, 0], 400)  # y down: world up is smaller y
    # the vertical field of view spans the image height
    top = np.tan(np.radians(15)) * 5
    assert np.allclose(c.project([[0, top, 0]]), [[400, 0]])
    o = cam(projection="orthographic", view_height=2.0)
    assert np.allclose(o.project([[0, 1, 0], [0, -1, 0], [1, 0, 0]]), [[400, 0], [400, 600], [700, 300]])
    assert np.allclose(o.project([[0, 1, -50]]), [[400, 0]])  # no perspective division


# --- extract -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sphere_mesh():
    V, F = meshes.sphere(1.0, 3)
    Vp, _ = meshes.perturb(V, F, jitter=0.01, seed=2)
    return lines3d.Mesh(Vp, F)


def test_extract_rejects_unknown_kind_listing_known(sphere_mesh):
    with pytest.raises(lines3d.OptionError) as err:
        lines3d.extract(sphere_mesh, cam(), lines=["contours", "silhouettes"])
    msg = str(err.value)
    assert "silhouettes" in msg
    for k in lines3d.kinds():
        assert k in msg
    with pytest.raises(lines3d.OptionError):
        lines3d.extract(sphere_mesh, cam(), lines=[])


@pytest.mark.parametrize("opt,value", [
    ("crease_angle", -1.0), ("crease_angle", float("nan")), ("crease_angle", float("inf")), ("crease_angle", 0.0),
    ("crease_angle", 181.0), ("min_length", -1.0), ("min_length", float("nan")), ("min_length", float("inf")),
    ("sample_step", 0.0), ("sample_step", -2.0), ("sample_step", float("inf")), ("crease_angle", "sharp"),
])
def test_extract_rejects_bad_option_values(sphere_mesh, opt, value):
    with pytest.raises(lines3d.OptionError, match=opt):
        lines3d.extract(sphere_mesh, cam(), **{opt: value})


def test_extract_rejects_unknown_option_and_non_camera(sphere_mesh):
    with pytest.raises(lines3d.OptionError, match="crease_angel"):
        lines3d.extract(sphere_mesh, cam(), crease_angel=30)
    with pytest.raises(lines3d.CameraError):
        lines3d.extract(sphere_mesh, (0, 0, 5))
    with pytest.raises(lines3d.MeshError):
        lines3d.extract("not a mesh", cam())


def test_kinds():
    k = lines3d.kinds()
    assert {"contours", "creases", "boundaries"} <= set(k)
    assert all(isinstance(v, str) and v for v in k.values())


def test_attributes_match_polylines(sphere_mesh):
    c = cam(eye=(0.5, 1.0, 4.0))
    d = lines3d.extract(sphere_mesh, c, lines=["contours"], visibility=True)
    for hidden in (False, True):
        polys = d.polylines("contours", hidden=hidden)
        for name in ("strength", "depth"):
            vals = d.attributes("contours", name, hidden=hidden)
            assert [len(v) for v in vals] == [len(p) for p in polys]
    polys = d.polylines("contours")
    assert len(polys) == 1
    strength = np.concatenate(d.attributes("contours", "strength"))
    assert np.all((strength >= 0) & (strength <= 1))
    depth = np.concatenate(d.attributes("contours", "depth"))
    pts = np.concatenate(polys)
    assert np.allclose(depth, (pts - c.eye) @ c.forward)  # view depth along the camera axis
    with pytest.raises(lines3d.OptionError):
        d.polylines("ridges")


def test_empty_layers_give_empty_lists(sphere_mesh):
    """A sphere has no creases and no boundaries: their layers hold no polylines at all."""
    d = lines3d.extract(sphere_mesh, cam(), lines=["contours", "creases", "boundaries"], visibility=True)
    assert d.polylines("creases") == []
    assert d.polylines("boundaries") == []
    assert d.polylines("contours", hidden=True) == []
    assert d.attributes("creases", "strength") == []


def test_visibility_false_has_no_hidden_pieces(sphere_mesh):
    d = lines3d.extract(sphere_mesh, cam(eye=(0, 3, 3)), lines=["contours"], visibility=False)
    assert sum(len(p) for p in d.polylines("contours", hidden=True)) == 0
    assert sum(len(p) for p in d.polylines("contours")) > 0


def test_extract_accepts_trimesh_and_vertex_face_pairs(sphere_mesh):
    import trimesh

    tm = trimesh.Trimesh(np.array(sphere_mesh.vertices), np.array(sphere_mesh.faces), process=False)
    c = cam(eye=(1.0, 0.5, 4.0))
    ref = lines3d.extract(sphere_mesh, c).svg()
    assert lines3d.extract(tm, c).svg() == ref
    assert lines3d.extract((sphere_mesh.vertices, sphere_mesh.faces), c).svg() == ref
    fitted = lines3d.Camera.fit(tm, direction=(1, 1, 1))
    assert np.allclose(fitted.eye, lines3d.Camera.fit(sphere_mesh, direction=(1, 1, 1)).eye)


# --- Camera.fit --------------------------------------------------------------------------------
FIT_CASES = [((0, 0, 1), 800, 600, "perspective"), ((1, 2, 0.5), 300, 900, "perspective"),
             ((0, 1, 0), 640, 480, "perspective"), ((-1, 0.2, -3), 1000, 200, "orthographic"),
             ((0.3, -1, 0.1), 200, 700, "orthographic"), ((0, 1e-9, 1), 500, 500, "perspective")]


@pytest.mark.parametrize("direction,w,h,projection", FIT_CASES)
def test_camera_fit_frames_the_mesh(direction, w, h, projection):
    V, F = meshes.ellipsoid(2.0, 0.7, 0.3, subdivisions=3)
    V = V @ meshes.rotation(4).T + np.array([10.0, -3.0, 2.0])  # off-centre, elongated, tilted
    mesh = lines3d.Mesh(V, F)
    kw = {"fov": 25.0} if projection == "perspective" else {}
    c = lines3d.Camera.fit(mesh, direction=direction, width=w, height=h, projection=projection, **kw)
    assert (c.width, c.height, c.projection) == (w, h, projection)
    px = c.project(mesh.vertices)
    assert np.all(np.isfinite(px))
    assert px[:, 0].min() >= 0 and px[:, 0].max() <= w and px[:, 1].min() >= 0 and px[:, 1].max() <= h
    d = np.asarray(direction, float)
    assert np.dot(-c.forward, d / np.linalg.norm(d)) > 0.999, "the eye is toward `direction`"
    if projection == "perspective":
        assert np.all(c.to_view(mesh.vertices)[:, 2] > 0), "every vertex in front of the eye"


@pytest.mark.parametrize("direction,w,h,projection", FIT_CASES)
def test_camera_fit_fills_the_tighter_side(direction, w, h, projection):
    """A sphere is its own bounding sphere: it spans the tighter image side, less the 5% margins."""
    V, F = meshes.sphere(1.5, 3)
    mesh = lines3d.Mesh(V + np.array([-4.0, 2.0, 7.0]), F)
    kw = {"fov": 25.0} if projection == "perspective" else {}
    c = lines3d.Camera.fit(mesh, direction=direction, width=w, height=h, projection=projection, **kw)
    px = c.project(mesh.vertices)
    span = max((px[:, 0].max() - px[:, 0].min()) / w, (px[:, 1].max() - px[:, 1].min()) / h)
    assert span > 0.85 and px.min() >= 0 and px[:, 0].max() <= w and px[:, 1].max() <= h, span


def test_camera_fit_validates():
    mesh = lines3d.Mesh(TETRA_V, TETRA_F)
    with pytest.raises(lines3d.CameraError):
        lines3d.Camera.fit(mesh, direction=(0, 0, 0))
    with pytest.raises(lines3d.CameraError):
        lines3d.Camera.fit(mesh, fov=0)
    with pytest.raises(lines3d.CameraError):
        lines3d.Camera.fit(mesh, width=0)


def test_avoid_huge_pages_turns_numpy_advice_off():
    try:
        from numpy._core.multiarray import _set_madvise_hugepage
    except ImportError:
        from numpy.core.multiarray import _set_madvise_hugepage
    before = _set_madvise_hugepage(True)
    try:
        assert lines3d.avoid_huge_pages() is True
        assert _set_madvise_hugepage(True) is False  # returns the setting it replaces
    finally:
        _set_madvise_hugepage(before)


def test_keep_freed_memory_applies_on_glibc():
    import platform
    import sys

    applied = lines3d.keep_freed_memory()
    if sys.platform.startswith("linux") and platform.libc_ver()[0] == "glibc":
        assert applied is True
    else:
        assert applied is False
