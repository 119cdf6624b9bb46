#!/usr/bin/env python
"""Mesh repair: lines3d's own ``repair`` against pymeshlab's filters, and load/repair/extract scaling.

    python benchmarks/repair_bench.py compare [--quick]   # ours vs pymeshlab, shared meshes + a 2M-face mesh
    python benchmarks/repair_bench.py scaling [--quick]   # load, repair, extract at 0.5M / 1M / 2M faces
    python benchmarks/repair_bench.py all

``compare`` damages each mesh four ways (as read; an STL-like soup; 30% of faces re-wound plus 2%
duplicated faces and 1% faces repeating a vertex; the same with 70% re-wound, so the majority faces
inward) and repairs it with ``lines3d.repair`` and with the
pymeshlab filters that do the same jobs (remove duplicate vertices = exact weld, remove null and
duplicate faces, re-orient coherently), step by step, with the pymeshlab <-> numpy conversion timed
apart. It also times the pymeshlab filters lines3d has no counterpart for (merge close vertices with
a tolerance, repair non-manifold edges) and reports what each result looks like: faces left, edges
with inconsistent winding, and the share of faces wound like the undamaged mesh.

``scaling`` runs, in one fresh child process and interleaved across the sizes: ``lines3d.load`` of a
binary PLY (read, validate, repair), ``repair`` of a damaged copy and of a soup, and ``extract`` (the
CLI's default kinds, first view with the precompute, then another view). It prints the ratio of the
largest to the smallest size within each round and the log-log slope against the face count: 1 is
linear, 2 quadratic.

pymeshlab is optional (``pip install pymeshlab``); without it ``compare`` times lines3d alone. The
shared meshes come from ``../shared/meshes`` (or ``$LINES3D_MESHES``); without them ``compare`` uses
procedural meshes only. Only measures; never changes the library.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench import table  # noqa: E402  (the Markdown table printer of the main harness)

ROOT = Path(__file__).resolve().parents[1]
MESHES = Path(os.environ.get("LINES3D_MESHES", ROOT.parent / "shared" / "meshes"))
CACHE = Path(os.environ.get("LINES3D_BENCH_CACHE", "/tmp/lines3d-bench"))
SHARED = ["spot.obj", "stanford-bunny.obj", "armadillo.obj", "igea.ply", "igea_loop1_1M.ply"]
QUICK_SHARED = ["spot.obj", "stanford-bunny.obj"]
SCALING_NU = {"0.5M": 500, "1M": 707, "2M": 1000}  # torus(nu, nu): 2 nu^2 faces
QUICK_SCALING_NU = {"50k": 158, "100k": 224, "200k": 316}


def median_time(fn, repeats):
    """(median seconds, last result) of ``repeats`` calls."""
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def fmt(x, nd=2):
    return "n/a" if x is None else f"{x:,.{nd}f}"


# ============================================================================================ meshes
def torus(nu):
    """A clean torus with 2 nu^2 faces (the robustness test's size mesh)."""
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    U, W = np.meshgrid(u, u, indexing="ij")
    V = np.stack([(1 + 0.4 * np.cos(W)) * np.cos(U), (1 + 0.4 * np.cos(W)) * np.sin(U), 0.4 * np.sin(W)], -1)
    i, j = np.meshgrid(np.arange(nu), np.arange(nu), indexing="ij")
    a, b = i * nu + j, ((i + 1) % nu) * nu + j
    c, d = ((i + 1) % nu) * nu + (j + 1) % nu, i * nu + (j + 1) % nu
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return V.reshape(-1, 3), F.astype(np.int64)


def read_raw(path):
    """The file's arrays as stored (lines3d.load would already repair them)."""
    import trimesh

    m = trimesh.load(path, process=False, force="mesh")
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)


