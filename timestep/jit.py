"""The one numba configuration of every compiled kernel (the time loops, the modal coefficients,
the terms beyond first order of both solvers).

:func:`jit` is ``njit(cache=True, nogil=True)`` with a kernel's own options: ``cache=True`` keeps
the machine code beside the kernel's module in ``__pycache__`` (or, where that is read-only, in
numba's user cache dir, ``~/.cache/numba``; ``NUMBA_CACHE_DIR`` overrides both), so that a new
process (a sweep's worker too) loads it instead of compiling. Where no cache folder is writable
numba refuses to cache, and the kernel is compiled in every process instead. Each kernel keeps
its options: fastmath flags change the order of floating-point operations, so its round-off.

numba checks a cached kernel against its own source file alone, while a kernel that calls or
inlines another holds the other's machine code too: each kernel's cache is also stamped with the
sources of the time loops and of its own package (:func:`sources_stamp`), so that editing
``timestep/kernels.py`` recompiles the solvers' kernels that inline it instead of loading their
old machine code.

A kernel's compilation is exclusive across processes (:func:`compile_once`): a sweep's workers
that need the same kernel at once compile it once, the others wait and then load it from the
cache, instead of each compiling it side by side. While it compiles, numba's inliner copies a
callee's IR in linear time (:func:`_linear_inlining`), LLVM optimizes a kernel of IEEE
semantics at :data:`IEEE_OPT` (:func:`_opt_level`), and a Ctrl-C that numba loses is raised
after all (:func:`_interrupt_kept`).
"""

import copy
import hashlib
import importlib.util
import os
import sys
import threading
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

from numba import njit
from numba.core import config, inline_closurecall, sigutils
from numba.core.compiler_lock import global_compiler_lock

try:
    import fcntl
except ImportError:                     # Windows: no advisory locks; each process compiles its own
    fcntl = None  # type: ignore[assignment]

#: Fastmath flags that let numba reassociate sums and contract a * b + c to a fused multiply-add
#: (so that dot products vectorize); NaN and infinities keep their meaning.
REASSOCIATE = frozenset({"reassoc", "contract"})
#: The level of LLVM's optimization passes for the kernels of IEEE semantics (no fastmath), whose
#: loops gain nothing from level 3's (no reordered sums; loops of constant bounds unrolled by
#: numba): at level 1 they compile 13-15 % faster than at numba's default 3, with the same speed
#: and the same numbers (docs/speed.md). The kernels with fastmath flags keep numba's level,
#: where their dot products vectorize, and so do those compiled with ``vectorize`` (loops over a
#: bandwidth known at run time, which LLVM's loop vectorizer speeds up without reordering a sum);
#: so does everything where ``NUMBA_OPT`` is set when flexarm is imported. The level is not part
#: of numba's cache key: machine code cached before (at numba's level) is loaded as it is. A
#: caller re-optimizes its callees' linked code at its own level (the numbers stay the same).
IEEE_OPT = 1
#: numba's own level (``NUMBA_OPT``, default 3), and whether the environment set it.
_NUMBA_OPT, _USER_OPT = config.OPT, "NUMBA_OPT" in os.environ  # type: ignore[attr-defined]


def jit(f=None, *, fastmath=None, inline=None, vectorize=False):
    """``f`` compiled by numba (``nopython``, ``nogil``), cached on disk where a cache folder is
    writable.

    Parameters
    ----------
    f : callable, optional
        The function; without it, a decorator with these options.
    fastmath : set of str, optional
        numba's fastmath flags (e.g. :data:`REASSOCIATE`); default none (IEEE semantics).
    inline : {'always'}, optional
        Inline the function's numba IR where it is called (so that a constant argument there
        reaches every loop); default a call.
    vectorize : bool
        Optimize at numba's level rather than :data:`IEEE_OPT` (implied by ``fastmath``).

    Returns
    -------
    numba dispatcher (``.py_func`` is ``f``), or a decorator.
    """
    options = {"nogil": True}
    if fastmath:
        options["fastmath"] = set(fastmath)
    if inline is not None:
        options["inline"] = inline

    level = None if (fastmath or vectorize or _USER_OPT) else config._OptLevel(IEEE_OPT)

    def compiled(f):
        try:
            return compile_once(njit(cache=True, **options)(f), level)
        except RuntimeError:                # "cannot cache function ...: no locator available"
            return njit(**options)(f)

    return compiled if f is None else compiled(f)


#: flexarm's package name.
_ROOT = __package__.rpartition(".")[0]


