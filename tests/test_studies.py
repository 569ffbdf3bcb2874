"""Studies on the engine, in process and on a Dask cluster, stored in Zarr (issue 18)."""

from __future__ import annotations

import numpy as np
import pytest

import tethermodel as tm
from tethermodel.engine import run_batch, steps_per_orbit
from tethermodel.studies import OUTPUTS

GRID = {"eps_m": [0.3, 0.6], "eps_L": [0.02, 0.05], "e": [0.0, 0.006],
        "probe_altitude": [130e3, 140e3]}
ORBITS = 12


@pytest.fixture(scope="module")
def local():
    return tm.study(GRID, ORBITS, states=True)


def test_a_4d_study_equals_its_cases_run_one_by_one(local):
    """Each case built here from the Mission and run alone through the engine gives the
    study's bits."""
    for h in GRID["probe_altitude"]:
        cases = [(a, b, c) for a in GRID["eps_m"] for b in GRID["eps_L"] for c in GRID["e"]]
        missions = {k: tm.Mission(eps_m=k[0], eps_L=k[1], e=k[2]).with_probe_altitude(h)
                    for k in cases}
        for k, m in missions.items():
            res, _ = run_batch([m.params()], ORBITS, drags=[m.drag()], history_every=1,
                               nsteps=steps_per_orbit(m.params(), "tidal"))
            at = local.sel(eps_m=k[0], eps_L=k[1], e=k[2], probe_altitude=h)
            assert float(at.peak1) == res.amax[0, 0] * (180 / np.pi)
            assert float(at.peak2) == res.amax[0, 1] * (180 / np.pi)
            assert float(at.lyapunov) == res.lyapunov[0]
            assert np.array_equal(at.states.values, res.states[0])


def test_the_dataset_carries_units_and_the_spec(local):
    assert local.peak1.dims == tuple(GRID)
    assert local.probe_altitude.attrs["units"] == "m" and local.peak1.attrs["units"] == "deg"
    assert local.tension1_max.attrs["units"] == "N"
    assert set(OUTPUTS) <= set(local.data_vars) and "states" in local
    assert '"orbits": 12' in local.attrs["spec"]
    # tensions of the consistent model hang near their steady values on these orbits
    assert float(local.tension1_min.min()) > 0 and not local.slack.any()


def test_a_monte_carlo_study_is_reproducible_from_its_seed():
    """A sample's draws depend on the seed and its index only: the same seed gives the same
    study, another seed another one, and sample 3 alone equals sample 3 among six."""
    six = tm.study({"sample": range(6)}, 6, seed=11)
    again = tm.study({"sample": range(6)}, 6, seed=11)
    other = tm.study({"sample": range(6)}, 6, seed=12)
    alone = tm.study({"sample": [3]}, 6, seed=11)
    assert six.identical(again)
    assert not np.array_equal(six.peak1.values, other.peak1.values)
    assert float(alone.peak1[0]) == float(six.peak1.sel(sample=3))


def test_an_interrupted_study_resumes_computing_only_its_missing_chunks(tmp_path):
    """A stored study whose last chunks never finished (their done flags unset) computes
    those chunks only, and ends with the uninterrupted study's results; a store of another
    study is refused."""
    import zarr

    grid = {"eps_m": np.linspace(0.2, 1.0, 12), "e": np.linspace(0, 0.01, 12)}
    full = tm.study(grid, 30)
    store = tmp_path / "s.zarr"
    calls = []
    tm.study(grid, 30, store=store, chunk=40, progress=lambda done, n: calls.append((done, n)))
    chunks = calls[-1][1]
    assert chunks == 4  # 144 cases, 40 a chunk
    group = zarr.open_group(str(store), mode="a")
    group["done"][chunks - 1] = False  # as if killed before the last chunk was written
    group["peak1"][-1] = np.nan
    calls.clear()
    resumed = tm.study(grid, 30, store=store, chunk=40,
                       progress=lambda done, n: calls.append((done, n)))
    assert calls[0] == (chunks - 1, chunks) and len(calls) == 2  # one chunk computed
    assert resumed.identical(full.assign_attrs(resumed.attrs))
    with pytest.raises(ValueError, match="holds another study"):
        tm.study(grid, 31, store=store, chunk=40)


