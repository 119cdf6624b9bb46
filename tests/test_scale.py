"""Curvature lines at the drawing's scale: hysteresis, the noise estimate, the smoothing chosen.

- hysteresis (lines3d.lines.curvature_lines.keep_strong): on a flat grid, two straight zero lines
  whose strength profiles are known; then the ridge of an ellipsoid, whose k1 varies along it.
- the noise estimate (lines3d.scale.surface_noise): ~0 on clean surfaces, the sigma of Gaussian
  noise added along the normals, and the same at any scale.
- the scale choice (lines3d.scale.smoothing_scale / auto_smoothing): monotone in the noise, capped
  by the features, the pixel-driven scale for a clean mesh seen small, and the option's plumbing.
- the default on a clean scan (benchmarks/curvature_scale.py's figures): the bunny keeps >= 0.75 of
  the strong lines it has unsmoothed.
"""
import importlib.util
import os

import numpy as np
import pytest

import lines3d
import meshes
import metrics
from conftest import shared_mesh
from lines3d import scale
from lines3d.chain import chain
from lines3d.errors import OptionError
from lines3d.isolines import zero_crossings
from lines3d.lines.curvature_lines import HYSTERESIS, keep_strong, strong_strength

STRONG = 0.5  # the strength the synthetic lines must reach


# --- hysteresis -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def grid_lines():
    """Segments of the zero set of f = (x - 0.25)(x - 0.75) on a flat 40 x 40 grid over [0, 1]^2.

    The vertices lie at x = i / 40, so the linear interpolant of f crosses zero on the lines
    x = 0.25 + 1/80 - ... exactly at one x per line (f depends on x only): two straight lines of length
    1. Strength: 0.8 sin(pi y) on the left line (strong in the middle, 0 at both ends), 0.3 on the right
    (weak everywhere)."""
    V, F = meshes.height_field(lambda x, y: 0 * x, 0.0, 1.0, 0.0, 1.0, 41, 41)
    V = V + np.array([0.0, 0.0, 0.0])
    x, y = V[:, 0] + 1e-3, V[:, 1]  # off the vertices: no zero lands on one
    f = (x - 0.25) * (x - 0.75)
    strength = np.where(x < 0.5, 0.8 * np.sin(np.pi * y), 0.3)
    mesh = lines3d.Mesh(V, F)
    return mesh, f, strength


def _lengths(P):
    return sorted(float(v) for v in P.lengths())


def test_hysteresis_keeps_a_line_with_a_strong_part_whole_and_drops_a_weak_one(grid_lines):
    mesh, f, strength = grid_lines
    everywhere = np.ones(len(f))  # the low threshold passes all over both lines
    seg = zero_crossings(mesh.vertices, mesh.faces, mesh.face_edges, f, g=everywhere, attrs={"strength": strength})
    P = chain(seg)
    assert len(P) == 2 and _lengths(P) == pytest.approx([1.0, 1.0], abs=1e-12)
    kept = keep_strong(P, STRONG)
    assert len(kept) == 1, "the weak line is dropped"
    assert kept.lengths()[0] == pytest.approx(1.0, abs=1e-12), "the strong line is kept whole, weak ends too"
    ends = kept.points[[0, -1], 1]
    assert sorted(ends) == pytest.approx([0.0, 1.0], abs=1e-12)
    assert np.all(kept.points[:, 0] < 0.5)
    assert kept.attrs["strength"].max() == pytest.approx(0.8 * np.sin(np.pi * 20 / 40), abs=1e-12)


def test_a_single_threshold_cuts_the_weak_ends(grid_lines):
    """Without the hysteresis, a test at the high threshold keeps the middle only: where the
    interpolated strength 0.8 sin(pi y) > 0.5, y in (0.215, 0.785) for the exact sine."""
    mesh, f, strength = grid_lines
    seg = zero_crossings(mesh.vertices, mesh.faces, mesh.face_edges, f, g=strength - STRONG,
                         attrs={"strength": strength})
    P = chain(seg)
    assert len(P) == 1
    exact = 1 - 2 * np.arcsin(STRONG / 0.8) / np.pi
    assert P.lengths()[0] == pytest.approx(exact, abs=1 / 40)  # the sine is linear between grid rows


def test_keep_strong_on_no_lines():
    empty = lines3d.chain.Polylines.empty(["strength"])
    assert len(keep_strong(empty, 0.5)) == 0


