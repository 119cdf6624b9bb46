"""Reading STL files: binary ones with numpy alone, ASCII ones (also written as UTF-16) through trimesh.

A binary STL is an 80-byte header, a uint32 triangle count and 50 bytes per triangle; its size must
be exactly what the count says (trimesh's rule too), else the file is read as ASCII text. What a
file that is neither gets told is the real problem: the count and the size that do not agree,
or an encoding that is not ASCII.

A binary STL whose every triangle repeats a corner position is refused before any array is built
(:func:`lines3d.mesh.repair` would drop every face): a 200 MB file of 4M zero-area triangles peaked
at 3.2 GB on its way to the same error.

Example
-------
>>> import numpy as np
>>> tri = np.zeros(1, _TRIANGLE)
>>> tri["vertices"][0] = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
>>> V, F = read_binary(b"\\0" * 80 + np.uint32(1).tobytes() + tri.tobytes(), "t.stl")
>>> V.shape, F.tolist()
((3, 3), [[0, 1, 2]])
"""
from __future__ import annotations

import numpy as np

from .errors import MeshFileError

_TRIANGLE = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attributes", "<u2")])
_HEADER = 84

#: Triangles checked at a time for corner repeats (about 36 MB of float32 corners).
_CHUNK = 1 << 20


def binary_count(data):
    """The triangle count of ``data`` as a binary STL, or None if its size does not fit one."""
    if len(data) < _HEADER:
        return None
    count = int.from_bytes(data[80:84], "little")
    return count if len(data) - _HEADER == count * _TRIANGLE.itemsize else None


def read_binary(data, path):
    """(V (3m, 3) float64, F (m, 3) int64) of a binary STL's bytes (as trimesh reads them: three
    vertices per triangle, in file order), or None when ``data`` is not a binary STL.

    Raises
    ------
    MeshFileError
        Every triangle repeats a corner position: no face would be left to draw.
    """
    m = binary_count(data)
    if m is None:
        return None
    corners = np.frombuffer(data, _TRIANGLE, m, _HEADER)["vertices"]  # a view of the bytes: no copy
    if m and _all_repeat_a_corner(corners):
        raise MeshFileError(f"cannot read mesh file {path}: the mesh has no usable faces: all {m} faces repeat a "
                            "vertex (after welding identical positions)")
    V = corners.reshape(-1, 3).astype(np.float64)
    return V, np.arange(3 * m, dtype=np.int64).reshape(m, 3)


def _all_repeat_a_corner(corners):
    """Whether every triangle of ``corners`` ((m, 3, 3) float32) has two corners at one position,
    checked a chunk at a time, stopping at the first triangle that does not."""
    for a in range(0, len(corners), _CHUNK):
        t = corners[a:a + _CHUNK]
        repeat = (t[:, 0] == t[:, 1]).all(1) | (t[:, 1] == t[:, 2]).all(1) | (t[:, 0] == t[:, 2]).all(1)
        if not repeat.all():
            return False
    return True


def ascii_bytes(data, path):
    """``data`` as the ASCII text of an STL for trimesh: as it is, or decoded from UTF-16 (with or
    without a byte-order mark).

    Raises
    ------
    MeshFileError
        A file that is neither a binary STL (its size does not match its triangle count) nor ASCII
        STL text, in words that say which.
    """
    head = data[:256]
    if head.lstrip()[:5].lower() == b"solid" and b"\0" not in head:
        return data
    encoding = _utf16(head)
    if encoding is not None:
        try:
            return data.decode(encoding).lstrip("\ufeff").encode("ascii")
        except UnicodeError:
            raise MeshFileError(f"cannot read mesh file {path}: it is UTF-16 text with characters outside ASCII "
                                "(an ASCII STL must be plain ASCII)") from None
    if len(data) < _HEADER:
        raise MeshFileError(f"cannot read mesh file {path}: not an STL file ({len(data)} bytes: shorter than a "
                            f"binary STL's {_HEADER}-byte header, and not ASCII STL text)")
    count = int.from_bytes(data[80:84], "little")
    raise MeshFileError(f"cannot read mesh file {path}: not a valid STL file (its binary header declares {count} "
                        f"triangles, {_HEADER + count * _TRIANGLE.itemsize} bytes, but the file has {len(data)} "
                        "bytes; nor is it ASCII STL text)")


def _utf16(head):
    """The UTF-16 codec ``head`` (a file's first bytes) is written in if it is text starting with
    "solid", else None."""
    if head.startswith((b"\xff\xfe", b"\xfe\xff")):
        candidates = ("utf-16",)
    else:
        candidates = ("utf-16-le", "utf-16-be")
    for encoding in candidates:
        text = head[:len(head) // 2 * 2].decode(encoding, "replace").lstrip("\ufeff \t\r\n")
        if text[:5].lower() == "solid":
            return encoding
    return None
