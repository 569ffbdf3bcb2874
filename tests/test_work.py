"""Work off the event loop (app.work, issue 14): coalescing, stale results, busy flags."""

import os
import threading
import time

import numba
import numpy as np
import pytest

from app.work import POOL, Pool, Session, attempt, check


class FakeDoc:
    """A document whose next-tick callbacks wait until the test runs them (as the event
    loop would, on its own thread)."""

    def __init__(self):
        self.callbacks = []
        self.lock = threading.Lock()
        self.theme = None  # (a Bokeh document's theme, which a stage themes its figures with)

    def add_next_tick_callback(self, cb):
        with self.lock:
            self.callbacks.append(cb)

    def add_timeout_callback(self, cb, milliseconds):
        threading.Timer(milliseconds / 1e3, self.add_next_tick_callback, (cb,)).start()

    def run_pending(self, timeout=10.0, until=None):
        """Run queued callbacks until ``until()`` holds (default: one batch ran)."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            with self.lock:
                todo, self.callbacks = self.callbacks, []
            for cb in todo:
                cb()
            if (until() if until else todo):
                return
            time.sleep(0.005)
        raise AssertionError("the work did not finish")


def test_without_a_document_every_stage_runs_at_once():
    applied = []
    Session().run("k", [lambda: 1, lambda: 2], applied.append)
    assert applied == [1, 2]


def test_a_newer_request_supersedes_the_queued_and_running_ones():
    """While a request computes, three more arrive: the running one's result is dropped,
    the queued ones never run, and the newest is computed once and applied."""
    doc, applied, started = FakeDoc(), [], []
    gate = threading.Event()
    s = Session(doc)

    def slow(v):
        def stage():
            started.append(v)
            gate.wait(10)
            return v
        return stage

    s.run("view", [slow(1)], applied.append)
    deadline = time.time() + 10
    while not started and time.time() < deadline:
        time.sleep(0.005)
    for v in (2, 3, 4):
        s.run("view", [slow(v)], applied.append)
    gate.set()
    doc.run_pending(until=lambda: not s.busy)
    assert applied == [4] and started == [1, 4]


def test_stages_apply_in_turn_and_a_new_request_cancels_the_refinement():
    doc, applied = FakeDoc(), []
    s = Session(doc)
    s.run("map", [lambda: "coarse-1", lambda: "fine-1"], applied.append)
    doc.run_pending(until=lambda: applied == ["coarse-1"])
    # the refinement is queued (or running); a newer release arrives before it is applied
    s.run("map", [lambda: "coarse-2", lambda: "fine-2"], applied.append)
    doc.run_pending(until=lambda: not s.busy)
    assert applied == ["coarse-1", "coarse-2", "fine-2"]


def test_a_release_does_not_wait_for_a_running_refinement():
    """A refinement that is still computing holds up no newer release: the new first stage
    is applied while the stale refinement is blocked, and the stale result is dropped."""
    doc, applied = FakeDoc(), []
    s = Session(doc)
    gate, refining = threading.Event(), threading.Event()

    def stale_refinement():
        refining.set()
        gate.wait(10)
        return "fine-1"

    s.run("fig1", [lambda: "coarse-1", stale_refinement], applied.append)
    doc.run_pending(until=lambda: refining.is_set())
    s.run("fig1", [lambda: "coarse-2", lambda: gate.wait(10) and "fine-2"], applied.append)
    doc.run_pending(until=lambda: "coarse-2" in applied)
    assert not gate.is_set()  # the stale refinement is still running
    gate.set()
    doc.run_pending(until=lambda: not s.busy)
    assert applied == ["coarse-1", "coarse-2", "fine-2"]


def test_busy_follows_this_sessions_own_work_only():
    doc_a, doc_b = FakeDoc(), FakeDoc()
    flags_a, flags_b = [], []
    a, b = Session(doc_a, flags_a.append), Session(doc_b, flags_b.append)
    a.run("view", [lambda: 1, lambda: 2], lambda _: None)
    a.run("other", [lambda: 3], lambda _: None)
    doc_a.run_pending(until=lambda: not a.busy)
    assert flags_a == [True, False]  # one busy period for all of a's work
    assert flags_b == [] and not b.busy and doc_b.callbacks == []


def test_a_failing_stage_is_applied_as_its_exception():
    doc, applied = FakeDoc(), []
    s = Session(doc)
    s.run("view", [lambda: 1 / 0], applied.append)
    doc.run_pending(until=lambda: not s.busy)
    assert len(applied) == 1 and isinstance(applied[0], ZeroDivisionError)


def test_a_closed_session_applies_nothing():
    doc, applied = FakeDoc(), []
    s = Session(doc)
    gate = threading.Event()
    s.run("view", [lambda: gate.wait(10) or 1], applied.append)
    s.close()
    gate.set()
    time.sleep(0.2)
    doc.run_pending(timeout=1, until=lambda: True)
    assert applied == []


def test_a_first_stage_never_waits_for_a_refinement():
    """Refinements run on a thread of their own at a low CPU priority: with it held by
    one, a first stage still runs at once on the first-stage thread."""
    import os

    from app.work import REFINE_NICE

    pool, nice = Pool(threads=1), []
    gate, refining = threading.Event(), threading.Event()

    def refinement():
        nice.append(os.getpriority(os.PRIO_PROCESS, threading.get_native_id()))
        refining.set()
        gate.wait(10)

    pool.submit(1, refinement)
    assert refining.wait(5)  # the refining thread is held
    done = threading.Event()
    pool.submit(0, done.set)
    assert done.wait(5)
    gate.set()
    assert nice == [REFINE_NICE]


def _niceness_of_threads() -> dict[int, int]:
    """This process's threads (Linux thread ids) and their nice values (/proc)."""
    import os

    out = {}
    for tid in os.listdir("/proc/self/task"):
        with open(f"/proc/self/task/{tid}/stat") as f:
            out[int(tid)] = int(f.read().rsplit(")", 1)[1].split()[16])  # (field 19)
    return out


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2 or not os.path.isdir("/proc/self/task"),
                    reason="needs two cores and Linux's /proc")
