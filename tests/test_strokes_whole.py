"""The final plotter-ready strokes (``Drawing.strokes()``, image px) against what an illustrator draws.

Every writer draws these strokes, so each test states the closed-form drawing of a simple solid
(one circle for a sphere, two rims for a torus seen along its axis, the 9 visible edges of a cube)
and checks the strokes against it exactly: stroke counts, closed flags, distances in px. Default
extract options and lines (contours, creases, boundaries), visibility on, cameras from
``Camera.fit(mesh, direction=..., width=800, height=600)``. Meshes are rotated or jittered
(``meshes.rotation``, ``meshes.perturb``) so that symmetry hides nothing. Distances go through
``metrics`` on polylines resampled every 0.25 px (z = 0), so the nearest-segment search is exact.
"""
import numpy as np
import pytest
import trimesh

import lines3d
import meshes
import metrics

STEP = 0.25    # px: resampling step of strokes and loci
TOL = 1.0      # px: "on the line"
PEN = 1.2      # px: a pen width
WINDOW = 10.0  # px: how far back from a stroke end a crossing is looked for


# --- helpers ----------------------------------------------------------------------------------------------------
def xyz(p):
    """(k, 2) px -> (k, 3) with z = 0, for the metrics helpers."""
    p = np.asarray(p, float).reshape(-1, 2)
    return np.c_[p, np.zeros(len(p))]


def dense(polys):
    """2-D polylines resampled every <= STEP px, their vertices kept, as (k, 3) arrays."""
    out = []
    for p in polys:
        p = xyz(p)
        if len(p) < 2:
            out.append(p)
            continue
        n = np.maximum(np.ceil(np.linalg.norm(np.diff(p, axis=0), axis=1) / STEP), 1).astype(np.int64)
        i = np.repeat(np.arange(len(n)), n)
        t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
        out.append(np.vstack([p[i] + t[:, None] * (p[i + 1] - p[i]), p[-1:]]))
    return out


def samples(polys):
    """(n, 2) points every <= STEP px along 2-D polylines."""
    return metrics.sample_polylines([xyz(p) for p in polys], STEP)[:, :2] if len(polys) else np.zeros((0, 2))


def distance(points, polys):
    """(n,) px from 2-D points to the nearest of the 2-D polylines ``polys`` (inf when there are none)."""
    return metrics.distance_to_polylines(xyz(points), dense(polys))


def draw(V, F, direction, projection="perspective", **extract):
    """(camera, visible Strokes) of the mesh seen from ``direction``."""
    mesh = lines3d.Mesh(V, F)
    cam = lines3d.Camera.fit(mesh, direction=direction, width=800, height=600, projection=projection)
    S = lines3d.extract(mesh, cam, visibility=True, **extract).strokes()
    return cam, S.select(~S.hidden)


def describe(S):
    """One line of figures: strokes per kind, closed ones, lengths."""
    parts = [f"{k} {int((S.kind == k).sum())} ({int((S.closed & (S.kind == k)).sum())} closed)" for k in S.kinds]
    return f"{len(S)} strokes: {', '.join(parts) or 'none'}; lengths px {np.round(S.lengths(), 1).tolist()}"


def is_closed(S, i):
    """The closed flag, or a stroke whose first point is its last."""
    s = S.to_list()[i]
    return bool(S.closed[i]) or (len(s) > 2 and np.array_equal(s[0], s[-1]))


def project(cam, P):
    return cam.project(np.asarray(P, float).reshape(-1, 3))


