"""Equations of motion in true anomaly for every model (docs/model.md Sec. 2).

All functions are written with numpy ufuncs so that they accept scalars, arrays (a batch
of states) and complex numbers (complex-step linearisation in :mod:`tethermodel.linear`);
the right-hand side's pieces are :mod:`tethermodel.rhs`'s, which the engine compiles.
State ``y = [alpha1, alpha2, alpha1', alpha2']`` [rad, rad, -, -], ``()' = d/dtheta``,
theta [rad] the true anomaly, zero at perigee.
"""

from __future__ import annotations

import numpy as np

from . import models, rhs
from .params import Params


def _lam(model: models.Model, p: Params) -> float | None:
    """p.lam, which a model of inverse-square gravity needs (else ``ValueError``)."""
    if model.needs_lam and p.lam is None:
        raise ValueError(f"the {model.name!r} model needs lam = L1/p in (0, 1/(1+eps_L)); "
                         "got None")
    return p.lam


def gravity(model: str, p: Params, a1, a2, k):
    """Gravity-gradient generalised forces (G1, G2), docs/model.md Sec. 2.

    Parameters
    ----------
    model : str
        One of :data:`tethermodel.models.MODELS` (its gravity field:
        :attr:`tethermodel.models.Model.gravity`).
    p : Params
    a1, a2 : array_like
        Pitch angles [rad].
    k : array_like
        1 + e cos(theta) [-].

    Returns
    -------
    G1, G2 : ndarray
        In units of m1 L1^2 mu / r^3; G_j = dU/dalpha_j with U from :func:`potential`.
    """
    spec = models.get(model)
    eps, eL, lam = p.eps_m, p.eps_L, _lam(spec, p)
    s1, c1, s2, c2 = np.sin(a1), np.cos(a1), np.sin(a2), np.cos(a2)
    if spec.gravity == "note":
        return rhs.gravity_note(eps, s1, c1)  # Eq. (3), last term of the left side
    if spec.gravity == "tidal":
        G1, _ = rhs.gravity_note(eps, s1, c1)
        dG1, G2 = rhs.tidal_terms(eps, eL, s1, c1, s2, c2)
        return G1 + dG1, G2
    if spec.gravity == "exact":
        return rhs.gravity_exact(eps, eL, lam, k, s1, c1, s2, c2)
    raise ValueError(f"no gravity field {spec.gravity!r} (model {model!r})")


def potential(model: str, p: Params, a1, a2, k=1.0):
    """Gravity potential U [m1 L1^2 mu / r^3] of each model (docs/model.md Sec. 3).

    The constant part is dropped; G_j = dU/dalpha_j.
    """
    spec = models.get(model)
    eps, eL, lam = p.eps_m, p.eps_L, _lam(spec, p)
    c1, c2, s1, s2 = np.cos(a1), np.cos(a2), np.sin(a1), np.sin(a2)
    U = -0.5 * (1 + eps) * (3 * c1**2 - 1)  # model.md Sec. 3, U_note
    if spec.gravity == "note":
        return U
    if spec.gravity == "tidal":
        return U - 0.5 * eps * eL * (4 * c1 * c2 - 2 * s1 * s2 + eL * (3 * c2**2 - 1))
    if spec.gravity == "exact":
        l = lam * k
        r1 = np.sqrt(1 - 2 * l * c1 + l**2)
        r2 = np.sqrt(1 - 2 * l * (c1 + eL * c2) + l**2 * (1 + eL**2 + 2 * eL * np.cos(a1 - a2)))
        return -(1 / r1 + eps / r2) / l**2 + ((1 + eps) * c1 + eps * eL * c2) / l
    raise ValueError(f"no gravity field {spec.gravity!r} (model {model!r})")


