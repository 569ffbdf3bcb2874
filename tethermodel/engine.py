"""Fast batched integration (numba): perigee maps, bifurcation diagrams, parameter maps.

Fixed-step 8th-order Runge-Kutta on the Dormand-Prince 8(5,3) coefficients (scipy's DOP853
tables), with a whole number of steps per orbit so that steps land exactly on perigees and
sin/cos of theta are tabulated once per orbit. The step count comes from the highest
eigenfrequency of each case (``steps_per_orbit``); accuracy is checked against scipy's
adaptive DOP853 in the tests. Each case also carries a shadow trajectory started 1e-9 rad
away, whose growth flags chaotic motion. Two kernels share one set of equations
(``_accel``, ``_drag_q``, ``_exact_gravity``, restating :func:`tethermodel.eom.accelerations`
and :meth:`tethermodel.drag.Drag.forces` in scalar form, docs/model.md Sec. 2, docs/drag.md
Sec. 4; tests hold them to agree): a per-case kernel for drag, exact gravity and histories,
and a batch kernel with the cases in the inner loops for the rest. sin/cos of the angles come
from ``_sincos`` (no library calls), so that kernel vectorises.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop

from .eom import check_model
from .linear import stiffness
from .params import Params, check_y0

_MODEL_ID = {"note": 0, "tidal": 1, "exact": 2, "note-linear": 3}
_A = np.ascontiguousarray(_dop.A[:12, :12])
_B = np.ascontiguousarray(_dop.B)
_C = np.ascontiguousarray(_dop.C[:12])
SHADOW = 1e-9  # [rad], initial offset of the shadow trajectory
CHAOS_GROWTH = 1e5  # growth of the shadow offset that flags a case as chaotic
STEP_PHASE = 1.0  # [rad] of the fastest mode per step; tests hold perigee states to 1e-6
BLOCK = 256  # cases per block of the batch kernel: its stage arrays stay in the core's cache
# numpy's error model (no zero-division checks) and fused multiply-adds let the loops over
# cases vectorise; every kernel uses the same flags, so a case gives the same bits anywhere
_JIT = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}}


@numba.njit(**_JIT)
def _phi1(x):
    if abs(x) < 1e-4:
        return 1 - x / 2 + x * x / 6
    return -math.expm1(-x) / x


@numba.njit(**_JIT)
def _phi2(x):
    if abs(x) < 1e-3:
        return 0.5 - x / 6 + x * x / 24
    return (x + math.expm1(-x)) / (x * x)


@numba.njit(**_JIT)
def _density(h, h0, dh, lnf):
    x = (h - h0) / dh
    n = lnf.size
    if x > n - 1:
        return 0.0, 0.0
    i = min(max(int(math.floor(x)), 0), n - 2)
    slope = (lnf[i + 1] - lnf[i]) / dh
    return math.exp(lnf[i] + (x - i) * dh * slope), slope


_PIO2_HI = 1.57079632673412561417  # pi/2 in two parts (Cody-Waite reduction)
_PIO2_LO = 6.07710050650619224932e-11
_TWO_OVER_PI = 0.63661977236758134308


@numba.njit(inline="always", **_JIT)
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


@numba.njit(**_JIT)
def _drag_q(eL, k, s1, c1, s2, c2, dragp, lnf):
    """Generalised drag forces (q1, q2), drag.md Sec. 4."""
    bt, bp, a23, dlam, re = dragp[0], dragp[1], dragp[2], dragp[3], dragp[4]
    h0, dh = dragp[5], dragp[6]
    hh1 = 1 / (dlam * k) - re - c1
    hh2 = hh1 - eL * c2
    f1, sl1 = _density(hh1, h0, dh, lnf)
    f2, sl2 = _density(hh2, h0, dh, lnf)
    if f1 == 0.0 and f2 == 0.0:
        return 0.0, 0.0
    cdd = c1 * c2 + s1 * s2
    I1 = f1 * _phi2(-sl1 * c1)
    J2 = f2 * eL * _phi1(-sl2 * eL * c2)
    I2 = f2 * eL * eL * _phi2(-sl2 * eL * c2)
    n1, n2 = c1 * abs(c1), c2 * abs(c2)
    q1 = (bt * (n1 * I1 + n2 * cdd * J2) + bp * c1 * (f1 + a23 * f2)) / k
    q2 = (bt * n2 * I2 + bp * a23 * f2 * eL * c2) / k
    return q1, q2


@numba.njit(**_JIT)
def _exact_gravity(eps, eL, lam, k, s1, c1, s2, c2):
    """(G1, G2) of inverse-square gravity, model.md Sec. 2."""
    sd = s1 * c2 - c1 * s2
    cd = c1 * c2 + s1 * s2
    l = lam * k
    lg1 = -1.5 * math.log1p(-2 * l * c1 + l * l)
    lg2 = -1.5 * math.log1p(-2 * l * (c1 + eL * c2) + l * l * (1 + eL * eL + 2 * eL * cd))
    g1, g2, f2 = math.expm1(lg1) / l, math.expm1(lg2) / l, math.exp(lg2)
    return g1 * s1 + eps * g2 * s1 - eps * eL * f2 * sd, eps * eL * (g2 * s2 + f2 * sd)


@numba.njit(inline="always", **_JIT)
def _accel(model, eps, eL, e, st, ct, a1, a2, d1, d2, s1, c1, s2, c2, G1, G2, q1, q2):
    """(alpha1'', alpha2'') from the sin/cos of the angles and the exact-gravity terms
    (G1, G2 used for model 2 only); see the module docstring."""
    k = 1 + e * ct
    es = 2 * e * st
    if model == 3:  # Eq. (5) as printed
        ec = e * ct
        r1 = (es * d1 - (3 + eps * (4 + ec + eL)) * a1 + eps * (1 + eL) * k * a2 + es
              + q1 - q2 / eL)
        r2 = (es * eL * d2 + ((1 + eps) * (4 + ec) + eps * eL) * a1
              - (1 + eps + eps * eL) * k * a2 + eL * es - q1 + (1 + eps) / (eps * eL) * q2)
        return r1 / k, r2 / (eL * k)
    sd = s1 * c2 - c1 * s2
    cd = c1 * c2 + s1 * s2
    if model != 2:
        G1 = 3 * (1 + eps) * s1 * c1  # Eq. (3)
        G2 = 0.0
        if model == 1:  # model.md Sec. 2, tidal
            G1 += eps * eL * (2 * s1 * c2 + c1 * s2)
            G2 = eps * eL * (2 * c1 * s2 + s1 * c2) + 3 * eps * eL * eL * s2 * c2
    R1 = -eps * eL * k * (d2 + 1) * (d2 + 1) * sd - G1 + q1
    R2 = k * (d1 + 1) * (d1 + 1) * sd - (G2 - q2) / (eps * eL)
    det = eL * (1 + eps * sd * sd)
    X1 = (eL * R1 - eps * eL * cd * R2) / det
    X2 = ((1 + eps) * R2 - cd * R1) / det
    return (X1 + es * (d1 + 1)) / k, (X2 + es * (d2 + 1)) / k


@numba.njit(**_JIT)
def _rhs(model, eps, eL, e, lam, st, ct, a1, a2, d1, d2, dragp, lnf):
    """(alpha1'', alpha2'') for one state, any model, with drag."""
    s1, c1 = _sincos(a1)
    s2, c2 = _sincos(a2)
    k = 1 + e * ct
    q1 = 0.0
    q2 = 0.0
    if dragp[0] != 0.0 or dragp[1] != 0.0:
        q1, q2 = _drag_q(eL, k, s1, c1, s2, c2, dragp, lnf)
    G1 = 0.0
    G2 = 0.0
    if model == 2:
        G1, G2 = _exact_gravity(eps, eL, lam, k, s1, c1, s2, c2)
    return _accel(model, eps, eL, e, st, ct, a1, a2, d1, d2, s1, c1, s2, c2, G1, G2, q1, q2)


@numba.njit(**_JIT)
def _step(model, eps, eL, e, lam, y, h, sc, cc, j, A, B, dragp, lnf, K):
    """One RK8 step from y (in place); sc, cc: sin/cos theta at the stage nodes of step j."""
    for s in range(12):
        a1, a2, d1, d2 = y[0], y[1], y[2], y[3]
        for m in range(s):
            w = h * A[s, m]
            a1 += w * K[m, 0]
            a2 += w * K[m, 1]
            d1 += w * K[m, 2]
            d2 += w * K[m, 3]
        dd1, dd2 = _rhs(model, eps, eL, e, lam, sc[j, s], cc[j, s], a1, a2, d1, d2,
                        dragp, lnf)
        K[s, 0], K[s, 1], K[s, 2], K[s, 3] = d1, d2, dd1, dd2
    for s in range(12):
        for i in range(4):
            y[i] += h * B[s] * K[s, i]


@numba.njit(**_JIT)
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


@numba.njit(parallel=True, **_JIT)
def _run(model, P, Y0, orbits, nsteps, every, A, B, C, D, lnf, shadow):
    """Integrate every case of the batch; returns perigee states, history, maxima, flags."""
    n = P.shape[0]
    h = 2 * math.pi / nsteps
    sc, cc = _theta_table(nsteps, C)
    strobe = np.empty((n, orbits + 1, 4))
    nh = orbits * nsteps // every + 1 if every > 0 else 1
    hist = np.empty((n, nh, 4))
    amax = np.zeros((n, 2))
    tumbled = np.zeros(n, dtype=np.bool_)
    growth = np.zeros(n)
    for c in numba.prange(n):
        eps, eL, e, lam = P[c, 0], P[c, 1], P[c, 2], P[c, 3]
        y = Y0[c].copy()
        z = Y0[c].copy()
        z[0] += SHADOW
        K = np.empty((12, 4))
        strobe[c, 0] = y
        hist[c, 0] = y
        ih = 1
        for o in range(orbits):
            for j in range(nsteps):
                p0, p1, q0, q1 = y[0], y[1], y[2], y[3]
                _step(model, eps, eL, e, lam, y, h, sc, cc, j, A, B, D[c], lnf, K)
                if shadow:
                    _step(model, eps, eL, e, lam, z, h, sc, cc, j, A, B, D[c], lnf, K)
                # peaks inside the step: cubic Hermite through the step's ends (docs/engine.md)
                for u in (0.2, 0.4, 0.6, 0.8, 1.0):
                    h00 = (2 * u - 3) * u * u + 1
                    h10 = ((u - 2) * u + 1) * u * h
                    h01 = (3 - 2 * u) * u * u
                    h11 = (u - 1) * u * u * h
                    a1 = abs(h00 * p0 + h10 * q0 + h01 * y[0] + h11 * y[2])
                    a2 = abs(h00 * p1 + h10 * q1 + h01 * y[1] + h11 * y[3])
                    if a1 > amax[c, 0]:
                        amax[c, 0] = a1
                    if a2 > amax[c, 1]:
                        amax[c, 1] = a2
                if every > 0 and (o * nsteps + j + 1) % every == 0:
                    hist[c, ih] = y
                    ih += 1
            strobe[c, o + 1] = y
            if not (math.isfinite(y[0]) and math.isfinite(y[1])):
                for r in range(o + 1, orbits + 1):
                    strobe[c, r] = np.nan
                amax[c, 0] = np.nan
                amax[c, 1] = np.nan
                tumbled[c] = True
                break
        if amax[c, 0] > math.pi / 2 or amax[c, 1] > math.pi / 2:
            tumbled[c] = True
        if shadow:
            growth[c] = max(abs(z[0] - y[0]), abs(z[1] - y[1])) / SHADOW
    return strobe, hist, amax, tumbled, growth


@numba.njit(**_JIT)
def _stage_state(S, Y, K, w, s):
    """S = Y + sum over m < s of w[m] K[m]: the state at RK stage s."""
    for c in range(4):
        for i in range(S.shape[1]):
            S[c, i] = Y[c, i]
    for m in range(s):
        for c in range(4):
            for i in range(S.shape[1]):
                S[c, i] += w[m] * K[m, c, i]


@numba.njit(**_JIT)
def _stage_rates(model, Q, S, K, s, st, ct):
    """K[s] = rates at the stage states S of every case (Q: eps, eps_L, e per case)."""
    for i in range(S.shape[1]):
        s1, c1 = _sincos(S[0, i])
        s2, c2 = _sincos(S[1, i])
        dd1, dd2 = _accel(model, Q[0, i], Q[1, i], Q[2, i], st, ct, S[0, i], S[1, i], S[2, i],
                          S[3, i], s1, c1, s2, c2, 0.0, 0.0, 0.0, 0.0)
        K[s, 0, i] = S[2, i]
        K[s, 1, i] = S[3, i]
        K[s, 2, i] = dd1
        K[s, 3, i] = dd2


@numba.njit(**_JIT)
def _advance(Y, Yp, K, w):
    """Yp = Y, then Y += sum over stages of w[s] K[s]."""
    for c in range(4):
        for i in range(Y.shape[1]):
            Yp[c, i] = Y[c, i]
    for s in range(12):
        for c in range(4):
            for i in range(Y.shape[1]):
                Y[c, i] += w[s] * K[s, c, i]


@numba.njit(**_JIT)
def _peaks(Yp, Y, h, M):
    """M = max(M, |alpha|) on a cubic Hermite interpolant through the step's ends, sampled at
    fifths of the step (docs/engine.md)."""
    for u in (0.2, 0.4, 0.6, 0.8, 1.0):
        h00 = (2 * u - 3) * u * u + 1
        h10 = ((u - 2) * u + 1) * u * h
        h01 = (3 - 2 * u) * u * u
        h11 = (u - 1) * u * u * h
        for c in range(2):
            for i in range(Y.shape[1]):
                a = abs(h00 * Yp[c, i] + h10 * Yp[c + 2, i] + h01 * Y[c, i] + h11 * Y[c + 2, i])
                M[c, i] = max(M[c, i], a)


@numba.njit(**_JIT)
def _simd_chunk(model, P, Y, orbits, nsteps, sc, cc, A, B, strobe, amax):
    """Cases in the inner loops (each loop is its own function, so that LLVM vectorises it):
    no drag, no exact gravity. Y (4, n) is advanced in place; strobe (n, orbits + 1, 4) and
    amax (n, 2) are filled."""
    n = Y.shape[1]
    h = 2 * math.pi / nsteps
    hA = h * A
    hB = h * B
    Q = np.ascontiguousarray(P.T)
    K = np.empty((12, 4, n))
    S = np.empty((4, n))
    Yp = np.empty((4, n))
    M = np.zeros((2, n))
    for o in range(orbits):
        for j in range(nsteps):
            for s in range(12):
                _stage_state(S, Y, K, hA[s], s)
                _stage_rates(model, Q, S, K, s, sc[j, s], cc[j, s])
            _advance(Y, Yp, K, hB)
            _peaks(Yp, Y, h, M)
        for c in range(4):
            for i in range(n):
                strobe[i, o + 1, c] = Y[c, i]
    for c in range(2):
        for i in range(n):
            amax[i, c] = M[c, i]


@numba.njit(parallel=True, **_JIT)
def _run_simd(model, P, Y0, orbits, nsteps, A, B, C, nchunks):
    """Batch without drag on the SIMD kernel, split into nchunks parallel chunks."""
    n = P.shape[0]
    sc, cc = _theta_table(nsteps, C)
    strobe = np.empty((n, orbits + 1, 4))
    amax = np.zeros((n, 2))
    for i in range(n):
        strobe[i, 0] = Y0[i]
    size = (n + nchunks - 1) // nchunks
    for q in numba.prange(nchunks):
        lo = q * size
        hi = min(n, lo + size)
        if lo < hi:
            Y = np.ascontiguousarray(Y0[lo:hi].T)
            _simd_chunk(model, P[lo:hi], Y, orbits, nsteps, sc, cc, A, B, strobe[lo:hi],
                        amax[lo:hi])
    return strobe, amax


def _chunks(n):
    """Number of parallel chunks for n cases: at most BLOCK cases each, a multiple of the
    thread count (the chunks are split evenly over the threads)."""
    t = max(1, numba.get_num_threads())
    return t * max(1, -(-n // (t * BLOCK)))


def _batch_simd(model_id, P, Y0, orbits, nsteps, shadow):
    """(strobe, amax, tumbled, growth) of a drag-free group on the SIMD kernel; the shadow
    trajectories run as extra cases."""
    n = P.shape[0]
    if shadow:
        Z0 = Y0.copy()
        Z0[:, 0] += SHADOW
        P, Y0 = np.vstack([P, P]), np.vstack([Y0, Z0])
    st, amax = _run_simd(model_id, np.ascontiguousarray(P), np.ascontiguousarray(Y0), orbits,
                         nsteps, _A, _B, _C, _chunks(P.shape[0]))
    bad = ~np.all(np.isfinite(st[:n]), axis=(1, 2))
    amax = amax[:n]
    amax[bad] = np.nan
    tumbled = bad | np.any(amax > np.pi / 2, axis=1)
    growth = np.zeros(n)
    if shadow:
        growth = np.max(np.abs(st[n:, -1, :2] - st[:n, -1, :2]), axis=1) / SHADOW
    return st[:n], amax, tumbled, growth


@functools.lru_cache(maxsize=1 << 16)
def _fastest_mode(eps_m: float, eps_L: float, model: str) -> float:
    """Highest linear eigenfrequency at e = 0 [orbital rate n] (cached: maps repeat cases)."""
    A = stiffness(Params(eps_m, eps_L), "tidal" if model == "exact" else model)
    return float(np.sqrt(np.max(np.abs(np.linalg.eigvals(A)))))


def steps_per_orbit(p: Params, model: str) -> int:
    """Fixed RK8 steps per orbit for one case: STEP_PHASE rad of the fastest mode per step.

    The fastest mode comes from the model linearised at e = 0 (the tidal one for ``exact``);
    on an eccentric orbit its true-anomaly rate grows by up to 1/(1 - e). Rounded up to a
    bucket (48, 64, 96, 128, 192, ...) so that a batch runs in few groups.
    """
    w = _fastest_mode(p.eps_m, p.eps_L, model) / max(1 - p.e, 0.05)
    need = 2 * math.pi * w / STEP_PHASE
    n = 48
    while n < need:
        n = n * 4 // 3 if n % 3 == 0 else n * 3 // 2  # 48, 64, 96, 128, 192, 256, ...
    return n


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
        A shadow trajectory 1e-9 rad away separated by more than CHAOS_GROWTH: the perigee
        states are not reproducible to plotting accuracy.
    growth : ndarray, shape (n,)
        That separation growth factor [-].
    steps_per_orbit : ndarray of int, shape (n,)
    """

    states: np.ndarray
    amax: np.ndarray
    tumbled: np.ndarray
    chaotic: np.ndarray
    growth: np.ndarray
    steps_per_orbit: np.ndarray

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


