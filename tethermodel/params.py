"""Dimensionless parameters of the dual-probe tether (the Note, Sec. II)."""

from __future__ import annotations

import math
import numbers
import warnings
from dataclasses import dataclass

import numpy as np


def check_range(name: str, value: float, lo: float | None, hi: float | None, *,
                lo_open: bool = True, hi_open: bool = True) -> float:
    """Return ``value`` as float or raise ``ValueError`` naming ``name`` and its range.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : float
        Value to check: a real number (not a bool, not a string); NaN and infinities are
        always refused.
    lo, hi : float or None
        Bounds of the valid interval (None = unbounded).
    lo_open, hi_open : bool
        Whether each bound is excluded.
    """
    def rng() -> str:  # written only for a message: formatting it costs more than the check
        left = "(" if lo_open or lo is None else "["
        right = ")" if hi_open or hi is None else "]"
        return f"{left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{right}"

    if type(value) is not float and (isinstance(value, bool | np.bool_)
                                     or not isinstance(value, numbers.Real)):
        raise ValueError(f"{name} must be a number in {rng()}, got {_short(value)}")
    v = float(value)
    ok = math.isfinite(v)
    if ok and lo is not None:
        ok = v > lo if lo_open else v >= lo
    if ok and hi is not None:
        ok = v < hi if hi_open else v <= hi
    if not ok:
        raise ValueError(f"{name} must be in {rng()}, got {_short(value)}")
    return v


