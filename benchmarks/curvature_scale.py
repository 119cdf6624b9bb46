"""Curvature lines at the drawing's scale: what the default smoothing keeps of the strong lines.

    python benchmarks/curvature_scale.py [--meshes NAMES] [--smoothing VALUES] [--kinds KINDS]

For each clean scan in ../shared/meshes, seen by the CLI's default camera (800x600,
``Camera.fit`` from the CLI's default direction), each curvature kind is drawn at smoothing 0
(the reference: the surface's own lines) and at each smoothing of ``--smoothing`` (default:
``auto`` and the old fixed default 2.0). The *strong* lines are the visible reference lines whose
per-point strength is in the top quartile. Figures, per mesh, kind and smoothing:

- recall: the share of the strong reference length within 2 px of a line drawn at that smoothing;
- precision: the share of the drawn length within 2 px of any reference line;
- strong px: the strong reference length in pixels;
- smoothing: the width used, in mean edge lengths (for ``auto``, the one chosen).

Prints one markdown table.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT.parent / "shared" / "meshes"
CLEAN_SCANS = ("stanford-bunny.obj", "igea.ply", "rocker-arm.obj")
KINDS = ("suggestive_contours", "ridges", "valleys", "apparent_ridges")
TOLERANCE = 2.0  # px
STEP = 0.5       # px between the samples the figures count


def samples(drawing, kind, strong=None):
    """(k, 2) pixel samples every STEP px along the visible lines of ``kind``; with ``strong``
    (a strength), only the parts whose interpolated strength is at least it."""
    out = []
    for P, s in zip(drawing.pixels(kind), drawing.attributes(kind, "strength")):
        if len(P) < 2:
            continue
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        n = np.maximum(np.ceil(seg / STEP).astype(int), 1)
        t = np.concatenate([np.arange(k) / k for k in n])
        i = np.repeat(np.arange(len(seg)), n)
        pts = P[i] + t[:, None] * (P[i + 1] - P[i])
        if strong is not None:
            pts = pts[s[i] + t * (s[i + 1] - s[i]) >= strong]
        out.append(pts)
    return np.concatenate(out) if out else np.zeros((0, 2))


def strong_strength(drawing, kind):
    """The top quartile's lower bound of the per-point strength of the visible lines."""
    s = np.concatenate([a for a in drawing.attributes(kind, "strength")] or [np.zeros(0)])
    return float(np.percentile(s, 75)) if len(s) else np.inf


def near(points, other):
    """(k,) bool: each point is within TOLERANCE px of a point of ``other``."""
    if not len(other):
        return np.zeros(len(points), bool)
    return cKDTree(other).query(points, distance_upper_bound=TOLERANCE)[0] <= TOLERANCE


def scores(reference, drawing, kind):
    """(recall, precision, strong px) of ``drawing`` against ``reference`` for one kind."""
    strong = samples(reference, kind, strong_strength(reference, kind))
    drawn, every = samples(drawing, kind), samples(reference, kind)
    recall = float(near(strong, drawn).mean()) if len(strong) else float("nan")
    precision = float(near(drawn, every).mean()) if len(drawn) else float("nan")
    return recall, precision, STEP * len(strong)


def main(argv=None):
    import lines3d
    from lines3d.cli import DEFAULT_DIRECTION

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--meshes", default=",".join(CLEAN_SCANS))
    p.add_argument("--smoothing", default="auto,2", help="comma-separated smoothing values to score")
    p.add_argument("--kinds", default=",".join(KINDS))
    args = p.parse_args(argv)
    if not MESHES.is_dir():
        sys.exit(f"{MESHES} not found: this benchmark needs ../shared/meshes beside the checkout")
    kinds = args.kinds.split(",")
    values = [v if v == "auto" else float(v) for v in args.smoothing.split(",")]
    print(f"Default CLI view (800x600, direction {DEFAULT_DIRECTION}); strong: top strength quartile at "
          f"smoothing 0; within {TOLERANCE:g} px.")
    print()
    print("| mesh | kind | smoothing | used (h) | recall | precision | strong px |")
    print("|---|---|---|---|---|---|---|")
    for name in args.meshes.split(","):
        mesh = lines3d.load(MESHES / name, cache=False)
        cam = lines3d.Camera.fit(mesh, direction=DEFAULT_DIRECTION, width=800, height=600)
        reference = lines3d.extract(mesh, cam, lines=kinds, smoothing=0.0)
        for value in values:
            drawing = lines3d.extract(mesh, cam, lines=kinds, smoothing=value)
            for kind in kinds:
                r, pr, n = scores(reference, drawing, kind)
                print(f"| {name} | {kind} | {value} | {drawing.options['smoothing']:g} | {r:.2f} | {pr:.2f} "
                      f"| {n:.0f} |", flush=True)


if __name__ == "__main__":
    main()