def test_a_refinement_computes_on_every_core_at_low_priority():
    """Issue 27 item 3: a refinement's kernels run on numba's whole team, and every thread
    of that team is as nice as the refining thread (each launching thread has a team of its
    own, started by it and so inheriting its niceness), while the first stages' team keeps
    the normal priority."""
    import tethermodel as tm
    from app.work import REFINE_NICE
    from tethermodel.maps import bifurcation

    def kernel(record):
        def run():
            record.append(numba.get_num_threads())
            bifurcation(tm.Params(0.5, 0.05), np.linspace(0, 0.01, 64), 20)
        return run

    pool, first, later = Pool(threads=1), [], []
    before = _niceness_of_threads()
    done = threading.Event()
    pool.submit(0, lambda: (kernel(first)(), done.set()))
    assert done.wait(60)
    middle = _niceness_of_threads()
    done.clear()
    pool.submit(1, lambda: (kernel(later)(), done.set()))
    assert done.wait(60)
    after = _niceness_of_threads()
    assert first == later == [numba.config.NUMBA_NUM_THREADS]
    # the pool's three threads (a first stage's, the two refining ones at REFINE_NICE)
    # and the first stage's team, at the normal priority
    started = {t: n for t, n in middle.items() if t not in before}
    assert len(started) == 3 + first[0] - 1
    assert sorted(started.values()) == [0] * (len(started) - 2) + [REFINE_NICE] * 2
    team = {t: n for t, n in after.items() if t not in middle}  # the refinement's team
    assert len(team) == later[0] - 1 and set(team.values()) == {REFINE_NICE}


def test_one_refinement_runs_at_a_time():
    """However many refinements wait, only one runs at a time, and a first stage runs
    beside it at once."""
    pool, started = Pool(threads=2), []
    gate = threading.Event()
    for i in range(3):
        pool.submit(1, lambda i=i: started.append(f"refine{i}") or gate.wait(10))
    done = threading.Event()
    pool.submit(0, done.set)
    assert done.wait(5)
    deadline = time.time() + 5
    while not started and time.time() < deadline:
        time.sleep(0.005)
    time.sleep(0.1)
    assert started == ["refine0"]  # the others wait for the one thread that refines
    gate.set()
    deadline = time.time() + 10
    while len(started) < 3 and time.time() < deadline:
        time.sleep(0.005)
    assert started == ["refine0", "refine1", "refine2"]


