"""Uncertainty of the mission's answers: sensitivities of the steady pitch at the operating
point, and a Monte Carlo envelope of the runs (docs/drag.md Sec. 10).

Both vary what a design review cannot pin down: the air's density (space weather, model
error: a factor on any atmosphere, :class:`tethermodel.atmosphere.Scaled`), the drag
coefficients, the tether's diameter, the scale height, and the state the probes are
released in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from . import models
from .atmosphere import Exponential, Scaled
from .feasibility import altitude_run
from .mission import Mission
from .models import NONLINEAR_MODELS
from .params import check_orbits, check_range, check_type
from .steady import steady_pitch

DEG = 180 / math.pi
SENSITIVITY_STEP = 1e-3  # relative step of the central differences (error O(step^2))
PERCENTILES = (5.0, 50.0, 95.0)
MAX_SAMPLE_ORBITS = 200_000  # samples x orbits of one Monte Carlo (about 2-3 minutes)


@dataclass(frozen=True)
class Sensitivities:
    """Logarithmic sensitivities of the steady pitch: d alpha_j / d ln x [deg] (a 10% rise
    of x moves alpha_j by a tenth of it), each a pair (alpha1, alpha2).

    Attributes
    ----------
    alpha1, alpha2 : float
        The operating point: the steady pitch [deg].
    density, cd_tether, cd_probe, tether_diameter : tuple of float
        With respect to the density (every altitude alike), the tether's and the probes'
        drag coefficients and the tether's diameter [deg].
    scale_height : tuple of float
        With respect to the scale height H at fixed density at the lower probe [deg]; NaN
        for an atmosphere that is not exponential (its H is not a parameter).
    model : str
    """

    alpha1: float
    alpha2: float
    density: tuple[float, float]
    cd_tether: tuple[float, float]
    cd_probe: tuple[float, float]
    tether_diameter: tuple[float, float]
    scale_height: tuple[float, float]
    model: str


def sensitivities(mission: Mission, model: str = "tidal") -> Sensitivities:
    """d alpha / d ln x of the steady pitch (:func:`tethermodel.steady_pitch`, a circular
    orbit at the mission's perigee) by central differences of relative step
    SENSITIVITY_STEP.

    Parameters
    ----------
    mission : Mission
    model : {"tidal", "exact", "note"}

    Returns
    -------
    Sensitivities
    """
    check_type("mission", mission, Mission)
    models.get(model, NONLINEAR_MODELS)
    m = mission
    base = steady_pitch(m, model)
    h = SENSITIVITY_STEP

    def slope(vary) -> tuple[float, float]:
        up, down = steady_pitch(vary(math.exp(h)), model), steady_pitch(vary(math.exp(-h)),
                                                                          model)
        return ((up.alpha1 - down.alpha1) / (2 * h) * DEG,
                (up.alpha2 - down.alpha2) / (2 * h) * DEG)

    atm = m.atmosphere
    if isinstance(atm, Exponential):
        at = m.probe_perigee_altitude  # the density at the lower probe stays
        rho = float(atm.density(at))
        height = slope(lambda f: replace(m, atmosphere=Exponential(rho, at, atm.H * f)))
    else:
        height = (math.nan, math.nan)
    return Sensitivities(
        base.alpha1 * DEG, base.alpha2 * DEG,
        slope(lambda f: replace(m, atmosphere=Scaled(atm, f))),
        slope(lambda f: replace(m, cd_tether=m.cd_tether * f)),
        slope(lambda f: replace(m, cd_probe=m.cd_probe * f)),
        slope(lambda f: replace(m, tether_diameter=m.tether_diameter * f)),
        height, model)


# the Monte Carlo's results per sample: name -> (unit, what of the run it is)
METRICS = {
    "peak1": ("deg", "peak |alpha1|"), "peak2": ("deg", "peak |alpha2|"),
    "tension1_min": ("N", "min T1"), "tension1_max": ("N", "max T1"),
    "tension2_min": ("N", "min T2"), "tension2_max": ("N", "max T2"),
    "probe2_min": ("km", "lowest altitude of the lower probe"),
    "probe2_max": ("km", "highest altitude of the lower probe"),
}


@dataclass(frozen=True)
class MonteCarlo:
    """A Monte Carlo of the mission's runs.

    Attributes
    ----------
    metrics : dict
        :data:`METRICS` name -> ndarray (samples,) in its unit (NaN: no equilibrium, or
        tumbled).
    draws : dict
        ``density``, ``cd_tether``, ``cd_probe``, ``tether_diameter``: each sample's
        factor [-]; ``alpha1``, ``alpha2`` [deg], ``dalpha1``, ``dalpha2`` [deg per rad of
        true anomaly]: its release offsets.
    passed : ndarray of bool
        Each sample against the criterion.
    criterion : str
    """

    metrics: dict
    draws: dict
    passed: np.ndarray
    criterion: str

    @property
    def samples(self) -> int:
        """Number of samples [-]."""
        return int(self.passed.size)

    def envelope(self, name: str) -> tuple[float, float, float]:
        """The 5th, 50th and 95th percentiles of metric ``name`` over the samples that
        ran (NaN when none did)."""
        v = self.metrics[name]
        v = v[np.isfinite(v)]
        return tuple(float(x) for x in np.percentile(v, PERCENTILES)) if v.size else (
            (math.nan,) * 3)

    @property
    def pass_fraction(self) -> float:
        """Fraction of the samples that pass the criterion [-]."""
        return float(np.mean(self.passed))


def monte_carlo(mission: Mission, model: str = "tidal", *, samples: int = 200,
                orbits: int = 20, density_sigma: float = 0.3, cd_sigma: float = 0.1,
                diameter_sigma: float = 0.05, angle_sigma_deg: float = 1.0,
                rate_sigma_deg: float = 1.0, start: str = "steady", seed: int = 0,
                max_pitch_deg: float = 20.0, min_tension_fraction: float = 0.2
                ) -> MonteCarlo:
    """Runs of the mission with uncertain air, drag coefficients, tether and release.

    Each sample multiplies the density, each drag coefficient and the tether diameter by a
    log-normal factor (median 1, ``*_sigma`` the standard deviation of its logarithm) and
    releases the probes at the start (the drag equilibrium, or rest) plus normal offsets of
    the angles and rates; it runs ``orbits`` orbits as a :func:`tethermodel.feasibility`
    altitude does and is judged by the same criterion.

    Parameters
    ----------
    mission : Mission
    model : {"tidal", "exact", "note"}
    samples : int
        Number of runs, 1 ... (MAX_SAMPLE_ORBITS / orbits).
    orbits : int
    density_sigma, cd_sigma, diameter_sigma : float
        Standard deviations of the logarithms of the factors [-], >= 0 (0.3: about 30%).
    angle_sigma_deg : float
        Standard deviation of each release angle's offset [deg].
    rate_sigma_deg : float
        Standard deviation of each release rate's offset [deg per rad of true anomaly].
    start : {"steady", "rest"}
    seed : int
        Seed of the random draws (the same seed gives the same samples).
    max_pitch_deg, min_tension_fraction : float
        The criterion, as for :func:`tethermodel.feasibility`.

    Returns
    -------
    MonteCarlo
    """
    check_type("mission", mission, Mission)
    models.get(model, NONLINEAR_MODELS)
    if start not in ("steady", "rest"):
        raise ValueError(f"start must be 'steady' or 'rest', got {start!r}")
    orbits = check_orbits(orbits)
    limit = MAX_SAMPLE_ORBITS // orbits
    n = check_range("samples", samples, 0.0, math.inf)
    if n != int(n) or not 1 <= n <= limit:
        raise ValueError(f"samples must be a whole number in [1, {limit}] (samples x orbits "
                         f"<= {MAX_SAMPLE_ORBITS}, about 2-3 minutes), got {samples!r}")
    n = int(n)
    sig = {name: check_range(name, value, 0.0, 3.0, lo_open=False, hi_open=False)
           for name, value in (("density_sigma", density_sigma), ("cd_sigma", cd_sigma),
                               ("diameter_sigma", diameter_sigma))}
    angle = check_range("angle_sigma_deg", angle_sigma_deg, 0.0, 45.0, lo_open=False,
                        hi_open=False)
    rate = check_range("rate_sigma_deg", rate_sigma_deg, 0.0, 45.0, lo_open=False,
                       hi_open=False)
    max_pitch = check_range("max_pitch_deg", max_pitch_deg, 0.0, 90.0, hi_open=False)
    fraction = check_range("min_tension_fraction", min_tension_fraction, 0.0, 1.0,
                           lo_open=False)
    rng = np.random.default_rng(int(check_range("seed", seed, 0, 2**63, lo_open=False)))
    draws = {"density": np.exp(sig["density_sigma"] * rng.standard_normal(n)),
             "cd_tether": np.exp(sig["cd_sigma"] * rng.standard_normal(n)),
             "cd_probe": np.exp(sig["cd_sigma"] * rng.standard_normal(n)),
             "tether_diameter": np.exp(sig["diameter_sigma"] * rng.standard_normal(n)),
             "alpha1": angle * rng.standard_normal(n), "alpha2": angle * rng.standard_normal(n),
             "dalpha1": rate * rng.standard_normal(n), "dalpha2": rate * rng.standard_normal(n)}
    m = mission
    metrics = {name: np.full(n, math.nan) for name in METRICS}
    passed = np.zeros(n, dtype=bool)
    for i in range(n):
        mi = replace(m, atmosphere=Scaled(m.atmosphere, float(draws["density"][i])),
                     cd_tether=m.cd_tether * draws["cd_tether"][i],
                     cd_probe=m.cd_probe * draws["cd_probe"][i],
                     tether_diameter=m.tether_diameter * draws["tether_diameter"][i])
        offset = np.array([draws[k][i] for k in ("alpha1", "alpha2", "dalpha1",
                                                  "dalpha2")]) / DEG
        row = altitude_run(mi, model, orbits, start, max_pitch, fraction, offset)
        passed[i] = row.passed
        ran = math.isfinite(row.peak1) and max(row.peak1, row.peak2) <= 90
        if ran:  # (a tumbled run's extremes mean nothing)
            for name, value in zip(METRICS, (row.peak1, row.peak2, *row.tension1,
                                             *row.tension2, *row.altitude2[1:]), strict=True):
                metrics[name][i] = value
    origin = "the drag equilibrium" if start == "steady" else "rest"
    criterion = (f"{model} model, {orbits} orbits from {origin} at e = {m.e:g}: |alpha1|, "
                 f"|alpha2| <= {max_pitch:g} deg and both tensions >= {fraction:g} x their "
                 "steady values")
    return MonteCarlo(metrics, draws, passed, criterion)


