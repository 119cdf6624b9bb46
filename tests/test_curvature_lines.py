"""Curvature lines against closed forms: suggestive contours, ridges, valleys, apparent ridges.

Every case follows GEOMETRY.md, "Ground truth you can test against": an analytic
surface is meshed, jittered by JITTER mean edge lengths h and rotated (meshes.perturb),
the analytic locus is rotated alike, and the drawn lines are compared with it
(metrics.locus_metrics: drawn samples every 0.1 h; mean, p95, precision@1h and
coverage@1h; distances in units of h; 3 h bands at mesh boundaries left out).
Extraction uses the library's default options (thresholds, smoothing, min_strength,
min_length). The only option passed anywhere is a non-default smoothing width in the
cache test, to check the cache key.

Gates (GEOMETRY.md, end-to-end with estimated curvature): mean <= 0.5 h, p95 <= 1.5 h,
precision >= 0.9, coverage >= 0.9; apparent ridges mean <= 0.75 h, precision and coverage >= 0.85.
A failing gate reports every measured figure of the case, not only the first miss.

Cases:
- torus suggestive contours, orthographic and perspective. The locus kr = 0 is traced
  in (u, v) (metrics.torus_suggestive_contour) and kept where D_w kr > 0 and n.v > 0.
  D_w kr is a central difference of the analytic kr along w, checked against
  C(w, w, w) + 2 K cot(theta). Precision, mean and p95 are measured against that whole
  locus. Coverage is measured on its *strong part*, where the analytic test
  tan(theta) D_w kr exceeds STRONG = 2 times the default threshold 0.01 / fs^2. Here fs
  is the feature size of GEOMETRY.md computed from the exact curvatures at the
  vertices. Most torus suggestive contours are weak: of the 21-32 h locus of each view,
  about 10 h pass the default threshold and 5-7 h pass twice it.
- ellipsoids a > b > c: ridges on the ellipse z = 0, no valleys, no suggestive contours.
- wavy surfaces of revolution rho = 1 + a sin(b z): (a, b) = (0.2, 4), GEOMETRY.md's
  example (a b^2 = 3.2 > 1 / (1 - a) = 1.25), and (0.3, 6) (10.8 > 1.43). Ridge circles
  at b z = pi/2 + 2 pi k, valley circles at 3 pi/2 + 2 pi k, and nothing in the bands
  where the circumferential curvature dominates.
- corrugated height field z = A sin(w x), A = 0.5, w = 1 (A w = 0.5), seen
  orthographically from d = (sin g, 0, cos g) in the field's frame (tilted by g about y):
  g = 45 deg (tan g = 1 > A w) and g = 10 deg (tan g = 0.18 < A w).
- negatives: sphere, open cylinder, ellipsoid.
- scale invariance (x 1e-3, x 1e3) and the per-mesh curvature cache.

Why JITTER = 0.02 h (the low end of the 0.02-0.05 h range): third-order quantities
amplify vertex noise. Under off-surface jitter delta, the curvature error grows like
delta / h^2 and the error in C like delta / h^3. On the torus below, with the default
smoothing, the RMS error of C(w, w, w) for a diagonal w is 0.11 without jitter, 0.22 at
0.02 h and 0.53 at 0.05 h, against an analytic |C| of ~3.
"""
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import lines3d
import meshes
import metrics
from lines3d.mesh import Curvature

JITTER = 0.02          # h
BAND = 3.0             # h, left out at mesh boundaries
MEAN_GATE, P95_GATE, PRECISION_GATE, COVERAGE_GATE = 0.5, 1.5, 0.9, 0.9
AR_MEAN_GATE, AR_PRECISION_GATE, AR_COVERAGE_GATE = 0.75, 0.85, 0.85
STRONG = 2.0           # strong part of a suggestive contour: analytic test > STRONG x threshold
NEGATIVE_LENGTH = 1.0  # h: most a class may draw where it must draw nothing
CURVATURE_KINDS = ["suggestive_contours", "ridges", "valleys", "apparent_ridges"]

D = lines3d.DEFAULTS
SC_T, RV_T, AR_T = D["sc_threshold"], D["ridge_threshold"], D["ar_threshold"]


# --- helpers ------------------------------------------------------------------------------------
def gate(label, m, *, mean=MEAN_GATE, p95=P95_GATE, precision=PRECISION_GATE, coverage=COVERAGE_GATE,
         coverage_of=None, note=""):
    """Assert every gate of one case at once; the message lists all figures and all misses.

    m: metrics.locus_metrics against the locus the precision is measured on;
    coverage_of: another locus_metrics result whose coverage is gated (e.g. a strong part).
    """
    cov = (coverage_of or m)["coverage"]
    checks = [("mean", m["mean"], "<=", mean), ("p95", m["p95"], "<=", p95),
              ("precision", m["precision"], ">=", precision), ("coverage", cov, ">=", coverage)]
    misses = [f"{name} {value:.3f} not {op} {limit}" for name, value, op, limit in checks
              if limit is not None and not (value <= limit if op == "<=" else value >= limit)]
    text = f"{label}: {metrics.format_metrics(m)}"
    if coverage_of is not None:
        text += f"; gated coverage {cov:.4f} (of {coverage_of['locus_length']:.0f}h)"
    text += f" {note}".rstrip()
    metrics.record(label, dict(m, coverage=cov))
    print(text)
    assert not misses, f"{text}\n  FAILED: {'; '.join(misses)}"


