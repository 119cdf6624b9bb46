# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Kernels of lines3d.kernels: the per-view scalar loops numpy cannot vectorize well.

Zero crossings and extrema of per-vertex fields in faces, the view-dependent fields per vertex,
face gradients, projection and densification of points, and the chaining, run-splitting and
length loops over polylines. Loops over vertices, faces or points run on OpenMP threads, one
below ``PARALLEL_MIN_SIZE`` elements of the arrays they walk (3 per face or point, 4 per face
gradient, the columns of densify's points: numba's build switch looked at the size of its first
array); each iteration writes only its own outputs, so results do not depend on the number of
threads.

Booleans are passed as uint8 views of numpy bool arrays; min/max follow Python's (and numba's)
``min(a, b)`` = ``b if b < a else a``, also with NaN.
"""
import numpy as np

from cython.parallel cimport prange
from libc.math cimport sqrt, fabs, ceil, INFINITY

from lines3d.compiled.parallel cimport threads_for


# The loops over vertices and faces are written over raw restrict pointers, one range of iterations per
# thread, so that the C compiler vectorizes them (it does not through the memoryviews). It also needs to
# know that floating-point traps and errno are not observed (setup.py's -fno-trapping-math and
# -fno-math-errno): it may then compute both sides of a select on a quotient, and vectorize sqrt.
# Neither option changes any value computed (no -ffast-math: no reassociation, no contraction, IEEE
# rounding).
cdef extern from *:
    """
    #if defined(_MSC_VER)
    #define L3D_RESTRICT __restrict
    #else
    #define L3D_RESTRICT __restrict__
    #endif
    #if defined(__GNUC__) && !defined(__clang__)
    #define L3D_SCALAR __attribute__((optimize("no-tree-vectorize")))
    #else
    #define L3D_SCALAR
    #endif
    """
    # the return type of a loop that runs faster unvectorized: 2-wide SSE2 over points of 3 and 2
    # interleaved coordinates spends more on shuffles than it saves
    ctypedef void scalar_void "L3D_SCALAR void"
    ctypedef const double *const_dp "const double * L3D_RESTRICT"
    ctypedef double *out_dp "double * L3D_RESTRICT"
    ctypedef const long long *const_ip "const long long * L3D_RESTRICT"
    ctypedef long long *out_ip "long long * L3D_RESTRICT"
    ctypedef const unsigned char *const_bp "const unsigned char * L3D_RESTRICT"
    ctypedef unsigned char *out_bp "unsigned char * L3D_RESTRICT"


ctypedef fused index_t:
    int
    long long


cdef inline double _min(double a, double b) noexcept nogil:
    return b if b < a else a


cdef inline double _max(double a, double b) noexcept nogil:
    return b if b > a else a


# ------------------------------------------------------------------------------------------ polylines
def lengths(const double[:, ::1] P, const long long[::1] offsets, double[::1] out):
    """out[p] = length of polyline p: the sum of |P[i + 1] - P[i]| over its points (P : (N, d))."""
    cdef Py_ssize_t p, i, c, d = P.shape[1]
    cdef double total, d2, x
    with nogil:
        for p in range(out.shape[0]):
            total = 0.0
            for i in range(offsets[p], offsets[p + 1] - 1):
                d2 = 0.0
                for c in range(d):
                    x = P[i + 1, c] - P[i, c]
                    d2 += x * x
                total += sqrt(d2)
            out[p] = total


def pair_ends(const long long[:, ::1] keys, long long[::1] table, long long[::1] partner):
    """partner[e] = the other end with end e's key when exactly two ends share it, else -1.

    keys : (s, 2) int64, end e = 2 i + side of segment i; a key < 0 and the ends of a segment whose
    two keys are equal count as free. table : (K,) int64, K > every key, all -1; it is all -1 again
    on return. partner : (2 s,) int64 out.
    """
    cdef Py_ssize_t s = keys.shape[0]
    if s == 0:
        return
    with nogil:
        _pair_ends(&keys[0, 0], s, &table[0], &partner[0])


cdef void _pair_ends(const_ip keys, Py_ssize_t s, out_ip table, out_ip partner) noexcept nogil:
    cdef Py_ssize_t i, side
    cdef long long e, k, t, j
    cdef bint free
    for i in range(s):
        free = keys[2 * i] == keys[2 * i + 1]
        for side in range(2):
            e = 2 * i + side
            partner[e] = -1
            k = keys[2 * i + side]
            if free or k < 0:
                continue
            t = table[k]
            if t == -1:  # first end with this key
                table[k] = e
            elif t >= 0:  # second: pair them; table now says "two, the second is e"
                partner[e] = t
                partner[t] = e
                table[k] = -2 - e
            else:  # third or later: a junction, where no end is joined
                j = -2 - t
                if partner[j] >= 0:
                    partner[partner[j]] = -1
                    partner[j] = -1
    for i in range(2 * s):
        k = keys[i]
        if k >= 0:
            table[k] = -1


def walk(const long long[::1] partner, Py_ssize_t s):
    """Follow segment-end partner links: open paths first, then the remaining loops.

    partner : (2 s,) int64, the end joined to each end, -1 at a path end.
    Returns (order (s,) int64 entry end of each segment in walk order, starts (p + 1,) int64,
    closed (p,) bool).
    """
    visited_a = np.zeros(max(s, 1), np.uint8)
    order_a = np.empty(s, np.int64)
    starts_a = np.empty(s + 1, np.int64)
    closed_a = np.empty(max(s, 1), np.bool_)
    cdef unsigned char[::1] visited_v = visited_a, closed_v = closed_a.view(np.uint8)
    cdef long long[::1] order_v = order_a, starts_v = starts_a
    # raw pointers: stores through the bytes would otherwise reload the memoryviews' fields
    cdef unsigned char *visited = &visited_v[0]
    cdef unsigned char *closed = &closed_v[0]
    cdef long long *order = &order_v[0] if s > 0 else NULL
    cdef long long *starts = &starts_v[0]
    cdef const long long *link = &partner[0] if s > 0 else NULL
    cdef Py_ssize_t paths = 0, k = 0
    cdef long long e0
    with nogil:
        for e0 in range(2 * s):  # the open paths, from their free ends
            if link[e0] < 0 and not visited[e0 >> 1]:
                starts[paths] = k
                closed[paths] = False
                paths += 1
                k = _follow(link, visited, order, e0, k)
        for e0 in range(0, 2 * s, 2):  # the loops left, each from its first segment's end 0
            if not visited[e0 >> 1]:
                starts[paths] = k
                closed[paths] = True
                paths += 1
                k = _follow(link, visited, order, e0, k)
        starts[paths] = k
    return order_a, starts_a[:paths + 1].copy(), closed_a[:paths].copy()


cdef inline Py_ssize_t _follow(const long long *link, unsigned char *visited, long long *order, long long e,
                               Py_ssize_t k) noexcept nogil:
    """Walk from end e, entering each segment at the end reached, into order[k:]; returns the new k."""
    cdef long long nxt
    while True:
        visited[e >> 1] = True
        order[k] = e
        k += 1
        nxt = link[e ^ 1]
        if nxt < 0 or visited[nxt >> 1]:
            return k
        e = nxt


cdef inline Py_ssize_t _run_end(const unsigned char[::1] label, Py_ssize_t i, Py_ssize_t e) noexcept nogil:
    """The end (exclusive) of the run of equal labels that starts at i, within [i, e)."""
    cdef Py_ssize_t j = i + 1
    while j < e and label[j] == label[i]:
        j += 1
    return j


cdef inline Py_ssize_t _run_bounds(const unsigned char[::1] label, Py_ssize_t s, Py_ssize_t e,
                                   Py_ssize_t *first_end, Py_ssize_t *last) noexcept nogil:
    """The number of runs of the labels in [s, e), s < e; the end of the first into first_end and
    the start of the last into last."""
    cdef Py_ssize_t runs = 0, i = s, j
    first_end[0] = e
    last[0] = s
    while i < e:
        j = _run_end(label, i, e)
        if i == s:
            first_end[0] = j
        runs += 1
        last[0] = i
        i = j
    return runs


def runs_count(const long long[::1] offsets, const unsigned char[::1] closed, unsigned char[::1] label,
               long long min_run, long long[::1] out):
    """Count the pieces of :func:`lines3d.strokes.split_runs`; out (2,) = (pieces, points).

    First flips, in place in ``label`` (N,), twice over, every run shorter than ``min_run`` points
    that has a run of its polyline on both sides (all runs of one pass judged on the labels the pass
    started with).
    """
    cdef long long pieces = 0, points = 0
    cdef Py_ssize_t p, s, e, i, j, k, runs, first_end, last
    cdef int rep
    cdef bint join
    with nogil:
        for p in range(offsets.shape[0] - 1):
            s, e = offsets[p], offsets[p + 1]
            if e <= s:
                continue
            for rep in range(2):
                i = s
                while i < e:
                    j = _run_end(label, i, e)
                    if i > s and j < e and j - i < min_run:
                        for k in range(i, j):
                            label[k] = not label[k]
                    i = j
            runs = _run_bounds(label, s, e, &first_end, &last)
            if runs == 1:
                pieces += 1
                points += e - s
            else:
                join = closed[p] and label[s] == label[last]
                pieces += runs - 1 if join else runs
                points += e - s + runs - 1 - (1 if join else 0)
    out[0] = pieces
    out[1] = points


def runs_fill(const long long[::1] offsets, const unsigned char[::1] closed, const unsigned char[::1] label,
              long long[::1] take, long long[::1] out_offsets, unsigned char[::1] out_label,
              unsigned char[::1] out_closed):
    """Fill the pieces counted by :func:`runs_count` (same ``label``, flipped already): the points
    ``take`` of each, their ``out_offsets``, label and closed flag."""
    cdef Py_ssize_t q = 0, k = 0, p, s, e, i, j, t, runs, first_end, last, stop
    cdef bint join
    with nogil:
        for p in range(offsets.shape[0] - 1):
            s, e = offsets[p], offsets[p + 1]
            if e <= s:
                continue
            runs = _run_bounds(label, s, e, &first_end, &last)
            if runs == 1:  # the polyline as it is
                out_offsets[q] = k
                out_label[q] = label[s]
                out_closed[q] = closed[p]
                for t in range(s, e):
                    take[k] = t
                    k += 1
                q += 1
                continue
            join = closed[p] and label[s] == label[last]
            i = first_end if join else s  # a joined loop's first run goes at the end of its last run
            while i < e:
                j = _run_end(label, i, e)
                out_offsets[q] = k
                out_label[q] = label[i]
                out_closed[q] = False
                stop = j + 1 if j + 1 < e else e
                for t in range(i, stop):  # to the first point of the next run
                    take[k] = t
                    k += 1
                if j == e and join:
                    for t in range(s + 1, first_end + 1):
                        take[k] = t
                        k += 1
                q += 1
                i = j
        out_offsets[q] = k


cdef inline Py_ssize_t _mod(Py_ssize_t x, Py_ssize_t m) noexcept nogil:
    """x % m for 0 <= x < 2 m, without a division."""
    return x - m if x >= m else x


def fill_short_runs(const long long[::1] offsets, const unsigned char[::1] closed, const double[:, ::1] pixels,
                    unsigned char[::1] label, double max_length):
    """Set True, in place in ``label`` (N,), every run of False shorter than ``max_length`` (the
    length of the pixels (N, 2) it spans, from the last True point before it to the first one after
    it) that has True points on both sides; in a loop (``closed``, its last point repeating its first)
    a run may wrap around the start. Polylines without a True point are left alone."""
    cdef Py_ssize_t p, s, e, n, m, first, steps, i, j, t, u, w, npoly = offsets.shape[0] - 1
    cdef bint loop
    cdef double length, dx, dy
    if label.shape[0] == 0:
        return
    # raw pointers: stores through the bytes would otherwise reload the memoryviews' fields
    cdef unsigned char *lab = &label[0]
    cdef const double *px = &pixels[0, 0]
    with nogil:
        for p in range(npoly):
            s, e = offsets[p], offsets[p + 1]
            n = e - s
            if n < 2:
                continue
            loop = closed[p]
            # distinct points (a loop repeats its first at the end); walking from the first True point,
            # step t is point (first + t) % m: a loop goes all the way round back to it, an open line
            # stops at its end (there the index never reaches m); first + t < 2 m always
            m = n - 1 if loop else n
            first = -1
            for i in range(m):
                if lab[s + i]:
                    first = i
                    break
            if first < 0:
                continue
            steps = m if loop else n - first
            i = 0
            while i < steps:
                if lab[s + _mod(first + i, m)]:
                    i += 1
                    continue
                # a False run starts at step i, after the True point of step i - 1
                j = i
                while j < steps and not lab[s + _mod(first + j, m)]:
                    j += 1
                if j == steps and not loop:
                    break  # runs to the polyline's end: one side only
                length = 0.0
                for t in range(i - 1, j):
                    u = s + _mod(first + t, m)
                    w = s + _mod(first + t + 1, m)
                    dx = px[2 * w] - px[2 * u]
                    dy = px[2 * w + 1] - px[2 * u + 1]
                    length += sqrt(dx * dx + dy * dy)
                if length < max_length:
                    for t in range(i, j):
                        lab[s + _mod(first + t, m)] = True
                i = j
            if loop:
                lab[e - 1] = lab[s]


# ------------------------------------------------------------------------------- per-face / per-vertex
cdef void _face_gradients_range(Py_ssize_t lo, Py_ssize_t hi, const_dp V, const_ip F, const_dp f, const_bp mark,
                                out_dp G) noexcept nogil:
    """:func:`face_gradients` for the faces lo <= t < hi."""
    cdef Py_ssize_t t
    cdef int k
    cdef long long a, b, c
    cdef double ux, uy, uz, vx, vy, vz, nx, ny, nz, a2, db, dc, px, py, pz, area
    for t in range(lo, hi):
        a, b, c = F[3 * t], F[3 * t + 1], F[3 * t + 2]
        for k in range(4):
            G[4 * t + k] = 0.0
        if not (mark[a] or mark[b] or mark[c]):
            continue
        ux, uy, uz = V[3 * b] - V[3 * a], V[3 * b + 1] - V[3 * a + 1], V[3 * b + 2] - V[3 * a + 2]
        vx, vy, vz = V[3 * c] - V[3 * a], V[3 * c + 1] - V[3 * a + 1], V[3 * c + 2] - V[3 * a + 2]
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx  # normal * 2 area
        a2 = nx * nx + ny * ny + nz * nz
        if not a2 > 0.0:
            continue
        # grad f = (df_b (n x (a - c)) + df_c (n x (b - a))) / |n|^2 with df relative to a
        db, dc = f[b] - f[a], f[c] - f[a]
        px, py, pz = -vx, -vy, -vz  # a - c
        area = sqrt(a2)
        G[4 * t] = (db * (ny * pz - nz * py) + dc * (ny * uz - nz * uy)) / area
        G[4 * t + 1] = (db * (nz * px - nx * pz) + dc * (nz * ux - nx * uz)) / area
        G[4 * t + 2] = (db * (nx * py - ny * px) + dc * (nx * uy - ny * ux)) / area
        G[4 * t + 3] = area


def face_gradients(const double[:, ::1] V, const long long[:, ::1] F, const double[::1] f,
                   const unsigned char[::1] mark, double[:, ::1] G):
    """G[t] = (grad f * A, A) of the linear interpolant of f on face t, A its double area, for the
    faces with a marked corner (zeros elsewhere). V (n, 3), F (m, 3), f (n,), mark (n,); G (m, 4) out."""
    cdef Py_ssize_t m = F.shape[0], nt = threads_for(3 * m), c
    if m == 0:
        return
    for c in prange(nt, nogil=True, schedule="static", num_threads=nt):
        _face_gradients_range(c * m // nt, (c + 1) * m // nt, &V[0, 0], &F[0, 0], &f[0], &mark[0], &G[0, 0])


def directional_gradient(const double[:, ::1] G, const double[:, ::1] direction, const long long[::1] vf_offsets,
                         const index_t[::1] vf_faces, const unsigned char[::1] mark, double[::1] out):
    """out[v] = (area-weighted mean over the faces of v of grad f) . direction[v] where mark[v], else 0.

    G : (m, 4) from :func:`face_gradients`; direction (n, 3); vf_offsets (n + 1,), vf_faces (3 m,)
    int32 or int64: from :meth:`lines3d.mesh.Mesh.smooth_vertex_faces`; out (n,)."""
    cdef Py_ssize_t v, q, n = out.shape[0]
    cdef long long t
    cdef double sx, sy, sz, w
    for v in prange(n, nogil=True, schedule="static", num_threads=threads_for(4 * G.shape[0])):
        out[v] = 0.0
        if not mark[v]:
            continue
        sx, sy, sz, w = 0.0, 0.0, 0.0, 0.0
        for q in range(vf_offsets[v], vf_offsets[v + 1]):
            t = vf_faces[q]
            sx = sx + G[t, 0]
            sy = sy + G[t, 1]
            sz = sz + G[t, 2]
            w = w + G[t, 3]
        if w > 0.0:
            out[v] = (sx * direction[v, 0] + sy * direction[v, 1] + sz * direction[v, 2]) / w


cdef inline bint _extrema_edge(const_dp V, const_dp slope, const_dp D, double flat, long long i,
                               long long j) noexcept nogil:
    """Does edge (i, j), i < j, hold a maximum? The slope vectors are T = slope * D (Ohtake 2004).

    An edge with |slope_i| + |slope_j| <= flat is a flat field, not an extremum: no crossing."""
    cdef double d0, d1, d2, ti, tj, dot
    if fabs(slope[i]) + fabs(slope[j]) <= flat:
        return False
    d0, d1, d2 = V[3 * j] - V[3 * i], V[3 * j + 1] - V[3 * i + 1], V[3 * j + 2] - V[3 * i + 2]
    ti = slope[i] * (D[3 * i] * d0 + D[3 * i + 1] * d1 + D[3 * i + 2] * d2)
    tj = slope[j] * (D[3 * j] * d0 + D[3 * j + 1] * d1 + D[3 * j + 2] * d2)
    dot = slope[i] * slope[j] * (D[3 * i] * D[3 * j] + D[3 * i + 1] * D[3 * j + 1] + D[3 * i + 2] * D[3 * j + 2])
    return dot <= 0.0 and not (ti < 0.0 and tj > 0.0)


cdef void _extrema_count_range(Py_ssize_t lo, Py_ssize_t hi, const_dp V, const_ip F, const_dp slope, const_dp D,
                               double flat, const_ip faces, out_ip count) noexcept nogil:
    """:func:`extrema_count` for lo <= q < hi."""
    cdef Py_ssize_t q
    cdef long long t, i, j, x
    cdef int k, hits
    for q in range(lo, hi):
        t = faces[q]
        hits = 0
        for k in range(3):
            i, j = F[3 * t + k], F[3 * t + (k + 1) % 3]
            if i > j:
                x = i
                i = j
                j = x
            hits += _extrema_edge(V, slope, D, flat, i, j)
        count[q] = 1 if hits == 2 else (3 if hits == 3 else 0)


def extrema_count(const double[:, ::1] V, const long long[:, ::1] F, const double[::1] slope,
                  const double[:, ::1] D, double flat, const long long[::1] faces, long long[::1] count):
    """count[q] = segments face faces[q] yields: 1 for two crossed sides, 3 for three, else 0.
    V (n, 3), F (m, 3), slope (n,), D (n, 3) unit directions; faces, count (nq,)."""
    cdef Py_ssize_t nq = faces.shape[0], nt = threads_for(3 * nq), c
    if nq == 0:
        return
    for c in prange(nt, nogil=True, schedule="static", num_threads=nt):
        _extrema_count_range(c * nq // nt, (c + 1) * nq // nt, &V[0, 0], &F[0, 0], &slope[0], &D[0, 0], flat,
                             &faces[0], &count[0])


cdef inline bint _clip(out_dp pts, out_dp vals, out_ip keys, Py_ssize_t na, Py_ssize_t s,
                       Py_ssize_t tests) noexcept nogil:
    """Cut segment s to where its last ``tests`` attribute columns (linear along it) are all > 0.
    pts (r, 2, 3), vals (r, 2, na), keys (r, 2), flat.

    A cut end is moved to the zero crossing, its attributes interpolated and its key set to -1.
    Returns False when nothing is left.
    """
    cdef Py_ssize_t j, c, v0 = 2 * s * na, v1 = (2 * s + 1) * na, p0 = 6 * s, p1 = 6 * s + 3
    cdef double lo = 0.0, hi = 1.0, g0, g1, x, a, b
    for j in range(na - tests, na):
        g0, g1 = vals[v0 + j], vals[v1 + j]
        if g0 > 0 and g1 > 0:
            continue
        if not (g0 > 0 or g1 > 0):
            return False
        x = g0 / (g0 - g1)
        if g0 > 0:
            hi = _min(hi, x)
        else:
            lo = _max(lo, x)
    if not lo < hi:
        return False
    if lo > 0.0 or hi < 1.0:
        for c in range(3):
            a, b = pts[p0 + c], pts[p1 + c]
            pts[p0 + c] = a + lo * (b - a)
            pts[p1 + c] = a + hi * (b - a)
        for c in range(na):
            a, b = vals[v0 + c], vals[v1 + c]
            vals[v0 + c] = a + lo * (b - a)
            vals[v1 + c] = a + hi * (b - a)
        if lo > 0.0:
            keys[2 * s] = -1
        if hi < 1.0:
            keys[2 * s + 1] = -1
    return True


cdef void _extrema_range(Py_ssize_t lo, Py_ssize_t hi, const_dp V, const_ip F, const_ip FE, const_dp slope,
                         const_dp D, double flat, const_dp A, Py_ssize_t na, Py_ssize_t nv, Py_ssize_t tests,
                         const_ip faces, const_ip start, out_dp out_pts, out_ip out_keys, out_ip out_face,
                         out_dp out_attr, out_bp keep) noexcept nogil:
    """:func:`extrema` for lo <= q < hi; A (na, nv)."""
    cdef Py_ssize_t q, s, r, e, c, end
    cdef long long t, i, j, x
    cdef int k
    cdef bint three
    cdef double ni, nj, lam, m
    for q in range(lo, hi):
        t = faces[q]
        s = start[q]
        if start[q + 1] == s:
            continue
        three = start[q + 1] - s == 3
        e = 0  # crossings written so far; with three, crossing k goes to end 0 of segment s + k
        for k in range(3):
            i, j = F[3 * t + k], F[3 * t + (k + 1) % 3]
            if i > j:
                x = i
                i = j
                j = x
            if not _extrema_edge(V, slope, D, flat, i, j):
                continue
            ni, nj = fabs(slope[i]), fabs(slope[j])
            lam = ni / (ni + nj) if ni + nj > 0 else 0.5
            if three:
                r, end = s + e, 0
            else:
                r, end = s, e
            for c in range(3):
                out_pts[(2 * r + end) * 3 + c] = V[3 * i + c] + lam * (V[3 * j + c] - V[3 * i + c])
            for c in range(na):
                out_attr[(2 * r + end) * na + c] = A[c * nv + i] + lam * (A[c * nv + j] - A[c * nv + i])
            out_keys[2 * r + end] = FE[3 * t + k]
            out_face[r] = t
            e += 1
        if three:  # each crossing joins the centroid of the three
            for c in range(3):
                m = (out_pts[6 * s + c] + out_pts[6 * (s + 1) + c] + out_pts[6 * (s + 2) + c]) / 3.0
                for k in range(3):
                    out_pts[6 * (s + k) + 3 + c] = m
            for c in range(na):
                m = (out_attr[2 * s * na + c] + out_attr[2 * (s + 1) * na + c] + out_attr[2 * (s + 2) * na + c]) / 3.0
                for k in range(3):
                    out_attr[(2 * (s + k) + 1) * na + c] = m
            for k in range(3):
                out_keys[2 * (s + k) + 1] = -1
        for k in range(start[q + 1] - s):
            keep[s + k] = _clip(out_pts, out_attr, out_keys, na, s + k, tests)


def extrema(const double[:, ::1] V, const long long[:, ::1] F, const long long[:, ::1] FE,
            const double[::1] slope, const double[:, ::1] D, double flat, const double[:, ::1] A,
            Py_ssize_t tests, const long long[::1] faces, const long long[::1] start, double[:, :, ::1] out_pts,
            long long[:, ::1] out_keys, long long[::1] out_face, double[:, :, ::1] out_attr,
            unsigned char[::1] keep):
    """Maxima crossings on the sides of ``faces`` (see isolines.extrema_crossings).

    A : (a, n) per-vertex attributes to interpolate, its last ``tests`` rows the tests that cut
    the segments (:func:`_clip`; keep says what is left). Face faces[q] writes its segments from
    start[q] on (the exclusive prefix sum of :func:`extrema_count`, (nq + 1,)). Outputs, for r
    segments: out_pts (r, 2, 3), out_keys (r, 2) (FE's edge ids, -1 at a centroid or cut),
    out_face (r,), out_attr (r, 2, a), keep (r,).
    """
    cdef Py_ssize_t nq = faces.shape[0], nt = threads_for(3 * nq), c
    if nq == 0 or out_face.shape[0] == 0:
        return
    for c in prange(nt, nogil=True, schedule="static", num_threads=nt):
        _extrema_range(c * nq // nt, (c + 1) * nq // nt, &V[0, 0], &F[0, 0], &FE[0, 0], &slope[0], &D[0, 0], flat,
                       &A[0, 0] if A.shape[0] > 0 else NULL, A.shape[0], A.shape[1], tests, &faces[0], &start[0],
                       &out_pts[0, 0, 0], &out_keys[0, 0], &out_face[0],
                       &out_attr[0, 0, 0] if out_attr.shape[2] > 0 else NULL, &keep[0])


cdef void _faces_where_range(Py_ssize_t lo, Py_ssize_t hi, const_ip F, const_dp f, bint has_f, const_dp G,
                             Py_ssize_t ng, Py_ssize_t nv, bint need_all_positive, out_bp out, unsigned char *corners,
                             bint mark) noexcept nogil:
    """:func:`faces_where` for the faces lo <= t < hi; G (ng, nv). corners not restrict: threads share it."""
    cdef Py_ssize_t t, j
    cdef long long a, b, c
    cdef bint ok, pa, pb, pc
    for t in range(lo, hi):
        a, b, c = F[3 * t], F[3 * t + 1], F[3 * t + 2]
        ok = True
        if has_f:
            if need_all_positive:
                ok = f[a] > 0 and f[b] > 0 and f[c] > 0
            else:
                pa, pb, pc = f[a] >= 0, f[b] >= 0, f[c] >= 0
                ok = not (pa == pb and pb == pc)
        for j in range(ng):
            if not ok:
                break
            ok = G[j * nv + a] > 0 or G[j * nv + b] > 0 or G[j * nv + c] > 0
        out[t] = ok
        if ok and mark:  # threads may set the same corner: all write True
            corners[a] = True
            corners[b] = True
            corners[c] = True


def faces_where(const long long[:, ::1] F, const double[::1] f, const double[:, ::1] G, bint need_all_positive,
                unsigned char[::1] out, unsigned char[::1] corners):
    """Candidate faces of F (m, 3), in one pass: out[t] (m,) is True where

    - f (n,) changes sign over face t (f >= 0 counts as positive), or, with ``need_all_positive``,
      f > 0 at all three corners (f of length 0: no condition); and
    - every test row of G (k, n) is > 0 at one corner at least.

    corners (n,), zeroed, or of length 0 (not wanted): set True at the candidates' corners.
    """
    cdef Py_ssize_t m = F.shape[0], nt = threads_for(3 * m), c
    cdef bint mark = corners.shape[0] > 0, has_f = f.shape[0] > 0
    cdef const double *pf = &f[0] if has_f else NULL
    cdef const double *pG = &G[0, 0] if G.shape[0] > 0 and G.shape[1] > 0 else NULL
    cdef unsigned char *pc = &corners[0] if mark else NULL
    if m == 0:
        return
    for c in prange(nt, nogil=True, schedule="static", num_threads=nt):
        _faces_where_range(c * m // nt, (c + 1) * m // nt, &F[0, 0], pf, has_f, pG, G.shape[0], G.shape[1],
                           need_all_positive, &out[0], pc, mark)


cdef void _zero_segments_range(Py_ssize_t lo, Py_ssize_t hi, const_dp V, const_ip F, const_ip FE, const_dp f,
                               const_dp A, Py_ssize_t na, Py_ssize_t nv, Py_ssize_t tests, const_ip faces,
                               out_dp pts, out_ip keys, out_dp vals, out_bp keep) noexcept nogil:
    """:func:`zero_segments` for lo <= q < hi; A (na, nv)."""
    cdef Py_ssize_t q, c
    cdef long long t, i, j, x
    cdef int code, odd, e, side
    cdef double lam
    for q in range(lo, hi):
        t = faces[q]
        code = (f[F[3 * t]] >= 0) + 2 * (f[F[3 * t + 1]] >= 0) + 4 * (f[F[3 * t + 2]] >= 0)
        odd = 0 if (code == 1 or code == 6) else (1 if (code == 2 or code == 5) else 2)
        for e in range(2):
            side = odd if e == 0 else (odd + 2) % 3  # sides (odd, odd + 1) and (odd + 2, odd)
            i, j = F[3 * t + side], F[3 * t + (side + 1) % 3]
            if i > j:
                x = i
                i = j
                j = x
            lam = f[i] / (f[i] - f[j])
            for c in range(3):
                pts[(2 * q + e) * 3 + c] = V[3 * i + c] + lam * (V[3 * j + c] - V[3 * i + c])
            for c in range(na):
                vals[(2 * q + e) * na + c] = A[c * nv + i] + lam * (A[c * nv + j] - A[c * nv + i])
            keys[2 * q + e] = FE[3 * t + side]
        keep[q] = _clip(pts, vals, keys, na, q, tests)


def zero_segments(const double[:, ::1] V, const long long[:, ::1] F, const long long[:, ::1] FE,
                  const double[::1] f, const double[:, ::1] A, Py_ssize_t tests, const long long[::1] faces,
                  double[:, :, ::1] pts, long long[:, ::1] keys, double[:, :, ::1] vals, unsigned char[::1] keep):
    """The zero-set segment of f (n,) in each face faces[q] (q,) (f changes sign there), endpoints
    computed from the lower to the higher vertex index of their edge (so both faces of an edge agree
    bitwise), attributes A (a, n) interpolated, then cut by the last ``tests`` rows of A
    (see :func:`_clip`). Outputs pts (q, 2, 3), keys (q, 2) (FE's edge ids), vals (q, 2, a);
    keep[q] says whether anything is left."""
    cdef Py_ssize_t nq = faces.shape[0], nt = threads_for(3 * nq), c
    if nq == 0:
        return
    for c in prange(nt, nogil=True, schedule="static", num_threads=nt):
        _zero_segments_range(c * nq // nt, (c + 1) * nq // nt, &V[0, 0], &F[0, 0], &FE[0, 0], &f[0],
                             &A[0, 0] if A.shape[0] > 0 else NULL, A.shape[0], A.shape[1], tests, &faces[0],
                             &pts[0, 0, 0], &keys[0, 0], &vals[0, 0, 0] if vals.shape[2] > 0 else NULL, &keep[0])


cdef inline void _frame_one(Py_ssize_t i, double x, double y, double z, const_dp N, const_dp Nc, const_dp e1,
                            const_dp e2, const_dp k1, const_dp k2, const_dp ce1, const_dp ce2, const_dp ck1,
                            const_dp ck2, bint second, out_dp ndotv, out_dp ndotv_c, out_dp u, out_dp w2, out_dp kr,
                            out_dp u_c, out_dp w2_c, out_dp kr_c) noexcept nogil:
    """:func:`frame_fields` at vertex i for the unit view vector (x, y, z)."""
    cdef double a, b
    ndotv[i] = N[3 * i] * x + N[3 * i + 1] * y + N[3 * i + 2] * z
    ndotv_c[i] = Nc[3 * i] * x + Nc[3 * i + 1] * y + Nc[3 * i + 2] * z
    a = e1[3 * i] * x + e1[3 * i + 1] * y + e1[3 * i + 2] * z
    b = e2[3 * i] * x + e2[3 * i + 1] * y + e2[3 * i + 2] * z
    u[i] = a
    w2[i] = b
    kr[i] = k1[i] * a * a + k2[i] * b * b
    if second:
        a = ce1[3 * i] * x + ce1[3 * i + 1] * y + ce1[3 * i + 2] * z
        b = ce2[3 * i] * x + ce2[3 * i + 1] * y + ce2[3 * i + 2] * z
        u_c[i] = a
        w2_c[i] = b
        kr_c[i] = ck1[i] * a * a + ck2[i] * b * b


cdef void _frame_range(Py_ssize_t lo, Py_ssize_t hi, const_dp P, const_dp N, const_dp Nc, const_dp e1, const_dp e2,
                       const_dp k1, const_dp k2, const_dp ce1, const_dp ce2, const_dp ck1, const_dp ck2,
                       double ex, double ey, double ez, double fx, double fy, double fz, bint perspective,
                       bint second, out_dp ndotv, out_dp ndotv_c, out_dp u, out_dp w2, out_dp kr, out_dp u_c,
                       out_dp w2_c, out_dp kr_c) noexcept nogil:
    """:func:`frame_fields` for the vertices lo <= i < hi; the second frame only when ``second``. One loop
    per case, each without branches (the division by r is selected, not skipped), so that it vectorizes."""
    cdef Py_ssize_t i
    cdef double x, y, z, r, nx, ny, nz
    if perspective:
        for i in range(lo, hi):
            x, y, z = ex - P[3 * i], ey - P[3 * i + 1], ez - P[3 * i + 2]
            r = sqrt(x * x + y * y + z * z)
            nx, ny, nz = x / r, y / r, z / r
            if r > 0.0:
                x, y, z = nx, ny, nz
            if second:
                _frame_one(i, x, y, z, N, Nc, e1, e2, k1, k2, ce1, ce2, ck1, ck2, True, ndotv, ndotv_c, u, w2, kr,
                           u_c, w2_c, kr_c)
            else:
                _frame_one(i, x, y, z, N, Nc, e1, e2, k1, k2, ce1, ce2, ck1, ck2, False, ndotv, ndotv_c, u, w2, kr,
                           u_c, w2_c, kr_c)
    else:
        for i in range(lo, hi):
            if second:
                _frame_one(i, -fx, -fy, -fz, N, Nc, e1, e2, k1, k2, ce1, ce2, ck1, ck2, True, ndotv, ndotv_c, u, w2,
                           kr, u_c, w2_c, kr_c)
            else:
                _frame_one(i, -fx, -fy, -fz, N, Nc, e1, e2, k1, k2, ce1, ce2, ck1, ck2, False, ndotv, ndotv_c, u, w2,
                           kr, u_c, w2_c, kr_c)


def frame_fields(const double[:, ::1] P, const double[:, ::1] N, const double[:, ::1] Nc,
                 const double[:, ::1] e1, const double[:, ::1] e2, const double[::1] k1, const double[::1] k2,
                 const double[:, ::1] ce1, const double[:, ::1] ce2, const double[::1] ck1, const double[::1] ck2,
                 const double[::1] eye, const double[::1] forward, bint perspective, double[::1] ndotv,
                 double[::1] ndotv_c, double[::1] u, double[::1] w2, double[::1] kr, double[::1] u_c,
                 double[::1] w2_c, double[::1] kr_c):
    """Per vertex of P (n, 3), of the unit view vector v toward the eye: n.v for the normals N,
    n_c.v for the contour normals ``Nc``, its frame coordinates u = v.e1, w2 = v.e2,
    kr sin^2(theta) = k1 u^2 + k2 w2^2, and u_c, w2_c, kr_c, the same in a second curvature frame
    (ce1, ce2, ck1, ck2). Every output (n,). The second frame's outputs may be the first's arrays
    (then they end with the second frame's values, as when written one after the other)."""
    cdef Py_ssize_t n = P.shape[0], nt = threads_for(3 * n), c
    cdef bint shared
    if n == 0:
        return
    shared = &u_c[0] == &u[0] or &w2_c[0] == &w2[0] or &kr_c[0] == &kr[0]
    cdef const double *pP = &P[0, 0]
    cdef const double *pN = &N[0, 0]
    cdef const double *pNc = &Nc[0, 0]
    cdef const double *pe1 = &e1[0, 0]
    cdef const double *pe2 = &e2[0, 0]
    cdef const double *pce1 = &ce1[0, 0]
    cdef const double *pce2 = &ce2[0, 0]
    for c in prange(nt, nogil=True, schedule="static", num_threads=nt):
        if not shared:  # one pass over both frames
            _frame_range(c * n // nt, (c + 1) * n // nt, pP, pN, pNc, pe1, pe2, &k1[0], &k2[0], pce1, pce2,
                         &ck1[0], &ck2[0], eye[0], eye[1], eye[2], forward[0], forward[1], forward[2], perspective,
                         True, &ndotv[0], &ndotv_c[0], &u[0], &w2[0], &kr[0], &u_c[0], &w2_c[0], &kr_c[0])
        else:  # the first frame, then the second over it (n.v written twice, the same)
            _frame_range(c * n // nt, (c + 1) * n // nt, pP, pN, pNc, pe1, pe2, &k1[0], &k2[0], pce1, pce2,
                         &ck1[0], &ck2[0], eye[0], eye[1], eye[2], forward[0], forward[1], forward[2], perspective,
                         False, &ndotv[0], &ndotv_c[0], &u[0], &w2[0], &kr[0], &u_c[0], &w2_c[0], &kr_c[0])
            _frame_range(c * n // nt, (c + 1) * n // nt, pP, pN, pNc, pce1, pce2, &ck1[0], &ck2[0], pce1, pce2,
                         &ck1[0], &ck2[0], eye[0], eye[1], eye[2], forward[0], forward[1], forward[2], perspective,
                         False, &ndotv[0], &ndotv_c[0], &u_c[0], &w2_c[0], &kr_c[0], &u_c[0], &w2_c[0], &kr_c[0])


cdef void _sc_range(Py_ssize_t lo, Py_ssize_t hi, const_dp k1, const_dp k2, const_dp C, const_dp u, const_dp w2,
                    const_dp ndotv, double threshold, double fade, out_dp test, out_dp strength) noexcept nogil:
    """:func:`sc_fields` for the vertices lo <= i < hi."""
    cdef Py_ssize_t i
    cdef double a, b, s2, cw, tau, tau2_s2, num, den, total
    for i in range(lo, hi):
        a, b = u[i], w2[i]
        s2 = a * a + b * b
        cw = ((C[4 * i] * a + 3.0 * C[4 * i + 1] * b) * a + 3.0 * C[4 * i + 2] * b * b) * a + C[4 * i + 3] * (b * b * b)
        tau = (k2[i] - k1[i]) * a * b
        tau2_s2 = tau * tau / s2 if s2 > 0.0 else 0.0
        num = cw - 2.0 * tau2_s2 * ndotv[i]
        den = ndotv[i] * s2
        test[i] = num - den * threshold
        total = num + den * fade
        strength[i] = _min(num / total, 1.0) if num > 0.0 and total > 0.0 else 0.0


def sc_fields(const double[::1] k1, const double[::1] k2, const double[:, ::1] C, const double[::1] u,
              const double[::1] w2, const double[::1] ndotv, double threshold, double fade, double[::1] test,
              double[::1] strength):
    """Suggestive-contour test num - den * threshold and strength num / (num + den * fade) in [0, 1],
    per vertex, for tan(theta) D_w kr = num / den (see ViewFields.sc_test). C (n, 4) the curvature
    derivative tensor, the others (n,); test and strength distinct arrays."""
    cdef Py_ssize_t n = k1.shape[0], nt = threads_for(n), c
    if n == 0:
        return
    for c in prange(nt, nogil=True, schedule="static", num_threads=nt):
        _sc_range(c * n // nt, (c + 1) * n // nt, &k1[0], &k2[0], &C[0, 0], &u[0], &w2[0], &ndotv[0], threshold,
                  fade, &test[0], &strength[0])


cdef scalar_void _project_range(Py_ssize_t lo, Py_ssize_t hi, const_dp P, const_dp eye, const_dp rot, bint perspective,
                         double focal, double cx, double cy, out_dp px, out_dp z) noexcept nogil:
    """:func:`project_points` for the points lo <= i < hi."""
    cdef Py_ssize_t i
    cdef double x, y, d, vx, vy, vz, s
    cdef double ex = eye[0], ey = eye[1], ez = eye[2]
    cdef double r0 = rot[0], r1 = rot[1], r2 = rot[2], r3 = rot[3], r4 = rot[4], r5 = rot[5]
    cdef double r6 = rot[6], r7 = rot[7], r8 = rot[8]
    if perspective:
        for i in range(lo, hi):
            x, y, d = P[3 * i] - ex, P[3 * i + 1] - ey, P[3 * i + 2] - ez
            vx = r0 * x + r1 * y + r2 * d
            vy = r3 * x + r4 * y + r5 * d
            vz = r6 * x + r7 * y + r8 * d
            s = focal / vz
            px[2 * i] = cx + s * vx
            px[2 * i + 1] = cy - s * vy
            z[i] = vz
    else:
        for i in range(lo, hi):
            x, y, d = P[3 * i] - ex, P[3 * i + 1] - ey, P[3 * i + 2] - ez
            vx = r0 * x + r1 * y + r2 * d
            vy = r3 * x + r4 * y + r5 * d
            vz = r6 * x + r7 * y + r8 * d
            px[2 * i] = cx + focal * vx
            px[2 * i + 1] = cy - focal * vy
            z[i] = vz


def project_points(const double[:, ::1] P, const double[::1] eye, const double[:, ::1] rot, bint perspective,
                   double focal, double cx, double cy, double[:, ::1] px, double[::1] z):
    """Pixels px (N, 2) and view depth z (N,) of world points P (N, 3) (see Camera.project):
    eye (3,), rot (3, 3) world to view."""
    cdef Py_ssize_t n = P.shape[0], nt = threads_for(3 * n), c
    if n == 0:
        return
    for c in prange(nt, nogil=True, schedule="static", num_threads=nt):
        _project_range(c * n // nt, (c + 1) * n // nt, &P[0, 0], &eye[0], &rot[0, 0], perspective, focal, cx, cy,
                       &px[0, 0], &z[0])


cdef void _densify_count_range(Py_ssize_t lo, Py_ssize_t hi, const_dp X, const_bp same, double step, double cap,
                               out_ip pieces) noexcept nogil:
    """:func:`densify_count` for lo <= i < hi."""
    cdef Py_ssize_t i
    cdef double dx, dy, d
    cdef long long c
    for i in range(lo, hi):
        if not same[i]:
            pieces[i] = 0
            continue
        dx, dy = X[2 * i + 2] - X[2 * i], X[2 * i + 3] - X[2 * i + 1]
        d = sqrt(dx * dx + dy * dy)
        if not d < INFINITY:
            d = 0.0
        d = _min(d, cap * step)
        c = <long long>ceil(d / step)
        pieces[i] = 1 if 1 > c else c


def densify_count(const double[:, ::1] X, const unsigned char[::1] same, double step, double cap,
                  long long[::1] pieces):
    """pieces[i] = parts to cut segment (i, i + 1) into so each is <= step px: ceil(len / step) >= 1,
    with len capped at cap * step (non-finite: 1); 0 where ``same[i]`` is False. X : (N, 2) pixels,
    same, pieces (N - 1,)."""
    cdef Py_ssize_t n = same.shape[0], nt = threads_for(2 * X.shape[0]), c
    if n == 0:
        return
    for c in prange(nt, nogil=True, schedule="static", num_threads=nt):
        _densify_count_range(c * n // nt, (c + 1) * n // nt, &X[0, 0], &same[0], step, cap, &pieces[0])


cdef scalar_void _densify_range(Py_ssize_t lo, Py_ssize_t hi, Py_ssize_t n, Py_ssize_t nc, const_dp A, const_ip start,
                         const_ip pieces, out_dp out) noexcept nogil:
    """:func:`densify` for the points lo <= i < hi of n; A (n, nc), out (., nc)."""
    cdef Py_ssize_t i, c
    cdef long long s, p, j
    cdef double t
    for i in range(lo, hi):
        s = start[i]
        p = pieces[i] if i < n - 1 else 0
        for c in range(nc):
            out[s * nc + c] = A[i * nc + c]
        for j in range(1, p):
            t = <double>j / <double>p
            for c in range(nc):
                out[(s + j) * nc + c] = A[i * nc + c] + t * (A[(i + 1) * nc + c] - A[i * nc + c])


def densify(const double[:, ::1] A, const long long[::1] start, const long long[::1] pieces, double[:, ::1] out):
    """Linear samples of the columns of A (N, c): point i emits max(pieces[i], 1) rows from
    out[start[i]], at t = j / pieces[i]; the last point emits itself. pieces (N - 1,)."""
    cdef Py_ssize_t n = A.shape[0], nc = A.shape[1], nt = threads_for(n * nc), c
    if n == 0 or nc == 0:
        return
    for c in prange(nt, nogil=True, schedule="static", num_threads=nt):
        _densify_range(c * n // nt, (c + 1) * n // nt, n, nc, &A[0, 0], &start[0],
                       &pieces[0] if n > 1 else NULL, &out[0, 0])


cdef void _view_curvature_range(Py_ssize_t lo, Py_ssize_t hi, const_dp k1, const_dp k2, const_dp e1, const_dp e2,
                                const_dp u, const_dp w2, const_dp ndotv, double threshold, out_dp q1, out_dp t1,
                                out_dp stretch, out_dp test, out_dp strength) noexcept nogil:
    """:func:`view_curvature` for the vertices lo <= i < hi."""
    cdef Py_ssize_t i
    cdef int c
    cdef double s, wu, wv, g, q11, q12, q21, q22, a, b, d, half, lam, x1, y1, x2, y2, sx, sy, nrm, ws
    cdef double px, py, st, q, q2
    for i in range(lo, hi):
        s = sqrt(u[i] * u[i] + w2[i] * w2[i])
        if s > 1e-12:
            wu, wv = u[i] / s, w2[i] / s
        else:
            wu, wv = 1.0, 0.0
        g = 1.0 / _max(fabs(ndotv[i]), 1e-3) - 1.0
        q11, q12 = k1[i] * (1 + g * wu * wu), k1[i] * g * wu * wv
        q21, q22 = k2[i] * g * wu * wv, k2[i] * (1 + g * wv * wv)
        a, b, d = q11 * q11 + q21 * q21, q11 * q12 + q21 * q22, q12 * q12 + q22 * q22
        half = 0.5 * (a - d)
        lam = 0.5 * (a + d) + sqrt(half * half + b * b)
        x1, y1, x2, y2 = b, lam - a, lam - d, b  # eigenvector of [[a, b], [b, d]], better row
        if x1 * x1 + y1 * y1 >= x2 * x2 + y2 * y2:
            sx, sy = x1, y1
        else:
            sx, sy = x2, y2
        nrm = sqrt(sx * sx + sy * sy)
        if nrm > 0:
            sx, sy = sx / nrm, sy / nrm
        else:
            sx, sy = 1.0, 0.0
        ws = sx * wu + sy * wv
        px, py = sx + g * ws * wu, sy + g * ws * wv
        st = sqrt(px * px + py * py)
        q = sqrt(lam)
        q1[i] = q
        stretch[i] = st
        q2 = q * q
        test[i] = q2 - threshold
        strength[i] = 1.0 - threshold / q2 if q2 > threshold else 0.0
        for c in range(3):
            t1[3 * i + c] = (px * e1[3 * i + c] + py * e2[3 * i + c]) / st


def view_curvature(const double[::1] k1, const double[::1] k2, const double[:, ::1] e1, const double[:, ::1] e2,
                   const double[::1] u, const double[::1] w2, const double[::1] ndotv, double threshold,
                   double[::1] q1, double[:, ::1] t1, double[::1] stretch, double[::1] test, double[::1] strength):
    """Judd et al. 2007 per vertex: q1 = largest singular value of Q = S P^-1, the unit surface
    direction t1 (n, 3) of P^-1 s1 (s1 its right singular vector) and the stretch |P^-1 s1|; the
    apparent ridge test q1^2 - threshold and strength 1 - threshold / q1^2 where the test holds
    (else 0). The others (n,); the outputs distinct arrays.

    In the principal frame with unit tangent view w = (wu, wv): P^-1 = I + (sec - 1) w w^T.
    """
    cdef Py_ssize_t n = k1.shape[0], nt = threads_for(n), c
    if n == 0:
        return
    for c in prange(nt, nogil=True, schedule="static", num_threads=nt):
        _view_curvature_range(c * n // nt, (c + 1) * n // nt, &k1[0], &k2[0], &e1[0, 0], &e2[0, 0], &u[0], &w2[0],
                              &ndotv[0], threshold, &q1[0], &t1[0, 0], &stretch[0], &test[0], &strength[0])
