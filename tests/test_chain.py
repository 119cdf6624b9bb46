"""Chaining segments into polylines: exact joins by endpoint key, known loop counts."""
import itertools

import numpy as np
import pytest

import lines3d
import meshes
import metrics
from lines3d.chain import chain
from lines3d.isolines import Segments

JITTER = 0.01


def check_exact_joins(polys, h):
    """No repeated consecutive points; loops close bitwise; no two open ends coincide."""
    ends = []
    for i, p in enumerate(polys):
        assert len(p) >= 2, f"polyline {i} has {len(p)} points"
        step = np.linalg.norm(np.diff(p, axis=0), axis=1)
        assert step.min() > 0, f"polyline {i} repeats a point (consecutive duplicates at {np.argmin(step)})"
        if not closed(p, h):
            ends += [p[0], p[-1]]
    if len(ends) > 1:
        ends = np.array(ends)
        d = np.linalg.norm(ends[:, None] - ends[None], axis=2)
        d[np.diag_indices(len(ends))] = np.inf
        i, j = np.unravel_index(np.argmin(d), d.shape)
        assert d[i, j] > 1e-6 * h, f"open ends {i} and {j} coincide: they should have been joined"


def closed(p, h=1.0):
    """A loop: its last point repeats the first (to 1e-9 h; bitwise equality is tested separately)."""
    return len(p) > 2 and np.linalg.norm(p[0] - p[-1]) <= 1e-9 * h


# --- synthetic segments: exact answers --------------------------------------------------------------
def segments(edges, coords, free=()):
    """Segments between named nodes; ``free`` lists (segment, end) pairs given key -1."""
    pts = np.array([[coords[a], coords[b]] for a, b in edges], float)
    keys = np.array(edges, np.int64)
    for s, e in free:
        keys[s, e] = -1
    return Segments(pts, keys, np.arange(len(edges)), {"strength": np.ones((len(edges), 2))})


SQUARE = {0: (0, 0, 0), 1: (1, 0, 0), 2: (1, 1, 0), 3: (0, 1, 0)}


def node_path(poly, coords):
    inv = {tuple(map(float, v)): k for k, v in coords.items()}
    return [inv[tuple(map(float, q))] for q in poly]


@pytest.mark.parametrize("order", list(itertools.permutations(range(4)))[::5])
def test_chain_square_loop_in_any_order_and_orientation(order):
    base = [(0, 1), (1, 2), (2, 3), (3, 0)]
    edges = [base[k] if k % 2 else base[k][::-1] for k in order]  # shuffled, half of them reversed
    P = chain(segments(edges, SQUARE))
    assert len(P) == 1 and bool(P.closed[0])
    path = node_path(P.points, SQUARE)
    assert len(path) == 5 and path[0] == path[-1] and sorted(path[:-1]) == [0, 1, 2, 3]
    # consecutive nodes are neighbours on the square
    assert all((a - b) % 4 in (1, 3) for a, b in zip(path[:-1], path[1:]))
    assert P.attrs["strength"].shape == (5,)


def test_chain_open_path_and_separate_pieces():
    coords = {k: (float(k), float(k % 2), 0.0) for k in range(8)}
    edges = [(2, 3), (0, 1), (1, 2), (5, 6), (7, 6)]  # 0-1-2-3 and 5-6-7
    P = chain(segments(edges, coords))
    paths = sorted(node_path(p, coords) for p in P.split(P.points))
    paths = [p if p[0] < p[-1] else p[::-1] for p in paths]
    assert sorted(paths) == [[0, 1, 2, 3], [5, 6, 7]]
    assert not P.closed.any()


def test_chain_stops_at_junctions():
    coords = {0: (0, 0, 0), 1: (1, 0, 0), 2: (0, 1, 0), 3: (-1, -1, 0), 4: (2, 0, 0)}
    P = chain(segments([(0, 1), (1, 4), (0, 2), (0, 3)], coords))  # a 3-way junction at node 0
    paths = sorted(sorted(node_path(p, coords)) for p in P.split(P.points))
    assert paths == [[0, 1, 4], [0, 2], [0, 3]]


