"""The numba helpers both integrators share (the batch engine, :mod:`tethermodel.engine`, and
the lumped tether, :mod:`tethermodel.lumped`): the compile flags, exp and expm1 without
library calls and the density tables' piecewise-exponential lookup (docs/engine.md).
"""

from __future__ import annotations

import numba
import numpy as np

# numpy's error model (no zero-division checks) and fused multiply-adds let the loops over
# cases vectorise; every kernel uses the same flags, so a case gives the same bits anywhere;
# the kernels release the GIL, so the dashboard computes two sessions at once (app.work)
JIT = {"cache": True, "nogil": True, "error_model": "numpy", "fastmath": {"contract"}}

_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 in two parts (Cody-Waite reduction)
_LN2_LO = 1.90821492927058770002e-10
_ROUND_INT = 6755399441055744.0  # 1.5 2^52: x + this holds round(x) in its low bits
_EXP_LIMIT = 708.0


@numba.njit(inline="always", **JIT)
def _exp_parts(x):
    """(2^k, exp(r) - 1) with x = k ln2 + r, |r| <= ln2/2: Cody-Waite reduction, a Taylor
    polynomial to r^13 (truncation < 5e-18) and 2^k made in its bits (k + 1023 in the low
    mantissa bits of a float, added to 1.5 2^52, shifted into the exponent field: no table
    read, so the loops vectorise). x is clamped to [-708, 708]."""
    x = min(max(x, -_EXP_LIMIT), _EXP_LIMIT)
    k = np.floor(x * _LOG2E + 0.5)
    r = (x - k * _LN2_HI) - k * _LN2_LO
    q = r * (1 + r * (1 / 2 + r * (1 / 6 + r * (1 / 24 + r * (1 / 120 + r * (
        1 / 720 + r * (1 / 5040 + r * (1 / 40320 + r * (1 / 362880 + r * (
            1 / 3628800 + r * (1 / 39916800 + r * (1 / 479001600 + r * (1 / 6227020800)))))))))))))
    t = np.float64((k + 1023.0) + _ROUND_INT)
    return np.int64(t.view(np.int64) << 52).view(np.float64), q


@numba.njit(inline="always", **JIT)
def exp(x):
    """exp without library calls (vectorises): 2^k (1 + (exp(r) - 1)) from
    :func:`_exp_parts` (exp at the clamp: 3e-308 and 3e307); tests hold it to numpy."""
    s, q = _exp_parts(x)
    return s + s * q


@numba.njit(inline="always", **JIT)
def expm1(x):
    """exp(x) - 1 without library calls or cancellation: 2^k (exp(r) - 1) + (2^k - 1) from
    :func:`_exp_parts` (k = 0 for |x| < ln2/2: the polynomial itself; 2^k - 1 is exact
    for k >= -53, and below that the sum rounds to -1 as it should); tests hold it to
    numpy."""
    s, q = _exp_parts(x)
    return s * q + (s - 1)


@numba.njit(inline="always", **JIT)
def table_row(x, n):
    """Index of the table interval that holds x (clamped to the table's n points)."""
    return int(min(max(np.floor(x), 0.0), n - 2.0))


@numba.njit(inline="always", **JIT)
def density(x, l0, l1, idh, n):
    """(density / reference density, d ln(density)/dh) at table position x: piecewise
    exponential through the table values l0, l1 = lnf[j], lnf[j + 1], j = table_row(x, n),
    idh = 1 / table step (zero above the table's top)."""
    slope = (l1 - l0) * idh
    f = exp(l0 + (x - table_row(x, n)) * (l1 - l0))
    above = x > n - 1
    return (0.0 if above else f), (0.0 if above else slope)
