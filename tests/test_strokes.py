"""Screen-space densify and visibility splitting, on exact small inputs."""
import numpy as np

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
