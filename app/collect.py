"""The server's garbage collection: no pause that grows with the sessions open (issue 30).

Python's full collections visit every object the interpreter tracks. With ten sessions
open that is every session's Bokeh models, Panel layouts and param watchers, and one full
collection held the interpreter for 0.5-1 s (measured with ``gc.callbacks``: 12 of them,
4 s in all, while ten sessions opened). Every release in flight waited that long, the event
loop too. The objects a collection visits again and again are the ones that survive it: a
session's document lives as long as the session. So the policy of :class:`Collector`:

- when it is installed, what is alive (the imported modules, the compiled kernels, the
  warm-up's results) is frozen (``gc.freeze``: kept out of every later collection), and so
  are the survivors of every full collection after that, whoever started it; the next
  full collection visits only what was made since, and Python still starts them by its
  own rule (a quarter more long-lived objects than at the last one);
- a frozen object that becomes garbage is freed at once when nothing refers to it; one
  in a reference cycle (a closed session's document is one) waits for a collection of
  everything (:meth:`Collector.everything`: unfreeze, collect, freeze the survivors);
- everything is collected when the server has no redraw job (``busy`` is false) and a
  session has closed since the last such collection, at most once in IDLE_INTERVAL, and
  in any case once EVERYTHING_INTERVAL has passed since the last one, busy or not: what
  a cycle holds is freed within that time, so memory stays bounded.

The server installs :data:`COLLECTOR` before serving, calls its :meth:`Collector.tick` every
TICK seconds on its event loop and its :meth:`Collector.closed` when a session is
destroyed; ``/sessions`` calls :meth:`Collector.when_idle` too, so that its count of live
states is current within IDLE_INTERVAL of the server going idle. No client can make it
collect more often than that, or while the server works.
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable

from .work import POOL

TICK = 0.5  # [s] how often the server's event loop calls Collector.tick
IDLE_INTERVAL = 1.0  # [s] the least time between two collections of everything when idle
EVERYTHING_INTERVAL = 60.0  # [s] the longest time between two, busy or not


class Collector:
    """The collection policy of the module docstring.

    Parameters
    ----------
    busy : callable
        Whether the server has work queued or running (a collection of everything waits
        for idle, up to EVERYTHING_INTERVAL).
    clock : callable
        Monotonic time [s] (tests pass their own).
    """

    def __init__(self, busy: Callable[[], bool], clock: Callable[[], float] = time.monotonic):
        self._busy = busy
        self._clock = clock
        self._installed = False
        self._closed = False  # a session closed since the last collection of everything
        self.last = -math.inf  # when the last collection of everything ran [s, clock]

    def install(self) -> None:
        """Collect and freeze what is alive, and freeze the survivors of every later full
        collection (a second call does nothing)."""
        if self._installed:
            return
        self._installed = True
        gc.callbacks.append(self._after)
        self.everything()

    def uninstall(self) -> None:
        """Undo :meth:`install`: nothing frozen, no callback (tests restore the
        interpreter's state with it)."""
        if self._installed:
            gc.callbacks.remove(self._after)
            gc.unfreeze()
            self._installed = False

    @staticmethod
    def _after(phase: str, info: dict) -> None:
        if phase == "stop" and info["generation"] == 2:
            gc.freeze()  # the survivors: long-lived, left out of the next full collections

    def closed(self) -> None:
        """A session was destroyed: its cycles wait for the next collection of
        everything."""
        self._closed = True

    def everything(self) -> None:
        """Collect every object, the frozen ones too (installed: the survivors are frozen
        again)."""
        if self._installed:
            gc.unfreeze()
        gc.collect()  # (installed: _after freezes the survivors)
        self.last = self._clock()

    def when_idle(self) -> bool:
        """Collect everything if the server is idle (no job holds a closed session's
        state), a session has closed since the last such collection and IDLE_INTERVAL has
        passed since the last collection of everything; whether it did."""
        if not self._closed or self._busy() or self._clock() - self.last < IDLE_INTERVAL:
            return False
        self._closed = False
        self.everything()
        return True

    def tick(self) -> None:
        """The periodic rule: everything when idle after a session closed
        (:meth:`when_idle`), and in any case once EVERYTHING_INTERVAL has passed."""
        if not self.when_idle() and self._clock() - self.last >= EVERYTHING_INTERVAL:
            self.everything()


COLLECTOR = Collector(busy=lambda: POOL.pending > 0)  # the server's (app.server.main)
