"""On-disk cache of a mesh's precomputed fields (the parsed file, repair, smooth surface, curvature,
feature edges, and the polylines of the view-independent line kinds).

A second run on the same mesh loads these instead of recomputing them (issue 4: the 1M-face
precompute is several seconds). Entries are ``.npz`` files of plain arrays, read with
``allow_pickle=False``: loading one never runs code. They are

- keyed by a hash of the vertex and face arrays (of the file's bytes, for a parsed file, with the
  versions of the packages that parse it), the options that change the result, the
  cache ``FORMAT``, the lines3d version, the libigl version and the source of the modules
  that compute the fields, so an entry is never stale: any change is a different key;
- written to a temporary file in the cache folder and renamed into place (atomic: a reader
  sees a whole entry or none; two writers of one key leave one whole file), by a background
  thread for a mesh's own entries (:meth:`DiskCache.put_later`: the drawing goes on meanwhile,
  and the process waits for the thread before it exits);
- bounded: after each write the least recently used entries (by modification time, which a
  hit refreshes) are deleted until the folder holds at most ``limit`` bytes;
- checked on read: a corrupt, truncated or foreign file counts as a miss and is deleted;
- kept apart from the user's files: the cache writes, and ever deletes, only files named like its
  own (``<40 hex digits>.npz`` entries and ``.<40 hex digits>.*.tmp`` writes in progress), and only
  in a folder marked as its own by the file :data:`MARKER`. A folder is marked when the cache
  creates it, or finds it empty or holding nothing but such files; one that holds anything else
  is refused with an OptionError (a ``--cache-dir`` pointed at the user's results folder must not
  evict the user's ``.npz`` files).

Where: ``$LINES3D_CACHE_DIR``, else ``$XDG_CACHE_HOME/lines3d``, else ``~/.cache/lines3d``.
Size: ``$LINES3D_CACHE_SIZE`` bytes (suffixes K, M, G; default 1G); ``0`` turns the cache off.

Example
-------
>>> import lines3d, tempfile
>>> cache = DiskCache(tempfile.mkdtemp())
>>> mesh = lines3d.examples.mesh("torus")
>>> mesh.use_cache(cache)
>>> c = mesh.curvature(45.0, 0.0)                      # computed, then stored
>>> again = lines3d.Mesh(mesh.vertices, mesh.faces)
>>> again.use_cache(cache)
>>> bool(np.array_equal(again.curvature(45.0, 0.0).k1, c.k1)), cache.hits  # smooth surface, curvature: from disk
(True, 2)
"""
from __future__ import annotations

import functools
import hashlib
import logging
import os
import re
import tempfile
import threading
import time

import numpy as np

from .errors import OptionError

log = logging.getLogger("lines3d")

#: Bump when what an entry holds, or how it is computed, changes in a way the key does not see.
FORMAT = 1

#: Default bound on the cache folder, in bytes.
DEFAULT_LIMIT = 1 << 30

#: A temporary file this old (seconds) is a write that its process never finished: evict deletes it.
STALE_TMP_SECONDS = 3600

#: The file that marks a folder as a lines3d disk cache (its text says so).
MARKER = ".lines3d-cache"

#: Names of the files the cache writes: entries (a key and .npz) and writes in progress (mkstemp's).
_ENTRY_NAME = re.compile(r"[0-9a-f]{40}\.npz")
_TEMP_NAME = re.compile(r"\.[0-9a-f]{40}\.[A-Za-z0-9_]+\.tmp")

#: Entries queued by :meth:`DiskCache.put_later`: path -> (cache, key, arrays), written in order by one
#: background thread (:func:`flush` waits for it).
_PENDING = {}
_PENDING_LOCK = threading.Lock()
_WRITER = None

