"""The Note's idealisations released: the lumped tether beside the rigid tidal and exact
models for one mission, each lumped figure with its resolution estimate (docs/lumped.md
Sec. 9); the claims' rows on the tether read it (:mod:`tethermodel.claims`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .envelope import band_cut, envelope_peak
from .lumped import BEADS, MAX_BEADS, ROLL_INCLINATIONS, forced_roll, modes
from .lumped import simulate as lumped_simulate
from .lumped.discretise import check_beads
from .lumped.figures import steady_angles
from .maps import history
from .mission import Mission
from .params import check_type
from .simulate import IntegrationError
from .steady import steady_pitch

RIGID_ERROR = 0.10  # the rigid models' error that the stiffness search looks for
RELEASE_E = 0.005  # the eccentricity of the issue-17 comparison (the Note's small e)
# [Pa], the search's bracket: at 1 GPa the default tether stretches 16 km (at 0.1 GPa it
# would stretch more than its length: no hanging equilibrium)
STIFFNESS_RANGE = (1e9, 1e12)


@dataclass(frozen=True)
class Release:
    """The Note's idealisations released, for one mission (docs/lumped.md Sec. 9): each
    quantity as {"tidal", "exact", "lumped"} (rigid models: massless, inelastic, planar).
    The lumped model has exact gravity, so "exact" is its like-for-like rigid model.

    Attributes
    ----------
    peak_free, peak_drag : dict of (float, float)
        Envelope peak of |alpha1|, |alpha2| (:func:`tethermodel.envelope.envelope_peak`)
        from rest over ``orbits`` at e = RELEASE_E, without drag and with the mission's
        drag [deg].
    steady : dict of (float, float)
        Steady drag pitch alpha1, alpha2 on the circular orbit [deg].
    stretch : float
        Static stretch of the whole tether, hanging without drag [m].
    bounce_period : float
        Period of the slowest axial mode [s].
    bow : float
        Bow angle at probe 1 in the steady drag state (the tangent at the probe) [deg].
    roll : dict
        Inclination [deg] -> the larger of the two links' roll forced at the orbital
        frequency with rotating air (:func:`forced_roll`) [deg].
    roll_peak : dict
        Inclination [deg] -> peak |beta| over both links from the steady state in
        non-rotating air's place, start-up ringing included [deg].
    critical_modulus : float
        The modulus E below which the rigid exact model's peak angles without drag are off by
        more than RIGID_ERROR [Pa] (NaN: off by more at every E of STIFFNESS_RANGE; 0: never).
    resolution : dict
        The lumped figures' resolution estimates: the larger change of each quantity
        ("peak_free", "peak_drag", "steady" as pairs [deg], "bow" [deg], "stretch" [m])
        from runs at half and at twice the beads, and of the forced "roll" [deg] from half
        the beads (for a figure converging at second order, an upper bound of its error).
    orbits, beads : int
    """

    peak_free: dict
    peak_drag: dict
    steady: dict
    stretch: float
    bounce_period: float
    bow: float
    roll: dict
    roll_peak: dict
    critical_modulus: float
    resolution: dict
    orbits: int
    beads: int


def _peaks(mission: Mission, theta, alpha1, alpha2) -> tuple[float, float]:
    """Envelope peaks of |alpha1|, |alpha2| [deg] of a history over whole orbits, split at
    the mission's :func:`~tethermodel.envelope.band_cut`."""
    cut, span = band_cut(mission.params()), float(theta[-1] - theta[0])
    return tuple(math.degrees(sum(envelope_peak(a, span, cut))) for a in (alpha1, alpha2))


def _lumped_peaks(mission: Mission, orbits: int, **kw) -> tuple[float, float]:
    r = lumped_simulate(mission, orbits, **kw)
    return _peaks(mission, r.theta, r.alpha1, r.alpha2)


def _rigid_peaks(mission: Mission, orbits: int, model: str, drag: bool) -> tuple[float, float]:
    """Envelope peaks of |alpha1|, |alpha2| [deg] of a rigid model from rest, sampled 200
    times an orbit, on the engine (its tests hold it to scipy's DOP853)."""
    theta, y = history(mission.params(), orbits, model=model, points_per_orbit=200,
                       drag=mission.drag() if drag else None)
    return _peaks(mission, theta, y[:, 0], y[:, 1])


