"""The first runs after installing: ``import lines3d`` and the README's drawing, each in a fresh process.

    python benchmarks/first_run.py [--repeats N] [--base WORKTREE]

Each run is a new interpreter with an empty disk cache (``LINES3D_CACHE_DIR`` in a new folder), so it
does what a user's first ``lines3d draw --example vase -o vase.svg`` does. With ``--base``, the same
runs of another checkout (``PYTHONPATH=WORKTREE``; a commit with numba kernels also gets an empty
``NUMBA_CACHE_DIR``, as right after its install), alternating with this one. Prints each run's wall
time and the medians. Goals (issue 21): the drawing <= 3 s as a whole process, the import <= 0.3 s.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time


def timed(cmd, env, cwd):
    t = time.perf_counter()
    subprocess.run(cmd, env=env, cwd=cwd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--base", default=None, help="a worktree of the base commit (its extensions built)")
    args = ap.parse_args()
    sides = {"this": None} | ({"base": os.path.abspath(args.base)} if args.base else {})
    walls = {(s, w): [] for s in sides for w in ("import", "draw")}
    with tempfile.TemporaryDirectory(prefix="lines3d-first-run-") as tmp:
        for r in range(args.repeats):
            for side, tree in sides.items():
                env = {**os.environ, "LINES3D_CACHE_DIR": tempfile.mkdtemp(dir=tmp),
                       "NUMBA_CACHE_DIR": tempfile.mkdtemp(dir=tmp)}
                if tree:
                    env["PYTHONPATH"] = tree
                walls[side, "import"].append(timed([sys.executable, "-c", "import lines3d"], env, tmp))
                out = os.path.join(tmp, f"{side}{r}.svg")
                walls[side, "draw"].append(timed([sys.executable, "-m", "lines3d", "draw", "--example", "vase",
                                                  "-o", out, "--no-progress"], env, tmp))
                print(f"run {r} {side}: import {walls[side, 'import'][-1]:.2f} s, "
                      f"draw {walls[side, 'draw'][-1]:.2f} s", flush=True)
    for (side, what), w in walls.items():
        print(f"median {side} {what}: {statistics.median(w):.2f} s (min {min(w):.2f})")


if __name__ == "__main__":
    main()
