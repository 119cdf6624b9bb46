"""SVG output: structure (vpype/Inkscape conventions), determinism and coordinates."""
import os
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import lines3d

SVG = "{http://www.w3.org/2000/svg}"
INK = "{http://www.inkscape.org/namespaces/inkscape}"
KINDS = ["contours", "creases", "boundaries"]
W, H = 640, 480
MM_PER_PX = 25.4 / 96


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


def parse_points(text):
    v = np.array([float(x) for x in re.split(r"[\s,]+", text.strip())])
    return v.reshape(-1, 2)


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
    for g in layers(root):
        assert g.get("fill") == "none"
        assert g.get("stroke-dasharray") is None, "visible layers are not dashed"
    for el in root.iter():
        assert el.get("fill") in (None, "none"), f"{el.tag} has fill={el.get('fill')!r}"


def test_hidden_layers_only_when_asked_and_dashed(drawing):
    root = ET.fromstring(drawing.svg(hidden=True))
    labels = [g.get(INK + "label") for g in layers(root)]
    assert sorted(labels) == sorted(KINDS + [f"{k} (hidden)" for k in KINDS])
    for g in layers(root):
        assert g.get("fill") == "none"
        dashed = g.get("stroke-dasharray") is not None
        assert dashed == g.get(INK + "label").endswith("(hidden)"), g.get(INK + "label")
    plain = [g.get(INK + "label") for g in layers(ET.fromstring(drawing.svg(hidden=False)))]
    assert not any("hidden" in s for s in plain)


@pytest.mark.parametrize("lines", [["contours"], ["boundaries", "creases"]])
def test_layers_follow_the_request_even_when_empty(lines):
    drawing = _extract(lines, visibility=False)
    root = ET.fromstring(drawing.svg())
    assert [g.get(INK + "label") for g in layers(root)] == lines


def test_byte_identical_on_rerun(tmp_path, drawing):
    again = _extract()
    assert again.svg() == drawing.svg()
    assert again.svg(hidden=True) == drawing.svg(hidden=True)
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    drawing.to_svg(a, hidden=True)
    again.to_svg(b, hidden=True)
    assert a.read_bytes() == b.read_bytes() == drawing.svg(hidden=True).encode("utf-8")
    assert not re.search(r"20\d\d-\d\d-\d\d", a.read_text()), "no timestamps"


@pytest.mark.parametrize("hidden", [False, True])
def test_coordinates_are_the_projected_polylines(drawing, hidden):
    root = ET.fromstring(drawing.svg(hidden=True))
    by_label = {g.get(INK + "label"): g for g in layers(root)}
    cam = drawing.camera
    compared = 0
    for kind in KINDS:
        polys = drawing.polylines(kind, hidden=hidden)
        polys = [p for p in polys if len(p)]
        els = [e for e in by_label[f"{kind} (hidden)" if hidden else kind]
               if e.tag in (SVG + "polyline", SVG + "polygon")]
        assert len(els) == len(polys), f"{kind}: {len(els)} SVG elements for {len(polys)} polylines"
        for el, p in zip(els, polys):
            xy = cam.project(p)
            if el.tag == SVG + "polygon":  # a loop: its repeated end point is implied
                assert np.allclose(p[0], p[-1], rtol=0, atol=1e-12)
                xy = xy[:-1]
            pts = parse_points(el.get("points"))
            assert pts.shape == xy.shape, f"{kind}: {pts.shape} vs {xy.shape}"
            assert np.abs(pts - xy).max() <= 0.005 + 1e-9, f"{kind}: off by {np.abs(pts - xy).max()} px"
            compared += len(pts)
    assert compared > 100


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
