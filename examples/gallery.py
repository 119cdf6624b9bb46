"""Render the real meshes of ../shared/meshes with each line class to examples/gallery/*.png.

    python examples/gallery.py [NAME ...]

Each PNG is a 2x2 sheet: contours + creases + boundaries; + suggestive contours; + ridges (red) and
valleys (blue); + apparent ridges. The script prints, per class, the number of strokes and how many
of them are shorter than 2 px (specks). The meshes are not part of the project: without
../shared/meshes the script says so and stops.
"""
import io
import os
import sys

from PIL import Image

import lines3d
from lines3d.png import render_png

HERE = os.path.dirname(os.path.abspath(__file__))
MESHES = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "meshes"))
#: mesh -> (direction toward the eye, up)
VIEWS = {
    "stanford-bunny.obj": ((0.45, 0.35, 1.0), (0, 1, 0)),
    "armadillo.obj": ((0.3, 0.2, -1.0), (0, 1, 0)),
    "igea.ply": ((0.5, 0.2, 1.0), (0, 1, 0)),
    "fandisk.obj": ((0.7, 0.5, 1.0), (0, 1, 0)),
    "rocker-arm.obj": ((0.3, 0.4, 1.0), (0, 1, 0)),
    "camelhead.off": ((1.0, 0.3, 0.3), (0, 1, 0)),
    "lionstatue.obj": ((1.0, 0.3, 0.2), (0, 1, 0)),
}
SHEETS = [["contours", "creases", "boundaries"], ["contours", "suggestive_contours"],
          ["contours", "ridges", "valleys"], ["contours", "apparent_ridges"]]
TILE = 450


def render(name, out_dir):
    direction, up = VIEWS[name]
    mesh = lines3d.load(os.path.join(MESHES, name))
    cam = lines3d.Camera.fit(mesh, direction=direction, up=up, width=TILE, height=TILE)
    sheet = Image.new("RGB", (2 * TILE, 2 * TILE), "white")
    report = []
    for i, kinds in enumerate(SHEETS):
        drawing = lines3d.extract(mesh, cam, lines=kinds)
        sheet.paste(Image.open(io.BytesIO(render_png(drawing))), (TILE * (i % 2), TILE * (i // 2)))
        for kind in kinds[1:] if i else kinds:
            P = drawing.lines(kind)
            short = int((P.lengths(cam.project(P.points)) < 2).sum()) if len(P) else 0
            report.append(f"{kind} {len(P)} strokes ({short} < 2 px)")
    path = os.path.join(out_dir, os.path.splitext(name)[0] + ".png")
    sheet.save(path)
    print(f"{name} ({len(mesh.faces)} faces) -> {os.path.relpath(path)}: " + "; ".join(report))


def main(names):
    if not os.path.isdir(MESHES):
        sys.exit(f"no shared meshes at {MESHES}: nothing to render")
    out_dir = os.path.join(HERE, "gallery")
    os.makedirs(out_dir, exist_ok=True)
    for name in names or VIEWS:
        render(name, out_dir)


if __name__ == "__main__":
    main(sys.argv[1:])
