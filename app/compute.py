"""Model results for the views, the figures and the report, cached on the review inputs
(:class:`app.inputs.Inputs`, reduced to the fields each result reads; no Panel import)."""

from __future__ import annotations

import dataclasses
import functools
import threading
from collections.abc import Callable

import numpy as np

import tethermodel as tm
from tethermodel.asymptotics import approximation, approximation_error
from tethermodel.maps import bifurcation_drag_pair
from tethermodel.studies import on_one_core

from .inputs import DEFAULT, PHYSICS, TETHER, Inputs
from .work import check

DEG = 180 / np.pi
# the inputs each result reads (its cache key; a view redraws when one of them changes)
HISTORY = PHYSICS + ("drag", "orbits", "alpha1_0", "alpha2_0")
MODES = ("eps_m", "eps_L", "e", "probe_altitude")  # (lam = L1/p: p from perigee and e)
BIFURCATION = ("eps_m", "eps_L", "e", "H", "atmosphere", "probe_altitude", "strobe_orbits",
               "models")  # (e sets the diagram's e range)
MAP = ("e", "H", "atmosphere", "probe_altitude", "drag", "models")
DRAG = ("eps_m", "eps_L", "H", "atmosphere", "probe_altitude")
LUMPED = HISTORY + TETHER + ("models",)  # the lumped tether beside the chosen rigid models


def _dragless(key: Inputs, drag: bool) -> Inputs:
    """``key`` with the atmosphere's inputs (H, atmosphere) at their defaults if ``drag`` is
    off: a result without drag does not read them, so that an H release keeps it."""
    return key if drag else key.replace(H=DEFAULT.H, atmosphere=DEFAULT.atmosphere)


def history(inputs: Inputs, model: str):
    """(orbits axis, alpha1 [deg], alpha2 [deg]) of ``model`` on the fast engine."""
    return _history(_dragless(inputs.only(*HISTORY), inputs.drag), model)


@functools.lru_cache(maxsize=256)
def _history(inputs: Inputs, model: str):
    m = inputs.mission()
    th, y = tm.history(m.params(), inputs.orbits, points_per_orbit=100, model=model,
                       drag=m if inputs.drag else None,
                       y0=(inputs.alpha1_0 / DEG, inputs.alpha2_0 / DEG, 0.0, 0.0))
    return th / (2 * np.pi), y[:, 0] * DEG, y[:, 1] * DEG


def approx(inputs: Inputs, name: str):
    """(orbits axis, alpha1 [deg], alpha2 [deg], error dict) of the approximation ``name``,
    its error against the engine's numerics of Eq. (5) from rest without drag."""
    return _approx(inputs.only("eps_m", "eps_L", "e", "orbits"), name)


@functools.lru_cache(maxsize=256)
def _approx(inputs: Inputs, name: str):
    eps_m, eps_L, e, orbits = inputs.eps_m, inputs.eps_L, inputs.e, inputs.orbits
    p = tm.Params(eps_m, eps_L, e)
    th, y = tm.history(p, orbits, points_per_orbit=100, model="note-linear")
    a1, a2 = approximation(name, p, th)
    err = approximation_error(name, p, reference=(th, y[:, 0], y[:, 1])) if e > 0 else None
    return th / (2 * np.pi), a1 * DEG, a2 * DEG, err


def modes_rows(inputs: Inputs):
    """Eigen-analysis rows at e = 0: model, omega1, omega2, ratio1, ratio2."""
    return _modes_rows(inputs.eps_m, inputs.eps_L, inputs.params().lam)


@functools.lru_cache(maxsize=256)
def _modes_rows(eps_m: float, eps_L: float, lam: float):
    rows = tm.linear.modes_table(tm.Params(eps_m, eps_L, lam=lam), tm.NONLINEAR_MODELS)
    return tuple((r["model"], r["omega1"], r["omega2"], r["ratio1"], r["ratio2"]) for r in rows)


def omega_curves(inputs: Inputs):
    """eps_L grid and {model: (omega1, omega2)} on it."""
    return _omega_curves(inputs.eps_m, inputs.params().lam)


@functools.lru_cache(maxsize=64)
def _omega_curves(eps_m: float, lam: float):
    grid = np.geomspace(0.005, 0.5, 40)
    out = {}
    for model in tm.NONLINEAR_MODELS:
        w = np.array([tm.modes(tm.Params(eps_m, x, lam=lam), model).omega for x in grid])
        out[model] = (w[:, 0], w[:, 1])
    a = np.array([tm.modes_approx(tm.Params(eps_m, x)).omega for x in grid])
    out["Note (8)"] = (a[:, 0], a[:, 1])
    return grid, out


