"""Creases and boundaries: exact answers on a cube, an n-gon prism and an open tube.

Every mesh is jittered (0.02 h) and rotated; points are mapped back to the
mesh's own frame (``local = world @ R``) before comparing with the ideal edges.
"""
import numpy as np
import pytest

import lines3d
import meshes
import metrics

JITTER = 0.02
ON_EDGE = 0.05   # h: a point on a (jittered) edge line is within jitter * sqrt(3) ~ 0.035 h of it
COVER = 0.15     # h: every ideal edge point within this of a drawn point (samples every 0.1 h)


def _camera():
    return lines3d.Camera(eye=(2.0, 1.5, 4.0), target=(0, 0, 0), up=(0, 1, 0), fov=40.0, width=640, height=480)


def _perturbed(V, F, seed):
    Vp, rot = meshes.perturb(V, F, jitter=JITTER, seed=seed)
    return lines3d.Mesh(Vp, F), meshes.mean_edge_length(Vp, F), rot


def segment_distance(points, a, b):
    """(n,) distance from points to the segment [a, b]."""
    ab = b - a
    t = np.clip((points - a) @ ab / (ab @ ab), 0, 1)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def check_on_edges(drawn, edges, rot, h):
    """Each polyline lies on one ideal edge; return the edge index of each (local frame)."""
    owner = []
    for i, p in enumerate(drawn):
        local = p @ rot
        d = np.stack([segment_distance(local, a, b) for a, b in edges])  # (edges, k)
        best = int(np.argmin(d.max(axis=1)))
        worst = d[best].max() / h
        assert worst <= ON_EDGE, f"polyline {i} strays {worst:.3f}h from every ideal edge (nearest {best})"
        owner.append(best)
    return owner


def check_covers(drawn, edges, rot, h):
    samples = metrics.sample_polylines([p @ rot for p in drawn], 0.1 * h)
    for k, (a, b) in enumerate(edges):
        ideal = metrics.sample_polylines([np.stack([a, b])], 0.1 * h)
        gap = metrics.distance_to_polylines(ideal, [s[None] for s in samples]).max() / h if len(samples) else np.inf
        assert gap <= COVER, f"ideal edge {k} not covered: a point of it is {gap:.3f}h from any drawn point"


def n_points(polys):
    return sum(len(p) for p in polys)


# --- cube ---------------------------------------------------------------------------------------
CUBE = 1.0


def cube_edges(s=CUBE):
    c = s / 2
    corners = np.array([[x, y, z] for x in (-c, c) for y in (-c, c) for z in (-c, c)])
    return [(corners[i], corners[j]) for i in range(8) for j in range(i + 1, 8)
            if np.count_nonzero(corners[i] != corners[j]) == 1]


@pytest.fixture(scope="module")
def cube():
    V, F = meshes.cube(CUBE, n=6)  # each face a 4 x 4 grid of split squares: diagonals everywhere
    return _perturbed(V, F, seed=7)


@pytest.fixture(scope="module")
def cube_drawing(cube):
    mesh, _, _ = cube
    return lines3d.extract(mesh, _camera(), lines=["creases", "boundaries"], visibility=False)


def test_cube_creases_are_exactly_the_12_edges(cube, cube_drawing):
    mesh, h, rot = cube
    edges = cube_edges()
    assert len(edges) == 12
    drawn = cube_drawing.polylines("creases")
    # chaining stops at the 3-way corners, so each cube edge is one open polyline
    assert len(drawn) == 12, f"{len(drawn)} crease polylines, expected 12"
    owner = check_on_edges(drawn, edges, rot, h)  # no diagonal, no face-interior point
    assert sorted(owner) == list(range(12)), f"edges drawn: {sorted(owner)}"
    check_covers(drawn, edges, rot, h)
    for p, k in zip(drawn, owner):  # each polyline runs corner to corner
        a, b = edges[k]
        ends = p[[0, -1]] @ rot
        d = min(np.linalg.norm(ends - [a, b], axis=1).max(), np.linalg.norm(ends - [b, a], axis=1).max())
        assert d / h <= ON_EDGE, f"polyline on edge {k} does not run corner to corner ({d / h:.3f}h off)"


def test_cube_has_no_boundaries(cube_drawing):
    assert n_points(cube_drawing.polylines("boundaries")) == 0


def test_cube_crease_threshold_above_90_degrees_finds_nothing(cube):
    mesh, _, _ = cube
    drawing = lines3d.extract(mesh, _camera(), lines=["creases"], visibility=False, crease_angle=100.0)
    assert n_points(drawing.polylines("creases")) == 0


# --- n-gon prism ----------------------------------------------------------------------------------
N, PRISM_R, PRISM_H = 8, 1.0, 2.0  # side edges at 360/8 = 45 degrees, rims at 90


