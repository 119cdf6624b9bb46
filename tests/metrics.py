"""Distances between drawn polylines and an analytic locus, for line-class tests.

Every length is in world units; the gates of the tests are in units of the mean
edge length ``h``. The recipe (GEOMETRY.md, "Ground truth you can test against"):
resample the drawn lines every 0.1 h, sample the analytic locus densely, and
report mean / p95 distance from drawn to locus, precision@1h (fraction of drawn
length within 1 h of the locus) and coverage@1h (fraction of the locus within
1 h of a drawn line). Distances go to the nearest *segment* of a polyline, not
to its nearest sample, so the sampling step does not bias the mean.
"""
import numpy as np
from scipy.spatial import cKDTree


def as_polylines(lines):
    """A list of (k, 3) float arrays from an (n, 3) array (one polyline) or a list of them."""
    if isinstance(lines, np.ndarray) and lines.ndim == 2:
        lines = [lines]
    return [np.asarray(p, float).reshape(-1, 3) for p in lines if len(p)]


def sample_polylines(polys, step):
    """Points every ``step`` (world units) along each polyline, end points included.

    polys : list of (k, 3) float, or one (k, 3) array
    Returns (N, 3) float. The samples of one polyline are evenly spaced in arc
    length (spacing <= ``step``), so sample fractions are length fractions.
    A one-point polyline gives its point.
    """
    out = []
    for p in as_polylines(polys):
        if len(p) == 1:
            out.append(p)
            continue
        d = np.linalg.norm(np.diff(p, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(d)])
        n = max(int(np.ceil(s[-1] / step)), 1)
        t = np.linspace(0.0, s[-1], n + 1)
        out.append(np.stack([np.interp(t, s, p[:, k]) for k in range(3)], axis=1))
    return np.concatenate(out) if out else np.zeros((0, 3))


def _segments(polys):
    a, b = [], []
    for p in as_polylines(polys):
        if len(p) == 1:
            a.append(p), b.append(p)
        else:
            a.append(p[:-1]), b.append(p[1:])
    if not a:
        return np.zeros((0, 3)), np.zeros((0, 3))
    return np.concatenate(a), np.concatenate(b)


def distance_to_polylines(points, polys, k=8):
    """(n,) distance from each point to the nearest segment of ``polys``.

    points : (n, 3) float; polys : list of (k, 3) float (or an (m, 3) point cloud
    wrapped as one-point polylines by the caller).
    Candidates are the ``k`` segments with the nearest midpoints; with segments
    shorter than the distances of interest this is exact in practice (and it is
    never below the true distance). Returns +inf when ``polys`` is empty.
    """
    points = np.asarray(points, float).reshape(-1, 3)
    a, b = _segments(polys)
    if len(a) == 0:
        return np.full(len(points), np.inf)
    if len(points) == 0:
        return np.zeros(0)
    k = min(k, len(a))
    _, idx = cKDTree(0.5 * (a + b)).query(points, k=k)
    idx = idx.reshape(len(points), k)
    A, B = a[idx], b[idx]                        # (n, k, 3)
    ab = B - A
    L2 = np.einsum("nkd,nkd->nk", ab, ab)
    t = np.einsum("nkd,nkd->nk", points[:, None] - A, ab) / np.where(L2 > 0, L2, 1.0)
    t = np.clip(np.where(L2 > 0, t, 0.0), 0.0, 1.0)
    closest = A + t[..., None] * ab
    return np.linalg.norm(points[:, None] - closest, axis=2).min(axis=1)


