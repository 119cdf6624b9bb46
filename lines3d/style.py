"""Styles, page layout and the SVG writer: the one output path of :meth:`lines3d.Drawing.svg`,
``png`` and ``json``.

Interface
---------
``plot_strokes(drawing, style=None, hidden=None, kinds=None, **process_options)``
    ``(Style, Strokes, layers, report)``: :meth:`Strokes.from_drawing` -> the style's ``min_strength``
    -> :func:`lines3d.plot.process`; ``layers`` lists every (hidden, kind) layer, empty ones included.
``layout(strokes_by_layer, style=None, page=None, layers=None) -> Layout``
    The strokes styled (per-point width and opacity, dashes) and placed on the page: what both the
    SVG writer (:func:`svg_text`) and the PNG preview (:func:`lines3d.png.render_layout`) draw.
``render_svg(strokes_by_layer, style=None, page=None, metadata=None, layers=None) -> str``
    SVG text. ``strokes_by_layer`` is a :class:`~lines3d.plot.Strokes` (one layer per kind and
    visibility, hidden layers first, i.e. below) or a dict label -> Strokes (or list of (k, 2) px
    arrays), one layer each in dict order. ``style`` is anything :func:`get_style` takes; ``page`` is
    anything :func:`get_page` takes (default: the image's own size at 96 px per inch); ``metadata`` is
    a title str or a dict with ``title``, ``command`` and ``options`` (a dict).
``plot_layout(drawing, ...)``, ``plot_svg(drawing, style=None, page=None, metadata=None, hidden=None,
kinds=None, **process_options)``
    The one-shot paths from a Drawing: ``plot_strokes`` -> ``layout`` (-> ``svg_text``).
``get_style(spec) -> Style``
    A preset name (``PRESETS``: ``default``, ``plotter``, ``illustration``, ``debug``), a path to a
    ``.toml`` or ``.json`` file, a dict (the same keys as the files), or a Style.
``get_page(spec, orientation=None, margin="10mm", fit="contain") -> Page``
    ``"A4"``, ``"A3"``, ``"letter"`` ..., or ``"WxH"`` with a unit (``"300x200mm"``, ``"8x10in"``).
``Page.transform(bbox) -> (scale, (tx, ty))`` and ``Page.root_attributes() -> dict``
    The map from image px to page px, and ``width="210mm" height="297mm" viewBox="0 0 793.7 1122.5"``.

Units: page coordinates are CSS px, 96 per inch (vpype's convention). Style widths and dashes are
page px unless written with a unit (``"0.3mm"``), so a pen's width does not change with the fit.

A style file (TOML; JSON has the same structure)::

    preset = "plotter"            # start from a preset (default: "default")
    width = "0.3mm"               # top-level colour / width / opacity / dash: every kind
    min_strength = 0.25           # drop strokes whose peak strength is below this
    [kinds.contours]
    width = "0.5mm"
    [hidden]
    show = true                   # hidden lines in their own dashed, light layers
    dash = "1.5mm,1mm"

The SVG follows vpype's conventions: physical ``width``/``height`` on the root and a px ``viewBox``;
one Inkscape layer (``inkscape:groupmode="layer"``, ``inkscape:label``) per kind with ``fill="none"``
and the kind's stroke attributes; no timestamps (the same input gives the same bytes); every string
from the user is XML-escaped.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import re
from dataclasses import dataclass, field

import numpy as np

from .errors import OptionError
from .svg import xml_id, xml_text

PX_PER_IN = 96.0
UNITS = {"px": 1.0, "mm": PX_PER_IN / 25.4, "cm": PX_PER_IN / 2.54, "in": PX_PER_IN}

#: The shortest dash or gap (page px) a pattern may hold besides 0: about a tenth of the plotter
#: preset's 0.3 mm pen. A one-line style of 0.001 px dashes cut a 50k-face drawing's hidden lines
#: into pieces for 47 s, 4 GB and a 100 MB SVG.
MIN_DASH = 0.1

#: The most dash pieces ``dashes = "split"`` cuts a layer into, or points it densifies it to (x4).
MAX_DASH_PIECES = 2_000_000

# --- values -----------------------------------------------------------------------------------------


def _fmt(x, digits=2):
    s = f"{float(x):.{digits}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "", "-") else s


#: The decimals of a number of hundredths, as _fmt writes them: "", ".01" .. ".99" without trailing zeros.
_HUNDREDTHS = [""] + [f".{i:02d}".rstrip("0") for i in range(1, 100)]


def _fmt_hundredths(x):
    """[_fmt(np.round(v, 2) + 0.0) for v in x] for a float array: rounded to hundredths, then written as
    _fmt writes numbers ("-0" as "0"), without a format call per number."""
    h = np.rint(np.asarray(x, np.float64) * 100).astype(np.int64)
    a = np.abs(h)
    return [("-" if n else "") + str(i) + _HUNDREDTHS[f]
            for n, i, f in zip((h < 0).tolist(), (a // 100).tolist(), (a % 100).tolist())]


def _shown(value) -> str:
    """``repr(value)`` for a message, cut short: a style's value may be a long or deeply nested structure."""
    import reprlib

    r = reprlib.Repr()
    r.maxstring = r.maxother = 80
    r.maxlevel, r.maxdict, r.maxlist = 2, 4, 6
    return r.repr(value)


