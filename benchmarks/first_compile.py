"""The first-ever run (empty numba cache) with and without lines3d._ahead's compile helper, alternating.

    python benchmarks/first_compile.py [--repeats N] [--mesh PATH]

Without --mesh: the README's drawing (``lines3d draw --example vase``). With it: that mesh, six classes,
``--no-cache``. Each run gets a new empty NUMBA_CACHE_DIR; ``LINES3D_COMPILE_AHEAD=0`` turns the helper
off. Prints each run's wall time, the medians and their ratio, and whether the outputs are identical.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--mesh", default=None)
    args = ap.parse_args()
    walls = {"off": [], "on": []}
    outputs = {}
    what = (["--example", "vase"] if args.mesh is None else
            [os.path.abspath(args.mesh), "--no-cache", "--lines",
             "contours,suggestive_contours,ridges,valleys,apparent_ridges,boundaries"])
    with tempfile.TemporaryDirectory(prefix="lines3d-first-compile-") as tmp:
        for r in range(args.repeats):
            for mode in ("off", "on"):
                out = os.path.join(tmp, f"{mode}{r}.svg")
                env = {**os.environ, "NUMBA_CACHE_DIR": tempfile.mkdtemp(dir=tmp)}
                env.pop("LINES3D_COMPILE_AHEAD", None)
                if mode == "off":
                    env["LINES3D_COMPILE_AHEAD"] = "0"
                t = time.perf_counter()
                subprocess.run([sys.executable, "-m", "lines3d", "draw", *what, "-o", out], env=env, check=True,
                               cwd=tmp)
                walls[mode].append(time.perf_counter() - t)
                print(f"run {r} helper {mode}: {walls[mode][-1]:.1f} s", flush=True)
                with open(out, "rb") as f:
                    outputs.setdefault(f.read(), []).append(f"{mode}{r}")
    off, on = statistics.median(walls["off"]), statistics.median(walls["on"])
    print(f"median: helper off {off:.1f} s, on {on:.1f} s, ratio {on / off:.2f}; "
          f"outputs identical: {len(outputs) == 1}")


if __name__ == "__main__":
    main()
