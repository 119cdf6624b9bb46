"""lines3d.curvature against closed forms on jittered, rotated analytic meshes.

Ground truth comes from implicit surfaces f(p) = 0 with outward gradient g: the ambient
shape operator S = P H P / |g| (P the tangent projector, H the Hessian of f) gives
II(x, x) = x^T S x, and C(x, x, x) = d/dt x^T S(p + t x) x for unit tangent x (the
projected constant extension of x has zero covariant derivative at p), taken here by
central differences. The torus checks this against its closed form.
"""
import os
import subprocess
import sys

import numpy as np
import pytest

from meshes import ellipsoid, mean_edge_length, perturb, rotation, sphere, torus

from lines3d import curvature as cv
from lines3d.errors import MeshError, OptionError

# ---------------------------------------------------------------------------- analytic


class Ellipsoid:
    def __init__(self, a, b, c):
        self.D = np.array([a, b, c], float) ** -2.0

    def project(self, P):
        return P / np.sqrt((P * P * self.D).sum(1))[:, None]

    def grad_hess(self, P):
        H = np.broadcast_to(np.diag(2 * self.D), (len(P), 3, 3))
        return 2 * P * self.D, H


class Torus:
    def __init__(self, R, r):
        self.R, self.r = R, r

    def project(self, P):
        u = np.arctan2(P[:, 1], P[:, 0])
        c = self.R * np.stack([np.cos(u), np.sin(u), 0 * u], 1)
        d = P - c
        return c + self.r * d / np.linalg.norm(d, axis=1)[:, None]

    def grad_hess(self, P):
        x, y, z = P.T
        rho = np.hypot(x, y)
        q = rho - self.R
        g = np.stack([2 * q * x / rho, 2 * q * y / rho, 2 * z], 1)
        H = np.zeros((len(P), 3, 3))
        H[:, 0, 0] = 2 * x * x / rho**2 + 2 * q * y * y / rho**3
        H[:, 1, 1] = 2 * y * y / rho**2 + 2 * q * x * x / rho**3
        H[:, 0, 1] = H[:, 1, 0] = 2 * x * y / rho**2 - 2 * q * x * y / rho**3
        H[:, 2, 2] = 2
        return g, H

    def uv(self, P):
        u = np.arctan2(P[:, 1], P[:, 0])
        v = np.arctan2(P[:, 2], np.hypot(P[:, 0], P[:, 1]) - self.R)
        return u, v


def shape_operator(surface, P):
    """Ambient shape operators (n, 3, 3) and outward unit normals (n, 3)."""
    g, H = surface.grad_hess(P)
    gn = np.linalg.norm(g, axis=1)
    n = g / gn[:, None]
    Pr = np.eye(3) - n[:, :, None] * n[:, None, :]
    return Pr @ H @ Pr / gn[:, None, None], n


def analytic(surface, P):
    """Magnitude-ordered (k1, k2, e1, e2, n) of the surface at points P."""
    S, n = shape_operator(surface, P)
    w, U = np.linalg.eigh(S)
    drop = np.argmax(np.abs(np.einsum("nij,ni->nj", U, n)), axis=1)  # eigenvector along n
    keep = np.array([[j for j in range(3) if j != d] for d in drop])
    k = np.take_along_axis(w, keep, 1)
    e = np.take_along_axis(U, keep[:, None, :], 2)
    order = np.argsort(-np.abs(k), axis=1)
    k = np.take_along_axis(k, order, 1)
    e = np.take_along_axis(e, order[:, None, :], 2)
    return k[:, 0], k[:, 1], e[:, :, 0], e[:, :, 1], n


def analytic_cxxx(surface, P, x, eps=1e-5):
    """C(x, x, x) for unit tangent x, by central differences of x^T S x."""
    Sp, _ = shape_operator(surface, P + eps * x)
    Sm, _ = shape_operator(surface, P - eps * x)
    return (np.einsum("ni,nij,nj->n", x, Sp, x) - np.einsum("ni,nij,nj->n", x, Sm, x)) / (2 * eps)


