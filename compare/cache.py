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
final pose's natural frequency and sag, say), or from the runs of a few specs (an error
between two runs), as a ``.json`` file, keyed also by the source of the studies that compute
them. While a report computes (:func:`remembering`), :func:`remembered` keeps so what the
measures derive from runs read from or stored in a cache: a report served from the cache
reads those numbers instead of deriving them again.
"""

import ast
import contextvars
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
from contextlib import contextmanager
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
            if json.loads(str(data["spec"])) != _as_json(spec):
                return None                              # a hash collision, or a foreign file
            arrays = [data[name] for name in FIELDS]
            wall_time = float(data["wall_time"]) if "wall_time" in data else None
        except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error):
            return None                                  # unreadable (empty, truncated, foreign): recompute, replace
        self.hits += 1
        return _entry_of(Response(*arrays, params=spec, wall_time=wall_time), self)

    def recalled(self, kind, spec, others=()):
        """The numbers of ``kind`` that :meth:`keep` kept for ``spec`` (and ``others``), or None
        (none kept, an entry unreadable or of other specs, a spec not cacheable)."""
        path = self._value_path(kind, spec, others)
        if path is None:
            return None
        try:
            data = json.loads(path.read_text())
            if data["spec"] == _as_json(spec) and data["with"] == [_as_json(o) for o in others]:
                return _tuples(data["value"])
        except (OSError, ValueError, KeyError, TypeError):
            pass                                        # none, unreadable or foreign: computed again
        return None

    def keep(self, kind, spec, value, others=()):
        """Keep ``value``, numbers (floats, strings, nested in tuples or dicts of str keys) that a
        study derived from ``spec`` alone (a final pose's frequency, say), or from the runs of
        ``spec`` and ``others`` (specs; an error between two runs), beside the spec's entry as
        ``<key>.<kind>[-<key of each other>]-<studies_code()>.json``, for :meth:`recalled` to
        return the same numbers (JSON writes a float's shortest exact repr, NaN and infinities
        included). Not kept where a spec is not cacheable or the file cannot be written (a
        read-only cache, a full disk: the study computes it again next time; the sweep's own
        writes warn of a full disk)."""
        path = self._value_path(kind, spec, others)
        if path is None:
            return
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(path) as tmp:
                tmp.write_text(json.dumps({"spec": spec.to_dict(), "with": [o.to_dict() for o in others],
                                           "value": value}))
        except OSError:
            pass

    def _value_path(self, kind, spec, others=()):
        path, keys = self.path(spec), [_other_key(o) for o in others]
        if path is None or None in keys:
            return None
        return path.with_name(f"{path.stem}.{'-'.join([kind, *keys, studies_code()])}.json")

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
        _entry_of(response, self)
        return path


def _other_key(spec):
    """The key of a spec whose run a kept number also derives from: its entry's folder (the code
    that computed it) and its spec's key, hashed (hex, 32 characters); None if not cacheable."""
    key = spec_key(spec)
    return None if key is None else hashlib.sha256(f"{folder(spec.solver)}/{key}".encode()).hexdigest()[:32]


@lru_cache(maxsize=65536)
def _as_json(spec):
    """A spec's dict as JSON reads it back (tuples as lists); shared between calls: compared,
    never changed."""
    return json.loads(json.dumps(spec.to_dict()))


#: The attribute by which a Response names the Cache it was read from or stored in: its arrays
#: are that cache's entry of its spec, so numbers derived from it may be kept there. Not a
#: field: a Response made anew (``dataclasses.replace``, other arrays) does not carry it.
_ENTRY = "_flexarm_cache"
#: Whether :func:`remembered` reads and keeps numbers (:func:`remembering`).
_REMEMBERING = contextvars.ContextVar("flexarm_remembering", default=False)


def _entry_of(response, cache):
    """``response``, marked as ``cache``'s entry of its spec (:data:`_ENTRY`)."""
    object.__setattr__(response, _ENTRY, cache)      # a frozen dataclass: not one of its fields
    return response


def carried(response, source):
    """``response`` (made from ``source``'s arrays, with an equal spec), marked as the cache
    entry that ``source`` is, if it is one."""
    cache = getattr(source, _ENTRY, None)
    return response if cache is None else _entry_of(response, cache)


@contextmanager
def remembering():
    """While the block runs, :func:`remembered` keeps and reads the numbers it is given."""
    token = _REMEMBERING.set(True)
    try:
        yield
    finally:
        _REMEMBERING.reset(token)


def remembered(kind, responses, compute):
    """``compute()``, numbers (as :meth:`Cache.keep` takes) that depend on the arrays of
    ``responses`` and on their specs alone: inside :func:`remembering`, where every one of
    ``responses`` is an entry of one cache (read from it or stored in it), the numbers that
    cache kept for the same ``kind`` and specs, or computed and kept there."""
    caches = [getattr(r, _ENTRY, None) for r in responses]
    store = caches[0]
    if not _REMEMBERING.get() or any(c is None or c.root != store.root for c in caches):
        return compute()
    spec, others = responses[0].params, tuple(r.params for r in responses[1:])
    value = store.recalled(kind, spec, others)
    if value is None:
        value = compute()
        store.keep(kind, spec, value, others)
    return value


def _tuples(value):
    """A JSON value with its lists as tuples (:meth:`Cache.keep` keeps tuples), in its dicts too."""
    if isinstance(value, dict):
        return {k: _tuples(v) for k, v in value.items()}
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
