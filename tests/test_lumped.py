"""The lumped-mass tether (tethermodel/lumped/, docs/lumped.md): limits, invariants and
independent re-derivations (issue 17)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

import tethermodel as tm
from tethermodel import lumped
from tethermodel.mission import MU_EARTH
from tethermodel.params import R_EARTH

MISSION = tm.Mission()


def _segment_lengths(X):
    return np.linalg.norm(np.diff(np.vstack([np.zeros(3), X]), axis=0), axis=1)


def _frequency(theta, signal):
    """Mean angular frequency [per radian of true anomaly] from the first and last upward
    zero crossings (linear interpolation between outputs)."""
    s = signal - np.mean(signal)
    i = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    t = theta[i] - s[i] * (theta[i + 1] - theta[i]) / (s[i + 1] - s[i])
    return 2 * math.pi * (len(t) - 1) / (t[-1] - t[0])


def test_mission_material_fields_validated():
    with pytest.raises(ValueError, match="youngs_modulus"):
        tm.Mission(youngs_modulus=1e3)
    with pytest.raises(ValueError, match="tether_density"):
        tm.Mission(tether_density=-1.0)
    with pytest.raises(ValueError, match="damping_ratio"):
        tm.Mission(damping_ratio=2.0)
    with pytest.raises(ValueError, match="inclination"):
        tm.Mission(inclination=4.0)


def test_tether_mass_is_the_material_times_the_volume():
    # the chain's bodies carry the probes and the whole tether but the orbiter's half segment
    ch = lumped.chain(MISSION)
    tether = MISSION.tether_density * math.pi * MISSION.tether_diameter**2 / 4 * MISSION.length
    top_half = tether * ch.rest[0] * ch.length_unit / MISSION.length / 2
    total = ch.mass.sum() * ch.mass_unit
    assert total == pytest.approx(MISSION.m1 * (1 + MISSION.eps_m) + tether - top_half,
                                  rel=1e-12)
    assert 70 < tether < 80  # closed-forms.md Sec. 3: about 76 kg of polyethylene fibre


def _continuous_hanging(m: tm.Mission):
    """Depth of the lower probe and the top tension of a continuous massive elastic tether at
    rest on the circular orbit (closed-forms.md Sec. 3), by shooting from the bottom with scipy:
    dT/dsigma = -lambda g(s), ds/dsigma = 1 + T/EA over the material coordinate sigma, with
    exact gravity g(s) = mu/(r0 - s)^2 - n^2 (r0 - s) and the probes' weights as jumps."""
    r0 = R_EARTH + m.perigee_altitude
    n2 = MU_EARTH / r0**3
    area = math.pi * m.tether_diameter**2 / 4
    lam, ea = m.tether_density * area, m.youngs_modulus * area

    def g(s):
        return MU_EARTH / (r0 - s) ** 2 - n2 * (r0 - s)

    def rhs(_, y):
        s, T = y
        return [-(1 + T / ea), lam * g(s)]  # integrating upward: sigma decreasing

    def shoot(bottom):
        y = [bottom, m.m1 * m.eps_m * g(bottom)]
        y = solve_ivp(rhs, (0, m.L2), y, rtol=1e-12, atol=1e-9).y[:, -1]
        y[1] += m.m1 * g(y[0])
        return solve_ivp(rhs, (0, m.L1), y, rtol=1e-12, atol=1e-9).y[:, -1]

    bottom = brentq(lambda b: shoot(b)[0], m.length, m.length * 1.01, xtol=1e-9)
    return bottom, shoot(bottom)[1]


def test_static_hanging_tension_and_stretch_match_the_continuous_integral():
    """closed-forms.md Sec. 3 within 0.1 %: the lumping is a trapezoid rule of the weight
    integral."""
    m = dataclasses.replace(MISSION, tether_density=1440.0)  # the heavier (aramid) tether
    ch = lumped.chain(m, drag=False, grading=1.0)  # equal segments (graded: the next test)
    X = lumped.steady_state(ch)
    seg = _segment_lengths(X)
    top = ch.stiffness[0] * (seg[0] - ch.rest[0]) * ch.force_unit
    stretch = (seg.sum() - ch.rest.sum()) * ch.length_unit
    bottom, top_ref = _continuous_hanging(m)
    assert top == pytest.approx(top_ref, rel=1e-3)
    assert stretch == pytest.approx(bottom - m.length, rel=1e-3)
    # closed-forms.md Sec. 3: about 125 N massless plus 20-30 N for the tether
    assert 140 < top < 170
    assert np.all(np.abs(X[:, 1:]) < 1e-12)  # hanging straight down


def test_graded_hanging_stretch_converges_at_second_order():
    """The trapezoid rule's error falls as the segments' squares, graded or not."""
    m = dataclasses.replace(MISSION, tether_density=1440.0)
    bottom, _ = _continuous_hanging(m)
    err = []
    for beads in (10, 20, 40):
        ch = lumped.chain(m, beads, drag=False)
        X = lumped.steady_state(ch)
        err.append(abs((_segment_lengths(X).sum() - ch.rest.sum()) * ch.length_unit
                       - (bottom - m.length)))
    assert err[0] / err[1] > 3.5 and err[1] / err[2] > 3.5