def e_max(e: float) -> float:
    """Upper end of the bifurcation diagram's eccentricity axis: max(0.02, 2 e) [-]."""
    return max(0.02, 2 * e)


# The stages of a release of Fig. 1 and the map (app.views): the first paints at once, the
# later ones refine in the background on the refining thread (app.work.Pool: low priority,
# every core), in parts, and a newer release stops them between parts (app.work.check)
COARSE, MEDIUM, FINE = 0, 1, 2
# the stages by name (the CLI's --resolution, the server's --report-resolution)
RESOLUTIONS = {"coarse": COARSE, "medium": MEDIUM, "fine": FINE}
# Fig. 1 at each stage: (eccentricities, most perigees (None: as many as asked), whether
# shadow trajectories flag chaos)
BIFURCATION_LEVELS = ((17, 20, False), (50, 60, True), (200, None, True))
# the work of a part of a stage, of one drag setting, in eccentricities x perigees: 100 e at
# 200 perigees (the longest a stale refinement holds the refining thread: about 0.5 s on
# two idle cores for the tidal model with drag, 0.2 s without), the COARSE and MEDIUM
# stages in one per drag setting. Parts this large keep the engine's
# groups (one step count, with or without drag) large: the FINE stage of the default
# mission took 2.5-2.8 s in parts of 40 e, 1.5-1.7 s in parts of 100 e (docs/performance.md)
BIFURCATION_PART = 20000


def bifurcation(inputs: Inputs, model: str | None = None, *, level: int = FINE):
    """{drag: (e values in [0, e_max(e)], perigee states, tumbled | chaotic flags)} for drag
    False and True (the Note's Fig. 1) of ``model`` (default: the first chosen), at the
    resolution of stage ``level`` (:data:`BIFURCATION_LEVELS`; the COARSE stage flags only
    tumbling), each drag setting computed and cached on its own (the one without drag reads
    no atmosphere) in parts of BIFURCATION_PART eccentricities x perigees."""
    n_e, most, chaos = BIFURCATION_LEVELS[level]
    key = inputs.only(*BIFURCATION).replace(e=0.0, models=(model or inputs.model,))
    if most is not None:
        key = key.replace(strobe_orbits=min(inputs.strobe_orbits, most))
    return {drag: _bifurcation(_dragless(key, drag), e_max(inputs.e), n_e, chaos, drag)
            for drag in (False, True)}


