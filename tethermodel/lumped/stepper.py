"""The chain's integrator (docs/lumped.md Sec. 4): the trapezoidal rule for second-order
systems (Newmark's average acceleration), implicit, A-stable and time-symmetric, solved by
Newton's method with the chain's block-tridiagonal tangent; and the static equilibrium."""

from __future__ import annotations

import numba
import numpy as np

from ..jit import JIT
from .physics import accelerations, tangent
from .solver import solve

NEWTON_TOL = 1e-10  # [L1], the estimated position error of an accepted step: its last full
# correction d times theta / (1 - theta), theta = d over the correction before (lumped.md
# Sec. 4), or d itself
NEWTON_ITERATIONS = 30
LINE_SEARCH = 8  # halvings of a Newton correction that does not lower the step's residual
MAX_SUBSTEPS = 256  # a step whose Newton iteration fails is retried in up to this many parts


@numba.njit(**JIT)
def _residual_at(t, h, Xt, Xn, Vn, base, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, At, Tt,
                 R):
    """The trapezoidal rule's residual R = -m (x - base - h^2/4 a(x, v)) at a trial
    x_{n+1} = Xt, with v_{n+1} = 2 (x_{n+1} - x_n)/h - v_n written to V and the accelerations
    to At, Tt; returns its sum of squares [m1^2 L1^2]."""
    hh = h * h / 4
    for j in range(mass.size):
        for i in range(3):
            V[j, i] = 2 / h * (Xt[j, i] - Xn[j, i]) - Vn[j, i]
    accelerations(t + h, Xt, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, At, Tt)
    norm = 0.0
    for j in range(mass.size):
        for i in range(3):
            R[j, i] = -mass[j] * (Xt[j, i] - base[j, i] - hh * At[j, i])
            norm += R[j, i] * R[j, i]
    return norm


@numba.njit(**JIT)
def _step(t, h, X, V, A, T, mass, rest, ks, cs, cdt, cdp, orbit, lnf, W):
    """One step of the trapezoidal rule (Newmark beta = 1/4, gamma = 1/2) from time t [tau]
    over h [tau]: Newton's method on x_{n+1} with v_{n+1} = 2 (x_{n+1} - x_n)/h - v_n and
    the matrix M - h^2/4 dF/dx - h/2 dF/dv (lumped.md Sec. 4), each correction halved until
    it lowers the residual (a line search, at most LINE_SEARCH halvings). X, V, A, T advance
    in place when it converges; returns the Newton iterations it took (0: it did not
    converge). It converges when the last full correction d, or the error left after it as
    the contraction theta (d over the full correction before) estimates it, d theta /
    (1 - theta), is below NEWTON_TOL. W: work arrays (7, nb, 3, 3)."""
    nb = mass.size
    Kd, Ko, Cd, Co = W[0], W[1], W[2], W[3]
    R, dX, Xn = W[4, :, 0], W[4, :, 1], W[4, :, 2]
    Vn, base, Xt = W[5, :, 0], W[5, :, 1], W[5, :, 2]
    At, Tt, Xp = W[6, :, 0], W[6, :, 1, 0], W[6, :, 2]
    Xn[:] = X
    Vn[:] = V
    hh = h * h / 4
    for j in range(nb):
        for i in range(3):
            base[j, i] = X[j, i] + h * V[j, i] + hh * A[j, i]
            Xt[j, i] = X[j, i] + h * V[j, i] + 2 * hh * A[j, i]  # predictor
    norm = _residual_at(t, h, Xt, Xn, Vn, base, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf,
                        At, Tt, R)
    last = np.inf  # the previous full correction [L1]
    for it in range(1, NEWTON_ITERATIONS + 1):
        tangent(t + h, Xt, V, mass, rest, ks, cs, orbit, Kd, Ko, Cd, Co)
        for j in range(nb):
            for a in range(3):
                for b in range(3):
                    Kd[j, a, b] = ((mass[j] if a == b else 0.0) - hh * Kd[j, a, b]
                                   - h / 2 * Cd[j, a, b])
                    Ko[j, a, b] = -hh * Ko[j, a, b] - h / 2 * Co[j, a, b]
        solve(Kd, Ko, R, dX)
        d = np.max(np.abs(dX))
        Xp[:] = Xt
        lam = 1.0
        for _ in range(LINE_SEARCH + 1):
            for j in range(nb):
                for i in range(3):
                    Xt[j, i] = Xp[j, i] + lam * dX[j, i]
            trial = _residual_at(t, h, Xt, Xn, Vn, base, V, mass, rest, ks, cs, cdt, cdp,
                                 orbit, lnf, At, Tt, R)
            if trial < norm or not lam * d >= NEWTON_TOL:
                break
            lam /= 2
        norm = trial
        if not np.isfinite(norm):
            break
        if lam == 1.0:
            theta = d / last
            if d < NEWTON_TOL or (0 < theta < 1 and d * theta / (1 - theta) < NEWTON_TOL):
                X[:] = Xt
                A[:] = At
                T[:] = Tt
                return it
        last = d if lam == 1.0 else np.inf
    X[:] = Xn
    V[:] = Vn
    return 0


