"""The XDMF time series: inline XML and HDF5 read back alike, the .h5 found beside its .xdmf, the
automatic choice at HDF_ABOVE, and writes that are whole or leave the old files alone."""

import os
import shutil
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import meshio
import numpy as np
import pytest

from flexarm import fem
from flexarm.arm import ParameterError, Snapshots, cases
from flexarm.cli import main
from flexarm.fem import xdmf


@pytest.fixture(autouse=True)
def in_tmp_path(tmp_path, monkeypatch):
    """Every test runs in its tmp_path: a file written to the working directory is seen there."""
    monkeypatch.chdir(tmp_path)


@pytest.fixture(scope="module")
def snaps():
    """A short FEM run of case 3 (both planes): 11 snapshots of 5 nodes."""
    return fem.solve(replace(cases.get("case3"), t_end=1.0), n_elements=4, dt=2e-3, snapshots=0.1).snapshots


def series(k, n):
    """Snapshots of k times and n points, not from a run."""
    t, x = np.linspace(0, 1, k), np.linspace(0, 2, n)
    return Snapshots(t, x, np.outer(t, x ** 2), -np.outer(t, x), 0.5 * t, 0.2 * t)


def read(path):
    """points (n, 3), times (k,), and the point data as {name: (k, ...)} as meshio reads them."""
    with meshio.xdmf.TimeSeriesReader(str(path)) as reader:
        points, _ = reader.read_points_cells()
        steps = [reader.read_data(k) for k in range(reader.num_steps)]
    return points, np.array([t for t, _, _ in steps]), {name: np.array([d[name] for _, d, _ in steps])
                                                        for name in steps[0][1]}


def references(path):
    """The file names the .xdmf's HDF data items refer to."""
    return {item.text.strip().split(":")[0] for item in ET.parse(path).getroot().iter("DataItem")
            if item.get("Format") == "HDF"}


