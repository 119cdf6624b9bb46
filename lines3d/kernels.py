"""Scalar per-view kernels numpy cannot vectorize well, compiled with numba on first use.

Until :func:`compiled` runs, the kernels are plain Python; it replaces each module
global by its numba compilation (disk-cached, see :mod:`lines3d._jit`), so importing this
module does not import numba. Kernels over vertices or faces run in parallel (``prange``); each
iteration writes only its own outputs, so results do not depend on the number of threads.
"""
import numpy as np

from ._jit import compile_kernels

_NAMES = ("_lengths", "_pair_ends", "_walk", "_run_end", "_run_bounds", "_runs_count", "_runs_fill", "_clip",
          "_fill_short_runs",
          "_zero_segments", "_extrema_edge", "_extrema_count", "_extrema", "_faces_where", "_frame_fields",
          "_sc_fields", "_view_curvature", "_face_gradients", "_directional_gradient", "_densify_count",
          "_densify", "_project_points")
_PARALLEL = ("_zero_segments", "_project_points", "_extrema_count", "_extrema", "_faces_where", "_frame_fields", "_sc_fields",
             "_view_curvature", "_face_gradients", "_directional_gradient", "_densify_count", "_densify")
_INLINE = ("_extrema_edge", "_clip", "_run_end", "_run_bounds")
prange = range  # numba's prange once compiled


def compiled():
    """Compile (or load from the disk cache) the kernels; returns this module's namespace."""
    return compile_kernels(globals(), _NAMES, parallel=_PARALLEL, inline=_INLINE)


def _lengths(P, offsets, out):
    """out[p] = length of polyline p: the sum of |P[i + 1] - P[i]| over its points (P : (N, d))."""
    for p in range(out.shape[0]):
        total = 0.0
        for i in range(offsets[p], offsets[p + 1] - 1):
            d2 = 0.0
            for c in range(P.shape[1]):
                d = P[i + 1, c] - P[i, c]
                d2 += d * d
            total += np.sqrt(d2)
        out[p] = total


def _pair_ends(keys, table, partner):
    """partner[e] = the other end with end e's key when exactly two ends share it, else -1.

    keys : (s, 2) int, end e = 2 i + side of segment i; a key < 0 and the ends of a segment whose two
    keys are equal count as free. table : (K,) int, K > every key, all -1; it is all -1 again on return.
    """
    s = keys.shape[0]
    for i in range(s):
        a, b = keys[i, 0], keys[i, 1]
        free = a == b
        for side in range(2):
            e = 2 * i + side
            partner[e] = -1
            k = keys[i, side]
            if free or k < 0:
                continue
            t = table[k]
            if t == -1:  # first end with this key
                table[k] = e
            elif t >= 0:  # second: pair them; table now says "two, the second is e"
                partner[e], partner[t] = t, e
                table[k] = -2 - e
            else:  # third or later: a junction, where no end is joined
                j = -2 - t
                if partner[j] >= 0:
                    partner[partner[j]] = -1
                    partner[j] = -1
    for i in range(s):
        for side in range(2):
            k = keys[i, side]
            if k >= 0:
                table[k] = -1


def _run_end(label, i, e):
    """The end (exclusive) of the run of equal labels that starts at i, within [i, e)."""
    j = i + 1
    while j < e and label[j] == label[i]:
        j += 1
    return j


def _run_bounds(label, s, e):
    """(number of runs, end of the first, start of the last) of the labels in [s, e), s < e."""
    runs, first_end, last = 0, e, s
    i = s
    while i < e:
        j = _run_end(label, i, e)
        if i == s:
            first_end = j
        runs, last = runs + 1, i
        i = j
    return runs, first_end, last