#: the code behind the cached fields, and the parsers of the files whose arrays are cached
_SOURCES = ("mesh.py", "meshkernels.py", "compiled/meshkernels.pyx", "curvature.py", "curvature_tensors.py",
            "curvature_smoothing.py", "feature_size.py", "compiled/curvature.pyx", "libigl_fit.py", "diskcache.py",
            "glb.py", "stl.py")
_code_hash = None


def default_dir() -> str:
    """``$LINES3D_CACHE_DIR``, else ``$XDG_CACHE_HOME/lines3d``, else ``~/.cache/lines3d``."""
    if os.environ.get("LINES3D_CACHE_DIR"):
        return os.environ["LINES3D_CACHE_DIR"]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "lines3d")


def parse_size(text) -> int:
    """Bytes from ``1073741824``, ``500M``, ``2G``, ``64k`` (powers of 1024); ``0`` is off."""
    m = re.fullmatch(r"\s*(\d+(?:\.\d*)?)\s*([kmg]?)i?b?\s*", str(text), re.I)
    if not m:
        raise OptionError(f"cache size must be a number of bytes like 500M or 2G, got {text!r}")
    return int(float(m.group(1)) * 1024 ** " kmg".index(m.group(2).lower() or " "))


def default_limit() -> int:
    """``$LINES3D_CACHE_SIZE`` in bytes, else :data:`DEFAULT_LIMIT`."""
    text = os.environ.get("LINES3D_CACHE_SIZE")
    return DEFAULT_LIMIT if text is None or not text.strip() else parse_size(text)


