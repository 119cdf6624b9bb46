"""Loading files: soups are welded, vertex order is kept."""
import numpy as np
import trimesh

import lines3d


def test_stl_soup_is_welded(tmp_path):
    """An STL stores every triangle on its own corners; loaded as is, every edge would be a boundary."""
    path = tmp_path / "box.stl"
    trimesh.creation.box(extents=(1, 2, 3)).export(path)
    mesh = lines3d.load(path)
    assert len(mesh.vertices) == 36  # the file's corners, in order
    assert mesh.boundary_edges().sum() == 0
    assert mesh.crease_edges(45).sum() == 12  # the box's 12 edges, not the 6 face diagonals
    cam = lines3d.Camera.fit(mesh, direction=(1, 0.7, 0.4))
    drawing = lines3d.extract(mesh, cam, lines=["creases", "boundaries"], visibility=False)
    assert drawing.polylines("boundaries") == []
    assert len(drawing.polylines("creases")) == 12


def test_vertex_order_is_kept(tmp_path):
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    path = tmp_path / "tet.obj"
    trimesh.Trimesh(V[::-1], (3 - F), process=False).export(path)
    mesh = lines3d.load(path)
    assert np.allclose(mesh.vertices, V[::-1])
    assert np.array_equal(mesh.faces, 3 - F)


def test_binary_ply_is_read_like_trimesh_reads_it(tmp_path):
    """Binary PLYs of triangles are read with numpy alone (no trimesh import): the same arrays as
    trimesh's reader, for little and big endian, float and double, extra properties; polygons and
    ASCII go to trimesh; a short file is refused as truncated."""
    import io

    import pytest

    from lines3d.mesh import _read_binary_ply

    rng = np.random.default_rng(0)
    V, F = rng.normal(size=(30, 3)), rng.integers(0, 30, (40, 3))
    colored = trimesh.Trimesh(V, F, process=False, vertex_colors=rng.integers(0, 255, (30, 4))).export(file_type="ply")
    head = (b"ply\nformat binary_big_endian 1.0\nelement vertex 30\nproperty double x\nproperty double y\n"
            b"property double z\nproperty float q\nelement face 40\nproperty uchar flags\n"
            b"property list uchar uint vertex_indices\nend_header\n")
    vd = np.zeros(30, [("x", ">f8"), ("y", ">f8"), ("z", ">f8"), ("q", ">f4")])
    vd["x"], vd["y"], vd["z"] = V.T
    fd = np.zeros(40, [("flags", "u1"), ("n", "u1"), ("v", ">u4", (3,))])
    fd["n"], fd["v"] = 3, F
    big = head + vd.tobytes() + fd.tobytes()
    for data in (colored, big):
        ours = _read_binary_ply("t.ply", data)
        ref = trimesh.load(io.BytesIO(data), file_type="ply", process=False, force="mesh")
        assert np.array_equal(ours[0], ref.vertices) and np.array_equal(ours[1], ref.faces)
    assert np.array_equal(_read_binary_ply("t.ply", big)[0], V)
    fd["n"][0] = 4
    assert _read_binary_ply("t.ply", head + vd.tobytes() + fd.tobytes()) is None  # a quad: trimesh's job
    assert _read_binary_ply("t.ply", trimesh.Trimesh(V, F, process=False).export(file_type="ply", encoding="ascii")) is None
    (tmp_path / "short.ply").write_bytes(big[:-5])
    with pytest.raises(lines3d.MeshFileError, match="truncated: its header declares 40 face elements, only 39"):
        lines3d.load(tmp_path / "short.ply")


def test_obj_with_texture_coordinates_loads(tmp_path):
    """trimesh reads an OBJ's vt through Pillow, which is why Pillow is a core dependency."""
    path = tmp_path / "uv.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\n"
                    "f 1/1 2/2 3/3\nf 1/1 3/3 4/2\nf 1/1 4/2 2/2\nf 2/2 4/2 3/3\n")
    mesh = lines3d.load(path)
    assert len(mesh.faces) == 4 and len(mesh.vertices) == 4  # the seams of the texture are welded
    assert not mesh.boundary_edges().any()
