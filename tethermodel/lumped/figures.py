"""The chain's figures that a review reads: the steady drag pitch and bow with their
resolution estimates (docs/lumped.md Sec. 6), a run's peaks and extremes (whose estimates
the dashboard computes from runs at the same neighbouring bead counts) and the roll forced
by rotating air (Sec. 9)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..envelope import band_cut, envelope_peak
from ..mission import Mission
from ..params import check_type
from ..simulate import IntegrationError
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
    res = larger_change(f, [at(n) for n in neighbours(beads)])
    return SteadyFigures(alpha1=float(f[0]), alpha2=float(f[1]), bow=float(f[2]),
                         resolution=tuple(float(x) for x in res), beads=beads)


def neighbours(beads: int) -> list[int]:
    """The bead counts of a resolution estimate: half and twice ``beads`` within [1,
    MAX_BEADS], without ``beads`` itself (docs/lumped.md Sec. 6)."""
    return sorted({max(1, beads // 2), min(2 * beads, MAX_BEADS)} - {beads})


def larger_change(f, others) -> np.ndarray:
    """Each figure's resolution estimate: its largest absolute change from ``f`` over the
    same figures ``others`` at the :func:`neighbours` bead counts (NaN without any)."""
    f = np.asarray(f, dtype=float)
    if not len(others):
        return np.full(f.shape, np.nan)
    return np.max([np.abs(f - np.asarray(o, dtype=float)) for o in others], axis=0)


# the figures of a run that the Beyond the Note tab states (run_figures), with their units:
# the envelope peaks (orbital band's peak plus fast band's amplitude, tethermodel.envelope),
# then the largest samples of the same five, which the fast modes' phases decide
_PEAKED = ("|alpha1|", "|alpha2|", "|beta1|", "|beta2|", "bow at probe 1")
RUN_FIGURES = (tuple(f"envelope peak {k} [rad]" for k in _PEAKED)
               + tuple(f"largest sample {k} [rad]" for k in _PEAKED)
               + ("least top tension [N]", "greatest top tension [N]",
                  "stretch at the end [m]"))


def run_figures(result: LumpedResult, mission: Mission) -> np.ndarray:
    """The figures of a run that a review reads, in the order of :data:`RUN_FIGURES`: the
    envelope peaks (:func:`tethermodel.envelope.envelope_peak`, split at the
    :func:`~tethermodel.envelope.band_cut` of ``mission``) and the largest samples of
    |alpha1|, |alpha2|, |beta1|, |beta2| and of the bow at probe 1 [rad], the top tension's
    least and greatest [N] and the links' stretch at the run's end [m]."""
    check_type("result", result, LumpedResult)
    check_type("mission", mission, Mission)
    r = result
    cut = band_cut(mission.params())
    span = float(r.theta[-1] - r.theta[0])
    series = (r.alpha1, r.alpha2, r.beta1, r.beta2, r.bow1)
    return np.array([sum(envelope_peak(x, span, cut)) for x in series]
                    + [np.abs(x).max() for x in series]
                    + [r.tension1.min(), r.tension1.max(), r.stretch1[-1] + r.stretch2[-1]])


def run_resolution(run, mission: Mission, beads: int) -> tuple[np.ndarray, np.ndarray]:
    """A run's figures (:func:`run_figures`) and their resolution estimates: the larger
    change at the :func:`neighbours` bead counts (docs/lumped.md Sec. 6).

    Parameters
    ----------
    run : callable
        ``run(n)`` makes the run at n beads per link (a :class:`LumpedResult`), the same
        run in every other respect.
    mission : Mission
        The runs' mission (its band cut splits the envelope peaks).
    beads : int
        The run's beads per link.

    Returns
    -------
    figures, resolution : ndarray
        In the order and units of :data:`RUN_FIGURES`; a resolution is NaN where no
        neighbour runs (a chain the model refuses or cannot follow is left out).
    """
    others = []
    for n in neighbours(check_beads(beads)):
        try:
            others.append(run_figures(run(n), mission))
        except (IntegrationError, ValueError):  # (ChainRefused is a ValueError)
            continue
    f = run_figures(run(beads), mission)
    return f, larger_change(f, others)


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
