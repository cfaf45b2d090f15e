"""``--arm KEY=VALUE``: a property of the case's arm changed on the command line, checked as the
Arm checks it, refused in one line naming the flag and the key (exit 2), nothing written."""

from dataclasses import asdict

import numpy as np
import pytest

from flexarm.arm import Arm, ParameterError, cases
from flexarm.cli import main


@pytest.mark.parametrize("value, named", [
    ("hub_radius=-1", "--arm hub_radius = -1.0"),
    ("tip_inertia=1", "--arm tip_inertia = 1.0"),           # a rotary inertia with no tip mass
    ("extensible=yes", "--arm extensible = 'yes'"),
    ("viscous_damping=fast", "--arm viscous_damping = 'fast'"),
    ("payload=1", "--arm = 'payload=1'"),
    ("hub_radius", "--arm = 'hub_radius'"),
])
def test_a_bad_arm_property_is_refused_naming_the_flag_and_nothing_is_written(value, named, tmp_path, capsys):
    out = tmp_path / "case.toml"
    assert main(["export", "case5", "--arm", value, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and named in err
    assert not out.exists()


def test_an_exported_case_file_carries_the_changed_arm(tmp_path, capsys):
    out = tmp_path / "case.toml"
    assert main(["export", "case5", "--arm", "tip_mass=0.5", "--arm", "tip_inertia=0.002", "--arm", "extensible=true",
                 "--out", str(out)]) == 0
    case = cases.load(out)
    base = cases.get("case5")
    assert (case.arm.tip_mass, case.arm.tip_inertia, case.arm.extensible) == (0.5, 0.002, True)
    assert case.with_arm(tip_mass=0.0, tip_inertia=0.0, extensible=False).arm == base.arm
    assert not cases.registered(case)


def test_the_arm_flag_needs_a_case_in_stability(capsys):
    assert main(["stability", "--arm", "hub_radius=0.5"]) == 2
    assert "unset without a case" in capsys.readouterr().err


def test_an_arm_property_given_twice_is_refused(capsys):
    assert main(["run", "case5", "--arm", "hub_radius=0.1", "--arm", "hub_radius=0.2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--arm hub_radius" in err and "twice" in err


def test_a_changed_arm_says_so_in_the_description_the_export_carries(tmp_path, capsys):
    case = cases.get("case5").with_arm(hub_radius=0.5)
    assert case.description.endswith("(its arm changed: hub_radius = 0.5)")
    assert cases.get("case5").with_arm(hub_radius=0.0).description == cases.get("case5").description


def test_a_non_finite_arm_value_in_a_case_file_is_refused_with_its_range(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[arm]\nhub_radius = nan\n[[segment]]\nuntil = 1.0\n')
    with pytest.raises(ParameterError, match=r"arm\.hub_radius = nan.*>= 0 and <= 10000 \(m\)"):
        cases.load(path)


def test_a_numpy_bool_is_a_bool_for_extensible():
    arm = cases.get("case5").arm
    assert Arm(**{**asdict(arm), "extensible": np.True_}).extensible is True
