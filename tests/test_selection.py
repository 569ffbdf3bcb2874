"""Design selection (issue 29): requirements -> feasible region, boundary, Pareto front and
a recommended design, each piece against an independent method or a closed form."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import tethermodel as tm
from app.cli import main
from tethermodel import engine, selection
from tethermodel.eom import tensions_along

DEG = 180 / math.pi
SPACE = {"eps_m": (0.3, 1.5, 4), "eps_L": (0.02, 0.12, 4), "probe_altitude": (115e3, 140e3, 3)}
ORBITS = 20
REQ = {"target_altitude": 130e3, "min_separation": 1.5e3, "max_pitch_deg": 12.0,
       "e_max": 0.005}


@pytest.fixture(scope="module")
def search():
    return tm.design(space=SPACE, orbits=ORBITS, verify=True, **REQ)


def test_batched_equilibria_equal_scipy_roots():
    """The batched Newton solve on the engine's stages finds steady_pitch's roots (scipy's
    hybr on eom's equations) to 1e-10 rad: both solve the same equations to 1e-13."""
    rng = np.random.default_rng(5)
    missions = [tm.Mission(eps_m=rng.uniform(0.2, 2), eps_L=rng.uniform(0.01, 0.3))
                .with_probe_altitude(rng.choice([110e3, 125e3, 150e3])) for _ in range(24)]
    for model in ("tidal", "exact", "note"):
        batch = selection.steady_batch(missions, model)
        alone = np.array([tm.steady_pitch(m, model) for m in missions])
        assert np.max(np.abs(batch - alone)) < 1e-10


@pytest.mark.parametrize("model", tm.NONLINEAR_MODELS)
def test_engine_tension_range_equals_eom_tensions(model):
    """The kernel's tension range (run_batch(tensions=True): rhs.tensions compiled, the
    stage code's accelerations and drag, tracked at every step) equals the least and the
    greatest of eom.tensions_along over the run's history stored at every step to 1e-12,
    with and without shadows (a shadow's tensions are its own)."""
    m0 = tm.Mission().with_probe_altitude(120e3)
    ms = [replace(m0, eps_m=a, e=e) for a in (0.3, 1.0, 1.7) for e in (0.0, 0.01)]
    ps, ds = [m.params() for m in ms], [m.drag() for m in ms]
    for drags, shadow in ((ds, False), (None, False), (ds, True)):
        res, hist = engine.run_batch(ps, 4, model=model, drags=drags, y0=(0.05, 0.02, 0, 0),
                                     history_every=1, shadow=shadow, nsteps=100,
                                     tensions=True)
        theta = 2 * np.pi * np.arange(hist.shape[1]) / 100
        along = [tensions_along(model, p, theta, h.T, None if drags is None else d)
                 for p, h, d in zip(ps, hist, ds, strict=True)]
        for got, pick in ((res.tension_min, np.min), (res.tension_max, np.max)):
            ref = np.array([[pick(t) for t in ts] for ts in along])
            assert np.max(np.abs(got - ref) / np.abs(ref)) < 1e-12


def test_the_linearised_motion_without_drag_has_the_modes_frequencies():
    """High above the air (drag vanishes) the tidal model's equilibrium is alpha = 0 and its
    linearisation a centre: linear_growth (eigenvalues of the engine's rates' Jacobian) is
    zero to the finite differences' error, and the imaginary parts are linear.modes'
    frequencies (an independent eigenproblem of the stiffness matrix)."""
    m = tm.Mission(eps_m=0.8, eps_L=0.07).with_probe_altitude(1500e3)
    pitch = selection.steady_batch([m], "tidal")
    assert np.max(np.abs(pitch)) < 1e-9
    assert abs(selection.linear_growth([m], pitch, "tidal")[0]) < 1e-6
    p = m.params()
    y = np.zeros((9, 4))
    for j in range(4):
        y[1 + 2 * j, j], y[2 + 2 * j, j] = 1e-6, -1e-6
    r = engine.rates([p] * 9, 0.0, y, model="tidal")
    J = np.stack([(r[1 + 2 * j] - r[2 + 2 * j]) / 2e-6 for j in range(4)], axis=-1)
    omega = np.sort(np.abs(np.linalg.eigvals(J).imag))[::2]
    assert np.allclose(omega, np.sort(tm.modes(p).omega), rtol=1e-8)


def test_a_circular_orbits_design_is_its_equilibrium_without_a_run(monkeypatch):
    """At e = 0 a design whose equilibrium is stable is not run: its peaks are the steady
    angles and its tension fraction 1. The same designs run from their equilibria (the
    shortcut switched off) agree to 1e-7 deg and 1e-8, the unstable one too (it departs
    from its equilibrium by rounding errors grown e-fold a few times only)."""
    req = selection.Requirements(e_max=0.0)
    spec = selection.make_spec({"eps_m": (0.3, 1.8, 3), "eps_L": (0.02, 0.2, 3),
                                "probe_altitude": [118e3]}, req, 20, "tidal", None, 1)
    points = spec.grid_points(0, spec.size)
    short = selection.evaluate(spec, points)
    base = [spec.mission_at(pt) for pt in points]
    growth = selection.linear_growth(base, selection.steady_batch(base, "tidal"), "tidal")
    still = growth * 2 * np.pi * spec.orbits < 1
    assert 0 < still.sum() < len(still)  # both kinds here: 1 of 9 equilibria is unstable
    monkeypatch.setattr(selection, "linear_growth", lambda ms, *a: np.full(len(ms), np.inf))
    ran = selection.evaluate(spec, points)
    assert np.all(short["equilibrium"]) and not np.any(ran["tumbled"])
    steady = np.abs(np.column_stack([short["alpha1_steady"], short["alpha2_steady"]]))
    peaks = np.column_stack([short["peak1"], short["peak2"]])
    assert np.array_equal(peaks[still], steady[still])
    assert np.all(short["tension_fraction"][still] == 1.0)
    for name in ("peak1", "peak2"):
        assert np.max(np.abs(short[name] - ran[name])) < 1e-7
    assert np.max(np.abs(ran["tension_fraction"] - 1.0)) < 1e-8


def _counting_points(monkeypatch) -> list:
    """selection._run_points (the boundary's evaluations; the grid runs in search) wrapped
    to record how many points each call evaluates."""
    calls: list = []
    run = selection._run_points

    def counted(spec, points, *args, **kwargs):
        calls.append(len(points))
        return run(spec, points, *args, **kwargs)

    monkeypatch.setattr(selection, "_run_points", counted)
    return calls


def test_the_separation_boundary_is_the_closed_form(monkeypatch):
    """With the separation the only requirement, high in thin air, the boundary in eps_L
    is L2 = s: eps_L = s / (L - s), found within the stated bracket. The pitch's cos moves
    it by at most alpha2s^2 / 2 relative (alpha2s < 0.3 deg here: 1.4e-5 x 0.02 = 3e-7).
    The margin is nearly linear in eps_L, so the regula-falsi point and the straddle of
    the next estimate bracket it in 3 points, where bisection takes 8."""
    calls = _counting_points(monkeypatch)
    s, length = 2e3, 100e3
    ds = tm.design(min_separation=s, max_pitch_deg=None, min_tension_fraction=None,
                   space={"eps_L": (0.01, 0.05, 5), "probe_altitude": [150e3]}, orbits=5,
                   verify=False, refine=8)
    assert float(ds.alpha2_steady.max()) < 0.3
    (k,) = np.flatnonzero(ds.boundary_axis.values == "eps_L")
    found, width = float(ds.boundary_eps_L[k]), float(ds.boundary_width[k])
    assert width <= 0.01 / 2**8 * (1 + 1e-9)
    assert abs(found - s / (length - s)) <= width / 2 + 3e-7
    assert ds.boundary_binding.values[k] == "min_separation"
    assert 0 < sum(calls) <= 3


def test_the_pitch_boundary_is_where_the_steady_pitch_meets_the_limit():
    """On a circular orbit a run released at the drag equilibrium stays there, so with
    e_max = 0 the pitch limit's boundary in altitude is where the larger steady angle is
    the limit: found independently by brentq on scipy's steady_pitch."""
    limit = 5.0
    base = tm.Mission(eps_m=0.5, eps_L=0.02)

    def excess(h):
        return max(tm.steady_pitch(base.with_probe_altitude(h))) * DEG - limit

    h_star = brentq(excess, 100e3, 150e3, xtol=1.0)
    ds = tm.design(max_pitch_deg=limit, min_tension_fraction=None, mission=base,
                   space={"probe_altitude": (100e3, 150e3, 6)}, orbits=5, verify=False,
                   refine=10)
    (k,) = np.flatnonzero(ds.boundary_axis.values == "probe_altitude")
    width = float(ds.boundary_width[k])
    assert width <= 10e3 / 2**10 * (1 + 1e-9)
    assert abs(float(ds.boundary_probe_altitude[k]) - h_star) <= width / 2 + 1.0
    assert ds.boundary_binding.values[k] == "max_pitch_deg"


@settings(max_examples=40, deadline=None)
@given(st.floats(100e3, 150e3), st.floats(0.0, 5e3), st.floats(1.0, 40.0),
       st.floats(0.0, 0.9), st.floats(0.9, 1.0))
def test_a_stricter_requirement_never_enlarges_the_feasible_region(h, s, pitch, tension,
                                                                    shrink):
    """Tightening every limit by the factor ``shrink`` (lower maxima, higher minima)
    keeps the feasible set within the looser one's, over the evaluated designs."""
    data = _outputs()
    mission = tm.Mission()
    loose = selection.Requirements(target_altitude=h, min_separation=s, max_pitch_deg=pitch,
                                   min_tension_fraction=tension)
    strict = selection.Requirements(target_altitude=max(90e3, h * shrink),
                                    min_separation=s / shrink, max_pitch_deg=pitch * shrink,
                                    min_tension_fraction=min(1.0, tension / shrink))
    f_loose = selection.margins(data, loose, mission)["feasible"]
    f_strict = selection.margins(data, strict, mission)["feasible"]
    assert not np.any(f_strict & ~f_loose)


_CACHE: dict = {}


def _outputs() -> dict:
    if "data" not in _CACHE:
        spec = selection.make_spec({"eps_m": (0.3, 1.5, 3), "eps_L": (0.02, 0.12, 3),
                                "probe_altitude": (110e3, 140e3, 3)},
                               selection.Requirements(e_max=0.005), 10, "tidal", None, 2)
        _CACHE["data"] = selection.evaluate(spec, spec.grid_points(0, spec.size))
    return _CACHE["data"]


@pytest.mark.slow
def test_the_dataset_says_what_it_holds(search):
    assert search.peak1.dims == tuple(SPACE)
    assert search.probe_altitude.attrs["units"] == "m"
    assert search.margin_target_altitude.attrs["units"] == "km"
    assert search.delta_v.attrs["units"] == "m/s per day"
    assert set(json.loads(search.attrs["requirements"])) == {
        "target_altitude", "min_separation", "max_pitch_deg", "min_tension_fraction"}
    feasible = search.feasible.values
    # every feasible design meets every limit; every infeasible one misses one (or has none)
    margins = np.stack([search[v].values for v in search.data_vars
                        if v.startswith("margin_")], axis=-1)
    assert np.all(margins[feasible] >= 0)
    assert np.all(np.any(margins[~feasible] < 0, axis=-1) | np.isnan(margins[~feasible]).any(-1))
    # the Pareto front is feasible and none of it dominates another of it
    assert np.all(feasible[search.pareto.values]) and search.pareto.values.any()


@pytest.mark.slow
def test_the_recommended_design_passes_feasibility_alone(search):
    """The recommended design, run by tethermodel.feasibility at its altitude for each
    eccentricity of the search, passes the same pitch and tension limits."""
    rec = json.loads(search.attrs["recommended"])
    assert {"eps_m", "eps_L", "probe_altitude", "margins"} <= set(rec)
    assert all(m["margin"] >= 0 for m in rec["margins"].values())
    mission = tm.Mission(eps_m=rec["eps_m"], eps_L=rec["eps_L"])
    h = rec["probe_altitude"] * 1e3
    for e in json.loads(search.attrs["eccentricities"]):
        m = replace(mission.with_probe_altitude(h), e=e)
        f = tm.feasibility(m, max_pitch_deg=REQ["max_pitch_deg"], orbits=ORBITS, top=h,
                           bottom=h, step=1e3)
        assert f.rows[0].passed, f.rows[0].reason


@pytest.mark.slow
def test_the_recommended_design_is_verified_three_ways(search):
    """Alone on the engine it is the grid's bits; scipy's DOP853 reference gives its peaks
    within 1% (the engine's peak interpolant underestimates by < 0.8%, the reference's 200
    samples per orbit by about as much) and its steady figures to 1e-9 km; the lumped
    tether's check carries its resolution."""
    rec = json.loads(search.attrs["recommended"])
    checks = json.loads(search.attrs["verification"])
    assert checks["engine"]["same"] is True
    ref = checks["reference"]["outputs"]
    for name in ("peak1", "peak2"):
        assert ref[name] == pytest.approx(rec["outputs"][name], rel=0.01)
    for name in ("altitude", "separation"):
        assert ref[name] == pytest.approx(rec["outputs"][name], abs=1e-9)
    lumped = checks["lumped"]
    assert "error" not in lumped, lumped.get("error")
    assert set(lumped["resolution"]) >= {"alpha1_steady", "peak1", "peak2"}
    assert lumped["steady"]["alpha1_steady"] < rec["outputs"]["alpha1_steady"]
    # its runs span the search's orbits at e_max, beside the rigid run at e_max alone
    assert lumped["orbits"] == search.attrs["orbits"]
    for name in ("peak1", "peak2"):
        assert lumped["rigid_span"][name] <= rec["outputs"][name]


def test_a_caller_stops_the_boundary_between_its_parts(monkeypatch):
    """select's ``between`` runs before each part of the boundary's runs, and what it
    raises stops the search there (the dashboard's cancellation of a stale stage): the
    part after the raise is never evaluated."""
    req = selection.Requirements(max_pitch_deg=6.0, e_max=0.004)
    spec = selection.make_spec({"eps_m": (0.3, 1.5, 4), "eps_L": (0.02, 0.12, 4),
                                "probe_altitude": [125e3]}, req, 5, "tidal", None, 2)
    data = selection.search(spec)
    evaluated = []
    run = selection.evaluate
    monkeypatch.setattr(selection, "evaluate",
                        lambda *a, **k: evaluated.append(1) or run(*a, **k))
    calls = []

    def between():
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        selection.select(spec, req, data, verify=False, between=between, part=1)
    assert len(calls) == 2 and len(evaluated) == 1


def test_an_interrupted_search_resumes_and_other_limits_reuse_its_store(tmp_path):
    """A store whose last chunk never finished recomputes that chunk only; a search with
    other limits (same space and runs) reads the store and computes nothing."""
    import zarr

    space = {"eps_m": (0.3, 1.5, 6), "eps_L": (0.02, 0.12, 6)}
    kwargs = {"space": space, "orbits": 8, "verify": False, "refine": 1, "e_max": 0.004}
    full = tm.design(**kwargs)
    store = tmp_path / "d.zarr"
    calls = []
    tm.design(**kwargs, store=store, progress=lambda d, n: calls.append((d, n)))
    chunks = calls[-1][1]
    group = zarr.open_group(str(store), mode="a")
    group["done"][chunks - 1] = False
    group["peak1"][-1] = np.nan
    calls.clear()
    again = tm.design(**kwargs, store=store, progress=lambda d, n: calls.append((d, n)))
    assert calls[0] == (chunks - 1, chunks) and len(calls) == 2
    assert again.identical(full)
    calls.clear()
    other = tm.design(**{**kwargs, "max_pitch_deg": 5.0}, store=store,
                      progress=lambda d, n: calls.append((d, n)))
    assert calls == [(chunks, chunks)]
    assert np.array_equal(other.peak1.values, full.peak1.values, equal_nan=True)


@pytest.mark.parametrize("kwargs, name", [
    ({"space": {"eps_q": [1.0]}}, "space dimension"), ({"space": {"eps_m": []}}, "eps_m"),
    ({"space": {"eps_L": [0.1, 0.1]}}, "repeats"), ({"max_pitch_deg": 120}, "max_pitch_deg"),
    ({"e_max": 0.9}, "e_max"), ({"model": "note-linear"}, "model"),
    ({"target_altitude": 50e3}, "target_altitude"), ({"orbits": 0}, "orbits"),
    ({"space": {"probe_altitude": [80e3]}}, "perigee_altitude"),
])
def test_bad_searches_are_refused_naming_the_parameter(kwargs, name):
    with pytest.raises((ValueError, TypeError), match=name):
        tm.design(**{"verify": False, "space": {"eps_m": [0.5]}, **kwargs})


def test_the_command_line_prints_the_recommended_design(capsys):
    code = main(["design", "--target-altitude", "130", "--min-separation", "1.5",
                 "--max-pitch", "12", "--e-max", "0.005", "--space", "eps_m=0.3:1.5:3",
                 "--space", "eps_L=0.02:0.12:3", "--space", "probe_altitude=115:140:3",
                 "--orbits", "10", "--json", "--no-verify"])
    out = capsys.readouterr()
    assert code == 0, out.err
    doc = json.loads(out.out)
    rec = doc["recommended"]
    assert 115 <= rec["probe_altitude"] <= 140  # [km]
    assert set(rec["margins"]) == {"target_altitude", "min_separation", "max_pitch_deg",
                                   "min_tension_fraction"}
    assert rec["margins"]["target_altitude"]["unit"] == "km"
    assert "recommended eps_m" in out.err
    assert all("axis" in b and "binding" in b for b in doc["boundary"])


@pytest.mark.parametrize("argv, words", [
    (["--space", "eps_q=1:2:3"], "--space takes NAME"),
    (["--space", "eps_m=1:2:x"], "--space eps_m"),
    (["--e-max", "0.9"], "e_max"),
    (["--target-altitude", "-5"], "--target-altitude"),
    (["-e", "0.01"], "-e does not apply"),
    (["--model", "note-linear"], "--model note-linear"),
])
def test_the_command_line_refuses_bad_input_in_one_line(capsys, argv, words):
    code = main(["design", "--no-verify", "--space", "eps_m=0.5", *argv])
    err = capsys.readouterr().err
    assert code == 2 and words in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.slow
def test_a_cluster_search_is_the_local_one_bit_for_bit():
    from dask.distributed import Client, LocalCluster

    kwargs = {"space": {"eps_m": (0.3, 1.5, 5), "eps_L": (0.02, 0.12, 5)}, "orbits": 8,
              "verify": False, "refine": 2, "e_max": 0.004, "max_pitch_deg": 6.0}
    local = tm.design(**kwargs)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        remote = tm.design(**kwargs, client=client)
    assert remote.identical(local)


def test_a_change_of_the_design_axes_draws_the_finest_search_computed(monkeypatch):
    """The Design tab's axes are not read by the search: a change of them draws, from its
    first stage on, the finest search already computed (its titles saying that grid) and
    runs nothing, where each stage drew its own level's grid before (a flash of the coarse
    grid over a finished one); new requirements still start at the coarse stage. (The
    stages' grids made small, and the searches made with them forgotten after.)"""
    from unittest import mock

    from app import compute
    from app.live import LivePlot
    from app.state import DashboardState
    from app.views import DesignView, _thread_values

    monkeypatch.setattr(compute, "DESIGN_LEVELS", ((2, 2, 2, 0), (3, 3, 2, 0), (4, 4, 2, 0)))
    s = DashboardState()
    view = DesignView(state=s, visible=False)
    view.build()  # (its items; nothing drawn)
    inputs = s.inputs()

    def titles(inputs) -> list[str]:
        with _thread_values(level=compute.COARSE, stage=0, inputs=inputs):
            return [" ".join(item.compute().opts["title"].split()) for item in view._items
                    if isinstance(item, LivePlot)]

    try:
        with _thread_values(level=compute.MEDIUM, stage=1, inputs=inputs):
            view.computed()  # the medium stage's search computed
        with mock.patch.object(engine, "run_batch", side_effect=AssertionError("a run")):
            turned = titles(inputs.replace(design_axes="eps_m,probe_altitude"))
        assert len(turned) == 2 and all("3 x 3 x 2 designs" in t for t in turned)
        assert all("2 x 2 x 2 designs" in t for t in titles(inputs.replace(max_pitch=9.0)))
    finally:
        compute._design.cache_clear()  # (searches on these grids under the levels' keys)


def test_the_design_tab_redraws_a_changed_limit_from_the_cached_search():
    """The Design tab: a stricter limit redraws from the cached search (no new run: the
    engine is not called) and never enlarges the region; the button opens the recommended
    design in the state (and so in the URL and every view)."""
    from unittest import mock

    from app import compute
    from app.state import DashboardState
    from app.views import DesignView, at_level

    s = DashboardState()
    view = DesignView(state=s, visible=False)  # (redrawn here, not by the state's watcher)
    with at_level(0):
        loose = compute.design(s.inputs(), level=0)
        view.table()
        s.max_pitch = 8.0
        with mock.patch.object(engine, "run_batch", side_effect=AssertionError("a run")):
            strict = compute.design(s.inputs(), level=0)
            figures = view.figures()
    assert not np.any(strict.feasible.values & ~loose.feasible.values)
    title = figures[0].opts["title"].replace("\n", " ")
    assert "4 x 4 x 3 designs" in title and "60 orbits" in title
    rec = json.loads(loose.attrs["recommended"])
    if rec:  # (the coarse grid of the defaults has feasible designs)
        view._open()
        assert (s.eps_m, s.probe_altitude, s.e) == (round(rec["eps_m"], 4),
                                                     round(rec["probe_altitude"], 3), s.e_max)
        assert f"eps_m={s.eps_m!r}" in s.query()
