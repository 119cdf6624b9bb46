"""Exact answers for the pieces behind whole contours: the hysteresis trim, the small-loop drop, the
contour join keys across creases and the same-kind doubles step."""
import numpy as np
import pytest

import lines3d
from lines3d.chain import Polylines
from lines3d.plot import Strokes, drop_doubles
from lines3d.strokes import drop_small_loops, trim_negative_runs

import meshes


def _line(values, closed=False):
    """A polyline along x at 1 px spacing (pixels = the points' x, y), attribute ``kr`` = values."""
    n = len(values)
    P = np.c_[np.arange(n, dtype=float), np.zeros(n), np.zeros(n)]
    return Polylines(P, np.array([0, n], np.int64), {"kr": np.asarray(values, float)}, np.array([closed]))


def _pieces(P):
    return [P.points[a:b, 0].tolist() for a, b in zip(P.offsets[:-1], P.offsets[1:])]


def test_a_long_negative_run_is_cut_and_the_pieces_reach_into_it():
    """kr < 0 at x = 4, 5 spans x = 3 .. 6 (3 px >= 2): cut; the first piece runs to x = 4, the first
    point of the cut run, the second starts at x = 6. The attribute is dropped."""
    P = _line([1, 1, 1, 1, -1, -1, 1, 1, 1, 1, 1])
    out = trim_negative_runs(P, "kr", P.points[:, :2], 2.0)
    assert _pieces(out) == [[0, 1, 2, 3, 4], [6, 7, 8, 9, 10]]
    assert "kr" not in out.attrs and not out.closed.any()


def test_a_short_negative_run_is_drawn_through():
    """kr < 0 at x = 5 alone spans x = 4 .. 6: 2 px, cut at min_gap 2 (not shorter), kept at 2.5."""
    P = _line([1, 1, 1, 1, 1, -1, 1, 1, 1, 1, 1])
    assert _pieces(trim_negative_runs(P, "kr", P.points[:, :2], 2.0)) == [[0, 1, 2, 3, 4, 5], [6, 7, 8, 9, 10]]
    assert _pieces(trim_negative_runs(P, "kr", P.points[:, :2], 2.5)) == [list(range(11))]


def test_a_short_positive_run_between_negative_ones_is_cut():
    """kr >= 0 at x = 5 alone, between negative runs: 2 px between them, cut at min_gap 2.5 (nothing
    left), kept at 1.5 (the piece x = 5 .. 6)."""
    P = _line([-1, -1, -1, -1, -1, 1, -1, -1, -1, -1, -1])
    assert _pieces(trim_negative_runs(P, "kr", P.points[:, :2], 2.5)) == []
    assert _pieces(trim_negative_runs(P, "kr", P.points[:, :2], 1.5)) == [[5, 6]]


def test_a_loop_keeps_a_short_negative_run_across_its_seam():
    """A unit square loop (4 px round, its last point repeating its first) with kr < 0 at its first
    point only: that run wraps round the seam, spans 2 px, and is filled at min_gap 2.5, so the loop
    stays whole and closed; at min_gap 1.5 the loop opens there into one piece, from (1, 0) round to
    the cut point (0, 0)."""
    sq = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0]], float)
    P = Polylines(sq, np.array([0, 5], np.int64), {"kr": np.array([-1.0, 1, 1, 1, -1])}, np.array([True]))
    whole = trim_negative_runs(P, "kr", sq[:, :2], 2.5)
    assert len(whole) == 1 and whole.closed[0] and len(whole.points) == 5
    opened = trim_negative_runs(P, "kr", sq[:, :2], 1.5)
    assert len(opened) == 1 and not opened.closed[0]
    np.testing.assert_array_equal(opened.points, sq[1:])


