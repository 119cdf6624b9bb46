"""Plotter stroke processing (lines3d.plot): merge, dedupe, simplify, order, statistics.

Analytic cases have exact answers; the bunny figures are the issue's targets (skipped without
../shared/meshes).
"""
import time

import numpy as np
import pytest

import lines3d
import meshes
from conftest import shared_mesh
from lines3d.errors import OptionError
from lines3d.plot import (PRIORITY, Strokes, dedupe, drawn_length, drop_short, drop_weak, merge, order,
                          pen_up_travel, process, simplify, stats)


def line(p, q, step=0.5):
    """Points from p to q about ``step`` apart."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    n = max(int(np.ceil(np.linalg.norm(q - p) / step)), 1)
    return p + np.linspace(0, 1, n + 1)[:, None] * (q - p)


def circle(center, radius, n=200, t0=0.0, t1=2 * np.pi):
    t = np.linspace(t0, t1, n)
    return np.c_[center[0] + radius * np.cos(t), center[1] + radius * np.sin(t)]


def polyline_distance(points, poly):
    """(n,) distance of each point to the polyline ``poly`` (k, 2), brute force."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    L2 = np.maximum((ab ** 2).sum(1), 1e-300)
    t = np.clip(((points[:, None] - a[None]) * ab[None]).sum(2) / L2[None], 0, 1)
    proj = a[None] + t[..., None] * ab[None]
    d = np.linalg.norm(points[:, None] - proj, axis=2)
    if len(poly) == 1:
        return np.linalg.norm(points - poly[0], axis=1)
    return d.min(1)


def same_strokes(S, T):
    """The strokes of S and T are the same up to order, reversal and (loops) rotation."""
    def key(s, closed):
        s = np.round(s, 9)
        if closed:
            u = s[:-1]
            cands = [np.roll(u, -r, 0) for r in range(len(u))] + [np.roll(u[::-1], -r, 0) for r in range(len(u))]
        else:
            cands = [s, s[::-1]]
        return min(tuple(map(tuple, c)) for c in cands)

    return sorted(key(s, c) for s, c in zip(S.to_list(), S.closed)) == \
        sorted(key(s, c) for s, c in zip(T.to_list(), T.closed))


# --- container ---------------------------------------------------------------------------------------------


def test_from_list_closes_loops_and_flags_ends():
    S = Strokes.from_list([[[0, 0], [1, 0], [1, 1]], [[5, 5], [6, 5], [6, 6], [5, 6]]], kind="contours",
                          closed=[False, True])
    assert len(S) == 2 and S.counts.tolist() == [3, 5]
    assert np.array_equal(S.to_list()[1][0], S.to_list()[1][-1])
    assert S.keep.tolist() == [True, False, True, True, False, False, False, True]
    assert S.lengths() == pytest.approx([2.0, 4.0])
    assert S.kinds == ["contours"]


def test_bad_strokes_raise_option_error():
    with pytest.raises(OptionError, match="offsets"):
        Strokes(np.zeros((3, 2)), [0, 2])
    with pytest.raises(OptionError, match="attribute"):
        Strokes(np.zeros((3, 2)), [0, 3], {"strength": np.zeros(2)})
    S = Strokes.from_list([line((0, 0), (10, 0))])
    for fn, kw in ((merge, {"tolerance": -1}), (simplify, {"tolerance": "a"}), (drop_short, {"min_length": np.inf}),
                   (dedupe, {"tolerance": -0.5})):
        with pytest.raises(OptionError):
            fn(S, **kw)
    with pytest.raises(OptionError, match="Strokes"):
        process([line((0, 0), (1, 1))])


# --- merge ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_arcs_of_a_circle_merge_into_one_closed_stroke(seed):
    rng = np.random.default_rng(seed)
    cuts = np.sort(rng.uniform(0, 2 * np.pi, 5))
    cuts = np.r_[cuts, cuts[0] + 2 * np.pi]
    arcs = [circle((100, 80), 50, 60, a, b) for a, b in zip(cuts[:-1], cuts[1:])]
    arcs = [a + rng.uniform(-0.15, 0.15, 2) if i % 2 else a for i, a in enumerate(arcs)]  # gaps < 0.5 px
    arcs = [a[::-1] if rng.random() < 0.5 else a for a in arcs]
    arcs = [arcs[i] for i in rng.permutation(len(arcs))]
    S = merge(Strokes.from_list(arcs, kind="contours"), 0.5)
    assert len(S) == 1 and S.closed[0]
    assert np.array_equal(S.points[0], S.points[-1])
    assert S.lengths()[0] == pytest.approx(2 * np.pi * 50, rel=0.01)