def _lumped_figures(mission: Mission, orbits: int, beads: int, free_roll, rolls=True) -> dict:
    """The lumped model's figures of :class:`Release` at one resolution (the rolls only
    if ``rolls``)."""
    m = replace(mission, e=RELEASE_E)
    out = {"peak_free": _lumped_peaks(m, orbits, beads=beads, drag=False),
           "peak_drag": _lumped_peaks(m, orbits, beads=beads)}
    circ = replace(mission, e=0.0)
    s = steady_angles(mission, beads)
    out["steady"] = (float(s.alpha1[0]) * 180 / math.pi, float(s.alpha2[0]) * 180 / math.pi)
    out["bow"] = float(s.bow1[0]) * 180 / math.pi
    hanging = steady_angles(mission, beads, drag=False)
    out["stretch"] = float(hanging.stretch1[0] + hanging.stretch2[0])
    out["roll"], out["roll_peak"] = {}, {}
    for i in ROLL_INCLINATIONS if rolls else ():
        r = lumped_simulate(replace(circ, inclination=math.radians(i)), orbits, beads=beads,
                     start="steady", rotating_air=True)
        out["roll"][i] = max(forced_roll(r, free_roll)) * 180 / math.pi
        out["roll_peak"][i] = float(max(np.max(np.abs(r.beta1)),
                                        np.max(np.abs(r.beta2)))) * 180 / math.pi
    return out


def release(mission: Mission, orbits: int = 10, beads: int = BEADS) -> Release:
    """The lumped model beside the rigid tidal and exact models (issue 17 item 5), with each
    lumped figure's resolution estimate (issue 26).

    Parameters
    ----------
    mission : Mission
        Its eccentricity is replaced by RELEASE_E for the peaks and by 0 for the equilibria.
    orbits : int
        Orbits of each run [-].
    beads : int
        Interior beads per link [-], at least 2 (the estimate runs half as many).
    """
    check_type("mission", mission, Mission)
    beads = check_beads(beads)
    if beads < 2:
        raise ValueError("release needs beads >= 2 (its resolution estimate halves them)")
    m = replace(mission, e=RELEASE_E)
    rigid = ("tidal", "exact")
    peak_free, peak_drag = {}, {}
    for k in rigid:
        peak_free[k] = _rigid_peaks(m, orbits, k, drag=False)
        peak_drag[k] = _rigid_peaks(m, orbits, k, drag=True)
    steady = {k: tuple(float(a) * 180 / math.pi for a in steady_pitch(mission, k))
              for k in rigid}
    md = modes(mission, beads)
    free_roll = md.omega[md.kind == "roll"]
    fine = _lumped_figures(mission, orbits, beads, free_roll)
    coarse = _lumped_figures(mission, orbits, beads // 2, free_roll)
    finer = _lumped_figures(mission, orbits, min(2 * beads, MAX_BEADS), free_roll, rolls=False)
    # the larger change either way: a peak over a run need not converge monotonically
    resolution = {k: tuple(max(abs(a - b), abs(a - c)) for a, b, c in zip(
        fine[k], coarse[k], finer[k], strict=True)) for k in ("peak_free", "peak_drag", "steady")}
    resolution.update({k: max(abs(fine[k] - coarse[k]), abs(fine[k] - finer[k]))
                       for k in ("bow", "stretch")})
    resolution["roll"] = max(abs(fine["roll"][i] - coarse["roll"][i]) for i in ROLL_INCLINATIONS)
    peak_free["lumped"], peak_drag["lumped"] = fine["peak_free"], fine["peak_drag"]
    steady["lumped"] = fine["steady"]

    def error(E: float) -> float:
        try:
            p = _lumped_peaks(replace(m, youngs_modulus=E), orbits, beads=beads, drag=False)
        except IntegrationError:  # too soft to hang (or to integrate): far from rigid
            return math.inf
        return max(abs(p[j] / peak_free["exact"][j] - 1) for j in range(2)) - RIGID_ERROR

    lo, hi = STIFFNESS_RANGE
    if error(hi) > 0:
        critical = math.nan
    elif error(lo) <= 0:
        critical = 0.0
    else:
        for _ in range(8):  # bisection in log E: within a factor 10^(4/256) ~ 1.04
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if error(mid) > 0 else (lo, mid)
        critical = math.sqrt(lo * hi)
    return Release(peak_free=peak_free, peak_drag=peak_drag, steady=steady,
                   stretch=fine["stretch"],
                   bounce_period=float(2 * math.pi / (md.omega[md.kind == "axial"][0]
                                                      * replace(mission, e=0.0).orbital_rate)),
                   bow=fine["bow"], roll=fine["roll"], roll_peak=fine["roll_peak"],
                   critical_modulus=critical, resolution=resolution, orbits=orbits,
                   beads=beads)