def test_small_loops_go_open_lines_stay():
    """Closed loops under the world or the pixel extent are dropped, unless exempt (bounded by a drawn
    crease) for the world extent; an open line as small stays."""
    tiny = np.array([[0, 0, 0], [0.4, 0, 0], [0.4, 0.4, 0], [0, 0, 0]], float)
    big = tiny * 10
    P = Polylines(np.vstack([tiny, big, tiny]), np.array([0, 4, 8, 12], np.int64), {},
                  np.array([True, True, False]))
    out = drop_small_loops(P, P.points[:, :2], min_extent=1.0, min_pixels=0.0)
    assert out.closed.tolist() == [True, False] and len(out.points) == 8
    exempt = np.zeros(12, bool)
    exempt[2] = True  # a point of the tiny loop
    out = drop_small_loops(P, P.points[:, :2], min_extent=1.0, min_pixels=0.0, exempt=exempt)
    assert out.closed.tolist() == [True, True, False]
    out = drop_small_loops(P, P.points[:, :2] * 0.1, min_extent=0.0, min_pixels=1.0, exempt=exempt)  # big: 0.4 px
    assert out.closed.tolist() == [False]


def test_contour_keys_join_the_two_sides_of_every_crease_edge_not_drawn():
    """An open box (a cube without its top face, 4 x 4 quads a side): every edge along its 8 sides is a
    crease, which splits the smooth surface, and they form one open network 8 units long. Where that
    network is not drawn (crease_min_length 40), the contour keys give each mesh edge exactly one key,
    shared by both faces of the edge; where it is drawn (8), each side of a crease keeps its own key."""
    V, F = meshes.cube(1.0, 4)
    F = F[V[F].mean(axis=1)[:, 2] < 0.49]
    mesh = lines3d.Mesh(V, F)
    s = mesh.smooth_surface(45.0)
    assert len(s.edges) > len(mesh.edges)  # the split is there
    fe = mesh.feature_edges(45.0)
    assert not fe.kept(40.0).any() and fe.kept(8.0).all()
    for min_length, per_crease in ((40.0, 1), (8.0, 2)):
        keys = mesh.contour_face_edges(45.0, min_length)
        pairs = np.unique(np.c_[mesh.face_edges.reshape(-1), keys.reshape(-1)], axis=0)
        per_edge = np.bincount(pairs[:, 0], minlength=len(mesh.edges))
        want = np.ones(len(mesh.edges), np.int64)
        want[fe.crease[mesh.edge_face_count[fe.crease] == 2]] = per_crease
        np.testing.assert_array_equal(per_edge, want)
        assert len(np.unique(pairs[:, 1])) == len(pairs)  # and each key belongs to one mesh edge


def test_contour_normals_split_only_at_drawn_creases():
    """An open box (a cube without its top face): its 8 creased sides form one open network, 8 units
    long (28.2 mean edge lengths). At crease_min_length 8 it is drawn and the contour normals are the sector
    normals; at 40 it is not, and every smooth copy of a vertex gets the vertex's one area-weighted
    normal."""
    V, F = meshes.cube(1.0, 4)
    F = F[V[F].mean(axis=1)[:, 2] < 0.49]
    mesh = lines3d.Mesh(V, F)
    s = mesh.smooth_surface(45.0)
    fe = mesh.feature_edges(45.0)
    assert not fe.network_closed.any() and np.allclose(fe.network_length * mesh.mean_edge_length, 8.0)
    assert len(s.vertices) > len(np.unique(F))  # the creases split the smooth surface
    np.testing.assert_array_equal(mesh.contour_normals(45.0, 8.0), s.normals)
    np.testing.assert_array_equal(mesh.contour_normals(45.0, 40.0), mesh.vertex_normals[s.parent])


