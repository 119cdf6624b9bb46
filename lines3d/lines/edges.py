"""View-independent lines along mesh edges: creases and boundaries."""
import numpy as np

from ..isolines import edge_segments


def creases(fields):
    """Interior edges whose dihedral deviation exceeds ``crease_angle`` degrees (strength 1).

    Scan noise is dropped: a connected network of crease edges is kept only if it is at
    least ``crease_min_length`` mean edge lengths long in all, or closed (no free end)
    with more than three edges. On scans, isolated folds of one to a few noisy triangles
    pass any useful angle (the bunny has 131 networks at 45 degrees, 112 of them shorter
    than 4 edge lengths, and spike triangles make 3-edge loops), while a modelled crease
    runs on across many edges, closes a rim or joins others at corners (a cube's 12
    creases are one network).
    """
    m = fields.mesh
    fe = m.feature_edges(fields.options["crease_angle"])
    keep = fe.kept(fields.options["crease_min_length"])
    return edge_segments(m.vertices, fe.crease_vertices[keep], fe.crease[keep],
                         {"strength": np.ones(int(keep.sum()))})


def boundaries(fields):
    """Edges with exactly one incident face (strength 1)."""
    m = fields.mesh
    fe = m.feature_edges(fields.options["crease_angle"])
    return edge_segments(m.vertices, fe.boundary_vertices, fe.boundary, {"strength": np.ones(len(fe.boundary))})