def test_chain_never_joins_free_ends_even_when_they_coincide():
    coords = {0: (0, 0, 0), 1: (1, 0, 0), 2: (2, 0, 0)}
    # segments 0-1 and 1-2 meet at node 1, but both ends there are free (-1): two polylines
    P = chain(segments([(0, 1), (1, 2)], coords, free=[(0, 1), (1, 0)]))
    assert len(P) == 2


def test_chain_empty():
    P = chain(Segments.empty(["strength"]))
    assert len(P) == 0 and len(P.points) == 0


# --- real meshes ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sphere():
    V, F = meshes.sphere(1.0, 4)
    Vp, _ = meshes.perturb(V, F, jitter=JITTER, seed=41)
    return lines3d.Mesh(Vp, F)


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_sphere_contour_is_one_closed_polyline(sphere, projection):
    kw = {"fov": 40.0} if projection == "perspective" else {"projection": "orthographic", "view_height": 2.5}
    cam = lines3d.Camera(eye=(1.0, 2.0, 3.0), target=(0, 0, 0), up=(0, 1, 0), width=640, height=480, **kw)
    polys = lines3d.extract(sphere, cam, lines=["contours"], visibility=False).polylines("contours")
    assert len(polys) == 1, f"{len(polys)} contour polylines on a sphere"
    assert closed(polys[0])
    check_exact_joins(polys, sphere.mean_edge_length)


@pytest.fixture(scope="module")
def torus():
    V, F = meshes.torus(1.0, 0.4)
    Vp, rot = meshes.perturb(V, F, jitter=JITTER, seed=43)
    return lines3d.Mesh(Vp, F), rot


# Views in the torus frame. The contour is two loops (GEOMETRY.md closed forms: along the axis the
# outer and inner equators; oblique orthographic v = atan2(-A, d_z) and that + pi; a perspective eye
# with |c_z| > r, phi +- arccos(r / rho), which never meet), cut where kr < 0. The expected count is
# the number of kr >= 0 runs of the closed form; these views keep kr well away from 0 except at
# transversal crossings.
TORUS_VIEWS = [
    ("orthographic", (0.0, 0.0, 1.0)),
    ("orthographic", (0.3, 0.5, 1.0)),
    ("orthographic", (1.0, -0.4, 0.6)),
    ("perspective", (0.2, 0.1, 4.0)),
    ("perspective", (2.5, 1.0, 2.0)),
]


def torus_camera(rot, projection, where_local):
    where = rot @ np.asarray(where_local, float)
    if projection == "orthographic":
        return lines3d.Camera(eye=4 * where / np.linalg.norm(where), target=(0, 0, 0), up=(0.3, 1, 0.2),
                              width=640, height=480, projection="orthographic", view_height=3.5)
    return lines3d.Camera(eye=where, target=(0, 0, 0), up=(0.3, 1, 0.2), fov=50.0, width=640, height=480)


def expected_torus_pieces(projection, where_local):
    """(number of pieces, number of closed loops) of the exact kr >= 0 contour."""
    w = np.asarray(where_local, float)
    if projection == "orthographic":
        loops, krs = metrics.torus_contour(1.0, 0.4, view_dir=w / np.linalg.norm(w))
    else:
        loops, krs = metrics.torus_contour(1.0, 0.4, eye=w)
    pieces, loops_closed = 0, 0
    for loop, kr in zip(loops, krs):
        # unambiguous: kr never grazes 0 (every local minimum of |kr| is a sign change or clear of 0)
        a = np.abs(kr[:-1])
        minima = (a <= np.roll(a, 1)) & (a <= np.roll(a, -1))
        sign_change = (np.sign(kr[:-1]) != np.sign(np.roll(kr[:-1], -1))) | \
            (np.sign(kr[:-1]) != np.sign(np.roll(kr[:-1], 1)))
        assert np.all(a[minima & ~sign_change] > 0.05), "kr grazes 0: the piece count is ambiguous"
        p, ends = metrics.split_loop(loop, kr >= 0)
        pieces += len(p)
        loops_closed += len(ends) == 0 and len(p) == 1
    return pieces, loops_closed