def prism_rims():
    a = 2 * np.pi * np.arange(N + 1) / N
    ring = np.stack([PRISM_R * np.cos(a), PRISM_R * np.sin(a)], 1)
    return [np.column_stack([ring, np.full(N + 1, z)]) for z in (-PRISM_H / 2, PRISM_H / 2)]


def rim_edges():
    return [(r[k], r[k + 1]) for r in prism_rims() for k in range(N)]


def side_edges():
    a = 2 * np.pi * np.arange(N) / N
    return [(np.array([PRISM_R * np.cos(t), PRISM_R * np.sin(t), -PRISM_H / 2]),
             np.array([PRISM_R * np.cos(t), PRISM_R * np.sin(t), PRISM_H / 2])) for t in a]


@pytest.fixture(scope="module")
def prism():
    V, F = meshes.prism(N, PRISM_R, PRISM_H, nz=5, capped=True)
    return _perturbed(V, F, seed=11)


@pytest.mark.parametrize("angle", [50.0, 65.0, 80.0])
def test_prism_rims_are_the_creases_between_360_over_n_and_90(prism, angle):
    mesh, h, rot = prism
    drawn = lines3d.extract(mesh, _camera(), lines=["creases"], visibility=False,
                            crease_angle=angle).polylines("creases")
    assert len(drawn) == 2, f"crease_angle {angle}: {len(drawn)} polylines, expected the 2 rims"
    check_rims(drawn, rot, h)


def check_rims(drawn, rot, h):
    """The two polylines are the two closed rims, one each, on them and covering them."""
    rims, found = prism_rims(), []
    for p in drawn:
        local = p @ rot
        assert np.allclose(p[0], p[-1]), "a rim is a closed loop"
        k = int(np.argmin([np.abs(local[:, 2] - r[0, 2]).max() for r in rims]))
        found.append(k)
        d = metrics.distance_to_polylines(local, [rims[k]]) / h
        assert d.max() <= ON_EDGE, f"rim point {d.max():.3f}h off the ideal rim"
    assert sorted(found) == [0, 1], "one polyline per rim"
    check_covers(drawn, rim_edges(), rot, h)


def test_prism_side_edges_join_below_360_over_n(prism):
    mesh, h, rot = prism
    drawn = lines3d.extract(mesh, _camera(), lines=["creases"], visibility=False,
                            crease_angle=30.0).polylines("creases")
    edges = rim_edges() + side_edges()
    # every prism corner is a 3-way junction: 2 N rim pieces + N side edges
    assert len(drawn) == 3 * N, f"{len(drawn)} polylines, expected {3 * N}"
    owner = check_on_edges(drawn, edges, rot, h)
    assert sorted(owner) == list(range(3 * N))
    check_covers(drawn, edges, rot, h)


def test_prism_has_no_boundaries_and_open_prism_rims_are_boundaries():
    V, F = meshes.prism(N, PRISM_R, PRISM_H, nz=5, capped=True)
    mesh, _, _ = _perturbed(V, F, seed=12)
    closed = lines3d.extract(mesh, _camera(), lines=["boundaries"], visibility=False)
    assert n_points(closed.polylines("boundaries")) == 0
    V, F = meshes.prism(N, PRISM_R, PRISM_H, nz=5, capped=False)
    mesh, h, rot = _perturbed(V, F, seed=13)
    drawing = lines3d.extract(mesh, _camera(), lines=["boundaries", "creases"], visibility=False,
                              crease_angle=50.0)
    drawn = drawing.polylines("boundaries")
    assert len(drawn) == 2, f"{len(drawn)} boundary polylines, expected the 2 rims"
    check_rims(drawn, rot, h)
    assert n_points(drawing.polylines("creases")) == 0  # 45-degree side edges < 50; rims are not interior


# --- open tube ------------------------------------------------------------------------------------
TUBE_R, TUBE_H, TUBE_NU = 1.0, 3.0, 96


@pytest.fixture(scope="module")
def tube():
    V, F = meshes.cylinder(TUBE_R, TUBE_H, nu=TUBE_NU, nz=40)
    return _perturbed(V, F, seed=17)


