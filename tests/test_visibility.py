"""Depth-buffer visibility against analytic ray casting (spheres and planes)."""
import os
import subprocess
import sys

import numpy as np
import pytest

from lines3d.camera import Camera
from lines3d.errors import CameraError, Lines3dError, MeshError, OptionError
from lines3d.visibility import DepthBuffer, depth_buffer

try:
    from meshes import cube, flip_faces, grid_faces, mean_edge_length, perturb, rotation, sphere, torus, with_holes
except ImportError:  # until the lead adds a conftest
    sys.path.insert(0, os.path.dirname(__file__))
    from meshes import cube, flip_faces, grid_faces, mean_edge_length, perturb, rotation, sphere, torus, with_holes

W, H = 800, 600


# ----------------------------------------------------------------------------------------- helpers
def jittered_sphere(centre, radius, subdivisions, seed):
    """Icosphere jittered tangentially, rotated, with every vertex exactly on the analytic sphere."""
    V, F = sphere(1.0, subdivisions)
    V, _ = perturb(V, F, jitter=0.15, seed=seed)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    return np.asarray(centre, float) + radius * V, F, radius * mean_edge_length(V, F)


def segment_hidden(P, cam, centre, radius, own=False):
    """Analytic ray cast: does the sphere hide P (the segment from P toward the viewer meets it)?

    Perspective: segment P -> eye. Orthographic: P -> its foot on the eye plane, along -forward.
    ``own``: P lies on this sphere; then it is hidden iff it faces away from the viewer.
    """
    if cam.perspective:
        d = cam.eye - P
    else:
        d = -((P - cam.eye) @ cam.forward)[:, None] * cam.forward
    m = P - centre
    a, b, c = (d * d).sum(1), 2 * (m * d).sum(1), (m * m).sum(1) - radius ** 2
    if own:
        return -b / a > 1e-9  # the second root lies strictly between P and the viewer
    disc = b * b - 4 * a * c
    sq = np.sqrt(np.maximum(disc, 0))
    t0, t1 = (-b - sq) / (2 * a), (-b + sq) / (2 * a)
    return (disc > 0) & (t1 > 0) & (t0 < 1)


def silhouette(cam, centre, radius, n=3000, phase=0.123):
    """Exact points of the sphere's occluding contour (circle on p.c = R^2/D, radius R sqrt(1 - R^2/D^2))."""
    centre = np.asarray(centre, float)
    if cam.perspective:
        w = cam.eye - centre
        D = np.linalg.norm(w)
        c = w / D
        mid, rho = centre + c * radius ** 2 / D, radius * np.sqrt(1 - radius ** 2 / D ** 2)
    else:
        c, mid, rho = -cam.forward, centre, radius
    u = np.cross(c, [0.3, 0.5, 0.8])
    u /= np.linalg.norm(u)
    v = np.cross(c, u)
    t = np.linspace(0, 2 * np.pi, n, endpoint=False) + phase
    return mid + rho * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)


def outline_distance(cam, P, centre, radius, upto=50.0):
    """Image distance (pixels) from each point's projection to the sphere's outline (inf beyond upto)."""
    from scipy.spatial import cKDTree

    ring = cam.project(silhouette(cam, centre, radius, n=20000))  # spacing well below a pixel
    return cKDTree(ring).query(cam.project(P), distance_upper_bound=upto)[0]


def edge_pixels(cam, centre, h):
    """A mean edge length h at the sphere's centre, in pixels."""
    depth = float(cam.to_view([centre])[0, 2])
    return h / float(cam.pixel_size(depth))


def in_image(cam, P, margin=2.0):
    pix = cam.project(P)
    z = cam.to_view(P)[:, 2]
    return (z > 0) & (pix[:, 0] > margin) & (pix[:, 0] < cam.width - margin) & (pix[:, 1] > margin) \
        & (pix[:, 1] < cam.height - margin)


def camera(projection, eye=(0.3, 0.4, 7.0), target=(0.0, 0.0, -1.0), up=(0.1, 1.0, 0.0), scale=1.0,
           shift=0.0, width=W, height=H):
    eye = scale * np.asarray(eye, float) + shift
    target = scale * np.asarray(target, float) + shift
    if projection == "perspective":
        return Camera(eye, target, up, fov=35.0, width=width, height=height)
    return Camera(eye, target, up, width=width, height=height, projection="orthographic",
                  view_height=5.0 * scale)


