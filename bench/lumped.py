"""The lumped-mass tether: our integrator against scipy's on the same equations.

A 10-orbit run of the default mission, 10 beads per link, 3-D (air rotating with the Earth
at 51.6 deg inclination, an initial roll), with drag, from rest:
- ``tethermodel.lumped.simulate`` warm (the trapezoidal rule, Newton with the chain's
  block-tridiagonal tangent; docs/lumped.md Sec. 4), at 1000, 2000 and 4000 steps per orbit;
- scipy's Radau (implicit, L-stable, order 5) on the same right-hand side (the numba
  accelerations, its Jacobian by finite differences on the chain's block-tridiagonal
  sparsity), tolerances 1e-10, over the first REF_ORBITS of an orbit as the reference; its
  time and evaluations (without the sparsity, 10 orbits did not finish in 15 minutes, nor 1
  orbit in 10);
- scipy's DOP853 (explicit) for 0.02 orbit: its steps per orbit extrapolated, held to the
  stability of the fastest axial mode (the linearised chain's top frequency);
and prints the time ratios and the error of each run against the reference.

First, the default graded chain beside equal segments at 10 and 40 beads (issue 26).

Run: .venv/bin/python bench/lumped.py [--resolutions: that first part only]
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

import tethermodel as tm  # noqa: E402
from tethermodel import lumped  # noqa: E402
from tethermodel.lumped.discretise import O_MEAN_MOTION  # noqa: E402

ORBITS = 10
REF_ORBITS = 0.05  # the scipy reference's span: Radau takes tens of minutes per orbit here
MISSION = tm.Mission(inclination=math.radians(51.6))
KW = {"beads": 10, "beta0": (0.01, 0.01), "rotating_air": True}


def rhs(ch: lumped.Chain):
    nb = ch.bodies
    A = np.empty((nb, 3))
    T = np.empty(nb)
    calls = [0]

    def f(t, y):
        calls[0] += 1
        X, V = y[:3 * nb].reshape(nb, 3), y[3 * nb:].reshape(nb, 3)
        lumped.physics.accelerations(t, np.ascontiguousarray(X), np.ascontiguousarray(V), ch.mass,
                              ch.rest, ch.stiffness, ch.damping, ch.cd_tether, ch.cd_probe,
                              ch.orbit, ch.lnf, A, T)
        return np.concatenate([V.ravel(), A.ravel()])

    return f, calls


def angles(ch, Y):
    """alpha1, alpha2, beta1, beta2 [rad] of states Y (n, 6 nb)."""
    nb = ch.bodies
    X = Y[:, :3 * nb].reshape(len(Y), nb, 3)
    q1, q2 = ch.probes
    d1, d2 = X[:, q1], X[:, q2] - X[:, q1]
    return np.array([np.arctan2(-d1[:, 1], -d1[:, 0]), np.arctan2(-d2[:, 1], -d2[:, 0]),
                     np.arctan2(d1[:, 2], np.hypot(d1[:, 0], d1[:, 1])),
                     np.arctan2(d2[:, 2], np.hypot(d2[:, 0], d2[:, 1]))])


def resolutions() -> None:
    """Issue 26 item 5: the default (graded) chain beside equal segments at 10 and 40 beads,
    the same 10-orbit 3-D run with drag and rotating air, best of 3 each."""
    for beads, grading in ((lumped.BEADS, lumped.GRADING), (10, 1.0), (40, 1.0)):
        best = math.inf
        for _ in range(3):
            t = time.perf_counter()
            r = lumped.simulate(MISSION, ORBITS, **{**KW, "beads": beads, "grading": grading})
            best = min(best, time.perf_counter() - t)
        print(f"{beads} beads per link, grading {grading:g}: {best:.3f} s for {ORBITS} orbits, "
              f"{r.newton[0]:.2f} Newton solves per step, {r.newton[1]} steps retried",
              flush=True)


def main() -> None:
    lumped.simulate(MISSION, 0.1, **KW)  # compile (or load) the kernels
    resolutions()
    if "--resolutions" in sys.argv:
        return
    runs = {}
    for spo in (1000, 2000, 4000):
        best = math.inf
        for _ in range(3):
            t = time.perf_counter()
            r = lumped.simulate(MISSION, ORBITS, steps_per_orbit=spo, **KW)
            best = min(best, time.perf_counter() - t)
        runs[spo] = (best, r)
        print(f"lumped.simulate, {spo} steps per orbit: {best:.3f} s (best of 3), "
              f"{r.newton[0]:.2f} Newton solves per step, {r.newton[1]} steps retried",
              flush=True)
    r = runs[lumped.STEPS_PER_ORBIT][1]
    ch = r.chain
    nb = ch.bodies
    L, tau = ch.length_unit, ch.time_unit
    y0 = np.concatenate([(r.positions[0, 1:] / L).ravel(),
                         (r.velocities[0, 1:] / (L / tau)).ravel()])
    period = 2 * math.pi / ch.orbit[O_MEAN_MOTION]
    f, calls = rhs(ch)
    n_ref = int(REF_ORBITS * (len(r.t) - 1) / ORBITS) + 1
    t_eval = r.t[:n_ref] / tau
    from scipy.sparse import csr_matrix

    band = np.kron(np.eye(nb) + np.eye(nb, k=1) + np.eye(nb, k=-1), np.ones((3, 3)))
    sparsity = csr_matrix(np.block([[np.zeros((3 * nb, 3 * nb)), np.eye(3 * nb)],
                                    [band, band]]))
    t = time.perf_counter()
    ref = solve_ivp(f, (0, t_eval[-1]), y0, method="Radau", t_eval=t_eval, rtol=1e-10,
                    atol=1e-12, jac_sparsity=sparsity)
    t_ref = time.perf_counter() - t
    a_ref = angles(ch, ref.y.T)
    f2, calls2 = rhs(ch)
    short = 0.02
    t = time.perf_counter()
    solve_ivp(f2, (0, short * period), y0, method="DOP853", rtol=1e-8, atol=1e-10)
    t_dop = (time.perf_counter() - t) / short * ORBITS
    md = lumped.modes(MISSION, KW["beads"])
    print(f"default mission, {ORBITS} orbits, {KW['beads']} beads per link ({nb} bodies), "
          "3-D, drag, air rotating at 51.6 deg")
    print(f"scipy Radau (rtol 1e-10), the reference over {REF_ORBITS} orbit: {t_ref:.1f} s, "
          f"{calls[0]} evaluations ({ref.status == 0 and 'ok' or ref.message}); "
          f"{t_ref * ORBITS / REF_ORBITS:.0f} s for {ORBITS} orbits at that rate")
    print(f"scipy DOP853 (explicit): {calls2[0] / short:.3g} evaluations per orbit, about "
          f"{t_dop:.0f} s for {ORBITS} orbits (extrapolated from {short} orbit); the top "
          f"frequency of the linearised chain is {md.omega[-1]:.3g} n")
    for spo, (best, run) in runs.items():
        err = max(np.max(np.abs(getattr(run, k)[:n_ref] - a_ref[j]))
                  for j, k in enumerate(("alpha1", "alpha2", "beta1", "beta2")))
        ratio = t_ref * ORBITS / REF_ORBITS / best
        print(f"lumped.simulate at {spo} steps per orbit: {best:.3f} s for {ORBITS} orbits "
              f"({ratio:.0f}x faster than Radau's rate), max angle error against Radau over "
              f"the first {REF_ORBITS} orbit {err:.2e} rad")


if __name__ == "__main__":
    main()
