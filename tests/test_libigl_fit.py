"""libigl's fit in slabs on forked processes (lines3d.libigl_fit) against the single call, bit for bit."""
import os
import subprocess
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
    from lines3d.compiled import threads

    assert libigl_fit.default_parts(libigl_fit.MIN_VERTICES - 1) == 1
    monkeypatch.setattr(threads, "max_threads", lambda: 1)
    assert libigl_fit.default_parts(10 ** 6) == 1  # one thread asked for: one process
    monkeypatch.setattr(threads, "max_threads", lambda: 64)
    assert 1 <= libigl_fit.default_parts(10 ** 6) <= min(libigl_fit.MAX_PARTS, len(os.sched_getaffinity(0)))


def test_default_parts_follow_omp_num_threads():
    """OMP_NUM_THREADS=1 (one thread for the compiled kernels) gives the single-process fit."""
    code = "from lines3d import libigl_fit; print(libigl_fit.default_parts(10 ** 6))"
    env = dict(os.environ, OMP_NUM_THREADS="1",
               PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "1"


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


_AFTER_OPENMP = r"""
import sys
import numpy as np
import lines3d
from lines3d import curvature as cv, libigl_fit
from lines3d.mesh import Mesh
sys.path.insert(0, sys.argv[1])
import meshes

V, F = meshes.torus(nu=240, nv=100)  # 24k vertices, 48k faces: the per-view loops run on the OpenMP team
mesh = Mesh(V, F)
lines3d.extract(mesh, lines3d.Camera.fit(mesh, direction=(0.45, 0.35, 1.0)), lines=["contours"])
s = mesh.cleaned().smooth_surface(45.0)
U, G, _, _, _ = cv.libigl_input(s.vertices, s.faces, s.normals)
import os
forks = []
real_fork = os.fork
def fork():
    pid = real_fork()
    if pid:
        forks.append(pid)
    return pid
libigl_fit.os.fork = fork
got = libigl_fit.principal_curvature(U, G, parts=2)
import igl
ref = igl.principal_curvature(U, G, radius=2)
print(len(forks), all(np.array_equal(a, b) for a, b in zip(got[:4], ref[:4])))
"""


def test_the_fit_forks_after_the_openmp_team_has_started():
    """The slabs are forked from a process whose OpenMP threads are running (a drawing came first):
    the children run no OpenMP region, so none waits on threads that fork did not copy."""
    r = subprocess.run([sys.executable, "-c", _AFTER_OPENMP, os.path.dirname(__file__)], capture_output=True,
                       text=True, timeout=300, env={**os.environ, "OMP_NUM_THREADS": "2"})
    assert r.returncode == 0, r.stderr
    forks, same = r.stdout.split()
    assert int(forks) >= 1 and same == "True", "a slab fitted in a child, bit for bit the single call"


def shuffled(U, G, seed=0):
    """The mesh with its vertices and its faces in random orders (row i of the new U is vertex perm[i])."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(U))
    rank = np.empty_like(perm)
    rank[perm] = np.arange(len(U))
    return np.ascontiguousarray(U[perm]), np.ascontiguousarray(rank[G][rng.permutation(len(G))])


@pytest.fixture
def small_windows(monkeypatch):
    """_scattered on the fixture's 3.6k vertices: they fill only 56 blocks, which windows of 1024 faces
    all reach in any order; windows of 64 faces tell the orders apart as 1024 do at 1M faces."""
    monkeypatch.setattr(libigl_fit, "SCATTER_MIN_VERTICES", 0)
    monkeypatch.setattr(libigl_fit, "_WINDOW", 64)


def test_scattered_order_is_told_from_local_ones(fit_input, monkeypatch):
    """The fixture's own order and its midpoint subdivision's (new vertices appended after the old ones)
    are local; the same mesh shuffled is scattered; below SCATTER_MIN_VERTICES nothing is."""
    import trimesh

    U, G = fit_input
    Us, Gs = shuffled(U, G)
    monkeypatch.setattr(libigl_fit, "_WINDOW", 64)
    assert not libigl_fit._scattered(Gs, len(Us))  # 3.6k vertices: below the minimum
    monkeypatch.setattr(libigl_fit, "SCATTER_MIN_VERTICES", 0)
    assert not libigl_fit._scattered(G, len(U))
    V2, F2 = trimesh.remesh.subdivide(U, G)
    assert not libigl_fit._scattered(np.asarray(F2, np.int64), len(V2))
    assert libigl_fit._scattered(Gs, len(Us))


@pytest.mark.parametrize("parts", [1, 2])
def test_scattered_input_is_fitted_in_a_local_order(fit_input, monkeypatch, small_windows, parts):
    """A shuffled input is fitted in its Morton order: libigl's single call on that order, bit for bit,
    with the rows (and the tetrahedron's 12 bad vertices) numbered as in the input."""
    Us, Gs = shuffled(*fit_input)
    seen, real = [], libigl_fit._fit

    def fit(U, G, parts):
        seen.append(libigl_fit._scattered(G, len(U)))
        return real(U, G, parts)

    monkeypatch.setattr(libigl_fit, "_fit", fit)
    got = libigl_fit.principal_curvature(Us, Gs, parts=parts)
    assert seen == [False]  # the fit was given a local order
    order, G_local = libigl_fit._local_order(Us, Gs)
    d1, d2, pv1, pv2, bad = serial(np.ascontiguousarray(Us[order]), G_local)
    rank = np.argsort(order)
    assert_same(got, (np.asarray(d1)[rank], np.asarray(d2)[rank], np.asarray(pv1)[rank], np.asarray(pv2)[rank],
                      np.sort(order[bad])))
    assert len(got[4]) == 12


def test_local_order_is_a_morton_order_of_the_positions(fit_input):
    """The order follows the positions only (two shuffles of a mesh give the same sequence of points; the
    tetrahedron's crease-split copies of a vertex tie, and keep their input order), and the faces are
    renumbered to it, each keeping its winding, sorted by their lowest corner."""
    U, G = fit_input
    Us, Gs = shuffled(U, G, seed=1)
    Ut, Gt = shuffled(U, G, seed=2)
    (o1, G1), (o2, G2) = libigl_fit._local_order(Us, Gs), libigl_fit._local_order(Ut, Gt)
    np.testing.assert_array_equal(np.sort(o1), np.arange(len(U)))
    np.testing.assert_array_equal(Us[o1], Ut[o2])

    def faces(F):  # each face from its lowest corner, so that the winding shows
        return {tuple(np.roll(f, -int(np.argmin(f)))) for f in F.tolist()}

    assert faces(G1) == faces(np.argsort(o1)[Gs]) and faces(G2) == faces(np.argsort(o2)[Gt])
    assert (np.diff(G1.min(axis=1)) >= 0).all()