def _continuous_steady(m: tm.Mission) -> dict:
    """The drag equilibrium of a continuous extensible tether on the circular orbit, by
    shooting from the lower probe with scipy (independent of the lumped code): in the
    orbiter's rotating frame, dr/ds = (1 + T/EA) t and dN/ds = -q over the unstretched
    coordinate s, N = T t the tension force, q the distributed load: lambda times exact
    gravity plus the centrifugal term, and the cross-flow drag -1/2 rho C_Dt d (1 + T/EA)
    |w_n| w_n of the frame's own wind w = n z x r; the probes' weight and drag are jumps of
    N. Returns alpha1, alpha2 [deg] and the bow at probe 1 [deg], the angle between the
    tangent N(L1-) and the chord."""
    r0 = R_EARTH + m.perigee_altitude
    n = math.sqrt(MU_EARTH / r0**3)
    area = math.pi * m.tether_diameter**2 / 4
    lam, ea = m.tether_density * area, m.youngs_modulus * area
    m2, a2 = m.m1 * m.eps_m, m.area1 * m.eps_m ** (2 / 3)

    def acc(r):
        R = np.array([r0 + r[0], r[1], r[2]])
        return -MU_EARTH * R / np.linalg.norm(R) ** 3 + n * n * np.array([R[0], R[1], 0.0])

    def wind(r):
        return n * np.array([-r[1], r0 + r[0], 0.0])

    def rho(r):
        return m.atmosphere.density(math.sqrt((r0 + r[0]) ** 2 + r[1] ** 2 + r[2] ** 2)
                                    - R_EARTH)

    def probe(r, mass, a):
        w = wind(r)
        return mass * acc(r) - 0.5 * rho(r) * m.cd_probe * a * np.linalg.norm(w) * w

    def rhs(_, y):
        r, N = y[:3], y[3:]
        T = np.linalg.norm(N)
        t, stretch = N / T, 1 + T / ea
        w = wind(r)
        wn = w - (w @ t) * t
        q = lam * acc(r) - 0.5 * rho(r) * m.cd_tether * m.tether_diameter * stretch \
            * np.linalg.norm(wn) * wn
        return np.concatenate([stretch * t, -q])

    def up(y, s0, s1):
        return solve_ivp(rhs, (s0, s1), y, method="DOP853", rtol=1e-12, atol=1e-10).y[:, -1]

    def shoot(xy):
        rb = np.array([xy[0], xy[1], 0.0])
        y = up(np.concatenate([rb, probe(rb, m2, a2)]), m.length, m.L1)
        above = y[3:] + probe(y[:3], m.m1, m.area1)  # N just above probe 1
        top = up(np.concatenate([y[:3], above]), m.L1, 0.0)
        return rb, y[:3], above, top

    from scipy.optimize import root
    sol = root(lambda xy: shoot(xy)[3][:2] / m.length, [-1.0015 * m.length, 0.03 * m.length],
               tol=1e-14)
    rb, r1, above, top = shoot(sol.x)
    assert np.abs(top[:2]).max() < 1e-6  # [m], the orbiter reached
    d2 = rb - r1
    bow = math.acos(above @ r1 / (np.linalg.norm(above) * np.linalg.norm(r1)))
    return {"alpha1": math.degrees(math.atan2(-r1[1], -r1[0])),
            "alpha2": math.degrees(math.atan2(-d2[1], -d2[0])), "bow": math.degrees(bow)}


@pytest.fixture(scope="module")
def continuous():
    return _continuous_steady(MISSION)


def _steady(beads=lumped.BEADS, **kw):
    r = lumped.simulate(MISSION, 0.01, beads=beads, start="steady", steps_per_orbit=100,
                        points_per_orbit=1, **kw)
    return {"alpha1": math.degrees(r.alpha1[0]), "alpha2": math.degrees(r.alpha2[0]),
            "bow": math.degrees(r.bow1[0])}


def test_default_steady_state_matches_the_continuous_tether(continuous):
    """Issue 26: the default chain within 0.5 % of the continuous tether's steady pitch and
    within 0.1 deg of its bow (the tangent at the probe)."""
    s = _steady()
    assert s["alpha1"] == pytest.approx(continuous["alpha1"], rel=5e-3)
    assert s["alpha2"] == pytest.approx(continuous["alpha2"], rel=5e-3)
    assert s["bow"] == pytest.approx(continuous["bow"], abs=0.1)
    assert 1.5 < continuous["bow"] < 1.7  # the independent solution: 1.62 deg


def test_steady_pitch_converges_with_drag_at_second_order(continuous):
    """The consistent drag load (Gauss points against the shape functions) leaves the
    lumping's O(l^2): the error falls about fourfold per doubling of equal segments."""
    err = [abs(_steady(b, grading=1.0)["alpha1"] - continuous["alpha1"]) for b in (5, 10, 20)]
    assert err[0] / err[1] > 3.0 and err[1] / err[2] > 3.0


@pytest.mark.parametrize("beads", [1, 2, 37, 100])
@pytest.mark.parametrize("drag, rotating", [(False, False), (True, False), (True, True)])
def test_steady_state_solves_for_every_bead_count(beads, drag, rotating):
    m = dataclasses.replace(MISSION, inclination=1.2)
    X = lumped.steady_state(lumped.chain(m, beads, drag=drag, rotating_air=rotating))
    assert np.all(np.isfinite(X))


