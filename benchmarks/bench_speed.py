"""The rows of the speed table (docs/speed.md), measured for this checkout against another commit
in the same run: the two alternate (row by row; the step rows solve by solve), so that a loaded
machine slows both alike.

    python benchmarks/bench_speed.py --against 9345dc8 [--rows steps,first-run] [--repeat 3] [--solves 15]

``--against`` takes a commit (a worktree and a virtual environment of it are made under
``--work``, once, and kept) or the path of a checkout that has its own ``.venv``. Rows:

* ``steps``: the time per step of whole solves after a warm-up (dt = 1.25e-4 s, Newmark,
  consistent), each case cut to 1 s: order 1 modal 8 modes (case 5) and FEM 32 and 128 elements
  (case 3), order 3 modal 8 modes and FEM 32 elements (case 3 ramped, case 5). Each checkout
  keeps one process for them, and the two alternate solve by solve (``--solves`` of each a
  row), so that a slow minute slows both;
* ``install``: a fresh install, as the README says (a copy of the checkout's HEAD, a venv of its
  own, ``pip install -e``), then ``flexarm run case3 --solver fem`` twice (the first run after
  the install, and a later one), then ``flexarm reproduce --quick`` with an empty run cache and
  the compile cache as the install left it (the later runs' additions taken out again);
* ``first-run``: ``flexarm run case3 --solver fem`` with an empty compile cache and then again
  with it filled (what a run compiles, wherever the install left nothing compiled);
* ``quick``: ``flexarm reproduce --quick`` with empty run and compile caches;
* ``warm``: ``flexarm reproduce`` with the run cache filled (by a first, uncounted run);
* ``full``: ``flexarm reproduce`` with empty run and compile caches (many minutes), and then
  again warm (the ``warm`` row's figure from the same two runs);
* ``install-full``: a fresh install as for ``install``, then ``flexarm reproduce`` with an empty
  run cache and the compile cache as the install left it, and then again warm.

Prints per measurement the medians of the repeats and the ratio (this checkout / the other:
below 1 is faster), and the same for the best of each; for a step row also the median of the
ratios of the solves taken in turn. The script uses only the public API and the
command line, so either checkout runs it.
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ROWS = ("steps", "install", "first-run", "quick", "warm", "full", "install-full")
EXTRAS = "[test,dask,exudyn]"

#: The step rows: label, case, ramp, solver, resolution, order.
STEPS = (("order 1, modal 8 modes, case 5", "case5", None, "modal", dict(n_modes=8), 1),
         ("order 1, FEM 32 elements, case 3", "case3", None, "fem", dict(n_elements=32), 1),
         ("order 1, FEM 128 elements, case 3", "case3", None, "fem", dict(n_elements=128), 1),
         ("order 3, modal 8 modes, case 3 ramped", "case3", 0.5, "modal", dict(n_modes=8), 3),
         ("order 3, modal 8 modes, case 5", "case5", None, "modal", dict(n_modes=8), 3),
         ("order 3, FEM 32 elements, case 3 ramped", "case3", 0.5, "fem", dict(n_elements=32), 3),
         ("order 3, FEM 32 elements, case 5", "case5", None, "fem", dict(n_elements=32), 3))

#: A checkout's process for the step rows: reads a row a line (JSON: case, ramp, solver, resolution,
#: order), solves it whole and prints the time per step (us, JSON); a row's first line is preceded
#: by a warm-up (a short run, then a whole one), so that every timed solve finds its kernels compiled.
STEP_CODE = """
import json, sys, time
from dataclasses import replace
import flexarm
from flexarm.arm import RunSpec, cases
specs = {}
for line in sys.stdin:
    if line not in specs:
        name, ramp, solver, res, order = json.loads(line)
        case = cases.get(name) if ramp is None else cases.get(name, ramp=ramp)
        case = replace(case, t_end=1.0)
        specs[line] = spec = RunSpec(case, solver, dt=1.25e-4, order=order, **res)
        flexarm.run(replace(spec, case=replace(case, t_end=0.05)))
        flexarm.run(spec)
    start = time.perf_counter()
    flexarm.run(specs[line])
    print(json.dumps(1e6 * (time.perf_counter() - start) / 8000), flush=True)