def _runs_count(offsets, closed, label, min_run, out):
    """Count the pieces of :func:`lines3d.strokes.split_runs`; out = (pieces, points).

    First flips, in place in ``label`` (N,) bool, twice over, every run shorter than ``min_run``
    points that has a run of its polyline on both sides (all runs of one pass judged on the labels
    the pass started with).
    """
    pieces, points = 0, 0
    for p in range(offsets.shape[0] - 1):
        s, e = offsets[p], offsets[p + 1]
        if e <= s:
            continue
        for _ in range(2):
            i = s
            while i < e:
                j = _run_end(label, i, e)
                if i > s and j < e and j - i < min_run:
                    for k in range(i, j):
                        label[k] = not label[k]
                i = j
        runs, _, last = _run_bounds(label, s, e)
        if runs == 1:
            pieces, points = pieces + 1, points + e - s
        else:
            join = closed[p] and label[s] == label[last]
            pieces += runs - 1 if join else runs
            points += e - s + runs - 1 - (1 if join else 0)
    out[0], out[1] = pieces, points


def _runs_fill(offsets, closed, label, take, out_offsets, out_label, out_closed):
    """Fill the pieces counted by :func:`_runs_count` (same ``label``, flipped already): the points
    ``take`` of each, their ``out_offsets``, label and closed flag."""
    q, k = 0, 0
    for p in range(offsets.shape[0] - 1):
        s, e = offsets[p], offsets[p + 1]
        if e <= s:
            continue
        runs, first_end, last = _run_bounds(label, s, e)
        if runs == 1:  # the polyline as it is
            out_offsets[q], out_label[q], out_closed[q] = k, label[s], closed[p]
            for t in range(s, e):
                take[k] = t
                k += 1
            q += 1
            continue
        join = closed[p] and label[s] == label[last]
        i = first_end if join else s  # a joined loop's first run goes at the end of its last run
        while i < e:
            j = _run_end(label, i, e)
            out_offsets[q], out_label[q], out_closed[q] = k, label[i], False
            for t in range(i, min(j + 1, e)):  # to the first point of the next run
                take[k] = t
                k += 1
            if j == e and join:
                for t in range(s + 1, first_end + 1):
                    take[k] = t
                    k += 1
            q += 1
            i = j
    out_offsets[q] = k


def _fill_short_runs(offsets, closed, pixels, label, max_length):
    """Set True, in place in ``label`` (N,) bool, every run of False shorter than ``max_length``
    (the length of the pixels (N, 2) it spans, from the last True point before it to the first one
    after it) that has True points on both sides; in a loop (``closed``, its last point repeating
    its first) a run may wrap around the start. Polylines without a True point are left alone."""
    for p in range(offsets.shape[0] - 1):
        s, e = offsets[p], offsets[p + 1]
        n = e - s
        if n < 2:
            continue
        loop = closed[p]
        # distinct points (a loop repeats its first at the end); walking from the first True point,
        # step t is point (first + t) % m: a loop goes all the way round back to it, an open line
        # stops at its end (there the index never reaches m)
        m = n - 1 if loop else n
        first = -1
        for i in range(m):
            if label[s + i]:
                first = i
                break
        if first < 0:
            continue
        steps = m if loop else n - first
        i = 0
        while i < steps:
            if label[s + (first + i) % m]:
                i += 1
                continue
            # a False run starts at step i, after the True point of step i - 1
            j = i
            while j < steps and not label[s + (first + j) % m]:
                j += 1
            if j == steps and not loop:
                break  # runs to the polyline's end: one side only
            length = 0.0
            for t in range(i - 1, j):
                u, w = s + (first + t) % m, s + (first + t + 1) % m
                dx, dy = pixels[w, 0] - pixels[u, 0], pixels[w, 1] - pixels[u, 1]
                length += np.sqrt(dx * dx + dy * dy)
            if length < max_length:
                for t in range(i, j):
                    label[s + (first + t) % m] = True
            i = j
        if loop:
            label[e - 1] = label[s]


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


