#!/usr/bin/env python
"""Benchmark harness for lines3d: per-view time, precompute, CLI, memory, scaling, import.

    python benchmarks/bench.py all            # everything (several minutes; ~15-25 min with the 4M mesh)
    python benchmarks/bench.py perview        # per-view time at 268k and 1M faces, with a per-stage breakdown
    python benchmarks/bench.py precompute     # mesh.curvature() against libigl's principal_curvature alone
    python benchmarks/bench.py cli            # `lines3d draw` on the 1M mesh, fresh process each run
    python benchmarks/bench.py memory         # peak RSS of that CLI run
    python benchmarks/bench.py scaling        # per-view median at 100k/268k/1M/2M/4M faces, log-log slope
    python benchmarks/bench.py import         # `import lines3d` in a fresh interpreter
    python benchmarks/bench.py order          # the 1M mesh against a shuffled copy (not part of ``all``)
    python benchmarks/bench.py all --quick    # smoke version: smaller meshes, fewer repeats (~2 min)

Every measurement that touches a mesh runs in a fresh child process (this file, ``_child`` mode), so
memory and JIT warm-up are clean. Each subcommand prints Markdown tables; ``all`` ends with a summary
against the targets of the issue. ``--json FILE`` also writes the raw numbers.

The meshes are read from ``../shared/meshes`` relative to the repository root (or ``$LINES3D_MESHES``);
when that folder is absent the script says so and exits 0. Two larger meshes are made on the fly from
igea_loop1_1M and cached as binary PLYs in ``$LINES3D_BENCH_CACHE`` (default ``/tmp/lines3d-bench``): 4M
faces by one midpoint subdivision (``trimesh.remesh.subdivide``; ``--no-4m`` skips it) and 2M by splitting
the shared edge of each pair in a maximal matching of the faces (:func:`bisect_matched_edges`).

This script only measures: it never changes the library, and it can be re-run at any time.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MESHES = Path(os.environ.get("LINES3D_MESHES", ROOT.parent / "shared" / "meshes"))
CACHE = Path(os.environ.get("LINES3D_BENCH_CACHE", "/tmp/lines3d-bench"))

SIX = ["contours", "suggestive_contours", "ridges", "valleys", "apparent_ridges", "boundaries"]
# lines3d.DEFAULTS' crease angle (checked against the library in the child); the precompute task times a
# fixed smoothing width, the old default (the per-view task precomputes the width its views choose)
CREASE_ANGLE, SMOOTHING = 45.0, 2.0
WIDTH, HEIGHT = 800, 600
BREAKDOWN_DIRECTION = (0.45, 0.35, 1.0)  # the CLI's default direction

# name -> file of the shared folder (the generated meshes are in DERIVED)
MESH_FILES = {
    "nefertiti_100k": "nefertiti.obj",
    "igea_268k": "igea.ply",
    "igea_1M": "igea_loop1_1M.ply",
    # small ones for --quick
    "spot_6k": "spot.obj",
    "armadillo_86k": "armadillo.obj",
}

# Reference figures of the issue (rtsc, single thread, this machine type; Blender Freestyle).
TARGETS = {
    "perview_1M_ms": 213.0,
    "perview_268k_ms": 59.0,
    "precompute_overhead_frac": 0.25,
    "cli_1M_s": 8.0,
    "rss_1M_GB": 1.5,
    "slope": 1.1,
    "import_s": 0.5,
}
REFERENCE = {
    "rtsc_view_1M_ms": 213.0, "rtsc_pre_1M_ms": 638.0,
    "rtsc_view_268k_ms": 59.0, "rtsc_pre_268k_ms": 150.0,
    "freestyle_1M_s": 11.8, "freestyle_rss_GB": 2.3,
}


# ======================================================================================= utilities
def median(xs):
    return statistics.median(xs) if xs else float("nan")


def ms(x):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{1e3 * x:,.0f}"


def sec(x, nd=2):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:,.{nd}f}"


def table(title, header, rows, note=None):
    print(f"\n### {title}\n")
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join("---" for _ in header) + "|")
    for r in rows:
        print("| " + " | ".join(str(c) for c in r) + " |")
    if note:
        print(f"\n{note}")
    sys.stdout.flush()


def directions(n):
    """n view directions spread over the sphere (Fibonacci spiral), the CLI's default first, none near +-y (up)."""
    out = [BREAKDOWN_DIRECTION]
    k = 0
    golden = math.pi * (3 - math.sqrt(5))
    while len(out) < n:
        y = 0.8 * (1 - 2 * (k + 0.5) / max(n, 2))  # |y| <= 0.8: stay clear of the up vector
        r = math.sqrt(1 - y * y)
        out.append((round(r * math.cos(golden * k), 4), round(y, 4), round(r * math.sin(golden * k), 4)))
        k += 1
    return out[:n]


#: The meshes made on the fly from a shared one: name -> (source, how, cached file in CACHE).
#: "midpoint": trimesh's midpoint subdivision (4x the faces); "bisect": :func:`bisect_matched_edges` (1.9x);
#: "shuffle": the same mesh with its vertices and faces in random orders (fixed seed), the worst memory order.
DERIVED = {
    "igea_2M": ("igea_1M", "bisect", "igea_bisect_2M.ply"),
    "igea_4M": ("igea_1M", "midpoint", "igea_subdiv_4M.ply"),
    "igea_1M_shuffled": ("igea_1M", "shuffle", "igea_shuffled_1M.ply"),
}


def mesh_path(name):
    if name in DERIVED:
        return CACHE / DERIVED[name][2]
    return MESHES / MESH_FILES[name]