class DiskCache:
    """A folder of cached precompute entries, bounded to ``limit`` bytes (LRU).

    Parameters
    ----------
    directory : str or path, optional
        :func:`default_dir` if not given; created on first write.
    limit : int, optional
        Bytes; :func:`default_limit` if not given.

    Attributes
    ----------
    hits, misses, writes, rejected : int
        Counters since creation (``rejected``: unreadable entries that were deleted).

    Raises
    ------
    OptionError
        ``directory`` exists and holds files the cache did not write, and no :data:`MARKER`.
    """

    def __init__(self, directory=None, limit=None):
        self.directory = os.fspath(directory) if directory is not None else default_dir()
        self.limit = default_limit() if limit is None else int(limit)
        if self.limit < 0:
            raise OptionError(f"cache limit must be >= 0 bytes, got {self.limit}")
        self.hits = self.misses = self.writes = self.rejected = 0
        foreign = self._claim()
        if foreign:
            more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
            raise OptionError(f"cache folder {self.directory} holds files lines3d did not write "
                              f"({foreign[0]!r}{more}); give an empty folder, or one lines3d made, as the cache folder")

    def _claim(self):
        """Mark the folder as this cache's own (:data:`MARKER`) if it is empty or holds only files named
        like the cache's. Returns the names of the other files, sorted ([] when the folder is ours,
        missing, or cannot be listed: then writes fail, and are logged, as before)."""
        try:
            names = os.listdir(self.directory)
        except OSError:
            return []
        if MARKER in names:
            return []
        foreign = sorted(n for n in names if not _own(n))
        if not foreign:
            _mark(self.directory)
        return foreign

    def __repr__(self):
        return f"DiskCache({self.directory!r}, limit={self.limit})"

    # --- keys ---------------------------------------------------------------------------------
    @staticmethod
    def digest(vertices, faces) -> str:
        """Hex hash of a mesh's arrays (bytes, shapes and dtypes): the part of a key that is
        costly (~0.1 s at 1M faces), computed once per mesh."""
        h = hashlib.blake2b(digest_size=20)
        for a in (vertices, faces):
            a = np.ascontiguousarray(a)
            h.update(repr((a.shape, a.dtype.str)).encode())
            h.update(memoryview(a).cast("B"))
        return h.hexdigest()

    @staticmethod
    def key(kind, digest, **options) -> str:
        """Hex key of one entry: ``kind``, the mesh :meth:`digest`, ``options`` (sorted),
        :data:`FORMAT`, the lines3d and libigl versions and the cached code."""
        text = repr((FORMAT, kind, digest, sorted(options.items()), _versions()))
        return hashlib.blake2b(text.encode(), digest_size=20).hexdigest()

    def path(self, key) -> str:
        return os.path.join(self.directory, f"{key}.npz")

    # --- read / write -------------------------------------------------------------------------
    def get(self, key):
        """The arrays stored under ``key`` (a dict), or None: missing, or unreadable (then deleted).
        An entry still queued by :meth:`put_later` is returned from the queue."""
        path = self.path(key)
        with _PENDING_LOCK:
            queued = _PENDING.get(path)
        if queued is not None:
            self.hits += 1
            return dict(queued[2])
        try:
            data = _read(path)
            if str(data.pop("__key__", "")) != key:
                raise ValueError("the entry holds another key")
        except FileNotFoundError:
            self.misses += 1
            return None
        except Exception as exc:  # truncated, corrupt, not a zip, wrong content: a miss, never an error
            self.misses += 1
            self.reject(key, exc)
            return None
        self.hits += 1
        try:
            os.utime(path)  # recently used
        except OSError:
            pass
        return data

    def load(self, key, build):
        """``build(arrays)`` of the entry stored under ``key``, or None: missing or unreadable, or
        ``build`` raised ValueError, KeyError, TypeError or IndexError (the entry does not fit what
        it is read for; it is deleted and counts as a miss, not a hit)."""
        d = self.get(key)
        if d is None:
            return None
        try:
            return build(d)
        except (ValueError, KeyError, TypeError, IndexError) as exc:
            self.hits -= 1
            self.misses += 1
            self.reject(key, exc)
            return None

    def reject(self, key, why=""):
        """Delete the entry ``key`` (unreadable, or its content did not fit its mesh)."""
        self.rejected += 1
        log.info("ignoring the unreadable cache entry %s (%s)", self.path(key), why)
        _remove(self.path(key))

    def put(self, key, arrays) -> bool:
        """Store ``arrays`` (dict of name -> array) under ``key`` atomically, then evict to the
        limit. Returns whether it was stored; a failure to write is logged, never raised."""
        arrays = self._storable(arrays)
        if arrays is None:
            return False
        tmp = None
        try:
            if not os.path.isdir(self.directory):
                os.makedirs(self.directory, exist_ok=True)
                _mark(self.directory)
            fd, tmp = tempfile.mkstemp(prefix=f".{key}.", suffix=".tmp", dir=self.directory)
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, __key__=np.array(key), **arrays)
            os.replace(tmp, self.path(key))
            tmp = None
        except OSError as exc:
            log.warning("could not write the cache entry %s: %s", self.path(key), exc)
            return False
        finally:
            if tmp is not None:
                _remove(tmp)
        self.writes += 1
        self.evict()
        return True

    def put_later(self, key, arrays) -> bool:
        """:meth:`put` in a background thread, so that the caller goes on computing: writing a
        1M-face mesh's smooth surface (107 MB) took 0.8 s, its curvature 0.3 s. Until the entry is
        written, :meth:`get` returns it from the queue (any DiskCache of the same folder), read-only
        like a read from disk. Arrays that are still writeable are copied, so the entry is what they
        hold now. The thread is not a daemon, so the interpreter waits for it at exit; :func:`flush`
        waits for it explicitly (the ``lines3d`` command, which leaves through ``os._exit``). Returns
        whether it was queued."""
        global _WRITER
        arrays = self._storable(arrays)
        if arrays is None:
            return False
        arrays = {name: _read_only_copy(a) if a.flags.writeable else a for name, a in arrays.items()}
        with _PENDING_LOCK:
            _PENDING[self.path(key)] = (self, key, arrays)
            if _WRITER is None:
                _WRITER = threading.Thread(target=_write_pending, name="lines3d-cache-writer")
                _WRITER.start()
        return True

    def _storable(self, arrays):
        """``arrays`` as a dict of ndarrays, or None if the limit leaves no room; TypeError for objects."""
        arrays = {name: np.asarray(a) for name, a in arrays.items()}
        if any(a.dtype.hasobject for a in arrays.values()):
            raise TypeError("the disk cache stores plain arrays only")
        if self.limit <= 0 or sum(a.nbytes for a in arrays.values()) > self.limit:
            return None
        return arrays

    def entries(self):
        """[(path, bytes, mtime)] of the entries, oldest first."""
        return _entries(self._files())

    def _files(self):
        """[(path, bytes, mtime)] of the cache's own files in its folder (entries and temporary files);
        none if the folder is not marked as its own and holds other files (:meth:`_claim`)."""
        out = []
        try:
            names = os.listdir(self.directory)
        except OSError:
            return out
        if MARKER not in names and self._claim():  # a folder that became another's: touch nothing
            return out
        for name in filter(_own, names):
            p = os.path.join(self.directory, name)
            try:
                st = os.stat(p)
            except OSError:  # removed meanwhile by another process
                continue
            out.append((p, st.st_size, st.st_mtime))
        return out

    def total_bytes(self) -> int:
        return sum(e[1] for e in self.entries())

    def evict(self):
        """Delete the least recently used entries until at most ``limit`` bytes remain, and the
        temporary files of writes that never finished (older than :data:`STALE_TMP_SECONDS`)."""
        files = self._files()  # one listing for both
        stale = time.time() - STALE_TMP_SECONDS
        for path, _, mtime in files:
            if path.endswith(".tmp") and mtime < stale:
                _remove(path)
        entries = _entries(files)
        total = sum(e[1] for e in entries)
        for path, size, _ in entries:
            if total <= self.limit:
                break
            _remove(path)
            total -= size

    def clear(self):
        """Delete every entry (the cache's own files only, as :meth:`evict`)."""
        for path, _, _ in self.entries():
            _remove(path)


