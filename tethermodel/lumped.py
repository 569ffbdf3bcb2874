"""A lumped-mass tether in 3-D: mass, elasticity, slack, drag and rotating air (docs/lumped.md).

The Note's idealisations released (issue 17): each link is split into ``beads`` point masses
joined by elastic segments that carry no compression; the orbiter follows its Kepler orbit;
every body feels exact inverse-square gravity, and (optionally) drag from the same atmosphere
tables as the rigid models, in a wind that may include the air rotating with the Earth.

Inside, everything is dimensionless (docs/lumped.md Sec. 1): lengths in L1, time in
tau = sqrt(p^3 / mu), masses in m1, in the orbiter's rotating frame (x radial up, y
along-track, z along the orbit normal). :func:`simulate` converts to SI at the edge.

Integrator (docs/lumped.md Sec. 4): the trapezoidal rule for second-order systems
(Newmark's average acceleration), implicit, A-stable and time-symmetric, solved by Newton's
method with the block-tridiagonal tangent of the chain (3 x 3 blocks, one per body). The
segments' axial modes are 10^3-10^5 times faster than the orbit; an explicit method would be
held to their period, this one steps at a fixed fraction of the orbit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numba
import numpy as np

from .engine import _JIT, _density, _table_row
from .mission import MU_EARTH, Mission
from .params import R_EARTH, check_range, check_type, check_y0
from .simulate import IntegrationError

OMEGA_EARTH = 7.2921159e-5  # [rad/s], the Earth's sidereal rotation rate (closed-forms.md Sec. 5)
BEADS = 10  # default interior beads per link
# default ratio of link 1's top segment to its bottom one (link j: GRADING^(L_j/L1)):
# segments shrink geometrically toward each probe, where the air is densest and the tether
# bends (lumped.md Sec. 2)
GRADING = 8.0
MAX_GRADING = 1000.0
MAX_BEADS = 100
STEPS_PER_ORBIT = 2000  # default time steps per orbit (docs/lumped.md Sec. 4: error order 2)
POINTS_PER_ORBIT = 200  # default output points per orbit
NEWTON_TOL = 1e-10  # [L1], the last position correction of a converged step (the one after
# it, measured: below 1e-13; Newton converges quadratically there)
NEWTON_ITERATIONS = 30
LINE_SEARCH = 8  # halvings of a Newton correction that does not lower the step's residual
# drag_inertia_ratio above which a chain is refused (lumped.md Sec. 4). Measured over half
# an orbit, the default mission with lighter tethers: 5 Newton solves a step at 2.4e-4
# (970 kg/m^3), 10 at 0.0024, 20 and 444 retried steps at 0.0079, 102 and 2694 at 0.24;
# from about 80 it fails. The lower probe at 90 km gives 0.013 and fails.
DRAG_INERTIA_LIMIT = 0.01
MAX_SUBSTEPS = 256  # a step whose Newton iteration fails is retried in up to this many parts
STATIC_TOL = 1e-9  # largest residual force of a static equilibrium / its top tension ...
ROUNDING_MARGIN = 16  # ... or this many times its rounding floor, if larger (steady_state)
MAX_STEPS = 50_000_000  # steps of one run at most (a few minutes)
MAX_OUTPUT_VALUES = 50_000_000  # stored floats of one run at most (400 MB)
STARTS = ("rest", "rigid", "steady")
DRAG_POINTS = 2  # Gauss-Legendre points per segment for the tether's drag (lumped.md Sec. 3)
_GX, _GW = np.polynomial.legendre.leggauss(DRAG_POINTS)
_GAUSS_X, _GAUSS_W = tuple((_GX + 1) / 2), tuple(_GW / 2)  # on [0, 1]


class ChainRefused(ValueError):
    """A chain the lumped model's integrator cannot handle, refused before it starts
    (:func:`drag_inertia_ratio`)."""


@dataclass(frozen=True, eq=False)
class Chain:
    """A discretised tether: bodies 0..nb-1 from the top, segment j joins body j - 1 (the
    orbiter for j = 0) to body j. Dimensionless (module docstring).

    Attributes
    ----------
    mass : ndarray (nb,)
        Body masses [m1]: probes plus half of each adjoining segment's tether.
    rest : ndarray (nb,)
        Unstretched segment lengths [L1].
    stiffness, damping : ndarray (nb,)
        Segment EA / rest [m1 / tau^2] and Kelvin-Voigt eta A / rest [m1 / tau].
    cd_tether : ndarray (nb,)
        Segment drag coefficient C_Dt d rho_ref L1^2 / (2 m1) [-] (0: no drag).
    cd_probe : ndarray (nb,)
        Body drag coefficient C_Dp A rho_ref L1 / (2 m1) [-], non-zero at the probes only.
    probes : tuple of int
        Body indices of the probes, from the top.
    orbit : ndarray (11,)
        e, mean motion [1/tau], lam = L1/p, R_E/L1, Earth rate [1/tau], sin i, cos i,
        rotating air (0/1), drag (0/1), density table start [L1], 1 / table step [1/L1].
    lnf : ndarray
        ln(rho / rho_ref) on the table (:meth:`tethermodel.Mission.drag`).
    length_unit, time_unit, mass_unit : float
        L1 [m], tau [s], m1 [kg].
    """

    mass: np.ndarray
    rest: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    cd_tether: np.ndarray
    cd_probe: np.ndarray
    probes: tuple
    orbit: np.ndarray
    lnf: np.ndarray
    length_unit: float
    time_unit: float
    mass_unit: float

    @property
    def bodies(self) -> int:
        """Number of bodies (beads and probes) [-]."""
        return self.mass.size

    @property
    def force_unit(self) -> float:
        """m1 L1 / tau^2 [N]."""
        return self.mass_unit * self.length_unit / self.time_unit**2

    def links(self) -> list[slice]:
        """Segment indices of each link (link j ends at probe j)."""
        starts = (0, *(q + 1 for q in self.probes[:-1]))
        return [slice(s, q + 1) for s, q in zip(starts, self.probes, strict=True)]


def build(lengths, masses, areas, *, beads: int = BEADS, grading: float = GRADING,
          diameter: float = 1e-3,
          tether_density: float = 970.0, youngs_modulus: float = 110e9,
          damping_ratio: float = 0.0, perigee_radius: float = R_EARTH + 230e3, e: float = 0.0,
          inclination: float = 0.0, rotating_air: bool = False, drag=None,
          rho_ref: float = 0.0, cd_tether: float = 2.2, cd_probe: float = 2.2) -> Chain:
    """A chain of links hanging from the orbiter (SI in, dimensionless out).

    Parameters
    ----------
    lengths, masses, areas : sequences of float
        Per link from the top: unstretched length [m], the probe at its lower end [kg] and
        its frontal area [m^2].
    beads : int
        Interior beads per link, in [1, MAX_BEADS].
    grading : float
        Link 1's top segment over its bottom one [-], in [1, MAX_GRADING] (1: equal
        segments); link j's ratio is grading^(L_j / L1) (lumped.md Sec. 2).
    diameter, tether_density, youngs_modulus : float
        [m], [kg/m^3], [Pa].
    damping_ratio : float
        Kelvin-Voigt damping as the ratio of the bounce of all probes on link 1 [-]
        (docs/lumped.md Sec. 2).
    perigee_radius : float
        Orbiter perigee radius [m].
    e, inclination : float
        Orbit eccentricity [-] and inclination [rad].
    rotating_air : bool
        The air co-rotates with the Earth (closed-forms.md Sec. 5).
    drag : tethermodel.drag.Drag or None
        Density table (from :meth:`Mission.drag`); None: no drag.
    rho_ref : float
        The density the table is relative to [kg/m^3].
    cd_tether, cd_probe : float
        Drag coefficients [-].
    """
    beads = _check_beads(beads)
    grading = check_range("grading", grading, 1.0, MAX_GRADING, lo_open=False, hi_open=False)
    L1 = float(lengths[0])
    p = perigee_radius * (1 + e)
    tau = math.sqrt(p**3 / MU_EARTH)
    m1 = float(masses[0])
    area = math.pi * diameter**2 / 4
    lam_t = tether_density * area  # [kg/m]
    rest, mass, cdt, cdp, probes = [], [], [], [], []
    for L, m_probe in zip(lengths, masses, strict=True):
        # geometric segments, top over bottom = grading^(L / L1): the same shrink per metre
        # in every link (the air's e-folding is per metre)
        shape = grading ** (-L / L1 * np.arange(beads + 1) / beads)
        for seg in L * shape / shape.sum():
            rest.append(seg)
            mass.append(lam_t * seg / 2)  # this body's share of the segment above it
            if len(mass) > 1:
                mass[-2] += lam_t * seg / 2  # ... and the body above's share
            cdt.append(cd_tether * diameter * L1**2 / (2 * m1))
            cdp.append(0.0)
        mass[-1] += m_probe
        probes.append(len(mass) - 1)
    for q, a in zip(probes, areas, strict=True):
        cdp[q] = cd_probe * a * L1 / (2 * m1)
    rest_si = np.array(rest)
    ea = youngs_modulus * area
    wb = math.sqrt(ea / (lengths[0] * sum(masses)))  # bounce on link 1 [rad/s]
    eta_a = 2 * damping_ratio * ea / wb  # eta A [N s]
    if drag is None:
        rho_ref, h0, idh, lnf, on = 0.0, 0.0, 0.0, np.zeros(2), 0.0
    else:
        # a writable copy: numba compiles read-only arrays separately
        h0, idh, lnf, on = drag.h0, 1 / drag.dh, np.array(drag.lnf, dtype=float), 1.0
    nbar = (1 - e * e) ** 1.5
    orbit = np.array([e, nbar, L1 / p, R_EARTH / L1, OMEGA_EARTH * tau,
                      math.sin(inclination), math.cos(inclination), float(rotating_air), on,
                      h0, idh])
    return Chain(mass=np.array(mass) / m1, rest=rest_si / L1,
                 stiffness=ea / rest_si * tau**2 / m1, damping=eta_a / rest_si * tau / m1,
                 cd_tether=np.array(cdt) * rho_ref, cd_probe=np.array(cdp) * rho_ref,
                 probes=tuple(probes), orbit=orbit, lnf=lnf, length_unit=L1, time_unit=tau,
                 mass_unit=m1)


def chain(mission: Mission, beads: int = BEADS, *, grading: float = GRADING, drag: bool = True,
          rotating_air: bool = False) -> Chain:
    """The lumped chain of a mission (its two links, probes, tether and air)."""
    check_type("mission", mission, Mission)
    return build((mission.L1, mission.L2), (mission.m1, mission.m1 * mission.eps_m),
                 (mission.area1, mission.area1 * mission.eps_m ** (2 / 3)), beads=beads,
                 grading=grading,
                 diameter=mission.tether_diameter, tether_density=mission.tether_density,
                 youngs_modulus=mission.youngs_modulus, damping_ratio=mission.damping_ratio,
                 perigee_radius=R_EARTH + mission.perigee_altitude, e=mission.e,
                 inclination=mission.inclination, rotating_air=rotating_air,
                 drag=mission.drag() if drag else None,
                 rho_ref=float(mission.atmosphere.density(mission.probe_perigee_altitude)),
                 cd_tether=mission.cd_tether,
                 cd_probe=mission.cd_probe)


def _check_beads(beads) -> int:
    n = int(check_range("beads", beads, 1, MAX_BEADS, lo_open=False, hi_open=False))
    if n != beads:
        raise ValueError(f"beads must be an integer in [1, {MAX_BEADS}], got {beads!r}")
    return n


# ---------------------------------------------------------------- kernels (dimensionless)

@numba.njit(**_JIT)
def _anomaly(t, e, nbar):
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


@numba.njit(**_JIT)
def _frame(t, orbit):
    """theta, theta-dot, theta-ddot [1/tau, 1/tau^2] and the orbiter radius R0 [L1]:
    theta-dot = k^2 sqrt(mu/p^3), d/dt k^2 = -2 e sin(theta) k^3 (lumped.md Sec. 1)."""
    e, lam = orbit[0], orbit[2]
    th = _anomaly(t, e, orbit[1])
    k = 1 + e * math.cos(th)
    return th, k * k, -2 * e * math.sin(th) * k**3, 1 / (lam * k)


@numba.njit(**_JIT)
def _accelerations(t, X, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, A, T):
    """Accelerations A [L1/tau^2] of every body and segment tensions T [m1 L1/tau^2] at
    time t [tau], positions X [L1] and velocities V [L1/tau] in the rotating frame
    (lumped.md Sec. 1-3). Returns theta."""
    th, w, wd, R0 = _frame(t, orbit)
    nb = mass.size
    mu = 1 / orbit[2] ** 3  # mu in L1^3 / tau^2 (mu / p^3 = 1)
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
    if orbit[8] > 0:
        _drag(th, w, R0, X, V, rest, cdt, cdp, orbit, lnf, F)
    for j in range(nb):
        for i in range(3):
            A[j, i] += F[j, i] / mass[j]
    return th


@numba.njit(**_JIT)
def _wind(sth, cth, w, R0, x, y, z, vx, vy, vz, orbit):
    """Relative wind [L1/tau]: the body's inertial velocity minus the air's, in the rotating
    frame (lumped.md Sec. 3, closed-forms.md Sec. 5); sth, cth: sin and cos of the true anomaly."""
    e, lam = orbit[0], orbit[2]
    rdot = e * sth / lam  # sqrt(mu/p) e sin(theta) in L1/tau
    wx = rdot + vx - w * y
    wy = R0 * w + vy + w * x
    wz = vz
    if orbit[7] > 0:  # air rotating with the Earth: omega_E Z x r, Z = (s_i sin u, s_i cos u, c_i)
        we, si, ci = orbit[4], orbit[5], orbit[6]
        Zx, Zy, Zz = si * sth, si * cth, ci
        rx = R0 + x
        wx -= we * (Zy * z - Zz * y)
        wy -= we * (Zz * rx - Zx * z)
        wz -= we * (Zx * y - Zy * rx)
    return wx, wy, wz


@numba.njit(**_JIT)
def _rho(R0, x, y, z, orbit, lnf):
    """Density over the reference density [-] at a point [L1] of the rotating frame."""
    h = math.sqrt((R0 + x) ** 2 + y * y + z * z) - orbit[3]
    xt = (h - orbit[9]) * orbit[10]
    i = _table_row(xt, lnf.size)
    return _density(xt, lnf[i], lnf[i + 1], orbit[10], lnf.size)[0]


@numba.njit(**_JIT)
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
                f = _rho(R0, mx, my, mz, orbit, lnf)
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
            fp = _rho(R0, x, y, z, orbit, lnf)
            wx, wy, wz = _wind(sth, cth, w, R0, x, y, z, V[j, 0], V[j, 1], V[j, 2], orbit)
            c = -cdp[j] * fp * math.sqrt(wx * wx + wy * wy + wz * wz)
            F[j, 0] += c * wx
            F[j, 1] += c * wy
            F[j, 2] += c * wz


@numba.njit(**_JIT)
def _tangent(t, X, V, mass, rest, ks, cs, orbit, Kd, Ko, Cd, Co):
    """Block-tridiagonal derivatives of the forces m A: Kd[j] = d F_j / d X_j, Ko[j] =
    d F_j / d X_{j-1} (= d F_{j-1} / d X_j: a segment's force depends on X_j - X_{j-1} and
    its rate), Cd, Co the same for the velocities (lumped.md Sec. 4). Gravity, frame,
    elastic and dashpot terms exact (the dashpot's rate turning with the segment
    included); drag left out (a simplified Newton: its share of the Newton matrix is about
    1e-4 at the default resolution)."""
    th, w, wd, R0 = _frame(t, orbit)
    nb = mass.size
    g0 = 1 / (orbit[2] ** 3 * R0**3)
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


@numba.njit(**_JIT)
def _inv3(M, out):
    """out = M^-1 for a 3 x 3 matrix (cofactors)."""
    a, b, c = M[0, 0], M[0, 1], M[0, 2]
    d, e, f = M[1, 0], M[1, 1], M[1, 2]
    g, h, i = M[2, 0], M[2, 1], M[2, 2]
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    r = 1 / (a * A + b * B + c * C)
    out[0, 0], out[0, 1], out[0, 2] = A * r, (c * h - b * i) * r, (b * f - c * e) * r
    out[1, 0], out[1, 1], out[1, 2] = B * r, (a * i - c * g) * r, (c * d - a * f) * r
    out[2, 0], out[2, 1], out[2, 2] = C * r, (b * g - a * h) * r, (a * e - b * d) * r


@numba.njit(inline="always", **_JIT)
def _mul3(A, B, out):
    """out = A B for 3 x 3 matrices."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@numba.njit(**_JIT)
