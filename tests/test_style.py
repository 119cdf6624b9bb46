"""Styles, page layout and the plotter SVG writer (lines3d.style)."""
import dataclasses
import json
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import lines3d
from conftest import shared_mesh
from lines3d.errors import OptionError
from lines3d.plot import Strokes, process
from lines3d.style import (PRESETS, LineStyle, Page, Style, get_page, get_style, plot_svg, render_svg, to_px)

SVG = "{http://www.w3.org/2000/svg}"
INK = "{http://www.inkscape.org/namespaces/inkscape}"
MM = 96 / 25.4


@pytest.fixture(scope="module")
def drawing():
    mesh = lines3d.examples.mesh("vase")
    cam = lines3d.Camera.fit(mesh, direction=(0.3, 0.5, 1.0), width=640, height=480)
    return lines3d.extract(mesh, cam, lines=["contours", "creases", "boundaries", "suggestive_contours"])


@pytest.fixture(scope="module")
def strokes(drawing):
    S, _ = process(Strokes.from_drawing(drawing, hidden="both"))
    return S


def layers(root):
    return [g for g in root if g.tag == SVG + "g" and g.get(INK + "groupmode") == "layer"]


def shapes(el):
    return [e for e in el.iter() if e.tag in (SVG + "polyline", SVG + "polygon")]


def points(el):
    v = np.array([float(x) for x in re.split(r"[\s,]+", el.get("points").strip())])
    return v.reshape(-1, 2)


def all_points(root):
    return np.concatenate([points(e) for e in shapes(root)])


# --- units and page ---------------------------------------------------------------------------------------


def test_lengths_with_units():
    assert to_px(3) == 3 and to_px("2px") == 2
    assert to_px("25.4mm") == pytest.approx(96) and to_px("1in") == 96 and to_px("2.54cm") == pytest.approx(96)
    for bad in ("3 furlongs", "mm", None, True, [1]):
        with pytest.raises(OptionError):
            to_px(bad)


@pytest.mark.parametrize("size, orientation, attrs", [
    ("A4", None, {"width": "210mm", "height": "297mm", "viewBox": "0 0 793.7 1122.5"}),
    ("A4", "landscape", {"width": "297mm", "height": "210mm", "viewBox": "0 0 1122.5 793.7"}),
    ("a3", "portrait", {"width": "297mm", "height": "420mm", "viewBox": "0 0 1122.5 1587.4"}),
    ("letter", None, {"width": "8.5in", "height": "11in", "viewBox": "0 0 816 1056"}),
    ("letter", "landscape", {"width": "11in", "height": "8.5in", "viewBox": "0 0 1056 816"}),
    ("300x200mm", None, {"width": "300mm", "height": "200mm", "viewBox": "0 0 1133.9 755.9"}),
    ("300x200mm", "portrait", {"width": "200mm", "height": "300mm", "viewBox": "0 0 755.9 1133.9"}),
    ("8x10in", None, {"width": "8in", "height": "10in", "viewBox": "0 0 768 960"}),
    ("20cmx10cm", None, {"width": "20cm", "height": "10cm", "viewBox": "0 0 755.9 378"}),
    ("640x480", None, {"width": "640px", "height": "480px", "viewBox": "0 0 640 480"}),
])
def test_page_root_attributes(size, orientation, attrs):
    assert get_page(size, orientation).root_attributes() == attrs


def test_bad_pages_raise_option_error():
    for kw in ({"spec": "B7"}, {"spec": "10x"}, {"spec": "0x10mm"}, {"spec": "A4", "orientation": "sideways"},
               {"spec": "A4", "margin": "-1mm"}, {"spec": "A4", "margin": "106mm"}, {"spec": "A4", "fit": "stretch"},
               {"spec": 42}):
        with pytest.raises(OptionError):
            get_page(**kw)


def test_transform_fits_and_centres_a_box():
    page = get_page("A4", margin="10mm")
    s, (tx, ty) = page.transform((100, 50, 300, 450))  # 200 x 400 px: height-bound on A4
    inner_h = page.height - 2 * 10 * MM
    assert s == pytest.approx(inner_h / 400)
    assert s * 200 + tx == pytest.approx(page.width / 2) and s * 250 + ty == pytest.approx(page.height / 2)
    assert s * 50 + ty == pytest.approx(10 * MM)
    assert get_page("A4", fit="center").transform((0, 0, 10, 10)) == (1.0, (page.width / 2 - 5, page.height / 2 - 5))
    assert Page.image(640, 480).transform((3, 4, 50, 60)) == (1.0, (0.0, 0.0))


