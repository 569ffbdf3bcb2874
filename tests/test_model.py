"""Physics checks of the equations of motion (issue 2)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tethermodel as tm
from tethermodel.eom import accelerations, gravity, jacobi, potential, tensions
from tethermodel.simulate import IntegrationError

from .conftest import LAM

rng = np.random.default_rng(12)


def test_note_model_satisfies_printed_eqs_3_4():
    """The code's 'note' model solves the printed (3)-(4) (D1-D3 only affect (1)-(2))."""
    for _ in range(50):
        eps, eL, e = rng.uniform(0.1, 1.5), rng.uniform(0.01, 0.5), rng.uniform(0, 0.5)
        p = tm.Params(eps, eL, e)
        th = rng.uniform(0, 2 * np.pi)
        a1, a2, d1, d2 = rng.uniform(-1.2, 1.2, 4)
        q1, q2 = rng.normal(size=2)
        dd1, dd2 = accelerations("note", p, th, np.array([a1, a2, d1, d2]), q1, q2)
        k, s = 1 + e * np.cos(th), np.sin(th)
        da = a1 - a2
        S = 1 + eps * np.sin(da) ** 2
        r3 = (S * k * dd1 - 2 * S * e * s * d1 + 0.5 * eps * k * (d1 + 1) ** 2 * np.sin(2 * da)
              + eps * eL * k * (d2 + 1) ** 2 * np.sin(da) - 2 * eps * e * s * np.sin(da) ** 2
              + 1.5 * (1 + eps) * np.sin(2 * a1) - 2 * e * s - (q1 - np.cos(da) / eL * q2))
        r4 = (eL * S * k * dd2 - 2 * eL * S * e * s * d2 - (1 + eps) * k * (d1 + 1) ** 2
              * np.sin(da) - 0.5 * eps * eL * k * (d2 + 1) ** 2 * np.sin(2 * da)
              - 2 * eps * eL * e * s * np.sin(da) ** 2
              - 1.5 * (1 + eps) * np.cos(da) * np.sin(2 * a1) - 2 * eL * e * s
              + (np.cos(da) * q1 - (1 + eps) / (eps * eL) * q2))
        assert abs(r3) < 1e-12 and abs(r4) < 1e-12