def to_px(value, name="length"):
    """A length in px: a number (px) or a str with a unit, ``"0.3mm"``, ``"2px"``, ``"0.1in"``, ``"1cm"``."""
    if isinstance(value, bool):
        raise OptionError(f"{name} must be a length (a number of px or e.g. '0.3mm'), got {_shown(value)}")
    if isinstance(value, (int, float, np.integer, np.floating)):
        v = float(value)
    elif isinstance(value, str):
        m = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(px|mm|cm|in)?\s*", value)
        if not m:
            raise OptionError(f"{name} must be a number with a unit of {'/'.join(UNITS)}, got {_shown(value)}")
        v = float(m.group(1)) * UNITS[m.group(2) or "px"]
    else:
        raise OptionError(f"{name} must be a length (a number of px or e.g. '0.3mm'), got {_shown(value)}")
    if not math.isfinite(v):
        raise OptionError(f"{name} must be finite, got {_shown(value)}")
    return v


def _positive(value, name):
    v = to_px(value, name)
    if not v > 0:
        raise OptionError(f"{name} must be > 0, got {_shown(value)}")
    return v


def _fraction(value, name):
    if isinstance(value, bool):
        return 1.0 if value else 0.0
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise OptionError(f"{name} must be a number in [0, 1], got {_shown(value)}") from None
    if not 0.0 <= v <= 1.0:
        raise OptionError(f"{name} must be in [0, 1], got {_shown(value)}")
    return v


_CSS_COLOURS = set("""aliceblue antiquewhite aqua aquamarine azure beige bisque black blanchedalmond blue
blueviolet brown burlywood cadetblue chartreuse chocolate coral cornflowerblue cornsilk crimson cyan darkblue
darkcyan darkgoldenrod darkgray darkgreen darkgrey darkkhaki darkmagenta darkolivegreen darkorange darkorchid
darkred darksalmon darkseagreen darkslateblue darkslategray darkslategrey darkturquoise darkviolet deeppink
deepskyblue dimgray dimgrey dodgerblue firebrick floralwhite forestgreen fuchsia gainsboro ghostwhite gold
goldenrod gray green greenyellow grey honeydew hotpink indianred indigo ivory khaki lavender lavenderblush
lawngreen lemonchiffon lightblue lightcoral lightcyan lightgoldenrodyellow lightgray lightgreen lightgrey
lightpink lightsalmon lightseagreen lightskyblue lightslategray lightslategrey lightsteelblue lightyellow lime
limegreen linen magenta maroon mediumaquamarine mediumblue mediumorchid mediumpurple mediumseagreen
mediumslateblue mediumspringgreen mediumturquoise mediumvioletred midnightblue mintcream mistyrose moccasin
navajowhite navy oldlace olive olivedrab orange orangered orchid palegoldenrod palegreen paleturquoise
palevioletred papayawhip peachpuff peru pink plum powderblue purple rebeccapurple red rosybrown royalblue
saddlebrown salmon sandybrown seagreen seashell sienna silver skyblue slateblue slategray slategrey snow
springgreen steelblue tan teal thistle tomato turquoise violet wheat white whitesmoke yellow yellowgreen""".split())


def _colour(value, name):
    if not isinstance(value, str):
        raise OptionError(f"{name} must be a colour ('#rrggbb', '#rgb' or a CSS name), got {_shown(value)}")
    v = value.strip().lower()
    if re.fullmatch(r"#[0-9a-f]{3}|#[0-9a-f]{6}", v) or v in _CSS_COLOURS:
        return v
    raise OptionError(f"{name} must be a colour ('#rrggbb', '#rgb' or a CSS name), got {_shown(value)}")


def _dash(value, name):
    """A dash pattern as a tuple of px lengths (None: solid)."""
    if value is None or value == "" or value is False:
        return None
    parts = value.replace(",", " ").split() if isinstance(value, str) else value
    try:
        lengths = tuple(to_px(p, name) for p in parts)
    except TypeError:
        raise OptionError(f"{name} must be lengths like '4,3' or ['2mm', '1mm'], got {_shown(value)}") from None
    if not lengths or any(v < 0 for v in lengths) or not sum(lengths) > 0:
        raise OptionError(f"{name} must be non-negative lengths with a positive sum, got {_shown(value)}")
    if any(0 < v < MIN_DASH for v in lengths):
        raise OptionError(f"{name} lengths must be 0 or at least {MIN_DASH:g} px ({MIN_DASH / UNITS['mm']:.3f} mm), "
                          f"got {_shown(value)}")
    return lengths


# --- styles -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LineStyle:
    """How one kind is drawn: ``color``, ``width`` (page px), ``opacity`` in [0, 1], ``dash`` (px or None)."""

    color: str = "#000000"
    width: float = 1.0
    opacity: float = 1.0
    dash: tuple = None

    def updated(self, values: dict, where: str) -> "LineStyle":
        known = {"color", "colour", "width", "opacity", "dash"}
        out = {}
        for key, value in values.items():
            if key not in known:
                raise OptionError(f"unknown style key {where}{_shown(key)}; known: color, width, opacity, dash")
            if key in ("color", "colour"):
                out["color"] = _colour(value, f"{where}color")
            elif key == "width":
                out["width"] = _positive(value, f"{where}width")
            elif key == "opacity":
                out["opacity"] = _fraction(value, f"{where}opacity")
            else:
                out["dash"] = _dash(value, f"{where}dash")
        return dataclasses.replace(self, **out)


@dataclass(frozen=True)
class HiddenStyle:
    """Hidden lines: drawn (``show``) in their own layers below the visible ones, in the kind's colour
    (or ``color``), ``width_scale`` times its width, with ``opacity`` and ``dash``. ``dashes="svg"``
    writes ``stroke-dasharray``; ``"split"`` cuts the strokes into real dash strokes (for plotter
    software that ignores ``stroke-dasharray``)."""

    show: bool = False
    color: str = None
    width_scale: float = 0.6
    opacity: float = 0.35
    dash: tuple = (4.0, 3.0)
    dashes: str = "svg"