def box_lines(cam, R, lo, hi):
    """The 12 edges of the box [lo, hi] (rotated by R) as projected (2, 2) px segments, and per edge how
    many of its two faces face the camera (0: hidden, 1: outline, 2: inner edge): a convex solid shows
    an edge iff one of its faces faces the eye."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    mid = 0.5 * (lo + hi)

    def front(axis, side):
        n = np.zeros(3)
        n[axis] = 1.0 if side else -1.0
        c = mid.copy()
        c[axis] = hi[axis] if side else lo[axis]
        view = cam.eye - R @ c if cam.perspective else -cam.forward
        return float((R @ n) @ view) > 0

    segs, faces = [], []
    for a in range(3):
        b, c = [k for k in range(3) if k != a]
        for sb in (0, 1):
            for sc in (0, 1):
                p, q = lo.copy(), lo.copy()
                p[b] = q[b] = (lo, hi)[sb][b]
                p[c] = q[c] = (lo, hi)[sc][c]
                q[a] = hi[a]
                segs.append(project(cam, np.stack([p, q]) @ R.T))
                faces.append(int(front(b, sb)) + int(front(c, sc)))
    return segs, np.array(faces)


def seg_length(segs):
    return float(sum(np.linalg.norm(s[1] - s[0]) for s in segs))


def check_lines(S, expected, hidden=()):
    """Figures of strokes against expected 2-D segments: per-line coverage within TOL, drawn length,
    drawn length off every expected line, and drawn length on a hidden line (3 px from visible ones)."""
    strokes = S.to_list()
    cover = [float(np.mean(distance(samples([e]), strokes) <= TOL)) for e in expected]
    drawn = metrics.polyline_length([xyz(s) for s in strokes])
    X = samples(strokes)
    off = float(np.sum(distance(X, expected) > TOL) * STEP) if len(X) else 0.0
    on_hidden = 0.0
    for e in hidden:
        Y = samples([e])
        Y = Y[distance(Y, expected) > 3.0]
        on_hidden += float(np.sum(distance(Y, strokes) <= TOL) * STEP) if len(Y) else 0.0
    return cover, drawn, off, on_hidden


def doubled_length(S, junctions=()):
    """px of stroke lying within 0.5 px of another stroke, leaving out 3 px around every open stroke end
    and around the ``junctions`` (k, 2) of the exact drawing (strokes passing through a junction of
    four lines touch there: a crossing, not a doubled line)."""
    strokes = S.to_list()
    ends = [p for s, c in zip(strokes, S.closed) if not c for p in (s[0], s[-1])]
    ends = np.array(ends + [np.asarray(j, float) for j in junctions]).reshape(-1, 2)
    total = 0.0
    for i, s in enumerate(strokes):
        others = strokes[:i] + strokes[i + 1:]
        X = samples([s])
        if len(ends):
            X = X[np.linalg.norm(X[:, None] - ends[None], axis=2).min(1) > 3.0]
        if others and len(X):
            total += float(np.sum(distance(X, others) <= 0.5) * STEP)
    return total


def crossing_t(q0, q1, A, B, eps=1e-9):
    """Parameters t in [0, 1] along q0 -> q1 where it crosses the segments A[i] -> B[i] (touching counts)."""
    r, s = q1 - q0, B - A
    den = r[0] * s[:, 1] - r[1] * s[:, 0]
    w = A - q0
    ok = np.abs(den) > 1e-12
    den = np.where(ok, den, 1.0)
    t = (w[:, 0] * s[:, 1] - w[:, 1] * s[:, 0]) / den
    u = (w[:, 0] * r[1] - w[:, 1] * r[0]) / den
    hit = ok & (t >= -eps) & (t <= 1 + eps) & (u >= -eps) & (u <= 1 + eps)
    return np.clip(t[hit], 0.0, 1.0)


def end_meetings(S):
    """For each end of each open stroke: (end point, distance to the nearest other stroke, overshoot), px.

    The overshoot is how far the stroke sticks out beyond the other strokes: the arc length from its
    end back to its nearest crossing with another stroke (within WINDOW px of the end), 0 when none."""
    strokes = S.to_list()
    out = []
    for i, s in enumerate(strokes):
        others = strokes[:i] + strokes[i + 1:]
        if S.closed[i] or not others or len(s) < 2:
            continue
        A = np.concatenate([o[:-1] for o in others if len(o) > 1])
        B = np.concatenate([o[1:] for o in others if len(o) > 1])
        for p in (s, s[::-1]):
            gap, over, back = float(distance(p[-1:], others)[0]), 0.0, 0.0
            for j in range(len(p) - 1, 0, -1):
                L = float(np.linalg.norm(p[j] - p[j - 1]))
                t = crossing_t(p[j - 1], p[j], A, B)
                t = t[back + (1 - t) * L <= WINDOW]
                if len(t):
                    over = back + (1 - t.max()) * L
                    break
                back += L
                if back > WINDOW:
                    break
            out.append((p[-1], gap, over))
    return out


# --- 1. sphere: one closed circle ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sphere():
    V, F = meshes.sphere(1.0, 4)
    Vp, _ = meshes.perturb(V, F, jitter=0.01, seed=3)
    return Vp, F


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_sphere_is_one_closed_contour_on_the_circle(sphere, projection):
    """A unit sphere seen from distance D draws ONE closed contour stroke: the circle on the plane
    p.c = R^2 / D (c the unit vector to the eye) of radius R sqrt(1 - R^2 / D^2) (orthographic: the
    great circle normal to the view), projected; every stroke point within 1 px of it, and all of it
    drawn. Nothing else is drawn."""
    cam, S = draw(*sphere, (0.4, 0.3, 1.0), projection)
    if cam.perspective:
        D = np.linalg.norm(cam.eye)
        c = cam.eye / D
        circle = metrics.circle_points(c / D, c, np.sqrt(1 - 1 / D ** 2), 20000)
    else:
        circle = metrics.circle_points(np.zeros(3), cam.forward, 1.0, 20000)
    C = project(cam, circle)
    msg = f"sphere {projection}: {describe(S)}"
    contours = S.select(S.kind == "contours")
    print(msg)
    assert len(contours) == 1, msg
    assert is_closed(contours, 0), msg
    d = distance(samples(contours.to_list()), [C])
    cover = float(np.mean(distance(samples([C]), contours.to_list()) <= TOL))
    msg += f"; max distance to the circle {d.max():.3f} px, coverage {cover:.4f}"
    assert d.max() <= TOL, msg
    assert cover == 1.0, msg
    assert len(S) == 1, msg


# --- 2. torus from above: two closed rims ---------------------------------------------------------------------
@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_torus_from_above_is_two_closed_rims(projection):
    """A torus (R = 1, r = 0.4) seen along its axis draws exactly TWO closed contour strokes, the outer
    and the inner rim (metrics.torus_contour; kr > 0 on both), each within 1 px of its rim and
    covering it; nothing else (its surface has no crease and no boundary)."""
    V, F = meshes.torus(1.0, 0.4)
    Vp, rot = meshes.perturb(V, F, jitter=0.01, seed=5)
    cam, S = draw(Vp, F, rot @ [0.0, 0.0, 1.0], projection)
    if cam.perspective:
        loops, _ = metrics.torus_contour(1.0, 0.4, eye=rot.T @ cam.eye)
    else:
        loops, _ = metrics.torus_contour(1.0, 0.4, view_dir=rot.T @ -cam.forward)
    rims = [project(cam, loop @ rot.T) for loop in loops]
    msg = f"torus {projection}: {describe(S)}"
    print(msg)
    contours = S.select(S.kind == "contours")
    assert len(contours) == 2, msg
    assert all(is_closed(contours, i) for i in range(2)), msg
    dist = [[float(distance(samples([s]), [rim]).max()) for rim in rims] for s in contours.to_list()]
    match = [int(np.argmin(row)) for row in dist]
    cover = [float(np.mean(distance(samples([rim]), contours.to_list()) <= TOL)) for rim in rims]
    msg += f"; max distance stroke -> its rim {[round(min(r), 3) for r in dist]} px, rim coverage {cover}"
    assert sorted(match) == [0, 1] and max(min(r) for r in dist) <= TOL, msg
    assert min(cover) == 1.0, msg
    assert len(S) == 2, msg


# --- 3. noisy sphere ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def noisy_sphere():
    V, F = meshes.sphere(1.0, 4)
    h = meshes.mean_edge_length(V, F)
    n = V / np.linalg.norm(V, axis=1, keepdims=True)
    return V + n * np.random.default_rng(7).normal(0.0, 0.1 * h, (len(V), 1)), F


@pytest.mark.xfail(strict=True, reason="issue 20, open: the noisy sphere's contour comes out as 16 open pieces: "
                                        "its interpolated contour lies 2-9 px inside the polygonal outline "
                                        "(h = 19 px), where the polygons hide it; the silhouette kind draws the "
                                        "outline as one closed stroke")
def test_noisy_sphere_is_still_one_closed_contour(noisy_sphere):
    """Vertices moved along the normal by N(0, 0.1 h): the drawing is still ONE closed contour stroke."""
    _, S = draw(*noisy_sphere, (0.4, 0.3, 1.0))
    contours = S.select(S.kind == "contours")
    msg = f"noisy sphere: {describe(S)}"
    print(msg)
    assert len(contours) == 1, msg
    assert is_closed(contours, 0), msg


def test_noisy_sphere_draws_no_curvature_lines(noisy_sphere):
    """On a noisy sphere (0.1 h normal noise) suggestive contours, ridges and valleys draw nothing:
    a sphere has none (kr = 1 / R > 0 everywhere, k1 constant), and the noise stays under the thresholds."""
    _, S = draw(*noisy_sphere, (0.4, 0.3, 1.0), lines=["suggestive_contours", "ridges", "valleys"])
    msg = f"noisy sphere, curvature lines: {describe(S)}"
    print(msg)
    assert len(S) == 0, msg


# --- 4. cube: the 9 visible edges, each once ----------------------------------------------------------------
CUBE_ROT = meshes.rotation(2)
CUBE_VIEW = CUBE_ROT @ np.array([1.0, 0.8, 0.6])


@pytest.fixture(scope="module")
def cube():
    V, F = meshes.cube(1.0, 8)
    return V @ CUBE_ROT.T, F


def assert_drawn_once(S, expected, hidden, name):
    """Assert the strokes cover each ``expected`` line (>= 98 % within 1 px), their total length is the
    lines' within 2 %, nothing is drawn off them and nothing on the ``hidden`` ones; returns the message."""
    cover, drawn, off, on_hidden = check_lines(S, expected, hidden)
    want = seg_length(expected)
    msg = (f"{name}: {describe(S)}; drawn {drawn:.1f} px vs {len(expected)} lines {want:.1f} px "
           f"({drawn / want - 1:+.2%}); min line coverage {min(cover):.4f}; off the lines {off:.1f} px; "
           f"on hidden lines {on_hidden:.1f} px")
    print(msg)
    assert min(cover) >= 0.98, msg
    assert drawn == pytest.approx(want, rel=0.02), msg
    assert on_hidden == 0.0, msg
    assert off == 0.0, msg
    return msg


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_cube_draws_its_nine_visible_edges_once(cube, projection):
    """A cube seen from (1, 0.8, 0.6) (cube frame) shows three faces: its drawing is the 9 visible
    edges (6 outline edges as contours, the 3 inner ones as creases), each covered within 1 px over
    >= 98 % of its projected length, drawn once (total length over all kinds = the 9 projected
    lengths within 2 %), nothing drawn off them, and none of the 3 hidden edges drawn."""
    cam, S = draw(*cube, CUBE_VIEW, projection)
    segs, faces = box_lines(cam, CUBE_ROT, [-0.5] * 3, [0.5] * 3)
    assert (faces > 0).sum() == 9 and (faces == 2).sum() == 3  # the setup: 6 outline + 3 inner edges
    visible = [s for s, f in zip(segs, faces) if f]
    hidden = [s for s, f in zip(segs, faces) if not f]
    assert_drawn_once(S, visible, hidden, f"cube {projection}")