def test_a_failing_apply_does_not_leave_the_view_busy():
    """If pushing a result fails, the view's key is freed: the next release still runs."""
    doc, applied = FakeDoc(), []
    s = Session(doc)

    def apply(v):
        if v == 1:
            raise RuntimeError("push failed")
        applied.append(v)

    s.run("view", [lambda: 1], apply)
    doc.run_pending(until=lambda: not s.busy)
    s.run("view", [lambda: 2], apply)
    doc.run_pending(until=lambda: not s.busy)
    assert applied == [2]


def test_a_newer_release_stops_a_stale_refinement_at_its_next_check():
    """A long refinement computes in parts, calling check() between them: a newer release
    stops it there (Cancelled), its result is never applied, and the refining thread is
    free for the new request's refinement at once."""
    doc, applied = FakeDoc(), []
    s = Session(doc)
    parts, refining = [], threading.Event()

    def refinement():
        for i in range(1000):  # 10 s if nothing stopped it
            refining.set()
            check()
            parts.append(i)
            time.sleep(0.01)
        return "fine-1"

    s.run("fig1", [lambda: "coarse-1", refinement], applied.append)
    doc.run_pending(until=refining.is_set)
    s.run("fig1", [lambda: "coarse-2", lambda: "fine-2"], applied.append)
    doc.run_pending(until=lambda: not s.busy)
    assert applied == ["coarse-1", "coarse-2", "fine-2"]
    stopped = len(parts)
    assert stopped < 1000
    time.sleep(0.05)
    assert len(parts) == stopped  # it does no more parts
    check()  # outside a stage (the CLI, the report): nothing to stop


def test_a_closed_session_queues_nothing_on_its_document():
    """Issue 30 item 5: neither a stage stopped by its session's close (at its next check)
    nor one that finishes after the close queues a callback on the document (one queued on
    a destroyed document is never run, and it held the session's views and state), and a
    view's item, which shows other exceptions, does not swallow the Cancelled."""
    doc, reached = FakeDoc(), []
    s = Session(doc)
    started, gate = threading.Event(), threading.Event()

    def item():  # a view's plot in a stage (attempt() as LivePlot.compute)
        started.set()
        gate.wait(10)
        check()
        return 1

    def stage():
        reached.append(attempt(item))  # never reached: the Cancelled goes on up
        return reached

    s.run("map", [stage], lambda _: None)
    s.run("fig1", [lambda: gate.wait(10) and 2], lambda _: None)
    assert started.wait(10)
    s.close()
    gate.set()
    deadline = time.time() + 10
    while POOL.pending and time.time() < deadline:
        time.sleep(0.01)
    assert POOL.pending == 0 and doc.callbacks == [] and reached == []


class Owner:
    """A session as the pool sees it: any object that takes a weak reference."""


def _wait(cond, timeout=5.0) -> bool:
    deadline = time.time() + timeout
    while not cond() and time.time() < deadline:
        time.sleep(0.005)
    return cond()


def test_a_costly_apply_lets_the_cheap_ones_queued_go_first(monkeypatch):
    """Issue 30 item 2: an apply that attaches new models (``costly``: a tab's first paint,
    0.2-0.4 s of the one event loop) waits while cheap applies of any session are queued:
    another session's push queued after it is applied before it. It waits APPLY_DEFER at
    most (here 0.3 s), though a cheap one is never run (its document gone), and that one's
    token goes with its callback. Two costly applies ready at once are APPLY_GAP apart (here
    0.2 s), so that the loop reads what arrived meanwhile."""
    import gc

    from app import work

    monkeypatch.setattr(work, "APPLY_DEFER", 0.3)
    monkeypatch.setattr(work, "APPLY_GAP", 0.2)
    doc, applied = FakeDoc(), []

    def paint(tag):
        return lambda: (tag, time.monotonic())

    def costly(result):
        return result[0].startswith("paint")

    first, second, pushing = Session(doc), Session(doc), Session(doc)
    first.run("fig", [paint("paint 1")], applied.append, costly=costly)
    second.run("fig", [paint("paint 2")], applied.append, costly=costly)
    assert _wait(lambda: len(doc.callbacks) == 2)
    pushing.run("fig", [paint("push")], applied.append, costly=costly)
    assert _wait(lambda: len(doc.callbacks) == 3)
    t = time.monotonic()
    doc.run_pending(until=lambda: len(applied) == 3)
    assert applied[0][0] == "push" and {a[0] for a in applied[1:]} == {"paint 1", "paint 2"}
    assert time.monotonic() - t >= 0.2  # (the second paint's result was ready 0.2 s before)
    gone = [FakeDoc()]  # its callbacks never run
    Session(gone[0]).run("fig", [paint("push")], applied.append)
    assert _wait(lambda: len(gone[0].callbacks) == 1)
    time.sleep(0.2)  # (past APPLY_GAP)
    first.run("fig", [paint("paint 3")], applied.append, costly=costly)
    t = time.monotonic()
    doc.run_pending(until=lambda: len(applied) == 4)
    assert applied[3][0] == "paint 3" and 0.3 <= time.monotonic() - t < 5
    assert len(work._CHEAP) == 1
    gone.clear()
    gc.collect()
    assert len(work._CHEAP) == 0