def bisect_matched_edges(V, F, seed=0, rounds=16):
    """A conforming 1-to-2 refinement (V', F'): the faces are paired along shared edges (a maximal
    matching, found in rounds of local priority minima), and each pair's shared edge is split at its
    midpoint, so that the pair becomes four faces. Unpaired faces stay. The surface does not move (each
    midpoint lies on its edge) and every face keeps its winding; the face count grows about 1.9x."""
    import numpy as np

    V, F = np.asarray(V, np.float64), np.asarray(F, np.int64)
    m = len(F)
    nxt = np.roll(F, -1, axis=1)  # half-edge 3 f + i runs F[f, i] -> F[f, i + 1]
    key = (np.minimum(F, nxt) * (len(V) + 1) + np.maximum(F, nxt)).reshape(-1)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    # keys that occur exactly twice: the two half-edges of a manifold edge
    pair = np.flatnonzero((ks[1:] == ks[:-1]) & np.r_[True, ks[1:-1] != ks[:-2]] & np.r_[ks[2:] != ks[1:-1], True])
    h1, h2 = order[pair], order[pair + 1]
    ok = h1 // 3 != h2 // 3
    h1, h2 = h1[ok], h2[ok]
    f1, f2 = h1 // 3, h2 // 3
    prio = np.random.default_rng(seed).permutation(len(h1))
    free, take = np.ones(m, bool), np.zeros(len(h1), bool)
    for _ in range(rounds):
        cand = np.flatnonzero(free[f1] & free[f2])
        if not len(cand):
            break
        best = np.full(m, len(h1))
        np.minimum.at(best, f1[cand], prio[cand])
        np.minimum.at(best, f2[cand], prio[cand])
        win = cand[(best[f1[cand]] == prio[cand]) & (best[f2[cand]] == prio[cand])]
        take[win] = True
        free[f1[win]] = free[f2[win]] = False
    h1, h2 = h1[take], h2[take]
    ends = F.reshape(-1)[h1], nxt.reshape(-1)[h1]
    mid = len(V) + np.arange(len(h1))
    Vn = np.vstack([V, 0.5 * (V[ends[0]] + V[ends[1]])])
    out, parent = [F[free]], [np.flatnonzero(free)]
    for h in (h1, h2):
        f, i = h // 3, h % 3
        p, q, r = F[f, i], F[f, (i + 1) % 3], F[f, (i + 2) % 3]  # the split edge runs p -> q
        out += [np.stack([p, mid, r], 1), np.stack([mid, q, r], 1)]
        parent += [f, f]
    Fn = np.vstack(out)[np.argsort(np.concatenate(parent), kind="stable")]  # children where their parent was
    # each midpoint numbered right after the lower of its edge's ends: the source's memory locality is kept
    rank = np.argsort(np.concatenate([2 * np.arange(len(V)), 2 * np.minimum(*ends) + 1]), kind="stable")
    new = np.empty(len(Vn), np.int64)
    new[rank] = np.arange(len(Vn))
    return Vn[rank], new[Fn]


def user_env():
    """The environment with Python's bytecode cache on, as a user's is: these machines set
    PYTHONDONTWRITEBYTECODE, which makes every run compile lines3d's sources again (about 0.1 s; a pip
    install writes the .pyc files). The cache goes to a folder of its own, not the checkout."""
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = str(CACHE / "pycache")
    return env


def child_env(args, numba_cache_dir=None):
    env = user_env()
    if args.threads:
        env["NUMBA_NUM_THREADS"] = env["OMP_NUM_THREADS"] = str(args.threads)  # numba: for numba-era bases
        env["OMP_NUM_THREADS"] = str(args.threads)
    if numba_cache_dir:
        env["NUMBA_CACHE_DIR"] = str(numba_cache_dir)
    if getattr(args, "keep_freed_memory", False):
        env["LINES3D_BENCH_KEEP_FREED_MEMORY"] = "1"
    return env


def run_child(args, spec, timeout=None):
    """Run this file in ``_child`` mode in a fresh interpreter; return its JSON result (or None)."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "_child", json.dumps(spec)]
    t = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, env=child_env(args),
                           timeout=timeout or args.timeout)
    except subprocess.TimeoutExpired:
        print(f"  [child {spec['task']} {spec.get('name', '')} timed out after {timeout or args.timeout} s]",
              file=sys.stderr)
        return None
    for line in reversed(p.stdout.splitlines()):
        if line.startswith("RESULT "):
            res = json.loads(line[7:])
            res["child_wall_s"] = time.perf_counter() - t
            return res
    print(f"  [child {spec['task']} {spec.get('name', '')} failed, exit {p.returncode}]\n{p.stderr[-3000:]}",
          file=sys.stderr)
    return None


def lines3d_command():
    """The installed console script next to this interpreter, else ``python -m lines3d``."""
    exe = Path(sys.executable).parent / "lines3d"
    if exe.exists():
        return [str(exe)]
    found = shutil.which("lines3d")
    return [found] if found else [sys.executable, "-m", "lines3d"]


def timed_process(cmd, env):
    """Run cmd; return (wall seconds, exit code, peak RSS KiB of that process from wait4, stderr)."""
    with tempfile.TemporaryFile() as err:
        t = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, env=env)
        _, status, ru = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t
        p.returncode = os.waitstatus_to_exitcode(status)  # tell Popen it was reaped
        err.seek(0)
        return wall, p.returncode, ru.ru_maxrss, err.read().decode("utf-8", "replace")[-2000:]


# ================================================================================= child processes
def _cli_runs(cmd, env, svg, n, label):
    """``n`` timed runs of a CLI command writing ``svg``: [{wall_s, rss_kb, svg_bytes}] of those that worked."""
    runs = []
    for i in range(n):
        print(f"  [cli: {label} run {i + 1}/{n}]", file=sys.stderr, flush=True)
        wall, rc, rss, err = timed_process(cmd, env)
        if rc != 0 or not svg.exists():
            print(f"  [cli failed: exit {rc}] {err}", file=sys.stderr)
            continue
        runs.append({"wall_s": wall, "rss_kb": rss, "svg_bytes": svg.stat().st_size})
    return runs


def _profile_rows(prof, top, roots=("lines3d",), extra=()):
    """Top functions of a cProfile run by inclusive time: lines3d's own functions, plus named extras."""
    import pstats

    st = pstats.Stats(prof)
    rows = []
    for (fn, line, name), (cc, nc, tt, ct, callers) in st.stats.items():
        in_pkg = any(f"{os.sep}{r}{os.sep}" in fn for r in roots)
        if in_pkg:
            rel = fn.split(f"{os.sep}lines3d{os.sep}", 1)[-1]
            label = f"{rel[:-3] if rel.endswith('.py') else rel}:{name}"
            if name.startswith(("__", "<")):  # __init__, <listcomp>: say which one
                label += f"@{line}"
        elif any(e in name for e in extra):
            label = name.strip("<>").replace("built-in method ", "")
        else:
            continue
        rows.append({"fn": label, "calls": nc, "cum_s": ct, "self_s": tt})
    rows.sort(key=lambda r: -r["cum_s"])
    return rows[:top]


