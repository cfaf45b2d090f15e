"""The install's one step beyond pyproject.toml: an editable install (the README's) compiles the
time loops into numba's on-disk cache before it ends, so that no run compiles
(src/flexarm/precompile.py says how; ``FLEXARM_COMPILE=0`` skips it). A wheel is built
as it is: its kernels are compiled where they are first called."""

import os
import subprocess
import sys
import time

from setuptools import setup
from setuptools.command.editable_wheel import editable_wheel

#: Processes compiling side by side.
SHARES = 2


class compiled_editable(editable_wheel):
    """setuptools' editable_wheel, then the kernels compiled in the strict mode's link tree (the
    paths that the installed flexarm imports from)."""

    def _select_strategy(self, *args, **kwargs):
        strategy = super()._select_strategy(*args, **kwargs)
        self._tree = getattr(strategy, "auxiliary_dir", None)   # the link tree (strict mode), else None
        return strategy

    def run(self):
        super().run()
        if os.environ.get("FLEXARM_COMPILE", "1") == "0":
            return
        tree = getattr(self, "_tree", None)
        script = tree and os.path.join(tree, "flexarm", "precompile.py")
        if not script or not os.path.isfile(script):
            print("flexarm: the kernels are compiled at their first call (no link tree to compile in)")
            return
        start = time.perf_counter()
        step = [sys.executable, script, os.path.abspath(tree)]
        failed = [w.wait() for w in [subprocess.Popen(step + [str(k), str(SHARES)]) for k in range(SHARES)]]
        elapsed = time.perf_counter() - start
        if any(failed):                     # the install stands: what was not compiled is at its first call
            print(f"flexarm: compiling the kernels failed after {elapsed:.0f} s; they are compiled at their first call")
        else:
            print(f"flexarm: the kernels compiled in {elapsed:.0f} s")


setup(cmdclass={"editable_wheel": compiled_editable})
