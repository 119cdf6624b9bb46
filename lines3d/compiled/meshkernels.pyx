# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Kernels of lines3d.meshkernels: per-mesh topology (edge grouping, duplicate rows, faces per edge and
per vertex), orientation (a union-find with parity) and per-edge or per-face scalars.

All serial: each is one linear pass (a counting sort, a union-find), a few tens of ms at 1M faces.
Index arrays are int64 (the per-vertex face lists int32 or int64), flags uint8 views of numpy bools.
"""
import numpy as np

from libc.math cimport acos, fabs, sqrt
from libc.stdint cimport int32_t, int64_t, uint8_t, uint64_t
from libc.stdlib cimport free, malloc

#: Buckets (half-edges leaving one vertex) longer than this are sorted with a merge sort, not by insertion.
cdef enum:
    INSERTION_MAX = 32

ctypedef fused index_t:
    int32_t
    int64_t


cdef inline uint64_t _mix(uint64_t x) noexcept nogil:
    """splitmix64's finalizer: every input bit reaches every output bit."""
    x = x ^ (x >> 30)
    x = x * <uint64_t>0xBF58476D1CE4E5B9
    x = x ^ (x >> 27)
    x = x * <uint64_t>0x94D049BB133111EB
    return x ^ (x >> 31)


cdef inline void _row3(const uint64_t[:, ::1] R, Py_ssize_t i, bint unordered, uint64_t* a, uint64_t* b,
                       uint64_t* c) noexcept nogil:
    """Row i of R into (a, b, c); with ``unordered``, sorted ascending."""
    cdef uint64_t x = R[i, 0], y = R[i, 1], z = R[i, 2], t
    if unordered:  # a sorting network of min and max (no branches to mispredict on random rows)
        t = x if x < y else y
        y = y if x < y else x
        x = t
        t = y if y < z else z
        z = z if y < z else y
        y = t
        t = x if x < y else y
        y = y if x < y else x
        x = t
    a[0] = x
    b[0] = y
    c[0] = z


def first_equal_rows(const uint64_t[:, ::1] R, bint unordered, int64_t[::1] out):
    """out[i] = the lowest j with row R[j] == R[i] exactly (R (k, 3) uint64; out (k,) int64); with
    ``unordered``, rows compare as sets of three (each row's values sorted first).

    One pass in row order over an open-addressing hash table (linear probing, at most half full):
    expected linear time."""
    cdef Py_ssize_t k = R.shape[0], size = 2, i
    while size < 2 * k:
        size *= 2
    table_a = np.full(size, -1, np.int64)  # numpy's allocator: large arrays on huge pages, fewer faults
    cdef int64_t[::1] table_v = table_a
    cdef int64_t* table = &table_v[0]
    cdef uint64_t mask = <uint64_t>(size - 1), slot, a, b, c, x, y, z
    cdef int64_t j
    with nogil:
        for i in range(k):
            _row3(R, i, unordered, &a, &b, &c)
            slot = _mix(_mix(_mix(a) ^ b) ^ c) & mask
            while True:
                j = table[slot]
                if j < 0:
                    table[slot] = i
                    out[i] = i
                    break
                _row3(R, j, unordered, &x, &y, &z)
                if x == a and y == b and z == c:
                    out[i] = j
                    break
                slot = (slot + 1) & mask


cdef inline void _merge_sort_by(int64_t[::1] order, Py_ssize_t s, Py_ssize_t e, const int64_t* key,
                                int64_t* tmp) noexcept nogil:
    """Stable bottom-up merge sort of order[s:e] by key[order[i]]; tmp holds at least e - s values."""
    cdef Py_ssize_t width = 1, lo, mid, end, i, j, o, t
    while width < e - s:
        lo = s
        while lo < e:
            mid = lo + width if lo + width < e else e
            end = lo + 2 * width if lo + 2 * width < e else e
            i = lo
            j = mid
            for o in range(lo, end):
                if j >= end or (i < mid and key[order[i]] <= key[order[j]]):  # ties from the left: stable
                    tmp[o - s] = order[i]
                    i += 1
                else:
                    tmp[o - s] = order[j]
                    j += 1
            lo += 2 * width
        for t in range(s, e):
            order[t] = tmp[t - s]
        width *= 2