def test_steady_start_stays_at_the_equilibrium_on_a_circular_orbit():
    r = lumped.simulate(MISSION, 1, start="steady", points_per_orbit=20)
    for a in (r.alpha1, r.alpha2, r.stretch1, r.tension1):
        assert np.ptp(a) <= 1e-9 * max(1.0, np.abs(a).max())


def test_rigid_start_has_the_rigid_state():
    """The chords' angles and rates d alpha/d theta at the start are the rigid state's."""
    y0 = (0.01, 0.02, 0.1, -0.2)
    r = lumped.simulate(dataclasses.replace(MISSION, e=0.01), 0.01, start="rigid", y0=y0,
                        steps_per_orbit=100, points_per_orbit=1)
    got = (r.alpha1[0], r.alpha2[0], r.dalpha1[0], r.dalpha2[0])
    np.testing.assert_allclose(got, y0, rtol=1e-12, atol=1e-15)


def test_jacobi_integral_is_conserved_without_drag_and_damping():
    """e = 0, no drag, no damping, a 3-D start: the relative drift stays below 1e-9 over 10
    orbits at 4000 steps per orbit, and falls as h^2 (second order) from 2000 steps."""
    m = dataclasses.replace(MISSION, damping_ratio=0.0)
    drift = {}
    for spo in (2000, 4000):
        r = lumped.simulate(m, 10, start="rigid", y0=(0.05, 0.08, 0.0, 0.0),
                            beta0=(0.02, -0.03), dbeta0=(0.0, 0.01), drag=False,
                            steps_per_orbit=spo)
        J = lumped.jacobi(r)
        drift[spo] = np.max(np.abs(J - J[0])) / abs(J[0])
    assert drift[4000] < 1e-9
    assert 3 < drift[2000] / drift[4000] < 5
    # the libration does move energy around: the test can fail
    assert np.ptp(r.alpha2) > 0.1 and np.ptp(r.beta2) > 0.03


def test_each_step_solves_the_trapezoidal_rule_to_newton_tol():
    """The stopping rule (lumped.md Sec. 4) against scipy's root on the same step equations:
    on 40 equal beads per link with drag and rotating air, the hardest chain of issue 26,
    every one of 20 accepted steps halfway through an orbit is within NEWTON_TOL of the
    step's solution found by scipy (hybrid Powell from the engine's answer, its residual
    at rounding), and 100 times further from the predictor (a step that stopped early fails)."""
    from scipy.optimize import root

    from tethermodel.lumped.physics import accelerations

    m = tm.Mission(inclination=math.radians(51.6))
    r = lumped.simulate(m, 0.51, beads=40, grading=1.0, rotating_air=True, beta0=(0.01, 0.01),
                        points_per_orbit=lumped.STEPS_PER_ORBIT)
    ch = r.chain
    L, tau = ch.length_unit, ch.time_unit
    X = r.positions[:, 1:] / L
    V = r.velocities[:, 1:] / (L / tau)
    h = (r.t[1] - r.t[0]) / tau
    args = (ch.mass, ch.rest, ch.stiffness, ch.damping, ch.cd_tether, ch.cd_probe, ch.orbit,
            ch.lnf)
    A, T = np.empty_like(X[0]), np.empty(ch.bodies)

    def acc(n, x, v):
        accelerations(n * h, np.ascontiguousarray(x), np.ascontiguousarray(v), *args, A, T)
        return A.copy()

    worst, nearest = 0.0, np.inf
    for n in range(1000, 1020):
        a_n = acc(n, X[n], V[n])
        base = X[n] + h * V[n] + h * h / 4 * a_n

        def residual(y, n=n, base=base):
            x = y.reshape(X[n].shape)
            return (x - base - h * h / 4 * acc(n + 1, x, 2 / h * (x - X[n]) - V[n])).ravel()

        sol = root(residual, X[n + 1].ravel(), method="hybr", options={"xtol": 1e-15})
        # the residual's rounding floor: positions ~1 L1 to 2e-16, times h^2 k / 4 m ~ 1e5
        # of the stiffest segment, a few times over
        assert np.max(np.abs(sol.fun)) < 1e-9
        worst = max(worst, np.max(np.abs(sol.x - X[n + 1].ravel())))
        nearest = min(nearest, np.max(np.abs(sol.x - (base + h * h / 4 * a_n).ravel())))
    assert worst < lumped.NEWTON_TOL
    assert nearest > 100 * lumped.NEWTON_TOL


