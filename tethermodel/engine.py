"""Fast batched integration (numba): perigee maps, bifurcation diagrams, parameter maps.

Fixed-step 8th-order Runge-Kutta on the Dormand-Prince 8(5,3) coefficients (scipy's DOP853
tables), with a whole number of steps per orbit so that steps land exactly on perigees and
sin/cos of theta are tabulated once per orbit. The step count comes from the highest
eigenfrequency of each case (``steps_per_orbit``); accuracy is checked against scipy's
adaptive DOP853 in the tests. Each case also carries a shadow trajectory 1e-9 away,
brought back to that distance at every perigee; its mean log growth per orbit (a finite-time
Lyapunov exponent) flags chaotic motion. One kernel integrates a batch with the cases in
the inner loops; the right-hand side is :mod:`tethermodel.rhs`'s, compiled here (the scipy
reference, :mod:`tethermodel.eom`, calls the same functions on arrays; tests hold the
kernels' rates to it pointwise). Cases
without drag of the note, tidal and note-linear models take a stage with no library calls
(sin/cos from ``_sincos``, exp from ``_exp``), so the loops over cases vectorise; the exact
model's gravity calls libm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop

from . import models, rhs
from .drag import PHI1_SERIES, PHI2_SERIES, phi1_series, phi2_series
from .jit import JIT, density, expm1, table_row
from .linear import fastest_mode
from .models import GRAVITIES, PRINTED_ID
from .params import Params, check_orbits, check_type, check_y0

# the kernels' model ids: the gravity field's number, or Eq. (5) as printed (models.Model);
# numba compiles the module's integers in as constants
_NOTE, _TIDAL, _EXACT = (GRAVITIES.index(g) for g in ("note", "tidal", "exact"))
_PRINTED = PRINTED_ID
_A = np.ascontiguousarray(_dop.A[:12, :12])
_B = np.ascontiguousarray(_dop.B)
_C = np.ascontiguousarray(_dop.C[:12])
SHADOW = 1e-9  # [rad], offset of the shadow trajectory, restored at every perigee
# the chaos flag: a finite-time Lyapunov exponent [per orbit] above CHAOS_LYAPUNOV (an
# e-folding in 50 orbits) plus a regular motion's bounded log growth spread over the run
# (chaos_threshold; docs/engine.md has the measurements behind both)
CHAOS_LYAPUNOV = 0.02
REGULAR_LOG_GROWTH = 6.0
STEP_PHASE = 1.0  # [rad] of the fastest mode per step; tests hold perigee states to 1e-6
MIN_STEPS = 48  # the fewest steps per orbit of any case (steps_per_orbit)
BLOCK = 256  # cases per block of the batch kernel: its stage arrays stay in the core's cache
# A chunk of more than VECTOR cases runs padded to a multiple of VECTOR: LLVM's vector loops
# take 8 cases at a time (zmm registers), and the rest of a chunk ran in their scalar
# remainder at about 5x a vector lane's cost (with drag, 47 cases took 30% longer than 48).
# Not a smaller chunk (a single case runs faster alone, the vector loops skipped), nor the
# exact model's (its stage is one scalar loop): docs/engine.md
VECTOR = 8
# The tension tracker fuses none: with fusion, a freshly compiled kernel and one loaded from
# numba's disk cache gave tensions an ulp apart (docs/engine.md); it is not the hot loop
_TRACK = {**JIT, "fastmath": set()}


_phi1_series = numba.njit(inline="always", **JIT)(phi1_series)
_phi2_series = numba.njit(inline="always", **JIT)(phi2_series)


@numba.njit(inline="always", **JIT)
def _phis(x):
    """(drag.phi1(x), drag.phi2(x)) from one expm1 and one division (docs/drag.md Sec. 3),
    branch-free."""
    m = expm1(-x)
    r = 1 / x
    p1 = _phi1_series(x) if abs(x) < PHI1_SERIES else -m * r
    p2 = _phi2_series(x) if abs(x) < PHI2_SERIES else (x + m) * r * r
    return p1, p2


@numba.njit(inline="always", **JIT)
def _table_x(h, D, i):
    """Position of height h in case i's density table, in table steps (D: drag
    coefficients bt, bp, a23, 1/lam, re, h0, 1/dh per case, shape (7, n))."""
    return (h - D[5, i]) * D[6, i]


_PIO2_HI = 1.57079632673412561417  # pi/2 in two parts (Cody-Waite reduction)
_PIO2_LO = 6.07710050650619224932e-11
_TWO_OVER_PI = 0.63661977236758134308


@numba.njit(inline="always", **JIT)
def _sincos(x):
    """sin and cos without library calls (vectorisable): reduction to |r| <= pi/4, then
    Taylor polynomials to r^15 / r^16 (truncation < 5e-17; tests hold it to 1e-15)."""
    k = np.floor(x * _TWO_OVER_PI + 0.5)
    r = (x - k * _PIO2_HI) - k * _PIO2_LO
    r2 = r * r
    sr = r * (1 + r2 * (-1 / 6 + r2 * (1 / 120 + r2 * (-1 / 5040 + r2 * (
        1 / 362880 + r2 * (-1 / 39916800 + r2 * (1 / 6227020800 + r2 * (
            -1 / 1307674368000))))))))
    cr = 1 + r2 * (-0.5 + r2 * (1 / 24 + r2 * (-1 / 720 + r2 * (1 / 40320 + r2 * (
        -1 / 3628800 + r2 * (1 / 479001600 + r2 * (-1 / 87178291200 + r2 * (
            1 / 20922789888000))))))))
    q = k - 4.0 * np.floor(0.25 * k)  # quadrant 0..3, kept in floating point (vectorises)
    odd = (q == 1.0) | (q == 3.0)
    s = cr if odd else sr
    c = sr if odd else cr
    s = -s if q >= 2.0 else s
    c = -c if (q == 1.0) | (q == 2.0) else c
    return s, c


@numba.njit(inline="always", **JIT)
def _heights(eL, ik, c1, c2, D, i):
    """Heights of the two probes above the table's reference radius (drag.md Sec. 4);
    ik = 1 / (1 + e cos theta)."""
    hh1 = D[3, i] * ik - D[4, i] - c1
    return hh1, hh1 - eL * c2


# (inlined into the cached kernels: not cached on their own)
_LEAF = {**JIT, "cache": False, "inline": "always"}
_drag_terms = numba.njit(**_LEAF)(rhs.drag_q)
_gravity_note = numba.njit(**_LEAF)(rhs.gravity_note)
_tidal_terms = numba.njit(**_LEAF)(rhs.tidal_terms)
_gravity_exact = numba.njit(**_LEAF)(rhs.gravity_exact)
_angle_difference = numba.njit(**_LEAF)(rhs.angle_difference)
_second_derivatives = numba.njit(**_LEAF)(rhs.second_derivatives)
_note_linear = numba.njit(**_LEAF)(rhs.note_linear)
_tension_gravity_tidal = numba.njit(**_LEAF)(rhs.tension_gravity_tidal)
_tension_gravity_exact = numba.njit(**_LEAF)(rhs.tension_gravity_exact)
_tensions = numba.njit(**_LEAF)(rhs.tensions)


@numba.njit(inline="always", **JIT)
def _drag_q(eL, ik, s1, c1, s2, c2, D, i, f1, sl1, f2, sl2):
    """Generalised drag forces (q1, q2) of case i (:func:`tethermodel.rhs.drag_q`) from the
    densities (f1, f2) and their log slopes at the two probes (ik = 1 / (1 + e cos theta))."""
    bt, bp, a23 = D[0, i], D[1, i], D[2, i]
    cd = c1 * c2 + s1 * s2
    p21 = _phis(-sl1 * c1)[1]
    p12, p22 = _phis(-sl2 * eL * c2)
    return _drag_terms(eL, ik, c1, c2, cd, bt, bp, a23, f1, f2, p21, p12, p22)


@numba.njit(inline="always", **JIT)
def _accel(model, Q, i, st, ct, ik, a1, a2, d1, d2, s1, c1, s2, c2, G1, G2, q1, q2):
    """(alpha1'', alpha2'') of case i (Q (6, n): eps, eps_L, e, lam, 1/eps_L,
    1/(eps eps_L)) from the sin/cos of the angles, ik = 1 / (1 + e cos theta) and, for the
    exact model, its gravity (G1, G2); the pieces are :mod:`tethermodel.rhs`'s. Model
    ids as :attr:`tethermodel.models.Model.kernel_id` (the kernels refuse any other before
    they start: :func:`_known`)."""
    eps, eL, e, iL, ieL = Q[0, i], Q[1, i], Q[2, i], Q[4, i], Q[5, i]
    if model == _PRINTED:
        return _note_linear(eps, eL, e, iL, ieL, st, ct, ik, a1, a2, d1, d2, q1, q2)
    k = 1 + e * ct
    es = 2 * e * st
    sd, cd = _angle_difference(s1, c1, s2, c2)
    if model == _NOTE or model == _TIDAL:
        G1, G2 = _gravity_note(eps, s1, c1)
        if model == _TIDAL:
            dG1, G2 = _tidal_terms(eps, eL, s1, c1, s2, c2)
            G1 += dG1
    # (_EXACT: the caller's G1, G2)
    return _second_derivatives(eps, eL, k, es, iL, ieL, ik, d1, d2, sd, cd, G1, G2, q1, q2)


@numba.njit(**JIT)
def _theta_table(nsteps, C):
    """sin and cos of theta at the stage nodes of each step of one orbit, (nsteps, 12)."""
    h = 2 * math.pi / nsteps
    sc = np.empty((nsteps, 12))
    cc = np.empty((nsteps, 12))
    for j in range(nsteps):
        for s in range(12):
            sc[j, s] = math.sin((j + C[s]) * h)
            cc[j, s] = math.cos((j + C[s]) * h)
    return sc, cc


@numba.njit(**JIT)
def _stage_state(S, Y, K, w, s):
    """S = Y + sum over m < s of w[m] K[m]: the state at RK stage s (S, Y of shape (4 n,),
    K (12, 4 n): the chunk's (4, n) arrays flat, so that each term is one loop)."""
    for i in range(S.size):
        S[i] = Y[i]
    for m in range(s):
        for i in range(S.size):
            S[i] += w[m] * K[m, i]


@numba.njit(inline="always", **JIT)
def _store_rates(K, s, i, S, dd1, dd2):
    K[s, 0, i] = S[2, i]
    K[s, 1, i] = S[3, i]
    K[s, 2, i] = dd1
    K[s, 3, i] = dd2


@numba.njit(**JIT)
def _stage_rates(model, Q, S, K, s, st, ct):
    """K[s] = rates at the stage states S of every case (Q: see _accel), no drag, every
    model but the exact one. No library calls: the loop vectorises."""
    for i in range(S.shape[1]):
        s1, c1 = _sincos(S[0, i])
        s2, c2 = _sincos(S[1, i])
        dd1, dd2 = _accel(model, Q, i, st, ct, 1 / (1 + Q[2, i] * ct), S[0, i], S[1, i],
                          S[2, i], S[3, i], s1, c1, s2, c2, 0.0, 0.0, 0.0, 0.0)
        _store_rates(K, s, i, S, dd1, dd2)


@numba.njit(**JIT)
def _stage_rates_drag(model, Q, D, lnf, S, K, s, st, ct, W):
    """As _stage_rates with drag (D (7, n): drag coefficients per case; lnf: the density
    table). Three loops, so that the two that do the arithmetic vectorise: sin/cos and the
    table positions; the table lookups (a gather, which LLVM does not vectorise from an
    argument array); densities, forces and rates. W (11, n) is work space (the tensions'
    tracking reads the table positions and values it leaves)."""
    n, m = S.shape[1], lnf.size
    for i in range(n):
        s1, c1 = _sincos(S[0, i])
        s2, c2 = _sincos(S[1, i])
        ik = 1 / (1 + Q[2, i] * ct)
        h1, h2 = _heights(Q[1, i], ik, c1, c2, D, i)
        W[0, i], W[1, i], W[2, i], W[3, i] = s1, c1, s2, c2
        W[4, i], W[5, i], W[10, i] = _table_x(h1, D, i), _table_x(h2, D, i), ik
    for i in range(n):
        j1, j2 = table_row(W[4, i], m), table_row(W[5, i], m)
        W[6, i], W[7, i], W[8, i], W[9, i] = lnf[j1], lnf[j1 + 1], lnf[j2], lnf[j2 + 1]
    for i in range(n):
        s1, c1, s2, c2, ik = W[0, i], W[1, i], W[2, i], W[3, i], W[10, i]
        f1, sl1 = density(W[4, i], W[6, i], W[7, i], D[6, i], m)
        f2, sl2 = density(W[5, i], W[8, i], W[9, i], D[6, i], m)
        q1, q2 = _drag_q(Q[1, i], ik, s1, c1, s2, c2, D, i, f1, sl1, f2, sl2)
        dd1, dd2 = _accel(model, Q, i, st, ct, ik, S[0, i], S[1, i], S[2, i], S[3, i],
                          s1, c1, s2, c2, 0.0, 0.0, q1, q2)
        _store_rates(K, s, i, S, dd1, dd2)


@numba.njit(inline="always", **JIT)
def _drag_at(eL, ik, s1, c1, s2, c2, D, lnf, i):
    """(q1, q2, f1, f2) of case i at one state, in scalar code: the generalised drag forces
    and the densities at the two probes over the reference density."""
    m = lnf.size
    h1, h2 = _heights(eL, ik, c1, c2, D, i)
    x1, x2 = _table_x(h1, D, i), _table_x(h2, D, i)
    j1, j2 = table_row(x1, m), table_row(x2, m)
    f1, sl1 = density(x1, lnf[j1], lnf[j1 + 1], D[6, i], m)
    f2, sl2 = density(x2, lnf[j2], lnf[j2 + 1], D[6, i], m)
    q1, q2 = _drag_q(eL, ik, s1, c1, s2, c2, D, i, f1, sl1, f2, sl2)
    return q1, q2, f1, f2


@numba.njit(inline="always", **JIT)
def _case_tensions(model, Q, D, i, st, ct, s1, c1, s2, c2, d1, d2, dd1, f1, f2):
    """(T1, T2) of case i at one state (theta's sin/cos st, ct; the angles' s1, c1, s2,
    c2), given its alpha1'' dd1 and the densities f1, f2 at the probes over the reference
    density (zero without drag): the tensions of :mod:`tethermodel.rhs` with the probes'
    drag forces (drag.md Sec. 5) [m1 L1 mu / p^3]."""
    eps, eL, e = Q[0, i], Q[1, i], Q[2, i]
    k = 1 + e * ct
    F1, F2 = D[1, i] * k * k * f1, D[1, i] * D[2, i] * k * k * f2  # drag.md Sec. 5
    sd, cd = _angle_difference(s1, c1, s2, c2)
    if model == _EXACT:  # models.Model.field: inverse-square for the exact model, else tidal
        g1, g2 = _tension_gravity_exact(eL, Q[3, i], k, s1, c1, s2, c2)
    else:
        g1, g2 = _tension_gravity_tidal(eL, k, c1, c2, cd)
    return _tensions(eps, eL, k, 2 * e * st, d1, d2, sd, cd, dd1, g1, g2, F1, F2, s1, s2)


@numba.njit(**_TRACK)
def _track_tensions(model, drag, Q, D, lnf, Y, K, W, st, ct, T):
    """T[i] = the range so far (least T1, least T2, greatest T1, greatest T2) of case i's
    tensions, with those at its state Y[:, i]; alpha1'' taken
    from the stage rates K[0] at that state (theta's sin/cos st, ct) and, with drag, the
    densities at the table positions and values the drag stage left in W (the exact
    model's stage leaves none: its densities are looked up again, in scalar code). One
    loop per case, so that the common one (no library calls) vectorises."""
    n, m = Y.shape[1], lnf.size
    if drag and model == _EXACT:
        for i in range(n):
            s1, c1 = _sincos(Y[0, i])
            s2, c2 = _sincos(Y[1, i])
            _, _, f1, f2 = _drag_at(Q[1, i], 1 / (1 + Q[2, i] * ct), s1, c1, s2, c2, D, lnf, i)
            _widen(model, Q, D, i, st, ct, s1, c1, s2, c2, Y, K, f1, f2, T)
    elif drag:
        for i in range(n):
            s1, c1 = _sincos(Y[0, i])
            s2, c2 = _sincos(Y[1, i])
            f1 = density(W[4, i], W[6, i], W[7, i], D[6, i], m)[0]
            f2 = density(W[5, i], W[8, i], W[9, i], D[6, i], m)[0]
            _widen(model, Q, D, i, st, ct, s1, c1, s2, c2, Y, K, f1, f2, T)
    else:
        for i in range(n):
            s1, c1 = _sincos(Y[0, i])
            s2, c2 = _sincos(Y[1, i])
            _widen(model, Q, D, i, st, ct, s1, c1, s2, c2, Y, K, 0.0, 0.0, T)


@numba.njit(inline="always", **JIT)
def _widen(model, Q, D, i, st, ct, s1, c1, s2, c2, Y, K, f1, f2, T):
    """T[i]: the range of case i's tensions widened to hold those at its state Y[:, i]."""
    T1, T2 = _case_tensions(model, Q, D, i, st, ct, s1, c1, s2, c2, Y[2, i], Y[3, i],
                            K[0, 2, i], f1, f2)
    T[i, 0] = min(T[i, 0], T1)
    T[i, 1] = min(T[i, 1], T2)
    T[i, 2] = max(T[i, 2], T1)
    T[i, 3] = max(T[i, 3], T2)


@numba.njit(**JIT)
def _stage_rates_exact(drag, Q, D, lnf, S, K, s, st, ct):
    """As _stage_rates_drag for the exact model (inverse-square gravity, library log/exp;
    one scalar loop), with or without drag."""
    for i in range(S.shape[1]):
        eps, eL, e = Q[0, i], Q[1, i], Q[2, i]
        s1, c1 = _sincos(S[0, i])
        s2, c2 = _sincos(S[1, i])
        k = 1 + e * ct
        ik = 1 / k
        q1 = 0.0
        q2 = 0.0
        if drag:
            q1, q2, _, _ = _drag_at(eL, ik, s1, c1, s2, c2, D, lnf, i)
        G1, G2 = _gravity_exact(eps, eL, Q[3, i], k, s1, c1, s2, c2)
        dd1, dd2 = _accel(_EXACT, Q, i, st, ct, ik, S[0, i], S[1, i], S[2, i], S[3, i],
                          s1, c1, s2, c2, G1, G2, q1, q2)
        _store_rates(K, s, i, S, dd1, dd2)


@numba.njit(inline="always", **JIT)
def _rates(model, drag, Q, D, lnf, S, K, s, st, ct, W):
    """K[s] = rates of every case at the stage states S (theta's sin/cos st, ct): the
    stage kernel for the model, with or without drag."""
    if model == _EXACT:
        _stage_rates_exact(drag, Q, D, lnf, S, K, s, st, ct)
    elif drag:
        _stage_rates_drag(model, Q, D, lnf, S, K, s, st, ct, W)
    else:
        _stage_rates(model, Q, S, K, s, st, ct)


@numba.njit(**JIT)
def _known(model):
    """Refuse a model id that the kernels' branches do not handle (one of
    :attr:`tethermodel.models.Model.kernel_id`)."""
    if model != _NOTE and model != _TIDAL and model != _EXACT and model != _PRINTED:
        raise ValueError("the engine has no model of this id")


@numba.njit(**JIT)
def _rates_at(model, drag, Q, D, lnf, S, st, ct):
    """(4, n) rates of the states S at one true anomaly, as a kernel's stage computes
    them (for :func:`rates`)."""
    _known(model)
    K = np.empty((1, 4, S.shape[1]))
    _rates(model, drag, Q, D, lnf, S, K, 0, st, ct, np.empty((11, S.shape[1])))
    return K[0]


@numba.njit(**JIT)
def _advance(Y, Yp, K, w):
    """Yp = Y, then Y += sum over stages of w[s] K[s] (flat, as in _stage_state)."""
    for i in range(Y.size):
        Yp[i] = Y[i]
    for s in range(12):
        for i in range(Y.size):
            Y[i] += w[s] * K[s, i]


@numba.njit(**JIT)
def _peaks(Yp, Y, h, M):
    """M = max(M, |alpha|) on a cubic Hermite interpolant through the step's ends, sampled at
    fifths of the step (docs/engine.md); flat, as in _stage_state: the angles are the first
    half of Yp, Y (4 n,) and M (2 n,), the rates the second half of Yp, Y."""
    m = M.size
    for u in (0.2, 0.4, 0.6, 0.8, 1.0):
        h00 = (2 * u - 3) * u * u + 1
        h10 = ((u - 2) * u + 1) * u * h
        h01 = (3 - 2 * u) * u * u
        h11 = (u - 1) * u * u * h
        for i in range(m):
            a = abs(h00 * Yp[i] + h10 * Yp[i + m] + h01 * Y[i] + h11 * Y[i + m])
            M[i] = max(M[i], a)


@numba.njit(**JIT)
def _chunk(model, drag, P, D, lnf, Y, orbits, nsteps, every, sc, cc, A, B, strobe, hist,
           amax, pairs, logs, track, T):
    """Integrate a chunk of cases, the cases in the inner loops (each loop is its own
    function, so that LLVM vectorises it). Y (4, n) is advanced in place; strobe
    (n, orbits + 1, 4), hist (n, m, 4) (every > 0) and amax (n, 2) are filled. With
    ``pairs``, cases 2k + 1 are the shadows of cases 2k, renormalised at every perigee
    (:func:`_renormalise`) with the logs of their separation summed into logs[2k]. With
    ``track``, T (n, 4) holds the range of the tensions over the states at every step (the
    first stage's rates are the state's; the last state gets a rates call of its own)."""
    n = Y.shape[1]
    h = 2 * math.pi / nsteps
    hA = h * A
    hB = h * B
    Q = np.ascontiguousarray(P.T)
    DT = np.ascontiguousarray(D.T)
    K = np.empty((12, 4, n))
    S = np.empty((4, n))
    Yp = np.empty((4, n))
    M = np.zeros((2, n))
    W = np.empty((11, n))
    # flat views of the chunk's arrays for the stage sums: one loop per term, where a loop
    # per component made a step's fixed cost (a vector loop's set-up and checks, 370
    # times a step) about 4 us, the work of 60 cases (docs/engine.md)
    Sf, Yf, Ypf, Kf = S.reshape(4 * n), Y.reshape(4 * n), Yp.reshape(4 * n), K.reshape((12, 4 * n))
    Mf = M.reshape(2 * n)
    ih = 1
    for o in range(orbits):
        for j in range(nsteps):
            for s in range(12):
                _stage_state(Sf, Yf, Kf, hA[s], s)
                _rates(model, drag, Q, DT, lnf, S, K, s, sc[j, s], cc[j, s], W)
                if track and s == 0:
                    _track_tensions(model, drag, Q, DT, lnf, S, K, W, sc[j, 0], cc[j, 0], T)
            _advance(Yf, Ypf, Kf, hB)
            _peaks(Ypf, Yf, h, Mf)
            if every > 0 and (o * nsteps + j + 1) % every == 0:
                for c in range(4):
                    for i in range(n):
                        hist[i, ih, c] = Y[c, i]
                ih += 1
        for c in range(4):
            for i in range(n):
                strobe[i, o + 1, c] = Y[c, i]
        if pairs:
            _renormalise(Y, logs)
    if track:  # the state at the last perigee
        _rates(model, drag, Q, DT, lnf, Y, K, 0, sc[0, 0], cc[0, 0], W)
        _track_tensions(model, drag, Q, DT, lnf, Y, K, W, sc[0, 0], cc[0, 0], T)
    for c in range(2):
        for i in range(n):
            amax[i, c] = M[c, i]


@numba.njit(**JIT)
def _renormalise(Y, logs):
    """Benettin's renormalisation at a perigee: each shadow (column 2k + 1 of Y (4, n))
    brought back to SHADOW from its case (column 2k) along their separation, the Euclidean
    norm of the state difference (angles [rad], rates [-]); logs[2k] += ln(separation /
    SHADOW). A pair whose separation is not finite and positive (a diverged case, flagged
    tumbled) gets a NaN log and is left as it is."""
    for k in range(0, Y.shape[1] - 1, 2):
        d0, d1 = Y[0, k + 1] - Y[0, k], Y[1, k + 1] - Y[1, k]
        d2, d3 = Y[2, k + 1] - Y[2, k], Y[3, k + 1] - Y[3, k]
        dist = math.sqrt(((d0 * d0 + d1 * d1) + d2 * d2) + d3 * d3)
        if math.isfinite(dist) and dist > 0:
            logs[k] += math.log(dist / SHADOW)
            f = SHADOW / dist
            Y[0, k + 1] = Y[0, k] + d0 * f
            Y[1, k + 1] = Y[1, k] + d1 * f
            Y[2, k + 1] = Y[2, k] + d2 * f
            Y[3, k + 1] = Y[3, k] + d3 * f
        else:
            logs[k] = math.nan


@numba.njit(**JIT)
def _outputs(Y0, orbits, hlen):
    """The kernel's outputs (strobe, hist, amax, logs, tensions), the initial states in
    place."""
    n = Y0.shape[0]
    strobe = np.empty((n, orbits + 1, 4))
    hist = np.empty((n, hlen, 4))
    amax = np.zeros((n, 2))
    for i in range(n):
        strobe[i, 0] = Y0[i]
        hist[i, 0] = Y0[i]
    T = np.empty((n, 4))
    T[:, :2], T[:, 2:] = np.inf, -np.inf
    return strobe, hist, amax, np.zeros(n), T


@numba.njit(**JIT)
def _thread(t, model, P, Y0, D, lnf, orbits, every, A, B, C, plan, pairs, track, strobe,
            hist, amax, logs, T):
    """Run thread t's chunks of plan (threads, chunks, 4), each (lo, hi, steps per orbit,
    drag), in turn (with ``pairs``, every chunk holds whole case-shadow pairs)."""
    for q in range(plan.shape[1]):
        lo, hi, nsteps, drag = plan[t, q, 0], plan[t, q, 1], plan[t, q, 2], plan[t, q, 3]
        if lo >= hi:
            continue
        sc, cc = _theta_table(nsteps, C)
        m = hi - lo
        n = -(-m // VECTOR) * VECTOR if m > VECTOR and model != _EXACT else m
        if n == m:
            Y = np.ascontiguousarray(Y0[lo:hi].T)
            _chunk(model, drag != 0, P[lo:hi], D[lo:hi], lnf, Y, orbits, nsteps, every,
                   sc, cc, A, B, strobe[lo:hi], hist[lo:hi], amax[lo:hi], pairs, logs[lo:hi],
                   track, T[lo:hi])
            continue
        # padded with copies of the chunk's last case (a shadow, with pairs: the padding's
        # pairs never separate), whose outputs are dropped
        rows = np.minimum(np.arange(lo, lo + n), hi - 1)
        Y = np.ascontiguousarray(Y0[rows].T)
        s_, h_, a_, l_, T_ = _outputs(Y0[rows], orbits, hist.shape[1])
        _chunk(model, drag != 0, P[rows], D[rows], lnf, Y, orbits, nsteps, every, sc, cc,
               A, B, s_, h_, a_, pairs, l_, track, T_)
        strobe[lo:hi], hist[lo:hi], amax[lo:hi] = s_[:m], h_[:m], a_[:m]
        logs[lo:hi], T[lo:hi] = l_[:m], T_[:m]


@numba.njit(parallel=True, **JIT)
def _run(model, P, Y0, D, lnf, orbits, every, hlen, A, B, C, plan, pairs, track):
    """Integrate a batch, one thread per row of plan (see _thread). (strobe, hist, amax,
    logs, T)."""
    _known(model)
    strobe, hist, amax, logs, T = _outputs(Y0, orbits, hlen)
    for t in numba.prange(plan.shape[0]):
        _thread(t, model, P, Y0, D, lnf, orbits, every, A, B, C, plan, pairs, track, strobe,
                hist, amax, logs, T)
    return strobe, hist, amax, logs, T


@numba.njit(**JIT)
def _run_serial(model, P, Y0, D, lnf, orbits, every, hlen, A, B, C, plan, pairs, track):
    """As _run for a plan of one thread, in the calling thread: no launch. A launch for
    one thread's work made the caller wait for the idle worker thread to wake up and
    finish, which on a busy machine took longer than the work (docs/engine.md)."""
    _known(model)
    strobe, hist, amax, logs, T = _outputs(Y0, orbits, hlen)
    _thread(0, model, P, Y0, D, lnf, orbits, every, A, B, C, plan, pairs, track, strobe, hist,
            amax, logs, T)
    return strobe, hist, amax, logs, T


# Cost of a chunk in the kernel, to share a batch's work evenly among the threads (fitted to
# chunks of 32-256 cases on one thread, the tidal model at 96 steps per orbit): per step of
# a chunk whatever its size, and per case and step, each without / with drag [ns]
_STEP_COST = (1500.0, 5000.0)
_CASE_COST = (66.0, 156.0)
# The fewest cases of a piece that _plan cuts from a group: a piece of VECTOR cases or fewer
# runs in the loops' scalar code (measured before the padding, per case and stage with drag:
# 72 ns at 8 cases, 47 at 16, 25 at 64)
MIN_CHUNK = 16


def case_seconds(steps: int, orbits: int, drag: bool) -> float:
    """Estimated cost of one case (no shadow) of ``orbits`` orbits at ``steps`` steps per
    orbit on one core [s], by the kernel's cost model (a chunk or task size, not a
    promise)."""
    return orbits * steps * _CASE_COST[int(drag)] * 1e-9


def _costs(steps, drag) -> tuple[float, float]:
    """Estimated cost [ns] of ``steps`` steps of a chunk: per case, and per chunk."""
    return steps * _CASE_COST[int(drag)], steps * _STEP_COST[int(drag)]


# The largest batch run_batch starts: its outputs in memory, and its work as the cost model
# (_costs) estimates it for one thread (a larger study runs as many batches)
MAX_BATCH_BYTES = 4 * 2**30
MAX_BATCH_SECONDS = 1800.0


def check_batch(n: int, orbits: int, steps: int, *, drag: bool = False, shadow: bool = True,
                history_every: int = 0) -> None:
    """Refuse up front, with the estimate, a batch larger than MAX_BATCH_BYTES of outputs or
    MAX_BATCH_SECONDS of estimated single-thread work.

    Parameters
    ----------
    n : int
        Cases [-].
    orbits : int
        Orbits per case [-].
    steps : int
        Steps per orbit of a typical case [-] (:func:`steps_per_orbit`).
    drag, shadow : bool
        With drag; with shadow trajectories (twice the cases).
    history_every : int
        Stored states every this many steps (0: perigees only).
    """
    cases = n * (1 + bool(shadow))
    stored = orbits + 1 + (orbits * steps // history_every + 1 if history_every else 0)
    size = cases * stored * 4 * 8.0
    work = cases * _costs(orbits * steps, drag)[0] * 1e-9
    if size > MAX_BATCH_BYTES or work > MAX_BATCH_SECONDS:
        raise ValueError(
            f"a batch of {n} cases x {orbits} orbits ({steps} steps per orbit) needs about "
            f"{size / 2**30:.3g} GiB of outputs and {work:.3g} s of work on one core, more "
            f"than the limits of {MAX_BATCH_BYTES / 2**30:.0f} GiB and {MAX_BATCH_SECONDS:.0f}"
            " s: use fewer cases or orbits")


def _plan(ns, drag, orbits, threads, unit=1):
    """Chunks (lo, hi, steps per orbit, drag) of each thread, shape (threads, m, 4), for
    cases sorted so that each group (one step count, with or without drag) is contiguous.
    The groups, the most steps per orbit first, fill the threads in turn up to an even share
    of the estimated cost; a group is cut where a thread's share ends, into pieces of at least
    MIN_CHUNK cases (unless the group is smaller) and at most BLOCK, at multiples of ``unit``
    cases from the group's start (2: a case and its shadow stay in one chunk)."""
    cut = np.flatnonzero((np.diff(ns) != 0) | (np.diff(drag) != 0)) + 1
    groups = sorted(zip(np.r_[0, cut], np.r_[cut, ns.size], strict=True),
                    key=lambda g: -ns[g[0]])

    def costs(lo):  # of the group starting at lo
        return _costs(orbits * ns[lo], drag[lo])

    # an even share of the work, counting the chunk each cut adds (in the last group filled)
    share = (sum((hi - lo) * costs(lo)[0] + costs(lo)[1] for lo, hi in groups)
             + (threads - 1) * costs(groups[-1][0])[1]) / threads
    plan, load = [[]], 0.0
    for lo, hi in groups:
        case, chunk = costs(lo)
        while lo < hi:
            take = hi - lo
            if len(plan) < threads:
                take = min(take, max(MIN_CHUNK, int(np.ceil((share - load - chunk) / case))))
                take = -(-take // unit) * unit
                if hi - lo - take < MIN_CHUNK:
                    take = hi - lo
            pieces = -(-take // BLOCK)
            edges = lo + unit * ((np.arange(pieces + 1) * (take // unit)) // pieces)
            plan[-1] += [(a, b, ns[lo], drag[lo])
                         for a, b in zip(edges[:-1], edges[1:], strict=True)]
            load += take * case + pieces * chunk
            lo += take
            if load >= share and len(plan) < threads:
                plan.append([])
                load = 0.0
    out = np.zeros((threads, max(len(c) for c in plan), 4), dtype=np.int64)
    for t, chunks in enumerate(plan):
        if chunks:
            out[t, :len(chunks)] = chunks
    return out


def steps_per_orbit(p: Params, model: str) -> int:
    """Fixed RK8 steps per orbit for one case: STEP_PHASE rad of the fastest mode per step.

    The fastest mode comes from the model linearised at e = 0 (the tidal one for ``exact``);
    on an eccentric orbit its true-anomaly rate grows by up to 1/(1 - e). Rounded up to a
    bucket, so that a batch runs in few groups: at least MIN_STEPS, else a multiple of a
    quarter of the power of two below (48, 56, 64, 80, 96, 112, 128, 160, ...), at most 1/4
    more steps than the rule needs.
    """
    w = fastest_mode(p, model) / max(1 - p.e, 0.05)
    need = 2 * math.pi * w / STEP_PHASE
    if need <= MIN_STEPS:
        return MIN_STEPS
    q = 2 ** (math.floor(math.log2(need)) - 2)
    return int(math.ceil(need / q) * q)


@dataclass(frozen=True)
class BatchResult:
    """Perigee states of a batch of cases.

    Attributes
    ----------
    states : ndarray, shape (n, orbits + 1, 4)
        [alpha1, alpha2, alpha1', alpha2'] at each perigee [rad, rad, -, -].
    amax : ndarray, shape (n, 2)
        max |alpha1|, max |alpha2| over the run [rad], from a cubic Hermite interpolant
        sampled at fifths of each step (steps are at most STEP_PHASE = 1 rad of the fastest
        mode): a peak is underestimated by at most 1 - cos(0.1) + 1/384 < 0.8%.
    tumbled : ndarray of bool, shape (n,)
        |alpha| > pi/2 somewhere (or the run diverged).
    chaotic : ndarray of bool, shape (n,)
        ``lyapunov`` above :func:`chaos_threshold` of the run's length.
    lyapunov : ndarray, shape (n,)
        Finite-time Lyapunov exponent [per orbit]: the mean log growth per orbit of a
        shadow trajectory's separation, renormalised to SHADOW at every perigee (0 without
        shadows; NaN for a diverged case).
    steps_per_orbit : ndarray of int, shape (n,)
    tension_min, tension_max : ndarray, shape (n, 2), or None
        With ``run_batch(..., tensions=True)``: the least and the greatest (T1, T2) over the
        states at every step, the perigees' included [m1 L1 mu / p^3]
        (:mod:`tethermodel.rhs`'s tensions, the stage code's accelerations and drag; NaN
        for a diverged case); else None.
    """

    states: np.ndarray
    amax: np.ndarray
    tumbled: np.ndarray
    chaotic: np.ndarray
    lyapunov: np.ndarray
    steps_per_orbit: np.ndarray
    tension_min: np.ndarray | None = None
    tension_max: np.ndarray | None = None

    @property
    def shape(self) -> tuple:
        """Shape of ``states``."""
        return self.states.shape

    def __array__(self, dtype=None, copy=None):
        return self.states if dtype is None else self.states.astype(dtype)

    @property
    def regular(self) -> np.ndarray:
        """Cases neither tumbled nor chaotic."""
        return ~(self.tumbled | self.chaotic)


def warm() -> None:
    """Compile (or load from the disk cache) the engine's kernels: both batch kernels (the
    parallel one, and the one that runs a single thread's work in the calling thread) and
    the rates of :func:`rates` (design selection's linearisation)."""
    p = Params(0.5, 0.05, 0.01)
    run_batch([p], 1, shadow=False)
    run_batch([p] * (2 * MIN_CHUNK), 1, shadow=False)  # work for two threads, if numba has two
    rates([p], 0.0, np.zeros((1, 4)))


def _drag_arrays(drags, n):
    """Per-case drag coefficients (n, 7) and the density table the cases share."""
    if all(d is None for d in drags):
        return np.zeros((n, 7)), np.zeros(2)
    ref = next(d for d in drags if d is not None)
    # the Drags of one Mission's cases hold the same table object (Mission.drag)
    if any(d is not None and d.lnf is not ref.lnf and not np.array_equal(d.lnf, ref.lnf)
           for d in drags):
        raise ValueError("all drag cases of one batch must share one density table "
                         "(same atmosphere and lower-probe perigee altitude)")
    # as the kernel reads them: reciprocals of lam and of the table step
    D = np.array([[0] * 7 if d is None else [d.bt, d.bp, d.a23, 1 / d.lam, d.re, d.h0, 1 / d.dh]
                  for d in drags], dtype=float)
    return D, np.array(ref.lnf, dtype=float)  # a writable copy: one kernel signature


def _case_rows(params_list) -> np.ndarray:
    """(n, 6) rows of the kernels' Q (_accel): eps, eps_L, e, lam, 1/eps_L, 1/(eps eps_L)."""
    return np.array([[p.eps_m, p.eps_L, p.e, p.lam or 0.0, 1 / p.eps_L, 1 / (p.eps_m * p.eps_L)]
                     for p in params_list], dtype=float)


def rates(params_list, theta: float, states, *, model: str = "tidal", drags=None) -> np.ndarray:
    """Rates (alpha1', alpha2', alpha1'', alpha2'') of a batch of states at one true anomaly,
    computed by the kernels' own stage code (tests hold it to :mod:`tethermodel.eom`).

    Parameters
    ----------
    params_list : sequence of Params
        One per state.
    theta : float
        True anomaly [rad].
    states : array_like, shape (n, 4)
        [alpha1, alpha2, alpha1', alpha2'] [rad, rad, -, -].
    model : str
    drags : sequence of Drag or None, optional
        One per state (all of one density table), or None for no drag.

    Returns
    -------
    ndarray, shape (n, 4)
    """
    models.get(model)
    n = len(params_list)
    D, lnf = _drag_arrays(list(drags) if drags is not None else [None] * n, n)
    S = np.ascontiguousarray(np.asarray(states, dtype=float).reshape(n, 4).T)
    K = _rates_at(models.get(model).kernel_id, bool(np.any(D != 0)),
                  np.ascontiguousarray(_case_rows(params_list).T), np.ascontiguousarray(D.T),
                  lnf, S, math.sin(theta), math.cos(theta))
    return K.T.copy()


def run_batch(params_list, orbits: int, *, model: str = "tidal", drags=None, y0=(0, 0, 0, 0),
              history_every: int = 0, shadow: bool = True, nsteps: int | None = None,
              tensions: bool = False):
    """Integrate a batch of cases with the fixed-step RK8 kernel.

    Parameters
    ----------
    params_list : sequence of Params
    orbits : int
        Orbits to integrate [-].
    model : str
    drags : sequence of Drag or None, optional
        One per case (None for no drag on that case).
    y0 : sequence of 4 floats or array (n, 4)
        Initial states at perigee.
    history_every : int
        Store the state every this many steps (0: perigees only); needs ``nsteps``.
    shadow : bool
        Integrate a shadow trajectory per case for the chaos flag.
    nsteps : int, optional
        Steps per orbit for every case (default: :func:`steps_per_orbit` of each case).
    tensions : bool
        Track the range of each case's tensions over the states at every step
        (``BatchResult.tension_min``, ``tension_max``).

    Returns
    -------
    BatchResult, history ndarray (n, m, 4)
        (None when ``history_every`` is 0.)
    """
    spec = models.get(model)
    n = len(params_list)
    if n == 0:
        raise ValueError("a batch needs at least one case")
    for p in params_list:
        check_type("params", p, Params)
    orbits = check_orbits(orbits)
    if spec.needs_lam and any(p.lam is None for p in params_list):
        raise ValueError(f"the {model!r} model needs lam = L1/p in (0, 1/(1+eps_L)); got None")
    P = _case_rows(params_list)
    if np.ndim(y0) <= 1:  # one state for every case (named when it is not one)
        Y0 = np.tile(check_y0(y0), (n, 1))
    elif np.shape(y0) != (n, 4):
        raise ValueError(f"y0 must be 4 numbers or an array ({n}, 4), got shape "
                         f"{np.shape(y0)}")
    else:
        Y0 = np.array([check_y0(v) for v in y0])
    D, lnf = _drag_arrays(list(drags) if drags is not None else [None] * n, n)
    if nsteps is not None:
        ns = np.full(n, int(nsteps))
    elif history_every:
        raise ValueError("history_every needs nsteps: one step grid for the whole batch")
    else:
        ns = np.array([steps_per_orbit(p, model) for p in params_list])
    check_batch(n, orbits, int(ns.max()), drag=bool(np.any(D != 0)), shadow=shadow,
                history_every=int(history_every))
    unit = 1 + bool(shadow)
    if shadow:  # each case's shadow runs beside it as the next case (renormalised in _chunk)
        P, Y0, D = (np.repeat(X, 2, axis=0) for X in (P, Y0, D))
        Y0[1::2, 0] += SHADOW
    steps, drag = np.repeat(ns, unit), np.any(D != 0, axis=1)
    # the cases sorted into groups of one step count, with or without drag (cases without
    # drag keep the vectorised stage); all groups run in one parallel launch. The sort is
    # stable and a shadow shares its case's keys, so every pair stays adjacent
    order = np.lexsort((drag, steps))
    plan = _plan(steps[order], drag[order], orbits, max(1, numba.get_num_threads()), unit)
    every = int(history_every)
    hlen = orbits * int(ns[0]) // every + 1 if every else 1
    kernel = _run
    if not plan[1:, :, 1].any():  # one thread's work: run it here
        kernel, plan = _run_serial, plan[:1]
    runs = kernel(spec.kernel_id, P[order], Y0[order], D[order], lnf, orbits, every, hlen,
                  _A, _B, _C, plan, bool(shadow), bool(tensions))
    st, hist, amax, logs, T = (np.empty_like(r) for r in runs)
    for out, r in zip((st, hist, amax, logs, T), runs, strict=True):
        out[order] = r
    st, hist, amax = st[::unit], hist[::unit] if every else None, amax[::unit]
    lyapunov = logs[::unit] / orbits if shadow else np.zeros(n)
    bad = ~np.all(np.isfinite(st), axis=(1, 2))
    amax[bad] = np.nan
    tmin = tmax = None
    if tensions:
        T = T[::unit]
        T[bad] = np.nan
        tmin, tmax = T[:, :2], T[:, 2:]
    tumbled = bad | np.any(amax > np.pi / 2, axis=1)
    chaotic = lyapunov > chaos_threshold(orbits)
    return BatchResult(st, amax, tumbled, chaotic, lyapunov, ns, tmin, tmax), hist


def chaos_threshold(orbits: int) -> float:
    """The finite-time Lyapunov exponent [per orbit] above which a run of ``orbits`` orbits
    is flagged chaotic: CHAOS_LYAPUNOV + REGULAR_LOG_GROWTH / orbits (a regular motion's
    exponent is its bounded log growth over the run, which fades as 1 / orbits)."""
    return CHAOS_LYAPUNOV + REGULAR_LOG_GROWTH / orbits
