"""Drag equilibrium on a circular orbit and the feasibility altitude (docs/drag.md Sec. 6-7)."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np
from scipy.optimize import root

from . import models
from .eom import accelerations, tensions_along
from .maps import history
from .mission import LOWEST_PROBE_ALTITUDE, Mission
from .models import NONLINEAR_MODELS
from .params import check_range, check_type


class Pitch(NamedTuple):
    """Steady pitch angles [rad]."""

    alpha1: float
    alpha2: float


def _circular(mission: Mission):
    check_type("mission", mission, Mission)
    m = replace(mission, e=0.0)
    return m.params(), m.drag()


def steady_pitch_small(mission: Mission, model: str = "tidal") -> Pitch:
    """Small-angle drag equilibrium on a circular orbit (docs/drag.md Sec. 6).

    ``"note"``: alpha1 = (q1 + q2)/(3 (1+eps)), alpha2 = alpha1 + q2/(eps eps_L);
    ``"tidal"``/``"exact"``: alpha1 = q1/(3 (1+eps+eps eps_L)), alpha2 = q2/(3 eps eps_L (1+eps_L)),
    with q_j the drag forces at alpha = 0.
    """
    spec = models.get(model, NONLINEAR_MODELS)
    p, d = _circular(mission)
    eps, eL = p.eps_m, p.eps_L
    q1, q2, _, _ = d.forces(p, 0.0, np.zeros(4))
    if spec.gravity == "note":
        a1 = (q1 + q2) / (3 * (1 + eps))  # drag.md Sec. 6, note model
        return Pitch(float(a1), float(a1 + q2 / (eps * eL)))
    if spec.gravity in ("tidal", "exact"):  # (the same to first order in the angles)
        return Pitch(float(q1 / (3 * (1 + eps + eps * eL))),  # drag.md Sec. 6, consistent
                     float(q2 / (3 * eps * eL * (1 + eL))))
    raise ValueError(f"no small-angle steady pitch for gravity {spec.gravity!r} (model "
                     f"{model!r})")


def steady_ratio(mission: Mission, formula: str = "consistent") -> float:
    """Small-angle steady pitch ratio alpha2s/alpha1s from the closed forms (docs/drag.md Sec. 6).

    Parameters
    ----------
    formula : {"printed", "note", "consistent"}
        ``printed``: the Note's formula (Sec. III.B) as printed; ``note``: the same model
        without the Note's two further truncations; ``consistent``: the tidal model.
    """
    check_type("mission", mission, Mission)
    atm = mission.atmosphere
    H = float(atm.scale_height(mission.probe_perigee_altitude))
    L1, L2, eps = mission.L1, mission.L2, mission.eps_m
    lt = mission.cd_tether / mission.cd_probe * mission.tether_diameter * H / mission.area1
    a23 = eps ** (2 / 3)
    x = math.exp(-L2 / H)
    N = lt * (1 - H / L2 + H / L2 * x) + a23  # drag.md Sec. 6, N
    D = lt * (1 - H / L1 * x * (1 - math.exp(-L1 / H))) + x + a23  # drag.md Sec. 6, D
    if formula == "printed":
        return 1 + 3 * (1 + eps) / eps * N / (lt + x + a23)  # Note Sec. III.B ratio
    if formula == "note":
        return 1 + 3 * (1 + eps) / eps * N / (D + mission.eps_L * N)
    if formula == "consistent":
        eL = mission.eps_L
        return (1 + eps + eps * eL) * N / (eps * (1 + eL) * D)
    raise ValueError(f"formula must be 'printed', 'note' or 'consistent', got {formula!r}")


# a root is accepted when every acceleration residual is below this, relative to the
# largest generalised force (or 1) [-]; the solver runs to xtol ROOT_XTOL
RESIDUAL_TOL = 1e-9
STABILITY_STEP = 1e-6  # [rad] central differences of the equilibrium's stability check
ROOT_XTOL = 1e-13
CONTINUATION_STEPS = 16  # drag scalings tried in turn when the direct solve fails


def steady_pitch(mission: Mission, model: str = "tidal") -> Pitch:
    """Nonlinear drag equilibrium (alpha1s, alpha2s) on a circular orbit at the mission's
    perigee altitude [rad].

    Solves accelerations = 0 with zero rates and the drag at the equilibrium's own altitudes
    (scipy ``root``, hybr, to ``xtol`` = ROOT_XTOL), starting from
    :func:`steady_pitch_small`; if that fails, by continuation in the drag (scaled from 0 to
    1 in CONTINUATION_STEPS steps, each solve starting from the last root). A root is
    accepted when every residual is below RESIDUAL_TOL relative to the largest drag force
    and both angles are below pi/2; the direct solve's root only if it is also statically
    stable (every eigenvalue of d(accelerations)/d(alpha) negative): where the small-angle
    start is far from small (dense air), the direct solve can land on an unstable root
    with a link near the horizontal (the exact model at 95 km: 89.95 deg against the
    continued branch's 27.5 deg), while the continuation follows the branch that hangs
    from the vertical as the drag grows.

    Raises
    ------
    ValueError
        No equilibrium with |alpha| < pi/2 was found.
    """
    models.get(model, NONLINEAR_MODELS)
    p, d = _circular(mission)

    def residual(a, scale=1.0):
        y = np.array([a[0], a[1], 0.0, 0.0])
        q1, q2, _, _ = d.forces(p, 0.0, y)
        return np.array(accelerations(model, p, 0.0, y, scale * q1, scale * q2), dtype=float)

    def accepted(a) -> bool:
        y = np.array([a[0], a[1], 0.0, 0.0])
        q1, q2, _, _ = d.forces(p, 0.0, y)
        size = max(1.0, abs(float(q1)), abs(float(q2)))
        return (bool(np.all(np.isfinite(a))) and np.max(np.abs(a)) < np.pi / 2
                and np.max(np.abs(residual(a))) <= RESIDUAL_TOL * size)

    def stable(a) -> bool:  # statically: the accelerations restore every small offset
        jac = np.column_stack([(residual(a + dx) - residual(a - dx)) / (2 * STABILITY_STEP)
                               for dx in np.eye(2) * STABILITY_STEP])
        return bool(np.all(np.linalg.eigvals(jac).real < 0))

    sol = root(residual, np.array(steady_pitch_small(mission, model)), tol=ROOT_XTOL)
    x = sol.x
    if not (accepted(x) and stable(x)):
        x = np.zeros(2)
        for scale in np.linspace(0.0, 1.0, CONTINUATION_STEPS + 1)[1:]:
            x = root(residual, x, args=(scale,), tol=ROOT_XTOL).x
            if not np.all(np.abs(x) < np.pi / 2):
                break
    if not accepted(x):
        raise ValueError(f"no drag equilibrium with |alpha| < pi/2 for this mission "
                         f"(lower probe at {mission.probe_perigee_altitude / 1e3:g} km, "
                         f"{model} model: {sol.message})")
    return Pitch(float(x[0]), float(x[1]))


def steady_table(mission: Mission, models_: tuple[str, ...] = NONLINEAR_MODELS, *,
                 missing: str = "raise") -> list[dict]:
    """The steady drag pitch of each model on a circular orbit, every formula beside it:
    the one table behind ``tethermodel steady`` and the dashboard's Drag view.

    Parameters
    ----------
    mission : Mission
    models_ : tuple of str
        Nonlinear models, in the table's order.
    missing : {"raise", "nan"}
        Where a model has no equilibrium (:func:`steady_pitch` raises): raise its
        ValueError, or give that row NaN angles.

    Returns
    -------
    list of dict
        Per model: ``model``; ``alpha1_deg``, ``alpha2_deg`` (:func:`steady_pitch`) and
        ``alpha1_small_deg``, ``alpha2_small_deg`` (:func:`steady_pitch_small`) [deg];
        ``ratio`` = alpha2/alpha1 of the equilibrium, ``ratio_formula`` (the model's own
        closed form, :func:`steady_ratio`) and ``ratio_printed`` (the Note's Eq. as
        printed) [-].
    """
    if missing not in ("raise", "nan"):
        raise ValueError(f"missing must be 'raise' or 'nan', got {missing!r}")
    deg = 180 / math.pi
    printed = steady_ratio(mission, "printed")
    rows = []
    for model in models_:
        small = steady_pitch_small(mission, model)
        try:
            eq = steady_pitch(mission, model)
        except ValueError:
            if missing == "raise":
                raise
            eq = Pitch(math.nan, math.nan)
        rows.append({"model": model, "alpha1_deg": eq.alpha1 * deg,
                     "alpha2_deg": eq.alpha2 * deg, "alpha1_small_deg": small.alpha1 * deg,
                     "alpha2_small_deg": small.alpha2 * deg,
                     "ratio": eq.alpha2 / eq.alpha1 if eq.alpha1 else math.nan,
                     "ratio_formula": steady_ratio(mission, models.get(model).ratio_formula),
                     "ratio_printed": printed})
    return rows


def is_bounded(mission: Mission, orbits: int = 20, model: str = "tidal") -> bool:
    """True when, from zero initial conditions with drag, no segment tumbles and the tether
    stays taut over ``orbits`` orbits.

    Integrated by the fast engine (:func:`tethermodel.maps.history`, 100 points per orbit);
    the tensions at those points come from :func:`tethermodel.eom.tensions`.
    """
    check_type("mission", mission, Mission)
    p, d = mission.params(), mission.drag()
    theta, y = history(p, orbits, points_per_orbit=100, model=model, drag=d)
    y = y.T
    if not np.all(np.isfinite(y)) or np.max(np.abs(y[:2])) > np.pi / 2:
        return False
    t1, t2 = tensions_along(model, p, theta, y, d)
    return bool(np.all(t1 > 0) and np.all(t2 > 0))


def lowest_probe_altitude(mission: Mission, orbits: int = 20, *, model: str = "tidal",
                          top: float = 200e3, tol: float = 250.0) -> float:
    """Lowest perigee altitude of the lower probe with bounded motion [m], by bisection.

    Parameters
    ----------
    mission : Mission
        All but the altitude is kept (the orbiter perigee moves with the probe).
    orbits : float
        Span over which the motion must stay bounded [orbits].
    model : str
        Model of the dynamics.
    top : float
        Upper end of the search [m]; the motion must be bounded there.
    tol : float
        Altitude resolution [m].

    Returns
    -------
    float
        Altitude [m]; 90 km if the motion is bounded all the way down.
    """
    check_type("mission", mission, Mission)
    tol = check_range("tol", tol, 0.0, 1e5)
    lo, hi = LOWEST_PROBE_ALTITUDE, check_range("top", top, LOWEST_PROBE_ALTITUDE, 2e6)
    if not is_bounded(mission.with_probe_altitude(hi), orbits, model):
        raise ValueError(f"the motion is not bounded even at top = {hi / 1e3:.1f} km")
    if is_bounded(mission.with_probe_altitude(lo), orbits, model):
        return lo
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if is_bounded(mission.with_probe_altitude(mid), orbits, model):
            hi = mid
        else:
            lo = mid
    return hi
