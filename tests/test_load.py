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