# Two spheres, A in front partly covering B.
SPHERES = [((-0.35, 0.1, 1.2), 0.8, 11), ((0.45, -0.15, -1.5), 1.3, 12)]


def two_spheres(scale=1.0, shift=0.0, subdivisions=5):
    meshes = [jittered_sphere(np.asarray(c) * scale + shift, r * scale, subdivisions, seed)
              for c, r, seed in SPHERES]
    V = np.concatenate([m[0] for m in meshes])
    F = np.concatenate([meshes[0][1], meshes[1][1] + len(meshes[0][0])])
    return meshes, V, F


# ------------------------------------------------------------------------------------------ tests
@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_two_spheres_match_ray_casting(projection):
    cam = camera(projection)
    meshes, V, F = two_spheres()
    buf = DepthBuffer.render(cam, V, F)
    spheres = [(np.asarray(c, float), r) for c, r, _ in SPHERES]
    band = [2 * edge_pixels(cam, c, m[2]) for (c, r), m in zip(spheres, meshes)]

    # vertices of both spheres; exclude samples near any outline (self- or mutual occlusion changes)
    agree, total = 0, 0
    for s, (Vs, _, _) in enumerate(meshes):
        hidden = np.zeros(len(Vs), bool)
        keep = in_image(cam, Vs)
        for o, (c, r) in enumerate(spheres):
            hidden |= segment_hidden(Vs, cam, c, r, own=(o == s))
            keep &= outline_distance(cam, Vs, c, r) >= band[o]
        vis = buf.visible(Vs)
        agree += int((vis[keep] == ~hidden[keep]).sum())
        total += int(keep.sum())
    assert total > 10000
    assert agree / total >= 0.99, f"vertex agreement {agree / total:.4f}"

    # occluding contours, the hard case: they lie exactly on depth discontinuities
    (ca, ra), (cb, rb) = spheres
    Sa = silhouette(cam, ca, ra)
    Sa = Sa[in_image(cam, Sa)]
    assert len(Sa) > 2000
    assert buf.visible(Sa).mean() >= 0.999, "front sphere's contour must be visible"

    Sb = silhouette(cam, cb, rb)
    Sb = Sb[in_image(cam, Sb)]
    behind = segment_hidden(Sb, cam, ca, ra)
    clear = outline_distance(cam, Sb, ca, ra) >= band[0]
    vis = buf.visible(Sb)
    assert (behind & clear).sum() > 300 and (~behind & clear).sum() > 300
    assert not vis[behind & clear].any(), "back sphere's contour behind the front sphere must be hidden"
    assert vis[~behind & clear].mean() >= 0.999, "back sphere's uncovered contour must be visible"


