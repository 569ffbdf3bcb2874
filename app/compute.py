"""Model results for the views, the figures and the report, cached on the review inputs
(:class:`app.inputs.Inputs`, reduced to the fields each result reads; no Panel import)."""

from __future__ import annotations

import functools

import numpy as np

import tethermodel as tm
from tethermodel.asymptotics import approximation, approximation_error
from tethermodel.maps import bifurcation_drag_pair
from tethermodel.studies import on_one_core

from .inputs import NONLINEAR, PHYSICS, TETHER, Inputs

DEG = 180 / np.pi
# the inputs each result reads (its cache key; a view redraws when one of them changes)
HISTORY = PHYSICS + ("drag", "orbits", "alpha1_0", "alpha2_0")
MODES = ("eps_m", "eps_L", "e", "probe_altitude")  # (lam = L1/p: p from perigee and e)
BIFURCATION = ("eps_m", "eps_L", "e", "H", "atmosphere", "probe_altitude", "strobe_orbits",
               "models")  # (e sets the diagram's e range)
MAP = ("e", "H", "atmosphere", "probe_altitude", "drag", "models")
DRAG = ("eps_m", "eps_L", "H", "atmosphere", "probe_altitude")
LUMPED = HISTORY + TETHER + ("models",)  # the lumped tether beside the chosen rigid models


def history(inputs: Inputs, model: str):
    """(orbits axis, alpha1 [deg], alpha2 [deg]) of ``model`` on the fast engine."""
    return _history(inputs.only(*HISTORY), model)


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
    p = tm.Params(eps_m, eps_L, lam=lam)
    rows = []
    for model in NONLINEAR:
        m = tm.modes(p, model)
        rows.append((model, *m.omega, *m.ratio))
    a = tm.modes_approx(p)
    rows.append(("Note Eqs. (8)-(9)", *a.omega, *a.ratio))
    return tuple(rows)


def omega_curves(inputs: Inputs):
    """eps_L grid and {model: (omega1, omega2)} on it."""
    return _omega_curves(inputs.eps_m, inputs.params().lam)


@functools.lru_cache(maxsize=64)
def _omega_curves(eps_m: float, lam: float):
    grid = np.geomspace(0.005, 0.5, 40)
    out = {}
    for model in NONLINEAR:
        w = np.array([tm.modes(tm.Params(eps_m, x, lam=lam), model).omega for x in grid])
        out[model] = (w[:, 0], w[:, 1])
    a = np.array([tm.modes_approx(tm.Params(eps_m, x)).omega for x in grid])
    out["Note (8)"] = (a[:, 0], a[:, 1])
    return grid, out


def e_max(e: float) -> float:
    """Upper end of the bifurcation diagram's eccentricity axis: max(0.02, 2 e) [-]."""
    return max(0.02, 2 * e)


BIFURCATION_E = 50  # eccentricities of the bifurcation diagram
# its coarse first stage: every third eccentricity, at most 20 perigees, no chaos flags
# (a tenth of the work: 0.019 against 0.21 CPU-s in one process)
BIFURCATION_E_COARSE = 17
BIFURCATION_ORBITS_COARSE = 20


def bifurcation(inputs: Inputs, *, coarse: bool = False):
    """{drag: (e values in [0, e_max(e)], perigee states, tumbled | chaotic flags)} for drag
    False and True (the Note's Fig. 1) of the first chosen model, in one engine batch; the
    ``coarse`` first stage (BIFURCATION_E_COARSE e values, at most
    BIFURCATION_ORBITS_COARSE perigees, no shadow trajectories: a tenth of the work) flags
    only tumbling."""
    # (only the first model is drawn: the others do not enter the key)
    key = inputs.only(*BIFURCATION).replace(e=0.0, models=(inputs.model,))
    emax = e_max(inputs.e)
    if coarse:
        return _bifurcation(key.replace(strobe_orbits=min(inputs.strobe_orbits,
                                                          BIFURCATION_ORBITS_COARSE)),
                            emax, BIFURCATION_E_COARSE, False)
    return _bifurcation(key, emax, BIFURCATION_E, True)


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


def _bifurcation_computed(inputs: Inputs, emax: float, n_e: int, flag_chaos: bool):
    """Fig. 1's data (see :func:`bifurcation`)."""
    es = np.linspace(0.0, emax, n_e)
    m = inputs.mission()  # (e = 0: each case's e is set by the batch)
    off, on = bifurcation_drag_pair(m.params(), es, inputs.strobe_orbits, m,
                                    model=inputs.model, flag_chaos=flag_chaos)
    return {False: (es, off.states, ~off.regular), True: (es, on.states, ~on.regular)}


_bifurcation = functools.lru_cache(maxsize=64)(_offloaded(_bifurcation_computed))


