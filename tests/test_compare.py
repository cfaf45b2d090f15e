"""compare: error measures on hand-computed examples, the cache, sweeps (local, killed, Dask)."""

import math
import os
import signal
import sys
import threading
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np
import pytest

import flexarm
from flexarm.arm import RunSpec, cases
from flexarm.arm.response import Response
from flexarm.compare import cache as cache_mod, measures, planned, sweep
from flexarm.compare.cache import Cache

SMALL = [RunSpec("case5", "modal", n_modes=n, dt=0.01) for n in (2, 3)] + [RunSpec("case3", "fem", n_elements=2, dt=0.01)]


def same(a, b):
    return all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("t", "tip_v", "tip_w", "mass_v", "mass_w"))


# --- measures -------------------------------------------------------------------------------

def test_primary_measure_is_the_tip_vector_relative_to_its_peak():
    t = np.array([0.0, 1.0, 2.0])
    z = np.zeros(3)
    ref = Response(t, np.array([0.0, 3.0, 0.0]), np.array([0.0, 4.0, 0.0]), z, z)
    r = Response(t, np.array([0.0, 3.0, 1.0]), np.array([0.0, 4.0, 0.0]), z, z)
    e = measures.errors(r, ref)
    assert e["tip"] == pytest.approx(1 / 5) and e["tip_rms"] == pytest.approx(math.sqrt(1 / 3) / math.sqrt(25 / 3))
    assert e["v_abs"] == 1.0 and e["v_rel"] == pytest.approx(1 / 3) and e["w_abs"] == 0.0 and e["w_rel"] == 0.0


def test_a_tiny_component_does_not_blow_up_the_primary_measure():
    t = np.linspace(0, 1, 11)
    z = np.zeros(11)
    ref = Response(t, 1e-9 * np.sin(t), np.sin(t), z, z)
    r = Response(t, 2e-9 * np.sin(t), np.sin(t), z, z)
    e = measures.errors(r, ref)
    assert e["v_rel"] == pytest.approx(1.0) and e["tip"] < 2e-9


def test_different_grids_compare_at_the_coarser_times():
    fine, coarse = np.linspace(0, 2, 201), np.linspace(0, 2, 11)
    line = lambda t: Response(t, 3 * t, -t, 0 * t, 0 * t)      # linear: interpolation is exact
    assert measures.errors(line(coarse), line(fine))["tip"] < 1e-15
    assert measures.errors(line(fine), line(coarse))["tip"] < 1e-15
    t, a, b = measures.on_common_grid(line(fine), line(coarse))
    assert np.array_equal(t, coarse)


def test_free_vibration_starts_when_the_motion_stops():
    spec = RunSpec("case1", dt=0.5)
    t = np.arange(21) * 0.5
    v = np.where(t <= 5, 1.0, 0.1)           # large while moving, small after
    r = Response(t, v, 0 * t, 0 * t, 0 * t, params=spec)
    assert measures.rest_time(r) == 5.0
    assert measures.peaks(r)["free_v"] == 1.0     # t = 5 itself is the first free instant
    ref = Response(t, np.where(t <= 5, 1.0, 0.2), 0 * t, 0 * t, 0 * t, params=spec)
    assert measures.errors(r, ref, "free")["tip"] == pytest.approx(0.1 / 1.0)   # 0.1 at t >= 5.5 over peak 1 at t = 5


def test_orders_and_richardson_by_hand():
    assert np.allclose(measures.observed_orders([1, 0.5, 0.25], [1, 0.25, 0.0625]), [2, 2])
    value, error = measures.richardson(2.0, 1.25, 2, 2)          # 1 + h^2 at h = 1 and 0.5
    assert value == pytest.approx(1.0) and error == pytest.approx(-0.25)


# --- cache ----------------------------------------------------------------------------------

def test_cache_hit_returns_the_same_numbers_and_the_asked_spec(tmp_path):
    store = Cache(tmp_path)
    spec = SMALL[0]
    assert store.get(spec) is None
    computed = flexarm.run(spec)
    store.put(computed)
    again = RunSpec("case5", "modal", n_modes=2, dt=0.01)          # equal, not the same object
    hit = store.get(again)
    assert hit is not None and hit.params is again and same(hit, computed) and hit.wall_time == computed.wall_time
    assert store.get(replace(spec, dt=0.02)) is None
    assert not [p for p in tmp_path.rglob("*") if p.is_file() and p.name.startswith(".")]   # no temporary left