@pytest.mark.parametrize("projection,where", TORUS_VIEWS)
def test_torus_contour_piece_count(torus, projection, where):
    mesh, rot = torus
    h = mesh.mean_edge_length
    expect, expect_closed = expected_torus_pieces(projection, where)
    polys = lines3d.extract(mesh, torus_camera(rot, projection, where), lines=["contours"],
                            visibility=False).polylines("contours")
    n_closed = sum(closed(p, h) for p in polys)
    assert (len(polys), n_closed) == (expect, expect_closed), \
        f"{len(polys)} polylines ({n_closed} closed), expected {expect} ({expect_closed} closed)"
    check_exact_joins(polys, h)


def test_cube_silhouette_is_one_closed_hexagon():
    """Seen from a generic direction, the contours of a cube are its 6 silhouette edges, one loop."""
    V, F = meshes.cube(1.0, n=6)
    Vp, rot = meshes.perturb(V, F, jitter=0.02, seed=45)
    mesh = lines3d.Mesh(Vp, F)
    eye = rot @ np.array([3.0, 2.2, 4.1])
    cam = lines3d.Camera(eye=eye, target=(0, 0, 0), up=(0, 1, 0), fov=40.0, width=640, height=480)
    polys = lines3d.extract(mesh, cam, lines=["contours"], visibility=False).polylines("contours")
    assert len(polys) == 1 and closed(polys[0]), f"{len(polys)} contour polylines"
    # its corners: the 6 cube corners of the silhouette hexagon
    local = polys[0] @ rot
    corner = np.all(np.abs(np.abs(local) - 0.5) < 0.05 * mesh.mean_edge_length, axis=1)
    assert len(np.unique(np.sign(local[corner]).round(), axis=0)) == 6
    check_exact_joins(polys, mesh.mean_edge_length)


def test_cube_creases_have_no_joinable_open_ends():
    V, F = meshes.cube(1.0, n=6)
    Vp, _ = meshes.perturb(V, F, jitter=0.02, seed=46)
    mesh = lines3d.Mesh(Vp, F)
    cam = lines3d.Camera(eye=(3.0, 2.2, 4.1), target=(0, 0, 0), up=(0, 1, 0), width=640, height=480)
    polys = lines3d.extract(mesh, cam, lines=["creases"], visibility=False).polylines("creases")
    assert len(polys) == 12
    # every end is a cube corner, where three edges meet (a junction, rightly not joined)
    ends = np.array([q for p in polys for q in (p[0], p[-1])])
    d = np.linalg.norm(ends[:, None] - ends[None], axis=2)
    assert np.all((d < 1e-12).sum(axis=1) == 3), "each corner is the end of exactly 3 crease polylines"
    for p in polys:
        step = np.linalg.norm(np.diff(p, axis=0), axis=1)
        assert step.min() > 0


@pytest.mark.parametrize("projection,where", TORUS_VIEWS[:2] + TORUS_VIEWS[3:4])
def test_closed_loops_repeat_their_first_point_bitwise(torus, projection, where):
    """Loops repeat their first point, and both faces of an edge give the identical crossing point
    (GEOMETRY.md, the zero-crossing kernel), so the repeat is exact, not merely close."""
    mesh, rot = torus
    polys = lines3d.extract(mesh, torus_camera(rot, projection, where), lines=["contours"],
                            visibility=False).polylines("contours")
    loops = [p for p in polys if closed(p, mesh.mean_edge_length)]
    assert loops
    gaps = [float(np.abs(p[0] - p[-1]).max()) for p in loops]
    assert gaps == [0.0] * len(loops), f"loop closure gaps {gaps}"


