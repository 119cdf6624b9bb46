"""Command line: ``lines3d draw MESH... -o OUT`` and ``lines3d kinds``.

Only parses options and calls the API.

- ``lines3d draw a.obj -o a.svg`` draws one mesh to one file.
- ``lines3d draw a.obj b.ply c.stl -o OUTDIR/`` draws each mesh to ``OUTDIR/<name>.svg`` (``a.svg``,
  ``b.svg``, ...; when two inputs share a name, those keep their extension: ``a.obj.svg``,
  ``a.ply.svg``). ``-o`` names a directory when it ends with ``/`` or already is one; it must
  exist. With several meshes it must be a directory.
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


def build_parser():
    from .drawing import OPTIONS, kinds
    from .examples import NAMES

    p = _Parser(prog="lines3d", description="Line drawings of triangle meshes.")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("draw", help="draw meshes to SVG", description="Draw meshes to SVG line drawings.",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    d.error = p.error
    d.add_argument("meshes", nargs="*", metavar="MESH",
                   help="mesh files (.obj, .ply, .off, .stl, .glb); several need -o DIR/")
    d.add_argument("--example", choices=NAMES, help="draw a built-in procedural mesh instead of a file")
    d.add_argument("-o", "--output", required=True,
                   help="output .svg file, or a directory (ending in /) for one NAME.svg per mesh")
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
    for name, (default, text) in OPTIONS.items():
        d.add_argument("--" + name.replace("_", "-"), type=float, default=default, help=text)
    d.add_argument("--hidden", action="store_true", help="also draw hidden lines, dashed, in their own layers")
    d.add_argument("--no-visibility", action="store_true", help="draw every line as visible")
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
    out = args.output
    to_dir = out.endswith(("/", os.sep)) or os.path.isdir(out) or len(args.meshes) > 1
    if len(args.meshes) > 1 and not (out.endswith(("/", os.sep)) or os.path.isdir(out)):
        raise OptionError(f"with {len(args.meshes)} meshes, -o must be a directory (end it with /), got {out!r}")
    if not to_dir and os.path.splitext(out)[1].lower() != ".svg":
        raise OptionError(f"output must be an .svg file or a directory ending in /, got {out!r}")
    return to_dir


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
    if args.example:
        return [(args.example, None, os.path.join(args.output, args.example + ".svg"))]
    stems = [os.path.splitext(os.path.basename(os.path.normpath(p)))[0] for p in args.meshes]
    names = [os.path.basename(os.path.normpath(p)) for p in args.meshes]
    picked = [s if stems.count(s) == 1 else n for s, n in zip(stems, names)]
    seen = {}
    for path, name in zip(args.meshes, picked):
        if name in seen:
            raise OptionError(f"inputs {seen[name]} and {path} would both write {name}.svg in {args.output}")
        seen[name] = path
    return [(p, p, os.path.join(args.output, name + ".svg")) for p, name in zip(args.meshes, picked)]


def _draw_one(args, label, path, output):
    import lines3d

    mesh = lines3d.examples.mesh(label) if path is None else lines3d.load(path)
    cam = _camera(args, mesh)
    options = {name: getattr(args, name) for name in _option_names()}
    drawing = lines3d.extract(mesh, cam, lines=args.lines, visibility=not args.no_visibility, **options)
    drawing.to_svg(output, hidden=args.hidden, title=f"lines3d drawing of {os.path.basename(label)}")
    logging.getLogger("lines3d").info("wrote %s", output)


def _one_line(exc):
    text = " ".join(str(exc).split())  # messages may quote file content: keep them on one line
    return text or type(exc).__name__


def draw(args):
    """Run ``draw``; returns the exit status."""
    from .errors import Lines3dError

    to_dir = _check_args(args)
    jobs = _outputs(args, to_dir)
    status = 0
    for label, path, output in jobs:
        try:
            _draw_one(args, label, path, output)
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
        print(f"lines3d: error: {msg}", file=sys.stderr)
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