def _face_gradients(V, F, f, mark, G):
    """G[t] = (grad f * A, A) of the linear interpolant of f on face t, A its double area, for the
    faces with a marked corner (zeros elsewhere). G : (m, 4) out."""
    for t in prange(F.shape[0]):
        a, b, c = F[t, 0], F[t, 1], F[t, 2]
        for k in range(4):
            G[t, k] = 0.0
        if not (mark[a] or mark[b] or mark[c]):
            continue
        ux, uy, uz = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2]
        vx, vy, vz = V[c, 0] - V[a, 0], V[c, 1] - V[a, 1], V[c, 2] - V[a, 2]
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx  # normal * 2 area
        a2 = nx * nx + ny * ny + nz * nz
        if not a2 > 0.0:
            continue
        # grad f = (df_b (n x (a - c)) + df_c (n x (b - a))) / |n|^2 with df relative to a
        db, dc = f[b] - f[a], f[c] - f[a]
        px, py, pz = -vx, -vy, -vz  # a - c
        area = np.sqrt(a2)
        G[t, 0] = (db * (ny * pz - nz * py) + dc * (ny * uz - nz * uy)) / area
        G[t, 1] = (db * (nz * px - nx * pz) + dc * (nz * ux - nx * uz)) / area
        G[t, 2] = (db * (nx * py - ny * px) + dc * (nx * uy - ny * ux)) / area
        G[t, 3] = area


def _directional_gradient(G, direction, vf_offsets, vf_faces, mark, out):
    """out[v] = (area-weighted mean over the faces of v of grad f) . direction[v] where mark[v], else 0.

    G : (m, 4) from :func:`_face_gradients`; vf_offsets, vf_faces: from :meth:`lines3d.mesh.Mesh.smooth_vertex_faces`."""
    for v in prange(out.shape[0]):
        out[v] = 0.0
        if not mark[v]:
            continue
        sx, sy, sz, w = 0.0, 0.0, 0.0, 0.0
        for q in range(vf_offsets[v], vf_offsets[v + 1]):
            t = vf_faces[q]
            sx += G[t, 0]
            sy += G[t, 1]
            sz += G[t, 2]
            w += G[t, 3]
        if w > 0.0:
            out[v] = (sx * direction[v, 0] + sy * direction[v, 1] + sz * direction[v, 2]) / w


def _extrema_edge(V, slope, D, flat, i, j):
    """Does edge (i, j), i < j, hold a maximum? The slope vectors are T = slope * D (Ohtake 2004).

    An edge with |slope_i| + |slope_j| <= flat is a flat field, not an extremum: no crossing."""
    if abs(slope[i]) + abs(slope[j]) <= flat:
        return False
    d0, d1, d2 = V[j, 0] - V[i, 0], V[j, 1] - V[i, 1], V[j, 2] - V[i, 2]
    ti = slope[i] * (D[i, 0] * d0 + D[i, 1] * d1 + D[i, 2] * d2)
    tj = slope[j] * (D[j, 0] * d0 + D[j, 1] * d1 + D[j, 2] * d2)
    dot = slope[i] * slope[j] * (D[i, 0] * D[j, 0] + D[i, 1] * D[j, 1] + D[i, 2] * D[j, 2])
    return dot <= 0.0 and not (ti < 0.0 and tj > 0.0)


def _extrema_count(V, F, slope, D, flat, faces, count):
    """count[q] = segments face faces[q] yields: 1 for two crossed sides, 3 for three, else 0."""
    for q in prange(faces.shape[0]):
        t = faces[q]
        hits = 0
        for k in range(3):
            i, j = F[t, k], F[t, (k + 1) % 3]
            if i > j:
                i, j = j, i
            hits += _extrema_edge(V, slope, D, flat, i, j)
        count[q] = 1 if hits == 2 else (3 if hits == 3 else 0)