def test_strong_strength_is_the_strength_at_the_threshold():
    """Suggestive contours: r / (r + 0.03) at r = sc_threshold; the others: 1 - their HYSTERESIS."""
    o = dict(lines3d.DEFAULTS)
    assert strong_strength("suggestive_contours", o) == pytest.approx(0.01 / 0.04)
    for kind in ("ridges", "valleys", "apparent_ridges"):
        assert strong_strength(kind, o) == pytest.approx(1 - HYSTERESIS[kind])
    assert HYSTERESIS["ridges"] == HYSTERESIS["valleys"] == HYSTERESIS["suggestive_contours"] == 0.5


ELLIPSOID = (1.0, 0.7, 0.3)  # the ridge z = 0: k1 from b / c^2 = 7.78 (at +-b) to a / c^2 = 11.1 (at +-a)


@pytest.fixture(scope="module")
def ellipsoid():
    V, F = meshes.ellipsoid(*ELLIPSOID, subdivisions=5)
    Vp, R = meshes.perturb(V, F, jitter=0.02, seed=7)  # jittered: the ridge may not run through vertices
    mesh = lines3d.Mesh(Vp, F)
    cam = lines3d.Camera(R @ np.array([1.5, 2.0, 3.0]), (0, 0, 0), R @ np.array([0.0, 1.0, 0.0]), fov=40)
    return mesh, cam, R


def _ridges(mesh, cam, k_threshold):
    """The ridges drawn where k1 > k_threshold (in 1/length, through the library's fs)."""
    fs = mesh.curvature(45.0, 2.0).feature_size
    return lines3d.extract(mesh, cam, lines=["ridges"], visibility=False, smoothing=2.0,
                           ridge_threshold=k_threshold * fs, min_length=0, min_strength=0)


def test_ellipsoid_ridge_runs_on_through_its_weak_part(ellipsoid, monkeypatch):
    """k1 > 9.5 holds only on the ridge's parts near the long axis' ends; with the hysteresis the chains
    that reach it run on down to k1 = 4.75, below the ridge's least k1 (7.78): they cover more of the
    ellipse than the single threshold (a HYSTERESIS of 1) does, and every chain drawn reaches 9.5."""
    from lines3d.lines import curvature_lines

    mesh, cam, R = ellipsoid
    a, b, c = ELLIPSOID
    t = np.linspace(0, 2 * np.pi, 20001)
    ellipse = [np.stack([a * np.cos(t), b * np.sin(t), 0 * t], 1) @ R.T]
    h = mesh.mean_edge_length
    d = _ridges(mesh, cam, 9.5)
    m = metrics.locus_metrics(d.polylines("ridges"), ellipse, h)
    k1 = np.array([s.max() for s in d.attributes("ridges", "strength")])
    monkeypatch.setitem(curvature_lines.HYSTERESIS, "ridges", 1.0)
    fresh = lines3d.Mesh(mesh.vertices, mesh.faces)  # ridges are cached per mesh and options
    single = metrics.locus_metrics(_ridges(fresh, cam, 9.5).polylines("ridges"), ellipse, h)
    print(f"k1 > 9.5 with hysteresis: {metrics.format_metrics(m)}; single threshold: "
          f"{metrics.format_metrics(single)}")
    assert m["precision"] == 1.0 and single["precision"] == 1.0
    assert m["coverage"] >= single["coverage"] + 0.2
    # strength 1 - 4.75 / k1 reaches 1 - 0.5 at k1 = 9.5 on every chain
    assert len(k1) and np.all(k1 >= 1 - HYSTERESIS["ridges"])


def test_ellipsoid_ridge_weak_everywhere_is_dropped(ellipsoid):
    """k1 > 12 holds nowhere (the ridge's k1 is at most a / c^2 = 11.1): nothing is drawn, although its
    low threshold 6 passes all along the ridge."""
    mesh, cam, R = ellipsoid
    assert len(_ridges(mesh, cam, 12.0).polylines("ridges")) == 0
    assert len(_ridges(mesh, cam, 6.0).polylines("ridges")) > 0


# --- the noise estimate -----------------------------------------------------------------------------
def _sphere_noise(sigma, seed=7, s=1.0):
    V, F = meshes.sphere(1.0, 4)
    h = meshes.mean_edge_length(V, F)
    n = V / np.linalg.norm(V, axis=1, keepdims=True)
    mesh = lines3d.Mesh(s * (V + n * np.random.default_rng(seed).normal(0.0, sigma * h, (len(V), 1))), F)
    return mesh.noise(45.0)[0]


def test_clean_surfaces_have_about_no_noise():
    """A clean sphere: < 0.002 h (the icosphere's uneven edges). A clean torus, a (u, v) grid whose rings
    are anisotropic: < 0.015 h, well under the 0.1 h the noisy sphere below has."""
    assert _sphere_noise(0.0) < 0.002
    assert lines3d.Mesh(*meshes.torus()).noise(45.0)[0] < 0.015


