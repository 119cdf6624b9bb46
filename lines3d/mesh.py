"""The validated triangle mesh and its cached, view-independent fields."""
from __future__ import annotations

import hashlib
import logging
import os
import re
from dataclasses import astuple, dataclass, fields
from functools import cached_property

import numpy as np

from .compiled import column_box
from .errors import MeshError, MeshFileError

log = logging.getLogger("lines3d")
log.addHandler(logging.NullHandler())  # a library logs; the application decides what is shown


#: The range of sizes lines3d computes with in float64: no coordinate beyond MAX_COORDINATE in
#: magnitude (fourth powers of lengths must stay finite), and a mesh at least MIN_EXTENT across
#: (its bounding-box diagonal; curvature derivatives go as 1 / size^2).
MAX_COORDINATE = 1e50
MIN_EXTENT = 1e-50

#: Faces with less area than this times the squared mean edge length count as slivers: their
#: normal is noise (a needle's normal can point anywhere), so they never make a crease.
SLIVER_AREA = 1e-8


def _distinct_corners(F):
    """(m,) bool: the faces F (m, 3) whose three vertex indices differ."""
    return (F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])


def _frozen(a):
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


def _unit(x):
    """(n, 3) rows of x scaled to unit length (0 where a row is 0), in one pass without temporaries."""
    return _unit_and_norm(x)[0]


def _mean_edge_length(V, edges):
    """Mean length of the edges (e, 2) of V (n, 3); 0 without edges."""
    from . import meshkernels

    return meshkernels.edge_lengths(V, edges) / max(len(edges), 1)


def _unit_and_norm(x):
    from . import meshkernels

    x = np.ascontiguousarray(x, dtype=np.float64)
    unit, norm = np.empty_like(x), np.empty(len(x))
    meshkernels.unit_rows(x, unit, norm)
    return unit, norm


def _split_topology(mesh, faces):
    """The edge topology (edges, face_edges, faces per edge) of ``faces`` (m, 3), the mesh's faces
    with its vertices split into smooth vertices, from the mesh's own topology: no second edge sort.

    A mesh edge is one smooth edge where its two sides join the same smooth vertices, else two (a
    cut crease): the first side keeps the mesh edge's id, the other gets a new one after them
    (meshkernels.split_edges). None (compute it afresh) when some edge has more than two faces or a
    face repeats a vertex.
    """
    from . import meshkernels

    count, F = mesh.edge_face_count, mesh.faces
    if (count > 2).any() or not _distinct_corners(F).all():
        return None
    e = len(count)
    face_edges, edges, edge_count = np.empty((len(F), 3), np.int64), np.empty((2 * e, 2), np.int64), \
        np.empty(2 * e, np.int64)
    n = meshkernels.split_edges(np.ascontiguousarray(faces, dtype=np.int64), mesh.face_edges, mesh.edge_faces,
                                count, face_edges, edges, edge_count)
    # views of the first rows: the untouched tails of the buffers were never written, so cost no memory
    return edges[:n], face_edges, edge_count[:n]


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
        sid = (np.cumsum(plain) - 1)[corner_vertex]  # right at plain corners; the special ones follow
        n_plain = int(plain.sum())
        special_corners = np.flatnonzero(~plain[corner_vertex])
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
            # their positions among the special corners (ascending: np.flatnonzero)
            a, b = (np.searchsorted(special_corners, np.concatenate(x)) for x in (a, b))
            # corners of one vertex only link to each other, so no component mixes vertices
            sid[special_corners] = n_plain + _component_labels(a, b, len(special_corners))
        self.faces = _frozen(sid.reshape(m, 3))
        ns = int(sid.max()) + 1
        parent = np.empty(ns, np.int64)
        parent[sid] = corner_vertex
        self.parent = _frozen(parent)
        self.vertices = _frozen(mesh.vertices[parent])
        from . import meshkernels

        acc = np.empty((ns, 3))
        meshkernels.corner_sums(sid, mesh._face_cross, acc)  # face normal * 2 area, summed per smooth vertex
        self.normals = _frozen(_unit(acc))
        derived = _split_topology(mesh, self.faces)
        topology = derived if derived is not None else _edge_topology(self.faces)
        self.edges, self.face_edges, self.edge_face_count = (_frozen(x) for x in topology)
        self.mean_edge_length = _mean_edge_length(self.vertices, self.edges)

    def arrays(self):
        """The arrays that define this surface (for the disk cache; ``vertices`` follow from ``parent``)."""
        names = ("faces", "parent", "normals", "edges", "face_edges", "edge_face_count")
        return dict({k: getattr(self, k) for k in names}, mean_edge_length=np.float64(self.mean_edge_length))

    @classmethod
    def from_arrays(cls, mesh, d):
        """The surface of ``mesh`` from :meth:`arrays`; ValueError when they do not fit it."""
        s = cls.__new__(cls)
        ns, m = len(d["parent"]), len(mesh.faces)
        s.parent = _frozen(_fits(d["parent"], (ns,), len(mesh.vertices), "parent"))
        s.faces = _frozen(_fits(d["faces"], (m, 3), ns, "faces"))
        s.normals = _frozen(_fits(d["normals"], (ns, 3), None, "normals"))
        s.edges = _frozen(_fits(d["edges"], (len(d["edges"]), 2), ns, "edges"))
        s.face_edges = _frozen(_fits(d["face_edges"], (m, 3), len(s.edges), "face_edges"))
        s.edge_face_count = _frozen(_fits(d["edge_face_count"], (len(s.edges),), 3 * m + 1, "edge_face_count"))
        s.mean_edge_length = _length_within(d["mean_edge_length"], 2 * mesh.bounding_radius, "mean_edge_length")
        s.vertices = _frozen(mesh.vertices[s.parent])
        return s


def _fits(a, shape, bound, name, low=0, index=(np.int64,)):
    """``a`` if it has ``shape`` and is integer (of a dtype in ``index``) in [low, bound) (float,
    finite, for bound None)."""
    a = np.asarray(a)
    if a.shape != shape:
        raise ValueError(f"{name}: shape {a.shape}, expected {shape}")
    if bound is None:
        if a.dtype != np.float64 or not np.isfinite(a).all():
            raise ValueError(f"{name}: not finite float64")
    elif a.dtype not in index or (a.size and (a.min() < low or a.max() >= bound)):
        raise ValueError(f"{name}: not {'/'.join(np.dtype(t).name for t in index)} in [{low}, {bound})")
    return a


def _length_within(value, most, name):
    """``value`` (a 0-d array) as a float if it is a length in (0, ``most``] (with float slack), else
    ValueError: a cache entry's lengths are checked as its arrays are."""
    v = float(_fits(value, (), None, name))
    if not 0 < v <= most * (1 + 1e-6):
        raise ValueError(f"{name}: {v!r} is not a length in (0, {most!r}]")
    return v


def _component_roots(a, b, k):
    """(k,) the lowest node of the component of each of k nodes linked by the edges (a[i], b[i]): the
    union-find of repair's orientation (meshkernels.orient_faces), its parity unused."""
    from . import meshkernels

    root, flips = np.empty(k, np.int64), np.empty(k, bool)
    a, b = np.ascontiguousarray(a, np.int64), np.ascontiguousarray(b, np.int64)
    meshkernels.orient_faces(a, b, np.zeros(len(a), bool), k, root, flips)
    return root


def _numbered(root):
    """(labels (k,), count): components numbered 0, 1, ... in the order of their roots, given each
    node's root (a node that is its own root); as np.unique(root, return_inverse=True), without a sort."""
    is_root = root == np.arange(len(root))
    return (np.cumsum(is_root) - 1)[root], int(is_root.sum())


