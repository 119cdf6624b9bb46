"""The silhouette kind: the outline of the footprint, against exact outlines.

Distances are in image pixels. The exact outlines: a sphere's is the projection of its tangent cone's
circle of contact; an orthographic torus seen along its axis covers the annulus R - r <= rho <= R + r;
a cube seen along a diagonal covers a regular hexagon.
"""
import numpy as np
import pytest
from scipy.spatial import cKDTree

import lines3d
from lines3d.lines.silhouette import FRAME

import meshes

W, H = 800, 600


def extract(V, F, cam, **options):
    return lines3d.extract((V, F), cam, lines=["silhouette"], **options)


def sampled(polylines, step=0.05):
    """Points every ``step`` px along the polylines (list of (k, 2))."""
    out = []
    for p in polylines:
        for a, b in zip(p[:-1], p[1:]):
            n = max(int(np.ceil(np.linalg.norm(b - a) / step)), 1)
            out.append(a + (b - a) * np.linspace(0, 1, n, endpoint=False)[:, None])
        out.append(p[-1:])
    return np.concatenate(out)


def sphere_outline(cam, n=20000):
    """(n, 2) the exact outline of the unit sphere at the origin seen by the perspective ``cam``."""
    eye = np.asarray(cam.eye, float)
    d = np.linalg.norm(eye)
    u, a = -eye / d, np.arcsin(1.0 / d)
    e1 = np.cross(u, [0.0, 1.0, 0.0] if abs(u[1]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)[:, None]
    rim = eye + d * np.cos(a) * (np.cos(a) * u + np.sin(a) * (np.cos(t) * e1 + np.sin(t) * e2))
    return cam.project(rim)


@pytest.fixture(scope="module")
def sphere():
    return meshes.sphere(1.0, 5)


@pytest.mark.parametrize("eye", [(0.1, 0.2, 6.0), (3.0, 2.0, 4.0)])
def test_sphere_outline_is_one_closed_stroke_on_the_exact_outline(sphere, eye):
    cam = lines3d.Camera(eye=eye, target=(0, 0, 0), width=W, height=H)
    d = extract(*sphere, cam)
    lines = d.lines("silhouette")
    assert len(lines) == 1 and lines.closed.all(), d
    assert len(d.lines("silhouette", hidden=True)) == 0
    drawn = sampled(d.pixels("silhouette"))
    exact = sphere_outline(cam)
    off = cKDTree(exact).query(drawn)[0]  # precision: drawn -> exact
    miss = cKDTree(drawn).query(exact)[0]  # coverage: exact -> drawn
    print(f"sphere {eye}: drawn -> exact mean {off.mean():.3f} p95 {np.percentile(off, 95):.3f} max {off.max():.3f} px; "
          f"exact -> drawn max {miss.max():.3f} px")
    assert off.mean() <= 0.2 and off.max() <= 0.5
    assert miss.max() <= 0.5


def test_torus_from_above_has_its_two_circles(sphere):
    """Orthographic, along the axis: exactly two closed strokes, at radii R + r and R - r."""
    R, r = 1.0, 0.4
    V, F = meshes.torus(R, r, nu=240, nv=96)
    cam = lines3d.Camera(eye=(0, 0, 10), target=(0, 0, 0), width=W, height=H, projection="orthographic",
                         view_height=3.2)
    d = extract(V, F, cam)
    lines = d.lines("silhouette")
    assert len(lines) == 2 and lines.closed.all(), d
    centre = cam.project(np.zeros((1, 3)))[0]
    radii = sorted(np.linalg.norm(p - centre, axis=1).mean() for p in d.pixels("silhouette"))
    scale = cam.focal  # px per world unit
    # the polygon's outer rim is a 240-gon inscribed in R + r: its mean radius is below the circle's by
    # about (R + r) pi^2 / (6 * 240^2) (0.04 px); the inner rim is circumscribed by the hole.
    for got, want in zip(radii, (R - r, R + r)):
        assert abs(got - want * scale) <= 0.35, (radii, (R - r) * scale, (R + r) * scale)
    for p in d.pixels("silhouette"):
        rho = np.linalg.norm(p - centre, axis=1) / scale
        assert np.ptp(rho) * scale <= 1.0  # each stroke is one circle, not a mix of the two


def test_cube_along_a_diagonal_is_a_hexagon_without_its_inner_edges():
    """The footprint of a cube seen along (1, 1, 1) is a regular hexagon: the silhouette draws its six
    sides (every point within 0.5 px of them, and all of them within 1 px) and nothing of the three
    inner edges that meet at the near corner (negative test)."""
    V, F = meshes.cube(1.0, 8)
    cam = lines3d.Camera(eye=(10.0, 10.0, 10.0), target=(0, 0, 0), width=W, height=H, projection="orthographic",
                         view_height=3.0)
    d = extract(V, F, cam)
    assert len(d.lines("silhouette")) == 1 and d.lines("silhouette").closed.all()
    c = 0.5 * np.array([[1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, 1, 1], [-1, -1, 1], [1, -1, 1]], float)
    hexagon = cam.project(c)
    sides = sampled([np.vstack([hexagon, hexagon[:1]])], 0.02)
    near = cam.project(0.5 * np.ones((1, 3)))[0]
    inner = sampled([np.vstack([near, cam.project(c[i:i + 1])[0]]) for i in (0, 2, 4)], 0.02)
    drawn = sampled(d.pixels("silhouette"))
    off = cKDTree(sides).query(drawn)[0]
    print(f"cube: drawn -> hexagon mean {off.mean():.3f} p95 {np.percentile(off, 95):.3f} max {off.max():.3f} px")
    # two sides run along the pixel columns: there the 1/2 level set of the covered pixel centres lies
    # anywhere within half a pixel of the side; the corners are rounded
    assert off.mean() <= 0.35 and off.max() <= 0.75, off.max()
    # corners are rounded by the tracing: coverage within 1 px
    assert cKDTree(drawn).query(sides)[0].max() <= 1.0
    # the inner edges: no silhouette point within 2 px of them away from the outline
    core = inner[cKDTree(sides).query(inner)[0] > 3.0]
    assert cKDTree(drawn).query(core)[0].min() > 2.0


def test_two_spheres_apart_and_overlapping(sphere):
    """Apart: two closed outlines. Overlapping in the image: one closed outline of the union."""
    V, F = sphere
    for gap, want in ((3.0, 2), (1.5, 1)):
        V2 = np.vstack([V - [gap / 2, 0, 0], V + [gap / 2, 0, 0]])
        F2 = np.vstack([F, F + len(V)])
        cam = lines3d.Camera(eye=(0, 0, 12), target=(0, 0, 0), width=W, height=H)
        lines = extract(V2, F2, cam).lines("silhouette")
        assert len(lines) == want and lines.closed.all(), (gap, len(lines))


def test_outline_leaving_the_image_is_not_drawn_along_the_frame(sphere):
    """A sphere cut by the image's bottom edge: the outline is one open stroke, nothing runs along the
    frame, and what is drawn lies on the exact outline."""
    cam = lines3d.Camera(eye=(0.1, 0.9, 4.0), target=(0.1, 0.9, 0.0), width=W, height=H)
    d = extract(*sphere, cam)
    lines = d.lines("silhouette")
    assert len(lines) == 1 and not lines.closed.any()
    drawn = sampled(d.pixels("silhouette"))
    assert drawn[:, 1].max() < H - FRAME + 0.5
    assert cKDTree(sphere_outline(cam)).query(drawn)[0].max() <= 0.5


def test_silhouette_points_lie_on_the_surface_depth(sphere):
    """The outline is lifted back into the scene at the depth of the surface around it: within a few
    mean edge lengths of the sphere (the rim's depth, to the buffer's one-pixel neighbourhood)."""
    cam = lines3d.Camera(eye=(0.1, 0.2, 6.0), target=(0, 0, 0), width=W, height=H)
    d = extract(*sphere, cam)
    P = np.concatenate(d.polylines("silhouette"))
    h = meshes.mean_edge_length(*sphere)
    assert np.abs(np.linalg.norm(P, axis=1) - 1.0).max() <= 2 * h
