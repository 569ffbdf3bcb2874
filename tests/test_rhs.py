"""The engine's right-hand side against the scipy reference's, pointwise (issue 15).

The engine compiles :mod:`tethermodel.rhs` with its own sine, cosine and exponential
(polynomials, for vectorised loops) and its own density-table lookup; the reference
(:mod:`tethermodel.eom`, :mod:`tethermodel.drag`) calls the same leaves with numpy's. So
the two agree to rounding: 1e-13, a hundred times the polynomials' error bound (1e-15,
held in test_engine), which leaves room for the amplification by the mass matrix's
inverse and nothing for a wrong term (a wrong coefficient anywhere changes a rate by at
least the size of that term, 1e-8 or more for the states drawn here).
"""

import math
import warnings
from decimal import Decimal, getcontext

import numpy as np
import pytest

import tethermodel as tm
from tethermodel import engine
from tethermodel.drag import phi1, phi2
from tethermodel.eom import accelerations

TOL = 1e-13
N = 1000


def _cases(rng, n, lam: bool):
    """n random (Params, state, theta): mass and length ratios over the dashboard's range,
    e up to 0.3, angles within +-80 deg and rates within +-2."""
    with warnings.catch_warnings():  # states of the equations: no planet, no surface
        warnings.simplefilter("ignore", tm.params.BelowSurfaceWarning)
        ps = [tm.Params(rng.uniform(0.05, 2.0), rng.uniform(0.005, 0.5), rng.uniform(0, 0.3),
                        lam=rng.uniform(0.001, 0.05) if lam else None) for _ in range(n)]
    ys = np.column_stack([rng.uniform(-1.4, 1.4, (n, 2)), rng.uniform(-2, 2, (n, 2))])
    return ps, ys


