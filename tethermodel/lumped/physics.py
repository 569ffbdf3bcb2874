"""The chain's physics, compiled: Kepler's anomaly and the rotating frame, gravity, the
segments' tension, drag in a (rotating) wind, and the forces' block-tridiagonal tangent
(docs/lumped.md Sec. 1-4). Everything dimensionless (:mod:`tethermodel.lumped.discretise`)."""

from __future__ import annotations

import math

import numba
import numpy as np

from ..jit import JIT, density, table_row
from .discretise import (
    O_COS_I,
    O_DRAG,
    O_E,
    O_EARTH_RATE,
    O_LAM,
    O_MEAN_MOTION,
    O_R_EARTH,
    O_ROTATING,
    O_SIN_I,
    O_TABLE_IDH,
    O_TABLE_START,
)

DRAG_POINTS = 2  # Gauss-Legendre points per segment for the tether's drag (lumped.md Sec. 3)
_GX, _GW = np.polynomial.legendre.leggauss(DRAG_POINTS)
_GAUSS_X, _GAUSS_W = tuple((_GX + 1) / 2), tuple(_GW / 2)  # on [0, 1]


@numba.njit(**JIT)
def anomaly(t, e, nbar):
    """True anomaly [rad] at time t [tau] from perigee: Kepler's equation by Newton."""
    M = nbar * t
    k = math.floor((M + math.pi) / (2 * math.pi))
    M -= 2 * math.pi * k
    E = M + e * math.sin(M)
    for _ in range(50):
        dE = (E - e * math.sin(E) - M) / (1 - e * math.cos(E))
        E -= dE
        if abs(dE) < 1e-15:
            break
    th = 2 * math.atan2(math.sqrt(1 + e) * math.sin(E / 2), math.sqrt(1 - e) * math.cos(E / 2))
    return th + 2 * math.pi * k


@numba.njit(**JIT)
def frame(t, orbit):
    """theta, theta-dot, theta-ddot [1/tau, 1/tau^2] and the orbiter radius R0 [L1]:
    theta-dot = k^2 sqrt(mu/p^3), d/dt k^2 = -2 e sin(theta) k^3 (lumped.md Sec. 1)."""
    e, lam = orbit[O_E], orbit[O_LAM]
    th = anomaly(t, e, orbit[O_MEAN_MOTION])
    k = 1 + e * math.cos(th)
    return th, k * k, -2 * e * math.sin(th) * k**3, 1 / (lam * k)


@numba.njit(**JIT)
def accelerations(t, X, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, A, T):
    """Accelerations A [L1/tau^2] of every body and segment tensions T [m1 L1/tau^2] at
    time t [tau], positions X [L1] and velocities V [L1/tau] in the rotating frame
    (lumped.md Sec. 1-3). Returns theta."""
    th, w, wd, R0 = frame(t, orbit)
    nb = mass.size
    mu = 1 / orbit[O_LAM] ** 3  # mu in L1^3 / tau^2 (mu / p^3 = 1)
    g0 = mu / R0**3
    for j in range(nb):  # gravity difference and frame terms (lumped.md Sec. 1)
        x, y, z = X[j, 0], X[j, 1], X[j, 2]
        q = (2 * R0 * x + x * x + y * y + z * z) / (R0 * R0)
        fm1 = math.expm1(-1.5 * math.log1p(q))  # (R0 / |r|)^3 - 1, without cancellation
        f = 1 + fm1
        A[j, 0] = -g0 * (x * f + R0 * fm1) + w * w * x + 2 * w * V[j, 1] + wd * y
        A[j, 1] = -g0 * y * f + w * w * y - 2 * w * V[j, 0] - wd * x
        A[j, 2] = -g0 * z * f
    F = np.zeros((nb, 3))  # forces of segments and drag [m1 L1/tau^2]
    for j in range(nb):  # segments: tension only, no compression (lumped.md Sec. 2)
        ax = ay = az = 0.0
        bx, by, bz = V[j, 0], V[j, 1], V[j, 2]
        if j > 0:
            ax, ay, az = X[j - 1, 0], X[j - 1, 1], X[j - 1, 2]
            bx, by, bz = V[j, 0] - V[j - 1, 0], V[j, 1] - V[j - 1, 1], V[j, 2] - V[j - 1, 2]
        dx, dy, dz = X[j, 0] - ax, X[j, 1] - ay, X[j, 2] - az
        ln = math.sqrt(dx * dx + dy * dy + dz * dz)
        ux, uy, uz = dx / ln, dy / ln, dz / ln
        tn = 0.0
        if ln > rest[j]:
            tn = max(ks[j] * (ln - rest[j]) + cs[j] * (ux * bx + uy * by + uz * bz), 0.0)
        T[j] = tn
        F[j, 0] -= tn * ux
        F[j, 1] -= tn * uy
        F[j, 2] -= tn * uz
        if j > 0:
            F[j - 1, 0] += tn * ux
            F[j - 1, 1] += tn * uy
            F[j - 1, 2] += tn * uz
    if orbit[O_DRAG] > 0:
        _drag(th, w, R0, X, V, rest, cdt, cdp, orbit, lnf, F)
    for j in range(nb):
        for i in range(3):
            A[j, i] += F[j, i] / mass[j]
    return th