@dataclass(frozen=True)
class Style:
    """A complete style.

    default : LineStyle for kinds without their own entry in ``kinds`` (dict kind -> LineStyle).
    hidden : HiddenStyle.
    min_strength : drop strokes whose peak strength is below this (0: keep all).
    width_by_strength, width_by_depth, opacity_by_strength : amounts a in [0, 1]. Strength s in [0, 1]
        scales by ``1 - a + a s``; depth (normalized to [0, 1] over the drawing, 0 nearest) scales the
        width by ``1 - a t`` (nearer is thicker).
    taper : length (px) over which open strokes thin to a quarter of their width at their ends (0: off).
    levels : 0 gives each stroke one width and opacity (its mean); n >= 2 lets them vary along the
        stroke in n steps (the stroke is cut where the step changes).
    linecap, linejoin : SVG values.
    """

    name: str = "default"
    default: LineStyle = LineStyle()
    kinds: dict = field(default_factory=dict)
    hidden: HiddenStyle = HiddenStyle()
    min_strength: float = 0.0
    width_by_strength: float = 0.0
    width_by_depth: float = 0.0
    opacity_by_strength: float = 0.0
    taper: float = 0.0
    levels: int = 0
    linecap: str = "round"
    linejoin: str = "round"

    def line(self, kind) -> LineStyle:
        return self.kinds.get(kind, self.default)

    @property
    def varies(self):
        return bool(self.width_by_strength or self.width_by_depth or self.opacity_by_strength or self.taper)

    # building ------------------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, spec: dict) -> "Style":
        """A style from a dict with the keys of a style file (see the module docstring)."""
        if not isinstance(spec, dict):
            raise OptionError(f"a style must be a dict, got {type(spec).__name__}")
        spec = dict(spec)
        base = spec.pop("preset", "default")
        if not isinstance(base, str) or base not in PRESETS:
            raise OptionError(f"unknown style preset {_shown(base)}; presets: {', '.join(PRESETS)}")
        st = PRESETS[base]
        name = spec.pop("name", base if not spec else f"{base}+custom")
        if not isinstance(name, str):
            raise OptionError(f"style name must be a str, got {_shown(name)}")
        line_keys = {k: spec.pop(k) for k in ("color", "colour", "width", "opacity", "dash") if k in spec}
        default = st.default.updated(line_keys, "")
        kinds = {k: v.updated(line_keys, "") for k, v in st.kinds.items()}
        table = spec.pop("kinds", {})
        if not isinstance(table, dict):
            raise OptionError(f"style 'kinds' must be a table of kind -> line style, got {_shown(table)}")
        known = _known_kinds()
        for kind, values in table.items():
            if kind not in known:
                raise OptionError(f"unknown kind {_shown(kind)} in style 'kinds'; known: {', '.join(known)}")
            if not isinstance(values, dict):
                raise OptionError(f"style kinds.{kind} must be a table (color, width, opacity, dash), "
                                  f"got {_shown(values)}")
            kinds[kind] = kinds.get(kind, default).updated(values, f"kinds.{kind}.")
        hidden = st.hidden
        if "hidden" in spec:
            h = spec.pop("hidden")
            if isinstance(h, bool):
                h = {"show": h}
            if not isinstance(h, dict):
                raise OptionError(f"style 'hidden' must be true/false or a table, got {_shown(h)}")
            hidden = _hidden(hidden, h)
        out = {}
        for key in ("min_strength", "width_by_strength", "width_by_depth", "opacity_by_strength"):
            if key in spec:
                out[key] = _fraction(spec.pop(key), key)
        if "taper" in spec:
            out["taper"] = to_px(spec.pop("taper"), "taper")
            if out["taper"] < 0:
                raise OptionError(f"taper must be >= 0, got {out['taper']!r}")
        if "levels" in spec:
            lv = spec.pop("levels")
            if isinstance(lv, bool) or not isinstance(lv, (int, np.integer)) or lv < 0 or lv == 1 or lv > 64:
                raise OptionError(f"levels must be 0 (one value per stroke) or an integer in 2..64, got {_shown(lv)}")
            out["levels"] = int(lv)
        for key, allowed in (("linecap", ("round", "butt", "square")), ("linejoin", ("round", "miter", "bevel"))):
            if key in spec:
                v = spec.pop(key)
                if v not in allowed:
                    raise OptionError(f"{key} must be one of {', '.join(allowed)}, got {_shown(v)}")
                out[key] = v
        if spec:
            raise OptionError(f"unknown style key {_shown(sorted(spec)[0])}; known: preset, name, color, width, opacity, "
                              f"dash, kinds, hidden, min_strength, width_by_strength, width_by_depth, "
                              f"opacity_by_strength, taper, levels, linecap, linejoin")
        return dataclasses.replace(st, name=name, default=default, kinds=kinds, hidden=hidden, **out)

    @classmethod
    def load(cls, path) -> "Style":
        """A style from a ``.toml`` or ``.json`` file."""
        path = os.fspath(path)
        ext = os.path.splitext(path)[1].lower()
        if ext not in (".toml", ".json"):
            raise OptionError(f"a style file must be .toml or .json, got {path!r}")
        try:
            with open(path, "rb") as fh:
                data = fh.read()
        except OSError as e:
            raise OptionError(f"cannot read style file {path!r}: {e.strerror or e}") from None
        try:
            if ext == ".json":
                spec = json.loads(data.decode("utf-8"))
            else:
                try:
                    import tomllib
                except ImportError:  # Python 3.10
                    try:
                        import tomli as tomllib
                    except ImportError:
                        raise OptionError("TOML style files need Python >= 3.11 or `pip install tomli`; "
                                          "or write the style as JSON") from None
                spec = tomllib.loads(data.decode("utf-8"))
        except RecursionError:
            raise OptionError(f"style file {path!r} is nested too deeply to be a style") from None
        except (ValueError, UnicodeDecodeError) as e:
            raise OptionError(f"style file {path!r} is not valid {ext[1:].upper()}: {e}") from None
        if not isinstance(spec, dict):
            raise OptionError(f"style file {path!r} must hold a table/object, got {type(spec).__name__}")
        spec.setdefault("name", os.path.splitext(os.path.basename(path))[0])
        return cls.from_dict(spec)

    def to_dict(self) -> dict:
        """The style as a dict :meth:`from_dict` reads back (lengths in px)."""
        def line(ls):
            d = {"color": ls.color, "width": ls.width, "opacity": ls.opacity}
            if ls.dash:
                d["dash"] = list(ls.dash)
            return d

        h = self.hidden
        return {"name": self.name, **line(self.default), "kinds": {k: line(v) for k, v in self.kinds.items()},
                "hidden": {"show": h.show, **({"color": h.color} if h.color else {}), "width_scale": h.width_scale,
                           "opacity": h.opacity, "dash": list(h.dash) if h.dash else None, "dashes": h.dashes},
                "min_strength": self.min_strength, "width_by_strength": self.width_by_strength,
                "width_by_depth": self.width_by_depth, "opacity_by_strength": self.opacity_by_strength,
                "taper": self.taper, "levels": self.levels, "linecap": self.linecap, "linejoin": self.linejoin}


