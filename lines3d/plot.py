"""Plotter-ready strokes: 2-D polylines in pixels, de-duplicated, merged, simplified and ordered.

Everything here works on :class:`Strokes`, ragged 2-D polylines in image pixels with per-point
attributes, and knows nothing of meshes or cameras (except :meth:`Strokes.from_drawing`, which projects
a :class:`~lines3d.drawing.Drawing`). Lengths and tolerances are in image pixels.

The container is :mod:`lines3d.pixel_strokes`; the steps are in :mod:`lines3d.doubles` (1),
:mod:`lines3d.cleanup` (2-4) and :mod:`lines3d.ordering` (5). This module is their interface: it
re-exports their names and holds :func:`process` and the statistics.

Interface
---------
``Strokes.from_drawing(drawing, kinds=None, hidden=False) -> Strokes``
    The visible (or hidden) lines of a drawing, projected to pixels, one stroke per polyline.
``process(strokes, **options) -> (Strokes, report)``
    The whole pipeline, in this order (each step is also a function taking and returning Strokes):

    1. :func:`dedupe` (``dedupe_tolerance=1.0`` px, ``priority=PRIORITY``): a line drawn by two kinds
       is kept once, by the kind first in ``priority``; then :func:`drop_doubles`
       (``doubles_tolerance=1.0`` px): a line one kind draws twice (parallel strands, seams, touching
       parts) is kept once.
    2. :func:`merge` (``merge_tolerance`` = a pen width, 0.3 mm = 1.13 px, ``merge_kinds=False``):
       strokes of one kind whose ends are that close are joined (reversed as needed); a stroke whose
       two ends meet becomes a loop.
    3. :func:`drop_short` (``min_length=3.0`` px, as :func:`lines3d.extract`).
    4. :func:`trim_reversals` (``reversal_tolerance=1.0`` px): where a stroke doubles back (contours at
       cusps), the part drawn twice is cut; then :func:`simplify` (``simplify_tolerance=0.1`` px,
       Douglas-Peucker; points flagged ``keep`` stay). Before simplifying, :func:`drop_remnants`
       (``remnant_tolerance`` = two pen widths, 2.26 px): a stroke under ``REMNANT_LENGTH`` (10 px) lying
       wholly that near longer strokes, or a loop smaller than it (a dot), adds no line and goes.
    5. :func:`order` (``order_strokes=True``, ``origin=(0, 0)``): layer by layer, greedy nearest neighbour
       with stroke reversal and the best start point of loops, then 2-opt, to cut pen-up travel.

``stats(strokes)``, ``pen_up_travel(strokes)``, ``drawn_length(strokes)``
    Plotting statistics (count, mean points per stroke, fraction shorter than 2 px, travel ratio).

Example
-------
>>> import lines3d
>>> from lines3d.plot import Strokes, process
>>> mesh = lines3d.examples.mesh("vase")
>>> drawing = lines3d.extract(mesh, lines3d.Camera.fit(mesh, direction=(0.3, 0.5, 1)))
>>> strokes, report = process(Strokes.from_drawing(drawing))
>>> report["after"]["travel_ratio"] < report["before"]["travel_ratio"]
True
"""
from __future__ import annotations

import time

import numpy as np

# the steps' names, from the modules that hold them
from .cleanup import (FOLD, JUNCTION_ANGLE, JUNCTION_MARGIN, REMNANT_LENGTH, drop_remnants, drop_short, drop_weak,
                      merge, simplify, trim_reversals)
from .doubles import DOUBLES_KINDS, LOOSE, PRIORITY, SELF_GAP, dedupe, drop_doubles, first_alongside
from .errors import OptionError
from .ordering import order, pen_up_travel
from .pixel_strokes import (MERGED_KIND, WORLD, Strokes, arc_length, densify_strokes, layer_keys, pixel_tolerance,
                            stroke_runs)
from .strokes import PEN_WIDTH

__all__ = ["Strokes", "process", "dedupe", "drop_doubles", "merge", "drop_short", "drop_remnants", "drop_weak",
           "trim_reversals", "simplify", "order", "stats", "pen_up_travel", "drawn_length", "arc_length", "layer_keys",
           "PRIORITY", "DOUBLES_KINDS", "MERGED_KIND", "JUNCTION_MARGIN", "JUNCTION_ANGLE", "FOLD", "SHORT",
           "SELF_GAP", "LOOSE", "WORLD", "PEN_WIDTH", "REMNANT_LENGTH", "densify_strokes", "stroke_runs",
           "pixel_tolerance", "first_alongside"]

#: Strokes shorter than this (px) count as "short" in :func:`stats`.
SHORT = 2.0


# --- statistics ----------------------------------------------------------------------------------------


