"""Stroboscopic maps over parameters: the Note's Fig. 1 (bifurcation) and Fig. 2 (amplitude map)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .engine import BatchResult, check_batch, run_batch, steps_per_orbit
from .params import Params, check_orbits, check_range, check_type, check_values, check_y0
from .simulate import check_drag

MAP_PARAMETERS = ("eps_m", "eps_L", "e")
# the axes of the Note's Fig. 2, its parameter map: eps_m and eps_L from, to [-]
FIG2_EPS_M = (0.2, 1.0)
FIG2_EPS_L = (0.01, 0.3)


def _case(drag, p: Params):
    """(Params, Drag or None) of one case; a Mission is rebuilt with p's values (perigee
    altitude kept, as in the Note), which also sets lam; a Drag is used as it is."""
    if check_drag(drag) is not drag:  # a Mission (anything else raised TypeError)
        m = replace(drag, eps_m=p.eps_m, eps_L=p.eps_L, e=p.e)
        return m.params(), m.drag()
    return p, drag


def _batch(drag, params_list):
    cases = [_case(drag, p) for p in params_list]
    return [c[0] for c in cases], [c[1] for c in cases]


def _check_size(params: Params, n: int, orbits: int, model: str, drag, flag_chaos: bool):
    """Refuse a batch too large for memory or time before building its cases."""
    check_type("params", params, Params)
    check_batch(n, check_orbits(orbits), steps_per_orbit(params, model),
                drag=drag is not None, shadow=flag_chaos)


def bifurcation(params: Params, e_values, orbits: int, *, model: str = "tidal", drag=None,
                y0=(0.0, 0.0, 0.0, 0.0), flag_chaos: bool = True) -> BatchResult:
    """Perigee states for every eccentricity (the Note's Fig. 1).

    Parameters
    ----------
    params : Params
        eps_m, eps_L (and lam) of the system; its e is replaced by each of ``e_values``.
    e_values : array_like
        Eccentricities [-], each in [0, 1).
    orbits : int
        Perigee passages after the start [-].
    model : str
    drag : Mission or Drag, optional
        A Mission is rebuilt for each e with its perigee altitude kept (as in the Note), which
        also sets lam (and so overrides params.lam); a Drag is used as it is for every e.
    y0 : sequence of 4 floats
        Initial state at perigee.
    flag_chaos : bool
        Integrate shadow trajectories to flag chaotic cases (about 2x the work).

    Returns
    -------
    BatchResult
        ``states`` of shape (len(e_values), orbits + 1, 4), with per-case flags.
    """
    e_values = check_values("e_values", e_values, 0.0, 1.0, lo_open=False)
    check_y0(y0)
    _check_size(params, e_values.size, orbits, model, drag, flag_chaos)
    cases, drags = _batch(drag, [params.replace(e=float(e)) for e in e_values])
    return run_batch(cases, check_orbits(orbits), model=model, drags=drags, y0=y0,
                     shadow=flag_chaos)[0]


def bifurcation_drag_pair(params: Params, e_values, orbits: int, drag, *, model: str = "tidal",
                          y0=(0.0, 0.0, 0.0, 0.0), flag_chaos: bool = True,
                          settings: tuple[bool, ...] = (False, True)
                          ) -> tuple[BatchResult, ...]:
    """The Note's Fig. 1 without and with drag, integrated as one batch.

    Parameters and returns as :func:`bifurcation` (``drag`` required), for each of
    ``settings`` (drag off: False, on: True; by default (no drag, with drag)). Without drag,
    lam is taken from the drag's Mission too. Each case is integrated on its own, so a
    setting alone is bit for bit that setting in the pair.
    """
    es = check_values("e_values", e_values, 0.0, 1.0, lo_open=False)
    check_y0(y0)
    if (not isinstance(settings, tuple) or not settings
            or any(not isinstance(s, bool) for s in settings)):
        raise TypeError(f"settings must be a non-empty tuple of bools, got {settings!r:.60}")
    _check_size(params, len(settings) * np.size(es), orbits, model, drag, flag_chaos)
    cases, drags = _batch(drag, [params.replace(e=float(e)) for e in es])
    res, _ = run_batch(cases * len(settings), check_orbits(orbits), model=model,
                       drags=[d if on else None for on in settings for d in drags], y0=y0,
                       shadow=flag_chaos)
    n = len(cases)
    return tuple(BatchResult(res.states[s], res.amax[s], res.tumbled[s], res.chaotic[s],
                             res.lyapunov[s], res.steps_per_orbit[s])
                 for s in (slice(i * n, (i + 1) * n) for i in range(len(settings))))


def parameter_map(params: Params, x: tuple[str, np.ndarray], y: tuple[str, np.ndarray],
                  orbits: int, *, model: str = "tidal", drag=None, y0=(0.0, 0.0, 0.0, 0.0),
                  flag_chaos: bool = False) -> dict:
    """Maximum pitch amplitudes over a grid of two parameters (the Note's Fig. 2).

    Parameters
    ----------
    params : Params
        Values of the parameters not on the grid.
    x, y : (name, values)
        Grid axes; names from ``MAP_PARAMETERS``.
    orbits : int
    model, drag, y0, flag_chaos
        As for :func:`bifurcation`.

    Returns
    -------
    dict
        ``amax1``, ``amax2``: max |alpha1|, |alpha2| over the run [rad], shape (ny, nx);
        ``tumbled``, ``chaotic``: flags of the same shape; ``x``, ``y``: the axes.
    """
    for label, axis in (("x", x), ("y", y)):
        if not isinstance(axis, tuple | list) or len(axis) != 2:
            raise TypeError(f"{label} must be a (name, values) pair, got a "
                            f"{type(axis).__name__}")
    (xn, xv), (yn, yv) = x, y
    for label, name in (("x", xn), ("y", yn)):
        if not isinstance(name, str) or name not in MAP_PARAMETERS:
            raise ValueError(f"map parameter ({label}) must be one of "
                             f"{', '.join(MAP_PARAMETERS)}, got {str(name)[:40]!r}")
    if xn == yn:
        raise ValueError("the two map parameters must differ")
    xv, yv = check_values(f"x values ({xn})", xv), check_values(f"y values ({yn})", yv)
    check_y0(y0)
    _check_size(params, xv.size * yv.size, orbits, model, drag, flag_chaos)
    cases, drags = _batch(drag, [params.replace(**{xn: a, yn: b}) for b in yv for a in xv])
    res, _ = run_batch(cases, check_orbits(orbits), model=model, drags=drags, y0=y0,
                       shadow=flag_chaos)
    shape = (yv.size, xv.size)
    return {"amax1": res.amax[:, 0].reshape(shape), "amax2": res.amax[:, 1].reshape(shape),
            "tumbled": res.tumbled.reshape(shape), "chaotic": res.chaotic.reshape(shape),
            "x": xv, "y": yv}


def history(params: Params, orbits: int, *, points_per_orbit: int = 200, model: str = "tidal",
            drag=None, y0=(0.0, 0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Fast time history on the engine's fixed steps (for live views).

    Returns
    -------
    theta : ndarray
        True anomaly [rad].
    y : ndarray, shape (m, 4)
        States at theta.
    """
    ppo = int(check_range("points_per_orbit", points_per_orbit, 1, 1e4, lo_open=False))
    check_type("params", params, Params)
    check_y0(y0)
    p, d = _case(drag, params)
    every = max(1, int(np.ceil(steps_per_orbit(p, model) / ppo)))
    _, hist = run_batch([p], check_orbits(orbits), model=model, drags=[d], y0=y0, history_every=1,
                        shadow=False, nsteps=every * ppo)
    theta = 2 * np.pi * np.arange(hist.shape[1]) / (every * ppo)
    return theta[::every], hist[0, ::every]