@pytest.mark.parametrize("size, orientation", [("A4", "portrait"), ("A4", "landscape"), ("letter", "portrait"),
                                               ("letter", "landscape"), ("300x120mm", None), ("5x5in", None)])
def test_strokes_sit_inside_the_margins(strokes, size, orientation):
    page = get_page(size, orientation, margin="12mm")
    root = ET.fromstring(render_svg(strokes, "plotter", page))
    vb = [float(v) for v in root.get("viewBox").split()]
    assert vb[2:] == pytest.approx([page.width, page.height])
    xy = all_points(root)
    half = PRESETS["plotter"].default.width / 2
    m = 12 * MM + half
    assert xy[:, 0].min() >= m - 0.01 and xy[:, 0].max() <= page.width - m + 0.01
    assert xy[:, 1].min() >= m - 0.01 and xy[:, 1].max() <= page.height - m + 0.01
    # fitted: the box touches the margins on its tighter axis, and is centred on both
    lo, hi = xy.min(0), xy.max(0)
    gaps = np.r_[lo - m, np.array([page.width, page.height]) - m - hi]
    assert min(gaps[[0, 2]].max(), gaps[[1, 3]].max()) < 0.02
    assert (lo + hi) / 2 == pytest.approx([page.width / 2, page.height / 2], abs=0.02)


def test_default_page_is_the_image_at_96_dpi(drawing, strokes):
    root = ET.fromstring(render_svg(strokes))
    assert root.get("width") == "169.33mm" and root.get("height") == "127mm"
    assert root.get("viewBox") == "0 0 640 480"
    xy = all_points(root)
    vis = strokes.select(~strokes.hidden)
    assert np.allclose(np.sort(xy[:, 0])[[0, -1]], np.sort(vis.points[:, 0])[[0, -1]], atol=0.006)


# --- styles -----------------------------------------------------------------------------------------------


def layer_map(root):
    return {g.get(INK + "label"): g for g in layers(root)}


def test_plotter_preset_is_one_black_pen(drawing, strokes):
    root = ET.fromstring(render_svg(strokes.select(~strokes.hidden), "plotter", "A4"))
    ls = layers(root)
    visible_kinds = [k for k in strokes.kinds if (strokes.kind[~strokes.hidden] == k).any()]
    assert [g.get(INK + "label") for g in ls] == visible_kinds
    for g in ls:
        assert g.get("stroke") == "#000000" and g.get("stroke-width") == "1.13"  # 0.3 mm
        assert g.get("fill") == "none" and g.get("stroke-opacity") is None
    for el in root.iter():
        assert el.get("stroke-opacity") is None and el.get("opacity") is None
        if el.tag in (SVG + "polyline", SVG + "polygon"):
            assert el.get("stroke-width") is None and el.get("stroke") is None
    # strength decides whether a stroke is drawn at all
    weak = Strokes.from_list([[[0, 0], [50, 0]], [[0, 10], [50, 10]]], kind="contours",
                             attrs={"strength": [np.array([0.1, 0.15]), np.array([0.1, 0.9])]})
    assert len(shapes(ET.fromstring(render_svg(weak, "plotter")))) == 1


def test_default_preset_matches_the_svg_writer_colours(strokes):
    root = ET.fromstring(render_svg(strokes.select(~strokes.hidden), "default"))
    g = layer_map(root)
    assert g["contours"].get("stroke") == "#000000" and g["contours"].get("stroke-width") == "1.6"
    assert g["suggestive_contours"].get("stroke") == "#333333"
    assert any(e.get("stroke-opacity") for e in shapes(root)), "opacity by strength"


def test_illustration_preset_varies_width_and_opacity(strokes):
    root = ET.fromstring(render_svg(strokes.select(~strokes.hidden), "illustration"))
    g = layer_map(root)
    base = float(g["contours"].get("stroke-width"))
    assert base == 2.4
    widths = [float(e.get("stroke-width")) for e in shapes(g["contours"]) if e.get("stroke-width")]
    assert widths and min(widths) < 0.5 * base and max(widths) <= base + 1e-9, "tapered, by strength and depth"
    assert len(set(widths)) >= 3
    assert any(e.get("stroke-opacity") for e in shapes(root))


def test_debug_preset_gives_each_kind_its_colour(strokes):
    root = ET.fromstring(render_svg(strokes.select(~strokes.hidden), "debug"))
    colours = [g.get("stroke") for g in layers(root)]
    assert len(set(colours)) == len(colours) == len(layers(root)) >= 3


