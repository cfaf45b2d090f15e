"""A kernel is compiled by one process at a time (flexarm.timestep.jit.compile_once), and a sweep
starts one run of each kernel first (flexarm.compare.sweep.spread), so that a cold sweep's workers
compile different kernels at once instead of the same one side by side; numba's inliner copies a
callee in linear time while a kernel compiles (flexarm.timestep.jit._linear_inlining)."""

import copy
import fcntl
import os
import subprocess
import sys
import time
from contextlib import nullcontext
from dataclasses import replace

import numpy as np
from numba import njit
from numba.core import inline_closurecall, ir
from numba.core.compiler_lock import global_compiler_lock

from flexarm.arm import RunSpec, cases
from flexarm.compare.sweep import kernel_key, spread
from flexarm.timestep.jit import _inline_ir, _linear_inlining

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
                                                                   integrator="central-difference"),
             RunSpec(case, "fem", n_elements=8, order=2)]                             # order 3's loop
    order = spread(specs)
    assert sorted(map(id, order)) == sorted(map(id, specs))
    # the central-difference loop's leader first (it compiles the longest), then the others' in order
    assert order == [specs[6], specs[0], specs[2], specs[5], specs[1], specs[3], specs[4], specs[7]]
    assert kernel_key(specs[4]) == kernel_key(specs[0]) == ("fem", "newmark", False)


#: A child that runs three specs of case 5 (cut short) in a fresh process and prints how many
#: compiled specializations of flexarm's kernels (compiled or loaded from the cache) the second
#: and the third add after the first.
NEW_SPECIALIZATIONS = """
import sys
from dataclasses import replace
from numba.core.dispatcher import Dispatcher
import flexarm
from flexarm.arm import RunSpec, cases

def specializations():
    return {(name, attr, sig) for name, module in list(sys.modules.items()) if name.startswith("flexarm.")
            for attr, d in list(vars(module).items()) if isinstance(d, Dispatcher) for sig in d.overloads}

case = replace(cases.get("case5"), t_end=0.002)
runs = [RunSpec(case, solver, **options) for solver, options in SPECS]
flexarm.run(runs[0])
for spec in runs[1:]:
    before = specializations()
    flexarm.run(spec)
    print(len(specializations() - before))
"""


def test_runs_of_one_kernel_key_take_the_same_compiled_loop(tmp_path):
    """kernel_key groups runs by the compiled loop they take: at one band (6 modes; the FEM's
    fixed one), in a fresh process, a run whose key's loop the process has adds no
    specialization, and a run of another key adds its own."""
    case = replace(cases.get("case5"), t_end=0.002)
    for specs in [[("modal", dict(n_modes=6, order=3)), ("modal", dict(n_modes=6, order=2)),
                   ("modal", dict(n_modes=6, integrator="central-difference", dt=1e-6))],
                  [("fem", dict(n_elements=8)), ("fem", dict(n_elements=4)), ("fem", dict(n_elements=8, order=2))]]:
        first, same, other = (kernel_key(RunSpec(case, solver, **options)) for solver, options in specs)
        assert first == same != other
        code = f"SPECS = {specs!r}" + NEW_SPECIALIZATIONS
        out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd=tmp_path)
        added_same, added_other = map(int, out.stdout.split())
        assert added_same == 0
        assert added_other > 0


def _callee(x):
    s = 0.0
    for i in range(x.shape[0]):         # a loop a block or more: a callee of many blocks and variables
        s += x[i]
    for i in range(x.shape[0]):
        if x[i] > s:
            s -= x[i]
    for i in range(x.shape[0]):
        s *= 1.0 + 1e-3 * x[i]
    for i in range(x.shape[0]):
        if x[i] < 0.0:
            s += 2.0 * x[i]
    return s


def _caller(x):
    return _inlined(x) - 0.5 * _inlined(x[::-1])


_inlined = njit(inline="always")(_callee)


def _var_copies(linear):
    """Compile _caller afresh; returns (its value at a vector, the IR variables deep-copied)."""
    count = [0]
    copy_var = ir.Var.__deepcopy__

    def counted(self, memo):
        count[0] += 1
        return copy_var(self, memo)

    ir.Var.__deepcopy__ = counted
    try:
        with global_compiler_lock, (_linear_inlining() if linear else nullcontext()):
            value = njit(_caller)(np.linspace(-1.0, 2.0, 7))
    finally:
        ir.Var.__deepcopy__ = copy_var
    return value, count[0]


def test_the_inliner_copies_a_callee_once_not_once_a_block():
    """Under _linear_inlining numba's inliner copies an inlined callee's IR with its scope once,
    not once per block (numba issue #8989): the same result, far fewer copies (376 against 6392
    when measured: linear, not quadratic, in the callee's blocks); numba's inliner is left as it
    was. That the machine code is the same is benchmarks/check_numbers.py's check (docs/speed.md)."""
    value, linear = _var_copies(True)
    same, quadratic = _var_copies(False)
    assert value == same == _caller(np.linspace(-1.0, 2.0, 7))
    assert 3 * linear < quadratic
    assert inline_closurecall.copy is copy
    assert inline_closurecall.InlineWorker.inline_ir is _inline_ir


#: A child whose numba loses a Ctrl-C while compiling f, as llvmlite's ctypes callback does (Python
#: reports the KeyboardInterrupt there as unraisable and goes on), and then fails on its own.
LOSSY = """
import ctypes
from numba.core.dispatcher import Dispatcher

def interrupt():
    raise KeyboardInterrupt

def lossy(self, sig):
    ctypes.CFUNCTYPE(None)(interrupt)()
    if {fails}:
        raise RuntimeError("no compiled object yet for <Library 'f'>")
    return Dispatcher.compile_for_real(self, sig)

Dispatcher.compile_for_real, Dispatcher.compile = Dispatcher.compile, lossy
import mod
try:
    mod.f(1.5)
except KeyboardInterrupt as interrupt:
    print("interrupted", type(interrupt.__cause__).__name__)
else:
    print("not interrupted")
"""


def test_a_ctrl_c_numba_loses_while_compiling_is_raised_after_all(tmp_path):
    (tmp_path / "mod.py").write_text(MODULE)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(tmp_path))
    for fails, expected in ((True, "interrupted RuntimeError"), (False, "interrupted NoneType")):
        cmd, kw = _python(LOSSY.format(fails=fails), env, tmp_path)
        done = subprocess.run(cmd, check=True, **kw)
        assert done.stdout.strip() == expected and "Exception ignored" not in done.stderr
