import os
import sys

import pytest

HERE = os.path.dirname(__file__)
sys.path.insert(0, HERE)
SHARED_MESHES = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "meshes"))


def shared_mesh(name):
    """Path of a mesh in ../shared/meshes, or skip the test when the folder is absent."""
    path = os.path.join(SHARED_MESHES, name)
    if not os.path.exists(path):
        pytest.skip(f"shared mesh {name} not available ({SHARED_MESHES})")
    return path