def tangent_directions(n, count, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        t = rng.normal(size=n.shape)
        t -= (t * n).sum(1)[:, None] * n
        out.append(t / np.linalg.norm(t, axis=1)[:, None])
    return out


def on_surface_mesh(V, F, surface, jitter, seed):
    """Jitter by ``jitter`` h, project back onto the surface, rotate.

    Returns (V world, F, points on the surface before rotation, rotation R).
    """
    Vj, _ = perturb(V, F, jitter, seed, rotate=False)
    P = surface.project(Vj)
    R = rotation(seed)
    return P @ R.T, F, P, R


def vertex_normals(V, F):
    """Area-weighted vertex normals (winding-oriented), independent of libigl."""
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    N = np.zeros_like(V)
    for k in range(3):
        np.add.at(N, F[:, k], fn)
    return N / np.linalg.norm(N, axis=1)[:, None]


def estimate(V, F, N=None):
    N = vertex_normals(V, F) if N is None else N
    k1, k2, e1, e2 = cv.principal_curvature(V, F, N)
    C = cv.curvature_derivative(V, F, N, k1, k2, e1, e2)
    return N, k1, k2, e1, e2, C


def check_frames(N, e1, e2):
    assert np.allclose(np.linalg.norm(e1, axis=1), 1)
    assert np.allclose(np.linalg.norm(e2, axis=1), 1)
    assert np.abs((e1 * N).sum(1)).max() < 1e-9
    assert np.abs((e1 * e2).sum(1)).max() < 1e-9
    assert np.allclose(np.cross(e1, e2), N, atol=1e-9)


# ---------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def torus_case():
    surface = Torus(1.0, 0.4)
    V, F, P, R = on_surface_mesh(*torus(1.0, 0.4, 200, 80), surface, 0.05, seed=1)
    return surface, V, F, P, R, estimate(V, F)


@pytest.fixture(scope="module")
def ellipsoid_case():
    surface = Ellipsoid(1.0, 0.7, 0.45)
    V, F, P, R = on_surface_mesh(*ellipsoid(1.0, 0.7, 0.45, 5), surface, 0.05, seed=2)
    return surface, V, F, P, R, estimate(V, F)


# ---------------------------------------------------------------------------- tests


def test_corner_areas_exact():
    V = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [3, 0.5, 0], [5, 5, 5], [5, 5, 5]], float)
    F = np.array([[0, 1, 2], [0, 1, 3], [4, 5, 4]])
    ca = cv.corner_areas(V, F)
    # right isosceles triangle, area 2: the right-angle corner holds half (its Voronoi
    # region reaches the hypotenuse midpoint), the others a quarter each
    assert np.allclose(ca[0], [1.0, 0.5, 0.5])
    # obtuse at vertex 1 (angle > 90 deg), area 0.5: half there, quarters elsewhere
    assert np.allclose(ca[1], [0.125, 0.25, 0.125])
    assert np.all(ca[2] == 0)  # degenerate


def test_corner_areas_sum_to_face_areas():
    V, F = perturb(*ellipsoid(subdivisions=3), jitter=0.3, seed=4)[0], ellipsoid(subdivisions=3)[1]
    ca = cv.corner_areas(V, F)
    area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    assert np.allclose(ca.sum(1), area, rtol=1e-12)
    assert ca.min() > 0


def test_sphere():
    R = 2.0
    V0, F = sphere(R, 4)
    surface = Ellipsoid(R, R, R)
    V, F, _, _ = on_surface_mesh(V0, F, surface, 0.2, seed=3)
    N, k1, k2, e1, e2, C = estimate(V, F)
    check_frames(N, e1, e2)
    err = np.abs(np.concatenate([k1, k2]) * R - 1)
    print(f"sphere: |k R - 1| median {np.median(err):.2e} max {err.max():.2e}; |C| R^2 median "
          f"{np.median(np.abs(C)) * R * R:.2e} p99 {np.percentile(np.abs(C), 99) * R * R:.2e}")
    assert np.median(err) < 0.008 and err.max() < 0.03
    assert np.percentile(np.abs(C), 99) * R * R < 0.1


