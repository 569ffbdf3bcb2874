"""Model results for the views, cached on plain values (no Panel import here)."""

from __future__ import annotations

import functools

import numpy as np

import tethermodel as tm
from tethermodel.asymptotics import approximation, approximation_error
from tethermodel.maps import bifurcation_drag_pair

from .state import make_mission

DEG = 180 / np.pi
MODELS_E0 = ("note", "tidal", "exact")


@functools.lru_cache(maxsize=256)
def history(model: str, eps_m: float, eps_L: float, e: float, H: float, atmosphere: str,
            probe_altitude: float, drag: bool, orbits: int, a10: float, a20: float):
    """(orbits axis, alpha1 [deg], alpha2 [deg]) on the fast engine."""
    m = make_mission(eps_m, eps_L, e, H, atmosphere, probe_altitude)
    th, y = tm.history(m.params(), orbits, points_per_orbit=100, model=model,
                       drag=m if drag else None, y0=(a10 / DEG, a20 / DEG, 0.0, 0.0))
    return th / (2 * np.pi), y[:, 0] * DEG, y[:, 1] * DEG


@functools.lru_cache(maxsize=256)
def approx(name: str, eps_m: float, eps_L: float, e: float, orbits: int):
    """(orbits axis, alpha1 [deg], alpha2 [deg], error dict) of an approximation, its error
    against the engine's numerics of Eq. (5) from rest without drag."""
    p = tm.Params(eps_m, eps_L, e)
    th, y = tm.history(p, orbits, points_per_orbit=100, model="note-linear")
    a1, a2 = approximation(name, p, th)
    err = approximation_error(name, p, reference=(th, y[:, 0], y[:, 1])) if e > 0 else None
    return th / (2 * np.pi), a1 * DEG, a2 * DEG, err


@functools.lru_cache(maxsize=256)
def modes_rows(eps_m: float, eps_L: float, lam: float):
    """Eigen-analysis rows: model, omega1, omega2, ratio1, ratio2."""
    p = tm.Params(eps_m, eps_L, lam=lam)
    rows = []
    for model in MODELS_E0:
        m = tm.modes(p, model)
        rows.append((model, *m.omega, *m.ratio))
    a = tm.modes_approx(p)
    rows.append(("Note Eqs. (8)-(9)", *a.omega, *a.ratio))
    return tuple(rows)


@functools.lru_cache(maxsize=64)
def omega_curves(eps_m: float, lam: float):
    """eps_L grid and {model: (omega1, omega2)} on it."""
    grid = np.geomspace(0.005, 0.5, 40)
    out = {}
    for model in MODELS_E0:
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


@functools.lru_cache(maxsize=64)
def bifurcation(model: str, eps_m: float, eps_L: float, H: float, atmosphere: str,
                probe_altitude: float, strobe_orbits: int, emax: float,
                n_e: int = BIFURCATION_E, flag_chaos: bool = True):
    """{drag: (n_e e values in [0, emax], perigee states, tumbled | chaotic flags)} for
    drag False and True (the Note's Fig. 1), in one engine batch; without ``flag_chaos``
    (no shadow trajectories: half the work) only tumbling is flagged."""
    es = np.linspace(0.0, emax, n_e)
    m = make_mission(eps_m, eps_L, 0.0, H, atmosphere, probe_altitude)
    off, on = bifurcation_drag_pair(m.params(), es, strobe_orbits, m, model=model,
                                    flag_chaos=flag_chaos)
    return {False: (es, off.states, ~off.regular), True: (es, on.states, ~on.regular)}


MAP_ORBITS = 40  # orbits from rest over which the parameter map takes its maxima
MAP_N = 16  # grid points per axis of the parameter map
# its coarse first stage: every 4th point of each axis (0.034 against 0.26 CPU-s)
MAP_COARSE_STRIDE = 4


@functools.lru_cache(maxsize=32)
def parameter_map(model: str, e: float, H: float, atmosphere: str, probe_altitude: float,
                  drag: bool, stride: int = 1, n: int = MAP_N, orbits: int = MAP_ORBITS):
    """Max |alpha2| [deg] over an n x n grid of (eps_m, eps_L) for the Note's Fig. 2, and
    the irregular cells. With ``stride`` > 1 only every stride-th point of each axis is
    computed and stands for the cells up to the next one (a coarse map on the same grid,
    so that the dashboard pushes only new values)."""
    xs, ys = np.linspace(0.2, 1.0, n), np.linspace(0.01, 0.3, n)
    m = make_mission(0.5, 0.05, e, H, atmosphere, probe_altitude)
    # the map shows peaks and tumbling only: no shadow trajectories (half the work)
    res = tm.parameter_map(m.params(), ("eps_m", xs[::stride]), ("eps_L", ys[::stride]),
                           orbits, model=model, drag=m if drag else None, flag_chaos=False)
    amax = np.where(res["tumbled"], np.nan, res["amax2"] * DEG)
    tumbled = res["tumbled"]
    if stride > 1:
        amax, tumbled = (np.repeat(np.repeat(a, stride, 0), stride, 1)[:n, :n]
                         for a in (amax, tumbled))
    return xs, ys, amax, tumbled


@functools.lru_cache(maxsize=64)
def drag_summary(eps_m: float, eps_L: float, H: float, atmosphere: str, probe_altitude: float):
    """Density profile, probe altitudes and steady pitch on a circular orbit [deg]."""
    m = make_mission(eps_m, eps_L, 0.0, H, atmosphere, probe_altitude)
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
    return h / 1e3, rho, alts, tuple(rows), ratios, H_local