def test_a_cheap_first_stage_never_waits_behind_heavy_ones():
    """Issue 30 item 1: heavy first stages (a lumped run, a design search) hold at most one
    of the two threads, so a cheap one starts at once however many heavy ones wait."""
    pool, gate, started = Pool(threads=2), threading.Event(), []
    for k in range(3):
        pool.submit(0, lambda k=k: started.append(f"heavy{k}") or gate.wait(10),
                    owner=Owner(), heavy=True)
    assert _wait(lambda: started)
    done = threading.Event()
    pool.submit(0, done.set, owner=Owner())
    assert done.wait(5)
    time.sleep(0.1)
    assert started == ["heavy0"]  # the others wait for the one heavy slot
    gate.set()
    assert _wait(lambda: len(started) == 3)


def test_a_heavy_stage_progresses_beside_a_stream_of_cheap_ones():
    """Cheap first stages go first, but a heavy one takes a thread while the other thread
    serves the cheap ones: it is not starved by them."""
    pool, started = Pool(threads=2), []
    gates = threading.Event(), threading.Event()
    for k, gate in enumerate(gates):  # both threads busy with cheap stages
        pool.submit(0, lambda k=k, g=gate: started.append(f"cheap{k}") or g.wait(10),
                    owner=Owner())
    assert _wait(lambda: len(started) == 2)
    pool.submit(0, lambda: started.append("cheap2"), owner=Owner())
    pool.submit(0, lambda: started.append("heavy"), owner=Owner(), heavy=True)
    gates[1].set()  # a thread frees while cheap0 still runs on the other
    assert _wait(lambda: len(started) >= 3)
    assert started[2] == "heavy"
    gates[0].set()
    assert _wait(lambda: len(started) == 4)


def test_the_owner_served_longest_ago_goes_first():
    """A session's queue of first stages does not hold up another session's: each time a
    thread frees, the owner whose last stage started longest ago goes first."""
    pool, gate, order = Pool(threads=1), threading.Event(), []
    a, b = Owner(), Owner()
    pool.submit(0, lambda: gate.wait(10), owner=Owner())
    for k in range(3):
        pool.submit(0, lambda k=k: order.append(f"a{k}"), owner=a)
    pool.submit(0, lambda: order.append("b0"), owner=b)
    pool.submit(0, lambda: order.append("b1"), owner=b)
    gate.set()
    assert _wait(lambda: len(order) == 5)
    assert order == ["a0", "b0", "a1", "b1", "a2"]


def test_an_owner_has_one_heavy_stage_running_at_a_time():
    pool, gate, started = Pool(threads=3), threading.Event(), []  # two heavy slots
    a, b = Owner(), Owner()
    for name, owner in (("a0", a), ("a1", a), ("b0", b)):
        pool.submit(0, lambda n=name: started.append(n) or gate.wait(10), owner=owner,
                    heavy=True)
    assert _wait(lambda: len(started) == 2)
    time.sleep(0.1)
    assert sorted(started) == ["a0", "b0"]
    gate.set()
    assert _wait(lambda: len(started) == 3)


