"""The drawing's outputs through Drawing.svg/png/json/save: page geometry, styles, PNG size and
content, the JSON schema and its coordinates, vpype round trips, and the bunny's plotting targets."""
import io
import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import lines3d
from conftest import shared_mesh
from lines3d.plot import stats

SVG = "{http://www.w3.org/2000/svg}"
INK = "{http://www.inkscape.org/namespaces/inkscape}"
MM = 96 / 25.4
KINDS = ["contours", "creases", "boundaries", "suggestive_contours"]


@pytest.fixture(scope="module")
def drawing():
    mesh = lines3d.examples.mesh("vase")
    cam = lines3d.Camera.fit(mesh, direction=(0.3, 0.5, 1.0), width=640, height=480)
    return lines3d.extract(mesh, cam, lines=KINDS)


def layers(root):
    return [g for g in root if g.tag == SVG + "g" and g.get(INK + "groupmode") == "layer"]


def shapes(el):
    return [e for e in el.iter() if e.tag in (SVG + "polyline", SVG + "polygon")]


def points(el):
    v = np.array([float(x) for x in re.split(r"[\s,]+", el.get("points").strip())]).reshape(-1, 2)
    return np.vstack([v, v[:1]]) if el.tag == SVG + "polygon" else v


def all_points(root):
    return np.concatenate([points(e) for e in shapes(root)])


# --- page ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("page,orientation,margin,size", [("A4", None, "10mm", (793.7, 1122.5)),
                                                          ("A4", "landscape", "25mm", (1122.5, 793.7)),
                                                          ("8x10in", None, "0.5in", (768, 960)),
                                                          ("300x100mm", None, "5mm", (1133.9, 377.95))])
def test_drawing_is_fitted_and_centred_inside_the_margins(drawing, page, orientation, margin, size):
    from lines3d.style import get_page

    pg = get_page(page, orientation, margin)
    root = ET.fromstring(drawing.svg(style="plotter", page=pg))
    W, H = (float(v) for v in root.get("viewBox").split()[2:])
    assert (W, H) == pytest.approx(size, abs=0.06)
    xy = all_points(root)
    m = pg.margin
    pad = 0.5 * 0.3 * MM  # half the plotter pen: the ink stays inside
    lo, hi = xy.min(0), xy.max(0)
    assert (lo >= m + pad - 0.006).all() and (hi <= np.array([W, H]) - m - pad + 0.006).all()
    # "contain": one axis fills the space inside the margins, and the drawing is centred
    fill = (hi - lo) / (np.array([W, H]) - 2 * (m + pad))
    assert fill.max() == pytest.approx(1.0, abs=0.002) and fill.min() <= 1.0 + 1e-3
    assert (lo + hi) / 2 == pytest.approx([W / 2, H / 2], abs=0.01)


def test_default_page_is_the_image_and_other_fits(drawing):
    root = ET.fromstring(drawing.svg())
    assert (root.get("width"), root.get("height"), root.get("viewBox")) == ("169.33mm", "127mm", "0 0 640 480")
    from lines3d.style import get_page

    raw = all_points(ET.fromstring(drawing.svg()))
    centred = all_points(ET.fromstring(drawing.svg(page=get_page("A4", fit="center"))))
    # centre at scale 1: a pure translation of the image-px drawing
    shift = centred.mean(0) - raw.mean(0)
    assert np.abs(centred - raw - shift).max() <= 0.011
    lo, hi = centred.min(0), centred.max(0)
    assert (lo + hi) / 2 == pytest.approx([793.7 / 2, 1122.5 / 2], abs=0.01)


# --- styles -------------------------------------------------------------------------------------------------


def test_styles_from_python_and_files_set_the_layer_attributes(drawing, tmp_path):
    spec = {"preset": "plotter", "kinds": {"contours": {"color": "#ff0000", "width": "0.5mm"}}}
    (tmp_path / "s.json").write_text(json.dumps(spec))
    (tmp_path / "s.toml").write_text('preset = "plotter"\n[kinds.contours]\ncolor = "#ff0000"\nwidth = "0.5mm"\n')
    texts = [drawing.svg(style=s) for s in (spec, tmp_path / "s.json", str(tmp_path / "s.toml"))]
    roots = [ET.fromstring(t) for t in texts]
    for root in roots:
        g = {x.get(INK + "label"): x for x in layers(root)}
        assert g["contours"].get("stroke") == "#ff0000" and g["contours"].get("stroke-width") == "1.89"
        assert g["creases"].get("stroke") == "#000000" and g["creases"].get("stroke-width") == "1.13"
        assert not any(e.get("stroke-opacity") or e.get("stroke-width") for e in shapes(root)), "one pen"
    assert [[e.get("points") for e in shapes(r)] for r in roots[1:]] == [[e.get("points") for e in shapes(roots[0])]] * 2