def drawn_length(polys, h, keep=None):
    """Length in units of h of polylines, optionally only of the samples where keep(points) holds."""
    s = metrics.sample_polylines(polys, 0.1 * h)
    if keep is not None and len(s):
        s = s[np.asarray(keep(s), bool)]
    return 0.1 * len(s)


def negative(label, drawing, kinds, h, keep=None):
    """Measure what each of ``kinds`` draws (in its kept part); it must total less than NEGATIVE_LENGTH h.

    Returns the failure text ("" when clean), so several drawings can be measured before
    :func:`assert_clean` asserts on them all.
    """
    found, bad = [], []
    for kind in kinds:
        polys = [p for p in drawing.polylines(kind) if len(p)]
        if keep is not None:
            polys = [p for p in polys if np.any(keep(metrics.sample_polylines(p, 0.1 * h)))]
        length = drawn_length(polys, h, keep)
        found.append(f"{kind} {len(polys)} polylines / {length:.2f}h")
        if not length < NEGATIVE_LENGTH:
            bad.append(kind)
    text = f"{label}: " + ", ".join(found)
    print(text)
    return f"{text}\n  FAILED: {', '.join(bad)} drew >= {NEGATIVE_LENGTH}h" if bad else ""


def assert_clean(*failures):
    failures = [f for f in failures if f]
    assert not failures, "\n".join(failures)


def library_fs(mesh, drawing):
    """The library's feature size for the curvature ``drawing`` used (its smoothing, maybe auto-chosen)."""
    return mesh.curvature(D["crease_angle"], drawing.options["smoothing"]).feature_size


def feature_size(vertices, k1, k2):
    """GEOMETRY.md's fs = min(0.01 / P10, 0.05 r) from exact curvatures (r: half the box diagonal)."""
    r = 0.5 * np.linalg.norm(vertices.max(0) - vertices.min(0))
    p10 = np.percentile(np.abs(np.concatenate([k1, k2])), 10)
    return min(0.01 / p10, 0.05 * r) if p10 > 0 else 0.05 * r


def perturbed(V, F, seed):
    Vp, R = meshes.perturb(V, F, jitter=JITTER, seed=seed)
    return lines3d.Mesh(Vp, F), meshes.mean_edge_length(Vp, F), R


def ortho_camera(direction, distance=5.0, view_height=4.0):
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    up = (0, 1, 0) if abs(d[1]) < 0.9 else (1, 0, 0)
    return lines3d.Camera(eye=distance * d, target=(0, 0, 0), up=up, width=800, height=600,
                          projection="orthographic", view_height=view_height)


def persp_camera(eye, fov=50.0):
    eye = np.asarray(eye, float)
    up = (0, 1, 0) if abs(eye[1]) < 0.9 * np.linalg.norm(eye) else (1, 0, 0)
    return lines3d.Camera(eye=eye, target=(0, 0, 0), up=up, fov=fov, width=800, height=600)


def direction(elevation, azimuth):
    e, a = np.radians(elevation), np.radians(azimuth)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


# --- torus: suggestive contours -----------------------------------------------------------------
TORUS_R, TORUS_r = 1.0, 0.4
TORUS_VIEWS = [  # (projection, elevation, azimuth) in the torus frame; perspective eyes at distance 3.5
    ("orthographic", 15, 0),
    ("orthographic", 30, 40),
    ("perspective", 15, 100),
    ("perspective", 25, 200),
]


@pytest.fixture(scope="module")
def torus():
    V, F = meshes.torus(TORUS_R, TORUS_r, nu=200, nv=80)  # 32k faces, h ~ 0.036
    mesh, h, R = perturbed(V, F, seed=5)
    v = np.arctan2(V[:, 2], np.hypot(V[:, 0], V[:, 1]) - TORUS_R)
    fs = feature_size(mesh.vertices, np.cos(v) / (TORUS_R + TORUS_r * np.cos(v)), np.full(len(V), 1 / TORUS_r))
    return mesh, h, R, fs