# --- 5. two boxes sharing a face ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def two_boxes():
    V, F = meshes.cube(1.0, 8)
    VA, VB = V + [-0.5, 0.0, 0.0], V + [0.5, 0.0, 0.0]  # [-1, 0] and [0, 1] in x: touching at x = 0
    return np.vstack([VA, VB]) @ CUBE_ROT.T, np.vstack([F, F + len(V)])


def test_two_touching_boxes_draw_every_visible_line_once(two_boxes):
    """Two unit boxes touching along the face x = 0 (one mesh, two closed components, the shared face's
    vertices duplicated), seen from (1, 0.8, 0.6). Choice: the drawing is that of the 2 x 1 x 1 union
    (its 9 visible edges) plus the seam, the shared square's edges that lie on a visible face of the
    union (y = 0.5 and z = 0.5: 2 unit segments), since each box has a crease there; the seam's other
    two edges and the shared face inside are hidden. Each line covered (>= 98 % within 1 px), total
    length = the 11 projected lengths within 2 %, nothing off them, and no doubled line: no stroke
    point within 0.5 px of another stroke, except within 3 px of stroke ends and of the line junctions
    (the seam meets the union's top edge in a four-line junction, which two strokes may pass through)."""
    cam, S = draw(*two_boxes, CUBE_VIEW)
    segs, faces = box_lines(cam, CUBE_ROT, [-1.0, -0.5, -0.5], [1.0, 0.5, 0.5])
    assert (faces > 0).sum() == 9
    expected = [s for s, f in zip(segs, faces) if f]
    seam = {("y", 1): [[0, 0.5, -0.5], [0, 0.5, 0.5]], ("y", 0): [[0, -0.5, -0.5], [0, -0.5, 0.5]],
            ("z", 1): [[0, -0.5, 0.5], [0, 0.5, 0.5]], ("z", 0): [[0, -0.5, -0.5], [0, 0.5, -0.5]]}
    hidden = [s for s, f in zip(segs, faces) if not f]
    for (axis, side), ends in seam.items():
        k = {"y": 1, "z": 2}[axis]
        n = np.zeros(3)
        n[k] = 1.0 if side else -1.0
        c = np.zeros(3)
        c[k] = 0.5 if side else -0.5
        faces_eye = (CUBE_ROT @ n) @ (cam.eye - CUBE_ROT @ c) > 0
        (expected if faces_eye else hidden).append(project(cam, np.asarray(ends, float) @ CUBE_ROT.T))
    assert len(expected) == 11
    msg = assert_drawn_once(S, expected, hidden, "two boxes")
    doubled = doubled_length(S, [p for e in expected for p in e])
    assert doubled == 0.0, f"{msg}; doubled {doubled:.1f} px"


