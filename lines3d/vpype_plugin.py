"""vpype plugin: ``vpype lines3d MESH [options] linemerge linesort write out.svg``.

A global command registered under the ``vpype.plugins`` entry point (``pip install lines3d[vpype]``).
It draws the mesh with :func:`lines3d.extract`, processes the strokes for plotting
(:meth:`lines3d.Drawing.strokes`) and adds each kind, and with ``--hidden`` each kind's hidden lines, as
its own vpype layer (new layer ids after the document's existing ones), named after the kind
(``vp_name``) with the style's colour and pen width (``vp_color``, ``vp_pen_width``). Coordinates are
the camera's image pixels (CSS px, vpype's unit); the page is set to the image size when the document
has none.

This module imports vpype and click: lines3d itself never imports it.
"""
from __future__ import annotations

import types

import click

try:
    import vpype as vp
    import vpype_cli
except ImportError as exc:  # pragma: no cover - only without the extra
    raise ImportError("the lines3d vpype plugin needs vpype: pip install 'lines3d[vpype]'") from exc

from . import cli
from .cli import DEFAULT_DIRECTION, _camera
from .drawing import DEFAULTS, OPTIONS, _check_lines
from .errors import Lines3dError
from .examples import NAMES


def _parsed(parse):
    """A click callback from one of the CLI's argparse type functions (same checks, same messages)."""
    import argparse

    def callback(ctx, param, value):
        if value is None:
            return None
        try:
            return parse(value)
        except argparse.ArgumentTypeError as exc:
            raise click.BadParameter(str(exc)) from None

    return callback


_triple, _size = _parsed(cli._triple), _parsed(cli._size)


def _options(f):
    """The extract() options as click options (--crease-angle ...), defaults from lines3d.drawing.OPTIONS."""
    for name, (default, text) in reversed(list(OPTIONS.items())):
        f = click.option("--" + name.replace("_", "-"), name, type=float if isinstance(default, float) else str,
                         default=default, show_default=True,
                         help=text)(f)
    return f


def document_layers(drawing, hidden=None, style=None, **process_options):
    """[(name, lines (list of complex arrays, px), colour, pen width px)]: one entry per non-empty layer
    of the drawing's plotter-ready strokes, hidden layers first (see :meth:`lines3d.Drawing.strokes`)."""
    from .style import _layer_line, _layers, plot_strokes

    st, S, keys, _ = plot_strokes(drawing, style, hidden, None, **drawing._process(process_options))
    out = []
    for label, kind, is_hidden, L in _layers(S, keys):
        if not len(L):
            continue
        lines = [p[:, 0] + 1j * p[:, 1] for p in L.to_list()]
        ls = _layer_line(st, kind, is_hidden)
        out.append((label, lines, ls.color, ls.width))
    return out


@click.command("lines3d")
@click.argument("mesh", type=vpype_cli.PathType(dir_okay=False))
@click.option("--lines", default="contours,creases,boundaries", show_default=True,
              help="comma-separated line kinds (lines3d kinds)")
@click.option("--eye", callback=_triple, help="eye position x,y,z (default: framed from --direction)")
@click.option("--target", callback=_triple, help="point looked at (default: the mesh's bounding-box centre)")
@click.option("--up", callback=_triple, default="0,1,0", show_default=True, help="up direction")
@click.option("--direction", callback=_triple, default=",".join(f"{v:g}" for v in DEFAULT_DIRECTION),
              show_default=True, help="direction from the mesh toward the eye, when --eye is not given")
@click.option("--fov", type=float, default=30.0, show_default=True, help="vertical field of view, degrees")
@click.option("--ortho", is_flag=True, help="orthographic projection")
@click.option("--size", callback=_size, default="800x600", show_default=True, help="image size WxH in pixels")
@_options
@click.option("--hidden", is_flag=True, help="also add the hidden lines, one layer per kind")
@click.option("--style", default="plotter", show_default=True,
              help="style preset or .toml/.json file: layer colours and pen widths, weak strokes dropped")
@click.option("--merge-kinds", is_flag=True, help="one layer for all kinds")
@click.option("--raw", is_flag=True, help="no lines3d stroke processing (leave it to linemerge/linesort)")
@vpype_cli.global_processor
def lines3d_command(document, mesh, lines, eye, target, up, direction, fov, ortho, size, hidden, style,
                    merge_kinds, raw, **options):
    """Line drawing of a 3-D mesh (contours, creases, ...), one layer per line kind.

    MESH is a mesh file, or the name of a built-in example (vase, bolt, torus) when no such file exists.
    """
    import os

    import lines3d

    example = mesh if mesh in NAMES and not os.path.exists(mesh) else None
    try:
        names = _check_lines(lines)
        m = lines3d.examples.mesh(example) if example else lines3d.load(mesh)
        args = types.SimpleNamespace(size=size, ortho=ortho, eye=eye, target=target, up=up, direction=direction,
                                     fov=fov)
        cam = _camera(args, m)
        drawing = lines3d.extract(m, cam, lines=names, **{k: options[k] for k in DEFAULTS})
        proc = dict(merge_kinds=merge_kinds)
        if raw:
            proc.update(dedupe_tolerance=None, doubles_tolerance=None, merge_tolerance=None, simplify_tolerance=None,
                        reversal_tolerance=None, remnant_tolerance=None, order_strokes=False)
        layers = document_layers(drawing, hidden=True if hidden else None, style=style, **proc)
    except Lines3dError as exc:
        raise click.ClickException(str(exc)) from None
    for name, polylines, colour, width in layers:
        lid = document.free_id()
        document.add(vp.LineCollection(polylines), lid)
        layer = document.layers[lid]
        layer.set_property(vp.METADATA_FIELD_NAME, name)
        layer.set_property(vp.METADATA_FIELD_COLOR, vp.Color(colour))
        layer.set_property(vp.METADATA_FIELD_PEN_WIDTH, float(width))
    if document.page_size is None:
        document.page_size = (float(cam.width), float(cam.height))
    return document


lines3d_command.help_group = "Plugins"
