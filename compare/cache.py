"""Finished runs on disk, keyed by the run specification and a fingerprint of the code.

A run's numbers are a function of its :class:`~flexarm.arm.RunSpec` and of the code that
computed them, so the key is both: the spec as JSON and a hash of every source file of the
layers that compute a run (arm, timestep, the package of each of flexarm's own solvers, the
package's ``__init__``) with the versions of numpy, scipy, scikit-fem, numba (the compiled
kernels) and exudyn. Editing a line of a solver therefore misses the cache, where the package
version alone would not change while you develop. A solver from another package (an entry
point, or :func:`~flexarm.arm.solvers.register`) adds its own identity to the hash
(:func:`~flexarm.arm.solvers.identity`: its record, origin and version, and its run module's
source), so two such solvers of one name never share entries. Entries live in one folder per
fingerprint, so a folder of stale entries can be deleted whole.

Each entry is an ``.npz`` file written whole or not at all (a temporary name, then a rename),
so an interrupted sweep leaves finished entries complete and no half-written one. Beside a
run's entry, :meth:`Cache.keep` keeps a few numbers a study derives from the spec alone (a
final pose's natural frequency and sag, say) as a ``.json`` file, keyed also by the source of
the studies that compute them.
"""

import ast
import errno
import hashlib
import importlib
import json
import math
import os
import struct
import tempfile
import zipfile
import zlib
from functools import cache as _memo, lru_cache
from importlib import metadata
from pathlib import Path

import numpy as np

from ..arm import solvers
from ..arm.errors import ParameterError
from ..arm.files import atomic_path
from ..arm.response import Response
from ..arm.spec import RunSpec

#: The subpackages whose code computes a run's numbers besides the solvers' own packages
#: (:func:`computing`; compare and the CLI do not).
SHARED = ("arm", "timestep")
#: Libraries whose version changes a run's numbers (exudyn's only if installed: the extra).
LIBRARIES = ("numpy", "scipy", "scikit-fem", "numba", "exudyn")
FIELDS = ("t", "tip_v", "tip_w", "mass_v", "mass_w")


def computing():
    """The subpackages whose code computes a run's numbers: :data:`SHARED` and the package of
    each of flexarm's own solvers (their records', :data:`flexarm.arm.solvers.BUILTIN`)."""
    package = __package__.rpartition(".")[0]
    own = [s.package.removeprefix(package + ".") for s in solvers.BUILTIN]
    return SHARED + tuple(dict.fromkeys(own))


def folder(solver):
    """The name of the folder of solver ``solver``'s entries: :func:`fingerprint` for flexarm's
    own solvers, and for another that with its :func:`~flexarm.arm.solvers.identity`."""
    record = solvers.get(solver)
    own = fingerprint()
    return own if record.builtin else _with_identity(own, record)


@lru_cache(maxsize=256)
def _with_identity(own, record):
    return hashlib.sha256(f"{own}\0{solvers.identity(record)}".encode()).hexdigest()[:16]


@_memo
def fingerprint():
    """A hash (hex, 16 characters) of the code that computes a run: the source files of
    :func:`computing` and the package root, and the versions of :data:`LIBRARIES`."""
    h = hashlib.sha256()
    package = __package__.rpartition(".")[0]
    roots = [Path(p) for name in ("",) + computing()
             for p in importlib.import_module(f"{package}.{name}".rstrip(".")).__path__]
    for root in roots:
        for path in sorted(root.glob("*.py")) if root != roots[0] else [root / "__init__.py"]:
            h.update(f"{root.name}/{path.name}\0".encode())
            h.update(path.read_bytes())
    for lib in LIBRARIES:
        try:
            version = metadata.version(lib)
        except metadata.PackageNotFoundError:
            version = "absent"
        h.update(f"{lib} {version}\0".encode())
    return h.hexdigest()[:16]


@_memo
def studies_code():
    """A hash (hex, 8 characters) of the source files of the studies (``flexarm.compare``'s own
    modules): the code that derives :meth:`Cache.keep`'s numbers from the runs' layers."""
    h = hashlib.sha256()
    for path in sorted(Path(__file__).parent.glob("*.py")):
        h.update(f"{path.name}\0".encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:8]


