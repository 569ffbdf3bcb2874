"""The orbiter's drag budget (issue 16): closed forms, the link-end force, the decay."""

import math

import numpy as np
import pytest

import tethermodel as tm
from tethermodel.atmosphere import Exponential
from tethermodel.mission import MU_EARTH


def _closed_form(m: tm.Mission, a1: float, a2: float) -> tuple[float, float]:
    """closed-forms.md Sec. 4, exponential air, the tether long against H: tether drag
    1/2 rho0 V^2 C_Dt d H, probe drag 1/2 rho V^2 C_Dp A at each probe [N], with the
    densities at the probes' actual altitudes at the pitch (a1, a2) [rad] (95 m above the
    straight-hanging ones at 2.5 deg: 1% of the density)."""
    V2 = MU_EARTH / m.p
    H = m.atmosphere.H
    h1 = m.perigee_altitude - m.L1 * math.cos(a1)
    h2 = h1 - m.L2 * math.cos(a2)
    rho1, rho2 = float(m.atmosphere.density(h1)), float(m.atmosphere.density(h2))
    tether = 0.5 * rho2 * V2 * m.cd_tether * m.tether_diameter * H
    probes = 0.5 * V2 * m.cd_probe * m.area1 * (rho1 + m.eps_m ** (2 / 3) * rho2)
    return tether, probes


def test_budget_at_130_km_against_the_closed_form():
    """The Note's mission at 130 km: the quadrature at the steady pitch within 0.5% of the
    closed form (its differences: cos^3 of the 2.5 deg pitch, 0.3%; the top of the tether at
    e^(-10) of the bottom density), and the issue's figures (5.9 N, 5.5 N on the tether,
    5.6 m/s per day, about 10 km per day) to their two digits."""
    m = tm.Mission(atmosphere=Exponential(H=10e3))
    b = tm.drag_budget(m)
    tether, probes = _closed_form(m, math.radians(b.alpha1), math.radians(b.alpha2))
    assert b.force_tether == pytest.approx(tether, rel=0.005)
    assert b.force_probes == pytest.approx(probes, rel=1e-6)
    assert b.force == pytest.approx(5.9, abs=0.15)
    assert b.force_tether == pytest.approx(5.5, abs=0.15)
    assert b.delta_v_per_day == pytest.approx(5.6, abs=0.15)
    assert 9 < b.decay_per_day < 10.5


def test_the_orbiter_feels_the_whole_drag():
    """Steady state, consistent (tidal) model: the along-track force at the orbiter's end
    of link 1 (the model's tension T1 and the rigid link's shear) equals the drag on tether
    and probes (no along-track tidal force in Hill's equations). Independent: T1 comes from
    the equations of motion (model.md Sec. 4), the drag from a direct quadrature. They part
    at second order in the pitch (the radial part of the load): the gap over alpha1^2 stays
    within a factor 2 from 1 to 10 deg. (The Note's model takes its tensions in the tidal
    field, inconsistent with its own gravity, and the exact model has along-track gravity at
    O(L1/r): the identity is the consistent model's.)"""
    gaps = []
    for h in (140e3, 130e3, 120e3, 115e3):
        b = tm.drag_budget(tm.Mission().with_probe_altitude(h), "tidal", floor_altitude=h)
        gap = abs(b.force_orbiter / b.force - 1)
        assert gap < 2e-3
        gaps.append(gap / math.radians(b.alpha1) ** 2)
    assert max(gaps) < 2 * min(gaps)


def test_delta_v_propellant_and_decay_follow_the_force():
    """delta-v per day F/M day, propellant F day/(Isp g0), Gauss's circular decay
    2F/(M n) (closed-forms.md Sec. 4); twice the orbiter mass halves all three."""
    m = tm.Mission()
    b, b2 = tm.drag_budget(m, isp=220.0), tm.drag_budget(tm.Mission(M=2 * m.M), isp=220.0)
    n = math.sqrt(MU_EARTH / m.p**3)
    assert b.delta_v_per_day == pytest.approx(b.force / m.M * 86400, rel=1e-12)
    assert b.propellant_per_day == pytest.approx(b.force * 86400 / (220 * 9.80665), rel=1e-12)
    assert b.decay_per_day == pytest.approx(2 * b.force / (m.M * n) * 86.4, rel=1e-12)
    assert b2.decay_per_day == pytest.approx(b.decay_per_day / 2, rel=1e-9)
    assert b2.days_to_floor == pytest.approx(2 * b.days_to_floor, rel=1e-9)


def test_days_to_floor_against_the_exponential_decay_law():
    """In exponential air with a fixed drag geometry F = F0 exp(-(h - h0)/H), so the time to
    fall from h0 to h_f at dh/dt = -2F/(Mn) is H M n (1 - exp(-(h0 - h_f)/H)) / (2 F0). The
    pitch grows as the probes sink, which lifts them (620 m at 120 km: 6% of the density)
    and turns the tether from the wind (cos^3), so the drag grows more slowly and the
    model's time is longer, by less than 10% down to 120 km; the quadrature (exact for an
    exponential rate over each step) converges with the step (5 km and 1 km agree to
    0.5%)."""
    m = tm.Mission(atmosphere=Exponential(H=10e3))
    b = tm.drag_budget(m, floor_altitude=120e3)
    n = math.sqrt(MU_EARTH / m.p**3)
    law = 10e3 * m.M * n * (1 - math.exp(-1.0)) / (2 * b.force) / 86400
    assert law < b.days_to_floor < 1.1 * law
    fine = tm.drag_budget(m, floor_altitude=120e3, step=1e3)
    assert fine.days_to_floor == pytest.approx(b.days_to_floor, rel=0.005)


def test_budget_inputs_are_checked():
    for kw in ({"isp": 0.0}, {"isp": np.nan}, {"floor_altitude": 140e3}, {"step": -1.0}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            tm.drag_budget(tm.Mission(), **kw)
    with pytest.raises(TypeError, match="mission"):
        tm.drag_budget(tm.Params(0.5, 0.05))