def frame_free(k1, k2, e1, e2, C, dirs):
    """Frame-independent values: II(x, x) and C(x, x, x) along fixed unit tangents."""
    return np.concatenate(
        [k1, k2] + [cv.dir_curvature(k1, k2, e1, e2, x) for x in dirs] + [cv.dir_derivative(C, e1, e2, x) for x in dirs]
    )


def test_sign_follows_given_normals_not_winding():
    V, F, _, _ = on_surface_mesh(*ellipsoid(1.0, 0.7, 0.45, 3), Ellipsoid(1.0, 0.7, 0.45), 0.2, seed=9)
    N = vertex_normals(V, F)
    dirs = tangent_directions(N, 2)
    ref = frame_free(*estimate(V, F, N)[1:], dirs)
    assert ref[: 2 * len(V)].min() > 0  # convex: positive against outward normals
    flipped = estimate(V, F[:, ::-1].copy(), N)
    check_frames(N, flipped[3], flipped[4])
    # libigl fits its normal in float32, hence the tolerance
    assert np.allclose(frame_free(*flipped[1:], dirs), ref, rtol=1e-5, atol=1e-5 * np.abs(ref).max())
    inward = estimate(V, F, -N)  # the same surface against inward normals is concave
    check_frames(-N, inward[3], inward[4])
    assert np.allclose(frame_free(*inward[1:], dirs), -ref, rtol=1e-5, atol=1e-5 * np.abs(ref).max())


def test_torus_curvature(torus_case):
    surface, V, F, P, R, (N, k1, k2, e1, e2, C) = torus_case
    check_frames(N, e1, e2)
    u, v = surface.uv(P)
    kv, ku = 1 / surface.r, np.cos(v) / (surface.R + surface.r * np.cos(v))
    assert np.all(np.abs(kv) >= np.abs(ku))  # magnitude order: the tube curvature is k1
    ev = np.stack([-np.sin(v) * np.cos(u), -np.sin(v) * np.sin(u), np.cos(v)], 1) @ R.T
    err1, err2 = np.abs(k1 - kv) / kv, np.abs(k2 - ku) / np.abs(ku).mean()
    align = np.abs((e1 * ev).sum(1))
    print(f"torus: k1 median rel err {np.median(err1):.2e}, k2 {np.median(err2):.2e} "
          f"(of mean |k_u|), |e1 . e_v| median {np.median(align):.5f} p5 {np.percentile(align, 5):.4f}")
    assert np.median(err1) < 0.01 and np.median(err2) < 0.01
    assert np.median(align) > 0.999 and np.percentile(align, 5) > 0.98
    # inner side is saddle-shaped: k2 < 0 there, as k_u
    inner = np.cos(v) < -0.3
    assert np.all(k2[inner] < 0) and np.all(k1 > 0)


def test_torus_curvature_rough():
    """Off-surface (3-D) jitter of 0.02 h: noise, amplified by 1 / h^2, but no breakdown."""
    surface = Torus(1.0, 0.4)
    V0, F = torus(1.0, 0.4, 200, 80)
    V, R = perturb(V0, F, 0.02, seed=5)
    N, k1, k2, e1, e2, C = estimate(V, F)
    u, v = surface.uv(V0)
    kv, ku = 1 / surface.r, np.cos(v) / (surface.R + surface.r * np.cos(v))
    err1, err2 = np.abs(k1 - kv) / kv, np.abs(k2 - ku) / np.abs(ku).mean()
    print(f"rough torus (0.02 h off-surface jitter): k1 median rel err {np.median(err1):.3f}, k2 {np.median(err2):.3f}")
    assert np.median(err1) < 0.1 and np.median(err2) < 0.3


