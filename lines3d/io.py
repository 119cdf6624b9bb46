"""Safe file output: a checked destination, and atomic replacement."""
import os
import stat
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


def _umask() -> int:
    """The process's umask, read without changing it where Linux says it (``/proc/self/status``);
    elsewhere set and restored at once."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _mode_for(path) -> int:
    """The permission bits a file written to ``path`` gets: those of the regular file it replaces (a
    private 0600 output stays private), else what a new file gets under the umask."""
    try:
        st = os.lstat(path)
        if stat.S_ISREG(st.st_mode):
            return stat.S_IMODE(st.st_mode) & 0o777
    except OSError:
        pass
    return 0o666 & ~_umask()


def write_atomic(path, data: bytes):
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    A failure (a full disk, a read-only folder, an interrupt) leaves any existing file at
    ``path`` untouched and no partial file behind; an OSError is raised as OutputError.
    The file keeps the permission bits of the file it replaces; a new file follows the umask.
    """
    fd, tmp = _temp_beside(path)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _mode_for(path))
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write {path}: {_reason(exc)}") from None
        raise
