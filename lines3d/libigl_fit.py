"""libigl's ``principal_curvature`` on both cores: the mesh cut into slabs, each fitted in its own process.

libigl's quadric fit is single-threaded and holds the GIL, and at 1M faces it is most of a cold run
(about 4 s here). Each vertex's fit reads only its 2-ring and those vertices' normals, i.e. the faces
within 3 rings of it. So the vertices are cut into ``parts`` slabs along the longest axis of the box;
each slab is fitted on its sub-mesh (the faces within 3 rings of the slab, vertices renumbered in
their original order, faces kept in their original order), which gives libigl the same neighbour lists
and so the same results, bit for bit, as the whole mesh (tests/test_libigl_fit.py). Slab 0 is fitted
in this process, the others in forked children that write their rows into shared memory.

Forking is used only on Linux, for meshes of at least ``MIN_VERTICES`` vertices, and with as many
parts as the compiled kernels may use threads (:func:`lines3d.compiled.threads.max_threads`, i.e.
``OMP_NUM_THREADS``; 1 gives the single-process fit). A child that
fails, dies or does not answer in time is replaced by fitting its slab here, so the result never
depends on the children.

The fit gathers each vertex's 2-ring, so it is memory-bound on a large mesh stored in a scattered
order: one call on a shuffled 1M-face mesh took 11.1 s, against 5.8 s as stored and 4.9 s in a Morton
order. Such an input (:func:`_scattered`) is fitted in a Morton order of its vertices
(:func:`_local_order`), which depends on the positions only (coincident vertices keep their input
order), and the rows are put back in the input's order. libigl's fit depends on the vertex numbering,
though not on the face order: renumbering a jittered torus moved its values by 7e-5 of the largest
curvature (median over the vertices), 1.5e-2 at most. So a scattered input's result is libigl's on the
Morton order, the same whatever the shuffle (but for coincident vertices).
"""
from __future__ import annotations

import mmap
import os
import select
import sys
import time
import warnings

import numpy as np

#: Meshes with fewer vertices are fitted in one call: a fork and the halo cost more than they save.
MIN_VERTICES = 20_000
#: At most this many processes (the fit is memory-light, but each child holds a copy-on-write image).
MAX_PARTS = 8
#: A child that has not answered this long after this process finished its own slab (plus 3x the time
#: that slab took) is given up and its slab fitted here.
CHILD_GRACE = 30.0
#: An input is scattered when sampled windows of consecutive faces reach this many times more blocks of
#: ``_BLOCK`` consecutive vertex ids than their vertices would fill (the shared meshes' own orders: 1.2-4.1,
#: but 14 and 16 for two scans; shuffled: 54).
SCATTER_LIMIT = 8.0
#: Smaller inputs keep their order: their fit's data fits in the caches (the two scans above, 36k and
#: 43k vertices, fitted as fast in a Morton order), and their results stay bit for bit the single call's.
SCATTER_MIN_VERTICES = 100_000
_BLOCK, _WINDOW, _WINDOWS = 64, 1024, 32


def default_parts(n_vertices):
    """How many processes to fit a mesh of ``n_vertices`` with (1: a single call)."""
    if n_vertices < MIN_VERTICES or not hasattr(os, "fork") or not sys.platform.startswith("linux"):
        return 1
    from .compiled import threads

    return max(1, min(int(threads.max_threads()), len(os.sched_getaffinity(0)), MAX_PARTS))


def principal_curvature(U, G, parts=None):
    """``igl.principal_curvature(U, G, radius=2)``, fitted in ``parts`` processes (in a Morton order of
    the vertices when the input's order is scattered, the rows returned in the input's order).

    Parameters
    ----------
    U : (k, 3) float64 C-contiguous
    G : (g, 3) int64 C-contiguous, every vertex used
    parts : int or None
        None: :func:`default_parts`.

    Returns
    -------
    d1, d2 : (k, 3) float  libigl's PD1, PD2
    pv1, pv2 : (k,) float  libigl's PV1, PV2
    bad : (b,) int64       vertices libigl could not fit
    """
    k = len(U)
    parts = default_parts(k) if parts is None else int(parts)
    if _scattered(G, k):
        order, G_local = _local_order(U, G)
        d1, d2, pv1, pv2, bad = _fit(np.ascontiguousarray(U[order]), G_local, parts)
        out = tuple(np.empty_like(a) for a in (d1, d2, pv1, pv2))
        for dst, src in zip(out, (d1, d2, pv1, pv2)):
            dst[order] = src
        return out + (np.sort(order[bad]),)
    return _fit(U, G, parts)