@pytest.mark.parametrize("model", tm.NONLINEAR_MODELS)
def test_gravity_is_gradient_of_independent_potential(model):
    """G_j = dU/dalpha_j, U derived independently (docs/model.md Sec. 3), by complex step."""
    p = tm.Params(0.7, 0.2, 0.1, lam=0.05)
    for _ in range(20):
        a1, a2 = rng.uniform(-1.3, 1.3, 2)
        k = 1 + p.e * np.cos(rng.uniform(0, 6.3))
        G = gravity(model, p, a1, a2, k)
        h = 1e-30
        dU1 = np.imag(potential(model, p, a1 + 1j * h, a2, k)) / h
        dU2 = np.imag(potential(model, p, a1, a2 + 1j * h, k)) / h
        np.testing.assert_allclose(G, [dU1, dU2], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("model", tm.NONLINEAR_MODELS)
def test_jacobi_integral_conserved_circular_orbit(model):
    p = tm.Params(0.5, 0.1, 0.0, lam=LAM)
    r = tm.simulate(p, 20, model=model, y0=(0.3, -0.2, 0.05, 0.1))
    J = jacobi(model, p, np.array([r.alpha1, r.alpha2, r.dalpha1, r.dalpha2]))
    # DOP853 at rtol 1e-10 over ~200 oscillations: drift far below the O(1) energy
    assert np.ptp(J) < 1e-8 * np.abs(J).max()


def test_jacobi_detects_a_wrong_model():
    """The conservation check can fail: the note trajectory does not conserve J_tidal."""
    p = tm.Params(0.5, 0.1, 0.0)
    r = tm.simulate(p, 5, model="note", y0=(0.3, -0.2, 0.05, 0.1))
    J = jacobi("tidal", p, np.array([r.alpha1, r.alpha2, r.dalpha1, r.dalpha2]))
    assert np.ptp(J) > 1e-4


def test_single_tether_limit_small_mass_ratio():
    """eps_m -> 0: the upper segment obeys the dumbbell equation; error O(eps_m)."""
    errs = []
    for eps in (1e-3, 1e-4):
        p = tm.Params(eps, 0.1, 0.05)
        r = tm.simulate(p, 5, model="note", y0=(0.2, 0.2, 0, 0))
        th, a = tm.dumbbell(0.05, 5, y0=(0.2, 0))
        errs.append(np.max(np.abs(r.alpha1 - a)))
    assert errs[0] < 0.05 * 0.2  # O(eps) correction to a 0.2 rad motion
    assert 7 < errs[0] / errs[1] < 13  # first order in eps_m


@pytest.mark.parametrize("y0", [(0, 0), (0.6, 0.1)])
def test_tidal_rigid_chain_is_single_tether(y0):
    """Tidal model: alpha1 = alpha2 is invariant and obeys the dumbbell equation
    (docs/model.md Sec. 5), at large amplitude and e > 0."""
    p = tm.Params(0.5, 0.05, 0.05)
    r = tm.simulate(p, 10, model="tidal", y0=(y0[0], y0[0], y0[1], y0[1]))
    th, a = tm.dumbbell(0.05, 10, y0=y0)
    assert np.max(np.abs(r.alpha1 - r.alpha2)) < 1e-8
    assert np.max(np.abs(r.alpha1 - a)) < 1e-8


def test_exact_tends_to_tidal_first_order_in_lam():
    p = tm.Params(0.5, 0.1, 0.01)
    ref = tm.strobe(p, 10, model="tidal", y0=(0.1, 0.05, 0, 0))
    errs = [np.max(np.abs(tm.strobe(p.replace(lam=lam), 10, model="exact", y0=(0.1, 0.05, 0, 0))
                          - ref)) for lam in (1e-3, 1e-4)]
    assert 8 < errs[0] / errs[1] < 12


def test_note_nonlinear_tends_to_printed_linear_eq5():
    """From zero initial conditions the response is O(e); note and Eq. (5) differ at O(e^2)."""
    rel = []
    for e in (2e-3, 1e-3):
        p = tm.Params(0.5, 0.05, e)
        a = tm.simulate(p, 5, model="note")
        b = tm.simulate(p, 5, model="note-linear")
        rel.append(np.max(np.abs(a.alpha2 - b.alpha2)) / np.max(np.abs(b.alpha2)))
    assert 1.7 < rel[0] / rel[1] < 2.3


@pytest.mark.slow
def test_strobe_accuracy_50_orbits(typical):
    """Default tolerances give perigee states, angles [rad] and rates [-], within 1e-8 of
    a tight reference (the exact model's rates were 1.4e-8 off at ATOL 1e-12: issue 16)."""
    for model in ("note", "tidal", "exact"):
        a = tm.strobe(typical, 50, model=model)
        b = tm.strobe(typical, 50, model=model, rtol=1e-13, atol=1e-15)
        assert a.shape == (51, 4)
        assert np.max(np.abs(a - b)) < 1e-8
        assert np.all(a[0] == 0)


def test_strobe_matches_simulate_at_perigees(typical):
    s = tm.strobe(typical, 5, model="tidal")
    r = tm.simulate(typical, 5, model="tidal", points_per_orbit=10)
    np.testing.assert_allclose(s[:, 0], r.alpha1[::10], atol=1e-9)


@pytest.mark.parametrize("model", tm.NONLINEAR_MODELS)
def test_tension_at_rest_is_gravity_gradient_textbook(model):
    """Hanging straight on a circular orbit: T2 = 3 n^2 m2 (L1 + L2), T1 = 3 n^2 m1 L1 + T2."""
    p = tm.Params(0.5, 0.05, 0.0, lam=1e-6)
    y = np.zeros(4)
    dd = accelerations(model, p, 0.0, y)
    T1, T2 = tensions(model, p, 0.0, y, dd)
    assert T2 == pytest.approx(3 * 0.5 * 1.05, rel=1e-5)  # O(lam) for exact
    assert T1 == pytest.approx(3 + T2, rel=1e-5)


def test_flags_tumbling_and_slack():
    """Started straight at 0.2 rad the Note's model makes the lower link tumble
    (docs/model.md Sec. 5)."""
    p = tm.Params(0.5, 0.05, 0.01)
    r = tm.simulate(p, 10, model="note", y0=(0.2, 0.2, 0, 0))
    assert r.tumbled and not r.regular
    assert 0 < r.tumbled_at < 2 * np.pi * 10
    assert abs(np.interp(r.tumbled_at, r.theta, r.alpha2)) > np.pi / 2
    ok = tm.simulate(p, 10, model="tidal", y0=(0.2, 0.2, 0, 0))
    assert ok.regular and np.all(ok.tension2 > 0)
    # rigid libration of 1.2 rad: the dumbbell tension 2 a' + 6 cos^2 a - 3 cos^2 A turns
    # negative near cos a = 0.5 on the backward swing (docs/model.md Sec. 4)
    big = tm.simulate(tm.Params(0.5, 0.05, 0.0), 1, model="tidal", y0=(1.2, 1.2, 0, 0))
    assert big.slack and not big.tumbled and big.tumbled_at is None
    i = np.searchsorted(big.theta, big.slack_at)
    assert min(big.tension1[i], big.tension2[i]) <= 0 < min(big.tension1[0], big.tension2[0])


def test_slack_is_checked_densely_whatever_the_outputs():
    """The slack check samples the tensions at SLACK_SAMPLES_PER_PERIOD points per period
    of the fastest mode, not at the outputs: with 2 outputs per orbit the slack of the
    rigid 1.2 rad libration is found where 2000 outputs per orbit find it (to the check's
    spacing), between the coarse run's first two outputs."""
    from tethermodel.linear import fastest_mode
    from tethermodel.simulate import SLACK_SAMPLES_PER_PERIOD

    p = tm.Params(0.5, 0.05, 0.0)
    fine = tm.simulate(p, 1, model="tidal", y0=(1.2, 1.2, 0, 0), points_per_orbit=2000)
    coarse = tm.simulate(p, 1, model="tidal", y0=(1.2, 1.2, 0, 0), points_per_orbit=2)
    assert fine.slack and coarse.slack
    assert coarse.slack_at < coarse.theta[1]  # between the first two outputs
    spacing = 2 * np.pi / (SLACK_SAMPLES_PER_PERIOD * fastest_mode(p, "tidal"))
    assert abs(coarse.slack_at - fine.slack_at) <= spacing


def test_integration_failure_is_a_clear_error():
    class Broken:
        def forces(self, p, theta, y):
            return np.nan, 0.0, 0.0, 0.0

    with pytest.raises(IntegrationError, match="integration failed"):
        tm.simulate(tm.Params(0.5, 0.05), 1, drag=Broken())


# (tqdm, the headless commands' progress bars, is a requirement of the model's own)
EXTRAS = ("panel", "param", "bokeh", "holoviews", "selenium", "xarray", "zarr", "dask",
          "distributed", "pandas")


def test_model_does_not_import_ui_stack():
    """Every module of tethermodel imports without the extras (the web stack, the
    studies' xarray / Zarr / Dask): each is in a package extra, not a dependency of the
    model (pyproject.toml), so `pip install .` gives a model that works."""
    import tomllib

    with open(Path(__file__).resolve().parents[1] / "pyproject.toml", "rb") as f:
        core = tomllib.load(f)["project"]["dependencies"]
    assert not [d for d in core if d.split("[")[0].split(">")[0].strip() in EXTRAS]
    code = ("import sys, pkgutil, importlib, tethermodel;"
            "[importlib.import_module(m.name) for m in "
            "pkgutil.walk_packages(tethermodel.__path__, 'tethermodel.')];"
            f"bad = [m for m in {EXTRAS!r} if m in sys.modules];"
            "print(bad); sys.exit(1 if bad else 0)")
    subprocess.run([sys.executable, "-c", code], check=True)
