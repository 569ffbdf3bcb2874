"""Atmospheric density models: the Note's exponential air, USSA 1976 and NRLMSIS 2.1."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from .params import check_numbers, check_range

# Altitude grid [m] on which every atmosphere is tabulated for the equations of motion;
# above its top the density is taken as zero (drag never acts above the atmosphere).
TABLE_BOTTOM = 60e3
TABLE_TOP = 1000e3
TABLE_STEP = 250.0


class Atmosphere:
    """Base class: subclasses give ``density(h)``; the rest derives from it."""

    name = "atmosphere"

    def density(self, h) -> np.ndarray:  # pragma: no cover - abstract
        """Mass density [kg/m^3] at geometric altitude h [m]."""
        raise NotImplementedError

    def scale_height(self, h) -> np.ndarray:
        """Local density scale height H = -rho / (d rho/dh) [m] at altitude h [m]."""
        h = check_numbers("h", h)
        dh = 100.0
        return 2 * dh / (np.log(self.density(h - dh)) - np.log(self.density(h + dh)))

    def table(self) -> tuple[np.ndarray, np.ndarray]:
        """(h [m], ln rho [ln(kg/m^3)]) on the uniform grid used by :mod:`tethermodel.drag`
        (computed once per atmosphere; the arrays are read-only)."""
        return _table(self)

    def fitted(self, h: float) -> Exponential:
        """The exponential atmosphere through this one's density and scale height at h [m]."""
        return Exponential(rho_ref=float(self.density(h)), h_ref=float(h),
                           H=float(self.scale_height(h)))


@dataclass(frozen=True)
class Exponential(Atmosphere):
    """The Note's exponential air rho = rho_ref exp(-(h - h_ref)/H) (Note Sec. III.B).

    Parameters
    ----------
    rho_ref : float
        Density at h_ref [kg/m^3]; default: USSA 1976 at 130 km.
    h_ref : float
        Reference altitude [m].
    H : float
        Scale height [m], in [1 km, 100 km].
    """

    rho_ref: float = 8.24e-9
    h_ref: float = 130e3
    H: float = 10e3
    name = "exponential"

    def __post_init__(self) -> None:
        object.__setattr__(self, "rho_ref", check_range("rho_ref", self.rho_ref, 0.0, 1.0))
        object.__setattr__(self, "h_ref", check_range("h_ref", self.h_ref, 0.0, 1e6,
                                                      lo_open=False))
        object.__setattr__(self, "H", check_range("H", self.H, 1e3, 1e5, lo_open=False,
                                                  hi_open=False))

    def density(self, h) -> np.ndarray:
        """Mass density [kg/m^3] at altitude h [m]."""
        return self.rho_ref * np.exp(-(check_numbers("h", h) - self.h_ref) / self.H)

    def scale_height(self, h) -> np.ndarray:
        """The constant scale height [m]."""
        return np.full_like(check_numbers("h", h), self.H)


USSA_STEP = 10.0  # [m], altitude step of the tabulated standard atmosphere, with the
# layers' boundaries as points (where the temperature's gradient, so ln rho's slope,
# changes): ln rho linear between its points is within 4e-7 of the package's own density
# (its curvature away from them, at most 3e-8 per m^2 (at 200-1000 km), times step^2 / 8;
# a test holds it at random altitudes), except within a step above 86 km, where the
# package's lower and upper models meet with a jump of 2e-5 in density
_R0 = 6356766.0  # [m], USSA 1976's Earth radius for geopotential altitude
_LAYERS = np.r_[[_R0 * H / (_R0 - H) for H in (11e3, 20e3, 32e3, 47e3, 51e3, 71e3, 84852.0)],
                86e3, 91e3, 110e3, 120e3]  # [m], geometric


@functools.cache
def _ussa1976_profile() -> tuple[np.ndarray, np.ndarray]:
    """(z [m], ln rho [ln(kg/m^3)]) of USSA 1976 every USSA_STEP from 0 to 1000 km and at
    its layers' boundaries, computed once per process (about 0.3 s): the package computes
    the whole profile up to each altitude asked, 40-80 ms a call however few the
    altitudes, which made a design search in the standard atmosphere take 20-45 s instead
    of about one."""
    import ussa1976

    z = np.union1d(np.arange(0.0, 1000e3 + USSA_STEP / 2, USSA_STEP), _LAYERS)
    lnrho = np.log(ussa1976.compute(z=z, variables=["rho"])["rho"].values)
    z.flags.writeable = False
    lnrho.flags.writeable = False
    return z, lnrho