@pytest.mark.slow
def test_rigid_limit_matches_the_exact_model():
    """A very light, very stiff tether from a planar rigid state at e = 0.01: the chord
    angles follow the rigid exact model within 1e-3 rad over 10 orbits, closer as EA grows."""
    m = dataclasses.replace(MISSION, e=0.01, tether_density=0.01, damping_ratio=0.0)
    y0 = (0.02, 0.03, 0.0, 0.0)
    ref = tm.simulate(m.params(), 10, model="exact", y0=y0, points_per_orbit=4000)
    errors = []
    for E in (1e11, 1e12):
        r = lumped.simulate(dataclasses.replace(m, youngs_modulus=E), 10, start="rigid",
                            y0=y0, drag=False, steps_per_orbit=8000)
        err = max(np.max(np.abs(r.alpha1 - CubicSpline(ref.theta, ref.alpha1)(r.theta))),
                  np.max(np.abs(r.alpha2 - CubicSpline(ref.theta, ref.alpha2)(r.theta))))
        errors.append(err)
    assert errors[1] < 1e-3
    assert errors[1] < errors[0] / 3  # the elastic error falls like 1/EA


def _single_link(beads=4):
    """One probe (100 kg) on a 10 km light, stiff link at 300 km, no drag."""
    return lumped.build((10e3,), (100.0,), (0.5,), beads=beads, tether_density=1.0,
                        youngs_modulus=1e12, perigee_radius=R_EARTH + 300e3)


def test_single_link_librates_at_sqrt3_in_plane_and_2_out_of_plane():
    """Hill's equations (closed-forms.md Sec. 1): omega_in = sqrt(3) n, omega_out = 2 n,
    within 0.5 % (the exact gravity of a 10 km link shifts both by about 1e-3)."""
    ch = _single_link()
    lengths = _segment_lengths(lumped.steady_state(ch))
    X0, V0 = lumped.straight(ch, (0.01, 0.0), (0.01,), (0.0,), lengths)
    r = lumped.integrate(ch, 10, X0, V0)
    assert _frequency(r.theta, r.alpha1) == pytest.approx(math.sqrt(3), rel=5e-3)
    assert _frequency(r.theta, r.beta1) == pytest.approx(2.0, rel=5e-3)
    assert np.all(np.isnan(r.alpha2))


def test_linear_modes_converge_to_the_rigid_exact_model():
    """The two slowest in-plane (pendulum) modes tend to the rigid exact omega1, omega2 as EA
    grows and the tether's mass shrinks; the roll modes sit near omega^2 + 1
    (closed-forms.md Sec. 1)."""
    rigid = tm.modes(dataclasses.replace(MISSION, e=0.0).params(), "exact").omega
    errors = []
    for E, rho in ((1e10, 97.0), (1e11, 9.7), (1e12, 0.97)):
        md = lumped.modes(dataclasses.replace(MISSION, youngs_modulus=E, tether_density=rho))
        pend = md.omega[md.kind == "pendulum"]
        errors.append(np.max(np.abs(pend / rigid - 1)))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 5e-4
    roll = md.omega[md.kind == "roll"]
    assert roll[0] == pytest.approx(2.0, rel=0.02)  # 2 n plus O(L/r) of exact gravity
    assert roll[1] ** 2 == pytest.approx(pend[1] ** 2 + 1, rel=0.02)


def test_modes_of_the_massive_tether_show_the_bounce_and_string_modes():
    md = lumped.modes(MISSION)
    axial = md.omega[md.kind == "axial"]
    n = MISSION.orbital_rate
    # the probes bouncing on link 1: omega_b^2 ~ EA / (L1 (m1 + m2)) + O(n^2)
    # (closed-forms.md Sec. 2)
    ea = MISSION.youngs_modulus * math.pi * MISSION.tether_diameter**2 / 4
    wb = math.sqrt(ea / (MISSION.L1 * MISSION.m1 * (1 + MISSION.eps_m))) / n
    assert axial[0] == pytest.approx(wb, rel=0.15)  # the tether's own mass lowers it
    assert axial[0] < wb
    assert np.sum(md.kind == "pendulum") == 2 and np.sum(md.kind == "roll") == 2
    assert np.sum(md.kind == "string") > 10


def test_bead_convergence():
    """Peak angles change by less than 1 % between the default beads and twice as many."""
    m = dataclasses.replace(MISSION, e=0.005)
    peaks = []
    for n in (lumped.BEADS, 2 * lumped.BEADS):
        r = lumped.simulate(m, 10, beads=n, drag=False)
        peaks.append((np.abs(r.alpha1).max(), np.abs(r.alpha2).max()))
    assert np.allclose(peaks[0], peaks[1], rtol=1e-2)


def test_rotating_air_forces_roll_at_the_orbital_frequency():
    """Inclination 0: the air's rotation stays in the plane, no roll at all. Otherwise the
    roll forced at n (fitted beside the free roll modes) is the closed form of a linear
    chain, alpha_s (omega_E/n) sin i (1 - (omega_E/n) cos i) (docs/lumped.md Sec. 9)."""
    md = lumped.modes(MISSION)
    free = md.omega[md.kind == "roll"]
    steady = lumped.simulate(MISSION, 0.01, start="steady", points_per_orbit=1,
                             steps_per_orbit=100)
    r0 = lumped.simulate(MISSION, 2, start="steady", rotating_air=True)
    assert np.max(np.abs(r0.beta1)) == 0 and np.max(np.abs(r0.beta2)) == 0
    for i in (math.radians(51.6), math.pi / 2):
        m = dataclasses.replace(MISSION, inclination=i)
        r = lumped.simulate(m, 10, start="steady", rotating_air=True)
        forced = lumped.forced_roll(r, free)
        for j, a in enumerate((steady.alpha1[0], steady.alpha2[0])):
            # the closed form neglects the tether's own distributed wind (measured 0.15 %)
            assert forced[j] == pytest.approx(lumped.roll_closed_form(a, m), rel=1e-2)
        assert np.max(np.abs(r.beta1)) > 1.1 * forced[0]  # the start-up peak rings above it


