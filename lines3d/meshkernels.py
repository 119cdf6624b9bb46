"""Scalar per-mesh kernels (topology, orientation), compiled with numba on first use.

Like :mod:`lines3d.kernels`, the functions are plain Python until :func:`compiled` replaces each
by its numba compilation (disk-cached, see :mod:`lines3d._jit`). They are serial: each is one
linear pass (a counting sort, a union-find), already a few tens of ms at 1M faces.
"""
import numpy as np

from ._jit import compile_kernels

_NAMES = ("_mix", "_sorted3", "_first_equal_rows", "_merge_sort_by", "_edge_sort", "_find", "_orient_faces",
          "_component_volumes", "_dihedral", "_corner_sums", "_edge_lengths", "_unit_rows", "_vertex_faces",
          "_ring_faces", "_edge_faces", "_side", "_split_edges")
#: Buckets (half-edges leaving one vertex) longer than this are sorted with a merge sort, not by insertion.
_INSERTION_MAX = 32


def compiled():
    """Compile (or load from the disk cache) the kernels; returns this module's namespace."""
    return compile_kernels(globals(), _NAMES)


def _mix(x):
    """splitmix64's finalizer (uint64): every input bit reaches every output bit."""
    x = x ^ (x >> np.uint64(30))
    x = x * np.uint64(0xBF58476D1CE4E5B9)
    x = x ^ (x >> np.uint64(27))
    x = x * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def _sorted3(R, i):
    a, b, c = R[i, 0], R[i, 1], R[i, 2]
    if a > b:
        a, b = b, a
    if b > c:
        b, c = c, b
    if a > b:
        a, b = b, a
    return a, b, c


def _first_equal_rows(R, unordered, out):
    """out[i] = the lowest j with row R[j] == R[i] exactly (R (k, 3) uint64; out (k,) int64); with
    ``unordered``, rows compare as sets of three (each row's values sorted first).

    One pass in row order over an open-addressing hash table (linear probing, at most half full):
    expected linear time, where sorting the rows took 0.1-0.3 s at 1M rows."""
    k = R.shape[0]
    size = 2
    while size < 2 * k:
        size *= 2
    table = np.empty(size, np.int64)
    for t in range(size):
        table[t] = -1
    mask = np.uint64(size - 1)
    for i in range(k):
        a, b, c = _sorted3(R, i) if unordered else (R[i, 0], R[i, 1], R[i, 2])
        slot = _mix(_mix(_mix(a) ^ b) ^ c) & mask
        while True:
            j = table[slot]
            if j < 0:
                table[slot] = i
                out[i] = i
                break
            x, y, z = _sorted3(R, j) if unordered else (R[j, 0], R[j, 1], R[j, 2])
            if x == a and y == b and z == c:
                out[i] = j
                break
            slot = (slot + np.uint64(1)) & mask


def _merge_sort_by(order, s, e, key):
    """Stable bottom-up merge sort of order[s:e] by key[order[i]]. Plain loops: numba's np.argsort and
    slice assignment would add seconds to the first-ever compile (their error paths format strings)."""
    tmp = np.empty(e - s, np.int64)
    width = 1
    while width < e - s:
        for lo in range(s, e, 2 * width):
            mid, end = min(lo + width, e), min(lo + 2 * width, e)
            i, j = lo, mid
            for o in range(lo, end):
                if j >= end or (i < mid and key[order[i]] <= key[order[j]]):  # ties from the left: stable
                    tmp[o - s] = order[i]
                    i += 1
                else:
                    tmp[o - s] = order[j]
                    j += 1
        for t in range(s, e):
            order[t] = tmp[t - s]
        width *= 2


