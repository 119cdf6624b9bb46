"""PNG preview: exactly what the SVG draws (the same :class:`lines3d.style.Layout`), rasterized with
Pillow on white, supersampled then downsampled.

The image is the page at ``scale`` pixels per page px (96 per inch): the default page (the camera's
image) gives a PNG of the camera's width x height; A4 gives 794 x 1123 at scale 1.
"""
from __future__ import annotations

import io
import math

import numpy as np

from .errors import OptionError


def _rgb(colour):
    from PIL import ImageColor

    return np.array(ImageColor.getrgb(colour)[:3], float)


def png_size(page, scale=1.0):
    """(width, height) in pixels of the PNG of ``page`` at ``scale``: the page rounded up to whole pixels."""
    return (max(1, int(math.ceil(page.width * scale - 1e-9))), max(1, int(math.ceil(page.height * scale - 1e-9))))


def render_layout(lay, scale=1.0, supersample=4) -> bytes:
    """PNG bytes of a :class:`lines3d.style.Layout`, ``scale`` pixels per page px.

    Opacity is drawn as the colour mixed with the white paper; dashed layers are cut into dashes.
    """
    try:
        from PIL import Image, ImageDraw
    except ImportError:
        raise OptionError("PNG output needs Pillow: pip install pillow") from None
    from .plot import Strokes
    from .style import _dash_split

    try:
        scale = float(scale)
    except (TypeError, ValueError):
        raise OptionError(f"PNG scale must be a number, got {scale!r}") from None
    if not 0 < scale <= 16:
        raise OptionError(f"PNG scale must be in (0, 16], got {scale!r}")
    supersample = int(supersample)
    W, H = png_size(lay.page, scale)
    if W * H * supersample ** 2 > 400e6:
        raise OptionError(f"a {W} x {H} PNG is too large to render; lower the scale")
    k = scale * supersample
    img = Image.new("RGB", (W * supersample, H * supersample), "white")
    pen = ImageDraw.Draw(img)
    for L in lay.layers:
        rgb = _rgb(L.line.color)
        items = L.items
        if L.dash and items:
            S = _dash_split(Strokes.from_list([p for p, *_ in items], closed=[c for _, c, *_ in items]), L.dash)
            items = [(p, False, L.line.width, L.line.opacity) for p in S.to_list()]
        for pts, _, width, opacity in items:
            c = tuple(int(round(255 - min(1.0, opacity) * (255 - v))) for v in rgb)
            w = max(1, int(round(width * k)))
            xy = [tuple(p) for p in (np.asarray(pts) * k).tolist()]
            if len(xy) >= 2:
                pen.line(xy, fill=c, width=w, joint="curve")
    img = img.resize((W, H), Image.LANCZOS)
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=False)
    return buf.getvalue()


def render_png(drawing, hidden=None, scale=1.0, **options) -> bytes:
    """PNG bytes of a Drawing: :meth:`lines3d.Drawing.png`."""
    return drawing.png(hidden, scale=scale, **options)