def _solve(D, O, R, out):
    """Solves the block-tridiagonal system O_j x_{j-1} + D_j x_j + O_{j+1} x_{j+1} = R_j
    (blocks 3 x 3, the same block O_j on both sides of the diagonal, as a segment couples
    its two ends; D and R are overwritten) by block elimination (the Thomas algorithm):
    D'_j = D_j - O_j D'_{j-1}^-1 O_j, and back substitution."""
    nb = D.shape[0]
    inv = np.empty((nb, 3, 3))
    W = np.empty((3, 3))
    _inv3(D[0], inv[0])
    for j in range(1, nb):
        _mul3(O[j], inv[j - 1], W)  # O_j D'_{j-1}^-1
        for a in range(3):
            for b in range(3):
                D[j, a, b] -= W[a, 0] * O[j, 0, b] + W[a, 1] * O[j, 1, b] + W[a, 2] * O[j, 2, b]
            R[j, a] -= W[a, 0] * R[j - 1, 0] + W[a, 1] * R[j - 1, 1] + W[a, 2] * R[j - 1, 2]
        _inv3(D[j], inv[j])
    for a in range(3):
        out[nb - 1, a] = (inv[nb - 1, a, 0] * R[nb - 1, 0] + inv[nb - 1, a, 1] * R[nb - 1, 1]
                          + inv[nb - 1, a, 2] * R[nb - 1, 2])
    for j in range(nb - 2, -1, -1):
        r0, r1, r2 = R[j, 0], R[j, 1], R[j, 2]
        for b in range(3):  # r - O_{j+1} x_{j+1}
            r0 -= O[j + 1, 0, b] * out[j + 1, b]
            r1 -= O[j + 1, 1, b] * out[j + 1, b]
            r2 -= O[j + 1, 2, b] * out[j + 1, b]
        for a in range(3):
            out[j, a] = inv[j, a, 0] * r0 + inv[j, a, 1] * r1 + inv[j, a, 2] * r2


