"""Make docs/examples.png, the picture in the README, from the built-in procedural meshes.

    python examples/readme_figure.py
"""
import io
import os

from PIL import Image

import lines3d
from lines3d.png import render_png

HERE = os.path.dirname(os.path.abspath(__file__))
KINDS = ["contours", "suggestive_contours", "creases", "boundaries"]
VIEWS = {"vase": (0.45, 0.35, 1.0), "bolt": (0.6, 0.5, 1.0), "torus": (0.2, 0.8, 1.0)}


def main(out=os.path.join(HERE, "..", "docs", "examples.png")):
    tiles = []
    for name, direction in VIEWS.items():
        mesh = lines3d.examples.mesh(name)
        cam = lines3d.Camera.fit(mesh, direction=direction, width=400, height=400)
        drawing = lines3d.extract(mesh, cam, lines=KINDS)
        tiles.append(Image.open(io.BytesIO(render_png(drawing))))
    sheet = Image.new("RGB", (400 * len(tiles), 400), "white")
    for i, tile in enumerate(tiles):
        sheet.paste(tile, (400 * i, 0))
    sheet.save(os.path.normpath(out))
    print("wrote", os.path.normpath(out))


if __name__ == "__main__":
    main()
