"""Drag: virtual work, closed forms, steady state, atmospheres, mission validation (issue 3)."""

from dataclasses import replace

import numpy as np
import pytest

import tethermodel as tm
from tethermodel.atmosphere import NRLMSIS, USSA1976, Exponential
from tethermodel.drag import phi1, phi2
from tethermodel.mission import R_EARTH, Mission
from tethermodel.steady import (
    lowest_probe_altitude,
    steady_pitch,
    steady_pitch_small,
    steady_ratio,
)

rng = np.random.default_rng(3)
MISSION = Mission(eps_L=2 / 98)  # docs/drag.md Sec. 6: L2 = 2 km of 100 km


def _drag_power_direct(m: Mission, theta, y):
    """Work rate of the drag forces by quadrature over the tether, in the same units as
    sum q_j alpha_j' (independent of the closed forms in tethermodel.drag)."""
    p, d = m.params(), m.drag()
    a1, a2 = y[0], y[1]
    k = 1 + p.e * np.cos(theta)
    L1, eL = 1.0, p.eps_L
    hor = 1 / (d.lam * k) - d.re

    def rho(h):
        return d.density(h)[0]

    n1 = np.array([np.sin(a1), -np.cos(a1)])  # d(unit vector of segment)/d alpha in (r, t)
    n2 = np.array([np.sin(a2), -np.cos(a2)])
    wind = np.array([0.0, -1.0])  # air relative to the tether, per unit V
    s = (np.arange(4000) + 0.5) / 4000
    power = 0.0
    for j, (n, L, h_top) in enumerate(((n1, L1, hor), (n2, eL, hor - np.cos(a1)))):
        c = np.cos(a1 if j == 0 else a2)
        h = h_top - s * L * c
        vn = wind @ n  # normal relative wind
        f = d.bt * rho(h) * abs(vn) * vn  # force per length along n
        # velocity of the element: j = 0: s L1 a1' n1; j = 1: L1 a1' n1 + s L2 a2' n2
        v = (s * y[2] * (n1 @ n) if j == 0 else y[2] * (n1 @ n) + s * eL * y[3])
        power += np.sum(f * v) * L / s.size
    for j, (pos_rate, a) in enumerate(((y[2] * n1, 1.0), (y[2] * n1 + eL * y[3] * n2, d.a23))):
        hj = hor - np.cos(a1) - (eL * np.cos(a2) if j else 0.0)
        power += d.bp * a * rho(hj) * (wind @ pos_rate)
    return power / k


def test_virtual_power_equals_sum_q_alpha_dot():
    m = replace(MISSION, e=0.01)
    p, d = m.params(), m.drag()
    for _ in range(10):
        th = rng.uniform(-0.3, 0.3)
        y = np.r_[rng.uniform(-0.6, 0.6, 2), rng.normal(size=2)]
        q1, q2, _, _ = d.forces(p, th, y)
        direct = _drag_power_direct(m, th, y)
        assert q1 * y[2] + q2 * y[3] == pytest.approx(direct, rel=1e-5)


def test_one_state_takes_the_scalar_path_with_the_arrays_values():
    """phi1, phi2 and the density lookup have a scalar path for one state (the reference
    integrator's, which their array forms made 2x slower): it gives the array path's values
    to a few rounding errors on either side of each series switch, below, inside and above
    the density table, and so do the generalised forces."""
    xs = np.concatenate([[0.0, 5e-5, -5e-5, 2e-4, 9.99e-4, 1.01e-3, -3e-3],
                         rng.uniform(-3, 30, 50)])
    for f in (phi1, phi2):
        scalar = np.array([f(x) for x in xs])
        assert isinstance(f(xs[1]), float)
        np.testing.assert_allclose(scalar, f(xs), rtol=2e-15, atol=0)
    d = MISSION.drag()
    top = d.h0 + d.dh * (d.lnf.size - 1)
    hs = np.concatenate([[d.h0 - 0.1, d.h0, top - 1e-9, top + 0.1], rng.uniform(d.h0, top, 50)])
    for k in (0, 1):
        np.testing.assert_allclose([d.density(h)[k] for h in hs], d.density(hs)[k],
                                   rtol=2e-15, atol=0)
    p = MISSION.params()
    y = rng.uniform(-0.5, 0.5, (4, 20))
    th = rng.uniform(0, 2 * np.pi, 20)
    one = np.array([d.forces(p, th[i], y[:, i]) for i in range(20)])
    np.testing.assert_allclose(one, np.array(d.forces(p, th, y)).T, rtol=1e-13, atol=0)


