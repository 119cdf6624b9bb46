"""`lines3d draw` over many files: a folder of good and bad meshes, output directories, and the
failure contract per input (one line on stderr, no output, existing files untouched).
Also: byte-identical output across processes and thread counts, and unwritable output folders.

The command line runs in subprocesses, concurrently, once per module (fixture ``runs``).
"""
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import meshes

SVG = "{http://www.w3.org/2000/svg}"
SENTINEL = b"<svg>an older drawing, to be kept</svg>\n"
GOOD = ["good.obj", "good.off", "good.ply", "sphere.stl", "flipped.ply"]
BAD = {"noise.ply": "noise.ply", "trunc.obj": "trunc.obj", "empty.stl": "empty", "scene.gltf": "unsupported",
       "folder.obj": "directory", "zero.obj": "index 0"}
MISSING = "missing.off"


def _env(**extra):
    env = dict(os.environ)
    env.pop("LINES3D_DEBUG", None)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = os.path.join(tempfile.gettempdir(), f"lines3d-tests-pycache-{os.getuid()}")
    env.update(extra)
    return env


def _cmd(*args):
    return [sys.executable, "-m", "lines3d", *map(str, args)]


def _run(argv, cwd, env=None, prefix=()):
    return subprocess.run([*prefix, *argv], cwd=cwd, capture_output=True, text=True, env=env or _env(), timeout=300)


