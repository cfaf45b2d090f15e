"""A case is what it defines, never what it is called: a user's file named like a registered case
runs as itself, and `compare` and `errata` take case files as their help says."""

import math
import warnings

import numpy as np
import pytest

from flexarm.arm import cases
from flexarm.cli import main
from flexarm.compare import agreement, errata

CASE5 = f"""
t_end = 12.0
[[segment]]
until = 4.0
s_accel = {1 / 8!r}
alpha_accel = {math.pi / 16!r}
theta_accel = {math.pi / 48!r}
[[segment]]
until = 8.0
s_accel = {-1 / 8!r}
alpha_accel = {-math.pi / 16!r}
theta_accel = {-math.pi / 48!r}
[[segment]]
until = 12.0
s_rate = 0.0
alpha_rate = 0.0
theta_rate = 0.0
"""
RUN = dict(n_modes=2, n_elements=2, dt=0.02, integrator="newmark")
ONE = dict(formulations=("consistent",), movings=("mass",), starts=("straight",), ramps=(None,))


def _file(tmp_path, name, arm=""):
    path = tmp_path / f"{name}.toml"
    path.write_text(f'name = "{name}"\n' + CASE5 + (f"[arm]\n{arm}\n" if arm else ""))
    return path


def test_a_file_with_the_registered_content_is_the_registered_case(tmp_path):
    case = cases.get(str(_file(tmp_path, "case5")))
    assert cases.registered(case) and cases.registered(cases.get("case5"))
    (v,) = agreement.variants([str(_file(tmp_path, "case5"))], **ONE)
    assert v["case"] == "case5" and "definition" not in v          # its thresholds apply


def test_a_file_named_like_a_registered_case_runs_as_itself(tmp_path):
    path = _file(tmp_path, "case5", arm="m = 0.25")
    assert not cases.registered(cases.get(str(path)))
    with pytest.warns(agreement.UserCaseWarning, match="not the registered case5"):
        own = agreement.agreement(agreement.variants([str(path)], **ONE), run=RUN, cache=False, workers=1,
                                  progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error", agreement.UserCaseWarning)
        registered = agreement.agreement(agreement.variants(["case5"], **ONE), run=RUN, cache=False, workers=1,
                                         progress=False)
    assert own["case"].item() == "case5 (user case)" and registered["case"].item() == "case5"
    assert own["ok"].item() is None and math.isnan(own["limit"].item())      # no registered threshold
    assert registered["ok"].item() is not None                              # case5's own one does apply
    assert not np.isclose(own["modal_peak_w"].item(), registered["modal_peak_w"].item(), rtol=1e-3)


def test_errata_runs_a_file_named_like_a_registered_case_as_itself(tmp_path):
    path = _file(tmp_path, "case5", arm="m = 0.25")
    small = dict(solver="modal", n_modes=2, dt=0.02, integrator="newmark")
    with pytest.warns(agreement.UserCaseWarning):
        own = errata.impact([str(path)], starts=("straight",), run=small, cache=False, workers=1, progress=False)
    registered = errata.impact(["case5"], starts=("straight",), run=small, cache=False, workers=1, progress=False)
    assert set(own["case"]) == {"case5 (user case)"}
    assert not np.allclose(own["peak_tip"], registered["peak_tip"], rtol=1e-3)


@pytest.mark.parametrize("verb, flags", [
    ("compare", ["--formulation", "consistent", "--moving", "mass", "--start", "straight", "--modes", "2",
                 "--elements", "2", "--dt", "0.02"]),
    ("errata", ["--start", "straight", "--modes", "2", "--dt", "0.02"]),
])
def test_compare_and_errata_take_a_case_file(tmp_path, capsys, verb, flags):
    path = _file(tmp_path, "lift", arm="m = 0.25")
    assert main([verb, str(path), *flags, "--no-cache", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "lift" in out and "case5" not in out
