"""Visible / hidden labels of extracted lines against an analytic ray cast.

Scenes: two spheres, one partly in front of the other (contours), and an open
tube seen from above at an angle (contours and its two rim boundaries, which
the tube itself partly hides). Both projections.

Each drawn sample (every 0.1 h along the visible and the hidden pieces) is
snapped onto the analytic curve it stands for (the exact contour circle /
ruling, the exact rim circle), so a ray from the eye to it grazes its own
surface exactly instead of cutting the polygonal error. The point is hidden if
the ray hits an analytic surface more than ``TOL`` before it. Samples within
2 h (in 3-D) of a sample with the opposite true label — the visibility
changes — are left out; on the rest >= 99% of the length must be labelled right.
"""
import numpy as np
import pytest
from scipy.spatial import cKDTree

import lines3d
import meshes
import metrics

JITTER = 0.01
TOL = 0.5        # h: an occluder must be this far in front of the point along the ray
BAND = 2.0       # h: samples this close to a true visibility change are not judged
AGREE_GATE = 0.99


# --- analytic surfaces: hits(o, u) -> list of (n,) ray parameters (inf: no hit) -------------------
class Sphere:
    def __init__(self, center, radius):
        self.c, self.r = np.asarray(center, float), float(radius)

    def hits(self, o, u):
        oc = o - self.c
        b = -np.einsum("ij,ij->i", u, oc)
        disc = b * b - (np.einsum("ij,ij->i", oc, oc) - self.r ** 2)
        s = np.sqrt(np.maximum(disc, 0))
        return [np.where(disc >= 0, b - s, np.inf), np.where(disc >= 0, b + s, np.inf)]

    def contour(self, cam):
        """(center, normal, radius) of the exact contour circle for ``cam``."""
        if cam.perspective:
            w = cam.eye - self.c
            D = np.linalg.norm(w)
            return self.c + w * self.r ** 2 / D ** 2, w / D, self.r * np.sqrt(1 - self.r ** 2 / D ** 2)
        return self.c, -cam.forward, self.r

    def surface_distance(self, p):
        return np.abs(np.linalg.norm(p - self.c, axis=1) - self.r)


class OpenTube:
    """x^2 + y^2 = R^2, |z| <= H/2 in the tube frame; world = local @ rot.T."""

    def __init__(self, radius, height, rot):
        self.R, self.H, self.rot = float(radius), float(height), rot

    def hits(self, o, u):
        o, u = o @ self.rot, u @ self.rot  # to the tube frame (rays keep their parameter)
        a = u[:, 0] ** 2 + u[:, 1] ** 2
        b = 2 * (o[:, 0] * u[:, 0] + o[:, 1] * u[:, 1])
        c = o[:, 0] ** 2 + o[:, 1] ** 2 - self.R ** 2
        disc = b * b - 4 * a * c
        ok = (disc >= 0) & (a > 1e-15)
        s = np.sqrt(np.maximum(disc, 0))
        out = []
        for t in ((-b - s) / np.where(ok, 2 * a, 1), (-b + s) / np.where(ok, 2 * a, 1)):
            z = o[:, 2] + t * u[:, 2]
            out.append(np.where(ok & (np.abs(z) <= self.H / 2), t, np.inf))
        return out

    def contour_angles(self, cam):
        """The two angles phi of the contour rulings (tube frame)."""
        if cam.perspective:
            c = self.rot.T @ cam.eye
            base, half = np.arctan2(c[1], c[0]), np.arccos(self.R / np.hypot(c[0], c[1]))
        else:
            d = self.rot.T @ -cam.forward
            base, half = np.arctan2(d[1], d[0]), np.pi / 2
        return np.array([base - half, base + half])

    def snap_contour(self, p, cam):
        L = p @ self.rot
        phi = np.arctan2(L[:, 1], L[:, 0])
        cand = self.contour_angles(cam)
        diff = np.angle(np.exp(1j * (phi[:, None] - cand[None])))
        best = cand[np.argmin(np.abs(diff), axis=1)]
        z = np.clip(L[:, 2], -self.H / 2, self.H / 2)
        return np.column_stack([self.R * np.cos(best), self.R * np.sin(best), z]) @ self.rot.T

    def snap_rim(self, p):
        L = p @ self.rot
        phi = np.arctan2(L[:, 1], L[:, 0])
        z = np.where(L[:, 2] > 0, self.H / 2, -self.H / 2)
        return np.column_stack([self.R * np.cos(phi), self.R * np.sin(phi), z]) @ self.rot.T


def snap_to_circle(p, center, normal, radius):
    q = p - center
    q = q - np.outer(q @ normal, normal)
    return center + radius * q / np.linalg.norm(q, axis=1)[:, None]


def true_visible(points, cam, surfaces, h):
    """(n,) bool: no analytic surface is hit more than TOL * h before the point, on the ray from the eye."""
    if cam.perspective:
        o = np.broadcast_to(cam.eye, points.shape).copy()
    else:
        o = points + cam.forward * (-100.0 * (1 + np.abs(points).max()))  # far in front, toward the eye
    u = points - o
    tp = np.linalg.norm(u, axis=1)
    u = u / tp[:, None]
    hidden = np.zeros(len(points), bool)
    for s in surfaces:
        for t in s.hits(o, u):
            hidden |= (t >= 0) & (t < tp - TOL * h)
    return ~hidden


def labelled_samples(drawing, kind, h):
    """Samples every 0.1 h of the visible and hidden pieces, with their drawn label."""
    pts, lab = [], []
    for hidden in (False, True):
        for p in drawing.polylines(kind, hidden=hidden):
            if len(p):
                s = metrics.sample_polylines([p], 0.1 * h)
                pts.append(s)
                lab.append(np.full(len(s), not hidden))
    return np.concatenate(pts), np.concatenate(lab)