def _unshare_ro():
    """A command prefix running its command with folder $0 bound read-only, or None if impossible."""
    exe = shutil.which("unshare")
    if exe is None:
        return None
    probe = tempfile.mkdtemp()
    try:
        r = subprocess.run([exe, "-rm", "sh", "-c", 'mount --bind -o ro "$0" "$0" && ! touch "$0/x" 2>/dev/null',
                            probe], capture_output=True, timeout=30)
        return [exe, "-rm", "sh", "-c", 'mount --bind -o ro "$0" "$0" && exec "$@"'] if r.returncode == 0 else None
    finally:
        shutil.rmtree(probe)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    import trimesh

    d = tmp_path_factory.mktemp("batch-in")
    ico = trimesh.creation.icosphere(subdivisions=2)
    ico.export(d / "good.obj")
    ico.export(d / "good.off")
    ico.export(d / "good.ply")
    ico.export(d / "sphere.stl")  # a soup: welded on load
    flipped, _ = meshes.flip_faces(np.asarray(ico.faces), 0.4, seed=2)
    trimesh.Trimesh(ico.vertices, flipped, process=False).export(d / "flipped.ply")
    (d / "noise.ply").write_bytes(np.random.default_rng(1).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    (d / "trunc.obj").write_bytes((d / "good.obj").read_bytes()[:-9])
    (d / "empty.stl").write_bytes(b"")
    (d / "scene.gltf").write_text("{}")
    (d / "folder.obj").mkdir()
    (d / "zero.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n")
    (d / 'we<ird>&"q\'.obj').write_bytes((d / "good.obj").read_bytes())
    # the same name in another folder, for the collision check
    (d / "other").mkdir()
    (d / "other" / "good.obj").write_bytes((d / "good.obj").read_bytes())
    # an ugly mesh for the determinism runs: jittered torus, flipped faces, duplicates
    Vt, Ft = meshes.torus(nu=48, nv=20)
    Vt, _ = meshes.perturb(Vt, Ft, jitter=0.1, seed=4)
    Ft, _ = meshes.flip_faces(Ft, 0.3, seed=5)
    trimesh.Trimesh(Vt, np.vstack([Ft, Ft[:50]]), process=False).export(d / "ugly.ply")
    return d


def _inputs(folder):
    return sorted([folder / n for n in GOOD + list(BAD)] + [folder / MISSING], key=lambda p: p.name)


@pytest.fixture(scope="module")
def runs(folder, tmp_path_factory):
    """name -> (output folder, CompletedProcess); every run concurrently."""
    jobs = {}

    def out(name, sentinel=()):
        o = tmp_path_factory.mktemp("batch-" + name)
        for s in sentinel:
            (o / s).write_bytes(SENTINEL)
        return o

    o = out("keep", sentinel=["noise.svg"])
    jobs["keep-going"] = (o, _cmd("draw", *_inputs(folder), "-o", f"{o}/", "--keep-going", "--size", "200x150"))
    o = out("verbose")
    jobs["verbose"] = (o, _cmd("draw", folder / "flipped.ply", folder / "sphere.stl", "-o", f"{o}/", "-v",
                               "--size", "200x150"))
    o = out("stop")
    jobs["stop"] = (o, _cmd("draw", folder / "good.obj", folder / "noise.ply", folder / "good.off", "-o", f"{o}/",
                            "--size", "200x150"))
    o = out("not-a-dir")
    jobs["not-a-dir"] = (o, _cmd("draw", folder / "good.obj", folder / "good.off", "-o", o / "x.svg"))
    o = out("missing-dir")
    jobs["missing-dir"] = (o, _cmd("draw", folder / "good.obj", folder / "good.off", "-o", f"{o}/sub/"))
    o = out("collision")
    jobs["collision"] = (o, _cmd("draw", folder / "good.obj", folder / "other" / "good.obj", "-o", f"{o}/"))
    o = out("bad-option")
    jobs["bad-option"] = (o, _cmd("draw", folder / "good.obj", folder / "good.off", "-o", f"{o}/",
                                  "--lines", "contours,nope", "--keep-going"))
    for name, flag, value in (("negative-threshold", "--sc-threshold", "-1"),
                              ("nan-threshold", "--ridge-threshold", "nan")):
        o = out(name)
        jobs[name] = (o, _cmd("draw", folder / "good.obj", folder / "good.off", "-o", f"{o}/", flag, value,
                              "--keep-going"))
    o = out("title")
    jobs["title"] = (o, _cmd("draw", folder / 'we<ird>&"q\'.obj', "-o", f"{o}/", "--size", "120x90"))
    envs = {}
    for threads in ("1", "2"):
        o = out("threads" + threads)
        name = "threads-" + threads
        jobs[name] = (o, _cmd("draw", folder / "ugly.ply", "-o", o / "ugly.svg", "--hidden", "--size", "300x200",
                              "--lines", "contours,suggestive_contours,ridges,valleys,apparent_ridges,creases,"
                                         "boundaries"))
        envs[name] = _env(OMP_NUM_THREADS=threads)
    names = list(jobs)
    with ThreadPoolExecutor(max_workers=max(os.cpu_count() or 1, 2)) as pool:
        results = list(pool.map(lambda n: _run(jobs[n][1], cwd=jobs[n][0], env=envs.get(n)), names))
    return {n: (jobs[n][0], r) for n, r in zip(names, results)}


def _errors(r):
    lines = r.stderr.splitlines()
    assert "Traceback" not in r.stderr, r.stderr
    return [l for l in lines if l.startswith("lines3d: error: ")], lines


def _svgs(o):
    return sorted(p.name for p in o.iterdir())


def test_keep_going_reports_each_bad_file_and_draws_the_good_ones(runs):
    o, r = runs["keep-going"]
    assert r.returncode == 2, r.stderr
    errors, lines = _errors(r)
    assert errors == lines, "without -v, stderr holds the error lines only"
    assert len(errors) == len(BAD) + 1, r.stderr
    for name, word in {**BAD, MISSING: "not found"}.items():
        mine = [l for l in errors if name in l]
        assert len(mine) == 1 and word in mine[0], (name, errors)
    # good.obj, good.off and good.ply share a name: they keep their extension
    assert _svgs(o) == ["flipped.svg", "good.obj.svg", "good.off.svg", "good.ply.svg", "noise.svg", "sphere.svg"]
    assert (o / "noise.svg").read_bytes() == SENTINEL, "a failed input leaves its old output untouched"
    for name in _svgs(o):
        if name != "noise.svg":
            root = ET.parse(o / name).getroot()
            assert root.find(SVG + "title").text.startswith("lines3d drawing of ")
            assert any(e.tag == SVG + "polygon" for e in root.iter()), f"{name}: the sphere's contour loop"


def test_repaired_inputs_draw_like_the_clean_one(runs):
    """flipped.ply (40% of faces re-wound) and sphere.stl (a soup) draw like good.ply."""
    o, _ = runs["keep-going"]
    ref = (o / "good.ply.svg").read_text().replace("good.ply", "X")
    assert (o / "flipped.svg").read_text().replace("flipped.ply", "X") == ref
    root = ET.parse(o / "sphere.svg").getroot()
    assert not [g for g in root if "boundaries" in (g.get("id") or "") and len(g)], "welded: no boundary"


def test_verbose_reports_repairs_and_files(runs):
    o, r = runs["verbose"]
    assert r.returncode == 0, r.stderr
    assert "flipped" in r.stderr and "faces for a consistent winding" in r.stderr
    assert "welded" in r.stderr
    assert r.stderr.count("lines3d: wrote ") == 2 and _svgs(o) == ["flipped.svg", "sphere.svg"]


def test_without_keep_going_the_first_failure_stops_the_batch(runs):
    o, r = runs["stop"]
    errors, lines = _errors(r)
    assert r.returncode == 2 and len(lines) == 1 and errors and "noise.ply" in errors[0], r.stderr
    assert _svgs(o) == ["good.obj.svg"], "drawn before the failure; good.off, after it, is not"


@pytest.mark.parametrize("case,word", [("not-a-dir", "must be a directory"), ("missing-dir", "does not exist"),
                                       ("collision", "would both write"), ("bad-option", "nope"),
                                       ("negative-threshold", "sc_threshold must be finite and >= 0, got -1"),
                                       ("nan-threshold", "ridge_threshold must be finite and >= 0, got nan")])
def test_batch_refusals_are_one_line_before_any_drawing(runs, case, word):
    o, r = runs[case]
    errors, lines = _errors(r)
    assert r.returncode == 2 and len(lines) == 1 and errors, r.stderr
    assert word in lines[0], lines[0]
    assert r.stdout == "" and _svgs(o) == [], "nothing was written"


def test_user_text_in_the_title_is_escaped(runs):
    o, r = runs["title"]
    assert r.returncode == 0, r.stderr
    (name,) = _svgs(o)
    assert name == 'we<ird>&"q\'.svg'
    root = ET.parse(o / name).getroot()
    assert root.find(SVG + "title").text == 'lines3d drawing of we<ird>&"q\'.obj'


def test_byte_identical_across_processes_and_thread_counts(runs):
    (o1, r1), (o2, r2) = runs["threads-1"], runs["threads-2"]
    assert r1.returncode == 0 and r2.returncode == 0, (r1.stderr, r2.stderr)
    a, b = (o1 / "ugly.svg").read_bytes(), (o2 / "ugly.svg").read_bytes()
    assert a == b
    assert a.count(b"<polyline") + a.count(b"<polygon") > 20, "a drawing with something in it"


_DRAW_HASH = """
import hashlib, sys, lines3d
mesh = lines3d.load(sys.argv[1])
camera = lines3d.Camera.fit(mesh, direction=(0.45, 0.35, 1.0), width=400, height=300)
d = lines3d.extract(mesh, camera, lines=list(lines3d.kinds()), visibility=True)
svg = d.svg(hidden=True).encode()
print(hashlib.sha256(svg).hexdigest(), svg.count(b"<polyline") + svg.count(b"<polygon"))
"""


@pytest.mark.skipif(not os.environ.get("LINES3D_LONG"), reason="about 12 s of CPU per process: set LINES3D_LONG=1")
@pytest.mark.parametrize("name", ["fandisk.obj", "igea.ply"])
def test_real_mesh_byte_identical_with_1_and_2_threads(name):
    """Real meshes (fandisk: CAD creases, so the sector split and every kind are exercised; the
    268k-face igea scan), all seven kinds with hidden lines through the API: the same SVG bytes
    from one thread, two threads, and two threads again in another process. (The default run
    checks the same on a small damaged torus through the CLI, above.)"""
    from conftest import shared_mesh

    path = shared_mesh(name)
    argv = [sys.executable, "-c", _DRAW_HASH, path]
    envs = [_env(OMP_NUM_THREADS=t) for t in ("1", "2", "2")]
    with ThreadPoolExecutor(max_workers=3) as pool:
        results = list(pool.map(lambda env: _run(argv, cwd=os.path.dirname(path), env=env), envs))
    for r in results:
        assert r.returncode == 0, r.stderr[-500:]
    out = [r.stdout.split() for r in results]
    assert out[0] == out[1] == out[2], out
    assert int(out[0][1]) > 50, "a drawing with many strokes in it"


@pytest.fixture(scope="module")
def read_only():
    prefix = _unshare_ro()
    if prefix is None:
        if os.getuid() == 0:
            pytest.skip("running as root without `unshare -rm` (user and mount namespaces): cannot make a "
                        "folder read-only for root")
        return "chmod"
    return prefix


@pytest.mark.parametrize("mode", ["file", "directory"])
def test_unwritable_output_folder(tmp_path, folder, read_only, mode):
    """A really read-only folder (a read-only bind mount, or chmod when not root): exit 2, one line,
    nothing created, the existing file untouched."""
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "good.svg").write_bytes(SENTINEL)
    out = ro / "good.svg" if mode == "file" else f"{ro}/"
    argv = _cmd("draw", folder / "good.off", "-o", out)
    if read_only == "chmod":
        ro.chmod(0o555)
        try:
            r = _run(argv, cwd=tmp_path)
        finally:
            ro.chmod(0o755)
    else:
        r = _run(argv, cwd=tmp_path, prefix=[*read_only, str(ro)])
    errors, lines = _errors(r)
    assert r.returncode == 2 and len(lines) == 1 and errors, r.stderr
    assert "not writable" in lines[0] and str(ro) in lines[0], lines[0]
    assert sorted(p.name for p in ro.iterdir()) == ["good.svg"] and (ro / "good.svg").read_bytes() == SENTINEL
