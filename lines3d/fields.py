"""Per-view fields of one (mesh, camera) pair, computed on first use."""
from __future__ import annotations

from functools import cached_property

import numpy as np

#: Suggestive contours fade in over tan(theta) D_w kr in [0, SC_FADE / fs^2] (DeCarlo et al. 2004).
SC_FADE = 0.03
#: The low threshold of each curvature kind's hysteresis (:mod:`lines3d.lines.curvature_lines`), as a
#: fraction of its threshold option (Canny's ratio of 0.4-0.5): the test of a chain's weak parts, which
#: a strong part elsewhere on the chain keeps. Apparent ridges take a higher one: their test
#: (q1^2 > T) holds on 42 % of a scan's faces at T and on 55 % at T / 2, and each candidate face costs
#: a derivative per view.
HYSTERESIS = {"suggestive_contours": 0.5, "ridges": 0.5, "valleys": 0.5, "apparent_ridges": 0.8}
#: Least smoothing (mean edge lengths) of :attr:`ViewFields.stable_curvature`: the curvature of the
#: contours' kr trim and of apparent ridges.
STABLE_SMOOTHING = 2.0
#: The automatic smoothing of the contour normals is at most this many pixels: a wider one moves the
#: contour visibly off the outline.
CONTOUR_SMOOTHING_CAP = 3.0
#: The smoothing of the contour normals is rounded to a multiple of this many mean edge lengths.
CONTOUR_SIGMA_STEP = 0.25