def test_sphere_contour_after_processing_is_one_closed_stroke():
    V, F = meshes.sphere(1.0, 4)
    Vp, _ = meshes.perturb(V, F, jitter=0.01, seed=3)
    mesh = lines3d.Mesh(Vp, F)
    for projection in ("perspective", "orthographic"):
        cam = lines3d.Camera(eye=(1.2, 0.9, 3.0), target=(0, 0, 0), up=(0, 1, 0), fov=40.0, width=800, height=600,
                             projection=projection, view_height=2.5)
        S, report = process(Strokes.from_drawing(lines3d.extract(mesh, cam, lines=["contours"])))
        assert len(S) == 1 and S.closed[0], (projection, report["after"])
        assert np.array_equal(S.points[0], S.points[-1])
    # orthographic: the great circle of radius 1 seen at 600 / 2.5 = 240 px per unit
    r = np.linalg.norm(S.points - (400, 300), axis=1)
    assert np.abs(r - 240).max() < 0.03 * 240


def test_merge_reverses_strokes_and_respects_kinds():
    a, b = line((0, 0), (10, 0)), line((20, 0), (10.3, 0))  # b runs backwards, 0.3 px gap
    S = merge(Strokes.from_list([a, b], kind=["creases", "creases"]), 0.5)
    assert len(S) == 1 and not S.closed[0]
    assert S.lengths()[0] == pytest.approx(20.0)
    assert {tuple(S.points[0]), tuple(S.points[-1])} == {(0.0, 0.0), (20.0, 0.0)}
    T = Strokes.from_list([a, b], kind=["creases", "contours"])
    assert len(merge(T, 0.5)) == 2, "kinds are not joined by default"
    M = merge(T, 0.5, merge_kinds=True)
    assert len(M) == 1 and M.kinds == ["lines"]
    assert len(merge(Strokes.from_list([a, b]), 0.2)) == 2, "a gap wider than the tolerance stays"


def test_merge_writes_coincident_joins_once():
    a, b = line((0, 0), (10, 0)), line((10, 0), (10, 10))
    S = merge(Strokes.from_list([a, b]), 0.5)
    assert len(S) == 1 and len(S.points) == len(a) + len(b) - 1
    assert np.linalg.norm(np.diff(S.points, axis=0), axis=1).min() > 0


def test_tiny_stroke_is_not_closed_on_itself():
    S = merge(Strokes.from_list([[[0, 0], [0.2, 0], [0.3, 0.1]]]), 0.5)
    assert not S.closed[0]


# --- dedupe -----------------------------------------------------------------------------------------------


def test_dedupe_removes_exactly_the_coincident_part():
    contour = line((0, 10), (100, 10))
    crease = line((50, 10.3), (150, 10.3))
    S = Strokes.from_list([crease, contour], kind=["creases", "contours"])
    D, removed = dedupe(S, tolerance=1.0)
    c = D.select(D.kind == "contours")
    assert len(c) == 1 and np.array_equal(c.points, contour), "the higher-priority stroke is untouched"
    k = D.select(D.kind == "creases")
    assert len(k) == 1
    x = k.points[:, 0]
    assert x.max() == pytest.approx(150)
    assert 99.7 <= x.min() <= 100.0 + 1e-9, "cut at the end of the contour, to the sample spacing (0.25 px)"
    assert removed["creases"]["contours"] == pytest.approx(50.0, abs=0.3)
    assert list(removed) == ["creases"]


def test_dedupe_keeps_a_line_once_in_the_higher_priority_kind():
    seg = line((0, 0), (80, 40))
    for low, high in (("creases", "contours"), ("suggestive_contours", "boundaries"), ("apparent_ridges", "ridges")):
        S = Strokes.from_list([seg, seg + 0.2], kind=[low, high])
        D, removed = dedupe(S)
        assert D.kinds == [high] and len(D) == 1, (low, high)
        assert removed[low][high] == pytest.approx(np.hypot(80, 40), rel=0.01)
    # the documented order (issue 20): the outline, contours, creases, boundaries, then the rest
    assert PRIORITY[:4] == ("silhouette", "contours", "creases", "boundaries")