def _hidden(base: HiddenStyle, values: dict) -> HiddenStyle:
    out = {}
    for key, value in values.items():
        if key == "show":
            if not isinstance(value, bool):
                raise OptionError(f"hidden.show must be true or false, got {_shown(value)}")
            out["show"] = value
        elif key in ("color", "colour"):
            out["color"] = None if value is None else _colour(value, "hidden.color")
        elif key == "width_scale":
            v = _positive(value, "hidden.width_scale")
            out["width_scale"] = v
        elif key == "opacity":
            out["opacity"] = _fraction(value, "hidden.opacity")
        elif key == "dash":
            out["dash"] = _dash(value, "hidden.dash")
        elif key == "dashes":
            if value not in ("svg", "split"):
                raise OptionError(f"hidden.dashes must be 'svg' or 'split', got {_shown(value)}")
            out["dashes"] = value
        else:
            raise OptionError(f"unknown style key hidden.{_shown(key)}; known: show, color, width_scale, opacity, dash, "
                              f"dashes")
    return dataclasses.replace(base, **out)


def _known_kinds():
    from .drawing import kinds
    from .plot import MERGED_KIND

    return list(kinds()) + [MERGED_KIND]


_PEN = "0.3mm"
PRESETS = {
    # the look of lines3d.svg: per-kind colours and widths, opacity by each stroke's mean strength
    "default": Style(
        name="default", default=LineStyle("#000000", 1.0),
        kinds={"contours": LineStyle("#000000", 1.6), "creases": LineStyle("#1a1a1a", 1.0),
               "boundaries": LineStyle("#000000", 1.3), "suggestive_contours": LineStyle("#333333", 1.0),
               "ridges": LineStyle("#8c1c13", 0.8), "valleys": LineStyle("#1b3b6f", 0.8),
               "apparent_ridges": LineStyle("#2b2b2b", 0.9)},
        opacity_by_strength=1.0),
    # one black pen: a single width, no opacity; weak strokes are not drawn; hidden lines as real dashes
    "plotter": Style(
        name="plotter", default=LineStyle("#000000", to_px(_PEN)), min_strength=0.2,
        hidden=HiddenStyle(width_scale=1.0, opacity=1.0, dash=(to_px("1.5mm"), to_px("1mm")), dashes="split")),
    # print and screen: width and opacity by strength, nearer is thicker, tapered ends
    "illustration": Style(
        name="illustration", default=LineStyle("#111111", 1.2),
        kinds={"contours": LineStyle("#000000", 2.4), "boundaries": LineStyle("#000000", 2.0),
               "creases": LineStyle("#111111", 1.5), "suggestive_contours": LineStyle("#1a1a1a", 1.3),
               "ridges": LineStyle("#222222", 1.1), "valleys": LineStyle("#222222", 1.1),
               "apparent_ridges": LineStyle("#222222", 1.1)},
        width_by_strength=0.7, width_by_depth=0.4, opacity_by_strength=0.4, taper=8.0, levels=5),
    # one colour per kind, to see which class drew what
    "debug": Style(
        name="debug", default=LineStyle("#7f7f7f", 1.0),
        kinds={"contours": LineStyle("#1f77b4", 1.0), "suggestive_contours": LineStyle("#ff7f0e", 1.0),
               "ridges": LineStyle("#2ca02c", 1.0), "valleys": LineStyle("#d62728", 1.0),
               "apparent_ridges": LineStyle("#9467bd", 1.0), "creases": LineStyle("#8c564b", 1.0),
               "boundaries": LineStyle("#e377c2", 1.0), "lines": LineStyle("#7f7f7f", 1.0)},
        hidden=HiddenStyle(width_scale=0.8, opacity=0.5)),
}


