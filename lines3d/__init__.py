"""lines3d: line drawings of triangle meshes.

>>> import lines3d
>>> mesh = lines3d.examples.mesh("vase")
>>> cam = lines3d.Camera.fit(mesh, direction=(0.3, 0.5, 1.0))
>>> drawing = lines3d.extract(mesh, cam, lines=["contours", "creases", "boundaries"])
>>> svg = drawing.svg()
"""
from . import examples
from .camera import Camera
from .drawing import DEFAULTS, Drawing, extract, kinds
from .errors import CameraError, Lines3dError, MeshError, MeshFileError, OptionError, OutputError
from .memory import avoid_huge_pages, keep_freed_memory
from .mesh import FORMATS, Mesh, RepairReport, load, repair
from .scale import auto_smoothing
from .version import __version__

__all__ = ["Camera", "Drawing", "Mesh", "load", "repair", "RepairReport", "FORMATS", "extract", "kinds",
           "examples", "DEFAULTS", "auto_smoothing", "keep_freed_memory", "avoid_huge_pages",
           "Lines3dError", "MeshError", "MeshFileError", "CameraError", "OptionError", "OutputError"]
