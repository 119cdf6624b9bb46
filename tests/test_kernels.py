"""The per-view kernels (lines3d.kernels, compiled in lines3d.compiled.kernels): the same results on one
thread and on two, and the second curvature frame of frame_fields written over the first's arrays.

Loops over fewer than PARALLEL_MIN_SIZE elements run on one thread, so the thread test draws a torus with
about 50k faces and calls each parallel kernel on inputs of that size, in two fresh processes
(OMP_NUM_THREADS=1 and 2: the thread count is fixed when OpenMP starts).
"""
import os
import subprocess
import sys

import numpy as np

_CHILD = r"""
import sys
import numpy as np
import lines3d
from lines3d import examples, kernels
from lines3d.compiled.threads import max_threads

out = {"threads": np.array(max_threads())}
V, F = examples.torus(nu=250, nv=100)  # 50k faces, 25k vertices: every face and vertex loop runs parallel
rng = np.random.default_rng(0)
V = V + rng.normal(0.0, 2e-3, V.shape)
mesh = lines3d.Mesh(V, F)
six = ["contours", "suggestive_contours", "ridges", "valleys", "apparent_ridges", "boundaries"]
for projection in ("perspective", "orthographic"):
    cam = lines3d.Camera.fit(mesh, direction=(0.45, 0.35, 1.0), projection=projection)
    d = lines3d.extract(mesh, cam, lines=six)
    for kind in d.kinds:
        for hidden in (False, True):
            P = d.lines(kind, hidden)
            key = f"{projection} {kind} {hidden}"
            out[key + " points"], out[key + " offsets"] = P.points, P.offsets

# each parallel kernel directly, on inputs of 50k and more
n, m = len(mesh.vertices), len(mesh.faces)
F64 = np.ascontiguousarray(mesh.faces, dtype=np.int64)
FE = np.ascontiguousarray(mesh.face_edges, dtype=np.int64)
f = rng.normal(size=n)
A = rng.normal(size=(3, n))
hit, corners = np.empty(m, bool), np.zeros(n, bool)
kernels.faces_where(F64, f, A[1:], False, hit, corners)
out["faces_where"], out["corners"] = hit, corners
idx = np.arange(m, dtype=np.int64)[hit]
pts, keys, vals, keep = np.empty((len(idx), 2, 3)), np.empty((len(idx), 2), np.int64), np.empty((len(idx), 2, 3)), \
    np.empty(len(idx), bool)
kernels.zero_segments(mesh.vertices, F64, FE, f, A, 2, idx, pts, keys, vals, keep)
out.update(zero_pts=pts, zero_keys=keys, zero_vals=vals, zero_keep=keep)
D = rng.normal(size=(n, 3))
D /= np.linalg.norm(D, axis=1, keepdims=True)
every = np.arange(m, dtype=np.int64)
count = np.empty(m, np.int64)
kernels.extrema_count(mesh.vertices, F64, f, D, 0.0, every, count)
start = np.zeros(m + 1, np.int64)
np.cumsum(count, out=start[1:])
r = int(start[-1])
ep, ek, ef, ea, eb = np.empty((r, 2, 3)), np.empty((r, 2), np.int64), np.empty(r, np.int64), np.empty((r, 2, 3)), \
    np.empty(r, bool)
kernels.extrema(mesh.vertices, F64, FE, f, D, 0.0, A, 1, every, start, ep, ek, ef, ea, eb)
out.update(ext_count=count, ext_pts=ep, ext_keys=ek, ext_face=ef, ext_attr=ea, ext_keep=eb)
G = np.empty((m, 4))
mark = rng.random(n) < 0.7
kernels.face_gradients(mesh.vertices, F64, f, mark, G)
off = np.zeros(n + 1, np.int64)
np.cumsum(np.bincount(F64.reshape(-1), minlength=n), out=off[1:])
vf = np.argsort(F64.reshape(-1), kind="stable").astype(np.int32) // 3
grad = np.empty(n)
kernels.directional_gradient(G, D, off, vf, mark, grad)
out.update(face_gradients=G, directional_gradient=grad)
e1, e2, k1, k2 = D, np.cross(D, mesh.vertices), rng.normal(size=n), rng.normal(size=n)
ff = [np.empty(n) for _ in range(8)]
kernels.frame_fields(mesh.vertices, D, D[::-1].copy(), e1, e2, k1, k2, e2, e1, k2, k1, np.array([3.0, 2.0, 1.0]),
                     np.array([0.0, 0.0, -1.0]), True, *ff)
u, w2 = ff[2], ff[3]
test, strength = np.empty(n), np.empty(n)
kernels.sc_fields(k1, k2, rng.normal(size=(n, 4)), u, w2, ff[0], 0.1, 0.2, test, strength)
vc = [np.empty(n), np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n)]
kernels.view_curvature(k1, k2, e1, e2, u, w2, ff[0], 0.5, *vc)
out.update({f"frame{i}": a for i, a in enumerate(ff)}, sc_test=test, sc_strength=strength,
           **{f"view_curvature{i}": a for i, a in enumerate(vc)})
X = rng.normal(0.0, 30.0, (60000, 3))
px, z = np.empty((len(X), 2)), np.empty(len(X))
kernels.project_points(X, np.array([0.0, 0.0, 200.0]), np.eye(3), True, 500.0, 400.0, 300.0, px, z)
same = rng.random(len(X) - 1) < 0.95
pieces = np.empty(len(X) - 1, np.int64)
kernels.densify_count(px, same, 2.0, 50.0, pieces)
cnt = np.append(np.maximum(pieces, 1), 1)
st = np.zeros(len(X) + 1, np.int64)
np.cumsum(cnt, out=st[1:])
dense = np.empty((int(st[-1]), 3))
kernels.densify(X, st, pieces, dense)
out.update(px=px, z=z, pieces=pieces, dense=dense)
np.savez(sys.argv[1], **out)
"""