@pytest.mark.parametrize("model", tm.MODELS)
def test_engine_rates_equal_eom_without_drag(model):
    rng = np.random.default_rng(15)
    for theta in rng.uniform(-math.pi, math.pi, 10):  # 10 anomalies x 100 states
        ps, ys = _cases(rng, N // 10, lam=True)
        fast = engine.rates(ps, theta, ys, model=model)
        ref = np.array([accelerations(model, p, theta, y) for p, y in zip(ps, ys, strict=True)])
        np.testing.assert_array_equal(fast[:, :2], ys[:, 2:])
        np.testing.assert_allclose(fast[:, 2:], ref, rtol=TOL, atol=TOL)


@pytest.mark.parametrize("model", tm.MODELS)
def test_engine_rates_equal_eom_with_drag(model):
    """With drag, the engine's table lookup, exponential and phi integrals against
    Drag.forces: one mission (one density table), probes from 90 to 250 km."""
    rng = np.random.default_rng(16)
    for theta in rng.uniform(-math.pi, math.pi, 10):
        n = N // 10
        ms = [tm.Mission(eps_m=rng.uniform(0.1, 2.0), eps_L=rng.uniform(0.01, 0.3),
                         e=rng.uniform(0, 0.02)) for _ in range(n)]
        ps, drags = [m.params() for m in ms], [m.drag() for m in ms]
        ys = np.column_stack([rng.uniform(-1.4, 1.4, (n, 2)), rng.uniform(-2, 2, (n, 2))])
        fast = engine.rates(ps, theta, ys, model=model, drags=drags)
        ref = []
        for p, d, y in zip(ps, drags, ys, strict=True):
            q1, q2, _, _ = d.forces(p, theta, y)
            ref.append(accelerations(model, p, theta, y, q1, q2))
        q = np.array([d.forces(p, theta, y)[:2] for p, d, y in zip(ps, drags, ys, strict=True)])
        assert np.abs(q).max() > 1e-6  # the drag terms are in play
        np.testing.assert_allclose(fast[:, 2:], np.array(ref), rtol=TOL, atol=TOL)


def test_an_unknown_model_is_refused_everywhere():
    p = tm.Params(0.5, 0.05, 0.01)
    for call in (lambda: engine.rates([p], 0.0, [[0, 0, 0, 0]], model="tidal2"),
                 lambda: accelerations("tidal2", p, 0.0, np.zeros(4)),
                 lambda: tm.eom.tensions("tidal2", p, 0.0, np.zeros(4), (0.0, 0.0))):
        with pytest.raises(ValueError, match="model"):
            call()


def test_the_kernels_refuse_an_id_that_no_branch_handles():
    """The kernels' branches name each id of the registry (tethermodel.models); any other
    id stops a kernel before it starts, instead of falling through to some field."""
    known = {m.kernel_id for m in tm.models.REGISTRY.values()}
    assert known == set(range(len(tm.models.GRAVITIES) + 1))  # every field, and Eq. (5)
    for model in known:
        engine._known(model)
    n = 1
    D, lnf = engine._drag_arrays([None], n)
    Q = np.ascontiguousarray(engine._case_rows([tm.Params(0.5, 0.05, 0.01, lam=0.01)]).T)
    for model in (-1, max(known) + 1):
        with pytest.raises(ValueError, match="no model of this id"):
            engine._known(model)
        with pytest.raises(ValueError, match="no model of this id"):
            engine._rates_at(model, False, Q, np.ascontiguousarray(D.T), lnf,
                             np.zeros((4, n)), 0.0, 1.0)


def test_a_model_added_to_the_registry_is_one_entry(monkeypatch):
    """A new model of an existing field is one entry of the registry: the reference, the
    engine, the tensions and the integrators then give it that field's numbers, bit for
    bit (here a copy of the tidal model under another name)."""
    copy = tm.models.Model("tidal-copy", "a copy", "copy", "tidal", "nonlinear", "consistent")
    monkeypatch.setitem(tm.models.REGISTRY, copy.name, copy)
    m = tm.Mission(e=0.01)
    p, d = m.params(), m.drag()
    y = np.array([0.3, -0.2, 0.1, 0.4])
    for theta in (0.0, 1.0, 2.5):
        assert accelerations(copy.name, p, theta, y) == accelerations("tidal", p, theta, y)
        np.testing.assert_array_equal(tm.eom.tensions_along(copy.name, p, theta, y, d),
                                      tm.eom.tensions_along("tidal", p, theta, y, d))
        np.testing.assert_array_equal(engine.rates([p], theta, [y], model=copy.name, drags=[d]),
                                      engine.rates([p], theta, [y], model="tidal", drags=[d]))
    np.testing.assert_array_equal(tm.strobe(p, 3, model=copy.name, drag=d),
                                  tm.strobe(p, 3, model="tidal", drag=d))
    np.testing.assert_array_equal(tm.modes(p, copy.name).omega, tm.modes(p, "tidal").omega)
    runs = [engine.run_batch([p], 3, model=k, drags=[d], tensions=True)[0]
            for k in (copy.name, "tidal")]
    for field in ("states", "amax", "lyapunov", "tension_min", "tension_max"):
        np.testing.assert_array_equal(getattr(runs[0], field), getattr(runs[1], field))


def _phi_exact(x: float) -> tuple[float, float]:
    """phi1, phi2 in 50-digit decimal arithmetic (an independent reference)."""
    getcontext().prec = 50
    d = Decimal(x)
    m = (-d).exp() - 1
    return float(-m / d), float((d + m) / (d * d))


def test_engine_phis_equal_drag_phis_and_the_exact_values():
    """Around the series switches (1e-4 for phi1, 1e-3 for phi2) and over the range the
    drag terms use (|x| = L c / H up to 50): the engine's phis equal drag.phi1/phi2 to
    1e-13 (phi2 plus its cancellation, below), and both match 50-digit values to their
    truncation bounds (the first omitted series terms, x^3/24 and x^3/120, at the
    switches: 4.2e-14 and 8.4e-12 absolute; a wrong series coefficient errs by 1e-9 or
    more there)."""
    rng = np.random.default_rng(17)
    xs = np.concatenate([s * np.array([0.999e-4, 1.001e-4, 0.999e-3, 1.001e-3, 1e-6, 1e-8])
                         for s in (1, -1)] + [rng.uniform(-50, 50, 200),
                                              np.geomspace(1e-7, 1, 50)])
    for x in xs:
        f1, f2 = engine._phis(x)
        e1, e2 = _phi_exact(float(x))
        assert f1 == pytest.approx(float(phi1(x)), rel=TOL, abs=TOL)
        # phi2 = (x + expm1(-x)) / x^2 cancels: each expm1's rounding (1.1e-16 |x|) becomes
        # 1.1e-16 / |x| in phi2, and the two expm1s (polynomial, libm) round apart
        assert f2 == pytest.approx(float(phi2(x)), rel=TOL, abs=TOL + 2.5e-16 / abs(x))
        # truncation (absolute) plus rounding (phi2's exact form loses digits as 1/x)
        assert abs(f1 - e1) <= 4.3e-14 + 1e-15 * abs(e1)
        assert abs(f2 - e2) <= 8.5e-12 + 1e-15 * abs(e2) / min(abs(x), 1.0)