def _extrema(V, F, FE, slope, D, flat, A, tests, faces, start, out_pts, out_keys, out_face, out_attr, keep):
    """Maxima crossings on the sides of ``faces`` (see isolines.extrema_crossings).

    A : (a, n) per-vertex attributes to interpolate, its last ``tests`` rows the tests that cut
    the segments (:func:`_clip`; keep says what is left). Face faces[q] writes its segments from
    start[q] on (the exclusive prefix sum of :func:`_extrema_count`).
    """
    na = A.shape[0]
    for q in prange(faces.shape[0]):
        t = faces[q]
        s = start[q]
        if start[q + 1] == s:
            continue
        three = start[q + 1] - s == 3
        e = 0  # crossings written so far; with three, crossing k goes to end 0 of segment s + k
        for k in range(3):
            i, j = F[t, k], F[t, (k + 1) % 3]
            if i > j:
                i, j = j, i
            if not _extrema_edge(V, slope, D, flat, i, j):
                continue
            ni, nj = abs(slope[i]), abs(slope[j])
            lam = ni / (ni + nj) if ni + nj > 0 else 0.5
            r, end = (s + e, 0) if three else (s, e)
            for c in range(3):
                out_pts[r, end, c] = V[i, c] + lam * (V[j, c] - V[i, c])
            for c in range(na):
                out_attr[r, end, c] = A[c, i] + lam * (A[c, j] - A[c, i])
            out_keys[r, end] = FE[t, k]
            out_face[r] = t
            e += 1
        if three:  # each crossing joins the centroid of the three
            for c in range(3):
                m = (out_pts[s, 0, c] + out_pts[s + 1, 0, c] + out_pts[s + 2, 0, c]) / 3.0
                for k in range(3):
                    out_pts[s + k, 1, c] = m
            for c in range(na):
                m = (out_attr[s, 0, c] + out_attr[s + 1, 0, c] + out_attr[s + 2, 0, c]) / 3.0
                for k in range(3):
                    out_attr[s + k, 1, c] = m
            for k in range(3):
                out_keys[s + k, 1] = -1
        for k in range(start[q + 1] - s):
            keep[s + k] = _clip(out_pts, out_attr, out_keys, s + k, tests)


def _faces_where(F, f, G, need_all_positive, out, corners):
    """Candidate faces, in one pass: out[t] is True where

    - f changes sign over face t (f >= 0 counts as positive), or, with ``need_all_positive``,
      f > 0 at all three corners (f of length 0: no condition); and
    - every test row of G (k, n) is > 0 at one corner at least.

    corners (n,) bool, zeroed, or of length 0 (not wanted): set True at the candidates' corners.
    """
    mark = corners.shape[0] > 0
    has_f = f.shape[0] > 0
    for t in prange(F.shape[0]):
        a, b, c = F[t, 0], F[t, 1], F[t, 2]
        ok = True
        if has_f:
            if need_all_positive:
                ok = f[a] > 0 and f[b] > 0 and f[c] > 0
            else:
                pa, pb, pc = f[a] >= 0, f[b] >= 0, f[c] >= 0
                ok = not (pa == pb and pb == pc)
        for j in range(G.shape[0]):
            if not ok:
                break
            ok = G[j, a] > 0 or G[j, b] > 0 or G[j, c] > 0
        out[t] = ok
        if ok and mark:  # threads may set the same corner: all write True
            corners[a] = True
            corners[b] = True
            corners[c] = True


def _clip(pts, vals, keys, s, tests):
    """Cut segment s to where its last ``tests`` attribute columns (linear along it) are all > 0.

    A cut end is moved to the zero crossing, its attributes interpolated and its key set to -1.
    Returns False when nothing is left.
    """
    na = vals.shape[2]
    lo, hi = 0.0, 1.0
    for j in range(na - tests, na):
        g0, g1 = vals[s, 0, j], vals[s, 1, j]
        if g0 > 0 and g1 > 0:
            continue
        if not (g0 > 0 or g1 > 0):
            return False
        x = g0 / (g0 - g1)
        if g0 > 0:
            hi = min(hi, x)
        else:
            lo = max(lo, x)
    if not lo < hi:
        return False
    if lo > 0.0 or hi < 1.0:
        for c in range(3):
            p0, p1 = pts[s, 0, c], pts[s, 1, c]
            pts[s, 0, c], pts[s, 1, c] = p0 + lo * (p1 - p0), p0 + hi * (p1 - p0)
        for c in range(na):
            v0, v1 = vals[s, 0, c], vals[s, 1, c]
            vals[s, 0, c], vals[s, 1, c] = v0 + lo * (v1 - v0), v0 + hi * (v1 - v0)
        if lo > 0.0:
            keys[s, 0] = -1
        if hi < 1.0:
            keys[s, 1] = -1
    return True