def test_sphere_in_front_of_plane():
    R = rotation(3)
    # plane z = -1.5, 60 x 60 grid jittered in its plane, and a sphere in front; all rotated by R
    n = 61
    x = np.linspace(-6, 6, n)
    X, Y = np.meshgrid(x, x, indexing="ij")
    rng = np.random.default_rng(1)
    P = np.stack([X, Y, np.full_like(X, -1.5)], -1).reshape(-1, 3)
    P[:, :2] += rng.uniform(-0.04, 0.04, (len(P), 2))
    Vp, Fp = P @ R.T, grid_faces(n, n, False, False)
    centre, radius = np.array([0.2, -0.1, 0.0]) @ R.T, 1.0
    Vs, Fs, h = jittered_sphere(centre, radius, 4, 5)
    V, F = np.concatenate([Vp, Vs]), np.concatenate([Fp, Fs + len(Vp)])
    cam = Camera(np.array([0.5, 0.8, 6.0]) @ R.T, np.zeros(3), up=R[:, 1], fov=35.0, width=W, height=H)
    buf = depth_buffer(cam, V, F)
    assert np.isfinite(buf.depth).all(), "the plane covers the image: no cracks between triangles"

    # random points on the plane
    uv = rng.uniform(-2.5, 2.5, (200000, 2))
    S = np.column_stack([uv, np.full(len(uv), -1.5)]) @ R.T
    S = S[in_image(cam, S)]
    hidden = segment_hidden(S, cam, centre, radius)
    keep = outline_distance(cam, S, centre, radius) >= 2 * edge_pixels(cam, centre, h)
    vis = buf.visible(S)
    assert hidden[keep].sum() > 5000 and (~hidden[keep]).sum() > 5000
    assert (vis[keep] == ~hidden[keep]).mean() >= 0.999
    assert not vis[keep & hidden].any()
    # the sphere's own vertices: front-facing visible, back-facing hidden
    own = segment_hidden(Vs, cam, centre, radius, own=True)
    keep = outline_distance(cam, Vs, centre, radius) >= 2 * edge_pixels(cam, centre, h)
    assert (buf.visible(Vs)[keep] == ~own[keep]).mean() >= 0.99


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_thin_shell_stays_hidden(projection):
    # a sphere inside another, 2% smaller: a gap of 3.5-4 pixel footprints must not show through
    cam = camera(projection)
    c = np.array([0.1, 0.0, 0.0])
    Vo, Fo, h = jittered_sphere(c, 1.5, 5, 1)
    Vi, _, _ = jittered_sphere(c, 1.5 * 0.98, 5, 2)
    buf = DepthBuffer.render(cam, Vo, Fo)
    front = ~segment_hidden(Vi, cam, c, 1.5 * 0.98, own=True)
    keep = front & (outline_distance(cam, Vi, c, 1.5) >= 2 * edge_pixels(cam, c, h))
    assert keep.sum() > 2000
    assert not buf.visible(Vi[keep]).any()
    if not cam.perspective:  # the bias trade-off: a three-pixel slope allowance shows it through
        assert buf.visible(Vi[keep], slope_factor=3.0).mean() > 0.1


def test_concave_crease_stays_visible():
    # a V-groove opening toward the eye: every pixel centre near the valley line is nearer than the
    # line itself, so only the slope-scaled bias keeps the valley visible
    R = rotation(4)
    u = np.linspace(-2, 2, 41)
    U, Vv = np.meshgrid(u, u, indexing="ij")
    S = np.column_stack([np.zeros(5000), np.random.default_rng(0).uniform(-1.5, 1.5, 5000), np.zeros(5000)])
    for projection in ("perspective", "orthographic"):
        for steep in (0.5, 2.0):
            P = np.stack([U, Vv, steep * np.abs(U)], -1).reshape(-1, 3) @ R.T
            cam = camera(projection, eye=np.array([0.3, -0.4, 6.0]) @ R.T, target=np.zeros(3), up=R[:, 1])
            buf = DepthBuffer.render(cam, P, grid_faces(41, 41, False, False))
            assert buf.visible(S @ R.T).all()
            assert buf.visible(S @ R.T, radius=0).all()
            assert not buf.visible(S @ R.T, slope_factor=0.0).any()


def ray_cast_depth(cam, V, F):
    """Exact view depth at every pixel centre by intersecting rays with every triangle (Moller-Trumbore)."""
    j, i = np.meshgrid(np.arange(cam.width) + 0.5, np.arange(cam.height) + 0.5)
    dv = np.stack([(j - 0.5 * cam.width) / cam.focal, -(i - 0.5 * cam.height) / cam.focal,
                   np.ones_like(j)], -1).reshape(-1, 3)
    d = dv @ cam.rotation  # view -> world; d . forward = 1, so the ray parameter is the view depth
    best = np.full(len(d), np.inf)
    T = V[F]
    for a, b, c in T:
        e1, e2, s = b - a, c - a, cam.eye - a
        p = np.cross(d, e2)
        det = p @ e1
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (p @ s) / det
            q = np.cross(s, e1)
            v = (d @ q) / det
            t = (q @ e2) / det
        hit = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        best = np.where(hit & (t < best), t, best)
    return best.reshape(cam.height, cam.width)


