"""Heavy work off the server's event loop, coalesced per session, results applied in place.

Every slider release used to compute its view on the Tornado event loop that serves every
session, so one heavy redraw (a map, a bifurcation diagram) held up every other session,
and a queue of one session's releases held up everyone (issue 14). Here:

- a :class:`Session` (one per browser session) runs each view's work as a *job* on a
  process-wide pool of worker threads (:data:`POOL`); the engine's kernels release the
  GIL, so two jobs compute at once on two cores while the loop keeps serving; the pool
  takes first stages fairly (:class:`Pool`): a heavy one (the lumped tether's run, a
  design search) never holds every thread, and the session served longest ago goes
  first;
- jobs are coalesced per key (one view): a key has at most one job queued or running; a
  release that arrives meanwhile only raises the key's generation, and the job that
  finishes with an older generation drops its result and runs once more for the newest
  values, so a newer release supersedes every queued one and stale results never paint;
- a job may have several *stages* (a coarse result first, then finer ones): a later
  stage runs on a thread of its own at a low CPU priority (so it uses little more than
  what the first stages and the loop leave, and yet gets a bounded share of a busy
  machine), one at a time, and not at all once a newer release has arrived; a release
  that arrives while its key refines does not wait for the refinement: its first stage
  starts at once, and the stale refinement stops at its next :func:`check` (a long
  refinement computes in parts and checks between them); a first stage superseded while
  it runs stops at its next check too (the lumped run checks once per orbit) and runs
  again for the newest values; a job may count more than one leading stage as a first
  stage (the lumped tab: its run's first orbit, then the whole run), each computed as a
  first stage is, and may give work *ahead* that a later stage reads from a cache (the
  lumped tab's runs at other beads), computed on the refining threads beside its last
  leading stage (a second one takes work ahead while a core is idle, and a later stage
  waits for its request's work ahead) and waiting between parts only while no core is
  idle;
- results are applied on the session's own document (``add_next_tick_callback``, Bokeh's
  thread-safe entry), and the session's busy flag counts only its own jobs; an apply that
  attaches new models (a tab's first paint: 0.2-0.4 s of the one event loop) waits while
  cheaper applies of any session are queued, and two such are spaced, so that ten tabs
  opening at once do not hold up a release's push behind them (issue 30 item 2);
- a closed session (its page gone) queues nothing more on its document: a stage stopped
  by the close (its :class:`Cancelled` passes through every :func:`attempt`) or finishing
  after it is dropped in its thread. A callback queued on a destroyed document never runs,
  and what it held (the results, the session's views and state) was never freed.

Without a server session (tests, the CLI, the report) a job runs at once in the calling
thread, every stage in turn.
"""

from __future__ import annotations

import collections
import contextlib
import functools
import itertools
import math
import os
import sys
import threading
import time
import weakref
from collections.abc import Callable, Sequence

import numba

THREADS = 2  # first-stage threads: one per core of the machine the dashboard is sized for


class Cancelled(Exception):
    """Raised by :func:`check` in a stage that a newer request has superseded."""


_RUNNING = threading.local()  # .stale: whether the stage running in this thread is stale


def check() -> None:
    """Raise :class:`Cancelled` if the stage running in this thread has been superseded (a
    newer release of its key, or its session closed); elsewhere (the CLI, the report, a
    cluster's worker) do nothing. A long refinement calls it between its parts, so that it
    gives its thread up within a part; a refinement also waits there while first stages
    are queued or running, up to YIELD_LIMIT (:meth:`Pool.yield_to_first_stages`)."""
    if getattr(_RUNNING, "refining", False):
        POOL.yield_to_first_stages(idle_core=getattr(_RUNNING, "ahead", False))
    stale = getattr(_RUNNING, "stale", None)
    if stale is not None and stale():
        raise Cancelled