def test_a_case_file_is_cached_by_its_content(tmp_path):
    from pathlib import Path
    example = Path(__file__).parents[1] / "examples" / "custom_case.toml"
    spec = RunSpec(str(example), "modal", n_modes=2, dt=0.02)
    store = Cache(tmp_path)
    store.put(flexarm.run(spec))
    assert store.get(RunSpec(cases.load(example), "modal", n_modes=2, dt=0.02)) is not None
    changed = replace(spec.case, arm=replace(spec.case.arm, m=2 * spec.case.arm.m))
    assert store.get(replace(spec, case=changed)) is None


def test_a_code_change_misses_the_cache(tmp_path, monkeypatch):
    store = Cache(tmp_path)
    store.put(flexarm.run(SMALL[0]))
    assert store.get(SMALL[0]) is not None
    monkeypatch.setattr(cache_mod, "fingerprint", lambda: "0123456789abcdef")
    assert store.get(SMALL[0]) is None


def test_fingerprint_follows_the_solver_source(tmp_path, monkeypatch):
    before = cache_mod.fingerprint()
    cache_mod.fingerprint.cache_clear()
    import flexarm.modal
    fake = tmp_path / "modal"
    fake.mkdir()
    for p in ("__init__.py", "basis.py"):
        (fake / p).write_text("# changed\n")
    monkeypatch.setattr(flexarm.modal, "__path__", [str(fake)])
    try:
        assert cache_mod.fingerprint() != before
    finally:
        cache_mod.fingerprint.cache_clear()


def test_an_unreadable_entry_is_recomputed_and_replaced(tmp_path):
    store = Cache(tmp_path)
    path = store.put(flexarm.run(SMALL[0]))
    path.write_bytes(path.read_bytes()[:100])                        # truncated, as by a crash
    assert store.get(SMALL[0]) is None
    (r,) = sweep([SMALL[0]], cache=store, workers=1)
    assert store.get(SMALL[0]) is not None and same(r, flexarm.run(SMALL[0]))


def test_a_case_of_functions_is_computed_not_cached(tmp_path):
    yf = cases.get("yau-fung")
    own = replace(yf, name="my-path", t_end=0.2 * yf.t_end)          # not registered: written in full
    spec = RunSpec(own, dt=own.t_end / 50)
    assert cache_mod.spec_key(spec) is None
    store = Cache(tmp_path)
    (r,) = sweep([spec], cache=store, workers=1)
    assert store.stores == 0 and r.params is spec


# --- sweeps ---------------------------------------------------------------------------------

def test_sweep_gives_the_direct_runs_in_order_and_each_equal_spec_once(tmp_path):
    specs = SMALL + [SMALL[0]]
    store = Cache(tmp_path)
    out = sweep(specs, cache=store, workers=2)
    assert [r.params for r in out] == specs and all(r.params is s for r, s in zip(out, specs))
    assert store.stores == 3
    assert all(same(r, flexarm.run(s)) for r, s in zip(out, specs))
    store2 = Cache(tmp_path)
    assert all(same(a, b) for a, b in zip(sweep(specs, cache=store2, workers=2), out))
    assert store2.hits == 3 and store2.stores == 0             # each equal spec read once


def test_sweep_refuses_what_is_not_a_spec():
    with pytest.raises(flexarm.arm.ParameterError, match=r"specs\[1\]"):
        sweep([SMALL[0], "case3"], cache=False)


def test_planned_stops_only_the_sweeps_of_its_own_thread():
    """While planned() holds a study at its sweep in one thread, a sweep in another thread runs."""
    inside, release, planning = threading.Event(), threading.Event(), {}

    def study():
        inside.set()
        release.wait(60)
        sweep(SMALL[:1], cache=False, workers=1)

    thread = threading.Thread(target=lambda: planning.setdefault("specs", planned(study)))
    thread.start()
    try:
        assert inside.wait(60)
        done = sweep(SMALL[1:2], cache=False, workers=1, progress=False)
    finally:
        release.set()
        thread.join(60)
    assert done[0].params is SMALL[1] and len(done[0].t) > 1 and planning["specs"] == SMALL[:1]


def test_planned_inside_planned_still_stops_the_outer_studys_sweep():
    def study():
        assert planned(lambda: sweep(SMALL[:1], cache=False)) == SMALL[:1]
        sweep(SMALL[1:2], cache=False)

    assert planned(study) == SMALL[1:2]


def _die():
    os.kill(os.getpid(), signal.SIGKILL)


class KillsOnCase3(ProcessPoolExecutor):
    """A pool whose worker dies on the case3 run, as if the machine killed it."""

    def submit(self, fn, payload):
        if isinstance(payload, dict) and payload["case"] == "case3":
            return super().submit(_die)
        return super().submit(fn, payload)