@pytest.mark.parametrize("shape", ["sphere", "box"])
def test_camera_inside_closed_mesh(shape):
    if shape == "sphere":
        V, F, _ = jittered_sphere((0, 0, 0), 1.0, 1, 7)  # coarse: many faces straddle the eye plane
    else:
        V, F = cube(2.0, 1)  # 12 huge triangles
        V = V @ rotation(8).T
    eye = np.array([0.2, -0.15, 0.1])
    cam = Camera(eye, eye + [0.6, 0.3, -0.7], up=(0, 0, 1), fov=150.0, width=160, height=120)
    buf = DepthBuffer.render(cam, V, F)
    view = cam.to_view(V)
    straddle = ((view[F, 2] > 0).any(1) & (view[F, 2] < 0).any(1)).sum()
    assert straddle >= 3
    truth = ray_cast_depth(cam, V, F)
    assert np.isfinite(truth).all() and np.isfinite(buf.depth).all(), "clipped faces must not leave holes"
    np.testing.assert_allclose(buf.depth, truth, rtol=1e-9)

    # from inside a convex closed surface every point on it that is in view is visible
    rng = np.random.default_rng(2)
    fi = rng.integers(0, len(F), 50000)
    b = rng.dirichlet([1, 1, 1], len(fi))
    S = np.einsum("ki,kij->kj", b, V[F[fi]])
    S = S[in_image(cam, S, margin=0)]
    assert len(S) > 3000
    assert buf.visible(S).all()
    # ...and a point outside the wall, in view, is hidden; one behind the eye is not visible
    out = eye + 3.0 * cam.forward
    assert not buf.visible([out, eye - 0.5 * cam.forward]).any()


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_scale_and_translation_invariance(projection):
    def labels(scale, shift):
        cam = camera(projection, scale=scale, shift=shift)
        meshes, V, F = two_spheres(scale, shift, subdivisions=4)
        S = np.concatenate([V] + [silhouette(cam, np.asarray(c) * scale + shift, r * scale)
                                  for c, r, _ in SPHERES])
        return DepthBuffer.render(cam, V, F).visible(S)

    base = labels(1.0, 0.0)
    assert 0.2 < base.mean() < 0.8
    for scale, shift in [(1e-6, 0.0), (1e6, 0.0), (1.0, 1e5), (1e-3, 1e3)]:
        assert (labels(scale, shift) == base).mean() >= 0.999, (scale, shift)


def test_degenerate_faces():
    V, F, _ = jittered_sphere((0, 0, 0), 1.0, 3, 4)
    cam = camera("perspective", eye=(0.2, 0.3, 4.0), target=(0, 0, 0))
    clean = DepthBuffer.render(cam, V, F)
    n = len(V)
    extra_v = np.array([[0.0, 0.0, 2.0], [0.1, 0.1, 2.0], [0.2, 0.2, 2.0],  # collinear: zero area
                        [-0.5, -0.4, 2.5], [0.5, -0.4, 2.5], [0.0, -0.4 + 1e-12, 2.5],  # sliver
                        [np.nan, 0.0, 2.0], [0.0, np.inf, 2.0]])
    edge_on = np.array([[0.0, 0.5, 1.0], [0.2, 0.6, 1.5]])  # plus a point on the ray through the first
    edge_on = np.vstack([edge_on, edge_on[0] + 0.5 * (edge_on[0] - cam.eye)])
    V2 = np.concatenate([V, extra_v, edge_on])
    F2 = np.concatenate([F, [[0, 0, 1], [2, 2, 2], [n, n + 1, n + 2], [n + 3, n + 4, n + 5],
                             [n + 6, 0, 1], [n + 7, 1, 2], [n + 6, n + 7, n], [n + 8, n + 9, n + 10]]])
    buf = DepthBuffer.render(cam, V2, F2)
    assert not np.isnan(buf.depth).any() and np.isfinite(buf.slope).all()
    covered = np.isfinite(buf.depth)
    assert (covered == np.isfinite(clean.depth)).all()
    np.testing.assert_array_equal(buf.depth, clean.depth)
    assert buf.visible(extra_v).tolist() == [True] * 6 + [False] * 2
    # faces referring only to degenerate geometry give an empty buffer
    empty = DepthBuffer.render(cam, extra_v, [[0, 1, 2], [6, 7, 0], [3, 3, 4]])
    assert np.isinf(empty.depth).all() and (empty.slope == 0).all()