def test_hidden_lines_get_their_own_dashed_light_layers(strokes):
    st = get_style({"preset": "default", "hidden": {"show": True}})
    root = ET.fromstring(render_svg(strokes, st))
    labels = [g.get(INK + "label") for g in layers(root)]
    hidden = [lab for lab in labels if lab.endswith("(hidden)")]
    assert hidden and labels[:len(hidden)] == hidden, "hidden layers first (below)"
    for g in layers(root):
        is_hidden = g.get(INK + "label").endswith("(hidden)")
        assert (g.get("stroke-dasharray") == "4,3") == is_hidden
        if is_hidden:
            assert float(g.get("stroke-opacity")) == 0.35
    ids = [g.get("id") for g in layers(root)]
    assert len(set(ids)) == len(ids)
    # the plotter cuts hidden lines into real dashes instead of relying on stroke-dasharray
    pr = ET.fromstring(render_svg(strokes, "plotter"))
    hid = [g for g in layers(pr) if g.get(INK + "label").endswith("(hidden)")]
    assert all(g.get("stroke-dasharray") is None for g in hid)
    n_in = int(strokes.hidden.sum())
    assert sum(len(shapes(g)) for g in hid) > 2 * n_in
    seg = np.concatenate([np.linalg.norm(np.diff(points(e), axis=0), axis=1).sum(keepdims=True)
                          for g in hid for e in shapes(g)])
    assert np.median(seg) == pytest.approx(1.5 * MM, rel=0.05), "dashes of 1.5 mm"


def test_style_from_dict_dataclass_and_files(tmp_path, strokes):
    toml = tmp_path / "pen.toml"
    toml.write_text('preset = "plotter"\nwidth = "0.5mm"\nmin_strength = 0\n\n[kinds.contours]\n'
                    'color = "#FF0000"\nwidth = 3\n\n[hidden]\nshow = true\ndash = "2mm, 1mm"\n')
    js = tmp_path / "pen.json"
    js.write_text(json.dumps({"preset": "plotter", "width": "0.5mm", "min_strength": 0,
                              "kinds": {"contours": {"color": "#FF0000", "width": 3}},
                              "hidden": {"show": True, "dash": "2mm, 1mm"}}))
    a, b = get_style(str(toml)), get_style(js)
    assert dataclasses.replace(a, name="x") == dataclasses.replace(b, name="x")
    assert a.name == "pen"
    assert a.line("contours") == LineStyle("#ff0000", 3.0, 1.0, None)
    assert a.line("creases").width == pytest.approx(0.5 * MM) and a.hidden.show and a.min_strength == 0
    assert a.hidden.dash == pytest.approx((2 * MM, MM))
    g = layer_map(ET.fromstring(render_svg(strokes.select(~strokes.hidden), a)))
    assert g["contours"].get("stroke") == "#ff0000" and g["contours"].get("stroke-width") == "3"
    assert g["creases"].get("stroke-width") == "1.89"
    # from Python: a dict, or a Style changed with dataclasses.replace; to_dict reads back
    c = get_style({"preset": "debug", "kinds": {"creases": {"opacity": 0.5}}})
    assert c.line("creases") == LineStyle("#8c564b", 1.0, 0.5, None)
    d = dataclasses.replace(PRESETS["plotter"], min_strength=0.5)
    assert get_style(d) is d
    assert Style.from_dict(c.to_dict()) == dataclasses.replace(c, name=c.name)


@pytest.mark.parametrize("spec, match", [
    ({"color": "#12"}, "color"), ({"kinds": {"contours": {"colour": "blurple"}}}, "color"),
    ({"width": -1}, "width"), ({"width": "3furlongs"}, "width"), ({"opacity": 2}, "opacity"),
    ({"widht": 1}, "unknown style key 'widht'"), ({"kinds": {"contour": {}}}, "unknown kind 'contour'"),
    ({"kinds": {"contours": {"size": 1}}}, "unknown style key"), ({"preset": "fancy"}, "preset"),
    ({"levels": 1}, "levels"), ({"taper": -2}, "taper"), ({"hidden": {"dashes": "dots"}}, "dashes"),
    ({"hidden": {"show": "yes"}}, "show"), ({"dash": "4,-3"}, "dash"), ({"linecap": "pointy"}, "linecap"),
    ({"min_strength": 1.5}, "min_strength"), ({"kinds": []}, "kinds"),
])
def test_bad_style_values_raise_option_error(spec, match):
    with pytest.raises(OptionError, match=match):
        get_style(spec)