@numba.njit(**_JIT)
def _residual_at(t, h, Xt, Xn, Vn, base, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, At, Tt,
                 R):
    """The trapezoidal rule's residual R = -m (x - base - h^2/4 a(x, v)) at a trial
    x_{n+1} = Xt, with v_{n+1} = 2 (x_{n+1} - x_n)/h - v_n written to V and the accelerations
    to At, Tt; returns its sum of squares [m1^2 L1^2]."""
    hh = h * h / 4
    for j in range(mass.size):
        for i in range(3):
            V[j, i] = 2 / h * (Xt[j, i] - Xn[j, i]) - Vn[j, i]
    _accelerations(t + h, Xt, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, At, Tt)
    norm = 0.0
    for j in range(mass.size):
        for i in range(3):
            R[j, i] = -mass[j] * (Xt[j, i] - base[j, i] - hh * At[j, i])
            norm += R[j, i] * R[j, i]
    return norm


@numba.njit(**_JIT)
def _step(t, h, X, V, A, T, mass, rest, ks, cs, cdt, cdp, orbit, lnf, W):
    """One step of the trapezoidal rule (Newmark beta = 1/4, gamma = 1/2) from time t [tau]
    over h [tau]: Newton's method on x_{n+1} with v_{n+1} = 2 (x_{n+1} - x_n)/h - v_n and
    the matrix M - h^2/4 dF/dx - h/2 dF/dv (lumped.md Sec. 4), each correction halved until
    it lowers the residual (a line search, at most LINE_SEARCH halvings). X, V, A, T advance
    in place when it converges; returns the Newton iterations it took (0: it did not
    converge). W: work arrays (7, nb, 3, 3)."""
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
    for it in range(1, NEWTON_ITERATIONS + 1):
        _tangent(t + h, Xt, V, mass, rest, ks, cs, orbit, Kd, Ko, Cd, Co)
        for j in range(nb):
            for a in range(3):
                for b in range(3):
                    Kd[j, a, b] = ((mass[j] if a == b else 0.0) - hh * Kd[j, a, b]
                                   - h / 2 * Cd[j, a, b])
                    Ko[j, a, b] = -hh * Ko[j, a, b] - h / 2 * Co[j, a, b]
        _solve(Kd, Ko, R, dX)
        Xp[:] = Xt
        lam = 1.0
        for _ in range(LINE_SEARCH + 1):
            for j in range(nb):
                for i in range(3):
                    Xt[j, i] = Xp[j, i] + lam * dX[j, i]
            trial = _residual_at(t, h, Xt, Xn, Vn, base, V, mass, rest, ks, cs, cdt, cdp,
                                 orbit, lnf, At, Tt, R)
            if trial < norm or not lam * np.max(np.abs(dX)) >= NEWTON_TOL:
                break
            lam /= 2
        norm = trial
        if not np.isfinite(norm):
            break
        if lam == 1.0 and np.max(np.abs(dX)) < NEWTON_TOL:
            X[:] = Xt
            A[:] = At
            T[:] = Tt
            return it
    X[:] = Xn
    V[:] = Vn
    return 0