def _edge_sort(faces, n, order, inverse, edges, count):
    """Group the half-edges of ``faces`` (m, 3) into undirected edges without a comparison sort.

    Half-edge h = 3 f + k runs from corner k to corner k + 1 of face f; its key is (lo, hi), its
    vertices in increasing order. ``order`` (3m,) gets the half-edges sorted by key, ties in index
    order (a stable sort: a counting sort by lo, then a stable sort of each lo bucket by hi);
    ``inverse`` (3m,) the rank of each half-edge's key among the distinct keys; ``edges`` (3m, 2) and
    ``count`` (3m,), in their first rows, each distinct key and how many half-edges have it. Returns
    the number of distinct keys (edges). ``n``: number of vertices (every index < n).
    """
    m3 = 3 * faces.shape[0]
    hi = np.empty(m3, np.int64)  # the higher vertex of each half-edge; the lower one is its bucket
    start = np.zeros(n + 1, np.int64)
    for f in range(faces.shape[0]):
        for k in range(3):
            a, b = faces[f, k], faces[f, (k + 1) % 3]
            hi[3 * f + k] = max(a, b)
            start[min(a, b) + 1] += 1
    for v in range(n):
        start[v + 1] += start[v]
    fill = start[:n].copy()
    for f in range(faces.shape[0]):
        for k in range(3):
            v = min(faces[f, k], faces[f, (k + 1) % 3])
            order[fill[v]] = 3 * f + k
            fill[v] += 1
    for v in range(n):
        s, e = start[v], start[v + 1]
        if e - s > _INSERTION_MAX:
            _merge_sort_by(order, s, e, hi)
            continue
        for i in range(s + 1, e):  # stable insertion sort by hi
            x = order[i]
            key = hi[x]
            j = i - 1
            while j >= s and hi[order[j]] > key:
                order[j + 1] = order[j]
                j -= 1
            order[j + 1] = x
    ne = 0
    for v in range(n):  # the bucket is the lower vertex: a new key where hi changes within it
        for i in range(start[v], start[v + 1]):
            h = order[i]
            if i == start[v] or hi[h] != hi[order[i - 1]]:
                edges[ne, 0], edges[ne, 1] = v, hi[h]
                count[ne] = 0
                ne += 1
            inverse[h] = ne - 1
            count[ne - 1] += 1
    return ne


def _find(parent, parity, x):
    """Root of x and the parity of x relative to it, compressing the path."""
    r, p = x, 0
    while parent[r] != r:
        p ^= parity[r]
        r = parent[r]
    y, py = x, p
    while parent[y] != y:  # point every node of the path at the root, with its own parity
        nxt, pn = parent[y], py ^ parity[y]
        parent[y], parity[y] = r, py
        y, py = nxt, pn
    return r, p


def _orient_faces(f1, f2, odd, m, root, flips):
    """Components and coherent orientation of the face graph (one edge per manifold mesh edge).

    f1, f2 : (k,) the two faces of each manifold edge; odd : (k,) bool, the two wind the same way
    along it (so one of them must flip). A union-find with parity: ``root`` (m,) gets each face's
    component root (its lowest face index), ``flips`` (m,) bool whether the face flips relative to
    that root. An odd cycle (a non-orientable surface) keeps the first parity that reached it.
    """
    parent = np.arange(m)
    parity = np.zeros(m, np.uint8)
    for e in range(f1.shape[0]):
        ra, pa = _find(parent, parity, f1[e])
        rb, pb = _find(parent, parity, f2[e])
        if ra == rb:
            continue
        w = pa ^ pb ^ (1 if odd[e] else 0)
        if ra < rb:
            parent[rb], parity[rb] = ra, w
        else:
            parent[ra], parity[ra] = rb, w
    for f in range(m):
        r, p = _find(parent, parity, f)
        root[f] = r
        flips[f] = p == 1


