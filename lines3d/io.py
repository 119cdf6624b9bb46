"""Safe file output: a checked destination, and atomic replacement."""
import os
import tempfile

from .errors import OutputError

_PREFIX, _SUFFIX = ".lines3d-", ".tmp"


def _reason(exc):
    return exc.strerror or type(exc).__name__


def _temp_beside(path):
    """A new temporary file ``(fd, name)`` in the folder of ``path``, or OutputError saying why not."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise OutputError(f"output path is a directory: {path}")
    if not os.path.isdir(folder):
        raise OutputError(f"output directory does not exist: {folder}")
    try:
        return tempfile.mkstemp(prefix=_PREFIX, suffix=_SUFFIX, dir=folder)
    except OSError as exc:
        raise OutputError(f"output directory is not writable: {folder} ({_reason(exc)})") from None


def check_writable(path):
    """Raise OutputError unless a file can really be created next to ``path`` (and ``path``
    is not a directory).

    The check creates and removes a temporary file in the output folder, so it also holds
    where ``os.access`` is too optimistic: as root, on read-only mounts, on full disks.
    """
    fd, tmp = _temp_beside(path)
    os.close(fd)
    os.unlink(tmp)


def check_directory(folder):
    """Raise OutputError unless ``folder`` is an existing directory new files can be written in."""
    folder = os.fspath(folder)
    if not os.path.isdir(folder):
        what = "is not a directory" if os.path.exists(folder) else "does not exist"
        raise OutputError(f"output directory {what}: {folder}")
    check_writable(os.path.join(folder, "probe.svg"))


def write_atomic(path, data: bytes):
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    A failure (a full disk, a read-only folder, an interrupt) leaves any existing file at
    ``path`` untouched and no partial file behind; an OSError is raised as OutputError.
    """
    fd, tmp = _temp_beside(path)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write {path}: {_reason(exc)}") from None
        raise