def get_style(spec=None) -> Style:
    """A Style from None (the default preset), a preset name, a .toml/.json path, a dict or a Style."""
    if spec is None:
        return PRESETS["default"]
    if isinstance(spec, Style):
        return spec
    if isinstance(spec, dict):
        return Style.from_dict(spec)
    if isinstance(spec, (str, os.PathLike)):
        s = os.fspath(spec)
        if s in PRESETS:
            return PRESETS[s]
        if s.lower().endswith((".toml", ".json")):
            return Style.load(s)
        raise OptionError(f"unknown style {s!r}; presets: {', '.join(PRESETS)}, or a .toml/.json file")
    raise OptionError(f"a style must be a preset name, a file, a dict or a Style, got {type(spec).__name__}")


# --- page -------------------------------------------------------------------------------------------

#: Named page sizes (portrait): (width, height, unit).
PAGE_SIZES = {"A0": (841, 1189, "mm"), "A1": (594, 841, "mm"), "A2": (420, 594, "mm"), "A3": (297, 420, "mm"),
              "A4": (210, 297, "mm"), "A5": (148, 210, "mm"), "A6": (105, 148, "mm"),
              "letter": (8.5, 11, "in"), "legal": (8.5, 14, "in"), "tabloid": (11, 17, "in")}
FITS = ("contain", "center", "none")


@dataclass(frozen=True)
class Page:
    """A page.

    width, height, margin : page px (96 per inch, as in the viewBox; named sizes rounded to 0.1 px)
    unit, physical : the root's physical size, (width, height) in ``unit`` (mm, cm, in or px)
    fit : ``"contain"`` scales the drawing's bounding box to fill the area inside the margins and
        centres it, ``"center"`` centres it at scale 1, ``"none"`` keeps image px as page px.
    """

    width: float
    height: float
    margin: float = 0.0
    unit: str = "mm"
    fit: str = "contain"
    physical: tuple = None

    def __post_init__(self):
        if self.unit not in UNITS:
            raise OptionError(f"page unit must be one of {', '.join(UNITS)}, got {self.unit!r}")
        if self.physical is None:
            object.__setattr__(self, "physical", (self.width / UNITS[self.unit], self.height / UNITS[self.unit]))
        if self.fit not in FITS:
            raise OptionError(f"fit must be one of {', '.join(FITS)}, got {self.fit!r}")
        if not (self.width > 0 and self.height > 0 and math.isfinite(self.width) and math.isfinite(self.height)):
            raise OptionError(f"page size must be positive, got {self.width} x {self.height} px")
        if not 0 <= self.margin < min(self.width, self.height) / 2:
            raise OptionError(f"margin must be >= 0 and leave room on the {_fmt(self.width, 1)} x "
                              f"{_fmt(self.height, 1)} px page, got {_fmt(self.margin)} px")

    @classmethod
    def image(cls, width, height) -> "Page":
        """The default page: the image itself at 96 px per inch (image px = page px)."""
        return cls(float(width), float(height), 0.0, "mm", "none")

    def root_attributes(self) -> dict:
        """``width``, ``height`` (physical, in ``unit``) and ``viewBox`` (page px) of the SVG root."""
        digits = 2 if self.unit in ("mm", "px") else 3
        return {"width": f"{_fmt(self.physical[0], digits)}{self.unit}",
                "height": f"{_fmt(self.physical[1], digits)}{self.unit}",
                "viewBox": f"0 0 {_fmt(self.width, 1)} {_fmt(self.height, 1)}"}

    def transform(self, bbox, pad=0.0):
        """(scale, (tx, ty)) mapping image px to page px: ``page = scale * image + (tx, ty)``.

        bbox : (xmin, ymin, xmax, ymax) of the drawing in image px (None: nothing drawn).
        pad : page px kept free inside the margins (half the widest stroke, so ink stays inside).
        """
        if self.fit == "none" or bbox is None:
            return 1.0, (0.0, 0.0)
        x0, y0, x1, y1 = (float(v) for v in bbox)
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        scale = 1.0
        if self.fit == "contain":
            inner_w = self.width - 2 * (self.margin + pad)
            inner_h = self.height - 2 * (self.margin + pad)
            if inner_w <= 0 or inner_h <= 0:
                raise OptionError("the strokes are wider than the space inside the page margins")
            bw, bh = x1 - x0, y1 - y0
            ratios = [r for r in (inner_w / bw if bw > 0 else None, inner_h / bh if bh > 0 else None) if r]
            scale = min(ratios) if ratios else 1.0
        return scale, (self.width / 2 - scale * cx, self.height / 2 - scale * cy)


def _parse_size(text):
    t = text.strip()
    for name, (w, h, unit) in PAGE_SIZES.items():
        if t.lower() == name.lower():
            return w, h, unit
    num = r"(\d+(?:\.\d*)?|\.\d+)"
    m = re.fullmatch(num + r"\s*(mm|cm|in|px)?\s*[x×]\s*" + num + r"\s*(mm|cm|in|px)?", t.lower())
    if not m:
        raise OptionError(f"page size must be one of {', '.join(PAGE_SIZES)} or WxH with a unit of "
                          f"{'/'.join(UNITS)} (e.g. 300x200mm), got {text!r}")
    w, u1, h, u2 = m.groups()
    u1, u2 = u1 or u2 or "px", u2 or u1 or "px"
    w, h = float(w) * UNITS[u1] / UNITS[u2], float(h)
    return w, h, u2


