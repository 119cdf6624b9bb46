"""SVG output of Drawing.svg / to_svg / _repr_svg_ (the plotter-ready path: lines3d.plot.process and
lines3d.style): structure (vpype/Inkscape conventions), determinism, metadata and coordinates."""
import os
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import lines3d
from lines3d.plot import LOOSE, PRIORITY

SVG = "{http://www.w3.org/2000/svg}"
INK = "{http://www.inkscape.org/namespaces/inkscape}"
KINDS = ["contours", "creases", "boundaries"]
W, H = 640, 480
MM_PER_PX = 25.4 / 96
#: process() options that turn every step off: the SVG then holds the drawing's polylines as they are
RAW = dict(dedupe_tolerance=None, doubles_tolerance=None, merge_tolerance=None, min_length=0, simplify_tolerance=None, reversal_tolerance=None,
           order_strokes=False)


def _extract(lines=KINDS, visibility=True):
    mesh = lines3d.examples.mesh("vase")
    cam = lines3d.Camera.fit(mesh, direction=(0.3, 0.5, 1.0), width=W, height=H)
    return lines3d.extract(mesh, cam, lines=lines, visibility=visibility)


@pytest.fixture(scope="module")
def drawing():
    return _extract()


@pytest.fixture(scope="module")
def root(drawing):
    return ET.fromstring(drawing.svg())


def layers(root):
    return [g for g in root if g.tag == SVG + "g" and g.get(INK + "groupmode") == "layer"]


def elements(g):
    return [e for e in g if e.tag in (SVG + "polyline", SVG + "polygon")]


def parse_points(el):
    v = np.array([float(x) for x in re.split(r"[\s,]+", el.get("points").strip())]).reshape(-1, 2)
    return np.vstack([v, v[:1]]) if el.tag == SVG + "polygon" else v


def segment_distance(points, polylines):
    """(n,) distance of each point to the nearest segment of any polyline (list of (k, 2))."""
    segs = [(p[:-1], p[1:]) for p in polylines if len(p) > 1]
    if not segs:
        return np.full(len(points), np.inf)
    a = np.concatenate([s[0] for s in segs])
    b = np.concatenate([s[1] for s in segs])
    ab = b - a
    L2 = np.maximum((ab ** 2).sum(1), 1e-300)
    best = np.full(len(points), np.inf)
    for i in range(0, len(points), 256):
        p = points[i:i + 256]
        t = np.clip(((p[:, None] - a[None]) * ab[None]).sum(2) / L2[None], 0, 1)
        d = np.linalg.norm(p[:, None] - (a[None] + t[..., None] * ab[None]), axis=2)
        best[i:i + 256] = d.min(1)
    return best


def test_root_has_physical_size_and_pixel_viewbox(root):
    assert root.tag == SVG + "svg"
    for attr, px in (("width", W), ("height", H)):
        value = root.get(attr)
        assert value.endswith("mm"), f"{attr}={value!r} is not in mm"
        assert float(value[:-2]) == pytest.approx(px * MM_PER_PX, abs=0.006)
    assert root.get("viewBox") == f"0 0 {W} {H}"


def test_one_inkscape_layer_per_kind(drawing, root):
    assert [g.get(INK + "label") for g in layers(root)] == drawing.kinds == KINDS
    assert len(layers(root)) == len([g for g in root.iter(SVG + "g")]), "every group is a layer"
    ids = [g.get("id") for g in layers(root)]
    assert ids == ["layer-contours", "layer-creases", "layer-boundaries"]
    for g in layers(root):
        assert g.get("fill") == "none"
        assert g.get("stroke-dasharray") is None, "visible layers are not dashed"
    for el in root.iter():
        assert el.get("fill") in (None, "none"), f"{el.tag} has fill={el.get('fill')!r}"