def test_mode_classes_of_the_default_mission():
    """Probe-dominated shapes are pendulum (in plane) and roll; the 76 kg tether's first
    string mode (its energy in link 1's interior) lies below the fast pendulum mode, which
    stays within 1 % of the rigid exact model's."""
    md = lumped.modes(MISSION)
    rigid = tm.modes(MISSION.params(), "exact").omega
    pend = md.omega[md.kind == "pendulum"]
    assert len(pend) == 2 and np.sum(md.kind == "roll") == 2
    assert pend == pytest.approx(rigid, rel=1e-2)
    string = md.omega[md.kind == "string"]
    assert string[0] < pend[1] and np.all(md.probes[md.kind == "string"] <= 0.5)
    assert np.all(md.probes[md.kind == "pendulum"] > 0.9)


@pytest.mark.parametrize("change", [{"tether_density": 1e-3, "youngs_modulus": 1e12},
                                    {"perigee_altitude": 190e3}])
def test_a_chain_too_light_for_its_drag_is_refused_before_it_starts(change):
    """Issue 26 item 4: beads whose drag damps them far more than their inertia holds them
    over a step (the Newton tangent leaves drag out) are refused in words, pointing to the
    rigid models; the default chain is far inside the limit."""
    m = dataclasses.replace(MISSION, **change)
    with pytest.raises(lumped.ChainRefused, match="too light for its drag.*rigid models"):
        lumped.simulate(m, 1)
    ch = lumped.chain(MISSION)
    assert lumped.drag_inertia_ratio(ch, lumped.straight(ch)[0]) < lumped.DRAG_INERTIA_LIMIT / 10
    lumped.simulate(m, 0.01, drag=False, steps_per_orbit=100, points_per_orbit=1)  # no drag: runs


def test_a_run_in_parts_of_an_orbit_is_the_run_in_one_and_stops_when_told():
    """A run with a cancellation point (``between``, called before each orbit's steps: the
    dashboard's superseded runs stop within an orbit) is the run in one kernel call, bit
    for bit, over a fractional number of orbits with drag and rotating air; whatever
    ``between`` raises stops the run there."""
    m = dataclasses.replace(MISSION, e=0.01, inclination=math.radians(51.6))
    kw = dict(drag=True, rotating_air=True, beta0=(0.01, 0.0))
    calls = []
    whole = lumped.simulate(m, 2.5, **kw)
    parts = lumped.simulate(m, 2.5, between=lambda: calls.append(1), **kw)
    assert len(calls) == 3  # orbits 1, 2 and the half
    assert_same_run(whole, parts)

    class Stop(Exception):
        pass

    def stop_at_second():
        calls.append(2)
        if calls.count(2) == 2:
            raise Stop

    with pytest.raises(Stop):
        lumped.simulate(m, 10, between=stop_at_second, **kw)
    assert calls.count(2) == 2  # (no orbit after it)


