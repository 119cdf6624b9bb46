"""PNG preview: the drawing rasterized with Pillow (4x supersampled, then downsampled)."""
from __future__ import annotations

import io

import numpy as np

from .errors import OptionError


def render_png(drawing, hidden=False, scale=1.0, supersample=4) -> bytes:
    """PNG bytes of a Drawing, ``scale`` times the camera's pixel size, on white."""
    try:
        from PIL import Image, ImageDraw
    except ImportError:
        raise OptionError("PNG output needs Pillow: pip install pillow (or lines3d[png])") from None
    from .svg import STYLE, _FALLBACK

    cam = drawing.camera
    k = scale * supersample
    W, H = int(round(cam.width * scale)), int(round(cam.height * scale))
    img = Image.new("RGB", (W * supersample, H * supersample), "white")
    pen = ImageDraw.Draw(img)
    passes = ([(kind, True) for kind in drawing.kinds] if hidden else []) + [(kind, False) for kind in drawing.kinds]
    for kind, is_hidden in passes:
        P = drawing.lines(kind, hidden=is_hidden)
        if not len(P):
            continue
        colour, width = STYLE.get(kind, _FALLBACK)
        rgb = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)], float)
        xy = cam.project(P.points) * k
        strength = P.attrs.get("strength")
        for i in range(len(P)):
            a, b = P.offsets[i], P.offsets[i + 1]
            alpha = 0.3 if is_hidden else float(np.clip(np.mean(strength[a:b]), 0.05, 1)) if strength is not None else 1.0
            c = tuple(int(round(255 - alpha * (255 - v))) for v in rgb)
            w = max(1, int(round(width * k * (0.6 if is_hidden else 1))))
            pen.line([tuple(p) for p in xy[a:b]], fill=c, width=w, joint="curve")
    img = img.resize((W, H), Image.LANCZOS)
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=False)
    return buf.getvalue()