def opened(cache):
    """The Cache that a ``cache`` argument of the studies names (True: the user cache; a path: a
    cache there; a Cache: itself), or None (False, None: no cache)."""
    if cache is None or cache is False or isinstance(cache, Cache):
        return cache or None
    return Cache() if cache is True else Cache(cache)


def default_dir():
    """``$XDG_CACHE_HOME/flexarm`` (``~/.cache/flexarm`` where it is unset)."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "flexarm"


@lru_cache(maxsize=65536)
def spec_key(spec):
    """The spec's key (hex), or None for a spec that cannot be written down and rebuilt (a case
    whose motion is given by functions of its own: it is computed, not cached)."""
    data = spec.to_dict()
    if data.get("motion", True) is None:
        return None
    text = json.dumps(data, sort_keys=True)
    try:
        if RunSpec.from_dict(json.loads(text)) != spec:
            return None
    except ValueError:
        return None
    return hashlib.sha256(text.encode()).hexdigest()[:32]


class Cache:
    """Runs on disk under ``root/<fingerprint>/``; ``hits`` and ``stores`` count this session's
    reads and writes.

    Parameters
    ----------
    root : path, optional
        Default :func:`default_dir`. Created on the first write.
    """

    def __init__(self, root=None):
        self.root = Path(default_dir() if root is None else root)
        self.hits = self.stores = 0

    def path(self, spec):
        """The entry's file for ``spec``, or None if the spec is not cacheable."""
        key = spec_key(spec)
        return None if key is None else self.root / folder(spec.solver) / f"{key}.npz"

    def get(self, spec):
        """The cached Response of ``spec`` (its ``params`` is ``spec``), or None."""
        path = self.path(spec)
        if path is None or not path.is_file():
            return None
        try:
            data = read_entry(path)
            if json.loads(str(data["spec"])) != json.loads(json.dumps(spec.to_dict())):
                return None                              # a hash collision, or a foreign file
            arrays = [data[name] for name in FIELDS]
            wall_time = float(data["wall_time"]) if "wall_time" in data else None
        except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error):
            return None                                  # unreadable (empty, truncated, foreign): recompute, replace
        self.hits += 1
        return Response(*arrays, params=spec, wall_time=wall_time)

    def recalled(self, kind, spec):
        """The numbers of ``kind`` that :meth:`keep` kept for ``spec``, or None (none kept, an
        entry unreadable or of another spec, a spec not cacheable)."""
        path = self._value_path(kind, spec)
        if path is None:
            return None
        try:
            data = json.loads(path.read_text())
            if data["spec"] == json.loads(json.dumps(spec.to_dict())):
                return _tuples(data["value"])
        except (OSError, ValueError, KeyError, TypeError):
            pass                                        # none, unreadable or foreign: computed again
        return None

    def keep(self, kind, spec, value):
        """Keep ``value``, numbers (floats, nested in tuples) that a study derived from ``spec``
        alone (a final pose's frequency, say), beside the spec's entry as
        ``<key>.<kind>-<studies_code()>.json``, for :meth:`recalled` to return the same numbers
        (JSON writes a float's shortest exact repr). Not kept where the spec is not cacheable or
        the file cannot be written (a read-only cache, a full disk: the study computes it again
        next time; the sweep's own writes warn of a full disk)."""
        path = self._value_path(kind, spec)
        if path is None:
            return
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(path) as tmp:
                tmp.write_text(json.dumps({"spec": spec.to_dict(), "value": value}))
        except OSError:
            pass

    def _value_path(self, kind, spec):
        path = self.path(spec)
        return None if path is None else path.with_name(f"{path.stem}.{kind}-{studies_code()}.json")

    def check_writable(self, names=(solvers.DEFAULT,)):
        """Refuse, before any work, a cache whose entries of the solvers ``names`` cannot be
        written: a ParameterError naming the folder, or None. Their folders are made here."""
        for where in dict.fromkeys(self.root / folder(name) for name in names):
            try:
                where.mkdir(parents=True, exist_ok=True)
                with tempfile.TemporaryFile(dir=where):
                    pass
            except OSError as e:
                raise ParameterError("cache", str(self.root), f"a folder where runs can be stored ({where}: "
                                     f"{e.strerror or e}), or no cache (cache=False, --no-cache)") from None

    def put(self, response):
        """Store a Response (its ``params`` is the key); returns the path, or None if not cacheable.

        Raises
        ------
        OSError
            If the entry cannot be written (a full disk, say), with the entry's path as its
            ``filename``; no half-written entry is left.
        """
        path = self.path(response.params)
        if path is None:
            return None
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(path) as tmp:
                extra = {} if response.wall_time is None else {"wall_time": response.wall_time}
                np.savez(tmp, spec=json.dumps(response.params.to_dict()), **extra,
                         **{name: getattr(response, name) for name in FIELDS})
        except OSError as e:
            raise OSError(e.errno or errno.EIO, e.strerror or str(e), str(path)) from e
        self.stores += 1
        return path


