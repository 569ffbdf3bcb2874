"""Benchmark of the fast engine against a plain scipy solve_ivp (DOP853) loop, one run.

Prints, for each workload of issue 4, the engine's warm time, the solve_ivp time on a
subset scaled to the whole workload, their ratio and the accuracy achieved on the subset.
Run: .venv/bin/python bench/engine.py
     .venv/bin/python bench/engine.py --against REV   (W2 here and at commit REV, one run)
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

import tethermodel as tm
from tethermodel.maps import bifurcation, history, parameter_map


def best(f, n=3):
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t)
    return min(ts), out


def scipy_strobe(p, orbits, model="note"):
    return tm.strobe(p, orbits, model=model, rtol=1e-11, atol=1e-13)


def row(name, t_engine, t_scipy, err):
    print(f"{name:42s} engine {t_engine * 1e3:9.1f} ms   solve_ivp {t_scipy:8.1f} s   "
          f"ratio {t_scipy / t_engine:8.0f}x   max error {err:.1e} rad")


def main() -> None:
    cold = subprocess.run(
        [sys.executable, "-c", "import time; t = time.perf_counter();"
         "import tethermodel as tm; from tethermodel.maps import bifurcation;"
         "bifurcation(tm.Params(0.5, 0.05), [0.01], 2); print(time.perf_counter() - t)"],
        capture_output=True, text=True, check=True)
    print(f"first call in a fresh process (import + compile or disk cache): "
          f"{float(cold.stdout):.2f} s")
    p = tm.Params(0.5, 0.05, 0.01)
    es = np.linspace(0.0, 0.01, 200)  # regular range of the Note's model
    for flag in (True, False):
        t, b = best(lambda flag=flag: bifurcation(p, es, 200, flag_chaos=flag))
        sub = [0, 66, 133, 199]
        t0 = time.perf_counter()
        err = max(np.max(np.abs(b.states[i, :, :2]
                                - scipy_strobe(p.replace(e=es[i]), 200)[:, :2])) for i in sub)
        ts = (time.perf_counter() - t0) * len(es) / len(sub)
        row(f"bifurcation 200 e x 200 orbits (chaos={flag})", t, ts, err)
    t, (th, y) = best(lambda: history(p, 20, points_per_orbit=200), n=20)
    t0 = time.perf_counter()
    r = tm.simulate(p, 20, points_per_orbit=200, rtol=1e-11, atol=1e-13)
    ts = time.perf_counter() - t0
    row("history 20 orbits, 4001 points", t, ts, np.max(np.abs(y[:, 1] - r.alpha2)))
    em, el = np.linspace(0.2, 1.0, 50), np.linspace(0.01, 0.3, 50)
    t, m = best(lambda: parameter_map(p, ("eps_m", em), ("eps_L", el), 50), n=2)
    sub = [(0, 0), (49, 49), (25, 10)]
    t0 = time.perf_counter()
    err = 0.0
    for i, j in sub:
        q = p.replace(eps_m=em[j], eps_L=el[i])
        s = tm.simulate(q, 50, points_per_orbit=2000, rtol=1e-11, atol=1e-13)
        err = max(err, abs(m["amax2"][i, j] - np.max(np.abs(s.alpha2))))
    ts = (time.perf_counter() - t0) * em.size * el.size / len(sub)
    row("map 50 x 50 (eps_m, eps_L), 50 orbits", t, ts, err)
    print("(map error: max |alpha2| of the engine (Hermite peaks) vs. a 2000-point/orbit DOP853 "
          "history)")


# The Note's Fig. 1 workload of issue 27 (W2): Note model, eps_m 0.5, eps_L 0.05, 200 e in
# [0, 0.1] x 200 orbits, chaos flags on; and the dashboard's Fig. 1 of the default mission
# (tidal model, 200 e in [0, 0.02] x 200 perigees, chaos flags on) without and with drag.
# Best and median of 5 warm runs each, in a fresh process with its own numba cache (numba's
# cache is keyed on each kernel's file, not on the helpers it inlines from others)
W2 = """
import time, numpy as np, tethermodel as tm
def timed(f):
    f()
    ts = []
    for _ in range(5):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return min(ts), float(np.median(ts))
p, es = tm.Params(eps_m=0.5, eps_L=0.05, e=0.0), np.linspace(0, 0.1, 200)
m = tm.Mission(); q, ed = m.params(), np.linspace(0, 0.02, 200)
for w, drag in (("W2", None), ("Fig1", None), ("Fig1", m.drag())):
    f = ((lambda: tm.bifurcation(p, es, 200, model="note")) if w == "W2" else
         (lambda drag=drag: tm.bifurcation(q, ed, 200, model="tidal", drag=drag)))
    print(*timed(f))
"""
WORKLOADS = ("W2 (Note model, no drag)", "Fig. 1 tidal, no drag", "Fig. 1 tidal, drag")


def against(rev: str, rounds: int = 2) -> None:
    """The workloads of W2 on this checkout and on commit ``rev`` (a temporary git
    worktree), alternately in fresh processes (each first in every other round), with the
    ratio of the best times of each round and each tree's cost of drag (best with / best
    without)."""
    import os
    import tempfile
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.serving import worktree

    here = Path(__file__).resolve().parents[1]
    with worktree(rev) as tree:
        for k in range(rounds):
            t = {}
            order = ((rev, tree), ("this checkout", here))
            # each first in turn: an effect of the order shows as a ratio that flips
            for name, cwd in order[::1 - 2 * (k % 2)]:
                with tempfile.TemporaryDirectory() as cache:
                    out = subprocess.run([sys.executable, "-c", W2], cwd=cwd, check=True,
                                         capture_output=True, text=True,
                                         env={**os.environ, "NUMBA_CACHE_DIR": cache,
                                              "PYTHONPATH": str(cwd)}).stdout.split("\n")
                t[name] = [[float(v) for v in line.split()] for line in out if line]
                for w, (b, med) in zip(WORKLOADS, t[name], strict=True):
                    print(f"{name:14s} {w:26s} best {b:.3f} s, median {med:.3f} s", flush=True)
                print(f"{name:14s} drag costs {t[name][2][0] / t[name][1][0]:.2f}x no drag")
            for j, w in enumerate(WORKLOADS):
                print(f"ratio {rev} / this checkout, {w}: "
                      f"{t[rev][j][0] / t['this checkout'][j][0]:.2f}")


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--against":
        against(sys.argv[2])
    else:
        main()
