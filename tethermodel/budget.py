"""The orbiter's drag budget: what holding the probes in the air costs (docs/drag.md Sec. 8).

Tether and probe drag reach the orbiter through the upper link: in the steady state on a
circular orbit the along-track tidal force vanishes (Hill's equations), so the along-track
force at the orbiter's end of link 1 carries the whole drag of tether and probes. In the
rigid-link models that force is the link's tension T1 along it (T1 sin alpha1 along-track)
plus the shear S1 across it (S1 cos alpha1) that a rigid link under a distributed load
passes to its pin: S1 = (moment of link 1's tether drag about probe 1) / L1, about H/L1 of
that drag (8% at the Note's mission). The orbiter must make the force up (every fixed-orbit
run assumes it does); otherwise the orbit decays at the Gauss rate da/dt = -2 F / (M n)
(closed-forms.md Sec. 4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from .drag import phi1, phi2
from .eom import tensions_along
from .mission import LOWEST_PROBE_ALTITUDE, MU_EARTH, R_EARTH, Mission
from .params import check_range, check_type
from .steady import steady_pitch

G0 = 9.80665  # [m/s^2], standard gravity (specific impulse in seconds)
DAY = 86400.0  # [s]


@dataclass(frozen=True)
class DragBudget:
    """The orbiter's drag budget at one lower-probe altitude (circular orbit, steady pitch).

    Attributes
    ----------
    probe_altitude : float
        Lower probe's altitude [km].
    alpha1, alpha2 : float
        Steady pitch [deg].
    force_tether, force_probes, force : float
        Along-track drag on the tether, on the probes, and their sum [N].
    force_orbiter : float
        The along-track force at the orbiter's end of link 1 from the model's tension T1
        and the link's shear S1, T1 sin(alpha1) + S1 cos(alpha1) [N]: equals ``force`` in the
        steady state (an independent check of the quadrature).
    delta_v_per_day : float
        Velocity the orbiter must make up [m/s per day].
    propellant_per_day : float
        Propellant for it at the given specific impulse [kg per day].
    decay_per_day : float
        Uncompensated fall of the orbit's semi-major axis [km per day].
    days_to_floor : float
        Uncompensated days until the lower probe reaches the floor altitude (the drag, and
        the steady pitch, recomputed as it sinks) [days]; inf when the drag is nil.
    """

    probe_altitude: float
    alpha1: float
    alpha2: float
    force_tether: float
    force_probes: float
    force: float
    force_orbiter: float
    delta_v_per_day: float
    propellant_per_day: float
    decay_per_day: float
    days_to_floor: float


class Forces(NamedTuple):
    """The steady state on a circular orbit: pitch [rad], along-track forces and the links'
    tensions [N]."""

    alpha1: float
    alpha2: float
    tether: float
    probes: float
    at_orbiter: float
    tension1: float
    tension2: float


def steady_forces(mission: Mission, model: str = "tidal", pitch=None) -> Forces:
    """The steady pitch (alpha1, alpha2) [rad] of ``mission`` on a circular orbit at its
    perigee altitude, the along-track drag of the tether and of the probes [N], the
    along-track force at the orbiter's end of link 1 [N] (module docstring) and the
    tensions of the two links [N].

    Parameters
    ----------
    mission : Mission
        Its eccentricity is set to zero.
    model : str
        Model of the steady pitch and the tension ("tidal", "exact" or "note").
    pitch : (float, float), optional
        The steady pitch [rad] when already known (default: :func:`steady_pitch`).
    """
    m = replace(mission, e=0.0)
    a1, a2 = steady_pitch(m, model) if pitch is None else pitch
    c1, c2 = math.cos(a1), math.cos(a2)
    r = m.p
    V = math.sqrt(MU_EARTH / r)  # the wind: the orbital speed (docs/drag.md Sec. 1)
    atm = m.atmosphere
    h1 = r - R_EARTH - m.L1 * c1  # docs/drag.md Sec. 2
    h2 = h1 - m.L2 * c2
    rho1, rho2 = float(atm.density(h1)), float(atm.density(h2))
    H1, H2 = float(atm.scale_height(h1)), float(atm.scale_height(h2))
    # normal force 1/2 rho C_D d (V cos a)^2 per unit length, its along-track part cos a;
    # int rho ds over link j = rho at its bottom L_j phi1(L_j cos a_j / H_j) (drag.md Sec. 3)
    q = 0.5 * V * V
    x1, x2 = m.L1 * c1 / H1, m.L2 * c2 / H2
    w = q * m.cd_tether * m.tether_diameter  # normal load per unit length / (rho cos^2 a)
    tether = w * (c1**3 * rho1 * m.L1 * float(phi1(x1)) + c2**3 * rho2 * m.L2 * float(phi1(x2)))
    # link 1's shear at the orbiter: int rho (L1 - s) ds = rho1 L1^2 (phi1 - phi2), over L1
    shear = w * c1**2 * rho1 * m.L1 * float(phi1(x1) - phi2(x1))
    probes = q * m.cd_probe * m.area1 * (rho1 + m.eps_m ** (2 / 3) * rho2)  # A2 = A1 eps^(2/3)
    p, d = m.params(), m.drag()
    y = np.array([a1, a2, 0.0, 0.0])
    t1, t2 = (float(t) * m.tension_unit for t in tensions_along(model, p, 0.0, y, d))
    return Forces(a1, a2, tether, probes, t1 * math.sin(a1) + shear * c1, t1, t2)


def drag_budget(mission: Mission, model: str = "tidal", *, isp: float = 300.0,
                floor_altitude: float = LOWEST_PROBE_ALTITUDE,
                step: float = 5e3) -> DragBudget:
    """The orbiter's drag budget with the lower probe at the mission's perigee altitude, on
    a circular orbit at the steady drag pitch (:func:`tethermodel.steady_pitch`).

    Parameters
    ----------
    mission : Mission
        The mission (its eccentricity is set to zero).
    model : str
        Model of the steady pitch and the tension ("tidal", "exact" or "note").
    isp : float
        Specific impulse of the orbiter's make-up thrust [s].
    floor_altitude : float
        Lower-probe altitude at which the uncompensated decay is stopped [m].
    step : float
        Altitude step of the decay quadrature [m] (the rate is taken exponential in the
        altitude over each step).

    Returns
    -------
    DragBudget
        In SI units as a person reads them (N, m/s, kg, km, days).
    """
    check_type("mission", mission, Mission)
    isp = check_range("isp", isp, 0.0, 1e5)
    h0 = mission.probe_perigee_altitude
    floor_altitude = check_range("floor_altitude", floor_altitude, LOWEST_PROBE_ALTITUDE,
                                 h0, lo_open=False, hi_open=False)
    step = check_range("step", step, 0.0, 1e5)
    a1, a2, tether, probes, at_orbiter, _, _ = steady_forces(mission, model)
    force = tether + probes
    n = math.sqrt(MU_EARTH / replace(mission, e=0.0).p ** 3)
    # Gauss, circular orbit: da/dt = -2 F / (M n); each altitude falls at the orbit's rate
    heights = np.linspace(h0, floor_altitude, max(2, int(math.ceil((h0 - floor_altitude)
                                                                    / step)) + 1))
    rates = np.array([2 * sum(steady_forces(mission.with_probe_altitude(h), model)[2:4])
                      / (mission.M * n) for h in heights])  # [m/s]
    if h0 > floor_altitude and np.all(rates > 0):
        # each step with the rate exponential in h between its ends (exact for exponential
        # air at a fixed pitch): t = dh (1/r_top - 1/r_bottom) / ln(r_bottom / r_top)
        top, bottom, dh = rates[:-1], rates[1:], -np.diff(heights)
        ratio = np.log(bottom / top)
        flat = np.abs(ratio) < 1e-12
        steps = np.where(flat, dh / top, dh * (1 / top - 1 / bottom) / np.where(flat, 1, ratio))
        seconds = float(np.sum(steps))
    else:
        seconds = 0.0 if h0 <= floor_altitude else math.inf
    return DragBudget(
        probe_altitude=h0 / 1e3, alpha1=math.degrees(a1), alpha2=math.degrees(a2),
        force_tether=tether, force_probes=probes, force=force, force_orbiter=at_orbiter,
        delta_v_per_day=force / mission.M * DAY,
        propellant_per_day=force * DAY / (isp * G0),
        decay_per_day=2 * force / (mission.M * n) * DAY / 1e3,
        days_to_floor=seconds / DAY)
