"""The envelope peak (tethermodel.envelope, docs/lumped.md Sec. 9): a peak that converges."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tethermodel as tm
from tethermodel.envelope import band_cut, bands, envelope_peak

SPAN = 20 * math.pi  # 10 orbits [rad]


@pytest.mark.parametrize("phase", [0.0, 0.4, 1.3])
def test_slow_motion_plus_one_fast_tone_is_split_into_its_peak_and_amplitude(phase):
    """A slow pendulum motion and a forced harmonic below the cut, a fast tone above it:
    the split returns the slow part's peak and the tone's amplitude. Tolerances: the ends'
    ringing one cut period in is under 1 % of the tone's amplitude (the next test), so
    under 0.35 % of this slow part's peak; a tone over a non-whole number of periods has a
    mean square off by up to 1 / (2 omega span), 5e-4 of its amplitude at 15.3 n."""
    th = np.linspace(0.0, SPAN, 4001)
    slow = 2.0 * np.sin(1.76 * th + phase) + 0.3 * np.cos(2 * th)
    x = slow + 0.8 * np.cos(15.3 * th + phase)
    s, f = envelope_peak(x, SPAN, 5.2)
    assert s == pytest.approx(np.max(np.abs(slow)), rel=5e-3)
    assert f == pytest.approx(0.8, rel=1e-3)
    lo, hi = bands(x, SPAN, 5.2)
    np.testing.assert_allclose(lo + hi, x, rtol=0, atol=1e-12)


def test_two_fast_tones_give_their_root_sum_square_and_no_slow_band():
    """Two fast tones, each ending mid-swing: the slow band away from the ends is under
    1 % of their amplitude (the taper's kernel tail one cut period in), and the fast
    amplitude is their root sum square."""
    th = np.linspace(0.0, SPAN, 4001)
    x = 0.6 * np.cos(11.4 * th) + 0.8 * np.sin(15.3 * th)
    s, f = envelope_peak(x, SPAN, 5.2)
    assert s < 0.01 and f == pytest.approx(1.0, rel=1e-3)


def test_the_envelope_does_not_depend_on_the_sampling():
    """The rigid exact model's alpha2 with drag (one fast mode, 15.3 n), from rest: the
    envelope at 200 and at 800 points per orbit agrees to 1e-3 (the sampled largest value
    moves by up to 1 - cos(pi / 13) = 3 % of the fast amplitude at 200)."""
    m = tm.Mission(e=0.005)
    cut = band_cut(m.params())
    out = []
    for ppo in (200, 800):
        th, y = tm.history(m.params(), 10, model="exact", points_per_orbit=ppo, drag=m.drag())
        out.append(sum(envelope_peak(y[:, 1], th[-1], cut)))
    assert out[0] == pytest.approx(out[1], rel=1e-3)


def test_the_cut_lies_between_the_rigid_modes():
    p = tm.Mission().params()
    w = tm.modes(p, "exact").omega
    assert w[0] < band_cut(p) < w[1]
    assert band_cut(p) == pytest.approx(math.sqrt(w[0] * w[1]), rel=1e-15)


@pytest.mark.parametrize("x, span, cut", [([1.0], 1.0, 5.0), (np.zeros((3, 3)), 1.0, 5.0),
                                          ([0.0, 1.0], 0.0, 5.0), ([0.0, 1.0], math.nan, 5.0),
                                          ([0.0, 1.0], 1.0, -1.0)])
def test_bad_histories_are_refused_by_name(x, span, cut):
    with pytest.raises(ValueError, match="x must|span must|cut must"):
        bands(x, span, cut)
