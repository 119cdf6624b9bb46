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

    def facing(self, faces):
        """(k,) n_f . v at the centroids of the given faces (k,) int: positive on front faces."""
        m = self.mesh
        centroid = m.vertices[m.faces[faces]].mean(axis=1)
        return np.einsum("ij,ij->i", m.face_normals[faces], self.camera.view_vectors(centroid))

    # --- curvature-based fields (need the mesh's cached curvature) ------------------
    @cached_property
    def curvature(self):
        """The mesh's cached :class:`~lines3d.mesh.Curvature` of the smooth surface."""
        return self.mesh.curvature(self.options["crease_angle"], self.options["smoothing"])

    @cached_property
    def frame_view(self):
        """(u, w2): the view vector in each principal frame, u = v.e1, w2 = v.e2 (each (ns,)).

        u^2 + w2^2 = sin^2(theta); (u, w2) is the unnormalized tangent view direction w.
        """
        c = self.curvature
        return np.einsum("ij,ij->i", self.view, c.e1), np.einsum("ij,ij->i", self.view, c.e2)

    @cached_property
    def sin2(self):
        """(ns,) sin^2(theta) = u^2 + w2^2."""
        u, w2 = self.frame_view
        return u * u + w2 * w2

    @cached_property
    def kr_sin2(self):
        """(ns,) radial curvature times sin^2(theta): k1 u^2 + k2 w2^2 (same zeros and sign as kr)."""
        u, w2 = self.frame_view
        c = self.curvature
        return c.k1 * u * u + c.k2 * w2 * w2

    @cached_property
    def sc_test(self):
        """(num, den), each (ns,): tan(theta) D_w kr = num / den (DeCarlo et al. 2003, 2004).

        D_w kr = C(w, w, w) - 2 tau_r^2 cot(theta) for unit tangent w, with geodesic
        torsion tau_r = (k2 - k1) u w2 / sin^2(theta). Multiplying by tan(theta) and by
        den = cos(theta) sin^2(theta) gives num = C(w~, w~, w~) - 2 tau_r^2 sin^2(theta) cos(theta)
        with the unnormalized w~ = (u, w2). den > 0 on front-facing vertices.
        """
        from .curvature import dir_derivative

        u, w2 = self.frame_view
        c = self.curvature
        w = u[:, None] * c.e1 + w2[:, None] * c.e2
        cw = dir_derivative(c.C, c.e1, c.e2, w)
        s2 = self.sin2
        tau2_s2 = np.divide(((c.k2 - c.k1) * u * w2) ** 2, s2, out=np.zeros_like(s2), where=s2 > 0)
        return cw - 2.0 * tau2_s2 * self.ndotv, self.ndotv * s2

    @cached_property
    def view_curvature(self):
        """(q1, t1): largest singular value (ns,) of Q = S P^-1 and its surface direction (ns, 3).

        Judd et al. 2007: P^-1 = I + (sec(theta) - 1) w w^T with unit tangent w. The
        right singular vector s1 is a screen direction; the surface moves along P^-1 s1,
        which t1 is the unit vector of. Also returns the stretch |P^-1 s1| (ns,), so a
        surface derivative along t1 times the stretch is the derivative per screen length.
        """
        from .kernels import compiled

        c = self.curvature
        u, w2 = self.frame_view
        n = len(u)
        q1, t1, stretch = np.empty(n), np.empty((n, 3)), np.empty(n)
        compiled()["_view_curvature"](c.k1, c.k2, c.e1, c.e2, u, w2, self.ndotv, q1, t1, stretch)
        return q1, t1, stretch

    def vertex_gradient(self, f):
        """(ns, 3) area-weighted average of the per-face gradients of a per-vertex field f (ns,)."""
        from .kernels import compiled

        s = self.surface
        out = np.empty((len(s.vertices), 3))
        compiled()["_vertex_gradient"](s.vertices, s.faces, np.ascontiguousarray(f, dtype=np.float64), out)
        return out