@numba.njit(**_JIT)
def _run(X0, V0, h, nsteps, stride, mass, rest, ks, cs, cdt, cdp, orbit, lnf):
    """The trapezoidal rule from t = 0 with steps h [tau]; a step whose Newton iteration does
    not converge (a segment going slack or taut inside it) is retried as 2, 4, ... 256
    substeps. Returns (X, V, T every ``stride`` steps, status: 0 ok, 1 failed at the last
    output, the first time [tau] a segment was slack or -1, counts: Newton iterations and
    retried steps)."""
    nb = mass.size
    nout = nsteps // stride + 1
    Xs = np.empty((nout, nb, 3))
    Vs = np.empty((nout, nb, 3))
    Ts = np.empty((nout, nb))
    X, V = X0.copy(), V0.copy()
    A = np.empty((nb, 3))
    T = np.empty(nb)
    W = np.empty((7, nb, 3, 3))
    _accelerations(0.0, X, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, A, T)
    Xs[0], Vs[0], Ts[0] = X, V, T
    X1, V1, A1, T1 = X.copy(), V.copy(), A.copy(), T.copy()
    slack_t = -1.0
    counts = np.zeros(2, dtype=np.int64)
    for n in range(nsteps):
        t = n * h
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
                return Xs[:i], Vs[:i], Ts[:i], 1, slack_t, counts
        if (n + 1) % stride == 0:
            i = (n + 1) // stride
            Xs[i], Vs[i], Ts[i] = X, V, T
    return Xs, Vs, Ts, 0, slack_t, counts