def test_hidden_layers_only_when_asked_and_dashed(drawing):
    root = ET.fromstring(drawing.svg(hidden=True))
    labels = [g.get(INK + "label") for g in layers(root)]
    assert labels == [f"{k} (hidden)" for k in KINDS] + KINDS, "hidden layers first: they lie below"
    for g in layers(root):
        assert g.get("fill") == "none"
        dashed = g.get("stroke-dasharray") is not None
        assert dashed == g.get(INK + "label").endswith("(hidden)"), g.get(INK + "label")
    assert len(set(g.get("id") for g in layers(root))) == 6
    plain = [g.get(INK + "label") for g in layers(ET.fromstring(drawing.svg(hidden=False)))]
    assert not any("hidden" in s for s in plain)


@pytest.mark.parametrize("lines", [["contours"], ["boundaries", "creases"]])
def test_layers_follow_the_request_even_when_empty(lines):
    drawing = _extract(lines, visibility=False)
    root = ET.fromstring(drawing.svg(hidden=True))
    assert [g.get(INK + "label") for g in layers(root)] == [f"{k} (hidden)" for k in lines] + lines
    assert all(not elements(g) for g in layers(root)[:len(lines)]), "no hidden lines without visibility"


def test_merge_kinds_gives_one_layer(drawing):
    root = ET.fromstring(drawing.svg(merge_kinds=True))
    assert [g.get(INK + "label") for g in layers(root)] == ["lines"]
    one = sum(len(elements(g)) for g in layers(root))
    per_kind = sum(len(elements(g)) for g in layers(ET.fromstring(drawing.svg())))
    assert 0 < one <= per_kind, "joining across kinds never adds strokes"


def test_byte_identical_on_rerun(tmp_path, drawing):
    again = _extract()
    assert again.svg() == drawing.svg()
    assert again.svg(hidden=True, style="illustration", page="A4") == \
        drawing.svg(hidden=True, style="illustration", page="A4")
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    drawing.to_svg(a, hidden=True)
    again.to_svg(b, hidden=True)
    assert a.read_bytes() == b.read_bytes() == drawing.svg(hidden=True).encode("utf-8")
    assert not re.search(r"20\d\d-\d\d-\d\d|\d\d:\d\d:\d\d", a.read_text()), "no timestamps"


def test_metadata_title_options_and_version(drawing):
    root = ET.fromstring(drawing.svg(title="a vase", style="plotter", merge_kinds=True))
    assert root.find(SVG + "title").text == "a vase"
    desc = root.find(SVG + "desc").text.splitlines()
    assert desc[0] == f"lines3d {lines3d.__version__}"
    opts = __import__("json").loads(desc[1][len("options: "):])
    assert opts["lines"] == KINDS and opts["style"] == "plotter" and opts["merge_kinds"] is True
    assert opts["crease_angle"] == drawing.options["crease_angle"]
    assert opts["camera"]["eye"] == pytest.approx(list(drawing.camera.eye))
    root = ET.fromstring(drawing.svg(metadata={"title": "t", "command": ["lines3d", "draw", "x.obj"]}))
    assert "command: lines3d draw x.obj" in root.find(SVG + "desc").text


def test_raw_coordinates_are_the_projected_polylines(drawing):
    """With every processing step off, each SVG element is one polyline, projected, to 0.005 px."""
    root = ET.fromstring(drawing.svg(hidden=True, **RAW))
    by_label = {g.get(INK + "label"): g for g in layers(root)}
    cam = drawing.camera
    compared = 0
    for hidden in (False, True):
        for kind in KINDS:
            polys = [p for p in drawing.polylines(kind, hidden=hidden) if len(p)]
            els = elements(by_label[f"{kind} (hidden)" if hidden else kind])
            assert len(els) == len(polys), f"{kind}: {len(els)} SVG elements for {len(polys)} polylines"
            for el, p in zip(els, polys):
                xy, pts = cam.project(p), parse_points(el)
                assert pts.shape == xy.shape, f"{kind}: {pts.shape} vs {xy.shape}"
                assert np.abs(pts - xy).max() <= 0.005 + 1e-9, f"{kind}: off by {np.abs(pts - xy).max()} px"
                compared += len(pts)
    assert compared > 100


