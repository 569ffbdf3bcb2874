"""Reference integration with scipy (DOP853): time histories and perigee maps."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.integrate import solve_ivp

from . import models
from .eom import accelerations, dumbbell_acceleration, tensions_along
from .linear import fastest_mode
from .params import Params, check_orbits, check_range, check_type, check_y0

# default tolerances: perigee states (angles [rad] and rates [-]) within 1e-8 of a tight
# reference over 50 orbits for every model (tested; with ATOL 1e-12 the exact model's rates
# were 1.4e-8 off, its angles 1.5e-9: issue 16)
RTOL = 1e-10
ATOL = 1e-13
# right-hand-side evaluations per orbit after which an integration counts as stalled:
# measured needs are 40-7300 (DOP853 at RTOL, e <= 0.1, eps_L >= 0.005, drag at 130 km), and
# an evaluation takes about 56 us, so a stalled run stops within about 2 s per orbit
MAX_EVALS_PER_ORBIT = 40_000
MEASURED_EVALS_PER_ORBIT = 7300  # the most measured (above): what a long run may need
# evaluations of one integration at most (about 20 minutes): the time budget of a call
MAX_EVALS = 20_000_000
# the longest run that surely fits the budget at the most measured need (the CLI's bound)
MAX_ORBITS = MAX_EVALS // MEASURED_EVALS_PER_ORBIT
MAX_OUTPUT_POINTS = 10_000_000  # output samples of one history (7 arrays of 8 bytes each)
PROGRESS_EVERY = 500  # evaluations between two calls of a progress callback
# the slack check's tension samples per period of the fastest mode, whatever the output
# density (at eps_L = 0.005 omega2 is about 30 n: 200 outputs per orbit gave 7 per period)
SLACK_SAMPLES_PER_PERIOD = 12
SLACK_CHUNK = 200_000  # check points whose tensions are computed at once


class IntegrationError(RuntimeError):
    """The integrator could not reach the requested true anomaly."""


class GeneralisedForces(Protocol):
    """What ``drag=`` accepts: see :class:`tethermodel.drag.Drag`."""

    def forces(self, p: Params, theta, y) -> tuple:  # pragma: no cover - protocol
        """Return (q1, q2, F1, F2): generalised forces and probe drag forces."""


@dataclass(frozen=True)
class SimResult:
    """A time history of the pitch motion.

    Attributes
    ----------
    theta : ndarray
        True anomaly [rad], 0 at perigee.
    alpha1, alpha2 : ndarray
        Pitch angles of the upper and lower tether segment [rad].
    dalpha1, dalpha2 : ndarray
        d alpha_j / d theta [-].
    tension1, tension2 : ndarray
        Tension in the upper and lower segment [m1 L1 mu / p^3].
    slack : bool
        A tension was <= 0 (checked at SLACK_SAMPLES_PER_PERIOD points per period of the
        fastest mode, and at the outputs): the taut-tether model no longer holds.
    tumbled : bool
        |alpha1| or |alpha2| exceeded pi/2.
    model : str
    params : Params
    slack_theta : float or None
        First checked true anomaly with a tension <= 0 [rad] (see ``slack_at``).
    """

    theta: np.ndarray
    alpha1: np.ndarray
    alpha2: np.ndarray
    dalpha1: np.ndarray
    dalpha2: np.ndarray
    tension1: np.ndarray
    tension2: np.ndarray
    slack: bool
    tumbled: bool
    model: str
    params: Params
    slack_theta: float | None = None

    @property
    def regular(self) -> bool:
        """True when the tether stayed taut and no segment tumbled."""
        return not (self.slack or self.tumbled)

    @property
    def slack_at(self) -> float | None:
        """First true anomaly [rad] found with a tension <= 0 (on the slack check's grid or
        at an output), or None."""
        return self.slack_theta

    @property
    def tumbled_at(self) -> float | None:
        """First output true anomaly [rad] with |alpha1| or |alpha2| > pi/2, or None."""
        bad = np.flatnonzero(np.maximum(np.abs(self.alpha1), np.abs(self.alpha2)) > np.pi / 2)
        return float(self.theta[bad[0]]) if bad.size else None


def _forces(drag, p, theta, y):
    if drag is None:
        return 0.0, 0.0, 0.0, 0.0
    return drag.forces(p, theta, y)


def check_drag(drag):
    """The generalised forces of ``drag``: None, anything with a ``forces`` method
    (:class:`GeneralisedForces`, e.g. a :class:`tethermodel.drag.Drag`) or a Mission (its
    :meth:`~tethermodel.Mission.drag`); anything else raises ``TypeError``."""
    from .mission import Mission

    if drag is None or callable(getattr(drag, "forces", None)):
        return drag
    if isinstance(drag, Mission):
        return drag.drag()
    raise TypeError(f"drag must be a tethermodel Drag, a Mission or None, got "
                    f"{type(drag).__name__}")


def check_tolerances(rtol, atol) -> tuple[float, float]:
    """Integrator tolerances as floats in (0, 1), or ValueError naming the bad one."""
    return check_range("rtol", rtol, 0.0, 1.0), check_range("atol", atol, 0.0, 1.0)


class _Stalled(Exception):
    """Raised inside the right-hand side when the integration has stopped progressing."""


def _solve(fun, y0, theta_end, t_eval, rtol, atol, context: str = "", progress=None):
    """solve_ivp (DOP853) from theta = 0 to ``theta_end``, stopped with IntegrationError
    when it needs more than MAX_EVALS_PER_ORBIT evaluations per orbit (``context``, the
    inputs that make a motion stiff, goes into the message). ``progress(theta)``, if given,
    is called every PROGRESS_EVERY evaluations and at the end."""
    rtol, atol = check_tolerances(rtol, atol)
    count = [0]

    def counted(theta, y):
        count[0] += 1
        if count[0] > min(MAX_EVALS_PER_ORBIT * (1.0 + theta / (2 * np.pi)), MAX_EVALS):
            raise _Stalled(theta)
        if progress is not None and count[0] % PROGRESS_EVERY == 0:
            progress(min(theta, theta_end))
        return fun(theta, y)

    try:
        sol = solve_ivp(counted, (0.0, theta_end), np.asarray(y0, float), method="DOP853",
                        t_eval=t_eval, rtol=rtol, atol=atol)
    except _Stalled as stop:
        theta = stop.args[0]
        if count[0] > MAX_EVALS:
            raise IntegrationError(
                f"the integration exceeds its budget of {MAX_EVALS} evaluations (about 20 "
                f"minutes) at {theta / (2 * np.pi):.4g} of {theta_end / (2 * np.pi):.4g} "
                "orbits: integrate fewer orbits (or use tethermodel.history, the engine)"
            ) from None
        raise IntegrationError(
            f"the integration is not making progress: {count[0] - 1} evaluations by theta = "
            f"{theta:.4g} rad ({theta / (2 * np.pi):.3g} of {theta_end / (2 * np.pi):.3g} "
            f"orbits), more than {MAX_EVALS_PER_ORBIT} per orbit; the motion is too fast or "
            f"too stiff for these inputs{': ' + context if context else ''}") from None
    if sol.status != 0 or not np.all(np.isfinite(sol.y)):
        reached = f"{sol.t[-1]:.6g}" if len(sol.t) else "0"
        raise IntegrationError(f"integration failed: last output at theta = {reached} rad "
                               f"of {theta_end:.6g} rad: {sol.message}")
    if progress is not None:
        progress(theta_end)
    return sol.y


def rhs(model: str, p: Params, drag=None):
    """Return f(theta, y) -> y' for the chosen model (first-order form)."""
    models.get(model)
    check_type("params", p, Params)
    drag = check_drag(drag)

    def f(theta, y):
        q1, q2, _, _ = _forces(drag, p, theta, y)
        dd1, dd2 = accelerations(model, p, theta, y, q1, q2)
        return np.array([y[2], y[3], dd1, dd2])

    return f