@pytest.mark.parametrize("grid, name", [
    ({"eps_q": [1]}, "grid parameter"), ({"eps_m": []}, "eps_m"), ({"e": [0.1, 0.1]}, "repeats"),
    ({"sample": [0.5]}, "sample"), ({"eps_m": [float("nan")]}, "eps_m"),
    ({"eps_m": [5e6]}, "eps_m"), ({}, "grid"),
])
def test_bad_grids_are_refused_naming_the_parameter(grid, name):
    with pytest.raises((ValueError, TypeError), match=name):
        tm.study(grid, 5)


@pytest.mark.slow
def test_a_cluster_study_is_the_local_one_bit_for_bit_even_when_a_worker_dies(local):
    """On a LocalCluster of two worker processes the study gives the in-process bits; a
    worker killed while the chunks run is restarted by its nanny, Dask reruns its tasks,
    and the result is still the same; the dashboard's offloaded views too."""
    import os
    import signal

    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        on_cluster = tm.study(GRID, ORBITS, states=True, client=client)
        assert on_cluster.identical(local)
        killed = []

        pids = client.run(os.getpid)  # worker address -> its process

        def kill_one(done, n):
            if done == 1 and not killed:  # after the first chunk: kill a worker's process
                victim = sorted(pids)[0]
                killed.append(victim)
                os.kill(pids[victim], signal.SIGKILL)

        grid = {"eps_m": np.linspace(0.2, 1.0, 16), "e": np.linspace(0, 0.01, 12)}
        again = tm.study(grid, 30, client=client, chunk=16, progress=kill_one)
        assert killed and again.identical(tm.study(grid, 30))
        _dashboard_offload_is_local(client)


def _dashboard_offload_is_local(client):
    """tether-dashboard --scheduler: Fig. 1's and the map's data computed on the cluster
    are the local data, bit for bit; so is the lumped run, which a worker continues from
    its beginning shipped to it (lumped.resume)."""
    from app import compute
    from app.inputs import DEFAULT

    inputs = DEFAULT.replace(eps_m=0.71, e=0.013, strobe_orbits=15)  # in no cache yet
    key = inputs.only(*compute.MAP).replace(models=(inputs.model,))
    n = compute.MAP_LEVELS[compute.MEDIUM]
    chain = inputs.replace(orbits=2, beads=2).only(*compute.HISTORY, *compute.TETHER)
    compute.Cluster.client = client
    try:  # (in parts: 50 e in 0.5 x 15 / 2000 of their work each, 16 eps_m in 4)
        remote_fig1 = compute.bifurcation(inputs, level=compute.MEDIUM)
        remote_map = compute._parameter_map.__wrapped__(key, n, n, compute.MAP_ORBITS)
        remote_run = compute._lumped.__wrapped__(chain, None)
    finally:
        compute.Cluster.client = None
    local_run = compute._lumped_computed(chain, 2)  # (in one)
    for name in ("alpha1", "alpha2", "beta1", "tension", "positions"):
        assert np.array_equal(getattr(remote_run, name), getattr(local_run, name)), name
    # locally, each as one batch
    es = tuple(remote_fig1[False][0])
    fig1_key = inputs.only(*compute.BIFURCATION).replace(e=0.0, models=(inputs.model,))
    for drag in (False, True):
        local_fig1 = compute._bifurcation_computed(fig1_key.replace(strobe_orbits=15), es,
                                                   True, drag)
        for a, b in zip(remote_fig1[drag][1:], local_fig1, strict=True):
            assert np.array_equal(a, b, equal_nan=True)
    xs, ys = (tuple(np.linspace(*ends, n)) for ends in (compute.MAP_EPS_M, compute.MAP_EPS_L))
    local_map = compute._parameter_map_computed(key, xs, ys, compute.MAP_ORBITS)
    for a, b in zip(remote_map[2:], local_map, strict=True):
        assert np.array_equal(a, b, equal_nan=True)