def _component_volumes(V, F, label, flips, ncomp, volume, scale):
    """Signed volume (x 6) of each component's faces seen from its centroid, and the sum of |tetrahedra|.

    V : (n, 3); F : (m, 3); label : (m,) component of each face; flips : (m,) bool, a flipped face
    counts with the opposite sign. The centroid is the mean of the component's face centroids.
    volume, scale : (ncomp,) outputs.
    """
    ref = np.zeros((ncomp, 3))
    size = np.zeros(ncomp)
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
        a, b, d = F[f, 0], F[f, 1], F[f, 2]
        q0x, q0y, q0z = V[a, 0] - ref[c, 0], V[a, 1] - ref[c, 1], V[a, 2] - ref[c, 2]
        q1x, q1y, q1z = V[b, 0] - ref[c, 0], V[b, 1] - ref[c, 1], V[b, 2] - ref[c, 2]
        q2x, q2y, q2z = V[d, 0] - ref[c, 0], V[d, 1] - ref[c, 1], V[d, 2] - ref[c, 2]
        v6 = q0x * (q1y * q2z - q1z * q2y) + q0y * (q1z * q2x - q1x * q2z) + q0z * (q1x * q2y - q1y * q2x)
        if flips[f]:
            v6 = -v6
        volume[c] += v6
        scale[c] += abs(v6)


def _dihedral(face_normals, face_areas, edge_faces, consistent, min_area, out):
    """out[e] = arccos(n1 . n2) across two-face edge e (n2 negated where the two faces wind the same
    way along it, ``consistent`` False); 0 for other edges and where either face's area is at most
    ``min_area`` (a sliver's normal is noise)."""
    for e in range(edge_faces.shape[0]):
        f1, f2 = edge_faces[e, 0], edge_faces[e, 1]
        out[e] = 0.0
        if f2 < 0 or face_areas[f1] <= min_area or face_areas[f2] <= min_area:
            continue
        d = (face_normals[f1, 0] * face_normals[f2, 0] + face_normals[f1, 1] * face_normals[f2, 1]
             + face_normals[f1, 2] * face_normals[f2, 2])
        if not consistent[e]:
            d = -d
        out[e] = np.arccos(min(1.0, max(-1.0, d)))


def _corner_sums(corner_id, face_values, out):
    """out[corner_id[3 f + k]] += face_values[f] for every corner: per-vertex sums of (m, c) face values."""
    out[:] = 0.0
    for h in range(corner_id.shape[0]):
        f = h // 3
        v = corner_id[h]
        for c in range(face_values.shape[1]):
            out[v, c] += face_values[f, c]


def _edge_lengths(V, edges):
    """Sum of |V[a] - V[b]| over the edges (a, b)."""
    total = 0.0
    for e in range(edges.shape[0]):
        a, b = edges[e, 0], edges[e, 1]
        dx, dy, dz = V[a, 0] - V[b, 0], V[a, 1] - V[b, 1], V[a, 2] - V[b, 2]
        total += np.sqrt(dx * dx + dy * dy + dz * dz)
    return total


def _unit_rows(X, unit, norm):
    """unit[i] = X[i] / |X[i]| (0 where |X[i]| = 0) and norm[i] = |X[i]| for the rows of X (n, 3)."""
    for i in range(X.shape[0]):
        r = np.sqrt(X[i, 0] * X[i, 0] + X[i, 1] * X[i, 1] + X[i, 2] * X[i, 2])
        norm[i] = r
        for c in range(3):
            unit[i, c] = X[i, c] / r if r > 0 else 0.0


def _vertex_faces(F, n, offsets, faces):
    """Counting sort of corners by vertex: faces[offsets[v]:offsets[v + 1]] are the faces of vertex v.

    F : (m, 3) int; n : vertex count; offsets : (n + 1,) int out; faces : (3 m,) int (int32 or int64) out.
    """
    for v in range(n + 1):
        offsets[v] = 0
    for t in range(F.shape[0]):
        for k in range(3):
            offsets[F[t, k] + 1] += 1
    for v in range(n):
        offsets[v + 1] += offsets[v]
    fill = offsets[:-1].copy()
    for t in range(F.shape[0]):
        for k in range(3):
            v = F[t, k]
            faces[fill[v]] = t
            fill[v] += 1


