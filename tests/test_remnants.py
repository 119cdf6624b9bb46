"""drop_remnants: short strokes wholly beside longer ones, and dots, go; everything else stays.

Exact cases in pixels: a long line along x and short pieces placed at known distances from it.
"""
import numpy as np
import pytest

from lines3d.errors import OptionError
from lines3d.plot import PEN_WIDTH, REMNANT_LENGTH, Strokes, drop_remnants, process

R = 2 * PEN_WIDTH  # the default tolerance


def seg(p, q, n=9):
    return np.linspace(p, q, n)


def long_line():
    return seg((0.0, 0.0), (100.0, 0.0), 201)


def kept(strokes, **kw):
    S = Strokes.from_list(strokes, kind=kw.pop("kind", "contours"), hidden=kw.pop("hidden", False),
                          closed=kw.pop("closed", False))
    out = drop_remnants(S, **kw)
    return [np.asarray(out.points[a:b]) for a, b in zip(out.offsets[:-1], out.offsets[1:])]


def test_a_short_piece_beside_a_line_goes_and_the_line_stays():
    out = kept([long_line(), seg((40.0, 1.5), (46.0, 1.8))])
    assert len(out) == 1 and len(out[0]) == 201


@pytest.mark.parametrize("offset", [R + 0.3, 3.0, 5.0])
def test_a_short_piece_farther_than_the_tolerance_stays(offset):
    assert len(kept([long_line(), seg((40.0, offset), (46.0, offset))])) == 2


def test_a_stub_at_a_t_junction_stays():
    # one end on the line, the other 6 px away: a line ending on another, not a remnant
    assert len(kept([long_line(), seg((50.0, 0.0), (50.0, 6.0))])) == 2


def test_a_piece_with_any_point_out_of_reach_stays():
    # 1 px from the line but for its last point, 3 px out
    piece = np.r_[seg((40.0, 1.0), (46.0, 1.0)), [[47.0, 3.0]]]
    assert len(kept([long_line(), piece])) == 2


def test_long_strokes_beside_each_other_both_stay():
    # two 20 px strokes 1.5 px apart: longer than REMNANT_LENGTH, that is drop_doubles' business
    assert REMNANT_LENGTH < 20
    out = kept([seg((0.0, 0.0), (20.0, 0.0), 41), seg((0.0, 1.5), (20.0, 1.5), 41)])
    assert len(out) == 2


def test_two_short_pieces_side_by_side_keep_the_longer():
    out = kept([seg((0.0, 0.0), (8.0, 0.0)), seg((0.5, 1.0), (7.0, 1.0))])
    assert len(out) == 1 and out[0][-1, 0] == 8.0


def test_equal_short_pieces_keep_the_first():
    out = kept([seg((0.0, 0.0), (8.0, 0.0)), seg((0.0, 1.0), (8.0, 1.0))])
    assert len(out) == 1 and out[0][0, 1] == 0.0


def test_other_visibility_does_not_cover():
    S = Strokes.from_list([long_line(), seg((40.0, 1.0), (46.0, 1.0))], kind="contours", hidden=[True, False])
    assert len(drop_remnants(S)) == 2


def test_other_kinds_cover():
    S = Strokes.from_list([long_line(), seg((40.0, 1.0), (46.0, 1.0))], kind=["creases", "contours"])
    out = drop_remnants(S)
    assert len(out) == 1 and out.kind[0] == "creases"


def test_a_dot_goes_and_a_small_loop_stays():
    t = np.linspace(0, 2 * np.pi, 13)
    dot = np.c_[50 + 0.5 * R * np.cos(t), 50 + 0.5 * R * np.sin(t)] * [1, 1]  # extent 0.98 R
    ring = np.c_[80 + 2.0 * np.cos(t), 50 + 2.0 * np.sin(t)]  # extent 4 px > R
    out = kept([dot, ring], closed=True)
    assert len(out) == 1 and abs(out[0][:, 0].mean() - 80) < 0.5


def test_tolerance_zero_keeps_everything_and_negative_is_refused():
    strokes = [long_line(), seg((40.0, 1.0), (46.0, 1.0))]
    assert len(kept(strokes, tolerance=0)) == 2
    with pytest.raises(OptionError, match="remnant_tolerance"):
        kept(strokes, tolerance=-1)


def test_process_drops_remnants_by_default_and_can_keep_them():
    S = Strokes.from_list([long_line(), seg((40.0, 1.6), (46.0, 1.9), 4)], kind=["contours", "creases"])
    # dedupe leaves the crease (it parts from the contour more than 1 px), the remnant step drops it
    out, _ = process(S, order_strokes=False)
    assert list(out.kind) == ["contours"]
    out, _ = process(S, order_strokes=False, remnant_tolerance=None)
    assert sorted(out.kind) == ["contours", "creases"]
