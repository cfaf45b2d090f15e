"""The run cache never costs a result: a broken entry is recomputed, an unwritable cache is refused
before any work, and a write that fails during a sweep keeps the sweep's results."""

import errno
import importlib
import re
import warnings
import zipfile

import numpy as np
import pytest

from flexarm.arm import ParameterError, RunSpec
from flexarm.cli import main
from flexarm.compare import sweep
from flexarm.compare.cache import Cache, read_entry
from flexarm.compare.sweep import CacheWarning

sweep_mod = importlib.import_module("flexarm.compare.sweep")     # the module; flexarm.compare.sweep is its function

SPEC = RunSpec("case5", "modal", n_modes=2, dt=0.01)


def _counting(monkeypatch):
    """Count the runs computed in this process (a sweep of workers=1 computes inline)."""
    calls = []
    compute = sweep_mod._compute
    monkeypatch.setattr(sweep_mod, "_compute", lambda payload: calls.append(payload) or compute(payload))
    return calls


@pytest.mark.parametrize("content", [b"", b"PK\x03\x04 truncated", b"not an npz at all"])
def test_a_broken_entry_is_recomputed_and_replaced(tmp_path, content):
    store = Cache(tmp_path)
    (first,) = sweep([SPEC], cache=store, workers=1, progress=False)
    store.path(SPEC).write_bytes(content)
    (again,) = sweep([SPEC], cache=Cache(tmp_path), workers=1, progress=False)
    np.testing.assert_array_equal(again.tip_w, first.tip_w)
    assert Cache(tmp_path).get(SPEC) is not None            # replaced by a whole entry


def test_an_entry_reads_back_as_numpy_reads_it(tmp_path):
    store = Cache(tmp_path)
    (run,) = sweep([SPEC], cache=store, workers=1, progress=False)
    with np.load(store.path(SPEC), allow_pickle=False) as data:
        expected = {name: data[name] for name in data.files}
    got = read_entry(store.path(SPEC))
    assert sorted(got) == sorted(expected) and {"spec", "t", "tip_w", "wall_time"} <= set(got)
    for name, array in expected.items():
        assert got[name].dtype == array.dtype and got[name].shape == array.shape
        np.testing.assert_array_equal(got[name], array)
    np.testing.assert_array_equal(store.get(SPEC).tip_w, run.tip_w)


def _corrupt_last_number(path):
    """Flip bits of the last number of the member tip_w."""
    with zipfile.ZipFile(path) as z:
        info = z.getinfo("tip_w.npy")
    data = bytearray(path.read_bytes())
    at = info.header_offset + 30 + int.from_bytes(data[info.header_offset + 26:info.header_offset + 28], "little") \
        + int.from_bytes(data[info.header_offset + 28:info.header_offset + 30], "little") + info.file_size - 1
    data[at] ^= 0x55
    path.write_bytes(bytes(data))


def _unknown_dtype(path):
    path.write_bytes(path.read_bytes().replace(b"'<f8'", b"'<f9'", 1))


def _other_shape(path):
    """The first member of numbers claims another length (its first digit changed)."""
    data = path.read_bytes()
    at = re.search(rb"'shape': \(\d", data).end() - 1
    path.write_bytes(data[:at] + (b"8" if data[at:at + 1] == b"9" else b"9") + data[at + 1:])


@pytest.mark.parametrize("damage", [_corrupt_last_number, _unknown_dtype, _other_shape,
                                    lambda path: np.savez_compressed(path, **read_entry(path))])
def test_a_damaged_or_compressed_entry_is_not_read(tmp_path, damage):
    """A flipped bit in an entry's numbers fails its CRC, a header of an unknown type or of a shape
    other than its member's is refused before anything is allocated, and a compressed file (not
    what the cache writes) is not read as one: each is recomputed."""
    store = Cache(tmp_path)
    sweep([SPEC], cache=store, workers=1, progress=False)
    path = store.path(SPEC)
    damage(path)
    if damage is _corrupt_last_number:
        with pytest.raises(Exception, match="CRC"):
            with np.load(path, allow_pickle=False) as data:     # numpy's reader refuses it too
                [data[name] for name in data.files]
    assert Cache(tmp_path).get(SPEC) is None


