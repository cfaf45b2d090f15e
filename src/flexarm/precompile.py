"""The compiled kernels' machine code made at install, so that no run compiles.

An editable install (the README's ``pip install -e .``) ends by compiling every specialization
that flexarm's runs call, as listed in :data:`TABLE` (``signatures.txt`` beside this file), into
numba's on-disk cache (:mod:`flexarm.timestep.jit`), where every later process loads it: the
setup script runs this file in its build environment (numba and numpy; flexarm's packages
registered bare, their ``__init__`` not run, so nothing else is imported), two processes side by
side. The cache is numba's own, checked as at any load: against numba's
version, the CPU, the kernel's source file and :func:`~flexarm.timestep.jit.sources_stamp`; a
kernel edited since, or a signature missing from the table, is compiled where it is first
called, as without this step. Nothing else changes: the machine code is the one a run's own
compilation makes.

``FLEXARM_COMPILE=0`` at install skips the step. The table is written by
``tests/kernel_signatures.py`` from the runs it makes (every solver, scheme, order and arm
property); ``tests/test_precompile.py`` holds it to them.
"""

import importlib
import importlib.machinery
import importlib.util
import os
import sys
from pathlib import Path

#: The modules whose globals hold the kernels that runs call (their callees are compiled with them).
MODULES = ("flexarm.timestep.kernels", "flexarm.fem.kernels", "flexarm.modal.kernels", "flexarm.modal.compiled")
#: The table: a line a specialization, ``module:name (argument types)``, the types as numba's reprs.
TABLE = Path(__file__).with_name("signatures.txt")
#: flexarm's packages that :data:`MODULES` import (registered bare by :func:`_bare_packages`).
_PACKAGES = ("flexarm", "flexarm.timestep", "flexarm.arm", "flexarm.fem", "flexarm.modal")


def kernels():
    """Every compiled kernel of :data:`MODULES` by its key ``module:name`` (the first module and
    name, in their order, that holds it)."""
    from numba.core.registry import CPUDispatcher

    found, seen = {}, set()
    for module in MODULES:
        names = vars(importlib.import_module(module))
        for name in sorted(names):
            kernel = names[name]
            if isinstance(kernel, CPUDispatcher) and id(kernel) not in seen:
                seen.add(id(kernel))
                found[f"{module}:{name}"] = kernel
    return found


def parse(text):
    """A table's lines as (key, argument types) pairs."""
    from numba.core import types

    namespace = {"__builtins__": {}, **vars(types)}
    rows = []
    for line in text.splitlines():
        if line.strip() and not line.startswith("#"):
            key, _, args = line.partition(" ")
            rows.append((key, eval(args, namespace)))    # noqa: S307 -- the repository's own table
    return rows


def recorded():
    """The table's lines for the specializations this process's kernels hold (sorted): those
    whose types numba's reprs give back, the others (literal arguments: callees of a kernel,
    compiled with it) left out."""
    lines = set()
    for key, kernel in kernels().items():
        for args in kernel.signatures:
            line = f"{key} {args!r}"
            try:
                if parse(line) == [(key, tuple(args))]:
                    lines.add(line)
            except Exception:                   # a type whose repr is not its constructor
                pass
    return sorted(lines)


def compile_table(share=0, shares=1, table=TABLE):
    """Compile the table's specializations number ``share``, ``share + shares``, ... (into numba's
    cache); returns their count."""
    found, rows = kernels(), parse(Path(table).read_text())
    mine = rows[share::shares]
    for key, args in mine:
        found[key].compile(args)
    return len(mine)


def missing(table=TABLE):
    """The table's specializations that numba's cache does not hold (compiling them meanwhile): a
    list of keys, empty after the install's step (what CI checks)."""
    found, absent = kernels(), []
    for key, args in parse(Path(table).read_text()):
        kernel = found[key]
        before = sum(kernel.stats.cache_misses.values())
        kernel.compile(args)
        if sum(kernel.stats.cache_misses.values()) > before:
            absent.append(key)
    return absent


def _bare_packages(root):
    """flexarm's :data:`_PACKAGES` under ``root`` (the folder holding ``flexarm/``) registered
    without running their ``__init__``, at the paths that an installed flexarm imports them from
    (numba's cache is keyed by the kernel's file)."""
    for name in _PACKAGES:
        spec = importlib.machinery.ModuleSpec(name, None, is_package=True)
        spec.submodule_search_locations = [os.path.join(root, *name.split("."))]
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module


if __name__ == "__main__":                  # python precompile.py ROOT SHARE SHARES [TABLE] (the setup script's)
    here = {os.path.dirname(os.path.realpath(__file__)), os.path.dirname(os.path.abspath(__file__))}
    sys.path[:] = [p for p in sys.path if p not in here]        # this folder's modules are flexarm's
    _bare_packages(os.path.abspath(sys.argv[1]))
    importlib.import_module("flexarm.precompile").compile_table(int(sys.argv[2]), int(sys.argv[3]),
                                                                    *sys.argv[4:5])