def test_exact_depth_and_slope_of_a_tilted_plane():
    # one large triangle, tilted: 1/z is affine in screen space, so pixel depths are exact
    V = np.array([[-30.0, -20.0, -1.0], [30.0, -20.0, -8.0], [0.0, 30.0, -3.0]])
    for projection in ("perspective", "orthographic"):
        cam = camera(projection, eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), up=(0, 1, 0), width=96,
                     height=64)
        buf = DepthBuffer.render(cam, V, [[0, 1, 2]])
        truth = ray_cast_depth(cam, V, np.array([[0, 1, 2]])) if cam.perspective else None
        if truth is not None:
            np.testing.assert_allclose(buf.depth, truth, rtol=1e-12)
        # slope = |grad depth| in world units per pixel, by finite differences of the buffer
        d = buf.depth
        gx, gy = np.gradient(d, axis=1), np.gradient(d, axis=0)
        fd = np.hypot(gx, gy)[2:-2, 2:-2]
        np.testing.assert_allclose(buf.slope[2:-2, 2:-2], fd, rtol=2e-2 if cam.perspective else 1e-9)


def test_conventions_and_validation():
    cam = camera("perspective", eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), up=(0, 1, 0), width=64,
                 height=48)
    V = np.array([[-1.0, -1, 0], [1, -1, 0], [0, 1, 0]])
    buf = depth_buffer(cam, V, [[0, 1, 2]])
    assert buf.depth.shape == buf.slope.shape == (48, 64)
    assert not buf.depth.flags.writeable
    # the image centre (32, 24) lies on the triangle at depth 5
    assert buf.depth[24, 32] == pytest.approx(5.0)
    assert buf.sample_depth([[0, 0, 0]])[0] == pytest.approx(5.0)
    assert np.isnan(buf.sample_depth([[100.0, 0, 0]])[0])
    # in front, behind the triangle, outside the image, behind the eye, NaN
    pts = [[0, 0, 0.01], [0, 0, -0.01], [100.0, 0, -1], [0, 0, 6.0], [np.nan, 0, 0]]
    assert buf.visible(pts).tolist() == [True, False, True, False, False]
    assert buf.visible(np.zeros((0, 3))).shape == (0,)
    # larger slope factors / radius only make more samples visible
    assert buf.visible([[0, 0, -0.01]], 0, slope_factor=0.0, units=0.0).tolist() == [False]
    with pytest.raises(MeshError):
        DepthBuffer.render(cam, V, [[0, 1, 3]])
    with pytest.raises(MeshError):
        DepthBuffer.render(cam, V, [[0.0, 1.0, 2.0]])
    with pytest.raises(MeshError):
        DepthBuffer.render(cam, V[:, :2], [[0, 1, 2]])
    with pytest.raises(CameraError):
        DepthBuffer.render("camera", V, [[0, 1, 2]])
    with pytest.raises(OptionError):
        buf.visible(V, radius=-1)
    with pytest.raises(OptionError):
        buf.visible(V, slope_factor=np.nan)
    with pytest.raises(Lines3dError):
        buf.visible(np.zeros((3, 2)))


def test_import_is_light():
    import subprocess

    code = "import sys, lines3d.visibility; print(sorted({'igl', 'trimesh', 'scipy'} & set(sys.modules)))"
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
@pytest.mark.parametrize("radius", [0, 1, 2, 40])
def test_reach_is_the_neighbourhood_max_of_the_biased_depth(projection, radius):
    """reach() against a direct max over each pixel's (2r + 1)^2 square clipped to the image, with
    empty (+inf) pixels, on a small odd-sized buffer (radius 40 spans it)."""
    rng = np.random.default_rng(radius)
    extra = {"view_height": 3.0} if projection == "orthographic" else {}
    cam = Camera(eye=(0, 0, 5), width=37, height=23, projection=projection, **extra)
    depth = rng.uniform(1.0, 9.0, (23, 37))
    depth[rng.random(depth.shape) < 0.2] = np.inf
    slope = np.where(np.isfinite(depth), rng.uniform(0, 0.5, depth.shape), 0.0)
    buf = DepthBuffer(cam, depth, slope, near=0.0)
    sf, units = 1.5, 2.0
    unit = units * 1e-3 / float(cam.focal)
    biased = depth + sf * slope + unit * (depth if cam.perspective else 1.0)
    biased[~np.isfinite(depth)] = np.inf
    want = np.empty_like(depth)
    for i in range(23):
        for j in range(37):
            want[i, j] = biased[max(i - radius, 0):i + radius + 1, max(j - radius, 0):j + radius + 1].max()
    np.testing.assert_array_equal(buf.reach(radius, slope_factor=sf, units=units), want)