def _short(value) -> str:
    """``repr(value)``, cut to 60 characters for a message."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def check_numbers(name: str, values) -> np.ndarray:
    """``values`` (a number or an array of any shape) as a float array, or raise
    ``TypeError`` (not real numbers: strings, bools, objects) or ``ValueError`` (NaN or an
    infinity) naming ``name``."""
    if isinstance(values, str | bytes):
        raise TypeError(f"{name} must be numbers, got the string {_short(values)}")
    try:
        arr = np.asarray(values)
    except (ValueError, TypeError):  # ragged nesting
        raise TypeError(f"{name} must be numbers, got {_short(values)}") from None
    if arr.dtype.kind not in "iuf" or (arr.dtype.kind == "O"):
        raise TypeError(f"{name} must be real numbers, got {_short(values)}")
    arr = arr.astype(float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite numbers, got {_short(values)}")
    return arr


def check_values(name: str, values, lo: float | None = None, hi: float | None = None, *,
                 lo_open: bool = True, hi_open: bool = True) -> np.ndarray:
    """``values`` as a non-empty 1-D float array (a single number counts as one) of finite
    real numbers in the range (as :func:`check_range`'s), or raise ``ValueError`` /
    ``TypeError`` naming ``name``."""
    arr = np.atleast_1d(check_numbers(name, values))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence of numbers, got shape "
                         f"{arr.shape}")
    for v in (arr.min(), arr.max()):
        check_range(name, float(v), lo, hi, lo_open=lo_open, hi_open=hi_open)
    return arr


def check_type(name: str, value, cls: type):
    """Return ``value`` if it is a ``cls``, else raise ``TypeError`` naming ``name``."""
    if not isinstance(value, cls):
        raise TypeError(f"{name} must be a {cls.__module__.split('.')[0]}.{cls.__name__}, "
                        f"got {type(value).__name__} {_short(value)}")
    return value


def check_orbits(orbits) -> int:
    """Return ``orbits`` as int if it is a whole number in [1, 100000], else raise ValueError."""
    n = int(check_range("orbits", orbits, 1, 1e5, lo_open=False, hi_open=False))
    if n != orbits:
        raise ValueError(f"orbits must be an integer in [1, 100000], got {orbits!r}")
    return n


def check_y0(y0, n: int = 4):
    """Return the initial state as a float array (n,), or raise ValueError.

    Parameters
    ----------
    y0 : sequence of n real numbers (not bools, not strings), all finite
        [alpha1, alpha2, alpha1', alpha2'] [rad, rad, -, -] for n = 4; [alpha, alpha'] for
        the dumbbell (n = 2).
    """
    def refused() -> ValueError:  # the message only when refused (a batch checks each y0)
        form = "[alpha1, alpha2, alpha1', alpha2']" if n == 4 else "[alpha, alpha']"
        return ValueError(f"y0 must be {n} finite numbers {form}, got {_short(y0)}")

    try:
        arr = np.asarray(y0, dtype=object)
    except Exception:  # noqa: BLE001 - anything that is not a sequence of numbers
        raise refused() from None
    items = list(arr) if arr.shape == (n,) else []
    if len(items) != n or any(isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Real)
                              for v in items):
        raise refused()
    y = np.array(items, dtype=float)
    if not np.all(np.isfinite(y)):
        raise refused()
    return y


RATIO_RANGE = (1e-6, 1e6)  # valid eps_m and eps_L [-]
NOTE_L1 = 100e3  # [m], the Note's upper tether: the scale of the "below the surface" warning
R_EARTH = 6378.137e3  # [m], equatorial


class BelowSurfaceWarning(UserWarning):
    """A Params' lam and e that, at the Note's scale, put the lower probe underground."""


@dataclass(frozen=True)
class Params:
    """Dimensionless parameters of the system.

    Parameters
    ----------
    eps_m : float
        Probe mass ratio m2/m1 [-], in [1e-6, 1e6] (beyond, the equations' coefficients
        1/(eps_m eps_L) and their products overflow).
    eps_L : float
        Tether length ratio L2/L1 [-], in [1e-6, 1e6].
    e : float
        Orbiter orbit eccentricity [-], in [0, 1).
    lam : float or None
        L1/p, upper tether length over the orbit's semi-latus rectum [-]; needed only by
        the ``"exact"`` model. Must satisfy 0 < lam and lam (1 + eps_L) (1 + e) < 1 (the
        chain ends above the attracting centre, also at perigee).
    """

    eps_m: float
    eps_L: float
    e: float = 0.0
    lam: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "eps_m", check_range("eps_m", self.eps_m, *RATIO_RANGE,
                                                      lo_open=False, hi_open=False))
        object.__setattr__(self, "eps_L", check_range("eps_L", self.eps_L, *RATIO_RANGE,
                                                      lo_open=False, hi_open=False))
        object.__setattr__(self, "e", check_range("e", self.e, 0.0, 1.0, lo_open=False))
        if self.lam is not None:
            lam = check_range("lam", self.lam, 0.0, 1.0 / (1.0 + self.eps_L))
            object.__setattr__(self, "lam", lam)
            reach = lam * (1 + self.eps_L) * (1 + self.e)  # chain length / perigee radius
            if reach >= 1:
                raise ValueError(f"lam = {lam:g} with e = {self.e:g}: at perigee the chain "
                                 f"(lam (1 + eps_L) = {lam * (1 + self.eps_L):g} of p) reaches "
                                 f"the attracting centre (perigee radius p / (1 + e) = "
                                 f"{1 / (1 + self.e):g} p); lower lam or e")
            # lam alone sets no planet; with the Note's tether at the Earth (p = L1 / lam) a
            # lam whose circular orbit clears the surface may not at e's perigee
            def depth(e: float) -> float:  # [m] of the lower probe below the surface
                return NOTE_L1 * ((1 + self.eps_L) - 1 / (lam * (1 + e))) + R_EARTH

            if depth(self.e) > 0 >= depth(0.0):
                warnings.warn(
                    f"lam = {lam:g} with e = {self.e:g}: for the Note's tether (L1 = "
                    f"{NOTE_L1 / 1e3:g} km) at the Earth, the lower probe is "
                    f"{depth(self.e) / 1e3:.0f} km below the surface at perigee (p = L1 / lam; "
                    "on a circular orbit it clears it); lower e, or give SI inputs to "
                    "tethermodel.Mission", BelowSurfaceWarning, stacklevel=3)

    def replace(self, **changes: float | None) -> Params:
        """Return a copy with some fields changed (validated again)."""
        fields = {"eps_m": self.eps_m, "eps_L": self.eps_L, "e": self.e, "lam": self.lam}
        fields.update(changes)
        return Params(**fields)
