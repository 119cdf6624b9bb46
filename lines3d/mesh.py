"""The validated triangle mesh and its cached, view-independent fields."""
from __future__ import annotations

import logging
import os
from functools import cached_property

import numpy as np

from .errors import MeshError, MeshFileError

log = logging.getLogger("lines3d")


def _frozen(a):
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


def _unit(x):
    n = np.linalg.norm(x, axis=-1, keepdims=True)
    return np.divide(x, n, out=np.zeros_like(x), where=n > 0)


class SmoothSurface:
    """The mesh cut open along its creases: corners of one smooth sector share a vertex.

    Attributes
    ----------
    faces : (m, 3) int        corner -> smooth-vertex index
    parent : (ns,) int        smooth vertex -> original vertex
    vertices : (ns, 3) float  positions
    normals : (ns, 3) float   area-weighted unit normals of each sector
    edges : (es, 2) int       unique undirected edges of ``faces``
    face_edges : (m, 3) int   edge of corners (k, k+1) of each face
    """

    def __init__(self, mesh: "Mesh", crease_edges):
        F = mesh.faces
        m = len(F)
        corner_vertex = F.reshape(-1)
        # Only vertices on a crease or non-manifold edge can fall apart into several sectors; every
        # other referenced vertex stays one smooth vertex, so the corner graph is built for those few.
        cut = crease_edges | (mesh.edge_face_count > 2)
        special = np.zeros(len(mesh.vertices), bool)
        special[mesh.edges[cut].reshape(-1)] = True
        plain = mesh.referenced_vertices & ~special
        sid = np.full(3 * m, -1, np.int64)
        plain_id = np.cumsum(plain) - 1
        on_plain = plain[corner_vertex]
        sid[on_plain] = plain_id[corner_vertex[on_plain]]
        n_plain = int(plain.sum())
        special_corners = np.flatnonzero(~on_plain)
        if len(special_corners):
            # two faces sharing a smooth manifold edge share its end corners at special vertices
            e = np.flatnonzero((mesh.edge_face_count == 2) & ~crease_edges & special[mesh.edges].any(axis=1))
            f1, f2 = mesh.edge_faces[e, 0], mesh.edge_faces[e, 1]
            a, b = [], []
            for end in (0, 1):
                v = mesh.edges[e, end]
                on = special[v]
                c1 = 3 * f1[on] + np.argmax(F[f1[on]] == v[on, None], axis=1)
                c2 = 3 * f2[on] + np.argmax(F[f2[on]] == v[on, None], axis=1)
                a.append(c1)
                b.append(c2)
            from scipy.sparse import coo_matrix
            from scipy.sparse.csgraph import connected_components

            local = np.full(3 * m, -1, np.int64)
            local[special_corners] = np.arange(len(special_corners))
            a, b = local[np.concatenate(a)], local[np.concatenate(b)]
            k = len(special_corners)
            # corners of one vertex only link to each other, so no component mixes vertices
            _, label = connected_components(coo_matrix((np.ones(len(a), np.int8), (a, b)), shape=(k, k)),
                                            directed=False)
            sid[special_corners] = n_plain + np.unique(label, return_inverse=True)[1].reshape(-1)
        self.faces = _frozen(sid.reshape(m, 3))
        ns = int(sid.max()) + 1
        parent = np.empty(ns, np.int64)
        parent[sid] = corner_vertex
        self.parent = _frozen(parent)
        self.vertices = _frozen(mesh.vertices[parent])
        weighted = np.repeat(mesh._face_cross, 3, axis=0)  # normal * 2 area
        acc = np.stack([np.bincount(sid, weighted[:, c], minlength=ns) for c in range(3)], axis=1)
        self.normals = _frozen(_unit(acc))
        self.edges, self.face_edges, self.edge_face_count = (_frozen(x) for x in _edge_topology(self.faces))
        lengths = np.linalg.norm(self.vertices[self.edges[:, 0]] - self.vertices[self.edges[:, 1]], axis=1)
        self.mean_edge_length = float(lengths.mean())