def torus_case(torus, projection, elevation, azimuth):
    """(camera, locus pieces, strong-part pieces) for one view; loci in world coordinates."""
    mesh, h, R, fs = torus
    d = direction(elevation, azimuth)  # torus frame
    if projection == "orthographic":
        cam, kw = ortho_camera(R @ d), {"view_dir": d}
    else:
        cam, kw = persp_camera(3.5 * (R @ d)), {"eye": 3.5 * d}
    threshold = SC_T / fs ** 2
    full, strong = [], []
    for c in metrics.torus_suggestive_contour(TORUS_R, TORUS_r, **kw):
        s = np.sqrt(1 - np.clip(c["ndotv"], -1, 1) ** 2)
        ok = s > 0.05  # the closed form of D_w kr holds on kr = 0, away from v || n
        assert np.allclose(c["Dw_kr"][ok], c["Dw_kr_closed"][ok], rtol=1e-4, atol=1e-5), "torus D_w kr ground truth"
        P = c["p"] @ R.T  # torus frame -> world, as meshes.perturb did
        front = c["ndotv"] > 0
        test = np.where(front, c["tan_theta"], 0.0) * c["Dw_kr"]
        full += metrics.split_runs(P, front & (c["Dw_kr"] > 0))
        strong += metrics.split_runs(P, front & (test > STRONG * threshold))
    return cam, full, strong


@pytest.mark.parametrize("projection,elevation,azimuth", TORUS_VIEWS)
def test_torus_suggestive_contours(torus, projection, elevation, azimuth):
    mesh, h, R, fs = torus
    cam, full, strong = torus_case(torus, projection, elevation, azimuth)
    assert metrics.polyline_length(strong) > 4 * h, "the view must have a strong suggestive contour"
    drawing = lines3d.extract(mesh, cam, lines=["suggestive_contours"], visibility=False)
    drawn = drawing.polylines("suggestive_contours")
    m = metrics.locus_metrics(drawn, full, h)
    ms = metrics.locus_metrics(drawn, strong, h)
    gate(f"torus suggestive contours, {projection} elevation {elevation} azimuth {azimuth}", m, coverage_of=ms,
         note=f"(fs exact {fs:.4f}, library {library_fs(mesh, drawing):.4f}; smoothing "
              f"{drawing.options['smoothing']:g}h)")


def test_torus_has_no_ridges(torus):
    """k_v = 1/r is constant along e1 (the v circles): the ridge estimate C111 is noise there."""
    mesh, h, R, fs = torus
    drawing = lines3d.extract(mesh, ortho_camera(R @ direction(30, 40)), lines=["ridges"], visibility=False)
    assert_clean(negative("torus", drawing, ["ridges"], h))


def test_curvature_is_cached_per_mesh(torus):
    """A second view of the same Mesh reuses its curvature (and a new smoothing computes it anew)."""
    mesh, h, R, fs = torus
    used = lines3d.extract(mesh, ortho_camera(R @ direction(15, 0)), lines=CURVATURE_KINDS,
                           visibility=False).options["smoothing"]
    before = Curvature.computed
    cached = mesh.curvature(D["crease_angle"], used)
    for cam in (persp_camera(3.5 * (R @ direction(25, 200))), ortho_camera(R @ direction(60, 10))):
        drawing = lines3d.extract(mesh, cam, lines=CURVATURE_KINDS, visibility=True)
        assert drawing.options["smoothing"] == used, "nearby views of the same size choose the same smoothing"
    assert Curvature.computed == before, f"curvature recomputed {Curvature.computed - before} times for new cameras"
    assert mesh.curvature(D["crease_angle"], used) is cached
    small = lines3d.Mesh(*meshes.sphere(1.0, 2))
    auto = lines3d.extract(small, ortho_camera((0, 0, 1)), lines=["ridges"], visibility=False).options["smoothing"]
    lines3d.extract(small, ortho_camera((0, 0, 1)), lines=["ridges"], visibility=False, smoothing=auto + 1)
    # a new mesh: its unsmoothed curvature (the noise measure's, and the fit the smoothed ones start
    # from), then the smoothed one; a new smoothing width: one more
    assert Curvature.computed == before + (2 if auto > 0 else 1) + 1, "each curvature is computed once"


# --- ellipsoid: ridges on z = 0; no valleys, no suggestive contours --------------------------------
ELLIPSOIDS = [(1.0, 0.7, 0.45), (1.0, 0.7, 0.3)]
# The default ridge threshold 0.1/fs, with rtsc's fs = 0.01/P10, is k1 > 10 P10. On the 1 x 0.7 x 0.45
# ellipsoid that is 5.7, above the whole ridge (k1 3.46..4.94), so nothing is drawn there by default; the
# ridge position is gated on the flatter one here, and on this one below the default threshold (GENTLE).
RIDGE_ELLIPSOIDS = [(1.0, 0.7, 0.3)]
_ellipsoids = {}


def ellipsoid_case(abc):
    if abc not in _ellipsoids:
        V, F = meshes.ellipsoid(*abc, subdivisions=5)  # 20k faces
        mesh, h, R = perturbed(V, F, seed=7)
        _ellipsoids[abc] = mesh, h, R, V
    return _ellipsoids[abc]


def ellipsoid_curvatures(abc, P):
    """Exact magnitude-ordered (k1, k2) of the ellipsoid at points P (n, 3) on it (frame)."""
    Dg = np.asarray(abc, float) ** -2.0
    g = 2 * P * Dg
    gn = np.linalg.norm(g, axis=1)
    n = g / gn[:, None]
    Pr = np.eye(3) - n[:, :, None] * n[:, None, :]
    S = Pr @ np.diag(2 * Dg) @ Pr / gn[:, None, None]
    w = np.linalg.eigvalsh(S)
    drop = np.argmin(np.abs(w), axis=1)  # the normal direction has eigenvalue 0
    k = np.stack([np.delete(row, i) for row, i in zip(w, drop)])
    k = k[np.arange(len(k))[:, None], np.argsort(-np.abs(k), axis=1)]
    return k[:, 0], k[:, 1]