def test_debug_preset_colours_each_kind_and_hidden_layers_are_dashed(drawing):
    from lines3d.style import PRESETS

    root = ET.fromstring(drawing.svg(style="debug", hidden=True))
    for g in layers(root):
        label = g.get(INK + "label")
        kind = label.replace(" (hidden)", "")
        assert g.get("stroke") == PRESETS["debug"].kinds[kind].color
        assert (g.get("stroke-dasharray") is not None) == label.endswith("(hidden)")
        if label.endswith("(hidden)"):
            assert float(g.get("stroke-opacity")) == pytest.approx(0.5)


def test_plotter_hidden_lines_are_real_dashes(drawing):
    """The plotter preset cuts hidden strokes into dash strokes (1.5 mm on, 1 mm off)."""
    root = ET.fromstring(drawing.svg(style="plotter", hidden=True))
    hidden = [g for g in layers(root) if g.get(INK + "label").endswith("(hidden)")]
    dashes = [points(e) for g in hidden for e in shapes(g)]
    assert len(dashes) > 10 and all(g.get("stroke-dasharray") is None for g in hidden)
    lengths = np.array([np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in dashes])
    assert np.median(lengths) == pytest.approx(1.5 * MM, rel=0.05) and lengths.max() <= 1.5 * MM * 1.02


# --- PNG ----------------------------------------------------------------------------------------------------


def test_png_decodes_at_the_page_size_and_draws_the_svg_strokes(drawing, tmp_path):
    from PIL import Image

    assert Image.open(io.BytesIO(drawing.png())).size == (640, 480)
    assert Image.open(io.BytesIO(drawing.png(page="A4"))).size == (794, 1123)  # 793.7 x 1122.5 px, rounded up
    assert Image.open(io.BytesIO(drawing.png(scale=0.5))).size == (320, 240)
    drawing.to_png(tmp_path / "a.png", style="plotter")
    img = np.asarray(Image.open(tmp_path / "a.png").convert("L"))
    lay = drawing.layout(style="plotter")
    pts = np.concatenate([p for L in lay.layers for p, *_ in L.items])
    ij = np.clip(np.round(pts).astype(int), 0, [639, 479])
    near = np.min([img[np.clip(ij[:, 1] + dy, 0, 479), np.clip(ij[:, 0] + dx, 0, 639)]
                   for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)
    assert np.mean(near < 128) >= 0.99, "ink at the strokes' points"
    far = np.ones(img.shape, bool)
    for dy in range(-3, 4):
        for dx in range(-3, 4):
            far[np.clip(ij[:, 1] + dy, 0, 479), np.clip(ij[:, 0] + dx, 0, 639)] = False
    assert np.mean(img[far] > 250) > 0.995, "white paper away from them"
    assert drawing.png(style="plotter") == (tmp_path / "a.png").read_bytes(), "deterministic"


# --- JSON ---------------------------------------------------------------------------------------------------


def test_json_validates_and_its_world_points_project_to_its_pixels(drawing):
    jsonschema = pytest.importorskip("jsonschema")
    from lines3d.jsonio import schema

    text = drawing.json(hidden=True, title="vase")
    doc = json.loads(text)
    jsonschema.validate(doc, schema())
    assert doc["title"] == "vase" and doc["lines3d_version"] == lines3d.__version__
    assert [(L["kind"], L["hidden"]) for L in doc["layers"]] == [(k, h) for h in (True, False) for k in KINDS]
    cam = lines3d.Camera(doc["camera"]["eye"], doc["camera"]["target"], doc["camera"]["up"],
                         fov=doc["camera"]["fov"], width=doc["image"]["width"], height=doc["image"]["height"])
    n = 0
    for L in doc["layers"]:
        for st in L["strokes"]:
            px, world = np.array(st["pixels"]), np.array(st["world"])
            assert np.abs(cam.project(world) - px).max() <= 0.01
            assert len(st["attributes"]["strength"]) == len(px) == len(st["attributes"]["depth"])
            assert np.allclose(cam.to_view(world)[:, 2], st["attributes"]["depth"], rtol=1e-5, atol=1e-6)
            if st["closed"]:
                assert px[0].tolist() == px[-1].tolist()
            n += len(px)
    assert n > 300
    # the same strokes as the SVG, layer for layer
    root = ET.fromstring(drawing.svg(hidden=True))
    assert [len(shapes(g)) for g in layers(root)] == [len(L["strokes"]) for L in doc["layers"]]
    assert [g.get("id") for g in layers(root)] == [L["id"] for L in doc["layers"]]
    assert text == drawing.json(hidden=True, title="vase"), "byte-identical reruns"
    bad = dict(doc, layers=[dict(doc["layers"][0], hidden="no")])
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema())


