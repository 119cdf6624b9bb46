"""SVG writer: one Inkscape layer per line kind, physical size and a px viewBox."""
from __future__ import annotations


import numpy as np

#: Stroke colour and width (px) per kind; kinds not listed use ``_FALLBACK``.
STYLE = {
    "contours": ("#000000", 1.6),
    "creases": ("#1a1a1a", 1.0),
    "boundaries": ("#000000", 1.3),
    "suggestive_contours": ("#333333", 1.0),
    "ridges": ("#8c1c13", 0.8),
    "valleys": ("#1b3b6f", 0.8),
    "apparent_ridges": ("#2b2b2b", 0.9),
}
_FALLBACK = ("#000000", 1.0)
PX_PER_MM = 96 / 25.4


def _num(x):
    s = f"{x:.2f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def render(drawing, hidden=False, title=None) -> str:
    """SVG text of a Drawing.

    Parameters
    ----------
    drawing : Drawing
    hidden : bool
        Add the hidden pieces, one dashed, light layer per kind (drawn below the visible ones).
    title : str, optional
        Document title.

    The root has physical ``width``/``height`` in mm (96 px per inch) and a
    ``viewBox`` in pixels. Layers are Inkscape layers (``inkscape:groupmode="layer"``)
    labelled by kind, with ``fill="none"``. Coordinates are rounded to 0.01 px and
    there is no timestamp, so the same drawing gives the same bytes.
    """
    import svgwrite
    from svgwrite.extensions import Inkscape

    cam = drawing.camera
    W, H = cam.width, cam.height
    doc = svgwrite.Drawing(size=(f"{_num(W / PX_PER_MM)}mm", f"{_num(H / PX_PER_MM)}mm"),
                           viewBox=f"0 0 {W} {H}", profile="full", debug=False)
    inkscape = Inkscape(doc)
    if title:
        doc.set_desc(title=str(title))
    order = list(drawing.kinds)
    passes = ([(k, True) for k in order] if hidden else []) + [(k, False) for k in order]
    for kind, is_hidden in passes:
        P = drawing.lines(kind, hidden=is_hidden)
        colour, width = STYLE.get(kind, _FALLBACK)
        layer = inkscape.layer(label=f"{kind} (hidden)" if is_hidden else kind,
                               id=f"layer-{kind}-hidden" if is_hidden else f"layer-{kind}",
                               fill="none", stroke=colour, stroke_width=_num(width * (0.6 if is_hidden else 1)),
                               stroke_linecap="round", stroke_linejoin="round")
        if is_hidden:
            layer.update({"stroke-dasharray": "4,3", "stroke-opacity": "0.35"})
        doc.add(layer)
        if not len(P):
            continue
        xy = np.round(cam.project(P.points), 2) + 0.0  # + 0.0 turns -0.0 into 0.0
        strength = P.attrs.get("strength")
        for i in range(len(P)):
            a, b = P.offsets[i], P.offsets[i + 1]
            pts = xy[a:b - 1] if P.closed[i] else xy[a:b]
            el = (doc.polygon if P.closed[i] else doc.polyline)(points=pts.tolist())
            if strength is not None and not is_hidden:
                s = float(np.mean(strength[a:b]))
                if s < 0.995:
                    el["stroke-opacity"] = _num(max(s, 0.05))
            layer.add(el)
    return doc.tostring() + "\n"