def test_a_killed_worker_is_named_and_the_sweep_resumes(tmp_path):
    store = Cache(tmp_path)
    with KillsOnCase3(max_workers=1) as pool:
        with pytest.raises(RuntimeError, match="worker process died.*case3"):
            sweep(SMALL, executor=pool, cache=store)
    finished = store.stores
    assert finished <= 2
    resumed = Cache(tmp_path)
    out = sweep(SMALL, cache=resumed, workers=1)
    assert resumed.hits == finished and resumed.stores == len(SMALL) - finished
    assert all(same(r, flexarm.run(s)) for r, s in zip(out, SMALL))


def test_dask_cluster_gives_the_local_numbers_bit_for_bit():
    distributed = pytest.importorskip("distributed")
    specs = SMALL + [RunSpec("yau-fung", "fem", n_elements=4, dt=cases.get("yau-fung").t_end / 200)]
    local = sweep(specs, cache=False, workers=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = sweep(specs, executor=client.get_executor(), cache=False)
    assert all(same(a, b) and b.params is s for a, b, s in zip(local, remote, specs))


# --- the thresholds file, on every entry ----------------------------------------------------

from flexarm.compare import agreement as agreement_mod          # noqa: E402

RUN, ENTRIES = agreement_mod.thresholds()


@pytest.fixture(scope="module")
def agreement_table():
    """Every variant of the thresholds file, modal against FEM, computed once (2 processes)."""
    variants = [{k: e[k] for k in agreement_mod.KEYS} for e in ENTRIES]
    return agreement_mod.agreement(variants, cache=False, workers=2, progress=False)


def test_thresholds_cover_every_registered_variant():
    keys = {agreement_mod._key(e) for e in ENTRIES}
    assert keys == {agreement_mod._key(v) for v in agreement_mod.variants()} and len(keys) == len(ENTRIES)


@pytest.mark.parametrize("i", range(len(ENTRIES)),
                         ids=[f"{e['case']}{'' if e['ramp'] is None else '-ramp'}-{e['formulation']}-{e['moving']}-"
                              f"{e['start']}" for e in ENTRIES])
def test_modal_and_fem_agree_within_the_threshold(agreement_table, i):
    row = agreement_table.iloc[i]
    assert row["tip"] <= ENTRIES[i]["limit"], agreement_mod.check(agreement_table.iloc[[i]])


def test_a_threshold_file_is_refused_past_its_margin(tmp_path):
    path = tmp_path / "t.toml"
    path.write_text('[run]\ndt = 0.002\n[[agreement]]\ncase = "case5"\nformulation = "paper"\nmoving = "mass"\n'
                    'start = "straight"\nmeasured = 1e-4\nlimit = 3e-4\n')
    with pytest.raises(flexarm.arm.ParameterError, match=r"agreement\[0\].limit.*2 x measured"):
        agreement_mod.thresholds(path)


# --- the study commands ---------------------------------------------------------------------

from flexarm.cli import main                                       # noqa: E402

ONE = ["case5", "--formulation", "paper", "--moving", "mass", "--start", "straight", "--no-ramped"]


def test_compare_check_passes_and_fails_on_an_impossible_threshold(tmp_path, capsys):
    assert main(["compare", *ONE, "--check", "--no-cache", "--workers", "1"]) == 0
    assert "1 within their thresholds, 0 past them" in capsys.readouterr().out
    impossible = tmp_path / "impossible.toml"
    run = "\n".join(f"{k} = {v!r}".replace("'", '"') for k, v in RUN.items())
    impossible.write_text(f'[run]\n{run}\n[[agreement]]\ncase = "case5"\nformulation = "paper"\nmoving = "mass"\n'
                          'start = "straight"\nmeasured = 1e-12\nlimit = 1.5e-12\n')
    assert main(["compare", *ONE, "--check", "--thresholds", str(impossible), "--cache", str(tmp_path / "c")]) == 1
    assert "threshold exceeded: case5 paper mass straight" in capsys.readouterr().err


def test_converge_and_errata_write_their_table_and_plot(tmp_path):
    out, plot = tmp_path / "modes.csv", tmp_path / "modes.png"
    assert main(["converge", "case5", "--study", "modes", "--values", "1,2", "--reference", "3", "--dt", "0.01",
                 "--no-cache", "--workers", "1", "--out", str(out), "--plot", str(plot)]) == 0
    import pandas as pd
    df = pd.read_csv(out)
    assert list(df["n_modes"]) == [1, 2] and df["tip"].iloc[0] > df["tip"].iloc[1] > 0 and plot.stat().st_size > 0
    out = tmp_path / "errata.csv"
    assert main(["errata", "case5", "--start", "static", "--no-ramped", "--modes", "2", "--dt", "0.01",
                 "--no-cache", "--workers", "1", "--out", str(out), "--plot", str(tmp_path / "e.png")]) == 0
    df = pd.read_csv(out)
    assert len(df) == 14 and set(df["switch"]) == {"all", "E1", "E2", "E3", "E4", "E5", "E6"}
    e6 = df[(df["switch"] == "E6")]
    assert (e6["tip"] == 0).all()            # case5 has no rate step: E6 changes nothing


@pytest.mark.parametrize("argv, named", [
    (["compare", "case5", "--workers", "0"], "--workers"),
    (["compare", "case5", "--check", "--modes", "5"], "--modes"),
    (["compare", "case5", "--cache", "x", "--no-cache"], "--cache"),
    (["converge", "case5", "--study", "modes", "--values", "1,x"], "--values"),
    (["converge", "case5", "--study", "modes", "--values", "1,99"], "--values = 99"),
    (["converge", "case5", "--study", "dt", "--reference", "0"], "--reference"),
    (["converge", "case5", "--study", "mesh", "--modes", "3"], "--modes"),
    (["errata", "case5", "--modes", "0"], "--modes"),
])
def test_study_commands_refuse_bad_input_before_any_work(argv, named, capsys, tmp_path):
    assert main(argv + ["--cache", str(tmp_path)] if "--cache" not in argv and "--no-cache" not in argv
                else argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and named in err
    assert not any(tmp_path.iterdir())


# --- convergence, on the smooth case (no impulse: case 5 from its static sag) ----------------

from flexarm.compare import studies                                # noqa: E402

SMOOTH = cases.get("case5", start="static")


def test_fem_mesh_order_is_that_of_cubic_hermite_elements():
    df = studies.convergence(RunSpec(SMOOTH, "fem", dt=2e-3), "mesh", values=(4, 8, 16, 32), reference=64,
                             cache=False, workers=2, progress=False)
    # measured 2026-12-16: orders 3.87, 3.45, 3.44 (successive differences, N = 4..64); bound: 3 to 4.5
    assert df["order"].iloc[1:].between(3.0, 4.5).all(), df[["n_elements", "difference", "order"]]
    # halving dt leaves the finest error nearly unchanged: a spatial study at matched dt (measured 3.1 %)
    assert df.attrs["dt_sensitivity"] < studies.DT_SENSITIVITY


def test_modal_error_falls_with_every_mode_on_the_smooth_case():
    df = studies.convergence(RunSpec(SMOOTH, "modal", dt=2e-3), "modes", values=(1, 2, 3, 4, 5, 6, 8), reference=12,
                             cache=False, workers=2, progress=False, time_check=False)
    # measured 2026-12-16: 1.9e-2, 4.1e-3, 1.2e-3, 5.5e-4, 2.6e-4, 1.5e-4, 5.1e-5
    assert (np.diff(df["tip"]) < 0).all() and df["tip"].iloc[-1] < 1e-2 * df["tip"].iloc[0]


@pytest.mark.parametrize("workers", [1, 2])
def test_a_run_that_fails_in_a_sweep_is_named(tmp_path, workers):
    bad = RunSpec("case5", "modal", n_modes=8, dt=0.01, integrator="central-difference")   # past its limit
    store = Cache(tmp_path)
    with pytest.raises(flexarm.arm.ParameterError, match="dt") as info:
        sweep([SMALL[0], bad], cache=store, workers=workers)
    if sys.version_info >= (3, 11):                       # exception notes are 3.11's
        assert any("case5" in note and "central-difference" in note for note in info.value.__notes__)


@pytest.mark.parametrize("text", [None, "[run\n", "\xff"])
def test_an_unreadable_thresholds_file_is_refused(tmp_path, capsys, text):
    path = tmp_path / "t.toml"
    if text is not None:
        path.write_bytes(text.encode("latin-1"))
    assert main(["compare", "case5", "--check", "--thresholds", str(path), "--no-cache"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "thresholds file" in err and "t.toml" in err


def test_the_numbers_do_not_depend_on_the_number_of_workers():
    specs = [RunSpec("case3", "fem", n_elements=8, dt=0.01), RunSpec("case3", "modal", n_modes=6, dt=0.01)]
    one, two = sweep(specs, cache=False, workers=1), sweep(specs, cache=False, workers=2)
    assert all(same(a, b) for a, b in zip(one, two))
