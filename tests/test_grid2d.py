"""The plotter's 2-D grid queries (lines3d.grid2d) against all-pairs searches, ties included."""
import numpy as np
import pytest

from lines3d import grid2d


def cloud(seed, n=600):
    """Clustered points (stroke ends), some repeated exactly (ties), one far outlier."""
    rng = np.random.default_rng(seed)
    P = np.concatenate([rng.normal(c, 3.0, (n // 3, 2)) for c in ((10, 10), (80, 20), (40, 90))])
    P[:40] = P[40:80]
    return np.vstack([P, [[900.0, -400.0]]])


def brute_knn(P, Q, k, radius=np.inf, ok=None):
    d = np.linalg.norm(Q[:, None] - P[None], axis=2)
    if ok is not None:
        d[:, ~ok] = np.inf
    d[d > radius] = np.inf
    idx = np.argsort(d, axis=1, kind="stable")[:, :k]  # ties: lower index first
    dist = np.take_along_axis(d, idx, 1)
    return dist, np.where(np.isfinite(dist), idx, -1)


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("k, radius", [(1, np.inf), (6, np.inf), (4, 2.5)])
def test_knn_matches_brute_force(seed, k, radius):
    P = cloud(seed)
    Q = np.vstack([cloud(seed + 10)[:300], P[:50], [[-1e3, 5e3]]])  # inside, on the points, far outside
    dist, idx = grid2d.knn(grid2d.build(P), Q, k, radius)
    ref_d, ref_i = brute_knn(P, Q, k, radius)
    np.testing.assert_array_equal(idx, ref_i)
    np.testing.assert_allclose(dist, ref_d)


def test_knn_skips_points_of_dead_owners():
    P = cloud(2)
    owner = np.arange(len(P)) % 37
    alive = np.ones(37, bool)
    alive[::3] = False
    Q = cloud(3)[:200]
    dist, idx = grid2d.knn(grid2d.build(P), Q, 3, alive=alive, owner=owner)
    ref_d, ref_i = brute_knn(P, Q, 3, ok=alive[owner])
    np.testing.assert_array_equal(idx, ref_i)


@pytest.mark.parametrize("radius", [0.5, 3.0])
def test_pairs_match_brute_force(radius):
    P = cloud(4)
    d = np.linalg.norm(P[:, None] - P[None], axis=2)
    i, j = np.nonzero(np.triu(d <= radius, 1))
    ref = np.stack([i, j], 1)
    got = grid2d.pairs(grid2d.build(P, min_cell=radius), radius)
    assert len(ref) > 40  # the repeated points at least
    np.testing.assert_array_equal(got, ref)


def test_pairs_need_cells_as_wide_as_the_radius():
    with pytest.raises(ValueError):
        grid2d.pairs(grid2d.build(cloud(0), min_cell=0.1), 1e6)


def test_empty_and_single():
    g = grid2d.build(np.zeros((0, 2)))
    dist, idx = grid2d.knn(g, np.ones((3, 2)), 2)
    assert (idx == -1).all() and np.isinf(dist).all()
    g = grid2d.build(np.array([[1.0, 1.0]]))
    assert grid2d.knn(g, np.zeros((1, 2)), 2)[1].tolist() == [[0, -1]]
    assert grid2d.pairs(grid2d.build(np.array([[1.0, 1.0]]), min_cell=1.0), 1.0).shape == (0, 2)


def test_walk_takes_the_nearest_alive_point_each_time_like_a_brute_force_walk():
    rng = np.random.default_rng(5)
    P = np.round(rng.random((400, 2)) * 50, 1)  # rounded: distance ties, broken by the lower index
    owner = rng.integers(0, 150, 400)
    owner[:150] = np.arange(150)  # every owner has a point
    next_xy = np.round(rng.random((400, 2)) * 50, 1)
    entries = np.bincount(owner, minlength=150)
    for stop_below in (0, 200):
        alive = np.ones(150, bool)
        taken, pos = grid2d.walk(grid2d.build(P), (3.0, 4.0), owner, alive, next_xy, entries, stop_below)
        want, live, p, points_alive = [], np.ones(150, bool), np.array([3.0, 4.0]), 400
        while live.any():
            d = np.where(live[owner], ((P - p) ** 2).sum(1), np.inf)
            c = int(np.flatnonzero(d == d.min())[0])
            want.append(c)
            live[owner[c]] = False
            points_alive -= entries[owner[c]]
            p = next_xy[c]
            if points_alive < stop_below:
                break
        assert taken.tolist() == want and np.array_equal(alive, live) and np.array_equal(pos, p)
        assert len(want) == 150 if stop_below == 0 else 0 < len(want) < 150  # stopped early


@pytest.mark.parametrize("seed", [0, 1])
def test_build_buckets_points_by_cell_like_a_stable_sort(seed):
    rng = np.random.default_rng(seed)
    P = np.round(rng.random((3000, 2)) * [300, 40], 1)  # repeated points and shared cell borders
    P[:5] = P[0]
    g = grid2d.build(P, min_cell=2.0)
    assert g.cell >= 2.0 and (g.nx * g.ny) <= 4 * len(P) + 1024
    lo = P.min(axis=0)
    c = np.minimum(np.floor((P - lo) / g.cell).astype(np.int64), [g.nx - 1, g.ny - 1])
    key = c[:, 0] * g.ny + c[:, 1]
    assert (g.x0, g.y0) == tuple(lo)
    assert np.array_equal(g.order, np.argsort(key, kind="stable"))
    assert np.array_equal(g.start, np.r_[0, np.cumsum(np.bincount(key, minlength=g.nx * g.ny))])


def test_non_finite_points_are_in_no_cell():
    P = cloud(3)
    P[[5, 17]] = [[np.nan, 1.0], [np.inf, -np.inf]]
    g = grid2d.build(P)
    assert sorted(g.order.tolist()) == [i for i in range(len(P)) if i not in (5, 17)]
    ok = np.isfinite(P).all(axis=1)
    Q = cloud(4)[:50]
    dist, idx = grid2d.knn(g, Q, 3)
    ref_d, ref_i = brute_knn(np.where(ok[:, None], P, 0.0), Q, 3, ok=ok)
    assert np.array_equal(idx, ref_i) and np.allclose(dist, ref_d)
    assert len(grid2d.build(np.full((4, 2), np.nan)).order) == 0