def test_save_picks_the_format_by_extension(drawing, tmp_path):
    for ext in ("svg", "png", "json"):
        drawing.save(tmp_path / f"d.{ext}")
    assert (tmp_path / "d.svg").read_text() == drawing.svg()
    assert (tmp_path / "d.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "d.json").read_text())["format"] == "lines3d-strokes"
    with pytest.raises(lines3d.OptionError, match="pdf"):
        drawing.save(tmp_path / "d.pdf")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.json", "d.png", "d.svg"]


# --- Jupyter ------------------------------------------------------------------------------------------------


def test_jupyter_displays_the_svg(drawing):
    text = drawing._repr_svg_()
    assert text.startswith("<svg") and text == drawing.svg()
    IPython = pytest.importorskip("IPython")
    from IPython.core.formatters import SVGFormatter

    assert SVGFormatter()(drawing) == text


# --- vpype --------------------------------------------------------------------------------------------------


def test_importing_lines3d_does_not_import_vpype():
    code = ("import sys, lines3d, lines3d.cli, lines3d.style, lines3d.plot, lines3d.jsonio\n"
            "print(any(m.split('.')[0] in ('vpype', 'vpype_cli', 'click') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_vpype_reads_one_layer_per_kind(drawing, tmp_path):
    vp = pytest.importorskip("vpype")
    path = tmp_path / "d.svg"
    drawing.to_svg(path, hidden=True, style="plotter", page="A4")
    doc = vp.read_multilayer_svg(str(path), quantization=0.1)
    root = ET.parse(path).getroot()
    ours = [(g.get(INK + "label"), shapes(g)) for g in layers(root)]
    nonempty = [(label, els) for label, els in ours if els]
    assert len(doc.layers) == len(nonempty) >= 5
    got = [doc.layers[lid] for lid in sorted(doc.layers)]
    assert [lc.property("vp_name") for lc in got] == [label for label, _ in nonempty]
    for lc, (label, els) in zip(got, nonempty):
        assert len(lc) == len(els), label
        ours_len = sum(np.linalg.norm(np.diff(points(e), axis=0), axis=1).sum() for e in els)
        assert lc.length() == pytest.approx(ours_len, rel=1e-3), label
    assert doc.page_size == pytest.approx((793.7, 1122.5), abs=0.1)


def test_vpype_plugin_adds_a_layer_per_kind(drawing):
    pytest.importorskip("vpype")
    import vpype_cli

    mesh = lines3d.examples.mesh("vase")
    doc = vpype_cli.execute("lines3d --size 640x480 --direction 0.3,0.5,1 --lines "
                            "contours,creases,boundaries,suggestive_contours --hidden vase")
    S = drawing.strokes(hidden=True, style="plotter")
    keys = list(dict.fromkeys(zip(S.hidden.tolist(), S.kind.tolist())))
    names = [f"{k} (hidden)" if h else k for h, k in keys]
    got = [doc.layers[lid] for lid in sorted(doc.layers)]
    assert [lc.property("vp_name") for lc in got] == names
    for lc, (h, k) in zip(got, keys):
        T = S.select((S.kind == k) & (S.hidden == h))
        assert len(lc) == len(T) and lc.length() == pytest.approx(T.lengths().sum(), rel=1e-9)
    assert doc.page_size == (640.0, 480.0)
    with pytest.raises(Exception, match="bogus"):
        vpype_cli.execute("lines3d --lines bogus vase")
    del mesh


# --- the bunny: the plotting targets through the default path -----------------------------------------


@pytest.fixture(scope="module")
def bunny_svg(tmp_path_factory):
    path = shared_mesh("stanford-bunny.obj")
    out = tmp_path_factory.mktemp("bunny") / "bunny.svg"
    r = subprocess.run([sys.executable, "-m", "lines3d", "draw", path, "-o", out], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    return out


def svg_stats(root):
    """Stroke statistics of an SVG in document order: (points per stroke, lengths, pen-up travel)."""
    strokes = [points(e) for e in shapes(root)]
    lengths = np.array([np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in strokes])
    travel = sum(np.linalg.norm(b[0] - a[-1]) for a, b in zip(strokes[:-1], strokes[1:]))
    return np.array([len(p) for p in strokes]), lengths, travel


def test_bunny_default_svg_stroke_targets(bunny_svg):
    counts, lengths, travel = svg_stats(ET.parse(bunny_svg).getroot())
    ratio, mean_points, short = travel / lengths.sum(), counts.mean(), np.mean(lengths < 2)
    print(f"\nbunny default SVG: {len(counts)} strokes, travel/drawn {ratio:.3f}, {mean_points:.1f} points/stroke, "
          f"{short:.1%} < 2 px")
    assert mean_points >= 8
    assert short <= 0.05
    assert ratio <= TRAVEL_GATE


#: The issue's target. The default kinds include creases; the scan-noise filter (crease_min_length) leaves the
#: few long crease networks, and the default output measures 0.22 (0.52 before the filter).
TRAVEL_GATE = 0.3


def test_bunny_contours_meet_the_travel_target():
    mesh = lines3d.load(shared_mesh("stanford-bunny.obj"))
    cam = lines3d.Camera.fit(mesh, direction=(0.45, 0.35, 1.0), width=800, height=600)
    d = lines3d.extract(mesh, cam, lines=["contours", "boundaries"])
    counts, lengths, travel = svg_stats(ET.fromstring(d.svg()))
    assert travel / lengths.sum() <= 0.3 and counts.mean() >= 8 and np.mean(lengths < 2) <= 0.05