@pytest.mark.parametrize("sigma", [0.02, 0.05, 0.1])
def test_gaussian_normal_noise_is_measured(sigma):
    """N(0, sigma h) offsets along the normals measure as sigma within 5 %."""
    assert _sphere_noise(sigma) == pytest.approx(sigma, rel=0.05)


@pytest.mark.parametrize("s", [1e-3, 1e3])
def test_noise_is_scale_invariant(s):
    assert _sphere_noise(0.1, s=s) == pytest.approx(_sphere_noise(0.1), rel=1e-9)


def test_feature_radius_leaves_out_the_noise():
    """P90 of |k1| h = 0.5, noise 0.2 h: the noise's share is 2 x 0.2 = 0.4, the features' 0.3."""
    k1 = np.full(100, 0.5)
    assert scale.feature_radius(k1, 1.0) == pytest.approx(2.0)
    assert scale.feature_radius(k1 / 1e-3, 1e-3, noise=0.2) == pytest.approx(1 / 0.3)
    assert scale.feature_radius(k1, 1.0, noise=0.3) == np.inf  # all noise


def test_noise_of_a_flat_or_empty_mesh():
    V, F = meshes.height_field(lambda x, y: 0 * x, 0.0, 1.0, 0.0, 1.0, 20, 20)
    assert lines3d.Mesh(V, F).noise(45.0)[0] == pytest.approx(0.0, abs=1e-12)
    assert scale.surface_noise(np.zeros((0, 3)), np.zeros((0, 3), int), np.zeros((0, 3))) == 0.0
    assert scale.feature_radius(np.zeros(10), 1.0) == np.inf


# --- the scale choice -------------------------------------------------------------------------------
def test_smoothing_is_monotone_in_the_noise():
    noise = np.linspace(0.0, 0.3, 301)
    for feature, pixel in ((np.inf, 0.0), (10.0, 0.3), (3.0, 0.5), (20.0, 1.2)):
        s = [scale.smoothing_scale(v, feature, pixel) for v in noise]
        assert np.all(np.diff(s) >= 0), (feature, pixel)
        assert s[-1] > s[0] or scale.FEATURE_FRACTION * feature <= pixel  # noise matters unless capped


def test_smoothing_formula():
    q = scale.QUANTUM
    ref = scale.NOISE_REF
    assert scale.smoothing_scale(ref, np.inf, 0.0) == 1.0  # noise NOISE_REF wants one edge length
    assert scale.smoothing_scale(16 * ref, np.inf, 0.0) == 2.0  # the fourth root
    assert scale.smoothing_scale(16 * ref, 2.0, 0.0) == q * np.floor(scale.FEATURE_FRACTION * 2.0 / q)  # the cap
    # features whose curvature is under FEATURE_SNR times the noise's cap nothing
    weak = 0.99 / (scale.FEATURE_SNR * scale.NOISE_CURVATURE * 16 * ref)
    assert scale.smoothing_scale(16 * ref, weak, 0.0) == 2.0
    assert scale.smoothing_scale(16 * ref, 2.0, 3.1) == 3.0  # the pixel wins over the cap
    assert scale.smoothing_scale(1e9, np.inf, 0.0) == scale.MAX_SMOOTHING
    for value in np.linspace(0, 1, 57):
        s = scale.smoothing_scale(value, 7.0, 0.4)
        assert s == q * round(s / q)


def test_clean_mesh_seen_small_picks_the_pixel_scale():
    """A clean sphere drawn 20 x 15 px: a pixel spans more than its edges, and the chosen smoothing
    is the pixel's (PIXEL_SCALE px, in h, quantized), above what its noise and features ask for."""
    mesh = lines3d.Mesh(*meshes.sphere(1.0, 4))
    noise, feature = mesh.noise(45.0)
    h = mesh.mean_edge_length
    small = lines3d.Camera.fit(mesh, width=20, height=15)
    large = lines3d.Camera.fit(mesh, width=800, height=600)
    px = scale.pixel_length(small, mesh.vertices) / h
    unseen = scale.smoothing_scale(noise, feature, 0.0)  # what noise and features ask for
    expected = scale.QUANTUM * round(scale.PIXEL_SCALE * px / scale.QUANTUM)
    assert expected > unseen
    assert scale.auto_smoothing(mesh, small, 45.0) == expected
    px_large = scale.pixel_length(large, mesh.vertices) / h
    assert scale.PIXEL_SCALE * px_large < scale.QUANTUM / 2  # seen large, the pixel asks for nothing
    assert scale.auto_smoothing(mesh, large, 45.0) == unseen