def drawn_length(S: Strokes) -> float:
    """Total pen-down length, px."""
    return float(S.lengths().sum())


def stats(S: Strokes, origin=None) -> dict:
    """Plotting statistics: strokes, points, mean_points (per stroke), closed, drawn_length (px),
    pen_up_travel (px, from ``origin`` if given), travel_ratio (travel / drawn) and short_fraction
    (of strokes shorter than ``SHORT`` = 2 px)."""
    P = len(S)
    L = S.lengths()
    drawn = float(L.sum())
    travel = pen_up_travel(S, origin)
    return {"strokes": P, "points": int(len(S.points)), "mean_points": float(len(S.points) / P) if P else 0.0,
            "closed": int(S.closed.sum()), "drawn_length": drawn, "pen_up_travel": travel,
            "travel_ratio": travel / drawn if drawn > 0 else 0.0,
            "short_fraction": float(np.mean(L < SHORT)) if P else 0.0}


# --- the pipeline --------------------------------------------------------------------------------------


def process(S: Strokes, *, dedupe_tolerance=1.0, priority=PRIORITY, merge_tolerance=PEN_WIDTH, merge_kinds=False,
            min_length=3.0, doubles_tolerance=1.0, simplify_tolerance=0.1, reversal_tolerance=1.0,
            remnant_tolerance=2 * PEN_WIDTH, order_strokes=True, origin=(0.0, 0.0)):
    """Plotter-ready strokes: dedupe -> merge -> drop_short -> simplify -> order.

    Parameters (px unless said)
    ---------------------------
    dedupe_tolerance : float or None (None: skip), see :func:`dedupe`
    doubles_tolerance : float or None (None: skip), see :func:`drop_doubles` (after dedupe)
    priority : sequence of kind names, see :data:`PRIORITY`
    merge_tolerance : float or None, see :func:`merge` (default: a pen width, ``strokes.PEN_WIDTH``)
    merge_kinds : bool or str, one layer for all kinds
    min_length : float or None
    simplify_tolerance : float or None
    reversal_tolerance : float or None, see :func:`trim_reversals` (before simplification)
    remnant_tolerance : float or None, see :func:`drop_remnants` (after the last merge; default two pen
        widths)
    order_strokes : bool, run :func:`order` (from ``origin``, the pen's home; None: anywhere)

    Returns
    -------
    (Strokes, report) : report has ``before`` and ``after`` (:func:`stats`), ``dedupe``
    (``removed[lower][higher]`` px) and ``seconds`` per step.
    """
    if not isinstance(S, Strokes):
        raise OptionError(f"process() needs Strokes (see Strokes.from_drawing), got {type(S).__name__}")
    opts = {n: pixel_tolerance(v, n) for n, v in (("dedupe_tolerance", dedupe_tolerance),
                                             ("merge_tolerance", merge_tolerance), ("min_length", min_length),
                                             ("doubles_tolerance", doubles_tolerance),
                                             ("simplify_tolerance", simplify_tolerance),
                                             ("reversal_tolerance", reversal_tolerance),
                                             ("remnant_tolerance", remnant_tolerance))}
    report = {"before": stats(S), "dedupe": {}, "seconds": {}}

    def timed(name, fn, *args):
        t = time.perf_counter()
        out = fn(*args)
        report["seconds"][name] = time.perf_counter() - t
        return out

    if opts["dedupe_tolerance"]:
        S, report["dedupe"] = timed("dedupe", dedupe, S, opts["dedupe_tolerance"], priority)
    if opts["doubles_tolerance"]:
        S = timed("doubles", drop_doubles, S, opts["doubles_tolerance"])
    if opts["merge_tolerance"] is not None or merge_kinds:
        S = timed("merge", merge, S, opts["merge_tolerance"] or 0.0, merge_kinds)
    if opts["min_length"]:
        S = timed("drop_short", drop_short, S, opts["min_length"])
    if opts["reversal_tolerance"]:
        S = timed("reversals", trim_reversals, S, opts["reversal_tolerance"])
        if opts["merge_tolerance"] is not None or merge_kinds:
            # what a cut at a fold leaves starts beside the line it folded back along: join it there,
            # and cut the folds those joins make
            S = timed("merge", merge, S, opts["merge_tolerance"] or 0.0, merge_kinds)
            S = timed("reversals", trim_reversals, S, opts["reversal_tolerance"])
        if opts["min_length"]:
            S = drop_short(S, opts["min_length"])
    if opts["remnant_tolerance"]:
        S = timed("remnants", drop_remnants, S, opts["remnant_tolerance"])
    if opts["simplify_tolerance"] is not None:
        S = timed("simplify", simplify, S, opts["simplify_tolerance"])
    if order_strokes:
        S = timed("order", order, S, origin)
    report["after"] = stats(S)
    return S, report