def judge(samples, snapped, drawn_visible, cam, surfaces, h):
    truth = true_visible(snapped, cam, surfaces, h)
    far = np.full(len(samples), np.inf)
    for label in (True, False):
        if (truth == label).any() and (truth != label).any():
            d = cKDTree(samples[truth != label]).query(samples[truth == label])[0]
            far[truth == label] = d
    judged = far >= BAND * h
    agree = float(np.mean(truth[judged] == drawn_visible[judged])) if judged.any() else np.nan
    return {"agree": agree, "agree_all": float(np.mean(truth == drawn_visible)),
            "judged_length": judged.sum() * 0.1, "true_hidden_length": (~truth).sum() * 0.1,
            "drawn_hidden_length": (~drawn_visible).sum() * 0.1, "length": len(samples) * 0.1}


def report(name, r):
    return (f"{name}: {r['agree']:.4f} of {r['judged_length']:.0f}h judged length right "
            f"({r['agree_all']:.4f} with the bands); hidden: true {r['true_hidden_length']:.1f}h, "
            f"drawn {r['drawn_hidden_length']:.1f}h, total {r['length']:.0f}h")


# --- two spheres ------------------------------------------------------------------------------------
SPHERES = [Sphere((0.0, 0.0, 0.0), 1.0), Sphere((0.8, 0.45, 1.8), 0.6)]
SUBDIV = [4, 3]


@pytest.fixture(scope="module")
def two_spheres():
    Vs, Fs, off = [], [], 0
    for i, (s, sub) in enumerate(zip(SPHERES, SUBDIV)):
        V, F = meshes.sphere(1.0, sub)
        Vp, _ = meshes.perturb(V, F, jitter=JITTER, seed=20 + i)
        Vs.append(Vp * s.r + s.c)
        Fs.append(F + off)
        off += len(V)
    mesh = lines3d.Mesh(np.concatenate(Vs), np.concatenate(Fs))
    return mesh, mesh.mean_edge_length


def _camera(projection, eye, fov, view_height):
    if projection == "perspective":
        return lines3d.Camera(eye=eye, target=(0, 0, 0), up=(0, 1, 0), fov=fov, width=800, height=600)
    return lines3d.Camera(eye=eye, target=(0, 0, 0), up=(0, 1, 0), width=800, height=600,
                          projection="orthographic", view_height=view_height)


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_two_spheres_contour_visibility(two_spheres, projection):
    mesh, h = two_spheres
    cam = _camera(projection, (0.4, 0.3, 6.0), 40.0, 3.5)
    drawing = lines3d.extract(mesh, cam, lines=["contours"], visibility=True)
    samples, drawn = labelled_samples(drawing, "contours", h)
    own = np.argmin([s.surface_distance(samples) for s in SPHERES], axis=0)
    snapped = samples.copy()
    for k, s in enumerate(SPHERES):
        m = own == k
        snapped[m] = snap_to_circle(samples[m], *s.contour(cam))
    r = judge(samples, snapped, drawn, cam, SPHERES, h)
    msg = report(f"two spheres {projection}", r)
    print(msg)
    assert r["true_hidden_length"] > 10 and r["length"] - r["true_hidden_length"] > 10, \
        "the scene must hide a good part of the back sphere's contour: " + msg
    assert r["agree"] >= AGREE_GATE, msg
    # the front sphere's contour is never hidden
    front = own == 1
    assert drawn[front].all(), f"{(~drawn[front]).sum() * 0.1:.1f}h of the front contour marked hidden"


# --- open tube -----------------------------------------------------------------------------------------
TUBE_R, TUBE_H = 1.0, 3.0


@pytest.fixture(scope="module")
def tube():
    V, F = meshes.cylinder(TUBE_R, TUBE_H, nu=96, nz=40)
    Vp, rot = meshes.perturb(V, F, jitter=JITTER, seed=31)
    mesh = lines3d.Mesh(Vp, F)
    return mesh, mesh.mean_edge_length, OpenTube(TUBE_R, TUBE_H, rot)


TUBE_VIEWS = [(p, e) for p in ("perspective", "orthographic") for e in ((2.5, 1.0, 5.0), (4.0, -1.0, 3.0))]


@pytest.mark.parametrize("projection,eye_local", TUBE_VIEWS)
def test_open_tube_rim_and_contour_visibility(tube, projection, eye_local):
    mesh, h, shape = tube
    eye = shape.rot @ np.asarray(eye_local)
    cam = _camera(projection, eye, 45.0, 4.5)
    drawing = lines3d.extract(mesh, cam, lines=["contours", "boundaries"], visibility=True)

    samples, drawn = labelled_samples(drawing, "boundaries", h)
    r = judge(samples, shape.snap_rim(samples), drawn, cam, [shape], h)
    msg = report(f"tube rims {projection} {eye_local}", r)
    print(msg)
    assert r["true_hidden_length"] > 10, "the view must hide part of a rim: " + msg
    assert r["agree"] >= AGREE_GATE, msg

    samples, drawn = labelled_samples(drawing, "contours", h)
    r = judge(samples, shape.snap_contour(samples, cam), drawn, cam, [shape], h)
    msg = report(f"tube contours {projection} {eye_local}", r)
    print(msg)
    assert r["length"] > 1.9 * TUBE_H / h, "both contour rulings drawn: " + msg
    assert r["agree"] >= AGREE_GATE, msg