"""


def checkout(against, work):
    """The root of the checkout to compare against (with its ``.venv``): ``against`` if it is
    one, else a worktree of that commit under ``work``, made (with its venv) if missing."""
    path = Path(against)
    if (path / ".venv").is_dir():
        return path
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", against], check=True,
                            capture_output=True, text=True).stdout.strip()
    path = Path(work) / f"flexarm-{commit}"
    if not path.is_dir():
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), commit], check=True)
    if not (path / ".venv" / "bin" / "python").exists():
        subprocess.run([sys.executable, "-m", "venv", str(path / ".venv")], check=True)
        subprocess.run([str(path / ".venv" / "bin" / "pip"), "install", "-q", "-e", f".{EXTRAS}"], cwd=path,
                       check=True)
    return path


def python_of(root):
    """The interpreter of a checkout: its ``.venv``'s, or this one for this checkout without one."""
    venv = root / ".venv" / "bin" / "python"
    return str(venv) if venv.exists() else sys.executable


def _env(**extra):
    env = dict(os.environ)
    env.update({k: str(v) for k, v in extra.items()})
    return env


def _timed(cmd, cwd, env):
    start = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def steps(base, new, scratch, solves):
    """The step rows, each ``solves`` solves of each checkout taken in turn (the first of each
    pair alternating): {label: (base us per step, new us per step)}, lists of the solves."""
    workers = [subprocess.Popen([python_of(root), "-c", STEP_CODE], cwd=scratch, stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, text=True) for root in (base, new)]
    out = {}
    try:
        for label, *row in STEPS:
            line, seen = json.dumps(row) + "\n", ([], [])
            for i in range(solves):
                for k in ((0, 1) if i % 2 == 0 else (1, 0)):
                    workers[k].stdin.write(line)
                    workers[k].stdin.flush()
                    reply = workers[k].stdout.readline()
                    if not reply:
                        raise RuntimeError(f"the step process of {(base, new)[k]} ended ({label})")
                    seen[k].append(json.loads(reply))
            out[label] = seen
    finally:
        for worker in workers:
            worker.stdin.close()
            worker.wait()
    return out


def _compiled(tree):
    """numba's cache files under a checkout's ``build/`` (where an editable install's kernels
    are cached): {path: bytes}."""
    return {p: p.read_bytes() for p in (tree / "build").rglob("*.nb[ic]")}


def _restore(tree, cached):
    """The cache files under ``tree/build`` made what :func:`_compiled` saw."""
    for p in (tree / "build").rglob("*.nb[ic]"):
        if p not in cached:
            p.unlink()
    for p, data in cached.items():
        p.write_bytes(data)