def simulate(params: Params, orbits: float, *, model: str = "tidal",
             y0=(0.0, 0.0, 0.0, 0.0), drag: GeneralisedForces | None = None,
             points_per_orbit: int = 200, rtol: float = RTOL, atol: float = ATOL,
             progress=None) -> SimResult:
    """Integrate the pitch motion from perigee over ``orbits`` orbits.

    Parameters
    ----------
    params : Params
    orbits : float
        Number of orbits [-], > 0.
    model : {"note", "tidal", "exact", "note-linear"}
    y0 : sequence of 4 floats
        Initial state at perigee [alpha1, alpha2, alpha1', alpha2'] [rad, rad, -, -].
    drag : Drag or Mission, optional
        Generalised drag forces (:mod:`tethermodel.drag`, or a Mission's); None for no drag.
    points_per_orbit : int
        Output points per orbit.
    rtol, atol : float
        Tolerances of the DOP853 integrator, in (0, 1).
    progress : callable, optional
        Called now and then with the true anomaly reached [rad] (a progress bar).

    Returns
    -------
    SimResult

    Raises
    ------
    ValueError
        Invalid arguments (TypeError: an argument of the wrong type).
    IntegrationError
        The integrator failed, or stalled (more than MAX_EVALS_PER_ORBIT evaluations per
        orbit: near-parabolic orbits, very low probes in thin air), or the tensions are not
        finite.
    """
    models.get(model)
    check_type("params", params, Params)
    orbits = check_range("orbits", orbits, 0.0, 1e5)
    ppo = int(check_range("points_per_orbit", points_per_orbit, 1, 1e6, lo_open=False))
    y0 = check_y0(y0)
    drag = check_drag(drag)
    end = 2 * np.pi * orbits
    n = max(int(np.ceil(orbits * ppo)), 1) + 1
    if n > MAX_OUTPUT_POINTS:
        raise ValueError(f"orbits x points_per_orbit = {n - 1} output points, more than "
                         f"{MAX_OUTPUT_POINTS} (about {7 * 8 * n / 1e9:.1f} GB)")
    th = np.linspace(0.0, end, n)
    # the slack check's grid (SLACK_SAMPLES_PER_PERIOD per period of the fastest mode, its
    # true-anomaly rate up to 1/(1 - e) of the mean) merged with the outputs
    per_orbit = SLACK_SAMPLES_PER_PERIOD * fastest_mode(params, model) / max(1 - params.e, 0.05)
    m = max(int(np.ceil(orbits * per_orbit)), 1) + 1
    if m > MAX_OUTPUT_POINTS:
        raise ValueError(f"{orbits:g} orbits need {m} slack-check points for this fast mode, "
                         f"more than {MAX_OUTPUT_POINTS}: integrate fewer orbits")
    grid = np.union1d(th, np.linspace(0.0, end, m))
    y_all = _solve(rhs(model, params, drag), y0, end, grid, rtol, atol,
                   _context(params, drag), progress)
    y = y_all[:, np.searchsorted(grid, th)]
    t1, t2 = tensions_along(model, params, th, y, drag)
    if not (np.all(np.isfinite(t1)) and np.all(np.isfinite(t2))):
        raise IntegrationError(f"the tensions are not finite for {params}")
    slack_at = _first_slack(model, params, drag, grid, y_all)  # the outputs are on the grid
    return SimResult(theta=th, alpha1=y[0], alpha2=y[1], dalpha1=y[2], dalpha2=y[3],
                     tension1=t1, tension2=t2, slack=slack_at is not None,
                     tumbled=bool(np.any(np.abs(y[:2]) > np.pi / 2)),
                     model=model, params=params, slack_theta=slack_at)