class Curvature:
    """Principal curvatures, directions and the derivative tensor on a SmoothSurface.

    k1, k2 : (ns,) float        magnitude order, |k1| >= |k2|; convex positive
    e1, e2 : (ns, 3) float      unit principal directions, e1 x e2 = n
    C : (ns, 4) float           [C111, C112, C122, C222] in each (e1, e2) frame
    feature_size : float        fs of GEOMETRY.md; thresholds scale as 1/fs or 1/fs^2
    """

    #: number of times curvature was computed (a guard that views reuse the cache)
    computed = 0

    def __init__(self, k1, k2, e1, e2, C, feature_size):
        self.k1, self.k2, self.e1, self.e2, self.C = (_frozen(x) for x in (k1, k2, e1, e2, C))
        self.feature_size = float(feature_size)

    @classmethod
    def compute(cls, surface, smoothing):
        from . import curvature as cv

        V, F, N = surface.vertices, surface.faces, surface.normals
        k1, k2, e1, e2 = cv.principal_curvature(V, F, N)
        areas = cv.corner_areas(V, F)
        C = cv.curvature_derivative(V, F, N, k1, k2, e1, e2, corner_areas=areas)
        if smoothing > 0:
            sigma = smoothing * surface.mean_edge_length
            k1, k2, e1, e2, C = cv.smooth_curvature(V, F, N, k1, k2, e1, e2, C, sigma, corner_areas=areas)
        Curvature.computed += 1
        return cls(k1, k2, e1, e2, C, cv.feature_size(V, k1, k2))