def _installed(root, scratch):
    """A fresh install of the checkout's HEAD as the README says, in a copy with a venv of its
    own: (the copy, the environment to run it in, the install's seconds)."""
    tree = Path(tempfile.mkdtemp(dir=scratch))
    archive = subprocess.run(["git", "-C", str(root), "archive", "HEAD"], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    env = _env()
    env.pop("NUMBA_CACHE_DIR", None)                  # the install's own cache, beside its kernels
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "venv", ".venv"], cwd=tree, check=True)
    subprocess.run([".venv/bin/pip", "install", "-q", "-e", f".{EXTRAS}"], cwd=tree, env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return tree, env, time.perf_counter() - start


def install(root, scratch):
    """A fresh install of the checkout's HEAD (s), the first ``flexarm run case3 --solver fem``
    after it and a later one (s), and ``flexarm reproduce --quick`` from an empty run cache and
    the compile cache as installed (s)."""
    tree, env, installed = _installed(root, scratch)
    cached = _compiled(tree)
    cmd = [python_of(tree), "-m", "flexarm", "run", "case3", "--solver", "fem"]
    first = _timed(cmd, scratch, env)
    later = _timed(cmd, scratch, env)
    _restore(tree, cached)
    quick, _ = _reproduce(tree, scratch, True, False, env)
    shutil.rmtree(tree, ignore_errors=True)
    return {"install, s": installed, "first run after it, s": first, "a later run, s": later,
            "first / later": first / later, "reproduce --quick after it, s": quick}


def install_full(root, scratch):
    """A fresh install of the checkout's HEAD (s), then ``flexarm reproduce`` from an empty run
    cache and the compile cache as installed, and again warm (s)."""
    tree, env, installed = _installed(root, scratch)
    cold, warm = _reproduce(tree, scratch, False, True, env)
    shutil.rmtree(tree, ignore_errors=True)
    return {"install, s": installed, "reproduce after it, cold, s": cold, "reproduce, warm, s": warm}


def first_run(root, scratch):
    """The first ``flexarm run case3 --solver fem`` with an empty compile cache, and a later one (s)."""
    cache = tempfile.mkdtemp(dir=scratch)
    cmd = [python_of(root), "-m", "flexarm", "run", "case3", "--solver", "fem"]
    env = _env(NUMBA_CACHE_DIR=cache)
    first = _timed(cmd, scratch, env)
    later = _timed(cmd, scratch, env)
    shutil.rmtree(cache, ignore_errors=True)
    return {"first run (empty compile cache), s": first, "a later run, s": later, "first / later": first / later}


def _reproduce(root, scratch, quick, warm, env=None):
    """``flexarm reproduce`` (``--quick``) with empty run and compile caches (or, given ``env``,
    the compile cache that ``env`` sets), and with ``warm`` again with both filled: (cold s, warm
    s or None)."""
    compile_cache, runs = tempfile.mkdtemp(dir=scratch), tempfile.mkdtemp(dir=scratch)
    cmd = [python_of(root), "-m", "flexarm", "reproduce", "--cache", runs, "--out", str(Path(runs) / "report")]
    cmd += ["--quick"] if quick else []
    env = _env(NUMBA_CACHE_DIR=compile_cache) if env is None else env
    cold = _timed(cmd, scratch, env)
    again = _timed(cmd, scratch, env) if warm else None
    shutil.rmtree(compile_cache, ignore_errors=True)
    shutil.rmtree(runs, ignore_errors=True)
    return cold, again


def _full(root, scratch):
    cold, warm = _reproduce(root, scratch, False, True)
    return {"reproduce, cold, s": cold, "reproduce, warm, s": warm}


MEASURES = {
    "install": install,
    "install-full": install_full,
    "first-run": first_run,
    "quick": lambda root, scratch: {"reproduce --quick, cold, s": _reproduce(root, scratch, True, False)[0]},
    "warm": lambda root, scratch: {"reproduce, warm, s": _reproduce(root, scratch, False, True)[1]},
    "full": _full,
}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--against", required=True, help="a commit, or a checkout with its own .venv")
    p.add_argument("--rows", default="steps,first-run,quick", help=f"comma-separated, of {', '.join(ROWS)}")
    p.add_argument("--repeat", type=int, default=3, help="alternations of the two checkouts (default 3)")
    p.add_argument("--solves", type=int, default=15, help="solves of each checkout a step row (default 15)")
    p.add_argument("--work", default=tempfile.gettempdir(), help="where a commit's worktree is made")
    args = p.parse_args()
    rows = [r.strip() for r in args.rows.split(",") if r.strip()]
    unknown = [r for r in rows if r not in ROWS]
    if unknown:
        p.error(f"--rows: {', '.join(unknown)} not of {', '.join(ROWS)}")
    if args.repeat < 1 or args.solves < 1:
        p.error("--repeat, --solves: at least 1")
    base = checkout(args.against, args.work)
    print(f"this checkout {ROOT} against {base} ({args.against}); {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f}; {args.repeat} alternations a row, {args.solves} solves a step row",
          flush=True)
    with tempfile.TemporaryDirectory() as scratch:
        for row in rows:
            if row == "steps":
                print(f"steps: base / new / new:base, us per step, medians of {args.solves} solves each, taken in "
                      f"turn (the best of each; the median of the pairs' ratios)", flush=True)
                for label, (b, n) in steps(base, ROOT, scratch, args.solves).items():
                    pairs = statistics.median(y / x for x, y in zip(b, n))
                    _line(label, b, n, f"; pairs {pairs:.2f}x")
                continue
            print(f"{row}: base / new / new:base, medians of {args.repeat} (and the best of each)", flush=True)
            seen = {"base": [], "new": []}
            for _ in range(args.repeat):
                for who, root in (("base", base), ("new", ROOT)):
                    seen[who].append(MEASURES[row](root, scratch))
            for key in seen["base"][0]:
                _line(key, *([v[key] for v in seen[who]] for who in ("base", "new")))


def _line(key, b, n, more=""):
    mb, mn = statistics.median(b), statistics.median(n)
    print(f"  {key:45s} {mb:9.3g} {mn:9.3g} {mn / mb:6.2f}x   (best {min(b):.3g} {min(n):.3g} "
          f"{min(n) / min(b):.2f}x{more})", flush=True)


if __name__ == "__main__":
    main()
