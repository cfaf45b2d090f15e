"""A kernel is compiled by one process at a time (flexarm.timestep.jit.compile_once), and a sweep
starts one run of each kernel first (flexarm.compare.sweep.spread), so that a cold sweep's workers
compile different kernels at once instead of the same one side by side."""

import fcntl
import os
import subprocess
import sys
import time
from dataclasses import replace

from flexarm.arm import RunSpec, cases
from flexarm.compare.sweep import kernel_key, spread

MODULE = """
from flexarm.timestep.jit import jit

@jit
def f(x):
    return 2.0 * x + 1.0
"""

#: A child that calls f and prints its dispatcher's cache hits and misses (compilations).
CALL = "import mod; assert mod.f(1.5) == 4.0; print(sum(mod.f.stats.cache_hits.values()), " \
       "sum(mod.f.stats.cache_misses.values()))"


def _python(code, env, cwd):
    return [sys.executable, "-c", code], dict(env=env, cwd=cwd, capture_output=True, text=True)


def test_a_process_waits_for_the_compilation_in_another_and_loads_it(tmp_path):
    (tmp_path / "mod.py").write_text(MODULE)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(tmp_path))
    cmd, kw = _python("import mod; c = mod.f._cache; print(c.cache_path); print(c._impl.filename_base)", env, tmp_path)
    path, base = subprocess.run(cmd, check=True, **kw).stdout.split()
    lock = os.path.join(path, base + ".lock")
    os.makedirs(path, exist_ok=True)
    fd = os.open(lock, os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)                  # as a process compiling f would hold it
    try:
        waiting = subprocess.Popen([sys.executable, "-c", CALL], env=env, cwd=tmp_path, stdout=subprocess.PIPE,
                                   text=True)
        time.sleep(4.0)                             # an unlocked call compiles f in about 1 s
        assert waiting.poll() is None
        # the other process's compilation, saved to the cache (numba's own compile, which takes no lock)
        compile_unlocked = "import mod, numba; from numba.core.dispatcher import Dispatcher; " \
                           "Dispatcher.compile(mod.f, (numba.float64,))"
        cmd, kw = _python(compile_unlocked, env, tmp_path)
        subprocess.run(cmd, check=True, **kw)
    finally:
        os.close(fd)
    out, _ = waiting.communicate(timeout=120)
    assert waiting.returncode == 0
    assert out.split() == ["1", "0"]                # loaded from the cache, not compiled again


def test_a_sweep_starts_one_run_of_each_kernel_first():
    case = replace(cases.get("case5"), t_end=0.01)
    specs = [RunSpec(case, "fem", n_elements=n) for n in (8, 16)] + \
            [RunSpec(case, "modal", n_modes=n) for n in (4, 8)] + \
            [RunSpec(case, "fem", n_elements=8, integrator="generalized-alpha"),      # the Newmark family's
             RunSpec(case, "fem", n_elements=8, order=3), RunSpec(case, "modal", n_modes=4, dt=1e-6,
                                                                   integrator="central-difference")]
    order = spread(specs)
    assert sorted(map(id, order)) == sorted(map(id, specs))
    assert order == [specs[0], specs[2], specs[5], specs[6], specs[1], specs[3], specs[4]]
    assert kernel_key(specs[4]) == kernel_key(specs[0]) == ("fem", "newmark", 1)