def _scattered(G, k):
    """Whether the faces G (g, 3) reach their k vertices in a scattered order (see SCATTER_LIMIT): _WINDOWS
    windows of _WINDOW consecutive faces, spread over the mesh, against the _BLOCK-vertex blocks they touch."""
    g = len(G)
    if k < SCATTER_MIN_VERTICES or g < 4 * _WINDOW:
        return False
    start = np.linspace(0, g - _WINDOW, _WINDOWS).astype(np.int64)
    ids = G[(start[:, None] + np.arange(_WINDOW)).reshape(-1)].reshape(_WINDOWS, -1)
    window = np.arange(_WINDOWS)[:, None]
    vertices = len(np.unique(window * (k + 1) + ids))
    blocks = len(np.unique(window * (k // _BLOCK + 1) + ids // _BLOCK))
    return blocks > SCATTER_LIMIT * vertices / _BLOCK


def _spread_bits(x):
    """The low 21 bits of x (uint64) moved to every third bit (bit i -> bit 3 i)."""
    x = x & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        x = (x | (x << np.uint64(shift))) & np.uint64(mask)
    return x


def _local_order(U, G):
    """A Morton (Z-curve) order of the vertices, (k,) int64 (row i of the new order is vertex order[i]),
    and the faces renumbered to it and sorted by their lowest corner, (g, 3) int64."""
    from .compiled import column_box

    lo, hi = column_box(U)
    scale = (2 ** 21 - 1) / max(float((hi - lo).max()), 1e-300)
    q = np.clip(np.nan_to_num((U - lo) * scale), 0, 2 ** 21 - 1).astype(np.uint64)
    code = _spread_bits(q[:, 0]) | (_spread_bits(q[:, 1]) << np.uint64(1)) | (_spread_bits(q[:, 2]) << np.uint64(2))
    order = np.argsort(code, kind="stable")
    rank = np.empty(len(U), np.int64)
    rank[order] = np.arange(len(U))
    G_local = rank[G]
    return order, np.ascontiguousarray(G_local[np.argsort(G_local.min(axis=1), kind="stable")])


def _fit(U, G, parts):
    """:func:`principal_curvature` in the input's own order."""
    import igl

    k = len(U)
    if parts <= 1 or k < 2 * parts:
        d1, d2, pv1, pv2, bad = igl.principal_curvature(U, G, radius=2)
        return d1, d2, pv1, pv2, np.asarray(bad, np.int64).reshape(-1)
    slab = _slabs(U, parts)
    out = (np.empty((k, 3)), np.empty((k, 3)), np.empty(k), np.empty(k))
    bad = []
    children = [_fork_slab(U, G, slab, i) for i in range(1, parts)]
    try:
        start = time.perf_counter()
        bad.append(_place(out, slab == 0, _fit_slab(U, G, slab, 0)))
        deadline = time.monotonic() + CHILD_GRACE + 3 * (time.perf_counter() - start)
        for i in range(1, parts):
            own = slab == i
            child, children[i - 1] = children[i - 1], None
            rows = _collect(child, deadline)
            if rows is None:  # the child failed: fit its slab here
                rows = _fit_slab(U, G, slab, i)
            bad.append(_place(out, own, rows))
    finally:  # interrupted (KeyboardInterrupt, MemoryError): leave no child behind
        for child in children:
            if child is not None:
                os.close(child[1])
                _kill(child[0])
                child[2].close()
    return out + (np.sort(np.concatenate(bad)),)


def _slabs(U, parts):
    """(k,) slab index 0..parts-1 of each vertex: equal counts along the longest axis of the box."""
    from .compiled import column_box

    lo, hi = column_box(U)
    axis = int(np.argmax(hi - lo))
    x = U[:, axis]
    cuts = np.quantile(x, np.arange(1, parts) / parts)
    return np.searchsorted(cuts, x, side="right")


def _sub_mesh(U, G, own):
    """The faces within 3 rings of the ``own`` vertices: (positions, faces, vertex ids), both in order."""
    from .meshkernels import ring_faces

    near, keep = own.copy(), np.empty(len(G), bool)
    ring_faces(G, near, 3, keep)
    Gs = G[keep]
    used = np.zeros(len(U), bool)
    used[Gs.reshape(-1)] = True
    vid = np.flatnonzero(used)
    local = np.full(len(U), -1, np.int64)
    local[vid] = np.arange(len(vid))
    return np.ascontiguousarray(U[vid]), np.ascontiguousarray(local[Gs]), vid


def _fit_slab(U, G, slab, i):
    """libigl's rows for the vertices of slab ``i``, in vertex order, and their bad vertices (ids of U)."""
    import igl

    own = slab == i
    Us, Gs, vid = _sub_mesh(U, G, own)
    d1, d2, pv1, pv2, bad = igl.principal_curvature(Us, Gs, radius=2)
    mine = own[vid]
    bad = vid[np.asarray(bad, np.int64).reshape(-1)]
    return (np.asarray(d1)[mine], np.asarray(d2)[mine], np.asarray(pv1)[mine], np.asarray(pv2)[mine],
            bad[own[bad]])


def _place(out, own, rows):
    at = np.flatnonzero(own)
    for dst, src in zip(out, rows[:4]):
        dst[at] = src
    return rows[4]


def _fork_slab(U, G, slab, i):
    """Start a child that fits slab ``i`` into shared memory: (pid, read fd, buffer, rows), or None.

    The child writes its rows into the buffer (:func:`_rows`), then one byte to the pipe, and exits.
    """
    n = int((slab == i).sum())
    try:
        buf = mmap.mmap(-1, 8 * (1 + 9 * n))  # anonymous and shared with the child
    except (OSError, ValueError):
        return None
    try:
        r, w = os.pipe()
    except OSError:
        buf.close()
        return None
    try:
        with warnings.catch_warnings():
            # Python 3.12+ warns that a child of a multi-threaded process may deadlock: OpenMP's idle
            # pool threads are not inherited, and the child runs only numpy, libigl and serial kernels
            # (no OpenMP region, which could wait on them), then _exit()s.
            warnings.filterwarnings("ignore", message=".*fork.*", category=DeprecationWarning)
            pid = os.fork()
    except OSError:
        os.close(r)
        os.close(w)
        buf.close()
        return None
    if pid == 0:  # the child: fit, store, and leave without running any of the parent's exit code
        status = 1
        try:
            os.close(r)
            rows = _fit_slab(U, G, slab, i)
            np.frombuffer(buf, np.int64, 1)[0] = len(rows[4])
            for dst, src in zip(_rows(buf, n, len(rows[4])), rows):
                dst[...] = src
            os.write(w, b"1")
            status = 0
        finally:
            os._exit(status)
    os.close(w)
    return pid, r, buf, n


def _rows(buf, n, nbad):
    """Views of a child's buffer: d1, d2 (n, 3), pv1, pv2 (n,), bad (nbad,), after its bad count (int64)."""
    a = np.frombuffer(buf, np.float64)
    return (a[1:1 + 3 * n].reshape(n, 3), a[1 + 3 * n:1 + 6 * n].reshape(n, 3), a[1 + 6 * n:1 + 7 * n],
            a[1 + 7 * n:1 + 8 * n], a[1 + 8 * n:1 + 8 * n + nbad].view(np.int64))


def _collect(child, deadline):
    """Copies of the rows a child stored, or None if it failed or missed the deadline (then it is killed)."""
    if child is None:
        return None
    pid, r, buf, n = child
    done = False
    try:
        wait = deadline - time.monotonic()
        done = wait > 0 and bool(select.select([r], [], [], wait)[0]) and os.read(r, 1) == b"1"
    finally:
        os.close(r)
        if done:
            done = os.WIFEXITED(status := os.waitpid(pid, 0)[1]) and os.WEXITSTATUS(status) == 0
        else:
            _kill(pid)
    try:
        if not done:
            return None
        nbad = int(np.frombuffer(buf, np.int64, 1)[0])
        return tuple(np.array(v) for v in _rows(buf, n, nbad)) if 0 <= nbad <= n else None
    finally:
        buf.close()


def _kill(pid):
    try:
        os.kill(pid, 9)
    except OSError:
        pass
    try:
        os.waitpid(pid, 0)
    except OSError:
        pass