def _component_labels(a, b, k):
    """(k,) component of each of k nodes linked by the edges (a[i], b[i]), numbered 0, 1, ... in the
    order of their lowest nodes (as scipy's connected_components numbers them)."""
    return _numbered(_component_roots(a, b, k))[0]


def edge_networks(vertices, edges, mean_edge_length):
    """The connected networks of ``edges`` (k, 2) (joined at shared vertices): ``(length, count,
    closed)``, each (k,) and given for each edge's network: its total length in ``mean_edge_length``
    units, its number of edges, and whether it has no free end (no vertex with a single network edge)."""
    k, n = len(edges), len(vertices)
    if not k:
        return np.zeros(0), np.zeros(0, np.int64), np.zeros(0, bool)
    label = _component_roots(edges[:, 0], edges[:, 1], n)
    net = label[edges[:, 0]]
    free = np.bincount(label[np.bincount(edges.ravel(), minlength=n) == 1], minlength=n)
    edge_length = np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)
    length = np.bincount(net, edge_length, minlength=n)[net] / mean_edge_length
    return length, np.bincount(net, minlength=n)[net], free[net] == 0


class FeatureEdges:
    """A mesh's crease and boundary edges at one crease angle (:meth:`Mesh.feature_edges`).

    crease : (k,) int             edges whose dihedral deviation exceeds the angle, ascending
    crease_vertices : (k, 2) int  their vertices
    crease_faces : (k, 2) int     their first two faces (-1 where absent)
    network_length, network_count, network_closed : (k,)
                                  the crease network (crease edges joined at shared vertices) of
                                  each: its length in mean edge lengths, its number of edges, whether
                                  it has no free end (:func:`edge_networks`)
    boundary : (b,) int           edges with one face, ascending
    boundary_vertices : (b, 2)    their vertices
    n_edges : int                 edges of the mesh
    mean_edge_length : float      of the mesh
    """

    _NAMES = ("crease", "crease_vertices", "crease_faces", "network_length", "network_count", "network_closed",
              "boundary", "boundary_vertices")

    def __init__(self, crease, crease_vertices, crease_faces, network_length, network_count, network_closed,
                 boundary, boundary_vertices, n_edges, mean_edge_length):
        for name, a in zip(self._NAMES, (crease, crease_vertices, crease_faces, network_length, network_count,
                                         network_closed, boundary, boundary_vertices)):
            setattr(self, name, _frozen(a))
        self.n_edges, self.mean_edge_length = int(n_edges), float(mean_edge_length)

    @classmethod
    def of(cls, mesh, crease_angle):
        """Computed from ``mesh``'s edge topology and dihedral angles."""
        crease = np.flatnonzero(mesh.crease_edges(crease_angle))
        boundary = np.flatnonzero(mesh.boundary_edges())
        pairs = mesh.edges[crease]
        networks = edge_networks(mesh.vertices, pairs, mesh.mean_edge_length)
        return cls(crease, pairs, mesh.edge_faces[crease], *networks, boundary, mesh.edges[boundary],
                   len(mesh.edges), mesh.mean_edge_length)

    def kept(self, min_length):
        """(k,) bool: the crease edges drawn at ``crease_min_length`` = ``min_length``: those of a
        network at least ``min_length`` mean edge lengths long, or closed with more than three edges
        (0 keeps all). The rest are scan noise (see :func:`lines3d.lines.edges.creases`)."""
        if min_length <= 0:
            return np.ones(len(self.crease), bool)
        return (self.network_length >= min_length) | (self.network_closed & (self.network_count > 3))

    def arrays(self):
        """The fields as a dict of arrays (for the disk cache)."""
        return dict({k: getattr(self, k) for k in self._NAMES}, n_edges=np.int64(self.n_edges),
                    mean_edge_length=np.float64(self.mean_edge_length))

    @classmethod
    def from_arrays(cls, mesh, d):
        """From :meth:`arrays`; ValueError when they do not fit ``mesh``."""
        e, n, m = int(d["n_edges"]), len(mesh.vertices), len(mesh.faces)
        k, b = len(d["crease"]), len(d["boundary"])
        closed = np.asarray(d["network_closed"])
        if closed.shape != (k,) or closed.dtype != bool:
            raise ValueError("network_closed: not (k,) bool")
        return cls(_fits(d["crease"], (k,), e, "crease"),
                   _fits(d["crease_vertices"], (k, 2), n, "crease_vertices"),
                   _fits(d["crease_faces"], (k, 2), m, "crease_faces", low=-1),
                   _fits(d["network_length"], (k,), None, "network_length"),
                   _fits(d["network_count"], (k,), k + 1, "network_count", low=1 if k else 0), closed,
                   _fits(d["boundary"], (b,), e, "boundary"),
                   _fits(d["boundary_vertices"], (b, 2), n, "boundary_vertices"), e, float(d["mean_edge_length"]))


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

    def arrays(self):
        """The fields as a dict of arrays (for the disk cache)."""
        return dict(k1=self.k1, k2=self.k2, e1=self.e1, e2=self.e2, C=self.C,
                    feature_size=np.float64(self.feature_size))

    @classmethod
    def from_arrays(cls, d, ns, radius=np.inf):
        """From :meth:`arrays` of a surface with ``ns`` vertices whose bounding box has the half-diagonal
        ``radius``; ValueError when they do not fit (the feature size is at most 0.05 of the enclosing
        sphere's radius: :func:`lines3d.curvature.feature_size`)."""
        shapes = dict(k1=(ns,), k2=(ns,), e1=(ns, 3), e2=(ns, 3), C=(ns, 4))
        k1, k2, e1, e2, C = (_fits(d[k], shape, None, k) for k, shape in shapes.items())
        fs = _length_within(d["feature_size"], 0.05 * radius, "feature_size")
        with np.errstate(over="ignore"):
            inverse_square = np.float64(fs) ** -2
        if not np.isfinite(inverse_square):
            raise ValueError(f"feature_size: {fs!r} is too small for thresholds of 1/fs^2")
        return cls(k1, k2, e1, e2, C, fs)

    @classmethod
    def compute(cls, surface, smoothing, raw=None):
        """Curvature of ``surface``, computed on a copy moved to the origin and scaled to unit size.

        The derivative and smoothing kernels have absolute tolerances, and libigl's fit loses
        digits far from the origin (:func:`lines3d.curvature.libigl_input` sanitizes what
        libigl sees). Curvature scales exactly (k as 1/s, C as 1/s^2, fs as s), so the result
        is scaled back and does not depend on the mesh's size or position. ``raw``, the
        unsmoothed Curvature of the same surface, saves the fit when given.
        """
        from . import curvature as cv

        V, F, N = surface.vertices, surface.faces, surface.normals
        lo, hi = column_box(V)
        size = float(np.linalg.norm(hi - lo))
        size = size if size > 0 and np.isfinite(size) else 1.0
        U = (V - 0.5 * (lo + hi)) / size
        areas = cv.corner_areas(U, F)
        if raw is None:
            k1, k2, e1, e2 = cv.principal_curvature(U, F, N)
            C = cv.curvature_derivative(U, F, N, k1, k2, e1, e2, corner_areas=areas)
        else:
            # fresh writeable arrays, as the fit's: the kernels are compiled for those
            k1, k2, e1, e2, C = raw.k1 * size, raw.k2 * size, raw.e1.copy(), raw.e2.copy(), raw.C * size ** 2
        if smoothing > 0:
            sigma = smoothing * surface.mean_edge_length / size
            k1, k2, e1, e2, C = cv.smooth_curvature(U, F, N, k1, k2, e1, e2, C, sigma, corner_areas=areas)
        fs = cv.feature_size(U, k1, k2)
        Curvature.computed += 1
        return cls(k1 / size, k2 / size, e1, e2, C / size ** 2, fs * size)


