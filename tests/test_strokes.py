"""Screen-space densify and visibility splitting, on exact small inputs."""
import numpy as np
import pytest

from lines3d.chain import Polylines
from lines3d.strokes import densify, split_runs


def square_loop_and_segment():
    pts = np.array([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0], [0, 0, 0], [5, 5, 0], [6, 5, 0.0]])
    return Polylines(pts, np.array([0, 5, 7]), {"s": np.arange(7.0)}, np.array([True, False]))


def test_densify_spacing_and_attributes():
    P = square_loop_and_segment()
    D = densify(P, P.points[:, :2], 3.0)
    assert list(D.offsets) == [0, 17, 19]  # 4 sides x 4 pieces + closing point; the short segment untouched
    step = np.linalg.norm(np.diff(D.points[:17], axis=0), axis=1)
    assert np.allclose(step, 2.5)
    assert np.allclose(D.attrs["s"][:5], [0, 0.25, 0.5, 0.75, 1.0])  # interpolated along the side


def test_split_loop_joins_across_its_start():
    D = densify(square_loop_and_segment(), square_loop_and_segment().points[:, :2], 3.0)
    pieces, label = split_runs(D, D.points[:, 0] < 5)
    assert list(label) == [False, True, False]
    hidden_side, visible_side = pieces.split(pieces.points)[:2]
    # the x < 5 part runs from (2.5, 10) over the loop's start (0, 0) to (5, 0), in one piece
    assert np.allclose(visible_side[[0, -1], :2], [[2.5, 10], [5, 0]])
    assert np.allclose(hidden_side[[0, -1], :2], [[5, 0], [2.5, 10]])  # neighbours share their end point
    assert not pieces.closed.any()


def test_single_sample_flicker_is_removed():
    pts = np.stack([np.arange(10.0), np.zeros(10), np.zeros(10)], 1)
    P = Polylines(pts, np.array([0, 10]), {}, np.array([False]))
    label = np.ones(10, bool)
    label[4] = False  # one sample of depth-buffer noise
    pieces, lab = split_runs(P, label)
    assert len(pieces) == 1 and lab.tolist() == [True]


def split_runs_by_numpy(P, label, min_run=2):
    """The reference: the former all-numpy split_runs (run ids by cumulative sums)."""
    label = np.asarray(label, bool).copy()
    n = len(label)
    poly = np.repeat(np.arange(len(P)), np.diff(P.offsets))
    for _ in range(2):
        start = np.ones(n, bool)
        start[1:] = (label[1:] != label[:-1]) | (poly[1:] != poly[:-1])
        run = np.cumsum(start) - 1
        run_start = np.flatnonzero(start)
        run_len = np.diff(np.append(run_start, n))
        run_poly = poly[run_start]
        prev_same = np.r_[False, run_poly[1:] == run_poly[:-1]]
        next_same = np.r_[run_poly[1:] == run_poly[:-1], False]
        label ^= ((run_len < min_run) & prev_same & next_same)[run]
    start = np.ones(n, bool)
    start[1:] = (label[1:] != label[:-1]) | (poly[1:] != poly[:-1])
    run_start = np.flatnonzero(start)
    run_end = np.append(run_start[1:], n)
    run_poly = poly[run_start]
    cont = np.r_[run_poly[1:] == run_poly[:-1], False]
    run_end = run_end + cont
    piece_closed = P.closed[run_poly] & ~np.isin(run_poly, run_poly[cont])
    first_run = np.r_[True, run_poly[1:] != run_poly[:-1]]
    last_run = np.r_[run_poly[1:] != run_poly[:-1], True]
    split_loop = P.closed[run_poly] & ~(first_run & last_run)
    a, b = np.flatnonzero(first_run & split_loop), np.flatnonzero(last_run & split_loop)
    join = label[run_start[a]] == label[run_start[b]]
    a, b = a[join], b[join]
    keep = np.ones(len(run_start), bool)
    keep[a] = False
    piece = np.cumsum(keep) - 1
    iv_start = np.concatenate([run_start[keep], run_start[a] + 1])
    iv_end = np.concatenate([run_end[keep], run_end[a]])
    iv_piece = np.concatenate([piece[keep], piece[b]])
    iv_sub = np.concatenate([np.zeros(int(keep.sum()), np.int64), np.ones(len(a), np.int64)])
    o = np.lexsort((iv_sub, iv_piece))
    iv_start, iv_len, iv_piece = iv_start[o], iv_end[o] - iv_start[o], iv_piece[o]
    take = np.repeat(iv_start - np.concatenate([[0], np.cumsum(iv_len)[:-1]]), iv_len) + np.arange(int(iv_len.sum()))
    offsets = np.concatenate([[0], np.cumsum(np.bincount(iv_piece, iv_len, minlength=int(keep.sum())))])
    return take, offsets, label[run_start][keep], piece_closed[keep]


@pytest.mark.parametrize("seed", range(8))
def test_split_runs_matches_the_numpy_reference(seed):
    """Random polylines (open and closed, 2-60 points) with noisy labels: the compiled run splitting
    gives the same pieces, labels and closed flags as the former numpy code."""
    rng = np.random.default_rng(seed)
    counts = rng.integers(2, 60, size=int(rng.integers(1, 40)))
    offsets = np.concatenate([[0], np.cumsum(counts)])
    P = Polylines(rng.random((offsets[-1], 3)), offsets, {"s": rng.random(offsets[-1])},
                  rng.random(len(counts)) < 0.5)
    label = rng.random(offsets[-1]) < rng.uniform(0.2, 0.95)
    for min_run in (1, 2, 3):
        pieces, lab = split_runs(P, label, min_run)
        take, ref_offsets, ref_label, ref_closed = split_runs_by_numpy(P, label, min_run)
        assert np.array_equal(pieces.points, P.points[take]) and np.array_equal(pieces.attrs["s"], P.attrs["s"][take])
        assert np.array_equal(pieces.offsets, ref_offsets)
        assert np.array_equal(lab, ref_label) and np.array_equal(pieces.closed, ref_closed)
    assert len(pieces) > len(P)  # labels did change along some polylines