@numba.njit(**JIT)
def run_steps(X0, V0, A0, T0, n0, h, nsteps, stride, mass, rest, ks, cs, cdt, cdp, orbit,
              lnf):
    """The trapezoidal rule over steps n0 .. n0 + nsteps - 1 of h [tau] (step n from
    t = n h), from positions X0, velocities V0 with their accelerations A0 and tensions T0
    (those of :func:`accelerations` at the start, or a previous part's last ones: a run
    in parts is the run in one, bit for bit); a step whose Newton iteration does not
    converge (a segment going slack or taut inside it) is retried as 2, 4, ... 256
    substeps. Returns (X, V, T every ``stride`` steps from the start, status: 0 ok, 1
    failed at the last output, the first time [tau] a segment was slack or -1, counts:
    Newton iterations and retried steps, the accelerations at the end)."""
    nb = mass.size
    nout = nsteps // stride + 1
    Xs = np.empty((nout, nb, 3))
    Vs = np.empty((nout, nb, 3))
    Ts = np.empty((nout, nb))
    X, V, A, T = X0.copy(), V0.copy(), A0.copy(), T0.copy()
    W = np.empty((7, nb, 3, 3))
    Xs[0], Vs[0], Ts[0] = X, V, T
    X1, V1, A1, T1 = X.copy(), V.copy(), A.copy(), T.copy()
    slack_t = -1.0
    counts = np.zeros(2, dtype=np.int64)
    for n in range(nsteps):
        t = (n0 + n) * h
        sub = 1
        X1[:], V1[:], A1[:], T1[:] = X, V, A, T
        while True:
            ok = True
            for k in range(sub):
                its = _step(t + k * h / sub, h / sub, X, V, A, T, mass, rest, ks, cs, cdt,
                            cdp, orbit, lnf, W)
                counts[0] += its
                if not its:
                    ok = False
                    break
                if slack_t < 0 and np.min(T) <= 0:
                    slack_t = t + (k + 1) * h / sub
            if ok:
                break
            X[:], V[:], A[:], T[:] = X1, V1, A1, T1
            counts[1] += 1
            sub *= 2
            if sub > MAX_SUBSTEPS:
                i = n // stride + 1
                return Xs[:i], Vs[:i], Ts[:i], 1, slack_t, counts, A
        if (n + 1) % stride == 0:
            i = (n + 1) // stride
            Xs[i], Vs[i], Ts[i] = X, V, T
    return Xs, Vs, Ts, 0, slack_t, counts, A


@numba.njit(**JIT)
def statics(X, mass, rest, ks, cs, cdt, cdp, orbit, lnf, iterations):
    """Static equilibrium in the rotating frame of a circular orbit (V = 0: the drag of the
    frame's own wind) by Newton's method on the force balance with the tangent of tangent,
    halving a step that does not lower the residual. Returns (X, largest residual force)."""
    nb = mass.size
    V = np.zeros((nb, 3))
    A = np.empty((nb, 3))
    T = np.empty(nb)
    B = np.empty((4, nb, 3, 3))  # the tangent's blocks
    R = np.empty((nb, 3))
    dX = np.empty((nb, 3))
    res = _residual(X, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, A, T, R)
    for _ in range(iterations):
        if res < 1e-15:
            break
        tangent(0.0, X, V, mass, rest, ks, cs, orbit, B[0], B[1], B[2], B[3])
        solve(B[0], B[1], R, dX)  # K dX = -F
        step = 1.0
        Y = X + dX
        r = _residual(Y, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, A, T, R)
        while r >= res and step > 1e-12:
            step /= 2
            Y = X + step * dX
            r = _residual(Y, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, A, T, R)
        X, res = Y, r
    return X, res


@numba.njit(**JIT)
def _residual(X, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, A, T, R):
    """R = -m A, the negative net force on every body at rest [m1 L1/tau^2]; returns its
    largest component."""
    accelerations(0.0, X, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, A, T)
    for j in range(mass.size):
        for i in range(3):
            R[j, i] = -mass[j] * A[j, i]
    return np.max(np.abs(R))
