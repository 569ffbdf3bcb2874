"""Small oscillations of the chain about its hanging equilibrium (docs/lumped.md Sec. 8),
classed by where each shape's energy is."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..mission import Mission
from ..params import check_type
from .discretise import BEADS, GRADING, chain
from .physics import tangent
from .run import steady_state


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
    tangent(0.0, X, V, ch.mass, ch.rest, ch.stiffness, ch.damping, ch.orbit, Kd, Ko, Cd, Co)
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