def get_page(spec=None, orientation=None, margin="10mm", fit="contain", image_size=None) -> Page:
    """A Page from a size name or ``"WxH<unit>"``, an ``orientation`` (``"portrait"``, ``"landscape"``
    or None: as given), a ``margin`` (px or with a unit) and a ``fit`` mode; a Page is returned as is.
    With ``spec`` None, the image's own size (``image_size`` (w, h) px) at 96 px per inch."""
    if isinstance(spec, Page):
        return spec
    if spec is None:
        if image_size is None:
            raise OptionError("no page given and the image size is unknown")
        return Page.image(*image_size)
    if not isinstance(spec, str):
        raise OptionError(f"page must be a size name, 'WxH<unit>' or a Page, got {type(spec).__name__}")
    w, h, unit = _parse_size(spec)
    if orientation not in (None, "portrait", "landscape"):
        raise OptionError(f"orientation must be 'portrait' or 'landscape', got {orientation!r}")
    if (orientation == "portrait" and w > h) or (orientation == "landscape" and h > w):
        w, h = h, w
    k = UNITS[unit]
    width, height = round(w * k, 1), round(h * k, 1)
    m = to_px(margin, "margin")
    if m < 0:
        raise OptionError(f"margin must be >= 0, got {margin!r}")
    return Page(width, height, m, unit, fit, (w, h))


# --- SVG ------------------------------------------------------------------------------------------
# --- layout: what every writer draws ------------------------------------------------------------------


@dataclass
class PlacedLayer:
    """One layer laid out on the page.

    label, kind, hidden : the layer's name (``"contours (hidden)"``), line kind and visibility
    line : the layer's LineStyle (colour, width px, opacity, dash)
    items : list of ``(points (k, 2) page px, closed, width px, opacity)``, one per drawn polyline
        (closed ones repeat their first point at the end)
    dash : dash pattern (page px) the renderer applies, or None (solid, or already cut into dashes)
    """

    label: str
    kind: str
    hidden: bool
    line: LineStyle
    items: list
    dash: tuple = None


@dataclass
class Layout:
    """Strokes styled and placed on a page: ``page``, ``style``, ``layers`` (list of PlacedLayer, in
    drawing order), and ``scale``, ``translate``: page px = scale * image px + translate."""

    page: Page
    style: Style
    layers: list
    scale: float = 1.0
    translate: tuple = (0.0, 0.0)


def _label(kind, hidden):
    return f"{kind} (hidden)" if hidden else kind


def _layers(strokes_by_layer, keys=None):
    """[(label, kind, hidden, Strokes)] in drawing order; ``keys`` [(hidden, kind)] names the layers of
    a Strokes (empty ones included), default :func:`lines3d.plot.layer_keys`."""
    from .plot import Strokes, layer_keys

    if isinstance(strokes_by_layer, Strokes):
        S = strokes_by_layer
        keys = list(dict.fromkeys([tuple(k) for k in keys] + layer_keys(S))) if keys is not None else layer_keys(S)
        return [(_label(kind, hidden), kind, bool(hidden), S.select((S.kind == kind) & (S.hidden == hidden)))
                for hidden, kind in keys]
    if not isinstance(strokes_by_layer, dict):
        raise OptionError(f"strokes_by_layer must be Strokes or a dict label -> Strokes, got "
                          f"{type(strokes_by_layer).__name__}")
    out = []
    for label, S in strokes_by_layer.items():
        if not isinstance(S, Strokes):
            S = Strokes.from_list(S, kind=str(label))
        hidden = bool(len(S)) and bool(S.hidden.all())
        out.append((str(label), str(label), hidden, S))
    return out


def layout(strokes_by_layer, style=None, page=None, layers=None) -> Layout:
    """Style the strokes (image px) and place them on the page; see :func:`render_svg` for the arguments."""
    from .plot import Strokes, drop_weak

    st = get_style(style)
    parts = _layers(strokes_by_layer, layers)
    if st.min_strength > 0:
        parts = [(lab, k, h, drop_weak(S, st.min_strength)) for lab, k, h, S in parts]
    sizes = [S.size for *_, S in parts if S.size is not None]
    everything = Strokes.concatenate([S for *_, S in parts]) if parts else Strokes.empty()
    bbox = everything.bbox()
    if page is None and not sizes:
        sizes = [(math.ceil(bbox[2]) if bbox else 1, math.ceil(bbox[3]) if bbox else 1)]
    pg = get_page(page, image_size=sizes[0] if sizes else None)
    pad = 0.5 * max([_layer_line(st, k, h).width for _, k, h, _ in parts] or [0])  # ink inside the margins
    scale, (tx, ty) = pg.transform(bbox, pad)
    dep = everything.attrs.get("depth")
    depth_range = (float(dep.min()), float(dep.max())) if dep is not None and len(dep) else None
    placed = []
    for label, kind, hidden, S in parts:
        ls = _layer_line(st, kind, hidden)
        split = bool(hidden and st.hidden.dashes == "split" and ls.dash)
        items = []
        if len(S):
            P = S.transformed(scale, (tx, ty))
            if split:
                P = _dash_split(P, ls.dash)
            items = list(_items(P, st, ls, hidden, depth_range))
        placed.append(PlacedLayer(xml_text(label), kind, hidden, ls, items, None if split else ls.dash))
    return Layout(pg, st, placed, scale, (tx, ty))


def _layer_line(st: Style, kind, hidden) -> LineStyle:
    ls = st.line(kind)
    if not hidden:
        return ls
    h = st.hidden
    return LineStyle(h.color or ls.color, ls.width * h.width_scale, ls.opacity * h.opacity, h.dash)


def _factors(S, style: Style, depth_range):
    """(N,) width and opacity factors per point."""
    n = len(S.points)
    fw, fo = np.ones(n), np.ones(n)
    s = S.attrs.get("strength")
    if s is not None:
        s = np.clip(s, 0, 1)
        fw *= 1 - style.width_by_strength + style.width_by_strength * s
        fo *= 1 - style.opacity_by_strength + style.opacity_by_strength * s
    dep = S.attrs.get("depth")
    if style.width_by_depth and dep is not None and depth_range is not None and depth_range[1] > depth_range[0]:
        t = np.clip((dep - depth_range[0]) / (depth_range[1] - depth_range[0]), 0, 1)
        fw *= 1 - style.width_by_depth * t
    if style.taper > 0 and n:
        from .plot import arc_length

        arc = arc_length(S)
        sid = S.stroke_ids()
        to_end = np.minimum(arc, S.lengths()[sid] - arc)
        t = np.clip(to_end / style.taper, 0, 1)
        t[S.closed[sid]] = 1.0
        fw *= 0.25 + 0.75 * t
    return fw, np.maximum(fo, 0.05)


