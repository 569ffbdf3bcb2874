"""The block-tridiagonal solver of the chain's Newton steps (3 x 3 blocks, one per body;
docs/lumped.md Sec. 4)."""

from __future__ import annotations

import numba
import numpy as np

from ..jit import JIT


@numba.njit(**JIT)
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


@numba.njit(inline="always", **JIT)
def _mul3(A, B, out):
    """out = A B for 3 x 3 matrices."""
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@numba.njit(**JIT)
def solve(D, O, R, out):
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