@lru_cache(maxsize=None)
def sources_stamp(package):
    """A hash (hex) of the sources a kernel of ``package`` (a module's ``__package__``) may hold
    compiled: this package's (the time loops, which every solver's kernels call or inline) and,
    for one of flexarm's subpackages, its own. numba's cache checks a kernel against its own
    file alone; a callee's machine code is linked into its caller's, so a caller cached before
    a callee's file changed would still run the callee's old code."""
    h = hashlib.sha256()
    folders = dict.fromkeys([Path(__file__).parent])
    if package and package.startswith(_ROOT + "."):
        spec = importlib.util.find_spec(package)
        folders.update(dict.fromkeys(Path(p) for p in (spec.submodule_search_locations or [])))
    for folder in folders:
        for path in sorted(folder.glob("*.py")):
            h.update(f"{folder.name}/{path.name}\0".encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _stamped(cache, package):
    """Make ``cache`` (a dispatcher's numba cache) stale, as its own file's change does, when the
    sources of :func:`sources_stamp` change: its index's stamp is numba's and theirs. Where
    numba's cache has another form it is left as it is."""
    file = getattr(cache, "_cache_file", None)
    if file is not None and hasattr(file, "_source_stamp"):
        file._source_stamp = (file._source_stamp, sources_stamp(package))


def compile_once(dispatcher, level=None):
    """``dispatcher`` (cached on disk) with each compilation done under an exclusive lock on a
    file beside its cache: a process that needs a specialization another is compiling waits
    for it and loads it from the cache. The lock is held only while a specialization is missing
    in this process; a kernel compiled while compiling another (a callee) takes its own lock,
    in the order of the calls, which have no cycle, so no two processes wait for each other
    (within a process, numba compiles in one thread at a time). Each compilation optimizes at
    LLVM level ``level`` (None: numba's own; :func:`jit` gives :data:`IEEE_OPT` or None). Its
    cache is stamped with :func:`sources_stamp` (everywhere); where the platform has no
    ``fcntl``, the compilations are not locked."""
    cache = dispatcher._cache
    _stamped(cache, getattr(dispatcher.py_func, "__module__", "").rpartition(".")[0])
    if fcntl is None or not hasattr(cache, "cache_path"):
        return dispatcher
    lock = os.path.join(cache.cache_path, cache._impl.filename_base + ".lock")
    compile = dispatcher.compile

    def compile_locked(sig):
        args, _ = sigutils.normalize_signature(sig)
        if tuple(args) in dispatcher.overloads:
            return compile(sig)
        # numba's own lock first: one thread of a process at a time then holds file locks, so that
        # a thread waiting for numba's lock never holds the file lock of a kernel another compiles
        with global_compiler_lock, _interrupt_kept(), _exclusive(lock), _linear_inlining(), _opt_level(level):
            return compile(sig)

    dispatcher.compile = compile_locked     # numba's dispatcher calls self.compile for every new signature
    return dispatcher


@contextmanager
def _interrupt_kept():
    """While the block runs (under numba's compiler lock), a Ctrl-C that numba's compilation loses
    is raised after all: the KeyboardInterrupt can land in llvmlite's ctypes callback, where Python
    reports it as unraisable and goes on, and numba then fails with a RuntimeError of its own ("no
    compiled object yet"). Such an interrupt is kept from the report and raised when the block
    ends, from the block's error if any."""
    lost, report = [], sys.unraisablehook

    def keep(unraisable):
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            lost.append(unraisable.exc_value)
        else:
            report(unraisable)

    sys.unraisablehook = keep
    try:
        yield
    except Exception as error:
        if lost:
            raise KeyboardInterrupt from error
        raise
    finally:
        sys.unraisablehook = report
    if lost:
        raise KeyboardInterrupt


@contextmanager
def _opt_level(level):
    """While the block runs (under numba's compiler lock), numba's optimization level is
    ``level`` (None: numba's own; a callee compiled inside its caller's block takes its own);
    restored on leaving. numba reads the level each time it runs its module passes (its target
    machine keeps the level it was made with), unless its environment changed since, which it
    then reads again, level included."""
    saved, config.OPT = config.OPT, _NUMBA_OPT if level is None else level
    try:
        yield
    finally:
        config.OPT = saved


@contextmanager
def _exclusive(path):
    """An exclusive advisory lock on the file ``path`` (made if missing) while the block runs;
    none where the file cannot be made (the block runs unlocked)."""
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)                        # closing the file releases the lock


class _SharedMemo(threading.local):
    """The ``copy`` module as numba's inliner sees it under :func:`_linear_inlining`: one
    inlining's ``deepcopy`` calls share one memo (per thread)."""

    memo = None

    def deepcopy(self, x, memo=None):
        return copy.deepcopy(x, self.memo if memo is None else memo)

    def __getattr__(self, name):
        return getattr(copy, name)


_SHARED = _SharedMemo()
_WORKER = getattr(inline_closurecall, "InlineWorker", None)
_inline_ir = getattr(_WORKER, "inline_ir", None)
#: The form of numba's inliner that :func:`_linear_inlining` is written for: ``inline_ir`` copies
#: the callee's IR by a nested ``copy_ir`` (numba 0.68's, and the form numba issue #8989 quotes).
_KNOWN_FORM = _inline_ir is not None and any(getattr(c, "co_name", None) == "copy_ir"
                                             for c in _inline_ir.__code__.co_consts)


def _inline_ir_shared(self, *args, **kwargs):
    saved, _SHARED.memo = _SHARED.memo, {}
    try:
        return _inline_ir(self, *args, **kwargs)
    finally:
        _SHARED.memo = saved


@contextmanager
def _linear_inlining():
    """While the block runs (under numba's compiler lock: no other thread compiles), numba's
    inliner (``InlineWorker.inline_ir``, every ``inline="always"`` call site) copies a callee's
    IR with one memo for all its blocks. numba deep-copies each block alone, and with it the
    function's whole scope, every variable, once per block (numba issue #8989): quadratic in the
    callee's size, and the kernels inline callees that inline others. Shared, the scope is copied
    once; the IR, and so the machine code, are the same (numba renames the inlined variables
    through the first block's scope alone, which the others' copies equal). Nested (a callee
    compiled while its caller compiles), where numba's inliner has another form, or where
    another party has replaced it, nothing is changed; on leaving, what was there is restored."""
    if not _KNOWN_FORM or inline_closurecall.copy is not copy or _WORKER.inline_ir is not _inline_ir:
        yield
        return
    try:
        inline_closurecall.copy = _SHARED
        _WORKER.inline_ir = _inline_ir_shared
        yield
    finally:
        _WORKER.inline_ir = _inline_ir
        inline_closurecall.copy = copy
