"""Reading a binary glTF (.glb) file: its own bytes only, its node tree bounded and flattened in one pass.

trimesh reads the primitives' geometry (accessors, buffer views, strips); the scene is not built
through ``trimesh.Scene``, whose flattening looks a shortest path up per node (a 131 KB file whose
4000 nodes form one chain ran for more than 100 s). Here the glTF JSON is checked first, in one
pass over the node tree and before any geometry is decoded:

- every node has at most one parent and no cycle is reached (glTF 2.0 requires disjoint trees);
- the node count, the depth of the tree, the number of mesh instances and the triangles and
  vertices of the flattened result stay within :class:`Limits`, so a small file cannot ask for
  unbounded time or memory (200k instances of one mesh in a 4 MB file are refused at once);
- no buffer or image lives in another file.

Then each instance's transform is composed on the way down the tree (glTF's ``matrix``, or
``T * R * S``), and the instances are written into one preallocated vertex and face array.
A transform with a negative determinant (a mirror) reverses the winding, as glTF specifies.

Example
-------
>>> Limits().depth, Limits(instances=50_000).instances
(256, 50000)
"""
from __future__ import annotations

import dataclasses
import io
import json
import struct

import numpy as np

from .errors import MeshFileError, OptionError

_TRIANGLES, _STRIP, _FAN = 4, 5, 6


@dataclasses.dataclass(frozen=True)
class Limits:
    """Bounds on what a .glb file may ask for; past one, :func:`read` raises MeshFileError naming it.

    Parameters
    ----------
    nodes : int
        Nodes in the file.
    depth : int
        Levels of the node tree (a root alone is depth 1).
    instances : int
        Mesh-bearing nodes reached from the scene: each is one copy of its mesh in the result.
    triangles : int
        Triangles of the flattened result (every instance counted); its vertices may number at
        most three times as many. 10M triangles and 30M vertices are about 1 GB of arrays.
    """

    nodes: int = 100_000
    depth: int = 256
    instances: int = 10_000
    triangles: int = 10_000_000

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise OptionError(f"glb limit {field.name} must be an integer >= 1, got {value!r}")

    @classmethod
    def parse(cls, text) -> "Limits":
        """Limits from ``"instances=50000,depth=512"`` (the fields not named keep their defaults).

        Raises
        ------
        OptionError
            An unknown name or a value that is not a positive integer.
        """
        names = [f.name for f in dataclasses.fields(cls)]
        values = {}
        for part in str(text).split(","):
            name, _, value = part.partition("=")
            name = name.strip()
            if name not in names:
                raise OptionError(f"glb limits: unknown limit {name!r} in {text!r}; known: " + ", ".join(names))
            try:
                values[name] = int(value.strip())
            except ValueError:
                raise OptionError(f"glb limit {name} must be an integer >= 1, got {value.strip()!r}") from None
        return cls(**values)


def _bad(path, why) -> MeshFileError:
    return MeshFileError(f"cannot read mesh file {path}: not a valid GLB file ({why})")


def header(path, data):
    """The glTF JSON of a .glb file's bytes, as a dict; MeshFileError if there is none.

    A JSON nested too deeply for Python's parser (RecursionError) is refused as invalid.
    """
    try:
        magic, _, _ = struct.unpack_from("<4sII", data, 0)
        length, kind = struct.unpack_from("<I4s", data, 12)
        if magic != b"glTF" or kind != b"JSON":
            raise ValueError("no glTF header")
        doc = json.loads(data[20:20 + length].decode("utf-8"))
    except RecursionError:
        raise _bad(path, "its JSON is nested too deeply") from None
    except (struct.error, ValueError, UnicodeDecodeError) as exc:
        raise _bad(path, exc) from None
    if not isinstance(doc, dict):
        raise _bad(path, f"its JSON is a {type(doc).__name__}, not an object")
    return doc


def _list(doc, name, path):
    value = doc.get(name, [])
    if not isinstance(value, list):
        raise _bad(path, f"{name} must be a list, got {type(value).__name__}")
    return value


def _index(value, n, what, path):
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < n:
        raise _bad(path, f"{what} must be an index below {n}, got {str(value)[:40]}")
    return value


