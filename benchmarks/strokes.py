"""Stroke quality of the default CLI drawing on every mesh in ../shared/meshes.

    python benchmarks/strokes.py [--lines KINDS] [--out DIR] [-- more lines3d draw options]

Draws each mesh (800x600, the CLI's defaults unless options follow ``--``) to JSON with the
installed ``lines3d`` command and scores it with ../shared/tools/stroke_metrics.py, which prints,
over the visible layers: the share of the footprint's outline within 2 px of a stroke
(``silhouette``, goal >= 0.99), the share of strokes shorter than 10 px (``short``, goal <= 0.15),
the share of drawn length within 0.5 px of another stroke of the same layer away from its ends
(``doubled``, goal <= 0.02), and pen-up travel over drawn length (``pen-up``; the bunny's goal is
<= 0.3). Prints one markdown table, a row per mesh. The 1M-face derived mesh is left out (its
drawing takes most of a minute cold; bench.py times it).
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
SKIP = {"igea_loop1_1M.ply"}
EXTENSIONS = {".obj", ".ply", ".off", ".stl", ".glb"}


def _metrics_module():
    path = SHARED / "tools" / "stroke_metrics.py"
    if not path.exists():
        sys.exit(f"{path} not found: this benchmark needs ../shared beside the checkout")
    spec = importlib.util.spec_from_file_location("stroke_metrics", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[:argv.index("--")] if "--" in argv else argv
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--lines", help="--lines for lines3d draw (default: the CLI's)")
    p.add_argument("--out", help="folder for the JSON drawings (default: a temporary one)")
    args = p.parse_args(argv)
    metrics = _metrics_module()
    meshes = sorted(m for m in (SHARED / "meshes").iterdir()
                    if m.suffix.lower() in EXTENSIONS and m.name not in SKIP)
    out = Path(args.out or tempfile.mkdtemp(prefix="lines3d-strokes-"))
    out.mkdir(parents=True, exist_ok=True)
    opts = (["--lines", args.lines] if args.lines else []) + extra
    print(f"`lines3d draw MESH -o MESH.json {' '.join(opts)}`".replace("  ", " "))
    print()
    print("| mesh | strokes | silhouette | short | doubled | pen-up |")
    print("|---|---|---|---|---|---|")
    worst = {"silhouette": 1.0, "short": 0.0, "doubled": 0.0}
    for mesh in meshes:
        target = out / (mesh.name + ".json")
        r = subprocess.run(["lines3d", "draw", str(mesh), "-o", str(target), "--no-progress", *opts],
                           capture_output=True, text=True, env=dict(os.environ))
        if r.returncode:
            print(f"| {mesh.name} | failed: {r.stderr.strip()[-200:]} | | | | |")
            continue
        m = metrics.metrics(str(mesh), str(target))
        worst["silhouette"] = min(worst["silhouette"], m["silhouette"])
        worst["short"] = max(worst["short"], m["short"])
        worst["doubled"] = max(worst["doubled"], m["doubled"])
        print(f"| {mesh.name} | {m['strokes']} | {m['silhouette']:.3f} | {m['short']:.2f} | {m['doubled']:.3f} | "
              f"{m['pen_up']:.2f} |", flush=True)
    print(f"| worst (goal) | | {worst['silhouette']:.3f} (>= 0.99) | {worst['short']:.2f} (<= 0.15) | "
          f"{worst['doubled']:.3f} (<= 0.02) | |")


if __name__ == "__main__":
    main()
