"""Occluding contours against closed forms: sphere (circle) and torus (GEOMETRY.md).

Contours are the zero set of n.v where the radial curvature kr >= 0; the torus
locus is cut alike (closed form of kr), with 3 h bands left out at the cuts.

Meshes are jittered by 0.01 h and rotated (meshes.perturb); the analytic locus is
rotated alike. Distances are in units of the mean edge length h.

Why 0.01 h and not more: vertex normals of a jittered mesh tilt by ~jitter/h
radians, which moves the contour of the *mesh* by ~R * tilt, i.e. by a multiple
of R/h of the jitter. On the icosphere (R/h = 13) a 0.02 h jitter alone moves it
by ~0.05 h, so the test would measure the noise instead of the extraction.
"""
import numpy as np
import pytest
from scipy.spatial import cKDTree

import lines3d
import meshes
import metrics

JITTER = 0.01
MEAN_GATE = 0.05       # h
COVERAGE_GATE = 0.99
PRECISION_GATE = 0.99

# --- sphere ---------------------------------------------------------------------------------------
SPHERE_R = 1.0
EYE = np.array([1.2, 0.9, 3.0])  # generic: not on an axis of the (rotated) icosphere


@pytest.fixture(scope="module")
def sphere():
    V, F = meshes.sphere(SPHERE_R, 4)
    Vp, _ = meshes.perturb(V, F, jitter=JITTER, seed=3)
    return lines3d.Mesh(Vp, F), meshes.mean_edge_length(Vp, F)


def sphere_camera(projection):
    if projection == "perspective":
        return lines3d.Camera(eye=EYE, target=(0, 0, 0), up=(0, 1, 0), fov=40.0, width=800, height=600)
    return lines3d.Camera(eye=EYE, target=(0, 0, 0), up=(0, 1, 0), width=800, height=600,
                          projection="orthographic", view_height=2.5)


def sphere_circle(projection):
    """(center, normal, radius) of the exact contour of the sphere."""
    D = np.linalg.norm(EYE)
    if projection == "perspective":
        # plane p.c = R^2 / D with c = EYE / D, radius R sqrt(1 - R^2 / D^2)
        return EYE * SPHERE_R ** 2 / D ** 2, EYE / D, SPHERE_R * np.sqrt(1 - SPHERE_R ** 2 / D ** 2)
    return np.zeros(3), EYE / D, SPHERE_R  # great circle perpendicular to the view direction


@pytest.fixture(scope="module")
def sphere_drawings(sphere):
    mesh, _ = sphere
    return {(proj, vis): lines3d.extract(mesh, sphere_camera(proj), lines=["contours"], visibility=vis)
            for proj in ("perspective", "orthographic") for vis in (False, True)}


@pytest.mark.parametrize("visibility", [False, True])
@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_sphere_contour_is_the_exact_circle(sphere, sphere_drawings, projection, visibility):
    mesh, h = sphere
    drawing = sphere_drawings[projection, visibility]
    center, normal, radius = sphere_circle(projection)
    drawn = drawing.polylines("contours")
    m = metrics.locus_metrics(drawn, [metrics.circle_points(center, normal, radius, 20000)], h)
    msg = f"sphere {projection} visibility={visibility}: {metrics.format_metrics(m)}"
    assert m["mean"] <= MEAN_GATE, msg
    assert m["coverage"] >= COVERAGE_GATE, msg
    assert m["precision"] >= PRECISION_GATE, msg
    # the same mean in closed form (point-to-circle distance), no sampled locus involved
    samples = metrics.sample_polylines(drawn, 0.1 * h)
    exact = metrics.circle_distance(samples, center, normal, radius) / h
    assert exact.mean() <= MEAN_GATE, f"closed-form mean {exact.mean():.4f}h; {msg}"
    assert abs(exact.mean() - m["mean"]) < 0.005, (exact.mean(), m["mean"])
    print(f"{msg}; closed-form mean {exact.mean():.4f}h")


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_sphere_contour_is_entirely_visible(sphere, sphere_drawings, projection):
    """Nothing hides a sphere's contour: with visibility on, every piece is visible."""
    _, h = sphere
    drawing = sphere_drawings[projection, True]
    hidden = metrics.polyline_length(drawing.polylines("contours", hidden=True))
    visible = metrics.polyline_length(drawing.polylines("contours"))
    full = metrics.polyline_length(sphere_drawings[projection, False].polylines("contours"))
    assert hidden == 0.0, f"{hidden / h:.2f}h of the {projection} sphere contour marked hidden"
    assert visible == pytest.approx(full, rel=1e-9)


# --- torus ----------------------------------------------------------------------------------------
TORUS_R, TORUS_r = 1.0, 0.4  # meshes.torus defaults


@pytest.fixture(scope="module")
def torus():
    V, F = meshes.torus(TORUS_R, TORUS_r)
    Vp, rot = meshes.perturb(V, F, jitter=JITTER, seed=5)
    return lines3d.Mesh(Vp, F), meshes.mean_edge_length(Vp, F), rot


BAND = 3.0  # h: left out around the ends of the kr >= 0 pieces (kr is estimated there)


def torus_locus(rot, projection, where):
    """World-space pieces of the exact contour where kr >= 0, and the cut points (GEOMETRY.md:
    contour points with kr < 0 are always hidden, so they are not drawn)."""
    where = np.asarray(where, float)
    if projection == "orthographic":
        loops, krs = metrics.torus_contour(TORUS_R, TORUS_r, view_dir=rot.T @ (where / np.linalg.norm(where)))
    else:
        loops, krs = metrics.torus_contour(TORUS_R, TORUS_r, eye=rot.T @ where)
    pieces, ends = [], []
    for loop, kr in zip(loops, krs):
        p, e = metrics.split_loop(loop @ rot.T, kr >= 0)  # torus frame -> world, as meshes.perturb did
        pieces += p
        ends.append(e)
    return pieces, np.concatenate(ends)


TORUS_VIEWS = [
    ("orthographic", (0.3, 0.5, 1.0)),
    ("orthographic", (1.0, 0.2, 0.3)),
    ("perspective", (0.5, 1.0, 3.0)),
    ("perspective", (3.0, 0.5, 1.2)),
]


@pytest.mark.parametrize("projection,where", TORUS_VIEWS)
def test_torus_contour_matches_closed_form(torus, projection, where):
    mesh, h, rot = torus
    where = np.asarray(where, float)
    if projection == "orthographic":
        cam = lines3d.Camera(eye=4 * where / np.linalg.norm(where), target=(0, 0, 0), up=(0, 1, 0), width=800,
                             height=600, projection="orthographic", view_height=3.5)
    else:
        cam = lines3d.Camera(eye=where, target=(0, 0, 0), up=(0, 1, 0), fov=50.0, width=800, height=600)
    locus, cuts = torus_locus(rot, projection, where)
    exclude = (lambda p: cKDTree(cuts).query(p)[0] < BAND * h) if len(cuts) else None
    drawn = lines3d.extract(mesh, cam, lines=["contours"], visibility=False).polylines("contours")
    m = metrics.locus_metrics(drawn, locus, h, exclude=exclude)
    msg = f"torus {projection} {tuple(where.tolist())}: {metrics.format_metrics(m)}"
    print(msg)
    assert m["mean"] <= MEAN_GATE, msg
    assert m["precision"] >= PRECISION_GATE, msg  # includes: nothing drawn where kr < 0
    assert m["coverage"] >= COVERAGE_GATE, msg
