"""Screen-space helpers of the writers: clipping polylines to the view, and XML-safe text.

The SVG writer itself is :func:`lines3d.style.render_svg` (reached from :meth:`Drawing.svg`); this
module keeps what the writers share: :func:`screen_pieces` (near-plane and image clipping, with the
parameters that place every output point on its source polyline) and the XML text helpers.
"""
from __future__ import annotations

import re
from typing import NamedTuple

import numpy as np

#: Perspective: points nearer than this fraction of the farthest drawn depth are cut off (the
#: eye plane itself projects to infinity, and points behind the eye would appear mirrored).
NEAR_FRACTION = 1e-6
#: Lines are clipped to the image grown by this many image sizes on every side: what lies
#: beyond is invisible in any viewer, and a point close to the eye plane projects far away.
CLIP_MARGIN = 1.0

# characters XML 1.0 cannot hold at all (not even escaped)
_NOT_XML = re.compile("[^\t\n\r\u0020-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def xml_text(value) -> str:
    """``str(value)`` without the characters XML 1.0 cannot represent (control codes, lone
    surrogates); ``<``, ``&`` and quotes are left to the serializer, which escapes them."""
    return _NOT_XML.sub("\ufffd", str(value))


def xml_id(value) -> str:
    """``value`` reduced to the characters safe in an XML id (others become ``-``)."""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", str(value)).strip("-")


class ScreenPieces(NamedTuple):
    """Drawable 2-D pieces of Polylines ``P`` (see :func:`screen_pieces`).

    xy : (N, 2) float        pixels, piece after piece
    offsets : (p + 1,) int   piece i is xy[offsets[i]:offsets[i + 1]]
    source : (p,) int        the polyline of P each piece comes from
    closed : (p,) bool       whole loops (a clipped loop is never closed)
    seg : (N,) int, t : (N,) float
        output point k lies on P's segment ``seg[k] -> seg[k] + 1`` at parameter ``t[k]`` in [0, 1],
        measured in world (equally view) space, so any per-point value of P interpolates exactly:
        ``v[seg] + t * (v[seg + 1] - v[seg])``.
    """

    xy: np.ndarray
    offsets: np.ndarray
    source: np.ndarray
    closed: np.ndarray
    seg: np.ndarray
    t: np.ndarray

    def interpolate(self, values):
        """(N, ...) per-point ``values`` of P at the output points."""
        values = np.asarray(values, float)
        if not len(self.seg):
            return values[:0]
        t = self.t.reshape((-1,) + (1,) * (values.ndim - 1))
        nxt = np.minimum(self.seg + 1, len(values) - 1)
        return values[self.seg] + t * (values[nxt] - values[self.seg])


def _empty_pieces():
    return ScreenPieces(np.zeros((0, 2)), np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(0, bool),
                        np.zeros(0, np.int64), np.zeros(0))


def screen_pieces(camera, P) -> ScreenPieces:
    """The drawable 2-D pieces of Polylines ``P``: clipped to the near plane and to the image
    grown by ``CLIP_MARGIN``, with non-finite points dropped.

    A polyline that needs no clipping is returned whole with its own points (``t`` 0 or 1); a
    clipped one may fall into several pieces (never closed). Clipping in screen space is mapped back
    to the segment's world parameter with perspective-correct interpolation (1/depth is linear on
    the screen).
    """
    n = len(P.points)
    if n < 2 or not len(P):
        return _empty_pieces()
    view = camera.to_view(P.points)
    poly = np.repeat(np.arange(len(P)), np.diff(P.offsets))
    j = np.flatnonzero(poly[1:] == poly[:-1])  # segment j joins points j and j + 1
    if not len(j):
        return _empty_pieces()
    p0, p1 = view[j], view[j + 1]
    ok = np.isfinite(p0).all(axis=1) & np.isfinite(p1).all(axis=1)
    t0, t1 = np.zeros(len(j)), np.ones(len(j))
    with np.errstate(all="ignore"):
        if camera.perspective:
            zs = view[np.isfinite(view).all(axis=1), 2]
            far = zs.max() if len(zs) else 0.0
            if not far > 0:
                return _empty_pieces()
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

        def world_t(s):
            """Screen parameter s on A -> B as the segment's world parameter."""
            u = s
            if camera.perspective:
                za, zb = a[:, 2], b[:, 2]
                u = np.where((s > 0) & (s < 1), s * za / (s * za + (1 - s) * zb), s)
            return t0 + u * (t1 - t0)

        u0, u1 = world_t(s0), world_t(s1)
    cut_start = (t0 > 0) | (s0 > 0)
    cut_end = (t1 < 1) | (s1 < 1)
    S = np.where((s0 > 0)[:, None], A + s0[:, None] * d, A)
    E = np.where((s1 < 1)[:, None], A + s1[:, None] * d, B)
    k = np.flatnonzero(ok)
    if not len(k):
        return _empty_pieces()
    j, S, E, cut_start, cut_end, u0, u1 = j[k], S[k], E[k], cut_start[k], cut_end[k], u0[k], u1[k]
    prev_joined = np.r_[False, (j[1:] == j[:-1] + 1) & ~cut_end[:-1] & ~cut_start[1:]]
    new = ~prev_joined
    count = 1 + new  # a piece's first segment emits its start and end, the others their end
    total = int(count.sum())
    xy, seg, par = np.empty((total, 2)), np.empty(total, np.int64), np.empty(total)
    at = np.cumsum(count) - count
    xy[at[new]], seg[at[new]], par[at[new]] = S[new], j[new], u0[new]
    last = at + count - 1
    xy[last], seg[last], par[last] = E, j, u1
    first_seg = np.flatnonzero(new)
    offsets = np.append(at[first_seg], total).astype(np.int64)
    source = poly[j[first_seg]]
    segs_per_piece = np.diff(np.append(first_seg, len(j)))
    whole = (segs_per_piece == np.diff(P.offsets)[source] - 1) & ~cut_start[first_seg] \
        & ~cut_end[np.append(first_seg[1:], len(j)) - 1]
    closed = P.closed[source] & whole
    return ScreenPieces(xy, offsets, source, closed, seg, np.clip(par, 0.0, 1.0))
