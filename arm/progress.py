"""The progress bar: tqdm's notebook widget where Jupyter's widgets (ipywidgets) are installed,
its text bar everywhere else. ``tqdm.auto`` alone picks the widget in any Jupyter kernel and,
without ipywidgets, warns on import (TqdmWarning) before falling back to text."""

import importlib.util

if importlib.util.find_spec("ipywidgets") is not None:
    from tqdm.auto import tqdm
else:
    from tqdm.std import tqdm

__all__ = ["tqdm"]
