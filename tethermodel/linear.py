"""Small-amplitude motion at e = 0: eigenmodes and eccentricity resonance (Note Sec. III.A)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from . import models
from .eom import accelerations
from .params import Params, check_range, check_type


@dataclass(frozen=True)
class Modes:
    """Eigenmodes of the linearised motion about alpha = 0 on a circular orbit.

    Attributes
    ----------
    omega : ndarray, shape (2,)
        Ascending frequencies [orbital rate n].
    ratio : ndarray, shape (2,)
        alpha2/alpha1 of each mode shape [-].
    """

    omega: np.ndarray
    ratio: np.ndarray


def stiffness(params: Params, model: str = "tidal") -> np.ndarray:
    """Matrix A of alpha'' = -A alpha, the model linearised about alpha = 0 at e = 0.

    Computed by complex-step differentiation of the model's own accelerations
    (docs/model.md Sec. 5), exact to rounding. For ``"exact"`` the radius is r = p.

    Returns
    -------
    ndarray, shape (2, 2)
    """
    models.get(model)
    check_type("params", params, Params)
    p = params.replace(e=0.0)
    h = 1e-30
    A = np.empty((2, 2))
    for j in range(2):
        y = np.zeros(4, dtype=complex)
        y[j] = 1j * h
        A[:, j] = -np.imag(np.array(accelerations(model, p, 0.0, y))) / h
    return A


def modes(params: Params, model: str = "tidal") -> Modes:
    """Eigenfrequencies and mode shapes of the chosen model at e = 0.

    Parameters
    ----------
    params : Params
        e is ignored (set to 0); ``"exact"`` needs lam.
    model : {"note", "tidal", "exact", "note-linear"}

    Returns
    -------
    Modes
    """
    w2, v = scipy.linalg.eig(stiffness(params, model))
    if np.any(np.abs(w2.imag) > 1e-12 * np.abs(w2.real)) or np.any(w2.real <= 0):
        raise ValueError(f"model {model!r} has no stable equilibrium at alpha = 0 for {params}")
    order = np.argsort(w2.real)
    w2, v = w2.real[order], v.real[:, order]
    return Modes(omega=np.sqrt(w2), ratio=v[1] / v[0])


def fastest_mode(params: Params, model: str = "tidal") -> float:
    """Highest linear eigenfrequency at e = 0 [orbital rate n] of the chosen model (the
    tidal one for ``"exact"``, which needs no lam for it); e is ignored."""
    models.get(model)
    check_type("params", params, Params)
    return _fastest(params.eps_m, params.eps_L, model)


@functools.lru_cache(maxsize=1 << 16)
def _fastest(eps_m: float, eps_L: float, model: str) -> float:
    """(cached: maps repeat cases)"""
    A = stiffness(Params(eps_m, eps_L), "tidal" if models.get(model).needs_lam else model)
    return float(np.sqrt(np.max(np.abs(np.linalg.eigvals(A)))))


def modes_approx(params: Params) -> Modes:
    """The Note's first-order expansions in eps_L, Eqs. (8)-(9)."""
    check_type("params", params, Params)
    eps, eL = params.eps_m, params.eps_L
    c = 5 * eps / (2 * (1 + eps)) * eL
    w1 = np.sqrt(3) * (1 - c)  # Eq. (8)
    w2 = np.sqrt(1 + eps) / np.sqrt(eL) * (1 + c)  # Eq. (8)
    r1 = 4 + 3 * (4 - eps) / (1 + eps) * eL  # Eq. (9), v1
    r2 = -(1 + eps) / eps / eL + 4 / eps  # Eq. (9), v2
    return Modes(omega=np.array([w1, w2]), ratio=np.array([r1, r2]))


APPROXIMATION_ROW = "Note Eqs. (8)-(9)"  # the modes table's row of the Note's expansions


def modes_table(params: Params, which=None) -> list[dict]:
    """The eigen-analysis at e = 0 as rows, one per model of ``which`` (default every model of
    :data:`tethermodel.models.MODELS`) and last the Note's Eqs. (8)-(9)
    (:data:`APPROXIMATION_ROW`): ``model``, ``omega1``, ``omega2`` [orbital rate n],
    ``ratio1``, ``ratio2`` (alpha2/alpha1 of each mode) [-]. The CLI's ``modes`` command
    and the dashboard's table print these rows."""
    names = models.MODELS if which is None else tuple(which)
    out = []
    for name, m in ((k, modes(params, k)) for k in names):
        out.append({"model": name, "omega1": m.omega[0], "omega2": m.omega[1],
                    "ratio1": m.ratio[0], "ratio2": m.ratio[1]})
    a = modes_approx(params)
    out.append({"model": APPROXIMATION_ROW, "omega1": a.omega[0], "omega2": a.omega[1],
                "ratio1": a.ratio[0], "ratio2": a.ratio[1]})
    return out


def resonance_eps_L(eps_m: float, *, order: str = "exact") -> float:
    """Length ratio of the eccentricity resonance omega1 = 1 of the Note's linear model.

    Parameters
    ----------
    eps_m : float
        Mass ratio [-], > 0.
    order : {"exact", "first"}
        ``"exact"``: root of det(A - I) = 0 of Eq. (5) at e = 0, i.e.
        2 (1+eps) - (2 + 5 eps) eps_L - eps eps_L^2 = 0 (model.md D14);
        ``"first"``: the Note's first-order condition 2 (1+eps) - 15 eps eps_L = 0.

    Returns
    -------
    float
        eps_L [-]. The consistent (tidal) model has no such resonance (omega1 = sqrt(3)).
    """
    eps = check_range("eps_m", eps_m, 0.0, None)
    if order == "first":
        return 2 * (1 + eps) / (15 * eps)  # Note Sec. III.A, resonance text
    if order != "exact":
        raise ValueError(f"order must be 'exact' or 'first', got {order!r}")
    b = 2 + 5 * eps  # model.md Sec. 5, D14: eps x^2 + b x - 2 (1 + eps) = 0, positive root
    return (-b + np.sqrt(b * b + 8 * eps * (1 + eps))) / (2 * eps)