def test_the_drag_equilibrium_follows_the_hanging_branch_into_dense_air():
    """Down to 90 km, where the small-angle start is far from small, every model's steady
    pitch is the branch that hangs from the vertical: the root that a continuation in the
    drag (here, 32 steps of scipy's root from the vertical at zero drag, written apart from
    steady_pitch) reaches, and alpha1 falls as the probe rises. The direct solve alone gave
    the exact model a statically unstable root at 95 km, link 1 at 89.95 deg (the branch:
    27.5 deg)."""
    from scipy.optimize import root

    from tethermodel.eom import accelerations
    from tethermodel.selection import steady_batch

    heights = np.arange(90e3, 131e3, 5e3)
    for model in tm.NONLINEAR_MODELS:
        a1 = []
        for h in heights:
            m = replace(MISSION, perigee_altitude=h + MISSION.length)
            p, d = replace(m, e=0.0).params(), replace(m, e=0.0).drag()

            def residual(a, scale, model, p, d):
                y = np.array([a[0], a[1], 0.0, 0.0])
                q1, q2, _, _ = d.forces(p, 0.0, y)
                return np.array(accelerations(model, p, 0.0, y, scale * q1, scale * q2),
                                dtype=float)

            x = np.zeros(2)
            for scale in np.linspace(0, 1, 33)[1:]:
                x = root(residual, x, args=(scale, model, p, d), tol=1e-13).x
            s = tm.steady_pitch(m, model)
            assert np.allclose([s.alpha1, s.alpha2], x, rtol=0, atol=1e-9), (model, h)
            a1.append(s.alpha1)
        assert np.all(np.diff(a1) < 0), model
        # the design search's batch Newton (the engine's stages) finds the same branch
        batch = steady_batch([replace(MISSION, perigee_altitude=h + MISSION.length)
                              for h in heights], model)
        assert np.allclose(batch[:, 0], a1, rtol=0, atol=1e-9), model


def test_phi_series_continuous():
    """Across each series switch (phi1 at |x| = 1e-4, phi2 at 1e-3) the jump is below the
    series' truncation (its first omitted term: x^3/24 = 4.2e-14, x^3/120 = 8.4e-12) plus
    the exact forms' rounding (1e-16 / |x| for phi2's cancellation) and the change over the
    2e-9 |x| step (slopes 1/2 and 1/6); a wrong series coefficient jumps by 1e-9 or more."""
    for f, switch, bound in ((phi1, 1e-4, 4.3e-14 + 1e-15), (phi2, 1e-3, 8.5e-12 + 3e-13)):
        for t in (switch, -switch):
            below, above = f(t * (1 - 1e-9)), f(t * (1 + 1e-9))
            assert abs(above - below) <= bound + 1e-9 * switch
    assert phi1(0.0) == 1 and phi2(0.0) == 0.5


def test_q_small_angle_closed_forms():
    """At alpha = 0 the forces reduce to q1 = bp f2 D and q2 = eps_L bp f2 N (drag.md Sec. 6)."""
    m = MISSION
    p, d = m.params(), m.drag()
    q1, q2, _, _ = d.forces(p, 0.0, np.zeros(4))
    H, L1, L2, eps = 10e3, m.L1, m.L2, m.eps_m
    lt = m.cd_tether / m.cd_probe * m.tether_diameter * H / m.area1
    x = np.exp(-L2 / H)
    N = lt * (1 - H / L2 + H / L2 * x) + eps ** (2 / 3)
    D = lt * (1 - H / L1 * x * (1 - np.exp(-L1 / H))) + x + eps ** (2 / 3)
    f2 = 1.0  # rho_ref is the density at the lower probe
    assert q1 == pytest.approx(d.bp * f2 * D, rel=1e-9)
    assert q2 == pytest.approx(p.eps_L * d.bp * f2 * N, rel=1e-9)
    # docs/drag.md Sec. 4's mission numbers (q1 = 0.20, q2 = 5.2e-4), to their order
    assert q1 == pytest.approx(0.19, rel=0.1) and q2 == pytest.approx(5e-4, rel=0.1)


@pytest.mark.parametrize("model, formula", [("note", "note"), ("tidal", "consistent")])
def test_steady_formulas_match_nonlinear_equilibrium(model, formula):
    eq = steady_pitch(MISSION, model)
    assert steady_ratio(MISSION, formula) == pytest.approx(eq.alpha2 / eq.alpha1, rel=0.01)
    small = steady_pitch_small(MISSION, model)
    np.testing.assert_allclose(small, eq, rtol=0.02)  # O(alpha^2) and altitude shift


def test_printed_ratio_is_note_formula_truncated():
    """The printed formula drops H/L1 and eps_L N: it differs from the note formula by
    O(eps_L + H/L1) relative, and agrees when they are made small."""
    a, b = steady_ratio(MISSION, "printed"), steady_ratio(MISSION, "note")
    assert abs(a / b - 1) < 3 * (MISSION.eps_L + 10e3 / MISSION.L1)