def _run(tmp_path, threads):
    path = str(tmp_path / f"out{threads}.npz")
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
    r = subprocess.run([sys.executable, "-c", _CHILD, path], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    return dict(np.load(path))


def test_the_kernels_give_the_same_on_one_and_two_threads(tmp_path):
    one, two = _run(tmp_path, 1), _run(tmp_path, 2)
    assert int(one.pop("threads")) == 1 and int(two.pop("threads")) == 2
    assert one.keys() == two.keys()
    for key in one:
        a, b = one[key], two[key]
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), key
    assert len(one["zero_keep"]) > 1000 and one["ext_keep"].sum() > 1000  # there were segments to compare
    assert sum(len(one[k]) for k in one if k.startswith("perspective contours False points")) > 100


def test_frame_fields_writes_the_second_frame_over_shared_arrays():
    """With the second frame's outputs the first's arrays, they hold the second frame's values, as when
    the two are written one after the other (the drawing passes the same arrays when both frames are one)."""
    from lines3d import kernels

    rng = np.random.default_rng(1)
    n = 30000
    P, N, Nc, e1, e2, ce1, ce2 = (rng.normal(size=(n, 3)) for _ in range(7))
    k1, k2, ck1, ck2 = (rng.normal(size=n) for _ in range(4))
    eye, forward = np.array([1.0, 2.0, 3.0]), np.array([0.0, -1.0, 0.0])
    for perspective in (True, False):
        apart = [np.empty(n) for _ in range(8)]
        kernels.frame_fields(P, N, Nc, e1, e2, k1, k2, ce1, ce2, ck1, ck2, eye, forward, perspective, *apart)
        shared = [np.empty(n) for _ in range(5)]
        kernels.frame_fields(P, N, Nc, e1, e2, k1, k2, ce1, ce2, ck1, ck2, eye, forward, perspective, *shared,
                             *shared[2:])
        for got, want in zip(shared, apart[:2] + apart[5:]):
            np.testing.assert_array_equal(got, want)
        # kr = k1 u^2 + k2 w2^2 in each frame
        np.testing.assert_allclose(apart[4], k1 * apart[2] ** 2 + k2 * apart[3] ** 2)
        np.testing.assert_allclose(apart[7], ck1 * apart[5] ** 2 + ck2 * apart[6] ** 2)
