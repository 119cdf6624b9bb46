import atexit
import os
import shutil
import sys
import tempfile

import pytest

HERE = os.path.dirname(__file__)
sys.path.insert(0, HERE)
SHARED_MESHES = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "meshes"))

# the suite never writes into the user's disk cache (~/.cache/lines3d): CLI runs get a throwaway folder
os.environ["LINES3D_CACHE_DIR"] = tempfile.mkdtemp(prefix="lines3d-test-cache-")
atexit.register(shutil.rmtree, os.environ["LINES3D_CACHE_DIR"], True)


def shared_mesh(name):
    """Path of a mesh in ../shared/meshes, or skip the test when the folder is absent."""
    path = os.path.join(SHARED_MESHES, name)
    if not os.path.exists(path):
        pytest.skip(f"shared mesh {name} not available ({SHARED_MESHES})")
    return path


def pytest_sessionfinish(session, exitstatus):
    """With LINES3D_ACCURACY=path, write the gated cases' figures as a Markdown table."""
    path = os.environ.get("LINES3D_ACCURACY")
    if not path:
        return
    import metrics

    rows = ["| case | mean (h) | p95 (h) | precision@1h | coverage@1h |", "|---|---|---|---|---|"]
    for label, m in sorted(metrics.RECORDED, key=lambda r: r[0]):
        rows.append(f"| {label} | {m['mean']:.3f} | {m['p95']:.3f} | {m['precision']:.3f} | {m['coverage']:.3f} |")
    head = ("# Accuracy of the curvature line classes\n\nMade by `LINES3D_ACCURACY=docs/accuracy.md pytest "
            "tests/test_curvature_lines.py` with the library's default options (the three gentle-ridge rows name "
            "the lower ridge_threshold they use: the default leaves those ridges out by design). Distances are in "
            "mean edge lengths h "
            "of jittered (0.02 h) and rotated meshes; the gates are mean <= 0.5 h, p95 <= 1.5 h, precision and "
            "coverage >= 0.9 (apparent ridges: mean <= 0.75 h, precision and coverage >= 0.85). The default "
            "smoothing is auto (docs/geometry.md): 1.5-2 h on these meshes.\n\n")
    with open(path, "w") as fh:
        fh.write(head + "\n".join(rows) + "\n")