@pytest.mark.parametrize("abc", RIDGE_ELLIPSOIDS, ids=lambda abc: "x".join(f"{x:g}" for x in abc))
def test_ellipsoid_ridges(abc):
    mesh, h, R, V0 = ellipsoid_case(abc)
    a, b, c = abc
    drawing = lines3d.extract(mesh, persp_camera(R @ np.array([1.5, 2.0, 3.0]), fov=40), lines=["ridges"],
                              visibility=False)
    t = np.linspace(0, 2 * np.pi, 20001)
    t[-1] = 0.0
    ellipse = np.stack([a * np.cos(t), b * np.sin(t), 0 * t], 1) @ R.T
    m = metrics.locus_metrics(drawing.polylines("ridges"), [ellipse], h)
    k1, k2 = ellipsoid_curvatures(abc, V0)
    fs = feature_size(mesh.vertices, k1, k2)
    gate(f"ellipsoid {abc} ridges", m,
         note=f"(k1 on the ridge {b / c ** 2:.2f}..{a / c ** 2:.2f}; default threshold 0.1/fs = {RV_T / fs:.2f} "
              f"with exact fs {fs:.4f}, "
              f"{RV_T / library_fs(mesh, drawing):.2f} with the library's)")


@pytest.mark.parametrize("abc", ELLIPSOIDS, ids=lambda abc: "x".join(f"{x:g}" for x in abc))
def test_ellipsoid_has_no_valleys_or_suggestive_contours(abc):
    """K > 0 everywhere: kr > 0, so no suggestive contours; k1 > 0, so no valleys."""
    mesh, h, R, _ = ellipsoid_case(abc)
    failures = []
    for where in ([1.5, 2.0, 3.0], [3.0, -0.5, 0.4]):
        drawing = lines3d.extract(mesh, persp_camera(R @ np.array(where)), lines=["valleys", "suggestive_contours"],
                                  visibility=False)
        failures.append(negative(f"ellipsoid {abc} from {where}", drawing, ["valleys", "suggestive_contours"], h))
    assert_clean(*failures)


# --- sphere and cylinder: nothing -----------------------------------------------------------------
def test_sphere_has_no_curvature_lines():
    """Umbilic everywhere: no ridges or valleys; kr = 1/R > 0: no suggestive contours."""
    V, F = meshes.sphere(1.0, 5)  # 20k faces
    mesh, h, R = perturbed(V, F, seed=3)
    failures = []
    for cam in (persp_camera(R @ np.array([1.2, 0.9, 3.0])), ortho_camera(R @ np.array([0.3, -1.0, 0.2]))):
        drawing = lines3d.extract(mesh, cam, lines=["suggestive_contours", "ridges", "valleys"], visibility=False)
        failures.append(negative(f"sphere ({cam.projection})", drawing, ["suggestive_contours", "ridges", "valleys"],
                                 h))
    assert_clean(*failures)


def test_open_cylinder_has_no_suggestive_contours_or_ridges():
    """kr >= 0 everywhere: no suggestive contours; k1 = 1/R constant along e1: no ridges (nor valleys)."""
    height = 3.0
    V, F = meshes.cylinder(1.0, height, nu=160, nz=60)  # 19k faces
    mesh, h, R = perturbed(V, F, seed=11)
    inside = lambda p: np.abs((p @ R)[:, 2]) < height / 2 - BAND * h  # noqa: E731  away from the rims
    failures = []
    for cam in (persp_camera(R @ np.array([3.0, 1.0, 1.5])), ortho_camera(R @ np.array([1.0, 0.2, 0.6]))):
        drawing = lines3d.extract(mesh, cam, lines=["suggestive_contours", "ridges", "valleys"], visibility=False)
        threshold = RV_T / library_fs(mesh, drawing)
        failures.append(negative(f"open cylinder ({cam.projection}, rims excluded; k1 = 1, ridge threshold "
                                 f"0.1/fs = {threshold:.2f})", drawing, ["suggestive_contours", "ridges", "valleys"],
                                 h, inside))
    assert_clean(*failures)


def test_exact_long_cylinder_has_no_ridges():
    """An exact (unjittered) cylinder 8 radii long: its bounding sphere makes the default threshold
    (0.1/fs = 0.5) pass k1 = 1 everywhere, and D_e1 k1 is rounding noise (~1e-15). That flat field holds
    no extremum, so nothing is drawn away from the rims; before the flat-slope rule it drew noise ridges.
    (A jittered long cylinder still draws noise ridges: README, known limitations.)"""
    height = 8.0
    V, F = meshes.cylinder(1.0, height, nu=120, nz=120)
    mesh = lines3d.Mesh(V, F)
    h = mesh.mean_edge_length
    inside = lambda p: np.abs(p[:, 2]) < height / 2 - BAND * h  # noqa: E731
    drawing = lines3d.extract(mesh, persp_camera(np.array([6.0, 2.0, 5.0])), lines=["ridges", "valleys"],
                              visibility=False)
    assert RV_T / library_fs(mesh, drawing) < 1.0  # the threshold passes
    assert_clean(negative("exact cylinder, 8 radii", drawing, ["ridges", "valleys"], h, inside))


