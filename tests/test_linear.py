"""Eigenmodes, resonance and the analytic approximations (issue 2)."""

import numpy as np
import pytest

import tethermodel as tm
from tethermodel.asymptotics import approximation, approximation_error, ratio_eq11
from tethermodel.linear import modes, modes_approx, resonance_eps_L

from .conftest import LAM


@pytest.mark.parametrize("model", tm.MODELS)
@pytest.mark.parametrize("j", [0, 1])
def test_small_amplitude_numerics_follow_each_mode(model, j):
    """Started on mode j with 1e-5 rad, the motion is v_j cos(omega_j theta) to O(amp^2)."""
    p = tm.Params(0.5, 0.1, 0.0, lam=LAM)
    m = modes(p, model)
    amp = 1e-5
    r = tm.simulate(p, 3, model=model, y0=(amp, amp * m.ratio[j], 0, 0))
    c = amp * np.cos(m.omega[j] * r.theta)
    scale = amp * max(1, abs(m.ratio[j]))
    assert np.max(np.abs(r.alpha1 - c)) < 1e-3 * scale
    assert np.max(np.abs(r.alpha2 - m.ratio[j] * c)) < 1e-3 * scale


def test_tidal_modes_closed_form():
    """docs/model.md Sec. 5: omega1 = sqrt(3), mode (1, 1); omega2^2 = 3 (1+eL)(1+eps+eps eL)/eL."""
    for eps, eL in [(0.2, 0.01), (0.5, 0.05), (1.0, 0.3), (2.0, 1.0)]:
        m = modes(tm.Params(eps, eL), "tidal")
        assert m.omega[0] == pytest.approx(np.sqrt(3), rel=1e-12)
        assert m.ratio[0] == pytest.approx(1.0, rel=1e-10)
        assert m.omega[1] ** 2 == pytest.approx(3 * (1 + eL) * (1 + eps + eps * eL) / eL,
                                                rel=1e-12)


def test_exact_modes_approach_tidal_first_order_in_lam():
    p = tm.Params(0.5, 0.05)
    d = [modes(p.replace(lam=lam), "exact").omega[0] - np.sqrt(3) for lam in (1e-2, 1e-3)]
    assert 9 < d[0] / d[1] < 11
    assert modes(p.replace(lam=100 / 6600), "exact").omega[0] == pytest.approx(1.759, abs=2e-3)


def test_note_linear_equals_note_at_e0():
    p = tm.Params(0.7, 0.08)
    np.testing.assert_allclose(modes(p, "note").omega, modes(p, "note-linear").omega, rtol=1e-12)


def test_modes_approx_second_order_error_in_eps_L():
    """Eqs. (8)-(9) are first-order expansions: relative error O(eps_L^2)."""
    errs = []
    for eL in (0.01, 0.005):
        p = tm.Params(0.5, eL)
        m, a = modes(p, "note"), modes_approx(p)
        errs.append(np.r_[np.abs(a.omega / m.omega - 1), np.abs(a.ratio / m.ratio - 1)])
    np.testing.assert_array_less(3.5, errs[0] / errs[1])
    np.testing.assert_array_less(errs[0] / errs[1], 4.5)


def test_note_slow_mode_ratio_is_four():
    """The Note's "4:1" holds for its own model at small eps_L (Eq. (9))."""
    assert modes(tm.Params(0.5, 0.01), "note").ratio[0] == pytest.approx(4.0, rel=0.05)


@pytest.mark.xfail(reason="model.md D16: with consistent gravity the slow mode is a rigid "
                   "(1, 1) swing at exactly sqrt(3); the Note's 4:1 and omega1 < sqrt(3) are "
                   "artefacts of its truncated potential (D4)", strict=True)
def test_note_claim_ratio_four_in_consistent_model():
    m = modes(tm.Params(0.5, 0.01), "tidal")
    assert m.ratio[0] == pytest.approx(4.0, rel=0.05) and m.omega[0] < np.sqrt(3) - 1e-6


def test_resonance_exact_root_is_det_zero():
    for eps in (0.2, 0.5, 1.0):
        x = resonance_eps_L(eps)
        w = modes(tm.Params(eps, x), "note-linear").omega
        assert min(abs(w - 1)) < 1e-10
    assert resonance_eps_L(1.0) == pytest.approx(0.531, abs=1e-3)  # docs/model.md Sec. 5, D14
    assert resonance_eps_L(1.0, order="first") == pytest.approx(4 / 15)


@pytest.mark.xfail(reason="model.md D14: the Note's 0.26 is a first-order expansion artefact; the "
                   "exact root of its own linear model is eps_L = 0.531 at eps_m = 1", strict=True)
def test_note_resonance_value():
    assert resonance_eps_L(1.0) == pytest.approx(0.26, abs=0.01)


