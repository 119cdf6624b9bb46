# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Kernels of lines3d.visibility: the depth-buffer rasterizer (clipped at the near plane, drawn in
CHUNKS parallel chunks merged in chunk order), the per-pixel reach of a visible sample (a separable
neighbourhood maximum) and the per-sample visibility test.

Conventions are the front's (see lines3d.visibility): pixel centres at (j + 0.5, i + 0.5), x right and
y down; the buffer key is 1/z (perspective) or -z (orthographic), larger is nearer. Every parallel
iteration writes only its own outputs, so results do not depend on the number of threads. min and
max are Python's (the first argument unless the second compares greater or less), as numba's were,
so NaNs fall where they did.

The parallel loops run over blocks of elements (or rows), each block a call of a serial function
that takes the camera and the arrays' data by value: in the loop body of an OpenMP region, the
values it shares live in memory that any store might alias, so the compiler would reload them all
after every store.
"""
from cython.parallel cimport prange

from libc.math cimport fabs, isfinite, sqrt, INFINITY, NAN
from libc.stdint cimport int64_t, uint8_t

from lines3d.compiled.parallel cimport threads_for

#: The faces are rasterized in this many chunks, in parallel, each into its own buffer, merged in
#: chunk order: the result does not depend on the number of threads.
cdef enum:
    CHUNKS_ = 2
    BLOCK = 4096  # points per block of the parallel per-point loops
CHUNKS = CHUNKS_


cdef struct View:
    double ex, ey, ez  # the eye
    double r00, r01, r02, r10, r11, r12, r20, r21, r22  # world -> view rotation, by rows
    bint perspective
    double focal, cx, cy  # pixels (per unit depth, or per world unit), image centre


cdef struct Vec2:
    double x, y


cdef struct Vec3:
    double x, y, z


cdef struct Edge:
    double ax, ay, bx, by  # the endpoints, in canonical order
    double s  # 1.0 if kept as given, -1.0 if swapped


cdef View _view(const double[::1] eye, const double[:, ::1] rot, bint perspective, double focal, double cx,
                double cy) noexcept nogil:
    """The camera as the loops take it (its arrays' values in a struct passed by value)."""
    cdef View cam
    cam.ex, cam.ey, cam.ez = eye[0], eye[1], eye[2]
    cam.r00, cam.r01, cam.r02 = rot[0, 0], rot[0, 1], rot[0, 2]
    cam.r10, cam.r11, cam.r12 = rot[1, 0], rot[1, 1], rot[1, 2]
    cam.r20, cam.r21, cam.r22 = rot[2, 0], rot[2, 1], rot[2, 2]
    cam.perspective, cam.focal, cam.cx, cam.cy = perspective, focal, cx, cy
    return cam


cdef inline double _max(double a, double b) noexcept nogil:
    """Python's max(a, b)."""
    return b if b > a else a


cdef inline double _min(double a, double b) noexcept nogil:
    """Python's min(a, b)."""
    return b if b < a else a


cdef inline Vec3 _to_view(const double* p, View cam) noexcept nogil:
    """View coordinates (x, y, z) of the world point p[0:3]."""
    cdef double px = p[0] - cam.ex, py = p[1] - cam.ey, pz = p[2] - cam.ez
    cdef Vec3 out
    out.x = cam.r00 * px + cam.r01 * py + cam.r02 * pz
    out.y = cam.r10 * px + cam.r11 * py + cam.r12 * pz
    out.z = cam.r20 * px + cam.r21 * py + cam.r22 * pz
    return out


cdef inline Vec2 _project(double x, double y, double z, View cam) noexcept nogil:
    """Screen position of the view point (x, y, z)."""
    cdef double s = cam.focal / z if cam.perspective else cam.focal
    cdef Vec2 out
    out.x = cam.cx + s * x
    out.y = cam.cy - s * y
    return out


cdef inline Edge _canonical(double ax, double ay, double bx, double by) noexcept nogil:
    """An edge's endpoints in a canonical order, so that both triangles sharing it evaluate
    bitwise-opposite values."""
    cdef Edge e
    if ax < bx or (ax == bx and ay <= by):
        e.ax, e.ay, e.bx, e.by, e.s = ax, ay, bx, by, 1.0
    else:
        e.ax, e.ay, e.bx, e.by, e.s = bx, by, ax, ay, -1.0
    return e


cdef struct Span:
    Py_ssize_t first, last  # empty when first > last


cdef inline Span _span(double a, double b, Py_ssize_t n) noexcept nogil:
    """The integers k in [max(ceil(a), 0), min(floor(b), n - 1)] (empty if a or b is NaN), without
    ceil and floor (which take a dozen instructions each without SSE4.1): they are only needed where
    the bounds lie within [0, n - 1], where a cast does."""
    cdef Span out
    out.first = 1
    out.last = 0
    if not (a <= n - 1.0 and b >= 0.0):  # NaN, or wholly beside the image: ceil(a) > n - 1 or floor(b) < 0
        return out
    out.first = 0
    if a > 0.0:  # 0 < a <= n - 1
        out.first = <Py_ssize_t>a
        if out.first < a:
            out.first += 1
    out.last = n - 1
    if b < n - 1.0:  # 0 <= b < n - 1
        out.last = <Py_ssize_t>b
    return out


cdef inline void _triangle(double x0, double y0, double a0, double x1, double y1, double a1, double x2, double y2,
                           double a2, double* key, double* grad, Py_ssize_t height, Py_ssize_t width,
                           bint cull) noexcept nogil:
    """Draw one screen triangle with per-vertex key ``a`` (1/z or -z; larger is nearer) into ``key``
    (height, width, row-major).

    Where it wins a pixel it writes ``grad[i, j] = |grad a|`` (per pixel). With ``cull``, a back
    face (positive signed area: clockwise on screen, x right and y down) is not drawn.
    """
    cdef double area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
    if cull and area > 0.0:
        return
    # pixel centres j + 0.5 inside the bounding box, clamped to the image
    cdef Span cols = _span(_min(_min(x0, x1), x2) - 0.5, _max(_max(x0, x1), x2) - 0.5, width)
    if cols.first > cols.last:
        return
    cdef Span rows = _span(_min(_min(y0, y1), y2) - 0.5, _max(_max(y0, y1), y2) - 0.5, height)
    if rows.first > rows.last:
        return
    if not (fabs(area) > 0.0 and fabs(area) < INFINITY):
        return  # zero-area, NaN or overflowing triangle
    _fill(x0, y0, a0, x1, y1, a1, x2, y2, a2, area, rows, cols, key, grad, width)


cdef void _fill(double x0, double y0, double a0, double x1, double y1, double a1, double x2, double y2, double a2,
                double area, Span rows, Span cols, double* key, double* grad, Py_ssize_t width) noexcept nogil:
    """The pixel loop of :func:`_triangle` over rows x cols (a function of its own: its registers are
    allocated apart from the setup's)."""
    cdef double orient = 1.0 if area > 0.0 else -1.0
    cdef Edge e0 = _canonical(x1, y1, x2, y2)  # the edge opposite vertex 0
    cdef Edge e1 = _canonical(x2, y2, x0, y0)
    cdef Edge e2 = _canonical(x0, y0, x1, y1)
    cdef double s0 = orient * e0.s, s1 = orient * e1.s, s2 = orient * e2.s
    # each edge function w = s * ((bx - ax) * (py - ay) - (by - ay) * (px - ax)), its factors that do not
    # change along a row computed once per row (the same operations, so the same values): gcc leaves FP
    # arithmetic in the loop it is written in (without -fno-trapping-math it might trap)
    cdef double dx0 = e0.bx - e0.ax, dy0 = e0.by - e0.ay, dx1 = e1.bx - e1.ax, dy1 = e1.by - e1.ay
    cdef double dx2 = e2.bx - e2.ax, dy2 = e2.by - e2.ay, r0, r1, r2
    cdef double g = -1.0  # computed on the first pixel won
    cdef double py, px, w0, w1, w2, total, num, gx, gy
    cdef Py_ssize_t i, j, jl = cols.first, jh = cols.last
    cdef double* krow
    cdef double* grow
    for i in range(rows.first, rows.last + 1):
        py = i + 0.5
        r0 = dx0 * (py - e0.ay)
        r1 = dx1 * (py - e1.ay)
        r2 = dx2 * (py - e2.ay)
        krow = key + i * width
        grow = grad + i * width
        px = jl + 0.5
        for j in range(jl, jh + 1):
            w0 = s0 * (r0 - dy0 * (px - e0.ax))
            w1 = s1 * (r1 - dy1 * (px - e1.ax))
            w2 = s2 * (r2 - dy2 * (px - e2.ax))
            px += 1.0  # j + 1.5 from here on: exact, as every j + 0.5 is
            if w0 < 0.0 or w1 < 0.0 or w2 < 0.0:
                continue
            total = w0 + w1 + w2
            num = w0 * a0 + w1 * a1 + w2 * a2  # key = num / total, tested without dividing
            if not (total > 0.0 and num > krow[j] * total):
                continue
            if g < 0.0:
                gx = ((a1 - a0) * (y2 - y0) - (a2 - a0) * (y1 - y0)) / area
                gy = ((a2 - a0) * (x1 - x0) - (a1 - a0) * (x2 - x0)) / area
                g = sqrt(gx * gx + gy * gy)
            krow[j] = num / total
            grow[j] = g


cdef void _rasterize_range(const double* vs, const double* points, const int64_t* faces, Py_ssize_t t0,
                           Py_ssize_t t1, double near, View cam, double* key, double* grad, Py_ssize_t height,
                           Py_ssize_t width, bint cull) noexcept nogil:
    """Draw faces[t0:t1] (faces (m, 3)) into the max-buffer key (1/z or -z) and its slope buffer grad
    (height, width); with ``cull``, the front faces only (see :func:`_triangle`).

    vs : (n, 4) screen x, screen y, key, 1 if usable as is (finite and z >= near); points : (n, 3),
    whose view coordinates the near-plane clip recomputes. All row-major.
    """
    cdef double poly[4][3]
    cdef int64_t idx[3]
    cdef Py_ssize_t t, k, m
    cdef int64_t a, b, c, p, q, u, w
    cdef const double* va
    cdef const double* vb
    cdef const double* vc
    cdef double inside, s, x, y
    cdef Vec3 pu, pw
    cdef Vec2 uv
    cdef bint pin, qin
    for t in range(t0, t1):
        a = faces[3 * t]
        b = faces[3 * t + 1]
        c = faces[3 * t + 2]
        va = vs + 4 * a
        vb = vs + 4 * b
        vc = vs + 4 * c
        inside = va[3] + vb[3] + vc[3]  # NaN if a vertex is not finite
        if inside == 3.0:
            _triangle(va[0], va[1], va[2], vb[0], vb[1], vb[2], vc[0], vc[1], vc[2], key, grad, height, width, cull)
            continue
        if not (inside > 0.0) or a == b or b == c or c == a:
            continue  # wholly behind the near plane, not finite, or degenerate
        # Sutherland-Hodgman against z >= near; a crossing edge is cut with its endpoints in
        # vertex-index order so the two faces sharing it get the very same cut point.
        m = 0
        idx[0] = a
        idx[1] = b
        idx[2] = c
        for k in range(3):
            p = idx[k]
            q = idx[(k + 1) % 3]
            pin = vs[4 * p + 3] == 1.0
            qin = vs[4 * q + 3] == 1.0
            if pin:
                poly[m][0] = vs[4 * p]
                poly[m][1] = vs[4 * p + 1]
                poly[m][2] = vs[4 * p + 2]
                m += 1
            if pin != qin:
                if p < q:
                    u = p
                    w = q
                else:
                    u = q
                    w = p
                pu = _to_view(points + 3 * u, cam)
                pw = _to_view(points + 3 * w, cam)
                s = (near - pu.z) / (pw.z - pu.z)
                x = pu.x + s * (pw.x - pu.x)
                y = pu.y + s * (pw.y - pu.y)
                uv = _project(x, y, near, cam)
                poly[m][0] = uv.x
                poly[m][1] = uv.y
                poly[m][2] = 1.0 / near if cam.perspective else -near
                m += 1
        for k in range(1, m - 1):
            _triangle(poly[0][0], poly[0][1], poly[0][2], poly[k][0], poly[k][1], poly[k][2],
                      poly[k + 1][0], poly[k + 1][1], poly[k + 1][2], key, grad, height, width, False)


cdef void _view_block(const double* points, double* vs, Py_ssize_t v0, Py_ssize_t v1, View cam) noexcept nogil:
    """vs[v, 0:3] = the view coordinates of points[v] for v in [v0, v1)."""
    cdef Py_ssize_t v
    cdef Vec3 p
    for v in range(v0, v1):
        p = _to_view(points + 3 * v, cam)
        vs[4 * v] = p.x
        vs[4 * v + 1] = p.y
        vs[4 * v + 2] = p.z


cdef void _screen_block(double* vs, Py_ssize_t v0, Py_ssize_t v1, double near, View cam) noexcept nogil:
    """vs[v] from view (x, y, z) to screen x, screen y, key, 1 if usable as is (finite and z >= near),
    0 if finite and nearer, NaN if not finite; for v in [v0, v1)."""
    cdef Py_ssize_t v
    cdef double x, y, z
    cdef Vec2 uv
    cdef bint finite
    for v in range(v0, v1):
        x = vs[4 * v]
        y = vs[4 * v + 1]
        z = vs[4 * v + 2]
        uv = _project(x, y, z, cam)
        vs[4 * v] = uv.x
        vs[4 * v + 1] = uv.y
        vs[4 * v + 2] = 1.0 / z if cam.perspective else -z
        finite = isfinite(x) and isfinite(y) and isfinite(z)
        vs[4 * v + 3] = (1.0 if z >= near else 0.0) if finite else NAN


cdef inline void _nearest(const double* keys, const double* grads, Py_ssize_t j, Py_ssize_t size, double* a,
                          double* g) noexcept nogil:
    """The nearest of the CHUNKS keys of pixel j and its slope (an earlier chunk's on ties)."""
    cdef Py_ssize_t cc, at
    a[0] = keys[j]
    g[0] = grads[j]
    for cc in range(1, CHUNKS_):
        at = cc * size + j
        if keys[at] > a[0]:
            a[0] = keys[at]
            g[0] = grads[at]


cdef void _merge_row(const double* keys, const double* grads, double* depth, double* slope, Py_ssize_t i,
                     Py_ssize_t size, Py_ssize_t width, bint perspective) noexcept nogil:
    """Row i of depth and slope from the CHUNKS buffers keys and grads (each ``size`` = h * w values)."""
    cdef Py_ssize_t j
    cdef double a, g, d
    if perspective:
        for j in range(i * width, (i + 1) * width):
            _nearest(keys, grads, j, size, &a, &g)
            if a > 0.0:
                d = 1.0 / a
                depth[j] = d
                slope[j] = g * (d * d)  # |dz| = z^2 |d(1/z)|
            else:
                depth[j] = INFINITY
                slope[j] = 0.0
    else:
        for j in range(i * width, (i + 1) * width):
            _nearest(keys, grads, j, size, &a, &g)
            depth[j] = -a
            slope[j] = g


def rasterize(const double[:, ::1] points, const int64_t[:, ::1] faces, const double[::1] eye,
              const double[:, ::1] rot, double near_fraction, bint perspective, double focal, double cx, double cy,
              bint solid, double[:, ::1] depth, double[:, ::1] slope, double[:, ::1] vs, double[:, :, ::1] keys,
              double[:, :, ::1] grads):
    """Rasterize faces (m, 3) over world points (n, 3) into depth and slope (both (h, w)).

    Every pixel of ``depth`` and ``slope`` is written (they may come uninitialized).
    ``solid``: the mesh is closed and outward (:meth:`lines3d.mesh.Mesh.solid`); back faces are
    then skipped when every point is finite and beyond the near plane, which puts the eye outside
    every component, so that the nearest surface on every ray is a front face.
    vs (n, 4), keys and grads (CHUNKS, h, w) are work arrays (any content).
    The faces are drawn in CHUNKS parallel chunks, each into its own buffer; the buffers are merged
    in chunk order, a later chunk winning only where strictly nearer, as one pass would.
    Returns (the near plane used, whether back faces were skipped).
    """
    cdef Py_ssize_t n = points.shape[0], m = faces.shape[0], height = depth.shape[0], width = depth.shape[1]
    cdef Py_ssize_t size = height * width, nb = (n + BLOCK - 1) // BLOCK, v, b, c, i, px
    if keys.shape[0] != CHUNKS_ or grads.shape[0] != CHUNKS_ or vs.shape[0] < n or vs.shape[1] != 4 \
            or keys.shape[1] != height or keys.shape[2] != width or grads.shape[1] != height \
            or grads.shape[2] != width or slope.shape[0] != height or slope.shape[1] != width:
        raise ValueError("rasterize: arrays of the wrong shapes")
    cdef View cam = _view(eye, rot, perspective, focal, cx, cy)
    cdef double near = 0.0, lowest = INFINITY, z, empty = 0.0 if perspective else -INFINITY  # the empty key
    cdef bint cull
    cdef const double* P = &points[0, 0] if n > 0 else NULL
    cdef const int64_t* F = &faces[0, 0] if m > 0 else NULL
    cdef double* VS = &vs[0, 0] if n > 0 else NULL
    cdef double* K = &keys[0, 0, 0] if size > 0 else NULL
    cdef double* G = &grads[0, 0, 0] if size > 0 else NULL
    cdef double* key
    cdef double* grad
    cdef int vertex_threads = threads_for(n), pixel_threads = threads_for(size)
    # the chunks' work includes their whole buffers: on every thread unless both are small
    cdef int chunk_threads = threads_for(m + size)
    with nogil:
        for b in prange(nb, schedule="static", num_threads=vertex_threads):  # view coordinates first, in vs
            _view_block(P, VS, b * BLOCK, n if (b + 1) * BLOCK > n else (b + 1) * BLOCK, cam)
        for v in range(n):
            z = VS[4 * v + 2]
            if perspective and z < INFINITY:
                near = _max(near, z)
            lowest = _min(lowest, z) if isfinite(z) and isfinite(VS[4 * v]) and isfinite(VS[4 * v + 1]) \
                else -INFINITY
        if perspective:
            near = near_fraction * near if near > 0.0 else INFINITY  # nothing in front: draw nothing
        cull = solid and lowest >= near and near < INFINITY
        for b in prange(nb, schedule="static", num_threads=vertex_threads):  # then screen x, y, key, usable
            _screen_block(VS, b * BLOCK, n if (b + 1) * BLOCK > n else (b + 1) * BLOCK, near, cam)
        if size > 0:
            for c in prange(CHUNKS_, schedule="static", num_threads=chunk_threads):
                key = K + c * size
                grad = G + c * size
                for px in range(size):
                    key[px] = empty
                    grad[px] = 0.0
                _rasterize_range(VS, P, F, c * m // CHUNKS_, (c + 1) * m // CHUNKS_, near, cam, key, grad, height,
                                 width, cull)
            for i in prange(height, schedule="static", num_threads=pixel_threads):
                _merge_row(K, G, &depth[0, 0], &slope[0, 0], i, size, width, perspective)
    return near, cull


cdef void _visible_block(const double* points, uint8_t* out, Py_ssize_t k0, Py_ssize_t k1, View cam, double near,
                         const double* reach, Py_ssize_t height, Py_ssize_t width) noexcept nogil:
    """out[k] for k in [k0, k1): see :func:`visible`."""
    cdef Py_ssize_t k
    cdef Vec3 p
    cdef Vec2 uv
    for k in range(k0, k1):
        p = _to_view(points + 3 * k, cam)
        if not (isfinite(p.x) and isfinite(p.y) and p.z >= near and p.z < INFINITY):
            out[k] = False  # behind the near plane, or not a point
            continue
        uv = _project(p.x, p.y, p.z, cam)
        if not (uv.x >= 0.0 and uv.x < width and uv.y >= 0.0 and uv.y < height):
            out[k] = True  # outside the image: nothing drawn can hide it
            continue
        out[k] = p.z <= reach[<Py_ssize_t>uv.y * width + <Py_ssize_t>uv.x]


def visible(const double[:, ::1] points, const double[::1] eye, const double[:, ::1] rot, double near,
            bint perspective, double focal, double cx, double cy, const double[:, ::1] reach, uint8_t[::1] out):
    """out[k] = sample k's view depth <= reach at its pixel (see DepthBuffer.visible); points (k, 3),
    reach (h, w), out (k,) bool as uint8. Samples behind the near plane or not finite are not
    visible; samples outside the image are."""
    cdef Py_ssize_t height = reach.shape[0], width = reach.shape[1], n = points.shape[0]
    cdef Py_ssize_t nb = (n + BLOCK - 1) // BLOCK, b
    if out.shape[0] < n:
        raise ValueError("visible: out is shorter than points")
    if n == 0:
        return
    cdef View cam = _view(eye, rot, perspective, focal, cx, cy)
    cdef const double* R = &reach[0, 0] if height > 0 and width > 0 else NULL  # read inside the image only
    with nogil:
        for b in prange(nb, schedule="static", num_threads=threads_for(n)):
            _visible_block(&points[0, 0], &out[0], b * BLOCK, n if (b + 1) * BLOCK > n else (b + 1) * BLOCK, cam,
                           near, R, height, width)


cdef void _bias_row(const double* depth, const double* slope, double* biased, double* rows, Py_ssize_t width,
                    bint perspective, double slope_factor, double unit, Py_ssize_t reach_x) noexcept nogil:
    """One row of :func:`reach`'s first pass: the biased depths into ``biased``, their maxima over
    2 reach_x + 1 columns into ``rows``."""
    cdef Py_ssize_t j, o
    cdef double d
    # plain loops, which the compiler vectorizes: b if d < inf else inf in one loop would not be
    # (without -fno-trapping-math it keeps b's arithmetic behind the comparison)
    if perspective:
        for j in range(width):
            biased[j] = depth[j] + slope_factor * slope[j] + unit * depth[j]
    else:
        for j in range(width):
            biased[j] = depth[j] + slope_factor * slope[j] + unit * 1.0
    for j in range(width):
        d = depth[j]
        biased[j] = biased[j] if (d == d) & (d != INFINITY) else INFINITY  # d < inf, as quiet comparisons
    if reach_x == 1:  # radius 1: the two passes below in one, each pixel's maxima in the same order
        rows[0] = _max(biased[0], biased[1])
        for j in range(1, width - 1):
            rows[j] = _max(_max(biased[j], biased[j + 1]), biased[j - 1])
        rows[width - 1] = _max(biased[width - 1], biased[width - 2])
        return
    for j in range(width):
        rows[j] = biased[j]
    for o in range(1, reach_x + 1):
        for j in range(width - o):
            rows[j] = _max(rows[j], biased[j + o])
        for j in range(o, width):
            rows[j] = _max(rows[j], biased[j - o])


cdef void _column_row(const double* rows, double* out, Py_ssize_t lo, Py_ssize_t hi, Py_ssize_t width) noexcept nogil:
    """out[j] = the maximum of rows[k, j] over the rows k in [lo, hi] (rows row-major, width wide), taken
    in row order."""
    cdef Py_ssize_t j, k
    cdef const double* r0 = rows + lo * width
    cdef const double* r1
    cdef const double* r2
    if hi - lo == 2:  # radius 1 inside the image: one pass
        r1 = r0 + width
        r2 = r1 + width
        for j in range(width):
            out[j] = _max(_max(r0[j], r1[j]), r2[j])
        return
    for j in range(width):
        out[j] = r0[j]
    for k in range(lo + 1, hi + 1):
        r1 = rows + k * width
        for j in range(width):
            out[j] = _max(out[j], r1[j])


def reach(const double[:, ::1] depth, const double[:, ::1] slope, bint perspective, double slope_factor, double unit,
          Py_ssize_t radius, double[:, ::1] rows, double[:, ::1] out):
    """out = max over the (2 radius + 1)^2 neighbourhood, clipped to the image, of
    depth + slope_factor * slope + unit * footprint (+inf at empty pixels), footprint = depth
    (perspective) or 1 (orthographic); depth, slope, rows and out (h, w). Separable: the row maxima
    go to ``rows`` (a work array), their column maxima to ``out``, whose rows hold the biased depths
    until then. Every inner loop runs along a row (vectorized)."""
    cdef Py_ssize_t height = depth.shape[0], width = depth.shape[1], i, at
    if rows.shape[0] != height or rows.shape[1] != width or out.shape[0] != height or out.shape[1] != width \
            or slope.shape[0] != height or slope.shape[1] != width:
        raise ValueError("reach: arrays of different shapes")
    if height == 0 or width == 0:
        return
    cdef Py_ssize_t reach_x = radius if radius < width - 1 else width - 1
    cdef int threads = threads_for(height * width)
    cdef const double* D = &depth[0, 0]
    cdef const double* S = &slope[0, 0]
    cdef double* W = &rows[0, 0]
    cdef double* O = &out[0, 0]
    with nogil:
        for i in prange(height, schedule="static", num_threads=threads):
            at = i * width
            _bias_row(D + at, S + at, O + at, W + at, width, perspective, slope_factor, unit, reach_x)
        for i in prange(height, schedule="static", num_threads=threads):
            _column_row(W, O + i * width, i - radius if i - radius > 0 else 0,
                        i + radius if i + radius < height - 1 else height - 1, width)
