"""Sensitivities of the steady pitch and the Monte Carlo envelope (issue 16, item 8)."""

from __future__ import annotations

import numpy as np
import pytest

import tethermodel as tm
from tethermodel.atmosphere import USSA1976
from tethermodel.feasibility import altitude_run

M = tm.Mission(e=0.005)


@pytest.fixture(scope="module")
def sens():
    return tm.sensitivities(M)


def test_the_density_sensitivity_is_the_sum_of_the_drag_coefficients(sens):
    """Every drag force is proportional to the density and to its own coefficient, so
    scaling the density is scaling both coefficients: d/d ln rho = d/d ln C_D tether +
    d/d ln C_D probes, to the central differences' O(step^2) (about 1e-6)."""
    for j in (0, 1):
        assert sens.density[j] == pytest.approx(sens.cd_tether[j] + sens.cd_probe[j], rel=1e-5)


def test_the_tether_diameter_acts_as_its_drag_coefficient(sens):
    """The tether's drag goes with C_D d: the two sensitivities are the same number."""
    assert sens.tether_diameter == pytest.approx(sens.cd_tether, rel=1e-8)


def test_the_pitch_responds_linearly_to_small_drag(sens):
    """At 2.5 deg the steady pitch is nearly linear in the drag (docs/drag.md Sec. 6):
    d alpha / d ln rho = alpha, less the density drop where the tilt lifts the tether
    (L1 (1 - cos alpha) of about 0.1 km at H = 10 km: 1-2%)."""
    assert sens.density[0] == pytest.approx(sens.alpha1, rel=0.03)
    assert sens.density[0] < sens.alpha1
    assert sens.density[1] == pytest.approx(sens.alpha2, rel=0.03)


def test_a_longer_scale_height_loads_the_tether_more(sens):
    """At fixed density at the lower probe, a longer H puts more air along the tether above
    it: the upper link leans further. Another atmosphere has no H to vary."""
    assert sens.scale_height[0] > 0
    ussa = tm.sensitivities(tm.Mission(atmosphere=USSA1976()))
    assert np.isnan(ussa.scale_height).all() and np.isfinite(ussa.density).all()


def test_without_spread_every_sample_is_the_feasibility_run():
    """With every sigma 0 each sample is the run feasibility makes at this altitude (the
    envelope is that run's numbers)."""
    mc = tm.monte_carlo(M, samples=3, density_sigma=0, cd_sigma=0, diameter_sigma=0,
                        angle_sigma_deg=0, rate_sigma_deg=0)
    row = altitude_run(M, "tidal", 20, "steady", 20.0, 0.2)
    expected = (row.peak1, row.peak2, *row.tension1, *row.tension2, *row.altitude2[1:])
    for name, value in zip(mc.metrics, expected, strict=True):
        assert np.all(mc.metrics[name] == value), name
        assert mc.envelope(name) == (value, value, value)
    assert mc.passed.all() == row.passed


def test_the_envelope_maps_the_density_spread_through_a_monotone_response():
    """With the density the only spread, the peak pitch, the highest tension and the lowest
    altitude are monotone in the density factor: the samples sort the same way by either
    (so each percentile of the response is the response at that percentile of the air)."""
    mc = tm.monte_carlo(M, samples=21, density_sigma=0.5, cd_sigma=0, diameter_sigma=0,
                        angle_sigma_deg=0, rate_sigma_deg=0)
    order = np.argsort(mc.draws["density"])
    for name in ("peak1", "peak2", "tension1_max", "probe2_min"):
        assert np.array_equal(np.argsort(mc.metrics[name]), order), name
    lo, mid, hi = mc.envelope("peak1")
    assert lo < mid < hi


def test_the_same_seed_gives_the_same_samples():
    a = tm.monte_carlo(M, samples=4, seed=7)
    b = tm.monte_carlo(M, samples=4, seed=7)
    c = tm.monte_carlo(M, samples=4, seed=8)
    assert all(np.array_equal(a.metrics[k], b.metrics[k]) for k in a.metrics)
    assert not np.array_equal(a.metrics["peak1"], c.metrics["peak1"])


@pytest.mark.parametrize("kw, name", [
    ({"samples": 0}, "samples"), ({"samples": 2.5}, "samples"), ({"samples": True}, "samples"),
    ({"samples": 20_000}, "samples"), ({"density_sigma": -0.1}, "density_sigma"),
    ({"cd_sigma": float("nan")}, "cd_sigma"), ({"angle_sigma_deg": 90}, "angle_sigma_deg"),
    ({"model": "note-linear"}, "model"), ({"start": "moving"}, "start"),
    ({"orbits": 0}, "orbits"),
])
def test_bad_monte_carlo_inputs_are_refused_naming_them(kw, name):
    with pytest.raises((ValueError, TypeError), match=name):
        tm.monte_carlo(M, **kw)
