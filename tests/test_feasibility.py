"""Feasibility in SI (issue 16): a sweep judged by stated limits, consistent with the runs
it summarises."""

import math

import numpy as np
import pytest

import tethermodel as tm
from tethermodel.feasibility import SAMPLES_PER_PERIOD


def test_the_sweep_is_monotone_and_its_verdict_follows_its_numbers():
    """Default mission, consistent model, released at the drag equilibrium: the steady
    pitch grows as the probe goes down, pass flips to fail once, the lowest passing
    altitude is the last row before the first failure, and every verdict is the limits
    applied to the row's own numbers."""
    f = tm.feasibility(tm.Mission(e=0.002), max_pitch_deg=15.0, top=140e3, bottom=100e3,
                       step=4e3)
    alts = [r.probe_altitude for r in f.rows]
    assert alts == pytest.approx(list(np.arange(140, 99, -4)))
    steady = [r.alpha1_steady for r in f.rows]
    assert all(b > a for a, b in zip(steady, steady[1:], strict=False))
    passed = [r.passed for r in f.rows]
    assert passed[0] and not passed[-1] and passed == sorted(passed, reverse=True)
    assert f.lowest == alts[passed.index(False) - 1]
    for r in f.rows:
        assert r.passed == (max(r.peak1, r.peak2) <= 15.0 and r.tension2[0] > 0), r
        assert r.passed == (r.reason == "")
        assert r.altitude2[1] <= r.altitude2[0] + 1e-9 or r.altitude2[2] >= r.altitude2[0]
    assert "15 deg" in f.criterion and "tidal" in f.criterion


def test_a_row_equals_the_scipy_reference_run():
    """One altitude against the scipy reference (tethermodel.simulate, DOP853 at rtol 1e-10)
    on the same samples: peaks, swings about the equilibrium and tension extremes agree
    to 1e-6 (the engine's 1e-8 rad against the reference)."""
    m = tm.Mission(e=0.005).with_probe_altitude(120e3)
    f = tm.feasibility(m, start="rest", orbits=5, top=120e3, bottom=120e3)
    row = f.rows[0]
    p, d = m.params(), m.drag()
    ppo = max(100, math.ceil(SAMPLES_PER_PERIOD * max(tm.modes(p, "tidal").omega)))
    r = tm.simulate(p, 5, model="tidal", drag=d, points_per_orbit=ppo, rtol=1e-10,
                    atol=1e-12)
    assert row.peak1 == pytest.approx(np.degrees(np.max(np.abs(r.alpha1))), rel=1e-6)
    assert row.peak2 == pytest.approx(np.degrees(np.max(np.abs(r.alpha2))), rel=1e-6)
    eq = tm.steady_pitch(m)
    assert row.swing2 == pytest.approx(np.degrees(np.max(np.abs(r.alpha2 - eq.alpha2))),
                                       rel=1e-6)
    t2 = r.tension2 * m.tension_unit
    assert row.tension2 == pytest.approx((t2.min(), t2.max()), rel=1e-6)


def test_the_note_model_fails_higher_than_consistent_physics():
    """From rest (the Note's own start): the Note's model breaks the 20 deg limit at the
    Note's 130 km (its lower link swings about four times more, issue 16: 20.9 deg), 10 km
    or more above where consistent physics stops passing."""
    kw = {"start": "rest", "top": 140e3, "bottom": 110e3, "step": 2e3}
    note, tidal = (tm.feasibility(tm.Mission(), model, **kw) for model in ("note", "tidal"))
    assert 130 < note.lowest and note.lowest >= tidal.lowest + 10
    assert "peak |alpha2|" in next(r.reason for r in note.rows if not r.passed)


def test_limits_are_checked():
    m = tm.Mission()
    for kw, name in (({"max_pitch_deg": 0.0}, "max_pitch_deg"), ({"start": "fast"}, "start"),
                     ({"min_tension_fraction": 1.5}, "min_tension_fraction"),
                     ({"bottom": 80e3}, "bottom"), ({"step": 1.0}, "altitudes"),
                     ({"orbits": 0}, "orbits"), ({"model": "note-linear"}, "model")):
        with pytest.raises(ValueError, match=name):
            tm.feasibility(m, **kw)
