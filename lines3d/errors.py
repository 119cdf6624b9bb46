"""Typed errors raised at the public boundary of lines3d.

Every error a user can cause is a ``Lines3dError`` and, since all of them are
about bad values, also a ``ValueError``.
"""


class Lines3dError(ValueError):
    """Base class of every error lines3d raises for bad input."""


class MeshError(Lines3dError):
    """The vertex or face arrays (or a mesh file) are not a usable triangle mesh."""


class MeshFileError(MeshError):
    """A mesh file is missing, unreadable or not a mesh."""


class CameraError(Lines3dError):
    """Camera parameters do not define a view."""


class OptionError(Lines3dError):
    """An extraction or output option is unknown or out of range."""


class OutputError(Lines3dError):
    """An output path cannot be written."""


def nonnegative(value, name, number="a number", unit=""):
    """``value`` as a float, or an OptionError naming ``name``: it must be a finite number >= 0.

    number, unit : wording of the messages, e.g. "a number of pixels" and " px".
    """
    import math

    try:
        v = float(value)
    except (TypeError, ValueError):
        raise OptionError(f"{name} must be {number}, got {value!r}") from None
    if not math.isfinite(v) or v < 0:
        raise OptionError(f"{name} must be finite and >= 0{unit}, got {value!r}")
    return v