def test_xml_and_hdf_read_back_as_the_snapshots(snaps, tmp_path):
    back = {}
    for fmt in ("XML", "HDF"):
        path = xdmf.write_xdmf(snaps, tmp_path / f"{fmt}.xdmf", fmt)
        points, t, data = back[fmt] = read(path)
        assert np.array_equal(points, np.column_stack([snaps.x, 0 * snaps.x, 0 * snaps.x]))
        assert np.array_equal(t, snaps.t) and np.array_equal(data["v"], snaps.v) and np.array_equal(data["w"], snaps.w)
        # the deformed centreline is the arm-frame one (x, v, w) turned: the same length at every point
        local = np.stack([np.broadcast_to(snaps.x, snaps.v.shape), snaps.v, snaps.w], -1)
        assert np.allclose(np.linalg.norm(data["displacement"] + points, axis=-1), np.linalg.norm(local, axis=-1),
                           rtol=0, atol=1e-14)
        assert np.ptp(data["displacement"][:, -1, 0]) > 0.01      # and it moves: the rotation is in it
    assert np.array_equal(back["XML"][2]["displacement"], back["HDF"][2]["displacement"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["HDF.h5", "HDF.xdmf", "XML.xdmf"]
    assert references(tmp_path / "HDF.xdmf") == {"HDF.h5"} and references(tmp_path / "XML.xdmf") == set()


def test_the_xdmf_refers_to_its_h5_by_basename(snaps, tmp_path, monkeypatch):
    """meshio's own writer would put the .h5 in the working directory under the temporary's name."""
    (tmp_path / "here").mkdir(), (tmp_path / "out").mkdir(), (tmp_path / "moved").mkdir()
    monkeypatch.chdir(tmp_path / "here")
    xdmf.write_xdmf(snaps, tmp_path / "out" / "arm.xdmf", "HDF")
    assert os.listdir(tmp_path / "here") == [] and sorted(os.listdir(tmp_path / "out")) == ["arm.h5", "arm.xdmf"]
    assert references(tmp_path / "out" / "arm.xdmf") == {"arm.h5"}
    for name in ("arm.xdmf", "arm.h5"):
        shutil.move(tmp_path / "out" / name, tmp_path / "moved" / name)
    points, t, data = read(tmp_path / "moved" / "arm.xdmf")
    assert np.array_equal(t, snaps.t) and np.array_equal(data["w"], snaps.w)


def test_auto_picks_xml_for_a_small_series_and_hdf_past_the_threshold(tmp_path):
    n = 257
    k = xdmf.HDF_ABOVE // n                                 # k n <= HDF_ABOVE < (k + 1) n
    assert xdmf.chosen_format(series(k, n)) == "XML" and xdmf.chosen_format(series(k + 1, n)) == "HDF"
    xdmf.write_xdmf(series(11, n), tmp_path / "small.xdmf")
    xdmf.write_xdmf(large := series(k + 1, n), tmp_path / "large.xdmf")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["large.h5", "large.xdmf", "small.xdmf"]
    _, t, data = read(tmp_path / "large.xdmf")
    assert np.array_equal(t, large.t) and np.array_equal(data["v"], large.v)


def test_the_h5_is_renamed_into_place_before_the_xdmf(snaps, tmp_path, monkeypatch):
    renamed, replace_ = [], os.replace
    monkeypatch.setattr(os, "replace", lambda a, b: (renamed.append(os.path.basename(b)), replace_(a, b)))
    xdmf.write_xdmf(snaps, tmp_path / "arm.xdmf", "HDF")
    assert renamed == ["arm.h5", "arm.xdmf"]


@pytest.mark.parametrize("fmt", ["XML", "HDF"])
@pytest.mark.parametrize("error", [OSError("disk full"), KeyboardInterrupt()])
def test_a_failed_write_leaves_no_temporary_and_the_old_files(snaps, tmp_path, fmt, error):
    (tmp_path / "arm.xdmf").write_text("old xdmf")
    (tmp_path / "arm.h5").write_text("old h5")
    calls = []

    def fails(self, *args, **kwargs):                       # the third snapshot does not get written
        calls.append(1)
        if len(calls) == 3:
            raise error
        return meshio.xdmf.TimeSeriesWriter.write_data(self, *args, **kwargs)
    with pytest.MonkeyPatch.context() as m:
        m.setattr(xdmf._Writer, "write_data", fails)
        with pytest.raises(type(error)):
            xdmf.write_xdmf(snaps, tmp_path / "arm.xdmf", fmt)
    assert sorted(os.listdir(tmp_path)) == ["arm.h5", "arm.xdmf"]
    assert (tmp_path / "arm.xdmf").read_text() == "old xdmf" and (tmp_path / "arm.h5").read_text() == "old h5"


def test_a_failed_h5_rename_leaves_no_temporary(snaps, tmp_path, monkeypatch):
    def fails(a, b):
        raise OSError("rename failed")
    monkeypatch.setattr(os, "replace", fails)
    with pytest.raises(OSError):
        xdmf.write_xdmf(snaps, tmp_path / "arm.xdmf", "HDF")
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("kwargs, named", [
    (dict(path="a.xdmf", data_format="h5"), "data_format"),
    (dict(path="a.xdmf", data_format=None), "data_format"),
    (dict(path="a:b.xdmf", data_format="HDF"), "path"),
    (dict(path="a.h5", data_format="HDF"), "path"),
])
def test_bad_arguments_are_refused_before_any_file(snaps, tmp_path, kwargs, named):
    with pytest.raises(ParameterError) as e:
        xdmf.write_xdmf(snaps, **kwargs)
    assert e.value.name == named and os.listdir(tmp_path) == []


def test_the_threshold_is_stated_as_it_is(capsys):
    stated = f"past {xdmf.HDF_ABOVE:.0e}".replace("e+0", "e") + " snapshots x points"     # past 1e5 snapshots ...
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    docs = Path(__file__).resolve().parents[1] / "docs"
    for text in (capsys.readouterr().out, (docs / "usage.md").read_text(), (docs / "fem.md").read_text()):
        assert stated in " ".join(text.split())
