"""Safe file output."""
import os
import tempfile

from .errors import OutputError


def check_writable(path):
    """Raise OutputError unless ``path`` can be created or replaced."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise OutputError(f"output path is a directory: {path}")
    if not os.path.isdir(folder):
        raise OutputError(f"output directory does not exist: {folder}")
    if not os.access(folder, os.W_OK):
        raise OutputError(f"output directory is not writable: {folder}")


def write_atomic(path, data: bytes):
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    A failure leaves any existing file at ``path`` untouched and no partial file behind.
    """
    path = os.fspath(path)
    check_writable(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".lines3d-", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