def test_bolt_shaft_has_no_ridges():
    """The built-in bolt's shaft (an exact lathe cylinder, y in [-2.2, 0]) draws no ridges between its
    ends; the ridge circles at the tip's equator and rim stay."""
    mesh = lines3d.examples.mesh("bolt")
    h = mesh.mean_edge_length
    drawing = lines3d.extract(mesh, lines3d.Camera.fit(mesh, direction=(0.3, 0.5, 1.0)), lines=["ridges"],
                              visibility=False)
    shaft = lambda p: (p[:, 1] > -2.2 + BAND * h) & (p[:, 1] < -BAND * h) & (np.hypot(p[:, 0], p[:, 2]) > 0.45)  # noqa: E731
    assert_clean(negative("bolt shaft", drawing, ["ridges"], h, shaft))
    tip = [p for p in drawing.polylines("ridges") if np.all(p[:, 1] < -2.2 + BAND * h)]
    assert metrics.polyline_length(tip) > 2 * np.pi * 0.3


# --- wavy surface of revolution: ridge and valley circles ----------------------------------------
# (a, b): GEOMETRY.md's example, and a sharper, deeper wave (crest |k| 10.8 against 3.2) whose ridges
# clear the default threshold with margin even after smoothing has lowered the peaks
WAVES = [(0.2, 4.0), (0.3, 6.0)]
# On GEOMETRY.md's a = 0.2, b = 4 wave the default threshold (5.5) exceeds the crest curvature (3.2), so its
# ridge and valley circles are not drawn by default; positions are gated on a = 0.3, b = 6 here, and on
# this one below the default threshold (GENTLE).
RIDGE_WAVES = [(0.3, 6.0)]
WAVE_Z = (0.0, np.pi)  # b z in [0, 4 pi] (b = 4) or [0, 6 pi] (b = 6)
_waves = {}


def wave_curvatures(a, b, z):
    """Exact (meridian, circumferential) curvatures of rho = 1 + a sin(b z), convex positive."""
    rho = 1 + a * np.sin(b * z)
    d1 = a * b * np.cos(b * z)
    d2 = -a * b ** 2 * np.sin(b * z)
    return -d2 / (1 + d1 * d1) ** 1.5, 1 / (rho * np.sqrt(1 + d1 * d1))


def wave_case(ab):
    """(mesh, h, R, drawing of ridges and valleys, exact fs) of one wave, built once."""
    if ab not in _waves:
        a, b = ab
        assert a * b ** 2 > 1 / (1 - a), "GEOMETRY.md's condition for the valleys"
        nz = int(round(25 * b))  # ~40 vertices per wavelength: 36k (b = 4), 54k (b = 6) faces
        V, F = meshes.revolution(lambda z: 1 + a * np.sin(b * z), *WAVE_Z, nu=180, nz=nz)
        mesh, h, R = perturbed(V, F, seed=9)
        drawing = lines3d.extract(mesh, persp_camera(R @ np.array([3.0, 1.0, 4.0])), lines=["ridges", "valleys"],
                                  visibility=False)
        km, kc = wave_curvatures(a, b, V[:, 2])
        _waves[ab] = mesh, h, R, drawing, feature_size(mesh.vertices, km, kc)
    return _waves[ab]


def wave_circles(ab, phase):
    """Circles at b z = phase + 2 pi k inside WAVE_Z, in the surface frame: list of (z, radius)."""
    a, b = ab
    z = (phase + 2 * np.pi * np.arange(-2, 6)) / b
    z = z[(z > WAVE_Z[0]) & (z < WAVE_Z[1])]
    return [(zi, 1 + a * np.sin(b * zi)) for zi in z]


def wave_id(ab):
    return f"a{ab[0]:g}-b{ab[1]:g}"


@pytest.mark.parametrize("kind,phase", [("ridges", np.pi / 2), ("valleys", 3 * np.pi / 2)], ids=["ridges", "valleys"])
@pytest.mark.parametrize("ab", RIDGE_WAVES, ids=wave_id)
def test_wave_ridges_and_valleys(ab, kind, phase):
    mesh, h, R, drawing, fs = wave_case(ab)
    circles = wave_circles(ab, phase)
    locus = [metrics.circle_points(R @ [0, 0, z], R @ [0, 0, 1], radius, 8192) for z, radius in circles]
    rims = lambda p: ((p @ R)[:, 2] < WAVE_Z[0] + BAND * h) | ((p @ R)[:, 2] > WAVE_Z[1] - BAND * h)  # noqa: E731
    m = metrics.locus_metrics(drawing.polylines(kind), locus, h, exclude=rims)
    km, kc = wave_curvatures(*ab, np.array([z for z, _ in circles]))
    lib_fs = library_fs(mesh, drawing)
    gate(f"wave rho = 1 + {ab[0]:g} sin({ab[1]:g} z) {kind}", m,
         note=f"(meridian k {np.abs(km).max():.2f}, circumferential {kc.max():.2f}; default threshold "
              f"0.1/fs = {RV_T / fs:.2f} with exact fs, {RV_T / lib_fs:.2f} with the library's)")