def _dash_split(S, pattern):
    """Cut strokes (page px) into the 'on' pieces of a dash pattern (tuple of px lengths)."""
    from .plot import densify_strokes, stroke_runs, arc_length, simplify

    period = float(sum(pattern))
    if len(S) == 0 or period <= 0:
        return S
    step = min(0.25, min(p for p in pattern if p > 0) / 4)
    total = float(S.lengths().sum())
    if total / period * (len(pattern) + 1) // 2 > MAX_DASH_PIECES or total / step > 4 * MAX_DASH_PIECES:
        raise OptionError(f"hidden.dash {','.join(_fmt(p) for p in pattern)} px would cut {total:.0f} px of "
                          f"hidden lines into more than {MAX_DASH_PIECES} dashes; use longer dashes or "
                          "dashes = \"svg\"")
    D = densify_strokes(S, step)
    arc = arc_length(D)
    bounds = np.cumsum(pattern)
    phase = np.searchsorted(bounds, np.mod(arc, period), side="right")
    on = phase % 2 == 0
    D = D.select(np.arange(len(D)))
    D.closed[:] = False
    return simplify(stroke_runs(D, on), 0.02)


def _items(P, st: Style, ls: LineStyle, hidden, depth_range):
    """(points, closed, width, opacity) of the strokes P (page px), styled."""
    from .plot import Strokes, densify_strokes, simplify

    if not st.varies or hidden:
        for pts, closed in zip(P.to_list(), P.closed):
            yield pts, bool(closed), ls.width, ls.opacity
        return
    if st.levels == 0:  # one width and opacity per stroke: the means of its points'
        fw, fo = _factors(P, st, depth_range)
        n = np.maximum(P.counts, 1)
        w, o = np.add.reduceat(fw, P.offsets[:-1]) / n, np.add.reduceat(fo, P.offsets[:-1]) / n
        for pts, closed, wi, oi in zip(P.to_list(), P.closed, w, o):
            yield pts, bool(closed), ls.width * wi, min(1.0, ls.opacity * oi)
        return
    # along the stroke: quantize the factors into `levels` steps and cut where the step changes
    D = densify_strokes(P, 2.0 if st.taper <= 0 else min(2.0, st.taper / st.levels))
    fw, fo = _factors(D, st, depth_range)
    qw = np.clip(np.ceil(fw * st.levels - 1e-9), 1, st.levels)
    qo = np.clip(np.ceil(fo * st.levels - 1e-9), 1, st.levels)
    sid = D.stroke_ids()
    change = np.r_[True, (qw[1:] != qw[:-1]) | (qo[1:] != qo[:-1]) | (sid[1:] != sid[:-1])]
    starts = np.flatnonzero(change)
    stops = np.r_[starts[1:], len(sid)]
    for a, b in zip(starts, stops):
        s = sid[a]
        whole = a == D.offsets[s] and b == D.offsets[s + 1]
        if b < len(sid) and sid[b] == s:
            b += 1  # reach the first point of the next piece: no gaps
        if b - a < 2:
            continue
        pts = simplify(Strokes(D.points[a:b], [0, b - a]), 0.05).points
        yield pts, bool(P.closed[s]) and whole, ls.width * qw[a] / st.levels, \
            min(1.0, ls.opacity * qo[a] / st.levels)


# --- SVG ------------------------------------------------------------------------------------------


def _unique_id(label, used):
    base = "layer-" + (xml_id(label) or "layer")
    ident, i = base, 2
    while ident in used:
        ident, i = f"{base}-{i}", i + 1
    used.add(ident)
    return ident


def metadata_dict(metadata) -> dict:
    """``metadata`` (None, a title str or a dict) checked, as a dict with keys among ``title``,
    ``command`` (str or list), ``options`` (dict) and ``description``."""
    if metadata is None:
        return {}
    if isinstance(metadata, str):
        return {"title": metadata}
    if not isinstance(metadata, dict):
        raise OptionError(f"metadata must be a title str or a dict, got {type(metadata).__name__}")
    unknown = set(metadata) - {"title", "command", "options", "description"}
    if unknown:
        raise OptionError(f"unknown metadata key {sorted(unknown)[0]!r}; known: title, command, options, description")
    if metadata.get("options") is not None and not isinstance(metadata["options"], dict):
        raise OptionError(f"metadata options must be a dict, got {type(metadata['options']).__name__}")
    return dict(metadata)


def command_text(cmd) -> str:
    """A command given as a str or a list of arguments, as one line (arguments quoted as a shell would)."""
    import shlex

    return cmd if isinstance(cmd, str) else " ".join(shlex.quote(str(c)) for c in cmd)


def _description(metadata):
    """(title or None, description text): the lines3d version, the command, the options (sorted
    JSON) and any description; user text made XML-safe with :func:`lines3d.svg.xml_text`."""
    from .version import __version__

    metadata = metadata_dict(metadata)
    lines = [f"lines3d {__version__}"]
    if metadata.get("command"):
        lines.append("command: " + command_text(metadata["command"]))
    if metadata.get("options"):
        lines.append("options: " + json.dumps(metadata["options"], sort_keys=True, default=str))
    if metadata.get("description"):
        lines.append(str(metadata["description"]))
    title = metadata.get("title")
    return (None if title is None else xml_text(title)), xml_text("\n".join(lines))


