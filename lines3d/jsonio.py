"""JSON output: the plotter-ready strokes of a drawing, for people feeding the lines to their own tools.

The document (described by the JSON Schema ``lines3d/schema_strokes.json``, :func:`schema`)::

    {"format": "lines3d-strokes", "format_version": 1, "lines3d_version": "0.1.0",
     "title": ..., "command": ..., "options": {...},          # what made the file; no timestamp
     "image": {"width": 800, "height": 600, "units": "px", "y": "down"},
     "camera": {"projection": "perspective", "eye": [x, y, z], "target": [...], "up": [...],
                "fov": 30.0, "view_height": null, "width": 800, "height": 600},
     "layers": [{"id": "layer-contours", "kind": "contours", "hidden": false,
                 "strokes": [{"closed": true,
                              "pixels": [[x, y], ...],          # image px, origin top-left
                              "world": [[x, y, z], ...],        # the same points on the surface
                              "attributes": {"strength": [...], "depth": [...]}}]}]}

Closed strokes repeat their first point at the end. Pixels are rounded to 0.001 px, world coordinates
to 9 significant digits, attributes to 6; the same drawing gives the same bytes.
"""
from __future__ import annotations

import json
import os

import numpy as np

FORMAT, FORMAT_VERSION = "lines3d-strokes", 1
SCHEMA_FILE = os.path.join(os.path.dirname(__file__), "schema_strokes.json")


def schema() -> dict:
    """The JSON Schema (draft 2020-12) of the documents :func:`strokes_data` makes."""
    with open(SCHEMA_FILE, encoding="utf-8") as fh:
        return json.load(fh)


def camera_dict(camera) -> dict:
    """The camera as plain JSON values."""
    return {"projection": camera.projection, "eye": _sig(camera.eye, 12), "target": _sig(camera.target, 12),
            "up": _sig(camera.up, 12), "fov": camera.fov, "view_height": camera.view_height,
            "width": int(camera.width), "height": int(camera.height)}


def _sig(values, digits):
    """Floats of ``values`` rounded to ``digits`` significant digits (nested lists keep their shape)."""
    a = np.asarray(values, float)
    flat = [float(f"{v:.{digits}g}") for v in a.reshape(-1).tolist()]
    return np.array(flat, object).reshape(a.shape).tolist() if a.ndim > 1 else flat


def strokes_data(S, layers, camera, metadata=None) -> dict:
    """The JSON document (a dict) of plotter-ready :class:`~lines3d.plot.Strokes` ``S``.

    layers : list of (hidden, kind), every layer in drawing order (empty ones included)
    camera : the :class:`~lines3d.Camera` whose image the pixels are in
    metadata : None, a title str or a dict (``title``, ``command``, ``options``, ``description``)
    """
    from .version import __version__
    from .plot import WORLD
    from .style import _label, _layers, _unique_id, command_text, metadata_dict

    meta = metadata_dict(metadata)
    used, out = set(), []
    names = [n for n in S.attrs if n not in WORLD]
    has_world = all(n in S.attrs for n in WORLD)
    for label, kind, hidden, L in _layers(S, layers):
        pixels = np.round(L.points, 3) + 0.0
        world = np.stack([L.attrs[n] for n in WORLD], 1) if has_world else None
        strokes = []
        for i in range(len(L)):
            a, b = int(L.offsets[i]), int(L.offsets[i + 1])
            st = {"closed": bool(L.closed[i]), "pixels": pixels[a:b].tolist()}
            if world is not None:
                st["world"] = _sig(world[a:b], 9)
            st["attributes"] = {n: _sig(L.attrs[n][a:b], 6) for n in names}
            strokes.append(st)
        suffix = " hidden" if hidden and "hidden" not in label else ""
        out.append({"id": _unique_id(_label(kind, hidden) + suffix, used), "kind": kind, "hidden": hidden,
                    "strokes": strokes})
    return {"format": FORMAT, "format_version": FORMAT_VERSION, "lines3d_version": __version__,
            "title": None if meta.get("title") is None else str(meta["title"]),
            "command": command_text(meta["command"]) if meta.get("command") else None,
            "options": json.loads(json.dumps(meta.get("options") or {}, sort_keys=True, default=str)),
            "image": {"width": int(camera.width), "height": int(camera.height), "units": "px", "y": "down"},
            "camera": camera_dict(camera), "layers": out}


def dumps(data) -> str:
    """Deterministic JSON text of a document (keys in a fixed order, one layer per line)."""
    head = {k: v for k, v in data.items() if k != "layers"}
    text = json.dumps(head, sort_keys=True, allow_nan=False, separators=(",", ":"))
    layers = ",\n".join(json.dumps(L, sort_keys=True, allow_nan=False, separators=(",", ":"))
                        for L in data["layers"])
    return text[:-1] + ',"layers":[\n' + layers + "\n]}\n"


def load(path) -> dict:
    """A JSON strokes document read back (a dict)."""
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)
