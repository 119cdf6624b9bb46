"""Built-in example meshes, generated procedurally (no files needed).

``mesh(name)`` returns a :class:`~lines3d.mesh.Mesh`; ``NAMES`` lists the names.
"""
from __future__ import annotations

import numpy as np

from .errors import OptionError


def lathe(profile, n):
    """Surface of revolution about +y of a profile polyline.

    profile : (k, 2) float of (radius, height); an end with radius 0 becomes a pole.
    n : int, segments around the axis.
    Returns (vertices (v, 3), faces (f, 3)), outward-facing when the profile runs
    with the surface on its right (bottom centre -> up the side -> top centre).
    """
    profile = np.asarray(profile, float)
    theta = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rings = []
    pole = profile[:, 0] <= 0
    V = []
    idx = []
    count = 0
    for (r, y), is_pole in zip(profile, pole):
        if is_pole:
            V.append([[0.0, y, 0.0]])
            idx.append(np.full(n, count))
            count += 1
        else:
            V.append(np.stack([r * np.cos(theta), np.full(n, y), -r * np.sin(theta)], 1))
            idx.append(count + np.arange(n))
            count += n
    V = np.concatenate(V)
    F = []
    for a, b in zip(idx[:-1], idx[1:]):
        a1, b1 = np.roll(a, -1), np.roll(b, -1)
        F.append(np.stack([a, a1, b1], 1))
        F.append(np.stack([a, b1, b], 1))
    F = np.concatenate(F)
    F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])]
    return V, F


def vase(n=128):
    """An open vase: flat base (a crease at its rim), a bulb, a neck, a flared open lip (boundary),
    and a sharp decorative groove (two creases)."""
    t = np.linspace(0, 1, 120)
    y = 0.05 + 1.9 * t
    r = 0.45 + 0.42 * np.sin(np.pi * np.clip(t / 0.75, 0, 1)) ** 1.3 - 0.1 * t + 0.35 * np.clip((t - 0.8) / 0.2, 0, 1) ** 2
    side = np.stack([r, y], 1)
    # a V-shaped groove around the bulb
    k = np.searchsorted(t, 0.3)
    side[k, 0] -= 0.05
    base = np.array([[0.0, 0.0], [0.2, 0.0], [0.4, 0.0], [0.45, 0.05]])
    prof = np.concatenate([base[:-1], side])
    return lathe(prof, n)


def bolt(n=72):
    """A hexagon-headed bolt: a prism head and a cylindrical shaft with a rounded tip (two parts)."""
    head = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.55], [0.0, 0.55]])
    Vh, Fh = lathe(head[::-1] * [1, 1], 6)
    Fh = Fh[:, ::-1]
    tip = np.linspace(0, np.pi / 2, 12)
    ys = np.linspace(-2.2, 0.02, 50)
    shaft = np.concatenate([np.stack([0.5 * np.sin(tip), -2.2 - 0.25 * np.cos(tip)], 1)[:-1],
                            np.stack([np.full_like(ys, 0.5), ys], 1), [[0.0, 0.02]]])
    Vs, Fs = lathe(shaft, n)
    return np.concatenate([Vh, Vs]), np.concatenate([Fh, Fs + len(Vh)])


def torus(R=1.0, r=0.4, nu=160, nv=64):
    """A torus about +y."""
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    prof = np.stack([R + r * np.cos(np.linspace(0, 2 * np.pi, nv, endpoint=False)),
                     r * np.sin(np.linspace(0, 2 * np.pi, nv, endpoint=False))], 1)
    V = np.stack([prof[None, :, 0] * np.cos(u)[:, None], np.broadcast_to(prof[None, :, 1], (nu, nv)),
                  -prof[None, :, 0] * np.sin(u)[:, None]], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a = i * nv + j
    b = ((i + 1) % nu) * nv + j
    c = ((i + 1) % nu) * nv + (j + 1) % nv
    d = i * nv + (j + 1) % nv
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return V, F


_BUILDERS = {"vase": vase, "bolt": bolt, "torus": torus}
NAMES = tuple(_BUILDERS)


def mesh(name="vase"):
    """The built-in example mesh ``name`` (one of ``NAMES``)."""
    from .mesh import Mesh

    if name not in _BUILDERS:
        raise OptionError(f"unknown example {name!r}; known examples: {', '.join(NAMES)}")
    return Mesh(*_BUILDERS[name]())
