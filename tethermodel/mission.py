"""Mission parameters in SI units: the edge between the world and the unitless core."""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from .atmosphere import ATMOSPHERES, TABLE_STEP, Atmosphere, Exponential, Scaled
from .drag import Drag
from .params import R_EARTH, RATIO_RANGE, BelowSurfaceWarning, Params, check_range

MU_EARTH = 3.986004418e14  # [m^3/s^2]
LOWEST_PROBE_ALTITUDE = 90e3  # [m], bottom of the validity of the drag model


@dataclass(frozen=True)
class Mission:
    """A dual-probe mission (the Note's typical values as defaults, Sec. II; docs/drag.md).

    Parameters
    ----------
    m1 : float
        Upper probe mass [kg], in (0, 1e5].
    eps_m : float
        Probe mass ratio m2/m1 [-], in (1e-6, 1e6) (as Params').
    M : float
        Orbiter mass [kg], > (1 + eps_m) m1 (the orbiter is taken to follow its Kepler orbit).
    length : float
        Total tether length L1 + L2 [m], in (0, 1000 km].
    eps_L : float
        Length ratio L2/L1 [-], in (1e-6, 1e6).
    perigee_altitude : float
        Orbiter perigee altitude [m]; the lower probe's, perigee_altitude - length, must lie in
        [90 km, perigee_altitude).
    e : float
        Eccentricity [-], in [0, 1).
    tether_diameter : float
        [m], in (0, 0.1].
    cd_tether, cd_probe : float
        Drag coefficients [-], in (0, 10].
    area1 : float
        Frontal area of probe 1 [m^2], in (0, 100]; A2 = A1 eps_m^(2/3).
    atmosphere : Atmosphere
        Density model; default the Note's exponential air with H = 10 km.
    tether_density : float
        Tether material density [kg/m^3], in (0, 20000]; default 970, ultra-high-molecular-
        weight polyethylene fibre (Spectra, Dyneema: 970-980 kg/m^3, docs/closed-forms.md
        Sec. 3). Used only by the lumped-mass model (:mod:`tethermodel.lumped`); the rigid
        models are massless.
    youngs_modulus : float
        Tether axial modulus E [Pa], in [1e8, 1e12]; default 110 GPa (the same fibres:
        manufacturers give about 100-120 GPa; a braid is softer, closed-forms.md Sec. 3).
    damping_ratio : float
        Kelvin-Voigt internal damping [-], in [0, 1], as the damping ratio of the probes'
        bounce on link 1 (docs/lumped.md Sec. 2); default 0.05, an assumption (fibre loss
        factors are of order 1e-2 to 1e-1).
    inclination : float
        Orbit inclination i [rad], in [0, pi]; default 0. Sets the cross-track wind of air
        rotating with the Earth (closed-forms.md Sec. 5) when the lumped model asks for it.
    """

    m1: float = 200.0
    eps_m: float = 0.5
    M: float = 90_000.0
    length: float = 100e3
    eps_L: float = 0.02
    perigee_altitude: float = 230e3
    e: float = 0.0
    tether_diameter: float = 1e-3
    cd_tether: float = 2.2
    cd_probe: float = 2.2
    area1: float = 0.5
    atmosphere: Atmosphere = field(default_factory=Exponential)
    tether_density: float = 970.0
    youngs_modulus: float = 110e9
    damping_ratio: float = 0.05
    inclination: float = 0.0

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "m1", check_range("m1", self.m1, 0.0, 1e5, hi_open=False))
        s(self, "eps_m", check_range("eps_m", self.eps_m, *RATIO_RANGE))
        s(self, "M", check_range("M", self.M, (1 + self.eps_m) * self.m1, None))
        s(self, "length", check_range("length", self.length, 0.0, 1e6, hi_open=False))
        s(self, "eps_L", check_range("eps_L", self.eps_L, *RATIO_RANGE))
        s(self, "perigee_altitude", check_range(
            "perigee_altitude", self.perigee_altitude, LOWEST_PROBE_ALTITUDE + self.length,
            2e6, lo_open=False, hi_open=False))
        s(self, "e", check_range("e", self.e, 0.0, 1.0, lo_open=False))
        s(self, "tether_diameter", check_range("tether_diameter", self.tether_diameter,
                                               0.0, 0.1, hi_open=False))
        s(self, "cd_tether", check_range("cd_tether", self.cd_tether, 0.0, 10.0, hi_open=False))
        s(self, "cd_probe", check_range("cd_probe", self.cd_probe, 0.0, 10.0, hi_open=False))
        s(self, "area1", check_range("area1", self.area1, 0.0, 100.0, hi_open=False))
        s(self, "tether_density", check_range("tether_density", self.tether_density, 0.0,
                                              2e4, hi_open=False))
        s(self, "youngs_modulus", check_range("youngs_modulus", self.youngs_modulus, 1e8,
                                              1e12, lo_open=False, hi_open=False))
        s(self, "damping_ratio", check_range("damping_ratio", self.damping_ratio, 0.0, 1.0,
                                             lo_open=False, hi_open=False))
        s(self, "inclination", check_range("inclination", self.inclination, 0.0, math.pi,
                                           lo_open=False, hi_open=False))
        if not isinstance(self.atmosphere, Atmosphere):
            raise ValueError(f"atmosphere must be an Atmosphere, got {self.atmosphere!r}")

    @property
    def L1(self) -> float:
        """Upper segment length [m]."""
        return self.length / (1 + self.eps_L)

    @property
    def L2(self) -> float:
        """Lower segment length [m]."""
        return self.length - self.L1

    @property
    def tether_mass(self) -> float:
        """The tether's mass, tether_density pi d^2 / 4 (L1 + L2) [kg]."""
        return self.tether_density * math.pi * self.tether_diameter ** 2 / 4 * self.length

    @property
    def p(self) -> float:
        """Semi-latus rectum of the orbiter's orbit [m]."""
        return (R_EARTH + self.perigee_altitude) * (1 + self.e)

    @property
    def probe_perigee_altitude(self) -> float:
        """Lower probe altitude at perigee when hanging straight [m]."""
        return self.perigee_altitude - self.length

    @property
    def orbital_rate(self) -> float:
        """Mean motion n [rad/s]."""
        a = self.p / (1 - self.e**2)
        return math.sqrt(MU_EARTH / a**3)

    def time_since_perigee(self, theta) -> np.ndarray:
        """Time since the first perigee at true anomaly ``theta`` [rad] (any number of
        orbits), by Kepler's equation: E = 2 atan(sqrt((1-e)/(1+e)) tan(theta/2)),
        M = E - e sin E, t = (M + 2 pi k) / n over orbit k [s]."""
        theta = np.asarray(theta, dtype=float)
        k = np.floor((theta + np.pi) / (2 * np.pi))  # orbit count, theta - 2 pi k in [-pi, pi)
        th = theta - 2 * np.pi * k
        E = 2 * np.arctan(np.sqrt((1 - self.e) / (1 + self.e)) * np.tan(th / 2))
        return (E - self.e * np.sin(E) + 2 * np.pi * k) / self.orbital_rate

    @property
    def tension_unit(self) -> float:
        """Unit of the tensions of :func:`tethermodel.simulate`, m1 L1 mu / p^3 [N]."""
        return self.m1 * self.L1 * MU_EARTH / self.p**3

    def to_json_dict(self) -> dict:
        """The mission as JSON data: its fields, the atmosphere as its kind and fields (the
        spec stored with a study or a design search)."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        fields["atmosphere"] = _atmosphere_json(self.atmosphere)
        return fields

    @classmethod
    def from_json_dict(cls, d: dict) -> Mission:
        """The mission of :meth:`to_json_dict` (validated as any Mission)."""
        d = dict(d)
        return cls(**{**d, "atmosphere": _atmosphere_from(d["atmosphere"])})

    def with_probe_altitude(self, h: float) -> Mission:
        """The same mission with the lower probe's perigee altitude h [m]."""
        return replace(self, perigee_altitude=h + self.length)

    def params(self) -> Params:
        """Dimensionless parameters, with lam = L1/p."""
        with warnings.catch_warnings():  # the SI inputs place the probe: no guess of a scale
            warnings.simplefilter("ignore", BelowSurfaceWarning)
            return Params(eps_m=self.eps_m, eps_L=self.eps_L, e=self.e, lam=self.L1 / self.p)

    def drag(self) -> Drag:
        """Dimensionless drag data; rho_ref is the density at the lower probe's perigee altitude
        (docs/drag.md Sec. 4)."""
        rho_ref = float(self.atmosphere.density(self.probe_perigee_altitude))
        h, _ = self.atmosphere.table()
        L1, p = self.L1, self.p
        return Drag(bt=self.cd_tether * self.tether_diameter * p**2 * rho_ref / (2 * self.m1),
                    bp=self.cd_probe * self.area1 * p**2 * rho_ref / (2 * self.m1 * L1),
                    a23=self.eps_m ** (2 / 3), lam=L1 / p, re=R_EARTH / L1, h0=h[0] / L1,
                    dh=TABLE_STEP / L1, lnf=_relative_table(self.atmosphere, rho_ref))


@functools.lru_cache(maxsize=64)
def _relative_table(atmosphere: Atmosphere, rho_ref: float) -> np.ndarray:
    """ln(rho / rho_ref) on the atmosphere's table grid (docs/drag.md Sec. 4), read-only:
    one array shared by the Drags of every mission with this atmosphere and reference
    density (a 16 x 16 map built 256 copies of it, 13 ms per map in the server)."""
    lnf = atmosphere.table()[1] - math.log(rho_ref)
    lnf.flags.writeable = False
    return lnf


def _atmosphere_json(a: Atmosphere) -> dict:
    out = {"kind": a.name}
    for f in dataclasses.fields(a):
        v = getattr(a, f.name)
        out[f.name] = _atmosphere_json(v) if isinstance(v, Atmosphere) else v
    return out


def _atmosphere_from(d: dict) -> Atmosphere:
    kinds = {**ATMOSPHERES, Scaled.name: Scaled}
    d = dict(d)
    kind = kinds.get(d.pop("kind", None))
    if kind is None:
        raise ValueError("not a stored mission (an unknown atmosphere)")
    return kind(**{k: _atmosphere_from(v) if isinstance(v, dict) else v for k, v in d.items()})