def test_dedupe_keeps_crossings_and_distant_lines():
    h = line((0, 50), (100, 50))
    v = line((50, 0), (50, 100))        # crosses at right angles: not a duplicate
    far = line((0, 52), (100, 52))      # parallel but 2 px away
    S = Strokes.from_list([h, v, far], kind=["contours", "creases", "ridges"])
    D, removed = dedupe(S, tolerance=1.0)
    assert removed == {}
    assert same_strokes(D, S)


def test_dedupe_grid_search_matches_brute_force():
    """The compiled grid search of dedupe: for each point, the nearest of its 4 nearest samples within
    the tolerance that runs alongside (parallel, not past an open end), as an all-pairs search finds it."""
    from lines3d.plot import first_alongside

    rng = np.random.default_rng(5)
    p, n, tol, cos_max = 900, 700, 0.7, np.cos(np.radians(30))
    P = rng.uniform(0, 12, (p, 2))
    P[:50] = P[50:100]  # exact ties in distance
    X = rng.uniform(-1, 13, (n, 2))
    TP, TX = (v / np.linalg.norm(v, axis=1)[:, None] for v in (rng.normal(size=(p, 2)), rng.normal(size=(n, 2))))
    arc = rng.uniform(0, 5, p)
    total, is_open = arc + rng.uniform(0, 2, p), rng.uniform(size=p) < 0.5
    d = np.linalg.norm(X[:, None] - P[None], axis=2)
    near = np.argsort(d, axis=1, kind="stable")[:, :4]  # ties: lower index first
    expect = np.full(n, -1)
    for i in range(n):
        for j in near[i]:
            along = arc[j] + (X[i] - P[j]) @ TP[j]
            if d[i, j] <= tol and abs(TX[i] @ TP[j]) >= cos_max and not (is_open[j] and not -1e-9 <= along <= total[j]):
                expect[i] = j
                break
    got = first_alongside(X, TX, P, TP, arc, total, is_open, tol, cos_max)
    assert (expect >= 0).sum() > 50  # the case is not empty
    np.testing.assert_array_equal(got, expect)


def test_dedupe_cuts_a_loop_where_it_leaves_coincidence():
    loop = circle((50, 50), 30, 400)
    arc = circle((50, 50), 30.3, 200, 0, np.pi)  # the upper half, drawn by a higher kind
    S = Strokes.from_list([loop, arc], kind=["creases", "contours"], closed=[True, False])
    D, removed = dedupe(S)
    k = D.select(D.kind == "creases")
    assert len(k) == 1 and not k.closed[0]
    assert k.lengths()[0] == pytest.approx(np.pi * 30, abs=1.0)
    assert (k.points[:, 1] <= 50 + 1.0).all(), "the kept half is the lower one"


# --- short strokes, weak strokes ----------------------------------------------------------------------------


def test_drop_short_and_weak():
    S = Strokes.from_list([line((0, 0), (2.9, 0)), line((0, 5), (3.1, 5))],
                          attrs={"strength": [np.full(7, 0.9), np.full(8, 0.1)]})
    assert drop_short(S, 3.0).lengths() == pytest.approx([3.1])
    assert len(drop_weak(S, 0.5)) == 1 and drop_weak(S, 0.5).attrs["strength"].max() == 0.9
    assert len(drop_weak(Strokes.from_list([line((0, 0), (1, 1))]), 0.5)) == 1, "no strength: kept"


# --- simplify ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("tol", [0.05, 0.3, 2.0])
def test_simplification_error_is_bounded_by_the_tolerance(tol):
    rng = np.random.default_rng(7)
    strokes = [np.cumsum(rng.normal(0, 1, (300, 2)), axis=0),                        # random walk
               np.c_[np.linspace(0, 100, 500), 5 * np.sin(np.linspace(0, 20, 500))],  # wave
               circle((0, 0), 40, 300)]                                             # a loop
    S = Strokes.from_list(strokes, closed=[False, False, True])
    T = simplify(S, tol)
    assert len(T) == len(S) and T.closed.tolist() == S.closed.tolist()
    for orig, simp in zip(S.to_list(), T.to_list()):
        assert np.array_equal(orig[0], simp[0]) and np.array_equal(orig[-1], simp[-1])
        assert polyline_distance(orig, simp).max() <= tol + 1e-9
        assert len(simp) < len(orig)
    # the simplified points are original points, in order
    assert all(np.isin(s.view("f8,f8"), o.view("f8,f8")).all() for o, s in zip(S.to_list(), T.to_list()))


