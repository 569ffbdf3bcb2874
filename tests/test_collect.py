"""The server's garbage collection policy (app.collect): long-lived objects kept out of
Python's full collections, and every cycle still freed within a bounded time."""

from __future__ import annotations

import gc
import weakref

from app import collect


class Cycle:
    """An object in a reference cycle with itself (freed only by a collection)."""

    def __init__(self):
        self.me = self


def test_frozen_survivors_skip_full_collections_until_everything_is_collected():
    """After a full collection its survivors are frozen: a cycle among them that becomes
    garbage survives Python's own full collections (which no longer visit it) and is freed
    by the collection of everything; an object freed by its reference count goes at once,
    frozen or not."""
    collector = collect.Collector(busy=lambda: False)
    collector.install()
    try:
        assert gc.get_freeze_count() > 0  # what the install found alive
        cycle, plain = Cycle(), Cycle()
        plain.me = None  # no cycle
        gc.collect()  # Python's own full collection: both survive it and are frozen
        frozen = gc.get_freeze_count()
        assert frozen > 0 and gc.get_count()[2] == 0
        ref, plain_ref = weakref.ref(cycle), weakref.ref(plain)
        del cycle, plain
        assert plain_ref() is None  # (reference counting)
        gc.collect()
        assert ref() is not None  # frozen: not visited
        collector.everything()
        assert ref() is None
        assert gc.get_freeze_count() > 0  # the survivors frozen again
    finally:
        collector.uninstall()
    assert gc.get_freeze_count() == 0 and collector._after not in gc.callbacks


def test_everything_waits_for_idle_after_a_close_and_never_longer_than_its_interval(
        monkeypatch):
    """tick(): a closed session's cycles are collected once the server is idle (at most
    once in IDLE_INTERVAL); busy, they wait at most EVERYTHING_INTERVAL; with nothing
    closed and idle, nothing is collected before EVERYTHING_INTERVAL either."""
    clock, busy, calls = [0.0], [False], []
    collector = collect.Collector(busy=lambda: busy[0], clock=lambda: clock[0])
    monkeypatch.setattr(collect.gc, "collect", lambda: calls.append(clock[0]))
    interval = collect.EVERYTHING_INTERVAL

    def at(t: float, *, working: bool = False, closes: bool = False) -> None:
        clock[0], busy[0] = t, working
        if closes:
            collector.closed()
        collector.tick()

    at(0.0)
    assert calls == [0.0]  # (never collected: the interval has passed)
    at(0.5, closes=True)  # idle, but within IDLE_INTERVAL of the last
    at(1.0)
    assert calls == [0.0, 1.0]
    at(2.0, working=True, closes=True)
    at(10.0, working=True)
    assert calls == [0.0, 1.0]  # busy: the closed session waits
    at(10.5)
    assert calls == [0.0, 1.0, 10.5]
    at(11.0 + interval / 2)  # idle, nothing closed
    at(10.5 + interval - 0.1, working=True, closes=True)
    assert calls == [0.0, 1.0, 10.5]
    at(10.5 + interval, working=True)  # busy, but the interval is up
    assert calls == [0.0, 1.0, 10.5, 10.5 + interval]
    # the close during the work still counts (a job may have held that session's state
    # through the forced collection): collected once idle, IDLE_INTERVAL after it
    at(11.0 + interval)
    at(11.5 + interval)
    assert calls == [0.0, 1.0, 10.5, 10.5 + interval, 11.5 + interval]
