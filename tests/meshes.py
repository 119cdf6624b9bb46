"""Analytic test meshes with closed-form geometry.

Every builder returns ``(vertices (n, 3) float, faces (m, 3) int)``. ``perturb``
jitters vertices and rotates the result so symmetric, axis-aligned meshes do not
hide bugs; it also returns the rotation so ground truth can be rotated alike.
"""
import numpy as np


def grid_faces(nu, nv, wrap_u, wrap_v):
    """Triangulate an (nu, nv) vertex grid indexed i * nv + j, alternating diagonals."""
    iu = np.arange(nu if wrap_u else nu - 1)
    jv = np.arange(nv if wrap_v else nv - 1)
    i, j = np.meshgrid(iu, jv, indexing="ij")
    i, j = i.ravel(), j.ravel()
    i1, j1 = (i + 1) % nu, (j + 1) % nv
    a, b, c, d = i * nv + j, i1 * nv + j, i1 * nv + j1, i * nv + j1
    flip = (i + j) % 2 == 1
    t1 = np.where(flip[:, None], np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    t2 = np.where(flip[:, None], np.stack([b, c, d], 1), np.stack([a, c, d], 1))
    return np.concatenate([t1, t2]).astype(np.int64)


def sphere(radius=1.0, subdivisions=4):
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return np.array(m.vertices, float), np.array(m.faces, np.int64)


def torus(R=1.0, r=0.4, nu=120, nv=48):
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    v = np.linspace(0, 2 * np.pi, nv, endpoint=False)
    U, W = np.meshgrid(u, v, indexing="ij")
    P = np.stack([(R + r * np.cos(W)) * np.cos(U), (R + r * np.cos(W)) * np.sin(U), r * np.sin(W)], -1)
    return P.reshape(-1, 3), grid_faces(nu, nv, True, True)


def ellipsoid(a=1.0, b=0.7, c=0.45, subdivisions=5):
    V, F = sphere(1.0, subdivisions)
    return V * np.array([a, b, c]), F


def cylinder(radius=1.0, height=3.0, nu=96, nz=40, capped=False):
    """Open cylinder along z (no caps)."""
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    z = np.linspace(-height / 2, height / 2, nz)
    U, Z = np.meshgrid(u, z, indexing="ij")
    P = np.stack([radius * np.cos(U), radius * np.sin(U), Z], -1).reshape(-1, 3)
    return P, grid_faces(nu, nz, True, False)


def revolution(profile, z0, z1, nu=160, nz=160):
    """Surface of revolution x^2 + y^2 = profile(z)^2, open at both ends."""
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    z = np.linspace(z0, z1, nz)
    U, Z = np.meshgrid(u, z, indexing="ij")
    rho = profile(Z)
    P = np.stack([rho * np.cos(U), rho * np.sin(U), Z], -1).reshape(-1, 3)
    return P, grid_faces(nu, nz, True, False)


def height_field(f, x0, x1, y0, y1, nx, ny):
    """Open height field z = f(x, y) on a regular grid."""
    x = np.linspace(x0, x1, nx)
    y = np.linspace(y0, y1, ny)
    X, Y = np.meshgrid(x, y, indexing="ij")
    P = np.stack([X, Y, f(X, Y)], -1).reshape(-1, 3)
    return P, grid_faces(nx, ny, False, False)


def cube(size=1.0, n=6):
    """Axis-aligned cube [-size/2, size/2]^3, each face an n x n grid, watertight."""
    import trimesh

    m = trimesh.creation.box(extents=(size, size, size))
    for _ in range(int(np.log2(max(n, 1)))):
        m = m.subdivide()
    m.merge_vertices()
    return np.array(m.vertices, float), np.array(m.faces, np.int64)


def rotation(seed=0):
    """A fixed pseudo-random rotation matrix (3, 3)."""
    rng = np.random.default_rng(seed)
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def mean_edge_length(V, F):
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    return float(np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1).mean())


def perturb(V, F, jitter=0.05, seed=0, rotate=True):
    """Jitter vertices tangentially-and-normally by ``jitter`` mean edge lengths, then rotate.

    Returns ``(V', R)`` with ``V' = (V + noise) @ R.T``.
    """
    rng = np.random.default_rng(seed)
    h = mean_edge_length(V, F)
    Vj = V + rng.uniform(-1, 1, V.shape) * jitter * h
    R = rotation(seed) if rotate else np.eye(3)
    return Vj @ R.T, R


