"""The kernels compiled at install (flexarm.precompile): the table names kernels and
types that exist and holds every specialization that flexarm's runs call, and what the install's
step compiles (its bare packages, in a process of its own) is what a later process loads."""

import os
import subprocess
import sys
from pathlib import Path

import flexarm
from flexarm import precompile

SCRIPT = Path(__file__).with_name("kernel_signatures.py")
#: The folder that holds the installed package (the link tree of the editable install).
ROOT = Path(flexarm.__file__).parent.parent


def test_the_table_names_kernels_and_types_that_exist():
    kernels, rows = precompile.kernels(), precompile.parse(precompile.TABLE.read_text())
    assert len(rows) >= 20
    assert {key for key, _ in rows} <= set(kernels)
    assert {"flexarm.timestep.kernels:newmark_fixed", "flexarm.fem.kernels:lagged_newmark_fixed",
            "flexarm.modal.kernels:lagged_newmark"} <= {key for key, _ in rows}
    assert len(set(map(repr, rows))) == len(rows)


def test_the_table_holds_every_specialization_the_runs_call():
    done = subprocess.run([sys.executable, str(SCRIPT), "--check"], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout + done.stderr


#: The install's step as setup.py runs it, in an interpreter without scipy (the build environment has
#: numba and numpy alone): ``python -c STEP precompile.py ROOT SHARE SHARES TABLE``.
STEP = ("import runpy, sys; sys.modules['scipy'] = None; sys.argv = sys.argv[1:]; "
        "runpy.run_path(sys.argv[0], run_name='__main__')")


def _python(code, cache, *args, cwd=None):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_what_the_install_step_compiles_a_later_process_loads(tmp_path):
    table = tmp_path / "table.txt"
    table.write_text("\n".join(line for line in precompile.TABLE.read_text().splitlines()
                               if line.startswith("flexarm.timestep.kernels:_finite ")) + "\n")
    cache = tmp_path / "cache"
    check = f"from flexarm import precompile; print(precompile.missing({str(table)!r}))"
    assert _python(check, cache).stdout.split() == ["['flexarm.timestep.kernels:_finite']"]   # none yet
    cache = tmp_path / "cache2"
    # the setup script's call, from the folder above the tree and with its path relative to it
    step = _python(STEP, cache, ROOT / "flexarm" / "precompile.py", ROOT.name, 0, 1, table, cwd=ROOT.parent)
    assert step.returncode == 0, step.stderr
    loaded = _python(check, cache)
    assert loaded.returncode == 0, loaded.stderr
    assert loaded.stdout.split() == ["[]"]
