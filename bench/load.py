"""Many users on one dashboard server: release-to-data latency per tab, and session opening.

Starts ``tether-dashboard`` on a free port (with a secret known here, so that the simulated
users can sign their session ids) and simulates users speaking the Bokeh protocol through
``bokeh.client`` (no browsers: the two cores stay with the server). Each user holds one
session in a thread of its own, shows one tab, waits until it is drawn in full (every
refinement of every session done: the server's ``/sessions`` reports no job; the time
that took is printed, the tab's opening cost) and then releases a slider about once a second
(0.8-1.2 s apart, a random value on the slider's grid, so the users rarely share a cached
result); the latency of a release is the time from sending it to the arrival of the first
new plot data (a ColumnDataSource change), i.e. the server's time plus the loopback; a
release superseded by a newer one before its data came counts until the newer one's data
arrive (the user sees up-to-date plots only then).

For 1, 5, 10 and 20 users (``--users``) and each tab it prints p50 / p95 / max and how many
releases got no data within the run. Session opening: N users connect at once; printed is
the time until the last one holds its document.

Run: .venv/bin/python bench/load.py [--users 1 5 10 20] [--seconds 12] [--tabs map fig1]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import random
import secrets
import sys
import threading
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.serving import pull_signed, running_server  # noqa: E402

SECRET = os.environ.get("BOKEH_SECRET_KEY") or secrets.token_urlsafe(32)
# tab -> (index of the tab, the slider's title prefix, its grid: lo, hi, step)
TABS = {"histories": (0, "mass ratio", (0.05, 2.0, 0.01)),
        "modes": (1, "mass ratio", (0.05, 2.0, 0.01)),
        "fig1": (2, "mass ratio", (0.05, 2.0, 0.01)),
        "map": (3, "eccentricity", (0.0, 0.1, 0.001)),
        "drag": (4, "scale height", (3.0, 30.0, 0.5))}
WAIT = 10.0  # [s] a release without data by then counts as lost


class User:
    """One simulated user: a Bokeh client session on its own IO loop and thread."""

    def __init__(self, url: str):
        self.url = url
        self.latencies: list[float] = []
        self._sent: list[float] = []  # releases still without data (send times)
        self._ready = threading.Event()
        self.open_time = float("nan")
        self.plots_time = float("nan")
        self._t0 = 0.0

    def open(self) -> None:
        from bokeh.document.events import MessageSentEvent
        from bokeh.events import DocumentReady
        from tornado.ioloop import IOLoop

        t0 = self._t0 = time.perf_counter()
        self.loop = IOLoop()
        self.session = pull_signed(self.url, SECRET, io_loop=self.loop)
        self.open_time = time.perf_counter() - t0
        self.doc = self.session.document
        self.doc.on_change(self._changed)
        # as a browser does once it has rendered the page (Panel holds some events until)
        ready = MessageSentEvent(self.doc, "bokeh_event", DocumentReady())
        self.loop.add_callback(lambda: self.doc.callbacks.trigger_on_change(ready))
        # the connection reads messages only inside its own loop_until (it stops the loop
        # when done): this one runs until the session closes
        self.thread = threading.Thread(target=self.session._loop_until_closed,
                                       daemon=True)
        self.thread.start()

    def _changed(self, event) -> None:
        model = getattr(event, "model", None)
        if self.plots_time != self.plots_time and self._models("ColumnDataSource"):
            self.plots_time = time.perf_counter() - self._t0  # the first plot arrived
        if not self._sent or model is None or type(model).__name__ != "ColumnDataSource":
            return
        now = time.perf_counter()  # a release superseded by a newer one waits for its data
        self.latencies += [now - t for t in self._sent]
        self._sent = []
        self._ready.set()

    def _models(self, kind: str) -> list:
        return [m for m in self.doc.models if type(m).__name__ == kind]

    def show(self, tab: str) -> float:
        """Switch to ``tab`` and wait for its plots; the seconds that took."""
        index = TABS[tab][0]
        tabs = self._models("Tabs")[0]
        before = {m.id for m in self._models("figure")} if index else set()
        t0 = time.perf_counter()
        if index:
            self.loop.add_callback(lambda: setattr(tabs, "active", index))
        deadline = time.time() + 60
        while time.time() < deadline:  # the tab's figures are built when it is shown
            time.sleep(0.1)
            if {m.id for m in self._models("figure")} - before:
                break
        return time.perf_counter() - t0

    def release(self, tab: str, rng: random.Random) -> None:
        """Set the tab's slider to a random grid value (value and value_throttled)."""
        _, title, (lo, hi, step) = TABS[tab]
        slider = next(m for m in self._models("Slider") if str(m.title).startswith(title))
        value = slider.value
        while value == slider.value:
            value = round(lo + step * rng.randrange(int(round((hi - lo) / step)) + 1), 6)
        self._ready.clear()

        def send():
            self._sent.append(time.perf_counter())
            slider.value = value
            slider.set_from_json("value_throttled", value)  # readonly in Python

        self.loop.add_callback(send)

    def close(self) -> None:
        self.loop.add_callback(self.session.close)
        self.loop.add_callback(self.loop.stop)
        self.thread.join(timeout=10)