def _count(accessors, i):
    """The ``count`` of accessor ``i``, or 0 when it is not there (trimesh then reports the file)."""
    if isinstance(i, int) and not isinstance(i, bool) and 0 <= i < len(accessors) and isinstance(accessors[i], dict):
        c = accessors[i].get("count", 0)
        if isinstance(c, int) and not isinstance(c, bool) and c > 0:
            return c
    return 0


def _mesh_sizes(doc, path):
    """[(triangles, vertices)] of each mesh in the JSON, from its accessors' declared counts."""
    accessors = _list(doc, "accessors", path)
    sizes = []
    for k, m in enumerate(_list(doc, "meshes", path)):
        prims = m.get("primitives", []) if isinstance(m, dict) else []
        if not isinstance(prims, list):
            raise _bad(path, f"meshes[{k}].primitives must be a list")
        t = v = 0
        for p in prims:
            if not isinstance(p, dict) or not isinstance(p.get("attributes"), dict):
                continue
            mode = p.get("mode", _TRIANGLES)
            if mode not in (_TRIANGLES, _STRIP, _FAN):
                continue
            n = _count(accessors, p["attributes"].get("POSITION"))
            corners = _count(accessors, p["indices"]) if "indices" in p else n
            t += corners // 3 if mode == _TRIANGLES else max(corners - 2, 0)
            v += n
        sizes.append((t, v))
    return sizes


def check(path, doc, limits=None):
    """Refuse a glTF JSON (``doc``, from :func:`header`) that refers to other files, whose nodes are not
    disjoint trees, or that asks for more than ``limits`` (:class:`Limits`; None: the defaults).

    One pass over the nodes reached from the scene, iterative (no recursion, whatever the depth).

    Returns
    -------
    (instances, triangles) : (int, int)
        The mesh instances the scene holds and the triangles of the flattened result.

    Raises
    ------
    MeshFileError
        Naming the file and the limit or the node at fault.
    """
    limits = Limits() if limits is None else limits
    for group in ("buffers", "images"):
        for item in _list(doc, group, path):
            uri = item.get("uri") if isinstance(item, dict) else None
            if isinstance(uri, str) and not uri.startswith("data:"):
                raise MeshFileError(f"mesh file {path} refers to another file ({uri[:60]!r}); lines3d only "
                                    "reads self-contained files")
    nodes = _list(doc, "nodes", path)
    if len(nodes) > limits.nodes:
        raise MeshFileError(f"mesh file {path} has {len(nodes)} glTF nodes, more than the limit of "
                            f"{limits.nodes} (glb limit 'nodes')")
    scenes = _list(doc, "scenes", path)
    if not scenes:
        return 0, 0
    scene = scenes[_index(doc.get("scene", 0), len(scenes), "scene", path)]
    roots = scene.get("nodes", []) if isinstance(scene, dict) else []
    if not isinstance(roots, list):
        raise _bad(path, "the scene's nodes must be a list")
    sizes = _mesh_sizes(doc, path)
    seen = bytearray(len(nodes))
    stack = [(_index(r, len(nodes), "a scene root", path), 1) for r in reversed(roots)]
    instances = triangles = vertices = 0
    while stack:
        i, depth = stack.pop()
        if seen[i]:
            raise _bad(path, f"node {i} has two parents or is its own ancestor (glTF nodes form disjoint trees)")
        seen[i] = 1
        if depth > limits.depth:
            raise MeshFileError(f"mesh file {path}: its glTF node tree is deeper than the limit of "
                                f"{limits.depth} levels (glb limit 'depth')")
        node = nodes[i]
        if not isinstance(node, dict):
            raise _bad(path, f"node {i} is not an object")
        if "mesh" in node:
            t, v = sizes[_index(node["mesh"], len(sizes), f"node {i}'s mesh", path)]
            instances, triangles, vertices = instances + 1, triangles + t, vertices + v
            if instances > limits.instances:
                raise MeshFileError(f"mesh file {path} places more than {limits.instances} mesh instances "
                                    "(glb limit 'instances')")
            if triangles > limits.triangles or vertices > 3 * limits.triangles:
                raise MeshFileError(f"mesh file {path}: its instanced meshes hold more than {limits.triangles} "
                                    f"triangles (or {3 * limits.triangles} vertices) (glb limit 'triangles')")
        children = node.get("children", [])
        if not isinstance(children, list):
            raise _bad(path, f"node {i}'s children must be a list")
        stack.extend((_index(c, len(nodes), f"a child of node {i}", path), depth + 1) for c in reversed(children))
    return instances, triangles