def render_svg(strokes_by_layer, style=None, page=None, metadata=None, layers=None) -> str:
    """The SVG text of strokes (image px): one Inkscape layer per kind, styled, laid out on a page.

    Parameters
    ----------
    strokes_by_layer : Strokes, or dict label -> Strokes / list of (k, 2) arrays
        A Strokes gives one layer per (kind, hidden), hidden layers first; a dict gives one layer per
        entry, styled by its label as a kind (hidden when all its strokes are).
    style : see :func:`get_style` (default: the ``default`` preset)
    page : see :func:`get_page` (default: the image's own size, from ``Strokes.size``)
    metadata : title str, or dict with ``title``, ``command`` (str or list), ``options`` (dict),
        ``description``. Written as <title> and <desc> with the lines3d version; no timestamp.
    layers : list of (hidden, kind), optional
        The layers of a Strokes in drawing order, written even when empty (others present follow).

    Returns
    -------
    str : the SVG document (ends with a newline).
    """
    return svg_text(layout(strokes_by_layer, style, page, layers), metadata)


def svg_text(lay: Layout, metadata=None) -> str:
    """The SVG document of a :class:`Layout`."""
    import svgwrite
    from svgwrite.extensions import Inkscape

    st = lay.style
    root = lay.page.root_attributes()
    doc = svgwrite.Drawing(size=(root["width"], root["height"]), viewBox=root["viewBox"], profile="full",
                           debug=False)
    inkscape = Inkscape(doc)
    title, desc = _description(metadata)
    doc.set_desc(title=title, desc=desc)
    used = set()
    for L in lay.layers:
        ls = L.line
        attrs = {"fill": "none", "stroke": ls.color, "stroke_width": _fmt(ls.width),
                 "stroke_linecap": st.linecap, "stroke_linejoin": st.linejoin}
        suffix = " hidden" if L.hidden and "hidden" not in L.label else ""
        layer = inkscape.layer(label=L.label, id=_unique_id(L.label + suffix, used), **attrs)
        if ls.opacity < 1:
            layer["stroke-opacity"] = _fmt(ls.opacity)
        if L.dash:
            layer["stroke-dasharray"] = ",".join(_fmt(v) for v in L.dash)
        doc.add(layer)
        for pts, closed, width, opacity in L.items:
            el = _poly(doc, pts, closed)
            _style_el(el, ls, width, opacity)
            layer.add(el)
    return doc.tostring() + "\n"


def _poly(doc, pts, closed):
    if closed and len(pts) > 3:
        return _with_points(doc.polygon(), pts[:-1])
    return _with_points(doc.polyline(), pts)


def _with_points(el, pts):
    xy = _fmt_hundredths(np.asarray(pts, np.float64).reshape(-1))
    el.points = list(zip(xy[0::2], xy[1::2]))
    return el


def _style_el(el, ls: LineStyle, width, opacity):
    w, o = _fmt(width), _fmt(min(1.0, opacity))
    if w != _fmt(ls.width):
        el["stroke-width"] = w
    if o != _fmt(ls.opacity):
        el["stroke-opacity"] = o


# --- from a Drawing ---------------------------------------------------------------------------------


def _kind_list(drawing, kinds):
    if kinds is None:
        return list(drawing.kinds)
    names = [s for s in kinds.replace(" ", "").split(",") if s] if isinstance(kinds, str) else list(kinds)
    for k in names:
        if k not in drawing.kinds:
            raise OptionError(f"line kind {k!r} is not in this drawing; it has: {', '.join(drawing.kinds)}")
    return list(dict.fromkeys(names))


def plot_strokes(drawing, style=None, hidden=None, kinds=None, **process_options):
    """The strokes of a Drawing, processed for plotting: ``(Style, Strokes, layers, report)``.

    ``hidden`` (default: the style's ``hidden.show``) adds the hidden lines; ``kinds`` selects kinds;
    the style's ``min_strength`` drops weak strokes first; ``process_options`` go to
    :func:`lines3d.plot.process` (e.g. ``merge_kinds=True`` for one layer). ``layers`` lists every layer
    as ``(hidden, kind)`` in drawing order, empty ones included; ``report`` is process()'s.
    """
    from .plot import MERGED_KIND, Strokes, drop_weak, process

    st = get_style(style)
    show_hidden = st.hidden.show if hidden is None else bool(hidden)
    names = _kind_list(drawing, kinds)
    S = Strokes.from_drawing(drawing, names, "both" if show_hidden else False)
    if st.min_strength > 0:
        S = drop_weak(S, st.min_strength)
    S, report = process(S, **process_options)
    merged = process_options.get("merge_kinds")
    labels = [merged if isinstance(merged, str) else MERGED_KIND] if merged else names
    keys = ([(True, k) for k in labels] if show_hidden else []) + [(False, k) for k in labels]
    return st, S, keys, report


def plot_layout(drawing, style=None, page=None, hidden=None, kinds=None, **process_options) -> Layout:
    """:func:`plot_strokes` styled and placed on ``page`` (a :class:`Layout`)."""
    st, S, keys, _ = plot_strokes(drawing, style, hidden, kinds, **process_options)
    return layout(S, st, page, keys)


def plot_svg(drawing, style=None, page=None, metadata=None, hidden=None, kinds=None, **process_options) -> str:
    """SVG text of a Drawing, processed for plotting and styled (see :func:`plot_strokes`)."""
    return svg_text(plot_layout(drawing, style, page, hidden, kinds, **process_options), metadata)
