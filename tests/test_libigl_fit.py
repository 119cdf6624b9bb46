"""libigl's fit in slabs on forked processes (lines3d.libigl_fit) against the single call, bit for bit."""
import os
import sys
import time

import numpy as np
import pytest

import meshes
from lines3d import curvature as cv
from lines3d import libigl_fit
from lines3d.mesh import Mesh

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the forked fit runs on Linux only")


@pytest.fixture(scope="module")
def fit_input():
    """libigl's input for a jittered, rotated torus with holes (boundary vertices) and a small
    tetrahedron beside it (its 12 crease-split vertices are too few to fit: libigl's bad vertices)."""
    V, F = meshes.torus(nu=90, nv=40)
    V, _ = meshes.perturb(V, F, jitter=0.1, seed=3)
    V, F = meshes.with_holes(V, F, centres=V[[5, 900, 2000]], radius=0.15)
    tet = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]) * 0.1 + [0.3, 0.2, 1.6]
    F = np.vstack([F, len(V) + np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])])
    V = np.vstack([V, tet])
    s = Mesh(V, F).cleaned().smooth_surface(45.0)
    U, G, _, _, _ = cv.libigl_input(s.vertices, s.faces, s.normals)
    return U, G


def serial(U, G):
    import igl

    d1, d2, pv1, pv2, bad = igl.principal_curvature(U, G, radius=2)
    return d1, d2, pv1, pv2, np.sort(np.asarray(bad, np.int64).reshape(-1))


def assert_same(got, ref):
    for a, b in zip(got, ref):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


@pytest.mark.parametrize("parts", [2, 3, 5])
def test_slabs_give_libigl_result_bit_for_bit(fit_input, parts):
    U, G = fit_input
    ref = serial(U, G)
    assert len(ref[4]) == 12
    assert_same(libigl_fit.principal_curvature(U, G, parts=parts), ref)


def test_each_slab_is_a_real_cut(fit_input):
    """The slabs split the vertices evenly, and each sub-mesh holds far fewer faces than the mesh
    (a sub-mesh equal to the mesh would pass the test above without testing the halo)."""
    U, G = fit_input
    slab = libigl_fit._slabs(U, 3)
    counts = np.bincount(slab, minlength=3)
    assert counts.min() >= 0.3 * len(U)
    for i in range(3):
        _, Gs, _ = libigl_fit._sub_mesh(U, G, slab == i)
        assert len(Gs) < 0.5 * len(G)


def in_children(monkeypatch, action):
    """Make the forked children run ``action()`` before fitting their slab (the parent fits as usual)."""
    parent, real = os.getpid(), libigl_fit._fit_slab

    def fit(*args):
        if os.getpid() != parent:
            action()
        return real(*args)

    monkeypatch.setattr(libigl_fit, "_fit_slab", fit)


def test_failed_child_is_refitted_here(fit_input, monkeypatch):
    U, G = fit_input

    def fail():
        raise RuntimeError("child failure")

    in_children(monkeypatch, fail)
    assert_same(libigl_fit.principal_curvature(U, G, parts=3), serial(U, G))


def test_killed_child_is_refitted_here(fit_input, monkeypatch):
    import signal

    U, G = fit_input
    in_children(monkeypatch, lambda: os.kill(os.getpid(), signal.SIGKILL))
    assert_same(libigl_fit.principal_curvature(U, G, parts=2), serial(U, G))


def test_no_fork_falls_back(fit_input, monkeypatch):
    U, G = fit_input
    monkeypatch.setattr(libigl_fit, "_fork_slab", lambda *args: None)
    assert_same(libigl_fit.principal_curvature(U, G, parts=2), serial(U, G))


def test_hung_child_is_killed(fit_input, monkeypatch):
    U, G = fit_input
    in_children(monkeypatch, lambda: time.sleep(60))
    monkeypatch.setattr(libigl_fit, "CHILD_GRACE", 0.5)
    t = time.perf_counter()
    assert_same(libigl_fit.principal_curvature(U, G, parts=2), serial(U, G))
    assert time.perf_counter() - t < 30


def test_default_parts(monkeypatch):
    import numba

    assert libigl_fit.default_parts(libigl_fit.MIN_VERTICES - 1) == 1
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 1)
    assert libigl_fit.default_parts(10 ** 6) == 1  # one thread asked for: one process
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 64)
    assert 1 <= libigl_fit.default_parts(10 ** 6) <= min(libigl_fit.MAX_PARTS, len(os.sched_getaffinity(0)))


def test_mesh_curvature_uses_the_slabs(monkeypatch):
    """Through Mesh.curvature, the forked fit (forced on a small mesh) gives the single call's fields."""
    V, F = meshes.ellipsoid(subdivisions=4)
    V, _ = meshes.perturb(V, F, jitter=0.05, seed=1)
    ref = Mesh(V, F).curvature(45.0, 2.0)
    monkeypatch.setattr(libigl_fit, "MIN_VERTICES", 0)
    monkeypatch.setattr(libigl_fit, "default_parts", lambda n: 2)
    got = Mesh(V, F).curvature(45.0, 2.0)
    for name in ("k1", "k2", "e1", "e2", "C"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name))


def test_interrupted_fit_leaves_no_child(fit_input, monkeypatch):
    """An exception in this process's own slab (a KeyboardInterrupt, say) kills and reaps the children."""
    U, G = fit_input
    parent, real = os.getpid(), libigl_fit._fit_slab
    started = []
    real_fork = libigl_fit._fork_slab

    def fork(*args):
        child = real_fork(*args)
        started.append(child[0])
        return child

    def fit(*args):
        if os.getpid() == parent:
            raise KeyboardInterrupt
        time.sleep(60)
        return real(*args)

    monkeypatch.setattr(libigl_fit, "_fork_slab", fork)
    monkeypatch.setattr(libigl_fit, "_fit_slab", fit)
    with pytest.raises(KeyboardInterrupt):
        libigl_fit.principal_curvature(U, G, parts=3)
    assert len(started) == 2
    for pid in started:
        with pytest.raises(ChildProcessError):
            os.waitpid(pid, os.WNOHANG)  # already reaped


def test_the_fit_forks_only_while_no_thread_is_loading_a_kernel(fit_input, monkeypatch):
    """A child forked while another thread held numba's locks (lines3d._ahead.preload) would deadlock on
    its first kernel; the fork happens under _jit.LOADING, which that thread takes for each load."""
    from lines3d import _jit

    U, G = fit_input
    held = []

    def fork():
        held.append(_jit.LOADING.locked())
        raise OSError("no fork in this test")  # the slab is then fitted in this process

    monkeypatch.setattr(libigl_fit.os, "fork", fork)
    got = libigl_fit.principal_curvature(U, G, parts=2)
    assert held == [True] and not _jit.LOADING.locked()
    assert_same(got, serial(U, G))
