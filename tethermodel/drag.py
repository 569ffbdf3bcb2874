"""Generalised drag forces on tether and probes (docs/drag.md).

Everything here is dimensionless: lengths in units of L1, densities relative to rho_ref,
forces as q_j = (r^3/mu) Q_j / (m1 L1^2). :class:`tethermodel.Mission` builds a :class:`Drag`
from SI data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import rhs
from .params import Params

PHI1_SERIES, PHI2_SERIES = 1e-4, 1e-3  # |x| below which phi1, phi2 take their series


def phi1_series(x):
    """phi1's Taylor series to x^2, used below |x| = PHI1_SERIES (error < x^3/24); the
    engine's kernels compile this same function."""
    return 1 - x / 2 + x * x / 6


def phi2_series(x):
    """phi2's Taylor series to x^2, used below |x| = PHI2_SERIES (error < x^3/120)."""
    return 0.5 - x / 6 + x * x / 24


def phi1(x):
    """(1 - exp(-x))/x, the mean of exp(-x u) over u in [0, 1] (docs/drag.md Sec. 3)."""
    if np.ndim(x) == 0:  # one state (the reference integrator's): scalar arithmetic
        x = float(x)
        return phi1_series(x) if abs(x) < PHI1_SERIES else -math.expm1(-x) / x
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < PHI1_SERIES
    xs = np.where(small, 1.0, x)
    return np.where(small, phi1_series(x), -np.expm1(-xs) / xs)


def phi2(x):
    """(x - 1 + exp(-x))/x^2, the first moment of exp(-x (1 - u)) over u in [0, 1]."""
    if np.ndim(x) == 0:
        x = float(x)
        return phi2_series(x) if abs(x) < PHI2_SERIES else (x + math.expm1(-x)) / x**2
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < PHI2_SERIES
    xs = np.where(small, 1.0, x)
    return np.where(small, phi2_series(x), (xs + np.expm1(-xs)) / xs**2)


@dataclass(frozen=True, eq=False)
class Drag:
    """Dimensionless drag data for the equations of motion.

    Attributes
    ----------
    bt : float
        Tether coefficient C_Dt d p^2 rho_ref / (2 m1) [-].
    bp : float
        Probe coefficient C_Dp A1 p^2 rho_ref / (2 m1 L1) [-].
    a23 : float
        Frontal area ratio A2/A1 = eps_m^(2/3) [-].
    lam : float
        L1/p [-].
    re : float
        Earth radius over L1 [-].
    h0, dh : float
        First altitude and step of the density table [L1].
    lnf : ndarray
        ln(rho/rho_ref) on the table [-]; above the table the density is zero.
    """

    bt: float
    bp: float
    a23: float
    lam: float
    re: float
    h0: float
    dh: float
    lnf: np.ndarray = field(repr=False)

    def density(self, h):
        """rho/rho_ref [-] and d ln rho/dh [1/L1] at altitude h [L1] (linear in ln rho)."""
        n = self.lnf.size
        if np.ndim(h) == 0:  # one state: scalar arithmetic, the same steps
            x = (float(h) - self.h0) / self.dh
            i = int(min(max(math.floor(x), 0), n - 2))
            slope = (self.lnf[i + 1] - self.lnf[i]) / self.dh
            return (0.0 if x > n - 1 else math.exp(self.lnf[i] + (x - i) * self.dh * slope),
                    slope)
        x = (np.asarray(h, dtype=float) - self.h0) / self.dh
        i = np.clip(np.floor(x), 0, n - 2).astype(int)
        slope = (self.lnf[i + 1] - self.lnf[i]) / self.dh
        lnf = self.lnf[i] + (x - i) * self.dh * slope
        return np.where(x > n - 1, 0.0, np.exp(lnf)), slope

    def forces(self, p: Params, theta, y):
        """Generalised forces and probe drag forces at a state.

        Parameters
        ----------
        p : Params
            e, eps_L are used (lam and the masses are baked into this object).
        theta : array_like
            True anomaly [rad].
        y : array_like, shape (4, ...)
            States.

        Returns
        -------
        q1, q2 : ndarray
            Generalised drag forces [-] (docs/drag.md Sec. 4).
        F1, F2 : ndarray
            Probe drag forces [m1 L1 mu / p^3] (for the tensions, model.md Sec. 4).
        """
        a1, a2 = y[0], y[1]
        eL = p.eps_L
        k = 1 + p.e * np.cos(theta)
        c1, c2 = np.cos(a1), np.cos(a2)
        h1 = 1 / (self.lam * k) - self.re - c1  # drag.md Sec. 2: orbiter altitude minus L1 c1
        h2 = h1 - eL * c2
        f1, s1 = self.density(h1)
        f2, s2 = self.density(h2)
        x1, x2 = -s1 * c1, -s2 * eL * c2  # L_j c_j / H_j
        q1, q2 = rhs.drag_q(eL, 1 / k, c1, c2, np.cos(a1 - a2), self.bt, self.bp, self.a23,
                            f1, f2, phi2(x1), phi1(x2), phi2(x2))  # drag.md Sec. 4
        return q1, q2, self.bp * k**2 * f1, self.bp * self.a23 * k**2 * f2  # drag.md Sec. 5
