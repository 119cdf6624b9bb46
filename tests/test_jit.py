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


def _twice(x):
    return 2 * x


def _thrice(x):
    return 3 * x


def test_the_first_compile_of_a_process_is_announced_once(tmp_path, monkeypatch, caplog):
    """A kernel missing from numba's disk cache calls _jit.on_first_compile (the CLI's progress bar shows
    it) and logs once per process; a kernel loaded from the cache does not."""
    import logging

    import numba

    from lines3d import _jit

    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))  # an empty cache: every kernel compiles
    monkeypatch.setattr(_jit, "_announced", False)
    calls = []
    monkeypatch.setattr(_jit, "on_first_compile", lambda: calls.append(1))
    with caplog.at_level(logging.INFO, logger="lines3d"):
        assert _jit.jit(_twice)(3) == 6 and calls == [1]
        assert _jit.jit(_thrice)(3) == 9 and calls == [1], "once per process"
    assert sum("compiling numba kernels" in r.getMessage() for r in caplog.records) == 1
    monkeypatch.setattr(_jit, "_announced", False)
    assert _jit.jit(_twice)(4) == 8 and calls == [1], "loaded from the cache: no compile, no call"