def open_users(url: str, n: int) -> tuple[list[User], float]:
    """n users connecting at once; (users, seconds until the last holds its document).
    Each user's ``plots_time`` is when its first plot arrived (the plots are built once the
    page has connected)."""
    users = [User(url) for _ in range(n)]
    t0 = time.perf_counter()
    threads = [threading.Thread(target=u.open) for u in users]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return users, time.perf_counter() - t0


def run(url: str, n: int, tab: str, seconds: float) -> tuple[list[float], int]:
    """n users on ``tab`` releasing for ``seconds``; (latencies [s], releases lost)."""
    users, _ = open_users(url, n)
    t0 = time.perf_counter()
    shows = [threading.Thread(target=u.show, args=(tab,)) for u in users]
    for t in shows:
        t.start()
    for t in shows:
        t.join()
    shown = time.perf_counter() - t0
    deadline = time.time() + 120
    idle = 0  # (5 polls without a job: between two stages there is none for a moment)
    while time.time() < deadline and idle < 5:  # every refinement of every session
        idle = idle + 1 if not _jobs(url) else 0
        time.sleep(0.1)
    print(f"{n:2d} users, {tab:9s}: the tab, opened by all at once, showed plots after "
          f"{shown:.2f} s and was drawn in full (every refinement) after "
          f"{time.perf_counter() - t0:.2f} s", flush=True)
    time.sleep(1.0)
    stop = time.time() + seconds

    def act(u: User, seed: int) -> None:
        rng = random.Random(seed)
        time.sleep(rng.uniform(0, 1))
        while time.time() < stop:
            u.release(tab, rng)
            time.sleep(rng.uniform(0.8, 1.2))
        u._ready.wait(WAIT)

    threads = [threading.Thread(target=act, args=(u, i)) for i, u in enumerate(users)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    out = [x for u in users for x in u.latencies]
    lost = sum(len(u._sent) for u in users)
    for u in users:
        u.close()
    return out, lost


def _jobs(url: str) -> int:
    """The server's redraw jobs queued or running (``/sessions``)."""
    with urllib.request.urlopen(url.rstrip("/") + "/sessions", timeout=10) as r:
        return json.load(r).get("jobs", 0)  # (a server before it reported none)


def _q(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))] if xs else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--users", type=int, nargs="+", default=[1, 5, 10, 20])
    ap.add_argument("--seconds", type=float, default=12.0)
    ap.add_argument("--tabs", nargs="+", default=list(TABS), choices=list(TABS))
    ap.add_argument("--url", help="a running server's URL (started with BOKEH_SECRET_KEY set "
                                  "as here; default: start one)")
    a = ap.parse_args()
    with contextlib.nullcontext(a.url) if a.url else running_server(
            env={"BOKEH_SECRET_KEY": SECRET}) as url:
        warm, _ = open_users(url, 1)
        warm[0].close()
        for n in sorted(set(a.users)):
            users, t = open_users(url, n)
            deadline = time.time() + 60
            while time.time() < deadline and any(u.plots_time != u.plots_time for u in users):
                time.sleep(0.05)
            print(f"{n:2d} users: opening {n} sessions at once took {t:.2f} s, the last "
                  f"one's first plot came at {max(u.plots_time for u in users):.2f} s",
                  flush=True)
            for u in users:
                u.close()
            for tab in a.tabs:
                lat, lost = run(url, n, tab, a.seconds)
                print(f"{n:2d} users, {tab:9s}: release -> data p50 {_q(lat, 0.5):.3f} s, "
                      f"p95 {_q(lat, 0.95):.3f} s, max {max(lat, default=float('nan')):.3f} s"
                      f" ({len(lat)} releases, {lost} without data)", flush=True)


if __name__ == "__main__":
    main()
