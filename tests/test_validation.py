"""Untrusted input (issue 14): every API entry point, the URL query and the CLI parser
either accept a value or refuse it with a message naming the parameter; nothing else
escapes (property-based with hypothesis where the input space is open)."""

import math
import string

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tethermodel as tm
from app.state import QUERY, DashboardState
from tethermodel.asymptotics import approximation_error

P = tm.Params(0.5, 0.05, 0.01, lam=0.015)
BAD_NUMBERS = [float("nan"), float("inf"), True, "0.5", None, [0.5], 1 + 2j]


@pytest.mark.parametrize("name", ["eps_m", "eps_L", "e", "lam"])
def test_params_refuse_what_is_not_a_finite_number(name):
    for bad in BAD_NUMBERS:
        if name == "lam" and bad is None:
            continue  # lam=None: no exact model, valid
        kw = {"eps_m": 0.5, "eps_L": 0.05, "e": 0.01, "lam": 0.015, name: bad}
        with pytest.raises(ValueError, match=name):
            tm.Params(**kw)


@pytest.mark.parametrize("kw", [{"eps_m": 1e308}, {"eps_L": 1e-300}, {"eps_m": 1e-9}])
def test_params_refuse_ratios_whose_coefficients_overflow(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        tm.Params(**{"eps_m": 0.5, "eps_L": 0.05, **kw})


def test_the_extreme_valid_ratios_give_finite_tensions():
    """At the ends of the valid range the reference integration gives finite tensions (or
    a clear IntegrationError), never infinities flagged regular."""
    for eps_m, eps_L in ((1e6, 1e-6), (1e-6, 1e6), (1e6, 1e6), (1e-6, 1e-6)):
        try:
            r = tm.simulate(tm.Params(eps_m, eps_L), 0.01, model="tidal")
        except tm.IntegrationError:
            continue
        assert np.all(np.isfinite(r.tension1)) and np.all(np.isfinite(r.tension2))


@pytest.mark.parametrize("kw, name", [
    ({"rtol": float("nan")}, "rtol"), ({"atol": float("nan")}, "atol"),
    ({"rtol": True}, "rtol"), ({"atol": "1e-9"}, "atol"), ({"rtol": 0.0}, "rtol"),
    ({"orbits": True}, "orbits"), ({"orbits": "2"}, "orbits"),
    ({"points_per_orbit": float("nan")}, "points_per_orbit"),
    ({"y0": (True, 0, 0, 0)}, "y0"), ({"y0": ("0.1", 0, 0, 0)}, "y0"),
    ({"y0": np.zeros((2, 2))}, "y0"), ({"y0": (np.nan, 0, 0, 0)}, "y0"),
])
def test_simulate_and_strobe_refuse_bad_arguments(kw, name):
    kw = {"orbits": 1, **kw}
    orbits = kw.pop("orbits")
    with pytest.raises(ValueError, match=name):
        tm.simulate(P, orbits, **kw)
    if "points_per_orbit" not in kw:
        with pytest.raises(ValueError, match=name):
            tm.strobe(P, 1 if name != "orbits" else orbits, **kw)


def test_wrong_object_types_name_the_parameter():
    m = tm.Mission()
    with pytest.raises(TypeError, match="params"):
        tm.simulate(m, 1)
    with pytest.raises(TypeError, match="params"):
        tm.modes(m, "tidal")
    with pytest.raises(TypeError, match="params"):
        tm.bifurcation(m, [0.0], 2)
    with pytest.raises(TypeError, match="mission"):
        tm.steady_pitch(P)
    with pytest.raises(TypeError, match="drag"):
        tm.simulate(P, 1, drag="on")
    with pytest.raises(TypeError, match="drag"):
        tm.history(P, 1, drag=3.0)


def test_a_mission_where_a_drag_is_expected_is_its_drag():
    """simulate accepts a Mission for drag= as the engine's functions do (its Drag)."""
    m = tm.Mission(e=0.005)
    a = tm.simulate(m.params(), 0.5, model="tidal", drag=m)
    b = tm.simulate(m.params(), 0.5, model="tidal", drag=m.drag())
    np.testing.assert_array_equal(a.alpha2, b.alpha2)


def test_approximation_error_refuses_a_circular_orbit():
    with pytest.raises(ValueError, match="e > 0"):
        approximation_error("eq12", tm.Params(0.5, 0.05, 0.0))


def test_a_batch_too_large_is_refused_before_any_work():
    with pytest.raises(ValueError, match="GiB"):
        tm.bifurcation(P, np.linspace(0, 0.02, 200_000), 1000)
    with pytest.raises(ValueError, match="s of work"):
        tm.parameter_map(P, ("eps_m", np.linspace(0.2, 1, 300)),
                         ("eps_L", np.linspace(0.01, 0.3, 300)), 20000)


def test_a_stalled_integration_stops_naming_the_eccentricity():
    """Near-parabolic orbit: the adaptive integrator would take hours; it stops once it
    needs more than MAX_EVALS_PER_ORBIT evaluations per orbit (counted, not timed)."""
    with pytest.raises(tm.IntegrationError, match=r"e = 0.999 \(near-parabolic"):
        tm.simulate(tm.Params(0.5, 0.02, 0.999), 1, model="tidal")


# -- property-based -------------------------------------------------------------------------

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**30, 10**30),
                    st.booleans(), st.text(max_size=20), st.none(),
                    st.lists(st.floats(), max_size=3))


