"""The lumped chain: a mission's tether split into beads and segments, dimensionless
(docs/lumped.md Sec. 1-2), and the orbit record its kernels read."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..mission import MU_EARTH, Mission
from ..params import R_EARTH, check_range, check_type

OMEGA_EARTH = 7.2921159e-5  # [rad/s], the Earth's sidereal rotation rate (closed-forms.md Sec. 5)
BEADS = 10  # default interior beads per link
# default ratio of link 1's top segment to its bottom one (link j: GRADING^(L_j/L1)):
# segments shrink geometrically toward each probe, where the air is densest and the tether
# bends (lumped.md Sec. 2)
GRADING = 8.0
MAX_GRADING = 1000.0
MAX_BEADS = 100
# the orbit record of a chain (Chain.orbit), by name: the kernels read its slots
ORBIT_FIELDS = ("e", "mean_motion", "lam", "r_earth", "earth_rate", "sin_i", "cos_i",
                "rotating_air", "drag", "table_start", "table_idh")
(O_E, O_MEAN_MOTION, O_LAM, O_R_EARTH, O_EARTH_RATE, O_SIN_I, O_COS_I, O_ROTATING, O_DRAG,
 O_TABLE_START, O_TABLE_IDH) = range(len(ORBIT_FIELDS))


class ChainRefused(ValueError):
    """A chain the lumped model's integrator cannot handle, refused before it starts
    (:func:`drag_inertia_ratio`)."""


@dataclass(frozen=True, eq=False)
class Chain:
    """A discretised tether: bodies 0..nb-1 from the top, segment j joins body j - 1 (the
    orbiter for j = 0) to body j. Dimensionless (module docstring).

    Attributes
    ----------
    mass : ndarray (nb,)
        Body masses [m1]: probes plus half of each adjoining segment's tether.
    rest : ndarray (nb,)
        Unstretched segment lengths [L1].
    stiffness, damping : ndarray (nb,)
        Segment EA / rest [m1 / tau^2] and Kelvin-Voigt eta A / rest [m1 / tau].
    cd_tether : ndarray (nb,)
        Segment drag coefficient C_Dt d rho_ref L1^2 / (2 m1) [-] (0: no drag).
    cd_probe : ndarray (nb,)
        Body drag coefficient C_Dp A rho_ref L1 / (2 m1) [-], non-zero at the probes only.
    probes : tuple of int
        Body indices of the probes, from the top.
    orbit : ndarray (11,)
        The orbit record, slots named by :data:`ORBIT_FIELDS` (index ``O_<FIELD>``): e,
        mean motion [1/tau], lam = L1/p, R_E/L1, Earth rate [1/tau], sin i, cos i, rotating
        air (0/1), drag (0/1), density table start [L1], 1 / table step [1/L1].
    lnf : ndarray
        ln(rho / rho_ref) on the table (:meth:`tethermodel.Mission.drag`).
    length_unit, time_unit, mass_unit : float
        L1 [m], tau [s], m1 [kg].
    """

    mass: np.ndarray
    rest: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    cd_tether: np.ndarray
    cd_probe: np.ndarray
    probes: tuple
    orbit: np.ndarray
    lnf: np.ndarray
    length_unit: float
    time_unit: float
    mass_unit: float

    @property
    def bodies(self) -> int:
        """Number of bodies (beads and probes) [-]."""
        return self.mass.size

    @property
    def force_unit(self) -> float:
        """m1 L1 / tau^2 [N]."""
        return self.mass_unit * self.length_unit / self.time_unit**2

    def links(self) -> list[slice]:
        """Segment indices of each link (link j ends at probe j)."""
        starts = (0, *(q + 1 for q in self.probes[:-1]))
        return [slice(s, q + 1) for s, q in zip(starts, self.probes, strict=True)]


def build(lengths, masses, areas, *, beads: int = BEADS, grading: float = GRADING,
          diameter: float = 1e-3,
          tether_density: float = 970.0, youngs_modulus: float = 110e9,
          damping_ratio: float = 0.0, perigee_radius: float = R_EARTH + 230e3, e: float = 0.0,
          inclination: float = 0.0, rotating_air: bool = False, drag=None,
          rho_ref: float = 0.0, cd_tether: float = 2.2, cd_probe: float = 2.2) -> Chain:
    """A chain of links hanging from the orbiter (SI in, dimensionless out).

    Parameters
    ----------
    lengths, masses, areas : sequences of float
        Per link from the top: unstretched length [m], the probe at its lower end [kg] and
        its frontal area [m^2].
    beads : int
        Interior beads per link, in [1, MAX_BEADS].
    grading : float
        Link 1's top segment over its bottom one [-], in [1, MAX_GRADING] (1: equal
        segments); link j's ratio is grading^(L_j / L1) (lumped.md Sec. 2).
    diameter, tether_density, youngs_modulus : float
        [m], [kg/m^3], [Pa].
    damping_ratio : float
        Kelvin-Voigt damping as the ratio of the bounce of all probes on link 1 [-]
        (docs/lumped.md Sec. 2).
    perigee_radius : float
        Orbiter perigee radius [m].
    e, inclination : float
        Orbit eccentricity [-] and inclination [rad].
    rotating_air : bool
        The air co-rotates with the Earth (closed-forms.md Sec. 5).
    drag : tethermodel.drag.Drag or None
        Density table (from :meth:`Mission.drag`); None: no drag.
    rho_ref : float
        The density the table is relative to [kg/m^3].
    cd_tether, cd_probe : float
        Drag coefficients [-].
    """
    beads = check_beads(beads)
    grading = check_range("grading", grading, 1.0, MAX_GRADING, lo_open=False, hi_open=False)
    L1 = float(lengths[0])
    p = perigee_radius * (1 + e)
    tau = math.sqrt(p**3 / MU_EARTH)
    m1 = float(masses[0])
    area = math.pi * diameter**2 / 4
    lam_t = tether_density * area  # [kg/m]
    rest, mass, cdt, cdp, probes = [], [], [], [], []
    for L, m_probe in zip(lengths, masses, strict=True):
        # geometric segments, top over bottom = grading^(L / L1): the same shrink per metre
        # in every link (the air's e-folding is per metre)
        shape = grading ** (-L / L1 * np.arange(beads + 1) / beads)
        for seg in L * shape / shape.sum():
            rest.append(seg)
            mass.append(lam_t * seg / 2)  # this body's share of the segment above it
            if len(mass) > 1:
                mass[-2] += lam_t * seg / 2  # ... and the body above's share
            cdt.append(cd_tether * diameter * L1**2 / (2 * m1))
            cdp.append(0.0)
        mass[-1] += m_probe
        probes.append(len(mass) - 1)
    for q, a in zip(probes, areas, strict=True):
        cdp[q] = cd_probe * a * L1 / (2 * m1)
    rest_si = np.array(rest)
    ea = youngs_modulus * area
    wb = math.sqrt(ea / (lengths[0] * sum(masses)))  # bounce on link 1 [rad/s]
    eta_a = 2 * damping_ratio * ea / wb  # eta A [N s]
    if drag is None:
        rho_ref, h0, idh, lnf, on = 0.0, 0.0, 0.0, np.zeros(2), 0.0
    else:
        # a writable copy: numba compiles read-only arrays separately
        h0, idh, lnf, on = drag.h0, 1 / drag.dh, np.array(drag.lnf, dtype=float), 1.0
    nbar = (1 - e * e) ** 1.5
    orbit = np.empty(len(ORBIT_FIELDS))
    orbit[O_E], orbit[O_MEAN_MOTION], orbit[O_LAM], orbit[O_R_EARTH] = e, nbar, L1 / p, R_EARTH / L1
    orbit[O_EARTH_RATE], orbit[O_ROTATING] = OMEGA_EARTH * tau, float(rotating_air)
    orbit[O_SIN_I], orbit[O_COS_I] = math.sin(inclination), math.cos(inclination)
    orbit[O_DRAG], orbit[O_TABLE_START], orbit[O_TABLE_IDH] = on, h0, idh
    return Chain(mass=np.array(mass) / m1, rest=rest_si / L1,
                 stiffness=ea / rest_si * tau**2 / m1, damping=eta_a / rest_si * tau / m1,
                 cd_tether=np.array(cdt) * rho_ref, cd_probe=np.array(cdp) * rho_ref,
                 probes=tuple(probes), orbit=orbit, lnf=lnf, length_unit=L1, time_unit=tau,
                 mass_unit=m1)


def chain(mission: Mission, beads: int = BEADS, *, grading: float = GRADING, drag: bool = True,
          rotating_air: bool = False) -> Chain:
    """The lumped chain of a mission (its two links, probes, tether and air)."""
    check_type("mission", mission, Mission)
    return build((mission.L1, mission.L2), (mission.m1, mission.m1 * mission.eps_m),
                 (mission.area1, mission.area1 * mission.eps_m ** (2 / 3)), beads=beads,
                 grading=grading,
                 diameter=mission.tether_diameter, tether_density=mission.tether_density,
                 youngs_modulus=mission.youngs_modulus, damping_ratio=mission.damping_ratio,
                 perigee_radius=R_EARTH + mission.perigee_altitude, e=mission.e,
                 inclination=mission.inclination, rotating_air=rotating_air,
                 drag=mission.drag() if drag else None,
                 rho_ref=float(mission.atmosphere.density(mission.probe_perigee_altitude)),
                 cd_tether=mission.cd_tether,
                 cd_probe=mission.cd_probe)


def check_beads(beads) -> int:
    n = int(check_range("beads", beads, 1, MAX_BEADS, lo_open=False, hi_open=False))
    if n != beads:
        raise ValueError(f"beads must be an integer in [1, {MAX_BEADS}], got {beads!r}")
    return n