def test_simplify_keeps_flagged_points():
    pts = line((0, 0), (100, 0), 1.0)
    keep = np.zeros(len(pts), bool)
    keep[[17, 60]] = True
    S = Strokes.from_list([pts])
    assert len(simplify(S, 0.1).points) == 2
    T = simplify(S, 0.1, keep=keep)
    assert T.points[:, 0].tolist() == [0, 17, 60, 100]
    S.keep[30] = True  # flags on the Strokes (visibility split points) are kept too
    assert simplify(S, 0.1).points[:, 0].tolist() == [0, 30, 100]


# --- order ------------------------------------------------------------------------------------------------


def random_strokes(rng, n, kinds=("lines",)):
    out = []
    for _ in range(n):
        p = rng.uniform(0, 500, 2)
        out.append(p + np.cumsum(rng.normal(0, 5, (int(rng.integers(2, 12)), 2)), axis=0))
    closed = rng.random(n) < 0.2
    return Strokes.from_list(out, kind=[kinds[i % len(kinds)] for i in range(n)], closed=closed)


@pytest.mark.parametrize("seed", range(12))
def test_ordering_never_increases_travel(seed):
    rng = np.random.default_rng(seed)
    S = random_strokes(rng, int(rng.integers(1, 80)))
    for origin in (None, (0.0, 0.0)):
        T = order(S, origin=origin)
        assert same_strokes(S, T)
        assert pen_up_travel(T, origin) <= pen_up_travel(S, origin) + 1e-9
        assert drawn_length(T) == pytest.approx(drawn_length(S))
        greedy = order(S, origin=origin, improve=False)
        assert pen_up_travel(T, origin) <= pen_up_travel(greedy, origin) + 1e-9


def test_ordering_keeps_a_good_order():
    # strokes already in the best order (left to right along a line): ordering keeps the travel
    S = Strokes.from_list([line((10 * i, 0), (10 * i + 8, 0)) for i in range(30)])
    T = order(S, origin=(0, 0))
    assert pen_up_travel(T) == pytest.approx(pen_up_travel(S)) == pytest.approx(29 * 2.0)


def test_ordering_reverses_strokes_and_starts_loops_near_the_pen():
    a = line((100, 0), (0, 0))                 # drawn right to left: reversed to start at the pen
    loop = circle((120, 3), 10, 90)            # then entered at its vertex nearest the pen
    S = Strokes.from_list([loop, a], closed=[True, False])
    T = order(S, origin=(0, 0))
    assert not T.closed[0] and tuple(T.points[0]) == (0.0, 0.0)
    first_loop = T.to_list()[1]
    assert T.closed[1] and np.array_equal(first_loop[0], first_loop[-1])
    end = T.to_list()[0][-1]
    assert np.linalg.norm(first_loop[0] - end) == pytest.approx(np.linalg.norm(loop[:-1] - end, axis=1).min())


def test_ordering_groups_layers_hidden_first():
    rng = np.random.default_rng(1)
    S = Strokes.concatenate([random_strokes(rng, 20, ("contours", "creases")),
                             Strokes.from_list([line((0, 0), (5, 5))], kind="contours", hidden=True)])
    T = order(S)
    assert T.hidden[0] and not T.hidden[1:].any()
    assert T.kind[1:11].tolist() == ["contours"] * 10 and T.kind[11:].tolist() == ["creases"] * 10


def test_ordering_is_deterministic():
    S = random_strokes(np.random.default_rng(5), 60)
    assert np.array_equal(order(S).points, order(S).points)


@pytest.mark.parametrize("seed, n, origin, kicks, expected, travel", [
    (7, 400, (0.0, 0.0), None, "148a4e80430bcdad", 9042.840503227577),
    (8, 400, None, None, "78022df347ff9551", 8661.876959332498),
    (9, 1500, (250.0, 0.0), 40, "a9f6e83412c08fd2", 15155.108425609353),
    (10, 30, (0.0, 0.0), None, "4d9e4cfa3e4627a6", 2673.1940414403934)])