@settings(max_examples=300, deadline=None)
@given(eps_m=numbers, eps_L=numbers, e=numbers, lam=numbers)
def test_params_accept_or_name_the_refused_field(eps_m, eps_L, e, lam):
    try:
        p = tm.Params(eps_m, eps_L, e, lam)
    except ValueError as exc:
        assert any(n in str(exc) for n in ("eps_m", "eps_L", "e ", "lam"))
        return
    assert all(math.isfinite(v) for v in (p.eps_m, p.eps_L, p.e))


MISSION_FIELDS = ("m1", "eps_m", "M", "length", "eps_L", "perigee_altitude", "e",
                  "tether_diameter", "cd_tether", "cd_probe", "area1")


@settings(max_examples=300, deadline=None)
@given(field=st.sampled_from(MISSION_FIELDS), value=numbers)
def test_mission_accepts_or_names_the_refused_field(field, value):
    try:
        tm.Mission(**{field: value})
    except ValueError as exc:
        # the field itself, or a bound that depends on it (M > (1 + eps_m) m1; the
        # perigee altitude above the tether's length)
        named = str(exc).split(" ")[0]
        assert named == field or named in ("M", "perigee_altitude"), str(exc)


names = st.one_of(st.sampled_from(list(QUERY.values()) + ["bokeh-session-id", "foo"]),
                  st.text(max_size=30))
raw = st.one_of(st.text(max_size=300), st.binary(max_size=300),
                st.text(alphabet=string.digits + "[]{},.-+eE ", max_size=5000),
                st.sampled_from(["true", "[]", "note,note", "²", "①", "1" * 120, "-" * 3000,
                                 " " + "[" * 3000, '["note", "tidal"]', "<script>x</script>"]))
queries = st.dictionaries(names, st.one_of(raw, st.lists(raw, min_size=1, max_size=3)),
                          max_size=8)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(query=queries)
def test_any_url_query_gives_a_valid_state_and_text_messages(query):
    """Whatever the query, apply_query returns plain messages, each naming its parameter,
    and leaves a state whose own query reads back to it without a message."""
    s = DashboardState()
    errors = s.apply_query(query)
    assert all(isinstance(m, str) and len(m) < 2000 for m in errors)
    for m in errors:
        assert m.split(" ")[0] in set(QUERY.values()) | {"unknown"}
    t = DashboardState()
    assert t.apply_query({k: [v] for k, v in _parse(s.query()).items()}) == []
    assert t.query() == s.query()


def _parse(query: str) -> dict:
    import urllib.parse

    return dict(urllib.parse.parse_qsl(query[1:], keep_blank_values=True))


