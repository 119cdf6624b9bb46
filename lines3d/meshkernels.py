"""Scalar per-mesh kernels (topology, orientation), loops in :mod:`lines3d.compiled.meshkernels`.

Each function fills preallocated outputs, as its compiled loop does; this front only hands the loops
contiguous arrays of their types (int64 indices, float64 values, numpy bools as uint8 views, which
share memory, so a bool output is written in place). The loops are serial: each is one linear pass
(a counting sort, a union-find), a few tens of ms at 1M faces.
"""
import numpy as np

from .compiled import flags as _flags
from .compiled import float64 as _f64
from .compiled import int64 as _i64
from .compiled import meshkernels as _compiled


def first_equal_rows(R, unordered, out):
    """out[i] = the lowest j with row R[j] == R[i] exactly (R (k, 3) uint64; out (k,) int64); with
    ``unordered``, rows compare as sets of three (each row's values sorted first).

    One pass in row order over an open-addressing hash table (linear probing, at most half full):
    expected linear time, where sorting the rows took 0.1-0.3 s at 1M rows."""
    _compiled.first_equal_rows(np.ascontiguousarray(R, dtype=np.uint64), bool(unordered), out)


def edge_sort(faces, n, order, inverse, edges, count):
    """Group the half-edges of ``faces`` (m, 3) into undirected edges without a comparison sort.

    Half-edge h = 3 f + k runs from corner k to corner k + 1 of face f; its key is (lo, hi), its
    vertices in increasing order. ``order`` (3m,) gets the half-edges sorted by key, ties in index
    order (a stable sort: a counting sort by lo, then a stable sort of each lo bucket by hi);
    ``inverse`` (3m,) the rank of each half-edge's key among the distinct keys; ``edges`` (3m, 2) and
    ``count`` (3m,), in their first rows, each distinct key and how many half-edges have it. Returns
    the number of distinct keys (edges). ``n``: number of vertices (every index < n).
    """
    return _compiled.edge_sort(_i64(faces), int(n), order, inverse, edges, count)


def orient_faces(f1, f2, odd, m, root, flips):
    """Components and coherent orientation of the face graph (one edge per manifold mesh edge).

    f1, f2 : (k,) the two faces of each manifold edge; odd : (k,) bool, the two wind the same way
    along it (so one of them must flip). A union-find with parity: ``root`` (m,) gets each face's
    component root (its lowest face index), ``flips`` (m,) bool whether the face flips relative to
    that root. An odd cycle (a non-orientable surface) keeps the first parity that reached it.
    """
    _compiled.orient_faces(_i64(f1), _i64(f2), _flags(odd), int(m), root, flips.view(np.uint8))


def component_volumes(V, F, label, flips, ncomp, volume, scale):
    """Signed volume (x 6) of each component's faces seen from its centroid, and the sum of |tetrahedra|.

    V : (n, 3); F : (m, 3); label : (m,) component of each face; flips : (m,) bool, a flipped face
    counts with the opposite sign. The centroid is the mean of the component's face centroids.
    volume, scale : (ncomp,) outputs.
    """
    _compiled.component_volumes(_f64(V), _i64(F), _i64(label), _flags(flips), int(ncomp), volume, scale)


def dihedral(face_normals, face_areas, edge_faces, consistent, min_area, out):
    """out[e] = arccos(n1 . n2) across two-face edge e (n2 negated where the two faces wind the same
    way along it, ``consistent`` False); 0 for other edges and where either face's area is at most
    ``min_area`` (a sliver's normal is noise)."""
    _compiled.dihedral(_f64(face_normals), _f64(face_areas), _i64(edge_faces), _flags(consistent), float(min_area),
                       out)


def corner_sums(corner_id, face_values, out):
    """out[corner_id[3 f + k]] += face_values[f] for every corner: per-vertex sums of (m, c) face values."""
    _compiled.corner_sums(_i64(corner_id), _f64(face_values), out)


def edge_lengths(V, edges):
    """Sum of |V[a] - V[b]| over the edges (a, b)."""
    return _compiled.edge_lengths(_f64(V), _i64(edges))


def unit_rows(X, unit, norm):
    """unit[i] = X[i] / |X[i]| (0 where |X[i]| = 0) and norm[i] = |X[i]| for the rows of X (n, 3)."""
    _compiled.unit_rows(_f64(X), unit, norm)


def vertex_faces(F, n, offsets, faces):
    """Counting sort of corners by vertex: faces[offsets[v]:offsets[v + 1]] are the faces of vertex v.

    F : (m, 3) int; n : vertex count; offsets : (n + 1,) int64 out; faces : (3 m,) int32 or int64 out.
    """
    _compiled.vertex_faces(_i64(F), int(n), offsets, faces)


def ring_faces(G, near, rings, keep):
    """Grow the vertex mask ``near`` (n,) bool in place by ``rings`` rings over the faces G (m, 3) (each
    ring adds the corners of every face touching the mask), then keep[f] = all three corners of f are in it."""
    _compiled.ring_faces(_i64(G), near.view(np.uint8), int(rings), keep.view(np.uint8))


def edge_faces(faces, order, count, edge_faces, consistent):
    """From :func:`edge_sort`'s half-edges ``order`` (3m,) grouped by edge and ``count`` (e,): the first
    two faces of each edge, ``edge_faces`` (e, 2) (-1 where absent), and ``consistent`` (e,) bool:
    whether those two half-edges run opposite ways (one from the lower to the higher vertex, one back)."""
    _compiled.edge_faces(_i64(faces), _i64(order), _i64(count), edge_faces, consistent.view(np.uint8))


def split_edges(sfaces, face_edges, edge_faces, count, out_face_edges, out_edges, out_count):
    """The edges of ``sfaces`` (m, 3), a mesh's faces with its vertices split (the smooth surface), from
    the mesh's ``face_edges`` (m, 3), ``edge_faces`` (e, 2) and ``count`` (e,) (every count <= 2).

    Mesh edge i is smooth edge i, as its side in its first face joins them; its side in a second face
    that joins other smooth vertices (a cut crease) is a new edge, numbered from e on. Writes
    out_face_edges (m, 3) and, in their first rows, out_edges (2e, 2) and out_count (2e,); returns
    the number of smooth edges.
    """
    return _compiled.split_edges(_i64(sfaces), _i64(face_edges), _i64(edge_faces), _i64(count), out_face_edges,
                                 out_edges, out_count)
