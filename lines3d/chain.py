"""Chaining: segments -> polylines, joined exactly where endpoint keys match."""
from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np

from .isolines import Segments


@dataclass
class Polylines:
    """Ragged polylines: one point array and offsets.

    points : (N, 3) float        all points, polyline after polyline
    offsets : (P + 1,) int       polyline i is points[offsets[i]:offsets[i + 1]]
    attrs : dict of (N,) float   per-point attributes (e.g. ``strength``, ``depth``)
    closed : (P,) bool           loops repeat their first point at the end
    """

    points: np.ndarray
    offsets: np.ndarray
    attrs: dict = field(default_factory=dict)
    closed: np.ndarray = None

    def __post_init__(self):
        if self.closed is None:
            self.closed = np.zeros(len(self.offsets) - 1, bool)

    def __len__(self):
        return len(self.offsets) - 1

    @classmethod
    def empty(cls, names=()):
        return cls(np.zeros((0, 3)), np.zeros(1, np.int64), {n: np.zeros(0) for n in names})

    def arrays(self):
        """The polylines as a dict of arrays (for the disk cache); attributes as ``attr:<name>``."""
        return dict(points=self.points, offsets=self.offsets, closed=self.closed,
                    **{f"attr:{k}": v for k, v in self.attrs.items()})

    @classmethod
    def from_arrays(cls, d):
        """From :meth:`arrays`; ValueError when they do not fit together."""
        points, offsets, closed = np.asarray(d["points"]), np.asarray(d["offsets"]), np.asarray(d["closed"])
        n = len(points)
        if points.dtype != np.float64 or points.shape != (n, 3) or offsets.dtype != np.int64 or \
                offsets.ndim != 1 or len(offsets) < 1 or offsets[0] != 0 or offsets[-1] != n or \
                (np.diff(offsets) < 0).any() or closed.dtype != bool or closed.shape != (len(offsets) - 1,):
            raise ValueError("not the arrays of ragged polylines")
        if not np.isfinite(points).all():
            raise ValueError("points: not finite")
        attrs = {k[5:]: np.asarray(v) for k, v in d.items() if k.startswith("attr:")}
        if any(a.dtype != np.float64 or a.shape != (n,) or not np.isfinite(a).all() for a in attrs.values()):
            raise ValueError("a per-point attribute does not fit the points, or is not finite")
        return cls(points, offsets, attrs, closed)

    def split(self, values):
        """List of per-polyline slices of a per-point array."""
        return np.split(values, self.offsets[1:-1]) if len(self) else []

    def lengths(self, points=None):
        """(P,) length of each polyline (of ``points`` in place of ``self.points`` if given)."""
        from .kernels import lengths

        p = np.ascontiguousarray(self.points if points is None else points, dtype=np.float64)
        out = np.empty(len(self))
        lengths(p.reshape(len(p), -1), self.offsets, out)
        return out

    def select(self, mask):
        """The polylines where ``mask`` (P,) is True."""
        take, offsets, idx = selected_ranges(self.offsets, mask)
        return self.take(take, offsets, self.closed[idx])

    def take(self, points, offsets, closed):
        """The polylines made of the points ``points`` (M,) int, split at ``offsets`` (p + 1,)."""
        return Polylines(self.points[points], offsets, {k: v[points] for k, v in self.attrs.items()}, closed)

    @staticmethod
    def concatenate(parts):
        parts = [p for p in parts if len(p)] or parts[:1]
        if not parts:
            return Polylines.empty()
        shift = np.cumsum([0] + [len(p.points) for p in parts[:-1]])
        offsets = np.concatenate([[0]] + [p.offsets[1:] + s for p, s in zip(parts, shift)])
        names = set.intersection(*(set(p.attrs) for p in parts))
        return Polylines(np.concatenate([p.points for p in parts]), offsets.astype(np.int64),
                         {n: np.concatenate([p.attrs[n] for p in parts]) for n in sorted(names)},
                         np.concatenate([p.closed for p in parts]))


def ranges(starts, counts):
    """The index ranges starts[i] .. starts[i] + counts[i] - 1 (each (k,) int), one after the other, and
    where each begins in them: (take (M,) int64, offsets (k + 1,) int64), M = counts.sum()."""
    counts = np.asarray(counts, np.int64)
    out = np.zeros(len(counts) + 1, np.int64)
    np.cumsum(counts, out=out[1:])
    return np.repeat(np.asarray(starts, np.int64) - out[:-1], counts) + np.arange(out[-1]), out


def selected_ranges(offsets, mask):
    """The points of the polylines (split at ``offsets`` (P + 1,)) that ``mask`` picks: a (P,) bool
    mask or an int array of polylines. Returns (take (M,) int64, their offsets (p + 1,) int64, the
    polylines picked (p,) int64), as :func:`ranges`."""
    idx = np.asarray(mask)
    idx = np.flatnonzero(idx) if idx.dtype == bool else idx.astype(np.int64).reshape(-1)
    offsets = np.asarray(offsets, np.int64)
    take, out = ranges(offsets[idx], offsets[idx + 1] - offsets[idx])
    return take, out, idx


_TABLES = threading.local()


def _key_table(size):
    """A (>= size,) int64 array of -1, this thread's (:func:`kernels.pair_ends` leaves it all -1)."""
    t = getattr(_TABLES, "table", None)
    if t is None or len(t) < size:
        t = _TABLES.table = np.full(max(size, 1024), -1, np.int64)
    return t


def chain(seg: Segments) -> Polylines:
    """Join segments that share an endpoint key into polylines.

    Keys shared by exactly two segment ends are joined; a key with one end or with
    three or more ends (a junction) ends the polylines meeting there. Loops are
    closed by repeating their first point.
    """
    s = len(seg)
    if s == 0:
        return Polylines.empty(seg.attrs)
    from . import kernels

    keys = np.ascontiguousarray(seg.keys, dtype=np.int64)
    partner = np.empty(2 * s, np.int64)
    kernels.pair_ends(keys, _key_table(int(keys.max()) + 1), partner)
    order, starts, closed = kernels.walk(partner, s)
    # each polyline: its first segment's entry end, then every segment's exit end
    offsets = starts + np.arange(len(starts))
    take = np.empty(s + len(starts) - 1, np.int64)
    head = np.zeros(len(take), bool)
    head[offsets[:-1]] = True
    take[offsets[:-1]] = order[starts[:-1]]
    take[~head] = order ^ 1
    pts = seg.points.reshape(-1, 3)
    return Polylines(pts[take], offsets.astype(np.int64), {k: v.reshape(-1)[take] for k, v in seg.attrs.items()},
                     closed.astype(bool))