@pytest.mark.parametrize("ab", WAVES, ids=wave_id)
def test_wave_circumferential_band_has_no_ridges(ab):
    """Where |k_meridian| < k_circumferential, e1 runs along the parallels and k1 is constant along
    it: e1 = C111 is noise, and the threshold has to reject the band (GEOMETRY.md)."""
    mesh, h, R, drawing, fs = wave_case(ab)

    def band(p):
        z = (p @ R)[:, 2]
        km, kc = wave_curvatures(*ab, z)
        return (np.abs(km) < kc) & (z > WAVE_Z[0] + BAND * h) & (z < WAVE_Z[1] - BAND * h)

    assert_clean(negative(f"wave {wave_id(ab)} circumferential band", drawing, ["ridges", "valleys"], h, band))


# --- gentle ridges: left out by the default threshold, found below it ---------------------------------
# The default threshold 0.1/fs (fs = 0.01/P10) is a saliency test: a ridge must curve 10x more than the
# flattest tenth of the surface. The 1 x 0.7 x 0.45 ellipsoid (ridge k1 3.5-4.9, threshold 5.7) and the
# a = 0.2, b = 4 wave (crest |k| 3.2, threshold 5.5) fall below it, and draw nothing there (the negative
# tests above). These tests show that it is the threshold alone: below it, each class meets the gates.
GENTLE = [("ellipsoid 1x0.7x0.45 ridges", 0.05), ("wave a0.2-b4 ridges", 0.03), ("wave a0.2-b4 valleys", 0.03)]


@pytest.mark.parametrize("case,threshold", GENTLE, ids=[c for c, _ in GENTLE])
def test_gentle_ridges_meet_the_gates_below_the_default_threshold(case, threshold):
    assert threshold < RV_T
    if case.startswith("ellipsoid"):
        abc = (1.0, 0.7, 0.45)
        mesh, h, R, _ = ellipsoid_case(abc)
        drawing = lines3d.extract(mesh, persp_camera(R @ np.array([1.5, 2.0, 3.0]), fov=40), lines=["ridges"],
                                  visibility=False, ridge_threshold=threshold)
        t = np.linspace(0, 2 * np.pi, 20001)
        t[-1] = 0.0
        m = metrics.locus_metrics(drawing.polylines("ridges"),
                                  [np.stack([abc[0] * np.cos(t), abc[1] * np.sin(t), 0 * t], 1) @ R.T], h)
    else:
        ab, kind = (0.2, 4.0), case.split()[-1]
        mesh, h, R, _, _ = wave_case(ab)
        drawing = lines3d.extract(mesh, persp_camera(R @ np.array([3.0, 1.0, 4.0])), lines=[kind], visibility=False,
                                  ridge_threshold=threshold)
        circles = wave_circles(ab, np.pi / 2 if kind == "ridges" else 3 * np.pi / 2)
        locus = [metrics.circle_points(R @ [0, 0, z], R @ [0, 0, 1], radius, 8192) for z, radius in circles]
        rims = lambda p: ((p @ R)[:, 2] < WAVE_Z[0] + BAND * h) | ((p @ R)[:, 2] > WAVE_Z[1] - BAND * h)  # noqa: E731
        m = metrics.locus_metrics(drawing.polylines(kind), locus, h, exclude=rims)
    gate(f"{case}, ridge_threshold {threshold:g} (default {RV_T:g})", m)


# --- corrugated height field under a tilted orthographic view --------------------------------------
# A w^2 = 0.72: the default apparent-ridge threshold (q1^2 > 0.1/fs^2, fs = 0.05 r on this flat-in-y sheet,
# r ~ 13) is q1 > 0.48, which a gentler A w^2 = 0.5 corrugation only just reaches before smoothing.
CORR_A, CORR_W = 0.5, 1.2
CORR_X = (-4 * np.pi - 0.4, 4 * np.pi + 0.4)
CORR_Y = (-2.0, 2.0)
TILTS = {"tan>Aw": 45.0, "tan<Aw": 10.0}  # degrees about y; A w = 0.6