def _zero_segments(V, F, FE, f, A, tests, faces, pts, keys, vals, keep):
    """The zero-set segment of f in each face faces[q] (f changes sign there), endpoints computed
    from the lower to the higher vertex index of their edge (so both faces of an edge agree
    bitwise), attributes A (a, n) interpolated, then cut by the last ``tests`` rows of A
    (see :func:`_clip`). keep[q] says whether anything is left."""
    for q in prange(faces.shape[0]):
        t = faces[q]
        code = (f[F[t, 0]] >= 0) + 2 * (f[F[t, 1]] >= 0) + 4 * (f[F[t, 2]] >= 0)
        odd = 0 if (code == 1 or code == 6) else (1 if (code == 2 or code == 5) else 2)
        for e in range(2):
            side = odd if e == 0 else (odd + 2) % 3  # sides (odd, odd + 1) and (odd + 2, odd)
            i, j = F[t, side], F[t, (side + 1) % 3]
            if i > j:
                i, j = j, i
            lam = f[i] / (f[i] - f[j])
            for c in range(3):
                pts[q, e, c] = V[i, c] + lam * (V[j, c] - V[i, c])
            for c in range(A.shape[0]):
                vals[q, e, c] = A[c, i] + lam * (A[c, j] - A[c, i])
            keys[q, e] = FE[t, side]
        keep[q] = _clip(pts, vals, keys, q, tests)


def _frame_fields(P, N, Nc, e1, e2, k1, k2, ce1, ce2, ck1, ck2, eye, forward, perspective, ndotv, ndotv_c, u, w2,
                  kr, u_c, w2_c, kr_c):
    """Per vertex, of the unit view vector v toward the eye: n.v, n_c.v for the contour normals
    ``Nc``, its frame coordinates u = v.e1, w2 = v.e2, kr sin^2(theta) = k1 u^2 + k2 w2^2, and
    u_c, w2_c, kr_c, the same in a second curvature frame (ce1, ce2, ck1, ck2)."""
    for i in prange(P.shape[0]):
        if perspective:
            x, y, z = eye[0] - P[i, 0], eye[1] - P[i, 1], eye[2] - P[i, 2]
            r = np.sqrt(x * x + y * y + z * z)
            if r > 0.0:
                x, y, z = x / r, y / r, z / r
        else:
            x, y, z = -forward[0], -forward[1], -forward[2]
        ndotv[i] = N[i, 0] * x + N[i, 1] * y + N[i, 2] * z
        ndotv_c[i] = Nc[i, 0] * x + Nc[i, 1] * y + Nc[i, 2] * z
        a = e1[i, 0] * x + e1[i, 1] * y + e1[i, 2] * z
        b = e2[i, 0] * x + e2[i, 1] * y + e2[i, 2] * z
        u[i], w2[i] = a, b
        kr[i] = k1[i] * a * a + k2[i] * b * b
        a = ce1[i, 0] * x + ce1[i, 1] * y + ce1[i, 2] * z
        b = ce2[i, 0] * x + ce2[i, 1] * y + ce2[i, 2] * z
        u_c[i], w2_c[i] = a, b
        kr_c[i] = ck1[i] * a * a + ck2[i] * b * b