# The refining thread's niceness (Linux's per-thread nice value). Linux shares a busy core
# by weight: 110 at nice 10 against 1024 at nice 0, so beside a first stage, or beside an
# unrelated CPU-bound process on each core, a refinement gets about a tenth of the CPU
# (and the first stage nine tenths): it finishes within about ten times its idle time.
# At nice 19 (weight 15) it got 1.4 %, and a host's unrelated load starved it for minutes
# (issue 27 item 3).
REFINE_NICE = 10
# Applies that attach new models (a tab's first paint: 0.2-0.4 s of the one event loop,
# :meth:`Session.run`'s ``costly``) give way to cheaper ones: one waits while a cheap
# apply of any session is queued, up to APPLY_DEFER [s] after its result was ready, and
# two of them are APPLY_GAP [s] apart at least, so that the loop reads the releases that
# arrived meanwhile between them (ten tabs opening at once ran back to back for seconds)
APPLY_DEFER = 0.5
APPLY_GAP = 0.02
APPLY_POLL = 0.002  # [s] how often a waiting costly apply looks again
# the cheap applies queued on the event loop and not yet run, as tokens their callbacks
# hold (a callback of a destroyed document is dropped unrun, and its token with it), and
# when the last costly apply ended [time.monotonic() s]
_CHEAP: weakref.WeakSet = weakref.WeakSet()
_CHEAP_LOCK = threading.Lock()
_COSTLY_END = [-math.inf]
# [s] the longest a refinement waits between two of its parts while first stages are
# queued or running: under a stream of releases it still computes a part at least this
# often (at REFINE_NICE), so every view catches up (issue 30 item 3)
YIELD_LIMIT = 1.0
STALE_POLL = 0.05  # [s] how often a later stage waiting for its work ahead asks if it is stale
# [s] the longest a leading stage that follows another of its release's (the lumped tab's
# whole run, after its first orbit) gives way to stages that open a release: queued this
# long, it goes in turn with them (Pool._pick), so that under a stream of releases it is
# still drawn (issue 30 item 3)
FOLLOW_LIMIT = 2.0


class _Own:
    """The owner of a job submitted without one (weakly referenced, like a session)."""


