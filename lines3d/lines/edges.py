"""View-independent lines along mesh edges: creases and boundaries."""
import numpy as np

from ..isolines import edge_segments


def creases(fields):
    """Interior edges whose dihedral deviation exceeds ``crease_angle`` degrees (strength 1)."""
    m = fields.mesh
    mask = m.crease_edges(fields.options["crease_angle"])
    return edge_segments(m.vertices, m.edges, mask, {"strength": np.ones(len(mask))})


def boundaries(fields):
    """Edges with exactly one incident face (strength 1)."""
    m = fields.mesh
    mask = m.boundary_edges()
    return edge_segments(m.vertices, m.edges, mask, {"strength": np.ones(len(mask))})