class ViewFields:
    """View-dependent per-vertex scalars on the mesh's smooth surface.

    Parameters
    ----------
    mesh : Mesh
    camera : Camera
    options : dict
        The extraction options (``crease_angle`` selects the smooth surface).
    reuse : bool
        Take the field arrays from the mesh's per-thread scratch arrays (:mod:`lines3d.workspace`):
        faster, but they are overwritten by the next ViewFields of the same mesh that reuses them.
        :func:`~lines3d.extract` does, as its fields do not outlive it.
    render : callable, optional
        ``render()`` -> the mesh's :class:`~lines3d.visibility.DepthBuffer` for this camera, called once
        on first use of :attr:`depth_buffer` (the footprint kinds read it; the caller, which owns the
        visibility step, provides it, so fields import nothing of a later stage).
    """

    def __init__(self, mesh, camera, options, reuse=False, render=None):
        self.mesh, self.camera, self.options, self.reuse = mesh, camera, options, reuse
        self.surface = mesh.smooth_surface(options["crease_angle"])
        self._render = render

    def work(self, name, shape, dtype=np.float64):
        """An uninitialized (shape) array for an intermediate field of this view: scratch when
        ``reuse``, else fresh."""
        if not self.reuse:
            return np.empty(shape, dtype)
        from .workspace import scratch

        return scratch(self.mesh, name, shape, dtype)

    @cached_property
    def _scalars(self):
        """(4, ns) rows: SC strength, SC test, n.v, kr sin^2. Consecutive rows in the order the line
        kinds stack them (attributes, then tests), so isolines passes them on without a copy."""
        return self.work("scalars", (4, len(self.surface.vertices)))

    @cached_property
    def _frame(self):
        """ndotv, u, w2, kr_sin2, contour_ndotv, contour_kr, and u, w2 in the frame of
        :attr:`stable_curvature` (ns,) each, in one kernel pass."""
        from .kernels import frame_fields

        s, cam, o = self.surface, self.camera, self.options
        n = len(s.vertices)
        _, _, ndotv, kr = self._scalars
        c = self.curvature
        u, w2, ndotv_c = self.work("u", n), self.work("w2", n), self.work("contour_ndotv", n)
        Nc = self.mesh.contour_normals(o["crease_angle"], o["crease_min_length"], self.contour_sigma)
        cc = self.stable_curvature
        if cc is c:  # one frame: the kernel writes the same values to the same arrays twice, in cache
            u_c, w2_c, kr_c = u, w2, kr
        else:
            u_c, w2_c, kr_c = self.work("stable_u", n), self.work("stable_w2", n), self.work("contour_kr", n)
        frame_fields(s.vertices, s.normals, Nc, c.e1, c.e2, c.k1, c.k2, cc.e1, cc.e2, cc.k1, cc.k2, cam.eye,
                     cam.forward, cam.perspective, ndotv, ndotv_c, u, w2, kr, u_c, w2_c, kr_c)
        return ndotv, u, w2, kr, ndotv_c, kr_c, u_c, w2_c

    @cached_property
    def stable_curvature(self):
        """:attr:`curvature`, smoothed at least ``STABLE_SMOOTHING`` mean edge lengths (the same one when
        the drawing's smoothing is that or more). Two kinds read it: the contours, which use only the
        sign of kr, over visible stretches (on a coarse or noisy mesh the unsmoothed kr flickers
        across 0 face by face), and apparent ridges, whose test holds on about half a scan's faces
        and costs a derivative on each per view, and which draw the same strong lines either way
        (benchmarks/RESULTS.md)."""
        o = self.options
        if o["smoothing"] >= STABLE_SMOOTHING:
            return self.curvature
        return self.mesh.curvature(o["crease_angle"], STABLE_SMOOTHING)

    @property
    def contour_kr(self):
        """(ns,) kr sin^2(theta) from :attr:`stable_curvature`, the contours' trim attribute."""
        return self._frame[5]

    @cached_property
    def contour_sigma(self):
        """World width of the smoothing of the contour normals: ``contour_smoothing`` pixels
        (:attr:`pixel`), or with ``"auto"`` the curvature's ``smoothing`` (mean edge lengths)
        but at most ``CONTOUR_SMOOTHING_CAP`` pixels; rounded to a multiple of ``CONTOUR_SIGMA_STEP``
        mean edge lengths (so nearby views share one cached field), 0 under that step."""
        o, h = self.options, self.surface.mean_edge_length
        if o.get("contour_smoothing", 0.0) == "auto":
            width = min(float(o["smoothing"]) * h, CONTOUR_SMOOTHING_CAP * self.pixel)
        else:
            width = float(o.get("contour_smoothing", 0.0)) * self.pixel
        if not width or h <= 0:
            return 0.0
        return CONTOUR_SIGMA_STEP * h * round(width / (CONTOUR_SIGMA_STEP * h))

    @cached_property
    def pixel(self):
        """World length of one pixel at the mesh's median view depth: the measure
        :func:`lines3d.scale.auto_smoothing` takes too (:func:`lines3d.scale.pixel_length`)."""
        from .scale import pixel_length

        return pixel_length(self.camera, self.mesh.depth_sample(self.options["crease_angle"]))

    @cached_property
    def depth_buffer(self):
        """The mesh's :class:`~lines3d.visibility.DepthBuffer` for this camera, from ``render``: the
        visibility of every kind, and the footprint the silhouette is traced from (rendered once)."""
        if self._render is None:
            raise ValueError("these ViewFields were made without a depth buffer (render=)")
        return self._render()

    @property
    def ndotv(self):
        """(ns,) n . v at the smooth vertices."""
        return self._frame[0]

    @property
    def contour_ndotv(self):
        """(ns,) n . v at the smooth vertices with the contour normals of
        :meth:`lines3d.mesh.Mesh.contour_normals` (split at drawn creases only)."""
        return self._frame[4]

    def facing(self, faces):
        """(k,) (p1 - p0) x (p2 - p0) . v at the centroids of the given faces (k,) int: the sign of
        n_f . v (positive on front faces), from those faces alone (no per-mesh normals)."""
        m = self.mesh
        P = m.vertices[m.faces[faces]]
        normal = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
        return np.einsum("ij,ij->i", normal, self.camera.view_vectors(P.mean(axis=1)))

    # --- curvature-based fields (need the mesh's cached curvature) ------------------
    @cached_property
    def curvature(self):
        """The mesh's cached :class:`~lines3d.mesh.Curvature` of the smooth surface."""
        return self.mesh.curvature(self.options["crease_angle"], self.options["smoothing"])

    @property
    def frame_view(self):
        """(u, w2): the view vector in each principal frame, u = v.e1, w2 = v.e2 (each (ns,)).

        u^2 + w2^2 = sin^2(theta); (u, w2) is the unnormalized tangent view direction w.
        """
        return self._frame[1], self._frame[2]

    @property
    def kr_sin2(self):
        """(ns,) radial curvature times sin^2(theta): k1 u^2 + k2 w2^2 (same zeros and sign as kr)."""
        return self._frame[3]

    @cached_property
    def sc_test(self):
        """(test, strength), each (ns,): the suggestive-contour test and fade (DeCarlo et al. 2003, 2004).

        tan(theta) D_w kr = num / den with D_w kr = C(w, w, w) - 2 tau_r^2 cot(theta) for unit
        tangent w and geodesic torsion tau_r = (k2 - k1) u w2 / sin^2(theta); den = cos(theta)
        sin^2(theta) > 0 on front faces, so num = C(w~, w~, w~) - 2 tau_r^2 sin^2(theta) cos(theta)
        with the unnormalized w~ = (u, w2). test = num - den * T (> 0 where the test holds) with the
        hysteresis' low threshold T = HYSTERESIS[kind] * sc_threshold / fs^2
        (:mod:`lines3d.lines.curvature_lines`); strength = num / (num + den * SC_FADE / fs^2), in [0, 1].
        """
        from .kernels import sc_fields

        u, w2 = self.frame_view
        c = self.curvature
        fs2 = c.feature_size ** 2
        strength, test = self._scalars[0], self._scalars[1]
        threshold = HYSTERESIS["suggestive_contours"] * self.options["sc_threshold"] / fs2
        sc_fields(c.k1, c.k2, c.C, u, w2, self.ndotv, threshold, SC_FADE / fs2, test, strength)
        return test, strength

    @cached_property
    def view_curvature(self):
        """(q1, t1, stretch, test, strength): largest singular value q1 (ns,) of Q = S P^-1 and its
        surface direction t1 (ns, 3), with the apparent ridge test and strength (each (ns,)), from
        :attr:`stable_curvature`.

        Judd et al. 2007: P^-1 = I + (sec(theta) - 1) w w^T with unit tangent w. The
        right singular vector s1 is a screen direction; the surface moves along P^-1 s1,
        which t1 is the unit vector of. The stretch |P^-1 s1| makes a surface derivative along t1
        a derivative per screen length. test = q1^2 - T (> 0 where it holds) with the hysteresis'
        low threshold T = HYSTERESIS[kind] * ar_threshold / fs^2 (:mod:`lines3d.lines.curvature_lines`);
        strength = 1 - T / q1^2 there, else 0.
        """
        from .kernels import view_curvature

        c = self.stable_curvature
        u, w2 = self._frame[6], self._frame[7]
        n = len(u)
        q1, t1, stretch = self.work("q1", n), self.work("t1", (n, 3)), self.work("stretch", n)
        strength, test = self.work("ar_rows", (2, n))  # rows in the order apparent ridges stack them
        threshold = HYSTERESIS["apparent_ridges"] * self.options["ar_threshold"] / c.feature_size ** 2
        view_curvature(c.k1, c.k2, c.e1, c.e2, u, w2, self.ndotv, threshold, q1, t1, stretch, test, strength)
        return q1, t1, stretch, test, strength

    def directional_gradient(self, f, direction, where):
        """(ns,) grad f . direction at the smooth vertices where ``where`` (ns,) bool, 0 elsewhere.

        grad f is the area-weighted mean of the per-face gradients of the linear interpolant of
        f (ns,) over each vertex's faces; direction is (ns, 3).
        """
        from . import kernels

        s = self.surface
        offsets, faces = self.vertex_faces
        where = np.ascontiguousarray(where, dtype=bool)
        G = self.work("face_gradients", (len(s.faces), 4))
        out = self.work("directional_gradient", len(s.vertices))
        kernels.face_gradients(s.vertices, s.faces, f, where, G)
        kernels.directional_gradient(G, direction, offsets, faces, where, out)
        return out

    @property
    def vertex_faces(self):
        """(offsets (ns + 1,), faces (3 m,)): the faces of smooth vertex v are
        faces[offsets[v]:offsets[v + 1]]. View-independent, cached on the mesh."""
        return self.mesh.smooth_vertex_faces(self.options["crease_angle"])