@dataclass(frozen=True)
class USSA1976(Atmosphere):
    """U.S. Standard Atmosphere 1976 (package ``ussa1976``), valid 0-1000 km."""

    name = "ussa1976"

    def density(self, h) -> np.ndarray:
        """Mass density [kg/m^3] at altitude h [m] (clipped to 0-1000 km), from the
        package's profile tabulated every :data:`USSA_STEP` (ln rho linear between)."""
        z = np.clip(check_numbers("h", h), 0.0, 1000e3)
        if z.size == 0:
            return z
        grid, lnrho = _ussa1976_profile()
        return np.exp(np.interp(z, grid, lnrho))


@dataclass(frozen=True)
class NRLMSIS(Atmosphere):
    """NRLMSIS 2.1 (package ``pymsis``) with explicit space weather (nothing is downloaded).

    Parameters
    ----------
    f107 : float
        Daily solar flux F10.7 [sfu], in [50, 400].
    f107a : float
        81-day mean F10.7 [sfu], in [50, 400].
    ap : float
        Daily geomagnetic index Ap [-], in [0, 400].
    lat, lon : float
        Geodetic latitude and longitude [deg].
    date : str
        UTC date and time (ISO 8601).
    """

    f107: float = 150.0
    f107a: float = 150.0
    ap: float = 4.0
    lat: float = 0.0
    lon: float = 0.0
    date: str = "2020-03-20T12:00"
    name = "nrlmsis"

    def __post_init__(self) -> None:
        check_range("f107", self.f107, 50.0, 400.0, lo_open=False, hi_open=False)
        check_range("f107a", self.f107a, 50.0, 400.0, lo_open=False, hi_open=False)
        check_range("ap", self.ap, 0.0, 400.0, lo_open=False, hi_open=False)
        check_range("lat", self.lat, -90.0, 90.0, lo_open=False, hi_open=False)
        check_range("lon", self.lon, -180.0, 360.0, lo_open=False, hi_open=False)
        try:  # the date pymsis will read, refused here naming it
            when = np.datetime64(self.date) if isinstance(self.date, str) else None
        except ValueError:
            when = None
        if when is None or not np.datetime64("1950-01-01") <= when <= np.datetime64("2100-01-01"):
            raise ValueError(f"date must be an ISO 8601 UTC date and time between 1950 and "
                             f"2100 (e.g. 2020-03-20T12:00), got {str(self.date)[:40]!r}")

    def density(self, h) -> np.ndarray:
        """Total mass density [kg/m^3] at altitude h [m]."""
        import pymsis

        h = check_numbers("h", h)
        out = pymsis.calculate(np.datetime64(self.date), self.lon, self.lat,
                               np.clip(h, 0.0, 1000e3).ravel() / 1e3, f107s=[self.f107],
                               f107as=[self.f107a], aps=[[self.ap] * 7], version=2.1)
        return np.asarray(out, dtype=float)[..., 0].reshape(h.shape)


@dataclass(frozen=True)
class Scaled(Atmosphere):
    """Another atmosphere's density times ``factor`` (a density uncertainty: space weather,
    model error; :mod:`tethermodel.uncertainty`).

    Parameters
    ----------
    base : Atmosphere
    factor : float
        Density factor [-], in (0, 1000].
    """

    base: Atmosphere = field(default_factory=lambda: Exponential())
    factor: float = 1.0
    name = "scaled"

    def __post_init__(self) -> None:
        if not isinstance(self.base, Atmosphere):
            raise TypeError(f"base must be an Atmosphere, got {type(self.base).__name__}")
        check_range("factor", self.factor, 0.0, 1e3, hi_open=False)

    def density(self, h) -> np.ndarray:
        """The base's density times the factor [kg/m^3] at altitude h [m]."""
        return self.factor * self.base.density(check_numbers("h", h))

    def table(self) -> tuple[np.ndarray, np.ndarray]:
        """The base's table shifted by ln(factor) (the base's density is not recomputed)."""
        h, lnrho = self.base.table()
        out = lnrho + np.log(self.factor)
        out.flags.writeable = False
        return h, out


@functools.lru_cache(maxsize=64)
def _table(atm: Atmosphere) -> tuple[np.ndarray, np.ndarray]:
    h = np.arange(TABLE_BOTTOM, TABLE_TOP + TABLE_STEP / 2, TABLE_STEP)
    lnrho = np.log(atm.density(h))
    h.flags.writeable = False
    lnrho.flags.writeable = False
    return h, lnrho


ATMOSPHERES = {"exponential": Exponential, "ussa1976": USSA1976, "nrlmsis": NRLMSIS}