def edge_sort(const int64_t[:, ::1] faces, Py_ssize_t n, int64_t[::1] order, int64_t[::1] inverse,
              int64_t[:, ::1] edges, int64_t[::1] count):
    """Group the half-edges of ``faces`` (m, 3) into undirected edges without a comparison sort.

    Half-edge h = 3 f + k runs from corner k to corner k + 1 of face f; its key is (lo, hi), its
    vertices in increasing order. ``order`` (3m,) gets the half-edges sorted by key, ties in index
    order (a stable sort: a counting sort by lo, then a stable sort of each lo bucket by hi);
    ``inverse`` (3m,) the rank of each half-edge's key among the distinct keys; ``edges`` (3m, 2) and
    ``count`` (3m,), in their first rows, each distinct key and how many half-edges have it. Returns
    the number of distinct keys (edges). ``n``: number of vertices (every index < n).
    """
    cdef Py_ssize_t m = faces.shape[0], m3 = 3 * m
    hi_a = np.empty(m3, np.int64)  # the higher vertex of each half-edge; the lower one is its bucket
    start_a = np.zeros(n + 1, np.int64)
    fill_a = np.empty(n, np.int64)
    cdef int64_t[::1] hi_v = hi_a, start = start_a, fill = fill_a
    cdef int64_t* hi = &hi_v[0] if m3 > 0 else NULL
    cdef Py_ssize_t f, k, v, s, e, i, j, longest = 0, ne = 0
    cdef int64_t a, b, x, key, h
    cdef int64_t* tmp = NULL
    with nogil:
        for f in range(m):
            for k in range(3):
                a = faces[f, k]
                b = faces[f, (k + 1) % 3]
                hi[3 * f + k] = a if a > b else b
                start[(a if a < b else b) + 1] += 1
        for v in range(n):
            start[v + 1] += start[v]
            fill[v] = start[v]
            if start[v + 1] - start[v] > longest:
                longest = start[v + 1] - start[v]
        for f in range(m):
            for k in range(3):
                a = faces[f, k]
                b = faces[f, (k + 1) % 3]
                v = a if a < b else b
                order[fill[v]] = 3 * f + k
                fill[v] += 1
        if longest > INSERTION_MAX:
            tmp = <int64_t*>malloc(longest * sizeof(int64_t))
    if longest > INSERTION_MAX and tmp == NULL:
        raise MemoryError()
    with nogil:
        for v in range(n):
            s = start[v]
            e = start[v + 1]
            if e - s > INSERTION_MAX:
                _merge_sort_by(order, s, e, hi, tmp)
                continue
            for i in range(s + 1, e):  # stable insertion sort by hi
                x = order[i]
                key = hi[x]
                j = i - 1
                while j >= s and hi[order[j]] > key:
                    order[j + 1] = order[j]
                    j -= 1
                order[j + 1] = x
        free(tmp)
        for v in range(n):  # the bucket is the lower vertex: a new key where hi changes within it
            for i in range(start[v], start[v + 1]):
                h = order[i]
                if i == start[v] or hi[h] != hi[order[i - 1]]:
                    edges[ne, 0] = v
                    edges[ne, 1] = hi[h]
                    count[ne] = 0
                    ne += 1
                inverse[h] = ne - 1
                count[ne - 1] += 1
    return ne


cdef inline int64_t _find(int64_t* parent, uint8_t* parity, int64_t x, uint8_t* p_out) noexcept nogil:
    """Root of x, and into p_out the parity of x relative to it, compressing the path."""
    cdef int64_t r = x, y, nxt
    cdef uint8_t p = 0, py, pn
    while parent[r] != r:
        p ^= parity[r]
        r = parent[r]
    y = x
    py = p
    while parent[y] != y:  # point every node of the path at the root, with its own parity
        nxt = parent[y]
        pn = py ^ parity[y]
        parent[y] = r
        parity[y] = py
        y = nxt
        py = pn
    p_out[0] = p
    return r


