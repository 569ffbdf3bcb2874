"""A run's peak as a converged figure: the peak of its orbital band plus the amplitude of
its fast band (docs/lumped.md Sec. 9).

The largest sample of a pitch history is the slow (orbital) motion plus the fast
pendulum and string modes at whatever phases they happen to have at the slow motion's
peak. Those phases move with every change of resolution (a frequency off by 1e-4 shifts a
15 n mode by a radian in 10 orbits), so the largest sample does not converge at any
affordable resolution. The envelope peak does: the slow band's peak, where the phases do
not enter, plus the fast band's amplitude, the square root of twice its mean square (for
one sinusoid its amplitude; for several, their root sum square). The split is at the
geometric mean of the rigid exact model's two linear frequencies, the same for every
resolution and every model, so that a rigid model and the lumped tether are compared like
for like.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.fft import dct, idct

from .linear import modes
from .params import Params, check_type


def band_cut(params: Params) -> float:
    """The frequency that splits a pitch history into its orbital and fast bands [n]: the
    geometric mean of the rigid exact model's two linear frequencies (Note Sec. III.A) at
    ``params``. When the two lie within a factor of about 2 (long lower links) the bands
    overlap and the split is no longer between two kinds of motion."""
    check_type("params", params, Params)
    w = modes(params, "exact").omega
    return float(math.sqrt(w[0] * w[1]))


TAPER = 1.6  # the split's cosine taper runs from cut / TAPER to cut * TAPER (in log omega)


def bands(x, span: float, cut: float) -> tuple[np.ndarray, np.ndarray]:
    """The orbital band of ``x`` and the rest: its cosine series (the history reflected at
    its ends, so that the ends leave no jump to leak into the fast band) passed below
    ``cut`` and stopped above it, with a cosine taper in log frequency from cut / TAPER to
    cut * TAPER (a sharp cut's kernel decays so slowly that the ends' ringing reached into
    the run).

    Parameters
    ----------
    x : array_like
        Samples equally spaced in orbital angle [any unit].
    span : float
        Orbital angle from the first sample to the last [rad].
    cut : float
        The band limit [n]: term k of the cosine series of the n samples has frequency
        pi k (n - 1) / (n span).

    Returns
    -------
    slow, fast : ndarray
        x = slow + fast, in the unit of x.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or len(x) < 2:
        raise ValueError(f"x must be a history of at least 2 samples, got shape {x.shape}")
    if not (span > 0 and math.isfinite(span)):
        raise ValueError(f"span must be a positive angle [rad], got {span!r}")
    if not (cut > 0 and math.isfinite(cut)):
        raise ValueError(f"cut must be a positive frequency [n], got {cut!r}")
    n = len(x)
    w = np.pi * np.arange(n) * (n - 1) / n / span  # each term's frequency [n]
    u = np.clip(np.log(cut * TAPER / np.maximum(w, 1e-300)) / math.log(TAPER ** 2), 0, 1)
    slow = idct(dct(x, norm="ortho") * (0.5 - 0.5 * np.cos(np.pi * u)), norm="ortho")
    return slow, x - slow


def envelope_peak(x, span: float, cut: float) -> tuple[float, float]:
    """The peak of |x|'s orbital band and the amplitude of its fast band (module docstring).

    Parameters
    ----------
    x, span, cut
        As :func:`bands`.

    Returns
    -------
    slow, fast : float
        max |slow band| and sqrt(2 mean(fast band^2)) [the unit of x]; their sum is the
        envelope peak. The slow band's peak leaves out the first and the last 2 pi / cut
        of the run (where the split cannot tell a slow offset from the fast band's
        phase at that end), unless that would leave less than a third of it.
    """
    slow, fast = bands(x, span, cut)
    guard = int(math.ceil(2 * math.pi / cut / span * (len(slow) - 1)))
    inner = slow[guard:len(slow) - guard] if 3 * guard < len(slow) else slow
    return float(np.max(np.abs(inner))), float(math.sqrt(2 * np.mean(fast ** 2)))