def meshes(quick):
    """name -> (V, F): shared meshes (when present), a procedural torus, and two copies of the 1M
    igea side by side (2.1M faces; a 2M torus without the shared folder)."""
    out = {}
    for name in QUICK_SHARED if quick else SHARED:
        if (MESHES / name).exists():
            out[Path(name).stem] = read_raw(MESHES / name)
    out["torus_20k"] = torus(100)
    if not quick:
        if "igea_loop1_1M" in out:
            V, F = out["igea_loop1_1M"]
            shift = 1.5 * (V.max(0) - V.min(0))[0]
            out["igea_2x1M"] = (np.vstack([V, V + [shift, 0, 0]]), np.vstack([F, F + len(V)]))
        else:
            out["torus_2M"] = torus(1000)
    return out


def damaged(V, F, seed=0, flipped=0.3):
    """A share ``flipped`` of faces re-wound, 2% duplicated (half of them reversed), 1% repeating a vertex."""
    rng = np.random.default_rng(seed)
    m = len(F)
    flip = rng.random(m) < flipped
    G = F.copy()
    G[flip] = G[flip][:, [0, 2, 1]]
    dup = F[rng.integers(0, m, m // 50)]
    dup[::2] = dup[::2, ::-1]
    deg = F[rng.integers(0, m, m // 100)].copy()
    deg[:, 2] = deg[:, 0]
    return V, np.vstack([G, dup, deg])


def soup(V, F):
    return V[F].reshape(-1, 3), np.arange(3 * len(F)).reshape(-1, 3)


# ============================================================================================ quality
def inconsistent_edges(F):
    """Edges shared by exactly two faces that traverse it in the same direction."""
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    fwd = e[:, 0] < e[:, 1]
    key = np.where(fwd, e[:, 0], e[:, 1]).astype(np.int64) * (int(F.max()) + 1) + np.where(fwd, e[:, 1], e[:, 0])
    order = np.argsort(key, kind="stable")
    k, f = key[order], fwd[order]
    _, start, count = np.unique(k, return_index=True, return_counts=True)
    two = start[count == 2]
    return int((f[two] == f[two + 1]).sum())


def wound_like(V, F, ref_normals, ref_tree):
    """Share of the faces (with an area) whose normal points like the nearest undamaged face's."""
    p = V[F]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    ok = np.linalg.norm(n, axis=1) > 0
    _, i = ref_tree.query(p[ok].mean(1))
    return float((np.einsum("ij,ij->i", n[ok], ref_normals[i]) > 0).mean())


# ============================================================================================ compare
def ours(V, F, repeats):
    """lines3d.repair, whole and step by step (each step alone on the same input)."""
    import lines3d

    steps = {"validate (Mesh)": lambda: lines3d.Mesh(V, F),
             "weld": lambda: lines3d.repair((V, F), drop_degenerate=False, drop_duplicates=False, orient=False),
             "drop degenerate + duplicates": lambda: lines3d.repair((V, F), weld=False, orient=False),
             "orient": lambda: lines3d.repair((V, F), weld=False, drop_degenerate=False, drop_duplicates=False)}
    times = {k: median_time(fn, repeats)[0] for k, fn in steps.items()}
    total, (mesh, report) = median_time(lambda: lines3d.repair((V, F)), repeats)
    times["total"] = total
    return times, np.asarray(mesh.faces), np.asarray(mesh.vertices), report


PML_STEPS = [("weld (remove duplicate vertices)", "meshing_remove_duplicate_vertices", {}),
             ("drop null faces", "meshing_remove_null_faces", {}),
             ("drop duplicate faces", "meshing_remove_duplicate_faces", {}),
             ("orient (re-orient coherently)", "meshing_re_orient_faces_coherently", {})]


def pymeshlab_run(V, F, repeats):
    """pymeshlab's filters in lines3d's order; per-step medians, conversion apart; plus the two
    filters lines3d has no counterpart for, timed alone on the same input."""
    import pymeshlab

    def convert_in():
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=V, face_matrix=F.astype(np.int32)))
        return ms

    step_times = {name: [] for name, _, _ in PML_STEPS}
    conv_in, conv_out, errors = [], [], {}
    out = None
    for _ in range(repeats):
        t = time.perf_counter()
        ms = convert_in()
        conv_in.append(time.perf_counter() - t)
        for name, filt, kw in PML_STEPS:
            t = time.perf_counter()
            try:
                getattr(ms, filt)(**kw)
            except Exception as exc:  # pymeshlab raises PyMeshLabException on e.g. non-manifold input
                errors[name] = " ".join(str(exc).split())[:80]
            step_times[name].append(time.perf_counter() - t)
        t = time.perf_counter()
        m = ms.current_mesh()
        out = (np.array(m.vertex_matrix()), np.array(m.face_matrix(), np.int64))
        conv_out.append(time.perf_counter() - t)
    times = {k: statistics.median(v) for k, v in step_times.items()}
    times["numpy -> pymeshlab"] = statistics.median(conv_in)
    times["pymeshlab -> numpy"] = statistics.median(conv_out)
    times["total"] = sum(times.values())
    extra = {}
    diag = float(np.linalg.norm(V.max(0) - V.min(0)))
    for name, filt, kw in [("merge close vertices (1e-6 diag)", "meshing_merge_close_vertices",
                            {"threshold": pymeshlab.PureValue(1e-6 * diag)}),
                           ("repair non-manifold edges", "meshing_repair_non_manifold_edges", {})]:
        ms = convert_in()
        t = time.perf_counter()
        try:
            getattr(ms, filt)(**kw)
        except Exception as exc:
            errors[name] = " ".join(str(exc).split())[:80]
        extra[name] = time.perf_counter() - t
    return times, out, extra, errors


def compare(args):
    from scipy.spatial import cKDTree

    try:
        import pymeshlab  # noqa: F401
        have_pml = True
    except ImportError:
        have_pml = False
        print("pymeshlab is not installed (pip install pymeshlab): timing lines3d alone")
    if have_pml:
        r = subprocess.run([sys.executable, "-c", "import time; t = time.perf_counter(); import pymeshlab; "
                            "print(time.perf_counter() - t)"], capture_output=True, text=True)
        print(f"`import pymeshlab` in a fresh interpreter: {float(r.stdout):.2f} s")
    results, rows, quality, extras = [], [], [], []
    for name, (V0, F0) in meshes(args.quick).items():
        ref_p = V0[F0]
        ref_n = np.cross(ref_p[:, 1] - ref_p[:, 0], ref_p[:, 2] - ref_p[:, 0])
        ref_tree = cKDTree(ref_p.mean(1))
        cases = {"as read": (V0, F0), "soup": soup(V0, F0), "damaged": damaged(V0, F0),
                 "damaged, 70% inward": damaged(V0, F0, flipped=0.7)}
        for case, (V, F) in cases.items():
            repeats = 1 if len(F) > 1_500_000 else args.repeats
            t_ours, F_ours, V_ours, report = ours(V, F, repeats)
            row = {"mesh": name, "case": case, "faces": len(F), "ours": t_ours}
            q = [name, case, f"{len(F):,}", f"{len(F_ours):,}", inconsistent_edges(F_ours),
                 f"{wound_like(V_ours, F_ours, ref_n, ref_tree):.4f}"]
            if have_pml:
                t_pml, (V_p, F_p), extra, errors = pymeshlab_run(V, F, repeats)
                row.update(pymeshlab=t_pml, pymeshlab_extra=extra, pymeshlab_errors=errors)
                q += [f"{len(F_p):,}", inconsistent_edges(F_p), f"{wound_like(V_p, F_p, ref_n, ref_tree):.4f}"]
                extras.append([name, case] + [fmt(v, 3) for v in extra.values()] + ["; ".join(
                    f"{k}: {v}" for k, v in errors.items()) or "-"])
            results.append(row)
            quality.append(q)
            p = row.get("pymeshlab", {})
            rows.append([name, case, f"{len(F):,}", fmt(t_ours["validate (Mesh)"], 3), fmt(t_ours["weld"], 3),
                         fmt(t_ours["drop degenerate + duplicates"], 3), fmt(t_ours["orient"], 3),
                         fmt(t_ours["total"], 3)]
                        + ([fmt(p["weld (remove duplicate vertices)"], 3),
                            fmt(p["drop null faces"] + p["drop duplicate faces"], 3),
                            fmt(p["orient (re-orient coherently)"], 3),
                            fmt(p["numpy -> pymeshlab"] + p["pymeshlab -> numpy"], 3), fmt(p["total"], 3),
                            f"{p['total'] / t_ours['total']:.1f}x"] if p else []))
            print(f"  {name} / {case}: ours {t_ours['total']:.3f} s"
                  + (f", pymeshlab {p['total']:.3f} s" if p else ""), file=sys.stderr)
    head = ["mesh", "case", "faces", "ours: validate", "weld", "drop degen.+dup.", "orient", "ours total"]
    if have_pml:
        head += ["pml: weld", "drop null+dup.", "orient", "conversion", "pml total", "pml / ours"]
    table("Repair time, seconds (median of %d; 1 above 1.5M faces)" % args.repeats, head, rows,
          "Our steps are each timed alone on the same input (each includes the validation and the "
          "topology it needs), so they add up to more than the total. pymeshlab's run in sequence, as a "
          "pipeline would; its total includes the numpy <-> pymeshlab conversion.")
    qhead = ["mesh", "case", "faces in", "ours: faces", "inconsistent edges", "wound like original"]
    if have_pml:
        qhead += ["pml: faces", "inconsistent edges", "wound like original"]
    table("What the repair leaves", qhead, quality,
          "'Wound like original': share of faces whose normal agrees with the nearest undamaged face's "
          "(1 = every face outward, as in the file; 0.5 = random).")
    if have_pml:
        table("pymeshlab filters lines3d has no counterpart for, seconds (one run, on the same input)",
              ["mesh", "case", "merge close vertices (1e-6 diag)", "repair non-manifold edges", "errors"], extras)
    return results


# ============================================================================================ scaling
def scaling_child(sizes, repeats):
    """All sizes in one fresh process, interleaved (size after size, ``repeats`` rounds), so that
    load on the machine hits every size alike: JSON {stage: {label: [seconds per round]}}."""
    import lines3d

    data, times = {}, {}
    for label, nu in sizes.items():
        V, F = torus(nu)
        path = CACHE / f"torus_{nu}.ply"
        if not path.exists():
            import trimesh

            path.parent.mkdir(parents=True, exist_ok=True)
            trimesh.Trimesh(V, F, process=False).export(path)
        data[label] = (V, F, path, damaged(V, F), soup(V, F))
    kinds = ["contours", "creases", "boundaries"]

    def first_view(V, F):
        mesh = lines3d.Mesh(V, F)  # a new mesh: nothing cached
        d = lines3d.extract(mesh, lines3d.Camera.fit(mesh, direction=(0.3, 0.8, 0.5)), lines=kinds)
        assert len(d.polylines("contours")) >= 2 and d.polylines("boundaries") == []
        return mesh

    stages = {"load (read, validate, repair)": lambda V, F, p, d, s: lines3d.load(p),
              "repair damaged": lambda V, F, p, d, s: lines3d.repair(d),
              "repair soup": lambda V, F, p, d, s: lines3d.repair(s),
              "extract, 1st view (with precompute)": lambda V, F, p, d, s: first_view(V, F)}
    def timed(stage, label, fn, *a):
        """Run fn(*a), recording (wall seconds, CPU seconds of all this process's threads)."""
        t, c = time.perf_counter(), time.process_time()
        out = fn(*a)
        times.setdefault(stage, {}).setdefault(label, []).append((time.perf_counter() - t, time.process_time() - c))
        return out

    meshes_ = {}
    for rnd in range(repeats):
        for stage, fn in stages.items():
            for label in sizes:
                out = timed(stage, label, fn, *data[label])
                if stage.startswith("extract"):
                    meshes_[label] = out
    view = lambda m: lines3d.extract(m, lines3d.Camera.fit(m, direction=(0.45, 0.35, 1.0)), lines=kinds)
    for rnd in range(repeats):
        for label in sizes:
            timed("extract, another view", label, view, meshes_[label])
    print(json.dumps({"faces": {label: len(data[label][1]) for label in sizes}, "times": times}))


def scaling(args):
    sizes = QUICK_SCALING_NU if args.quick else SCALING_NU
    r = subprocess.run([sys.executable, __file__, "_scaling_child", json.dumps(sizes), str(args.repeats)],
                       capture_output=True, text=True, timeout=7200)
    if r.returncode:
        print(f"scaling child failed: {r.stderr[-600:]}")
        return {}
    res = json.loads(r.stdout.strip().splitlines()[-1])
    faces, labels = res["faces"], list(sizes)
    lo, hi = labels[0], labels[-1]
    n = faces[hi] / faces[lo]
    for k, clock in enumerate(["wall", "CPU (all threads)"]):
        rows = []
        for stage, per in res["times"].items():
            med = [statistics.median(x[k] for x in per[l]) for l in labels]
            ratios = [b[k] / a[k] for a, b in zip(per[lo], per[hi])]  # the same round: the same machine load
            logn = np.log([faces[l] for l in labels])
            slope = np.polyfit(logn, np.log(med), 1)[0]
            slope_min = np.polyfit(logn, np.log([min(x[k] for x in per[l]) for l in labels]), 1)[0]
            rows.append([stage] + [fmt(t, 2) for t in med]
                        + [f"{statistics.median(ratios):.2f}x ({min(ratios):.2f}-{max(ratios):.2f})",
                           f"{slope:.2f} ({slope_min:.2f})"])
        table(f"Scaling: {clock} seconds per stage (median of {args.repeats} interleaved rounds)",
              ["stage"] + [f"{l} ({faces[l]:,} faces)" for l in labels]
              + [f"{hi} / {lo}, same round ({n:.0f}x faces: linear {n:.0f}x, quadratic {n * n:.0f}x)",
                 "log-log slope (from minima)"], rows)
    print("\nA torus (2 nu^2 faces; binary PLY for load). One process runs every size in turn, round after round, "
          "so the ratios compare runs made under the same machine load; CPU time (time.process_time) is far less "
          "sensitive to other jobs on the machine than wall time. The slope is the least-squares fit of "
          "log(median time) against log(faces): 1 is linear, 2 quadratic.")
    return res


# ============================================================================================ main
def machine():
    import numba
    import trimesh

    import lines3d

    try:
        import pymeshlab  # noqa: F401
        from importlib.metadata import version
        pml = version("pymeshlab")
    except ImportError:
        pml = "not installed"
    rev = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True,
                         text=True).stdout.strip()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; {os.cpu_count()} cores, load {load:.1f}; "
          f"Python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, trimesh "
          f"{trimesh.__version__}, pymeshlab {pml}, lines3d {lines3d.__version__} git {rev}")


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "_scaling_child":
        return scaling_child(json.loads(sys.argv[2]), int(sys.argv[3]))
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("what", choices=["compare", "scaling", "all"])
    p.add_argument("--quick", action="store_true", help="small meshes only (a smoke run, under a minute)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--json", help="write the raw numbers here")
    args = p.parse_args()
    machine()
    out = {}
    if args.what in ("compare", "all"):
        out["compare"] = compare(args)
    if args.what in ("scaling", "all"):
        out["scaling"] = scaling(args)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=float))


if __name__ == "__main__":
    main()