def assert_same_run(a: lumped.LumpedResult, b: lumped.LumpedResult) -> None:
    """Every output of two runs, and where each stopped, equal bit for bit (the chain is
    the input, built the same way)."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "continuation":
            assert (x is None) == (y is None)
            if x is not None:
                assert_same_run_state(x, y)
        elif f.name != "chain":
            assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y, f.name


def assert_same_run_state(x: lumped.Continuation, y: lumped.Continuation) -> None:
    """Where two runs stopped (their outputs in the chain's units, end accelerations and
    counts) equal bit for bit."""
    for f in dataclasses.fields(x):
        u, v = getattr(x, f.name), getattr(y, f.name)
        assert np.array_equal(u, v) if isinstance(u, np.ndarray) else u == v, f.name


def test_a_resumed_run_is_the_run_in_one_at_the_cost_of_its_remaining_steps(monkeypatch):
    """lumped.resume continues a run from where it stopped (the dashboard's whole run from
    its first stage's first orbit): the run of 2.5 orbits resumed from its first orbit, or
    from 1 and then 2 orbits, is the run in one bit for bit (drag, rotating air, a roll,
    e = 0.01), and takes only the steps after the part it resumes; a run that did not
    stop on an output, fewer orbits than it ran and anything but a run are refused."""
    import tethermodel.lumped.run as run

    m = dataclasses.replace(MISSION, e=0.01, inclination=math.radians(51.6))
    kw = dict(drag=True, rotating_air=True, beta0=(0.01, 0.0))
    whole = lumped.simulate(m, 2.5, **kw)
    first = lumped.simulate(m, 1, **kw)
    taken = []

    def counted(*args):
        taken.append(args[6])  # (run_steps' nsteps)
        return kernel(*args)

    kernel = run.run_steps
    monkeypatch.setattr(run, "run_steps", counted)
    assert_same_run(whole, lumped.resume(first, 2.5))
    assert sum(taken) == 1.5 * lumped.STEPS_PER_ORBIT
    calls = []
    assert_same_run(whole, lumped.resume(lumped.resume(first, 2, between=lambda: calls.append(1)),
                                         2.5))
    assert len(calls) == 1  # (the resumed part's one orbit)
    assert_same_run(first, lumped.resume(first, 1))
    with pytest.raises(ValueError, match="at least the 1 orbits"):
        lumped.resume(first, 0.5)
    odd = lumped.simulate(m, 3 / lumped.STEPS_PER_ORBIT, **kw)  # 3 steps: no output at its end
    assert odd.continuation is None
    with pytest.raises(ValueError, match="cannot be resumed"):
        lumped.resume(odd, 1)
    with pytest.raises(TypeError, match="result"):
        lumped.resume(whole.continuation, 3)


def test_bad_arguments_are_refused():
    for bad in (0.5, math.nan, 1e4, "8"):
        with pytest.raises((ValueError, TypeError), match="grading"):
            lumped.simulate(MISSION, 1, grading=bad)
    with pytest.raises(ValueError, match="beads"):
        lumped.simulate(MISSION, 1, beads=0)
    with pytest.raises(ValueError, match="beads"):
        lumped.simulate(MISSION, 1, beads=2.5)
    with pytest.raises(ValueError, match="start"):
        lumped.simulate(MISSION, 1, start="nowhere")
    with pytest.raises(ValueError, match="y0"):
        lumped.simulate(MISSION, 1, y0=(0.1, 0, 0, 0))
    with pytest.raises(ValueError, match="beta0"):
        lumped.simulate(MISSION, 1, start="steady", beta0=(0.1, 0.0))
    with pytest.raises(ValueError, match="multiple"):
        lumped.simulate(MISSION, 1, steps_per_orbit=1000, points_per_orbit=300)
    with pytest.raises(ValueError, match="bounds"):
        lumped.simulate(MISSION, 1000, beads=100, steps_per_orbit=100_000)
    with pytest.raises(TypeError):
        lumped.simulate("mission", 1)


def test_cli_simulate_lumped_equals_api(capsys):
    import csv
    import io

    from app.cli import main
    from app.inputs import DEFAULT

    assert main(["simulate", "--model", "lumped", "--orbits", "0.5", "--no-drag",
                 "--points-per-orbit", "20", "--beta1-0", "0.5"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    r = lumped.simulate(DEFAULT.mission(), 0.5, drag=False, points_per_orbit=20,
                        beta0=(math.radians(0.5), 0.0))
    assert len(rows) == r.t.size
    np.testing.assert_allclose([float(x["alpha2_deg"]) for x in rows], np.degrees(r.alpha2),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose([float(x["beta1_deg"]) for x in rows], np.degrees(r.beta1),
                               rtol=1e-12)
    assert {"stretch1_m", "tension_segment22_N", "bow2_deg", "altitude2_km"} <= set(rows[0])


def test_cli_simulate_lumped_states_the_resolution(capsys):
    """Issue 26 item 2: with drag, the command states the steady figures' resolution."""
    from app.cli import main

    assert main(["simulate", "--model", "lumped", "--orbits", "0.02", "--beads", "6",
                 "--grading", "2", "--points-per-orbit", "100", "-e", "0.005"]) == 0
    err = capsys.readouterr().err
    s = lumped.steady_figures(tm.Mission(), 6, 2.0)
    assert f"alpha1 {math.degrees(s.alpha1):.3f} +/- {math.degrees(s.resolution[0]):.3f}" in err
    # and every figure of the run, from runs at 3 and 12 beads made here
    m = tm.Mission(e=0.005)

    def run(n):
        return lumped.simulate(m, 0.02, beads=n, grading=2.0, points_per_orbit=100,
                               steps_per_orbit=lumped.STEPS_PER_ORBIT)

    f = lumped.run_figures(run(6), m)
    res = lumped.larger_change(f, [lumped.run_figures(run(n), m) for n in (3, 12)])
    assert np.all(np.isfinite(res))
    assert f"envelope peak |alpha2| [deg]: {math.degrees(f[1]):.4g} +/- " \
           f"{math.degrees(res[1]):.2g}" in err
    assert f"stretch at the end [m]: {f[-1]:.4g} +/- {res[-1]:.2g}" in err


def test_default_run_peaks_converge_as_envelopes_and_not_as_samples():
    """Issue 26 item 1: the default run of the Beyond the Note tab (10 orbits from rest,
    e = 0.005, drag) gives its dynamic peaks within 1 % of the run at twice the beads,
    as envelope peaks (tethermodel.envelope). The largest sample of alpha2 and of the bow
    does not converge (docs/lumped.md Sec. 9: the fast modes' phases decide it), which is
    why the envelope is the peak a review reads."""
    from app import compute

    inputs = compute.Inputs()
    m = inputs.mission()
    f10, f20 = (lumped.run_figures(compute.lumped(inputs.replace(beads=n)), m)
                for n in (inputs.beads, 2 * inputs.beads))
    names = lumped.RUN_FIGURES
    for k in ("envelope peak |alpha1| [rad]", "envelope peak |alpha2| [rad]",
              "envelope peak bow at probe 1 [rad]"):
        i = names.index(k)
        assert f20[i] > 0 and abs(f10[i] / f20[i] - 1) < 0.01, k
    for k in ("largest sample |alpha2| [rad]", "largest sample bow at probe 1 [rad]"):
        i = names.index(k)
        assert abs(f10[i] / f20[i] - 1) > 0.01, k


@pytest.mark.parametrize("argv, words", [
    (["simulate", "--beads", "3"], "--model lumped only"),
    (["simulate", "--grading", "3"], "--model lumped only"),
    (["map", "--youngs-modulus", "50"], "--model lumped only"),
    (["simulate", "--model", "lumped", "--youngs-modulus", "0.01"], "GPa is out of range"),
    (["simulate", "--model", "lumped", "--start", "steady", "--beta1-0", "1"], "equilibrium"),
])
def test_cli_lumped_options_refused_where_they_do_not_apply(argv, words, capsys):
    from app.cli import main

    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_dashboard_view_draws_the_lumped_tether_beside_each_chosen_model():
    from app import live
    from app.state import DashboardState
    from app.views import LumpedView

    view = LumpedView(state=DashboardState(models=["exact", "note"], orbits=2))
    view.build()
    labels = {layer.label for layer in view.angle(2).layers}
    assert {"exact", "note", "lumped"} <= labels
    for item in view._items:
        plot = item.compute()
        assert not isinstance(plot, Exception), plot
        if hasattr(plot, "layers"):
            live.draw(plot)
            assert all(np.isfinite(layer.data[1]).any() for layer in plot.layers
                       if isinstance(layer.data, tuple))
    before = view.chain(1).layers[0].data
    view.player.value = 0  # the player moves the chain to the release
    after = view.chain(1).layers[0].data
    assert np.all(after[0] == 0) and not np.all(before[0] == 0)


def test_the_lumped_tab_draws_its_run_s_beginning_first_and_says_so():
    """Issue 27 item 1: a release's first paint on the Beyond the Note tab draws the run's
    first PREFIX orbits (the run's own beginning, bit for bit: the run continues it) over
    axes that span the whole run, each title saying so, and the table says that its run's
    figures are still to come; the second stage draws the whole run with titles that no
    longer say it; the ladder is drawn once."""
    from app import compute
    from app.live import KEEP
    from app.state import DashboardState
    from app.views import LumpedView, _thread_values

    state = DashboardState(orbits=3, beads=2)
    view = LumpedView(state=state)
    view.build()
    inputs = state.inputs()
    whole = compute.lumped(inputs)
    with _thread_values(stage=0, inputs=inputs):
        part = view.run()
        first = [item.compute() for item in view._items]
        table = view.table()
    with _thread_values(stage=1, inputs=inputs):
        second = [item.compute() for item in view._items]
    n = len(part.t)
    assert part.t[-1] == pytest.approx(whole.t[-1] * view.PREFIX / 3) and n < len(whole.t)
    np.testing.assert_array_equal(part.positions, whole.positions[:n])
    np.testing.assert_array_equal(part.tension, whole.tension[:n])
    def titled(drawn):  # the plots whose title names the run: [(title, plot)]
        return [(" ".join(p.opts["title"].split()), p) for p in drawn
                if hasattr(p, "layers") and "lumped tether (" in p.opts.get("title", "")]

    plots = titled(first)
    assert len(plots) == 5  # alpha1, alpha2, roll, stretch, tension along the tether
    for title, p in plots:
        assert f"{view.PREFIX:g} of 3 orbits (the rest computing)" in title
        if "along" not in title:  # (its axis: the depth along the tether)
            assert all(np.nanmax(layer.data[0]) == 3 for layer in p.layers)  # the whole run
    lumped_curve = next(layer for layer in plots[0][1].layers if layer.label == "lumped")
    assert np.isnan(lumped_curve.data[1][-1]) and len(lumped_curve.data[1]) == n + 1
    assert "(computing)" in table and "pendulum modes [n] | 1" in table.replace("\\", "")
    assert "± (computing)" not in table  # no figure of the part is given as the run's
    later = titled(second)
    assert len(later) == 5 and all("3 orbits" in title for title, _ in later)
    assert second[-1] is KEEP and first[-1] is not KEEP  # the ladder


def test_the_time_player_indexes_the_run_drawn_last_and_never_computes_one():
    """The time player's frames are pushed on the event loop: while the first stage's
    first orbit is what is drawn (the whole run not yet computed), a frame indexes that
    part and computes nothing; a stage computed but not yet pushed does not change what a
    frame shows; once the whole run is pushed, a frame shows the whole run."""
    from app import compute
    from app.state import DashboardState
    from app.views import LumpedView, _thread_values

    state = DashboardState(orbits=3, beads=2)
    view = LumpedView(state=state)
    view.build()
    inputs = state.inputs()
    compute._lumped.cache_clear()

    def frame_orbit() -> str:
        with _thread_values(player=True):
            view.chain(1)
            return view.caption()

    view._apply(view._stage(compute.FINE, inputs, 0)())
    part = compute.lumped(inputs, view.PREFIX)
    before = compute._lumped.cache_info()
    assert f"orbit {part.theta[-1] / (2 * np.pi):.2f}" in frame_orbit()
    assert compute._lumped.cache_info().misses == before.misses  # nothing computed
    second = view._stage(compute.FINE, inputs, 1)()
    assert f"orbit {part.theta[-1] / (2 * np.pi):.2f}" in frame_orbit()  # not yet pushed
    view._apply(second)
    whole = compute.lumped(inputs)
    assert f"orbit {whole.theta[-1] / (2 * np.pi):.2f}" in frame_orbit()


def test_the_lumped_tabs_whole_run_continues_the_beginning_its_first_stage_drew(monkeypatch):
    """The Beyond the Note tab's second stage continues the run's beginning that its first
    stage computed (lumped.resume), taking only the remaining steps, and its run is the
    run made in one, bit for bit."""
    import tethermodel.lumped.run as run
    from app import compute
    from app.state import DashboardState
    from app.views import LumpedView

    state = DashboardState(orbits=3, beads=2)
    view = LumpedView(state=state)
    view.build()
    inputs = state.inputs()
    compute._lumped.cache_clear()
    view._stage(compute.FINE, inputs, 0)()
    taken = []

    def counted(*args):
        taken.append((args[4], args[6]))  # (run_steps' first step and steps)
        return kernel(*args)

    kernel = run.run_steps
    monkeypatch.setattr(run, "run_steps", counted)
    view._stage(compute.FINE, inputs, 1)()
    spo = lumped.STEPS_PER_ORBIT  # (the steady figures' short runs start at rest)
    start = round(view.PREFIX * spo)
    assert [n0 for n0, _ in taken if n0] == [start, start + spo, start + 2 * spo]
    assert sum(n for n0, n in taken if n0) == 3 * spo - start
    key = inputs.only(*compute.HISTORY, *compute.TETHER)
    assert_same_run(compute.lumped(inputs), compute._lumped_computed(key, 3))  # (in one)


def test_the_lumped_tab_computes_ahead_the_runs_its_resolution_reads():
    """The work the Beyond the Note tab computes ahead (beside its whole run) is the runs at
    half and at twice the beads that the resolution stage then reads from the cache: after
    it, the resolution computes only the run itself (the one run it misses, through its
    beginning), the longest neighbour first."""
    from app import compute
    from app.state import DashboardState
    from app.views import LumpedView

    state = DashboardState(orbits=1, beads=2)
    inputs = state.inputs()
    work = LumpedView(state=state).ahead(inputs)
    assert [w.args[0].beads for w in work] == [4, 1]
    compute._lumped.cache_clear()
    for w in work:
        w()
    before = compute._lumped.cache_info()
    compute.lumped_resolution(inputs)
    after = compute._lumped.cache_info()
    # the one run it misses: the run itself, and its beginning that the run continues
    assert (after.misses - before.misses, after.hits - before.hits) == (2, 2)


def test_neighbours_and_larger_change():
    """The bead counts of a resolution estimate and its largest change (issue 26 item 2)."""
    assert lumped.neighbours(10) == [5, 20]
    assert lumped.neighbours(1) == [2]
    assert lumped.neighbours(lumped.MAX_BEADS) == [lumped.MAX_BEADS // 2]
    np.testing.assert_array_equal(lumped.larger_change([1.0, 2.0], [[1.5, 2.0], [0.0, 2.5]]),
                                  [1.0, 0.5])
    assert np.isnan(lumped.larger_change([1.0], [])).all()


def test_the_lumped_tab_states_the_resolution_of_every_figure_of_its_run():
    """Issue 26 item 2: the Beyond the Note tab's table gives every figure of the run (peaks,
    roll, bow, tensions, stretch) a resolution estimate, its larger change at half and at
    twice the beads, computed in the view's second stage (the first says it is computing);
    the estimates equal those of runs made here at 1 and 4 beads beside the view's 2."""
    from app import compute
    from app.live import KEEP
    from app.state import DashboardState
    from app.views import LumpedView, _thread_values

    state = DashboardState(orbits=1, beads=2, beta0=1.0)  # (a roll: beta0 [deg])
    view = LumpedView(state=state)
    view.build()
    inputs = state.inputs()
    with _thread_values(stage=1, inputs=inputs):
        first = view.table()
    with _thread_values(stage=2, inputs=inputs):
        later = view.table()
        kept = [item.compute() is KEEP for item in view._items]
    assert kept.count(False) == 1  # the table alone: the plots as the run's stages drew them
    assert first.count("± (computing)") == len(lumped.RUN_FIGURES)
    # the header, the steady figures, the run's
    assert "computing" not in later and later.count("±") == 1 + 3 + len(lumped.RUN_FIGURES)

    def figures(beads):
        return lumped.run_figures(compute.lumped(inputs.replace(beads=beads)),
                                  inputs.mission())

    res = compute.lumped_resolution(inputs)
    want = np.max([np.abs(figures(2) - figures(n)) for n in (1, 4)], axis=0)
    np.testing.assert_allclose(res, want, rtol=0, atol=0)
    assert np.all(res > 0)  # the beads do move every figure: the estimate is not vacuous
    peak = f"{np.degrees(figures(2)[0]):.3f} ± {np.degrees(res[0]):.3f}"
    assert peak in later