def test_eq11_is_the_zero_order_balance_of_eq5_row_2():
    """Eq. (11) at e = 0.1: with alpha2 = ratio alpha1, row 2 of Eq. (5) times eps_L (the
    force on the light lower probe) vanishes to O(eps_L) at every anomaly, while the
    circular-orbit ratio 4 leaves an O(e) residual (it would pass an e = 0 test)."""
    from tethermodel.eom import accelerations

    for theta in np.linspace(0, 2 * np.pi, 7):
        res = {}
        for eL in (1e-5, 1e-6):
            p = tm.Params(0.5, eL, 0.1)
            k = 1 + p.e * np.cos(theta)

            def row2(ratio, p=p, k=k, theta=theta):  # eps_L k alpha2'' of Eq. (5)
                y = np.array([0.01, 0.01 * ratio, 0.0, 0.0])
                return p.eps_L * k * accelerations("note-linear", p, theta, y)[1]

            res[eL] = row2(ratio_eq11(p, theta))
            if abs(np.cos(theta)) > 0.1:
                assert abs(row2(4.0)) > 1e-4  # (1 + eps) e |cos| 3 alpha1 / k
        assert abs(res[1e-5]) < 1e-5  # O(eps_L): eps_L (eps alpha1 + 2 e ...) terms
        assert res[1e-5] == pytest.approx(10 * res[1e-6], rel=1e-3)  # linear in eps_L


def test_eq12_alpha1_solves_single_tether_to_second_order_in_e():
    errs = []
    for e in (0.01, 0.005):
        th, a = tm.dumbbell(e, 1)
        errs.append(np.max(np.abs(approximation("eq12", tm.Params(0.5, 0.05, e), th)[0] - a)))
    assert 3.5 < errs[0] / errs[1] < 4.5


def _initial_rates(name, p):
    h = 1e-6
    a0 = np.array(approximation(name, p, [0.0, h]))
    return (a0[:, 1] - a0[:, 0]) / h


def test_zero_initial_conditions_of_solutions():
    p = tm.Params(0.5, 0.05, 0.01)
    for name in ("eq12", "eq13-D12", "corrected", "dumbbell"):
        a = np.array(approximation(name, p, 0.0))
        assert np.all(a == 0)
    # D12 restores alpha1'(0) = 0 to the order of the expansion, O(e eps_L^2)
    assert abs(_initial_rates("eq13-D12", p)[0]) < 10 * p.e * p.eps_L**2


@pytest.mark.xfail(reason="model.md D12: Eq. (13) as printed lacks a factor eps_m in alpha1's "
                   "eps_L term and violates alpha1'(0) = 0", strict=True)
def test_eq13_as_printed_starts_at_rest():
    p = tm.Params(0.5, 0.05, 0.01)
    assert abs(_initial_rates("eq13", p)[0]) < 10 * p.e * p.eps_L**2


def test_forced_response_expands_to_corrected_sin_amplitudes():
    """The sin(theta) amplitudes of the corrected solution (docs/model.md Sec. 6) are the O(eps_L)
    expansion of the exact forced response of Eq. (5): difference O(eps_L^2)."""
    d = []
    eps = 0.5
    for eL in (0.02, 0.01):
        p = tm.Params(eps, eL, 0.01)
        exact = np.array(approximation("forced", p, np.pi / 2)) / p.e
        g = eL / (1 + eps)
        notes = np.array([1 + 4.5 * eps * g, 4 + (6 + 15 * eps) * g])
        d.append(np.abs(exact - notes))
    np.testing.assert_array_less(3.5, d[0] / d[1])
    np.testing.assert_array_less(d[0] / d[1], 4.5)


@pytest.mark.parametrize("eL", [0.05, 0.025])
def test_corrected_solution_error_as_stated(eL):
    """docs/model.md Sec. 6: over 10 orbits at e = 0.01 the corrected solution is within 1-2% of the
    numerics of Eq. (5), while (12) is off by tens of percent."""
    p = tm.Params(0.5, eL, 0.01)
    c = approximation_error("corrected", p, 10)
    assert c["rel1"] <= 0.02 and c["rel2"] <= 0.02
    e12 = approximation_error("eq12", p, 10)
    assert e12["rel1"] > 10 * c["rel1"] and e12["rel2"] > 10 * c["rel2"]


def test_corrected_error_falls_with_e():
    """The 1-2% is the O(e) floor: halving e lowers the error (toward its O(eps_L^2) part)."""
    r = [approximation_error("corrected", tm.Params(0.5, 0.025, e), 10)["rel1"]
         for e in (0.01, 0.005)]
    assert r[1] < 0.6 * r[0]


@pytest.mark.xfail(reason="model.md D13: the numerators of Eq. (10) are not reproducible with the "
                   "normalisation of Eq. (9)", strict=True)
def test_eq10_is_the_forced_response():
    p = tm.Params(0.5, 0.05, 0.01)
    t = np.linspace(0, 20, 50)
    np.testing.assert_allclose(approximation("eq10", p, t), approximation("forced", p, t),
                               rtol=0.05, atol=1e-6)


def test_approximation_name_checked():
    with pytest.raises(ValueError, match="approximation must be one of"):
        approximation("eq99", tm.Params(0.5, 0.05), 0.0)