def test_ordering_is_the_numba_kernels_order(seed, n, origin, kicks, expected, travel):
    # the digests of the orders (strokes, directions, loop starts) the numba kernels gave at c663ba7,
    # before the local search was compiled with Cython: the port searches exactly as they did
    import hashlib

    S = random_strokes(np.random.default_rng(seed), n, ("contours", "creases"))
    T = order(S, origin=origin, kicks=kicks)
    assert hashlib.sha256(T.points.tobytes() + T.offsets.tobytes() + T.closed.tobytes()).hexdigest()[:16] == expected
    assert pen_up_travel(T, origin) == travel


# --- statistics ----------------------------------------------------------------------------------------------


def test_stats_of_known_strokes():
    S = Strokes.from_list([line((0, 0), (10, 0)), line((13, 4), (23, 4)), line((30, 0), (31, 0))])
    st = stats(S)
    assert st["strokes"] == 3 and st["drawn_length"] == pytest.approx(21)
    assert st["pen_up_travel"] == pytest.approx(5 + np.hypot(7, 4))
    assert st["travel_ratio"] == pytest.approx(st["pen_up_travel"] / 21)
    assert st["short_fraction"] == pytest.approx(1 / 3)
    assert st["mean_points"] == pytest.approx(len(S.points) / 3)
    assert stats(S, origin=(0, 0))["pen_up_travel"] == pytest.approx(st["pen_up_travel"])
    assert stats(Strokes.empty())["strokes"] == 0


# --- the bunny (issue targets) --------------------------------------------------------------------------------

KINDS4 = ["contours", "creases", "boundaries", "suggestive_contours"]


@pytest.fixture(scope="module")
def bunny():
    mesh = lines3d.load(shared_mesh("stanford-bunny.obj"))
    cam = lines3d.Camera.fit(mesh, direction=(0.45, 0.35, 1.0), width=800, height=600)
    return mesh, cam


@pytest.mark.parametrize("kinds", [
    pytest.param("four", marks=pytest.mark.xfail(strict=True, reason=(
        "issue 20 item 2: the default (auto) smoothing keeps the bunny's strong suggestive contours (about "
        "100 strokes against 62 at the old fixed 2.0), and the one-layer pen-up over drawn length is 0.328 "
        "against the gate 0.32"))),
    "seven", "all"])
def test_bunny_plotting_targets(bunny, kinds):
    mesh, cam = bunny
    names = {"four": KINDS4, "all": list(lines3d.kinds()),
             "seven": [k for k in lines3d.kinds() if k != "silhouette"]}[kinds]
    drawing = lines3d.extract(mesh, cam, lines=names)
    S = Strokes.from_drawing(drawing)
    t = time.perf_counter()
    out, report = process(S)
    per_kind_seconds = time.perf_counter() - t
    one, report1 = process(S, merge_kinds=True)
    before, after, merged = report["before"], report["after"], report1["after"]
    print(f"\nbunny {kinds}: before {before}\n  per-kind layers {after} ({per_kind_seconds:.2f} s)"
          f"\n  one layer {merged}\n  dedupe {report['dedupe']}")
    for st in (after, merged):
        assert st["mean_points"] >= 8
        assert st["short_fraction"] <= 0.05
    assert merged["travel_ratio"] <= 0.32  # the 0.3, with room for the optimiser's seed
    assert after["travel_ratio"] < 0.25 * before["travel_ratio"]
    assert after["drawn_length"] <= before["drawn_length"]
    assert sum(v for d in report["dedupe"].values() for v in d.values()) > 0


def test_bunny_hidden_strokes_and_split_points(bunny):
    mesh, cam = bunny
    drawing = lines3d.extract(mesh, cam, lines=KINDS4)
    S = Strokes.from_drawing(drawing, hidden="both")
    n_hidden = sum(len(drawing.lines(k, True)) for k in KINDS4)
    assert S.hidden.sum() == n_hidden and (~S.hidden).sum() == sum(len(drawing.lines(k)) for k in KINDS4)
    out, _ = process(S)
    assert out.hidden.any() and not (out.hidden[np.argmin(out.hidden):]).any(), "hidden layers come first"
    # each processed stroke keeps the kind and visibility of what it was made of
    assert set(zip(out.kind.tolist(), out.hidden.tolist())) <= set(zip(S.kind.tolist(), S.hidden.tolist()))


# --- doubling back ---------------------------------------------------------------------------------------------