@pytest.mark.parametrize("doubles", [None, 1.0], ids=["no-doubles-step", "default"])
def test_processed_strokes_stay_on_the_lines_and_cover_them(drawing, doubles):
    """Default processing: every SVG vertex lies on its kind's projected polylines (within the 0.005 px
    rounding), and every polyline point is within the simplification tolerance (0.1 px) of the SVG
    strokes of its kind, or within 1 px of them where a stroke doubled back (trim_reversals), or
    (dedupe) near a higher-priority kind's. With the doubles step (drop_doubles, 1 px) a point may also
    be replaced by a parallel stroke of its kind within 1 px."""
    root = ET.fromstring(drawing.svg(doubles_tolerance=doubles))
    by_label = {g.get(INK + "label"): [parse_points(e) for e in elements(g)] for g in layers(root)}
    cam = drawing.camera
    for kind in KINDS:
        polys = [cam.project(p) for p in drawing.polylines(kind) if len(p)]
        drawn = by_label[kind]
        if drawn:
            d = segment_distance(np.concatenate(drawn), polys)
            assert d.max() <= 0.0075, f"{kind}: an SVG vertex {d.max():.4f} px off the lines"
        if not polys:
            continue
        pts = np.concatenate(polys)
        own = segment_distance(pts, drawn)
        near_own = own <= 1.0 + 0.0075
        higher = [k for k in PRIORITY[:PRIORITY.index(kind)] if k in by_label]
        gap = segment_distance(pts, [s for k in higher for s in by_label[k]])
        # a line coincident with a higher kind's is drawn once, by that kind: removed where within 1 px and
        # on while within LOOSE px alongside (dedupe's hysteresis); a line the kind draws twice is drawn
        # once (drop_doubles, 1 px); what is left of a cut line shorter than min_length (3 px) is dropped
        loose = LOOSE * 1.0
        assert np.all((own <= 1.0 + 3.0) | (gap <= loose + 3.0)), f"{kind}: {np.sum((own > 4) & (gap > 4))} points not drawn"
        assert np.mean(near_own | (gap <= loose + 0.0075)) >= 0.98, kind
        if doubles is None:
            assert np.mean((own <= 0.1 + 0.0075) | (gap <= loose + 0.0075)) >= 0.97, kind
        if kind == "contours":
            assert np.mean(near_own) >= (1.0 if doubles is None else 0.995), \
                "the first kind in the priority keeps its lines, each once"


def test_jupyter_repr_is_the_default_svg(drawing):
    text = drawing._repr_svg_()
    assert text == drawing.svg()
    root = ET.fromstring(text)
    assert root.get("viewBox") == f"0 0 {W} {H}" and len(layers(root)) == len(KINDS)


def test_bad_svg_options_raise_option_error(drawing):
    with pytest.raises(lines3d.OptionError, match="ridges"):
        drawing.svg(kinds=["ridges"])
    with pytest.raises(lines3d.OptionError, match="style"):
        drawing.svg(style="no-such-style")
    with pytest.raises(lines3d.OptionError, match="page"):
        drawing.svg(page="B7x")
    with pytest.raises(TypeError):
        drawing.svg(no_such_option=1)


def test_to_svg_bad_paths_raise_output_error_and_write_nothing(tmp_path, drawing):
    with pytest.raises(lines3d.OutputError):
        drawing.to_svg(tmp_path / "missing-dir" / "x.svg")
    with pytest.raises(lines3d.OutputError):
        drawing.to_svg(tmp_path)  # a directory
    assert os.listdir(tmp_path) == []
    keep = tmp_path / "keep.svg"
    keep.write_bytes(b"old")
    drawing.to_svg(keep)
    assert keep.read_bytes() == drawing.svg().encode("utf-8")
    assert sorted(os.listdir(tmp_path)) == ["keep.svg"], "no temporary files left behind"