@pytest.fixture(scope="module")
def corrugated():
    f = lambda x, y: CORR_A * np.sin(CORR_W * x)  # noqa: E731
    V, F = meshes.height_field(f, *CORR_X, *CORR_Y, nx=325, ny=50)  # 32k faces, h ~ 0.1
    mesh, h, R = perturbed(V, F, seed=13)
    drawings = {}
    for name, gamma in TILTS.items():
        g = np.radians(gamma)
        d = np.array([np.sin(g), 0.0, np.cos(g)])  # toward the eye, field frame
        drawings[name] = lines3d.extract(mesh, ortho_camera(R @ d, distance=30.0, view_height=30.0),
                                         lines=CURVATURE_KINDS, visibility=False)
    return mesh, h, R, drawings


def corr_lines(xs, R):
    """Lines x = const of the height field (world), y over the whole domain."""
    y = np.linspace(*CORR_Y, 2001)
    return [np.stack([np.full_like(y, x), y, np.full_like(y, CORR_A * np.sin(CORR_W * x))], 1) @ R.T for x in xs]


def corr_x(phase, period=2 * np.pi):
    """x = (phase + k period) / w inside the domain."""
    k = np.arange(-10, 11)
    x = (phase + period * k) / CORR_W
    return x[(x > CORR_X[0]) & (x < CORR_X[1])]


def corr_interior(R, h):
    def exclude(p):
        q = p @ R
        return ((q[:, 0] < CORR_X[0] + BAND * h) | (q[:, 0] > CORR_X[1] - BAND * h) |
                (q[:, 1] < CORR_Y[0] + BAND * h) | (q[:, 1] > CORR_Y[1] - BAND * h))
    return exclude


def corr_fs(mesh):
    """Exact fs: one principal curvature is 0 everywhere, so P10 = 0 and fs = 0.05 r."""
    zero = np.zeros(len(mesh.vertices))
    return feature_size(mesh.vertices, zero, zero)


@pytest.mark.parametrize("kind,phase", [("ridges", np.pi / 2), ("valleys", -np.pi / 2)], ids=["ridges", "valleys"])
def test_corrugated_ridges_and_valleys(corrugated, kind, phase):
    mesh, h, R, drawings = corrugated
    k = CORR_A * CORR_W ** 2
    fs = corr_fs(mesh)
    for name, drawing in drawings.items():
        m = metrics.locus_metrics(drawing.polylines(kind), corr_lines(corr_x(phase), R), h,
                                  exclude=corr_interior(R, h))
        gate(f"corrugated {kind} (view {name})", m, note=f"(|k1| {k:.2f} vs threshold 0.1/fs = {RV_T / fs:.2f})")


def corr_sc_test(x, gamma):
    """Exact tan(theta) D_w kr at x for the view tilted by gamma (radians); n.v too."""
    A, w = CORR_A, CORR_W
    f1, f2, f3 = A * w * np.cos(w * x), -A * w * w * np.sin(w * x), -A * w ** 3 * np.cos(w * x)
    L = np.sqrt(1 + f1 * f1)
    dk_ds = (-f3 / L ** 3 + 3 * f2 * f2 * f1 / L ** 5) / L  # k = -f'' / L^3, s the arc length
    d = np.array([np.sin(gamma), 0.0, np.cos(gamma)])
    t_dot = (d[0] + f1 * d[2]) / L  # v . unit x-tangent: +-|w| (w is along the x-tangent), sin(theta) = |t_dot|
    ndotv = (-f1 * d[0] + d[2]) / L
    return t_dot / ndotv * dk_ds, ndotv  # tan(theta) * sign(t_dot) dk/ds


@pytest.mark.parametrize("name", list(TILTS))
def test_corrugated_suggestive_contours(corrugated, name):
    """On the inflections facing away from the eye (x = 2 pi k / w), and on the others
    (x = pi (2k + 1) / w) exactly when tan(gamma) < A w."""
    mesh, h, R, drawings = corrugated
    gamma = np.radians(TILTS[name])
    away, other = corr_x(0.0), corr_x(np.pi)
    threshold = SC_T / corr_fs(mesh) ** 2
    test_away, nv_away = corr_sc_test(away[:1], gamma)
    test_other, _ = corr_sc_test(other[:1], gamma)
    assert nv_away[0] > 0 and test_away[0] > STRONG * threshold, "setup: the facing-away inflections are strong"
    other_drawn = np.tan(gamma) < CORR_A * CORR_W
    assert (test_other[0] > STRONG * threshold) == other_drawn, "setup: sign convention of the other inflections"
    drawn = drawings[name].polylines("suggestive_contours")
    exclude = corr_interior(R, h)
    expected = list(away) + (list(other) if other_drawn else [])
    m = metrics.locus_metrics(drawn, corr_lines(expected, R), h, exclude=exclude)
    note = (f"(tan(theta) D_w kr: {test_away[0]:.3f} facing away, {test_other[0]:.3f} other; "
            f"threshold {threshold:.4f})")
    gate(f"corrugated suggestive contours (view {name}, gamma {TILTS[name]:g})", m, note=note)
    for label, xs in (("facing-away", away), ("other", other)):
        part = metrics.locus_metrics(drawn, corr_lines(xs, R), h, exclude=exclude)
        print(f"  {label} inflections: coverage {part['coverage']:.4f}")
        if label == "other" and not other_drawn:
            near = lambda p: metrics.distance_to_polylines(p, corr_lines(xs, R)) <= h  # noqa: E731
            assert_clean(negative(f"corrugated, within 1h of the other inflections (view {name})", drawings[name],
                                  ["suggestive_contours"], h, lambda p: near(p) & ~exclude(p)))
        else:
            assert part["coverage"] >= COVERAGE_GATE, f"{label} inflections: coverage {part['coverage']:.4f}"


