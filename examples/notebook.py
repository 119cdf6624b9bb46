# %% [markdown]
# # lines3d in a notebook
#
# Open this file in Jupyter (jupytext), VS Code or Spyder: each `# %%` is a cell. Run as a script it
# writes its outputs to the current folder. A `Drawing` displays itself inline (`_repr_svg_`).

# %%
import json

import numpy as np

import lines3d
import lines3d.style

mesh = lines3d.examples.mesh("bolt")  # or lines3d.load("part.obj"), or a trimesh.Trimesh / Scene
cam = lines3d.Camera.fit(mesh, direction=(0.6, 0.4, 1.0), width=640, height=480)
drawing = lines3d.extract(mesh, cam, lines=["contours", "creases", "boundaries"])
drawing  # shown inline as SVG: the default style on a page of the image's size

# %% [markdown]
# ## Styles and pages
# Presets: `default`, `plotter` (one black 0.3 mm pen), `illustration` (width by strength and depth,
# tapered ends), `debug` (one colour per kind). A style can also be a dict or a .toml/.json file.

# %%
from IPython.display import SVG, Image, display  # noqa: E402  (a notebook imports where it needs)

display(SVG(drawing.svg(style="illustration", hidden=True)))
style = {"preset": "plotter", "kinds": {"creases": {"color": "#1b3b6f", "width": "0.2mm"}}}
a5 = lines3d.style.get_page("A5", orientation="landscape", margin="15mm")  # or just page="A5" (10 mm margins)
display(SVG(drawing.svg(style=style, page=a5)))

# %% [markdown]
# ## Plotter-ready strokes
# `drawing.strokes()` is what every writer draws: clipped, de-duplicated across kinds, merged, simplified
# and ordered to cut pen-up travel. `lines3d.plot.stats` gives the figures a plotter cares about.

# %%
from lines3d.plot import stats  # noqa: E402

for merge_kinds in (False, True):
    s = stats(drawing.strokes(merge_kinds=merge_kinds))
    print(f"merge_kinds={merge_kinds}: {s['strokes']} strokes, {s['mean_points']:.1f} points each, "
          f"pen-up travel / drawn length {s['travel_ratio']:.2f}")

# %% [markdown]
# ## Other outputs
# A PNG preview of exactly what the SVG draws, and JSON strokes (pixels and world coordinates) for your
# own tools. `save()` picks the format from the extension and writes atomically.

# %%
display(Image(drawing.png(style="debug", hidden=True)))
doc = json.loads(drawing.json())
contour = doc["layers"][0]["strokes"][0]
print(doc["layers"][0]["kind"], len(contour["pixels"]), "points; first in world coordinates:",
      np.round(contour["world"][0], 3))
for ext in ("svg", "png", "json"):
    drawing.save(f"bolt.{ext}", style="plotter")