def test_bad_style_files_and_specs(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("width = \n")
    with pytest.raises(OptionError, match="not valid TOML"):
        get_style(bad)
    with pytest.raises(OptionError, match="cannot read"):
        get_style(tmp_path / "missing.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(OptionError, match="table/object"):
        get_style(tmp_path / "list.json")
    for spec in ("fancy", 3, tmp_path / "style.yaml"):
        with pytest.raises(OptionError):
            get_style(spec)
    assert issubclass(OptionError, ValueError)


# --- the document -----------------------------------------------------------------------------------------


def test_layers_metadata_and_escaping(strokes):
    title = 'bunny <&> "quoted" \u00e9'
    meta = {"title": title, "command": ["lines3d", "draw", "a&b.obj", "--style", "<plotter>"],
            "options": {"page": "A4", "merge_kinds": False}}
    text = render_svg({"contours & <stuff>": strokes.select(strokes.kind == "contours"),
                       "contours & [stuff]": strokes.select(strokes.kind == "creases")}, "plotter", "A4", meta)
    root = ET.fromstring(text)
    assert root.find(SVG + "title").text == title
    desc = root.find(SVG + "desc").text
    assert f"lines3d {lines3d.__version__}" in desc and "draw 'a&b.obj' --style '<plotter>'" in desc, "quoted as a shell would"
    assert '"merge_kinds": false' in desc and '"page": "A4"' in desc
    labels = [g.get(INK + "label") for g in layers(root)]
    assert labels == ["contours & <stuff>", "contours & [stuff]"]
    ids = [g.get("id") for g in layers(root)]
    assert len(set(ids)) == 2 and all(re.fullmatch(r"[A-Za-z][A-Za-z0-9_-]*", i) for i in ids)
    assert not re.search(r"20\d\d-\d\d-\d\d|\d\d:\d\d:\d\d", text), "no timestamps"
    with pytest.raises(OptionError, match="metadata"):
        render_svg(strokes, metadata={"author": "me"})


def test_byte_identical_reruns(drawing):
    a = plot_svg(drawing, "illustration", "A4", {"title": "vase"}, hidden=True)
    b = plot_svg(drawing, "illustration", "A4", {"title": "vase"}, hidden=True)
    assert a == b
    # and in a fresh interpreter with another hash seed
    code = ("import sys, lines3d; from lines3d.style import plot_svg\n"
            "m = lines3d.examples.mesh('vase')\n"
            "c = lines3d.Camera.fit(m, direction=(0.3, 0.5, 1.0), width=640, height=480)\n"
            "d = lines3d.extract(m, c, lines=['contours', 'creases', 'boundaries', 'suggestive_contours'])\n"
            "sys.stdout.write(plot_svg(d, 'illustration', 'A4', {'title': 'vase'}, hidden=True))\n")
    env = dict(os.environ, PYTHONHASHSEED="12345")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout
    assert out == a


def test_bunny_plotter_a4(tmp_path):
    mesh = lines3d.load(shared_mesh("stanford-bunny.obj"))
    cam = lines3d.Camera.fit(mesh, direction=(0.45, 0.35, 1.0), width=800, height=600)
    d = lines3d.extract(mesh, cam, lines=["contours", "creases", "boundaries", "suggestive_contours"])
    text = plot_svg(d, "plotter", "A4", {"title": "Stanford bunny"})
    root = ET.fromstring(text)
    assert root.get("width") == "210mm" and root.get("viewBox") == "0 0 793.7 1122.5"
    xy = all_points(root)
    assert xy.min() >= 10 * MM and (xy.max(0) <= [793.7 - 10 * MM, 1122.5 - 10 * MM]).all()
    assert text == plot_svg(d, "plotter", "A4", {"title": "Stanford bunny"})


def test_point_coordinates_are_rounded_to_hundredths_then_written_as_numbers_are():
    from lines3d.style import _fmt, _fmt_hundredths

    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(-2000, 2000, 5000), np.round(rng.uniform(-50, 50, 500), 1),
                        [0.0, -0.0, -0.004, 0.004, 0.005, -0.005, 0.015, 1.005, 2.675, 99.995, -99.995, 1e6 + 0.25]])
    assert _fmt_hundredths(x) == [_fmt(np.round(v, 2) + 0.0) for v in x]  # + 0.0: no "-0"