def locus_metrics(drawn, locus, h, exclude=None, step=0.1, tol=1.0):
    """Compare drawn polylines with an analytic locus.

    Parameters
    ----------
    drawn : list of (k, 3) float
        The extracted polylines (world coordinates).
    locus : list of (k, 3) float
        The analytic locus as polylines, sampled densely (spacing <~ 0.1 h; it is
        resampled every ``step * h`` for coverage). Pass several loops as a list.
    h : float
        Mean edge length of the mesh: the unit of every result.
    exclude : callable, optional
        ``exclude(points (n, 3)) -> (n,) bool``, True for points to leave out of
        every statistic (e.g. 2-3 h bands at boundaries); applied to the drawn
        samples and to the locus samples alike.
    step : float
        Sampling step in units of h (default 0.1 h).
    tol : float
        Precision/coverage radius in units of h (default 1 h).

    Returns
    -------
    dict with, in units of h: ``mean``, ``p95``, ``max`` (drawn -> locus);
    fractions ``precision`` (drawn samples within ``tol`` of the locus) and
    ``coverage`` (locus samples within ``tol`` of a drawn line); and the
    lengths ``drawn_length`` / ``locus_length`` (units of h, after exclusion)
    and the sample counts ``n_drawn`` / ``n_locus``.
    An empty drawing gives mean = inf, precision = 0, coverage = 0.
    """
    drawn = as_polylines(drawn)
    locus = as_polylines(locus)
    ds = sample_polylines(drawn, step * h)
    ls = sample_polylines(locus, step * h)
    if exclude is not None:
        if len(ds):
            ds = ds[~np.asarray(exclude(ds), bool)]
        if len(ls):
            ls = ls[~np.asarray(exclude(ls), bool)]
    d = distance_to_polylines(ds, locus) / h
    c = distance_to_polylines(ls, drawn) / h
    has = len(d) > 0
    return {
        "mean": float(d.mean()) if has else np.inf,
        "p95": float(np.percentile(d, 95)) if has else np.inf,
        "max": float(d.max()) if has else np.inf,
        "precision": float(np.mean(d <= tol)) if has else 0.0,
        "coverage": float(np.mean(c <= tol)) if len(c) else 0.0,
        "drawn_length": len(ds) * step,
        "locus_length": len(ls) * step,
        "n_drawn": int(len(ds)),
        "n_locus": int(len(ls)),
    }


def format_metrics(m):
    """One-line summary of :func:`locus_metrics` for assertion messages."""
    return (f"mean {m['mean']:.4f}h p95 {m['p95']:.4f}h max {m['max']:.3f}h precision {m['precision']:.4f} "
            f"coverage {m['coverage']:.4f} (drawn {m['drawn_length']:.0f}h, locus {m['locus_length']:.0f}h)")


def circle_distance(points, center, normal, radius):
    """(n,) exact distance from points to the circle {|p - center| = radius, (p - center).normal = 0}."""
    p = np.asarray(points, float).reshape(-1, 3) - np.asarray(center, float)
    nrm = np.asarray(normal, float) / np.linalg.norm(normal)
    z = p @ nrm
    rho = np.linalg.norm(p - z[:, None] * nrm, axis=1)
    return np.hypot(rho - radius, z)


