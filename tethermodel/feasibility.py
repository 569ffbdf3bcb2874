"""Feasibility in SI: an altitude sweep of the lower probe against stated limits
(docs/drag.md Sec. 9).

"Bounded" (no tumbling, a taut tether) is not a design criterion: it accepts an 89 deg lower
link. :func:`feasibility` judges each altitude by the pitch and the tensions a design review
sets (defaults: 20 deg, tensions above 20% of their steady values), from a start at the drag
equilibrium (as a slow deployment leaves the system) or from rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from . import models
from .eom import tensions_along
from .linear import modes
from .maps import history
from .mission import LOWEST_PROBE_ALTITUDE, R_EARTH, Mission
from .models import NONLINEAR_MODELS
from .params import check_orbits, check_range, check_type
from .steady import steady_pitch

DEG = 180 / math.pi
SAMPLES_PER_PERIOD = 10  # of the fastest mode, for the tensions' extremes (at least 100/orbit)


@dataclass(frozen=True)
class Altitude:
    """One altitude of the sweep [deg, km, N].

    Attributes
    ----------
    probe_altitude : float
        Lower probe's perigee altitude when hanging straight [km].
    alpha1_steady, alpha2_steady : float
        Drag equilibrium on a circular orbit at that altitude [deg] (NaN if none).
    peak1, peak2 : float
        Max |alpha1|, |alpha2| over the run [deg].
    swing1, swing2 : float
        Max |alpha_j - alpha_j steady| over the run: the oscillation about the
        equilibrium [deg].
    altitude1, altitude2 : tuple of float
        (steady at perigee, min, max) altitude of probe 1 and probe 2 over the run [km].
    tension1, tension2 : tuple of float
        (min, max) tension of the upper and lower links over the run [N].
    passed : bool
    reason : str
        Why it failed (every limit it broke, with the numbers), or "" when it passed.
    """

    probe_altitude: float
    alpha1_steady: float
    alpha2_steady: float
    peak1: float
    peak2: float
    swing1: float
    swing2: float
    altitude1: tuple[float, float, float]
    altitude2: tuple[float, float, float]
    tension1: tuple[float, float]
    tension2: tuple[float, float]
    passed: bool
    reason: str


@dataclass(frozen=True)
class Feasibility:
    """An altitude sweep (:func:`feasibility`).

    Attributes
    ----------
    rows : tuple of Altitude
        From the highest altitude down.
    lowest : float
        Lowest altitude of the passing band that starts at the top of the sweep [km]; NaN
        when the top fails.
    criterion : str
        The limits, in words (what "feasible" means here).
    """

    rows: tuple[Altitude, ...]
    lowest: float
    criterion: str


def altitude_run(mission: Mission, model: str, orbits: int, start: str, max_pitch: float,
                 min_fraction: float, offset=(0.0, 0.0, 0.0, 0.0)) -> Altitude:
    """One altitude of :func:`feasibility`: the run from the start (plus ``offset`` [rad,
    rad, -, -]) and its verdict (the Monte Carlo runs its samples by it)."""
    h0 = mission.probe_perigee_altitude / 1e3
    nan3 = (math.nan,) * 3
    try:
        eq = steady_pitch(mission, model)
    except ValueError:
        return Altitude(h0, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, nan3,
                        nan3, (math.nan,) * 2, (math.nan,) * 2, False,
                        "no drag equilibrium with |alpha| < 90 deg")
    s1, s2 = eq.alpha1, eq.alpha2
    p, d = mission.params(), mission.drag()
    # steady tensions (circular orbit at this perigee), the reference of the slack limit
    c = replace(mission, e=0.0)
    pc, dc = c.params(), c.drag()
    ys = np.array([s1, s2, 0.0, 0.0])
    t_steady = np.array(tensions_along(model, pc, 0.0, ys, dc), dtype=float) * c.tension_unit
    ppo = max(100, math.ceil(SAMPLES_PER_PERIOD * max(modes(p, model).omega)))
    y0 = np.asarray(offset, float) + ((s1, s2, 0.0, 0.0) if start == "steady" else 0.0)
    theta, y = history(p, orbits, points_per_orbit=ppo, model=model, drag=d, y0=y0)
    y = y.T
    r = mission.p / (1 + mission.e * np.cos(theta))
    h1 = r - R_EARTH - mission.L1 * np.cos(y[0])  # docs/drag.md Sec. 2
    h2 = h1 - mission.L2 * np.cos(y[1])
    rp = mission.p / (1 + mission.e)
    h1s = rp - R_EARTH - mission.L1 * math.cos(s1)
    h2s = h1s - mission.L2 * math.cos(s2)
    finite = bool(np.all(np.isfinite(y)))
    if finite:
        t1, t2 = (np.asarray(t, dtype=float) * mission.tension_unit
                  for t in tensions_along(model, p, theta, y, d))
    else:
        t1 = t2 = np.full(theta.shape, np.nan)
    peak = np.max(np.abs(y[:2]), axis=1) * DEG
    swing = np.max(np.abs(y[:2] - np.array([[s1], [s2]])), axis=1) * DEG
    reasons = []
    if not finite or np.max(peak) > 90:
        reasons.append("tumbled (|alpha| > 90 deg)")
    for j, (pk, tj, ts) in enumerate(zip(peak, (t1, t2), t_steady, strict=True), start=1):
        if pk > max_pitch and finite and np.max(peak) <= 90:
            reasons.append(f"peak |alpha{j}| {pk:.1f} deg > {max_pitch:g} deg")
        if finite and np.min(tj) < min_fraction * ts:
            reasons.append(f"min T{j} {np.min(tj):.3g} N < {min_fraction:g} x steady "
                           f"{ts:.3g} N")
    return Altitude(h0, s1 * DEG, s2 * DEG, float(peak[0]), float(peak[1]), float(swing[0]),
                    float(swing[1]), _span(h1s, h1), _span(h2s, h2),
                    (float(np.min(t1)), float(np.max(t1))),
                    (float(np.min(t2)), float(np.max(t2))), not reasons, "; ".join(reasons))


def _span(steady: float, h: np.ndarray) -> tuple[float, float, float]:
    """(steady, min, max) altitude [km] from altitudes [m]."""
    return steady / 1e3, float(np.min(h)) / 1e3, float(np.max(h)) / 1e3


def feasibility(mission: Mission, model: str = "tidal", *, max_pitch_deg: float = 20.0,
                min_tension_fraction: float = 0.2, orbits: int = 20, start: str = "steady",
                top: float = 150e3, bottom: float = 100e3, step: float = 2e3) -> Feasibility:
    """Feasibility of the mission over an altitude sweep of the lower probe.

    Each altitude (the orbiter's perigee moving with the probe, everything else kept) runs
    ``orbits`` orbits with drag on the fast engine (tensions from
    :func:`tethermodel.eom.tensions`, sampled at least 10 times per period of the fastest
    mode) and passes when no link's pitch exceeds ``max_pitch_deg`` and neither tension
    falls below ``min_tension_fraction`` of its steady value.

    Parameters
    ----------
    mission : Mission
    model : {"tidal", "exact", "note"}
    max_pitch_deg : float
        Largest |alpha1|, |alpha2| allowed [deg].
    min_tension_fraction : float
        Smallest tension allowed, as a fraction of the link's steady tension [-].
    orbits : int
        Length of each run [orbits].
    start : {"steady", "rest"}
        Released at the drag equilibrium (a slow deployment) or hanging straight at rest.
    top, bottom, step : float
        The sweep of the lower probe's perigee altitude, from ``top`` down [m].

    Returns
    -------
    Feasibility
    """
    check_type("mission", mission, Mission)
    models.get(model, NONLINEAR_MODELS)
    if start not in ("steady", "rest"):
        raise ValueError(f"start must be 'steady' or 'rest', got {start!r}")
    max_pitch = check_range("max_pitch_deg", max_pitch_deg, 0.0, 90.0, hi_open=False)
    fraction = check_range("min_tension_fraction", min_tension_fraction, 0.0, 1.0,
                           lo_open=False)
    orbits = check_orbits(orbits)
    top = check_range("top", top, LOWEST_PROBE_ALTITUDE, 2e6, lo_open=False, hi_open=False)
    bottom = check_range("bottom", bottom, LOWEST_PROBE_ALTITUDE, top, lo_open=False,
                         hi_open=False)
    step = check_range("step", step, 0.0, 1e6)
    n = int(math.floor((top - bottom) / step + 1e-9)) + 1
    if n > 1000:
        raise ValueError(f"the sweep has {n} altitudes; at most 1000 (a larger step)")
    rows = tuple(altitude_run(mission.with_probe_altitude(top - i * step), model, orbits,
                              start, max_pitch, fraction) for i in range(n))
    lowest = math.nan
    for row in rows:
        if not row.passed:
            break
        lowest = row.probe_altitude
    origin = "the drag equilibrium" if start == "steady" else "rest"
    criterion = (f"{model} model, {orbits} orbits from {origin} at e = {mission.e:g}: "
                 f"|alpha1|, |alpha2| <= {max_pitch:g} deg and both tensions >= "
                 f"{fraction:g} x their steady values")
    return Feasibility(rows, lowest, criterion)