@pytest.mark.parametrize("gap, kept", [(0.5, [100.0]), (3.0, [100.0, 60.0])])
def test_drop_doubles_draws_a_parallel_copy_once(gap, kept):
    """Two horizontal contour strokes, 100 and 60 px long, the shorter over the middle of the longer:
    0.5 px apart the shorter is drawn by the longer and goes; 3 px apart both stay. A crease and a
    ridge at the same place are left alone (other kinds, and a kind outside DOUBLES_KINDS)."""
    long_ = np.c_[np.linspace(0, 100, 101), np.zeros(101)]
    short = np.c_[np.linspace(20, 80, 61), np.full(61, gap)]
    S = Strokes.from_list([long_, short], kind="contours")
    out = drop_doubles(S, 1.0)
    assert sorted(out.lengths().round(6).tolist(), reverse=True) == kept
    other = Strokes.from_list([long_, short, short], kind=["contours", "creases", "ridges"])
    assert sorted(drop_doubles(other, 1.0).lengths().round(6).tolist()) == [60.0, 60.0, 100.0]


# --- contour normals smoothed at the drawing's scale ---------------------------------------------------------
@pytest.fixture(scope="module")
def bumpy_sphere():
    """A unit sphere (h = mean edge length) with radial bumps 0.4 h high and 5 h in wavelength."""
    V, F = meshes.sphere(1.0, 5)
    h = meshes.mean_edge_length(V, F)
    n = V / np.linalg.norm(V, axis=1, keepdims=True)
    k = 2 * np.pi / (5 * h)
    bump = 0.4 * h * np.sin(k * n[:, 0]) * np.sin(k * n[:, 1]) * np.sin(k * n[:, 2])
    return lines3d.Mesh(n * (1 + bump[:, None]), F), h


def test_smoothed_contour_normals_give_one_loop_round_the_bumps(bumpy_sphere):
    """Without smoothing, the n.v zero set rings the bumps near the rim with small loops (>= 10 pieces).
    With the normals smoothed over half a wavelength (contour_smoothing in px), it is ONE closed loop
    whose length is the exact rim circle's 2 pi sqrt(1 - 1/d^2) (d: the eye's distance) within 2 %,
    lying on the bumpy surface (within its 0.4 h of the unit sphere)."""
    mesh, h = bumpy_sphere
    cam = lines3d.Camera.fit(mesh, direction=(0.4, 0.3, 1.0), width=800, height=600)
    d = np.linalg.norm(cam.eye)
    px = float(cam.pixel_size(d))
    raw = lines3d.extract(mesh, cam, visibility=False, lines=["contours"]).lines("contours")
    assert len(raw) >= 10, len(raw)
    out = lines3d.extract(mesh, cam, visibility=False, lines=["contours"], contour_smoothing=2.5 * h / px)
    L = out.lines("contours")
    exact = 2 * np.pi * np.sqrt(1 - 1 / d ** 2)
    assert len(L) == 1 and L.closed.all(), len(L)
    assert abs(L.lengths()[0] / exact - 1) <= 0.02, (L.lengths()[0], exact)
    assert np.abs(np.linalg.norm(L.points, axis=1) - 1).max() <= 0.4 * h + 1e-9


def test_contour_smoothing_is_rounded_to_steps_of_the_edge_length(bumpy_sphere):
    """The width in px becomes a world width at the mesh's depth, rounded to 0.25 h: under 0.125 h it is
    0 (the unsmoothed field itself), and two widths in one step give the same cached normals."""
    from lines3d.drawing import DEFAULTS
    from lines3d.fields import CONTOUR_SIGMA_STEP, ViewFields

    mesh, h = bumpy_sphere
    cam = lines3d.Camera.fit(mesh, direction=(0.4, 0.3, 1.0), width=800, height=600)
    hs = mesh.smooth_surface(45.0).mean_edge_length
    from lines3d.scale import pixel_length

    px = pixel_length(cam, mesh.depth_sample(45.0))  # a pixel at the mesh's median depth

    def sigma(width_px):
        return ViewFields(mesh, cam, dict(DEFAULTS, contour_smoothing=width_px)).contour_sigma

    assert sigma(0.0) == 0.0 and sigma(0.1 * hs / px) == 0.0
    assert sigma(1.0 * hs / px) == pytest.approx(1.0 * hs) and sigma(1.1 * hs / px) == pytest.approx(1.0 * hs)
    assert sigma(1.2 * hs / px) == pytest.approx(1.25 * hs) and CONTOUR_SIGMA_STEP == 0.25


