"""A/B timing of the ``lines3d draw`` command: a base git revision against the working tree, alternating.

    python benchmarks/ab_cli.py --base a4fd5f7 cold      # --no-cache runs
    python benchmarks/ab_cli.py --base a4fd5f7 cached    # --cache-dir runs (after one that fills it)
    python benchmarks/ab_cli.py --base a4fd5f7 perview   # API per-view medians at 268k and 1M (7 views a run)

These machines' speed moves by 2x and more within minutes (benchmarks/RESULTS.md, "The machine's speed"), so
absolute seconds from different times do not compare. This script runs the two versions back to back,
in alternating order, on the 1M mesh with the six classes, and reports each side's median and the ratio:
a figure that the machine's state mostly cancels out of. The base revision is checked out with ``git
worktree`` into ``$LINES3D_BENCH_CACHE`` (default /tmp/lines3d-bench) and run with ``PYTHONPATH``
pointing at it; one untimed run per side first fills its numba cache (and disk cache). In ``perview``
mode each run is a fresh process that loads the mesh from its side's disk cache, draws two untimed
views, then times seven (six classes + visibility, 800x600, seven directions); the figure is the median
over all timed views of all runs.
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
PERVIEW = r"""
import json, sys, time
import lines3d
mesh = lines3d.load(sys.argv[1], cache=sys.argv[2])
dirs = [(0.45, 0.35, 1.0), (1, 0.2, 0.3), (-0.5, 0.1, 1), (0.2, -0.5, 1), (-1, 0.3, -0.2), (0.3, 1, 0.2), (0.1, 0.1, -1)]
cams = [lines3d.Camera.fit(mesh, direction=d, width=800, height=600) for d in dirs]
for c in cams[:2]:
    lines3d.extract(mesh, c, lines=sys.argv[3].split(","))
times = []
for c in cams:
    t = time.perf_counter()
    lines3d.extract(mesh, c, lines=sys.argv[3].split(","))
    times.append(time.perf_counter() - t)
print(json.dumps(times))
"""


def checkout(rev):
    """A worktree of ``rev``, named by its commit: a symbolic name (HEAD, a branch) would otherwise
    reuse the worktree of whatever commit it named the first time."""
    rev = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", rev + "^{commit}"], check=True,
                         capture_output=True, text=True).stdout.strip()
    path = os.path.join(WORK, f"ab-{rev}")
    if not os.path.isdir(path):
        os.makedirs(WORK, exist_ok=True)
        subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", "-f", path, rev], check=True,
                       capture_output=True)
        if os.path.exists(os.path.join(path, "setup.py")):
            # commits with compiled kernels import only once their extensions are built
            subprocess.run([sys.executable, "setup.py", "-q", "build_ext", "--inplace"], cwd=path, check=True,
                           capture_output=True)
    return path


def _env(tree):
    env = dict(os.environ, PYTHONPATH=tree, PYTHONPYCACHEPREFIX=os.path.join(WORK, "pycache"))
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # users have a bytecode cache (see bench.py's user_env)
    return env


def views(tree, mesh, cache):
    """The per-view times (s) of one fresh process of ``tree`` (see the module docstring)."""
    import json

    p = subprocess.run([sys.executable, "-c", PERVIEW, mesh, cache, KINDS], env=_env(tree), cwd=WORK,
                       capture_output=True, text=True)
    if p.returncode:
        raise SystemExit(f"{tree}: the per-view child failed: {p.stderr[-500:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def perview(trees, meshes, repeats):
    for mesh in meshes:
        caches = {name: os.path.join(WORK, "ab-cache-" + name.replace(" ", "-")) for name in trees}
        for name, tree in trees.items():
            views(tree, mesh, caches[name])  # fills the numba and disk caches
        res = {name: [] for name in trees}
        for r in range(repeats):
            for name in (list(trees) if r % 2 == 0 else list(trees)[::-1]):
                res[name] += views(trees[name], mesh, caches[name])
        med = {name: statistics.median(v) * 1e3 for name, v in res.items()}
        base, head = (med[name] for name in trees)
        print(f"{os.path.basename(mesh)}: " + ", ".join(f"{name} {m:.1f} ms" for name, m in med.items())
              + f"; working tree / base {head / base:.2f} (median of {len(res[name])} views each)")


def run(tree, mesh, extra):
    env = _env(tree)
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
    ap.add_argument("mode", choices=("cold", "cached", "perview"))
    ap.add_argument("--base", required=True, help="git revision to compare against")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--mesh", default=None, help="a mesh of the shared folder (default: igea_loop1_1M.ply; "
                                                "for perview, igea.ply and igea_loop1_1M.ply)")
    args = ap.parse_args()
    names = [args.mesh] if args.mesh else ["igea.ply", "igea_loop1_1M.ply"] if args.mode == "perview" \
        else ["igea_loop1_1M.ply"]
    meshes = [os.path.join(MESHES, name) for name in names]
    if not all(os.path.exists(m) for m in meshes):
        print(f"no {' or '.join(meshes)}: nothing to measure")
        return
    trees = {"base " + args.base: checkout(args.base), "working tree": ROOT}
    if args.mode == "perview":
        return perview(trees, meshes, args.repeats)
    mesh = meshes[0]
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
    print(f"| {args.mode} run, {os.path.basename(mesh)} | wall s (median) | min s | user+sys s (median) | peak RSS GB |")
    print("|---|---|---|---|---|")
    for name, v in res.items():
        print(f"| {name} | {med[name][0]:.2f} | {min(x[0] for x in v):.2f} | {med[name][1]:.2f} | "
              f"{max(x[2] for x in v):.2f} |")
    a, b = med["working tree"], med["base " + args.base]
    print(f"\nworking tree / base: wall {a[0] / b[0]:.2f}, user+sys {a[1] / b[1]:.2f} "
          f"(median of {args.repeats} alternating runs each)")


if __name__ == "__main__":
    main()