@numba.njit(**_JIT)
def _statics(X, mass, rest, ks, cs, cdt, cdp, orbit, lnf, iterations):
    """Static equilibrium in the rotating frame of a circular orbit (V = 0: the drag of the
    frame's own wind) by Newton's method on the force balance with the tangent of _tangent,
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
        _tangent(0.0, X, V, mass, rest, ks, cs, orbit, B[0], B[1], B[2], B[3])
        _solve(B[0], B[1], R, dX)  # K dX = -F
        step = 1.0
        Y = X + dX
        r = _residual(Y, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, A, T, R)
        while r >= res and step > 1e-12:
            step /= 2
            Y = X + step * dX
            r = _residual(Y, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, A, T, R)
        X, res = Y, r
    return X, res


@numba.njit(**_JIT)
def _residual(X, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, A, T, R):
    """R = -m A, the negative net force on every body at rest [m1 L1/tau^2]; returns its
    largest component."""
    _accelerations(0.0, X, V, mass, rest, ks, cs, cdt, cdp, orbit, lnf, A, T)
    for j in range(mass.size):
        for i in range(3):
            R[j, i] = -mass[j] * A[j, i]
    return np.max(np.abs(R))


# ---------------------------------------------------------------- public API (SI edge)

@dataclass(frozen=True)
class LumpedResult:
    """A lumped-mass time history (issue 17). Angles as the rigid models: alpha_j from the
    local vertical in the orbit plane, positive when the lower end trails; beta_j out of the
    plane, positive toward the orbit normal (docs/lumped.md Sec. 5).

    Attributes
    ----------
    t : ndarray
        Time since perigee [s].
    theta : ndarray
        Orbiter true anomaly [rad].
    alpha1, alpha2, beta1, beta2 : ndarray
        In-plane and out-of-plane chord angles of link 1 (orbiter to probe 1) and link 2 [rad].
    dalpha1, dalpha2 : ndarray
        d alpha_j / d theta of the chords [-] (as the rigid models' rates).
    stretch1, stretch2 : ndarray
        Length along each link minus its unstretched length [m].
    tension : ndarray (n, segments)
        Tension of every segment, from the top [N].
    tension1, tension2 : ndarray
        Tension at the top of each link [N].
    bow1, bow2 : ndarray
        Angle between the tether's tangent at probe j (the derivative at the probe of the
        parabola through the link's last three bodies, second order in the segments) and
        link j's chord [rad].
    altitude1, altitude2 : ndarray
        Probe altitudes [km].
    positions, velocities : ndarray (n, bodies, 3)
        Every body in the rotating frame (x up, y along-track, z orbit normal) [m], [m/s].
    slack : bool
        A segment was slack (tension 0) at some step.
    slack_time : float or None
        First time a segment was slack [s].
    tumbled : bool
        |alpha1| or |alpha2| exceeded pi/2.
    chain : Chain
    newton : (float, int)
        Mean Newton iterations per step, and the steps retried in substeps.
    """

    t: np.ndarray
    theta: np.ndarray
    alpha1: np.ndarray
    alpha2: np.ndarray
    dalpha1: np.ndarray
    dalpha2: np.ndarray
    beta1: np.ndarray
    beta2: np.ndarray
    stretch1: np.ndarray
    stretch2: np.ndarray
    tension: np.ndarray
    tension1: np.ndarray
    tension2: np.ndarray
    bow1: np.ndarray
    bow2: np.ndarray
    altitude1: np.ndarray
    altitude2: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    slack: bool
    slack_time: float | None
    tumbled: bool
    chain: Chain
    newton: tuple

    @property
    def slack_elements(self) -> np.ndarray:
        """Segments with zero tension at each output (n, segments) [bool]."""
        return self.tension <= 0


def _direction(alpha, beta):
    """Unit vector down a chord at angles alpha, beta (lumped.md Sec. 5)."""
    cb = math.cos(beta)
    return np.array([-cb * math.cos(alpha), -cb * math.sin(alpha), math.sin(beta)])


def straight(ch: Chain, y0=(0.0, 0.0, 0.0, 0.0), beta0=(0.0, 0.0), dbeta0=(0.0, 0.0),
             lengths=None):
    """Positions [L1] and velocities [L1/tau] of a chain straight along chords at angles
    alpha, beta with rates d/dtheta (the rigid models' state at perigee), with segment
    ``lengths`` [L1] (default unstretched)."""
    _, w, _, _ = _frame(0.0, ch.orbit)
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
    if ch.orbit[0] != 0:
        raise ValueError("steady_state needs a chain on a circular orbit (e = 0)")
    # first guess: hanging straight, each segment stretched by the tidal weight below it
    X, _ = straight(ch)
    depth = -X[:, 0]
    load = np.cumsum((3 * ch.mass * depth)[::-1])[::-1]  # 3 n^2 m s of all below
    stretch = np.cumsum(load / ch.stiffness)
    X[:, 0] -= stretch
    X, res = _statics(X, ch.mass, ch.rest, ch.stiffness, ch.damping, ch.cd_tether,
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
             points_per_orbit: int = POINTS_PER_ORBIT) -> LumpedResult:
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
    return integrate(ch, orbits, X0, V0, steps_per_orbit=spo, points_per_orbit=ppo)


def warm() -> None:
    """Compile (or load from the disk cache) the chain's kernels: the static equilibrium,
    the implicit step (a few steps of the default mission with drag; the kernels take
    drag's coefficients as arrays, so a run without drag uses the same ones) and the
    linearisation of :func:`modes`."""
    simulate(Mission(), 10 / STEPS_PER_ORBIT)
    modes(Mission())


def drag_inertia_ratio(ch: Chain, X, steps_per_orbit: int = STEPS_PER_ORBIT) -> float:
    """The largest ratio over the bodies of the drag's rate term to the inertia in the
    Newton matrix of a step, (h/2) |d F_drag / d v| / m [-], at positions X [L1] and the
    orbiter's speed (lumped.md Sec. 4). The Newton tangent leaves drag out, so the iteration
    contracts only while this is well below 1; 0 without drag."""
    if ch.orbit[8] <= 0:
        return 0.0
    h = 2 * math.pi / ch.orbit[1] / steps_per_orbit
    R0 = 1 / ch.orbit[2]  # [L1], and the wind's speed R0 w ~ 1 / lam [L1/tau]
    top = np.vstack([np.zeros(3), X[:-1]])
    mid = (top + X) / 2
    f_body = np.array([_rho(R0, *x, ch.orbit, ch.lnf) for x in X])
    f_mid = np.array([_rho(R0, *x, ch.orbit, ch.lnf) for x in mid])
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
              points_per_orbit: int = POINTS_PER_ORBIT) -> LumpedResult:
    """Integrate any chain (:func:`build`) from perigee, from positions X0 [L1] and
    velocities V0 [L1/tau] in the rotating frame (:func:`simulate` for a mission).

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
    nsteps = int(round(orbits * spo))
    if nsteps > MAX_STEPS or (nsteps // (spo // ppo) + 1) * ch.bodies * 7 > MAX_OUTPUT_VALUES:
        raise ValueError(f"{orbits:g} orbits at {spo} steps and {ppo} points per orbit with "
                         f"{ch.bodies} bodies is beyond one run's bounds; use fewer")
    ratio = drag_inertia_ratio(ch, np.asarray(X0, dtype=float), spo)
    if ratio > DRAG_INERTIA_LIMIT:
        raise ChainRefused(f"the tether is too light for its drag: over one time step the air "
                         f"damps a bead {ratio:.3g} times more than its inertia holds it, and "
                         f"the lumped model's implicit steps cannot converge (the limit is "
                         f"{DRAG_INERTIA_LIMIT:g}; a denser tether lowers it); the rigid "
                         f"models (tidal, exact), whose tether is massless, have no such limit")
    period = 2 * math.pi / ch.orbit[1]  # [tau]
    Xs, Vs, Ts, status, slack_t, counts = _run(np.ascontiguousarray(X0, dtype=float),
                                       np.ascontiguousarray(V0, dtype=float), period / spo,
                                       nsteps, spo // ppo, ch.mass, ch.rest, ch.stiffness,
                                       ch.damping, ch.cd_tether, ch.cd_probe, ch.orbit, ch.lnf)
    if status:
        failed = IntegrationError(f"the lumped model's implicit steps failed near orbit "
                                  f"{(len(Xs) - 1) / ppo:.2f}, even in {MAX_SUBSTEPS} parts: "
                                  f"the chain changed faster than a step resolves (dense air "
                                  f"at the probes, or a soft tether going slack); more steps "
                                  f"per orbit may help, and the rigid models (tidal, exact) "
                                  f"have no such limit")
        failed.orbit = (len(Xs) - 1) / ppo  # [orbits], where it failed
        raise failed
    return _result(ch, Xs, Vs, Ts, period / spo * (spo // ppo), slack_t,
                   (counts[0] / max(nsteps, 1), int(counts[1])))


def _pair(name: str, value) -> tuple:
    """``value`` as a pair, or ValueError naming ``name``."""
    try:
        a, b = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair of numbers [rad] or [-]") from None
    return a, b


def _result(ch: Chain, Xs, Vs, Ts, dt, slack_t, newton) -> LumpedResult:
    """SI outputs of a run (lumped.md Sec. 5)."""
    L, tau = ch.length_unit, ch.time_unit
    t = np.arange(len(Xs)) * dt
    theta = np.array([_anomaly(ti, ch.orbit[0], ch.orbit[1]) for ti in t])
    R0 = 1 / (ch.orbit[2] * (1 + ch.orbit[0] * np.cos(theta)))
    q1, q2 = ch.probes[0], ch.probes[-1]
    tops = np.zeros((len(Xs), 3))
    d1, d2 = Xs[:, q1] - tops, Xs[:, q2] - Xs[:, q1]
    if len(ch.probes) == 1:  # a single link: no link 2
        d2 = np.full_like(d1, np.nan)

    def angles(d):
        return np.arctan2(-d[:, 1], -d[:, 0]), np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1]))

    def bow(chord, q):  # lumped.md Sec. 5: the tangent at the probe against the chord
        full_q = q + 1  # index in ``full`` (the orbiter first)
        h1, h2 = ch.rest[q - 1], ch.rest[q]
        p0, p1, p2 = full[:, full_q - 2], full[:, full_q - 1], full[:, full_q]
        # d/ds at s2 of the parabola through (s0, p0), (s1, p1), (s2, p2), s unstretched
        tangent = ((p2 - p1) / h2 * (1 + h2 / (h1 + h2)) - (p1 - p0) / h1 * (h2 / (h1 + h2)))
        c = np.sum(chord * tangent, axis=1) / (np.linalg.norm(chord, axis=1)
                                               * np.linalg.norm(tangent, axis=1))
        return np.arccos(np.clip(c, -1.0, 1.0))

    a1, b1 = angles(d1)
    a2, b2 = angles(d2)
    w = (1 + ch.orbit[0] * np.cos(theta)) ** 2  # theta-dot [1/tau]
    full_v = np.concatenate([tops[:, None], Vs], axis=1)

    def rate(d, v):  # d alpha/d theta of a chord d with velocity v (rotating frame)
        return (d[:, 0] * v[:, 1] - d[:, 1] * v[:, 0]) / (d[:, 0] ** 2 + d[:, 1] ** 2) / w

    r1 = rate(d1, full_v[:, q1 + 1])
    r2 = rate(d2, full_v[:, q2 + 1] - full_v[:, q1 + 1])
    full = np.concatenate([tops[:, None], Xs], axis=1)
    seglen = np.linalg.norm(np.diff(full, axis=1), axis=2)
    l1, l2 = (ch.links() * 2)[:2]

    def altitude(j):
        r = np.sqrt((R0 + Xs[:, j, 0]) ** 2 + Xs[:, j, 1] ** 2 + Xs[:, j, 2] ** 2)
        return (r - ch.orbit[3]) * L / 1e3

    T = Ts * ch.force_unit
    return LumpedResult(
        t=t * tau, theta=theta, alpha1=a1, alpha2=a2, dalpha1=r1, dalpha2=r2, beta1=b1,
        beta2=b2,
        stretch1=(seglen[:, l1].sum(axis=1) - ch.rest[l1].sum()) * L,
        stretch2=(seglen[:, l2].sum(axis=1) - ch.rest[l2].sum()) * L,
        tension=T, tension1=T[:, l1.start], tension2=T[:, l2.start],
        bow1=bow(d1, q1), bow2=bow(d2, q2),
        altitude1=altitude(q1), altitude2=altitude(q2), positions=full * L,
        velocities=np.concatenate([np.zeros((len(Xs), 1, 3)), Vs], axis=1) * L / tau,
        slack=slack_t >= 0, slack_time=float(slack_t * tau) if slack_t >= 0 else None,
        tumbled=bool(np.any(np.abs(a1) > np.pi / 2) or np.any(np.abs(a2) > np.pi / 2)),
        chain=ch, newton=newton)


def jacobi(result: LumpedResult) -> np.ndarray:
    """The Jacobi integral of a circular orbit without drag at every output [J]: kinetic
    energy in the rotating frame, the bodies' gravity and centrifugal potential about the
    Earth (constants of the orbiter removed, lumped.md Sec. 7) and the elastic energy.
    Conserved when e = 0 and there is no drag and no damping."""
    ch = result.chain
    L, tau = ch.length_unit, ch.time_unit
    X = result.positions[:, 1:] / L
    V = result.velocities[:, 1:] / (L / tau)
    R0 = 1 / ch.orbit[2]
    mu = 1 / ch.orbit[2] ** 3
    x, y, z = X[..., 0], X[..., 1], X[..., 2]
    q = (2 * R0 * x + x * x + y * y + z * z) / R0**2
    # -mu/|r| + mu/R0 - mu x/R0^2 - (x^2 + y^2)/2 (n = 1), without cancelling digits
    phi = -mu / R0 * (np.expm1(-0.5 * np.log1p(q)) + x / R0) - (x * x + y * y) / 2
    kin = 0.5 * np.sum(V**2, axis=2)
    full = np.concatenate([np.zeros((len(X), 1, 3)), X], axis=1)
    ext = np.maximum(np.linalg.norm(np.diff(full, axis=1), axis=2) - ch.rest, 0.0)
    elastic = 0.5 * ch.stiffness * ext**2
    J = np.sum(ch.mass * (kin + phi), axis=1) + np.sum(elastic, axis=1)
    return J * ch.mass_unit * L**2 / tau**2


@dataclass(frozen=True)
class ChainModes:
    """Small oscillations of the lumped chain about its hanging equilibrium on a circular
    orbit, without drag or damping (lumped.md Sec. 8).

    Attributes
    ----------
    omega : ndarray
        Frequencies, ascending [orbital rate n].
    kind : ndarray of str
        By the shape's kinetic energy (lumped.md Sec. 8): "axial" (more than half along the
        tether), else "string" (more than half in the tether's interior beads), else
        "pendulum" (probe-dominated and in the plane: the rigid models' modes) or "roll"
        (probe-dominated and out of the plane).
    out_of_plane, axial, probes : ndarray
        Fraction of each mode's kinetic energy across the orbit plane, along the tether and
        in the probes' bodies [-].
    shapes : ndarray (modes, bodies, 3)
        Displacement shapes (real part, normalised to a largest component of 1) [-].
    """

    omega: np.ndarray
    kind: np.ndarray
    out_of_plane: np.ndarray
    axial: np.ndarray
    probes: np.ndarray
    shapes: np.ndarray


def modes(mission: Mission, beads: int = BEADS, grading: float = GRADING) -> ChainModes:
    """Eigenmodes of the linearised lumped model at e = 0 (the mission's perigee radius):
    M x'' = K x + G x' with K and the gyroscopic G exact at the static equilibrium
    (lumped.md Sec. 8), solved as a first-order eigenproblem with scipy.

    Returns
    -------
    ChainModes
    """
    import scipy.linalg

    check_type("mission", mission, Mission)
    ch = chain(replace(mission, e=0.0, damping_ratio=0.0), beads, grading=grading, drag=False)
    X = steady_state(ch)
    nb = ch.bodies
    V = np.zeros((nb, 3))
    Kd, Ko, Cd, Co = np.empty((4, nb, 3, 3))
    _tangent(0.0, X, V, ch.mass, ch.rest, ch.stiffness, ch.damping, ch.orbit, Kd, Ko, Cd, Co)
    n = 3 * nb
    K, G = np.zeros((n, n)), np.zeros((n, n))
    for j in range(nb):
        K[3 * j:3 * j + 3, 3 * j:3 * j + 3] = Kd[j]
        G[3 * j:3 * j + 3, 3 * j:3 * j + 3] = Cd[j]
        if j:
            K[3 * j:3 * j + 3, 3 * j - 3:3 * j] = Ko[j]
            K[3 * j - 3:3 * j, 3 * j:3 * j + 3] = Ko[j]
    minv = np.repeat(1 / ch.mass, 3)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [minv[:, None] * K, minv[:, None] * G]])
    lam, vec = scipy.linalg.eig(A)
    keep = lam.imag > 1e-9
    omega, shapes = lam.imag[keep], vec[:n, keep].T.reshape(-1, nb, 3)
    order = np.argsort(omega)
    omega, shapes = omega[order], shapes[order]
    full = np.vstack([np.zeros(3), X])
    u = np.diff(full, axis=0)
    u /= np.linalg.norm(u, axis=1)[:, None]  # tether direction above each body
    energy = ch.mass[None, :, None] * np.abs(shapes) ** 2
    total = energy.sum(axis=(1, 2))
    out = energy[:, :, 2].sum(axis=1) / total
    along = (ch.mass[None] * np.abs(np.einsum("mbi,bi->mb", shapes, u)) ** 2).sum(axis=1) / total
    probes = energy[:, list(ch.probes)].sum(axis=(1, 2)) / total
    kind = np.where(along > 0.5, "axial", np.where(
        probes <= 0.5, "string", np.where(out > 0.5, "roll", "pendulum")))
    real = shapes.real
    big = np.abs(real).reshape(len(omega), -1).max(axis=1)
    return ChainModes(omega=omega, kind=kind.astype(str), out_of_plane=out, axial=along,
                      probes=probes, shapes=real / np.where(big > 0, big, 1)[:, None, None])