def orient_faces(const int64_t[::1] f1, const int64_t[::1] f2, const uint8_t[::1] odd, Py_ssize_t m,
                 int64_t[::1] root, uint8_t[::1] flips):
    """Components and coherent orientation of the face graph (one edge per manifold mesh edge).

    f1, f2 : (k,) the two faces of each manifold edge; odd : (k,) bool, the two wind the same way
    along it (so one of them must flip). A union-find with parity: ``root`` (m,) gets each face's
    component root (its lowest face index), ``flips`` (m,) bool whether the face flips relative to
    that root. An odd cycle (a non-orientable surface) keeps the first parity that reached it.
    """
    parent_a = np.arange(m, dtype=np.int64)
    parity_a = np.zeros(m, np.uint8)
    cdef int64_t[::1] parent_v = parent_a
    cdef uint8_t[::1] parity_v = parity_a
    cdef int64_t* parent = &parent_v[0] if m > 0 else NULL
    cdef uint8_t* parity = &parity_v[0] if m > 0 else NULL
    cdef Py_ssize_t e, f
    cdef int64_t ra, rb, r
    cdef uint8_t pa, pb, p, w
    with nogil:
        for e in range(f1.shape[0]):
            ra = _find(parent, parity, f1[e], &pa)
            rb = _find(parent, parity, f2[e], &pb)
            if ra == rb:
                continue
            w = pa ^ pb ^ (1 if odd[e] else 0)
            if ra < rb:
                parent[rb] = ra
                parity[rb] = w
            else:
                parent[ra] = rb
                parity[ra] = w
        for f in range(m):
            r = _find(parent, parity, f, &p)
            root[f] = r
            flips[f] = p == 1


def component_volumes(const double[:, ::1] V, const int64_t[:, ::1] F, const int64_t[::1] label,
                      const uint8_t[::1] flips, Py_ssize_t ncomp, double[::1] volume, double[::1] scale):
    """Signed volume (x 6) of each component's faces seen from its centroid, and the sum of |tetrahedra|.

    V : (n, 3); F : (m, 3); label : (m,) component of each face; flips : (m,) bool, a flipped face
    counts with the opposite sign. The centroid is the mean of the component's face centroids.
    volume, scale : (ncomp,) outputs.
    """
    ref_a = np.zeros((ncomp, 3))
    size_a = np.zeros(ncomp)
    cdef double[:, ::1] ref = ref_a
    cdef double[::1] size = size_a
    cdef Py_ssize_t f, k, c
    cdef int64_t a, b, d
    cdef double q0x, q0y, q0z, q1x, q1y, q1z, q2x, q2y, q2z, v6
    with nogil:
        for f in range(F.shape[0]):
            c = label[f]
            size[c] += 1.0
            for k in range(3):
                ref[c, k] += (V[F[f, 0], k] + V[F[f, 1], k] + V[F[f, 2], k]) / 3.0
        for c in range(ncomp):
            for k in range(3):
                ref[c, k] /= size[c]
            volume[c] = 0.0
            scale[c] = 0.0
        for f in range(F.shape[0]):
            c = label[f]
            a = F[f, 0]
            b = F[f, 1]
            d = F[f, 2]
            q0x = V[a, 0] - ref[c, 0]
            q0y = V[a, 1] - ref[c, 1]
            q0z = V[a, 2] - ref[c, 2]
            q1x = V[b, 0] - ref[c, 0]
            q1y = V[b, 1] - ref[c, 1]
            q1z = V[b, 2] - ref[c, 2]
            q2x = V[d, 0] - ref[c, 0]
            q2y = V[d, 1] - ref[c, 1]
            q2z = V[d, 2] - ref[c, 2]
            v6 = q0x * (q1y * q2z - q1z * q2y) + q0y * (q1z * q2x - q1x * q2z) + q0z * (q1x * q2y - q1y * q2x)
            if flips[f]:
                v6 = -v6
            volume[c] += v6
            scale[c] += fabs(v6)


