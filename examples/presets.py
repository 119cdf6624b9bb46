"""Render shared meshes in each style preset, to SVG and PNG, and a contact sheet for the README.

    python examples/presets.py [OUT_DIR]

For every mesh in MESHES and every preset (default, plotter, illustration, debug) this writes
OUT_DIR/<mesh>-<preset>.svg and .png (default OUT_DIR: examples/presets/out, not committed), through
the same calls a user makes (``Drawing.to_svg`` / ``Drawing.to_png``), and prints each file's stroke
statistics. It then writes examples/presets/presets.png: one row per mesh, one column per preset.
The meshes are not part of the project: without ../shared/meshes the script says so and stops.
"""
import io
import os
import sys

from PIL import Image, ImageDraw

import lines3d
import lines3d.style
from lines3d.plot import stats

HERE = os.path.dirname(os.path.abspath(__file__))
MESHES_DIR = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "meshes"))
#: mesh -> direction toward the eye
MESHES = {"stanford-bunny.obj": (0.45, 0.35, 1.0), "fandisk.obj": (0.7, 0.5, 1.0),
          "rocker-arm.obj": (0.3, 0.4, 1.0)}
PRESETS = ["default", "plotter", "illustration", "debug"]
KINDS = ["contours", "suggestive_contours", "creases", "boundaries"]
W, H = 400, 300  # the camera's image, px; the sheet shows each drawing at this size
PAGE = f"{W}x{H}px"  # a page of the image's size: each drawing is fitted and centred inside a margin


def main(out_dir):
    if not os.path.isdir(MESHES_DIR):
        sys.exit(f"no shared meshes at {MESHES_DIR}: nothing to render")
    os.makedirs(out_dir, exist_ok=True)
    label_h = 18
    sheet = Image.new("RGB", (W * len(PRESETS), label_h + H * len(MESHES)), "white")
    pen = ImageDraw.Draw(sheet)
    for c, preset in enumerate(PRESETS):
        pen.text((c * W + 6, 3), preset, fill="black")
    for r, (name, direction) in enumerate(MESHES.items()):
        mesh = lines3d.load(os.path.join(MESHES_DIR, name))
        cam = lines3d.Camera.fit(mesh, direction=direction, width=W, height=H)
        drawing = lines3d.extract(mesh, cam, lines=KINDS)
        stem = os.path.splitext(name)[0]
        for c, preset in enumerate(PRESETS):
            hidden = preset == "debug"  # the debug preset also shows the hidden lines
            base = os.path.join(out_dir, f"{stem}-{preset}")
            page = lines3d.style.get_page(PAGE, margin="8px")
            drawing.to_svg(base + ".svg", style=preset, page=page, hidden=hidden, title=f"{stem}, {preset} preset")
            drawing.to_png(base + ".png", style=preset, page=page, hidden=hidden)
            sheet.paste(Image.open(base + ".png"), (c * W, label_h + r * H))
            st = stats(drawing.strokes(style=preset, hidden=hidden))
            print(f"{stem:15s} {preset:13s} {st['strokes']:4d} strokes, {st['mean_points']:5.1f} points/stroke, "
                  f"travel/drawn {st['travel_ratio']:.3f} -> {os.path.relpath(base)}.svg/.png")
        pen.text((6, label_h + r * H + H - 16), stem, fill="#555555")
    path = os.path.join(HERE, "presets", "presets.png")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    buf = io.BytesIO()
    sheet.convert("P", palette=Image.ADAPTIVE, colors=48).save(buf, format="PNG", optimize=True)
    with open(path, "wb") as fh:
        fh.write(buf.getvalue())
    print(f"contact sheet -> {os.path.relpath(path)} ({len(buf.getvalue()) // 1024} KB)")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "presets", "out"))