ROLL_INCLINATIONS = (0.0, 28.5, 51.6, 90.0)  # [deg], equatorial, Cape Canaveral, ISS, polar
RIGID_ERROR = 0.10  # the rigid models' error that the stiffness search looks for
RELEASE_E = 0.005  # the eccentricity of the issue-17 comparison (the Note's small e)
# [Pa], the search's bracket: at 1 GPa the default tether stretches 16 km (at 0.1 GPa it
# would stretch more than its length: no hanging equilibrium)
STIFFNESS_RANGE = (1e9, 1e12)


@dataclass(frozen=True)
class SteadyFigures:
    """The steady drag state of a lumped chain on the circular orbit, with each figure's
    resolution estimate: its larger change at half and at twice the beads.

    Attributes
    ----------
    alpha1, alpha2, bow : float
        Chord pitch of each link and the bow at probe 1 [rad].
    resolution : tuple of float
        The estimates of alpha1, alpha2 and bow [rad].
    beads : int
    """

    alpha1: float
    alpha2: float
    bow: float
    resolution: tuple
    beads: int


def _steady_angles(mission: Mission, beads: int, drag: bool = True,
                   grading: float = GRADING) -> LumpedResult:
    """The static equilibrium on the circular orbit at the perigee radius as a short
    result (alpha, bow, stretch at its first point). It starts at the default steps per
    orbit: at fewer, the start's check of the drag against the beads' inertia
    (:func:`drag_inertia_ratio`) refused low tethers whose statics are fine."""
    return simulate(replace(mission, e=0.0), 0.01, beads=beads, grading=grading,
                    start="steady", drag=drag, steps_per_orbit=STEPS_PER_ORBIT,
                    points_per_orbit=100)