def circle_points(center, normal, radius, n=4096):
    """(n + 1, 3) closed polyline on a circle (first point repeated at the end)."""
    nrm = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(nrm, [1.0, 0.0, 0.0])
    if np.linalg.norm(a) < 0.5:
        a = np.cross(nrm, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(nrm, a)
    t = np.linspace(0.0, 2 * np.pi, n + 1)
    t[-1] = 0.0
    return np.asarray(center, float) + radius * (np.cos(t)[:, None] * a + np.sin(t)[:, None] * b)


def polyline_length(polys):
    """Total length of a list of (k, 3) polylines."""
    return float(sum(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in as_polylines(polys) if len(p) > 1))


# --- analytic loci ------------------------------------------------------------------------------
def split_loop(points, keep):
    """Runs of a sampled closed loop where ``keep`` holds.

    points : (n + 1, 3) float, a loop whose last sample repeats the first
    keep : (n + 1,) bool
    Returns ``(pieces, ends)``: a list of (k, 3) polylines (the whole loop if
    ``keep`` holds everywhere, none if nowhere) and an (e, 3) array of the run
    end points (where the locus is cut; empty for a whole loop).
    """
    points, keep = np.asarray(points, float), np.asarray(keep, bool)
    n = len(points) - 1
    if keep[:n].all():
        return [points], np.zeros((0, 3))
    if not keep[:n].any():
        return [], np.zeros((0, 3))
    start = int(np.argmin(keep[:n]))  # a dropped sample: no run wraps around it
    order = np.r_[np.arange(start, n), np.arange(0, start + 1)]
    k, p = keep[order], points[order]
    edges = np.flatnonzero(np.diff(k.astype(np.int8)))
    pieces, ends = [], []
    for a, b in zip(edges[::2], edges[1::2]):  # runs are (a, b]
        pieces.append(p[a + 1:b + 1])
        ends += [p[a + 1], p[b]]
    return pieces, np.array(ends)


def torus_contour(R, r, view_dir=None, eye=None, n=20000):
    """Exact occluding contour of the torus ((R + r cos v) cos u, (R + r cos v) sin u, r sin v).

    Give ``view_dir`` (orthographic, unit direction toward the eye) or ``eye``
    (perspective, needs |eye_z| > r), both in the torus frame.
    Orthographic: v = atan2(-A, d_z) and v + pi, A = d_x cos u + d_y sin u.
    Perspective: v = atan2(c_z, A - R) +- arccos(r / sqrt((A - R)^2 + c_z^2)), A = c_x cos u + c_y sin u.
    Returns ``(loops, kr)``: two (n + 1, 3) closed loops sampled uniformly in u and,
    for each, the radial curvature kr (n + 1,) = k_u (w.e_u)^2 + k_v (w.e_v)^2 with
    the unit tangent view direction w, k_u = cos v / (R + r cos v), k_v = 1 / r.
    """
    u = np.linspace(0.0, 2 * np.pi, n + 1)
    u[-1] = 0.0
    c = np.asarray(eye if view_dir is None else view_dir, float)
    A = c[0] * np.cos(u) + c[1] * np.sin(u)
    if view_dir is not None:
        v1 = np.arctan2(-A, c[2])
        vs = [v1, v1 + np.pi]
    else:
        rho = np.hypot(A - R, c[2])
        if not rho.min() > r:
            raise ValueError("the perspective closed form needs |eye_z| > r")
        phi, half = np.arctan2(c[2], A - R), np.arccos(r / rho)
        vs = [phi + half, phi - half]
    loops, krs = [], []
    for v in vs:
        ring = R + r * np.cos(v)
        p = np.stack([ring * np.cos(u), ring * np.sin(u), r * np.sin(v)], -1)
        w = np.broadcast_to(c, p.shape) if view_dir is not None else c - p
        e_u = np.stack([-np.sin(u), np.cos(u), np.zeros_like(u)], -1)
        e_v = np.stack([-np.sin(v) * np.cos(u), -np.sin(v) * np.sin(u), np.cos(v)], -1)
        a, b = np.einsum("ij,ij->i", w, e_u), np.einsum("ij,ij->i", w, e_v)
        kr = (np.cos(v) / ring * a * a + b * b / r) / (a * a + b * b)
        loops.append(p)
        krs.append(kr)
    return loops, krs


# --- zero sets of sampled functions (for loci without a closed form) ----------------------------
def split_runs(points, keep, min_points=2):
    """Runs of an open polyline where ``keep`` holds.

    points : (n, d) float; keep : (n,) bool. Returns a list of (k, d) pieces with
    k >= ``min_points`` (a run is cut at the samples where ``keep`` fails).
    """
    keep = np.asarray(keep, bool)
    edges = np.flatnonzero(np.diff(np.r_[0, keep.astype(np.int8), 0]))
    return [points[a:b] for a, b in zip(edges[::2], edges[1::2]) if b - a >= min_points]


def grid_zero_set(G, x, y):
    """The zero set of a function sampled on a grid, as polylines (marching squares).

    G : (nx, ny) float, samples G[i, j] = g(x[i], y[j]); x : (nx,), y : (ny,) increasing.
    Returns a list of (k, 2) polylines in (x, y). Crossings are linear along the grid
    edges and chained exactly through shared edges; a loop repeats its first point.
    A saddle cell (four crossings) is paired arbitrarily: both pairings lie on the zero
    set to grid accuracy. Refine the points with :func:`newton_project` if needed.
    """
    G = np.asarray(G, float)
    nx, ny = G.shape
    pos = G >= 0
    ch = pos[:-1, :] != pos[1:, :]          # edge (i, j)-(i+1, j), id i * ny + j
    cv = pos[:, :-1] != pos[:, 1:]          # edge (i, j)-(i, j+1), id H + i * (ny - 1) + j
    H = (nx - 1) * ny
    P = np.zeros((H + nx * (ny - 1), 2))
    i, j = np.nonzero(ch)
    t = G[i, j] / (G[i, j] - G[i + 1, j])
    P[i * ny + j] = np.stack([x[i] + t * (x[i + 1] - x[i]), y[j]], -1)
    i, j = np.nonzero(cv)
    t = G[i, j] / (G[i, j] - G[i, j + 1])
    P[H + i * (ny - 1) + j] = np.stack([x[i], y[j] + t * (y[j + 1] - y[j])], -1)
    adj = {}
    ci, cj = np.nonzero(ch[:, :-1] | ch[:, 1:] | cv[:-1, :] | cv[1:, :])
    for i, j in zip(ci.tolist(), cj.tolist()):
        sides = [(ch[i, j], i * ny + j), (cv[i + 1, j], H + (i + 1) * (ny - 1) + j),
                 (ch[i, j + 1], i * ny + j + 1), (cv[i, j], H + i * (ny - 1) + j)]
        es = [e for on, e in sides if on]
        for a, b in zip(es[0::2], es[1::2]):
            adj.setdefault(a, []).append(b)
            adj.setdefault(b, []).append(a)
    seen, lines = set(), []
    for start in sorted(adj, key=lambda e: (len(adj[e]), e)):  # open chains first, from an end
        if start in seen:
            continue
        chain, cur = [start], start
        seen.add(start)
        while True:
            nxt = [e for e in adj[cur] if e not in seen]
            if not nxt:
                break
            cur = nxt[0]
            seen.add(cur)
            chain.append(cur)
        if len(chain) > 2 and chain[0] in adj[chain[-1]]:
            chain.append(chain[0])
        if len(chain) >= 2:
            lines.append(P[chain])
    return lines


def newton_project(g, points, iters=4, eps=1e-7):
    """Move 2-D points onto the zero set of ``g(x, y)`` by Newton steps along the gradient.

    g : callable on (n,) arrays; points : (n, 2) float. Returns (n, 2) float.
    """
    x, y = (np.array(c, float) for c in np.asarray(points, float).T)
    for _ in range(iters):
        g0 = g(x, y)
        gx = (g(x + eps, y) - g(x - eps, y)) / (2 * eps)
        gy = (g(x, y + eps) - g(x, y - eps)) / (2 * eps)
        n2 = gx * gx + gy * gy
        step = np.divide(g0, n2, out=np.zeros_like(g0), where=n2 > 0)
        x, y = x - step * gx, y - step * gy
    return np.stack([x, y], 1)


def torus_view_frame(R, r, u, v, view_dir=None, eye=None):
    """Exact quantities of the torus ((R + r cos v) cos u, (R + r cos v) sin u, r sin v).

    Give ``view_dir`` (orthographic, toward the eye) or ``eye`` (perspective), in the
    torus frame. Returns a dict of arrays shaped like ``u``: ``p`` (..., 3) points,
    ``n`` normals, ``wu``, ``wv`` the view vector along the unit u and v tangents
    (unnormalized: wu^2 + wv^2 = sin^2 theta), ``ndotv``, ``ku = cos v / (R + r cos v)``,
    ``kv = 1 / r``, ``kr`` the radial curvature and ``g = r cos v wu^2 + (R + r cos v) wv^2``
    (kr sin^2 theta times r (R + r cos v): the same zeros and sign).
    """
    u, v = np.asarray(u, float), np.asarray(v, float)
    cu, su, cv, sv = np.cos(u), np.sin(u), np.cos(v), np.sin(v)
    ring = R + r * cv
    p = np.stack([ring * cu, ring * su, r * sv], -1)
    e_u = np.stack([-su, cu, 0 * u], -1)
    e_v = np.stack([-sv * cu, -sv * su, cv], -1)
    n = np.stack([cv * cu, cv * su, sv], -1)
    if view_dir is not None:
        d = np.asarray(view_dir, float)
        view = np.broadcast_to(d / np.linalg.norm(d), p.shape)
    else:
        view = np.asarray(eye, float) - p
        view = view / np.linalg.norm(view, axis=-1, keepdims=True)
    wu, wv, ndotv = (np.einsum("...i,...i->...", view, e) for e in (e_u, e_v, n))
    ku, kv = cv / ring, 1.0 / r
    s2 = wu * wu + wv * wv
    with np.errstate(invalid="ignore", divide="ignore"):
        kr = (ku * wu * wu + kv * wv * wv) / s2
    return {"p": p, "n": n, "wu": wu, "wv": wv, "ndotv": ndotv, "ku": ku, "kv": kv, "kr": kr, "s2": s2,
            "g": r * cv * wu * wu + ring * wv * wv}


def torus_Dw_kr(R, r, u, v, view_dir=None, eye=None, eps=1e-6):
    """D_w kr on the exact torus at (u, v), with w the unit tangent view direction.

    Returns ``(numeric, closed, frame)``: the central difference of the analytic kr
    (in which v varies with the point under perspective) along w, the closed form
    C(w, w, w) + 2 K cot(theta) that holds on kr = 0 (GEOMETRY.md; on the torus the
    only nonzero component of C in the (e_u, e_v) frame is C_uuv = D_v k_u =
    -R sin v / (r (R + r cos v)^2)), and :func:`torus_view_frame` at (u, v).
    """
    kw = {"view_dir": view_dir, "eye": eye}
    f = torus_view_frame(R, r, u, v, **kw)
    s = np.sqrt(f["s2"])
    a, b = f["wu"] / s, f["wv"] / s
    ring = R + r * np.cos(v)
    du, dv = a / ring, b / r           # unit speed along w in parameter space
    kp = torus_view_frame(R, r, u + eps * du, v + eps * dv, **kw)["kr"]
    km = torus_view_frame(R, r, u - eps * du, v - eps * dv, **kw)["kr"]
    numeric = (kp - km) / (2 * eps)
    C_uuv = -R * np.sin(v) / (r * ring ** 2)
    closed = 3 * C_uuv * a * a * b + 2 * f["ku"] * f["kv"] * f["ndotv"] / s
    return numeric, closed, f


def torus_suggestive_contour(R, r, view_dir=None, eye=None, nu=2001, nv=1001):
    """Exact suggestive contours of the torus: kr = 0 with D_w kr > 0 and n.v > 0 (torus frame).

    The zero set of r cos v wu^2 + (R + r cos v) wv^2 (inner half, cos v < 0) is traced on
    an (nu, nv) grid in (u, v), projected onto the exact zero set by Newton steps and
    cut where the conditions fail. Returns a list of dicts, one per traced curve, with
    ``p`` (k, 3) points, ``uv`` (k, 2), ``ndotv``, ``Dw_kr`` (numeric), ``Dw_kr_closed``,
    ``tan_theta`` (each (k,)); cut them with :func:`split_runs`.
    """
    kw = {"view_dir": view_dir, "eye": eye}
    u = np.linspace(0.0, 2 * np.pi, nu)
    v = np.linspace(0.5 * np.pi, 1.5 * np.pi, nv)
    U, W = np.meshgrid(u, v, indexing="ij")
    curves = []
    for line in grid_zero_set(torus_view_frame(R, r, U, W, **kw)["g"], u, v):
        uv = newton_project(lambda a, b: torus_view_frame(R, r, a, b, **kw)["g"], line)
        num, closed, f = torus_Dw_kr(R, r, uv[:, 0], uv[:, 1], **kw)
        with np.errstate(invalid="ignore", divide="ignore"):
            tan = np.sqrt(f["s2"]) / f["ndotv"]
        curves.append({"p": f["p"], "uv": uv, "ndotv": f["ndotv"], "Dw_kr": num, "Dw_kr_closed": closed,
                       "tan_theta": tan, "kr": f["kr"]})
    return curves


#: (case, metrics) of every gated case in this run, for the accuracy table (see conftest.py).
RECORDED = []


def record(label, m):
    """Remember one gated case's figures for the accuracy table."""
    RECORDED.append((label, dict(m)))