def corr_apparent_x(gamma):
    """x of the maxima of |f'' / ((1 + f'^2)(cos g - f' sin g))| in one period, and q1 there."""
    A, w = CORR_A, CORR_W

    def q(x):
        f1, f2 = A * w * np.cos(w * x), -A * w * w * np.sin(w * x)
        return np.abs(f2 / ((1 + f1 * f1) * (np.cos(gamma) - f1 * np.sin(gamma))))

    x = np.linspace(-np.pi / w, np.pi / w, 20001)
    qx = q(x)
    peaks = np.flatnonzero((qx[1:-1] > qx[:-2]) & (qx[1:-1] >= qx[2:])) + 1
    out = []
    for i in peaks:
        r = minimize_scalar(lambda t: -q(t), bounds=(x[i - 1], x[i + 1]), method="bounded",
                            options={"xatol": 1e-12})
        out.append(r.x)
    out = np.array(out)
    return out, q(out)


@pytest.mark.parametrize("name", list(TILTS))
def test_corrugated_apparent_ridges(corrugated, name):
    mesh, h, R, drawings = corrugated
    gamma = np.radians(TILTS[name])
    peaks, q1 = corr_apparent_x(gamma)
    assert len(peaks) == 2  # one near the crest, one near the trough
    assert np.all(q1 ** 2 > AR_T / corr_fs(mesh) ** 2), "setup: apparent ridges above the default threshold"
    xs = np.concatenate([corr_x(p * CORR_W) for p in peaks])  # peaks are x positions, corr_x takes phases
    exclude = corr_interior(R, h)
    drawn = drawings[name].polylines("apparent_ridges")
    m = metrics.locus_metrics(drawn, corr_lines(xs, R), h, exclude=exclude)
    crest_trough = corr_lines(np.concatenate([corr_x(np.pi / 2), corr_x(-np.pi / 2)]), R)
    mr = metrics.locus_metrics(drawn, crest_trough, h, exclude=exclude)
    shift = np.abs(peaks - np.where(peaks > 0, np.pi / 2, -np.pi / 2) / CORR_W)
    gate(f"corrugated apparent ridges (view {name}, gamma {TILTS[name]:g})", m, mean=AR_MEAN_GATE, p95=None,
         precision=AR_PRECISION_GATE, coverage=AR_COVERAGE_GATE,
         note=f"(locus {shift.max() / h:.1f}h in x from the crests/troughs; drawn mean {mr['mean']:.2f}h from them)")
    if shift.min() > 3 * h:  # the 45 degree view: apparent ridges and ridges are told apart
        assert mr["mean"] >= 0.5 * shift.min() / h, f"apparent ridges {mr['mean']:.2f}h from the crests/troughs"


# --- scale invariance -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def scaled_drawings():
    f = lambda x, y: CORR_A * np.sin(CORR_W * x)  # noqa: E731
    V, F = meshes.height_field(f, *CORR_X, *CORR_Y, nx=163, ny=26)  # 8k faces; fs as in the corrugated case
    Vp, R = meshes.perturb(V, F, jitter=JITTER, seed=17)
    g = np.radians(45.0)
    d = R @ np.array([np.sin(g), 0.0, np.cos(g)])
    out = {}
    for s in (1e-3, 1.0, 1e3):
        cam = lines3d.Camera(eye=30.0 * s * d, target=(0, 0, 0), up=(0, 1, 0), width=800, height=600,
                             projection="orthographic", view_height=30.0 * s)
        out[s] = lines3d.extract((Vp * s, F), cam, lines=CURVATURE_KINDS, visibility=False)
    return out, float(np.abs(Vp).max())


@pytest.mark.parametrize("s", [1e-3, 1e3])
@pytest.mark.parametrize("kind", CURVATURE_KINDS)
def test_scale_invariance(scaled_drawings, kind, s):
    drawings, size = scaled_drawings
    ref = [p for p in drawings[1.0].polylines(kind) if len(p)]
    got = [p for p in drawings[s].polylines(kind) if len(p)]
    assert len(ref) > 0, f"the reference drawing has no {kind}"
    assert len(got) == len(ref), f"{kind} at scale {s:g}: {len(got)} polylines, {len(ref)} at scale 1"
    shapes = [(len(a), len(b)) for a, b in zip(got, ref) if len(a) != len(b)]
    assert not shapes, f"{kind} at scale {s:g}: polyline point counts differ {shapes[:5]}"
    err = max(float(np.abs(a / s - b).max()) for a, b in zip(got, ref)) / size
    assert err <= 1e-6, f"{kind} at scale {s:g}: points differ by {err:.2e} of the mesh size"