def test_steady_pitch_mission_numbers():
    """docs/drag.md Sec. 6: about 2.4 / 0.9 deg consistent vs 2.4 / 5.2 deg for the Note."""
    c, n = np.degrees(steady_pitch(MISSION, "tidal")), np.degrees(steady_pitch(MISSION, "note"))
    assert c[0] == pytest.approx(2.4, abs=0.2) and c[1] == pytest.approx(0.9, abs=0.1)
    assert n[0] == pytest.approx(2.4, abs=0.2) and n[1] == pytest.approx(5.2, abs=0.3)


def test_identical_probes_without_tether_drag_hang_straight():
    """eps = 1, no tether drag, L2 << H: the consistent chain hangs straight; the Note's
    model leans the lower link about 4x more."""
    m = Mission(eps_m=1.0, eps_L=0.002, cd_tether=1e-12)
    c, n = steady_pitch(m, "tidal"), steady_pitch(m, "note")
    assert c.alpha2 / c.alpha1 == pytest.approx(1.0, abs=0.03)
    assert n.alpha2 / n.alpha1 > 3.5


def test_drag_vanishes_above_atmosphere():
    """Apogee of an eccentric orbit: density underflows to exactly zero, no NaN."""
    m = replace(MISSION, e=0.3)
    p, d = m.params(), m.drag()
    q = d.forces(p, np.pi, np.array([0.1, 0.2, 0.0, 0.0]))
    assert all(v == 0.0 for v in q)
    hi = d.density(np.array([1e9]))[0]
    assert hi[0] == 0.0 and np.isfinite(hi[0])


def test_eccentric_orbit_drag_acts_near_perigee():
    m = replace(MISSION, e=0.01)
    p, d = m.params(), m.drag()
    th = np.linspace(0, 2 * np.pi, 361)
    q1 = d.forces(p, th, np.zeros((4, th.size)))[0]
    assert q1[0] == q1.max() and q1[180] < 1e-4 * q1[0]  # 2 a e ~ 130 km ~ 13 H


@pytest.mark.slow
def test_drag_changes_the_motion_and_runs_through_models():
    p, d = MISSION.params(), MISSION.drag()
    for model in ("note", "tidal", "exact", "note-linear"):
        r = tm.simulate(p, 1, model=model, drag=d, points_per_orbit=20)
        assert r.alpha1.max() > 0.01  # pushed back by about 2.5 deg
    s = tm.strobe(p, 2, model="tidal", drag=d)
    assert np.all(s[1:, 0] > 0)


def test_ussa1976_table_values():
    """The USSA 1976 tables: rho(120, 130, 140, 150 km)."""
    rho = USSA1976().density(np.array([120e3, 130e3, 140e3, 150e3]))
    np.testing.assert_allclose(rho, [2.24e-8, 8.24e-9, 3.88e-9, 2.11e-9], rtol=0.01)
    H = USSA1976().scale_height(np.array([125e3, 135e3]))
    np.testing.assert_allclose(H, [10e3, 13e3], rtol=0.05)


def test_the_tabulated_standard_atmosphere_is_the_packages_to_4e7(monkeypatch):
    """USSA1976.density reads a profile tabulated once (every 10 m and at the layers'
    boundaries, ln rho linear between): at random altitudes over 0-1000 km, and within
    15 m of each boundary, it is the package's own density, computed there directly, within
    4e-7 (the bound atmosphere.USSA_STEP states; not in the step above 86 km, where the
    package's two models meet with a jump), and a second call computes nothing."""
    import ussa1976

    from tethermodel import atmosphere

    near = (atmosphere._LAYERS[:, None] + np.linspace(-15, 15, 31)).ravel()
    h = np.sort(np.r_[np.random.default_rng(7).uniform(0.0, 1000e3, 2000), near])
    h = h[(h < 86e3) | (h > 86e3 + atmosphere.USSA_STEP)]
    direct = ussa1976.compute(z=h, variables=["rho"])["rho"].values
    np.testing.assert_allclose(USSA1976().density(h), direct, rtol=4e-7, atol=0)
    assert atmosphere.USSA_STEP == 10.0
    monkeypatch.setattr(ussa1976, "compute", lambda *a, **k: pytest.fail("recomputed"))
    assert USSA1976().density(130e3) == pytest.approx(8.24e-9, rel=0.01)


