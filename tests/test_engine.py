"""Fast engine vs the scipy reference (issue 4)."""

from dataclasses import replace

import numba
import numpy as np
import pytest

import tethermodel as tm
from tethermodel.engine import (
    BLOCK,
    MIN_CHUNK,
    MIN_STEPS,
    STEP_PHASE,
    VECTOR,
    _costs,
    _plan,
    fastest_mode,
    run_batch,
    steps_per_orbit,
)
from tethermodel.maps import bifurcation, bifurcation_drag_pair, history, parameter_map
from tethermodel.mission import Mission

from .conftest import LAM


@pytest.mark.slow
@pytest.mark.parametrize("model", tm.MODELS)
def test_engine_matches_dop853_200_orbits_small_eps_L(model):
    """Issue 4: perigee states within 1e-6 rad of DOP853 at rtol 1e-11, eps_L = 0.01."""
    p = tm.Params(0.5, 0.01, 0.01, lam=LAM)
    ref = tm.strobe(p, 200, model=model, rtol=1e-11, atol=1e-13)
    res, _ = run_batch([p], 200, model=model)
    assert res.regular[0]
    assert np.max(np.abs(res.states[0, :, :2] - ref[:, :2])) < 1e-6


@pytest.mark.parametrize("model", tm.NONLINEAR_MODELS)
def test_engine_matches_reference_with_drag(model):
    m = Mission(eps_L=0.05, e=0.002)
    p, d = m.params(), m.drag()
    ref = tm.strobe(p, 3, model=model, drag=d, rtol=1e-11, atol=1e-13)
    res, _ = run_batch([p], 3, model=model, drags=[d])
    assert np.max(np.abs(res.states[0, :, :2] - ref[:, :2])) < 1e-6
    assert np.max(np.abs(ref[1:, 0])) > 1e-2  # drag really acted


def test_bifurcation_with_mission_drag_matches_reference():
    m = Mission(eps_L=0.05)
    b = bifurcation(m.params(), [0.0, 0.004], 2, model="tidal", drag=m)
    for i, e in enumerate((0.0, 0.004)):
        me = Mission(eps_L=0.05, e=e)
        ref = tm.strobe(me.params(), 2, model="tidal", drag=me.drag(), rtol=1e-11, atol=1e-13)
        assert np.max(np.abs(b.states[i, :, :2] - ref[:, :2])) < 1e-6


def test_drag_pair_equals_separate_runs():
    m = Mission(eps_L=0.05)
    es = [0.0, 0.003, 0.006]
    off, on = bifurcation_drag_pair(m.params(), es, 5, m)
    assert np.array_equal(off.states, bifurcation(m.params(), es, 5).states)
    assert np.array_equal(on.states, bifurcation(m.params(), es, 5, drag=m).states)
    assert np.array_equal(on.lyapunov, bifurcation(m.params(), es, 5, drag=m).lyapunov)
    alone, = bifurcation_drag_pair(m.params(), es, 5, m, settings=(True,))
    assert np.array_equal(alone.states, on.states)
    assert np.array_equal(alone.lyapunov, on.lyapunov)
    for bad in ((), [True], (1,), "on"):
        with pytest.raises(TypeError, match="settings"):
            bifurcation_drag_pair(m.params(), es, 5, m, settings=bad)


def test_batch_equals_alone():
    """Bit for bit: in a batch of 9 a case runs in the vectorised loop body, alone in the
    scalar remainder loop; shadows and amax too."""
    ps = [tm.Params(0.5, 0.05, e) for e in np.linspace(0, 0.02, 9)]
    batch, _ = run_batch(ps, 30, model="note", nsteps=64)
    alone, _ = run_batch(ps[1:2], 30, model="note", nsteps=64)
    assert np.array_equal(batch.states[1], alone.states[0])
    assert np.array_equal(batch.amax[1], alone.amax[0])
    assert batch.lyapunov[1] == alone.lyapunov[0]


