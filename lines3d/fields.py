"""Per-view fields of one (mesh, camera) pair, computed on first use."""
from __future__ import annotations

from functools import cached_property

import numpy as np


class ViewFields:
    """View-dependent per-vertex scalars on the mesh's smooth surface.

    Parameters
    ----------
    mesh : Mesh
    camera : Camera
    options : dict
        The extraction options (``crease_angle`` selects the smooth surface).
    """

    def __init__(self, mesh, camera, options):
        self.mesh, self.camera, self.options = mesh, camera, options
        self.surface = mesh.smooth_surface(options["crease_angle"])

    @cached_property
    def view(self):
        """(ns, 3) unit vectors from each smooth vertex toward the eye."""
        return self.camera.view_vectors(self.surface.vertices)

    @cached_property
    def ndotv(self):
        """(ns,) n . v at the smooth vertices."""
        return np.einsum("ij,ij->i", self.surface.normals, self.view)

    @cached_property
    def face_facing(self):
        """(m,) n_f . (eye - p_f): positive on front faces (perspective), n_f . v (orthographic)."""
        m = self.mesh
        centroid = m.vertices[m.faces].mean(axis=1)
        return np.einsum("ij,ij->i", m.face_normals, self.camera.view_vectors(centroid))
