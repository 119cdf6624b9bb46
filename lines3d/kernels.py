"""Scalar per-view kernels numpy cannot vectorize well, compiled with numba on first use.

Until :func:`compiled` runs, the kernels are plain Python; it replaces each module
global by its numba compilation (disk-cached, ``cache=True``), so importing this
module does not import numba.
"""
import threading

import numpy as np

_NAMES = ("_walk", "_vertex_gradient", "_extrema", "_faces_where", "_view_curvature")
_COMPILED = False
_LOCK = threading.Lock()


def compiled():
    """Compile (or load from the disk cache) the kernels; returns this module's namespace."""
    global _COMPILED
    with _LOCK:
        if not _COMPILED:
            from numba import njit

            g = globals()
            for name in _NAMES:
                g[name] = njit(cache=True)(g[name])
            _COMPILED = True
    return globals()


def _walk(partner, s):
    """Follow segment-end partner links: open paths first, then the remaining loops.

    partner : (2 s,) int, the end joined to each end, -1 at a path end.
    Returns (order (s,) entry end of each segment in walk order, starts (p + 1,), closed (p,)).
    """
    visited = np.zeros(s, np.bool_)
    order = np.empty(s, np.int64)
    starts = np.empty(s + 1, np.int64)
    closed = np.empty(s, np.bool_)
    paths = 0
    k = 0
    for loops in range(2):
        for e0 in range(2 * s):
            if loops == 0 and partner[e0] >= 0:
                continue
            if loops == 1 and (e0 & 1) == 1:
                continue
            if visited[e0 >> 1]:
                continue
            starts[paths] = k
            closed[paths] = loops == 1
            paths += 1
            e = e0
            while True:
                visited[e >> 1] = True
                order[k] = e
                k += 1
                nxt = partner[e ^ 1]
                if nxt < 0 or visited[nxt >> 1]:
                    break
                e = nxt
    starts[paths] = k
    return order, starts[:paths + 1].copy(), closed[:paths].copy()


def _vertex_gradient(V, F, f, out):
    """Area-weighted mean over each vertex's faces of the face gradient of f (linear per face)."""
    n = V.shape[0]
    wsum = np.zeros(n)
    for i in range(n):
        out[i, 0] = 0.0
        out[i, 1] = 0.0
        out[i, 2] = 0.0
    for t in range(F.shape[0]):
        a, b, c = F[t, 0], F[t, 1], F[t, 2]
        ux, uy, uz = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2]
        vx, vy, vz = V[c, 0] - V[a, 0], V[c, 1] - V[a, 1], V[c, 2] - V[a, 2]
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx  # normal * 2 area
        a2 = nx * nx + ny * ny + nz * nz
        if not a2 > 0.0:
            continue
        # grad f = (df_b (n x (a - c)) + df_c (n x (b - a))) / |n|^2 with df relative to a
        db, dc = f[b] - f[a], f[c] - f[a]
        px, py, pz = -vx, -vy, -vz  # a - c
        gx = db * (ny * pz - nz * py) + dc * (ny * uz - nz * uy)
        gy = db * (nz * px - nx * pz) + dc * (nz * ux - nx * uz)
        gz = db * (nx * py - ny * px) + dc * (nx * uy - ny * ux)
        w = np.sqrt(a2)
        s = w / a2
        for v in (a, b, c):
            out[v, 0] += gx * s
            out[v, 1] += gy * s
            out[v, 2] += gz * s
            wsum[v] += w
    for i in range(n):
        if wsum[i] > 0:
            out[i, 0] /= wsum[i]
            out[i, 1] /= wsum[i]
            out[i, 2] /= wsum[i]


