"""Command line: ``lines3d draw MESH... -o OUT`` and ``lines3d kinds``.

Only parses options and calls the API.

- ``lines3d draw a.obj -o a.svg`` draws one mesh to one file; the extension picks the format:
  ``.svg`` (plotter-ready, styled, on a page), ``.png`` (a preview of the same drawing) or ``.json``
  (the strokes in pixels and world coordinates, :mod:`lines3d.jsonio`).
- ``lines3d draw a.obj b.ply c.stl -o OUTDIR/`` draws each mesh to ``OUTDIR/<name>.svg`` (``a.svg``,
  ``b.svg``, ...; ``--format png|json`` for the others; when two inputs share a name, those keep their
  extension: ``a.obj.svg``, ``a.ply.svg``). ``-o`` names a directory when it ends with ``/`` or already
  is one; it must exist. With several meshes it must be a directory.
- The file records the command (input and output paths reduced to names, ``-o`` left out, so the
  bytes do not depend on where the file was written), every option and the lines3d version.
- A progress bar (tqdm) shows on stderr when it is a terminal (``--no-progress``: never).
- Bad input exits with status 2 and one line on stderr (``lines3d: error: ...``); nothing is
  written for an input that fails, and an existing output file is left untouched.
- Options are checked once, before any mesh is read. A batch stops at the first mesh that fails,
  unless ``--keep-going``: then every mesh is tried, each failure gets its line, and the exit
  status is 2 if any failed (1 if any failed on an internal error), 0 otherwise.
- ``-v`` prints what lines3d logs (mesh repairs, files written) to stderr.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
import warnings

DEFAULT_DIRECTION = (0.45, 0.35, 1.0)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage dump
        raise _UsageError(message)


class _UsageError(Exception):
    pass


def _triple(text):
    try:
        vals = [float(s) for s in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected x,y,z numbers, got {text!r}") from None
    if len(vals) != 3:
        raise argparse.ArgumentTypeError(f"expected three comma-separated numbers x,y,z, got {text!r}")
    return tuple(vals)


def _size(text):
    try:
        w, h = (int(s) for s in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH in pixels, e.g. 800x600, got {text!r}") from None
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f"width and height must be positive, got {text!r}")
    return w, h


def _glb_limits(text):
    from .errors import OptionError
    from .glb import Limits

    try:
        return Limits.parse(text)
    except OptionError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser():
    from .drawing import OPTIONS, OUTPUT_FORMATS, kinds
    from .examples import NAMES
    from .plot import PRIORITY
    from .strokes import PEN_WIDTH
    from .style import FITS, PAGE_SIZES, PRESETS

    p = _Parser(prog="lines3d", description="Line drawings of triangle meshes.")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("draw", help="draw meshes to SVG, PNG or JSON",
                       description="Draw meshes to plotter-ready line drawings: SVG (styled, on a page), a PNG "
                                   "preview of it, or JSON strokes (pixels and world coordinates).",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    d.error = p.error
    d.set_defaults(_draw_parser=d)
    d.add_argument("meshes", nargs="*", metavar="MESH",
                   help="mesh files (.obj, .ply, .off, .stl, .glb); several need -o DIR/")
    d.add_argument("--example", choices=NAMES, help="draw a built-in procedural mesh instead of a file")
    d.add_argument("-o", "--output", required=True,
                   help="output .svg, .png or .json file (the extension picks the format), or a directory "
                        "(ending in /) for one NAME.<format> per mesh")
    d.add_argument("--format", choices=OUTPUT_FORMATS, default="svg", help="format of the files written to -o DIR/")
    d.add_argument("-k", "--keep-going", action="store_true",
                   help="with several meshes, draw all that can be drawn; exit 2 if any failed")
    d.add_argument("-v", "--verbose", action="store_true", help="report mesh repairs and files written")
    d.add_argument("--lines", default="contours,creases,boundaries",
                   help="comma-separated line kinds: " + ", ".join(kinds()))
    d.add_argument("--eye", type=_triple, help="eye position x,y,z (default: framed from --direction)")
    d.add_argument("--target", type=_triple, help="point looked at (default: the mesh's bounding-box centre)")
    d.add_argument("--up", type=_triple, default=(0.0, 1.0, 0.0), help="up direction")
    d.add_argument("--direction", type=_triple, default=DEFAULT_DIRECTION,
                   help="direction from the mesh toward the eye, when --eye is not given")
    d.add_argument("--fov", type=float, default=30.0, help="vertical field of view, degrees")
    d.add_argument("--ortho", action="store_true", help="orthographic projection")
    d.add_argument("--size", type=_size, default=(800, 600), help="image size WxH in pixels")
    for name, (default, text) in OPTIONS.items():  # values checked by drawing._check_options
        d.add_argument("--" + name.replace("_", "-"), type=float if isinstance(default, float) else str,
                       default=default, help=text)
    hidden = d.add_mutually_exclusive_group()
    hidden.add_argument("--hidden", action="store_true", default=None,
                        help="also draw hidden lines, dashed and light, in their own layers; unset: as the style says")
    hidden.add_argument("--no-hidden", dest="hidden", action="store_false", default=argparse.SUPPRESS,
                        help="draw no hidden lines, even if the style shows them (default: as the style says)")
    d.add_argument("--no-visibility", action="store_true", help="draw every line as visible")
    g = d.add_argument_group("style and page")
    g.add_argument("--style", default="default",
                   help="preset (" + ", ".join(PRESETS) + ") or a .toml/.json style file")
    g.add_argument("--page", default="image",
                   help="page size: image (the image's own size at 96 px per inch), " + ", ".join(PAGE_SIZES)
                        + ", or WxH with a unit of mm, cm, in or px (e.g. 300x200mm)")
    g.add_argument("--orientation", choices=("portrait", "landscape"),
                   help="turn the page; unset: as named (portrait)")
    g.add_argument("--margin", default="10mm", help="page margin (px or with a unit) around the fitted drawing")
    g.add_argument("--fit", choices=FITS, default="contain",
                   help="contain: scale the drawing to fill the page inside the margins and centre it; "
                        "center: centre it at scale 1; none: image px are page px")
    g.add_argument("--title", help="document title; unset: 'lines3d drawing of NAME'")
    g.add_argument("--png-scale", type=float, default=1.0, help="PNG pixels per page px (96 per inch)")
    s = d.add_argument_group("strokes (plotter-ready processing, in image px; --min-length also applies after "
                             "merging)")
    s.add_argument("--dedupe-tolerance", type=float, default=1.0,
                   help="keep a line drawn by several kinds once, by the first of " + ",".join(PRIORITY)
                        + ", where they are this close (0: off)")
    s.add_argument("--doubles-tolerance", type=float, default=1.0,
                   help="keep a line that one kind draws twice (parallel strands, seams, touching parts) once, "
                        "where the two are this close and parallel (0: off)")
    s.add_argument("--merge-tolerance", type=float, default=PEN_WIDTH,
                   help="join strokes of a kind whose ends are this close, px: a 0.3 mm pen width by default")
    s.add_argument("--merge-kinds", action="store_true",
                   help="one layer: join strokes across kinds too")
    s.add_argument("--simplify", type=float, default=0.1, help="Douglas-Peucker tolerance (0: off)")
    s.add_argument("--reversal-tolerance", type=float, default=1.0,
                   help="where a stroke doubles back on itself (contours at cusps), cut the part within this of "
                        "the rest (0: off)")
    s.add_argument("--remnant-tolerance", type=float, default=2 * PEN_WIDTH,
                   help="drop a stroke shorter than 10 px that lies wholly within this of longer strokes, and "
                        "loops smaller than it: they only thicken the line beside them (default: two pen "
                        "widths; 0: off)")
    s.add_argument("--no-order", action="store_true",
                   help="keep the extraction order instead of ordering strokes to cut pen-up travel")
    d.add_argument("--no-progress", action="store_true", help="no progress bar (it shows only on a terminal)")
    d.add_argument("--no-cache", action="store_true",
                   help="neither read nor write the disk cache of precomputed mesh fields")
    d.add_argument("--cache-dir", help="folder of that disk cache (default: $LINES3D_CACHE_DIR, else ~/.cache/lines3d; "
                                       "$LINES3D_CACHE_SIZE bounds it, default 1G, 0 turns it off)")
    d.add_argument("--glb-limits", type=_glb_limits, default=None, metavar="NAME=N[,NAME=N]",
                   help="bounds on a .glb file: nodes (default 100000), depth (256), instances (10000), "
                        "triangles of the flattened scene (10000000)")
    sub.add_parser("kinds", help="list the line kinds")
    return p


def _camera(args, mesh):
    from . import Camera

    w, h = args.size
    projection = "orthographic" if args.ortho else "perspective"
    if args.eye is None:
        cam = Camera.fit(mesh, direction=args.direction, fov=args.fov, width=w, height=h, up=args.up,
                         projection=projection)
        if args.target is None:
            return cam
        return Camera(cam.eye, args.target, args.up, fov=args.fov, width=w, height=h, projection=projection,
                      view_height=cam.view_height)
    fit = Camera.fit(mesh, direction=(0, 0, 1), width=w, height=h, projection="orthographic")
    target = args.target if args.target is not None else fit.target
    return Camera(args.eye, target, args.up, fov=args.fov, width=w, height=h, projection=projection,
                  view_height=fit.view_height)


def _check_args(args):
    """Check every option that does not depend on a mesh, once, before any file is read."""
    from .camera import Camera, _fov, _image_size
    from .drawing import _check_lines, _check_options
    from .errors import OptionError

    if args.example and args.meshes:
        raise _UsageError("give mesh files or --example, not both")
    if not args.example and not args.meshes:
        raise _UsageError("nothing to draw: give one or more mesh files, or --example NAME")
    args.lines = _check_lines(args.lines)
    _check_options({name: getattr(args, name) for name in _option_names()})
    _image_size(*args.size)
    if not args.ortho:
        _fov(args.fov)
    if args.eye is not None and args.target is not None:  # a view that no mesh can fix
        Camera(args.eye, args.target, args.up, fov=args.fov if not args.ortho else 30.0, width=args.size[0],
               height=args.size[1], projection="perspective")
    _output_options(args)
    out = args.output
    to_dir = out.endswith(("/", os.sep)) or os.path.isdir(out) or len(args.meshes) > 1
    if len(args.meshes) > 1 and not (out.endswith(("/", os.sep)) or os.path.isdir(out)):
        raise OptionError(f"with {len(args.meshes)} meshes, -o must be a directory (end it with /), got {out!r}")
    if not to_dir:
        from .drawing import OUTPUT_FORMATS

        ext = os.path.splitext(out)[1].lower().lstrip(".")
        if ext not in OUTPUT_FORMATS:
            raise OptionError(f"output must be a {', '.join('.' + f for f in OUTPUT_FORMATS)} file or a directory ending "
                              f"in /, got {out!r}")
        args.format = ext
    return to_dir


def _output_options(args):
    """Check the style, page and stroke options; keep the parsed style and page on ``args``."""
    from .errors import OptionError
    from .plot import pixel_tolerance
    from .style import get_page, get_style

    args.style_obj = get_style(args.style)
    args.page_obj = None if args.page.strip().lower() == "image" else \
        get_page(args.page, args.orientation, args.margin, args.fit)
    for name in ("dedupe_tolerance", "doubles_tolerance", "merge_tolerance", "simplify", "reversal_tolerance",
                 "remnant_tolerance"):
        pixel_tolerance(getattr(args, name), "--" + name.replace("_", "-"), allow_none=False)
    if not 0 < args.png_scale <= 16:
        raise OptionError(f"--png-scale must be in (0, 16], got {args.png_scale!r}")


def _process_options(args) -> dict:
    """:func:`lines3d.plot.process` keywords from the command line (0 turns a step off)."""
    return {"dedupe_tolerance": args.dedupe_tolerance or None, "doubles_tolerance": args.doubles_tolerance or None,
            "merge_tolerance": args.merge_tolerance,
            "merge_kinds": bool(args.merge_kinds), "min_length": args.min_length,
            "simplify_tolerance": args.simplify or None, "reversal_tolerance": args.reversal_tolerance or None,
            "remnant_tolerance": args.remnant_tolerance or None,
            "order_strokes": not args.no_order}


#: Options left out of the recorded command: where files go (the cache too), how the run reports, and
#: the bounds on input files (they change what is refused, never what is drawn).
_NOT_RECORDED = {"meshes", "example", "output", "keep_going", "verbose", "no_progress", "help", "_draw_parser",
                 "style_obj", "page_obj", "command", "no_cache", "cache_dir", "glb_limits"}


def _command(args, label, path) -> list:
    """The command that draws this one file: the input reduced to its name, then every option that
    differs from its default, in --help order (``-o`` and the reporting options are left out)."""
    cmd = ["lines3d", "draw", "--example", label] if path is None else ["lines3d", "draw", os.path.basename(path)]
    for action in args._draw_parser._actions:
        dest = action.dest
        if dest in _NOT_RECORDED or not action.option_strings:
            continue
        value, default = getattr(args, dest, None), action.default
        if dest == "lines":
            value, default = ",".join(value), ",".join(s for s in default.split(",") if s)
        if value == default or value is None:
            continue
        flag = max(action.option_strings, key=len)
        if action.nargs == 0:
            if getattr(action, "const", None) is not None and action.const != value:
                continue  # the other flag of a pair (--hidden / --no-hidden) set this value
            cmd.append(flag)
        elif isinstance(value, tuple):
            cmd += [flag, ("x" if dest == "size" else ",").join(f"{v:g}" for v in value)]
        else:
            cmd += [flag, f"{value:g}" if isinstance(value, float) else str(value)]
    return cmd


def _option_names():
    from .drawing import DEFAULTS

    return list(DEFAULTS)


def _outputs(args, to_dir):
    """[(source label, mesh path or None, output path)], output names checked for collisions."""
    from .errors import OptionError
    from .io import check_directory, check_writable

    if not to_dir:
        check_writable(args.output)
        src = args.example or args.meshes[0]
        return [(src, None if args.example else args.meshes[0], args.output)]
    check_directory(args.output)
    ext = "." + args.format
    if args.example:
        return [(args.example, None, os.path.join(args.output, args.example + ext))]
    stems = [os.path.splitext(os.path.basename(os.path.normpath(p)))[0] for p in args.meshes]
    names = [os.path.basename(os.path.normpath(p)) for p in args.meshes]
    picked = [s if stems.count(s) == 1 else n for s, n in zip(stems, names)]
    seen = {}
    for path, name in zip(args.meshes, picked):
        if name in seen:
            raise OptionError(f"inputs {seen[name]} and {path} would both write {name}{ext} in {args.output}")
        seen[name] = path
    return [(p, p, os.path.join(args.output, name + ext)) for p, name in zip(args.meshes, picked)]


def _cache_option(args):
    """``load``'s ``cache=`` for the draw command's --no-cache and --cache-dir."""
    return False if args.no_cache else (args.cache_dir or True)


def _draw_one(args, label, path, output, progress):
    import lines3d

    progress.stage(f"{os.path.basename(label)}: loading")
    cache = _cache_option(args)
    mesh = lines3d.examples.mesh(label) if path is None else lines3d.load(path, cache=cache, glb_limits=args.glb_limits)
    cam = _camera(args, mesh)
    options = {name: getattr(args, name) for name in _option_names()}
    progress.stage(f"{os.path.basename(label)}: drawing")
    drawing = lines3d.extract(mesh, cam, lines=args.lines, visibility=not args.no_visibility, **options)
    progress.stage(f"{os.path.basename(label)}: writing")
    proc = _process_options(args)
    out = dict(hidden=args.hidden, style=args.style_obj, **proc)
    if args.format != "json":
        out["page"] = args.page_obj  # JSON keeps image pixels: the page is the SVG's and PNG's
    if args.format == "png":
        out["scale"] = args.png_scale
    else:
        title = args.title if args.title is not None else f"lines3d drawing of {os.path.basename(label)}"
        meta = drawing.metadata(title, args.style_obj, None if args.page_obj is None else args.page,
                                hidden=args.hidden, **proc)
        if args.page_obj is not None:
            meta["options"].update({k: v for k, v in (("orientation", args.orientation), ("margin", args.margin),
                                                      ("fit", args.fit)) if v is not None})
        meta["command"] = _command(args, label, path)
        out["metadata"] = meta
    drawing.save(output, args.format, **out)
    progress.done()
    logging.getLogger("lines3d").info("wrote %s", output)


class _Progress:
    """A tqdm bar over the stages of every mesh (load, draw, write) on a terminal; silent otherwise."""

    STAGES = 3

    def __init__(self, jobs, enabled):
        self.bar = None
        if enabled and jobs:
            try:
                from tqdm import tqdm
            except ImportError:
                return
            import shutil

            size = shutil.get_terminal_size((80, 24))  # a pty of size 0 x 0 (tqdm would hide the bar): 80 x 24
            self.bar = tqdm(total=self.STAGES * jobs, unit="step", file=sys.stderr, leave=False,
                            ncols=min(size.columns, 100), nrows=size.lines,
                            bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}]")
            self._pending = 0

    def stage(self, text):
        if self.bar is not None:
            self.bar.update(self._pending)
            self._pending = 1
            self.bar.set_description_str(text)

    def done(self):
        if self.bar is not None:
            self.bar.update(self._pending)
            self.bar.refresh()  # update() skips drawing within tqdm's mininterval: a fast last stage would not show
            self._pending = 0

    def skip_to(self, job):
        if self.bar is not None:
            self.bar.n = self.STAGES * job
            self._pending = 0
            self.bar.refresh()

    def write(self, text):
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _one_line(exc):
    text = " ".join(str(exc).split())  # messages may quote file content: keep them on one line
    return text or type(exc).__name__


def draw(args):
    """Run ``draw``; returns the exit status."""
    to_dir = _check_args(args)
    jobs = _outputs(args, to_dir)
    progress = _Progress(len(jobs), not args.no_progress and sys.stderr.isatty())
    try:
        return _draw_all(args, jobs, progress)
    finally:
        progress.close()


def _draw_all(args, jobs, progress):
    from .errors import Lines3dError

    status = 0
    for i, (label, path, output) in enumerate(jobs):
        progress.skip_to(i)
        try:
            _draw_one(args, label, path, output, progress)
            continue
        except Lines3dError as exc:
            msg, code = _one_line(exc), 2
        except MemoryError:
            msg, code = "out of memory", 1
        except Exception as exc:  # a bug: one line unless asked for the traceback
            if os.environ.get("LINES3D_DEBUG"):
                raise
            msg = (f"internal error: {type(exc).__name__}: {_one_line(exc)} "
                   f"(set LINES3D_DEBUG=1 for a traceback)")
            code = 1
        if len(jobs) > 1 and path is not None and path not in msg:
            msg = f"{path}: {msg}"
        progress.write(f"lines3d: error: {msg}")
        status = 1 if 1 in (status, code) else 2
        if not args.keep_going:
            return status
    return status


def _verbose():
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("lines3d: %(message)s"))
    log = logging.getLogger("lines3d")
    log.addHandler(handler)
    log.setLevel(logging.INFO)


def run():
    """The ``lines3d`` command: :func:`main`, then exit at once, as the C tools do.

    The interpreter's teardown (freeing every array and module) took
    0.2 s of a 3 s cached drawing of a 1M-face mesh. Nothing is left to finish by then but the disk
    cache's background writes, waited for here: outputs are written and closed, child processes
    reaped; the standard streams and logging are flushed here.
    """
    code = main()
    if code != 130 and "lines3d.diskcache" in sys.modules:  # not after Ctrl-C: the writes are atomic
        sys.modules["lines3d.diskcache"].flush()  # the disk-cache entries still being written
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0 if code is None else code)


def main(argv=None):
    import numpy as np

    from .errors import Lines3dError

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command == "kinds":
            from .drawing import kinds

            for name, desc in kinds().items():
                print(f"{name:22s} {desc}")
            return 0
        if args.verbose:
            _verbose()
        from .memory import avoid_huge_pages, keep_freed_memory

        keep_freed_memory()
        avoid_huge_pages()
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            if not os.environ.get("LINES3D_DEBUG"):
                warnings.simplefilter("ignore")  # numerical warnings are not the user's business
            return draw(args)
    except (_UsageError, Lines3dError) as exc:
        print(f"lines3d: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lines3d: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print("lines3d: error: out of memory", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug: one line unless asked for the traceback
        if os.environ.get("LINES3D_DEBUG"):
            raise
        print(f"lines3d: internal error: {type(exc).__name__}: {_one_line(exc)} "
              "(set LINES3D_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