@pytest.mark.parametrize("aged", [False, True])
def test_a_stage_that_opens_a_release_goes_before_one_that_follows(monkeypatch, aged):
    """Issue 30 item 2: in the heavy slot, another user's first orbit (a stage that opens a
    release) goes before a whole run (a stage that follows another of its release's), even
    when the whole run's owner was served longer ago; a whole run queued FOLLOW_LIMIT or
    longer goes by the owners' turns again (issue 30 item 3)."""
    from app import work

    # (not aged: a limit no pause of a loaded machine between two lines reaches)
    monkeypatch.setattr(work, "FOLLOW_LIMIT", 0.3 if aged else 60.0)
    pool, order, block = Pool(threads=2), [], threading.Event()
    a, c = Owner(), Owner()
    for owner in (a, c):  # a served, then c
        pool.submit(0, lambda: None, owner=owner)
        assert _wait(lambda: pool.pending == 0)
    pool.submit(0, lambda: block.wait(10), owner=Owner(), heavy=True)  # the heavy slot
    assert _wait(lambda: len(pool._heavy) == 1)
    pool.submit(0, lambda: order.append("a: whole run"), owner=a, heavy=True, follows=True)
    if aged:
        time.sleep(0.4)
    pool.submit(0, lambda: order.append("c: first orbit"), owner=c, heavy=True)
    block.set()
    assert _wait(lambda: len(order) == 2)
    # aged, the whole run goes first: its owner was served longer ago
    assert order == (["a: whole run", "c: first orbit"] if aged
                     else ["c: first orbit", "a: whole run"])


def test_a_sessions_later_leading_stages_are_submitted_as_following(monkeypatch):
    """The stages after a release's first (the lumped tab's whole run) are queued as
    following it; its first stage and its refinements are not."""
    from app import work

    doc, applied, asked = FakeDoc(), [], []
    pool = Pool(threads=2)
    submit = pool.submit

    def recording(priority, job, **kw):
        asked.append((priority, kw.get("follows", False)))
        submit(priority, job, **kw)

    monkeypatch.setattr(pool, "submit", recording)
    monkeypatch.setattr(work, "POOL", pool)
    s = Session(doc)
    s.run("lumped", [lambda: "part", lambda: "whole", lambda: "fine"], applied.append,
          heavy=(True, True))
    doc.run_pending(until=lambda: not s.busy)
    assert applied == ["part", "whole", "fine"]
    assert asked == [(0, False), (0, True), (1, False)]


def test_a_first_stage_superseded_while_it_runs_stops_at_its_next_check():
    """Issue 30 item 1: a release that arrives while its view's first stage runs (a lumped
    run, which checks once per orbit) stops that stage at its next check(), and the stage
    runs again for the newest values; only the newest result is applied."""
    doc, applied, turns = FakeDoc(), [], []
    started = threading.Event()
    s = Session(doc)

    def slow():
        started.set()
        for _ in range(1000):  # 10 s unless stopped
            turns.append(1)
            check()
            time.sleep(0.01)
        return "old"

    s.run("view", [slow], applied.append)
    assert started.wait(10)
    s.run("view", [lambda: "new"], applied.append)
    doc.run_pending(until=lambda: not s.busy)
    assert applied == ["new"]
    assert len(turns) < 1000  # it stopped at a check, not at its end


def test_a_refinement_waits_for_first_stages_but_not_for_ever(monkeypatch):
    """Issue 27 item 3, issue 30 item 3: between its parts a refinement waits while a first
    stage is queued or running, returning as soon as none is, and under a first stage that
    never ends it goes on after YIELD_LIMIT (here 0.2 s) instead of waiting for ever."""
    import time

    from app import work

    monkeypatch.setattr(work, "YIELD_LIMIT", 0.2)
    pool = Pool(threads=1)
    pool.yield_to_first_stages()  # none: at once
    held, release = threading.Event(), threading.Event()
    pool.submit(0, lambda: (held.set(), release.wait(60)))
    assert held.wait(10)
    t = time.monotonic()
    pool.yield_to_first_stages()
    waited = time.monotonic() - t
    assert waited >= 0.2 and not release.is_set()  # the first stage still runs
    returned = threading.Event()

    def refinement() -> None:
        work.YIELD_LIMIT = 60.0  # (this wait ends when the first stage does)
        pool.yield_to_first_stages()
        returned.set()

    threading.Thread(target=refinement, daemon=True).start()
    time.sleep(0.1)
    assert not returned.is_set()
    release.set()
    assert returned.wait(10)


