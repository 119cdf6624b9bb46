"""Per-mesh caches: a new view reuses what does not depend on the view (a guard, not a timing)."""
import numpy as np
import pytest

import lines3d
import meshes
from lines3d.mesh import Curvature


def test_new_view_reuses_curvature_and_view_independent_lines():
    V, F = meshes.torus(nu=60, nv=24)
    mesh = lines3d.Mesh(*meshes.perturb(V, F, jitter=0.02, seed=5)[:1], F)
    kinds = ["contours", "ridges", "valleys", "creases", "boundaries", "suggestive_contours"]
    cams = [lines3d.Camera.fit(mesh, direction=d) for d in ((0, 0.5, 1), (1, 0.2, 0.3))]
    first = lines3d.extract(mesh, cams[0], lines=kinds)
    computed = Curvature.computed
    def polylines():  # the mesh's in-memory entries (kind "polylines <name>", then the options)
        return {k: v for k, v in mesh._cache.items() if str(k[0]).startswith("polylines ")}

    cached = polylines()
    assert {k[0].split()[1] for k in cached} == {"ridges", "valleys", "creases", "boundaries"}
    second = lines3d.extract(mesh, cams[1], lines=kinds)
    assert Curvature.computed == computed, "a new camera must not recompute curvature"
    again = polylines()
    assert all(again[k] is cached[k] for k in cached), "view-independent polylines are chained once"
    # a changed option they depend on is a new cache entry, not a stale one; the view's options are not
    lines3d.extract(mesh, cams[1], lines=["ridges"], ridge_threshold=0.05)
    assert sum(k[0] == "polylines ridges" for k in polylines()) == 2
    lines3d.extract(mesh, cams[1], lines=["ridges", "creases"], sample_step=3.0, min_length=1.0, min_strength=0.2)
    assert len(polylines()) == len(cached) + 1
    lines3d.extract(mesh, cams[1], lines=["creases"], crease_min_length=0.0)
    assert len(polylines()) == len(cached) + 2
    assert first.kinds == second.kinds


def test_a_view_independent_kind_reads_only_the_options_it_declares(monkeypatch):
    """Its cached polylines are keyed by Kind.options: a function reading another option fails loudly
    instead of leaving a stale entry for other values of it."""
    from lines3d import lines as kinds_module

    def reads_more(fields):
        fields.options["min_length"]
        return kinds_module.KINDS["boundaries"].function(fields)

    monkeypatch.setitem(kinds_module.KINDS, "boundaries", kinds_module.KINDS["boundaries"]._replace(function=reads_more))
    mesh = lines3d.examples.mesh("vase")
    cam = lines3d.Camera.fit(mesh, direction=(0, 0.5, 1))
    with pytest.raises(KeyError, match="'boundaries' read the option 'min_length'"):
        lines3d.extract(mesh, cam, lines=["boundaries"])
    assert lines3d.extract(mesh, cam, lines=["contours"]).kinds == ["contours"]  # view-dependent: unrestricted
