import math
import warnings

import numpy as np
import pytest

import tethermodel as tm


@pytest.mark.parametrize("kw, name", [
    ({"eps_m": 0.0, "eps_L": 0.1}, "eps_m"),
    ({"eps_m": -1.0, "eps_L": 0.1}, "eps_m"),
    ({"eps_m": 0.5, "eps_L": 0.0}, "eps_L"),
    ({"eps_m": 0.5, "eps_L": -1.0}, "eps_L"),
    ({"eps_m": 0.5, "eps_L": 0.1, "e": 1.0}, "e"),
    ({"eps_m": 0.5, "eps_L": 0.1, "e": -0.1}, "e"),
    ({"eps_m": math.nan, "eps_L": 0.1}, "eps_m"),
    ({"eps_m": 0.5, "eps_L": math.nan}, "eps_L"),
    ({"eps_m": 0.5, "eps_L": 0.1, "e": math.nan}, "e"),
    ({"eps_m": 0.5, "eps_L": 0.1, "lam": 0.0}, "lam"),
    ({"eps_m": 0.5, "eps_L": 0.1, "lam": -0.01}, "lam"),
    ({"eps_m": 0.5, "eps_L": 0.1, "lam": math.inf}, "lam"),
    ({"eps_m": "abc", "eps_L": 0.1}, "eps_m"),
])
def test_invalid_params_name_parameter_and_range(kw, name):
    with pytest.raises(ValueError, match=rf"^{name} must be .*in [\[(]"):
        tm.Params(**kw)


def test_params_frozen_and_replace_validates():
    p = tm.Params(0.5, 0.05, 0.01)
    with pytest.raises(AttributeError):
        p.e = 0.2
    assert p.replace(e=0.0).e == 0.0
    with pytest.raises(ValueError, match="e must"):
        p.replace(e=2.0)


def test_exact_model_requires_lam():
    with pytest.raises(ValueError, match="lam"):
        tm.simulate(tm.Params(0.5, 0.05), 1, model="exact")


def test_bad_model_and_orbits():
    p = tm.Params(0.5, 0.05)
    with pytest.raises(ValueError, match="model must be one of"):
        tm.simulate(p, 1, model="nope")
    with pytest.raises(ValueError, match="orbits"):
        tm.simulate(p, -1)
    with pytest.raises(ValueError, match="orbits must be an integer"):
        tm.strobe(p, 2.5)
    with pytest.raises(ValueError, match="y0"):
        tm.simulate(p, 1, y0=(0, 0, 0))


def test_a_chain_reaching_the_centre_at_perigee_is_refused_naming_lam_and_e():
    """lam (1 + eps_L) < 1 keeps the chain above the attracting centre on a circular
    orbit; at e > 0 the perigee radius is p / (1 + e), so the limit is lam (1 + eps_L)
    (1 + e) < 1 (the exact model's gravity diverges there)."""
    tm.Params(0.5, 0.05, e=0.5, lam=0.6)  # 0.6 * 1.05 * 1.5 = 0.945: above the centre
    with pytest.raises(ValueError, match=r"lam = 0\.6 with e = 0\.7.*attracting centre"):
        tm.Params(0.5, 0.05, e=0.7, lam=0.6)  # 1.071


def test_a_probe_below_the_surface_at_the_notes_scale_is_warned_naming_lam_and_e():
    """lam alone sets no planet; with the Note's 100 km upper tether at the Earth (p = L1 /
    lam) lam = 0.015 clears the surface on a circular orbit but at e = 0.5 puts the perigee
    at 4444 km from the centre and the lower probe 2039 km below the surface: a warning
    names both. The Note's own case, a lam of another scale (0.05: no circular orbit of
    the Note's tether clears the surface) and a Mission's parameters (the SI inputs place
    the probe) are left alone."""
    with pytest.warns(tm.params.BelowSurfaceWarning, match=r"lam = 0\.015 with e = 0\.5.*below"):
        tm.Params(0.5, 0.05, e=0.5, lam=0.015)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tm.Params(0.5, 0.05, e=0.01, lam=95 / 6600)
        tm.Params(0.5, 0.05, e=0.5, lam=0.05)
        tm.Mission(length=300e3, perigee_altitude=600e3, e=0.05).params()


def test_time_since_perigee_is_keplers():
    """Kepler's equation against its limits and an independent quadrature: t = theta / n on
    a circular orbit, half a period at apogee for any e, a period per orbit, and
    dt/dtheta = r^2 / h (angular momentum h = sqrt(mu p)) by finite differences."""
    from tethermodel.mission import MU_EARTH

    circ, ecc = tm.Mission(e=0.0), tm.Mission(e=0.1)
    theta = np.linspace(0, 4 * np.pi, 9)
    np.testing.assert_allclose(circ.time_since_perigee(theta), theta / circ.orbital_rate,
                               rtol=1e-13)
    T = 2 * np.pi / ecc.orbital_rate
    assert ecc.time_since_perigee(np.pi - 1e-12) == pytest.approx(T / 2, rel=1e-9)
    assert ecc.time_since_perigee(6 * np.pi) == pytest.approx(3 * T, rel=1e-13)
    th = np.linspace(0.1, 12.0, 50)
    r = ecc.p / (1 + ecc.e * np.cos(th))
    dt = (ecc.time_since_perigee(th + 1e-6) - ecc.time_since_perigee(th - 1e-6)) / 2e-6
    np.testing.assert_allclose(dt, r**2 / np.sqrt(MU_EARTH * ecc.p), rtol=1e-6)