def _drag_arrays(drags, n):
    """Per-case drag coefficients (n, 7) and the density table the cases share."""
    if all(d is None for d in drags):
        return np.zeros((n, 7)), np.zeros(2)
    tables = {d.lnf.tobytes() for d in drags if d is not None}
    if len(tables) != 1:
        raise ValueError("all drag cases of one batch must share one density table "
                         "(same atmosphere and lower-probe perigee altitude)")
    ref = next(d for d in drags if d is not None)
    D = np.array([[0] * 7 if d is None else [d.bt, d.bp, d.a23, d.lam, d.re, d.h0, d.dh]
                  for d in drags], dtype=float)
    return D, np.ascontiguousarray(ref.lnf, dtype=float)


def run_batch(params_list, orbits: int, *, model: str = "note", drags=None, y0=(0, 0, 0, 0),
              history_every: int = 0, shadow: bool = True, nsteps: int | None = None):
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

    Returns
    -------
    BatchResult, history ndarray (n, m, 4)
    """
    check_model(model)
    n = len(params_list)
    if n == 0:
        raise ValueError("a batch needs at least one case")
    if model == "exact" and any(p.lam is None for p in params_list):
        raise ValueError("the 'exact' model needs lam = L1/p in (0, 1/(1+eps_L)); got None")
    P = np.array([[p.eps_m, p.eps_L, p.e, p.lam or 0.0] for p in params_list], dtype=float)
    y0 = np.asarray(y0, dtype=float)
    Y0 = np.array([check_y0(v) for v in np.broadcast_to(y0, (n, 4))])
    D, lnf = _drag_arrays(list(drags) if drags is not None else [None] * n, n)
    if nsteps is not None:
        ns = np.full(n, int(nsteps))
    elif history_every:
        raise ValueError("history_every needs nsteps: one step grid for the whole batch")
    else:
        ns = np.array([steps_per_orbit(p, model) for p in params_list])
    orbits = int(orbits)
    st = np.empty((n, orbits + 1, 4))
    amax, tumbled, growth = np.empty((n, 2)), np.empty(n, dtype=bool), np.empty(n)
    hist = None
    for group in np.unique(ns):
        idx = np.flatnonzero(ns == group)
        if model != "exact" and not history_every and not np.any(D[idx]):
            out = _batch_simd(_MODEL_ID[model], P[idx], Y0[idx], orbits, int(group), shadow)
            st[idx], amax[idx], tumbled[idx], growth[idx] = out
            continue
        out = _run(_MODEL_ID[model], P[idx], Y0[idx], orbits, int(group), int(history_every),
                   _A, _B, _C, D[idx], lnf, bool(shadow))
        st[idx], amax[idx], tumbled[idx], growth[idx] = out[0], out[2], out[3], out[4]
        hist = out[1]  # a history is asked for with one step count (one group) only
    chaotic = growth > CHAOS_GROWTH
    return BatchResult(st, amax, tumbled, chaotic, growth, ns), hist