def test_a_capped_cylinder_has_one_closed_contour_through_its_rims():
    """A capped cylinder seen from above and in front: the contour is ONE closed stroke, the two side
    rulings joined by the front half of the bottom rim and the back half of the top rim (crease
    contours, where the side's interpolated n.v and the cap's differ in sign). The crease contour meets
    each ruling where the side's n.v vanishes on the rim edge, the very point the ruling ends at, so
    nothing is left between them: no gap, no overshoot (exact join, one polyline)."""
    import trimesh

    c = trimesh.creation.cylinder(radius=1.0, height=2.0, sections=64)
    mesh = lines3d.Mesh(np.asarray(c.vertices), np.asarray(c.faces))
    cam = lines3d.Camera.fit(mesh, direction=(0.9, 0.8, 0.3), width=800, height=600)
    d = lines3d.extract(mesh, cam, visibility=False, lines=["contours"])
    L = d.lines("contours")
    assert len(L) == 1 and L.closed.all(), (len(L), L.closed)
    # the loop: two rulings (x^2 + y^2 = 1, |z| < 1) and two half rims (|z| = 1)
    P = L.points
    r = np.hypot(P[:, 0], P[:, 1])
    ruling = (r >= np.cos(np.pi / 64) - 1e-9) & (np.abs(P[:, 2]) < 1 - 1e-9)  # on the 64-gon's sides
    rim = np.abs(np.abs(P[:, 2]) - 1) < 1e-9
    assert np.all(ruling | rim) and np.all(r <= 1 + 1e-9)
    assert ruling.any() and (P[rim, 2] > 0).any() and (P[rim, 2] < 0).any()


# --- T-junctions: a stroke that ends on another is drawn on from it ----------------------------------------
def _T(gap=0.5, angle=90.0):
    """A horizontal stroke from (0, 0) to (100, 0) and one that ends ``gap`` px above its middle, coming
    in at ``angle`` degrees from 40 px away."""
    from lines3d.plot import Strokes

    h = np.c_[np.linspace(0, 100, 51), np.zeros(51)]
    a = np.radians(angle)
    t = np.linspace(40, 0, 21)[:, None]
    v = np.array([50.0, gap]) + t * np.array([np.cos(a), np.sin(a)])
    return Strokes.from_list([h, v], kind=["contours", "contours"])


def test_t_junctions_find_the_end_on_the_middle_of_the_other():
    from lines3d.junctions import t_junctions

    S = _T()
    end, target, seg, t = t_junctions(S.points, S.offsets, S.closed, np.zeros(2, int), 1.0)
    assert end.tolist() == [3] and target.tolist() == [0]  # the last end of stroke 1 meets stroke 0
    x = S.points[seg[0]] + t[0] * (S.points[seg[0] + 1] - S.points[seg[0]])
    np.testing.assert_allclose(x, [50.0, 0.0], atol=1e-12)
    # too far, too near the other's end, or coming in alongside: no T
    for S, kw in ((_T(gap=1.5), {}), (_T(angle=10.0), {"min_angle": 30.0})):
        assert len(t_junctions(S.points, S.offsets, S.closed, np.zeros(2, int), 1.0, **kw)[0]) == 0
    S = _T()
    assert len(t_junctions(S.points, S.offsets, S.closed, np.zeros(2, int), 1.0, margin=60.0)[0]) == 0
    # another layer does not meet it
    assert len(t_junctions(S.points, S.offsets, S.closed, np.array([0, 1]), 1.0)[0]) == 0


