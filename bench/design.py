"""A design search's cost: the 40 x 40 grid of issue 29, and what the tracked tensions buy.

Prints, measured in one run on this machine: the evaluation of a 40 x 40 grid (eps_m x
eps_L, the lower probe at 120 km, 3 eccentricities in [0, 0.01], 60 orbits each, drag) by
``tethermodel.selection.evaluate``; the whole ``tethermodel.design`` on it (the
boundary's location included, verification off); and the same evaluation with every step's state
stored and the least tensions taken by numpy (``eom.tensions_along`` on every case's
history, the code the kernel's tracking replaced) as the baseline, with the ratio. Then
a requirement's change on cached outputs (what the dashboard's first answer costs:
``selection.margins`` and the Pareto front), and the Design tab's first stage after a new
e_max (new runs) and after a changed limit.

Run: .venv/bin/python bench/design.py [--n 40] [--orbits 60]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from unittest import mock

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

import tethermodel as tm  # noqa: E402
from tethermodel import engine, selection  # noqa: E402
from tethermodel.eom import tensions_along  # noqa: E402


def history_group(spec, pitch, cases):
    """The baseline for selection._group: one batch per step count with every step's
    state stored, the least tensions taken by numpy (eom.tensions_along on each case's
    history, the code the kernel's tracking replaced)."""
    n = len(cases)
    tumbled, amax, least = np.zeros(n, bool), np.zeros((n, 2)), np.full((n, 2), np.nan)
    ps = [m.params() for _, m in cases]
    steps = np.array([engine.steps_per_orbit(p, spec.model) for p in ps])
    for nsteps in np.unique(steps):
        rows = np.flatnonzero(steps == nsteps)
        qs, ds = [ps[k] for k in rows], [cases[k][1].drag() for k in rows]
        y0 = np.array([[*pitch[cases[k][0]], 0.0, 0.0] for k in rows])
        res, hist = engine.run_batch(qs, spec.orbits, model=spec.model, drags=ds, y0=y0,
                                     history_every=1, shadow=False, nsteps=int(nsteps))
        theta = 2 * np.pi * np.arange(hist.shape[1]) / nsteps
        tumbled[rows], amax[rows] = res.tumbled, res.amax
        least[rows] = [[t.min() for t in tensions_along(spec.model, p, theta, h.T, d)]
                       for p, h, d in zip(qs, hist, ds, strict=True)]
    return tumbled, amax, np.where(tumbled[:, None], np.nan, least)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--orbits", type=int, default=60)
    a = ap.parse_args()
    space = {"eps_m": (0.25, 2.0, a.n), "eps_L": (0.01, 0.25, a.n), "probe_altitude": [120e3]}
    req = selection.Requirements(target_altitude=125e3, min_separation=1e3, e_max=0.01)
    spec = selection.make_spec(space, req, a.orbits, "tidal", None, 3)
    selection.evaluate(spec, spec.grid_points(0, 4))  # compile (or load) the kernels
    t = time.perf_counter()
    data = selection.evaluate(spec, spec.grid_points(0, spec.size))
    t_eval = time.perf_counter() - t
    t = time.perf_counter()
    ds = tm.design(target_altitude=125e3, min_separation=1e3, e_max=0.01, space=space,
                   orbits=a.orbits, verify=False)
    t_design = time.perf_counter() - t
    with mock.patch.object(selection, "_group", history_group):
        t = time.perf_counter()
        base = selection.evaluate(spec, spec.grid_points(0, spec.size))
        t_base = time.perf_counter() - t
    assert np.allclose(base["tension_fraction"], data["tension_fraction"], rtol=1e-12,
                       equal_nan=True), "the tracked tensions differ from numpy's"
    t = time.perf_counter()
    strict = selection.Requirements(target_altitude=122e3, min_separation=1.5e3,
                                    max_pitch_deg=15.0, e_max=0.01)
    m = selection.margins(data, strict, spec.mission)
    objectives = np.column_stack([data["altitude"], data["delta_v"],
                                  np.fmax(data["peak1"], data["peak2"]), data["tether_mass"]])
    selection.pareto(objectives, m["feasible"])
    t_limits = time.perf_counter() - t
    from app import compute  # the dashboard's Design tab: its first stage, no cache
    from app.inputs import DEFAULT

    t = time.perf_counter()
    compute.design(DEFAULT.replace(e_max=0.0123), level=compute.COARSE)
    t_tab = time.perf_counter() - t
    t = time.perf_counter()
    compute.design(DEFAULT.replace(e_max=0.0123, max_pitch=15.0), level=compute.COARSE)
    t_tab_limit = time.perf_counter() - t
    runs = spec.size * len(spec.es)
    print(f"{a.n} x {a.n} designs x {len(spec.es)} e x {a.orbits} orbits ({runs} runs), drag")
    print(f"evaluate: {t_eval:.2f} s; with stored histories and numpy's tensions "
          f"(baseline): {t_base:.2f} s; ratio {t_base / t_eval:.2f}")
    print(f"design (evaluate, margins, Pareto front, {ds.sizes['boundary']} boundary points "
          f"to 1/{2**selection.REFINE} of the grid step): {t_design:.2f} s")
    print(f"a changed limit on cached outputs: {t_limits * 1e3:.1f} ms")
    n = " x ".join(str(c) for c in compute.DESIGN_LEVELS[compute.COARSE][:3])
    print(f"the Design tab's first stage ({n}): a new e_max {t_tab:.2f} s, then a changed "
          f"limit {t_tab_limit * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