MAP_ORBITS = 40  # orbits from rest over which the parameter map takes its maxima
MAP_N = 16  # grid points per axis of the parameter map
# its coarse first stage: every 4th point of each axis (0.034 against 0.26 CPU-s)
MAP_COARSE_STRIDE = 4


def parameter_map(inputs: Inputs, *, coarse: bool = False, n: int = MAP_N,
                  orbits: int = MAP_ORBITS):
    """Max |alpha2| [deg] over an n x n grid of (eps_m, eps_L) for the Note's Fig. 2 (the
    first chosen model, the other inputs as given), and the tumbled cells. The ``coarse``
    first stage computes every MAP_COARSE_STRIDE-th point of each axis, each standing for
    the cells up to the next one (a coarse map on the same grid, so that the dashboard
    pushes only new values)."""
    key = inputs.only(*MAP).replace(models=(inputs.model,))
    return _parameter_map(key, MAP_COARSE_STRIDE if coarse else 1, n, orbits)


def _parameter_map_computed(inputs: Inputs, stride: int, n: int, orbits: int):
    """Fig. 2's data (see :func:`parameter_map`)."""
    xs, ys = np.linspace(0.2, 1.0, n), np.linspace(0.01, 0.3, n)
    m = inputs.replace(eps_m=0.5, eps_L=0.05).mission()
    # the map shows peaks and tumbling only: no shadow trajectories (half the work)
    res = tm.parameter_map(m.params(), ("eps_m", xs[::stride]), ("eps_L", ys[::stride]),
                           orbits, model=inputs.model, drag=m if inputs.drag else None,
                           flag_chaos=False)
    amax = np.where(res["tumbled"], np.nan, res["amax2"] * DEG)
    tumbled = res["tumbled"]
    if stride > 1:
        amax, tumbled = (np.repeat(np.repeat(a, stride, 0), stride, 1)[:n, :n]
                         for a in (amax, tumbled))
    return xs, ys, amax, tumbled


_parameter_map = functools.lru_cache(maxsize=32)(_offloaded(_parameter_map_computed))


def drag_summary(inputs: Inputs):
    """Density profile, probe altitudes and steady pitch on a circular orbit [deg]."""
    return _drag_summary(inputs.only(*DRAG).replace(e=0.0))


@functools.lru_cache(maxsize=64)
def _drag_summary(inputs: Inputs):
    m = inputs.mission()
    h = np.linspace(90e3, 250e3, 161)
    rho = m.atmosphere.density(h)
    rows = []
    for label, model in (("Note's model", "note"), ("consistent (tidal)", "tidal")):
        small = tm.steady_pitch_small(m, model)
        try:
            eq = tm.steady_pitch(m, model)
            eqd = (eq.alpha1 * DEG, eq.alpha2 * DEG)
        except ValueError:
            eqd = (np.nan, np.nan)
        rows.append((label, small.alpha1 * DEG, small.alpha2 * DEG, *eqd))
    ratios = {f: tm.steady_ratio(m, f) for f in ("printed", "note", "consistent")}
    alts = (m.probe_perigee_altitude + m.L2, m.probe_perigee_altitude)
    H_local = float(m.atmosphere.scale_height(m.probe_perigee_altitude))
    try:
        budget = tm.drag_budget(m, "tidal")
    except ValueError:  # no steady pitch: no budget
        budget = None
    return h / 1e3, rho, alts, tuple(rows), ratios, H_local, budget


def lumped(inputs: Inputs):
    """The lumped-mass tether's run (:func:`tethermodel.lumped.simulate`) from the history's
    start (rest, or the rigid release angles alpha1(0), alpha2(0)) with the initial roll."""
    return _lumped(inputs.only(*HISTORY, *TETHER))


def _lumped_computed(inputs: Inputs):
    """The lumped run of :func:`lumped` (on the cluster when there is one)."""
    m = inputs.mission()
    y0 = (inputs.alpha1_0 / DEG, inputs.alpha2_0 / DEG, 0.0, 0.0)
    rigid = any(y0)
    return tm.lumped.simulate(m, inputs.orbits, beads=inputs.beads,
                              start="rigid" if rigid else "rest",
                              y0=y0 if rigid else (0.0, 0.0, 0.0, 0.0),
                              beta0=(inputs.beta0 / DEG,) * 2, drag=inputs.drag,
                              rotating_air=inputs.rotating_air)


_lumped = functools.lru_cache(maxsize=8)(_offloaded(_lumped_computed))


def lumped_modes(inputs: Inputs):
    """(lumped ChainModes, the rigid exact omega1, omega2) at e = 0."""
    return _lumped_modes(inputs.only("eps_m", "eps_L", "probe_altitude", "tether_density",
                                     "youngs_modulus", "beads"))


@functools.lru_cache(maxsize=16)
def _lumped_modes(inputs: Inputs):
    m = inputs.mission()
    return tm.lumped.modes(m, inputs.beads), tuple(tm.modes(m.params(), "exact").omega)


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