# --------------------------------------------------------------------------- back-face culling
def _mesh(V, F):
    from lines3d.mesh import Mesh

    return Mesh(V, F)  # as given: not repaired, so a flipped or holed mesh stays so


def test_solid_meshes():
    """Mesh.solid: closed, manifold, coherently wound and outward components only."""
    V, F = sphere(1.0, 3)
    assert _mesh(V, F).solid()
    W, G = torus()
    two = np.concatenate([V, W + [0.8, 0, 0]]), np.concatenate([F, G + len(V)])  # interpenetrating
    assert _mesh(*two).solid()
    assert not _mesh(V, F[:, ::-1]).solid(), "inward faces"
    assert not _mesh(*with_holes(V, F, [[0, 0, 1.0]], 0.3)).solid(), "a hole"
    flipped, _ = flip_faces(F, 0.1)
    assert not _mesh(V, flipped).solid(), "incoherent winding"
    fin = np.concatenate([V, [[0, 0, 3.0]]]), np.concatenate([F, [[F[0, 0], F[0, 1], len(V)]]])
    assert not _mesh(*fin).solid(), "an edge with three faces"


def test_repair_knows_solid_as_a_recount_does():
    """repair hands its orientation pass's verdict to Mesh.solid (skipping a second component pass):
    on solid, inward, flipped, holed, finned, flat and mixed meshes it is the verdict of a new Mesh of
    the same arrays, decided by recounting."""
    from lines3d.mesh import Mesh, repair

    V, F = sphere(1.0, 3)
    W, G = torus()
    # a closed, coherently wound square pillow of zero volume (its two sides split by either diagonal)
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]]), np.array([[0, 1, 3], [0, 3, 2], [0, 2, 1],
                                                                            [1, 2, 3]])
    cases = {
        "sphere": (V, F),
        "inward": (V, F[:, ::-1]),
        "flipped": (V, flip_faces(F, 0.3)[0]),
        "two solids": (np.concatenate([V, W + [0.8, 0, 0]]), np.concatenate([F, G + len(V)])),
        "a hole": with_holes(V, F, [[0, 0, 1.0]], 0.3),
        "a fin": (np.concatenate([V, [[0, 0, 3.0]]]), np.concatenate([F, [[F[0, 0], F[0, 1], len(V)]]])),
        "flat and closed": flat,
        "a solid and a flat one": (np.concatenate([V, flat[0] + 3]), np.concatenate([F, flat[1] + len(V)])),
    }
    verdicts = {}
    for name, (P, T) in cases.items():
        fixed = repair(Mesh(P, T))[0]
        assert "solid" not in fixed._cache
        verdicts[name] = fixed.solid()
        assert verdicts[name] == Mesh(fixed.vertices, fixed.faces)._is_solid(), name
    assert verdicts == {"sphere": True, "inward": True, "flipped": True, "two solids": True, "a hole": False,
                        "a fin": False, "flat and closed": False, "a solid and a flat one": False}
    assert repair(Mesh(V, F))[0]._cache["solid hint"] is True  # the verdicts did come from repair
    assert repair(Mesh(*flat))[0]._cache["solid hint"] is False
    assert repair(Mesh(*flat))[1].non_orientable_edges == 0  # closed and coherent: only its volume fails


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_culling_back_faces_of_a_solid_changes_nothing(projection):
    """of_mesh skips the back faces of a solid mesh seen from outside: the buffer is bitwise the one
    drawn with every face (here two interpenetrating solids, a jittered sphere and a torus)."""
    V, F, _ = jittered_sphere((0, 0, 0), 1.0, 4, 3)
    W, G = torus(0.9, 0.35, 90, 36)
    W = W @ rotation(4).T + [0.6, 0.2, 0]
    mesh = _mesh(np.concatenate([V, W]), np.concatenate([F, G + len(V)]))
    assert mesh.solid()
    extra = {"view_height": 4.0} if projection == "orthographic" else {}
    for direction in [(0.45, 0.35, 1.0), (-1, 0.2, -0.3), (0, 1, 0.01)]:
        d = np.asarray(direction, float)
        cam = Camera(3.5 * d / np.linalg.norm(d), (0, 0, 0), width=200, height=150, projection=projection, **extra)
        culled = DepthBuffer.of_mesh(cam, mesh)
        full = DepthBuffer.render(cam, mesh.vertices, mesh.faces)
        assert culled.culled and not full.culled
        assert np.isfinite(full.depth).sum() > 5000
        np.testing.assert_array_equal(culled.depth, full.depth)
        np.testing.assert_array_equal(culled.slope, full.slope)


