"""A/B timing of the ``lines3d draw`` command: a base git revision against the working tree, alternating.

    python benchmarks/ab_cli.py --base a4fd5f7 cold      # --no-cache runs
    python benchmarks/ab_cli.py --base a4fd5f7 cached    # --cache-dir runs (after one that fills it)

These machines' speed moves by 2x and more within minutes (benchmarks/README.md, "The VM's memory"), so
absolute seconds from different times do not compare. This script runs the two versions back to back,
in alternating order, on the 1M mesh with the six classes, and reports each side's median and the ratio:
a figure that the machine's state mostly cancels out of. The base revision is checked out with ``git
worktree`` into ``$LINES3D_BENCH_CACHE`` (default /tmp/lines3d-bench) and run with ``PYTHONPATH``
pointing at it; one untimed run per side first fills its numba cache (and disk cache).
"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MESHES = os.environ.get("LINES3D_MESHES", os.path.join(os.path.dirname(ROOT), "shared", "meshes"))
WORK = os.environ.get("LINES3D_BENCH_CACHE", "/tmp/lines3d-bench")
KINDS = "contours,suggestive_contours,ridges,valleys,apparent_ridges,boundaries"


def checkout(rev):
    path = os.path.join(WORK, f"ab-{rev}")
    if not os.path.isdir(path):
        os.makedirs(WORK, exist_ok=True)
        subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", "-f", path, rev], check=True,
                       capture_output=True)
    return path


def run(tree, mesh, extra):
    env = dict(os.environ, PYTHONPATH=tree, PYTHONPYCACHEPREFIX=os.path.join(WORK, "pycache"))
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # users have a bytecode cache (see bench.py's user_env)
    t = time.perf_counter()
    p = subprocess.Popen([sys.executable, "-m", "lines3d", "draw", mesh, "-o", os.path.join(WORK, "ab.svg"),
                          "--lines", KINDS, *extra], env=env, cwd=WORK, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t
    if status:
        raise SystemExit(f"{tree}: lines3d failed: {p.stderr.read().decode()[-500:]}")
    return wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1e6


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mode", choices=("cold", "cached"))
    ap.add_argument("--base", required=True, help="git revision to compare against")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--mesh", default="igea_loop1_1M.ply")
    args = ap.parse_args()
    mesh = os.path.join(MESHES, args.mesh)
    if not os.path.exists(mesh):
        print(f"no {mesh}: nothing to measure")
        return
    trees = {"base " + args.base: checkout(args.base), "working tree": ROOT}
    extra = {}
    for name, tree in trees.items():
        cache = os.path.join(WORK, "ab-cache-" + name.replace(" ", "-"))
        shutil.rmtree(cache, ignore_errors=True)
        extra[name] = ["--no-cache"] if args.mode == "cold" else ["--cache-dir", cache]
        run(tree, mesh, extra[name])  # fills the numba cache (and the disk cache)
    res = {name: [] for name in trees}
    for r in range(args.repeats):
        for name in (list(trees) if r % 2 == 0 else list(trees)[::-1]):
            res[name].append(run(trees[name], mesh, extra[name]))
            print(f"  [{name}: wall {res[name][-1][0]:.2f} s, cpu {res[name][-1][1]:.2f} s]", file=sys.stderr)
    med = {name: [statistics.median(x[i] for x in v) for i in range(3)] for name, v in res.items()}
    print(f"| {args.mode} run, {args.mesh} | wall s (median) | min s | user+sys s (median) | peak RSS GB |")
    print("|---|---|---|---|---|")
    for name, v in res.items():
        print(f"| {name} | {med[name][0]:.2f} | {min(x[0] for x in v):.2f} | {med[name][1]:.2f} | "
              f"{max(x[2] for x in v):.2f} |")
    a, b = med["working tree"], med["base " + args.base]
    print(f"\nworking tree / base: wall {a[0] / b[0]:.2f}, user+sys {a[1] / b[1]:.2f} "
          f"(median of {args.repeats} alternating runs each)")


if __name__ == "__main__":
    main()