def test_analytic_derivative_matches_torus_closed_form():
    """The numerical ground truth of C used below against the torus closed form."""
    surface = Torus(1.0, 0.4)
    P, _ = torus(1.0, 0.4, 30, 20)
    u, v = surface.uv(P)
    eu = np.stack([-np.sin(u), np.cos(u), 0 * u], 1)
    ev = np.stack([-np.sin(v) * np.cos(u), -np.sin(v) * np.sin(u), np.cos(v)], 1)
    Cuuv = -surface.R * np.sin(v) / (surface.r * (surface.R + surface.r * np.cos(v)) ** 2)
    for a, b in [(1, 0), (0, 1), (0.6, 0.8), (-0.28, 0.96)]:
        x = a * eu + b * ev
        assert np.allclose(analytic_cxxx(surface, P, x), 3 * a * a * b * Cuuv, atol=1e-6)


def derivative_errors(surface, P, R, N, e1, e2, C, count=4):
    _, _, _, _, n = analytic(surface, P)
    errs, ref = [], []
    for x in tangent_directions(n, count):
        errs.append(cv.dir_derivative(C, e1, e2, x @ R.T) - analytic_cxxx(surface, P, x))
        ref.append(analytic_cxxx(surface, P, x))
    return np.abs(np.concatenate(errs)), np.abs(np.concatenate(ref)).max()


def test_torus_derivative(torus_case):
    surface, V, F, P, R, (N, k1, k2, e1, e2, C) = torus_case
    u, v = surface.uv(P)
    eu = np.stack([-np.sin(u), np.cos(u), 0 * u], 1) @ R.T
    ev = np.stack([-np.sin(v) * np.cos(u), -np.sin(v) * np.sin(u), np.cos(v)], 1) @ R.T
    Cuuv = -surface.R * np.sin(v) / (surface.r * (surface.R + surface.r * np.cos(v)) ** 2)
    scale = np.abs(Cuuv).max()
    for name, x, exact in [("e_u", eu, 0 * v), ("e_v", ev, 0 * v), ("(e_u+e_v)/rt2", (eu + ev) / 2**0.5, 3 * Cuuv / 2**1.5)]:
        err = np.abs(cv.dir_derivative(C, e1, e2, x) - exact) / scale
        print(f"torus C({name}^3): median err {np.median(err):.2e} p95 {np.percentile(err, 95):.2e} of max|C| {scale:.2f}")
        assert np.median(err) < 0.01 and np.percentile(err, 95) < 0.06
    err, scale = derivative_errors(surface, P, R, N, e1, e2, C)
    print(f"torus C(x,x,x), random x: median err {np.median(err) / scale:.2e} p95 {np.percentile(err, 95) / scale:.2e}")
    assert np.median(err) / scale < 0.01


@pytest.mark.parametrize("name", ["torus", "ellipsoid"])
def test_derivative_from_exact_curvature(name):
    """The estimator alone: exact II and normals at the vertices of a 0.2 h jittered mesh."""
    surface, mesh = {"torus": (Torus(1.0, 0.4), torus(1.0, 0.4, 200, 80)),
                     "ellipsoid": (Ellipsoid(1.0, 0.7, 0.45), ellipsoid(1.0, 0.7, 0.45, 5))}[name]
    V, F, P, R = on_surface_mesh(*mesh, surface, 0.2, seed=3)
    k1, k2, e1, _, n = analytic(surface, P)
    N, e1 = n @ R.T, e1 @ R.T
    e2 = np.cross(N, e1)
    C = cv.curvature_derivative(V, F, N, k1, k2, e1, e2)
    err, scale = derivative_errors(surface, P, R, N, e1, e2, C)
    print(f"{name} C from exact II: median err {np.median(err) / scale:.2e} p95 {np.percentile(err, 95) / scale:.2e} "
          f"of max|C| {scale:.1f}")
    assert np.median(err) / scale < 0.005 and np.percentile(err, 95) / scale < 0.025
    # the left-handed frame (e1, -e2) describes the same tensor
    C_left = cv.curvature_derivative(V, F, N, k1, k2, e1, -e2)
    x = tangent_directions(N, 1)[0]
    assert np.allclose(cv.dir_derivative(C_left, e1, -e2, x), cv.dir_derivative(C, e1, e2, x))