# --- the compiled key pairing against a sort-based reference -----------------------------------------
def chain_by_sorting(seg):
    """The reference: pair the ends by sorting their keys (np.unique), then walk (the former chain)."""
    from lines3d.kernels import walk

    s = len(seg)
    keys = seg.keys.reshape(-1).copy()
    free = keys < 0
    keys[free] = keys.max() + 1 + np.arange(free.sum())
    degenerate = seg.keys[:, 0] == seg.keys[:, 1]
    keys[np.repeat(degenerate, 2)] = keys.max() + 1 + np.arange(2 * degenerate.sum())
    _, node = np.unique(keys, return_inverse=True)
    node = node.reshape(-1)
    degree = np.bincount(node)
    order = np.argsort(node, kind="stable")
    first = np.searchsorted(node[order], np.arange(len(degree)))
    partner = np.full(2 * s, -1, np.int64)
    pair = np.flatnonzero(degree == 2)
    a, b = order[first[pair]], order[first[pair] + 1]
    partner[a], partner[b] = b, a
    order, starts, closed = walk(partner, s)
    take = np.insert(order ^ 1, starts[:-1], order[starts[:-1]])
    return take, starts + np.arange(len(starts)), closed


@pytest.mark.parametrize("seed", range(6))
def test_chain_matches_the_sort_based_pairing(seed):
    """Random key graphs with paths, loops, junctions (3-5 ends on a key), free ends and zero-length
    segments: the compiled pairing chains exactly as pairing by sorting the keys does."""
    rng = np.random.default_rng(seed)
    s = int(rng.integers(1, 400))
    keys = rng.integers(0, max(2, int(s * rng.uniform(0.5, 1.5))), size=(s, 2))
    keys[rng.random((s, 2)) < 0.05] = -1
    same = rng.random(s) < 0.03
    keys[same, 1] = keys[same, 0]
    seg = Segments(rng.random((s, 2, 3)), keys, np.arange(s), {"a": rng.random((s, 2))})
    P = chain(seg)
    take, offsets, closed_ = chain_by_sorting(seg)
    assert np.array_equal(P.points, seg.points.reshape(-1, 3)[take]) and np.array_equal(P.offsets, offsets)
    assert np.array_equal(P.attrs["a"], seg.attrs["a"].reshape(-1)[take])
    assert np.array_equal(P.closed, closed_)
    assert (~P.closed).sum() > 0 and len(P) < s  # some paths were joined, some left open
    # the key table is left all -1 for the next call
    from lines3d.chain import _key_table
    assert (_key_table(1) == -1).all()


def test_rows_passes_consecutive_rows_through_and_copies_the_rest():
    """isolines stacks per-vertex fields for its kernels; fields that already are consecutive rows of
    one block go through as that block (no copy), anything else is copied, in the order given."""
    from lines3d.isolines import _rows

    block = np.arange(12.0).reshape(4, 3)
    same = _rows([block[1], block[2]], 3, "t")
    assert np.shares_memory(same, block) and np.array_equal(same, block[1:3])
    for arrays in ([block[2], block[1]], [block[0], block[2]], [block[1], np.ones(3)], [block[:, 0]]):
        out = _rows(arrays, len(arrays[0]), "t")
        assert not np.shares_memory(out, block) and np.array_equal(out, np.stack(arrays))


def test_selected_ranges_picks_whole_polylines():
    """selected_ranges: the point indices and offsets of the picked polylines, by mask or by index."""
    from lines3d.chain import selected_ranges

    offsets = np.array([0, 3, 3, 7, 8, 12])  # five polylines, the second empty
    mask = np.array([True, True, False, True, False])
    take, new, idx = selected_ranges(offsets, mask)
    assert take.tolist() == [0, 1, 2, 7] and new.tolist() == [0, 3, 3, 4] and idx.tolist() == [0, 1, 3]
    by_index = selected_ranges(offsets, np.array([4, 0]))
    assert by_index[0].tolist() == [8, 9, 10, 11, 0, 1, 2] and by_index[1].tolist() == [0, 4, 7]
    none = selected_ranges(offsets, np.zeros(5, bool))
    assert len(none[0]) == 0 and none[1].tolist() == [0] and len(none[2]) == 0
