"""The chain's figures that a review reads: the steady drag pitch and bow with their
resolution estimates (docs/lumped.md Sec. 6) and the roll forced by rotating air (Sec. 9)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..mission import Mission
from ..params import check_type
from .discretise import BEADS, GRADING, MAX_BEADS, OMEGA_EARTH, check_beads
from .results import LumpedResult
from .run import STEPS_PER_ORBIT, simulate

ROLL_INCLINATIONS = (0.0, 28.5, 51.6, 90.0)  # [deg], equatorial, Cape Canaveral, ISS, polar


@dataclass(frozen=True)
class SteadyFigures:
    """The steady drag state of a lumped chain on the circular orbit, with each figure's
    resolution estimate: its larger change at half and at twice the beads.

    Attributes
    ----------
    alpha1, alpha2, bow : float
        Chord pitch of each link and the bow at probe 1 [rad].
    resolution : tuple of float
        The estimates of alpha1, alpha2 and bow [rad].
    beads : int
    """

    alpha1: float
    alpha2: float
    bow: float
    resolution: tuple
    beads: int


def steady_angles(mission: Mission, beads: int, drag: bool = True,
                   grading: float = GRADING) -> LumpedResult:
    """The static equilibrium on the circular orbit at the perigee radius as a short
    result (alpha, bow, stretch at its first point). It starts at the default steps per
    orbit: at fewer, the start's check of the drag against the beads' inertia
    (:func:`drag_inertia_ratio`) refused low tethers whose statics are fine."""
    return simulate(replace(mission, e=0.0), 0.01, beads=beads, grading=grading,
                    start="steady", drag=drag, steps_per_orbit=STEPS_PER_ORBIT,
                    points_per_orbit=100)


def steady_figures(mission: Mission, beads: int = BEADS,
                   grading: float = GRADING) -> SteadyFigures:
    """The chain's steady drag pitch and bow (:func:`steady_state` at e = 0) with their
    resolution estimates (docs/lumped.md Sec. 6); a static solve costs milliseconds."""
    check_type("mission", mission, Mission)
    beads = check_beads(beads)

    def at(n: int) -> np.ndarray:
        r = steady_angles(mission, n, grading=grading)
        return np.array([r.alpha1[0], r.alpha2[0], r.bow1[0]])

    f = at(beads)
    others = [at(n) for n in {max(1, beads // 2), min(2 * beads, MAX_BEADS)} - {beads}]
    res = np.max([np.abs(f - o) for o in others], axis=0) if others else np.full(3, np.nan)
    return SteadyFigures(alpha1=float(f[0]), alpha2=float(f[1]), bow=float(f[2]),
                         resolution=tuple(float(x) for x in res), beads=beads)


def forced_roll(result: LumpedResult, free=()) -> tuple[float, float]:
    """Amplitudes of the roll forced at the orbital frequency [rad]: |beta_j| of the
    harmonic at once per orbit, fitted by least squares to beta_j(theta) of a run on a
    circular orbit together with a constant and the free roll at each frequency of ``free``
    [n] (lumped.md Sec. 9), so that the start-up ringing does not enter it."""
    th = result.theta
    cols = [np.ones_like(th), np.cos(th), np.sin(th)]
    for w in free:
        cols += [np.cos(w * th), np.sin(w * th)]
    basis = np.column_stack(cols)
    out = []
    for beta in (result.beta1, result.beta2):
        c = np.linalg.lstsq(basis, beta, rcond=None)[0]
        out.append(float(math.hypot(c[1], c[2])))
    return out[0], out[1]


def roll_closed_form(steady_alpha: float, mission: Mission) -> float:
    """The forced roll of a linear chain in air rotating with the Earth [rad]
    (lumped.md Sec. 9): alpha_s (omega_E / n) sin i (1 - (omega_E / n) cos i), from the
    steady pitch alpha_s [rad] of the link in non-rotating air."""
    q = OMEGA_EARTH / mission.orbital_rate
    return steady_alpha * q * math.sin(mission.inclination) * (1 - q * math.cos(
        mission.inclination))