def test_open_tube_boundaries_are_its_two_rims(tube):
    mesh, h, rot = tube
    drawing = lines3d.extract(mesh, _camera(), lines=["boundaries", "creases"], visibility=False)
    drawn = drawing.polylines("boundaries")
    assert len(drawn) == 2, f"{len(drawn)} boundary polylines, expected 2"
    tops = []
    for p in drawn:
        assert np.allclose(p[0], p[-1]), "a rim is a closed loop"
        local = p @ rot
        z = local[:, 2]
        side = np.sign(z.mean())
        tops.append(side)
        assert np.abs(z - side * TUBE_H / 2).max() / h <= ON_EDGE
        rho = np.hypot(local[:, 0], local[:, 1])
        chord = TUBE_R * (1 - np.cos(np.pi / TUBE_NU))  # boundary edges are chords of the rim circle
        assert rho.max() <= TUBE_R + ON_EDGE * h and rho.min() >= TUBE_R - chord - ON_EDGE * h
        # each rim goes once all the way round
        turn = np.unwrap(np.arctan2(local[:, 1], local[:, 0]))
        assert abs(abs(turn[-1] - turn[0]) - 2 * np.pi) < 1e-6
    assert sorted(tops) == [-1.0, 1.0]
    assert n_points(drawing.polylines("creases")) == 0  # 3.75-degree dihedrals


# --- crease networks: scan noise is dropped, modelled creases stay -------------------------------
def roof(ny):
    """A roof z = -0.5 |x| over x in [-2, 2] (41 columns), ny rows 0.1 apart along the fold.

    The fold x = 0 is one open crease network of ny - 1 edges, 53 degrees (2 atan 0.5)."""
    V, F = meshes.height_field(lambda x, y: -0.5 * np.abs(x), -2.0, 2.0, 0.0, 0.1 * (ny - 1), 41, ny)
    return _perturbed(V, F, seed=23)


def fold_length(drawn, h):
    return metrics.polyline_length(drawn) / h


def test_short_open_crease_is_dropped_as_noise_and_kept_on_request():
    """A fold 0.4 long (4 edges, ~3.3 h: h mixes the 0.1 grid edges and their diagonals) is shorter
    than the default crease_min_length of 8 h: not drawn. With the filter off, or below its length,
    it is drawn whole."""
    mesh, h, rot = roof(5)
    assert lines3d.DEFAULTS["crease_min_length"] == 8.0
    cam = lines3d.Camera.fit(mesh, direction=(0.2, -1.0, 1.0))
    assert n_points(lines3d.extract(mesh, cam, lines=["creases"], visibility=False).polylines("creases")) == 0
    for t in (0.0, 3.0):
        drawn = lines3d.extract(mesh, cam, lines=["creases"], visibility=False,
                                crease_min_length=t).polylines("creases")
        assert len(drawn) == 1 and fold_length(drawn, h) == pytest.approx(0.4 / h, rel=0.02)
        assert np.abs((np.concatenate(drawn) @ rot)[:, 0]).max() / h <= ON_EDGE  # on the fold x = 0


def test_long_open_crease_is_kept():
    """The same fold over 40 edges (4.0 long, ~33 h) is far above the default: drawn whole."""
    mesh, h, rot = roof(41)
    drawn = lines3d.extract(mesh, lines3d.Camera.fit(mesh, direction=(0.2, -1.0, 1.0)), lines=["creases"],
                            visibility=False).polylines("creases")
    assert len(drawn) == 1 and fold_length(drawn, h) == pytest.approx(4.0 / h, rel=0.02)


def test_short_closed_rim_is_kept(prism):
    """A prism rim is closed: kept even when shorter than the minimum length (8 edges here)."""
    mesh, h, rot = prism
    drawn = lines3d.extract(mesh, _camera(), lines=["creases"], visibility=False, crease_angle=50.0,
                            crease_min_length=100.0).polylines("creases")
    assert len(drawn) == 2
    check_rims(drawn, rot, h)


def test_bunny_scan_noise_creases_are_dropped():
    """The scanned bunny has no modelled crease: at 45 degrees its 131 crease networks are noise,
    112 of them shorter than 4 h. The default keeps the few long ones (7 networks of 8 to 37 h): 36% of the
    drawn crease length (310 h), in 35 polylines of 113."""
    from conftest import shared_mesh

    mesh = lines3d.load(shared_mesh("stanford-bunny.obj"))
    cam = lines3d.Camera.fit(mesh, direction=(0.45, 0.35, 1.0))
    every = lines3d.extract(mesh, cam, lines=["creases"], visibility=False, crease_min_length=0)
    kept = lines3d.extract(mesh, cam, lines=["creases"], visibility=False)
    h = mesh.mean_edge_length
    print(f"bunny creases: {len(every.polylines('creases'))} polylines {fold_length(every.polylines('creases'), h):.0f} h "
          f"-> {len(kept.polylines('creases'))} polylines {fold_length(kept.polylines('creases'), h):.0f} h")
    assert fold_length(kept.polylines("creases"), h) < 0.4 * fold_length(every.polylines("creases"), h)
    assert 0 < len(kept.polylines("creases")) <= 0.35 * len(every.polylines("creases"))