def test_ellipsoid_curvature_and_derivative(ellipsoid_case):
    surface, V, F, P, R, (N, k1, k2, e1, e2, C) = ellipsoid_case
    check_frames(N, e1, e2)
    a1, a2, f1, _, _ = analytic(surface, P)
    err = np.abs(np.concatenate([k1 - a1, k2 - a2])) / np.abs(a1).mean()
    align = np.abs((e1 * (f1 @ R.T)).sum(1))
    umbilic_free = np.abs(a1 - a2) > 0.2 * np.abs(a1)
    print(f"ellipsoid: k median rel err {np.median(err):.2e}, |e1 . e1*| median "
          f"{np.median(align[umbilic_free]):.4f} away from umbilics")
    assert np.median(err) < 0.005
    assert np.median(align[umbilic_free]) > 0.995
    err, scale = derivative_errors(surface, P, R, N, e1, e2, C)
    print(f"ellipsoid C(x,x,x): median err {np.median(err) / scale:.2e} p95 {np.percentile(err, 95) / scale:.2e} "
          f"of max|C| {scale:.1f}")
    assert np.median(err) / scale < 0.01 and np.percentile(err, 95) / scale < 0.05


def test_smoothing_noisy_ellipsoid():
    surface = Ellipsoid(1.0, 0.7, 0.45)
    V0, F = ellipsoid(1.0, 0.7, 0.45, 5)
    h = mean_edge_length(V0, F)
    a1, _, _, _, n = analytic(surface, V0)
    dirs = tangent_directions(n, 3, seed=7)
    exact_C = [analytic_cxxx(surface, V0, x) for x in dirs]
    result = {}
    for label, jitter in [("clean", 0.0), ("noisy", 0.2)]:
        V, R = perturb(V0, F, jitter, seed=6)
        N, k1, k2, e1, e2, C = estimate(V, F)
        for sigma, refit in [(0.0, False), (2.0, False), (2.0, True)]:
            s1, s2, g1, g2, SC = cv.smooth_curvature(V, F, N, k1, k2, e1, e2, C, sigma * h, refit=refit)
            if sigma:
                check_frames(N, g1, g2)
            ek = np.median(np.abs(s1 - a1))
            eC = np.median(np.abs(np.concatenate([cv.dir_derivative(SC, g1, g2, x @ R.T) - c for x, c in zip(dirs, exact_C)])))
            result[label, sigma, refit] = ek, eC
            print(f"ellipsoid {label}, sigma {sigma} h{', refit' if refit else ''}: median |k1 err| {ek:.4f}, "
                  f"median |C(x,x,x) err| {eC:.3f}")
    (k_raw, C_raw), (k_smooth, C_smooth) = result["noisy", 0.0, False], result["noisy", 2.0, False]
    assert k_raw / k_smooth > 10 and C_raw / C_smooth > 10
    assert result["noisy", 2.0, True][1] < 0.5 * C_smooth
    k_bias, C_bias = result["clean", 2.0, False]
    assert k_bias < 0.01 * np.abs(a1).mean()  # < 1 % of a typical |k1|
    assert C_bias < 0.05  # max |C| is 16 here


def test_smoothing_options():
    V, F = sphere(1.0, 3)
    N, k1, k2, e1, e2, C = estimate(V, F)
    out = cv.smooth_curvature(V, F, N, k1, k2, e1, e2, C, 0.0)
    for a, b in zip(out, (k1, k2, e1, e2, C)):
        assert np.array_equal(a, b) and a is not b
    with pytest.raises(OptionError):
        cv.smooth_curvature(V, F, N, k1, k2, e1, e2, C, -1.0)
    h = mean_edge_length(V, F)
    a = cv.smooth_curvature(V, F, N, k1, k2, e1, e2, C, 1.5 * h)
    b = cv.smooth_curvature(V, F, N, k1, k2, e1, e2, C, 1.5 * h)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)  # deterministic
    k = np.concatenate([k1, k2]).mean()  # an umbilic sphere stays one
    assert np.allclose(a[0], k, rtol=0.01) and np.allclose(a[1], k, rtol=0.01)