def _tuples(value):
    """A JSON value with its lists as tuples (:meth:`Cache.keep` keeps tuples)."""
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def read_entry(path):
    """The arrays of an entry, by name: what ``np.load(path, allow_pickle=False)`` reads of the
    ``.npz`` that :meth:`Cache.put` writes (``np.savez``: each member a stored ``.npy``), each
    read into its array at once and its CRC checked as zipfile checks it. A ValueError (or
    zipfile's, an OSError, an EOFError) for a file of another form, a member compressed, of
    objects or of the wrong size."""
    out = {}
    with open(path, "rb") as f, zipfile.ZipFile(f) as z:
        for info in z.infolist():
            if info.compress_type != zipfile.ZIP_STORED or not info.filename.endswith(".npy"):
                raise ValueError(f"{info.filename}: not a stored .npy member")
            f.seek(info.header_offset)
            local = f.read(30)                          # the member's local header, then its name and extra
            if len(local) < 30 or local[:4] != b"PK\x03\x04":
                raise zipfile.BadZipFile(f"{info.filename}: no local header")
            f.seek(info.header_offset + 30 + sum(struct.unpack("<HH", local[26:30])))
            head = f.read(10)                           # .npy: magic, version, the header's length, the header
            if len(head) < 10 or head[:6] != b"\x93NUMPY" or head[6] not in (1, 2, 3):
                raise ValueError(f"{info.filename}: not a .npy member")
            if head[6] > 1:
                head += f.read(2)
            if len(head) < (10 if head[6] == 1 else 12):
                raise ValueError(f"{info.filename}: a header cut short")
            size = struct.unpack("<H", head[8:10])[0] if head[6] == 1 else struct.unpack("<I", head[8:12])[0]
            head += f.read(size)
            shape, fortran, dtype = _npy_header(head[-size:].decode("latin1"))
            nbytes = math.prod(shape) * dtype.itemsize
            if len(head) + nbytes != info.file_size:    # before any allocation
                raise ValueError(f"{info.filename}: not of its header's size")
            array = np.empty(nbytes, np.uint8)
            if f.readinto(memoryview(array)) != nbytes:
                raise EOFError(f"{info.filename}: cut short")
            if zlib.crc32(array, zlib.crc32(head)) != info.CRC:
                raise zipfile.BadZipFile(f"{info.filename}: a bad CRC")
            out[info.filename[:-4]] = array.view(dtype).reshape(shape, order="F" if fortran else "C")
    return out


@lru_cache(maxsize=256)
def _npy_header(text):
    """A .npy header's shape, Fortran order and dtype (the entries' few shapes are parsed once);
    a ValueError for any header that is not one of numbers."""
    try:
        header = ast.literal_eval(text)
        dtype = np.dtype(header["descr"])
        shape = tuple(int(n) for n in header["shape"])
        fortran = header["fortran_order"]
    except (SyntaxError, ValueError, TypeError, KeyError, MemoryError, RecursionError) as e:
        raise ValueError(f"not a .npy header: {text[:80]!r}") from e
    if dtype.hasobject or min(shape, default=0) < 0 or not isinstance(fortran, bool):
        raise ValueError(f"not a .npy header of numbers: {text[:80]!r}")
    return shape, fortran, dtype