class Pool:
    """Worker threads for jobs of two priorities: 0 (a release's first stage) and 1 (a later
    stage, a refinement). ``threads`` threads take the first stages; one more thread takes
    the refinements and work ahead, one at a time in submission order, and a second
    refining thread takes work ahead only (the oldest), while a core is idle (no first
    stage queued, fewer first stages and refining jobs running than first-stage threads:
    the lumped tab's run at half the beads beside the one at twice, once the whole run
    is drawn); both at a low CPU priority
    (niceness REFINE_NICE, Linux's per-thread nice value), its kernels on numba's whole
    team (every core the first stages leave idle: the team is a refining thread's own,
    started by it, so every thread of it is as nice): a first stage never waits for a
    refinement, and a refinement gets little more CPU than the first stages and the event
    loop leave. Measured under 10 users (docs/performance.md): a refining thread at the
    normal priority took one of the two cores from the first stages and the event loop,
    and the p95 of a release rose to 5.9 s.

    First stages are taken fairly, not oldest first (issue 30 item 1):

    - by cost: a *heavy* first stage (one that holds a core for most of a second, the
      lumped tether's run, a design search, or a stage of a tab whose stages do under many
      users, the lumped run's first orbit) runs on at most ``threads - 1`` threads at
      once (one, if there is one thread), so a cheap one never waits behind heavy ones on
      every thread; cheap ones go first, except that a heavy one takes a thread while
      another thread serves the cheap ones (so heavy ones progress under a stream of cheap
      ones);
    - by what a user sees first: of one kind, a stage that opens a release (its first
      result) goes before one that follows another of its release's (the lumped tab's
      whole run after its first orbit: ten users' whole runs in the one heavy slot held
      every first orbit behind them for seconds), unless that one has been queued
      FOLLOW_LIMIT or longer;
    - by owner (a session): among the jobs of one kind and rank, the owner served longest
      ago goes first (its oldest job), so one session's queue cannot hold up another's;
      and an owner has at most one heavy job running.
    """

    def __init__(self, threads: int = THREADS):
        # queued first stages: (heavy, owner, job, follows, when queued [time.monotonic()
        # s]), oldest first
        self._first: list = []
        # queued later stages and work ahead: (job, ahead), oldest first
        self._later: collections.deque = collections.deque()
        self._refining = 0  # later stages and work ahead running
        self._ready = threading.Condition()
        self._threads = threads
        self._started = False
        self._pending = [0, 0]  # first stages, later stages queued or running
        # owner -> when its last first stage started (a count); weak: a closed session's
        # entry goes with it
        self._served: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._clock = itertools.count()
        self._heavy: list = []  # owners of the heavy first stages running
        self._cheap = 0  # cheap first stages running

    def submit(self, priority: int, job: Callable[[], None], *, owner=None,
               heavy: bool = False, follows: bool = False, ahead: bool = False) -> None:
        """Queue ``job`` (it must not raise) at ``priority`` 0 or 1, for ``owner`` (a
        session, or any object that takes a weak reference; None: a job of its own),
        ``heavy`` if it holds a core for most of a second, ``follows`` if it follows
        another stage of its release's (first stages only), ``ahead`` if it is work
        ahead (priority 1 only: it may run beside the refinement on an idle core; see the
        class docstring)."""
        with self._ready:
            if not self._started:
                names = [f"tether-work-{i}" for i in range(self._threads)]
                for name in (*names, "tether-refine", "tether-ahead"):
                    threading.Thread(target=self._work, args=(name,), daemon=True,
                                     name=name).start()
                self._started = True
            later = min(int(priority), 1)
            if later:
                self._later.append((job, bool(ahead)))
            else:
                self._first.append((bool(heavy), _Own() if owner is None else owner, job,
                                    bool(follows), time.monotonic()))
            self._pending[later] += 1
            self._ready.notify_all()

    @property
    def pending(self) -> int:
        """Jobs queued or running (the server's ``/sessions`` reports it)."""
        return sum(self._pending)

    def yield_to_first_stages(self, idle_core: bool = False) -> None:
        """Wait until no first stage is queued or running, or YIELD_LIMIT has passed (a
        refinement between its parts: under load it would take CPU and the interpreter's
        lock from the first stages, but it must not wait for ever under a stream of
        them). With ``idle_core`` (work computed ahead, :meth:`Session.run`: one core's
        serial run) wait only while a first stage is queued or one runs on every
        first-stage thread: beside one first stage, a core is idle."""
        deadline = time.monotonic() + YIELD_LIMIT

        def crowded() -> bool:
            if not idle_core:
                return bool(self._pending[0])
            return bool(self._first) or self._cheap + len(self._heavy) >= self._threads

        with self._ready:
            while crowded() and (left := deadline - time.monotonic()) > 0:
                self._ready.wait(left)

    def _pick(self) -> int | None:
        """(Under the lock) the index in the queue of the first stage to start now, or
        None to wait (see the class docstring)."""
        now = time.monotonic()

        def first(kind: bool) -> int | None:
            found = [i for i, (h, owner, *_) in enumerate(self._first)
                     if h == kind and not (h and owner in self._heavy)]
            # those that open a release, and those that follow one queued FOLLOW_LIMIT
            # or longer; the others only if there are none of these
            found = [i for i in found if not self._first[i][3]
                     or now - self._first[i][4] >= FOLLOW_LIMIT] or found
            # the owner served longest ago, its oldest job (min keeps the first of ties)
            return min(found, key=lambda i: self._served.get(self._first[i][1], -1),
                       default=None)

        cheap, heavy = first(False), first(True)
        if heavy is not None and len(self._heavy) < max(1, self._threads - 1) \
                and (cheap is None or self._cheap):
            return heavy
        return cheap

    def _take_first(self) -> Callable[[], None]:
        with self._ready:
            while (i := self._pick()) is None:
                self._ready.wait()
            heavy, owner, job, *_ = self._first.pop(i)
            self._served[owner] = next(self._clock)
            if heavy:
                self._heavy.append(owner)
            else:
                self._cheap += 1
            # work ahead waiting while this one was queued may go on if a core is idle
            self._ready.notify_all()

        def run() -> None:
            try:
                job()
            finally:
                with self._ready:
                    if heavy:
                        self._heavy.remove(owner)
                    else:
                        self._cheap -= 1
                    self._pending[0] -= 1
                    self._ready.notify_all()
        return run

    def _pick_later(self, helper: bool) -> int | None:
        """(Under the lock) the index in ``_later`` of the job the refining thread
        (the oldest), or the helper (the oldest work ahead, while a core is idle: no first
        stage queued, fewer first stages and later jobs running than cores), starts now;
        None to wait."""
        if not helper:
            return 0 if self._later else None
        if self._first or self._cheap + len(self._heavy) + self._refining >= self._threads:
            return None
        return next((i for i, (_, ahead) in enumerate(self._later) if ahead), None)

    def _take_later(self, helper: bool) -> Callable[[], None]:
        with self._ready:
            while (i := self._pick_later(helper)) is None:
                self._ready.wait()
            job, _ = self._later[i]
            del self._later[i]
            self._refining += 1

        def run() -> None:
            try:
                job()
            finally:
                with self._ready:
                    self._refining -= 1
                    self._pending[1] -= 1
                    self._ready.notify_all()
        return run

    def wait_until(self, done: Callable[[], bool], stale: Callable[[], bool]) -> None:
        """Wait until ``done()`` (a later stage for its work ahead running on the other
        refining thread); raise :class:`Cancelled` once ``stale()``."""
        while True:
            with self._ready:
                if done():
                    return
                self._ready.wait(STALE_POLL)
            if stale():
                raise Cancelled

    def _work(self, name: str) -> None:
        # numba's thread count is the calling thread's: every kernel runs on the whole
        # team, the refinement's too. (First, so that numba's worker threads, which the
        # first call may start and which inherit their creator's niceness, are not started
        # nice; the refinement's own team starts at its first kernel, after the renice.)
        numba.set_num_threads(numba.get_num_threads())
        refines = name in ("tether-refine", "tether-ahead")
        if refines:
            with contextlib.suppress(OSError, AttributeError):  # (not Linux: as it is)
                os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), REFINE_NICE)
        take = (functools.partial(self._take_later, name == "tether-ahead") if refines
                else self._take_first)
        while True:  # (no name keeps the last job, and its session, alive)
            job = take()
            job()
            del job