@pytest.mark.parametrize("s", [1e-3, 1e3])
def test_scale_invariance(s):
    V, F = perturb(*ellipsoid(1.0, 0.7, 0.45, 3), jitter=0.1, seed=8)[0], ellipsoid(subdivisions=3)[1]
    dirs = tangent_directions(vertex_normals(V, F), 2)
    N, k1, k2, e1, e2, C = estimate(V, F)
    Ns, s1, s2, f1, f2, Cs = estimate(s * V, F)
    # scaled by 1/s (curvatures) and 1/s^2 (C): multiply back per block
    unscale = np.repeat([s] * (2 + len(dirs)) + [s * s] * len(dirs), len(V))
    ref = frame_free(k1, k2, e1, e2, C, dirs)
    assert np.allclose(frame_free(s1, s2, f1, f2, Cs, dirs) * unscale, ref, rtol=1e-6, atol=1e-7 * np.abs(ref).max())
    fs = cv.feature_size(V, k1, k2)
    assert cv.feature_size(s * V, k1 / s, k2 / s) == pytest.approx(s * fs, rel=1e-9)
    assert cv.feature_size(s * V, s1, s2) == pytest.approx(s * fs, rel=1e-6)
    h = mean_edge_length(V, F)
    a = frame_free(*cv.smooth_curvature(V, F, N, k1, k2, e1, e2, C, 2 * h), dirs)
    b = frame_free(*cv.smooth_curvature(s * V, F, N, k1 / s, k2 / s, e1, e2, C / s**2, 2 * h * s), dirs)
    assert np.allclose(b * unscale, a, rtol=1e-5, atol=1e-5 * np.abs(a).max())  # float32 diffusion


def test_feature_size():
    V, F = sphere(2.0, 3)
    k = np.full(len(V), 0.5)
    assert cv.feature_size(V, k, k) == pytest.approx(min(0.01 / 0.5, 0.05 * 2.0))
    assert cv.feature_size(V, 0 * k, 0 * k) == pytest.approx(0.05 * 2.0, rel=1e-3)  # flat: bounding-sphere radius
    big = np.random.default_rng(0).normal(size=(50_000, 3))
    kk = np.abs(np.random.default_rng(1).normal(size=50_000)) + 100
    fs = cv.feature_size(big, kk, kk)
    assert fs == cv.feature_size(big, kk, kk)  # deterministic sample
    assert 0.01 / 103 < fs < 0.01 / 100


def test_bad_vertices_are_filled():
    V, F = sphere(1.0, 3)
    n = len(V)
    V = np.vstack([V, [[3.0, 0, 0]], [[2.0, 2, 2]] * 3, [[0, 3.0, 0], [0, 3.5, 0], [0, 3.0, 0.5]]])
    V[F[0, 1]] = V[F[0, 0]]  # collapse an edge in place: two zero-area faces
    F = np.vstack([F, F[:1], [[n + 1, n + 2, n + 3]], [[n + 4, n + 5, n + 6]], [[F[5, 0], F[5, 1], F[5, 1]]]])
    import igl

    N = igl.per_vertex_normals(V, F)  # NaN for the unreferenced and degenerate vertices
    assert not np.isfinite(N).all()
    N, k1, k2, e1, e2, C = estimate(V, F, N)
    S = cv.smooth_curvature(V, F, N, k1, k2, e1, e2, C, 0.2)
    for a in (k1, k2, e1, e2, C) + S:
        assert np.isfinite(a).all()
    assert np.allclose(np.linalg.norm(e1, axis=1), 1)
    assert k1[n] == 0 and k2[n] == 0  # unreferenced vertex
    assert np.all(np.abs(k1[:n] - 1) < 0.2)  # filled from the neighbours