def test_the_study_view_maps_a_stored_study_and_opens_a_clicked_case(tmp_path):
    """tether-dashboard --studies DIR: the view lists the stores there, maps the chosen
    result over two dimensions at the other dimensions' chosen values (the stored numbers),
    and a click on a cell shows that case's time history, whose peak is the study's to the
    history's sampling (100 points per orbit: within 1%)."""
    from types import SimpleNamespace

    from bokeh.models import ColumnDataSource

    from app import studyview

    grid = {"eps_m": [0.3, 0.6, 0.9], "e": [0.0, 0.005, 0.01], "probe_altitude": [130e3, 140e3]}
    stored = tm.study(grid, 10, store=tmp_path / "a.zarr")
    (tmp_path / "not-a-study").mkdir()
    studyview.Studies.directory = tmp_path
    try:
        view = studyview.StudyView()
        assert view.param.store.objects == ["a.zarr"]
        assert (view.x, view.y) == ("eps_m", "e")
        view._move("probe_altitude", 1)
        fig = view._map.object
        source = next(m for m in fig.select(type=ColumnDataSource) if "left" in m.data)
        z = next(v for k, v in source.data.items() if k.startswith("peak2"))
        expected = stored.peak2.isel(probe_altitude=1).transpose("e", "eps_m").values
        assert np.array_equal(np.asarray(z), expected.T.flatten())
        view._tapped(SimpleNamespace(x=0.61, y=0.0049))  # nearest: eps_m 0.6, e 0.005
        label = view._history.objects[0].object.text
        assert "eps_m = 0.6" in label and "e = 0.005" in label and "140000 m" in label
        curve = next(m for m in view._history.objects[2].object.select(type=ColumnDataSource))
        peak = np.max(np.abs(curve.data["alpha2"]))  # (the column; its axis label has the unit)
        study_peak = float(stored.peak2.sel(eps_m=0.6, e=0.005, probe_altitude=140e3))
        assert peak == pytest.approx(study_peak, rel=0.01)
    finally:
        studyview.Studies.directory = None


def test_a_store_that_is_not_a_study_is_named_not_raised(tmp_path):
    """A store whose spec is not a study's (edited, truncated, another tool's) is listed
    and refused with a message in the view; the view, and the page, go on."""
    import zarr

    from app import studyview

    tm.study({"eps_m": [0.3, 0.6], "e": [0.0, 0.01]}, 3, store=tmp_path / "good.zarr")
    bad = zarr.open_group(str(tmp_path / "bad.zarr"), mode="w")
    bad.attrs["spec"] = '{"grid": [["eps_m", [1]]], "mission": {"atmosphere": {"kind": "x"}}}'
    studyview.Studies.directory = tmp_path
    try:
        view = studyview.StudyView(store="bad.zarr")
        assert "Could not open this study" in view._text.object.text
        assert view._map.object is None
        view.store = "good.zarr"
        assert view._map.object is not None and view._text.object.text == ""
    finally:
        studyview.Studies.directory = None


def test_a_lumped_study_equals_its_cases_run_one_by_one():
    """model="lumped": each case is tethermodel.lumped.simulate of the case's mission (the
    sample's drag factors on its drag coefficients, its release as a rigid start); the
    lumped model has no chaos indicator."""
    from tethermodel import lumped
    from tethermodel.studies import _spec, lumped_mission

    grid = {"eps_m": [0.5, 1.0], "sample": [0, 1]}
    ds = tm.study(grid, 1, model="lumped", states=True)
    spec = _spec(grid, 1, "lumped", True, None, 0, None, True)
    for flat in range(spec.cases):
        m, y0, f = spec.case(flat)
        r = lumped.simulate(lumped_mission(m, f), 1, start="rigid", y0=tuple(y0))
        i, j = np.unravel_index(flat, spec.shape)
        at = ds.isel(eps_m=i, sample=j)
        assert float(at.peak2) == np.max(np.abs(r.alpha2)) * (180 / np.pi)
        assert float(at.tension1_min) == r.tension1.min()
        assert np.array_equal(at.states.values[-1], [r.alpha1[-1], r.alpha2[-1],
                                                       r.dalpha1[-1], r.dalpha2[-1]])
        assert np.isnan(float(at.lyapunov)) and not bool(at.chaotic)