def dihedral(const double[:, ::1] face_normals, const double[::1] face_areas, const int64_t[:, ::1] edge_faces,
             const uint8_t[::1] consistent, double min_area, double[::1] out):
    """out[e] = arccos(n1 . n2) across two-face edge e (n2 negated where the two faces wind the same
    way along it, ``consistent`` False); 0 for other edges and where either face's area is at most
    ``min_area`` (a sliver's normal is noise). face_normals (m, 3), face_areas (m,), edge_faces (e, 2)."""
    cdef Py_ssize_t e
    cdef int64_t f1, f2
    cdef double d
    with nogil:
        for e in range(edge_faces.shape[0]):
            f1 = edge_faces[e, 0]
            f2 = edge_faces[e, 1]
            out[e] = 0.0
            if f2 < 0 or face_areas[f1] <= min_area or face_areas[f2] <= min_area:
                continue
            d = (face_normals[f1, 0] * face_normals[f2, 0] + face_normals[f1, 1] * face_normals[f2, 1]
                 + face_normals[f1, 2] * face_normals[f2, 2])
            if not consistent[e]:
                d = -d
            d = d if d > -1.0 else -1.0  # min(1.0, max(-1.0, d)), as Python's max and min (NaN: -1)
            d = d if d < 1.0 else 1.0
            out[e] = acos(d)


def corner_sums(const int64_t[::1] corner_id, const double[:, ::1] face_values, double[:, ::1] out):
    """out[corner_id[3 f + k]] += face_values[f] for every corner: per-vertex sums of (m, c) face values
    into out (n, c), which is zeroed first."""
    cdef Py_ssize_t h, c, i, f
    cdef int64_t v
    with nogil:
        for i in range(out.shape[0]):
            for c in range(out.shape[1]):
                out[i, c] = 0.0
        for h in range(corner_id.shape[0]):
            f = h // 3
            v = corner_id[h]
            for c in range(face_values.shape[1]):
                out[v, c] += face_values[f, c]


def edge_lengths(const double[:, ::1] V, const int64_t[:, ::1] edges):
    """Sum of |V[a] - V[b]| over the edges (a, b) (e, 2) of V (n, 3)."""
    cdef double total = 0.0, dx, dy, dz
    cdef Py_ssize_t e
    cdef int64_t a, b
    with nogil:
        for e in range(edges.shape[0]):
            a = edges[e, 0]
            b = edges[e, 1]
            dx = V[a, 0] - V[b, 0]
            dy = V[a, 1] - V[b, 1]
            dz = V[a, 2] - V[b, 2]
            total += sqrt(dx * dx + dy * dy + dz * dz)
    return total


def unit_rows(const double[:, ::1] X, double[:, ::1] unit, double[::1] norm):
    """unit[i] = X[i] / |X[i]| (0 where |X[i]| = 0) and norm[i] = |X[i]| for the rows of X (n, 3)."""
    cdef Py_ssize_t i, c
    cdef double r
    with nogil:
        for i in range(X.shape[0]):
            r = sqrt(X[i, 0] * X[i, 0] + X[i, 1] * X[i, 1] + X[i, 2] * X[i, 2])
            norm[i] = r
            for c in range(3):
                unit[i, c] = X[i, c] / r if r > 0 else 0.0


def vertex_faces(const int64_t[:, ::1] F, Py_ssize_t n, int64_t[::1] offsets, index_t[::1] faces):
    """Counting sort of corners by vertex: faces[offsets[v]:offsets[v + 1]] are the faces of vertex v.

    F : (m, 3); n : vertex count; offsets : (n + 1,) out; faces : (3 m,) int32 or int64 out.
    """
    fill_a = np.empty(n, np.int64)
    cdef int64_t[::1] fill = fill_a
    cdef Py_ssize_t v, t, k
    cdef int64_t u
    with nogil:
        for v in range(n + 1):
            offsets[v] = 0
        for t in range(F.shape[0]):
            for k in range(3):
                offsets[F[t, k] + 1] += 1
        for v in range(n):
            offsets[v + 1] += offsets[v]
            fill[v] = offsets[v]
        for t in range(F.shape[0]):
            for k in range(3):
                u = F[t, k]
                faces[fill[u]] = <index_t>t
                fill[u] += 1


def ring_faces(const int64_t[:, ::1] G, uint8_t[::1] near, Py_ssize_t rings, uint8_t[::1] keep):
    """Grow the vertex mask ``near`` (n,) bool in place by ``rings`` rings over the faces G (m, 3) (each
    ring adds the corners of every face touching the mask), then keep[f] = all three corners of f are in it."""
    cdef Py_ssize_t m = G.shape[0], f, r
    touch_a = np.empty(m, np.uint8)
    cdef uint8_t[::1] touch = touch_a
    with nogil:
        for r in range(rings):
            for f in range(m):
                touch[f] = near[G[f, 0]] or near[G[f, 1]] or near[G[f, 2]]
            for f in range(m):
                if touch[f]:
                    near[G[f, 0]] = True
                    near[G[f, 1]] = True
                    near[G[f, 2]] = True
        for f in range(m):
            keep[f] = near[G[f, 0]] and near[G[f, 1]] and near[G[f, 2]]


