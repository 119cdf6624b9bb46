"""The command line: `python -m lines3d draw/kinds`, and how it fails on bad input.

Bad input must give exit code 2, exactly one line on stderr, no traceback, no
output file, and leave an existing output file byte-identical.
"""
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
import xml.etree.ElementTree as ET

import numpy as np
import pytest

SVG = "{http://www.w3.org/2000/svg}"
INK = "{http://www.inkscape.org/namespaces/inkscape}"
SENTINEL = b"<svg>previous drawing, must survive</svg>\n"


def _env():
    env = dict(os.environ)
    env.pop("LINES3D_DEBUG", None)
    # Byte-compile imports once into a cache outside the repository: with PYTHONDONTWRITEBYTECODE
    # every child would recompile trimesh/scipy (~0.4 s per run).
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = os.path.join(tempfile.gettempdir(), f"lines3d-tests-pycache-{os.getuid()}")
    return env


def run(*args, cwd):
    return subprocess.run([sys.executable, "-m", "lines3d", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, env=_env(), timeout=120)


def layer_labels(path):
    root = ET.parse(path).getroot()
    assert root.tag == SVG + "svg"
    return [g.get(INK + "label") for g in root if g.get(INK + "groupmode") == "layer"]


# --- files ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def files(tmp_path_factory):
    import trimesh

    d = tmp_path_factory.mktemp("cli-inputs")
    m = trimesh.creation.icosphere(subdivisions=2)
    m.export(d / "good.off")
    m.export(d / "good.ply")                      # binary
    m.export(d / "ascii.ply", encoding="ascii")
    m.export(d / "good.obj")
    rng = np.random.default_rng(0)
    (d / "x.ply").write_bytes(rng.integers(0, 256, 4000, dtype=np.uint8).tobytes())
    for name, frac in (("good.ply", 0.5), ("ascii.ply", 2 / 3), ("good.obj", 0.5)):
        data = (d / name).read_bytes()
        (d / ("trunc-" + name)).write_bytes(data[: int(len(data) * frac)])
    # an OBJ cut in the middle of its last face line
    (d / "cut-face.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3")
    (d / "empty.obj").write_bytes(b"")
    (d / "folder.obj").mkdir()
    (d / "mesh.abc").write_text("v 0 0 0\n")
    (d / "red.toml").write_text('preset = "plotter"\n[kinds.contours]\ncolor = "#ff0000"\nwidth = "0.5mm"\n')
    (d / "hidden.toml").write_text('[hidden]\nshow = true\n')
    return d


def test_kinds_lists_the_line_kinds(tmp_path):
    r = run("kinds", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    names = [line.split()[0] for line in r.stdout.splitlines() if line.strip()]
    assert {"contours", "creases", "boundaries"} <= set(names)


def test_console_script(tmp_path):
    import shutil

    exe = shutil.which("lines3d")
    if exe is None:
        pytest.skip("the lines3d console script is not on PATH (package not installed)")
    r = subprocess.run([exe, "kinds"], cwd=tmp_path, capture_output=True, text=True, env=_env(), timeout=120)
    assert r.returncode == 0, r.stderr
    assert "contours" in r.stdout


SUCCESS = {
    # name -> (argv given the output path and the input folder, output file name)
    "vase": (lambda out, files: ["draw", "--example", "vase", "-o", out], "out.svg"),
    "file-options": (lambda out, files: ["draw", files / "good.off", "-o", out, "--lines", "contours,boundaries",
                                         "--ortho", "--size", "300x200", "--hidden", "--eye", "0.5,2,4",
                                         "--target", "0,0,0", "--up", "0,1,0", "--crease-angle", "30"], "o.svg"),
    "png": (lambda out, files: ["draw", "--example", "vase", "-o", out, "--size", "320x240"], "out.png"),
    "png-a5": (lambda out, files: ["draw", "--example", "vase", "-o", out, "--page", "A5", "--png-scale", "0.5"],
               "out.png"),
    "json": (lambda out, files: ["draw", "--example", "vase", "-o", out, "--hidden"], "out.json"),
    "plotter-a4": (lambda out, files: ["draw", "--example", "vase", "-o", out, "--style", "plotter", "--page", "A4",
                                       "--orientation", "landscape", "--margin", "20mm", "--merge-kinds",
                                       "--title", "a <vase>"], "out.svg"),
    "raw": (lambda out, files: ["draw", "--example", "vase", "-o", out, "--simplify", "0", "--merge-tolerance", "0",
                                "--dedupe-tolerance", "0", "--reversal-tolerance", "0", "--no-order", "--min-length", "0",
                                "--remnant-tolerance", "0"],
            "out.svg"),
    "style-file": (lambda out, files: ["draw", "--example", "vase", "-o", out, "--style", files / "red.toml"],
                   "out.svg"),
    "style-hidden": (lambda out, files: ["draw", "--example", "vase", "-o", out, "--style", files / "hidden.toml",
                                         "--lines", "contours"], "out.svg"),
    "style-hidden-off": (lambda out, files: ["draw", "--example", "vase", "-o", out, "--style",
                                             files / "hidden.toml", "--lines", "contours", "--no-hidden"], "out.svg"),
    "dir-json": (lambda out, files: ["draw", files / "good.off", files / "good.obj", "-o", f"{out.parent}/",
                                     "--format", "json"], "good.off.json"),
}


def test_draw_example_vase(batch):
    out, (r,) = batch["ok:vase"]
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert layer_labels(out) == ["contours", "creases", "boundaries"]
    assert os.listdir(out.parent) == [out.name], "no temporary files left behind"


def test_draw_mesh_file_with_options(batch):
    out, (r,) = batch["ok:file-options"]
    assert r.returncode == 0, r.stderr
    root = ET.parse(out).getroot()
    assert root.get("viewBox") == "0 0 300 200"
    assert sorted(layer_labels(out)) == sorted(["contours", "boundaries", "contours (hidden)", "boundaries (hidden)"])
    polys = [e for e in root.iter() if e.tag in (SVG + "polyline", SVG + "polygon")]
    assert polys, "the sphere's contour is drawn"


# --- bad input --------------------------------------------------------------------------------------
# Each case runs twice, concurrently with all the others: once toward a fresh output path (which
# must not appear) and once over an existing file (which must stay byte-identical). Option cases
# use --example so they do not pay for importing trimesh.
BAD_FILES = ["x.ply", "trunc-good.ply", "trunc-ascii.ply", "trunc-good.obj", "cut-face.obj", "empty.obj",
             "folder.obj", "missing.obj", "mesh.abc"]

BAD_OPTIONS = {
    "unknown-kind": ["--lines", "contours,bogus"],
    "no-kind": ["--lines", ","],
    "fov-0": ["--fov", "0"],
    "fov-180": ["--fov", "180"],
    "fov-text": ["--fov", "wide"],
    "size-0x10": ["--size", "0x10"],
    "size-junk": ["--size", "800"],
    "eye-is-target": ["--eye", "1,2,3", "--target", "1,2,3"],
    "eye-two-numbers": ["--eye", "1,2"],
    "up-along-view": ["--eye", "0,0,5", "--target", "0,0,0", "--up", "0,0,1"],
    "crease-negative": ["--crease-angle", "-5"],
    "crease-nan": ["--crease-angle", "nan"],
    "unknown-option": ["--colour", "red"],
    "style-unknown": ["--style", "nope"],
    "style-file-missing": ["--style", "missing.toml"],
    "page-junk": ["--page", "B7x"],
    "orientation-junk": ["--page", "A4", "--orientation", "sideways"],
    "margin-junk": ["--page", "A4", "--margin", "wide"],
    "margin-too-big": ["--page", "A6", "--margin", "60mm"],
    "simplify-negative": ["--simplify", "-1"],
    "merge-nan": ["--merge-tolerance", "nan"],
    "png-scale-0": ["--png-scale", "0"],
    "format-pdf": ["--format", "pdf"],
}
BAD_OUTPUTS = {"txt": ".txt", "double": ".svg.bak", "none": "", "pdf": ".pdf"}


def _cases(files):
    cases = {}
    for name in BAD_FILES:
        cases["file:" + name] = (lambda out, n=name: ["draw", files / n, "-o", out], ".svg")
    for name, extra in BAD_OPTIONS.items():
        cases["option:" + name] = (lambda out, e=extra: ["draw", "--example", "vase", "-o", out, *e], ".svg")
    cases["option:unknown-example"] = (lambda out: ["draw", "--example", "no-such-example", "-o", out], ".svg")
    for name, suffix in BAD_OUTPUTS.items():
        cases["output:" + name] = (lambda out: ["draw", "--example", "vase", "-o", out], suffix)
    return cases


@pytest.fixture(scope="module")
def batch(files, tmp_path_factory):
    """Every CLI run of this module, run concurrently (each in its own folder).

    "ok:NAME" -> (output path, [result]); "CASE" -> (fresh path, existing path, [toward fresh, over existing]).
    """
    jobs, out = [], {}
    for name, (argv, fname) in SUCCESS.items():
        d = tmp_path_factory.mktemp("cli-ok")
        out["ok:" + name] = (d / fname, [])
        jobs.append(("ok:" + name, argv(d / fname, files), d))
    for case, (argv, suffix) in _cases(files).items():
        d = tmp_path_factory.mktemp("cli-bad")
        fresh, existing = d / ("new" + suffix), d / ("old" + suffix)
        existing.write_bytes(SENTINEL)
        out[case] = (fresh, existing, [])
        jobs += [(case, argv(fresh), d), (case, argv(existing), d)]
    with ThreadPoolExecutor(max_workers=max(os.cpu_count() or 1, 2)) as pool:
        results = list(pool.map(lambda job: run(*job[1], cwd=job[2]), jobs))
    for (case, _, _), r in zip(jobs, results):
        out[case][-1].append(r)
    return out


def _all_cases():
    return ["file:" + n for n in BAD_FILES] + ["option:" + n for n in BAD_OPTIONS] + \
        ["option:unknown-example"] + ["output:" + n for n in BAD_OUTPUTS]


@pytest.mark.parametrize("case", _all_cases())
def test_bad_input_fails_cleanly(batch, case):
    fresh, existing, results = batch[case]
    for r in results:
        assert r.returncode == 2, f"exit {r.returncode}; stderr: {r.stderr!r}"
        assert "Traceback" not in r.stderr, r.stderr
        lines = r.stderr.splitlines()
        assert len(lines) == 1 and lines[0].strip(), f"stderr must be one line, got {r.stderr!r}"
        assert r.stdout == ""
    assert not fresh.exists(), "a failed run created the output file"
    assert existing.read_bytes() == SENTINEL, "a failed run touched the existing output file"
    leftovers = sorted(p.name for p in fresh.parent.iterdir())
    assert leftovers == [existing.name], f"files left behind: {leftovers}"


def test_unknown_kind_message_lists_the_known_kinds(batch):
    for r in batch["option:unknown-kind"][2]:
        assert "bogus" in r.stderr
        for kind in ("contours", "creases", "boundaries"):
            assert kind in r.stderr, r.stderr


def test_output_in_missing_directory(tmp_path):
    r = run("draw", "--example", "vase", "-o", tmp_path / "nowhere" / "o.svg", cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("args", [["draw", "-o", "o.svg"], ["draw", "--example", "vase"], [], ["frobnicate"],
                                  ["draw", "a.obj", "--example", "vase", "-o", "o.svg"]])
def test_usage_errors(tmp_path, args):
    r = run(*args, cwd=tmp_path)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr
    assert os.listdir(tmp_path) == []


# --- output formats and style/page/stroke options ---------------------------------------------------------
def _layers(path):
    root = ET.parse(path).getroot()
    return root, [g for g in root if g.get(INK + "groupmode") == "layer"]


def _points(root):
    import re

    pts = [np.array([float(v) for v in re.split(r"[\s,]+", e.get("points").strip())]).reshape(-1, 2)
           for e in root.iter() if e.tag in (SVG + "polyline", SVG + "polygon")]
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def test_png_output_decodes_at_the_image_or_page_size(batch):
    from PIL import Image

    for name, size in (("ok:png", (320, 240)), ("ok:png-a5", (280, 397))):  # A5 at 96 dpi / 2: 279.7 x 396.9
        out, (r,) = batch[name]
        assert r.returncode == 0 and r.stderr == "", r.stderr
        img = Image.open(out)
        assert img.format == "PNG" and img.size == size, (name, img.size)
        a = np.asarray(img.convert("L"))
        assert a[0, 0] == 255 and a.min() < 80, "white paper with dark lines"
        assert os.listdir(out.parent) == [out.name]


def test_json_output_has_every_layer_and_validates(batch):
    import json

    from lines3d.jsonio import schema

    out, (r,) = batch["ok:json"]
    assert r.returncode == 0 and r.stderr == "", r.stderr
    doc = json.loads(out.read_text())
    assert [(L["kind"], L["hidden"]) for L in doc["layers"]] == \
        [(k, h) for h in (True, False) for k in ("contours", "creases", "boundaries")]
    assert doc["command"] == "lines3d draw --example vase --format json --hidden"
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(doc, schema())


def test_directory_output_with_a_format(batch):
    out, (r,) = batch["ok:dir-json"]
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(out.parent)) == ["good.obj.json", "good.off.json"]


def test_plotter_preset_on_a_landscape_a4_page_inside_the_margins(batch):
    out, (r,) = batch["ok:plotter-a4"]
    assert r.returncode == 0, r.stderr
    root, layers = _layers(out)
    assert (root.get("width"), root.get("height"), root.get("viewBox")) == ("297mm", "210mm", "0 0 1122.5 793.7")
    assert [g.get(INK + "label") for g in layers] == ["lines"], "--merge-kinds: one layer"
    assert layers[0].get("stroke") == "#000000" and layers[0].get("stroke-width") == "1.13"  # 0.3 mm
    xy = _points(root)
    m = 20 * 96 / 25.4
    assert xy.min(0).min() >= m - 1e-6 and (xy.max(0) <= np.array([1122.5, 793.7]) - m + 1e-6).all()
    assert root.find(SVG + "title").text == "a <vase>"
    desc = root.find(SVG + "desc").text
    assert ("command: lines3d draw --example vase --style plotter --page A4 --orientation landscape --margin 20mm "
            "--title 'a <vase>' --merge-kinds\n") in desc, "non-default options, in --help order, quoted for a shell"
    assert '"page": "A4"' in desc and '"margin": "20mm"' in desc and '"merge_kinds": true' in desc


def test_stroke_options_change_the_strokes(batch):
    (raw, _), (default, _) = batch["ok:raw"], batch["ok:vase"]
    raw_root, raw_layers = _layers(raw)
    def_root, def_layers = _layers(default)
    n_raw = sum(len(g) for g in raw_layers)
    n_def = sum(len(g) for g in def_layers)
    assert n_raw > n_def, "without merging and deduplication there are more strokes"
    assert len(_points(raw_root)) > 1.5 * len(_points(def_root)), "without simplification, more points"


def test_style_file_colours_a_kind(batch):
    out, (r,) = batch["ok:style-file"]
    assert r.returncode == 0, r.stderr
    _, layers = _layers(out)
    by = {g.get(INK + "label"): g for g in layers}
    assert by["contours"].get("stroke") == "#ff0000" and by["contours"].get("stroke-width") == "1.89"
    assert by["creases"].get("stroke") == "#000000" and by["creases"].get("stroke-width") == "1.13"


def test_no_hidden_overrides_a_style_that_shows_hidden_lines(batch):
    shown, (r1,) = batch["ok:style-hidden"]
    off, (r2,) = batch["ok:style-hidden-off"]
    assert r1.returncode == 0 and r2.returncode == 0, r1.stderr + r2.stderr
    assert layer_labels(shown) == ["contours (hidden)", "contours"]
    assert layer_labels(off) == ["contours"]


def test_help_lists_every_option_with_its_default(tmp_path):
    import re

    from lines3d.cli import build_parser

    r = run("draw", "--help", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    text = " ".join(r.stdout.split())
    # the option list: one entry per line that starts with "  -", continued by the indented lines below
    entries = {}
    for block in re.split(r"\n(?=  -)", r.stdout.split("\noptions:", 1)[1]):
        flags = re.findall(r"(--?[\w-]+)", block.split("  ", 2)[1] if block.startswith("  ") else block)
        for f in flags:
            entries.setdefault(f, " ".join(block.split()))
    draw = build_parser()._subparsers._group_actions[0].choices["draw"]
    for action in draw._actions:
        if not action.option_strings or action.dest in ("help", "output"):
            continue
        flag = max(action.option_strings, key=len)
        assert flag in entries, flag
        assert "(default: " in entries[flag], f"{flag} shows no default: {entries[flag]!r}"
    for kind in ("contours", "suggestive_contours", "apparent_ridges", "ridges", "valleys", "creases", "boundaries"):
        assert kind in text


def test_progress_bar_only_on_a_terminal(tmp_path):
    import pty
    import select

    master, slave = pty.openpty()
    import fcntl
    import struct
    import termios

    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))  # a terminal of 80 x 24
    try:
        p = subprocess.Popen([sys.executable, "-m", "lines3d", "draw", "--example", "vase", "-o", tmp_path / "a.svg"],
                             cwd=tmp_path, stdout=subprocess.PIPE, stderr=slave, env=_env())
        os.close(slave)
        seen = b""
        while True:
            ready, _, _ = select.select([master], [], [], 120)
            if not ready:
                break
            try:
                chunk = os.read(master, 4096)
            except OSError:
                break
            if not chunk:
                break
            seen += chunk
        p.wait(timeout=120)
    finally:
        os.close(master)
    assert p.returncode == 0
    assert b"vase: drawing" in seen and b"3/3" in seen, seen[-300:]
    r = run("draw", "--example", "vase", "-o", tmp_path / "b.svg", cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == "", "no bar when stderr is not a terminal"
    r = run("draw", "--example", "vase", "-o", tmp_path / "c.svg", "--no-progress", cwd=tmp_path)
    assert (tmp_path / "a.svg").read_bytes() == (tmp_path / "b.svg").read_bytes() == (tmp_path / "c.svg").read_bytes()


def test_a_run_writes_its_cache_entries_before_it_exits(files, tmp_path):
    """The command leaves through os._exit; the disk cache's background writes are done by then: a
    second run loads the file, the repair, the smooth surface and the curvature instead of computing."""
    cache = tmp_path / "cache"
    args = [files / "good.ply", "--lines", "contours,ridges", "--cache-dir", cache, "-v", "--no-progress"]
    slow_writes = ("import sys, time; import lines3d.diskcache as d; put = d.DiskCache.put; "
                   "d.DiskCache.put = lambda self, k, a: time.sleep(0.2) or put(self, k, a); "
                   "from lines3d.cli import run; run()")  # each write outlasts the drawing
    first = subprocess.run([sys.executable, "-c", slow_writes, "draw", *map(str, args), "-o", str(tmp_path / "a.svg")],
                           cwd=tmp_path, capture_output=True, text=True, env=_env(), timeout=120)
    assert first.returncode == 0, first.stderr
    from lines3d.diskcache import MARKER, DiskCache

    written = sorted(p.name for p in cache.iterdir() if p.name != MARKER)
    assert (cache / MARKER).is_file()  # the folder the cache made is marked as its own
    assert all(n.endswith(".npz") for n in written), written  # no temporary file left
    # the file, the repair, the smooth surface, the unsmoothed and the smoothed curvature, the noise
    # measure (auto smoothing), the contours' curvature (smoothed 2 h, auto chose less), feature edges,
    # solid, the ridges
    assert len(written) == 10 and all(DiskCache(cache).get(n[:-4]) is not None for n in written)
    second = run("draw", *args, "-o", tmp_path / "b.svg", cwd=tmp_path)
    assert second.returncode == 0, second.stderr
    assert (tmp_path / "a.svg").read_bytes() == (tmp_path / "b.svg").read_bytes()
    assert sorted(p.name for p in cache.iterdir() if p.name != MARKER) == written


def test_recorded_command_leaves_out_paths_and_reporting():
    from lines3d.cli import _command, build_parser

    args = build_parser().parse_args(["draw", "/some/where/part.obj", "-o", "/out/dir/", "-v", "--keep-going",
                                      "--no-progress", "--no-cache", "--cache-dir", "/tmp/c", "--lines",
                                      "contours", "--size", "640x480", "--hidden", "--simplify", "0.25"])
    args.lines = args.lines.split(",")
    assert _command(args, "/some/where/part.obj", "/some/where/part.obj") == \
        ["lines3d", "draw", "part.obj", "--lines", "contours", "--size", "640x480", "--hidden", "--simplify", "0.25"]