def prism(n=8, radius=1.0, height=2.0, nz=5, capped=True):
    """Regular n-gon prism along z, vertices of the n-gon at angles 2 pi k / n and radius ``radius``.

    Sides are (n, nz) vertex grids (planar quads split by a diagonal); caps, when
    ``capped``, are fans around a centre vertex, so the mesh is closed and
    outward-oriented. Dihedral deviations: 360/n degrees across the side edges
    (the prism's vertical edges), 90 degrees at the rims, 0 elsewhere.
    Without caps the rims are boundaries.
    """
    u = 2 * np.pi * np.arange(n) / n
    z = np.linspace(-height / 2, height / 2, nz)
    U, Z = np.meshgrid(u, z, indexing="ij")
    P = np.stack([radius * np.cos(U), radius * np.sin(U), Z], -1).reshape(-1, 3)
    F = grid_faces(n, nz, True, False)
    if not capped:
        return P, F
    ring = np.arange(n) * nz
    bottom, top = len(P), len(P) + 1
    P = np.concatenate([P, [[0.0, 0.0, -height / 2], [0.0, 0.0, height / 2]]])
    nxt = np.roll(ring, -1)
    caps = [np.stack([np.full(n, top), ring + nz - 1, nxt + nz - 1], 1),
            np.stack([np.full(n, bottom), nxt, ring], 1)]
    return P, np.concatenate([F] + caps).astype(np.int64)


# --- ugly meshes (robustness tests) -----------------------------------------------------------------
def flip_faces(F, fraction=0.3, seed=0):
    """F with a random ``fraction`` of its faces re-wound as (a, c, b), and the flip mask."""
    rng = np.random.default_rng(seed)
    flip = rng.random(len(F)) < fraction
    G = F.copy()
    G[flip] = G[flip][:, [0, 2, 1]]
    return G, flip


def soup(V, F):
    """Every face on its own three vertex copies (an STL soup)."""
    return V[F].reshape(-1, 3), np.arange(3 * len(F)).reshape(-1, 3)


def split_with_zero_area_face(V, F, face=0):
    """Split edge (a, b) of ``face`` at its exact midpoint m and close the T-junction with the
    zero-area face (a, m, b): still watertight, one face has no area at all."""
    a, b, c = F[face]
    m = len(V)
    V = np.vstack([V, 0.5 * (V[a] + V[b])])
    F = np.vstack([np.delete(F, face, axis=0), [[a, m, c], [m, b, c], [a, b, m]]])
    return V, F


def with_fin(V, F, face=0, height=0.5):
    """A fin triangle hinged on the first edge of ``face``: that edge gets three faces."""
    a, b = F[face, 0], F[face, 1]
    apex = 0.5 * (V[a] + V[b]) + height * (0.5 * (V[a] + V[b]) / np.linalg.norm(0.5 * (V[a] + V[b])))
    return np.vstack([V, apex]), np.vstack([F, [[b, a, len(V)]]])


def mobius(n=40, width=0.3):
    """A Moebius strip (one boundary loop, not orientable), n quads around."""
    u = 2 * np.pi * np.arange(n) / n
    P = np.concatenate([np.stack([(1 + w * np.cos(u / 2)) * np.cos(u), (1 + w * np.cos(u / 2)) * np.sin(u),
                                  w * np.sin(u / 2)], -1) for w in (-width, width)])
    i = np.arange(n)
    j = (i + 1) % n
    a0, a1 = i, i + n
    b0, b1 = np.where(j == 0, n + j, j), np.where(j == 0, j, n + j)  # the half twist at the seam
    return P, np.concatenate([np.stack([a0, b0, b1], 1), np.stack([a0, b1, a1], 1)]).astype(np.int64)


def with_holes(V, F, centres, radius):
    """Drop the faces whose centroid lies within ``radius`` of any of ``centres`` (k, 3)."""
    c = V[F].mean(axis=1)
    d = np.linalg.norm(c[:, None, :] - np.asarray(centres, float)[None], axis=2).min(axis=1)
    return V, F[d > radius]