def _sc_fields(k1, k2, C, u, w2, ndotv, threshold, fade, test, strength):
    """Suggestive-contour test num - den * threshold and strength num / (num + den * fade) in [0, 1],
    per vertex, for tan(theta) D_w kr = num / den (see ViewFields.sc_test)."""
    for i in prange(k1.shape[0]):
        a, b = u[i], w2[i]
        s2 = a * a + b * b
        cw = ((C[i, 0] * a + 3.0 * C[i, 1] * b) * a + 3.0 * C[i, 2] * b * b) * a + C[i, 3] * (b * b * b)
        tau = (k2[i] - k1[i]) * a * b
        tau2_s2 = tau * tau / s2 if s2 > 0.0 else 0.0
        num = cw - 2.0 * tau2_s2 * ndotv[i]
        den = ndotv[i] * s2
        test[i] = num - den * threshold
        total = num + den * fade
        strength[i] = min(num / total, 1.0) if num > 0.0 and total > 0.0 else 0.0


def _project_points(P, eye, rot, perspective, focal, cx, cy, px, z):
    """Pixels px (N, 2) and view depth z (N,) of world points P (N, 3) (see Camera.project)."""
    for i in prange(P.shape[0]):
        x, y, d = P[i, 0] - eye[0], P[i, 1] - eye[1], P[i, 2] - eye[2]
        vx = rot[0, 0] * x + rot[0, 1] * y + rot[0, 2] * d
        vy = rot[1, 0] * x + rot[1, 1] * y + rot[1, 2] * d
        vz = rot[2, 0] * x + rot[2, 1] * y + rot[2, 2] * d
        s = focal / vz if perspective else focal
        px[i, 0] = cx + s * vx
        px[i, 1] = cy - s * vy
        z[i] = vz


def _densify_count(X, same, step, cap, pieces):
    """pieces[i] = parts to cut segment (i, i + 1) into so each is <= step px: ceil(len / step) >= 1,
    with len capped at cap * step (non-finite: 1); 0 where ``same[i]`` is False. X : (N, 2) pixels."""
    for i in prange(same.shape[0]):
        if not same[i]:
            pieces[i] = 0
            continue
        dx, dy = X[i + 1, 0] - X[i, 0], X[i + 1, 1] - X[i, 1]
        d = np.sqrt(dx * dx + dy * dy)
        if not d < np.inf:
            d = 0.0
        d = min(d, cap * step)
        pieces[i] = max(np.int64(np.ceil(d / step)), 1)


def _densify(A, start, pieces, out):
    """Linear samples of the columns of A (N, c): point i emits max(pieces[i], 1) rows from
    out[start[i]], at t = j / pieces[i]; the last point emits itself."""
    n = A.shape[0]
    for i in prange(n):
        s = start[i]
        p = pieces[i] if i < n - 1 else 0
        for c in range(A.shape[1]):
            out[s, c] = A[i, c]
        for j in range(1, p):
            t = j / p
            for c in range(A.shape[1]):
                out[s + j, c] = A[i, c] + t * (A[i + 1, c] - A[i, c])


def _view_curvature(k1, k2, e1, e2, u, w2, ndotv, threshold, q1, t1, stretch, test, strength):
    """Judd et al. 2007 per vertex: q1 = largest singular value of Q = S P^-1, the unit surface
    direction t1 of P^-1 s1 (s1 its right singular vector) and the stretch |P^-1 s1|; the apparent
    ridge test q1^2 - threshold and strength 1 - threshold / q1^2 where the test holds (else 0).

    In the principal frame with unit tangent view w = (wu, wv): P^-1 = I + (sec - 1) w w^T.
    """
    for i in prange(k1.shape[0]):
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
        q = np.sqrt(lam)
        q1[i] = q
        stretch[i] = st
        q2 = q * q
        test[i] = q2 - threshold
        strength[i] = 1.0 - threshold / q2 if q2 > threshold else 0.0
        for c in range(3):
            t1[i, c] = (px * e1[i, c] + py * e2[i, c]) / st