def test_a_padded_chunk_gives_each_case_its_own_bits():
    """A chunk of 11 cases runs padded to 16 (copies of its last case, VECTOR): every case,
    the last one too, gives the bits it gives alone (unpadded, in the scalar loops), its
    history, peaks and tracked tensions included, and no padding reaches the outputs."""
    m = Mission(eps_L=0.05, e=0.002)
    ps = [replace(m, eps_m=a).params() for a in np.linspace(0.3, 1.0, 11)]
    ds = [replace(m, eps_m=a).drag() for a in np.linspace(0.3, 1.0, 11)]
    assert len(ps) > VECTOR and len(ps) % VECTOR
    batch, hist = run_batch(ps, 3, drags=ds, history_every=4, nsteps=64, tensions=True)
    assert hist.shape[0] == batch.states.shape[0] == len(ps)
    for i in (0, 5, len(ps) - 1):
        alone, h = run_batch(ps[i:i + 1], 3, drags=ds[i:i + 1], history_every=4, nsteps=64,
                             tensions=True)
        assert np.array_equal(batch.states[i], alone.states[0])
        assert np.array_equal(hist[i], h[0])
        assert np.array_equal(batch.amax[i], alone.amax[0])
        assert np.array_equal(batch.tension_min[i], alone.tension_min[0])
        assert np.array_equal(batch.tension_max[i], alone.tension_max[0])