def read(path, data, limits=None):
    """(V (n, 3) float64, F (m, 3) int64) of every mesh instance in a .glb file's bytes, in world space.

    The JSON is checked by :func:`check` first. Only triangle primitives (triangles, strips) count;
    lines and points are left out. Nothing outside ``data`` is opened.

    Raises
    ------
    MeshFileError
        A file that is not a valid self-contained GLB, exceeds ``limits``, or holds no triangles.
    """
    check(path, header(path, data), limits)
    from trimesh.exchange.gltf import load_glb

    try:
        scene = load_glb(io.BytesIO(data), skip_materials=True)
    except MemoryError:
        raise MeshFileError(f"cannot read mesh file {path}: it declares more data than fits in memory") from None
    except RecursionError:
        raise _bad(path, "nested too deeply") from None
    except Exception as exc:  # trimesh raises many kinds of errors for junk
        text = " ".join(str(exc).split())[:200]
        raise _bad(path, f"{type(exc).__name__}: {text}" if len(text) < 12 else text) from None
    geometry = {name: g for name, g in scene["geometry"].items() if _is_triangles(g)}
    instances = _flatten(scene["graph"], scene["base_frame"], geometry)
    if not instances:
        raise MeshFileError(f"cannot read mesh file {path}: the scene holds no triangle mesh")
    n = sum(len(geometry[g]["vertices"]) for g, _ in instances)
    m = sum(len(geometry[g]["faces"]) for g, _ in instances)
    V, F = np.empty((n, 3)), np.empty((m, 3), np.int64)
    at_v = at_f = 0
    for name, M in instances:  # one array operation per instance; Limits bounds their number
        g = geometry[name]
        v, f = np.asarray(g["vertices"], np.float64), np.asarray(g["faces"])
        with np.errstate(over="ignore", invalid="ignore"):  # checked below
            V[at_v:at_v + len(v)] = v @ M[:3, :3].T + M[:3, 3]
        F[at_f:at_f + len(f)] = (f[:, ::-1] if np.linalg.det(M[:3, :3]) < 0 else f) + at_v
        at_v, at_f = at_v + len(v), at_f + len(f)
    if not np.isfinite(V).all():
        raise MeshFileError(f"cannot read mesh file {path}: its node transforms give non-finite vertex positions")
    return V, F


def _is_triangles(g):
    f, v = g.get("faces"), g.get("vertices")
    if f is None or v is None:
        return False
    f, v = np.asarray(f), np.asarray(v)
    return f.ndim == 2 and f.shape[1] == 3 and len(f) > 0 and f.dtype.kind in "iu" and v.ndim == 2 and v.shape[1] == 3


def _flatten(graph, base, geometry):
    """[(geometry name, (4, 4) world transform)] of the edges in trimesh's glTF ``graph`` (dicts with
    frame_from, frame_to, matrix, geometry) reached from ``base``: one depth-first pass composing the
    transforms, in the edges' order. A frame is entered once, so no edge list can loop."""
    children = {}
    for e in graph:
        children.setdefault(e["frame_from"], []).append(e)
    out, entered = [], {base}
    stack = [(base, np.eye(4))]
    while stack:
        frame, M = stack.pop()
        below = []
        for e in children.get(frame, ()):
            if e["frame_to"] in entered:
                continue
            entered.add(e["frame_to"])
            N = M @ np.asarray(e.get("matrix", np.eye(4)), np.float64)
            if e.get("geometry") in geometry:
                out.append((e["geometry"], N))
            below.append((e["frame_to"], N))
        stack.extend(reversed(below))
    return out
