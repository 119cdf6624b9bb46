"""libigl's ``principal_curvature`` on both cores: the mesh cut into slabs, each fitted in its own process.

libigl's quadric fit is single-threaded and holds the GIL, and at 1M faces it is most of a cold run
(about 4 s here). Each vertex's fit reads only its 2-ring and those vertices' normals, i.e. the faces
within 3 rings of it. So the vertices are cut into ``parts`` slabs along the longest axis of the box;
each slab is fitted on its sub-mesh (the faces within 3 rings of the slab, vertices renumbered in
their original order, faces kept in their original order), which gives libigl the same neighbour lists
and so the same results, bit for bit, as the whole mesh (tests/test_libigl_fit.py). Slab 0 is fitted
in this process, the others in forked children that send their rows back through a pipe.

Forking is used only on Linux, for meshes of at least ``MIN_VERTICES`` vertices, and with as many
parts as numba may use threads (``NUMBA_NUM_THREADS``; 1 gives the single-process fit). A child that
fails, dies or does not answer in time is replaced by fitting its slab here, so the result never
depends on the children.
"""
from __future__ import annotations

import os
import select
import sys
import time
import warnings

import numpy as np

#: Meshes with fewer vertices are fitted in one call: a fork and its pipe cost more than they save.
MIN_VERTICES = 20_000
#: At most this many processes (the fit is memory-light, but each child holds a copy-on-write image).
MAX_PARTS = 8
#: A child that has not answered this long after this process finished its own slab (plus 3x the time
#: that slab took) is given up and its slab fitted here.
CHILD_GRACE = 30.0


def default_parts(n_vertices):
    """How many processes to fit a mesh of ``n_vertices`` with (1: a single call)."""
    if n_vertices < MIN_VERTICES or not hasattr(os, "fork") or not sys.platform.startswith("linux"):
        return 1
    try:
        import numba

        threads = int(numba.config.NUMBA_NUM_THREADS)
    except Exception:  # pragma: no cover - numba is a dependency
        threads = os.cpu_count() or 1
    return max(1, min(threads, len(os.sched_getaffinity(0)), MAX_PARTS))


def principal_curvature(U, G, parts=None):
    """``igl.principal_curvature(U, G, radius=2)``, fitted in ``parts`` processes.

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
    import igl

    k = len(U)
    parts = default_parts(k) if parts is None else int(parts)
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
            rows = _collect(child, int(own.sum()), deadline)
            if rows is None:  # the child failed: fit its slab here
                rows = _fit_slab(U, G, slab, i)
            bad.append(_place(out, own, rows))
    finally:  # interrupted (KeyboardInterrupt, MemoryError): leave no child behind
        for child in children:
            if child is not None:
                os.close(child[1])
                _kill(child[0])
    return out + (np.sort(np.concatenate(bad)),)


def _slabs(U, parts):
    """(k,) slab index 0..parts-1 of each vertex: equal counts along the longest axis of the box."""
    axis = int(np.argmax(U.max(axis=0) - U.min(axis=0)))
    x = U[:, axis]
    cuts = np.quantile(x, np.arange(1, parts) / parts)
    return np.searchsorted(cuts, x, side="right")


def _sub_mesh(U, G, own):
    """The faces within 3 rings of the ``own`` vertices: (positions, faces, vertex ids), both in order."""
    near = own.copy()
    for _ in range(3):
        near[G[near[G].any(axis=1)].reshape(-1)] = True
    Gs = G[near[G].all(axis=1)]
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
    for dst, src in zip(out, rows[:4]):
        dst[own] = src
    return rows[4]


def _fork_slab(U, G, slab, i):
    """Start a child that fits slab ``i`` and writes its rows to a pipe: (pid, read fd), or None."""
    try:
        r, w = os.pipe()
    except OSError:
        return None
    try:
        with warnings.catch_warnings():
            # Python 3.12+ warns that a child of a multi-threaded process may deadlock: numba's idle
            # pool threads are not inherited, and the child only runs numpy and libigl, then _exit()s.
            warnings.filterwarnings("ignore", message=".*fork.*", category=DeprecationWarning)
            pid = os.fork()
    except OSError:
        os.close(r)
        os.close(w)
        return None
    if pid == 0:  # the child: fit, send, and leave without running any of the parent's exit code
        status = 1
        try:
            os.close(r)
            rows = _fit_slab(U, G, slab, i)
            with os.fdopen(w, "wb") as fh:
                fh.write(np.int64(len(rows[4])).tobytes())
                for a in rows:
                    fh.write(np.ascontiguousarray(a).tobytes())
            status = 0
        finally:
            os._exit(status)
    os.close(w)
    return pid, r


def _collect(child, n, deadline):
    """The rows the child sends for its ``n`` vertices, or None if it fails or misses the deadline."""
    if child is None:
        return None
    pid, r = child
    data = None
    try:
        data = _read_all(r, deadline)
    finally:
        os.close(r)
        if data is None:
            _kill(pid)
        else:
            os.waitpid(pid, 0)
    if data is None or len(data) < 8:
        return None
    nbad = int(np.frombuffer(data[:8], np.int64)[0])
    sizes = (24 * n, 24 * n, 8 * n, 8 * n, 8 * nbad)
    if nbad < 0 or len(data) != 8 + sum(sizes):
        return None
    rows, at = [], 8
    for size, shape, dtype in zip(sizes, ((n, 3), (n, 3), (n,), (n,), (nbad,)), (np.float64,) * 4 + (np.int64,)):
        rows.append(np.frombuffer(data, dtype, size // 8, at).reshape(shape))
        at += size
    return tuple(rows)


def _read_all(fd, deadline):
    """Everything written to ``fd`` until the writer closes it, or None at the deadline."""
    chunks = []
    while True:
        wait = deadline - time.monotonic()
        if wait <= 0 or not select.select([fd], [], [], wait)[0]:
            return None
        chunk = os.read(fd, 1 << 22)
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)


def _kill(pid):
    try:
        os.kill(pid, 9)
    except OSError:
        pass
    try:
        os.waitpid(pid, 0)
    except OSError:
        pass