def test_directional_helpers():
    rng = np.random.default_rng(0)
    e1 = np.tile([1.0, 0, 0], (5, 1))
    e2 = np.tile([0, 1.0, 0], (5, 1))
    k1, k2 = rng.normal(size=5), rng.normal(size=5)
    t = rng.uniform(0, 2 * np.pi, 5)
    x = np.stack([np.cos(t), np.sin(t), rng.normal(size=5)], 1) * 3  # any length, normal part ignored
    assert np.allclose(cv.dir_curvature(k1, k2, e1, e2, x), k1 * np.cos(t) ** 2 + k2 * np.sin(t) ** 2)
    assert np.all(cv.dir_curvature(k1, k2, e1, e2, np.tile([0, 0, 1.0], (5, 1))) == 0)
    C = rng.normal(size=(5, 4))
    a, b = np.cos(t), np.sin(t)
    cubic = C[:, 0] * a**3 + 3 * C[:, 1] * a * a * b + 3 * C[:, 2] * a * b * b + C[:, 3] * b**3
    assert np.allclose(cv.dir_derivative(C, e1, e2, x), 27 * cubic)  # not normalized: |x|^3


def test_validation():
    V, F = sphere(1.0, 1)
    with pytest.raises(MeshError, match="faces"):
        cv.corner_areas(V, F.astype(float))
    with pytest.raises(MeshError, match="vertices"):
        cv.corner_areas(V[:, :2], F)
    with pytest.raises(MeshError, match="indices"):
        cv.corner_areas(V, F + len(V))
    with pytest.raises(MeshError, match="normals"):
        cv.principal_curvature(V, F, V[:-1])


def test_import_is_light():
    code = "import sys, lines3d.curvature; print(sorted({'igl', 'trimesh', 'scipy'} & set(sys.modules)))"
    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "[]"


# ---------------------------------------------------------------------------- libigl input
# All but the last two crash raw igl.principal_curvature (libigl 2.6.3: a segfault in 3 of 3 runs of
# 30 calls): a vertex with an exactly zero area-weighted normal in a 2-ring of >= 6 vertices. The last
# two (vertices libigl leaves out or reports bad) test the compaction and the filling.
_LIBIGL_CRASHES = """
import numpy as np
x, y = np.meshgrid(np.arange(6.0), np.arange(6.0))
grid = np.stack([x.ravel(), y.ravel(), 0 * x.ravel()], 1)
a = (np.arange(5)[:, None] * 6 + np.arange(5)[None, :]).ravel()
quads = np.concatenate([np.stack([a, a + 1, a + 7], 1), np.stack([a, a + 7, a + 6], 1)])
flipped = quads.copy()
flipped[::2] = flipped[::2, ::-1]
t = (1 + 5 ** 0.5) / 2
ico = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]])
icof = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
                 [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
                 [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
CASES = {
    "axis-aligned flat soup": ([[1, 3, 15], [-8, 3, 6], [19, 3, 15], [-17, 3, -12], [10, 3, 6], [1, 3, 6],
                                [10, 3, -21]], [[3, 0, 4], [5, 1, 2], [6, 0, 1]]),
    "flat grid wound both ways": (grid, flipped),
    "all vertices coincide": (np.zeros((6, 3)), [[0, 1, 2], [3, 4, 5], [0, 2, 4]]),
    "collinear faces only": ([[i, 2 * i, 0] for i in range(6)], [[0, 1, 2], [2, 3, 4], [1, 3, 5], [0, 4, 5]]),
    "size 1e200": (ico * 1e200, icof),
    "size 1e-200": (ico * 1e-200, icof),
    "flat grid and its reversed copy": (grid, np.vstack([quads, quads[:, ::-1]])),
    "isolated vertex and a lone triangle": (np.vstack([ico, [[5, 5, 5]], np.eye(3) * 3 + 4]),
                                            np.vstack([icof, [[13, 14, 15]]])),
    "one triangle": (np.eye(3), [[0, 1, 2]]),
}
"""