def edge_faces(const int64_t[:, ::1] faces, const int64_t[::1] order, const int64_t[::1] count,
               int64_t[:, ::1] edge_faces, uint8_t[::1] consistent):
    """From :func:`edge_sort`'s half-edges ``order`` (3m,) grouped by edge and ``count`` (e,): the first
    two faces of each edge, ``edge_faces`` (e, 2) (-1 where absent), and ``consistent`` (e,): whether
    those two half-edges run opposite ways (one from the lower to the higher vertex, one back)."""
    cdef Py_ssize_t pos = 0, e
    cdef int64_t h0, h1, f0, k0, f1, k1
    cdef bint rise0, rise1
    with nogil:
        for e in range(count.shape[0]):
            h0 = order[pos]
            f0 = h0 // 3
            k0 = h0 % 3
            edge_faces[e, 0] = f0
            if count[e] >= 2:
                h1 = order[pos + 1]
                f1 = h1 // 3
                k1 = h1 % 3
                edge_faces[e, 1] = f1
                rise0 = faces[f0, k0] < faces[f0, (k0 + 1) % 3]
                rise1 = faces[f1, k1] < faces[f1, (k1 + 1) % 3]
                consistent[e] = rise0 != rise1
            else:
                edge_faces[e, 1] = -1
                consistent[e] = False
            pos += count[e]


cdef inline int64_t _side(const int64_t[:, ::1] face_edges, int64_t f, int64_t i) noexcept nogil:
    """The corner k of face f whose side (corner k to k + 1) is edge i."""
    return 0 if face_edges[f, 0] == i else (1 if face_edges[f, 1] == i else 2)


def split_edges(const int64_t[:, ::1] sfaces, const int64_t[:, ::1] face_edges, const int64_t[:, ::1] edge_faces,
                const int64_t[::1] count, int64_t[:, ::1] out_face_edges, int64_t[:, ::1] out_edges,
                int64_t[::1] out_count):
    """The edges of ``sfaces`` (m, 3), a mesh's faces with its vertices split (the smooth surface), from
    the mesh's ``face_edges`` (m, 3), ``edge_faces`` (e, 2) and ``count`` (e,) (every count <= 2).

    Mesh edge i is smooth edge i, as its side in its first face joins them; its side in a second face
    that joins other smooth vertices (a cut crease) is a new edge, numbered from e on. Writes
    out_face_edges (m, 3) and, in their first rows, out_edges (2e, 2) and out_count (2e,); returns
    the number of smooth edges.
    """
    cdef Py_ssize_t ne = count.shape[0], nxt = ne, i
    cdef int64_t f0, k0, f1, k1, a, b, c, d, lo, hi, clo, chi
    with nogil:
        for i in range(ne):
            f0 = edge_faces[i, 0]
            k0 = _side(face_edges, f0, i)
            a = sfaces[f0, k0]
            b = sfaces[f0, (k0 + 1) % 3]
            lo = a if a < b else b
            hi = a if a > b else b
            out_edges[i, 0] = lo
            out_edges[i, 1] = hi
            out_face_edges[f0, k0] = i
            out_count[i] = count[i]
            if count[i] == 2:
                f1 = edge_faces[i, 1]
                k1 = _side(face_edges, f1, i)
                c = sfaces[f1, k1]
                d = sfaces[f1, (k1 + 1) % 3]
                clo = c if c < d else d
                chi = c if c > d else d
                if clo == lo and chi == hi:
                    out_face_edges[f1, k1] = i
                else:  # a cut crease: the second side is an edge of its own
                    out_count[i] = 1
                    out_edges[nxt, 0] = clo
                    out_edges[nxt, 1] = chi
                    out_count[nxt] = 1
                    out_face_edges[f1, k1] = nxt
                    nxt += 1
    return nxt
