"""Kernels loaded from numba's disk cache skip numba's target refresh (lines3d._jit._load_without_refresh)
and draw exactly what numba's own loading path draws.

Each drawing runs in a fresh process, because only a new process loads kernels from the disk cache.
The first run fills the cache where it is cold (the suite's own runs have usually filled it already).
"""
import json
import os
import subprocess
import sys

_SCRIPT = r"""
import json, sys
import numba.core.base
from lines3d import _jit
import lines3d

_jit.QUICK_LOAD = sys.argv[1] == "quick"
refreshes = [0]
_refresh = numba.core.base.BaseContext.refresh

def counted(self):
    refreshes[0] += 1
    return _refresh(self)

numba.core.base.BaseContext.refresh = counted
mesh = lines3d.examples.mesh("vase")
d = lines3d.extract(mesh, lines3d.Camera.fit(mesh), lines=lines3d.kinds())
points = {f"{k} {h}": d.lines(k, hidden=h).points.tolist() for k in d.kinds for h in (False, True)}
print(json.dumps({"refreshes": refreshes[0], "points": points, "svg": d.svg(),
                  "arraymath": "numba.np.arraymath" in sys.modules}))
"""


def _draw(mode):
    env = dict(os.environ)
    env.pop("NUMBA_DISABLE_JIT", None)
    r = subprocess.run([sys.executable, "-c", _SCRIPT, mode], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_cached_kernels_load_without_a_refresh_and_draw_the_same():
    _draw("quick")  # fills numba's cache for every kernel this drawing calls, where it is cold
    quick, stock = _draw("quick"), _draw("stock")
    assert quick["refreshes"] == 0  # nothing compiled, and loading did not refresh the target
    assert stock["refreshes"] > 0  # numba's own loader refreshes (so the count above can fail)
    assert quick["points"] == stock["points"] and quick["svg"] == stock["svg"]
    # no cached kernel of a first drawing (precompute included) needs numba.np.arraymath, whose import
    # imports scipy.linalg (0.2 s): np.cumsum and the array reductions live there
    assert not quick["arraymath"] and stock["arraymath"]
    assert sum(len(p) for p in quick["points"].values()) > 500  # there is a drawing to compare