def _first_slack(model: str, params: Params, drag, theta, y) -> float | None:
    """The first ``theta`` [rad] where a tension of the states ``y`` (4, n) is <= 0, or
    None (tensions computed SLACK_CHUNK points at a time)."""
    for lo in range(0, theta.size, SLACK_CHUNK):
        th, yy = theta[lo:lo + SLACK_CHUNK], y[:, lo:lo + SLACK_CHUNK]
        t1, t2 = tensions_along(model, params, th, yy, drag)
        bad = np.flatnonzero((t1 <= 0) | (t2 <= 0))
        if bad.size:
            return float(th[bad[0]])
    return None


def strobe(params: Params, orbits: int, *, model: str = "tidal", y0=(0.0, 0.0, 0.0, 0.0),
           drag: GeneralisedForces | None = None, rtol: float = RTOL, atol: float = ATOL,
           progress=None) -> np.ndarray:
    """States at every perigee passage theta = 2 pi k, k = 0..orbits (stroboscopic map).

    Parameters
    ----------
    params : Params
    orbits : int
        Number of orbits, >= 1.
    model, y0, drag, rtol, atol, progress
        As for :func:`simulate`.

    Returns
    -------
    ndarray, shape (orbits + 1, 4)
        [alpha1, alpha2, alpha1', alpha2'] at each perigee [rad, rad, -, -].
    """
    models.get(model)
    n = check_orbits(orbits)
    y0 = check_y0(y0)
    drag = check_drag(drag)
    th = 2 * np.pi * np.arange(n + 1)
    return _solve(rhs(model, params, drag), y0, th[-1], th, rtol, atol,
                  _context(params, drag), progress).T


def _context(p: Params, drag) -> str:
    """The inputs that make a motion fast or stiff, for a stalled integration's message."""
    return f"e = {p.e:g}" + (" (near-parabolic orbit)" if p.e > 0.5 else "") + (
        ", with drag (a low probe or a thin scale height makes it stiff)" if drag else "")


def dumbbell(e: float, orbits: float, *, y0=(0.0, 0.0), points_per_orbit: int = 200,
             rtol: float = RTOL, atol: float = ATOL) -> tuple[np.ndarray, np.ndarray]:
    """Single-tether (dumbbell) pitch alpha(theta) by numerics (docs/model.md Sec. 3).

    Returns
    -------
    theta, alpha : ndarray
        True anomaly [rad] and pitch [rad].
    """
    e = check_range("e", e, 0.0, 1.0, lo_open=False)
    orbits = check_range("orbits", orbits, 0.0, 1e5)
    ppo = int(check_range("points_per_orbit", points_per_orbit, 1, 1e6, lo_open=False))
    if orbits * ppo > MAX_OUTPUT_POINTS:
        raise ValueError(f"orbits x points_per_orbit = {orbits * ppo:.0f} output points, "
                         f"more than {MAX_OUTPUT_POINTS}")
    y0 = check_y0(y0, 2)
    end = 2 * np.pi * orbits
    th = np.linspace(0.0, end, max(int(np.ceil(orbits * ppo)), 1) + 1)

    def f(theta, y):
        return np.array([y[1], dumbbell_acceleration(e, theta, y)])

    return th, _solve(f, y0, end, th, rtol, atol, f"e = {e:g}")[0]