def test_an_unwritable_cache_is_refused_before_any_work(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("")                                  # a folder cannot be made under a file, even by root
    calls = _counting(monkeypatch)
    with pytest.raises(ParameterError, match="no cache") as e:
        sweep([SPEC], cache=Cache(blocker / "cache"), workers=1, progress=False)
    assert e.value.name == "cache" and str(blocker / "cache") in str(e.value)
    assert calls == []


def test_an_unwritable_cache_that_holds_every_run_still_serves_them(tmp_path, monkeypatch):
    (first,) = sweep([SPEC], cache=Cache(tmp_path), workers=1, progress=False)
    monkeypatch.setattr(Cache, "check_writable", lambda self, names: pytest.fail("checked with nothing to compute"))
    (again,) = sweep([SPEC], cache=Cache(tmp_path), workers=1, progress=False)
    np.testing.assert_array_equal(again.tip_w, first.tip_w)


def test_a_failed_write_keeps_every_result_and_names_the_file(tmp_path, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(np, "savez", full)
    specs = [SPEC, RunSpec("case5", "modal", n_modes=3, dt=0.01)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = sweep(specs, cache=Cache(tmp_path), workers=1, progress=False)
    assert [r.params for r in out] == specs and all(np.isfinite(r.tip_w).all() for r in out)
    messages = [str(w.message) for w in caught if issubclass(w.category, CacheWarning)]
    assert len(messages) == 1                               # once, not once a run
    assert str(Cache(tmp_path).path(SPEC)) in messages[0] and "No space left" in messages[0]
    assert "--no-cache" in messages[0]
    assert not list(tmp_path.rglob("*.npz"))                # nothing half-written


def test_the_command_line_refuses_an_unwritable_cache_in_one_line(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    code = main(["converge", "case5", "--study", "modes", "--values", "1,2", "--dt", "0.01",
                 "--workers", "1", "--cache", str(blocker)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--cache" in err and "--no-cache" in err


def test_a_studys_numbers_are_kept_beside_the_runs_and_read_back_the_same(tmp_path):
    """Cache.keep stores numbers (nested tuples of floats) as JSON beside the spec's entry and
    Cache.recalled returns them bit for bit, tuples again; a damaged entry, or one of another
    spec, is none."""
    store, value = Cache(tmp_path), (0.2 / 3.0, (1.0 / 3.0, float("nan")))
    assert store.recalled("probe", SPEC) is None
    store.keep("probe", SPEC, value)
    again = Cache(tmp_path).recalled("probe", SPEC)
    assert again[0] == value[0] and again[1][0] == value[1][0] and np.isnan(again[1][1])
    assert type(again) is tuple and type(again[1]) is tuple
    assert store.recalled("other", SPEC) is None and store.recalled("probe", RunSpec("case5", "modal", dt=0.01)) is None
    (entry,) = tmp_path.rglob("*.probe-*.json")
    assert entry.name.startswith(store.path(SPEC).stem + ".") and entry.parent == store.path(SPEC).parent
    entry.write_text(entry.read_text().replace('"n_modes": 2', '"n_modes": 3'))     # of another spec
    assert store.recalled("probe", SPEC) is None
    entry.write_text("{ not json")
    assert store.recalled("probe", SPEC) is None
    store.keep("probe", SPEC, value)
    assert store.recalled("probe", SPEC)[0] == value[0]


def test_the_residual_study_reads_its_final_pose_from_the_cache(tmp_path, monkeypatch):
    """The residual study's lowest frequency and sag of the final pose are computed by the first
    study, read from the run cache by a later one (in a new process: no memo of this one)."""
    from flexarm.compare import residual
    kw = dict(profiles="cycloidal", durations=2.0, solvers=("modal",), dt=0.01,
              resolution={"modal": 2}, workers=1, progress=False)
    first = residual.residual("case5", cache=Cache(tmp_path), **kw)
    residual._final_state.cache_clear()
    monkeypatch.setattr(residual, "lowest_frequency", lambda spec: pytest.fail("computed again"))
    again = residual.residual("case5", cache=Cache(tmp_path), **kw)
    assert again.attrs["equilibrium"] == first.attrs["equilibrium"]
    assert again["f1"].tolist() == first["f1"].tolist()
    residual._final_state.cache_clear()
    with pytest.raises(pytest.fail.Exception, match="computed again"):
        residual.residual("case5", cache=False, **kw)


def test_the_measures_of_cached_runs_are_kept_while_a_report_computes_and_read_back(tmp_path, monkeypatch):
    """Inside ``remembering()``, errors and peaks of runs read from (or stored in) a cache are
    kept beside the first run's entry and read back, the same numbers, without being derived
    again; of runs made anew (other arrays, the same specs) or outside ``remembering()`` they
    are derived every time and nothing is kept."""
    from dataclasses import replace

    from flexarm.compare import measures
    from flexarm.compare.cache import remembering
    other = RunSpec("case5", "modal", n_modes=3, dt=0.01)
    a, b = sweep([SPEC, other], cache=Cache(tmp_path), workers=1, progress=False)     # stored: entries
    want = measures.errors(a, b), measures.errors(a, b, "free"), measures.peaks(a)
    assert not list(tmp_path.rglob("*.json"))                                          # none kept outside
    with remembering():
        kept = measures.errors(a, b), measures.errors(a, b, "free"), measures.peaks(a)
        assert kept == want
        assert len(list(tmp_path.rglob(f"{Cache(tmp_path).path(SPEC).stem}.*.json"))) == 3
        ra, rb = (Cache(tmp_path).get(s) for s in (SPEC, other))                        # read: entries too
        monkeypatch.setattr(measures, "_errors", lambda *args: pytest.fail("derived again"))
        monkeypatch.setattr(measures, "_peaks", lambda *args: pytest.fail("derived again"))
        again = measures.errors(ra, rb), measures.errors(ra, rb, "free"), measures.peaks(ra)
        assert again == want and all(type(x) is float for d in again for x in d.values())
        shifted = replace(ra, tip_w=ra.tip_w + 1e-3)                                  # the same spec, other arrays
        with pytest.raises(pytest.fail.Exception, match="derived again"):
            measures.errors(shifted, rb)
        with pytest.raises(pytest.fail.Exception, match="derived again"):
            measures.peaks(shifted)
    with pytest.raises(pytest.fail.Exception, match="derived again"):
        measures.errors(ra, rb)                                                        # outside: derived


def test_a_sweep_hands_out_its_cached_runs_as_entries_under_equal_specs(tmp_path):
    """A sweep hands a run asked for twice, by equal specs, out under each spec: the second, made
    anew for its spec, is the cache's entry still (``carried``), computed or read."""
    from flexarm.compare import cache as cache_mod
    equal = RunSpec("case5", "modal", n_modes=2, dt=0.01)
    for _ in range(2):                                          # computed and stored, then read
        first, second = sweep([SPEC, equal], cache=Cache(tmp_path), workers=1, progress=False)
        assert first.params is SPEC and second.params is equal and second is not first
        assert getattr(first, cache_mod._ENTRY).root == getattr(second, cache_mod._ENTRY).root == tmp_path
    (alone,) = sweep([SPEC], cache=False, workers=1, progress=False)
    assert getattr(alone, cache_mod._ENTRY, None) is None
