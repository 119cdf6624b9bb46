"""libigl's ``principal_curvature`` on both cores: the mesh cut into slabs, each fitted in its own process.

libigl's quadric fit is single-threaded and holds the GIL, and at 1M faces it is most of a cold run
(about 4 s here). Each vertex's fit reads only its 2-ring and those vertices' normals, i.e. the faces
within 3 rings of it. So the vertices are cut into ``parts`` slabs along the longest axis of the box;
each slab is fitted on its sub-mesh (the faces within 3 rings of the slab, vertices renumbered in
their original order, faces kept in their original order), which gives libigl the same neighbour lists
and so the same results, bit for bit, as the whole mesh (tests/test_libigl_fit.py). Slab 0 is fitted
in this process, the others in forked children that write their rows into shared memory.

Forking is used only on Linux, for meshes of at least ``MIN_VERTICES`` vertices, and with as many
parts as numba may use threads (``NUMBA_NUM_THREADS``; 1 gives the single-process fit). A child that
fails, dies or does not answer in time is replaced by fitting its slab here, so the result never
depends on the children.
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
    from .mesh import column_box

    lo, hi = column_box(U)
    axis = int(np.argmax(hi - lo))
    x = U[:, axis]
    cuts = np.quantile(x, np.arange(1, parts) / parts)
    return np.searchsorted(cuts, x, side="right")


def _sub_mesh(U, G, own):
    """The faces within 3 rings of the ``own`` vertices: (positions, faces, vertex ids), both in order."""
    from .meshkernels import compiled

    near, keep = own.copy(), np.empty(len(G), bool)
    compiled()["_ring_faces"](G, near, 3, keep)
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
    from ._jit import LOADING

    try:
        # LOADING: no other thread is loading a kernel (and holding numba's locks) when the child starts
        with warnings.catch_warnings(), LOADING:
            # Python 3.12+ warns that a child of a multi-threaded process may deadlock: numba's idle
            # pool threads are not inherited, and the child only runs numpy and libigl, then _exit()s.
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