def test_history_of_a_batch_mixing_drag_and_no_drag():
    """Drag and drag-free cases run as separate groups; each case's history is its own."""
    m = Mission(eps_L=0.05, e=0.002)
    p, d = m.params(), m.drag()
    _, both = run_batch([p, p], 2, drags=[None, d], history_every=4, nsteps=64)
    _, free = run_batch([p], 2, history_every=4, nsteps=64)
    _, dragged = run_batch([p], 2, drags=[d], history_every=4, nsteps=64)
    assert both.shape == (2, 2 * 64 // 4 + 1, 4)
    assert np.array_equal(both[0], free[0]) and np.array_equal(both[1], dragged[0])
    assert not np.allclose(both[0], both[1])


def test_thread_count_does_not_change_results():
    ps = [tm.Params(0.5, 0.05, e) for e in np.linspace(0, 0.05, 8)]
    n = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one, _ = run_batch(ps, 20, model="tidal")
    finally:
        numba.set_num_threads(n)
    many, _ = run_batch(ps, 20, model="tidal")
    assert np.array_equal(one.states, many.states)


def test_one_launch_runs_every_group_as_alone():
    """All groups of a batch (step counts, drag and no drag, shadows) share one launch,
    cut into chunks over the threads: each case still gives the bits it gives alone, its
    tracked tension range too."""
    m = Mission(eps_L=0.05, e=0.004)
    ps = [replace(m, eps_m=a, eps_L=b) for a in (0.3, 1.0) for b in (0.01, 0.02, 0.1)]
    cases = [(q.params(), q.drag()) for q in ps] * 50 + [(q.params(), None) for q in ps]
    P, D = [c[0] for c in cases], [c[1] for c in cases]
    batch, _ = run_batch(P, 3, drags=D, tensions=True)
    assert len(set(batch.steps_per_orbit)) >= 3 and len(P) > BLOCK
    for i in (0, 1, 2, 5, len(P) - 6, len(P) - 4, len(P) - 1):
        alone, _ = run_batch(P[i:i + 1], 3, drags=D[i:i + 1], tensions=True)
        assert np.array_equal(batch.states[i], alone.states[0])
        assert batch.lyapunov[i] == alone.lyapunov[0]
        assert np.array_equal(batch.tension_min[i], alone.tension_min[0])
        assert np.array_equal(batch.tension_max[i], alone.tension_max[0])


def test_one_thread_of_work_runs_in_the_calling_thread(monkeypatch):
    """A batch whose plan gives all its work to one thread runs without a parallel launch
    (the serial kernel); a batch with work for two threads launches; both give the same
    bits for the same case."""
    import tethermodel.engine as E

    if numba.get_num_threads() < 2:
        pytest.skip("needs two numba threads")  # CI and this machine have two cores
    m = Mission()
    p, d = m.params(), m.drag()

    def refuse(*args):
        raise AssertionError("the other kernel ran")

    monkeypatch.setattr(E, "_run", refuse)
    alone, _ = run_batch([p], 3, drags=[d])
    monkeypatch.undo()
    monkeypatch.setattr(E, "_run_serial", refuse)
    batch, _ = run_batch([p] * (2 * MIN_CHUNK), 3, drags=[d] * (2 * MIN_CHUNK))
    for states in batch.states:
        assert np.array_equal(states, alone.states[0])


def test_plan_covers_each_case_once_in_even_shares():
    ns = np.repeat([48, 48, 64, 96], [300, 40, 8, 16])
    drag = np.repeat([0, 1, 1, 1], [300, 40, 8, 16]).astype(bool)
    plan = _plan(ns, drag, 40, 2)
    chunks = [c for t in plan for c in t if c[1] > c[0]]
    assert sorted(i for lo, hi, _, _ in chunks for i in range(lo, hi)) == list(range(ns.size))
    for lo, hi, steps, d in chunks:
        assert np.all(ns[lo:hi] == steps) and np.all(drag[lo:hi] == d)
        assert hi - lo <= BLOCK
        group = np.sum((ns == steps) & (drag == d))
        assert hi - lo >= min(MIN_CHUNK, group)
    cost = [sum(orbits_cost(c) for c in t if c[1] > c[0]) for t in plan]
    assert max(cost) - min(cost) <= max(orbits_cost(c) for c in chunks)
    one = _plan(np.full(200, 48), np.zeros(200, bool), 40, 2)  # one group: cut in half
    assert [t[0, 1] - t[0, 0] for t in one] == [100, 100]


def test_plan_keeps_each_case_with_its_shadow():
    """With shadows (unit 2) every chunk starts at an even offset from its group's start
    and holds whole pairs, however the threads' shares fall."""
    ns = np.repeat([48, 64, 96], [2 * 151, 2 * 9, 2 * 40])
    drag = np.repeat([0, 1, 1], [2 * 151, 2 * 9, 2 * 40]).astype(bool)
    for threads in (2, 3, 7):
        chunks = [c for t in _plan(ns, drag, 40, threads, 2) for c in t if c[1] > c[0]]
        assert sorted(i for lo, hi, _, _ in chunks for i in range(lo, hi)) == list(
            range(ns.size))
        assert all(lo % 2 == 0 and hi % 2 == 0 for lo, hi, _, _ in chunks)


def test_history_with_shadows_at_any_stride():
    """The shadows renormalise inside the kernel, so a history need not fall on perigees:
    the case's history is the same bits with or without its shadow."""
    p = tm.Params(0.5, 0.05, 0.01)
    on, h_on = run_batch([p], 3, history_every=5, nsteps=64)
    off, h_off = run_batch([p], 3, history_every=5, nsteps=64, shadow=False)
    assert h_on.shape == (1, 3 * 64 // 5 + 1, 4) and np.array_equal(h_on, h_off)
    assert np.isfinite(on.lyapunov[0]) and off.lyapunov[0] == 0


def orbits_cost(chunk):
    """The estimated cost _plan balances, of one chunk over 40 orbits."""
    lo, hi, steps, d = chunk
    case, fixed = _costs(40 * steps, d)
    return (hi - lo) * case + fixed


def test_chaotic_and_tumbling_cases_flagged():
    """The Note's model from rest at e = 0.1 tumbles and is chaotic; small e stays regular,
    and the consistent model stays regular throughout (docs/model.md Sec. 5)."""
    p = tm.Params(0.5, 0.05)
    b = bifurcation(p, [0.001, 0.01, 0.1], 100, model="note")
    assert list(b.regular) == [True, True, False]
    assert b.chaotic[2] and b.tumbled[2]
    t = bifurcation(p, [0.001, 0.01, 0.1], 100, model="tidal")
    assert t.regular.all()


# (model, eps_L, e): regular cases of both models, and chaotic ones of the Note's model
REGULAR = [("tidal", 0.02, 0.1), ("tidal", 0.05, 0.1), ("note", 0.02, 0.02), ("note", 0.05, 0.04)]
CHAOTIC = [("note", 0.02, 0.14), ("note", 0.05, 0.14), ("note", 0.02, 0.2)]


@pytest.mark.parametrize("model, eps_L, e", REGULAR)
def test_a_regular_motion_has_bounded_separation_growth_at_any_run_length(model, eps_L, e):
    """A regular motion's shadow separation stays bounded: its total log growth
    (lyapunov x orbits) is the same within a factor 2 over 60 and 600 orbits, so its
    exponent fades as 1 / orbits, and it is flagged regular at both lengths."""
    p = tm.Params(0.5, eps_L, e)
    short, _ = run_batch([p], 60, model=model)
    long, _ = run_batch([p], 600, model=model)
    assert not short.chaotic[0] and not long.chaotic[0]
    assert 0.5 < (600 * long.lyapunov[0]) / (60 * short.lyapunov[0]) < 2


@pytest.mark.parametrize("model, eps_L, e", CHAOTIC)
def test_a_chaotic_motion_has_the_same_exponent_at_any_run_length(model, eps_L, e):
    """The renormalised finite-time Lyapunov exponent of a chaotic motion is the same
    within a factor 2 over 60 and 600 orbits, and flagged chaotic at both (before, a fixed
    separation threshold flagged the Note's model at e = 0.1 regular over 60 orbits and
    chaotic over 600: issue 16)."""
    p = tm.Params(0.5, eps_L, e)
    short, _ = run_batch([p], 60, model=model)
    long, _ = run_batch([p], 600, model=model)
    assert short.chaotic[0] and long.chaotic[0]
    assert 0.5 < long.lyapunov[0] / short.lyapunov[0] < 2


def test_the_notes_model_at_e_0_1_is_flagged_alike_over_60_and_600_orbits():
    """The case of issue 16: eps_L = 0.02, e = 0.1 (weakly chaotic, an e-folding in about
    20 orbits over 600 orbits) is flagged chaotic over both run lengths."""
    p = tm.Params(0.5, 0.02, 0.1)
    assert [run_batch([p], n, model="note")[0].chaotic[0] for n in (60, 600)] == [True, True]


def test_the_lyapunov_exponent_agrees_with_an_independent_renormalisation():
    """The in-kernel exponent of a chaotic case equals one renormalised by hand outside the
    kernel along the case's own trajectory: from each of its perigee states the engine runs
    the case and a shadow SHADOW away one orbit, as a batch of two without shadows; their
    separation's growth is logged, and the next shadow starts SHADOW from the case's next
    perigee state along the separation. Following the same trajectory, the two agree to
    rounding; a different integrator follows a different chaotic trajectory, whose
    finite-time exponent differs by a factor 1.8 over 60 orbits and 6% over 300 (scipy's
    DOP853 against the engine), too loose to hold the bookkeeping (the integrator is held
    to DOP853 by the tests above)."""
    from tethermodel.engine import SHADOW

    p = tm.Params(0.5, 0.02, 0.14)
    orbits = 200
    case, _ = run_batch([p], orbits, model="note")
    path = run_batch([p], orbits, model="note", shadow=False)[0].states[0]
    assert np.array_equal(path, case.states[0])  # (the shadow leaves the case alone)
    z, logs = path[0] + np.array([SHADOW, 0, 0, 0]), 0.0
    for k in range(orbits):
        pair, _ = run_batch([p, p], 1, model="note", y0=np.array([path[k], z]), shadow=False)
        y1, z1 = pair.states[:, -1]
        dist = np.linalg.norm(z1 - y1)
        logs += np.log(dist / SHADOW)
        z = path[k + 1] + (z1 - y1) * (SHADOW / dist)
    assert logs / orbits > 0.3  # (chaotic: a tenth of a stable case's bound, below)
    np.testing.assert_allclose(case.lyapunov[0], logs / orbits, rtol=1e-12)


def test_the_renormalised_shadow_leaves_the_cases_alone():
    """With or without shadow trajectories the cases' perigee states are the same bits
    (the shadows run beside them, renormalised inside the kernel), and a linear model's
    separation (exactly its homogeneous flow) does not grow on a stable orbit."""
    p = tm.Params(0.5, 0.05, 0.01)
    on, _ = run_batch([p], 30, model="tidal")
    off, _ = run_batch([p], 30, model="tidal", shadow=False)
    assert np.array_equal(on.states, off.states) and np.array_equal(on.amax, off.amax)
    lin, _ = run_batch([p], 300, model="note-linear")
    assert 300 * lin.lyapunov[0] < 6 and not lin.chaotic[0]


def test_bifurcation_shape_and_zero_start():
    b = bifurcation(tm.Params(0.5, 0.05), np.linspace(0, 0.01, 5), 10)
    assert b.shape == (5, 11, 4) and np.asarray(b).shape == (5, 11, 4)
    assert np.all(b.states[:, 0] == 0)
    assert np.all(b.states[0] == 0)  # circular orbit, no drag: stays at rest


def test_parameter_map_matches_single_runs():
    p = tm.Params(0.5, 0.05, 0.01)
    m = parameter_map(p, ("eps_m", [0.2, 1.0]), ("eps_L", [0.02, 0.1, 0.2]), 20)
    assert m["amax1"].shape == (3, 2)
    r = tm.simulate(tm.Params(1.0, 0.1, 0.01), 20, points_per_orbit=400)
    true = np.max(np.abs(r.alpha2))
    # amax samples a cubic Hermite interpolant at fifths of steps of <= STEP_PHASE rad of
    # the fastest mode: sampling loses <= 1 - cos(STEP_PHASE / 10), interpolation of a
    # sinusoid <= STEP_PHASE^4 / 384 of the peak; the reference itself samples 400/orbit
    tol = 1 - np.cos(STEP_PHASE / 10) + STEP_PHASE**4 / 384
    assert true * (1 - tol) <= m["amax2"][1, 1] <= true * (1 + tol)
    with pytest.raises(ValueError, match="map parameter"):
        parameter_map(p, ("mass", [1]), ("e", [0]), 2)


def test_history_matches_simulate():
    p = tm.Params(0.5, 0.05, 0.01)
    th, y = history(p, 20, points_per_orbit=200)
    r = tm.simulate(p, 20, points_per_orbit=200)
    assert th.shape == r.theta.shape
    np.testing.assert_allclose(th, r.theta, atol=1e-12)
    assert np.max(np.abs(y[:, :2].T - [r.alpha1, r.alpha2])) < 1e-7


def test_engine_input_errors():
    p = tm.Params(0.5, 0.05)
    with pytest.raises(ValueError, match="y0 must be 4 finite"):
        bifurcation(p, [0.01], 2, y0=(0, 0, np.nan, 0))
    with pytest.raises(ValueError, match="orbits must be an integer"):
        bifurcation(p, [0.01], 2.5)
    with pytest.raises(ValueError, match="e_values must be in"):  # (named, issue 30)
        bifurcation(p, [1.2], 2)


def test_polynomial_sincos_matches_libm():
    from tethermodel.engine import _sincos

    for x in np.r_[np.linspace(-20, 20, 4001), [np.pi / 4, -np.pi / 4, np.pi / 2, 1e-300, 0.0]]:
        s, c = _sincos(x)
        assert abs(s - np.sin(x)) < 1e-15 * max(1, abs(x)) and abs(c - np.cos(x)) < 1e-15 * max(
            1, abs(x))


def test_polynomial_exp_and_expm1_match_numpy():
    """The vectorisable exp/expm1 of the drag stage: a few ulp (the Taylor truncations are
    below 5e-18, so only rounding of the Horner sums remains): exp within one ulp of
    numpy's, expm1 within two (the sum 2^k q + (2^k - 1) rounds once more)."""
    from tethermodel.jit import exp, expm1

    for x in np.r_[np.linspace(-700, 700, 20001), np.linspace(-1, 1, 2001), [1e-300, 0.0]]:
        assert abs(exp(x) - np.exp(x)) <= 4e-16 * np.exp(x)
        assert abs(expm1(x) - np.expm1(x)) <= 4e-16 * abs(np.expm1(x))
    rng = np.random.default_rng(7)
    for x in np.r_[rng.uniform(-0.5, 0.5, 10000), rng.uniform(-50, 50, 10000)]:
        assert abs(exp(x) - np.exp(x)) <= np.spacing(np.exp(x))
        assert abs(expm1(x) - np.expm1(x)) <= 2 * np.spacing(abs(np.expm1(x)))


def test_both_stages_agree():
    """The vectorised stage and the general stage (drag, exact gravity) integrate the same
    equations: a drag object whose coefficients are zero forces the general stage."""
    p = tm.Params(0.5, 0.05, 0.01)
    fast, _ = run_batch([p], 30, model="tidal", nsteps=64)
    zero = replace(Mission().drag(), bt=0.0, bp=1e-300)  # general stage, no force
    general, _ = run_batch([p], 30, model="tidal", drags=[zero], nsteps=64)
    np.testing.assert_allclose(fast.states, general.states, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.amax, general.amax, rtol=1e-12)
    assert fast.lyapunov[0] == pytest.approx(general.lyapunov[0], rel=1e-3)


def test_drag_cases_share_one_density_table():
    """The cases of one mission share its density table (one read-only array); a batch
    takes equal tables held apart, and refuses different ones (another perigee altitude)."""
    m = Mission(eps_L=0.05, e=0.002)
    d1, d2 = m.drag(), replace(m, eps_m=0.8).drag()
    assert d1.lnf is d2.lnf and not d1.lnf.flags.writeable
    p = m.params()
    copy = replace(d1, lnf=d1.lnf.copy())
    shared, _ = run_batch([p, p], 3, drags=[d1, d2], nsteps=64, shadow=False)
    apart, _ = run_batch([p, p], 3, drags=[d1, copy], nsteps=64, shadow=False)
    assert np.array_equal(shared.states[0], apart.states[0])
    low = m.with_probe_altitude(m.probe_perigee_altitude - 10e3).drag()
    with pytest.raises(ValueError, match="share one density table"):
        run_batch([p, p], 3, drags=[d1, low], nsteps=64, shadow=False)


@pytest.mark.parametrize("model", ["note", "tidal", "exact"])
def test_steps_per_orbit_keep_the_step_rule_with_at_most_a_quarter_more(model):
    """Every case gets at least the steps STEP_PHASE asks for its fastest mode (the accuracy
    the reference tests hold) and at most a quarter more than that, or MIN_STEPS; the
    independent check is the rule itself: 2 pi omega_max / (1 - e) / STEP_PHASE."""
    counts = set()
    for eps_m in (0.1, 0.5, 2.0):
        for eps_L in (0.005, 0.02, 0.1, 0.5):
            for e in (0.0, 0.01, 0.05):
                p = tm.Params(eps_m, eps_L, e, lam=LAM if model == "exact" else None)
                need = 2 * np.pi * fastest_mode(p, model) / (1 - e) / STEP_PHASE
                n = steps_per_orbit(p, model)
                counts.add(n)
                assert n >= need and (n == MIN_STEPS or n <= 1.25 * need), (p, n, need)
    assert len(counts) > 5  # (the grid spans many buckets)