def test_no_culling_where_back_faces_can_be_nearest():
    """Back faces are drawn when they can be the nearest surface: an open mesh looked into through its
    hole, inward faces, and an eye inside a solid or with the mesh reaching behind the near plane."""
    V, F = sphere(1.0, 4)
    cam = Camera((0, 0, 3.0), (0, 0, 0), width=120, height=90)
    holed = _mesh(*with_holes(V, F, [[0, 0, 1.0]], 0.5))  # looking in through the hole
    buf = DepthBuffer.of_mesh(cam, holed)
    centre = buf.depth[45, 60]
    assert not buf.culled and abs(centre - 4.0) < 0.02, "the far inside wall, a back face, is seen"
    for mesh, camera in [(_mesh(V, F[:, ::-1]), cam),  # inward
                         (_mesh(V, F), Camera((0.1, 0.2, 0.3), (0, 0, -1), width=120, height=90)),  # inside
                         (_mesh(V, F), Camera((0, 0, 1.2), (1, 0, 1.2), width=120, height=90))]:  # across the eye plane
        buf = DepthBuffer.of_mesh(camera, mesh)
        assert not buf.culled
        np.testing.assert_array_equal(buf.depth, DepthBuffer.render(camera, mesh.vertices, mesh.faces).depth)


_THREADS = r"""
import hashlib, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from meshes import perturb, sphere
from lines3d.camera import Camera
from lines3d.compiled.threads import max_threads
from lines3d.mesh import Mesh
from lines3d.visibility import DepthBuffer
V, F = sphere(1.0, 6)  # 40962 vertices, 81920 faces: every loop is split among the threads
V, _ = perturb(V, F, jitter=0.1, seed=1)
mesh = Mesh(V, F)
h = hashlib.sha1()
for eye, extra in [((0.3, 0.4, 3.0), {}), ((0.3, 0.4, 3.0), {"projection": "orthographic", "view_height": 2.5}),
                   ((0.1, 0.2, 0.5), {})]:  # the last inside: near-plane clipping
    cam = Camera(eye, (0, 0, -1), width=800, height=600, **extra)
    for buf in (DepthBuffer.render(cam, V, F), DepthBuffer.of_mesh(cam, mesh)):
        samples = V + 0.01 * np.sin(np.arange(V.size).reshape(V.shape))
        for a in (buf.depth, buf.slope, buf.reach(1), buf.reach(3, slope_factor=0.5), buf.visible(samples),
                  buf.visible(V, radius=0), np.array([buf.near, buf.culled])):
            h.update(np.ascontiguousarray(a).tobytes())
print(max_threads(), h.hexdigest())
"""


def test_the_buffer_and_the_labels_do_not_depend_on_the_number_of_threads():
    """The rasterizer draws its chunks of faces into buffers of their own, merged in chunk order, and
    every other loop writes its own elements: 1 and 2 threads give the same bytes."""
    digests = []
    for threads in ("1", "2"):
        env = {**os.environ, "OMP_NUM_THREADS": threads}
        r = subprocess.run([sys.executable, "-c", _THREADS, os.path.dirname(__file__)], capture_output=True,
                           text=True, env=env, timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
        used, digest = r.stdout.split()
        assert used == threads
        digests.append(digest)
    assert digests[0] == digests[1]