def _edge_topology(faces, with_order=False):
    """Unique undirected edges (e, 2), face_edges (m, 3) for corners (k, k+1), faces per edge (e,).

    Edges are sorted by (lower, higher) vertex. With ``with_order``, also the half-edges (3m,)
    sorted by edge (stable), from the same linear-time grouping (meshkernels.edge_sort).
    """
    from . import meshkernels

    F = np.ascontiguousarray(faces, dtype=np.int64)
    n = int(F.max()) + 1 if F.size else 1
    order, inverse = np.empty(F.size, np.int64), np.empty(F.size, np.int64)
    edges, count = np.empty((F.size, 2), np.int64), np.empty(F.size, np.int64)
    ne = meshkernels.edge_sort(F, n, order, inverse, edges, count)
    # views, not copies: the unwritten tails of the (3m,) buffers were never touched, so they cost no memory
    out = edges[:ne], inverse.reshape(-1, 3), count[:ne]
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

    def __init__(self, vertices, faces, *, _copy=True, _checked=False):
        if _checked:  # arrays of a mesh that passed this validation before (a disk-cache entry)
            self.vertices, self.faces = _frozen(vertices), _frozen(faces)
        else:
            self.vertices, self.faces = _validate(vertices, faces, copy=_copy)
        self._cache = {}
        self._disk_cache = None

    @classmethod
    def _of(cls, vertices, faces):
        """A Mesh of arrays lines3d made itself and hands over (fresh, or already frozen): validated,
        but not copied when they have the right dtypes (a copy of a 1M-face mesh is ~40 MB of
        fresh memory). They are made read-only."""
        return cls(vertices, faces, _copy=False)

    def use_cache(self, cache):
        """Keep this mesh's repair, smooth surfaces and curvature in a disk cache too, so that
        the same mesh (same arrays) in another process loads them instead of computing them.

        ``cache``: True (the default folder and size, :mod:`lines3d.diskcache`), a folder, a
        :class:`~lines3d.diskcache.DiskCache`, or None / False (off, the default). Entries are
        written by a background thread; the interpreter waits for it at exit, and
        ``lines3d.diskcache.flush()`` waits for it at any time (before ``os._exit``, say).
        """
        from . import diskcache

        self._disk_cache = diskcache.resolve(cache)

    def _from_disk(self, kind, build, **options):
        """``(build(entry), None)`` on a disk-cache hit, else ``(None, (cache, key))`` to store
        the computed value under (``(None, None)`` without a disk cache). An entry that does
        not fit this mesh is deleted and counts as a miss."""
        cache = self._disk_cache
        if cache is None:
            return None, None
        if "digest" not in self._cache:
            self._cache["digest"] = cache.digest(self.vertices, self.faces)
        key = cache.key(kind, self._cache["digest"], **options)
        got = cache.load(key, build)
        return (got, None) if got is not None else (None, (cache, key))

    def _kept(self, kind, build, compute, **options):
        """The ``kind`` object for ``options``, once per mesh: from memory, else ``build(entry)`` of the
        disk-cache entry, else ``compute()``, whose ``arrays()`` are then stored."""
        key = (kind, *options.values())
        if key not in self._cache:
            got, store = self._from_disk(kind, build, **options)
            if got is None:
                got = compute()
                if store:
                    store[0].put_later(store[1], got.arrays())
            self._cache[key] = got
        return self._cache[key]

    def _stored(self, kind, compute, checks, **options):
        """Arrays (a dict) for ``kind`` and ``options``, once per mesh (as :meth:`_kept`): from memory,
        else the disk cache, else ``compute()``'s, then stored. ``checks`` maps each name to the
        ``_fits`` arguments (shape, bound[, low, index]) an entry must meet; one that does not is a
        miss. All read-only."""
        key = (kind, *options.values())
        if key not in self._cache:
            got, store = self._from_disk(kind, lambda d: {k: _frozen(_fits(d[k], *c[:2], k, *c[2:]))
                                                          for k, c in checks.items()}, **options)
            if got is None:
                got = {k: _frozen(v) for k, v in compute().items()}
                if store:
                    store[0].put_later(store[1], got)
            self._cache[key] = got
        return self._cache[key]

    def __repr__(self):
        return f"Mesh({len(self.vertices)} vertices, {len(self.faces)} faces)"

    # --- geometry -----------------------------------------------------------------
    @cached_property
    def _face_cross(self):
        """(m, 3) (p1 - p0) x (p2 - p0): twice the area along the normal (one kernel pass, no (m, 3, 3) copy)."""
        from .curvature import face_cross

        return face_cross(self.vertices, self.faces)

    @cached_property
    def _face_unit_and_area(self):
        unit, norm = _unit_and_norm(self._face_cross)
        norm *= 0.5
        return _frozen(unit), _frozen(norm)

    @cached_property
    def face_normals(self):
        """(m, 3) unit normals; zero for degenerate faces."""
        return self._face_unit_and_area[0]

    @cached_property
    def face_areas(self):
        """(m,) triangle areas."""
        return self._face_unit_and_area[1]

    @cached_property
    def vertex_normals(self):
        """(n, 3) area-weighted unit vertex normals (zero for unreferenced vertices)."""
        corner = self.faces.reshape(-1)
        weighted = np.repeat(self._face_cross, 3, axis=0)
        n = len(self.vertices)
        acc = np.stack([np.bincount(corner, weighted[:, c], minlength=n) for c in range(3)], axis=1)
        return _frozen(_unit(acc))

    @cached_property
    def referenced_vertices(self):
        """(n,) bool: vertices used by at least one face."""
        used = np.zeros(len(self.vertices), bool)
        used[self.faces.reshape(-1)] = True
        return _frozen(used)

    @property
    def referenced_points(self):
        """(k, 3) the vertices used by at least one face (the vertex array itself when all are)."""
        used = self.referenced_vertices
        return self.vertices if used.all() else self.vertices[used]

    @cached_property
    def bounding_radius(self):
        """Half the diagonal of the bounding box of the referenced vertices."""
        lo, hi = column_box(self.referenced_points)
        return float(0.5 * np.linalg.norm(hi - lo))

    # --- topology -----------------------------------------------------------------
    @cached_property
    def _topology(self):
        """(edges, face_edges, count, edge_faces, consistent). Not kept in the disk cache: what a cached
        drawing needs of it is in the smooth-surface and feature-edge entries, and only a new crease angle
        (which recomputes the curvature, seconds) needs it again; at 1M faces it would be 91 MB of the
        cache's 1 GB and 0.1 s of writing, against 0.35 s to recompute."""
        from . import meshkernels

        edges, face_edges, count, order = _edge_topology(self.faces, with_order=True)
        edge_faces, consistent = np.empty((len(edges), 2), np.int64), np.empty(len(edges), bool)
        meshkernels.edge_faces(self.faces, order, count, edge_faces, consistent)  # one pass, no temporaries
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
        return _mean_edge_length(self.vertices, self.edges)

    @cached_property
    def dihedral_angles(self):
        """(e,) deviation angle arccos(n1 . n2) in radians across two-face edges, 0 elsewhere.

        A neighbour with the opposite winding is flipped first, so inconsistent
        orientation does not read as a fold. A sliver (area below ``SLIVER_AREA`` times the
        squared mean edge length) has no reliable normal, so its edges get 0 too: a needle
        face along an edge would otherwise draw that edge as a crease.
        """
        from . import meshkernels

        consistent = self._topology[4]  # False where the two faces wind the same way: compare -n2
        angles = np.empty(len(self.edges))
        meshkernels.dihedral(self.face_normals, self.face_areas, self.edge_faces, consistent,
                             SLIVER_AREA * self.mean_edge_length ** 2, angles)
        return _frozen(angles)

    def crease_edges(self, angle):
        """(e,) bool: two-face edges whose dihedral deviation exceeds ``angle`` degrees."""
        return self.dihedral_angles > np.radians(angle)

    def edge_networks(self, mask):
        """The connected networks of the ``mask`` edges (edges joined at shared vertices).

        Returns ``(length, count, closed)``, each ``(e,)`` and given at every edge in
        ``mask`` for its network (0 / False elsewhere): the total length in mean edge
        lengths, the number of edges, and whether the network has no free end (no vertex
        with a single network edge).
        """
        idx = np.flatnonzero(mask)
        length, count, closed = np.zeros(len(mask)), np.zeros(len(mask), np.int64), np.zeros(len(mask), bool)
        length[idx], count[idx], closed[idx] = edge_networks(self.vertices, self.edges[idx], self.mean_edge_length)
        return length, count, closed

    def boundary_edges(self):
        """(e,) bool: edges with exactly one face."""
        return self.edge_face_count == 1

    def solid(self):
        """True when the mesh bounds solids with outward faces: every edge has two faces wound
        oppositely (closed, manifold, coherently oriented) and each connected component's signed
        volume is positive. Seen from outside all of them, the nearest surface on any ray is then a
        front face, so a depth buffer may skip back faces. Cached, on disk too (one value)."""
        def compute():
            hint = self._cache.get("solid hint")  # from repair's orientation pass, when decisive
            return {"solid": np.array([int(self._is_solid() if hint is None else hint)])}

        return bool(self._stored("solid", compute, {"solid": ((1,), 2)})["solid"][0])

    def _is_solid(self):
        from . import meshkernels

        m = len(self.faces)
        if m == 0 or not ((self.edge_face_count == 2).all() and self._topology[4].all()):
            return False
        label, ncomp = _numbered(_component_roots(self.edge_faces[:, 0], self.edge_faces[:, 1], m))
        volume, scale = np.empty(ncomp), np.empty(ncomp)
        meshkernels.component_volumes(self.vertices, np.ascontiguousarray(self.faces, dtype=np.int64), label,
                                      np.zeros(m, bool), ncomp, volume, scale)
        return bool((volume > 1e-9 * scale).all())

    def feature_edges(self, crease_angle):
        """The crease and boundary edges at ``crease_angle`` degrees (cached, on disk too), so that
        drawing them and the contours along creases does not need the whole edge topology."""
        return self._kept("feature_edges", lambda d: FeatureEdges.from_arrays(self, d),
                          lambda: FeatureEdges.of(self, crease_angle), crease_angle=float(crease_angle))

    def curvature(self, crease_angle, smoothing):
        """Curvature of the smooth surface, computed once per (crease_angle, smoothing) and cached.

        ``smoothing`` is the smoothing width in mean edge lengths (0: none).
        """
        surface = self.smooth_surface(crease_angle)
        raw = (lambda: self.curvature(crease_angle, 0.0)) if smoothing > 0 else (lambda: None)
        return self._kept("curvature", lambda d: Curvature.from_arrays(d, len(surface.parent), self.bounding_radius),
                          lambda: Curvature.compute(surface, smoothing, raw()), crease_angle=float(crease_angle),
                          smoothing=float(smoothing))

    def noise(self, crease_angle):
        """(noise, feature radius), cached: :func:`lines3d.scale.surface_noise` of the mesh (in its mean
        edge lengths) and :func:`lines3d.scale.feature_radius` of the unsmoothed curvature of its smooth
        surface at ``crease_angle`` (in that surface's). What :func:`lines3d.scale.auto_smoothing`
        chooses the smoothing from."""
        def compute():
            from .scale import feature_radius, surface_noise

            s = self.smooth_surface(crease_angle)
            noise = surface_noise(self.vertices, self.faces, self.vertex_normals)
            feature = feature_radius(self.curvature(crease_angle, 0.0).k1, s.mean_edge_length, noise)
            return {"noise": np.array([noise]), "inverse_feature": np.array([1.0 / feature])}

        # on disk too: a cached run then reads two numbers, not the unsmoothed curvature
        got = self._stored("noise", compute, {"noise": ((1,), None), "inverse_feature": ((1,), None)},
                           crease_angle=float(crease_angle))
        inverse = float(got["inverse_feature"][0])
        return float(got["noise"][0]), 1.0 / inverse if inverse > 0 else np.inf

    def depth_sample(self, crease_angle):
        """(k, 3) a fixed pseudo-random sample of at most :data:`lines3d.scale.DEPTH_SAMPLES` vertices of
        the smooth surface (cached): where :func:`lines3d.scale.auto_smoothing` measures a view's depth."""
        key = ("depth sample", float(crease_angle))
        if key not in self._cache:
            from .scale import DEPTH_SAMPLES, sample_indices

            V = self.smooth_surface(crease_angle).vertices
            self._cache[key] = _frozen(V[sample_indices(len(V), DEPTH_SAMPLES)])
        return self._cache[key]

    def cleaned(self) -> "Mesh":
        """This mesh repaired for drawing by :func:`repair` with its defaults: welded, without
        degenerate or duplicated faces, coherently wound. Computed once and cached; ``self``
        when nothing needs to change. Each change is logged (logger ``"lines3d"``, INFO).
        :func:`lines3d.extract` and :func:`lines3d.load` draw and return this mesh."""
        if "cleaned" not in self._cache:
            got, store = self._from_disk("cleaned", self._cleaned_from)
            fixed, report = got if got is not None else repair(self)
            if store:
                same = fixed is self
                store[0].put_later(store[1], {"faces": np.empty((0, 3), np.int64) if same else fixed.faces,
                                        "report": np.array(astuple(report), np.int64)})
            for message in report.messages():
                log.info("%s", message)
            if fixed is not self and self._disk_cache is not None:
                fixed._disk_cache = self._disk_cache
                # the repaired arrays follow from these ones (and the code, which keys hold)
                fixed._cache["digest"] = self._cache["digest"] + ".cleaned"
            self._cache["cleaned"] = (fixed, report)
        return self._cache["cleaned"][0]

    def _cleaned_from(self, d):
        """(repaired mesh, report) from a disk-cache entry of :meth:`cleaned`."""
        report = RepairReport(*(int(x) for x in _fits(d["report"], (len(fields(RepairReport)),), 2 ** 62, "report")))
        if not len(d["faces"]):
            return self, report
        fixed = Mesh._of(self.vertices, _fits(d["faces"], (len(d["faces"]), 3), len(self.vertices), "faces"))
        fixed._cache["cleaned"] = (fixed, RepairReport(components=report.components,
                                                       non_orientable_edges=report.non_orientable_edges,
                                                       unreferenced_vertices=report.unreferenced_vertices))
        return fixed, report

    @property
    def repair_report(self) -> "RepairReport":
        """The :class:`RepairReport` of :meth:`cleaned` (computes it on first use)."""
        self.cleaned()
        return self._cache["cleaned"][1]

    def smooth_vertex_faces(self, crease_angle):
        """(offsets (ns + 1,), faces (3 m,)) of :meth:`smooth_surface`: the faces of smooth vertex v
        are faces[offsets[v]:offsets[v + 1]], in increasing order (cached; int32 face ids below
        2^31 faces, half the memory of the largest per-mesh array of a view)."""
        s = self.smooth_surface(crease_angle)
        ns, m = len(s.vertices), len(s.faces)
        index = np.int32 if m < 2 ** 31 else np.int64

        def compute():
            from . import meshkernels

            offsets, faces = np.empty(ns + 1, np.int64), np.empty(3 * m, index)
            meshkernels.vertex_faces(s.faces, ns, offsets, faces)
            return {"offsets": offsets, "faces": faces}

        d = self._stored("vertex_faces", compute, {"offsets": ((ns + 1,), 3 * m + 1),
                                                   "faces": ((3 * m,), m, 0, (index,))},
                         crease_angle=float(crease_angle))
        return d["offsets"], d["faces"]

    def contour_normals(self, crease_angle, crease_min_length, sigma=0.0):
        """(ns, 3) unit normals at the smooth vertices of :meth:`smooth_surface` for occluding
        contours: the sector normal where a vertex is on a drawn crease (:meth:`FeatureEdges.kept`),
        else the vertex's whole area-weighted normal, diffused over the mesh by a Gaussian of width
        ``sigma`` (world units; :func:`lines3d.curvature.smooth_normals`). A crease too short to draw
        (scan noise) then does not cut the contour: both sides of its edges see the same n . v; and
        bumps narrower than ``sigma`` do not ring it with loops (cached per ``sigma``)."""
        key = ("contour_normals", float(crease_angle), float(crease_min_length), float(sigma))
        if key not in self._cache:
            s = self.smooth_surface(crease_angle)
            fe = self.feature_edges(crease_angle)
            on_drawn = np.zeros(len(self.vertices), bool)
            on_drawn[fe.crease_vertices[fe.kept(crease_min_length)].reshape(-1)] = True
            split = on_drawn[s.parent]
            whole = self.vertex_normals
            if sigma > 0:
                from .curvature import smooth_normals

                whole = smooth_normals(self.vertices, self.faces, whole, sigma)
            N = np.where(split[:, None], s.normals, whole[s.parent])
            self._cache[key] = _frozen(N)
        return self._cache[key]

    def contour_face_edges(self, crease_angle, crease_min_length):
        """(m, 3) join keys of the sides of :meth:`smooth_surface`'s faces for occluding contours: the
        smooth edge id, except that the two sides of an edge split by a crease too short to draw
        (:meth:`FeatureEdges.kept`) share the smaller id (so the crossings there chain, see
        :meth:`contour_normals`). Along a drawn crease each side keeps its own: the contour of each
        side ends there, on the crease contour between them. Cached; needs no edge topology of the
        mesh itself."""
        key = ("contour_face_edges", float(crease_angle), float(crease_min_length))
        if key not in self._cache:
            s = self.smooth_surface(crease_angle)
            keys = np.arange(len(s.edges), dtype=np.int64)
            split = (np.bincount(s.parent, minlength=len(self.vertices)) > 1)[s.parent]
            near = np.flatnonzero(split[s.edges].any(axis=1))
            if len(near):
                n = np.int64(len(self.vertices))
                pairs = np.sort(s.parent[s.edges[near]], axis=1)
                fe = self.feature_edges(crease_angle)
                drawn = np.sort(fe.crease_vertices[fe.kept(crease_min_length)], axis=1)
                shared = ~np.isin(pairs[:, 0] * n + pairs[:, 1], drawn[:, 0] * n + drawn[:, 1])
                near, pairs = near[shared], pairs[shared]
            if len(near):
                _, group = np.unique(pairs, axis=0, return_inverse=True)
                group = group.reshape(-1)
                first = np.full(group.max() + 1, np.iinfo(np.int64).max)
                np.minimum.at(first, group, near)
                keys[near] = first[group]
            self._cache[key] = _frozen(keys[s.face_edges])
        return self._cache[key]

    def smooth_surface(self, crease_angle):
        """The mesh split along creases sharper than ``crease_angle`` degrees (cached)."""
        return self._kept("smooth", lambda d: SmoothSurface.from_arrays(self, d),
                          lambda: SmoothSurface(self, self.crease_edges(crease_angle)),
                          crease_angle=float(crease_angle))