@numba.njit(**JIT)
def _wind(sth, cth, w, R0, x, y, z, vx, vy, vz, orbit):
    """Relative wind [L1/tau]: the body's inertial velocity minus the air's, in the rotating
    frame (lumped.md Sec. 3, closed-forms.md Sec. 5); sth, cth: sin and cos of the true anomaly."""
    e, lam = orbit[O_E], orbit[O_LAM]
    rdot = e * sth / lam  # sqrt(mu/p) e sin(theta) in L1/tau
    wx = rdot + vx - w * y
    wy = R0 * w + vy + w * x
    wz = vz
    if orbit[O_ROTATING] > 0:  # air rotating with the Earth: omega_E Z x r,
        # Z = (s_i sin u, s_i cos u, c_i)
        we, si, ci = orbit[O_EARTH_RATE], orbit[O_SIN_I], orbit[O_COS_I]
        Zx, Zy, Zz = si * sth, si * cth, ci
        rx = R0 + x
        wx -= we * (Zy * z - Zz * y)
        wy -= we * (Zz * rx - Zx * z)
        wz -= we * (Zx * y - Zy * rx)
    return wx, wy, wz


@numba.njit(**JIT)
def density_at(R0, x, y, z, orbit, lnf):
    """Density over the reference density [-] at a point [L1] of the rotating frame."""
    h = math.sqrt((R0 + x) ** 2 + y * y + z * z) - orbit[O_R_EARTH]
    xt = (h - orbit[O_TABLE_START]) * orbit[O_TABLE_IDH]
    i = table_row(xt, lnf.size)
    return density(xt, lnf[i], lnf[i + 1], orbit[O_TABLE_IDH], lnf.size)[0]


@numba.njit(**JIT)
def _drag(th, w, R0, X, V, rest, cdt, cdp, orbit, lnf, F):
    """Adds drag forces [m1 L1/tau^2] to F (lumped.md Sec. 3). On every segment the
    cross-flow load -cd f |w_n| w_n per unit length, with f and w taken where they are along
    the segment (position and velocity linear between its ends), integrated by Gauss-Legendre
    quadrature against the linear shape functions of its two ends (the consistent load; the
    orbiter's share is its own); on the probes -cd f |w| w."""
    nb = X.shape[0]
    sth, cth = math.sin(th), math.cos(th)
    for j in range(nb):
        ax = ay = az = avx = avy = avz = 0.0
        if j > 0:
            ax, ay, az = X[j - 1, 0], X[j - 1, 1], X[j - 1, 2]
            avx, avy, avz = V[j - 1, 0], V[j - 1, 1], V[j - 1, 2]
        if cdt[j] > 0:
            dx, dy, dz = X[j, 0] - ax, X[j, 1] - ay, X[j, 2] - az
            ln = math.sqrt(dx * dx + dy * dy + dz * dz)
            ux, uy, uz = dx / ln, dy / ln, dz / ln
            for g in range(len(_GAUSS_X)):
                s = _GAUSS_X[g]  # from the upper end (0) to the lower (1)
                mx, my, mz = ax + s * dx, ay + s * dy, az + s * dz
                f = density_at(R0, mx, my, mz, orbit, lnf)
                if f <= 0:
                    continue
                wx, wy, wz = _wind(sth, cth, w, R0, mx, my, mz, avx + s * (V[j, 0] - avx),
                                   avy + s * (V[j, 1] - avy), avz + s * (V[j, 2] - avz),
                                   orbit)
                wu = wx * ux + wy * uy + wz * uz
                nx, ny, nz = wx - wu * ux, wy - wu * uy, wz - wu * uz
                c = -cdt[j] * f * ln * _GAUSS_W[g] * math.sqrt(nx * nx + ny * ny + nz * nz)
                F[j, 0] += s * c * nx
                F[j, 1] += s * c * ny
                F[j, 2] += s * c * nz
                if j > 0:
                    F[j - 1, 0] += (1 - s) * c * nx
                    F[j - 1, 1] += (1 - s) * c * ny
                    F[j - 1, 2] += (1 - s) * c * nz
        if cdp[j] > 0:
            x, y, z = X[j, 0], X[j, 1], X[j, 2]
            fp = density_at(R0, x, y, z, orbit, lnf)
            wx, wy, wz = _wind(sth, cth, w, R0, x, y, z, V[j, 0], V[j, 1], V[j, 2], orbit)
            c = -cdp[j] * fp * math.sqrt(wx * wx + wy * wy + wz * wz)
            F[j, 0] += c * wx
            F[j, 1] += c * wy
            F[j, 2] += c * wz


