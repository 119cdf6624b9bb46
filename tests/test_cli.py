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
}
BAD_OUTPUTS = {"txt": ".txt", "double": ".svg.bak", "none": ""}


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