def _own(name) -> bool:
    """Whether a file name is one the cache writes: an entry, or a write in progress."""
    return bool(_ENTRY_NAME.fullmatch(name) or _TEMP_NAME.fullmatch(name))


def _mark(directory):
    """Write :data:`MARKER` into ``directory`` (a failure is left to the writes to report)."""
    try:
        with open(os.path.join(directory, MARKER), "a") as fh:
            if not fh.tell():
                fh.write("A lines3d disk cache: lines3d deletes only its own entries here.\n")
    except OSError:
        pass


def _entries(files):
    """The ``.npz`` entries of :meth:`DiskCache._files`, oldest first."""
    return sorted((f for f in files if f[0].endswith(".npz")), key=lambda e: e[2])


def _remove(path):
    """Delete ``path`` if it is there (another process may have deleted it first)."""
    try:
        os.remove(path)
    except OSError:
        pass


def _read_only_copy(a):
    a = np.array(a)
    a.flags.writeable = False
    return a


def _write_pending():
    """The writer thread: :meth:`DiskCache.put` each queued entry, oldest first, until none is left.
    An entry stays queued (and readable) until its file is in place."""
    global _WRITER
    while True:
        with _PENDING_LOCK:
            if not _PENDING:
                _WRITER = None
                return
            path, item = next(iter(_PENDING.items()))
        cache, key, arrays = item
        try:
            cache.put(key, arrays)
        except Exception as exc:  # pragma: no cover - put logs OS errors itself; never lose the thread
            log.warning("could not write the cache entry %s: %s", path, exc)
        finally:
            with _PENDING_LOCK:
                if _PENDING.get(path) is item:
                    del _PENDING[path]


def flush():
    """Wait until every entry queued by :meth:`DiskCache.put_later` is written."""
    while True:
        with _PENDING_LOCK:
            writer = _WRITER
        if writer is None or not writer.is_alive():
            return
        writer.join()