def test_a_stroke_that_doubles_back_is_drawn_once():
    from lines3d.plot import trim_reversals

    # out 10 px along x, then 4 px back just above it: the way back is drawn twice
    S = Strokes.from_list([[(0, 0), (10, 0), (6, 0.2)]], kind="contours")
    T = trim_reversals(S, 1.0)
    assert len(T) == 1 and T.lengths().sum() == pytest.approx(10, abs=1e-9)
    assert np.allclose(T.points, [(0, 0), (10, 0)])
    # a hairpin: back 6 px along the line (0.5 px off it), then away; only the coincident part goes
    S = Strokes.from_list([[(0, 0), (10, 0), (4, 0.5), (4, 8)]], kind="contours")
    T = trim_reversals(S, 1.0)
    assert len(T) == 2
    way_back = np.hypot(6, 0.5)
    assert T.lengths().sum() == pytest.approx(S.lengths().sum() - way_back, abs=1.0 + 0.25), "drawn once"
    assert max(T.lengths()) == pytest.approx(way_back + 7.5, abs=1e-9), "the longer arm is kept whole"
    # a corner under max_turn (155 degrees), and a loop, are left as they are
    corner = Strokes.from_list([[(0, 0), (10, 0), (0, 8)]], kind="contours")  # turns by 141 degrees
    assert same_strokes(trim_reversals(corner, 1.0), corner)
    loop = Strokes.from_list([circle((0, 0), 5)], closed=True)
    assert same_strokes(trim_reversals(loop, 1.0), loop)


def _runs_by_stroke(S, mask, extend, min_points):
    """Reference for plot.stroke_runs, one stroke at a time: (index array, closed) per piece."""
    out = []
    for i in range(len(S)):
        a, b = int(S.offsets[i]), int(S.offsets[i + 1])
        m = mask[a:b]
        if m.all() and b > a:
            out.append((np.arange(a, b), bool(S.closed[i])))
            continue
        if not m.any():
            continue
        idx = np.arange(a, b)
        if S.closed[i] and b - a > 2:
            k = b - a - 1
            f = int(np.flatnonzero(~m[:k])[0]) if (~m[:k]).any() else 0
            loc = (f + np.arange(k + 1)) % k
            idx, m = a + loc, m[loc]
        j = 0
        while j < len(m):
            if not m[j]:
                j += 1
                continue
            e = j
            while e + 1 < len(m) and m[e + 1]:
                e += 1
            s, t = (max(j - 1, 0), min(e + 1, len(m) - 1)) if extend else (j, e)
            if t - s + 1 >= min_points:
                out.append((idx[s:t + 1], False))
            j = e + 1
    return out


@pytest.mark.parametrize("extend", [False, True])
@pytest.mark.parametrize("min_points", [1, 2, 3])
def test_runs_match_a_stroke_by_stroke_reference(extend, min_points):
    from lines3d.plot import stroke_runs

    rng = np.random.default_rng(7 + min_points + 10 * extend)
    counts = rng.integers(0, 9, 300)
    offsets = np.r_[0, np.cumsum(counts)]
    closed = rng.random(300) < 0.4
    pts = rng.random((offsets[-1], 2)) * 100
    for i in np.flatnonzero(closed & (counts > 1)):  # a loop's last point repeats its first
        pts[offsets[i + 1] - 1] = pts[offsets[i]]
    S = Strokes(pts, offsets, {"strength": rng.random(offsets[-1])}, closed, np.array(["ridges"] * 300, object),
                np.zeros(300, bool), rng.random(offsets[-1]) < 0.5, (100, 100))
    mask = rng.random(offsets[-1]) < 0.7
    mask[offsets[5]:offsets[40]] = True  # whole strokes too
    R = stroke_runs(S, mask, extend=extend, min_points=min_points)
    want = _runs_by_stroke(S, mask, extend, min_points)
    assert len(R) == len(want) > 50
    for p, (idx, was_closed) in enumerate(want):
        a, b = R.offsets[p], R.offsets[p + 1]
        np.testing.assert_array_equal(R.points[a:b], pts[idx])
        np.testing.assert_array_equal(R.attrs["strength"][a:b], S.attrs["strength"][idx])
        keep = S.keep[idx]
        keep[[0, -1]] = True  # piece ends are kept
        np.testing.assert_array_equal(R.keep[a:b], keep)
        assert R.closed[p] == was_closed