@numba.njit(**JIT)
def tangent(t, X, V, mass, rest, ks, cs, orbit, Kd, Ko, Cd, Co):
    """Block-tridiagonal derivatives of the forces m A: Kd[j] = d F_j / d X_j, Ko[j] =
    d F_j / d X_{j-1} (= d F_{j-1} / d X_j: a segment's force depends on X_j - X_{j-1} and
    its rate), Cd, Co the same for the velocities (lumped.md Sec. 4). Gravity, frame,
    elastic and dashpot terms exact (the dashpot's rate turning with the segment
    included); drag left out (a simplified Newton: its share of the Newton matrix is about
    1e-4 at the default resolution)."""
    th, w, wd, R0 = frame(t, orbit)
    nb = mass.size
    g0 = 1 / (orbit[O_LAM] ** 3 * R0**3)
    for j in range(nb):
        x, y, z = X[j, 0], X[j, 1], X[j, 2]
        r2 = (R0 + x) ** 2 + y * y + z * z
        r = math.sqrt(r2)
        gr = g0 * (R0 / r) ** 3
        u = ((R0 + x) / r, y / r, z / r)
        m = mass[j]
        for a in range(3):
            for b in range(3):
                Kd[j, a, b] = m * gr * (3 * u[a] * u[b] - (1.0 if a == b else 0.0))
                Cd[j, a, b] = 0.0
                Ko[j, a, b] = 0.0
                Co[j, a, b] = 0.0
        Kd[j, 0, 0] += m * w * w
        Kd[j, 1, 1] += m * w * w
        Kd[j, 0, 1] += m * wd
        Kd[j, 1, 0] -= m * wd
        Cd[j, 0, 1] += 2 * m * w
        Cd[j, 1, 0] -= 2 * m * w
    for j in range(nb):
        ax = ay = az = 0.0
        bx, by, bz = V[j, 0], V[j, 1], V[j, 2]
        if j > 0:
            ax, ay, az = X[j - 1, 0], X[j - 1, 1], X[j - 1, 2]
            bx, by, bz = V[j, 0] - V[j - 1, 0], V[j, 1] - V[j - 1, 1], V[j, 2] - V[j - 1, 2]
        d = (X[j, 0] - ax, X[j, 1] - ay, X[j, 2] - az)
        ln = math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
        if ln <= rest[j]:
            continue
        u = (d[0] / ln, d[1] / ln, d[2] / ln)
        ub = u[0] * bx + u[1] * by + u[2] * bz
        tn = ks[j] * (ln - rest[j]) + cs[j] * ub
        if tn <= 0:  # clipped to zero: no force, no derivative
            continue
        turn = (cs[j] * (bx - ub * u[0]) / ln, cs[j] * (by - ub * u[1]) / ln,
                cs[j] * (bz - ub * u[2]) / ln)  # the dashpot's rate turning with u
        for a in range(3):
            for b in range(3):
                uu = u[a] * u[b]
                k = ks[j] * uu + u[a] * turn[b] + tn / ln * ((1.0 if a == b else 0.0) - uu)
                c = cs[j] * uu
                Kd[j, a, b] -= k
                Cd[j, a, b] -= c
                Ko[j, a, b] = k
                Co[j, a, b] = c
                if j > 0:
                    Kd[j - 1, a, b] -= k
                    Cd[j - 1, a, b] -= c
    return th