def test_leading_stages_a_release_waits_for_compute_as_first_stages():
    """Issue 27 item 1: with ``heavy`` a tuple, each of that many leading stages runs on a
    first-stage thread and keeps the session waiting (the lumped tab: its run's first orbit,
    then the whole run, heavy); the rest refine on the refining thread."""
    doc, applied, flags = FakeDoc(), [], []
    s = Session(doc, flags.append)

    def where(tag):
        return lambda: (tag, threading.current_thread().name, s.waiting)

    s.run("lumped", [where("part"), where("whole"), where("resolution")], applied.append,
          heavy=(False, True))
    doc.run_pending(until=lambda: not s.busy)
    assert [a[0] for a in applied] == ["part", "whole", "resolution"]
    assert applied[0][1].startswith("tether-work") and applied[1][1].startswith("tether-work")
    assert applied[2][1] == "tether-refine"
    assert applied[0][2] and applied[1][2] and not applied[2][2]
    assert flags == [True, False]  # one spinner, on until the whole run is drawn


def test_a_heavy_leading_stage_takes_the_heavy_slot():
    """The second of two leading stages, flagged heavy, is scheduled as a heavy first
    stage: while another owner's heavy stage holds the one heavy slot (of two threads), it
    waits, and a cheap one still starts."""
    from app import work

    doc, applied, gate = FakeDoc(), [], threading.Event()
    saved = work.POOL
    work.POOL = pool = Pool(threads=2)
    try:
        pool.submit(0, lambda: gate.wait(10), owner=Owner(), heavy=True)
        s = Session(doc)
        s.run("lumped", [lambda: "part", lambda: "whole"], applied.append,
              heavy=(False, True))
        doc.run_pending(until=lambda: applied == ["part"])
        time.sleep(0.1)
        doc.run_pending(timeout=0.2, until=lambda: True)
        assert applied == ["part"]  # the whole run waits for the heavy slot
        gate.set()
        doc.run_pending(until=lambda: not s.busy)
        assert applied == ["part", "whole"]
    finally:
        work.POOL = saved


def test_work_ahead_computes_beside_the_last_stage_a_release_waits_for(monkeypatch):
    """Issue 27 item 1: work given as ``ahead`` (the lumped tab's runs at other beads)
    starts on the refining thread with the last leading stage (the whole run), not before
    (the first paint has the cores to itself), and runs while that stage still does: beside
    one first stage a core is idle, so it does not wait as a refinement would (YIELD_LIMIT
    here 60 s)."""
    from app import work

    monkeypatch.setattr(work, "YIELD_LIMIT", 60.0)
    doc, applied, ahead_ran = FakeDoc(), [], threading.Event()

    def ahead():
        check()  # a refinement's check: it yields only while no core is idle
        ahead_ran.set()

    s = Session(doc)
    s.run("lumped", [lambda: ahead_ran.is_set(), lambda: ahead_ran.wait(10),
                     lambda: "resolution"], applied.append, heavy=(False, True),
          ahead=[ahead])
    doc.run_pending(until=lambda: not s.busy)
    assert applied == [False, True, "resolution"]


def test_work_ahead_stops_when_superseded_and_needs_a_server():
    doc, applied, turns, started = FakeDoc(), [], [], threading.Event()

    def ahead():
        started.set()
        for _ in range(1000):  # 10 s unless stopped
            turns.append(1)
            check()
            time.sleep(0.01)

    s = Session(doc)
    s.run("lumped", [lambda: "old"], applied.append, ahead=[ahead])
    assert started.wait(10)
    s.run("lumped", [lambda: "new"], applied.append)
    doc.run_pending(until=lambda: not s.busy)
    assert _wait(lambda: POOL.pending == 0, timeout=10)
    assert len(turns) < 1000 and applied[-1] == "new"
    never = []
    Session().run("k", [lambda: 1], applied.append, ahead=[lambda: never.append(1)])
    assert never == []  # without a document the stages compute what they read