def steady_figures(mission: Mission, beads: int = BEADS,
                   grading: float = GRADING) -> SteadyFigures:
    """The chain's steady drag pitch and bow (:func:`steady_state` at e = 0) with their
    resolution estimates (docs/lumped.md Sec. 6); a static solve costs milliseconds."""
    check_type("mission", mission, Mission)
    beads = _check_beads(beads)

    def at(n: int) -> np.ndarray:
        r = _steady_angles(mission, n, grading=grading)
        return np.array([r.alpha1[0], r.alpha2[0], r.bow1[0]])

    f = at(beads)
    others = [at(n) for n in {max(1, beads // 2), min(2 * beads, MAX_BEADS)} - {beads}]
    res = np.max([np.abs(f - o) for o in others], axis=0) if others else np.full(3, np.nan)
    return SteadyFigures(alpha1=float(f[0]), alpha2=float(f[1]), bow=float(f[2]),
                         resolution=tuple(float(x) for x in res), beads=beads)


def forced_roll(result: LumpedResult, free=()) -> tuple[float, float]:
    """Amplitudes of the roll forced at the orbital frequency [rad]: |beta_j| of the
    harmonic at once per orbit, fitted by least squares to beta_j(theta) of a run on a
    circular orbit together with a constant and the free roll at each frequency of ``free``
    [n] (lumped.md Sec. 9), so that the start-up ringing does not enter it."""
    th = result.theta
    cols = [np.ones_like(th), np.cos(th), np.sin(th)]
    for w in free:
        cols += [np.cos(w * th), np.sin(w * th)]
    basis = np.column_stack(cols)
    out = []
    for beta in (result.beta1, result.beta2):
        c = np.linalg.lstsq(basis, beta, rcond=None)[0]
        out.append(float(math.hypot(c[1], c[2])))
    return out[0], out[1]


def roll_closed_form(steady_alpha: float, mission: Mission) -> float:
    """The forced roll of a linear chain in air rotating with the Earth [rad]
    (lumped.md Sec. 9): alpha_s (omega_E / n) sin i (1 - (omega_E / n) cos i), from the
    steady pitch alpha_s [rad] of the link in non-rotating air."""
    q = OMEGA_EARTH / mission.orbital_rate
    return steady_alpha * q * math.sin(mission.inclination) * (1 - q * math.cos(
        mission.inclination))


@dataclass(frozen=True)
class Release:
    """The Note's idealisations released, for one mission (docs/lumped.md Sec. 9): each
    quantity as {"tidal", "exact", "lumped"} (rigid models: massless, inelastic, planar).
    The lumped model has exact gravity, so "exact" is its like-for-like rigid model.

    Attributes
    ----------
    peak_free, peak_drag : dict of (float, float)
        Peak |alpha1|, |alpha2| from rest over ``orbits`` at e = RELEASE_E, without drag and
        with the mission's drag, from every integration step [deg].
    steady : dict of (float, float)
        Steady drag pitch alpha1, alpha2 on the circular orbit [deg].
    stretch : float
        Static stretch of the whole tether, hanging without drag [m].
    bounce_period : float
        Period of the slowest axial mode [s].
    bow : float
        Bow angle at probe 1 in the steady drag state (the tangent at the probe) [deg].
    roll : dict
        Inclination [deg] -> the larger of the two links' roll forced at the orbital
        frequency with rotating air (:func:`forced_roll`) [deg].
    roll_peak : dict
        Inclination [deg] -> peak |beta| over both links from the steady state in
        non-rotating air's place, start-up ringing included [deg].
    critical_modulus : float
        The modulus E below which the rigid exact model's peak angles without drag are off by
        more than RIGID_ERROR [Pa] (NaN: off by more at every E of STIFFNESS_RANGE; 0: never).
    resolution : dict
        The lumped figures' resolution estimates: the larger change of each quantity
        ("peak_free", "peak_drag", "steady" as pairs [deg], "bow" [deg], "stretch" [m])
        from runs at half and at twice the beads, and of the forced "roll" [deg] from half
        the beads (for a figure converging at second order, an upper bound of its error).
    orbits, beads : int
    """

    peak_free: dict
    peak_drag: dict
    steady: dict
    stretch: float
    bounce_period: float
    bow: float
    roll: dict
    roll_peak: dict
    critical_modulus: float
    resolution: dict
    orbits: int
    beads: int


def _peaks(r) -> tuple[float, float]:
    return float(np.max(np.abs(r.alpha1))) * 180 / math.pi, \
        float(np.max(np.abs(r.alpha2))) * 180 / math.pi


def _lumped_figures(mission: Mission, orbits: int, beads: int, free_roll, rolls=True) -> dict:
    """The lumped model's figures of :class:`Release` at one resolution (the rolls only
    if ``rolls``)."""
    m = replace(mission, e=RELEASE_E)
    every = {"steps_per_orbit": STEPS_PER_ORBIT, "points_per_orbit": STEPS_PER_ORBIT}
    out = {"peak_free": _peaks(simulate(m, orbits, beads=beads, drag=False, **every)),
           "peak_drag": _peaks(simulate(m, orbits, beads=beads, **every))}
    circ = replace(mission, e=0.0)
    s = _steady_angles(mission, beads)
    out["steady"] = (float(s.alpha1[0]) * 180 / math.pi, float(s.alpha2[0]) * 180 / math.pi)
    out["bow"] = float(s.bow1[0]) * 180 / math.pi
    hanging = _steady_angles(mission, beads, drag=False)
    out["stretch"] = float(hanging.stretch1[0] + hanging.stretch2[0])
    out["roll"], out["roll_peak"] = {}, {}
    for i in ROLL_INCLINATIONS if rolls else ():
        r = simulate(replace(circ, inclination=math.radians(i)), orbits, beads=beads,
                     start="steady", rotating_air=True)
        out["roll"][i] = max(forced_roll(r, free_roll)) * 180 / math.pi
        out["roll_peak"][i] = float(max(np.max(np.abs(r.beta1)),
                                        np.max(np.abs(r.beta2)))) * 180 / math.pi
    return out


def release(mission: Mission, orbits: int = 10, beads: int = BEADS) -> Release:
    """The lumped model beside the rigid tidal and exact models (issue 17 item 5), with each
    lumped figure's resolution estimate (issue 26).

    Parameters
    ----------
    mission : Mission
        Its eccentricity is replaced by RELEASE_E for the peaks and by 0 for the equilibria.
    orbits : int
        Orbits of each run [-].
    beads : int
        Interior beads per link [-], at least 2 (the estimate runs half as many).
    """
    from .simulate import simulate as rigid_simulate
    from .steady import steady_pitch

    check_type("mission", mission, Mission)
    beads = _check_beads(beads)
    if beads < 2:
        raise ValueError("release needs beads >= 2 (its resolution estimate halves them)")
    m = replace(mission, e=RELEASE_E)
    rigid = ("tidal", "exact")
    peak_free, peak_drag = {}, {}
    for k in rigid:
        peak_free[k] = _peaks(rigid_simulate(m.params(), orbits, model=k))
        peak_drag[k] = _peaks(rigid_simulate(m.params(), orbits, model=k, drag=m.drag()))
    steady = {k: tuple(float(a) * 180 / math.pi for a in steady_pitch(mission, k))
              for k in rigid}
    md = modes(mission, beads)
    free_roll = md.omega[md.kind == "roll"]
    fine = _lumped_figures(mission, orbits, beads, free_roll)
    coarse = _lumped_figures(mission, orbits, beads // 2, free_roll)
    finer = _lumped_figures(mission, orbits, min(2 * beads, MAX_BEADS), free_roll, rolls=False)
    # the larger change either way: a peak over a run need not converge monotonically
    resolution = {k: tuple(max(abs(a - b), abs(a - c)) for a, b, c in zip(
        fine[k], coarse[k], finer[k], strict=True)) for k in ("peak_free", "peak_drag", "steady")}
    resolution.update({k: max(abs(fine[k] - coarse[k]), abs(fine[k] - finer[k]))
                       for k in ("bow", "stretch")})
    resolution["roll"] = max(abs(fine["roll"][i] - coarse["roll"][i]) for i in ROLL_INCLINATIONS)
    peak_free["lumped"], peak_drag["lumped"] = fine["peak_free"], fine["peak_drag"]
    steady["lumped"] = fine["steady"]

    def error(E: float) -> float:
        try:
            p = _peaks(simulate(replace(m, youngs_modulus=E), orbits, beads=beads, drag=False))
        except IntegrationError:  # too soft to hang (or to integrate): far from rigid
            return math.inf
        return max(abs(p[j] / peak_free["exact"][j] - 1) for j in range(2)) - RIGID_ERROR

    lo, hi = STIFFNESS_RANGE
    if error(hi) > 0:
        critical = math.nan
    elif error(lo) <= 0:
        critical = 0.0
    else:
        for _ in range(8):  # bisection in log E: within a factor 10^(4/256) ~ 1.04
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if error(mid) > 0 else (lo, mid)
        critical = math.sqrt(lo * hi)
    return Release(peak_free=peak_free, peak_drag=peak_drag, steady=steady,
                   stretch=fine["stretch"],
                   bounce_period=float(2 * math.pi / (md.omega[md.kind == "axial"][0]
                                                      * replace(mission, e=0.0).orbital_rate)),
                   bow=fine["bow"], roll=fine["roll"], roll_peak=fine["roll_peak"],
                   critical_modulus=critical, resolution=resolution, orbits=orbits,
                   beads=beads)