def _forget_pending():
    """In a forked child: the parent writes its queue; the child starts afresh (its copy of the lock
    may have been held by the parent's writer thread, which the child does not have)."""
    global _PENDING, _PENDING_LOCK, _WRITER
    _PENDING, _PENDING_LOCK, _WRITER = {}, threading.Lock(), None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pending)


def resolve(cache):
    """A DiskCache or None from the ``cache=`` argument of the API.

    None or False: no cache. True: the default folder and limit (None when the limit is 0).
    A path: that folder. A DiskCache: itself.
    """
    if cache is None or cache is False:
        return None
    if isinstance(cache, DiskCache):
        return cache
    if cache is True:
        c = DiskCache()
        return c if c.limit > 0 else None
    if isinstance(cache, (str, os.PathLike)):
        return DiskCache(cache)
    raise OptionError(f"cache must be True, False, None, a folder or a DiskCache, got {type(cache).__name__}")


def _read(path):
    """The arrays of an uncompressed ``.npz``, memory-mapped read-only (no copy), each member's
    CRC checked. Parses headers only (no pickle: object arrays are refused); ValueError (or
    the zipfile / OS error) on anything else."""
    import io
    import mmap
    import struct
    import zipfile
    import zlib

    with open(path, "rb") as fh:
        if os.fstat(fh.fileno()).st_size == 0:
            raise ValueError("empty file")
        mm = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        z = zipfile.ZipFile(fh)  # the central directory: a truncated or foreign file fails here
        infos = z.infolist()
    out = {}
    for info in infos:
        if info.compress_type != zipfile.ZIP_STORED or not info.filename.endswith(".npy"):
            raise ValueError(f"not a plain .npz member: {info.filename}")
        sig, name_len, extra_len = struct.unpack_from("<4s22xHH", mm, info.header_offset)
        if sig != b"PK\x03\x04":
            raise ValueError("bad local header")
        start = info.header_offset + 30 + name_len + extra_len
        end = start + info.file_size
        if end > len(mm) or zlib.crc32(memoryview(mm)[start:end]) != info.CRC:
            raise ValueError(f"member {info.filename} is truncated or corrupt")
        fp = io.BytesIO(mm[start:min(end, start + (1 << 17))])  # the header only
        version = np.lib.format.read_magic(fp)
        read_header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, fortran, dtype = read_header(fp)
        if dtype.hasobject:
            raise ValueError("object arrays would need pickle")
        offset = start + fp.tell()
        if offset + int(np.prod(shape, dtype=np.int64)) * dtype.itemsize > end:
            raise ValueError(f"member {info.filename} is shorter than its header says")
        out[info.filename[:-4]] = np.ndarray(shape, dtype, buffer=mm, offset=offset, order="F" if fortran else "C")
    return out


def package_stamp(name):
    """Where package ``name`` is installed and when its ``__init__`` was written: it changes with every
    install or upgrade, and is found without importing the package (or importlib.metadata, 35 ms)."""
    import importlib.util

    try:
        spec = importlib.util.find_spec(name)
        st = os.stat(spec.origin)
    except (ImportError, ValueError, TypeError, AttributeError, OSError):  # not installed: the code hash applies
        return f"{name}:?"
    return f"{spec.origin}:{st.st_size}:{st.st_mtime_ns}"


@functools.cache
def sources_hash(names) -> str:
    """Hex hash of the lines3d source files ``names`` (a tuple of paths in the package): ``_SOURCES``
    for every key, others for entries whose code lies elsewhere (a drawing's view-independent lines)."""
    h = hashlib.blake2b(digest_size=12)
    here = os.path.dirname(os.path.abspath(__file__))
    for name in names:
        with open(os.path.join(here, name), "rb") as fh:
            h.update(fh.read())
    return h.hexdigest()


def _versions():
    global _code_hash
    if _code_hash is None:
        from .version import __version__

        _code_hash = (__version__, package_stamp("igl"), sources_hash(_SOURCES))
    return _code_hash
