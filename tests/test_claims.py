"""The claims table: every row complete, each verdict following from its numbers, and the
numbers behind the new rows re-derived by other routes."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tethermodel as tm
from tethermodel.claims import COLUMNS, MODELS, TREND_ORBITS

DEG = 180 / math.pi


# every test reads the claims of one mission (about 30 s): the slow lane
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def rows():
    return tm.claims(tm.Mission(e=0.005))


def _row(rows, start: str) -> list[dict]:
    found = [r for r in rows if r["claim"].startswith(start)]
    assert found, start
    return found


def test_every_row_has_the_notes_value_the_three_models_and_a_unit(rows):
    assert len(rows) >= 13
    for r in rows:
        assert set(COLUMNS) <= set(r)
        assert r["stated"] and r["unit"] and r["verdict"]
        assert all(isinstance(r[k], float) for k in ("note_model", "consistent",
                                                       "exact_gravity"))


def test_the_skipped_claims_are_there(rows):
    """The claims the table skipped before (issue 16)."""
    for start in ("a single-probe tether is preferable", "the ratio alpha2/alpha1 becomes "
                  "larger at low altitudes", "Fig. 2: increasing eps_L", "Fig. 2: increasing "
                  "eps_m", "drag's effect is amplified at low eccentricity"):
        _row(rows, start)


def _expected(values: dict, test) -> str:
    yes = [k for k in MODELS if test(values[k])]
    return ("holds for every model" if len(yes) == 3 else
            "does not hold for any model" if not yes else "holds for")


@pytest.mark.parametrize("start, test", [
    ("Fig. 2: increasing eps_L", lambda x: x > 1.05),
    ("Fig. 2: increasing eps_m", lambda x: x < 0.95),
    ("drag's effect is amplified", lambda x: x > 1),
    ("drag makes the lower probe pitch more", lambda x: x > 1),
])
def test_each_verdict_follows_from_the_numbers_beside_it(rows, start, test):
    for r in _row(rows, start):
        values = {"note": r["note_model"], "tidal": r["consistent"],
                  "exact": r["exact_gravity"]}
        assert r["verdict"].startswith(_expected(values, test)), r


def test_the_consistent_models_forced_swing_does_not_depend_on_eps_L(rows):
    """Without drag the consistent model's slow response to the eccentricity is the rigid
    dumbbell's, whatever the lower link: the eps_L trend of Fig. 2 is absent (ratio 1 to
    the 5% band), while the Note's model shows it."""
    r = _row(rows, "Fig. 2: increasing eps_L")[0]
    assert "without drag" in r["claim"]
    assert abs(r["consistent"] - 1) < 0.05 and abs(r["exact_gravity"] - 1) < 0.05
    assert r["note_model"] > 1.05


def test_the_notes_eps_L_trend_agrees_with_scipy(rows):
    """The Note's-model number of the eps_L trend (engine peaks over 40 orbits from rest)
    against scipy's DOP853 time histories sampled at 2000 points per orbit: the same ratio
    to 1% (the engine's peak sampling is within 0.8%)."""
    m = tm.Mission(e=0.005)
    p = m.params()
    peak = [np.max(np.abs(tm.simulate(p.replace(eps_L=x), TREND_ORBITS, model="note",
                                      points_per_orbit=2000).alpha2)) for x in (0.02, 0.1)]
    r = _row(rows, "Fig. 2: increasing eps_L")[0]
    assert r["note_model"] == pytest.approx(peak[1] / peak[0], rel=0.01)


def test_the_low_altitude_ratio_comes_from_the_feasibility_sweep(rows):
    """The ratio at the lowest passing altitude is that sweep row's peak alpha2 / alpha1."""
    f = tm.feasibility(tm.Mission(e=0.005), "tidal", start="rest", orbits=20)
    low = min((r for r in f.rows if r.passed), key=lambda r: r.probe_altitude)
    r = _row(rows, "the ratio alpha2/alpha1 becomes larger")[0]
    assert r["consistent"] == pytest.approx(low.peak2 / low.peak1, rel=1e-12)
    assert f"{low.peak2 / low.peak1:.2f}" in r["verdict"]


def test_released_assumptions_rows_follow_from_their_numbers(rows):
    """Issue 17 item 5: the lumped tether beside the rigid models, and a verdict computed
    from the rows' own columns, like for like (issue 26): the error of the rigid model with
    the lumped tether's exact gravity, relative to the lumped figure, each with its
    resolution estimate."""
    changes = []
    for r in _row(rows, "massless inelastic tether:"):
        assert all(math.isfinite(r[k]) for k in ("consistent", "exact_gravity", "lumped"))
        assert math.isnan(r["note_model"])
        assert "resolution" in r["verdict"]
        changes.append(abs(r["exact_gravity"] / r["lumped"] - 1))
    assert len(changes) == 6  # peaks without and with drag, steady pitch: both angles
    verdict = _row(rows, "releasing the assumptions has small effects")[0]
    assert verdict["lumped"] == pytest.approx(max(changes), rel=1e-12)
    assert verdict["verdict"].startswith("holds" if max(changes) <= 0.1 else "does not hold")
    roll = {r["claim"]: r["lumped"] for r in _row(rows, "planar motion: roll")}
    assert roll[next(k for k in roll if k.endswith("inclination 0 deg"))] == 0
    assert all(v > 0 for k, v in roll.items() if not k.endswith("inclination 0 deg"))
    stretch = _row(rows, "inelastic tether: static stretch")[0]["lumped"]
    # closed-forms.md Sec. 3: 150-200 m under about 125 N (plus the tether)
    assert 100 < stretch < 250
