"""Runs of the lumped chain: its starts (straight chords, the static equilibrium), the
bounds and refusals of a run, and :func:`simulate`, the SI edge (docs/lumped.md Sec. 4-6)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..mission import Mission
from ..params import check_range, check_type, check_y0
from ..simulate import IntegrationError
from .discretise import (
    BEADS,
    GRADING,
    O_DRAG,
    O_E,
    O_LAM,
    O_MEAN_MOTION,
    Chain,
    ChainRefused,
    chain,
)
from .physics import accelerations, density_at, frame
from .results import Continuation, LumpedResult, result_of
from .stepper import MAX_SUBSTEPS, run_steps, statics

STEPS_PER_ORBIT = 2000  # default time steps per orbit (docs/lumped.md Sec. 4: error order 2)
POINTS_PER_ORBIT = 200  # default output points per orbit
# drag_inertia_ratio above which a chain is refused (lumped.md Sec. 4). Measured over half
# an orbit, the default mission with lighter tethers: 5 Newton solves a step at 2.4e-4
# (970 kg/m^3), 10 at 0.0024, 20 and 444 retried steps at 0.0079, 102 and 2694 at 0.24;
# from about 80 it fails. The lower probe at 90 km gives 0.013 and fails.
DRAG_INERTIA_LIMIT = 0.01
STATIC_TOL = 1e-9  # largest residual force of a static equilibrium / its top tension ...
ROUNDING_MARGIN = 16  # ... or this many times its rounding floor, if larger (steady_state)
MAX_STEPS = 50_000_000  # steps of one run at most (a few minutes)
MAX_OUTPUT_VALUES = 50_000_000  # stored floats of one run at most (400 MB)
STARTS = ("rest", "rigid", "steady")


def _direction(alpha, beta):
    """Unit vector down a chord at angles alpha, beta (lumped.md Sec. 5)."""
    cb = math.cos(beta)
    return np.array([-cb * math.cos(alpha), -cb * math.sin(alpha), math.sin(beta)])


def straight(ch: Chain, y0=(0.0, 0.0, 0.0, 0.0), beta0=(0.0, 0.0), dbeta0=(0.0, 0.0),
             lengths=None):
    """Positions [L1] and velocities [L1/tau] of a chain straight along chords at angles
    alpha, beta with rates d/dtheta (the rigid models' state at perigee), with segment
    ``lengths`` [L1] (default unstretched)."""
    _, w, _, _ = frame(0.0, ch.orbit)
    X = np.empty((ch.bodies, 3))
    V = np.empty((ch.bodies, 3))
    top, vtop = np.zeros(3), np.zeros(3)
    n = len(ch.probes)
    for j, seg in enumerate(ch.links()):
        a, b = y0[j], beta0[j]
        u = _direction(a, b)
        du = (np.array([math.cos(b) * math.sin(a), -math.cos(b) * math.cos(a), 0.0]) * y0[n + j]
              + np.array([math.sin(b) * math.cos(a), math.sin(b) * math.sin(a), math.cos(b)])
              * dbeta0[j]) * w
        s = np.cumsum((ch.rest if lengths is None else lengths)[seg])
        X[seg] = top + s[:, None] * u
        V[seg] = vtop + s[:, None] * du
        top, vtop = X[seg][-1], V[seg][-1]
    return X, V


def steady_state(ch: Chain):
    """The static equilibrium of a chain on a circular orbit (theta-dot = n), drag
    included when the chain has it, by Newton relaxation of the force balance from the
    gravity-gradient estimate (lumped.md Sec. 6). Returns positions [L1].

    Raises
    ------
    ValueError
        The chain's orbit is not circular.
    IntegrationError
        No equilibrium was found (a residual force above STATIC_TOL times the top tension).
    """
    if ch.orbit[O_E] != 0:
        raise ValueError("steady_state needs a chain on a circular orbit (e = 0)")
    # first guess: hanging straight, each segment stretched by the tidal weight below it
    X, _ = straight(ch)
    depth = -X[:, 0]
    load = np.cumsum((3 * ch.mass * depth)[::-1])[::-1]  # 3 n^2 m s of all below
    stretch = np.cumsum(load / ch.stiffness)
    X[:, 0] -= stretch
    X, res = statics(X, ch.mass, ch.rest, ch.stiffness, ch.damping, ch.cd_tether,
                      ch.cd_probe, ch.orbit, ch.lnf, 200)
    top = ch.stiffness[0] * (np.linalg.norm(X[0]) - ch.rest[0])  # top tension
    # rounding leaves about eps x the stiffest segment's EA/l0 x the chain's size (measured:
    # up to 1.6 times that, 1-100 beads, graded or not, with and without drag)
    floor = ROUNDING_MARGIN * np.finfo(float).eps * ch.stiffness.max() * np.abs(X).max()
    if not res < max(STATIC_TOL * top, floor):
        raise IntegrationError(f"no static equilibrium found (residual force {res:.3g} of "
                               f"the top tension {top:.3g})")
    return X


def simulate(mission: Mission, orbits: float, *, beads: int = BEADS, grading: float = GRADING,
             start: str = "rest",
             y0=(0.0, 0.0, 0.0, 0.0), beta0=(0.0, 0.0), dbeta0=(0.0, 0.0), drag: bool = True,
             rotating_air: bool = False, steps_per_orbit: int = STEPS_PER_ORBIT,
             points_per_orbit: int = POINTS_PER_ORBIT,
             between: Callable[[], None] | None = None) -> LumpedResult:
    """Integrate the lumped-mass chain of a mission from perigee (issue 17).

    Parameters
    ----------
    mission : Mission
        Includes the tether material (density, modulus, damping) and the inclination.
    orbits : float
        Orbits to run [-], in (0, 1000].
    beads : int
        Interior beads per link, in [1, 100].
    grading : float
        Segment grading toward the probes (:func:`build`) [-].
    start : {"rest", "rigid", "steady"}
        "rest": hanging along the local vertical at rest in the rotating frame, each
        segment stretched as in the static equilibrium without drag (the rigid models'
        zero state); "rigid": straight along the chords of the rigid state ``y0``
        [alpha1, alpha2, alpha1', alpha2'] [rad, rad, -, -], segments stretched the same;
        "steady": the static drag equilibrium (:func:`steady_state`), at rest. Equilibria
        are those of the circular orbit at the perigee radius.
    beta0, dbeta0 : pairs of float
        Out-of-plane chord angles [rad] and their rates d beta/d theta [-] at the start
        ("rest" and "rigid" only).
    drag : bool
        Drag on tether and probes from the mission's atmosphere.
    rotating_air : bool
        The air co-rotates with the Earth at the mission's inclination (closed-forms.md Sec. 5);
        the argument of perigee is 0 (perigee at the ascending node).
    steps_per_orbit, points_per_orbit : int
        Integration steps and output points per orbit; steps must be a multiple of points.
    between : callable, optional
        Called before each orbit's steps (:func:`integrate`): a cancellation point.

    Returns
    -------
    LumpedResult

    Raises
    ------
    ValueError
        Invalid arguments (TypeError: a mission of the wrong type).
    IntegrationError
        Newton's method failed in a step, or the state stopped being finite.
    """
    check_type("mission", mission, Mission)
    orbits = check_range("orbits", orbits, 0.0, 1000.0, hi_open=False)
    if start not in STARTS:
        raise ValueError(f"start must be one of {', '.join(STARTS)}, got {start!r}")
    y0 = check_y0(y0)
    beta = np.array([check_range(name, v, None, None) for name, v in zip(
        ("beta0[0]", "beta0[1]", "dbeta0[0]", "dbeta0[1]"), (*_pair("beta0", beta0),
                                                             *_pair("dbeta0", dbeta0)),
        strict=True)])
    if start == "steady" and np.any(beta != 0):
        raise ValueError("beta0 and dbeta0 apply to start='rest' or 'rigid' only")
    if start != "rigid" and np.any(y0 != 0):
        raise ValueError("y0 applies to start='rigid' only")
    spo = int(check_range("steps_per_orbit", steps_per_orbit, 10, 1e6, lo_open=False,
                          hi_open=False))
    ppo = int(check_range("points_per_orbit", points_per_orbit, 1, spo, lo_open=False,
                          hi_open=False))
    if spo != steps_per_orbit or ppo != points_per_orbit or spo % ppo:
        raise ValueError(f"steps_per_orbit ({steps_per_orbit!r}) must be a whole multiple of "
                         f"points_per_orbit ({points_per_orbit!r})")
    ch = chain(mission, beads, grading=grading, drag=drag, rotating_air=rotating_air)
    circular = replace(mission, e=0.0)  # equilibria at the perigee radius, as steady_pitch's
    if start == "steady":
        X0, V0 = steady_state(chain(circular, beads, grading=grading, drag=drag,
                                    rotating_air=rotating_air)), np.zeros((ch.bodies, 3))
    else:  # straight chords, each segment stretched as in the hanging equilibrium
        hanging = steady_state(chain(circular, beads, grading=grading, drag=False))
        lengths = np.linalg.norm(np.diff(np.vstack([np.zeros(3), hanging]), axis=0), axis=1)
        X0, V0 = straight(ch, y0 if start == "rigid" else np.zeros(4), beta[:2], beta[2:],
                          lengths)
    return integrate(ch, orbits, X0, V0, steps_per_orbit=spo, points_per_orbit=ppo,
                     between=between)


def drag_inertia_ratio(ch: Chain, X, steps_per_orbit: int = STEPS_PER_ORBIT) -> float:
    """The largest ratio over the bodies of the drag's rate term to the inertia in the
    Newton matrix of a step, (h/2) |d F_drag / d v| / m [-], at positions X [L1] and the
    orbiter's speed (lumped.md Sec. 4). The Newton tangent leaves drag out, so the iteration
    contracts only while this is well below 1; 0 without drag."""
    if ch.orbit[O_DRAG] <= 0:
        return 0.0
    h = 2 * math.pi / ch.orbit[O_MEAN_MOTION] / steps_per_orbit
    R0 = 1 / ch.orbit[O_LAM]  # [L1], and the wind's speed R0 w ~ 1 / lam [L1/tau]
    top = np.vstack([np.zeros(3), X[:-1]])
    mid = (top + X) / 2
    f_body = np.array([density_at(R0, *x, ch.orbit, ch.lnf) for x in X])
    f_mid = np.array([density_at(R0, *x, ch.orbit, ch.lnf) for x in mid])
    # |d (c |w| w) / d w| = 2 c |w|: a segment's 2 cdt f l |w| shared by its two ends
    seg = ch.cd_tether * f_mid * ch.rest * R0
    rate = seg + np.append(seg[1:], 0.0) + 2 * ch.cd_probe * f_body * R0
    return float(np.max(h / 2 * rate / ch.mass))


def steps_for_drag(mission: Mission, beads: int = BEADS, grading: float = GRADING) -> int:
    """The fewest steps per orbit, a multiple of POINTS_PER_ORBIT and at least
    STEPS_PER_ORBIT, at which the chain's :func:`drag_inertia_ratio` at its static drag
    equilibrium (that of the circular orbit at the perigee, as :func:`simulate` starts
    from) is at most half of DRAG_INERTIA_LIMIT: a low tether that :func:`simulate`
    refuses at the default steps runs at these."""
    X = steady_state(chain(replace(mission, e=0.0), beads, grading=grading))
    ratio = drag_inertia_ratio(chain(mission, beads, grading=grading), X, STEPS_PER_ORBIT)
    need = STEPS_PER_ORBIT * ratio / (0.5 * DRAG_INERTIA_LIMIT)
    return int(max(STEPS_PER_ORBIT, POINTS_PER_ORBIT * math.ceil(need / POINTS_PER_ORBIT)))


def integrate(ch: Chain, orbits: float, X0, V0, *, steps_per_orbit: int = STEPS_PER_ORBIT,
              points_per_orbit: int = POINTS_PER_ORBIT,
              between: Callable[[], None] | None = None) -> LumpedResult:
    """Integrate any chain (:func:`build`) from perigee, from positions X0 [L1] and
    velocities V0 [L1/tau] in the rotating frame (:func:`simulate` for a mission).
    ``between``, if given, is called before each orbit's steps (the run computes in parts
    of one orbit, bit for bit the run in one): a caller's cancellation point, whatever it
    raises propagates.

    Raises
    ------
    ValueError
        The run is beyond one run's bounds (MAX_STEPS, MAX_OUTPUT_VALUES); ChainRefused (a
        ValueError): the beads are too light for their drag (:func:`drag_inertia_ratio`
        above DRAG_INERTIA_LIMIT).
    IntegrationError
        Newton's method failed in a step even in MAX_SUBSTEPS parts.
    """
    spo, ppo = steps_per_orbit, points_per_orbit
    nsteps = _bounded(ch, orbits, spo, ppo)
    ratio = drag_inertia_ratio(ch, np.asarray(X0, dtype=float), spo)
    if ratio > DRAG_INERTIA_LIMIT:
        raise ChainRefused(f"the tether is too light for its drag: over one time step the air "
                         f"damps a bead {ratio:.3g} times more than its inertia holds it, and "
                         f"the lumped model's implicit steps cannot converge (the limit is "
                         f"{DRAG_INERTIA_LIMIT:g}; a denser tether lowers it); the rigid "
                         f"models (tidal, exact), whose tether is massless, have no such limit")
    X = np.ascontiguousarray(X0, dtype=float)
    V = np.ascontiguousarray(V0, dtype=float)
    A, T = np.empty_like(X), np.empty(ch.bodies)
    accelerations(0.0, X, V, ch.mass, ch.rest, ch.stiffness, ch.damping, ch.cd_tether,
                  ch.cd_probe, ch.orbit, ch.lnf, A, T)
    start = Continuation(X=X[None], V=V[None], T=T[None], A=A, steps=0, steps_per_orbit=spo,
                         stride=spo // ppo, slack_t=-1.0, counts=np.zeros(2, dtype=np.int64))
    return _continued(ch, start, nsteps, between)


def resume(result: LumpedResult, orbits: float, *,
           between: Callable[[], None] | None = None) -> LumpedResult:
    """The run of ``result`` continued to ``orbits`` orbits in all: bit for bit the run of
    ``orbits`` that :func:`simulate` (or :func:`integrate`) makes with the same arguments,
    at the cost of the steps after ``result``'s end only.

    Parameters
    ----------
    result : LumpedResult
        A run that stopped on an output (its ``continuation`` is not None: a whole number
        of orbits, or of outputs).
    orbits : float
        Orbits of the continued run from its start [-], at least ``result``'s own.
    between : callable, optional
        Called before each orbit's steps, as :func:`integrate`'s.

    Raises
    ------
    ValueError
        ``result`` cannot be continued, ``orbits`` is fewer than it ran, or the run is
        beyond one run's bounds (TypeError: ``result`` is not a LumpedResult).
    IntegrationError
        Newton's method failed in a step even in MAX_SUBSTEPS parts.
    """
    check_type("result", result, LumpedResult)
    c = result.continuation
    if c is None:
        raise ValueError("result cannot be resumed: its run did not stop on an output")
    spo = c.steps_per_orbit
    nsteps = _bounded(result.chain, orbits, spo, spo // c.stride)
    if nsteps < c.steps:
        raise ValueError(f"orbits must be at least the {c.steps / spo:g} orbits result ran, "
                         f"got {orbits!r}")
    return _continued(result.chain, c, nsteps, between)


def _bounded(ch: Chain, orbits: float, spo: int, ppo: int) -> int:
    """The steps of a run of ``orbits``, or ValueError beyond one run's bounds."""
    orbits = check_range("orbits", orbits, 0.0, 1000.0, hi_open=False)
    nsteps = int(round(orbits * spo))
    if nsteps > MAX_STEPS or (nsteps // (spo // ppo) + 1) * ch.bodies * 7 > MAX_OUTPUT_VALUES:
        raise ValueError(f"{orbits:g} orbits at {spo} steps and {ppo} points per orbit with "
                         f"{ch.bodies} bodies is beyond one run's bounds; use fewer")
    return nsteps


def _continued(ch: Chain, c: Continuation, nsteps: int,
               between: Callable[[], None] | None) -> LumpedResult:
    """The run from ``c`` to step ``nsteps`` (:func:`_steps`) and its SI outputs."""
    spo, stride = c.steps_per_orbit, c.stride
    h = 2 * math.pi / ch.orbit[O_MEAN_MOTION] / spo  # [tau]
    end = _steps(ch, c, h, nsteps, spo if between is not None else nsteps - c.steps, between)
    if end.steps < nsteps:
        orbit = (len(end.X) - 1) * stride / spo
        failed = IntegrationError(f"the lumped model's implicit steps failed near orbit "
                                  f"{orbit:.2f}, even in {MAX_SUBSTEPS} parts: "
                                  f"the chain changed faster than a step resolves (dense air "
                                  f"at the probes, or a soft tether going slack); more steps "
                                  f"per orbit may help, and the rigid models (tidal, exact) "
                                  f"have no such limit")
        failed.orbit = orbit  # [orbits], where it failed
        raise failed
    return result_of(ch, end.X, end.V, end.T, h * stride, end.slack_t,
                     (end.counts[0] / max(nsteps, 1), int(end.counts[1])),
                     end if nsteps % stride == 0 else None)


def _steps(ch: Chain, c: Continuation, h: float, nsteps: int, part: int,
           between: Callable[[], None] | None) -> Continuation:
    """:func:`run_steps` from ``c`` to step ``nsteps`` in parts of ``part`` steps (a
    multiple of the stride, or the rest), ``between`` called before each, the parts'
    outputs joined to ``c``'s; its steps fewer than ``nsteps`` where a step failed."""
    out = [(c.X, c.V, c.T)]
    X, V, A, T = c.X[-1], c.V[-1], c.A, c.T[-1]
    slack_t, counts, done = c.slack_t, c.counts.copy(), c.steps
    while done < nsteps:
        n = min(part, nsteps - done)
        if between is not None:
            between()
        Xs, Vs, Ts, status, slack, k, A = run_steps(
            X, V, A, T, done, h, n, c.stride, ch.mass, ch.rest, ch.stiffness, ch.damping,
            ch.cd_tether, ch.cd_probe, ch.orbit, ch.lnf)
        out.append((Xs[1:], Vs[1:], Ts[1:]))  # (the seam once)
        slack_t = slack_t if slack_t >= 0 else slack
        counts += k
        if status:
            break
        done += n
        X, V, T = Xs[-1], Vs[-1], Ts[-1]
    Xs, Vs, Ts = (np.concatenate(parts) for parts in zip(*out, strict=True))
    return Continuation(X=Xs, V=Vs, T=Ts, A=A, steps=done, steps_per_orbit=c.steps_per_orbit,
                        stride=c.stride, slack_t=slack_t, counts=counts)


def _pair(name: str, value) -> tuple:
    """``value`` as a pair, or ValueError naming ``name``."""
    try:
        a, b = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair of numbers [rad] or [-]") from None
    return a, b