def _edge_topology(faces, with_order=False):
    """Unique undirected edges (e, 2), face_edges (m, 3) for corners (k, k+1), faces per edge (e,).

    With ``with_order``, also the half-edges (3m,) sorted by edge (stable), from the same sort.
    """
    a = faces.reshape(-1)
    b = np.roll(faces, -1, axis=1).reshape(-1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    n = int(faces.max()) + 1 if faces.size else 1
    key = lo * n + hi
    order = np.argsort(key, kind="stable")  # one int64 sort serves unique edges and their half-edges
    sorted_key = key[order]
    new = np.empty(len(key), bool)
    new[:1] = True
    new[1:] = sorted_key[1:] != sorted_key[:-1]
    inverse = np.empty(len(key), np.int64)
    inverse[order] = np.cumsum(new) - 1
    uniq = sorted_key[new]
    edges = np.stack([uniq // n, uniq % n], axis=1)
    out = edges, inverse.reshape(-1, 3), np.bincount(inverse, minlength=len(edges))
    return out + (order,) if with_order else out


class Mesh:
    """A triangle mesh with cached view-independent fields.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
        Vertex indices of each triangle, counter-clockwise seen from outside.

    All arrays exposed are read-only. Derived fields are computed on first use
    and cached: ``face_normals (m, 3)``, ``face_areas (m,)``, ``vertex_normals (n, 3)``,
    ``edges (e, 2)``, ``face_edges (m, 3)``, ``edge_faces (e, 2)``, ``edge_face_count (e,)``,
    ``dihedral_angles (e,)``.
    """

    def __init__(self, vertices, faces):
        self.vertices, self.faces = _validate(vertices, faces)
        self._cache = {}

    def __repr__(self):
        return f"Mesh({len(self.vertices)} vertices, {len(self.faces)} faces)"

    # --- geometry -----------------------------------------------------------------
    @cached_property
    def _face_cross(self):
        p = self.vertices[self.faces]
        return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])

    @cached_property
    def face_normals(self):
        """(m, 3) unit normals; zero for degenerate faces."""
        return _frozen(_unit(self._face_cross))

    @cached_property
    def face_areas(self):
        """(m,) triangle areas."""
        return _frozen(0.5 * np.linalg.norm(self._face_cross, axis=1))

    @cached_property
    def vertex_normals(self):
        """(n, 3) area-weighted unit vertex normals (zero for unreferenced vertices)."""
        acc = np.zeros_like(self.vertices)
        for k in range(3):
            np.add.at(acc, self.faces[:, k], self._face_cross)
        return _frozen(_unit(acc))

    @cached_property
    def referenced_vertices(self):
        """(n,) bool: vertices used by at least one face."""
        used = np.zeros(len(self.vertices), bool)
        used[self.faces.reshape(-1)] = True
        return _frozen(used)

    @cached_property
    def bounding_radius(self):
        """Half the diagonal of the bounding box of the referenced vertices."""
        V = self.vertices[self.referenced_vertices]
        return float(0.5 * np.linalg.norm(V.max(0) - V.min(0)))

    # --- topology -----------------------------------------------------------------
    @cached_property
    def _topology(self):
        edges, face_edges, count, order = _edge_topology(self.faces, with_order=True)
        first = np.concatenate([[0], np.cumsum(count)[:-1]])
        two = count >= 2
        # the first two half-edges of each edge: face = half-edge // 3
        h = np.full((len(edges), 2), -1, np.int64)
        h[:, 0] = order[first]
        h[two, 1] = order[first[two] + 1]
        edge_faces = np.where(h >= 0, h // 3, -1)
        # does each half-edge run from the lower to the higher vertex index?
        F = self.faces
        rising = (F < np.roll(F, -1, axis=1)).reshape(-1)
        consistent = two & (rising[h[:, 0]] != rising[np.maximum(h[:, 1], 0)])
        return _frozen(edges), _frozen(face_edges), _frozen(count), _frozen(edge_faces), _frozen(consistent)

    @property
    def edges(self):
        """(e, 2) unique undirected edges, sorted vertex pairs."""
        return self._topology[0]

    @property
    def face_edges(self):
        """(m, 3) edge index of the side from corner k to corner k+1."""
        return self._topology[1]

    @property
    def edge_face_count(self):
        """(e,) number of faces on each edge: 1 boundary, 2 manifold, 3+ non-manifold."""
        return self._topology[2]

    @property
    def edge_faces(self):
        """(e, 2) the first two faces on each edge, -1 where absent."""
        return self._topology[3]

    @cached_property
    def mean_edge_length(self):
        """Mean length of the unique edges."""
        e = self.edges
        return float(np.linalg.norm(self.vertices[e[:, 0]] - self.vertices[e[:, 1]], axis=1).mean())

    @cached_property
    def dihedral_angles(self):
        """(e,) deviation angle arccos(n1 . n2) in radians across two-face edges, 0 elsewhere.

        A neighbour with the opposite winding is flipped first, so inconsistent
        orientation does not read as a fold.
        """
        f1, f2 = self.edge_faces[:, 0], self.edge_faces[:, 1]
        two = f2 >= 0
        n1 = self.face_normals[f1]
        n2 = self.face_normals[np.where(two, f2, f1)]
        flip = two & ~self._topology[4]  # a neighbour wound the other way: compare -n2
        d = np.einsum("ij,ij->i", n1, n2)
        d = np.where(flip, -d, d)
        ok = two & (np.linalg.norm(n1, axis=1) > 0) & (np.linalg.norm(n2, axis=1) > 0)
        return _frozen(np.where(ok, np.arccos(np.clip(d, -1.0, 1.0)), 0.0))

    def crease_edges(self, angle):
        """(e,) bool: two-face edges whose dihedral deviation exceeds ``angle`` degrees."""
        return self.dihedral_angles > np.radians(angle)

    def boundary_edges(self):
        """(e,) bool: edges with exactly one face."""
        return self.edge_face_count == 1

    def curvature(self, crease_angle, smoothing):
        """Curvature of the smooth surface, computed once per (crease_angle, smoothing) and cached.

        ``smoothing`` is the smoothing width in mean edge lengths (0: none).
        """
        key = ("curvature", float(crease_angle), float(smoothing))
        if key not in self._cache:
            self._cache[key] = Curvature.compute(self.smooth_surface(crease_angle), smoothing)
        return self._cache[key]

    def smooth_surface(self, crease_angle):
        """The mesh split along creases sharper than ``crease_angle`` degrees (cached)."""
        key = ("smooth", float(crease_angle))
        if key not in self._cache:
            self._cache[key] = SmoothSurface(self, self.crease_edges(crease_angle))
        return self._cache[key]


def _validate(vertices, faces):
    try:
        V = np.asarray(vertices)
    except Exception as exc:  # ragged lists and the like
        raise MeshError(f"vertices must be an (n, 3) array of numbers: {exc}") from None
    try:
        F = np.asarray(faces)
    except Exception as exc:
        raise MeshError(f"faces must be an (m, 3) array of integers: {exc}") from None
    if V.ndim != 2 or V.shape[1] != 3 or not (np.issubdtype(V.dtype, np.number) and not np.iscomplexobj(V)):
        raise MeshError(f"vertices must be (n, 3) real numbers, got shape {V.shape} {V.dtype}")
    if F.ndim != 2 or F.shape[1] != 3:
        raise MeshError(f"faces must be (m, 3) integers, got shape {F.shape} {F.dtype}")
    if len(F) == 0:
        raise MeshError("the mesh has no faces")
    if np.issubdtype(F.dtype, np.floating):
        if not np.all(np.isfinite(F)) or np.any(F != np.round(F)):
            raise MeshError(f"faces must be integers, got non-integer values ({F.dtype})")
    elif not (np.issubdtype(F.dtype, np.integer) or F.dtype == bool):
        raise MeshError(f"faces must be (m, 3) integers, got {F.dtype}")
    V = V.astype(np.float64)
    bad = ~np.isfinite(V)
    if bad.any():
        row = int(np.argwhere(bad)[0, 0])
        raise MeshError(f"vertex coordinates must be finite, vertex {row} is {V[row].tolist()}")
    lo, hi = F.min(), F.max()
    if lo < 0 or hi >= len(V):
        raise MeshError(f"face indices must be in [0, {len(V) - 1}], got values in [{int(lo)}, {int(hi)}]")
    return _frozen(V), _frozen(F.astype(np.int64))


def as_mesh(obj) -> Mesh:
    """A Mesh from a Mesh, a trimesh.Trimesh / Scene, or a (vertices, faces) pair."""
    if isinstance(obj, Mesh):
        return obj
    mod = type(obj).__module__ or ""
    if mod.startswith("trimesh"):
        return _from_trimesh(obj)
    if isinstance(obj, (tuple, list)) and len(obj) == 2:
        return Mesh(*obj)
    raise MeshError(f"expected a lines3d.Mesh, a trimesh.Trimesh or (vertices, faces), got {type(obj).__name__}")


def _from_trimesh(obj) -> Mesh:
    import trimesh

    if isinstance(obj, trimesh.Scene):
        geoms = obj.dump(concatenate=False) if hasattr(obj, "dump") else list(obj.geometry.values())
        geoms = [g for g in geoms if isinstance(g, trimesh.Trimesh) and len(g.faces)]
        if not geoms:
            raise MeshError("the scene holds no triangle mesh")
        obj = trimesh.util.concatenate(geoms)
    if not isinstance(obj, trimesh.Trimesh):
        raise MeshError(f"expected a triangle mesh, got a {type(obj).__name__}")
    return Mesh(np.asarray(obj.vertices), np.asarray(obj.faces))


def load(path) -> Mesh:
    """Load a triangle mesh from any file format trimesh reads, keeping the vertex order."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise MeshFileError(f"mesh file not found: {path}")
    if os.path.isdir(path):
        raise MeshFileError(f"expected a mesh file, got a directory: {path}")
    if os.path.getsize(path) == 0:
        raise MeshFileError(f"mesh file is empty: {path}")
    import trimesh

    try:
        obj = trimesh.load(path, process=False, force="mesh")
    except Exception as exc:  # trimesh raises many kinds of errors for junk
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise MeshFileError(f"cannot read mesh file {path}: {msg}") from None
    try:
        mesh = _from_trimesh(obj)
    except MeshError as exc:
        raise MeshFileError(f"cannot read mesh file {path}: {exc}") from None
    _check_complete(path, mesh)
    return weld(mesh)


def weld(mesh: Mesh) -> Mesh:
    """Join corners that sit on identical vertex positions (STL soups, OBJ texture seams).

    The vertex array is kept as it is, in its order; faces are re-pointed to the first
    vertex at each position, so the copies become unreferenced. Returns ``mesh`` itself
    when no two referenced vertices coincide.
    """
    V = mesh.vertices
    _, first, inverse = np.unique(V, axis=0, return_index=True, return_inverse=True)
    canonical = first[inverse.reshape(-1)]
    if np.array_equal(canonical, np.arange(len(V))):
        return mesh
    F = canonical[mesh.faces]
    if np.array_equal(F, mesh.faces):
        return mesh
    log.info("welded %d duplicated vertex positions", int(len(V) - len(first)))
    return Mesh(V, F)


def _check_complete(path, mesh):
    """Catch truncated files that trimesh reads without complaint (PLY counts, a cut last OBJ line)."""
    ext = os.path.splitext(path)[1].lower()
    with open(path, "rb") as fh:
        if ext == ".ply":
            header = fh.read(65536).split(b"end_header", 1)[0].decode("latin-1", "replace")
            counts = {}
            for line in header.splitlines():
                parts = line.split()
                if len(parts) == 3 and parts[0] == "element" and parts[2].isdigit():
                    counts[parts[1]] = int(parts[2])
            for name, have in (("vertex", len(mesh.vertices)), ("face", len(mesh.faces))):
                if name in counts and have < counts[name]:
                    raise MeshFileError(f"mesh file {path} is truncated: its header declares {counts[name]} "
                                        f"{name} elements, only {have} were read")
        elif ext == ".obj":
            fh.seek(max(0, os.path.getsize(path) - 4096))
            lines = [l.strip() for l in fh.read().splitlines() if l.strip()]
            last = lines[-1].split() if lines else []
            if last and last[0] == b"f" and len(last) < 4:
                raise MeshFileError(f"mesh file {path} is truncated or malformed: its last face line "
                                    f"{b' '.join(last).decode('latin-1')!r} has fewer than 3 vertices")
