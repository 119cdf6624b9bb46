"""Command line: ``lines3d draw MESH -o OUT.svg`` and ``lines3d kinds``.

Only parses options and calls the API. Bad input exits with status 2 and one
line on stderr; nothing is written unless the drawing succeeds.
"""
from __future__ import annotations

import argparse
import os
import sys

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
    d = sub.add_parser("draw", help="draw a mesh to SVG", description="Draw a mesh to an SVG line drawing.",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    d.error = p.error
    src = d.add_mutually_exclusive_group(required=True)
    src.add_argument("mesh", nargs="?", help="mesh file (any format trimesh reads: obj, ply, off, stl, ...)")
    src.add_argument("--example", choices=NAMES, help="draw a built-in procedural mesh instead of a file")
    d.add_argument("-o", "--output", required=True, help="output file (.svg)")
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


def draw(args):
    import lines3d
    from .errors import OptionError
    from .io import check_writable

    ext = os.path.splitext(args.output)[1].lower()
    if ext != ".svg":
        raise OptionError(f"output must be an .svg file, got {args.output!r}")
    check_writable(args.output)
    mesh = lines3d.examples.mesh(args.example) if args.example else lines3d.load(args.mesh)
    cam = _camera(args, mesh)
    options = {name: getattr(args, name) for name in lines3d.DEFAULTS}
    drawing = lines3d.extract(mesh, cam, lines=args.lines, visibility=not args.no_visibility, **options)
    title = f"lines3d drawing of {args.example or os.path.basename(args.mesh)}"
    drawing.to_svg(args.output, hidden=args.hidden, title=title)


def main(argv=None):
    from .errors import Lines3dError

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command == "kinds":
            from .drawing import kinds

            for name, desc in kinds().items():
                print(f"{name:22s} {desc}")
            return 0
        draw(args)
        return 0
    except (_UsageError, Lines3dError) as exc:
        print(f"lines3d: error: {exc}", file=sys.stderr)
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
        print(f"lines3d: internal error: {type(exc).__name__}: {exc} (set LINES3D_DEBUG=1 for a traceback)",
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