@pytest.mark.parametrize("angle, joined", [(60.0, 90.0 / 2 + 40), (120.0, 50.0 + 40)])
def test_merge_draws_a_t_on_into_the_straighter_half(angle, joined):
    """The stroke ending on the middle of the horizontal one joins the half it runs on into (for a
    60 degree approach from the right the left half, 50 px; for 120 degrees the right half): two
    strokes, 90 px and 50 px, and the same drawn length."""
    from lines3d.plot import merge

    S = _T(angle=angle)
    M = merge(S, 1.134)
    assert len(M) == 2
    np.testing.assert_allclose(sorted(M.lengths()), [50.0, 90.0 + 0.5], atol=1e-9)
    assert M.lengths().sum() == pytest.approx(S.lengths().sum() + 0.5)  # the 0.5 px gap is bridged


def test_merge_joins_a_spur_into_a_loop_and_halves_nothing_joins_back():
    """A loop with a spur ending on it becomes one open stroke (loop + spur); a loop met by nothing stays
    a loop, and so does a stroke whose T is in another layer."""
    from lines3d.plot import Strokes, merge

    t = np.linspace(0, 2 * np.pi, 65)
    loop = np.c_[50 * np.cos(t), 50 * np.sin(t)]
    loop[-1] = loop[0]
    spur = np.c_[np.linspace(0, 49.5, 20), np.zeros(20)]
    M = merge(Strokes.from_list([loop, spur], kind=["contours"] * 2, closed=[True, False]), 1.134)
    assert len(M) == 1 and not M.closed[0]
    L = Strokes.from_list([loop, spur], kind=["contours"] * 2, closed=[True, False]).lengths()
    assert M.lengths()[0] == pytest.approx(L.sum() + 0.5, abs=1e-3)  # the bridge to the 64-gon: 0.5 px
    M = merge(Strokes.from_list([loop, spur], kind=["contours", "creases"], closed=[True, False]), 1.134)
    assert len(M) == 2 and M.closed.sum() == 1


def test_merge_never_folds_a_join_back():
    """Two strokes whose ends meet but that would fold back on each other (a turn of 170 degrees) stay
    apart; at a right angle they join."""
    from lines3d.plot import Strokes, merge

    a = np.c_[np.linspace(0, 50, 26), np.zeros(26)]
    for angle, n in ((170.0, 2), (90.0, 1)):
        r = np.radians(180.0 - angle)
        b = np.array([50.0, 0.0]) + np.linspace(0, 40, 21)[:, None] * np.array([-np.cos(r), np.sin(r)])
        assert len(merge(Strokes.from_list([a, b], kind=["contours"] * 2), 1.134)) == n, angle


def test_drop_doubles_draws_a_stroke_that_runs_back_alongside_itself_once():
    """A U-shaped stroke whose arms are 0.5 px apart over 60 px: its later arm is the double of its
    earlier one and goes (beyond the SELF_GAP tolerances round the bend); arms 3 px apart both stay."""
    from lines3d.plot import Strokes, drop_doubles

    for gap, kept in ((0.5, 1), (3.0, 0)):
        x = np.linspace(0, 60, 121)
        t = np.linspace(-np.pi / 2, np.pi / 2, 9)
        bend = np.c_[60 + 0.5 * gap * np.cos(t), 0.5 * gap * np.sin(t)]
        U = np.vstack([np.c_[x, np.full_like(x, -gap / 2)], bend[1:-1], np.c_[x[::-1], np.full_like(x, gap / 2)]])
        S = Strokes.from_list([U], kind=["contours"])
        out = drop_doubles(S, 1.0)
        drawn = out.lengths().sum()
        if kept:  # about one arm and the bend are left
            assert 60.0 <= drawn <= 60.0 + 4 * 1.0 + np.pi * gap, drawn
        else:
            assert drawn == pytest.approx(S.lengths().sum())