def child_perview(spec):
    import resource

    t0 = time.perf_counter()
    import lines3d
    import_s = time.perf_counter() - t0
    from lines3d.mesh import Curvature

    assert lines3d.DEFAULTS["crease_angle"] == CREASE_ANGLE and lines3d.DEFAULTS["smoothing"] == "auto"
    out = {"import_s": import_s}
    t = time.perf_counter()
    mesh = lines3d.load(spec["path"])
    out["load_s"] = time.perf_counter() - t
    out["faces"], out["vertices"] = len(mesh.faces), len(mesh.vertices)
    out["rss_after_load_kb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss

    dirs = directions(spec["views"] + 1)
    cams = [lines3d.Camera.fit(mesh, direction=d, width=WIDTH, height=HEIGHT) for d in dirs]
    t = time.perf_counter()
    # the noise measure and the curvature at the width the views choose (the same for views of one size),
    # and the stable curvature (smoothed at least STABLE_SMOOTHING: contours' kr, apparent ridges)
    from lines3d.fields import STABLE_SMOOTHING
    from lines3d.scale import auto_smoothing

    width = auto_smoothing(mesh, cams[0], CREASE_ANGLE)
    mesh.curvature(CREASE_ANGLE, width)
    mesh.curvature(CREASE_ANGLE, max(width, STABLE_SMOOTHING))
    out["precompute_first_s"] = time.perf_counter() - t  # first in this process: includes JIT cache load
    out["rss_after_precompute_kb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    c0 = Curvature.computed

    def extract(cam, lines=SIX, visibility=True):
        t = time.perf_counter()
        d = lines3d.extract(mesh, cam, lines=lines, visibility=visibility)
        return time.perf_counter() - t, d

    # warm-up: the first extract in the process (numba kernels load/compile, per-mesh caches fill)
    out["warmup_s"], d = extract(cams[0])
    out["warmup_drawing"] = repr(d)
    times = []
    for cam in cams[1:]:
        dt, d = extract(cam)
        times.append(dt)
    out["view_s"] = times
    out["view_dirs"] = dirs[1:]
    out["svg_s"] = None
    t = time.perf_counter()
    svg = d.svg()
    out["svg_s"] = time.perf_counter() - t
    out["svg_bytes"] = len(svg)
    out["curvature_computed_during_views"] = Curvature.computed - c0  # must be 0: views reuse the cache

    if spec.get("breakdown"):
        reps = spec.get("breakdown_repeats", 3)
        cam = cams[0]
        bd = {}

        def rep(key, fn):
            bd[key] = median([fn() for _ in range(reps)])

        rep("all6_vis", lambda: extract(cam)[0])
        rep("all6_novis", lambda: extract(cam, visibility=False)[0])
        for k in SIX:
            rep(f"{k}_novis", lambda k=k: extract(cam, [k], False)[0])
            rep(f"{k}_vis", lambda k=k: extract(cam, [k], True)[0])
        try:
            from lines3d.fields import ViewFields
            from lines3d.visibility import DepthBuffer

            def depth():
                t = time.perf_counter()
                DepthBuffer.render(cam, mesh.vertices, mesh.faces)
                return time.perf_counter() - t

            def fields():  # the shared per-view scalars the curvature kinds start from
                t = time.perf_counter()
                f = ViewFields(mesh, cam, dict(lines3d.DEFAULTS, smoothing=auto_smoothing(mesh, cam, CREASE_ANGLE)))
                f.ndotv, f.kr_sin2  # noqa: B018
                return time.perf_counter() - t

            rep("depth_buffer", depth)
            rep("fields_ndotv_kr", fields)
        except Exception as exc:  # internals moved: the breakdown from extract() alone still stands
            bd["internals_error"] = f"{type(exc).__name__}: {exc}"
        out["breakdown"] = bd
        out["breakdown_dir"] = list(BREAKDOWN_DIRECTION)

        import cProfile

        prof = cProfile.Profile()
        t = time.perf_counter()
        prof.enable()
        lines3d.extract(mesh, cam, lines=SIX, visibility=True)
        prof.disable()
        out["profile_total_s"] = time.perf_counter() - t
        out["profile"] = _profile_rows(prof, spec.get("profile_top", 16))

    if spec.get("igl"):
        import igl
        import numpy as np

        S = mesh.smooth_surface(CREASE_ANGLE)
        V, F = np.ascontiguousarray(S.vertices), np.ascontiguousarray(S.faces)
        t = time.perf_counter()
        igl.principal_curvature(V, F, radius=2)
        out["igl_s"] = time.perf_counter() - t
    out["peak_rss_kb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return out


def child_precompute(spec):
    import cProfile
    import resource

    import igl
    import numpy as np

    import lines3d
    from lines3d.mesh import Mesh

    base = lines3d.load(spec["path"])
    V0, F0 = np.array(base.vertices), np.array(base.faces)
    out = {"faces": len(F0)}

    def igl_call(mesh):
        S = mesh.smooth_surface(CREASE_ANGLE)  # cached on mesh; not part of this timing
        V, F = np.ascontiguousarray(S.vertices), np.ascontiguousarray(S.faces)
        t = time.perf_counter()
        igl.principal_curvature(V, F, radius=2)
        return time.perf_counter() - t

    def full(mesh):
        t = time.perf_counter()
        mesh.curvature(CREASE_ANGLE, SMOOTHING)
        return time.perf_counter() - t

    m = Mesh(V0, F0)
    out["first_full_s"] = full(m)  # first in process: includes the numba cache load of the curvature kernels
    out["first_igl_s"] = igl_call(m)
    fulls, igls, smooth = [], [], []
    for r in range(spec["repeats"]):
        m = Mesh(V0, F0)  # fresh: nothing cached
        if r % 2:  # alternate the order so slow drift does not favour one side
            igls.append(igl_call(Mesh(V0, F0)))
            fulls.append(full(m))
        else:
            fulls.append(full(m))
            igls.append(igl_call(m))
        m2 = Mesh(V0, F0)
        t = time.perf_counter()
        m2.smooth_surface(CREASE_ANGLE)
        smooth.append(time.perf_counter() - t)
    out.update(full_s=fulls, igl_s=igls, smooth_surface_s=smooth)
    # where our part goes: one profiled precompute on a fresh mesh
    m = Mesh(V0, F0)
    prof = cProfile.Profile()
    prof.enable()
    m.curvature(CREASE_ANGLE, SMOOTHING)
    prof.disable()
    out["profile"] = _profile_rows(prof, spec.get("profile_top", 14), extra=("principal_curvature",))
    out["peak_rss_kb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return out


def child_libigl_call(spec):
    """One igl.principal_curvature(radius=2) call on the mesh's smooth surface, single process: the
    machine's speed for the CLI rows (the 8 s cold target was set when this call took 4.0 s)."""
    import igl
    import numpy as np

    import lines3d

    S = lines3d.load(spec["path"]).smooth_surface(CREASE_ANGLE)
    V, F = np.ascontiguousarray(S.vertices), np.ascontiguousarray(S.faces)
    t = time.perf_counter()
    igl.principal_curvature(V, F, radius=2)
    return {"igl_s": time.perf_counter() - t}


def child_make_derived(spec):
    import numpy as np
    import trimesh

    import lines3d

    src = lines3d.load(spec["src"])
    V, F = np.asarray(src.vertices), np.asarray(src.faces)
    if spec["how"] == "shuffle":
        rng = np.random.default_rng(0)
        perm = rng.permutation(len(V))
        rank = np.empty_like(perm)
        rank[perm] = np.arange(len(V))
        V, F = V[perm], rank[F][rng.permutation(len(F))]
    else:
        V, F = trimesh.remesh.subdivide(V, F) if spec["how"] == "midpoint" else bisect_matched_edges(V, F)
    dst = Path(spec["dst"])
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_suffix(".tmp.ply")
    trimesh.Trimesh(V, F, process=False).export(str(tmp), file_type="ply", encoding="binary")
    os.replace(tmp, dst)
    return {"faces": int(len(F)), "vertices": int(len(V))}


def child_main(spec):
    if os.environ.get("LINES3D_BENCH_KEEP_FREED_MEMORY"):
        import lines3d

        lines3d.keep_freed_memory()  # as the lines3d command does
        lines3d.avoid_huge_pages()
    task = spec["task"]
    fn = {"perview": child_perview, "precompute": child_precompute, "derive": child_make_derived,
          "libigl_call": child_libigl_call}[task]
    res = fn(spec)
    print("RESULT " + json.dumps(res), flush=True)


# =================================================================================== measurements
class Bench:
    def __init__(self, args):
        self.args = args
        self.q = args.quick
        self.results = {"perview": {}, "precompute": {}, "cli": {}, "import": {}, "scaling": {}}
        self.nviews = args.views or (3 if self.q else 7)
        self.reps = args.repeats or (2 if self.q else 3)

    # ------------------------------------------------------------------ per view (one child per mesh)
    def perview_child(self, name, breakdown):
        cache = self.results["perview"]
        if name in cache and (cache[name] is None or not breakdown or "breakdown" in cache[name]):
            return cache[name]
        path = mesh_path(name)
        if name in DERIVED and not self.ensure_derived(name):
            cache[name] = None
            return None
        if not path.exists():
            print(f"  [skip {name}: {path} not found]", file=sys.stderr)
            cache[name] = None
            return None
        big = name == "igea_4M"
        spec = {"task": "perview", "name": name, "path": str(path),
                "views": min(self.nviews, 3) if big else self.nviews,
                "breakdown": breakdown, "breakdown_repeats": 1 if self.q else 3, "igl": name not in DERIVED}
        print(f"  [per-view child: {name}, {spec['views']} views{', breakdown' if breakdown else ''}]",
              file=sys.stderr, flush=True)
        cache[name] = run_child(self.args, spec)
        return cache[name]

    def perview(self):
        names = ["nefertiti_100k", "igea_268k"] if self.q else ["igea_268k", "igea_1M"]
        rows, bd_rows = [], []
        for name in names:
            r = self.perview_child(name, breakdown=True)
            if not r:
                continue
            v = r["view_s"]
            tgt = {"igea_268k": TARGETS["perview_268k_ms"], "igea_1M": TARGETS["perview_1M_ms"]}.get(name)
            rows.append([name, f"{r['faces']:,}", sec(r["load_s"]), sec(r["precompute_first_s"]),
                         ms(r["warmup_s"]), ms(median(v)), ms(min(v)), len(v),
                         f"{median(v) * 1e3 / tgt:.1f}x" if tgt else "-",
                         f"{r['peak_rss_kb'] / 1024:,.0f}", r["curvature_computed_during_views"],
                         sec(r.get("igl_s"))])
        table("Per view: all six classes + visibility + chaining, 800x600, curvature cached",
              ["mesh", "faces", "load s", "precompute s (1st, incl. JIT load)", "warm-up ms (1st extract)",
               "per view ms (median)", "min ms", "views", "median / target", "peak RSS MB",
               "curvature recomputed", "libigl principal_curvature s (same process)"], rows,
              "Fresh process per mesh. Warm-up is the first extract() in the process (numba cache load or "
              "compile, per-mesh caches); per view is the median of the later views, each from a different "
              "direction. 'curvature recomputed' must be 0. The libigl call (on the smooth surface, radius 2) is a "
              "same-process C++ baseline: compare it across runs to tell code changes from machine noise.")
        for name in names:
            r = self.results["perview"].get(name)
            if not r or "breakdown" not in r:
                continue
            bd = r["breakdown"]
            allv = bd["all6_vis"]
            rows = [["all six, visibility=True", ms(allv), "100%"],
                     ["all six, visibility=False", ms(bd["all6_novis"]), f"{bd['all6_novis'] / allv:.0%}"]]
            for k in SIX:
                rows.append([f"{k} alone, visibility=False / True",
                             f"{ms(bd[k + '_novis'])} / {ms(bd[k + '_vis'])}",
                             f"{bd[k + '_novis'] / allv:.0%} / {bd[k + '_vis'] / allv:.0%}"])
            if "depth_buffer" in bd:
                rows.append(["DepthBuffer.render alone (800x600)", ms(bd["depth_buffer"]),
                             f"{bd['depth_buffer'] / allv:.0%}"])
                rows.append(["ViewFields n.v + kr (shared fields)", ms(bd["fields_ndotv_kr"]),
                             f"{bd['fields_ndotv_kr'] / allv:.0%}"])
            table(f"Per-view breakdown, {name} (direction {BREAKDOWN_DIRECTION}, median of "
                  f"{1 if self.q else 3})", ["what", "ms", "of all six + vis"], rows,
                  "A kind alone pays the shared per-view fields (n.v, the view vectors in the principal frames) "
                  "again, so the single-kind rows add up to more than the six together.")
            prof = r.get("profile", [])
            if prof:
                tot = r["profile_total_s"]
                table(f"Profile of one all-six extract, {name} (cProfile, {ms(tot)} ms under the profiler; "
                      "inclusive times overlap)", ["lines3d function", "calls", "cum ms", "self ms", "cum %"],
                      [[p["fn"], p["calls"], ms(p["cum_s"]), ms(p["self_s"]), f"{p['cum_s'] / tot:.0%}"]
                       for p in prof])

    # --------------------------------------------------------------------------------- precompute
    def precompute(self):
        names = ["nefertiti_100k"] if self.q else ["igea_268k", "igea_1M"]
        rows, prof_tables = [], []
        for name in names:
            path = mesh_path(name)
            if not path.exists():
                continue
            print(f"  [precompute child: {name}, {self.reps} repeats]", file=sys.stderr, flush=True)
            r = run_child(self.args, {"task": "precompute", "name": name, "path": str(path),
                                      "repeats": self.reps})
            self.results["precompute"][name] = r
            if not r:
                continue
            full, igl_ = median(r["full_s"]), median(r["igl_s"])
            over = full - igl_
            ref = {"igea_268k": REFERENCE["rtsc_pre_268k_ms"], "igea_1M": REFERENCE["rtsc_pre_1M_ms"]}.get(name)
            r["overhead_frac"] = over / igl_
            rows.append([name, f"{r['faces']:,}", sec(r["first_full_s"]), sec(full), sec(igl_), sec(over),
                         sec(median(r["smooth_surface_s"])), f"{over / igl_:.0%}",
                         f"{(min(r['full_s']) - min(r['igl_s'])) / min(r['igl_s']):.0%}",
                         "met" if over / igl_ <= TARGETS["precompute_overhead_frac"] else "not met",
                         f"{full * 1e3 / ref:.0f}x" if ref else "-"])
            tot = median(r["full_s"])
            prof_tables.append((name, r["profile"], tot))
        table("Precompute: mesh.curvature(45, 2.0) on a fresh mesh vs igl.principal_curvature alone",
              ["mesh", "faces", "first in process s", "ours total s (median)", "libigl call s (median)",
               "ours on top of libigl s", "of which smooth_surface s", "on top / libigl (target <= 25%)",
               "same, from the minima",
               "target", "total / rtsc precompute"], rows,
              f"Median of {self.reps} pairs in one fresh process, run in alternating order; the first call "
              "(numba cache load) is reported on its own. The ratio is of the medians; 'from the minima' uses "
              "each side's fastest run (noise only adds time). 'ours total' includes smooth_surface (normals, "
              "adjacency, crease split), the libigl call, the derivative tensor, smoothing and feature size. "
              "lines3d runs libigl's fit in OMP_NUM_THREADS slabs in forked processes (lines3d.libigl_fit) "
              "against the single call alone, so with 2 threads 'on top' can be negative; --threads 1 gives "
              "the one-process figure.")
        for name, prof, tot in prof_tables:
            table(f"Precompute profile, {name} (cProfile, inclusive times overlap)",
                  ["function", "calls", "cum s", "self s"],
                  [[p["fn"], p["calls"], sec(p["cum_s"]), sec(p["self_s"])] for p in prof])

    # ---------------------------------------------------------------------------------- CLI, memory
    def cli_runs(self):
        if self.results["cli"]:
            return self.results["cli"]
        name = "igea_268k" if self.q else "igea_1M"
        path = mesh_path(name)
        if not path.exists():
            return {}
        out_dir = Path(tempfile.mkdtemp(prefix="lines3d-bench-cli-"))
        svg = out_dir / "out.svg"
        base = lines3d_command() + ["draw", str(path), "-o", str(svg), "--lines", ",".join(SIX)]
        cmd = base + ["--no-cache"]  # cold: the disk cache of precomputed fields is not read
        env = child_env(self.args)
        res = {"name": name, "cmd": " ".join(cmd), "runs": []}
        print(f"  [cli: priming run on {name}]", file=sys.stderr, flush=True)
        res["priming"] = timed_process(cmd, env)[:3]  # fills numba's on-disk cache if the code changed
        n = 2 if self.q else self.reps
        res["igl_s"] = []
        for half in (n // 2, n - n // 2):  # libigl's single call before and after the cold runs
            print(f"  [cli: libigl single call on {name}]", file=sys.stderr, flush=True)
            igl = run_child(self.args, {"task": "libigl_call", "path": str(path)})
            if igl:
                res["igl_s"].append(igl["igl_s"])
            res["runs"] += _cli_runs(cmd, env, svg, half, "cold")
        res.update(self.cli_cached_runs(base, svg, env, n))
        with tempfile.TemporaryDirectory(prefix="lines3d-bench-numba-") as empty:
            print("  [cli: run with an empty numba cache (first-ever JIT compile)]", file=sys.stderr, flush=True)
            wall, rc, rss, err = timed_process(cmd, child_env(self.args, numba_cache_dir=empty))
            res["empty_cache"] = {"wall_s": wall, "rss_kb": rss, "rc": rc}
        shutil.rmtree(out_dir, ignore_errors=True)
        self.results["cli"] = res
        return res

    def cli_cached_runs(self, base, svg, env, n):
        """The same command with the disk cache (lines3d.diskcache) in a fresh folder: one untimed run
        fills it, then ``n`` timed runs load the precomputed fields from it."""
        folder = tempfile.mkdtemp(prefix="lines3d-bench-diskcache-")
        cmd = base + ["--cache-dir", folder]
        out = {"cached_cmd": " ".join(cmd), "cached_runs": []}
        print("  [cli: run filling the disk cache]", file=sys.stderr, flush=True)
        out["cache_fill"] = timed_process(cmd, env)[:3]
        out["cache_bytes"] = sum(f.stat().st_size for f in Path(folder).iterdir())
        out["cached_runs"] = _cli_runs(cmd, env, svg, n, "cached")
        shutil.rmtree(folder, ignore_errors=True)
        return out

    def cli_cached(self, res):
        """Table row of the cached CLI runs (target <= 2 s at 1M)."""
        walls = [r["wall_s"] for r in res.get("cached_runs", [])]
        if not walls:
            return
        big = res["name"] == "igea_1M"
        table(f"CLI with the disk cache: `lines3d draw {res['name']} ... --cache-dir DIR`, fresh process, wall time",
              ["mesh", "cached s (median)", "min s", "runs", "cache-filling run s", "cache MB", "target", "met?"],
              [[res["name"], sec(median(walls)), sec(min(walls)), len(walls), sec(res["cache_fill"][0]),
                f"{res['cache_bytes'] / 1e6:.0f}", "<= 2 s (1M)" if big else "(1M only)",
                ("met" if median(walls) <= 2 else "not met") if big else "-"]],
              "The first run with an empty cache folder computes and stores the parsed file, the repair, the "
              "smooth surface, curvature, feature edges and vertex-to-face lists (untimed here: 'cache-filling "
              "run'); the timed runs load them (memory-mapped .npz; the file is read and hashed, not parsed) and "
              "do the rest as a cold run does: one view, SVG.")

    def cli(self):
        res = self.cli_runs()
        if not res.get("runs"):
            return
        walls = [r["wall_s"] for r in res["runs"]]
        tgt = TARGETS["cli_1M_s"]
        igl = res.get("igl_s") or []
        table(f"CLI: `lines3d draw {res['name']} -o out.svg --lines <six>`, fresh process, wall time",
              ["mesh", "cold s (median)", "min s", "runs", "with empty numba cache s", "libigl single call s",
               "cold / libigl call", "target", "met?"],
              [[res["name"], sec(median(walls)), sec(min(walls)), len(walls), sec(res["empty_cache"]["wall_s"]),
                " / ".join(sec(t) for t in igl) or "-",
                f"{median(walls) / median(igl):.2f} (target 8 / 4.0 = 2.0)" if igl else "-",
                f"<= {tgt} s (1M)" if res["name"] == "igea_1M" else "(1M only)",
                ("met" if median(walls) <= tgt else "not met") if res["name"] == "igea_1M" else "-"]],
              "Cold = a new process each run (interpreter start, imports, load, precompute, one view, SVG "
              "written); the numba on-disk cache is warm (an untimed priming run fills it) and so is the "
              "OS file cache. The empty-cache run points NUMBA_CACHE_DIR at an empty folder: every kernel "
              "compiles, as on a user's very first run. Cold runs pass --no-cache (no disk cache of fields). "
              "'libigl single call': igl.principal_curvature(radius=2) alone on the smooth surface, one "
              "process, before and after the cold runs: the issue's 8 s was set when it took 4.0 s, and the "
              "CLI fits half the mesh in each of 2 processes, so the ratio follows the machine's speed where the absolute figure does not.")
        self.cli_cached(res)

    def memory(self):
        res = self.cli_runs()
        if not res.get("runs"):
            return
        rss = [r["rss_kb"] * 1024 / 1e9 for r in res["runs"]]
        tgt = TARGETS["rss_1M_GB"]
        rows = [[f"CLI draw, {res['name']}", f"{median(rss):.2f}", f"{max(rss):.2f}",
                 f"<= {tgt} GB (1M)" if res["name"] == "igea_1M" else "-",
                 ("met" if max(rss) <= tgt else "not met") if res["name"] == "igea_1M" else "-"]]
        for name, r in self.results["perview"].items():
            if r:
                rows.append([f"per-view child, {name} (load + precompute + {len(r['view_s']) + 1} views)",
                             f"{r['peak_rss_kb'] * 1024 / 1e9:.2f}", "-", "-", "-"])
        table("Peak RSS (ru_maxrss of the process, GB = 1e9 bytes)",
              ["process", "peak RSS GB (median)", "max GB", "target", "met?"], rows,
              "CLI figures come from os.wait4() on the `lines3d` process itself (its own ru_maxrss).")

    # --------------------------------------------------------------------------------------- scaling
    def ensure_derived(self, name):
        if name == "igea_4M" and self.args.no_4m:
            return False
        source, how, _ = DERIVED[name]
        dst, src = mesh_path(name), mesh_path(source)
        if not src.exists():
            return False
        if dst.exists() and dst.stat().st_mtime >= src.stat().st_mtime:
            return True
        what = {"midpoint": "midpoint subdivision", "bisect": "edge bisection of matched face pairs",
                "shuffle": "its vertices and faces shuffled"}[how]
        print(f"  [making {name}: {what} of {src.name} -> {dst}]", file=sys.stderr, flush=True)
        r = run_child(self.args, {"task": "derive", "how": how, "src": str(src), "dst": str(dst)})
        return bool(r) and dst.exists()

    def scaling(self):
        names = (["spot_6k", "armadillo_86k", "igea_268k"] if self.q
                 else ["nefertiti_100k", "igea_268k", "igea_1M", "igea_2M"] + ([] if self.args.no_4m else ["igea_4M"]))
        pts, rows = [], []
        for name in names:
            r = self.perview_child(name, breakdown=False)
            if not r:
                continue
            t = median(r["view_s"])
            pts.append((r["faces"], t))
            rows.append([name, f"{r['faces']:,}", ms(t), ms(min(r["view_s"])), len(r["view_s"]),
                         ms(r["warmup_s"]), sec(r["precompute_first_s"]), f"{r['peak_rss_kb'] * 1024 / 1e9:.2f}"])
        slope = local = None
        if len(pts) >= 2:
            import numpy as np

            x = np.log([p[0] for p in pts])
            y = np.log([p[1] for p in pts])
            slope = float(np.polyfit(x, y, 1)[0])
            local = [float((y[i + 1] - y[i]) / (x[i + 1] - x[i])) for i in range(len(pts) - 1)]
        self.results["scaling"] = {"points": pts, "slope": slope, "local": local}
        note = None
        if slope is not None:
            pairs = ", ".join(f"{names[i]}->{names[i + 1]}: {s:.2f}" for i, s in enumerate(local))
            note = (f"Fitted log-log slope of per-view median vs faces: **{slope:.2f}** (target <= "
                    f"{TARGETS['slope']}; {'met' if slope <= TARGETS['slope'] else 'not met'}). "
                    f"Between neighbours: {pairs}.")
        table("Scaling: per-view median (all six + visibility) vs mesh size",
              ["mesh", "faces", "per view ms (median)", "min ms", "views", "warm-up ms", "precompute s (1st)",
               "peak RSS GB"], rows, note)

    # ----------------------------------------------------------------------------------------- order
    def order(self):
        """The 1M mesh against itself with its vertices and faces shuffled: cold CLI runs (alternating)
        and per-view medians. Not part of ``all``."""
        names = ["igea_1M", "igea_1M_shuffled"]
        if not all(self.ensure_derived(n) if n in DERIVED else mesh_path(n).exists() for n in names):
            return
        out_dir = Path(tempfile.mkdtemp(prefix="lines3d-bench-order-"))
        env = child_env(self.args)
        cmds = {n: lines3d_command() + ["draw", str(mesh_path(n)), "-o", str(out_dir / "out.svg"), "--lines",
                                        ",".join(SIX), "--no-cache"] for n in names}
        timed_process(cmds[names[0]], env)  # fills numba's cache
        walls = {n: [] for n in names}
        for r in range(self.reps):
            for n in (names if r % 2 == 0 else names[::-1]):
                print(f"  [order: cold run {r + 1}/{self.reps}, {n}]", file=sys.stderr, flush=True)
                walls[n].append(timed_process(cmds[n], env)[0])
        shutil.rmtree(out_dir, ignore_errors=True)
        rows = []
        for n in names:
            r = self.perview_child(n, breakdown=False) or {}
            rows.append([n, sec(median(walls[n])), sec(min(walls[n])), len(walls[n]),
                         sec(r.get("precompute_first_s")), ms(median(r["view_s"])) if r else "-"])
        self.results["order"] = {"cold_s": walls}
        table("Memory order: the 1M mesh as stored, and with its vertices and faces shuffled",
              ["mesh", "CLI cold s (median)", "min s", "runs", "precompute s (1st)", "per view ms (median)"], rows,
              "The shuffled copy is the same surface; every array that is gathered by vertex or face id is then "
              "read from far apart.")

    # ---------------------------------------------------------------------------------------- import
    def import_time(self):
        n = 5 if self.q else 9
        code = "import time; t = time.perf_counter(); import lines3d; print(time.perf_counter() - t)"
        inside, wall, base = [], [], []
        env = child_env(self.args)
        for _ in range(n):
            t = time.perf_counter()
            subprocess.run([sys.executable, "-c", "pass"], check=True, env=env)
            base.append(time.perf_counter() - t)
            t = time.perf_counter()
            p = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env)
            wall.append(time.perf_counter() - t)
            inside.append(float(p.stdout.strip()))
        # the heaviest imports, from -X importtime (cumulative microseconds of the top-level imports)
        p = subprocess.run([sys.executable, "-X", "importtime", "-c", "import lines3d"], capture_output=True,
                           text=True, env=env)
        heavy = []
        for line in p.stderr.splitlines():
            if not line.startswith("import time:") or "cumulative" in line:
                continue
            parts = line.split("|")
            if len(parts) != 3:
                continue
            cum_us, name = int(parts[1]), parts[2]
            level = (len(name) - len(name.lstrip()) - 1) // 2  # 0: lines3d itself, 1: what it imports, ...
            if 1 <= level <= 2:
                heavy.append((cum_us, name.strip()))
        heavy.sort(reverse=True)
        self.results["import"] = {"inside_s": inside, "wall_s": wall, "python_startup_s": base,
                                  "heaviest": heavy[:6]}
        tgt = TARGETS["import_s"]
        table("`import lines3d` in a fresh interpreter",
              ["measure", "median s", "min s", "runs", "target", "met?"],
              [["import lines3d (timed inside the process)", sec(median(inside), 3), sec(min(inside), 3), n,
                f"< {tgt} s", "met" if median(inside) < tgt else "not met"],
               ["`python -c 'import lines3d'` wall", sec(median(wall), 3), sec(min(wall), 3), n, "-", "-"],
               ["`python -c pass` wall (interpreter start)", sec(median(base), 3), sec(min(base), 3), n, "-",
                "-"]],
              "Heaviest imports (cumulative, -X importtime, one run): "
              + ", ".join(f"{nm} {us / 1e3:.0f} ms" for us, nm in heavy[:6]))

    # ----------------------------------------------------------------------------------- calibration
    def calibration(self):
        """A fixed single-threaded numpy workload: compare runs on different days/machines with it."""
        import numpy as np

        rng = np.random.default_rng(0)
        a = rng.random(4_000_000)
        ts = []
        for _ in range(5):
            t = time.perf_counter()
            np.sort(a)
            ts.append(time.perf_counter() - t)
        self.results["calibration_sort4M_s"] = median(ts)
        # first touch of fresh memory, in a new process: on the benchmark VMs (Firecracker guests) it
        # ranged from 0.3 to 15 ms per MB between runs, and a 1M-face run touches about 1 GB
        # (numpy's default, huge pages advised), and with small pages (NUMPY_MADVISE_HUGEPAGE=0, as the CLI)
        code = ("import numpy as np, time; t = time.perf_counter(); a = np.ones(32 * 1024 * 1024); "
                "print(time.perf_counter() - t)")
        for key, hugepage in (("calibration_touch256MB_s", None), ("calibration_touch256MB_small_s", "0")):
            env = dict(os.environ)
            env.pop("NUMPY_MADVISE_HUGEPAGE", None)
            if hugepage is not None:
                env["NUMPY_MADVISE_HUGEPAGE"] = hugepage
            try:
                out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                                     env=env)
                self.results[key] = float(out.stdout.strip())
            except (ValueError, subprocess.SubprocessError):
                pass
        return median(ts)

    # --------------------------------------------------------------------------------------- summary
    def summary(self):
        R, rows = self.results, []

        def mark(ok):
            return "n/a" if ok is None else ("**met**" if ok else "not met")

        # the machine's speed in this run: libigl's 1M call in the 1M per-view child, 4.0 s when the targets
        # were set (the brief's figure); the per-view times follow it (both are single-machine CPU work)
        igl_1m = (R["perview"].get("igea_1M") or {}).get("igl_s")
        for name, key, ref in (("igea_1M", "perview_1M_ms", "rtsc 213 ms"),
                               ("igea_268k", "perview_268k_ms", "rtsc 59 ms")):
            r = R["perview"].get(name)
            t = median(r["view_s"]) * 1e3 if r else None
            scaled = (f"; {t * 4.0 / igl_1m:,.0f} ms scaled to the targets' machine speed (x 4.0 s / this run's "
                      f"libigl 1M call, {igl_1m:.1f} s)") if t and igl_1m else ""
            rows.append([f"per view, {name.split('_')[1]} faces, six classes + vis (median)", ref,
                         f"<= {TARGETS[key]:.0f} ms", f"{t:,.0f} ms{scaled}" if t else "n/a",
                         f"{t / TARGETS[key]:.1f}x" if t else "-", mark(t <= TARGETS[key] if t else None)])
            if r:
                rows.append([f"warm-up (1st extract in a process), {name.split('_')[1]}", "-", "reported apart",
                             f"{r['warmup_s'] * 1e3:,.0f} ms", "-", "-"])
        for name, ref in (("igea_268k", "rtsc 150 ms"), ("igea_1M", "rtsc 638 ms")):
            r = R["precompute"].get(name)
            if r:
                full, igl_ = median(r["full_s"]), median(r["igl_s"])
                f = (full - igl_) / igl_
                rows.append([f"precompute, {name.split('_')[1]}: ours on top of libigl / libigl", ref + " (total)",
                             "<= 25%", f"{f:.0%} ({full - igl_:.2f} s on {igl_:.2f} s; total {full:.2f} s)",
                             f"{f / 0.25:.1f}x", mark(f <= 0.25)])
        c = R["cli"]
        if c.get("runs"):
            w = median([x["wall_s"] for x in c["runs"]])
            rss = max(x["rss_kb"] for x in c["runs"]) * 1024 / 1e9
            big = c["name"] == "igea_1M"
            rows.append([f"CLI draw, {c['name'].split('_')[1]}, cold", "Freestyle 11.8 s", "<= 8 s (1M)",
                         f"{w:.1f} s (empty JIT cache {c['empty_cache']['wall_s']:.1f} s)"
                         + (f"; libigl's single call {median(c['igl_s']):.1f} s in this run (4.0 s when the "
                            f"target was set): {w / median(c['igl_s']):.2f}x it, target 2.0x"
                            if c.get("igl_s") else ""),
                         f"{w / 8:.1f}x" if big else "-", mark(w <= 8) if big else "n/a"])
            if c.get("cached_runs"):
                wc = median([x["wall_s"] for x in c["cached_runs"]])
                rows.append([f"CLI draw, {c['name'].split('_')[1]}, with the disk cache", "-", "<= 2 s (1M)",
                             f"{wc:.1f} s", f"{wc / 2:.1f}x" if big else "-", mark(wc <= 2) if big else "n/a"])
            rows.append([f"peak RSS, CLI draw, {c['name'].split('_')[1]}", "Freestyle 2.3 GB", "<= 1.5 GB (1M)",
                         f"{rss:.2f} GB", f"{rss / 1.5:.1f}x" if big else "-", mark(rss <= 1.5) if big else "n/a"])
        s = R["scaling"]
        if s.get("slope") is not None:
            span = f"{s['points'][0][0] / 1e3:,.0f}k-{s['points'][-1][0] / 1e6:.1f}M"
            rows.append([f"per-view log-log slope, {span} faces", "-", "<= 1.1", f"{s['slope']:.2f}", "-",
                         mark(s["slope"] <= 1.1)])
        i = R["import"]
        if i:
            t = median(i["inside_s"])
            rows.append(["import lines3d, fresh process (median)", "-", "< 0.5 s", f"{t:.2f} s", "-", mark(t < 0.5)])
        table("Summary against the targets", ["figure", "reference", "target", "ours (today)", "ours / target",
                                               "target met?"], rows,
              f"Machine calibration (same run): np.sort of 4M float64 = {R.get('calibration_sort4M_s', 0) * 1e3:.0f} "
              f"ms (median of 5); first touch of 256 MB of fresh memory in a new process = "
              f"{R.get('calibration_touch256MB_s', float('nan')):.2f} s with numpy's huge-page advice, "
              f"{R.get('calibration_touch256MB_small_s', float('nan')):.2f} s with small pages as the CLI uses "
              f"(0.07 s on a machine whose memory is already backed). numba threads: {self.args.threads or 'default'}; "
              f"{'QUICK (smoke) run: smaller meshes, not the targets' if self.q else 'full run'}.")


def machine_info(args):
    import numpy

    info = {"date": time.strftime("%Y-%m-%d %H:%M %Z"), "nproc": os.cpu_count(), "python": platform.python_version(),
            "numpy": numpy.__version__}
    try:
        with open("/proc/cpuinfo") as fh:
            info["cpu"] = next(l.split(":", 1)[1].strip() for l in fh if l.startswith("model name"))
        with open("/proc/meminfo") as fh:
            info["ram_GB"] = round(int(next(l.split()[1] for l in fh if l.startswith("MemTotal"))) / 1024 ** 2, 1)
    except (OSError, StopIteration):
        pass
    from importlib.metadata import PackageNotFoundError, version

    for pkg in ("numba", "libigl", "scipy", "trimesh", "lines3d"):
        try:
            info[pkg] = version(pkg)
        except PackageNotFoundError:
            info[pkg] = "absent"
    try:
        info["git"] = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"],
                                     capture_output=True, text=True).stdout.strip()
    except OSError:
        pass
    info["numba_threads"] = args.threads or os.environ.get("NUMBA_NUM_THREADS", "default (= nproc)")
    info["malloc"] = ("lines3d.keep_freed_memory() and avoid_huge_pages() in the API children" if args.keep_freed_memory
                      else "glibc and numpy defaults in the API children (the CLI keeps freed memory and avoids huge pages)")
    return info


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["_child"]:
        child_main(json.loads(argv[1]))
        return 0
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("what", nargs="?", default="all",
                   choices=["all", "perview", "precompute", "cli", "memory", "scaling", "import", "order"])
    p.add_argument("--quick", action="store_true", help="smoke run: smaller meshes, fewer repeats")
    p.add_argument("--no-4m", action="store_true", help="skip the 4M-face subdivided mesh in the scaling run")
    p.add_argument("--views", type=int, help="timed views per mesh (default 7, quick 3; the 4M mesh uses <= 3)")
    p.add_argument("--repeats", type=int, help="repeats of precompute pairs and CLI runs (default 3, quick 2)")
    p.add_argument("--threads", type=int, help="OMP_NUM_THREADS for the children (default: OpenMP's, = nproc)")
    p.add_argument("--timeout", type=float, default=3600, help="seconds per child process")
    p.add_argument("--keep-freed-memory", action="store_true",
                   help="the API children call lines3d.keep_freed_memory() and avoid_huge_pages() first, as the "
                        "lines3d command does (default: glibc's malloc and numpy's huge-page settings)")
    p.add_argument("--json", help="also write the raw results to this file")
    args = p.parse_args(argv)

    if not MESHES.is_dir():
        print(f"lines3d benchmarks: mesh folder {MESHES} not found (set LINES3D_MESHES); skipping.")
        return 0
    b = Bench(args)
    info = machine_info(args)
    print(f"## lines3d benchmark: {args.what}{' (quick)' if args.quick else ''}\n")
    print(", ".join(f"{k}: {v}" for k, v in info.items()))
    b.calibration()
    t0 = time.perf_counter()
    steps = {"perview": [b.perview], "precompute": [b.precompute], "cli": [b.cli], "memory": [b.memory],
             "scaling": [b.scaling], "import": [b.import_time], "order": [b.order],
             "all": [b.import_time, b.perview, b.precompute, b.cli, b.memory, b.scaling]}[args.what]
    for step in steps:
        step()
    b.summary()
    print(f"\n(benchmark wall time {time.perf_counter() - t0:,.0f} s)")
    if args.json:
        b.results["machine"] = info
        Path(args.json).write_text(json.dumps(b.results, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
