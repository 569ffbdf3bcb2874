"""Analytic approximations of the Note's linear model (Note Sec. III.A, docs/model.md Sec. 6).

Every approximation is a function of the true anomaly theta [rad] and returns
(alpha1, alpha2) [rad] for zero initial conditions at perigee.
"""

from __future__ import annotations

import numpy as np

from .linear import modes, modes_approx, stiffness
from .params import Params, check_numbers, check_type
from .simulate import simulate

SQ3 = np.sqrt(3.0)
APPROXIMATIONS = ("eq12", "eq13", "eq13-D12", "corrected", "eq10", "forced", "dumbbell")


def ratio_eq11(params: Params, theta):
    """Zero-order amplitude ratio alpha2/alpha1 of Eq. (11) [-]."""
    check_type("params", params, Params)
    ec = params.e * np.cos(theta)
    return (4 + ec) / (1 + ec)  # Eq. (11)


def _eq12(p: Params, th):
    e, k = p.e, 1 + p.e * np.cos(th)
    base = np.sin(th) - np.sin(SQ3 * th) / SQ3
    return e / k * base, e * (4 + e * np.cos(th)) / k**2 * base  # Eq. (12)


def _eq13(p: Params, th, d12: bool):
    e, eps, eL = p.e, p.eps_m, p.eps_L
    k = 1 + e * np.cos(th)
    w = SQ3 * (1 - 2 * eps * (4 + eps) / (3 * (1 + eps)) * eL)  # Eq. (13), printed omega
    s, sw = np.sin(th), np.sin(w * th)
    c1 = eps * eL / (1 + eps) if d12 else eL / (1 + eps)  # model.md D12: factor eps missing
    a1 = e / k * (s - sw / SQ3  # Eq. (13), alpha1
                  + c1 * ((5 + 2 * eps) * s - (23 + 8 * eps) * sw / (3 * SQ3)))
    a2 = e / k**2 * ((4 + e * np.cos(th)) * (s - sw / SQ3)  # Eq. (13), alpha2
                     + 6 * eL / (1 + eps) * ((1 + 2 / 3 * eps * (5 + 2 * eps)) * s
                                             - 2 / SQ3 * (1 + eps * (23 + 8 * eps) / 9) * sw))
    return a1, a2


def _corrected(p: Params, th):
    e, eps, eL = p.e, p.eps_m, p.eps_L
    w1, w2 = modes(p, "note-linear").omega  # exact eigenfrequencies of Eq. (5) at e = 0
    s, s1, s2 = np.sin(th), np.sin(w1 * th), np.sin(w2 * th)
    g = eL / (1 + eps)
    a1 = e * ((1 + 4.5 * eps * g) * s - (1 + 7 * eps * g) * s1 / SQ3)  # model.md Sec. 6
    a2 = e * ((4 + (6 + 15 * eps) * g) * s - (4 + (12 + 25 * eps) * g) * s1 / SQ3
              + 6 * g / w2 * s2)  # model.md Sec. 6
    return a1, a2


def _eq10(p: Params, th):
    eps, eL = p.eps_m, p.eps_L
    m = modes_approx(p)
    eta1 = (1 + eps + 5 * eps * eL) / (m.omega[0] ** 2 - 1) * np.sin(th)  # Eq. (10)
    eta2 = (3 * eL + 4 * eL**2) / (m.omega[1] ** 2 - 1) * np.sin(th)  # Eq. (10)
    # alpha = Phi eta with Phi = [v1 v2] of Eq. (9); Eq. (10) gives eta per unit e
    return p.e * (eta1 + eta2), p.e * (m.ratio[0] * eta1 + m.ratio[1] * eta2)


def _forced(p: Params, th):
    amp = np.linalg.solve(stiffness(p, "note-linear") - np.eye(2), [2.0, 2.0])  # model.md Sec. 6
    return p.e * amp[0] * np.sin(th), p.e * amp[1] * np.sin(th)


def _dumbbell(p: Params, th):
    a1 = _eq12(p, th)[0]  # Eq. (12) alpha1: the single-tether solution to O(e)
    return a1, a1


def approximation(name: str, params: Params, theta) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate an analytic approximation of the pitch motion.

    Parameters
    ----------
    name : {"eq12", "eq13", "eq13-D12", "corrected", "eq10", "forced", "dumbbell"}
        ``eq12``: Eq. (12); ``eq13``: Eq. (13) as printed; ``eq13-D12``: Eq. (13) with the
        missing eps of model.md D12; ``corrected``: the O(e, eps_L) solution of docs/model.md
        Sec. 6; ``eq10``: the forced response (10) through the modal matrix of (9);
        ``forced``: the exact O(e) forced (particular) response of Eq. (5);
        ``dumbbell``: the single-tether O(e) solution (both angles equal, as the
        consistent model predicts).
    params : Params
    theta : array_like
        True anomaly [rad].

    Returns
    -------
    alpha1, alpha2 : ndarray
        [rad].
    """
    check_type("params", params, Params)
    th = check_numbers("theta", theta)
    funcs = {"eq12": _eq12, "eq13": lambda p, t: _eq13(p, t, False),
             "eq13-D12": lambda p, t: _eq13(p, t, True), "corrected": _corrected,
             "eq10": _eq10, "forced": _forced, "dumbbell": _dumbbell}
    if name not in funcs:
        raise ValueError(f"approximation must be one of {', '.join(APPROXIMATIONS)}, "
                         f"got {name!r}")
    return funcs[name](params, th)


def approximation_error(name: str, params: Params, orbits: float = 10.0, *,
                        model: str = "note-linear", points_per_orbit: int = 200,
                        reference: tuple | None = None) -> dict:
    """Error of an approximation against numerics from zero initial conditions.

    Parameters
    ----------
    name : str
        See :func:`approximation`.
    params : Params
        Needs e > 0: the response from rest is zero at e = 0, so a relative error has no
        meaning there (ValueError).
    orbits : float
        Span compared [orbits].
    model : str
        Model whose numerics are the reference (default: Eq. (5), which the
        approximations solve).
    reference : (theta, alpha1, alpha2), optional
        Numerics already computed (e.g. by :func:`tethermodel.history`); then ``orbits``,
        ``model`` and ``points_per_orbit`` are not used.

    Returns
    -------
    dict
        ``abs1``, ``abs2``: max |approx - numerics| [rad]; ``rel1``, ``rel2``: the same
        divided by max |numerics| [-].
    """
    check_type("params", params, Params)
    if params.e == 0:
        raise ValueError("approximation_error needs e > 0: from rest at e = 0 the motion is "
                         "zero and no relative error is defined")
    if reference is None:
        r = simulate(params, orbits, model=model, points_per_orbit=points_per_orbit)
        reference = (r.theta, r.alpha1, r.alpha2)
    theta, n1, n2 = reference
    a1, a2 = approximation(name, params, theta)
    out = {}
    for j, (a, n) in enumerate(((a1, n1), (a2, n2)), start=1):
        err = float(np.max(np.abs(a - n)))
        out[f"abs{j}"] = err
        out[f"rel{j}"] = err / float(np.max(np.abs(n)))
    return out