def test_libigl_inputs_that_crash_it_are_sanitized():
    """The public principal_curvature only hands libigl the sanitized copy: the inputs that crash
    raw libigl run 20 times each (10 with +z, 10 with all-over-the-place normals), in a subprocess
    so a regression kills it and not the session; the results are finite, the frames unit."""
    code = _LIBIGL_CRASHES + """
import lines3d.curvature as cv
for name, (V, F) in CASES.items():
    V, F = np.asarray(V, float), np.asarray(F)
    rng = np.random.default_rng(0)
    for N in (np.tile([0, 0, 1.0], (len(V), 1)), rng.integers(-1, 2, V.shape).astype(float)):
        for _ in range(10):
            out = cv.principal_curvature(V, F, N)
        assert all(np.isfinite(a).all() for a in out), name
        assert np.allclose(np.linalg.norm(out[2], axis=1), 1), name
print("ok")
"""
    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "ok", (r.returncode, r.stderr[-800:])


def test_libigl_input_has_no_zero_normal_and_follows_the_given_normals():
    ns = {}
    exec(_LIBIGL_CRASHES, ns)
    for name, (V, F) in ns["CASES"].items():
        V, F = np.asarray(V, float), np.asarray(F)
        N = np.tile([0, 0, 1.0], (len(V), 1))
        U, G, M, idx, size = cv.libigl_input(V, F, N)
        if not len(G):
            assert name in ("all vertices coincide", "collinear faces only"), name
            continue
        c = np.cross(U[G[:, 1]] - U[G[:, 0]], U[G[:, 2]] - U[G[:, 0]])
        acc = np.zeros_like(U)
        for k in range(3):
            np.add.at(acc, G[:, k], c)
        assert np.linalg.norm(acc, axis=1).min() > 1e-3 * np.linalg.norm(c, axis=1).max(), name
        assert np.all(np.einsum("ij,ij->i", c, M[G].sum(1)) >= -1e-9 * np.linalg.norm(c, axis=1)), name  # like N
        assert set(np.unique(G)) == set(range(len(U))), name  # compact
        assert np.allclose(np.linalg.norm(U.max(0) - U.min(0)), 1.0, atol=0.8), name  # unit size, turned
        back, X = U @ cv._TURN, V[idx] / size
        assert np.allclose(back - back.mean(0), X - X.mean(0), rtol=0, atol=1e-12), name
    # a flat grid wound both ways: every face is kept and turned to face +z (no fold left)
    U, G, M, idx, size = cv.libigl_input(ns["grid"], ns["flipped"], np.tile([0, 0, 1.0], (36, 1)))
    assert len(G) == 50 and len(U) == 36


def test_flat_grid_wound_both_ways_is_flat():
    """Re-wound to agree with N, libigl sees a plain flat grid: zero curvature everywhere."""
    ns = {}
    exec(_LIBIGL_CRASHES, ns)
    k1, k2, e1, e2 = cv.principal_curvature(ns["grid"], ns["flipped"], np.tile([0, 0, 1.0], (36, 1)))
    assert np.abs(k1).max() < 1e-9 and np.abs(k2).max() < 1e-9
    assert np.abs(e1[:, 2]).max() < 1e-12


def test_kernels_use_numpy_error_model():
    """x / 0 in a kernel gives inf or nan (then caught by isfinite tests), never ZeroDivisionError."""
    V = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]])
    C = cv.curvature_derivative(V, np.array([[0, 1, 2]]), np.tile([0, 0, 1.0], (3, 1)), np.ones(3), np.zeros(3),
                                np.tile([1, 0, 0.0], (3, 1)), np.tile([0, 1, 0.0], (3, 1)), corner_areas=np.ones((1, 3)))
    assert np.all(C == 0)  # the collinear face's fit divides by zero: no weight, no exception
