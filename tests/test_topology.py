"""The linear-time edge grouping (meshkernels.edge_sort) against a plain argsort of the edge keys."""
import numpy as np
import pytest

import meshes
from lines3d.mesh import _edge_topology


def reference(faces):
    """Unique edges, face_edges, counts and the stably sorted half-edges, by sorting lo * n + hi."""
    a = faces.reshape(-1)
    b = np.roll(faces, -1, axis=1).reshape(-1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    n = int(faces.max()) + 1
    key = lo * n + hi
    order = np.argsort(key, kind="stable")
    sk = key[order]
    new = np.r_[True, sk[1:] != sk[:-1]]
    inverse = np.empty(len(key), np.int64)
    inverse[order] = np.cumsum(new) - 1
    u = sk[new]
    return np.stack([u // n, u % n], 1), inverse.reshape(-1, 3), np.bincount(inverse), order


def hub(n_faces, seed):
    """Faces around vertex 0 (a degree far above the insertion-sort limit), with repeats and folds."""
    rng = np.random.default_rng(seed)
    return np.stack([np.zeros(n_faces, np.int64), rng.integers(1, 60, n_faces), rng.integers(1, 60, n_faces)], 1)


CASES = {
    "torus": meshes.torus(nu=40, nv=16)[1],
    "hub": hub(400, 0),
    "hub, shuffled corners": np.random.default_rng(1).permuted(hub(300, 2), axis=1),
    "random soup": np.random.default_rng(3).integers(0, 50, (500, 3)),
    "one face": np.array([[2, 0, 1]]),
}


@pytest.mark.parametrize("name", list(CASES))
def test_edge_topology_equals_sorting_the_keys(name):
    faces = CASES[name]
    got, want = _edge_topology(faces, with_order=True), reference(faces)
    for label, g, w in zip(("edges", "face_edges", "count", "order"), got, want):
        assert g.dtype == np.int64 and np.array_equal(g, w), f"{name}: {label} differs"


def test_component_labels_match_scipy_connected_components():
    """The compiled union-find numbers components as scipy does: in the order of their lowest node."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from lines3d.mesh import _component_labels

    rng = np.random.default_rng(0)
    for k, e in [(1, 0), (5, 0), (40, 10), (300, 200), (300, 600), (2000, 1500)]:
        a, b = rng.integers(0, k, e), rng.integers(0, k, e)
        n, label = connected_components(coo_matrix((np.ones(e), (a, b)), shape=(k, k)), directed=False)
        got = _component_labels(a, b, k)
        np.testing.assert_array_equal(got, np.unique(label, return_inverse=True)[1].reshape(-1))
        assert got.max() + 1 == n


def _same_up_to_numbering(derived, faces):
    """derived (edges, face_edges, count) is the edge topology of ``faces`` with its edges renumbered."""
    edges, face_edges, count = derived
    E, FE, C = _edge_topology(faces)
    n = int(faces.max()) + 2
    k_sorted, k_derived = E[:, 0] * n + E[:, 1], edges[:, 0] * n + edges[:, 1]
    assert len(np.unique(k_derived)) == len(k_derived) == len(k_sorted), "one id per smooth vertex pair"
    remap = np.searchsorted(k_sorted, k_derived)  # E is sorted by its keys
    assert np.array_equal(k_sorted[remap], k_derived)
    assert np.array_equal(remap[face_edges], FE) and np.array_equal(count, C[remap])


@pytest.mark.parametrize("shape", ["prism", "open prism", "cube", "dangling crease", "bolt"])
def test_smooth_surface_topology_follows_from_the_mesh(shape):
    """The smooth surface's edges come from the mesh's (a cut crease edge becomes two), not from a second
    edge sort: the same topology as sorting its faces' edges, up to the edge numbering."""
    import lines3d
    from lines3d.mesh import Mesh, _split_topology

    from lines3d.mesh import SmoothSurface

    if shape == "bolt":
        mesh = lines3d.examples.mesh("bolt")
    elif shape == "dangling crease":
        mesh = Mesh(*meshes.height_field(lambda x, y: 0 * x, -1, 1, -1, 1, 8, 8))
    else:
        V, F = meshes.cube(1.0, 3) if shape == "cube" else meshes.prism(capped=shape == "prism")
        mesh = Mesh(V, F)
    if shape == "dangling crease":  # one interior crease edge: neither end has sectors to fall apart into,
        inner = np.flatnonzero(mesh.edge_face_count == 2)  # so it stays one smooth edge of two faces
        cut = np.zeros(len(mesh.edges), bool)
        cut[inner[len(inner) // 2]] = True
        s = SmoothSurface(mesh, cut)
        assert len(s.vertices) == len(mesh.vertices) and len(s.edges) == len(mesh.edges)
    else:
        s = mesh.smooth_surface(30.0)
        assert len(s.edges) > len(mesh.edges)  # some crease edges were cut
    derived = _split_topology(mesh, s.faces)
    assert derived is not None
    _same_up_to_numbering(derived, s.faces)


def test_smooth_surface_topology_falls_back_on_non_manifold_edges():
    from lines3d.mesh import Mesh, _split_topology

    V, F = meshes.cube(1.0, 2)
    V = np.concatenate([V, [[0.0, 0.0, 3.0]]])
    F = np.concatenate([F, [[F[0, 0], F[0, 1], len(V) - 1]]])  # a fin: three faces on one edge
    mesh = Mesh(V, F)
    assert (mesh.edge_face_count > 2).any() and _split_topology(mesh, mesh.smooth_surface(30.0).faces) is None


def _first_by_unique(rows):
    """The lowest index of each row's value, from np.unique (which reports first occurrences)."""
    _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
    return first[inverse.reshape(-1)]


@pytest.mark.parametrize("seed", range(6))
def test_weld_and_repeated_faces_equal_np_unique(seed):
    """The hashed one-pass duplicate finders (meshkernels.first_equal_rows) against np.unique: welding
    maps each referenced vertex to the first referenced one at its bits (-0.0 welds with 0.0, NaN rows
    with equal bits weld); a face is a repeat when an earlier face has the same corners in any order."""
    from lines3d.mesh import _repeated_faces, _weld_map

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 4000))
    V = rng.integers(0, 7, (n, 3)) * rng.choice([1.0, -1.0], (n, 3))  # many coincident rows and -0.0
    V[rng.integers(0, n, n // 7)] = np.nan
    used = rng.random(n) < 0.8
    ref = np.flatnonzero(used)
    want = np.arange(n)
    want[ref] = ref[_first_by_unique((V[ref] + 0.0).view(np.uint64))]
    np.testing.assert_array_equal(_weld_map(V, used), want)
    F = rng.integers(0, int(rng.integers(3, 12)), (int(rng.integers(1, 4000)), 3))
    np.testing.assert_array_equal(_repeated_faces(F), _first_by_unique(np.sort(F, axis=1)) != np.arange(len(F)))
    assert _repeated_faces(F).any() and not _repeated_faces(F).all()