def _extrema(V, F, FE, T, slope, A, faces, out_pts, out_keys, out_face, out_attr):
    """Maxima crossings on the sides of ``faces`` (see isolines.extrema_crossings); returns the count.

    A : (n, a) per-vertex attributes to interpolate. Outputs must hold 3 * len(faces) segments.
    """
    s = 0
    na = A.shape[1]
    px = np.empty((3, 3))
    pa = np.empty((3, na))
    hit = np.empty(3, np.bool_)
    for t in faces:
        count = 0
        for k in range(3):
            i, j = F[t, k], F[t, (k + 1) % 3]
            if i > j:
                i, j = j, i
            d0, d1, d2 = V[j, 0] - V[i, 0], V[j, 1] - V[i, 1], V[j, 2] - V[i, 2]
            ti = T[i, 0] * d0 + T[i, 1] * d1 + T[i, 2] * d2
            tj = T[j, 0] * d0 + T[j, 1] * d1 + T[j, 2] * d2
            dot = T[i, 0] * T[j, 0] + T[i, 1] * T[j, 1] + T[i, 2] * T[j, 2]
            hit[k] = dot <= 0.0 and not (ti < 0.0 and tj > 0.0)
            if hit[k]:
                count += 1
                ni, nj = abs(slope[i]), abs(slope[j])
                lam = ni / (ni + nj) if ni + nj > 0 else 0.5
                px[k, 0] = V[i, 0] + lam * d0
                px[k, 1] = V[i, 1] + lam * d1
                px[k, 2] = V[i, 2] + lam * d2
                for c in range(na):
                    pa[k, c] = A[i, c] + lam * (A[j, c] - A[i, c])
        if count == 2:
            q = 0
            for k in range(3):
                if hit[k]:
                    for c in range(3):
                        out_pts[s, q, c] = px[k, c]
                    for c in range(na):
                        out_attr[s, q, c] = pa[k, c]
                    out_keys[s, q] = FE[t, k]
                    q += 1
            out_face[s] = t
            s += 1
        elif count == 3:
            for k in range(3):
                for c in range(3):
                    out_pts[s, 0, c] = px[k, c]
                    out_pts[s, 1, c] = (px[0, c] + px[1, c] + px[2, c]) / 3.0
                for c in range(na):
                    out_attr[s, 0, c] = pa[k, c]
                    out_attr[s, 1, c] = (pa[0, c] + pa[1, c] + pa[2, c]) / 3.0
                out_keys[s, 0] = FE[t, k]
                out_keys[s, 1] = -1
                out_face[s] = t
                s += 1
    return s


def _faces_where(F, f, g, need_all_positive, out):
    """Candidate faces, in one pass: out[t] is True where

    - f changes sign over face t (f >= 0 counts as positive), or, with
      ``need_all_positive``, f > 0 at all three corners; and
    - g > 0 at one corner at least (g of length 0: no test).
    """
    test = g.shape[0] > 0
    for t in range(F.shape[0]):
        a, b, c = F[t, 0], F[t, 1], F[t, 2]
        if need_all_positive:
            ok = f[a] > 0 and f[b] > 0 and f[c] > 0
        else:
            pa, pb, pc = f[a] >= 0, f[b] >= 0, f[c] >= 0
            ok = not (pa == pb and pb == pc)
        if ok and test:
            ok = g[a] > 0 or g[b] > 0 or g[c] > 0
        out[t] = ok


def _view_curvature(k1, k2, e1, e2, u, w2, ndotv, q1, t1, stretch):
    """Judd et al. 2007 per vertex: q1 = largest singular value of Q = S P^-1, the unit surface
    direction t1 of P^-1 s1 (s1 its right singular vector) and the stretch |P^-1 s1|.

    In the principal frame with unit tangent view w = (wu, wv): P^-1 = I + (sec - 1) w w^T.
    """
    for i in range(k1.shape[0]):
        s = np.sqrt(u[i] * u[i] + w2[i] * w2[i])
        if s > 1e-12:
            wu, wv = u[i] / s, w2[i] / s
        else:
            wu, wv = 1.0, 0.0
        g = 1.0 / max(abs(ndotv[i]), 1e-3) - 1.0
        q11, q12 = k1[i] * (1 + g * wu * wu), k1[i] * g * wu * wv
        q21, q22 = k2[i] * g * wu * wv, k2[i] * (1 + g * wv * wv)
        a, b, d = q11 * q11 + q21 * q21, q11 * q12 + q21 * q22, q12 * q12 + q22 * q22
        half = 0.5 * (a - d)
        lam = 0.5 * (a + d) + np.sqrt(half * half + b * b)
        x1, y1, x2, y2 = b, lam - a, lam - d, b  # eigenvector of [[a, b], [b, d]], better row
        if x1 * x1 + y1 * y1 >= x2 * x2 + y2 * y2:
            sx, sy = x1, y1
        else:
            sx, sy = x2, y2
        nrm = np.sqrt(sx * sx + sy * sy)
        if nrm > 0:
            sx, sy = sx / nrm, sy / nrm
        else:
            sx, sy = 1.0, 0.0
        ws = sx * wu + sy * wv
        px, py = sx + g * ws * wu, sy + g * ws * wv
        st = np.sqrt(px * px + py * py)
        q1[i] = np.sqrt(lam)
        stretch[i] = st
        for c in range(3):
            t1[i, c] = (px * e1[i, c] + py * e2[i, c]) / st