def test_auto_smoothing_is_scale_invariant():
    V, F = meshes.torus()
    Vp, R = meshes.perturb(V, F, jitter=0.05, seed=2)
    got = []
    for s in (1e-3, 1.0, 1e3):
        mesh = lines3d.Mesh(Vp * s, F)
        cam = lines3d.Camera(eye=(0, 0, 4 * s), target=(0, 0, 0), up=(0, 1, 0), fov=30)
        got.append(scale.auto_smoothing(mesh, cam, 45.0))
    assert got[0] == got[1] == got[2]


def test_the_drawing_says_which_smoothing_it_used():
    mesh = lines3d.Mesh(*meshes.torus())
    cam = lines3d.Camera.fit(mesh, direction=(0.3, 0.4, 1))
    d = lines3d.extract(mesh, cam, lines=["ridges"])
    assert d.options["smoothing_auto"] is True
    assert d.options["smoothing"] == scale.auto_smoothing(mesh, cam, 45.0)
    assert d.metadata()["options"]["smoothing"] == d.options["smoothing"]
    fixed = lines3d.extract(mesh, cam, lines=["ridges"], smoothing=1.5)
    assert fixed.options["smoothing"] == 1.5 and fixed.options["smoothing_auto"] is False
    assert lines3d.extract(mesh, cam, lines=["ridges"], smoothing=" AUTO ").options["smoothing_auto"] is True


@pytest.mark.parametrize("value", ["automatic", "", -1, float("nan"), None])
def test_an_invalid_smoothing_is_an_option_error_naming_it(value):
    mesh = lines3d.Mesh(*meshes.sphere(1.0, 2))
    with pytest.raises(OptionError, match="smoothing"):
        lines3d.extract(mesh, lines3d.Camera.fit(mesh), smoothing=value)


def test_cli_takes_auto_or_a_width(tmp_path):
    from lines3d.cli import main

    assert main(["draw", "--example", "vase", "-o", str(tmp_path / "a.json"), "--lines", "ridges"]) in (0, None)
    assert main(["draw", "--example", "vase", "-o", str(tmp_path / "b.json"), "--lines", "ridges",
                 "--smoothing", "1.5"]) in (0, None)
    import json

    a = json.loads((tmp_path / "a.json").read_text())["options"]
    b = json.loads((tmp_path / "b.json").read_text())["options"]
    assert a["smoothing_auto"] is True and isinstance(a["smoothing"], float)
    assert b["smoothing"] == 1.5 and b["smoothing_auto"] is False


# --- the default on a clean scan --------------------------------------------------------------------
def _benchmark():
    path = os.path.join(os.path.dirname(__file__), "..", "benchmarks", "curvature_scale.py")
    spec = importlib.util.spec_from_file_location("curvature_scale", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bunny_keeps_the_strong_lines_at_the_default():
    """Stanford bunny, the CLI's default view: the default smoothing keeps >= 0.75 of the strong
    suggestive contours and ridges (top strength quartile at smoothing 0) within 2 px."""
    bench = _benchmark()
    mesh = lines3d.load(shared_mesh("stanford-bunny.obj"), cache=False)
    from lines3d.cli import DEFAULT_DIRECTION

    cam = lines3d.Camera.fit(mesh, direction=DEFAULT_DIRECTION, width=800, height=600)
    kinds = ["suggestive_contours", "ridges"]
    reference = lines3d.extract(mesh, cam, lines=kinds, smoothing=0.0)
    drawing = lines3d.extract(mesh, cam, lines=kinds)
    for kind in kinds:
        recall, precision, n = bench.scores(reference, drawing, kind)
        print(f"bunny {kind}: recall {recall:.3f} precision {precision:.3f} of {n:.0f} strong px, smoothing "
              f"{drawing.options['smoothing']:g}h")
        assert n > 500, "the bunny has strong lines to recover"
        assert recall >= 0.75, f"{kind}: recall {recall:.3f}"


def test_noise_comes_from_the_disk_cache_without_the_curvature(tmp_path):
    """A cached mesh in a new process (a new Mesh here) reads its two noise figures from the disk
    cache, without loading or computing the unsmoothed curvature they were measured from."""
    from lines3d import diskcache
    from lines3d.diskcache import DiskCache
    from lines3d.mesh import Curvature

    V, F = meshes.perturb(*meshes.torus(), jitter=0.05, seed=4)[0], meshes.torus()[1]
    first = lines3d.Mesh(V, F)
    first.use_cache(DiskCache(tmp_path))
    want = first.noise(45.0)
    diskcache.flush()
    again = lines3d.Mesh(V, F)
    again.use_cache(DiskCache(tmp_path))
    computed = Curvature.computed
    assert again.noise(45.0) == want
    assert Curvature.computed == computed
    assert not any(k[0] == "curvature" for k in again._cache if isinstance(k, tuple))