cli_args = st.lists(st.one_of(
    st.sampled_from(["modes", "simulate", "strobe", "bifurcation", "map", "steady", "--eps-m",
                     "--eps-L", "-e", "-H", "--model", "--orbits", "--n", "--n-e",
                     "--probe-altitude", "--atmosphere", "--drag", "--json", "nan", "inf",
                     "-1", "1e308", "0", "true", "tidal", "warp"]),
    st.text(max_size=12)), max_size=6)


@settings(max_examples=200, deadline=None)
@given(argv=cli_args)
def test_the_cli_parser_accepts_or_names_the_problem(argv):
    """The parser (no command run) accepts the arguments or ends with one message."""
    from app.cli import parser
    from tethermodel.cli import CliError

    try:
        args = parser().parse_args(argv)
    except (CliError, SystemExit) as exc:
        assert not isinstance(exc, SystemExit) or exc.code in (0, 2)
        return
    assert callable(args.func)


# issue 30 item 8: the public API's array arguments, drawn from what is not a valid one
NOT_NUMBERS = st.one_of(
    st.text(max_size=8), st.none(), st.booleans(), st.just(float("nan")),
    st.just(float("inf")), st.lists(st.text(max_size=3), min_size=1, max_size=3),
    st.lists(st.lists(st.floats(0, 0.01), min_size=1, max_size=2), min_size=1, max_size=2),
    st.just([]), st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.lists(st.one_of(st.just(float("nan")), st.floats(0, 0.01)), min_size=1, max_size=3)
    .filter(lambda v: any(x != x for x in v)))


def _refuses(call, name: str) -> None:
    """``call()`` raises ValueError or TypeError and its message names ``name``."""
    with pytest.raises((ValueError, TypeError)) as info:
        call()
    assert name in str(info.value), str(info.value)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(NOT_NUMBERS)
def test_array_arguments_refuse_what_is_not_finite_numbers(bad):
    """Every listed API case (issue 30): eccentricities, map axes, release states, altitudes
    and true anomalies that are not finite real numbers of the right shape are refused by a
    ValueError or TypeError naming the argument (never NaN returned silently, never a
    numpy message)."""
    from tethermodel.atmosphere import USSA1976, Exponential

    _refuses(lambda: tm.bifurcation(P, bad, 2, flag_chaos=False), "e_values")
    _refuses(lambda: tm.parameter_map(P, ("eps_m", bad), ("e", [0.0]), 2), "x values")
    _refuses(lambda: tm.parameter_map(P, bad, ("e", [0.0]), 2), "x")
    _refuses(lambda: tm.history(P, 1, y0=bad), "y0")
    if not _finite_numbers(bad):  # (any array of finite numbers is altitudes or anomalies)
        for atm in (USSA1976(), Exponential()):
            _refuses(lambda atm=atm: atm.density(bad), "h")
        _refuses(lambda: tm.approximation("eq12", P, bad), "theta")


def _finite_numbers(value) -> bool:
    """Whether ``value`` is an array of finite real numbers (any shape, empty too)."""
    if isinstance(value, str | bool) or value is None:
        return False
    try:
        arr = np.asarray(value, dtype=float)
    except (ValueError, TypeError):
        return False
    return bool(np.all(np.isfinite(arr)))


@pytest.mark.parametrize("call, name", [
    (lambda: tm.bifurcation(P, "0.01", 5), "e_values"),
    (lambda: tm.bifurcation(P, [], 5), "e_values"),
    (lambda: tm.bifurcation(P, [[0.01]], 5), "e_values"),
    (lambda: tm.bifurcation(P, [1.0], 5), "e_values"),
    (lambda: tm.parameter_map(P, "eps_m", ("e", [0.0]), 5), "x"),
    (lambda: tm.history(P, 1, y0=(0, 0, 0)), "y0"),
    (lambda: tm.Mission(eps_m=1e308), "eps_m"),
])
def test_the_issues_cases_are_refused_naming_the_argument(call, name):
    _refuses(call, name)