def test_work_ahead_yields_while_every_first_stage_thread_is_busy(monkeypatch):
    """With one first-stage thread, a running first stage leaves no core idle: work ahead
    waits there (up to YIELD_LIMIT, here 0.2 s); with two, it goes on at once."""
    from app import work

    monkeypatch.setattr(work, "YIELD_LIMIT", 0.2)
    for threads in (1, 2):
        pool, held, release = Pool(threads=threads), threading.Event(), threading.Event()
        pool.submit(0, lambda h=held, r=release: (h.set(), r.wait(60)))
        assert held.wait(10)
        if threads == 1:
            t = time.monotonic()
            pool.yield_to_first_stages(idle_core=True)
            assert time.monotonic() - t >= 0.2 and not release.is_set()
        else:
            work.YIELD_LIMIT = 60.0
            returned = threading.Event()
            threading.Thread(target=lambda p=pool, r=returned: (
                p.yield_to_first_stages(idle_core=True), r.set()), daemon=True).start()
            assert returned.wait(10) and not release.is_set()
        release.set()


def test_work_ahead_takes_an_idle_core_beside_the_refinement():
    """Issue 27 item 1: the second refining thread takes work ahead (never a later stage),
    and only while a core is idle: with a first stage and the refinement running on the
    two cores it waits; once the first stage ends it starts beside the refinement."""
    pool, started = Pool(threads=2), []
    first, refinement = threading.Event(), threading.Event()
    pool.submit(0, lambda: started.append("first") or first.wait(10), owner=Owner(),
                heavy=True)
    pool.submit(1, lambda: started.append("refinement") or refinement.wait(10))
    assert _wait(lambda: len(started) == 2)
    pool.submit(1, lambda: started.append("later stage"))
    pool.submit(1, lambda: started.append(("ahead", threading.current_thread().name)),
                ahead=True)
    time.sleep(0.2)
    assert len(started) == 2  # no core idle: the work ahead waits
    first.set()
    assert _wait(lambda: len(started) == 3)
    assert started[2] == ("ahead", "tether-ahead")  # beside the running refinement
    time.sleep(0.1)
    assert len(started) == 3  # the later stage waits for the refining thread
    refinement.set()
    assert _wait(lambda: len(started) == 4) and started[3] == "later stage"


def test_a_later_stage_waits_for_its_work_ahead_on_both_refining_threads(monkeypatch):
    """The lumped tab's runs at half and at twice the beads, computed ahead, run at once
    on the two refining threads (each waits for the other at a barrier), and the
    resolution stage that reads them starts only when both are done."""
    from app import work

    doc, applied, done = FakeDoc(), [], []
    monkeypatch.setattr(work, "POOL", Pool(threads=2))
    both = threading.Barrier(2, timeout=10)

    def ahead(n):
        def run():
            both.wait()  # (broken, and the stage fails, unless both run at once)
            name = threading.current_thread().name
            time.sleep(0.3 if name == "tether-ahead" else 0.0)  # the refining thread free
            done.append((n, name))
        return run

    s = Session(doc)
    s.run("lumped", [lambda: "whole", lambda: len(done)], applied.append, heavy=(False,),
          ahead=[ahead(1), ahead(2)])
    doc.run_pending(until=lambda: not s.busy)
    assert applied == ["whole", 2]
    assert sorted(name for _, name in done) == ["tether-ahead", "tether-refine"]


def test_a_later_stage_waiting_for_work_ahead_stops_once_superseded(monkeypatch):
    """A newer release frees the refining thread from a later stage that waits for work
    ahead (here one that never checks): that stage stops within STALE_POLL, computing
    nothing, and the next refinement runs while the old work ahead still does."""
    from app import work

    doc, applied, release = FakeDoc(), [], threading.Event()
    monkeypatch.setattr(work, "POOL", Pool(threads=2))
    both = threading.Barrier(2, timeout=10)

    def ahead():  # one on each refining thread; the second one's holds on
        both.wait()
        if threading.current_thread().name == "tether-ahead":
            release.wait(20)

    s = Session(doc)
    ran = []
    s.run("lumped", [lambda: "old", lambda: ran.append("old resolution")], applied.append,
          heavy=(False,), ahead=[ahead, ahead])
    doc.run_pending(until=lambda: applied == ["old"])
    assert _wait(lambda: s._state.get("lumped") == "refining")  # waiting for the work
    s.run("lumped", [lambda: "new", lambda: "new resolution"], applied.append,
          heavy=(False,))
    doc.run_pending(timeout=5, until=lambda: not s.busy)
    assert applied == ["old", "new", "new resolution"] and not release.is_set()
    assert ran == []  # the stale stage did not compute
    release.set()