def accelerations(model: str, p: Params, theta, y, q1=0.0, q2=0.0):
    """Second derivatives (alpha1'', alpha2'') of the chosen model.

    Parameters
    ----------
    model : str
        One of :data:`tethermodel.models.MODELS`.
    p : Params
    theta : array_like
        True anomaly [rad].
    y : array_like, shape (4, ...)
        State [alpha1, alpha2, alpha1', alpha2'].
    q1, q2 : array_like
        Generalised forces, q_j = (r^3/mu) Q_j / (m1 L1^2) [-] (docs/drag.md Sec. 4).

    Returns
    -------
    dd1, dd2 : ndarray
        alpha1'', alpha2'' [rad].
    """
    spec = models.get(model)
    a1, a2, d1, d2 = y[0], y[1], y[2], y[3]
    eps, eL, e = p.eps_m, p.eps_L, p.e
    st, ct = np.sin(theta), np.cos(theta)
    k = 1 + e * ct
    iL, ieL = 1 / eL, 1 / (eps * eL)
    if spec.form == "eq5":  # Eq. (5) as printed
        return rhs.note_linear(eps, eL, e, iL, ieL, st, ct, 1 / k, a1, a2, d1, d2, q1, q2)
    if spec.form == "nonlinear":
        G1, G2 = gravity(model, p, a1, a2, k)
        sd, cd = np.sin(a1 - a2), np.cos(a1 - a2)
        return rhs.second_derivatives(eps, eL, k, 2 * e * st, iL, ieL, 1 / k, d1, d2, sd, cd,
                                      G1, G2, q1, q2)
    raise ValueError(f"no equation form {spec.form!r} (model {model!r})")


def jacobi(model: str, p: Params, y):
    """Jacobi integral at e = 0 without drag, docs/model.md Sec. 3 [m1 L1^2 n^2].

    Parameters
    ----------
    y : array_like, shape (4, ...)
        States [alpha1, alpha2, alpha1', alpha2'].
    """
    a1, a2, d1, d2 = y[0], y[1], y[2], y[3]
    eps, eL = p.eps_m, p.eps_L
    T = (0.5 * (1 + eps) * (d1**2 - 1) + 0.5 * eps * eL**2 * (d2**2 - 1)
         + eps * eL * (d1 * d2 - 1) * np.cos(a1 - a2))
    return T + potential(model, p, a1, a2, 1.0)


def tensions(model: str, p: Params, theta, y, dd, fd=(0.0, 0.0)):
    """Tension in the upper and lower tether segments (docs/model.md Sec. 4).

    Parameters
    ----------
    model : str
        Model whose tension field is used (:attr:`tethermodel.models.Model.field`: the
        Note's models use the tidal field, the consistent field of the Note's own
        expansion order).
    theta : array_like
        True anomaly [rad].
    y : array_like, shape (4, ...)
        States.
    dd : tuple of array_like
        (alpha1'', alpha2'') from :func:`accelerations`.
    fd : tuple of array_like
        Probe drag forces (F1, F2) in units of m1 L1 mu / p^3 (from :mod:`tethermodel.drag`).

    Returns
    -------
    T1, T2 : ndarray
        Tensions in units of m1 L1 mu / p^3 (= m1 L1 n^2 on a circular orbit).
    """
    a1, a2, d1, d2 = y[0], y[1], y[2], y[3]
    eps, eL, e = p.eps_m, p.eps_L, p.e
    k = 1 + e * np.cos(theta)
    es = 2 * e * np.sin(theta)
    s1, c1, s2, c2 = np.sin(a1), np.cos(a1), np.sin(a2), np.cos(a2)
    sd, cd = np.sin(a1 - a2), np.cos(a1 - a2)
    spec = models.get(model)
    if spec.field == "exact":
        g1, g2 = rhs.tension_gravity_exact(eL, _lam(spec, p), k, s1, c1, s2, c2)
    elif spec.field == "tidal":
        g1, g2 = rhs.tension_gravity_tidal(eL, k, c1, c2, cd)
    else:
        raise ValueError(f"no tension field {spec.field!r} (model {model!r})")
    return rhs.tensions(eps, eL, k, es, d1, d2, sd, cd, dd[0], g1, g2, fd[0], fd[1], s1, s2)


def dumbbell_acceleration(e: float, theta, y, q=0.0):
    """alpha'' of the single-tether (dumbbell) pitch equation (docs/model.md Sec. 3).

    (1 + e cos theta) alpha'' - 2 e sin theta (alpha' + 1) + 3/2 sin 2 alpha = q.
    """
    k = 1 + e * np.cos(theta)
    return (2 * e * np.sin(theta) * (y[1] + 1) - 1.5 * np.sin(2 * y[0]) + q) / k


def tensions_along(model: str, p: Params, theta, y, drag=None):
    """Tensions (T1, T2) [m1 L1 mu / p^3] of the states ``y`` at ``theta``, the drag's
    generalised and probe forces included (``drag``: anything with the
    :meth:`tethermodel.drag.Drag.forces` method, or None for none)."""
    if drag is None:
        return tensions(model, p, theta, y, accelerations(model, p, theta, y))
    q1, q2, f1, f2 = drag.forces(p, theta, y)
    return tensions(model, p, theta, y, accelerations(model, p, theta, y, q1, q2), (f1, f2))