POOL = Pool()


class Session:
    """One browser session's jobs (see the module docstring).

    Parameters
    ----------
    doc : bokeh.document.Document or None
        The session's document; None runs every job at once in the calling thread.
    on_busy : callable, optional
        Called on the document's thread with True when a first stage of the session is
        queued and False once none is (:attr:`waiting`; refinements do not count: the
        titles state the resolution drawn).
    """

    def __init__(self, doc=None, on_busy: Callable[[bool], None] | None = None):
        self._doc = doc
        self._on_busy = on_busy
        self._gen: dict = {}  # key -> generation of its newest request
        self._jobs: dict = {}  # key -> (stages, apply) of its newest request
        self._ticket: dict = {}  # key -> ticket of the one job that may act for it
        # key -> "first" / "later" (that stage queued), "running" (a first stage) or
        # "refining" (a later stage running)
        self._state: dict = {}
        self._count = itertools.count()
        self._lock = threading.Lock()
        self._closed = False
        self._spin: set = set()  # keys whose every stage counts as waiting (run(spin=True))
        # key -> whether each of its leading stages that a release waits for is heavy
        # (run(heavy=...), one flag per such stage)
        self._heavy: dict = {}
        self._ahead: dict = {}  # key -> the work ahead of its newest request (run(ahead=...))
        self._ahead_left: dict = {}  # (key, generation) -> its work ahead not yet done
        self._costly: dict = {}  # key -> its run(costly=...)
        self._told = False  # what on_busy was last told

    @property
    def theme(self):
        """The document's Bokeh theme, or None without a document: a stage themes the
        figures it draws with it (:meth:`app.live.LivePlot.drawn`)."""
        return None if self._doc is None else self._doc.theme

    @property
    def busy(self) -> bool:
        """Whether a job of this session is queued or running."""
        return bool(self._state)

    @property
    def waiting(self) -> bool:
        """Whether a first stage of this session is queued or running (what a release waits
        for; ``on_busy`` follows it: a refinement does not keep the spinner on)."""
        return any(v in ("first", "running") or k in self._spin
                   for k, v in list(self._state.items()))

    def close(self) -> None:
        """Drop every result still to come (the session's page has gone)."""
        self._closed = True

    def run(self, key, stages: Sequence[Callable[[], object]],
            apply: Callable[[object], None], spin: bool = False,
            heavy: bool | tuple[bool, ...] = False,
            ahead: Sequence[Callable[[], object]] = (),
            costly: Callable[[object], bool] | None = None) -> None:
        """Compute ``stages`` in turn off the loop, applying each result with ``apply`` on
        the document (a stage's exception is passed to ``apply`` as the result). With
        ``spin`` every stage counts as :attr:`waiting` (a download the user waits for);
        ``heavy``: the first stage holds a core for most of a second (:class:`Pool`
        schedules it so that it delays no cheap one). A tuple instead gives that flag for
        each of the leading stages that a release waits for: each computes as a first
        stage does (at the normal priority, counted as :attr:`waiting`), the rest as
        refinements (the lumped tab: its run's first orbit, then the whole run).
        ``ahead``: work a later stage reads from a cache (the lumped tab's runs at other
        beads), computed in turn on the refining thread from the start of the last stage a
        release waits for on, beside it, its results dropped; between its parts it waits
        only while no core is idle (:meth:`Pool.yield_to_first_stages`), and a newer call
        stops it at its next :func:`check`. (Without a document it is not run: the stages
        compute what they read.) ``costly(result)``, asked in the worker thread: whether
        applying ``result`` attaches new models (a first paint); such an apply lets the
        cheaper ones queued on the loop go first (APPLY_DEFER, APPLY_GAP).

        Called on the document's thread (a param watcher); a newer call with the same
        ``key`` supersedes this one.
        """
        self._gen[key] = self._gen.get(key, 0) + 1
        self._jobs[key] = (tuple(stages), apply)
        self._heavy[key] = heavy if isinstance(heavy, tuple) else (bool(heavy),)
        self._ahead[key] = tuple(ahead)
        self._costly[key] = costly
        if spin:
            self._spin.add(key)
        if self._doc is None:
            for stage in stages:
                apply(attempt(stage))
            return
        with self._lock:
            if self._state.get(key) in ("first", "running"):
                return  # that job picks the newest request up
        # idle, or a later stage queued or running: its ticket is revoked (a running
        # refinement stops at its next check(), and its result is dropped), and the new
        # first stage starts at once on the other thread
        self._submit(key, 0)

    def _submit(self, key, i: int) -> None:
        """Document thread: queue stage ``i`` as the key's one job."""
        first = i < len(self._heavy[key])  # a stage the release waits for
        with self._lock:
            ticket = self._ticket[key] = next(self._count)
            self._state[key] = "first" if first else "later"
        self._notify()
        POOL.submit(0 if first else 1, lambda: self._stage(key, ticket, i), owner=self,
                    heavy=first and self._heavy[key][i], follows=first and i > 0)
        if i == len(self._heavy[key]) - 1:  # the last stage a release waits for
            gen = self._gen[key]
            with self._lock:
                if self._ahead[key]:
                    self._ahead_left[key, gen] = len(self._ahead[key])
            for work in self._ahead[key]:
                POOL.submit(1, lambda work=work: self._work_ahead(key, gen, work), owner=self,
                            ahead=True)

    def _stage(self, key, ticket: int, i: int) -> None:
        """Worker thread: stage ``i`` of the key's newest request, unless revoked."""
        with self._lock:
            if self._closed or ticket != self._ticket[key]:
                return
            first = i < len(self._heavy[key])
            self._state[key] = "running" if first else "refining"
            gen = self._gen[key]
            stages, _ = self._jobs[key]
            costly = self._costly[key]
        # stale: the session closed, a newer job took the key (a release while it refines)
        # or a newer release came while this first stage runs (it stops at its next
        # check(), and _done runs it for the newest values)
        _RUNNING.stale = lambda: (self._closed or self._ticket.get(key) != ticket
                                  or self._gen.get(key) != gen)
        _RUNNING.refining = not first
        try:
            if not first:  # its work ahead done first (the other refining thread's too)
                POOL.wait_until(lambda: (key, gen) not in self._ahead_left, _RUNNING.stale)
            result = attempt(stages[i])
        except Cancelled:  # nothing to apply
            if not self._closed and self._ticket.get(key) == ticket:  # (a newer release)
                self._later(lambda: self._done(key, ticket, gen, i, None))
            return
        finally:
            _RUNNING.stale, _RUNNING.refining = None, False
        asked = attempt(lambda: costly(result)) if costly is not None else False
        self._later(lambda: self._done(key, ticket, gen, i, result),
                    costly=not isinstance(asked, Exception) and bool(asked))

    def _work_ahead(self, key, gen: int, work: Callable[[], object]) -> None:
        """A refining thread: ``work`` for request ``gen`` of ``key``, unless superseded;
        then one work ahead fewer for the key's later stages to wait for."""
        def stale() -> bool:
            return self._closed or self._gen.get(key) != gen

        try:
            if stale():
                return
            _RUNNING.stale, _RUNNING.refining, _RUNNING.ahead = stale, True, True
            attempt(work)
        except Cancelled:
            pass
        finally:
            _RUNNING.stale, _RUNNING.refining, _RUNNING.ahead = None, False, False
            with self._lock:
                left = self._ahead_left.pop((key, gen), 1) - 1
                if left:
                    self._ahead_left[key, gen] = left

    def _done(self, key, ticket: int, gen: int, i: int, result) -> None:
        """Document thread: apply a stage's result, then queue what is left."""
        if self._closed or ticket != self._ticket[key]:
            return
        stages, apply = self._jobs[key]
        if gen != self._gen[key]:  # superseded while it ran: run for the newest request
            self._submit(key, 0)
            return
        try:
            apply(result)
        except Exception as exc:  # noqa: BLE001 - the key must not stay busy for ever
            print(f"tether-dashboard: a view's redraw failed: {type(exc).__name__}: {exc}",
                  file=sys.stderr, flush=True)
        if i + 1 < len(stages):
            self._submit(key, i + 1)
            return
        with self._lock:
            del self._state[key]
        self._notify()

    def _notify(self) -> None:
        """Document thread: tell ``on_busy`` when :attr:`waiting` has changed."""
        waiting = self.waiting
        if self._on_busy is not None and waiting != self._told:
            self._told = waiting
            self._on_busy(waiting)

    def _later(self, fn: Callable[[], None], costly: bool = False) -> None:
        """Run ``fn`` on the document's thread (with it as Panel's current document); if
        ``costly``, after the cheap applies queued meanwhile by any session (for up to
        APPLY_DEFER) and APPLY_GAP after the last costly one at least (the event loop
        serves every session, one callback at a time)."""
        from panel.io.state import set_curdoc

        doc = self._doc
        if self._closed:  # a callback queued on a destroyed document is never run, and
            return  # what it holds (the session's views and state) is never freed
        until = time.monotonic() + APPLY_DEFER
        token = None if costly else _Own()

        def callback() -> None:
            if costly:
                now = time.monotonic()
                with _CHEAP_LOCK:
                    cheap = len(_CHEAP) > 0 and now < until
                gap = _COSTLY_END[0] + APPLY_GAP - now
                if cheap or gap > 0:  # behind the cheap ones (queued already: a short
                    self._queue(callback, max(gap, APPLY_POLL))  # wait, not a spin)
                    return
            else:
                with _CHEAP_LOCK:
                    _CHEAP.discard(token)
            try:
                with set_curdoc(doc):
                    fn()
            finally:
                if costly:
                    _COSTLY_END[0] = time.monotonic()

        if token is not None:
            with _CHEAP_LOCK:
                _CHEAP.add(token)
        self._queue(callback)

    def _queue(self, callback: Callable[[], None], delay: float = 0.0) -> None:
        """Queue ``callback`` on the document's thread (any thread), ``delay`` [s] from
        now at the earliest (a delay only from the document's thread)."""
        try:
            if delay > 0:
                self._doc.add_timeout_callback(callback, max(1, math.ceil(delay * 1e3)))
            else:
                self._doc.add_next_tick_callback(callback)
        except Exception:  # noqa: BLE001 - the session was destroyed meanwhile
            self._closed = True


def attempt(stage: Callable[[], object]):
    """``stage()``, or the exception it raised (shown by the view instead of a plot);
    :class:`Cancelled` goes on up, so that a superseded stage stops at once."""
    try:
        return stage()
    except Cancelled:
        raise
    except Exception as exc:  # noqa: BLE001 - a view must never break the session
        return exc