# --- 6. no overshoot where a stroke ends on another ----------------------------------------------------------
@pytest.fixture(scope="module")
def cylinder():
    c = trimesh.creation.cylinder(radius=1.0, height=2.0, sections=64)
    rot = meshes.rotation(4)
    return np.asarray(c.vertices) @ rot.T, np.asarray(c.faces), rot @ np.array([0.9, 0.3, 0.8])


@pytest.mark.parametrize("case", ["cube", "cylinder"])
def test_stroke_ends_stop_on_the_line_they_meet(cube, cylinder, case):
    """Every line of these drawings ends on another one: the cube's 3 creases end at the outline's corners
    (and at the corner they share); the capped cylinder's visible rim (crease in front, contour behind)
    and its front bottom rim (contour) end on the side contours (rulings). Each open stroke end lies
    within a pen width (1.2 px) of the stroke it meets and sticks out beyond it (arc length past its
    last crossing) by at most 1.2 px."""
    if case == "cube":
        cam, S = draw(*cube, CUBE_VIEW)
    else:
        V, F, view = cylinder
        cam, S = draw(V, F, view)
    meet = end_meetings(S)
    gaps = [round(float(g), 2) for _, g, _ in meet]
    overs = [round(float(o), 2) for _, _, o in meet]
    msg = f"{case}: {describe(S)}; {len(meet)} stroke ends: gaps px {gaps}, overshoots px {overs}"
    print(msg)
    assert len(meet) > 0, msg  # both drawings have open strokes (the creases)
    assert max(gaps) <= PEN, msg
    assert max(overs) <= PEN, msg
