"""Run many specifications: in parallel, cached, with a progress bar, resumable.

    >>> from flexarm.arm import RunSpec
    >>> from flexarm.compare import sweep
    >>> specs = [RunSpec("case5", "modal", n_modes=n, dt=0.01) for n in (2, 4)]
    >>> [r.params.n_modes for r in sweep(specs, cache=False, workers=1)]
    [2, 4]

Any :class:`concurrent.futures.Executor` runs the sweep; a Dask cluster's is
``distributed.Client(address).get_executor()``, so a study that outgrows one machine runs on a
cluster unchanged. Runs are stored in the :class:`~flexarm.compare.cache.Cache` as they
finish, in this process: a sweep interrupted by Ctrl-C or a killed worker resumes where it
stopped when it is run again.
"""

from __future__ import annotations

import contextvars
import itertools
import multiprocessing
import os
import signal
import sys
import time
import warnings
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, replace
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.connection import wait as connection_wait
from typing import Any

import numpy as np
from numpy.typing import NDArray

from threadpoolctl import threadpool_limits

from .. import run
from ..arm import solvers
from ..arm.errors import NonFiniteError, ParameterError, checked, integer_in
from ..arm.progress import tqdm
from ..arm.spec import RunSpec
from ..arm.response import Response
from .cache import Cache, carried, opened, spec_key

_Array = NDArray[np.float64]
#: What a run sends back: its arrays (t, tip_v, tip_w, mass_v, mass_w), wall time (s) and warnings.
_Result = tuple[tuple[_Array, _Array, _Array, _Array, _Array], float | None, list[tuple[str, type[Warning]]]]


def _compute(payload: dict[str, Any] | RunSpec) -> _Result:
    """Run one spec, given as its dict (:meth:`RunSpec.to_dict`) or itself; return its arrays
    (t, tip_v, tip_w, mass_v, mass_w), its wall time and the warnings it raised, for the caller
    to show. Only plain data cross between processes: a case's motion may hold functions."""
    spec = RunSpec.from_dict(payload) if isinstance(payload, dict) else payload
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = run(spec)
    return (r.t, r.tip_v, r.tip_w, r.mass_v, r.mass_w), r.wall_time, [(str(w.message), w.category) for w in caught]


def _payload(spec):
    return spec.to_dict() if spec_key(spec) is not None else spec


def local_executor(workers: int | None = None) -> ProcessPoolExecutor:
    """A process pool of ``workers`` processes (default: all cores).

    On Linux its workers are forked, after every registered solver's run is imported (the
    registry's, :func:`flexarm.arm.solvers.records`, the entry points' and those registered in
    this session included): they start at once and a script needs no ``if __name__ ==
    "__main__"`` guard. Elsewhere they are spawned (macOS's libraries are not safe to fork), and
    a script that sweeps needs the guard; spawned workers know the entry points' solvers, not
    those registered in the session.
    """
    workers = integer_in("workers", os.cpu_count() if workers is None else workers, 1, 4096)
    if sys.platform == "linux":
        for solver in solvers.records():
            try:
                solver.load("run")
            except (ParameterError, ImportError):      # a missing extra: the run that needs it says so
                pass
    context = multiprocessing.get_context("fork" if sys.platform == "linux" else "spawn")
    return ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_one_blas_thread)


