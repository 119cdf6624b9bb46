"""SVG writer: one Inkscape layer per line kind, physical size and a px viewBox."""
from __future__ import annotations

import re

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

#: Perspective: points nearer than this fraction of the farthest drawn depth are cut off (the
#: eye plane itself projects to infinity, and points behind the eye would appear mirrored).
NEAR_FRACTION = 1e-6
#: Lines are clipped to the image grown by this many image sizes on every side: what lies
#: beyond is invisible in any viewer, and a point close to the eye plane projects far away.
CLIP_MARGIN = 1.0

# characters XML 1.0 cannot hold at all (not even escaped)
_NOT_XML = re.compile("[^\t\n\r\u0020-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def _num(x):
    s = f"{x:.2f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def xml_text(value) -> str:
    """``str(value)`` without the characters XML 1.0 cannot represent (control codes, lone
    surrogates); ``<``, ``&`` and quotes are left to the serializer, which escapes them."""
    return _NOT_XML.sub("\ufffd", str(value))


def _xml_id(value) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", str(value))


def screen_pieces(camera, P):
    """The drawable 2-D pieces of Polylines ``P``: clipped to the near plane and to the image
    grown by ``CLIP_MARGIN``, with non-finite points dropped.

    Returns ``(xy (N, 2) float pixels, offsets (p + 1,) int, source (p,) int polyline of P,
    closed (p,) bool, strength_sum (p,) float, strength_count (p,) int)``. A polyline that needs
    no clipping is returned whole with its own points; a clipped one may fall into several
    pieces (never closed). ``strength_sum / strength_count`` is the mean ``strength`` of the
    original points each piece covers (count 0 when P has no strength).
    """
    n = len(P.points)
    empty = (np.zeros((0, 2)), np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(0, bool),
             np.zeros(0), np.zeros(0, np.int64))
    if n < 2 or not len(P):
        return empty
    view = camera.to_view(P.points)
    poly = np.repeat(np.arange(len(P)), np.diff(P.offsets))
    j = np.flatnonzero(poly[1:] == poly[:-1])  # segment j joins points j and j + 1
    if not len(j):
        return empty
    p0, p1 = view[j], view[j + 1]
    ok = np.isfinite(p0).all(axis=1) & np.isfinite(p1).all(axis=1)
    t0, t1 = np.zeros(len(j)), np.ones(len(j))
    with np.errstate(all="ignore"):
        if camera.perspective:
            zs = view[np.isfinite(view).all(axis=1), 2]
            far = zs.max() if len(zs) else 0.0
            if not far > 0:
                return empty
            near = NEAR_FRACTION * far
            z0, z1 = p0[:, 2], p1[:, 2]
            ok &= (z0 >= near) | (z1 >= near)
            t = (near - z0) / (z1 - z0)
            t0 = np.where(z0 < near, t, 0.0)
            t1 = np.where(z1 < near, t, 1.0)
            a = np.where((z0 < near)[:, None], p0 + t0[:, None] * (p1 - p0), p0)
            b = np.where((z1 < near)[:, None], p0 + t1[:, None] * (p1 - p0), p1)
            a[:, 2] = np.where(z0 < near, near, a[:, 2])  # exactly on the plane, never behind it
            b[:, 2] = np.where(z1 < near, near, b[:, 2])
        else:
            a, b = p0, p1
        A, B = camera.view_to_pixels(a), camera.view_to_pixels(b)
        ok &= np.isfinite(A).all(axis=1) & np.isfinite(B).all(axis=1)
        # Liang-Barsky against the grown image, in screen space (lines stay lines there)
        W, H = camera.width, camera.height
        mx, my = CLIP_MARGIN * W, CLIP_MARGIN * H
        s0, s1 = np.zeros(len(j)), np.ones(len(j))
        d = B - A
        for axis, lo, hi in ((0, -mx, W + mx), (1, -my, H + my)):
            for q, r in ((A[:, axis] - lo, d[:, axis]), (hi - A[:, axis], -d[:, axis])):
                # the part with q + s * r >= 0 is inside this side
                par = r == 0
                ok &= ~(par & (q < 0))
                s = -q / np.where(par, 1.0, r)
                enter = ~par & (r > 0)
                leave = ~par & (r < 0)
                s0 = np.where(enter, np.maximum(s0, s), s0)
                s1 = np.where(leave, np.minimum(s1, s), s1)
        ok &= s0 < s1
    cut_start = (t0 > 0) | (s0 > 0)
    cut_end = (t1 < 1) | (s1 < 1)
    S = np.where((s0 > 0)[:, None], A + s0[:, None] * d, A)
    E = np.where((s1 < 1)[:, None], A + s1[:, None] * d, B)
    k = np.flatnonzero(ok)
    if not len(k):
        return empty
    j, S, E, cut_start, cut_end = j[k], S[k], E[k], cut_start[k], cut_end[k]
    prev_joined = np.r_[False, (j[1:] == j[:-1] + 1) & ~cut_end[:-1] & ~cut_start[1:]]
    new = ~prev_joined
    piece = np.cumsum(new) - 1
    count = 1 + new  # a piece's first segment emits its start and end, the others their end
    xy = np.empty((int(count.sum()), 2))
    at = np.cumsum(count) - count
    xy[at[new]] = S[new]
    xy[at + count - 1] = E
    first_seg = np.flatnonzero(new)
    offsets = np.append(at[first_seg], len(xy)).astype(np.int64)
    source = poly[j[first_seg]]
    segs_per_piece = np.diff(np.append(first_seg, len(j)))
    whole = (segs_per_piece == np.diff(P.offsets)[source] - 1) & ~cut_start[first_seg] \
        & ~cut_end[np.append(first_seg[1:], len(j)) - 1]
    closed = P.closed[source] & whole
    strength = P.attrs.get("strength")
    if strength is None:
        return xy, offsets, source, closed, np.zeros(len(source)), np.zeros(len(source), np.int64)
    # mean strength over the original points a piece spans: j[first] .. j[last] + 1
    csum = np.r_[0.0, np.cumsum(strength)]
    lo = j[first_seg]
    hi = j[np.append(first_seg[1:], len(j)) - 1] + 2
    return xy, offsets, source, closed, csum[hi] - csum[lo], hi - lo


def render(drawing, hidden=False, title=None) -> str:
    """SVG text of a Drawing.

    Parameters
    ----------
    drawing : Drawing
    hidden : bool
        Add the hidden pieces, one dashed, light layer per kind (drawn below the visible ones).
    title : str, optional
        Document title. Any text is safe: it is escaped, and characters XML cannot hold
        (control codes) become U+FFFD.

    The root has physical ``width``/``height`` in mm (96 px per inch) and a
    ``viewBox`` in pixels. Layers are Inkscape layers (``inkscape:groupmode="layer"``)
    labelled by kind, with ``fill="none"``. Coordinates are rounded to 0.01 px and
    there is no timestamp, so the same drawing gives the same bytes. Lines are clipped
    to the near plane (nothing behind the eye is drawn, nothing projects to infinity) and
    to the image grown by ``CLIP_MARGIN``; non-finite points are never written.
    """
    import svgwrite
    from svgwrite.extensions import Inkscape

    cam = drawing.camera
    W, H = cam.width, cam.height
    doc = svgwrite.Drawing(size=(f"{_num(W / PX_PER_MM)}mm", f"{_num(H / PX_PER_MM)}mm"),
                           viewBox=f"0 0 {W} {H}", profile="full", debug=False)
    inkscape = Inkscape(doc)
    if title:
        doc.set_desc(title=xml_text(title))
    order = list(drawing.kinds)
    passes = ([(k, True) for k in order] if hidden else []) + [(k, False) for k in order]
    for kind, is_hidden in passes:
        P = drawing.lines(kind, hidden=is_hidden)
        colour, width = STYLE.get(kind, _FALLBACK)
        label = xml_text(f"{kind} (hidden)" if is_hidden else kind)
        layer = inkscape.layer(label=label, id=_xml_id(f"layer-{kind}-hidden" if is_hidden else f"layer-{kind}"),
                               fill="none", stroke=colour, stroke_width=_num(width * (0.6 if is_hidden else 1)),
                               stroke_linecap="round", stroke_linejoin="round")
        if is_hidden:
            layer.update({"stroke-dasharray": "4,3", "stroke-opacity": "0.35"})
        doc.add(layer)
        xy, offsets, _, closed, ssum, scount = screen_pieces(cam, P)
        if not len(closed):
            continue
        xy = np.round(xy, 2) + 0.0  # + 0.0 turns -0.0 into 0.0
        for i in range(len(closed)):
            a, b = offsets[i], offsets[i + 1]
            pts = xy[a:b - 1] if closed[i] else xy[a:b]
            el = (doc.polygon if closed[i] else doc.polyline)(points=pts.tolist())
            if scount[i] and not is_hidden:
                s = float(ssum[i] / scount[i])
                if s < 0.995:
                    el["stroke-opacity"] = _num(max(s, 0.05))
            layer.add(el)
    return doc.tostring() + "\n"