def _ring_faces(G, near, rings, keep):
    """Grow the vertex mask ``near`` (n,) bool in place by ``rings`` rings over the faces G (m, 3) (each
    ring adds the corners of every face touching the mask), then keep[f] = all three corners of f are in it."""
    m = G.shape[0]
    touch = np.empty(m, np.bool_)
    for _ in range(rings):
        for f in range(m):
            touch[f] = near[G[f, 0]] or near[G[f, 1]] or near[G[f, 2]]
        for f in range(m):
            if touch[f]:
                near[G[f, 0]] = True
                near[G[f, 1]] = True
                near[G[f, 2]] = True
    for f in range(m):
        keep[f] = near[G[f, 0]] and near[G[f, 1]] and near[G[f, 2]]


def _edge_faces(faces, order, count, edge_faces, consistent):
    """From :func:`_edge_sort`'s half-edges ``order`` (3m,) grouped by edge and ``count`` (e,): the first
    two faces of each edge, ``edge_faces`` (e, 2) (-1 where absent), and ``consistent`` (e,): whether
    those two half-edges run opposite ways (one from the lower to the higher vertex, one back)."""
    pos = 0
    for e in range(count.shape[0]):
        h0 = order[pos]
        f0, k0 = h0 // 3, h0 % 3
        edge_faces[e, 0] = f0
        if count[e] >= 2:
            h1 = order[pos + 1]
            f1, k1 = h1 // 3, h1 % 3
            edge_faces[e, 1] = f1
            rise0 = faces[f0, k0] < faces[f0, (k0 + 1) % 3]
            rise1 = faces[f1, k1] < faces[f1, (k1 + 1) % 3]
            consistent[e] = rise0 != rise1
        else:
            edge_faces[e, 1] = -1
            consistent[e] = False
        pos += count[e]


def _side(face_edges, f, i):
    """The corner k of face f whose side (corner k to k + 1) is edge i."""
    return 0 if face_edges[f, 0] == i else (1 if face_edges[f, 1] == i else 2)


def _split_edges(sfaces, face_edges, edge_faces, count, out_face_edges, out_edges, out_count):
    """The edges of ``sfaces`` (m, 3), a mesh's faces with its vertices split (the smooth surface), from
    the mesh's ``face_edges`` (m, 3), ``edge_faces`` (e, 2) and ``count`` (e,) (every count <= 2).

    Mesh edge i is smooth edge i, as its side in its first face joins them; its side in a second face
    that joins other smooth vertices (a cut crease) is a new edge, numbered from e on. Writes
    out_face_edges (m, 3) and, in their first rows, out_edges (2e, 2) and out_count (2e,); returns
    the number of smooth edges.
    """
    ne = count.shape[0]
    nxt = ne
    for i in range(ne):
        f0 = edge_faces[i, 0]
        k0 = _side(face_edges, f0, i)
        a, b = sfaces[f0, k0], sfaces[f0, (k0 + 1) % 3]
        lo, hi = min(a, b), max(a, b)
        out_edges[i, 0], out_edges[i, 1] = lo, hi
        out_face_edges[f0, k0] = i
        out_count[i] = count[i]
        if count[i] == 2:
            f1 = edge_faces[i, 1]
            k1 = _side(face_edges, f1, i)
            c, d = sfaces[f1, k1], sfaces[f1, (k1 + 1) % 3]
            if min(c, d) == lo and max(c, d) == hi:
                out_face_edges[f1, k1] = i
            else:  # a cut crease: the second side is an edge of its own
                out_count[i] = 1
                out_edges[nxt, 0], out_edges[nxt, 1] = min(c, d), max(c, d)
                out_count[nxt] = 1
                out_face_edges[f1, k1] = nxt
                nxt += 1
    return nxt