def _one_blas_thread():
    """A worker's set-up. Its BLAS runs on one thread: the workers fill the cores, and threads of
    their own would contend for them (with OpenBLAS's default threads, 2 workers are no faster
    than 1). It leaves Ctrl-C to the sweep, which stops the workers: each would print its own
    traceback."""
    threadpool_limits(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class WorkerDied(RuntimeError):
    """A worker process died during a sweep (killed, out of memory); the runs finished before it
    are cached."""


class _Planned(Exception):
    """Raised by :func:`sweep` while :func:`planned` records: carries the specs it was given."""

    def __init__(self, specs):
        super().__init__(specs)
        self.specs = specs


#: True while :func:`planned` runs a study in this thread (or asyncio task): a context variable,
#: so that a sweep in another thread, or one of another study planned at the same time, runs.
_recording = contextvars.ContextVar("flexarm_planning", default=False)


def planned(study: Callable[[], object]) -> list[RunSpec]:
    """The specs that ``study()`` would sweep first, without running any.

    ``study`` is a callable that calls :func:`sweep` (a study of :mod:`~flexarm.compare.studies`,
    say); it is stopped at that call. Collecting several studies' specs and sweeping them at
    once keeps every worker busy; the studies, called afterwards, read the cache. Safe for
    threads: only the sweeps that ``study`` calls in this thread are stopped.
    """
    token = _recording.set(True)
    try:
        study()
    except _Planned as p:
        return p.specs
    finally:
        _recording.reset(token)
    return []


def sweep(specs: Iterable[RunSpec], executor: Executor | None = None, cache: bool | str | os.PathLike[str] | Cache = True,
          workers: int | None = None, progress: bool | None = None, desc: str = "runs", timeout: float | None = None,
          keep_going: bool = False) -> list[Any]:
    """Run every spec and return their Responses, in order.

    Parameters
    ----------
    specs : iterable of RunSpec
    executor : concurrent.futures.Executor, optional
        Where the runs are computed; the caller owns it (it is not shut down). Default: a
        :func:`local_executor` of ``workers`` processes for this sweep, or this process alone
        when ``workers == 1`` or a single run is left to compute.
    cache : bool, path or Cache
        True (default): the user cache (:func:`~flexarm.compare.cache.default_dir`); a path:
        a cache there; False: compute everything, store nothing.
    workers : int, optional
        Local processes (default: all cores); only without ``executor``.
    progress : bool, optional
        A progress bar of runs done / total and the time left, on stderr if it is a terminal
        (default); True: where stderr is not a terminal (a CI log, a file), a line every
        :data:`LOG_EVERY` seconds and one when the sweep ends instead; False: none.
    desc : str
        The progress bar's label.
    timeout : float, optional
        Seconds a run of a solver that is not flexarm's own may take: each such run is computed
        in a process of its own (at most ``workers`` at once, beside the executor's), killed
        past it (:class:`RunTimedOut`). None (default): no limit, those runs go with the others.
    keep_going : bool
        A run that fails (its solver raises, breaks its contract, goes non-finite, its process
        dies, or it takes longer than ``timeout``) gives a :class:`Failed` in its place, the
        other runs are computed and cached as usual; nothing is stored for it. False (default):
        the first failure is raised.

    Returns
    -------
    list of Response (or Failed)
        ``responses[i].params is specs[i]``. Equal specs are computed once.

    Raises
    ------
    ParameterError
        Before any work, if an item is not a RunSpec.
    WorkerDied
        A RuntimeError: a worker process died; the runs finished before it are cached.
    """
    specs = list(specs)
    for i, spec in enumerate(specs):
        if not isinstance(spec, RunSpec):
            raise ParameterError(f"specs[{i}]", spec, "a flexarm.arm.RunSpec")
    if _recording.get():
        raise _Planned(specs)
    if executor is None and workers is not None:
        integer_in("workers", workers, 1, 4096)
    if timeout is not None:
        checked("timeout", timeout, lambda v: 0.0 < v <= 1e7, "a time limit of a run > 0 s (or None: none)")
    store = opened(cache)
    counts = Counter(specs)                          # equal specs are read and computed once
    hits = {s: store.get(s) for s in counts} if store is not None else {}
    done = {s: r for s, r in hits.items() if r is not None}
    todo = [s for s in counts if s not in done]
    if store is not None and todo:
        store.check_writable({s.solver for s in todo})   # before the work, not after it
    timed = [s for s in todo if timeout is not None and not solvers.get(s.solver).builtin]
    apart = set(timed)
    plain = [s for s in todo if s not in apart]
    kept = (solvers.SolverError, NonFiniteError) if keep_going else ()
    inline = executor is None and (workers == 1 or len(plain) <= 1)
    own = executor is None and not inline
    pool = local_executor(min(workers or os.cpu_count() or 1, len(plain))) if own else executor   # None: inline
    if pool is not None:
        plain = spread(plain)
    # every run is submitted before the progress bar's thread starts: a forked worker has no thread
    futures = {} if pool is None else {pool.submit(_compute, _payload(spec)): spec for spec in plain}
    slots = workers or os.cpu_count() or 1
    logged = progress is True and not _terminal()
    log = _Log(desc, len(specs), len(specs) - sum(counts[s] for s in todo)) if logged else None
    try:
        with tqdm(total=len(specs), initial=sum(s in done for s in specs), unit="run", desc=desc,
                  disable=None if progress in (None, True) else True, leave=False) as bar:
            runs = itertools.chain(_timed(timed, timeout or 0.0, slots, kept),
                                   _inline(plain, kept) if inline else _completed(futures, kept))
            for spec, result in runs:
                if isinstance(result, Failed):
                    done[spec] = result
                    bar.update(counts[spec])
                    if log is not None:
                        log.update(counts[spec])
                    continue
                arrays, wall_time, caught = result
                response = Response(*arrays, params=spec, wall_time=wall_time)
                for message, category in caught:
                    warnings.warn(f"{spec.case.name} ({spec.solver} {spec.resolution}, {spec.formulation}, "
                                  f"dt = {spec.dt:g} s): {message}", category, stacklevel=2)
                if store is not None:
                    store = _stored(store, response)
                done[spec] = response
                bar.update(counts[spec])
                if log is not None:
                    log.update(counts[spec])
        if log is not None:
            log.end()
    except KeyboardInterrupt:
        if own:                                  # stop the workers now: waiting for them can hang
            for process in list((getattr(pool, "_processes", None) or {}).values()):
                process.terminate()
        raise
    finally:
        for future in futures:
            future.cancel()
        if own and pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    return [done[s] if done[s].params is s else carried(replace(done[s], params=s), done[s]) for s in specs]


def kernel_key(spec: RunSpec) -> tuple[str, str, bool]:
    """What decides the compiled time loop a run takes (:func:`spread`): its solver, its scheme's
    family and whether it has terms beyond first order (orders 2 and 3 take the same lagged
    loop). Each loop has two variants, for the step's band at FIXED_BAND and wider
    (:func:`flexarm.timestep.kernels.kernel`), which the solver's operators decide; the key
    does not see them."""
    return spec.solver, spec.scheme().family, (spec.order or 1) > 1


def spread(specs: list[RunSpec]) -> list[RunSpec]:
    """``specs`` with the first of each :func:`kernel_key` moved to the front, those of the
    central-difference loop first, then the others in their order. The workers take runs in this
    order, so that with an empty compile cache they first compile different kernels at once
    rather than wait for the same one (a kernel is compiled by one process at a time,
    :func:`flexarm.timestep.jit.compile_once`), the longest to compile started first: the
    central-difference loop compiles its mass block's Woodbury solve besides the band solve
    (docs/speed.md, "The cold quick report's compile, by worker")."""
    first: dict[tuple[str, str, bool], RunSpec] = {}
    for spec in specs:
        first.setdefault(kernel_key(spec), spec)
    leaders = sorted(first.values(), key=lambda s: kernel_key(s)[1] != "central-difference")
    chosen = set(map(id, leaders))
    return leaders + [s for s in specs if id(s) not in chosen]


def _stored(store, response):
    """Put ``response`` in ``store``; returns the store, or None once a write failed: the sweep
    keeps its results and goes on uncached, with one warning that names the file."""
    try:
        store.put(response)
    except OSError as e:
        warnings.warn(f"could not store a run in the cache ({e.filename}: {e.strerror}); the sweep goes on "
                      "without it and keeps its results (cache=False or --no-cache to run without a cache)",
                      CacheWarning, stacklevel=3)
        return None
    return store


class CacheWarning(UserWarning):
    """The cache could not store a run; the sweep's results are kept."""


#: Seconds between the progress lines of a sweep whose stderr is not a terminal.
LOG_EVERY = 30.0


def _terminal():
    return hasattr(sys.stderr, "isatty") and sys.stderr.isatty()


class _Log:
    """A sweep's progress as lines on stderr, for a log that a progress bar would garble."""

    def __init__(self, desc, total, cached):
        self.desc, self.total, self.done = desc, total, cached
        self.start = self.last = time.monotonic()
        self._line(f"{total} runs, {cached} from the cache" if cached else f"{total} runs")

    def _line(self, text):
        sys.stderr.write(f"flexarm: {self.desc}: {text}\n")
        sys.stderr.flush()

    def update(self, n):
        self.done += n
        now = time.monotonic()
        if now - self.last >= LOG_EVERY and self.done < self.total:
            self.last = now
            self._line(f"{self.done}/{self.total} runs done, {now - self.start:.0f} s")

    def end(self):
        self._line(f"{self.total}/{self.total} runs done in {time.monotonic() - self.start:.0f} s")


def _failed(error, spec):
    """``error`` with the spec that raised it in its notes (Python 3.11+)."""
    if hasattr(error, "add_note"):
        error.add_note(f"in the sweep's run {spec!r}")
    return error


def _inline(todo: list[RunSpec], kept: tuple[type[Exception], ...] = ()) -> Iterator[tuple[RunSpec, _Result | Failed]]:
    """(spec, result) of each spec, computed here, with BLAS on one thread as in a worker (the
    numbers do not depend on the number of workers, and small systems run faster so); an error
    of ``kept`` gives a :class:`Failed`."""
    for spec in todo:
        try:
            with threadpool_limits(1):
                result = _compute(spec)
        except kept as e:
            yield spec, Failed(spec, str(e))
            continue
        except Exception as e:
            raise _failed(e, spec)
        yield spec, result


def _completed(futures: dict[Future[_Result], RunSpec],
               kept: tuple[type[Exception], ...] = ()) -> Iterator[tuple[RunSpec, _Result | Failed]]:
    """(spec, result) of each future as it completes; a dead worker process is named; an error
    of ``kept`` gives a :class:`Failed`."""
    pending = set(futures)
    while pending:
        finished, pending = wait(pending, return_when=FIRST_COMPLETED)
        for future in finished:
            spec = futures[future]
            try:
                result = future.result()
            except BrokenProcessPool:
                raise WorkerDied(f"a worker process died while running {_broken(futures, pending, spec)}; the "
                                 "runs finished before it are cached: run the sweep again to resume") from None
            except kept as e:
                yield spec, Failed(spec, str(e))
                continue
            except Exception as e:
                raise _failed(e, spec)
            yield spec, result


def _broken(futures, pending, spec):
    """The runs a dead worker may have been running: every run the broken pool gave up (the pool
    does not say which one its worker had), in the order they were submitted; ``spec`` alone if
    it is the only one."""
    wait(pending, timeout=5.0)              # the pool fails every unfinished run at once
    broken = [s for f, s in futures.items() if f.done() and not f.cancelled()
              and isinstance(f.exception(), BrokenProcessPool)]
    return repr(spec) if len(broken) <= 1 else f"one of {len(broken)} runs: " + ", ".join(map(repr, broken))


@dataclass(frozen=True)
class Failed:
    """A run of a sweep with ``keep_going`` that gave no Response: its spec and why, in one line."""

    params: RunSpec
    error: str

    def __str__(self):
        return self.error


class RunTimedOut(solvers.SolverError):
    """A run took longer than the sweep's ``timeout`` and its process was killed."""


def _said(spec):
    record = solvers.get(spec.solver)
    return (f"solver {record.name} ({record.origin}) on {spec.case.name} ({spec.resolution}, {spec.formulation}, "
            f"{spec.moving}, dt = {spec.dt:g} s)")


def _child(connection: Any, payload: Any) -> None:
    """A timed run's process: the run's result, or its error's type and message, sent back."""
    try:
        message: tuple = ("ok", _compute(payload))
    except BaseException as e:                          # anything: the parent names it, in one line
        message = ("error", type(e).__name__, str(e).splitlines()[0] if str(e) else "")
    connection.send(message)
    connection.close()


def _timed(todo: list[RunSpec], timeout: float, slots: int,
           kept: tuple[type[Exception], ...] = ()) -> Iterator[tuple[RunSpec, _Result | Failed]]:
    """(spec, result) of each spec, each computed in a process of its own (forked on Linux, as
    :func:`local_executor`'s workers), at most ``slots`` at once, killed past ``timeout`` s.
    An error (a :class:`~flexarm.arm.solvers.SolverError`, or :class:`RunTimedOut`) of ``kept``
    gives a :class:`Failed`, any other is raised."""
    if not todo:
        return
    context: Any = multiprocessing.get_context("fork" if sys.platform == "linux" else "spawn")
    waiting = list(todo)
    running: dict[Any, tuple[RunSpec, Any, float]] = {}       # its pipe's end: (spec, process, deadline)
    try:
        while waiting or running:
            while waiting and len(running) < slots:
                spec = waiting.pop(0)
                parent, child = context.Pipe(duplex=False)
                process = context.Process(target=_child, args=(child, _payload(spec)), daemon=True)
                process.start()
                child.close()
                running[parent] = (spec, process, time.monotonic() + timeout)
            left = max(0.0, min(deadline for *_, deadline in running.values()) - time.monotonic())
            ready: list[Any] = connection_wait(list(running), timeout=left)
            for connection in ready:
                spec, process, _ = running.pop(connection)
                try:
                    message: tuple[Any, ...] = connection.recv()
                except EOFError:
                    process.join()
                    message = ("error", "died", f"its process died (exit code {process.exitcode})")
                process.join()
                connection.close()
                if message[0] == "ok":
                    yield spec, message[1]
                    continue
                kind, text = message[1], message[2]
                if kind not in ("SolverError", "NonFiniteError"):          # those name the solver already
                    text = f"{_said(spec)} failed: " + (text if kind == "died" else f"{kind}: {text}")
                error = solvers.SolverError(text)
                if not isinstance(error, kept):
                    raise _failed(error, spec)
                yield spec, Failed(spec, str(error))
            for connection, (spec, process, deadline) in list(running.items()):
                if time.monotonic() >= deadline:
                    process.kill()
                    process.join()
                    connection.close()
                    del running[connection]
                    timed_out = RunTimedOut(f"{_said(spec)} took longer than its time limit, {timeout:g} s: stopped")
                    if not isinstance(timed_out, kept):
                        raise _failed(timed_out, spec)
                    yield spec, Failed(spec, str(timed_out))
    finally:
        for _, process, _ in running.values():
            process.kill()
            process.join()