def test_nrlmsis_offline_and_plausible():
    msis = NRLMSIS(f107=150, f107a=150, ap=4)
    rho = msis.density(130e3)
    assert 2e-9 < rho < 2e-8  # within a factor ~3 of USSA 1976 at 130 km
    fit = msis.fitted(130e3)
    assert fit.density(130e3) == pytest.approx(rho)
    assert 5e3 < fit.H < 20e3
    assert NRLMSIS(f107=250).density(300e3) > NRLMSIS(f107=70).density(300e3)


def test_exponential_fit_reproduces_local_density_and_slope():
    fit = USSA1976().fitted(130e3)
    assert fit.density(130.5e3) == pytest.approx(USSA1976().density(130.5e3), rel=2e-3)


def test_mission_params_and_geometry():
    m = MISSION
    p = m.params()
    assert p.eps_L == pytest.approx(2 / 98) and p.lam == pytest.approx(m.L1 / (R_EARTH + 230e3))
    assert m.L1 + m.L2 == pytest.approx(100e3)
    assert m.probe_perigee_altitude == pytest.approx(130e3)
    assert m.drag().a23 == pytest.approx(0.5 ** (2 / 3))


@pytest.mark.parametrize("kw, name", [
    ({"m1": -1}, "m1"), ({"eps_m": 0}, "eps_m"), ({"M": 100}, "M"), ({"length": 0}, "length"),
    ({"eps_L": -0.1}, "eps_L"), ({"e": 1.0}, "e"), ({"tether_diameter": 0}, "tether_diameter"),
    ({"cd_tether": -1}, "cd_tether"), ({"cd_probe": np.nan}, "cd_probe"), ({"area1": 0}, "area1"),
    ({"perigee_altitude": 180e3}, "perigee_altitude"),  # lower probe at 80 km < 90 km
    ({"atmosphere": "air"}, "atmosphere"),
])
def test_bad_mission_inputs(kw, name):
    with pytest.raises(ValueError, match=rf"^{name} must"):
        Mission(**kw)


def test_bad_atmosphere_inputs():
    with pytest.raises(ValueError, match="^H must be in"):
        Exponential(H=0.0)
    with pytest.raises(ValueError, match="^f107 must be in"):
        NRLMSIS(f107=10)


def test_is_bounded_agrees_with_reference_simulation():
    from tethermodel.steady import is_bounded

    for h in (110e3, 150e3):
        m = Mission(eps_L=0.05).with_probe_altitude(h)
        r = tm.simulate(m.params(), 2, model="note", drag=m.drag(), points_per_orbit=100)
        assert is_bounded(m, 2, "note") == r.regular


def test_feasibility_bisection_brackets_the_tumble():
    """The returned altitude is bounded, 2 km lower is not (resolution tol)."""
    m = Mission(eps_L=0.05)
    h = lowest_probe_altitude(m, 2, model="note", top=160e3, tol=2e3)
    from tethermodel.steady import is_bounded

    assert is_bounded(m.with_probe_altitude(h), 2, "note")
    if h > 90e3:
        assert not is_bounded(m.with_probe_altitude(h - 2e3), 2, "note")


@pytest.mark.parametrize("model", tm.NONLINEAR_MODELS)
def test_steady_pitch_exists_and_is_continuous_from_150_down_to_100_km(model):
    """Issue 16: a 1 km scan of the lower probe's altitude finds the equilibrium at every
    step (it failed at 107 and 113-119 km when the residual check was stricter than the
    solver's tolerance). Each root satisfies the equations, evaluated independently from
    eom.accelerations and Drag.forces, to RESIDUAL_TOL relative to the drag forces; the
    branch is continuous (no step jumps by more than 3x the largest neighbouring step) and
    the pitch grows monotonically as the probe goes down into denser air."""
    from tethermodel.eom import accelerations
    from tethermodel.steady import RESIDUAL_TOL

    hs = np.arange(150, 99, -1) * 1e3
    angles = []
    for h in hs:
        m = replace(MISSION.with_probe_altitude(h), e=0.0)
        eq = steady_pitch(m, model)
        p, d = m.params(), m.drag()
        y = np.array([eq.alpha1, eq.alpha2, 0.0, 0.0])
        q1, q2, _, _ = d.forces(p, 0.0, y)
        res = np.abs(accelerations(model, p, 0.0, y, q1, q2))
        assert np.max(res) <= RESIDUAL_TOL * max(1.0, abs(q1), abs(q2)), (h, res)
        angles.append([eq.alpha1, eq.alpha2])
    a = np.array(angles)
    steps = np.abs(np.diff(a, axis=0))
    for j in range(2):
        assert np.all(np.diff(np.abs(a[:, j])) > 0), (model, j)  # denser air, more pitch
        s = steps[:, j]
        neighbours = np.maximum(np.r_[s[1:], s[-1]], np.r_[s[0], s[:-1]])
        assert np.all(s <= 3 * neighbours + 1e-12), (model, j)
