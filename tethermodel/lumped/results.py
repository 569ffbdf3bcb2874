"""A lumped run's SI outputs (docs/lumped.md Sec. 5) and its Jacobi integral (Sec. 7)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .discretise import O_E, O_LAM, O_MEAN_MOTION, O_R_EARTH, Chain
from .physics import anomaly


@dataclass(frozen=True, eq=False)
class Continuation:
    """Where a run stopped, in the chain's units (docs/lumped.md Sec. 1): what
    :func:`tethermodel.lumped.resume` continues it from.

    Attributes
    ----------
    X, V : ndarray (n, bodies, 3)
        Positions [L1] and velocities [L1/tau] of the bodies (beads and probes, the orbiter
        not among them) every ``stride`` steps from the start, the last ones the run's end.
    T : ndarray (n, bodies)
        The tensions of the segments (one above each body) at the same steps
        [m1 L1/tau^2].
    A : ndarray (bodies, 3)
        The accelerations at the run's end [L1/tau^2] (the next step's start).
    steps, steps_per_orbit, stride : int
        Steps taken, steps per orbit, steps per output [-].
    slack_t : float
        First time a segment was slack [tau], or -1.
    counts : ndarray (2,)
        Newton iterations and retried steps so far [-].
    """

    X: np.ndarray
    V: np.ndarray
    T: np.ndarray
    A: np.ndarray
    steps: int
    steps_per_orbit: int
    stride: int
    slack_t: float
    counts: np.ndarray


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
    continuation : Continuation or None
        Where the run stopped, for :func:`tethermodel.lumped.resume` (None: a run that did
        not stop on an output).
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
    continuation: Continuation | None = field(default=None, repr=False, compare=False)

    @property
    def slack_elements(self) -> np.ndarray:
        """Segments with zero tension at each output (n, segments) [bool]."""
        return self.tension <= 0


def result_of(ch: Chain, Xs, Vs, Ts, dt, slack_t, newton,
              continuation: Continuation | None = None) -> LumpedResult:
    """SI outputs of a run (lumped.md Sec. 5)."""
    L, tau = ch.length_unit, ch.time_unit
    t = np.arange(len(Xs)) * dt
    theta = np.array([anomaly(ti, ch.orbit[O_E], ch.orbit[O_MEAN_MOTION]) for ti in t])
    R0 = 1 / (ch.orbit[O_LAM] * (1 + ch.orbit[O_E] * np.cos(theta)))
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
    w = (1 + ch.orbit[O_E] * np.cos(theta)) ** 2  # theta-dot [1/tau]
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
        return (r - ch.orbit[O_R_EARTH]) * L / 1e3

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
        chain=ch, newton=newton, continuation=continuation)


def jacobi(result: LumpedResult) -> np.ndarray:
    """The Jacobi integral of a circular orbit without drag at every output [J]: kinetic
    energy in the rotating frame, the bodies' gravity and centrifugal potential about the
    Earth (constants of the orbiter removed, lumped.md Sec. 7) and the elastic energy.
    Conserved when e = 0 and there is no drag and no damping."""
    ch = result.chain
    L, tau = ch.length_unit, ch.time_unit
    X = result.positions[:, 1:] / L
    V = result.velocities[:, 1:] / (L / tau)
    R0 = 1 / ch.orbit[O_LAM]
    mu = 1 / ch.orbit[O_LAM] ** 3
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