# --- repair ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair` changed. Vertices are never moved, removed or reordered.

    welded_vertices : int        vertices whose corners moved to an identical earlier position
    degenerate_faces : int       faces dropped because they repeat a vertex (after welding)
    duplicate_faces : int        faces dropped because an earlier face has the same three vertices
    flipped_faces : int          faces whose winding was reversed
    components : int             connected components over manifold edges
    reversed_components : int    components turned outward (most of their faces faced inward): closed
                                 ones, and open ones that enclose their centroid (scans with holes)
    non_orientable_edges : int   manifold edges still inconsistent (Moebius-like components)
    unreferenced_vertices : int  vertices no face uses (kept; they do not affect drawings)
    """

    welded_vertices: int = 0
    degenerate_faces: int = 0
    duplicate_faces: int = 0
    flipped_faces: int = 0
    components: int = 0
    reversed_components: int = 0
    non_orientable_edges: int = 0
    unreferenced_vertices: int = 0

    @property
    def changed(self) -> bool:
        """Whether the faces were changed at all."""
        return bool(self.welded_vertices or self.degenerate_faces or self.duplicate_faces or self.flipped_faces)

    def messages(self):
        """One short sentence per change (or problem left), for logging."""
        out = []
        if self.welded_vertices:
            out.append(f"welded {self.welded_vertices} duplicated vertex positions")
        if self.degenerate_faces:
            out.append(f"dropped {self.degenerate_faces} degenerate faces (a repeated vertex)")
        if self.duplicate_faces:
            out.append(f"dropped {self.duplicate_faces} duplicated faces")
        if self.flipped_faces:
            why = (f", turning {self.reversed_components} inside-out components outward"
                   if self.reversed_components else "")
            out.append(f"flipped {self.flipped_faces} faces for a consistent winding{why}")
        if self.non_orientable_edges:
            out.append(f"{self.non_orientable_edges} edges stay inconsistently wound (non-orientable surface)")
        return out


def _first_equal_rows(R, unordered=False):
    """(k,) int: for each row of R (k, 3) (any 8-byte dtype), the lowest row index with the same bits
    (with ``unordered``, the same three values in any order)."""
    from . import meshkernels

    out = np.empty(len(R), np.int64)
    meshkernels.first_equal_rows(np.ascontiguousarray(R).view(np.uint64), bool(unordered), out)
    return out


def _weld_map(V, referenced):
    """(n,) int: each referenced vertex -> the first referenced vertex at its exact position
    (itself when unique); unreferenced vertices map to themselves. Positions compare by their bits,
    after + 0.0, so that -0.0 and 0.0 weld."""
    canonical = np.arange(len(V))
    ref = np.flatnonzero(referenced)
    if len(ref) >= 2:
        canonical[ref] = ref[_first_equal_rows(np.asarray(V[ref], np.float64) + 0.0)]
    return canonical


def _repeated_faces(F):
    """(m,) bool: faces with the same three corners (in any order) as an earlier face."""
    return _first_equal_rows(np.asarray(F, np.int64), unordered=True) != np.arange(len(F))


#: An open component is turned outward by its signed volume (about its centroid) when that is at least
#: this fraction of the summed |tetrahedra|: it then encloses its centroid, like a scan with holes.
#: Below it (sheets, height fields, bowls seen edge-on) the majority of the given winding is kept.
OPEN_VOLUME_FRACTION = 0.5


def _orient(mesh):
    """Per-face flips (m,) bool that orient each component coherently, plus counts and whether the
    flipped mesh is :meth:`Mesh.solid` (None where only recomputing it can tell).

    The face graph links the two faces of every manifold edge; an edge whose two half-edges
    run the same way has parity 1. A union-find with parity over those links
    (meshkernels.orient_faces) gives the components and each face's flip relative to its
    component's root. A closed component is then turned so its signed volume is positive; so is
    an open one that encloses its centroid (OPEN_VOLUME_FRACTION); any other open one so that most
    of its faces keep their given winding.
    """
    from . import meshkernels

    F, V = mesh.faces, mesh.vertices
    m = len(F)
    f1, f2 = mesh.edge_faces[:, 0], mesh.edge_faces[:, 1]
    two = mesh.edge_face_count == 2
    odd = two & ~mesh._topology[4]  # the two faces wind the same way along the edge
    a, b = f1[two], f2[two]
    root, flips = np.empty(m, np.int64), np.empty(m, bool)
    meshkernels.orient_faces(a, b, odd[two], m, root, flips)
    label, ncomp = _numbered(root)
    # closed components: all their edges have two faces
    count_at = mesh.edge_face_count[mesh.face_edges]  # (m, 3)
    open_comp = np.zeros(ncomp, bool)
    open_comp[label[(count_at != 2).any(axis=1)]] = True
    # signed volume of each component's faces seen from its centroid: exact and position-free for a
    # closed one; for an open one (a scan with holes) it still tells outward from inward when the
    # faces enclose the centroid, i.e. when |volume| is a good part of the summed |tetrahedra|
    size = np.bincount(label, minlength=ncomp)
    volume, scale = np.empty(ncomp), np.empty(ncomp)
    meshkernels.component_volumes(V, np.ascontiguousarray(F, dtype=np.int64), label, flips, ncomp, volume, scale)
    flipped = np.bincount(label, flips, minlength=ncomp)
    enclosing = np.where(open_comp, np.abs(volume) > OPEN_VOLUME_FRACTION * scale, np.abs(volume) > 1e-9 * scale)
    turn = np.where(enclosing, volume < 0, 2 * flipped > size)
    flips ^= turn[label]
    final = np.bincount(label, flips, minlength=ncomp)
    reversed_closed = int((enclosing & (2 * final > size)).sum())  # most of the faces were inward
    still = int((odd[two] ^ (flips[a] != flips[b])).sum())
    # what Mesh.solid of the flipped mesh gives: every edge two faces wound oppositely, each (closed)
    # component's volume, now |volume|, over _is_solid's 1e-9 * scale; None near that threshold,
    # where the flipped faces' own rounding decides
    solid = False
    if two.all() and not still:
        ratio = np.abs(volume) / np.maximum(scale, 1e-300)
        solid = True if (ratio > 1e-6).all() else False if (ratio < 1e-12).any() else None
    return flips, ncomp, reversed_closed, still, solid


def repair(mesh, *, weld=True, drop_degenerate=True, drop_duplicates=True, orient=True):
    """Clean a mesh for drawing: a new Mesh (or ``mesh`` itself when nothing changes) and a report.

    Vertices are kept as they are, in their order; only the faces change:

    - ``weld``: corners on identical vertex positions (exact, bitwise; -0.0 equals 0.0) are
      re-pointed to the first such vertex, so STL soups and texture seams become connected;
    - ``drop_degenerate``: faces that repeat a vertex are dropped (zero-area faces with three
      distinct vertices are kept: they hold the topology together and are harmless);
    - ``drop_duplicates``: a face with the same three vertices as an earlier one (either
      winding) is dropped;
    - ``orient``: faces are flipped so that each connected component (over edges with exactly
      two faces) is coherently wound; closed components end with a positive signed volume
      (outward normals), open ones keep the winding of the majority of their faces.

    Caveat: a closed component meant to face inward (the wall of a cavity inside a solid) is
    turned outward too. Pass ``orient=False`` to keep windings as given.

    The returned mesh counts as cleaned (its :meth:`Mesh.cleaned` is itself), so
    :func:`lines3d.extract` draws it as it is: ``repair(mesh, orient=False)[0]`` is how to
    draw a mesh without re-orientation. The work is linear in the mesh size (sorts, one
    breadth-first search, pointer jumping): at 2M faces 2.5 s on a clean mesh, 3 s with
    600k flips, 5.5 s for an STL-like soup (2-core machine; pymeshlab's filters took 6-21 s).

    Parameters
    ----------
    mesh : Mesh, trimesh.Trimesh or (vertices, faces)

    Returns
    -------
    (Mesh, RepairReport)

    Raises
    ------
    MeshError
        When no face survives (every face repeats a vertex).

    Example
    -------
    >>> V = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    >>> fixed, report = repair(Mesh(V, [[0, 1, 2], [1, 2, 3]]))  # the second face is wound backwards
    >>> report.flipped_faces, fixed.faces.tolist()
    (1, [[0, 1, 2], [1, 3, 2]])
    """
    mesh = as_mesh(mesh, clean=False)
    F = mesh.faces
    V = mesh.vertices
    n, m0 = len(V), len(F)
    welded = degenerate = duplicate = 0
    if weld:
        canonical = _weld_map(V, mesh.referenced_vertices)
        moved = canonical != np.arange(n)
        if moved.any():
            welded = int((moved & mesh.referenced_vertices).sum())
            F = canonical[F]
    keep = np.ones(len(F), bool)
    if drop_degenerate:
        keep = _distinct_corners(F)
        degenerate = int((~keep).sum())
    if drop_duplicates:
        dup = _repeated_faces(F)  # the first of equal faces is not a repeat
        if drop_degenerate:
            dup &= keep  # counted once, as degenerate
        duplicate = int(dup.sum())
        keep &= ~dup
    if not keep.any():
        raise MeshError(f"the mesh has no usable faces: all {m0} faces repeat a vertex"
                        + (" (after welding identical positions)" if welded else ""))
    if keep.all() and not welded:
        work = mesh
    else:
        work = Mesh._of(V, F[keep])
    flipped = reversed_closed = still = 0
    ncomp = 0
    if orient:
        flips, ncomp, reversed_closed, still, solid = _orient(work)
        flipped = int(flips.sum())
        if flipped:
            G = work.faces.copy()
            G[flips] = G[flips][:, [0, 2, 1]]
            work = Mesh._of(V, G)
        if solid is not None:
            work._cache["solid hint"] = solid  # Mesh.solid without the components again (0.1 s at 1M)
    report = RepairReport(welded, degenerate, duplicate, flipped, ncomp, reversed_closed, still,
                          int(n - work.referenced_vertices.sum()))
    work._cache["cleaned"] = (work, RepairReport(components=ncomp, non_orientable_edges=still,
                                                 unreferenced_vertices=report.unreferenced_vertices))
    return work, report


def _validate(vertices, faces, copy=True):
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
    elif not np.issubdtype(F.dtype, np.integer):
        raise MeshError(f"faces must be (m, 3) integers, got {F.dtype}")
    V = V.astype(np.float64, copy=copy)
    bad = ~np.isfinite(V)
    if bad.any():
        row = int(np.argwhere(bad)[0, 0])
        raise MeshError(f"vertex coordinates must be finite, vertex {row} is {V[row].tolist()}")
    lo, hi = F.min(), F.max()
    if lo < 0 or hi >= len(V):
        raise MeshError(f"face indices must be in [0, {len(V) - 1}], got values in [{int(lo)}, {int(hi)}]")
    F = F.astype(np.int64, copy=copy)
    big = np.abs(V) > MAX_COORDINATE
    if big.any():
        row = int(np.argwhere(big)[0, 0])
        raise MeshError(f"vertex coordinates must be at most {MAX_COORDINATE:g} in magnitude (squared lengths "
                        f"must not overflow), vertex {row} is {V[row].tolist()}; rescale the mesh")
    used = np.zeros(len(V), bool)
    used[F.reshape(-1)] = True
    lo, hi = column_box(V[used] if not used.all() else V)
    extent = float(np.linalg.norm(hi - lo))
    if 0 < extent < MIN_EXTENT:
        raise MeshError(f"the mesh is {extent:.3g} across, below the smallest size lines3d draws "
                        f"({MIN_EXTENT:g}); rescale the mesh")
    return _frozen(V), _frozen(F)


def as_mesh(obj, clean=True) -> Mesh:
    """A Mesh from a Mesh, a trimesh.Trimesh / Scene, or a (vertices, faces) pair.

    With ``clean`` (the default), the result is :meth:`Mesh.cleaned`: repaired for drawing.
    """
    if isinstance(obj, Mesh):
        mesh = obj
    elif (type(obj).__module__ or "").startswith("trimesh"):
        mesh = _from_trimesh(obj)
    elif isinstance(obj, (tuple, list)) and len(obj) == 2:
        mesh = Mesh(*obj)
    else:
        raise MeshError(f"expected a lines3d.Mesh, a trimesh.Trimesh or (vertices, faces), got "
                        f"{type(obj).__name__}")
    return mesh.cleaned() if clean else mesh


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


#: File formats :func:`load` reads (by extension). All are plain geometry: none can run code.
#: Scene formats that can pull in other files (glTF's external buffers and images, 3MF, DAE,
#: and trimesh's own loaders for archives and URLs) are left out on purpose; a self-contained
#: binary glTF (.glb) is read from its bytes alone, with nothing resolved outside it.
FORMATS = ("obj", "ply", "off", "stl", "glb")


def load(path, cache=None, *, glb_limits=None) -> Mesh:
    """Load a triangle mesh file (.obj, .ply, .off, .stl or .glb), keeping the vertex order.

    ``cache``: keep the repair, smooth surfaces and curvature in a disk cache (see
    :meth:`Mesh.use_cache`: True for the default folder, a folder, or a DiskCache). The parsed
    arrays are kept too, keyed by a hash of the file's bytes, so the same file loads without
    being parsed again.

    The file is read from its own bytes only: references to other files (an OBJ's material
    library and textures, a glTF's external buffers) are not followed. The mesh is returned
    :meth:`~Mesh.cleaned`: identical positions welded (STL soups, texture seams), degenerate
    and duplicated faces dropped, windings made coherent; each change is logged.

    The file is read once: the bytes hashed for the cache are the bytes parsed, so a file
    rewritten meanwhile can neither crash the process nor be stored under another version's key.

    ``glb_limits``: a :class:`lines3d.glb.Limits` bounding a .glb file's nodes, tree depth, mesh
    instances and flattened triangles (None: its defaults).

    Raises
    ------
    MeshFileError
        A missing, empty, unreadable, truncated or unsupported file, one that holds no
        valid triangle mesh, or a .glb past ``glb_limits``; the message names the file.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise MeshFileError(f"mesh file not found: {path}")
    if os.path.isdir(path):
        raise MeshFileError(f"expected a mesh file, got a directory: {path}")
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if ext not in FORMATS:
        shown = f".{ext}" if ext else "no extension"
        raise MeshFileError(f"unsupported mesh format ({shown}): {path}; lines3d reads "
                            + ", ".join("." + f for f in FORMATS))
    from . import diskcache, glb

    store = diskcache.resolve(cache)
    data = _read_file(path)  # once: the bytes hashed are the bytes parsed (no mmap of a file that can change)
    if ext == "glb":  # its bounds hold for a cached file too
        glb.check(path, glb.header(path, data), glb_limits)
    file_key = None
    if store is not None:  # the mesh of these very bytes, stored by an earlier load: no parse
        file_key = store.key("file", _bytes_digest(data), format=ext, readers=_reader_versions())
        mesh = _from_file_entry(store, file_key)
        if mesh is not None:
            return mesh.cleaned()
    mesh = _parse(path, ext, data, glb_limits)
    mesh.use_cache(store)
    try:
        cleaned = mesh.cleaned()
    except MeshFileError:
        raise
    except MeshError as exc:
        raise MeshFileError(f"cannot read mesh file {path}: {exc}") from None
    if file_key is not None:
        store.put_later(file_key, {"vertices": mesh.vertices, "faces": mesh.faces, "digest": np.array(mesh._cache["digest"])})
    return cleaned


def _unreadable(path, exc=None):
    """The MeshFileError of a mesh file that cannot be read (``exc``: the OSError) or is empty."""
    if exc is None:
        return MeshFileError(f"mesh file is empty: {path}")
    return MeshFileError(f"cannot read mesh file {path}: {exc.strerror or exc}")


def _read_file(path):
    """The bytes of a mesh file; :func:`_unreadable` when it cannot be read or is empty.

    A plain read, never a memory map: a map of a file that another process truncates meanwhile
    kills the reader with SIGBUS.
    """
    try:
        with open(path, "rb", buffering=0) as fh:  # unbuffered: one allocation (buffered, a copy joins the chunks)
            data = fh.readall()
    except OSError as exc:
        raise _unreadable(path, exc) from None
    if not data:
        raise _unreadable(path)
    return data


def _bytes_digest(data):
    """Hex hash of ``data``, the bytes :func:`_read_file` read from a mesh file."""
    return hashlib.blake2b(data, digest_size=20).hexdigest()


_READERS = None


def _reader_versions():
    """The installs of the packages whose code parses mesh files (a part of the file entries' key)."""
    global _READERS
    if _READERS is None:
        from .diskcache import package_stamp

        _READERS = (np.__version__, package_stamp("numpy"), package_stamp("trimesh"))
    return _READERS


def _from_file_entry(store, key):
    """The (uncleaned) Mesh of a stored file entry, using ``store``, or None (a miss; a bad entry is deleted)."""
    def build(d):
        V, F = d["vertices"], d["faces"]
        if not len(F):
            raise ValueError("faces: none")
        digest = str(d["digest"])
        if not re.fullmatch(r"[0-9a-f]{40}", digest):
            raise ValueError("digest: not a digest")
        # these arrays passed Mesh's validation when they were stored, and the CRC says they are the
        # same bytes: the shape and range checks are enough (no MeshError path, no copy)
        mesh = Mesh(_fits(V, (len(V), 3), None, "vertices"), _fits(F, (len(F), 3), len(V), "faces"), _checked=True)
        mesh.use_cache(store)
        mesh._cache["digest"] = digest  # the digest of these arrays, computed when the entry was stored
        return mesh

    return store.load(key, build)


def _parse(path, ext, data, glb_limits=None) -> Mesh:
    """The Mesh (not yet cleaned) in a file's bytes; MeshFileError naming ``path`` if there is none."""
    fast = None
    if ext == "glb":  # flattened by lines3d itself, within glb_limits (trimesh's Scene is not built)
        from . import glb

        fast = glb.read(path, data, glb_limits)
    elif ext == "stl":
        from . import stl

        fast = stl.read_binary(data, path)
        if fast is None:
            data = stl.ascii_bytes(data, path)
    elif ext == "ply":
        fast = _read_binary_ply(path, data)
        if fast is None:
            _check_ascii_ply(path, data)
    if fast is not None:  # a GLB, a binary STL, a plain binary PLY of triangles: numpy, not trimesh's loader (~2 s)
        try:
            return Mesh._of(*fast)
        except MeshError as exc:
            raise MeshFileError(f"cannot read mesh file {path}: {exc}") from None
    import io

    import trimesh

    try:
        # a file object and no resolver: nothing outside these bytes is opened
        obj = trimesh.load(io.BytesIO(data), file_type=ext, process=False, force="mesh")
    except MemoryError:
        raise MeshFileError(f"cannot read mesh file {path}: it declares more data than fits in memory") from None
    except Exception as exc:  # trimesh raises many kinds of errors for junk
        text = " ".join(str(exc).split())[:200]
        if isinstance(exc, (KeyError, IndexError, TypeError, AttributeError, AssertionError)) or len(text) < 12:
            text = f"{type(exc).__name__}: {text}" if text else type(exc).__name__  # 'x' alone says nothing
        raise MeshFileError(f"cannot read mesh file {path}: not a valid {ext.upper()} file ({text})") from None
    try:
        mesh = _from_trimesh(obj)
        _check_complete(path, mesh, data)
        return mesh
    except MeshFileError:
        raise
    except MeshError as exc:
        raise MeshFileError(f"cannot read mesh file {path}: {exc}") from None


_PLY_TYPES = {"char": "i1", "uchar": "u1", "short": "i2", "ushort": "u2", "int": "i4", "uint": "u4",
              "float": "f4", "double": "f8", "int8": "i1", "uint8": "u1", "int16": "i2", "uint16": "u2",
              "int32": "i4", "uint32": "u4", "float32": "f4", "float64": "f8"}


def _read_binary_ply(path, data):
    """(V (n, 3) float64, F (m, 3) int64) of a binary PLY holding a vertex element (scalar
    properties, x y z among them) and then a face element of triangles (one integer list,
    scalars beside it) and nothing else; None for any other PLY (trimesh reads those).

    Raises MeshFileError when the data is shorter than the header declares.
    """
    end = data.find(b"end_header", 0, 65536)
    if not data.startswith(b"ply") or end < 0:
        return None
    body = data.index(b"\n", end) + 1
    lines = data[:end].decode("latin-1").splitlines()
    if len(lines) < 2 or lines[1].split()[:2] not in (["format", "binary_little_endian"], ["format", "binary_big_endian"]):
        return None
    order = "<" if "little" in lines[1] else ">"
    elements = []  # [name, count, [(prop, dtype or ("list", count dtype, item dtype))]]
    for line in lines[2:]:
        w = line.split()
        if not w or w[0] in ("comment", "obj_info"):
            continue
        if w[0] == "element" and len(w) == 3 and w[2].isdigit():
            elements.append([w[1], int(w[2]), []])
        elif w[0] == "property" and elements and len(w) == 3 and w[1] in _PLY_TYPES:
            elements[-1][2].append((w[2], order + _PLY_TYPES[w[1]]))
        elif (w[0] == "property" and elements and len(w) == 5 and w[1] == "list" and w[2] in _PLY_TYPES
              and w[3] in _PLY_TYPES):
            elements[-1][2].append((w[4], ("list", order + _PLY_TYPES[w[2]], order + _PLY_TYPES[w[3]])))
        else:
            return None
    if [e[0] for e in elements] != ["vertex", "face"]:
        return None
    (_, n, vprops), (_, m, fprops) = elements
    if any(isinstance(t, tuple) for _, t in vprops) or not {"x", "y", "z"} <= {p for p, _ in vprops}:
        return None
    lists = [p for p, t in fprops if isinstance(t, tuple)]
    if len(lists) != 1 or not np.dtype(dict(fprops)[lists[0]][2]).kind in "iu":
        return None
    fields = []
    for p, t in fprops:  # a triangle list is a count and three items
        fields += [(p + "#n", t[1]), (p, t[2], (3,))] if isinstance(t, tuple) else [(p, t)]
    vdt, fdt = np.dtype([(p, t) for p, t in vprops]), np.dtype(fields)
    have = len(data) - body
    if have < n * vdt.itemsize + m * fdt.itemsize:
        name, k = ("vertex", have // vdt.itemsize) if have < n * vdt.itemsize else \
            ("face", (have - n * vdt.itemsize) // fdt.itemsize)
        raise MeshFileError(f"mesh file {path} is truncated: its header declares {n if name == 'vertex' else m} "
                            f"{name} elements, only {k} were read")
    vert = np.frombuffer(data, vdt, n, body)
    face = np.frombuffer(data, fdt, m, body + n * vdt.itemsize)
    if m and not np.all(face[lists[0] + "#n"] == 3):
        return None  # polygons (or a count that is not 3): trimesh triangulates them
    V = np.empty((n, 3))
    for k, name in enumerate("xyz"):
        V[:, k] = vert[name]
    return V, face[lists[0]].astype(np.int64)


def _check_ascii_ply(path, data):
    """Refuse an ASCII PLY whose header declares more elements than it has lines after the header
    (one element a line): trimesh reads what is there and fails later in words about faces."""
    end = data.find(b"end_header", 0, 65536)
    if not data.startswith(b"ply") or end < 0:
        return
    lines = data[:end].decode("latin-1").splitlines()
    if len(lines) < 2 or lines[1].split()[:1] != ["format"] or lines[1].split()[1:2] != ["ascii"]:
        return
    declared = {}
    for line in lines[2:]:
        w = line.split()
        if len(w) == 3 and w[0] == "element" and w[2].isdigit():
            declared[w[1]] = int(w[2])
    body = data.find(b"\n", end) + 1
    total = sum(declared.values())
    if body == 0 or total <= data.count(b"\n", body) + 1:
        return
    b = np.frombuffer(data, np.uint8, offset=body)  # fewer lines than elements: count the values
    text = ~np.isin(b, np.frombuffer(b" \t\r\n\v\f", np.uint8))
    have = int(text[0]) + int(np.count_nonzero(text[1:] & ~text[:-1])) if len(b) else 0
    if total > have:
        what = ", ".join(f"{n} {name}" for name, n in declared.items())
        raise MeshFileError(f"mesh file {path} is truncated: its header declares {what} elements, more than the "
                            f"{have} values the file holds")


def weld(mesh: Mesh) -> Mesh:
    """Join corners that sit on identical vertex positions (STL soups, OBJ texture seams).

    The vertex array is kept as it is, in its order; faces are re-pointed to the first
    vertex at each position, so the copies become unreferenced. Returns ``mesh`` itself
    when no two referenced vertices coincide. :func:`repair` does this and more.
    """
    canonical = _weld_map(mesh.vertices, mesh.referenced_vertices)
    F = canonical[mesh.faces]
    if np.array_equal(F, mesh.faces):
        return mesh
    return Mesh._of(mesh.vertices, F)


# a face line holding the index 0 (the literal "\nf" prefix makes the scan fast: ~20 ms per MB)
_OBJ_ZERO_INDEX = re.compile(rb"\n[ \t]*f[ \t][^\n]*?(?<=[ \t])0(?:/[^ \t\r\n]*)?(?=[ \t\r\n]|$)")


def _check_complete(path, mesh, data):
    """Catch files trimesh reads without complaint: truncated PLY (element counts) or OBJ (a cut
    last face line), and OBJ faces with the invalid index 0 (OBJ counts from 1)."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".ply":
        header = data[:65536].split(b"end_header", 1)[0].decode("latin-1", "replace")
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
        lines = [l.strip() for l in data[-4096:].splitlines() if l.strip()]
        last = lines[-1].split() if lines else []
        if last and last[0] == b"f" and len(last) < 4:
            raise MeshFileError(f"mesh file {path} is truncated or malformed: its last face line "
                                f"{b' '.join(last).decode('latin-1')!r} has fewer than 3 vertices")
        head = b"\n" + data[:4096]  # the first line has no newline before it
        bad = _OBJ_ZERO_INDEX.search(head)
        at = bad.start() if bad else None  # offset in data of the newline ending the line before
        if bad is None:
            bad = _OBJ_ZERO_INDEX.search(data, 4000)
            at = bad.start() + 1 if bad else None
        if bad is not None:
            line = data.count(b"\n", 0, at) + 1
            text = data[at:].split(b"\n", 1)[0].strip().decode("latin-1")[:60]
            raise MeshFileError(f"mesh file {path} is malformed: line {line} has the face index 0 "
                                f"(OBJ indices start at 1): {text!r}")