@functools.lru_cache(maxsize=64)
def _bifurcation(inputs: Inputs, emax: float, n_e: int, flag_chaos: bool, drag: bool):
    es = np.linspace(0.0, emax, n_e)
    size = max(1, BIFURCATION_PART // inputs.strobe_orbits)
    parts = []
    for i in range(0, n_e, size):
        check()  # (a newer release stops a stale refinement here)
        parts.append(_bifurcation_part(inputs, tuple(es[i:i + size]), flag_chaos, drag))
    return es, np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def phase(inputs: Inputs, model: str, *, level: int = FINE):
    """{drag: perigee states (passes + 1, 4)} at the current e of ``model`` without and with
    drag (the phase portrait beside Fig. 1); the COARSE stage samples at most as many
    perigees as Fig. 1's."""
    key = inputs.only(*BIFURCATION).replace(models=(model,))
    if level == COARSE:
        key = key.replace(strobe_orbits=min(inputs.strobe_orbits, BIFURCATION_LEVELS[COARSE][1]))
    return {drag: _phase(_dragless(key, drag), drag) for drag in (False, True)}


@functools.lru_cache(maxsize=128)
def _phase(inputs: Inputs, drag: bool):
    return _bifurcation_part(inputs.replace(e=0.0), (inputs.e,), False, drag)[0][0]


class Cluster:
    """Where the heavy results (Fig. 1, the parameter map, the lumped tether's run, a
    study case's history) are computed: here, or on a Dask
    cluster (``tether-dashboard --scheduler``). A remote result is waited for in the work
    thread that asked (:mod:`app.work`), never on the event loop, and then cached here like a
    local one; the bits are the same (each runs on one core, tests/test_studies.py)."""

    client = None  # a dask.distributed.Client, or None: compute in this process


def _offloaded(fn):
    """``fn`` computed where :class:`Cluster` says (``fn`` must be a module-level function
    of hashable arguments: the cluster's workers import this module, not Panel)."""
    @functools.wraps(fn)
    def run(*args):
        client = Cluster.client
        if client is None:
            return fn(*args)
        return client.submit(on_one_core, fn, *args, pure=False).result()
    return run


def _bifurcation_computed(inputs: Inputs, es: tuple, flag_chaos: bool, drag: bool):
    """(perigee states, tumbled | chaotic flags) of Fig. 1 at the eccentricities ``es``
    without or with ``drag`` (a part of :func:`bifurcation`; each case is integrated on its
    own, so the parts make the whole bit for bit)."""
    m = inputs.mission()  # (e = 0: each case's e is set by the batch)
    res, = bifurcation_drag_pair(m.params(), np.asarray(es), inputs.strobe_orbits, m,
                                 model=inputs.model, flag_chaos=flag_chaos, settings=(drag,))
    return res.states, ~res.regular


_bifurcation_part = _offloaded(_bifurcation_computed)


MAP_ORBITS = 40  # orbits from rest over which the parameter map takes its maxima
# grid points per axis of the parameter map at each stage (COARSE, MEDIUM, FINE); every
# stage is drawn on the FINE grid (each cell showing its nearest computed point), so that a
# refinement pushes only new values
MAP_LEVELS = (4, 16, 50)
# eps_m values per part of a stage (x 50 eps_L at FINE: about 0.35 s per drag setting on two
# idle cores); the FINE stage of both drag settings took 2.7-3.1 s in parts of 5, 1.4-1.5 s
# in parts of 25 (larger groups in the engine, docs/performance.md)
MAP_PART = 25
MAP_EPS_M, MAP_EPS_L = tm.maps.FIG2_EPS_M, tm.maps.FIG2_EPS_L  # the map's axes


class _NotCached(Exception):
    """Raised at the start of a cached function's body while :func:`_cached` looks: the
    result is not in the function's cache."""


_LOOKING = threading.local()  # .on: whether a cached function's body is to refuse to run


def _cached(fn, *args):
    """``fn(*args)`` if ``fn``'s lru cache holds it, else None, computing nothing (``fn``'s
    body begins with :func:`_refuse_if_looking`)."""
    _LOOKING.on = True
    try:
        return fn(*args)
    except _NotCached:
        return None
    finally:
        _LOOKING.on = False


def _refuse_if_looking() -> None:
    """The first line of a function that :func:`_cached` may look up."""
    if getattr(_LOOKING, "on", False):
        raise _NotCached


def _finest(level: int, finer: bool, fn, args) -> tuple[int, object]:
    """(lv, fn(*args(lv))): with ``finer``, at the finest stage level lv above ``level``
    whose result ``fn``'s cache holds (:func:`_cached`), else at ``level`` (computed if
    need be). In a redraw, a release that a view's results do not read redraws them as
    finely as they are drawn already, no coarser stage between; an exported figure
    (``finer`` False) draws the level it asks, whatever the cache holds."""
    for lv in range(FINE, level, -1) if finer else ():
        found = _cached(fn, *args(lv))
        if found is not None:
            return lv, found
    return level, fn(*args(level))


def _map_key(inputs: Inputs, drag: bool | None) -> Inputs:
    """The cache key of the map of the first chosen model without or with ``drag``
    (default: the inputs')."""
    drag = bool(inputs.drag if drag is None else drag)
    return _dragless(inputs.only(*MAP).replace(models=(inputs.model,), drag=drag), drag)


def parameter_map_drawn(inputs: Inputs, drag: bool | None = None, *, level: int = FINE,
                        finer: bool = True, orbits: int = MAP_ORBITS) -> tuple[int, tuple]:
    """(stage level, :func:`parameter_map` at it): with ``finer`` (a redraw's stage) at the
    finest level from ``level`` on whose map is cached (:func:`_finest`: the current-point
    marker's eps_m, eps_L are not read by the maps), else at ``level``."""
    key = _map_key(inputs, drag)
    return _finest(level, finer, _parameter_map,
                   lambda lv: (key, MAP_LEVELS[lv], MAP_LEVELS[FINE], orbits))


def parameter_map(inputs: Inputs, drag: bool | None = None, *, level: int = FINE,
                  orbits: int = MAP_ORBITS):
    """(eps_m grid, eps_L grid, max |alpha1|, max |alpha2| [deg], tumbled cells; the last
    three of shape (eps_L, eps_m)) of the
    Note's Fig. 2 (the first chosen model, without or with ``drag``: default the inputs'),
    on the FINE grid of MAP_LEVELS[FINE] points per axis, computed at the resolution of
    stage ``level`` in parts of MAP_PART eps_m values. The maxima are over ``orbits``
    from rest; a tumbled cell's maxima are NaN."""
    return _parameter_map(_map_key(inputs, drag), MAP_LEVELS[level], MAP_LEVELS[FINE], orbits)


@functools.lru_cache(maxsize=32)
def _parameter_map(inputs: Inputs, n: int, drawn: int, orbits: int):
    _refuse_if_looking()
    xs, ys = np.linspace(*MAP_EPS_M, n), np.linspace(*MAP_EPS_L, n)
    parts = []
    for i in range(0, n, MAP_PART):
        check()
        parts.append(_map_part(inputs, tuple(xs[i:i + MAP_PART]), tuple(ys), orbits))
    # (arrays of shape (eps_L, eps_m): the parts are columns)
    a1, a2, tumbled = (np.concatenate([p[k] for p in parts], axis=1) for k in range(3))
    gx, gy = np.linspace(*MAP_EPS_M, drawn), np.linspace(*MAP_EPS_L, drawn)
    ix, iy = (np.abs(g[:, None] - c[None, :]).argmin(axis=1) for g, c in ((gx, xs), (gy, ys)))
    a1, a2, tumbled = (a[np.ix_(iy, ix)] for a in (a1, a2, tumbled))
    return gx, gy, a1, a2, tumbled


def _parameter_map_computed(inputs: Inputs, xs: tuple, ys: tuple, orbits: int):
    """(max |alpha1|, max |alpha2| [deg], tumbled) at eps_m ``xs`` x eps_L ``ys`` (a part
    of :func:`parameter_map`; each case on its own, so the parts make the whole bit for
    bit)."""
    m = inputs.replace(eps_m=0.5, eps_L=0.05).mission()
    # the map shows peaks and tumbling only: no shadow trajectories (half the work)
    res = tm.parameter_map(m.params(), ("eps_m", np.asarray(xs)), ("eps_L", np.asarray(ys)),
                           orbits, model=inputs.model, drag=m if inputs.drag else None,
                           flag_chaos=False)
    tumbled = res["tumbled"]
    a1, a2 = (np.where(tumbled, np.nan, res[k] * DEG) for k in ("amax1", "amax2"))
    return a1, a2, tumbled


_map_part = _offloaded(_parameter_map_computed)


def drag_summary(inputs: Inputs):
    """Density profile, probe altitudes and steady pitch on a circular orbit [deg]."""
    return _drag_summary(inputs.only(*DRAG).replace(e=0.0))


@functools.lru_cache(maxsize=64)
def _drag_summary(inputs: Inputs):
    m = inputs.mission()
    h = np.linspace(90e3, 250e3, 161)
    rho = m.atmosphere.density(h)
    labels = {"note": "Note's model", "tidal": "consistent (tidal)"}
    rows = [(labels[r["model"]], r["alpha1_small_deg"], r["alpha2_small_deg"], r["alpha1_deg"],
             r["alpha2_deg"]) for r in tm.steady_table(m, tuple(labels), missing="nan")]
    ratios = {f: tm.steady_ratio(m, f) for f in ("printed", "note", "consistent")}
    alts = (m.probe_perigee_altitude + m.L2, m.probe_perigee_altitude)
    H_local = float(m.atmosphere.scale_height(m.probe_perigee_altitude))
    try:
        budget = tm.drag_budget(m, "tidal")
    except ValueError:  # no steady pitch: no budget
        budget = None
    return h / 1e3, rho, alts, tuple(rows), ratios, H_local, budget


# [orbits] of a lumped run's first part: the Beyond the Note tab's first stage draws it
# (views.LumpedView), and the whole run continues it (tethermodel.lumped.resume). A quarter
# orbit costs 0.05 s of the default chain's 0.12 s for an orbit (the start's statics
# included): under ten users the first stages were most of a core's work (docs/performance.md)
LUMPED_PREFIX = 0.25


def lumped(inputs: Inputs, orbits: float | None = None):
    """The lumped-mass tether's run (:func:`tethermodel.lumped.simulate`) from the history's
    start (rest, or the rigid release angles alpha1(0), alpha2(0)) with the initial roll;
    with ``orbits``, its first ``orbits`` only (bit for bit the run's first part: the run
    continues it, :func:`_lumped`)."""
    return _lumped(inputs.only(*HISTORY, *TETHER), orbits)


def _lumped_computed(inputs: Inputs, orbits: float, first=None):
    """The first ``orbits`` of the lumped run of :func:`lumped`, continued from ``first``
    (a first part of it, a LumpedResult) if given (on the cluster when there is one; in a
    redraw's stage it stops at the next orbit once a newer release supersedes it). Where
    the lumped model cannot follow the chain (dense air, a soft tether going slack: more
    steps did not help at the sliders' ends, docs/lumped.md) it says so in the dashboard's
    words, with no option the dashboard does not have."""
    try:
        if first is not None:
            return tm.lumped.resume(first, orbits, between=check)
        m = inputs.mission()
        y0 = (inputs.alpha1_0 / DEG, inputs.alpha2_0 / DEG, 0.0, 0.0)
        rigid = any(y0)
        return tm.lumped.simulate(m, orbits, beads=inputs.beads,
                                  start="rigid" if rigid else "rest",
                                  y0=y0 if rigid else (0.0, 0.0, 0.0, 0.0),
                                  beta0=(inputs.beta0 / DEG,) * 2, drag=inputs.drag,
                                  rotating_air=inputs.rotating_air, between=check)
    except tm.IntegrationError as exc:
        where = getattr(exc, "orbit", None)
        raise tm.IntegrationError(
            "the lumped tether cannot be followed at these inputs"
            + (f": its implicit steps fail near orbit {where:.2f}" if where is not None else "")
            + " (dense air at the probes, or a soft tether going slack and folding). The "
            "rigid models of the other tabs have no such limit.") from None


@functools.lru_cache(maxsize=16)
def _lumped(inputs: Inputs, part: float | None):
    """The run of :func:`lumped`, its first ``part`` orbits if not None; the whole run
    continues the run's first LUMPED_PREFIX orbits (cached: the first stage drew them), so
    that it costs only its remaining orbits (16 runs kept: each release of the Beyond the
    Note tab makes six, three first parts and three whole runs)."""
    first = _lumped(inputs, LUMPED_PREFIX) if part is None else None
    return _offloaded(_lumped_computed)(inputs, inputs.orbits if part is None else part, first)


def lumped_resolution(inputs: Inputs) -> np.ndarray:
    """Resolution estimates of the lumped run's figures (:func:`tethermodel.lumped.
    run_figures`, in that order and its units): the larger change at half and at twice the
    beads per link, each a run of :func:`lumped` of its own (NaN where neither runs: a
    neighbouring chain the model refuses or cannot follow)."""
    key = inputs.only(*HISTORY, *TETHER)

    def run(n: int):
        check()  # (a newer release stops a stale refinement here)
        return _lumped(key.replace(beads=n), None)

    return tm.lumped.run_resolution(run, key.mission(), key.beads)[1]


def lumped_ahead(inputs: Inputs) -> list[Callable[[], object]]:
    """The runs :func:`lumped_resolution` reads, the longest first, as work a redraw
    computes ahead (:meth:`app.work.Session.run`)."""
    key = inputs.only(*HISTORY, *TETHER)
    return [functools.partial(_lumped, key.replace(beads=n), None)
            for n in reversed(tm.lumped.neighbours(key.beads))]


def lumped_steady(inputs: Inputs):
    """The lumped chain's steady drag pitch and bow with their resolution estimates
    (:func:`tethermodel.lumped.steady_figures`)."""
    return _lumped_steady(inputs.only(*DRAG, *TETHER))


@functools.lru_cache(maxsize=16)
def _lumped_steady(inputs: Inputs):
    return tm.lumped.steady_figures(inputs.mission(), inputs.beads)


def lumped_modes(inputs: Inputs):
    """(lumped ChainModes, the rigid exact omega1, omega2), both on the circular orbit at
    the mission's perigee radius (e = 0; the rigid model's lam = L1/p read there too, like
    for like)."""
    return _lumped_modes(inputs.only("eps_m", "eps_L", "probe_altitude", "tether_density",
                                     "youngs_modulus", "beads"))


@functools.lru_cache(maxsize=16)
def _lumped_modes(inputs: Inputs):
    circ = dataclasses.replace(inputs.mission(), e=0.0)
    return tm.lumped.modes(circ, inputs.beads), tuple(tm.modes(circ.params(), "exact").omega)


def _study_case_computed(spec, flat: int):
    """(orbits, alpha1 [deg], alpha2 [deg]) of case ``flat`` of a study, run as the study
    ran it (the engine's history, or the lumped tether's run)."""
    from tethermodel.studies import LUMPED, case_drag, lumped_mission

    mission, y0, f = spec.case(flat)
    if spec.model == LUMPED:
        r = tm.lumped.simulate(lumped_mission(mission, f), spec.orbits, drag=spec.drag,
                               start="rigid" if np.any(y0) else "rest", y0=tuple(y0))
        return r.theta / (2 * np.pi), r.alpha1 * DEG, r.alpha2 * DEG
    drag = case_drag(mission, f) if spec.drag else None
    th, y = tm.history(mission.params(), spec.orbits, points_per_orbit=100, model=spec.model,
                       drag=drag, y0=tuple(y0))
    return th / (2 * np.pi), y[:, 0] * DEG, y[:, 1] * DEG


study_case = _offloaded(_study_case_computed)


CARD = PHYSICS + ("models", "drag")  # the mission card's inputs


def mission_card(inputs: Inputs, *, full: bool = True) -> tuple:
    """The mission in SI (the card beside the sliders): (label, value, unit) rows. Without
    ``full`` (a first paint): the geometry, the period and the hanging tensions; ``full``
    adds the first chosen model's steady pitch and tensions on the circular orbit at this
    perigee, and the orbiter's drag and delta-v (with drag). The feasibility verdict is a
    sweep of seconds: :func:`feasibility_verdict`, on request."""
    return _mission_card(inputs.only(*CARD), full)


@functools.lru_cache(maxsize=64)
def _mission_card(inputs: Inputs, full: bool) -> tuple:
    m = inputs.mission()
    model = inputs.model
    circ = dataclasses.replace(m, e=0.0)
    a = (0.0, 0.0)
    drag = circ.drag() if inputs.drag and full else None
    if drag is not None:
        try:
            a = tuple(tm.steady_pitch(circ, model))
        except ValueError:
            a = (np.nan, np.nan)
    t1, t2 = (float(np.asarray(t)) * circ.tension_unit for t in tm.eom.tensions_along(
        model, circ.params(), 0.0, np.array([a[0], a[1], 0.0, 0.0]), drag))
    rows = [("L1, L2", f"{m.L1 / 1e3:.2f}, {m.L2 / 1e3:.2f}", "km"),
            ("m1, m2", f"{m.m1:g}, {m.m1 * m.eps_m:g}", "kg"),
            ("orbiter perigee altitude", f"{m.perigee_altitude / 1e3:.1f}", "km"),
            ("probe 1, probe 2 perigee altitude (hanging)",
             f"{(m.perigee_altitude - m.L1) / 1e3:.1f}, {m.probe_perigee_altitude / 1e3:.1f}",
             "km"),
            ("orbital period", f"{2 * np.pi / m.orbital_rate / 60:.1f}", "min")]
    state = "steady" if drag is not None else "hanging"
    if drag is not None:
        rows.append((f"steady pitch alpha1, alpha2 ({model})",
                     f"{a[0] * DEG:.2f}, {a[1] * DEG:.2f}", "deg"))
    rows.append((f"{state} tensions T1, T2", f"{t1:.1f}, {t2:.1f}", "N"))
    if drag is not None:
        b = tm.drag_budget(m, model)
        rows += [("orbiter's drag (tether + probes)", f"{b.force:.2f}", "N"),
                 ("delta-v to hold the orbit", f"{b.delta_v_per_day:.2f}", "m/s per day")]
    return tuple(rows)


def feasibility(inputs: Inputs):
    """The first chosen model's altitude sweep (:func:`tethermodel.feasibility`)."""
    return _feasibility(inputs.only(*CARD))


@functools.lru_cache(maxsize=32)
def _feasibility(inputs: Inputs):
    return tm.feasibility(inputs.mission(), inputs.model)


def feasibility_verdict(inputs: Inputs) -> str:
    """Whether the mission is feasible at its lower-probe altitude (:func:`feasibility`),
    with the lowest feasible altitude and the criterion, as text."""
    f = feasibility(inputs)
    here = inputs.mission().probe_perigee_altitude / 1e3
    ok = bool(np.isfinite(f.lowest) and here >= f.lowest - 1e-9)
    return (f"{'Feasible' if ok else 'Not feasible'} at {here:g} km ({inputs.model} model): "
            f"the lowest feasible lower-probe perigee is {f.lowest:.0f} km; {f.criterion}.")


# The Design tab (tethermodel.selection): its space, and the grid and bisections of each
# stage (eps_m, eps_L, altitude counts, refine); the limits only read a search's outputs,
# so a changed limit redraws from the cached search
DESIGN_SEARCH = ("H", "atmosphere", "models", "e_max")  # what the runs depend on
DESIGN = DESIGN_SEARCH + ("target_altitude", "min_separation", "max_pitch",
                          "min_tension_fraction")
DESIGN_SPACE = {"eps_m": (0.25, 2.0), "eps_L": (0.01, 0.25), "probe_altitude": (100e3, 150e3)}
DESIGN_LEVELS = ((4, 4, 3, 0), (8, 8, 6, 2), (12, 12, 7, 3))
DESIGN_ORBITS = 60
DESIGN_PART = 48  # designs per part of a search (a stale refinement stops between parts)


def design_spec(inputs: Inputs, level: int = FINE):
    """The design search (:class:`tethermodel.selection.Spec`) of stage ``level``: the
    tab's space on that stage's grid, 3 eccentricities up to e_max, DESIGN_ORBITS orbits,
    the first chosen model, the inputs' atmosphere."""
    from tethermodel import selection

    key = inputs.only(*DESIGN_SEARCH)
    counts = DESIGN_LEVELS[level][:3]
    space = {n: (*ends, c) for (n, ends), c in zip(DESIGN_SPACE.items(), counts, strict=True)}
    return selection.make_spec(space, key.requirements(), DESIGN_ORBITS, key.model,
                               key.mission())


def design(inputs: Inputs, *, level: int = FINE, verify: bool = False):
    """The design search's verdicts (``tethermodel.design``'s Dataset) for the inputs'
    requirements at the resolution of stage ``level``; ``verify``: the recommended design
    checked by the scipy reference and the lumped tether too (tens of seconds)."""
    return _design(_design_key(inputs), level, verify)


def _design_key(inputs: Inputs) -> Inputs:
    """The cache key of the design search's verdicts: the requirements, the first model."""
    return inputs.only(*DESIGN).replace(models=(inputs.model,))


def design_drawn(inputs: Inputs, level: int = FINE, finer: bool = True) -> tuple[int, object]:
    """(stage level, :func:`design` at it): with ``finer`` (a redraw's stage) at the finest
    level from ``level`` on whose verdicts are cached (:func:`_finest`: the axes drawn are
    not read by the search), else at ``level``."""
    key = _design_key(inputs)
    return _finest(level, finer, _design, lambda lv: (key, lv, False))


@functools.lru_cache(maxsize=32)
def _design(inputs: Inputs, level: int, verify: bool):
    _refuse_if_looking()
    import json

    from tethermodel import selection

    spec = design_spec(inputs, level)
    if not verify:
        return selection.select(spec, inputs.requirements(), _design_search(spec),
                                refine=DESIGN_LEVELS[level][3], verify=False,
                                between=check, part=DESIGN_PART)
    ds = _design(inputs, level, False)  # (the verdicts the tab draws, then their checks)
    rec = json.loads(ds.attrs["recommended"])
    checks = selection.verify_design(spec, inputs.requirements(), rec,
                                     _design_search(spec)) if rec else {}
    return ds.assign_attrs(verification=json.dumps(checks, default=float))


@functools.lru_cache(maxsize=8)
def _design_search(spec) -> dict:
    """Every design of ``spec`` evaluated, in parts of DESIGN_PART (each design on its own:
    the parts make ``selection.search``'s bits)."""
    from tethermodel import selection

    parts = []
    for lo in range(0, spec.size, DESIGN_PART):
        check()
        parts.append(selection.evaluate(spec, spec.grid_points(lo, min(spec.size,
                                                                       lo + DESIGN_PART))))
    return {n: np.concatenate([p[n] for p in parts]).reshape(spec.shape) for n in parts[0]}
