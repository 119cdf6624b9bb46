"""The parallel kernel builds give exactly the serial builds' drawing.

Small meshes run the serial builds (lines3d._jit.PARALLEL_MIN_SIZE), so without this test the parallel
ones would only run on large meshes, which the default suite does not draw.
"""
import numpy as np
import pytest

import lines3d
from lines3d import _jit

SIX = ["contours", "suggestive_contours", "ridges", "valleys", "apparent_ridges", "boundaries"]


def _drawing_arrays(mesh, cam):
    d = lines3d.extract(mesh, cam, lines=SIX + ["creases"])
    out = []
    for kind in d.kinds:
        for hidden in (False, True):
            P = d.lines(kind, hidden)
            out += [P.points, P.offsets, P.closed] + [P.attrs[a] for a in sorted(P.attrs)]
    return out


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_parallel_and_serial_builds_draw_the_same(monkeypatch, projection):
    def draw(min_size):  # a fresh mesh each time: view-independent kinds are cached per mesh
        monkeypatch.setattr(_jit, "PARALLEL_MIN_SIZE", min_size)
        mesh = lines3d.examples.mesh("bolt")
        return _drawing_arrays(mesh, lines3d.Camera.fit(mesh, direction=(0.45, 0.35, 1.0), projection=projection))

    serial, parallel = draw(10 ** 15), draw(0)
    assert sum(len(a) for a in serial[:1]) > 100  # the visible contour has points to compare
    assert len(serial) == len(parallel)
    for a, b in zip(serial, parallel):
        np.testing.assert_array_equal(a, b)
