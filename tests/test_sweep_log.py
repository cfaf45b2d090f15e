"""Where stderr is not a terminal (a CI log, a file), a sweep asked for progress says what it does
in lines, not in a progress bar's carriage returns; asked for none, it says nothing."""

import importlib

from flexarm.arm import RunSpec
from flexarm.compare import sweep
from flexarm.compare.cache import Cache

SPECS = [RunSpec("case5", "modal", n_modes=n, dt=0.02) for n in (1, 2, 3)]
sweep_mod = importlib.import_module("flexarm.compare.sweep")


def test_a_sweep_logs_its_start_its_progress_and_its_end(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(sweep_mod, "LOG_EVERY", 0.0)
    sweep(SPECS, cache=Cache(tmp_path), workers=1, progress=True, desc="agreement")
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "flexarm: agreement: 3 runs"
    assert [line.rsplit(",", 1)[0] for line in lines[1:3]] == ["flexarm: agreement: 1/3 runs done",
                                                                "flexarm: agreement: 2/3 runs done"]
    assert lines[-1].startswith("flexarm: agreement: 3/3 runs done in ") and len(lines) == 4
    sweep(SPECS, cache=Cache(tmp_path), workers=1, progress=True, desc="agreement")
    assert capsys.readouterr().err.splitlines()[0] == "flexarm: agreement: 3 runs, 3 from the cache"


def test_no_lines_unless_asked(capsys):
    for progress in (None, False):
        sweep(SPECS[:1], cache=False, workers=1, progress=progress)
    assert capsys.readouterr().err == ""
