"""A plain Jupyter kernel (no ipywidgets) imports flexarm and sweeps without a word on stderr."""

import importlib.util

import nbclient
import nbformat
import pytest

from flexarm.arm import progress

CELL = """import warnings
warnings.simplefilter("default")
from flexarm.compare import sweep
from flexarm.arm import RunSpec
import flexarm.multibody.solver
r = sweep([RunSpec("case5", "modal", n_modes=1, dt=0.02)], cache=False, workers=1)"""


@pytest.mark.skipif(importlib.util.find_spec("ipywidgets") is not None, reason="ipywidgets is installed here")
def test_a_plain_kernel_gets_the_text_bar_and_no_warning():
    from tqdm.std import tqdm
    assert progress.tqdm is tqdm
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(CELL)])
    nbclient.NotebookClient(nb, kernel_name="python3", timeout=300).execute()
    stderr = [o.text for o in nb.cells[0].outputs if o.output_type == "stream" and o.name == "stderr"]
    assert stderr == []
